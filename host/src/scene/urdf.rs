//! URDF import (urdf-rs): the robot's name, its kinematic tree (bodies with
//! joint origins, axes and inertials) and the actuated joints with their
//! limits.
//!
//! Every body moves on at most one axis. Multi-DOF joints become chains of
//! massless, shapeless intermediate bodies, one per degree of freedom
//! (V-REP models its spherical joint the same way): `planar` = translations
//! `<name>_tx`, `<name>_ty` in the plane and rotation `<name>_rz` about its
//! normal; `spherical` = rotations `<name>_rx`, `<name>_ry`, `<name>_rz`
//! about the joint frame's axes in turn (XYZ Euler angles: gimbal lock when
//! the middle one is ±90°); `floating` below the root = `_tx, _ty, _tz`,
//! then `_rx, _ry, _rz`. A floating joint from an empty root link (the
//! usual `world` link), or [`ModelOptions::floating_base`], instead gives
//! the robot a free 6-DOF base (see [`RobotModel::floating_base`]).

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Translation3, Vector3};

use super::geometry::{LinkGeometry, PackagePath, link_geometry};
use crate::scene::keyframes::rpy_to_rotation;

/// How a body moves relative to its parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// Rigidly attached (a fixed joint, or the root).
    Fixed,
    /// Rotation about the joint axis (revolute and continuous joints).
    Revolute,
    /// Translation along the joint axis.
    Prismatic,
    /// V-REP's screw joint: rotation by q about the axis together with a
    /// translation of `pitch`·q along it (metres per radian).
    Screw {
        /// Translation per radian of turn, m/rad.
        pitch: f64,
    },
}

/// A joint type set by the scene, replacing the URDF's: the joints V-REP
/// has and URDF does not. In a scene: `{ type = "screw", pitch = 0.01 }` or
/// `{ type = "spherical" }`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum JointOverride {
    /// A revolute or continuous joint becomes a screw with this pitch (m/rad).
    Screw {
        /// Translation per radian of turn, m/rad.
        pitch: f64,
    },
    /// The joint becomes a ball joint (three rotations, see the module docs).
    Spherical,
}

/// How to read a robot beyond what its URDF file says.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ModelOptions {
    /// Give the root link a free 6-DOF base (humanoids, mobile bases).
    pub floating_base: bool,
    /// Joint types replaced by the scene, by joint name.
    pub joint_types: BTreeMap<String, JointOverride>,
}

/// Names of the six velocity variables of a floating base, in order: the
/// world-frame linear velocity of the base origin, then the world-frame
/// angular velocity of the base.
pub const BASE_VELOCITY_NAMES: [&str; 6] = [
    "base_vx", "base_vy", "base_vz", "base_wx", "base_wy", "base_wz",
];

/// One link of the kinematic tree and the joint that attaches it.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// The link's URDF name.
    pub name: String,
    /// Index of the parent body (`None` for the root); always lower than
    /// this body's own index.
    pub parent: Option<usize>,
    /// The URDF name of the joint from the parent (empty for the root).
    pub joint: String,
    /// How the joint moves.
    pub motion: Motion,
    /// The joint frame in the parent link's frame (at q = 0 it is this
    /// link's frame).
    pub origin: Isometry3<f64>,
    /// Unit joint axis in the joint (= this link's) frame.
    pub axis: Vector3<f64>,
    /// Index of the joint's value in joint vectors, for actuated joints.
    pub dof: Option<usize>,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, in link-frame axes, kg·m².
    pub inertia: Matrix3<f64>,
    /// The link's `<visual>` shapes, in the link frame.
    pub visuals: Vec<LinkGeometry>,
    /// The link's `<collision>` shapes, in the link frame.
    pub collisions: Vec<LinkGeometry>,
    /// True for the intermediate bodies of a multi-DOF joint (no URDF link).
    pub intermediate: bool,
}

/// The type of an actuated joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JointKind {
    /// Rotation about an axis, within limits.
    Revolute,
    /// Rotation about an axis, unbounded.
    Continuous,
    /// Translation along an axis.
    Prismatic,
}

