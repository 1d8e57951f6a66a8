//! What a world call refuses, and why.

use gantry_plugin_api::abi::{ObjectKind, ObjectRef, RobotId};

use crate::kinematics::SizeMismatch;

/// A refused world call: nothing changed; the message names the object and
/// the value.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// No such robot, obstacle, path, sensor or frame.
    #[error("{0}")]
    UnknownObject(String),
    /// A joint vector (or buffer) of the wrong length.
    #[error("{0}")]
    SizeMismatch(String),
    /// A value that is not finite, outside its limits, or of the wrong
    /// kind for the call.
    #[error("{0}")]
    InvalidValue(String),
}

impl Error {
    /// A wrong-length argument of a kinematics call, naming the robot.
    pub fn size(robot: &str, error: &SizeMismatch) -> Self {
        Error::SizeMismatch(format!("robot `{robot}`: {error}"))
    }

    /// No object behind a handle.
    pub fn unknown(object: ObjectRef) -> Self {
        Error::UnknownObject(format!(
            "no {:?} with index {} in the scene",
            object.kind, object.index
        ))
    }

    /// No robot behind a handle.
    pub fn unknown_robot(robot: RobotId) -> Self {
        Error::unknown(ObjectRef {
            kind: ObjectKind::Robot,
            index: robot.0,
        })
    }
}
