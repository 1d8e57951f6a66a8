//! URDF import (urdf-rs): the robot's name, its kinematic tree (bodies with
//! joint origins, axes and inertials) and the actuated joints with their
//! limits.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use gantry_plugin_api::abi::{JointKind, JointLimits};
use nalgebra::{Isometry3, Matrix3, Translation3, Vector3};

use super::geometry::{LinkGeometry, PackagePath, link_geometry};
use crate::world::keyframes::rpy_to_rotation;

/// How a body moves relative to its parent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// Rigidly attached (a fixed joint, or the root).
    Fixed,
    /// Rotation about the joint axis (revolute and continuous joints).
    Revolute,
    /// Translation along the joint axis.
    Prismatic,
}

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
    /// The `<robot name>` attribute.
    pub name: String,
    /// The URDF file it was read from.
    pub file: PathBuf,
    /// The root link's name.
    pub root_link: String,
    /// The actuated joints, depth-first from the root (children in file
    /// order): the order of every joint vector in Gantry.
    pub joints: Vec<JointModel>,
    /// Every link, depth-first from the root (parents before children).
    pub bodies: Vec<Body>,
}

impl RobotModel {
    /// Number of actuated joints (the length of joint vectors).
    pub fn dof(&self) -> usize {
        self.joints.len()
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
        Self::load(file, &PackagePath::new(&[]))
    }

    /// Reads a URDF file, resolving `package://` URIs through `packages`.
    /// Xacro files are not expanded: run xacro first.
    pub fn load(file: &Path, packages: &PackagePath) -> Result<Self, UrdfError> {
        let fail = |message: String| UrdfError {
            file: file.to_path_buf(),
            message,
        };
        let text = std::fs::read_to_string(file).map_err(|e| fail(format!("cannot read: {e}")))?;
        // urdfdom (ROS) accepts `<texture/>` without a file name and some
        // published models have them; urdf-rs does not. They carry nothing.
        let text = text.replace("<texture />", "").replace("<texture/>", "");
        let robot =
            urdf_rs::read_from_string(&text).map_err(|e| fail(format!("not a valid URDF: {e}")))?;
        let mut model = Self::from_urdf(&robot, packages, file).map_err(fail)?;
        model.file = file.to_path_buf();
        Ok(model)
    }

    /// Builds the model from parsed URDF, checking the tree's structure.
    fn from_urdf<'a>(
        robot: &'a urdf_rs::Robot,
        packages: &PackagePath,
        file: &Path,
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
        let [root] = roots[..] else {
            return Err(format!(
                "the links must form one tree, but {} links have no parent joint: {}",
                roots.len(),
                roots.join(", ")
            ));
        };
        let links: HashMap<&str, &urdf_rs::Link> =
            robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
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
            let limits = joint_limits(joint)?;
            let dof = limits.map(|limits| {
                joints.push(JointModel {
                    name: joint.name.clone(),
                    limits,
                });
                joints.len() - 1
            });
            let motion = match limits.map(|l| l.kind) {
                None => Motion::Fixed,
                Some(JointKind::Prismatic) => Motion::Prismatic,
                Some(JointKind::Revolute | JointKind::Continuous) => Motion::Revolute,
            };
            let axis = Vector3::from(joint.axis.xyz.0);
            let norm = axis.norm();
            if motion != Motion::Fixed && !(norm.is_finite() && norm > 1e-12) {
                return Err(format!(
                    "<joint name=\"{}\">: <axis xyz=\"{:?}\"> must be a non-zero direction",
                    joint.name, joint.axis.xyz.0
                ));
            }
            let parent = bodies.iter().position(|b| b.name == joint.parent.link);
            let child = links[joint.child.link.as_str()];
            let (mass, com, inertia) = inertial(child)?;
            let (visuals, collisions) = geometries(child, packages, file)?;
            bodies.push(Body {
                name: joint.child.link.clone(),
                parent,
                joint: joint.name.clone(),
                motion,
                origin: pose(
                    &joint.origin,
                    &format!("<joint name=\"{}\"> <origin>", joint.name),
                )?,
                axis: if norm > 1e-12 {
                    axis / norm
                } else {
                    Vector3::x()
                },
                dof,
                mass,
                com,
                inertia,
                visuals,
                collisions,
            });
            push_children(&mut stack, &joint.child.link);
        }
        if reached != robot.links.len() {
            return Err("the joints form a cycle".to_owned());
        }
        Ok(RobotModel {
            name: robot.name.clone(),
            file: PathBuf::new(),
            root_link: root.to_owned(),
            joints,
            bodies,
        })
    }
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

/// The limits of an actuated joint, `None` for a fixed one.
fn joint_limits(joint: &urdf_rs::Joint) -> Result<Option<JointLimits>, String> {
    use urdf_rs::JointType as T;
    let kind = match joint.joint_type {
        T::Fixed => return Ok(None),
        T::Revolute => JointKind::Revolute,
        T::Continuous => JointKind::Continuous,
        T::Prismatic => JointKind::Prismatic,
        T::Floating | T::Planar | T::Spherical => {
            return Err(format!(
                "<joint name=\"{}\" type=\"{:?}\">: multi-DOF joints are not supported yet",
                joint.name, joint.joint_type
            ));
        }
    };
    let l = &joint.limit;
    let positive_or_inf = |x: f64| if x > 0.0 { x } else { f64::INFINITY };
    let (lower, upper) = match kind {
        JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
        _ => (l.lower, l.upper),
    };
    if lower.is_nan() || upper.is_nan() || lower > upper {
        return Err(format!(
            "<joint name=\"{}\">: <limit lower=\"{lower}\" upper=\"{upper}\"> is not an interval",
            joint.name
        ));
    }
    Ok(Some(JointLimits {
        kind,
        lower,
        upper,
        velocity: positive_or_inf(l.velocity),
        effort: positive_or_inf(l.effort),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(xml: &str) -> Result<RobotModel, String> {
        let robot = urdf_rs::read_from_string(xml).expect("valid XML");
        RobotModel::from_urdf(&robot, &PackagePath::default(), Path::new("test.urdf"))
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
        let floating = format!(
            "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>{}</robot>",
            joint("f", "floating", "a", "b", "")
        );
        assert!(
            model(&floating)
                .unwrap_err()
                .contains("multi-DOF joints are not supported yet")
        );
    }
}