/// Limits of one actuated joint, in SI units (rad or m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// The joint's type.
    pub kind: JointKind,
    /// Lowest position (`-inf` for continuous joints).
    pub lower: f64,
    /// Highest position (`+inf` for continuous joints).
    pub upper: f64,
    /// Largest speed magnitude (`+inf` when the model gives none).
    pub velocity: f64,
    /// Largest effort magnitude, N·m or N (`+inf` when the model gives none).
    pub effort: f64,
}

/// An actuated joint of a robot model.
#[derive(Debug, Clone, PartialEq)]
pub struct JointModel {
    /// The joint's URDF name.
    pub name: String,
    /// Its type and limits (SI units; missing limits are infinite).
    pub limits: JointLimits,
}

/// A robot as read from a URDF file.
#[derive(Debug, Clone)]
pub struct RobotModel {
    /// The robot's name: the `<robot name>` attribute, replaced by the
    /// scene's name for the robot once it is in a scene (so that messages
    /// name the robot as the user does).
    pub name: String,
    /// The URDF file it was read from.
    pub file: PathBuf,
    /// The root link's name.
    pub root_link: String,
    /// The actuated joints, depth-first from the root (children in file
    /// order): the order of every joint vector in Gantry.
    pub joints: Vec<JointModel>,
    /// Every link, depth-first from the root (parents before children),
    /// with the intermediate bodies of multi-DOF joints.
    pub bodies: Vec<Body>,
    /// True when the root has a free 6-DOF base. Its pose is given apart
    /// from the joint vector (the `base` of [`crate::kinematics::Workspace::forward`]);
    /// velocity vectors, Jacobian columns, torques and the mass matrix then
    /// start with the six base variables of [`BASE_VELOCITY_NAMES`].
    pub floating_base: bool,
}

impl RobotModel {
    /// Number of actuated joints (the length of joint vectors).
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Number of velocity variables: 6 for a floating base, plus the joints
    /// (the columns of Jacobians and the size of the mass matrix).
    pub fn nv(&self) -> usize {
        self.base_dof() + self.dof()
    }

    /// 6 for a floating base, else 0: the offset of joint `k`'s velocity
    /// variable (`base_dof() + k`).
    pub fn base_dof(&self) -> usize {
        if self.floating_base { 6 } else { 0 }
    }

    /// Names of the velocity variables: the base's (if floating), then the
    /// joints'.
    pub fn velocity_names(&self) -> Vec<&str> {
        BASE_VELOCITY_NAMES[..self.base_dof()]
            .iter()
            .copied()
            .chain(self.joints.iter().map(|j| j.name.as_str()))
            .collect()
    }

    /// The nearest ancestor of body `i` that is a URDF link (skipping the
    /// intermediate bodies of multi-DOF joints).
    pub fn link_parent(&self, i: usize) -> Option<usize> {
        let mut parent = self.bodies[i].parent;
        while let Some(p) = parent.filter(|&p| self.bodies[p].intermediate) {
            parent = self.bodies[p].parent;
        }
        parent
    }

    /// Index of the body (link) with this name.
    pub fn body_index(&self, link: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == link)
    }
}

/// A URDF that cannot be used, with the file and the element at fault.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", file.display())]
pub struct UrdfError {
    /// The URDF file.
    pub file: PathBuf,
    /// What is wrong, naming the element.
    pub message: String,
}

impl RobotModel {
    /// Reads a URDF file, resolving `package://` URIs through
    /// `ROS_PACKAGE_PATH` and the URDF's ancestor folders.
    pub fn from_file(file: &Path) -> Result<Self, UrdfError> {
        Self::load(file, &PackagePath::new(&[]), &ModelOptions::default())
    }

    /// Reads a URDF file, resolving `package://` URIs through `packages`
    /// and applying `options`. Xacro files are not expanded: run xacro first.
    pub fn load(
        file: &Path,
        packages: &PackagePath,
        options: &ModelOptions,
    ) -> Result<Self, UrdfError> {
        let text = std::fs::read_to_string(file).map_err(|e| UrdfError {
            file: file.to_path_buf(),
            message: format!("cannot read: {e}"),
        })?;
        Self::parse(&text, file, packages, options)
    }

