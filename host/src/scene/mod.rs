//! Scenes: the TOML file format, its validation, and URDF import.

pub mod format;
pub mod geometry;
pub mod keyframes;
pub mod load;
pub mod sensors;
pub mod urdf;

pub use format::{BudgetClock, ShapeSpec};
pub use geometry::{LinkGeometry, PackagePath, Shape};
pub use load::{
    BalanceCheck, CollisionOptions, Drive, FreeBody, Location, MotorSettings, Push, Scene,
    SceneController, SceneError, SceneObstacle, ScenePath, SceneRobot, Settings, TaskCheck,
    TaskCurve, load_scene, load_scene_with, parse_scene, parse_scene_with,
};
pub use urdf::{JointModel, RobotModel, UrdfError};
