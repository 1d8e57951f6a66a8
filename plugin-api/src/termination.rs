//! When a search stops, as OMPL's termination conditions say: a time limit,
//! an iteration limit, or the caller's stop (the message's budget spent, or
//! the user's stop), whichever comes first. The host's built-in planners
//! and the plugins' own searches share it. A search that stops on its
//! iteration limit does the same work on any machine, so it finds the same
//! path.

use std::time::{Duration, Instant};

/// What ended a search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The search stopped by itself: it found a path (an anytime search
    /// never does), or refused the start or the goal.
    Finished,
    /// The time limit ran out (or the message's budget).
    TimeLimit,
    /// The iteration limit was reached.
    IterationLimit,
    /// The caller (the user) asked it to stop.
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

/// What the caller says about going on, polled once per iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Caller {
    /// Go on.
    Go,
    /// The message's time budget is spent.
    BudgetSpent,
    /// The user stopped the run.
    Cancelled,
}

/// A search's termination condition.
#[derive(Debug, Clone, Copy)]
pub struct Termination {
    started: Instant,
    deadline: Option<Instant>,
    max_iterations: Option<u64>,
    iterations: u64,
    stopped_by: Stop,
}

impl Termination {
    /// Stops after `time` (if any), after `max_iterations` (if any), or
    /// when the caller says so; the clock starts now.
    pub fn new(time: Option<Duration>, max_iterations: Option<u64>) -> Self {
        let started = Instant::now();
        Termination {
            started,
            deadline: time.and_then(|t| started.checked_add(t)),
            max_iterations,
            iterations: 0,
            stopped_by: Stop::Finished,
        }
    }

    /// Whether to stop before the next iteration, given what the caller
    /// says; counts the iteration otherwise. The iteration limit is checked
    /// first, so a search that reaches it did exactly that many.
    pub fn next(&mut self, caller: Caller) -> bool {
        let reason = if self.max_iterations.is_some_and(|m| self.iterations >= m) {
            Some(Stop::IterationLimit)
        } else {
            match caller {
                Caller::Cancelled => Some(Stop::Cancelled),
                Caller::BudgetSpent => Some(Stop::TimeLimit),
                Caller::Go if self.deadline.is_some_and(|d| Instant::now() >= d) => {
                    Some(Stop::TimeLimit)
                }
                Caller::Go => None,
            }
        };
        match reason {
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
        let mut by_count = Termination::new(None, Some(3));
        let stops: Vec<bool> = (0..5).map(|_| by_count.next(Caller::Go)).collect();
        assert_eq!(stops, [false, false, false, true, true]);
        assert_eq!(by_count.iterations(), 3);
        assert_eq!(by_count.stopped_by(), Stop::IterationLimit);
        let mut by_user = Termination::new(Some(Duration::from_secs(60)), None);
        assert!(!by_user.next(Caller::Go) && by_user.next(Caller::Cancelled));
        assert_eq!(by_user.stopped_by(), Stop::Cancelled);
        let mut by_budget = Termination::new(None, None);
        assert!(by_budget.next(Caller::BudgetSpent));
        assert_eq!(by_budget.stopped_by(), Stop::TimeLimit);
        let mut by_time = Termination::new(Some(Duration::ZERO), Some(1000));
        assert!(by_time.next(Caller::Go));
        assert_eq!(by_time.iterations(), 0);
        assert_eq!(by_time.stopped_by(), Stop::TimeLimit);
        // A huge time limit is no limit, not an overflow.
        let mut endless = Termination::new(Some(Duration::MAX), None);
        assert!(!endless.next(Caller::Go));
    }
}