    /// Reads URDF text as if from `file` (for relative mesh URIs and error
    /// messages).
    pub fn parse(
        text: &str,
        file: &Path,
        packages: &PackagePath,
        options: &ModelOptions,
    ) -> Result<Self, UrdfError> {
        let fail = |message: String| UrdfError {
            file: file.to_path_buf(),
            message,
        };
        // urdfdom (ROS) accepts `<texture/>` without a file name and some
        // published models have them; urdf-rs does not. They carry nothing.
        let text = text.replace("<texture />", "").replace("<texture/>", "");
        let robot =
            urdf_rs::read_from_string(&text).map_err(|e| fail(format!("not a valid URDF: {e}")))?;
        let mut model = Self::from_urdf(&robot, packages, file, options).map_err(fail)?;
        model.file = file.to_path_buf();
        Ok(model)
    }

    /// Builds the model from parsed URDF, checking the tree's structure.
    fn from_urdf<'a>(
        robot: &'a urdf_rs::Robot,
        packages: &PackagePath,
        file: &Path,
        options: &ModelOptions,
    ) -> Result<Self, String> {
        if robot.links.is_empty() {
            return Err(format!("robot `{}` has no <link>", robot.name));
        }
        let mut seen_links = HashMap::new();
        for link in &robot.links {
            if seen_links.insert(link.name.as_str(), ()).is_some() {
                return Err(format!("<link name=\"{}\"> is defined twice", link.name));
            }
        }
        let mut seen_joints = HashMap::new();
        for joint in &robot.joints {
            if seen_joints.insert(joint.name.as_str(), ()).is_some() {
                return Err(format!("<joint name=\"{}\"> is defined twice", joint.name));
            }
        }
        if let Some(name) = options
            .joint_types
            .keys()
            .find(|name| !robot.joints.iter().any(|j| &j.name == *name))
        {
            return Err(format!(
                "the scene sets the type of joint `{name}`, which the URDF does not have"
            ));
        }
        let mut children: HashMap<&'a str, Vec<&'a urdf_rs::Joint>> = HashMap::new();
        let mut parent_of: HashMap<&str, &str> = HashMap::new();
        for joint in &robot.joints {
            for link in [&joint.parent.link, &joint.child.link] {
                if !seen_links.contains_key(link.as_str()) {
                    return Err(format!(
                        "<joint name=\"{}\"> refers to link `{link}`, which is not defined",
                        joint.name
                    ));
                }
            }
            if let Some(other) = parent_of.insert(&joint.child.link, &joint.name) {
                return Err(format!(
                    "link `{}` is the child of both <joint name=\"{other}\"> and <joint name=\"{}\"> (closed chains are not supported)",
                    joint.child.link, joint.name
                ));
            }
            children.entry(&joint.parent.link).or_default().push(joint);
        }
        let roots: Vec<&str> = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| !parent_of.contains_key(l))
            .collect();
        let [mut root] = roots[..] else {
            return Err(if roots.is_empty() {
                "the links must form one tree, but every link has a parent joint: the joints form a cycle".to_owned()
            } else {
                format!(
                    "the links must form one tree, but {} links have no parent joint: {}",
                    roots.len(),
                    roots.join(", ")
                )
            });
        };
        let links: HashMap<&str, &urdf_rs::Link> =
            robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
        // `world` —floating→ base: the floating joint is the robot's free base.
        let mut floating_base = options.floating_base;
        let mut links_skipped = 0;
        if let Some([joint]) = children.get(root).map(Vec::as_slice)
            && joint.joint_type == urdf_rs::JointType::Floating
            && is_empty(links[root])
        {
            floating_base = true;
            links_skipped = 1;
            root = joint.child.link.as_str();
        }
        let root_link = links[root];
        let (mass, com, inertia) = inertial(root_link)?;
        let (visuals, collisions) = geometries(root_link, packages, file)?;
        let mut bodies = vec![Body {
            name: root.to_owned(),
            parent: None,
            joint: String::new(),
            motion: Motion::Fixed,
            origin: Isometry3::identity(),
            axis: Vector3::x(),
            dof: None,
            mass,
            com,
            inertia,
            visuals,
            collisions,
            intermediate: false,
        }];
        // Depth-first from the root, children in file order.
        let mut joints = Vec::new();
        let mut reached = 1;
        let mut stack: Vec<&'a urdf_rs::Joint> = Vec::new();
        let push_children = |stack: &mut Vec<&'a urdf_rs::Joint>, link: &str| {
            if let Some(below) = children.get(link) {
                stack.extend(below.iter().rev().copied());
            }
        };
        push_children(&mut stack, root);
        while let Some(joint) = stack.pop() {
            reached += 1;
            let origin = pose(
                &joint.origin,
                &format!("<joint name=\"{}\"> <origin>", joint.name),
            )?;
            let stages = joint_stages(joint, options.joint_types.get(&joint.name))?;
            let mut parent = bodies.iter().position(|b| b.name == joint.parent.link);
            let last = stages.len().saturating_sub(1);
            for (s, stage) in stages.iter().enumerate() {
                let dof = stage.limits.map(|limits| {
                    joints.push(JointModel {
                        name: format!("{}{}", joint.name, stage.suffix),
                        limits,
                    });
                    joints.len() - 1
                });
                let common = Body {
                    name: format!("{}::{}", joint.name, stage.suffix.trim_start_matches('_')),
                    parent,
                    joint: format!("{}{}", joint.name, stage.suffix),
                    motion: stage.motion,
                    origin: if s == 0 {
                        origin
                    } else {
                        Isometry3::identity()
                    },
                    axis: stage.axis,
                    dof,
                    mass: 0.0,
                    com: Vector3::zeros(),
                    inertia: Matrix3::zeros(),
                    visuals: Vec::new(),
                    collisions: Vec::new(),
                    intermediate: true,
                };
                if s == last {
                    let child = links[joint.child.link.as_str()];
                    let (mass, com, inertia) = inertial(child)?;
                    let (visuals, collisions) = geometries(child, packages, file)?;
                    bodies.push(Body {
                        name: joint.child.link.clone(),
                        mass,
                        com,
                        inertia,
                        visuals,
                        collisions,
                        intermediate: false,
                        ..common
                    });
                } else {
                    bodies.push(common);
                    parent = Some(bodies.len() - 1);
                }
            }
            push_children(&mut stack, &joint.child.link);
        }
        if reached + links_skipped != robot.links.len() {
            return Err("the joints form a cycle".to_owned());
        }
        Ok(RobotModel {
            name: robot.name.clone(),
            file: PathBuf::new(),
            root_link: root.to_owned(),
            joints,
            bodies,
            floating_base,
        })
    }
}

