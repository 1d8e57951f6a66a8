//! Termination conditions: a wall-clock deadline, an iteration limit, and
//! the host's own stop flag, whichever comes first.

use std::time::{Duration, Instant};

use gantry_plugin_api::prelude::PlanStop;

/// When a planner stops.
#[derive(Debug, Clone, Copy)]
pub struct Termination {
    deadline: Option<Instant>,
    max_iterations: Option<u64>,
    iterations: u64,
    stopped_by: PlanStop,
}

impl Termination {
    /// Stop after `time` (if any) or `max_iterations` (if any).
    pub fn new(time: Option<Duration>, max_iterations: Option<u64>) -> Self {
        Termination {
            deadline: time.map(|t| Instant::now() + t),
            max_iterations,
            iterations: 0,
            stopped_by: PlanStop::Finished,
        }
    }

    /// Counts one iteration and says whether to stop now (`host_stop`: the
    /// host's `should_stop()`). An iteration limit alone makes runs
    /// repeatable bit for bit, whatever the machine's speed.
    pub fn next(&mut self, host_stop: bool) -> bool {
        self.iterations += 1;
        let reason = if host_stop {
            Some(PlanStop::Cancelled)
        } else if self.max_iterations.is_some_and(|m| self.iterations > m) {
            Some(PlanStop::IterationLimit)
        } else if self.deadline.is_some_and(|d| Instant::now() >= d) {
            Some(PlanStop::TimeLimit)
        } else {
            None
        };
        if let Some(reason) = reason {
            self.stopped_by = reason;
        }
        reason.is_some()
    }

    /// What stopped the search ([`PlanStop::Finished`] while nothing has:
    /// the planner ended by itself). `host_stop` covers both the host's
    /// budget and the user's stop, reported as `Cancelled`.
    pub fn stopped_by(&self) -> PlanStop {
        self.stopped_by
    }

    /// Iterations counted so far.
    pub fn iterations(&self) -> u64 {
        self.iterations
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stops_at_the_first_limit_reached() {
        let mut by_count = Termination::new(None, Some(3));
        let stops: Vec<bool> = (0..5).map(|_| by_count.next(false)).collect();
        assert_eq!(stops, [false, false, false, true, true]);
        assert_eq!(by_count.stopped_by(), PlanStop::IterationLimit);
        let mut by_host = Termination::new(Some(Duration::from_secs(60)), None);
        assert!(!by_host.next(false) && by_host.next(true));
        assert_eq!(by_host.stopped_by(), PlanStop::Cancelled);
        let mut by_time = Termination::new(Some(Duration::ZERO), Some(1000));
        assert!(by_time.next(false));
        assert_eq!(by_time.iterations(), 1);
        assert_eq!(by_time.stopped_by(), PlanStop::TimeLimit);
    }
}
