//! Termination conditions: a wall-clock deadline, an iteration limit, and
//! the host's stop (the message's budget spent, or the user's stop),
//! whichever comes first.

use std::time::{Duration, Instant};

use gantry_plugin_api::prelude::{Host, PlanStop};

/// What the host says about going on, polled once per iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HostStop {
    /// Go on.
    Go,
    /// The message's time budget is spent.
    BudgetSpent,
    /// The user stopped the run.
    Cancelled,
}

impl HostStop {
    /// What `host` says now: its `should_stop()`, told apart by whether the
    /// message's budget is left.
    pub fn of(host: &Host<'_, '_>) -> Self {
        if !host.should_stop() {
            HostStop::Go
        } else if host.remaining_budget() > 0.0 {
            HostStop::Cancelled
        } else {
            HostStop::BudgetSpent
        }
    }
}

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

    /// Whether to stop before the next iteration (counting it when not).
    /// An iteration limit alone makes runs repeatable bit for bit, whatever
    /// the machine's speed: a run that reaches it did exactly that many.
    pub fn next(&mut self, host: HostStop) -> bool {
        let reason = match host {
            HostStop::Cancelled => Some(PlanStop::Cancelled),
            HostStop::BudgetSpent => Some(PlanStop::TimeLimit),
            HostStop::Go if self.max_iterations.is_some_and(|m| self.iterations >= m) => {
                Some(PlanStop::IterationLimit)
            }
            HostStop::Go if self.deadline.is_some_and(|d| Instant::now() >= d) => {
                Some(PlanStop::TimeLimit)
            }
            HostStop::Go => None,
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

    /// What stopped the search ([`PlanStop::Finished`] while nothing has:
    /// the planner ended by itself); the message's budget counts as the
    /// time limit.
    pub fn stopped_by(&self) -> PlanStop {
        self.stopped_by
    }

    /// Iterations begun so far.
    pub fn iterations(&self) -> u64 {
        self.iterations
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stops_at_the_first_limit_reached_and_names_it() {
        let mut by_count = Termination::new(None, Some(3));
        let stops: Vec<bool> = (0..5).map(|_| by_count.next(HostStop::Go)).collect();
        assert_eq!(stops, [false, false, false, true, true]);
        assert_eq!(by_count.iterations(), 3);
        assert_eq!(by_count.stopped_by(), PlanStop::IterationLimit);
        let mut by_user = Termination::new(Some(Duration::from_secs(60)), None);
        assert!(!by_user.next(HostStop::Go) && by_user.next(HostStop::Cancelled));
        assert_eq!(by_user.stopped_by(), PlanStop::Cancelled);
        let mut by_budget = Termination::new(None, None);
        assert!(by_budget.next(HostStop::BudgetSpent));
        assert_eq!(by_budget.stopped_by(), PlanStop::TimeLimit);
        let mut by_time = Termination::new(Some(Duration::ZERO), Some(1000));
        assert!(by_time.next(HostStop::Go));
        assert_eq!(by_time.iterations(), 0);
        assert_eq!(by_time.stopped_by(), PlanStop::TimeLimit);
    }
}