/// True for a link with no mass and no geometry (like the usual `world`).
fn is_empty(link: &urdf_rs::Link) -> bool {
    link.inertial.mass.value == 0.0 && link.visual.is_empty() && link.collision.is_empty()
}

/// One degree of freedom of a joint (or the whole of a fixed one).
struct Stage {
    /// Appended to the joint's name for the joint-vector entry.
    suffix: &'static str,
    motion: Motion,
    /// Unit axis in the joint frame.
    axis: Vector3<f64>,
    /// `None` for a fixed joint.
    limits: Option<JointLimits>,
}

/// A joint as its single-axis stages, in order from the parent.
fn joint_stages(
    joint: &urdf_rs::Joint,
    set_by_scene: Option<&JointOverride>,
) -> Result<Vec<Stage>, String> {
    use urdf_rs::JointType as T;
    let element = format!("<joint name=\"{}\">", joint.name);
    let given = Vector3::from(joint.axis.xyz.0);
    let norm = given.norm();
    let axis = if norm.is_finite() && norm > 1e-12 {
        given / norm
    } else if matches!(
        joint.joint_type,
        T::Revolute | T::Continuous | T::Prismatic | T::Planar
    ) {
        return Err(format!(
            "{element}: <axis xyz=\"{:?}\"> must be a non-zero direction",
            joint.axis.xyz.0
        ));
    } else {
        Vector3::x()
    };
    let free = |kind| JointLimits {
        kind,
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
        velocity: f64::INFINITY,
        effort: f64::INFINITY,
    };
    let stage = |suffix, motion, axis, limits| Stage {
        suffix,
        motion,
        axis,
        limits: Some(limits),
    };
    let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
    let rotations = || {
        [("_rx", x), ("_ry", y), ("_rz", z)]
            .map(|(s, a)| stage(s, Motion::Revolute, a, free(JointKind::Continuous)))
    };
    let single = |motion, limits| vec![stage("", motion, axis, limits)];
    Ok(match (joint.joint_type.clone(), set_by_scene) {
        (_, Some(JointOverride::Spherical)) => rotations().into(),
        (T::Revolute | T::Continuous, Some(JointOverride::Screw { pitch })) => {
            if !pitch.is_finite() {
                return Err(format!("{element}: the screw pitch must be finite"));
            }
            single(Motion::Screw { pitch: *pitch }, joint_limits(joint)?)
        }
        (_, Some(JointOverride::Screw { .. })) => {
            return Err(format!(
                "{element}: only a revolute or continuous joint can be made a screw"
            ));
        }
        (T::Fixed, None) => vec![Stage {
            suffix: "",
            motion: Motion::Fixed,
            axis,
            limits: None,
        }],
        (T::Revolute | T::Continuous, None) => single(Motion::Revolute, joint_limits(joint)?),
        (T::Prismatic, None) => single(Motion::Prismatic, joint_limits(joint)?),
        (T::Spherical, None) => rotations().into(),
        (T::Planar, None) => {
            // Two directions spanning the plane normal to the axis.
            let u = if axis.x.abs() < 0.9 { x } else { y };
            let u = (u - axis * axis.dot(&u)).normalize();
            let v = axis.cross(&u);
            let slide = free(JointKind::Prismatic);
            vec![
                stage("_tx", Motion::Prismatic, u, slide),
                stage("_ty", Motion::Prismatic, v, slide),
                stage("_rz", Motion::Revolute, axis, free(JointKind::Continuous)),
            ]
        }
        (T::Floating, None) => {
            let slide = free(JointKind::Prismatic);
            let mut stages = vec![
                stage("_tx", Motion::Prismatic, x, slide),
                stage("_ty", Motion::Prismatic, y, slide),
                stage("_tz", Motion::Prismatic, z, slide),
            ];
            stages.extend(rotations());
            stages
        }
    })
}

