//! Dynamics against closed forms: pendulum periods (elliptic integral),
//! free fall, conservation of kinetic energy, PD tracking, torque limits,
//! resting on the ground.

use std::path::Path;

use nalgebra::{DMatrix, Isometry3, Vector3};

use super::{Articulated, Gains, JointState, Targets};
use crate::kinematics::Workspace;
use crate::scene::urdf::ModelOptions;
use crate::scene::{PackagePath, RobotModel};

/// A point-like bob of `mass` kg at `length` m below a y-axis hinge.
pub(crate) fn pendulum_urdf(length: f64, mass: f64, collision: &str) -> String {
    format!(
        r#"<robot name="pendulum">
  <link name="base"/>
  <joint name="swing" type="continuous"><parent link="base"/><child link="bob"/>
    <axis xyz="0 1 0"/><limit effort="1000" velocity="100"/></joint>
  <link name="bob">
    <inertial><origin xyz="0 0 -{length}"/><mass value="{mass}"/>
      <inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    {collision}
  </link>
</robot>"#
    )
}

/// A 1 kg pendulum 0.8 m long whose bob is a 0.1 m collision ball.
pub(crate) fn ball_pendulum() -> String {
    pendulum_urdf(
        0.8,
        1.0,
        r#"<collision><origin xyz="0 0 -0.8"/><geometry><sphere radius="0.1"/></geometry></collision>"#,
    )
}

fn model(urdf: &str) -> RobotModel {
    RobotModel::parse(
        urdf,
        Path::new("test.urdf"),
        &PackagePath::new(&[]),
        &ModelOptions::default(),
    )
    .unwrap()
}

fn lwr4() -> RobotModel {
    RobotModel::from_file(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/robots/lwr4.urdf"
    )))
    .unwrap()
}

/// No motors at all.
fn passive(n: usize) -> Gains {
    Gains {
        kp: vec![0.0; n],
        kd: vec![0.0; n],
        gravity_compensation: false,
    }
}

/// The complete elliptic integral of the first kind K(k), by the
/// arithmetic–geometric mean: K = π / (2 AGM(1, √(1 − k²))).
fn elliptic_k(k: f64) -> f64 {
    let (mut a, mut b) = (1.0_f64, (1.0 - k * k).sqrt());
    for _ in 0..30 {
        (a, b) = ((a + b) / 2.0, (a * b).sqrt());
    }
    std::f64::consts::PI / (2.0 * a)
}

/// Simulates a passive robot from (q, v) for `duration` s at step `h`,
/// calling `observe(t, q, v)` after every step.
fn simulate(
    model: &RobotModel,
    gravity: Vector3<f64>,
    (q, v): (&mut [f64], &mut [f64]),
    h: f64,
    duration: f64,
    mut observe: impl FnMut(f64, &[f64], &[f64]),
) {
    let n = model.dof();
    let mut engine = Articulated::new(model);
    let gains = passive(n);
    let zeros = vec![0.0; n];
    let mut effort = vec![0.0; n];
    let steps = (duration / h).round() as usize;
    for k in 1..=steps {
        let targets = Targets {
            q: &zeros,
            v: &zeros,
            velocity_only: false,
            feed_forward: None,
        };
        step(
            &mut engine,
            model,
            &gravity,
            &gains,
            targets,
            h,
            (&mut *q, &mut *v, &mut effort),
        );
        observe(k as f64 * h, q, v);
    }
}

/// One engine step of `model` (fixed base at the origin, no contacts).
fn step(
    engine: &mut Articulated,
    model: &RobotModel,
    gravity: &Vector3<f64>,
    gains: &Gains,
    targets: Targets<'_>,
    h: f64,
    (q, v, effort): (&mut [f64], &mut [f64], &mut [f64]),
) {
    let state = JointState {
        q,
        v,
        effort,
        base: None,
    };
    engine
        .step(
            model,
            &Isometry3::identity(),
            gravity,
            gains,
            targets,
            &[],
            h,
            state,
        )
        .unwrap();
}

/// Times at which `q` crosses zero upward, linearly interpolated.
fn upward_crossings(samples: &[(f64, f64)]) -> Vec<f64> {
    samples
        .windows(2)
        .filter(|w| w[0].1 < 0.0 && w[1].1 >= 0.0)
        .map(|w| w[0].0 + (w[1].0 - w[0].0) * (-w[0].1) / (w[1].1 - w[0].1))
        .collect()
}

