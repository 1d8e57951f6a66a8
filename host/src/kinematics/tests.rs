//! Kinematics and dynamics checked against independent references: the
//! textbook closed forms of a planar two-link arm (Spong, Hutchinson &
//! Vidyasagar, "Robot Modeling and Control", §7.4), and finite differences
//! of forward kinematics and energies on a branching 3D tree with offset,
//! tilted joints and a prismatic joint, and on a floating-base tree with
//! planar, spherical and screw joints.

use nalgebra::{DMatrix, Isometry3, Matrix3xX, Matrix6xX, UnitQuaternion, Vector3};

use super::Workspace;
use crate::scene::urdf::{JointOverride, ModelOptions};
use crate::scene::{PackagePath, RobotModel};

fn model(urdf: &str) -> RobotModel {
    model_with(urdf, &ModelOptions::default())
}

fn model_with(urdf: &str, options: &ModelOptions) -> RobotModel {
    static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("gantry-kin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(format!("{n}.urdf"));
    std::fs::write(&file, urdf).unwrap();
    RobotModel::load(&file, &PackagePath::default(), options).unwrap()
}

// Planar arm in the x-z plane: joints about -y, so a positive angle lifts
// +x toward +z; gravity along -z.
const L1: f64 = 0.7;
const L2: f64 = 0.45;
const LC1: f64 = 0.3;
const LC2: f64 = 0.2;
const M1: f64 = 2.5;
const M2: f64 = 1.3;
const I1: f64 = 0.08;
const I2: f64 = 0.03;
const G: f64 = 9.81;

fn planar_two_link() -> RobotModel {
    model(&format!(
        r#"<robot name="planar2">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 -1 0"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <link name="l1"><inertial><origin xyz="{LC1} 0 0"/><mass value="{M1}"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="{I1}" iyz="0" izz="0.085"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="{L1} 0 0"/><axis xyz="0 -1 0"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <link name="l2"><inertial><origin xyz="{LC2} 0 0"/><mass value="{M2}"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="{I2}" iyz="0" izz="0.032"/></inertial></link>
  <joint name="tip" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="{L2} 0 0"/></joint>
  <link name="tip"/>
</robot>"#
    ))
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn planar_arm_matches_its_closed_forms() {
    let m = planar_two_link();
    let mut ws = Workspace::new(&m);
    let tip = m.body_index("tip").unwrap();
    let mut j = Matrix6xX::zeros(2);
    let mut b = DMatrix::zeros(2, 2);
    let mut tau = [0.0; 2];
    let gravity = Vector3::new(0.0, 0.0, -G);
    for &(q1, q2, qd1, qd2, qdd1, qdd2) in &[
        (0.3, -0.7, 0.5, -1.1, 0.9, 0.4),
        (-1.2, 2.1, -0.8, 0.3, -0.2, 1.5),
        (2.5, 0.1, 1.7, 2.2, 0.0, -0.6),
    ] {
        ws.forward(&m, &Isometry3::identity(), &[q1, q2]).unwrap();
        let (c1, s1, c12, s12) = (q1.cos(), q1.sin(), (q1 + q2).cos(), (q1 + q2).sin());
        // Forward kinematics of the tip.
        let p = ws.frames[tip].translation.vector;
        assert!(
            close(p.x, L1 * c1 + L2 * c12, 1e-12) && close(p.z, L1 * s1 + L2 * s12, 1e-12),
            "{p}"
        );
        assert!(p.y.abs() < 1e-15);
        // Its Jacobian.
        ws.frame_jacobian(&m, tip, &mut j).unwrap();
        let expected = [
            [-L1 * s1 - L2 * s12, -L2 * s12],
            [0.0, 0.0],
            [L1 * c1 + L2 * c12, L2 * c12],
            [0.0, 0.0],
            [-1.0, -1.0],
            [0.0, 0.0],
        ];
        for (r, row) in expected.iter().enumerate() {
            for (c, value) in row.iter().enumerate() {
                assert!(
                    close(j[(r, c)], *value, 1e-12),
                    "J[{r},{c}] = {} vs {value}",
                    j[(r, c)]
                );
            }
        }
        // Mass matrix D(q), eq. (7.87)-(7.88) of Spong et al.
        ws.mass_matrix(&m, &mut b).unwrap();
        let d11 = M1 * LC1 * LC1 + M2 * (L1 * L1 + LC2 * LC2 + 2.0 * L1 * LC2 * q2.cos()) + I1 + I2;
        let d12 = M2 * (LC2 * LC2 + L1 * LC2 * q2.cos()) + I2;
        let d22 = M2 * LC2 * LC2 + I2;
        for (got, want) in [
            (b[(0, 0)], d11),
            (b[(0, 1)], d12),
            (b[(1, 0)], d12),
            (b[(1, 1)], d22),
        ] {
            assert!(close(got, want, 1e-12), "B: {got} vs {want}");
        }
        // Inverse dynamics, eq. (7.93): D q̈ + C q̇ + g.
        let h = -M2 * L1 * LC2 * q2.sin();
        let g1 = (M1 * LC1 + M2 * L1) * G * c1 + M2 * LC2 * G * c12;
        let g2 = M2 * LC2 * G * c12;
        let tau1 = d11 * qdd1 + d12 * qdd2 + h * qd2 * qd2 + 2.0 * h * qd1 * qd2 + g1;
        let tau2 = d12 * qdd1 + d22 * qdd2 - h * qd1 * qd1 + g2;
        ws.inverse_dynamics(&m, &[qd1, qd2], &[qdd1, qdd2], &gravity, &mut tau)
            .unwrap();
        assert!(
            close(tau[0], tau1, 1e-12) && close(tau[1], tau2, 1e-12),
            "{tau:?} vs [{tau1}, {tau2}]"
        );
        // Centre of mass.
        let (mass, com) = ws.center_of_mass(&m);
        let x = (M1 * LC1 * c1 + M2 * (L1 * c1 + LC2 * c12)) / (M1 + M2);
        assert!(close(mass, M1 + M2, 1e-15) && close(com.x, x, 1e-12));
    }
}

/// A branching tree: tilted revolute axes, offsets with rotations, a
/// prismatic joint, a fixed joint, and a second branch.
fn branching_tree() -> RobotModel {
    model(
        r#"<robot name="tree">
  <link name="base"><inertial><mass value="3"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="a" type="revolute"><parent link="base"/><child link="la"/>
    <origin xyz="0.1 0.0 0.3" rpy="0.2 -0.1 0.4"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <link name="la"><inertial><origin xyz="0.05 0.02 0.1" rpy="0.3 0.1 -0.2"/><mass value="1.7"/>
    <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0015" izz="0.025"/></inertial></link>
  <joint name="b" type="continuous"><parent link="la"/><child link="lb"/>
    <origin xyz="0.0 0.1 0.25" rpy="-0.5 0.3 0.0"/><axis xyz="0.3 1 -0.2"/></joint>
  <link name="lb"><inertial><origin xyz="0.12 -0.03 0.04"/><mass value="1.1"/>
    <inertia ixx="0.011" ixy="-0.001" ixz="0.0005" iyy="0.014" iyz="0.0" izz="0.009"/></inertial></link>
  <joint name="c" type="prismatic"><parent link="lb"/><child link="lc"/>
    <origin xyz="0.3 0 0" rpy="0 0.4 0"/><axis xyz="1 0.5 0"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
  <link name="lc"><inertial><origin xyz="0.02 0.01 -0.05"/><mass value="0.6"/>
    <inertia ixx="0.003" ixy="0" ixz="0.0002" iyy="0.004" iyz="0" izz="0.002"/></inertial></link>
  <joint name="d" type="revolute"><parent link="lc"/><child link="ld"/>
    <origin xyz="0.1 0.05 0" rpy="1.2 0 0.3"/><axis xyz="-1 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <link name="ld"><inertial><origin xyz="0.04 0 0.02"/><mass value="0.4"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0012" iyz="0" izz="0.0008"/></inertial></link>
  <joint name="tool" type="fixed"><parent link="ld"/><child link="tool"/><origin xyz="0.08 0.01 0.02" rpy="0.1 0.2 0.3"/></joint>
  <link name="tool"><inertial><mass value="0.2"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial></link>
  <joint name="e" type="revolute"><parent link="la"/><child link="le"/>
    <origin xyz="-0.1 0 0.2" rpy="0 0 1.0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <link name="le"><inertial><origin xyz="0 0.1 0"/><mass value="0.9"/>
    <inertia ixx="0.006" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.006"/></inertial></link>
</robot>"#,
    )
}

/// A floating-base tree with every multi-DOF joint: a free base (a
/// floating joint from an empty `world` link), a planar joint, a spherical
/// joint, and a revolute joint the options turn into a screw.
fn free_tree() -> RobotModel {
    let options = ModelOptions {
        joint_types: [("s".to_owned(), JointOverride::Screw { pitch: 0.05 })].into(),
        ..ModelOptions::default()
    };
    model_with(
        r#"<robot name="free">
  <link name="world"/>
  <joint name="root" type="floating"><parent link="world"/><child link="body"/></joint>
  <link name="body"><inertial><origin xyz="0.02 -0.01 0.05"/><mass value="4"/>
    <inertia ixx="0.12" ixy="0.01" ixz="0" iyy="0.1" iyz="-0.005" izz="0.08"/></inertial></link>
  <joint name="p" type="planar"><parent link="body"/><child link="lp"/>
    <origin xyz="0.1 0.0 0.2" rpy="0.3 0.1 -0.2"/><axis xyz="0.2 0.1 1"/></joint>
  <link name="lp"><inertial><origin xyz="0.03 0.02 0.01"/><mass value="0.8"/>
    <inertia ixx="0.004" ixy="0" ixz="0.0003" iyy="0.005" iyz="0" izz="0.003"/></inertial></link>
  <joint name="ball" type="spherical"><parent link="lp"/><child link="lb"/>
    <origin xyz="0.0 0.15 0.05" rpy="-0.4 0.2 0.6"/></joint>
  <link name="lb"><inertial><origin xyz="0.1 0 -0.02" rpy="0.2 0 0.1"/><mass value="1.2"/>
    <inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.012" iyz="0.0005" izz="0.008"/></inertial></link>
  <joint name="s" type="revolute"><parent link="lb"/><child link="ls"/>
    <origin xyz="0.2 0 0" rpy="0 0.5 0"/><axis xyz="0.6 0 0.8"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <link name="ls"><inertial><origin xyz="0.05 0.01 0.02"/><mass value="0.5"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.0015"/></inertial></link>
  <joint name="tool" type="fixed"><parent link="ls"/><child link="tool"/><origin xyz="0.06 0 0.03"/></joint>
  <link name="tool"/>
</robot>"#,
        &options,
    )
}

/// A model, a state (base pose, joint positions, velocity and acceleration
/// vectors over the velocity variables) to test it at.
struct Case {
    m: RobotModel,
    base: Isometry3<f64>,
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
}

/// Deterministic values in [-1.5, 1.5) for test vectors.
fn values(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = crate::rng::SplitMix64::new(seed);
    (0..n).map(|_| rng.range(-1.5, 1.5)).collect()
}

fn cases() -> Vec<Case> {
    [branching_tree(), free_tree()]
        .into_iter()
        .map(|m| Case {
            base: Isometry3::new(Vector3::new(0.3, -0.2, 0.5), Vector3::new(0.1, 0.2, -0.3)),
            q: values(m.dof(), 1),
            v: values(m.nv(), 2),
            a: values(m.nv(), 3),
            m,
        })
        .collect()
}

const H: f64 = 1e-6;

impl Case {
    /// The state moved by `h` along the velocity vector `v`: joints by
    /// h·v, a floating base by the twist h·v (world axes).
    fn advance(&self, v: &[f64], h: f64) -> (Isometry3<f64>, Vec<f64>) {
        let nb = self.m.base_dof();
        let mut base = self.base;
        if nb == 6 {
            base.translation.vector += Vector3::new(v[0], v[1], v[2]) * h;
            base.rotation = UnitQuaternion::from_scaled_axis(Vector3::new(v[3], v[4], v[5]) * h)
                * base.rotation;
        }
        let q = self
            .q
            .iter()
            .zip(&v[nb..])
            .map(|(q, v)| q + h * v)
            .collect();
        (base, q)
    }

    /// A workspace after `forward` at the state moved by `h` along `v`.
    fn workspace(&self, v: &[f64], h: f64) -> Workspace {
        let (base, q) = self.advance(v, h);
        let mut ws = Workspace::new(&self.m);
        ws.forward(&self.m, &base, &q).unwrap();
        ws
    }

    /// Twist (linear, angular) of `body` moving along `v`, by central
    /// differences of its pose.
    fn fd_twist(&self, body: usize, v: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
        let plus = self.workspace(v, H).pose(body);
        let minus = self.workspace(v, -H).pose(body);
        let linear = (plus.translation.vector - minus.translation.vector) / (2.0 * H);
        let angular = (plus.rotation * minus.rotation.inverse()).scaled_axis() / (2.0 * H);
        (linear, angular)
    }

    fn unit(&self, k: usize) -> Vec<f64> {
        (0..self.m.nv())
            .map(|i| f64::from(u8::from(i == k)))
            .collect()
    }

    fn mass_matrix(&self, v: &[f64], h: f64) -> DMatrix<f64> {
        let mut ws = self.workspace(v, h);
        let n = self.m.nv();
        let mut b = DMatrix::zeros(n, n);
        ws.mass_matrix(&self.m, &mut b).unwrap();
        b
    }

    /// Twice the kinetic energy at velocity `v`, from finite differences of
    /// every body's pose (independent of the Jacobian code).
    fn twice_kinetic_energy(&self, v: &[f64]) -> f64 {
        let ws = self.workspace(v, 0.0);
        let mut total = 0.0;
        for (i, body) in self.m.bodies.iter().enumerate() {
            let com = |h| self.workspace(v, h).frames[i] * nalgebra::Point3::from(body.com);
            let velocity = (com(H) - com(-H)) / (2.0 * H);
            let (_, w) = self.fd_twist(i, v);
            let r = ws.frames[i].rotation;
            let inertia = r.matrix() * body.inertia * r.matrix().transpose();
            total += body.mass * velocity.norm_squared() + w.dot(&(inertia * w));
        }
        total
    }

    fn potential(&self, v: &[f64], h: f64, gravity: &Vector3<f64>) -> f64 {
        let (mass, com) = self.workspace(v, h).center_of_mass(&self.m);
        -mass * gravity.dot(&com)
    }
}

#[test]
fn multi_dof_joints_become_single_axis_stages() {
    let m = free_tree();
    assert!(m.floating_base);
    assert_eq!(m.root_link, "body");
    let names: Vec<&str> = m.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        ["p_tx", "p_ty", "p_rz", "ball_rx", "ball_ry", "ball_rz", "s"]
    );
    assert_eq!(m.nv(), 13);
    assert_eq!(m.velocity_names()[..2], ["base_vx", "base_vy"]);
    let lb = m.body_index("lb").unwrap();
    assert_eq!(m.link_parent(lb), m.body_index("lp"));
    assert!(m.bodies[m.bodies[lb].parent.unwrap()].intermediate);
}

#[test]
fn screw_and_planar_joints_move_as_defined() {
    let m = free_tree();
    let mut ws = Workspace::new(&m);
    let identity = Isometry3::identity();
    let ls = m.body_index("ls").unwrap();
    let lp = m.body_index("lp").unwrap();
    ws.forward(&m, &identity, &[0.0; 7]).unwrap();
    let (p0, s0) = (ws.pose(lp), ws.pose(ls));
    // A screw turn of 2 rad advances 0.05 m/rad · 2 rad along its axis.
    let mut q = [0.0; 7];
    q[6] = 2.0;
    ws.forward(&m, &identity, &q).unwrap();
    let s1 = ws.pose(ls);
    let axis = s0.rotation * Vector3::new(0.6, 0.0, 0.8);
    assert!((s1.translation.vector - s0.translation.vector - axis * 0.1).norm() < 1e-12);
    assert!((s1.rotation.angle_to(&s0.rotation) - 2.0).abs() < 1e-12);
    // Planar translations stay in the plane normal to the joint axis.
    q = [0.3, -0.2, 0.7, 0.0, 0.0, 0.0, 0.0];
    ws.forward(&m, &identity, &q).unwrap();
    let p1 = ws.pose(lp);
    let normal = p0.rotation * Vector3::new(0.2, 0.1, 1.0).normalize();
    let moved = p1.translation.vector - p0.translation.vector;
    assert!(moved.dot(&normal).abs() < 1e-12);
    assert!((moved.norm() - 0.3_f64.hypot(0.2)).abs() < 1e-12);
    assert!(((p0.rotation.inverse() * p1.rotation).angle() - 0.7).abs() < 1e-12);
}

#[test]
fn jacobians_match_finite_differences_of_forward_kinematics() {
    for c in cases() {
        let ws = c.workspace(&c.v, 0.0);
        let mut j = Matrix6xX::zeros(c.m.nv());
        for body in 0..c.m.bodies.len() {
            ws.frame_jacobian(&c.m, body, &mut j).unwrap();
            for k in 0..c.m.nv() {
                let (v, w) = c.fd_twist(body, &c.unit(k));
                for r in 0..3 {
                    let name = &c.m.bodies[body].name;
                    assert!(close(j[(r, k)], v[r], 1e-7), "{name}: J[{r},{k}]");
                    assert!(close(j[(r + 3, k)], w[r], 1e-7), "{name}: J[{},{k}]", r + 3);
                }
            }
        }
    }
}

#[test]
fn jacobian_derivative_matches_finite_differences_of_the_jacobian() {
    for c in cases() {
        let tool = c.m.body_index("tool").unwrap();
        let offset = nalgebra::Point3::new(0.05, -0.02, 0.03);
        let n = c.m.nv();
        let jacobian_at = |h| {
            let ws = c.workspace(&c.v, h);
            let mut j = Matrix6xX::zeros(n);
            let point = ws.frames[tool] * offset;
            ws.point_jacobian(&c.m, tool, &point.coords, &mut j)
                .unwrap();
            j
        };
        let fd = (jacobian_at(H) - jacobian_at(-H)) / (2.0 * H);
        let mut ws = c.workspace(&c.v, 0.0);
        ws.forward_velocity(&c.m, &c.v).unwrap();
        let mut jd = Matrix6xX::zeros(n);
        let point = ws.frames[tool] * offset;
        ws.point_jacobian_derivative(&c.m, tool, &point.coords, &mut jd)
            .unwrap();
        for (a, b) in jd.iter().zip(fd.iter()) {
            assert!(
                close(*a, *b, 1e-6),
                "{}: J̇ {a} vs {b}\n{jd}\n{fd}",
                c.m.name
            );
        }
    }
}

#[test]
fn body_velocities_match_finite_differences_of_the_poses() {
    for c in cases() {
        let mut ws = c.workspace(&c.v, 0.0);
        ws.forward_velocity(&c.m, &c.v).unwrap();
        for body in 0..c.m.bodies.len() {
            let (v, w) = c.fd_twist(body, &c.v);
            assert!(
                (ws.linear[body] - v).amax() < 1e-7,
                "{}",
                c.m.bodies[body].name
            );
            assert!(
                (ws.angular[body] - w).amax() < 1e-7,
                "{}",
                c.m.bodies[body].name
            );
        }
    }
}

#[test]
fn com_jacobian_matches_finite_differences_of_the_com() {
    for c in cases() {
        let ws = c.workspace(&c.v, 0.0);
        let mut jc = Matrix3xX::zeros(c.m.nv());
        ws.com_jacobian(&c.m, &mut jc).unwrap();
        for k in 0..c.m.nv() {
            let e = c.unit(k);
            let com = |h| c.workspace(&e, h).center_of_mass(&c.m).1;
            let fd = (com(H) - com(-H)) / (2.0 * H);
            for r in 0..3 {
                assert!(
                    close(jc[(r, k)], fd[r], 1e-7),
                    "{}: Jc[{r},{k}] {} vs {}",
                    c.m.name,
                    jc[(r, k)],
                    fd[r]
                );
            }
        }
    }
}

#[test]
fn mass_matrix_matches_the_kinetic_energy() {
    for c in cases() {
        let n = c.m.nv();
        let b = c.mass_matrix(&c.v, 0.0);
        assert!((&b - b.transpose()).amax() < 1e-15);
        // vᵀ B v = 2T for single variables (the diagonal), pairs (by
        // polarisation, every off-diagonal entry) and a general velocity.
        for k in 0..n {
            let name = &c.m.name;
            let diagonal = c.twice_kinetic_energy(&c.unit(k));
            assert!(close(b[(k, k)], diagonal, 1e-7), "{name}: B[{k},{k}]");
            for l in 0..k {
                let pair: Vec<f64> = (0..n)
                    .map(|i| f64::from(u8::from(i == k || i == l)))
                    .collect();
                let off = (c.twice_kinetic_energy(&pair) - b[(k, k)] - b[(l, l)]) / 2.0;
                assert!(
                    close(b[(k, l)], off, 1e-7),
                    "{name}: B[{k},{l}] {} vs {off}",
                    b[(k, l)]
                );
            }
        }
        let v = nalgebra::DVector::from_column_slice(&c.v);
        assert!(close(v.dot(&(&b * &v)), c.twice_kinetic_energy(&c.v), 1e-7));
    }
}

#[test]
fn inverse_dynamics_matches_lagrange_equations() {
    // Lagrange's equations in generalised coordinates: the fixed-base tree.
    let c = cases().remove(0);
    let gravity = Vector3::new(0.0, 0.0, -9.81);
    let qd = nalgebra::DVector::from_column_slice(&c.v);
    let qdd = nalgebra::DVector::from_column_slice(&c.a);
    // τ = B q̈ + Ḃ q̇ − ½ ∂(q̇ᵀ B q̇)/∂q + ∂V/∂q.
    let b = c.mass_matrix(&c.v, 0.0);
    let b_dot = (c.mass_matrix(&c.v, H) - c.mass_matrix(&c.v, -H)) / (2.0 * H);
    let mut expected = &b * &qdd + &b_dot * &qd;
    for k in 0..c.m.nv() {
        let e = c.unit(k);
        let (plus, minus) = (c.mass_matrix(&e, H), c.mass_matrix(&e, -H));
        let d_energy = (qd.dot(&(&plus * &qd)) - qd.dot(&(&minus * &qd))) / (2.0 * H);
        let d_potential =
            (c.potential(&e, H, &gravity) - c.potential(&e, -H, &gravity)) / (2.0 * H);
        expected[k] += -0.5 * d_energy + d_potential;
    }
    let mut ws = c.workspace(&c.v, 0.0);
    let mut tau = vec![0.0; c.m.nv()];
    ws.inverse_dynamics(&c.m, &c.v, &c.a, &gravity, &mut tau)
        .unwrap();
    for k in 0..c.m.nv() {
        assert!(
            close(tau[k], expected[k], 1e-6),
            "τ[{k}] {} vs {}",
            tau[k],
            expected[k]
        );
    }
}

#[test]
fn inverse_dynamics_of_a_free_body_matches_the_power_balance() {
    // With quasi-velocities (the base's angular velocity) Lagrange's form
    // does not apply, but power does: τ·v = d(T + V)/dt along any motion,
    // and τ = B a + n(v) is affine in a.
    let c = cases().remove(1);
    let gravity = Vector3::new(0.0, 0.0, -9.81);
    let energy = |h: f64| {
        let v: Vec<f64> = c.v.iter().zip(&c.a).map(|(v, a)| v + h * a).collect();
        let (base, q) = c.advance(&c.v, h);
        let shifted = Case {
            m: c.m.clone(),
            base,
            q,
            v: v.clone(),
            a: c.a.clone(),
        };
        // ½ vᵀ B v: B is checked against finite-difference energies above.
        let v = nalgebra::DVector::from_column_slice(&v);
        0.5 * v.dot(&(shifted.mass_matrix(&c.v, 0.0) * &v)) + shifted.potential(&c.v, 0.0, &gravity)
    };
    let power = (energy(1e-4) - energy(-1e-4)) / 2e-4;
    let mut ws = c.workspace(&c.v, 0.0);
    let mut tau = vec![0.0; c.m.nv()];
    ws.inverse_dynamics(&c.m, &c.v, &c.a, &gravity, &mut tau)
        .unwrap();
    let work: f64 = tau.iter().zip(&c.v).map(|(t, v)| t * v).sum();
    assert!(close(work, power, 1e-6), "τ·v {work} vs dE/dt {power}");
    // The a-dependent part is B a.
    let mut tau0 = vec![0.0; c.m.nv()];
    ws.inverse_dynamics(&c.m, &c.v, &vec![0.0; c.m.nv()], &gravity, &mut tau0)
        .unwrap();
    let ba = c.mass_matrix(&c.v, 0.0) * nalgebra::DVector::from_column_slice(&c.a);
    for k in 0..c.m.nv() {
        assert!(close(tau[k] - tau0[k], ba[k], 1e-9), "(B a)[{k}]");
    }
}

#[test]
fn wrong_sizes_are_refused_with_what_was_needed() {
    let m = branching_tree();
    let mut ws = Workspace::new(&m);
    let base = Isometry3::identity();
    let e = ws.forward(&m, &base, &[0.0; 3]).unwrap_err();
    assert_eq!(e.to_string(), "q: 3 values given, 5 needed");
    ws.forward(&m, &base, &[0.0; 5]).unwrap();
    let mut small = Matrix6xX::zeros(4);
    assert!(ws.frame_jacobian(&m, 1, &mut small).is_err());
    assert!(ws.frame_jacobian(&m, 99, &mut Matrix6xX::zeros(5)).is_err());
}

fn lwr4() -> RobotModel {
    RobotModel::from_file(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/robots/lwr4.urdf"
    )))
    .unwrap()
}

