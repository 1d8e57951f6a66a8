//! The simulation lifecycle: creating instances, the offline phase, the
//! step loop, and collecting reports.

mod session;
pub mod verify;

pub use session::{Session, SessionError, SessionOptions, instance_seed};
pub use verify::{RobotVerdict, Verifier};