#[test]
fn a_pendulum_swings_with_the_elliptic_integral_period() {
    let (length, g) = (0.8, 9.81);
    let model = model(&pendulum_urdf(length, 2.0, ""));
    for amplitude in [0.1_f64, 1.0, 2.5] {
        let (mut q, mut v) = (vec![amplitude], vec![0.0]);
        let mut samples = Vec::new();
        let gravity = Vector3::new(0.0, 0.0, -g);
        simulate(&model, gravity, (&mut q, &mut v), 1e-3, 12.0, |t, q, _| {
            samples.push((t, q[0]))
        });
        let crossings = upward_crossings(&samples);
        let periods: Vec<f64> = crossings.windows(2).map(|w| w[1] - w[0]).collect();
        let measured = periods.iter().sum::<f64>() / periods.len() as f64;
        let exact = 4.0 * (length / g).sqrt() * elliptic_k((amplitude / 2.0).sin());
        assert!(periods.len() >= 3, "{amplitude}: {periods:?}");
        assert!(
            (measured / exact - 1.0).abs() < 0.002,
            "amplitude {amplitude}: period {measured} s, closed form {exact} s"
        );
    }
}

#[test]
fn a_pendulums_energy_stays_put() {
    let (length, mass, g) = (0.8, 2.0, 9.81);
    let model = model(&pendulum_urdf(length, mass, ""));
    let inertia = mass * length * length + 1e-6;
    let energy = |q: f64, v: f64| 0.5 * inertia * v * v + mass * g * length * (1.0 - q.cos());
    let (mut q, mut v) = (vec![1.2], vec![0.0]);
    let start = energy(q[0], v[0]);
    let mut worst: f64 = 0.0;
    let gravity = Vector3::new(0.0, 0.0, -g);
    simulate(
        &model,
        gravity,
        (&mut q, &mut v),
        1.0 / 240.0,
        60.0,
        |_, q, v| {
            worst = worst.max((energy(q[0], v[0]) / start - 1.0).abs());
        },
    );
    // Semi-implicit Euler: bounded oscillation of O(h), no drift.
    assert!(worst < 0.02, "energy off by {worst}");
}

#[test]
fn a_free_spinning_arm_keeps_its_kinetic_energy() {
    // No gravity, no motors, inside the joint limits for the whole run:
    // ½ vᵀ B(q) v is conserved; a wrong Coriolis term would change it.
    let model = lwr4();
    let n = model.dof();
    let mut ws = Workspace::new(&model);
    let mut mass = DMatrix::zeros(n, n);
    let mut kinetic = |q: &[f64], v: &[f64]| {
        ws.forward(&model, &Isometry3::identity(), q).unwrap();
        ws.mass_matrix(&model, &mut mass).unwrap();
        let v = nalgebra::DVector::from_column_slice(v);
        0.5 * (v.transpose() * &mass * &v)[(0, 0)]
    };
    let mut q = vec![0.2, 0.5, -0.3, 1.0, 0.4, -0.6, 0.1];
    let mut v = vec![0.3, -0.2, 0.4, 0.25, -0.5, 0.3, 0.6];
    let start = kinetic(&q, &v);
    let mut samples = Vec::new();
    simulate(
        &model,
        Vector3::zeros(),
        (&mut q, &mut v),
        1e-3,
        1.0,
        |_, q, v| samples.push((q.to_vec(), v.to_vec())),
    );
    for (q, v) in samples.iter().step_by(50) {
        let inside = q
            .iter()
            .zip(&model.joints)
            .all(|(x, j)| j.limits.lower < *x && *x < j.limits.upper);
        assert!(inside, "left the joint limits: {q:?}");
        let e = kinetic(q, v);
        assert!(
            (e / start - 1.0).abs() < 0.005,
            "kinetic energy {e} vs {start}"
        );
    }
}

/// Steps the LWR4 under PD toward `reference(t)` for `duration` s at 240
/// Hz under `gravity`, calling `observe(t, q, effort, target)`.
fn track(
    gains: &Gains,
    gravity: Vector3<f64>,
    limits: Option<f64>,
    duration: f64,
    reference: impl Fn(f64) -> Vec<f64>,
    mut observe: impl FnMut(f64, &[f64], &[f64], &[f64]),
) {
    let mut model = lwr4();
    if let Some(limit) = limits {
        for j in &mut model.joints {
            j.limits.effort = limit;
        }
    }
    let n = model.dof();
    let h = 1.0 / 240.0;
    let mut engine = Articulated::new(&model);
    let (mut q, mut v, mut effort) = (reference(0.0), vec![0.0; n], vec![0.0; n]);
    let zeros = vec![0.0; n];
    for k in 1..=(duration / h).round() as usize {
        let t = k as f64 * h;
        let target = reference(t);
        let targets = Targets {
            q: &target,
            v: &zeros,
            velocity_only: false,
            feed_forward: None,
        };
        step(
            &mut engine,
            &model,
            &gravity,
            gains,
            targets,
            h,
            (&mut q, &mut v, &mut effort),
        );
        observe(t, &q, &effort, &target);
    }
}