#[test]
fn lwr4_matches_hand_computed_height_mass_and_holding_torque() {
    let m = lwr4();
    assert_eq!(m.dof(), 7);
    let mut ws = Workspace::new(&m);
    ws.forward(&m, &Isometry3::identity(), &[0.0; 7]).unwrap();
    // Straight up: 0.1105 + 0.2 + 0.2 + 0.2 + 0.195 + 0.195 + 0.078 + 0.03.
    let tool = ws.frames[m.body_index("tool").unwrap()].translation.vector;
    assert!(
        tool.xy().norm() < 1e-15 && close(tool.z, 1.2085, 1e-14),
        "{tool}"
    );
    let (mass, _) = ws.center_of_mass(&m);
    assert!(close(mass, 16.4, 1e-14));
    // a2 at 90°: the arm lies along -x from the shoulder. The shoulder must
    // hold g Σ mᵢ dᵢ, dᵢ = distance of link i's centre of mass from it.
    let q = [0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0];
    ws.forward(&m, &Isometry3::identity(), &q).unwrap();
    let mut tau = [0.0; 7];
    ws.inverse_dynamics(
        &m,
        &[0.0; 7],
        &[0.0; 7],
        &Vector3::new(0.0, 0.0, -9.81),
        &mut tau,
    )
    .unwrap();
    let moment = 2.7 * 0.1 + 2.7 * 0.3 + 2.7 * 0.5 + 1.7 * 0.695 + 1.6 * 0.81 + 0.3 * 0.883;
    assert!(
        close(tau[1], -9.81 * moment, 1e-12),
        "{} vs {}",
        tau[1],
        -9.81 * moment
    );
    // Joints whose axes are vertical carry no gravity load.
    assert!(tau[0].abs() < 1e-12);
}

