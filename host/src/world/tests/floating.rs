//! Floating-base robots under dynamics, against closed forms: a box at rest
//! on the ground (its contacts carry its weight, it does not creep), a box
//! sliding to rest at μ g, a body in free flight (momentum and energy), and
//! a humanoid standing under PD control.

use nalgebra::{Matrix3, Vector3};

use super::physics::scene_with;
use crate::physics::{CONTACT_FRICTION, GROUND_STIFFNESS};
use crate::world::World;

/// A box of `mass` kg and size `size` (m) as a one-link URDF, its centre of
/// mass `com` from the link origin (its collision box centred there).
fn box_urdf(mass: f64, size: [f64; 3], com: [f64; 3]) -> String {
    let [a, b, c] = size;
    let i = |x: f64, y: f64| mass * (x * x + y * y) / 12.0;
    format!(
        r#"<robot name="crate">
  <link name="crate">
    <inertial><origin xyz="{} {} {}"/><mass value="{mass}"/>
      <inertia ixx="{}" iyy="{}" izz="{}" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="{a} {b} {c}"/></geometry></collision>
  </link>
</robot>"#,
        com[0],
        com[1],
        com[2],
        i(b, c),
        i(a, c),
        i(a, b)
    )
}

/// A scene with one floating-base robot `crate` from `urdf` at height `z`.
fn crate_world(name: &str, urdf: &str, dt: f64, ground: bool, z: f64) -> World {
    crate_world_substeps(name, urdf, (dt, 1), ground, z)
}

/// [`crate_world`] with `substeps` dynamics steps per step of `dt`.
fn crate_world_substeps(
    name: &str,
    urdf: &str,
    (dt, substeps): (f64, u32),
    ground: bool,
    z: f64,
) -> World {
    let text = format!(
        "[simulation]\ndt = {dt}\nsubsteps = {substeps}\nphysics = true\nground = {ground}\n\
         [[robot]]\nname = \"crate\"\nurdf = \"robot.urdf\"\nfloating_base = true\nposition = [0, 0, {z}]\n"
    );
    scene_with(name, urdf, &text)
}

/// The sum of the forces robot 0's contacts exerted over the last step.
fn contact_force(world: &World) -> Vector3<f64> {
    let physics = world.physics.as_ref().expect("physics");
    physics.contact_forces(0).iter().map(|a| a.force).sum()
}

#[test]
fn a_box_at_rest_carries_its_weight_on_its_corners_and_does_not_creep() {
    // 60 s at the humanoid scenes' 100 Hz, at 500 Hz and at 100 Hz in 5
    // substeps: the four bottom corners carry m g, sunk by m g / 4k, and
    // the box stays where it is.
    for (dt, substeps) in [(0.01, 1), (0.002, 1), (0.01, 5)] {
        let (mass, g) = (2.0, 9.81);
        let urdf = box_urdf(mass, [0.3, 0.2, 0.1], [0.0; 3]);
        let name = format!("rest-{dt}-{substeps}");
        let mut world = crate_world_substeps(&name, &urdf, (dt, substeps), true, 0.05);
        let steps = (60.0 / dt).round() as usize;
        for _ in 0..steps {
            world.advance();
        }
        let force = contact_force(&world);
        assert!(
            (force.z - mass * g).abs() < 1e-6 * mass * g,
            "dt {dt}: the corners carry {force:?}, the weight is {} N",
            mass * g
        );
        assert!(force.xy().norm() < 1e-9, "dt {dt}: sideways {force:?}");
        let corners = world.physics.as_ref().unwrap().contact_forces(0).len();
        assert_eq!(corners, 4, "dt {dt}");
        let base = world.robots[0].base;
        let sink = mass * g / (4.0 * GROUND_STIFFNESS);
        let p = base.translation.vector;
        assert!((p.z - (0.05 - sink)).abs() < 1e-9, "dt {dt}: at {p:?}");
        assert!(p.xy().norm() < 1e-12, "dt {dt}: crept to {p:?}");
        assert!(base.rotation.angle() < 1e-9, "dt {dt}: tilted");
        let cop = world
            .physics
            .as_ref()
            .unwrap()
            .center_of_pressure(0)
            .unwrap();
        assert!(
            cop.xy().norm() < 1e-9,
            "dt {dt}: centre of pressure {cop:?}"
        );
    }
}

