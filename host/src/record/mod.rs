//! What a run leaves on disk besides its report: the record of every
//! step, the replay viewer and the plots.

pub mod plots;
pub mod recording;
pub mod viewer;

pub use recording::{Record, RecordError, Recorder};
