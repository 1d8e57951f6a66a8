//! When a built-in planner stops, as OMPL's termination conditions say:
//! a time limit, an iteration limit or the caller's stop, whichever comes
//! first. A planner that stops on its iteration limit (a time limit it
//! does not reach) does the same work on any machine, so it returns the
//! same path.

use std::time::Duration;

/// How a planning call ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanStatus {
    /// A path that reaches the goal exactly.
    ExactSolution,
    /// The start is outside the joint limits or in collision.
    InvalidStart,
    /// The goal is outside the joint limits or in collision.
    InvalidGoal,
    /// A termination condition ended the search before a path was found
    /// ([`PlanResult::stopped_by`](super::PlanResult::stopped_by) says
    /// which; OMPL's TIMEOUT).
    Timeout,
}

impl PlanStatus {
    /// The status as the CLI and reports spell it.
    pub fn as_str(self) -> &'static str {
        match self {
            PlanStatus::ExactSolution => "exact_solution",
            PlanStatus::InvalidStart => "invalid_start",
            PlanStatus::InvalidGoal => "invalid_goal",
            PlanStatus::Timeout => "timeout",
        }
    }
}

pub use gantry_plugin_api::termination::Stop;
use gantry_plugin_api::termination::{Caller, Termination as Condition};

/// A built-in planner's termination condition (the one plugins' searches
/// use too), with the caller's stop as a function polled once per
/// iteration.
pub struct Termination<'a> {
    condition: Condition,
    cancelled: &'a dyn Fn() -> bool,
}

impl<'a> Termination<'a> {
    /// Stops after `time_limit`, after `max_iterations` (if any), or when
    /// `cancelled` says so; the clock starts now.
    pub fn new(
        time_limit: Duration,
        max_iterations: Option<u64>,
        cancelled: &'a dyn Fn() -> bool,
    ) -> Self {
        Termination {
            condition: Condition::new(Some(time_limit), max_iterations),
            cancelled,
        }
    }

    /// Whether to stop before the next iteration; counts it otherwise.
    pub fn should_stop(&mut self) -> bool {
        let caller = if (self.cancelled)() {
            Caller::Cancelled
        } else {
            Caller::Go
        };
        self.condition.next(caller)
    }

    /// Iterations begun so far.
    pub fn iterations(&self) -> u64 {
        self.condition.iterations()
    }

    /// What stopped the search ([`Stop::Finished`] until a condition fired).
    pub fn stopped_by(&self) -> Stop {
        self.condition.stopped_by()
    }

    /// Wall-clock time since the start, s.
    pub fn seconds(&self) -> f64 {
        self.condition.seconds()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_callers_stop_ends_the_search() {
        let now = || true;
        let mut by_caller = Termination::new(Duration::from_secs(60), None, &now);
        assert!(by_caller.should_stop());
        assert_eq!(by_caller.stopped_by(), Stop::Cancelled);
        let never = || false;
        let mut by_count = Termination::new(Duration::from_secs(60), Some(2), &never);
        assert!(!by_count.should_stop() && !by_count.should_stop() && by_count.should_stop());
        assert_eq!(
            (by_count.iterations(), by_count.stopped_by()),
            (2, Stop::IterationLimit)
        );
    }
}