#[test]
fn a_sliding_box_stops_after_v_squared_over_two_mu_g() {
    // Launched at 2 m/s along x at 500 Hz: Coulomb friction decelerates
    // it at μ g, so it stops after v / μ g s, v² / 2 μ g m away.
    let (v0, g, mu) = (2.0, 9.81, CONTACT_FRICTION);
    let urdf = box_urdf(1.0, [0.2, 0.2, 0.05], [0.0; 3]);
    let mut world = crate_world("slide", &urdf, 0.002, true, 0.025);
    for _ in 0..100 {
        world.advance(); // settle
    }
    let start = world.robots[0].base.translation.x;
    world.robots[0].base_velocity[0] = v0;
    let (mut stopped, mut t) = (None, 0.0);
    for _ in 0..1000 {
        world.advance();
        t += 0.002;
        if stopped.is_none() && world.robots[0].base_velocity[0] < 1e-6 {
            stopped = Some(t);
        }
    }
    let distance = world.robots[0].base.translation.x - start;
    let (t_stop, d_stop) = (v0 / (mu * g), v0 * v0 / (2.0 * mu * g));
    let t = stopped.expect("it stops");
    assert!(
        (t - t_stop).abs() < 0.01,
        "stopped after {t} s, Coulomb: {t_stop} s"
    );
    assert!(
        (distance / d_stop - 1.0).abs() < 0.01,
        "slid {distance} m, Coulomb: {d_stop} m"
    );
    assert!(world.robots[0].base_velocity.iter().all(|v| v.abs() < 1e-6));
}

/// (linear momentum, angular momentum about the centre of mass, centre of
/// mass, (kinetic energy, 0, 0)) of the one-body robot 0.
fn rigid_state(
    world: &World,
    mass: f64,
    com: [f64; 3],
    inertia: Matrix3<f64>,
) -> [Vector3<f64>; 4] {
    let s = &world.robots[0];
    let [vx, vy, vz, wx, wy, wz] = s.base_velocity;
    let (v, w) = (Vector3::new(vx, vy, vz), Vector3::new(wx, wy, wz));
    let r = s.base.rotation * Vector3::from(com);
    let v_com = v + w.cross(&r);
    let rotation = s.base.rotation.to_rotation_matrix();
    let angular = rotation.matrix() * inertia * rotation.matrix().transpose() * w;
    let kinetic = mass * v_com.norm_squared() / 2.0 + w.dot(&angular) / 2.0;
    [
        v_com * mass,
        angular,
        s.base.translation.vector + r,
        Vector3::new(kinetic, 0.0, 0.0),
    ]
}