#[test]
fn an_arm_under_pd_control_tracks_a_reference_and_settles() {
    let model = lwr4();
    let start = vec![0.0, 0.6, 0.0, -1.0, 0.0, 0.8, 0.0];
    let gains = Gains::critically_damped(&model, &start, 10.0).unwrap();
    // A 0.5 Hz, 0.3 rad sweep of every joint for 4 s, then hold.
    let reference = |t: f64| -> Vec<f64> {
        let sweep = 0.3 * (std::f64::consts::TAU * 0.5 * t.min(4.0)).sin();
        start.iter().map(|q| q + sweep).collect()
    };
    let mut worst_tracking: f64 = 0.0;
    let mut final_error: f64 = f64::INFINITY;
    let gravity = Vector3::new(0.0, 0.0, -9.81);
    track(&gains, gravity, None, 6.0, reference, |t, q, _, target| {
        let error = q
            .iter()
            .zip(target)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if (1.0..4.0).contains(&t) {
            worst_tracking = worst_tracking.max(error);
        }
        final_error = error;
    });
    // A critically damped 10 Hz loop lags a 0.5 Hz sweep by about
    // 2ζ·f/f_n = 0.1 rad of phase: 0.03 rad on 0.3 rad.
    assert!(worst_tracking < 0.06, "tracking error {worst_tracking} rad");
    assert!(
        final_error < 1e-3,
        "settled {final_error} rad from the target"
    );
}

#[test]
fn motor_torques_stay_within_their_limits() {
    // A 1.5 rad step of a 1.28 kg·m² pendulum in zero gravity with a
    // 2 N·m motor: saturated, it accelerates at exactly τ/I (q = τt²/2I);
    // it overshoots (bang-bang, its gains are for the unsaturated loop),
    // each swing past the target smaller than the one before.
    let (length, mass, limit) = (0.8, 2.0, 2.0);
    let mut model = model(&pendulum_urdf(length, mass, ""));
    model.joints[0].limits.effort = limit;
    let inertia = mass * length * length + 1e-6;
    let gains = Gains::critically_damped(&model, &[0.0], 10.0).unwrap();
    let mut engine = Articulated::new(&model);
    let (mut q, mut v, mut effort) = ([0.0], [0.0], [0.0]);
    let h = 1.0 / 240.0;
    let (target, zeros) = ([1.5], [0.0]);
    let mut swings = Vec::new();
    for k in 1..=(8.0 / h) as usize {
        let before = v[0];
        let targets = Targets {
            q: &target,
            v: &zeros,
            velocity_only: false,
            feed_forward: None,
        };
        step(
            &mut engine,
            &model,
            &Vector3::zeros(),
            &gains,
            targets,
            h,
            (&mut q, &mut v, &mut effort),
        );
        assert!(effort[0].abs() <= limit + 1e-12, "{effort:?}");
        if before * v[0] < 0.0 {
            swings.push((q[0] - 1.5).abs());
        }
        if k == 24 {
            // Semi-implicit Euler: q_k = τ/I h² k(k+1)/2.
            let t = k as f64 * h;
            let exact = limit / inertia * t * t / 2.0;
            assert_eq!(effort[0], limit);
            assert!((q[0] / exact - 1.0).abs() < 0.05, "{} vs {exact}", q[0]);
        }
    }
    assert!(swings.len() >= 3, "{swings:?}");
    assert!(swings.windows(2).all(|w| w[1] < w[0]), "{swings:?}");
}

#[test]
fn velocity_control_brings_a_joint_to_its_target_speed() {
    // Zero gravity, a 1.28 kg·m² pendulum, τ = Kd (v* − v): the speed
    // approaches v* as 1 − e^(−t Kd/I).
    let (length, mass) = (0.8, 2.0);
    let model = model(&pendulum_urdf(length, mass, ""));
    let inertia = mass * length * length + 1e-6;
    let gains = Gains::critically_damped(&model, &[0.0], 2.0).unwrap();
    let mut engine = Articulated::new(&model);
    let (mut q, mut v, mut effort) = ([0.0], [0.0], [0.0]);
    let h = 1e-3;
    let (position, speed) = ([3.0], [0.7]);
    let steps = 500;
    for _ in 0..steps {
        let targets = Targets {
            q: &position,
            v: &speed,
            velocity_only: true,
            feed_forward: None,
        };
        step(
            &mut engine,
            &model,
            &Vector3::zeros(),
            &gains,
            targets,
            h,
            (&mut q, &mut v, &mut effort),
        );
    }
    let t = steps as f64 * h;
    let exact = 0.7 * (1.0 - (-t * gains.kd[0] / inertia).exp());
    assert!((v[0] - exact).abs() < 0.01 * 0.7, "{} vs {exact}", v[0]);
    assert!(v[0] > 0.6, "{}", v[0]);
}

