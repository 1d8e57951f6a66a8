//! What a run leaves behind: the run report (and, later, recordings).

pub mod report;

pub use report::{RunOutcome, RunReport, TimingReport};