mod ik {
    use super::super::ik::{IkGoal, IkOptions, IkStatus, IkTask};
    use super::*;

    fn tool_pose(m: &RobotModel, q: &[f64]) -> Isometry3<f64> {
        let mut ws = Workspace::new(m);
        ws.forward(m, &Isometry3::identity(), q).unwrap();
        ws.pose(m.body_index("tool").unwrap())
    }

    #[test]
    fn reaches_a_pose_that_forward_kinematics_confirms() {
        let m = lwr4();
        let tool = m.body_index("tool").unwrap();
        let q_true = [0.4, -0.8, 0.3, 1.2, -0.5, 0.7, 0.2];
        let target = tool_pose(&m, &q_true);
        let task = IkTask {
            body: tool,
            point: Vector3::zeros(),
            goal: IkGoal::Pose(target),
        };
        let options = IkOptions {
            restarts: 5,
            seed: 3,
            ..IkOptions::default()
        };
        let mut ws = Workspace::new(&m);
        let s = ws
            .inverse_kinematics(&m, &Isometry3::identity(), &[task], &[0.1; 7], &options)
            .unwrap();
        assert_eq!(s.status, IkStatus::Converged, "{s:?}");
        let reached = tool_pose(&m, &s.q);
        assert!((reached.translation.vector - target.translation.vector).norm() < 1e-6);
        assert!(reached.rotation.angle_to(&target.rotation) < 1e-6);
        for (q, j) in s.q.iter().zip(&m.joints) {
            assert!(j.limits.lower <= *q && *q <= j.limits.upper);
        }
    }