#[test]
fn friction_brakes_a_sliding_link_at_mu_times_the_normal_force() {
    // A 2 kg slider on a prismatic joint along x, pressed 1 mm into a
    // surface (k = 50 kN/m: N = 50 N), sliding at 1 m/s with μ = 0.5:
    // Coulomb friction brakes it at μN/m = 12.5 m/s², to a stop after
    // v²/2a = 0.04 m, where it stays.
    let urdf = r#"<robot name="slider">
  <link name="base"/>
  <joint name="x" type="prismatic"><parent link="base"/><child link="block"/>
    <axis xyz="1 0 0"/><limit lower="-10" upper="10" effort="1000" velocity="10"/></joint>
  <link name="block"><inertial><mass value="2"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"#;
    let model = model(urdf);
    let contact = super::Contact {
        normal_row: vec![0.0],
        tangent_rows: [vec![1.0], vec![0.0]],
        depth: 1e-3,
        tangent_offset: [0.0; 2],
        stiffness: 5e4,
        damping: 1e3,
        friction: 0.5,
    };
    let mut engine = Articulated::new(&model);
    let (mut q, mut v, mut effort) = ([0.0], [1.0], [0.0]);
    let h = 1e-4;
    let zeros = [0.0];
    let mut stopped_at = None;
    for k in 1..=3000 {
        let state = JointState {
            q: &mut q,
            v: &mut v,
            effort: &mut effort,
            base: None,
        };
        let targets = Targets {
            q: &zeros,
            v: &zeros,
            velocity_only: true,
            feed_forward: None,
        };
        engine
            .step(
                &model,
                &Isometry3::identity(),
                &Vector3::zeros(),
                &passive(1),
                targets,
                std::slice::from_ref(&contact),
                h,
                state,
            )
            .unwrap();
        // Below μN/c = 0.025 m/s the regularised friction turns viscous:
        // time the Coulomb phase down to 0.05 m/s, (1 − 0.05)/12.5 s.
        if stopped_at.is_none() && v[0] < 0.05 {
            stopped_at = Some(k as f64 * h);
        }
    }
    let t = stopped_at.expect("it slows down");
    assert!(
        (t / 0.076 - 1.0).abs() < 0.02,
        "reached 0.05 m/s after {t} s, Coulomb says 0.076 s"
    );
    assert!(
        (q[0] / 0.04 - 1.0).abs() < 0.02,
        "slid {} m, Coulomb says 0.04 m",
        q[0]
    );
    assert!(v[0].abs() < 1e-6, "it stays: {} m/s", v[0]);
}

/// A pendulum driven along q*(t) = 0.5 sin 2t by soft PD gains: with the
/// hand-derived inverse dynamics τ = m l² q̈* + m g l sin q* as feed-forward
/// it tracks within a fraction of a milliradian; with gravity compensation
/// only, the same gains lag by tens of milliradians.
#[test]
fn a_feed_forward_of_the_inverse_dynamics_lets_soft_gains_track_a_trajectory() {
    let (l, m, g) = (0.8, 1.0, 9.81);
    let model = model(&pendulum_urdf(l, m, ""));
    let gravity = Vector3::new(0.0, 0.0, -g);
    let gains = Gains {
        kp: vec![20.0],
        kd: vec![2.0],
        gravity_compensation: true,
    };
    let h = 0.001;
    let worst_error = |with_feed_forward: bool| {
        let mut engine = Articulated::new(&model);
        let (mut q, mut v, mut effort) = ([0.0], [1.0], [0.0]);
        let mut worst = 0.0_f64;
        for k in 1..=3000 {
            // The reference at the end of the step (the motor terms are
            // taken there).
            let t = k as f64 * h;
            let (qd, vd, ad) = (
                0.5 * (2.0 * t).sin(),
                (2.0 * t).cos(),
                -2.0 * (2.0 * t).sin(),
            );
            let tau = [m * l * l * ad + m * g * l * qd.sin()];
            let targets = Targets {
                q: &[qd],
                v: &[vd],
                velocity_only: false,
                feed_forward: with_feed_forward.then_some(&tau[..]),
            };
            step(
                &mut engine,
                &model,
                &gravity,
                &gains,
                targets,
                h,
                (&mut q, &mut v, &mut effort),
            );
            worst = worst.max((q[0] - qd).abs());
        }
        worst
    };
    let (with, without) = (worst_error(true), worst_error(false));
    assert!(with < 5e-4, "with the feed-forward: {with} rad");
    assert!(without > 2e-2, "gravity compensation only: {without} rad");
}