/// A link's visual and collision shapes.
type Geometries = (Vec<LinkGeometry>, Vec<LinkGeometry>);

fn geometries(
    link: &urdf_rs::Link,
    packages: &PackagePath,
    file: &Path,
) -> Result<Geometries, String> {
    // A visual that cannot be found only costs a picture: warn and go on.
    let visuals = link
        .visual
        .iter()
        .enumerate()
        .filter_map(|(i, v)| {
            let element = format!("<link name=\"{}\"> <visual> {}", link.name, i + 1);
            link_geometry(&v.origin, &v.geometry, packages, file, &element)
                .map_err(|e| log::warn!("{}: {e}; the visual is left out", file.display()))
                .ok()
        })
        .collect();
    let collisions = link
        .collision
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let element = format!("<link name=\"{}\"> <collision> {}", link.name, i + 1);
            link_geometry(&c.origin, &c.geometry, packages, file, &element)
        })
        .collect::<Result<_, _>>()?;
    Ok((visuals, collisions))
}

/// A URDF `<origin>` as an isometry, refusing non-finite values.
fn pose(origin: &urdf_rs::Pose, element: &str) -> Result<Isometry3<f64>, String> {
    let (xyz, rpy) = (origin.xyz.0, origin.rpy.0);
    if xyz.iter().chain(&rpy).any(|v| !v.is_finite()) {
        return Err(format!("{element}: xyz {xyz:?} rpy {rpy:?} must be finite"));
    }
    Ok(Isometry3::from_parts(
        Translation3::from(xyz),
        rpy_to_rotation(rpy),
    ))
}