    #[test]
    fn an_unreachable_goal_is_reported_not_converged() {
        let m = lwr4();
        let tool = m.body_index("tool").unwrap();
        let far = IkTask {
            body: tool,
            point: Vector3::zeros(),
            goal: IkGoal::Position(Vector3::new(3.0, 0.0, 0.5)),
        };
        let mut ws = Workspace::new(&m);
        let s = ws
            .inverse_kinematics(
                &m,
                &Isometry3::identity(),
                &[far],
                &[0.0; 7],
                &IkOptions::default(),
            )
            .unwrap();
        assert_ne!(s.status, IkStatus::Converged);
        // The arm reaches 1.2085 m from the shoulder at best: the error is at
        // least the rest of the way.
        let shoulder = Vector3::new(0.0, 0.0, 0.3105);
        let gap = (Vector3::new(3.0, 0.0, 0.5) - shoulder).norm() - (1.2085 - 0.3105);
        assert!(s.error >= gap - 1e-6, "{} vs {gap}", s.error);
    }

    #[test]
    fn a_lower_task_that_cannot_be_met_leaves_the_higher_one_met() {
        let m = lwr4();
        let tool = m.body_index("tool").unwrap();
        let elbow = m.body_index("link4").unwrap();
        let target = tool_pose(&m, &[0.2, 0.6, 0.0, -1.0, 0.0, 0.5, 0.0])
            .translation
            .vector;
        let primary = IkTask {
            body: tool,
            point: Vector3::zeros(),
            goal: IkGoal::Position(target),
        };
        // An elbow goal that cannot be met together with the primary one.
        let secondary = IkTask {
            body: elbow,
            point: Vector3::zeros(),
            goal: IkGoal::Position(Vector3::new(-0.5, 0.5, 0.2)),
        };
        let options = IkOptions {
            max_iterations: 500,
            ..IkOptions::default()
        };
        let mut ws = Workspace::new(&m);
        let s = ws
            .inverse_kinematics(
                &m,
                &Isometry3::identity(),
                &[primary, secondary],
                &[0.1; 7],
                &options,
            )
            .unwrap();
        let primary_error = (tool_pose(&m, &s.q).translation.vector - target).norm();
        assert!(primary_error < 1e-6, "{primary_error} {s:?}");
        assert_ne!(
            s.status,
            IkStatus::Converged,
            "the elbow goal is out of reach"
        );
    }

