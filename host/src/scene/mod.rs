//! Scenes: the TOML file format, its validation, and URDF import.

pub mod format;
pub mod load;
pub mod urdf;

pub use load::{
    Location, Scene, SceneController, SceneError, SceneObstacle, ScenePath, SceneRobot, Settings,
    load_scene, parse_scene,
};
pub use urdf::{JointModel, RobotModel, UrdfError};