/// A link's mass, centre of mass and inertia about it in link-frame axes
/// (URDF gives the inertia in the `<inertial><origin rpy>` frame).
fn inertial(link: &urdf_rs::Link) -> Result<(f64, Vector3<f64>, Matrix3<f64>), String> {
    let element = format!("<link name=\"{}\"> <inertial>", link.name);
    let i = &link.inertial;
    let frame = pose(&i.origin, &element)?;
    let m = i.mass.value;
    let t = &i.inertia;
    let local = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    if !(m.is_finite() && m >= 0.0) || local.iter().any(|v| !v.is_finite()) {
        return Err(format!(
            "{element}: mass {m} and inertia must be finite, the mass ≥ 0"
        ));
    }
    let (a, b, c) = (t.ixx, t.iyy, t.izz);
    // Published models carry rounding noise like -5e-20; refuse only real
    // negative moments.
    const NOISE: f64 = 1e-12;
    if a < -NOISE || b < -NOISE || c < -NOISE {
        return Err(format!("{element}: ixx={a}, iyy={b}, izz={c} must be ≥ 0"));
    }
    let tolerance = 1e-9 * (a + b + c);
    if a + b < c - tolerance || b + c < a - tolerance || a + c < b - tolerance {
        // Common in published URDFs; dynamics still run, so warn only.
        log::warn!(
            "{element}: ixx={a}, iyy={b}, izz={c} violate the triangle inequality (no rigid body has them)"
        );
    }
    let r = frame.rotation.to_rotation_matrix();
    Ok((
        m,
        frame.translation.vector,
        r.matrix() * local * r.matrix().transpose(),
    ))
}