#[test]
fn a_tumbling_body_in_free_flight_keeps_its_momentum_and_energy() {
    // No ground: a box thrown up and spun about a non-principal axis, once
    // with its centre of mass at the link origin and once off it. Its
    // centre of mass follows the parabola, its angular momentum about the
    // centre of mass stays put, and so does its energy — within the
    // first-order integrator's error at h = 1 ms over 0.5 s (measured:
    // angular momentum 0.16 %, energy 0.46 %, from the explicit gyroscopic
    // term). With the centre of mass at the origin the momentum and the
    // path are exact (the base's linear acceleration is g alone); off it,
    // within 0.09 % and 0.5 mm.
    // (centre of mass, bound on momentum, on the centre of mass's path).
    for (com, momentum_bound, path_bound) in
        [([0.0; 3], 1e-9, 1e-9), ([0.05, -0.02, 0.03], 2e-3, 1e-3)]
    {
        let (mass, size) = (1.5, [0.4, 0.2, 0.1]);
        let urdf = box_urdf(mass, size, com);
        let dt = 0.001;
        let mut world = crate_world("flight", &urdf, dt, false, 1.0);
        let [a, b, c] = size;
        let inertia = Matrix3::from_diagonal(&Vector3::new(
            mass * (b * b + c * c) / 12.0,
            mass * (a * a + c * c) / 12.0,
            mass * (a * a + b * b) / 12.0,
        ));
        // Thrown at 3 m/s up and 1 m/s along x, spinning at (2, 5, 1) rad/s.
        let w0 = Vector3::new(2.0, 5.0, 1.0);
        let v_com0 = Vector3::new(1.0, 0.0, 3.0);
        let v0 = v_com0 - w0.cross(&Vector3::from(com));
        world.robots[0].base_velocity = [v0.x, v0.y, v0.z, w0.x, w0.y, w0.z];
        let [p0, l0, c0, e0] = rigid_state(&world, mass, com, inertia);
        let g = Vector3::new(0.0, 0.0, -9.81);
        let steps = 500;
        for _ in 0..steps {
            world.advance();
        }
        let t = steps as f64 * dt;
        let [p, l, c, e] = rigid_state(&world, mass, com, inertia);
        let expected_p = p0 + g * mass * t;
        let p_error = (p - expected_p).norm() / expected_p.norm();
        assert!(
            p_error < momentum_bound,
            "com {com:?}: momentum {p:?}, expected {expected_p:?}"
        );
        // Semi-implicit Euler's parabola: Σ_k h (v₀ + k h g).
        let n = steps as f64;
        let expected_c = c0 + v_com0 * t + g * dt * dt * n * (n + 1.0) / 2.0;
        let c_error = (c - expected_c).norm();
        assert!(
            c_error < path_bound,
            "com {com:?}: centre of mass {c:?}, expected {expected_c:?}"
        );
        let l_error = (l - l0).norm() / l0.norm();
        assert!(
            l_error < 3e-3,
            "com {com:?}: angular momentum {l:?}, was {l0:?}"
        );
        let energy = e.x - mass * g.dot(&(c - c0));
        let e_error = (energy / e0.x - 1.0).abs();
        assert!(
            e_error < 1e-2,
            "com {com:?}: energy {energy} J, was {} J",
            e0.x
        );
    }
}

#[test]
fn a_humanoid_stands_under_pd_control_with_its_zmp_under_its_centre_of_mass() {
    // scenes/humanoid-stand.toml: the NAO-sized humanoid held at its
    // initial joint positions, 60 s at its 500 Hz and at the walking
    // scenes' 100 Hz. It sags under its weight (under 2 mm) and settles
    // within seconds; from 5 s on its base moves by under a micrometre and
    // tilts by under 2 mrad, and the measured centre of pressure stays
    // within 0.1 mm of its centre of mass's ground projection (standing
    // still, the two coincide).
    let file =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/humanoid-stand.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    for dt in ["0.002", "0.01"] {
        let text = text.replace("dt = 0.002", &format!("dt = {dt}"));
        let scene = crate::scene::parse_scene(&file, &text).unwrap();
        let mut world = World::with_physics(scene, Default::default()).unwrap();
        let start = world.robots[0].base;
        let mut settled = None;
        let model = world.scene.robots[0].model.clone();
        let mut ws = crate::kinematics::Workspace::new(&model);
        while world.time() < 60.0 - 1e-9 {
            world.advance();
            let s = &world.robots[0];
            let sag = (s.base.translation.vector - start.translation.vector).norm();
            assert!(
                sag < 2e-3,
                "dt {dt}: the base moved {sag} m by t = {}",
                world.time()
            );
            if world.time() < 5.0 {
                continue;
            }
            let base = s.base;
            let settled = *settled.get_or_insert(base);
            let drift = (base.translation.vector - settled.translation.vector).norm();
            assert!(
                drift < 1e-6,
                "dt {dt}: drifted {drift} m by t = {}",
                world.time()
            );
            let tilt = (base.rotation * start.rotation.inverse()).angle();
            assert!(tilt < 2e-3, "dt {dt}: tilted {tilt} rad");
            ws.forward(&model, &base, &s.positions).unwrap();
            let com = ws.center_of_mass(&model).1;
            let physics = world.physics.as_ref().unwrap();
            let cop = physics
                .center_of_pressure(0)
                .expect("it stands on the ground");
            let offset = (cop.xy() - com.xy()).norm();
            assert!(
                offset < 1e-4,
                "dt {dt}: centre of pressure {offset} m from the centre of mass at t = {}",
                world.time()
            );
            assert_eq!(
                physics.contact_forces(0).len(),
                8,
                "dt {dt}: four corners per sole"
            );
        }
    }
}
