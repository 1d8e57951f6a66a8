//! The simulation lifecycle: creating instances, the offline phase, the
//! step loop, and collecting reports.

pub mod report;
mod session;

pub use report::{RunOutcome, RunReport, TimingReport};
pub use session::{Session, SessionError, SessionOptions, instance_seed};