/// The limits of a revolute, continuous or prismatic joint.
fn joint_limits(joint: &urdf_rs::Joint) -> Result<JointLimits, String> {
    let kind = match joint.joint_type {
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        urdf_rs::JointType::Continuous => JointKind::Continuous,
        _ => JointKind::Revolute,
    };
    let l = &joint.limit;
    let positive_or_inf = |x: f64| if x > 0.0 { x } else { f64::INFINITY };
    let (lower, upper) = match kind {
        JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
        _ => (l.lower, l.upper),
    };
    let no_limit = l.lower == 0.0 && l.upper == 0.0 && l.effort == 0.0 && l.velocity == 0.0;
    if no_limit && kind != JointKind::Continuous {
        return Err(format!(
            "<joint name=\"{}\"> is {} but has no <limit> (it would be frozen at 0): \
             give <limit lower=\"…\" upper=\"…\" effort=\"…\" velocity=\"…\"/>, or make it continuous",
            joint.name,
            if kind == JointKind::Prismatic {
                "prismatic"
            } else {
                "revolute"
            }
        ));
    }
    if lower.is_nan() || upper.is_nan() || lower > upper {
        return Err(format!(
            "<joint name=\"{}\">: <limit lower=\"{lower}\" upper=\"{upper}\"> is not an interval",
            joint.name
        ));
    }
    Ok(JointLimits {
        kind,
        lower,
        upper,
        velocity: positive_or_inf(l.velocity),
        effort: positive_or_inf(l.effort),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duplicate_joints_a_missing_limit_and_a_cycle_are_refused() {
        let limit = "<limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1\"/>";
        let links = "<link name=\"root\"/><link name=\"a\"/><link name=\"b\"/>";
        let twice = format!(
            "<robot name=\"r\">{links}{}{}</robot>",
            joint("j", "revolute", "root", "a", limit),
            joint("j", "revolute", "a", "b", limit)
        );
        assert!(
            model(&twice)
                .unwrap_err()
                .contains("<joint name=\"j\"> is defined twice")
        );
        let bare = format!(
            "<robot name=\"r\">{links}{}{}</robot>",
            joint("free", "revolute", "root", "a", ""),
            joint("k", "continuous", "a", "b", "")
        );
        let refused = model(&bare).unwrap_err();
        assert!(
            refused.contains("<joint name=\"free\"> is revolute but has no <limit>"),
            "{refused}"
        );
        let cycle = format!(
            "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>{}{}</robot>",
            joint("ab", "revolute", "a", "b", limit),
            joint("ba", "revolute", "b", "a", limit)
        );
        let refused = model(&cycle).unwrap_err();
        assert!(refused.contains("the joints form a cycle"), "{refused}");
    }

    fn model(xml: &str) -> Result<RobotModel, String> {
        let robot = urdf_rs::read_from_string(xml).expect("valid XML");
        RobotModel::from_urdf(
            &robot,
            &PackagePath::default(),
            Path::new("test.urdf"),
            &ModelOptions::default(),
        )
    }

    fn joint(name: &str, kind: &str, parent: &str, child: &str, limit: &str) -> String {
        format!(
            "<joint name=\"{name}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"{child}\"/>{limit}</joint>"
        )
    }

    #[test]
    fn joints_are_ordered_depth_first_and_fixed_joints_skipped() {
        // root ─ a ─ a2        (a: revolute, a2: continuous)
        //      └ b ─ tip       (b: prismatic, tip: fixed)
        let limit = "<limit lower=\"-1\" upper=\"2\" velocity=\"0\" effort=\"5\"/>";
        let xml = format!(
            "<robot name=\"tree\">{}{}{}{}{}</robot>",
            ["root", "la", "la2", "lb", "ltip"]
                .map(|l| format!("<link name=\"{l}\"/>"))
                .concat(),
            joint("a", "revolute", "root", "la", limit),
            joint("b", "prismatic", "root", "lb", limit),
            joint("a2", "continuous", "la", "la2", ""),
            joint("tip", "fixed", "lb", "ltip", ""),
        );
        let m = model(&xml).unwrap();
        let names: Vec<&str> = m.joints.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["a", "a2", "b"]);
        assert_eq!(m.root_link, "root");
        let a = m.joints[0].limits;
        assert_eq!(
            (a.kind, a.lower, a.upper, a.effort),
            (JointKind::Revolute, -1.0, 2.0, 5.0)
        );
        assert_eq!(
            a.velocity,
            f64::INFINITY,
            "a zero velocity limit means none was given"
        );
        let a2 = m.joints[1].limits;
        assert_eq!((a2.lower, a2.upper), (f64::NEG_INFINITY, f64::INFINITY));
        assert_eq!(m.joints[2].limits.kind, JointKind::Prismatic);
    }

    #[test]
    fn broken_trees_are_refused_naming_the_element() {
        let two_roots = "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/></robot>";
        assert!(
            model(two_roots)
                .unwrap_err()
                .contains("2 links have no parent joint: a, b")
        );
        let lim = "<limit lower=\"1\" upper=\"-1\" velocity=\"1\" effort=\"1\"/>";
        let inverted = format!(
            "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>{}</robot>",
            joint("j", "revolute", "a", "b", lim)
        );
        assert!(
            model(&inverted)
                .unwrap_err()
                .contains("<joint name=\"j\">: <limit lower=\"1\" upper=\"-1\">")
        );
        let twice = "<robot name=\"r\"><link name=\"a\"/><link name=\"a\"/></robot>";
        assert!(
            model(twice)
                .unwrap_err()
                .contains("<link name=\"a\"> is defined twice")
        );
        let slide = "<limit lower=\"0\" upper=\"1\" velocity=\"1\" effort=\"1\"/>";
        let prismatic = format!(
            "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>{}</robot>",
            joint("p", "prismatic", "a", "b", slide)
        );
        let robot = urdf_rs::read_from_string(&prismatic).unwrap();
        let with = |name: &str| ModelOptions {
            joint_types: [(name.to_owned(), JointOverride::Screw { pitch: 0.1 })].into(),
            ..ModelOptions::default()
        };
        let load = |options: &ModelOptions| {
            RobotModel::from_urdf(&robot, &PackagePath::default(), Path::new("t"), options)
                .unwrap_err()
        };
        assert!(
            load(&with("p")).contains("only a revolute or continuous joint can be made a screw")
        );
        assert!(load(&with("q")).contains("joint `q`, which the URDF does not have"));
    }
}
