//! Kinematics and dynamics checked against independent references: the
//! textbook closed forms of a planar two-link arm (Spong, Hutchinson &
//! Vidyasagar, "Robot Modeling and Control", §7.4), and finite differences
//! of forward kinematics and energies on a branching 3D tree with offset,
//! tilted joints and a prismatic joint.

use nalgebra::{DMatrix, Isometry3, Matrix3xX, Matrix6xX, Vector3};

use super::Workspace;
use crate::scene::RobotModel;

fn model(urdf: &str) -> RobotModel {
    static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("gantry-kin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(format!("{n}.urdf"));
    std::fs::write(&file, urdf).unwrap();
    RobotModel::from_file(&file).unwrap()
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

const Q: [f64; 5] = [0.4, -0.9, 0.15, 1.3, -0.6];
const QD: [f64; 5] = [0.7, -0.4, 0.3, 1.1, 0.5];
const QDD: [f64; 5] = [-0.3, 0.8, -0.5, 0.2, 1.4];
const H: f64 = 1e-6;

fn base() -> Isometry3<f64> {
    Isometry3::new(Vector3::new(0.3, -0.2, 0.5), Vector3::new(0.1, 0.2, -0.3))
}

fn at(q: &[f64], step: &[f64], h: f64) -> Vec<f64> {
    q.iter().zip(step).map(|(a, b)| a + h * b).collect()
}

fn unit(k: usize) -> Vec<f64> {
    (0..5).map(|i| f64::from(u8::from(i == k))).collect()
}

/// Body `body`'s frame at `q`.
fn frame(m: &RobotModel, q: &[f64], body: usize) -> Isometry3<f64> {
    let mut ws = Workspace::new(m);
    ws.forward(m, &base(), q).unwrap();
    ws.pose(body)
}

/// Twist (linear, angular) of `body` moving along `dq` by central differences.
fn fd_twist(m: &RobotModel, body: usize, dq: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
    let (plus, minus) = (
        frame(m, &at(&Q, dq, H), body),
        frame(m, &at(&Q, dq, -H), body),
    );
    let linear = (plus.translation.vector - minus.translation.vector) / (2.0 * H);
    let angular = (plus.rotation * minus.rotation.inverse()).scaled_axis() / (2.0 * H);
    (linear, angular)
}

#[test]
fn jacobians_match_finite_differences_of_forward_kinematics() {
    let m = branching_tree();
    let mut ws = Workspace::new(&m);
    ws.forward(&m, &base(), &Q).unwrap();
    let mut j = Matrix6xX::zeros(5);
    for body in 0..m.bodies.len() {
        ws.frame_jacobian(&m, body, &mut j).unwrap();
        for k in 0..5 {
            let (v, w) = fd_twist(&m, body, &unit(k));
            for r in 0..3 {
                assert!(
                    close(j[(r, k)], v[r], 1e-7),
                    "{}: J[{r},{k}] {} vs {}",
                    m.bodies[body].name,
                    j[(r, k)],
                    v[r]
                );
                assert!(
                    close(j[(r + 3, k)], w[r], 1e-7),
                    "{}: J[{},{k}]",
                    m.bodies[body].name,
                    r + 3
                );
            }
        }
    }
}

#[test]
fn jacobian_derivative_matches_finite_differences_of_the_jacobian() {
    let m = branching_tree();
    let tool = m.body_index("tool").unwrap();
    let point = |ws: &Workspace| ws.frames[tool] * nalgebra::Point3::new(0.05, -0.02, 0.03);
    let jacobian_at = |q: &[f64]| {
        let mut ws = Workspace::new(&m);
        ws.forward(&m, &base(), q).unwrap();
        let mut j = Matrix6xX::zeros(5);
        ws.point_jacobian(&m, tool, &point(&ws).coords, &mut j)
            .unwrap();
        j
    };
    let fd = (jacobian_at(&at(&Q, &QD, H)) - jacobian_at(&at(&Q, &QD, -H))) / (2.0 * H);
    let mut ws = Workspace::new(&m);
    ws.forward(&m, &base(), &Q).unwrap();
    ws.forward_velocity(&m, &QD).unwrap();
    let mut jd = Matrix6xX::zeros(5);
    ws.point_jacobian_derivative(&m, tool, &point(&ws).coords, &mut jd)
        .unwrap();
    for (a, b) in jd.iter().zip(fd.iter()) {
        assert!(close(*a, *b, 1e-6), "J̇ {a} vs {b}\n{jd}\n{fd}");
    }
}

#[test]
fn com_jacobian_matches_finite_differences_of_the_com() {
    let m = branching_tree();
    let com_at = |q: &[f64]| {
        let mut ws = Workspace::new(&m);
        ws.forward(&m, &base(), q).unwrap();
        ws.center_of_mass(&m).1
    };
    let mut ws = Workspace::new(&m);
    ws.forward(&m, &base(), &Q).unwrap();
    let mut jc = Matrix3xX::zeros(5);
    ws.com_jacobian(&m, &mut jc).unwrap();
    for k in 0..5 {
        let fd = (com_at(&at(&Q, &unit(k), H)) - com_at(&at(&Q, &unit(k), -H))) / (2.0 * H);
        for r in 0..3 {
            assert!(
                close(jc[(r, k)], fd[r], 1e-7),
                "Jc[{r},{k}] {} vs {}",
                jc[(r, k)],
                fd[r]
            );
        }
    }
}

/// Twice the kinetic energy for joint velocity `qd`, from finite
/// differences of every body's pose (independent of the Jacobian code).
fn twice_kinetic_energy(m: &RobotModel, qd: &[f64]) -> f64 {
    let mut ws = Workspace::new(m);
    ws.forward(m, &base(), &Q).unwrap();
    let mut total = 0.0;
    for (i, body) in m.bodies.iter().enumerate() {
        let com = |q: &[f64]| frame(m, q, i) * nalgebra::Point3::from(body.com);
        let v = (com(&at(&Q, qd, H)) - com(&at(&Q, qd, -H))) / (2.0 * H);
        let (_, w) = fd_twist(m, i, qd);
        let r = ws.frames[i].rotation;
        let inertia = r.matrix() * body.inertia * r.matrix().transpose();
        total += body.mass * v.norm_squared() + w.dot(&(inertia * w));
    }
    total
}

#[test]
fn mass_matrix_matches_the_kinetic_energy() {
    let m = branching_tree();
    let mut ws = Workspace::new(&m);
    ws.forward(&m, &base(), &Q).unwrap();
    let mut b = DMatrix::zeros(5, 5);
    ws.mass_matrix(&m, &mut b).unwrap();
    assert!((&b - b.transpose()).amax() < 1e-15);
    // q̇ᵀ B q̇ = 2T for single joints (the diagonal), pairs (by polarisation,
    // every off-diagonal entry) and a general velocity.
    for k in 0..5 {
        assert!(
            close(b[(k, k)], twice_kinetic_energy(&m, &unit(k)), 1e-7),
            "B[{k},{k}]"
        );
        for l in 0..k {
            let pair = at(&unit(k), &unit(l), 1.0);
            let off = (twice_kinetic_energy(&m, &pair) - b[(k, k)] - b[(l, l)]) / 2.0;
            assert!(
                close(b[(k, l)], off, 1e-7),
                "B[{k},{l}] {} vs {off}",
                b[(k, l)]
            );
        }
    }
    let qd = nalgebra::DVector::from_column_slice(&QD);
    assert!(close(
        qd.dot(&(&b * &qd)),
        twice_kinetic_energy(&m, &QD),
        1e-7
    ));
}

#[test]
fn inverse_dynamics_matches_lagrange_equations() {
    let m = branching_tree();
    let gravity = Vector3::new(0.0, 0.0, -9.81);
    let mass_matrix = |q: &[f64]| {
        let mut ws = Workspace::new(&m);
        ws.forward(&m, &base(), q).unwrap();
        let mut b = DMatrix::zeros(5, 5);
        ws.mass_matrix(&m, &mut b).unwrap();
        b
    };
    let potential = |q: &[f64]| {
        let mut ws = Workspace::new(&m);
        ws.forward(&m, &base(), q).unwrap();
        let (mass, com) = ws.center_of_mass(&m);
        -mass * gravity.dot(&com)
    };
    let qd = nalgebra::DVector::from_column_slice(&QD);
    let qdd = nalgebra::DVector::from_column_slice(&QDD);
    // τ = B q̈ + Ḃ q̇ − ½ ∂(q̇ᵀ B q̇)/∂q + ∂V/∂q.
    let b = mass_matrix(&Q);
    let b_dot = (mass_matrix(&at(&Q, &QD, H)) - mass_matrix(&at(&Q, &QD, -H))) / (2.0 * H);
    let mut expected = &b * &qdd + &b_dot * &qd;
    for k in 0..5 {
        let (plus, minus) = (
            mass_matrix(&at(&Q, &unit(k), H)),
            mass_matrix(&at(&Q, &unit(k), -H)),
        );
        let d_energy = (qd.dot(&(&plus * &qd)) - qd.dot(&(&minus * &qd))) / (2.0 * H);
        let d_potential =
            (potential(&at(&Q, &unit(k), H)) - potential(&at(&Q, &unit(k), -H))) / (2.0 * H);
        expected[k] += -0.5 * d_energy + d_potential;
    }
    let mut ws = Workspace::new(&m);
    ws.forward(&m, &base(), &Q).unwrap();
    let mut tau = [0.0; 5];
    ws.inverse_dynamics(&m, &QD, &QDD, &gravity, &mut tau)
        .unwrap();
    for k in 0..5 {
        assert!(
            close(tau[k], expected[k], 1e-6),
            "τ[{k}] {} vs {}",
            tau[k],
            expected[k]
        );
    }
}

#[test]
fn wrong_sizes_are_refused_with_what_was_needed() {
    let m = branching_tree();
    let mut ws = Workspace::new(&m);
    let e = ws.forward(&m, &base(), &[0.0; 3]).unwrap_err();
    assert_eq!(e.to_string(), "q: 3 values given, 5 needed");
    ws.forward(&m, &base(), &Q).unwrap();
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