    #[test]
    fn restarts_are_reproducible_from_the_seed() {
        let m = lwr4();
        let tool = m.body_index("tool").unwrap();
        let target = tool_pose(&m, &[-1.0, 1.0, 0.5, -1.5, 0.5, -0.5, 1.0]);
        let task = IkTask {
            body: tool,
            point: Vector3::zeros(),
            goal: IkGoal::Pose(target),
        };
        let options = IkOptions {
            max_iterations: 30,
            restarts: 4,
            seed: 11,
            ..IkOptions::default()
        };
        let mut ws = Workspace::new(&m);
        let a = ws
            .inverse_kinematics(
                &m,
                &Isometry3::identity(),
                std::slice::from_ref(&task),
                &[0.0; 7],
                &options,
            )
            .unwrap();
        let b = ws
            .inverse_kinematics(&m, &Isometry3::identity(), &[task], &[0.0; 7], &options)
            .unwrap();
        assert_eq!(a, b);
    }
}

/// The NAO-sized humanoid of `scenes/robots`, with a floating base.
fn humanoid() -> RobotModel {
    let file = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/robots/nao_like.urdf"
    ));
    let options = ModelOptions {
        floating_base: true,
        ..ModelOptions::default()
    };
    RobotModel::load(file, &PackagePath::default(), &options).unwrap()
}

