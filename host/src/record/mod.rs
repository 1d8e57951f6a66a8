//! What a run leaves behind: the run report and the record of every step.

pub mod plots;
pub mod recording;
pub mod report;
pub mod viewer;

pub use recording::{Record, RecordError, Recorder};
pub use report::{RunOutcome, RunReport, TimingReport};
