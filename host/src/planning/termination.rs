//! When a built-in planner stops, as OMPL's termination conditions say:
//! a time limit, an iteration limit or the caller's stop, whichever comes
//! first. A planner that stops on its iteration limit (a time limit it
//! does not reach) does the same work on any machine, so it returns the
//! same path.

use std::time::{Duration, Instant};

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

/// What ended a planner's search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The planner stopped by itself: it found a path (an anytime planner
    /// never does), or refused the start or the goal.
    Finished,
    /// The time limit ran out.
    TimeLimit,
    /// The iteration limit was reached.
    IterationLimit,
    /// The caller asked it to stop.
    Cancelled,
}

impl Stop {
    /// The reason as the CLI and reports spell it.
    pub fn as_str(self) -> &'static str {
        match self {
            Stop::Finished => "finished",
            Stop::TimeLimit => "time_limit",
            Stop::IterationLimit => "iteration_limit",
            Stop::Cancelled => "cancelled",
        }
    }
}

/// A planner's termination condition, polled once per iteration.
pub struct Termination<'a> {
    started: Instant,
    time_limit: Duration,
    max_iterations: Option<u64>,
    iterations: u64,
    cancelled: &'a dyn Fn() -> bool,
    stopped_by: Stop,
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
            started: Instant::now(),
            time_limit,
            max_iterations,
            iterations: 0,
            cancelled,
            stopped_by: Stop::Finished,
        }
    }

    /// Whether to stop before the next iteration; counts it otherwise.
    /// The iteration limit is checked first, so a run that reaches it did
    /// exactly that many iterations.
    pub fn should_stop(&mut self) -> bool {
        let stop = if self.max_iterations.is_some_and(|m| self.iterations >= m) {
            Some(Stop::IterationLimit)
        } else if (self.cancelled)() {
            Some(Stop::Cancelled)
        } else if self.started.elapsed() >= self.time_limit {
            Some(Stop::TimeLimit)
        } else {
            None
        };
        match stop {
            Some(reason) => {
                self.stopped_by = reason;
                true
            }
            None => {
                self.iterations += 1;
                false
            }
        }
    }

    /// Iterations begun so far.
    pub fn iterations(&self) -> u64 {
        self.iterations
    }

    /// What stopped the search ([`Stop::Finished`] until a condition fired).
    pub fn stopped_by(&self) -> Stop {
        self.stopped_by
    }

    /// Wall-clock time since the start, s.
    pub fn seconds(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_condition_reached_stops_the_search_and_is_named() {
        let never = || false;
        let mut by_count = Termination::new(Duration::from_secs(60), Some(3), &never);
        let stops: Vec<bool> = (0..5).map(|_| by_count.should_stop()).collect();
        assert_eq!(stops, [false, false, false, true, true]);
        assert_eq!(by_count.iterations(), 3);
        assert_eq!(by_count.stopped_by(), Stop::IterationLimit);
        let now = || true;
        let mut by_caller = Termination::new(Duration::from_secs(60), None, &now);
        assert!(by_caller.should_stop());
        assert_eq!(by_caller.stopped_by(), Stop::Cancelled);
        let mut by_time = Termination::new(Duration::ZERO, Some(1000), &never);
        assert!(by_time.should_stop());
        assert_eq!(by_time.stopped_by(), Stop::TimeLimit);
        assert_eq!(by_time.iterations(), 0);
    }
}