#[test]
fn humanoid_model_has_the_published_dimensions() {
    let m = humanoid();
    assert_eq!((m.dof(), m.nv()), (24, 30));
    let mut ws = Workspace::new(&m);
    ws.forward(&m, &Isometry3::identity(), &[0.0; 24]).unwrap();
    // Hip 85 + thigh 100 + tibia 102.9 + foot 45.19 mm below the torso,
    // hips 2 × 50 mm apart.
    let sole = ws.pose(m.body_index("l_sole").unwrap()).translation.vector;
    assert!(
        (sole - Vector3::new(0.0, 0.05, -0.33309)).norm() < 1e-12,
        "{sole}"
    );
    let (mass, _) = ws.center_of_mass(&m);
    assert!((mass - 5.26535).abs() < 1e-9, "{mass}");
}

#[test]
fn humanoid_ik_keeps_the_feet_planted_while_the_com_and_hand_move() {
    use super::ik::{IkGoal, IkOptions, IkStatus, IkTask};
    let m = humanoid();
    let mut ws = Workspace::new(&m);
    let standing = Isometry3::translation(0.0, 0.0, 0.33309);
    let mut q0 = vec![0.0; 24];
    // Knees bent a little, so the legs are away from their singularity.
    for (name, value) in [
        ("LHipPitch", -0.4),
        ("LKneePitch", 0.8),
        ("LAnklePitch", -0.4),
        ("RHipPitch", -0.4),
        ("RKneePitch", 0.8),
        ("RAnklePitch", -0.4),
    ] {
        q0[m.joints.iter().position(|j| j.name == name).unwrap()] = value;
    }
    ws.forward(&m, &standing, &q0).unwrap();
    let feet = ["l_sole", "r_sole"].map(|f| {
        let body = m.body_index(f).unwrap();
        IkTask {
            body,
            point: Vector3::zeros(),
            goal: IkGoal::Pose(ws.pose(body)),
        }
    });
    let left_foot = feet[0].clone();
    let IkGoal::Pose(left_sole) = left_foot.goal else {
        unreachable!()
    };
    let com_goal = Vector3::new(
        left_sole.translation.x + 0.01,
        left_sole.translation.y,
        ws.center_of_mass(&m).1.z,
    );
    let hand = m.body_index("r_gripper").unwrap();
    let hand_goal = ws.pose(hand).translation.vector + Vector3::new(0.03, -0.02, 0.05);
    let tasks = [
        feet[0].clone(),
        feet[1].clone(),
        IkTask {
            body: 0,
            point: Vector3::zeros(),
            goal: IkGoal::CenterOfMass(com_goal),
        },
        IkTask {
            body: hand,
            point: Vector3::zeros(),
            goal: IkGoal::Position(hand_goal),
        },
    ];
    let s = ws
        .inverse_kinematics(&m, &standing, &tasks, &q0, &IkOptions::default())
        .unwrap();
    assert_eq!(s.status, IkStatus::Converged, "{s:?}");
    // Checked by forward kinematics from the solution, not the solver's view.
    let mut check = Workspace::new(&m);
    check.forward(&m, &s.base, &s.q).unwrap();
    for foot in &feet[..2] {
        let IkGoal::Pose(goal) = foot.goal else {
            unreachable!()
        };
        let reached = check.pose(foot.body);
        assert!((reached.translation.vector - goal.translation.vector).norm() < 1e-6);
        assert!(reached.rotation.angle_to(&goal.rotation) < 1e-6);
    }
    assert!((check.center_of_mass(&m).1 - com_goal).norm() < 1e-6);
    assert!((check.pose(hand).translation.vector - hand_goal).norm() < 1e-6);
    assert!((s.base.translation.vector - standing.translation.vector).norm() > 0.01);
    for (value, joint) in s.q.iter().zip(&m.joints) {
        assert!(joint.limits.lower <= *value && *value <= joint.limits.upper);
    }
}
