//! How a message's budget is counted (`[simulation] budget`).
//!
//! - `"wall_clock"`: the budget ends at a wall-clock deadline, so a busy
//!   machine cuts a search shorter than an idle one.
//! - `"work"`: the budget is a virtual clock that each host call advances
//!   by a fixed cost for its kind of work ([`Work`]), so the same seed
//!   gives the same run on any machine, idle or busy. The costs are about
//!   what each call takes on one core of a 2020s machine, so a scene's
//!   budgets mean roughly the same in both modes. A wall-clock safety limit
//!   ([`WORK_WALL_FACTOR`] times the budget) still ends a plugin that does
//!   not call the host at all; a run cut by it is logged as not
//!   reproducible.

use std::cell::Cell;
use std::time::{Duration, Instant};

use crate::scene::BudgetClock;

/// With `budget = "work"`, the wall-clock safety limit of a message, as a
/// multiple of its budget (plus [`WORK_WALL_SLACK`]).
pub const WORK_WALL_FACTOR: f64 = 20.0;

/// With `budget = "work"`, wall-clock seconds added to the safety limit.
pub const WORK_WALL_SLACK: f64 = 5.0;

/// A kind of host work and its cost on the work clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Work {
    /// Forward kinematics of one frame or the CoM, a Jacobian or its
    /// derivative: 1 µs.
    Kinematics,
    /// Inverse dynamics or the mass matrix: 3 µs.
    Dynamics,
    /// One collision or distance query of a robot against the world: 10 µs.
    Collision,
    /// `n` configurations checked by an edge check or a built-in planner:
    /// 10 µs each.
    Checks(u64),
    /// `n` iterations of inverse kinematics: 2 µs each.
    IkIterations(u64),
    /// `n` iterations of a built-in planner: 50 µs each.
    PlanIterations(u64),
    /// `n` sensor rays: 0.5 µs each.
    Rays(u64),
}

impl Work {
    /// Its cost on the work clock, s.
    pub fn seconds(self) -> f64 {
        match self {
            Work::Kinematics => 1e-6,
            Work::Dynamics => 3e-6,
            Work::Collision => 1e-5,
            Work::Checks(n) => 1e-5 * n as f64,
            Work::IkIterations(n) => 2e-6 * n as f64,
            Work::PlanIterations(n) => PLAN_ITERATION_SECONDS * n as f64,
            Work::Rays(n) => 5e-7 * n as f64,
        }
    }
}

/// The work-clock cost of one built-in planner iteration, s.
pub const PLAN_ITERATION_SECONDS: f64 = 5e-5;

/// One message's budget as the host serves it.
#[derive(Debug)]
pub struct CallBudget {
    /// The wall-clock end: the budget's end (wall clock), or the safety
    /// limit (work).
    pub deadline: Instant,
    /// With `budget = "work"`: the budget, s, and the work spent so far.
    work: Option<(f64, Cell<f64>)>,
}

impl CallBudget {
    /// A budget of `seconds` counted by `clock`, starting at `started`.
    pub fn new(clock: BudgetClock, started: Instant, seconds: f64) -> Self {
        match clock {
            BudgetClock::WallClock => CallBudget {
                deadline: deadline(started, seconds),
                work: None,
            },
            BudgetClock::Work => CallBudget {
                deadline: deadline(started, seconds * WORK_WALL_FACTOR + WORK_WALL_SLACK),
                work: Some((seconds, Cell::new(0.0))),
            },
        }
    }

    /// A wall-clock budget that ends at `deadline`.
    pub fn until(deadline: Instant) -> Self {
        CallBudget {
            deadline,
            work: None,
        }
    }

    /// Whether the budget is counted in work.
    pub fn counts_work(&self) -> bool {
        self.work.is_some()
    }

    /// Advances the work clock by `work` (nothing on the wall clock).
    pub fn charge(&self, work: Work) {
        if let Some((_, spent)) = &self.work {
            spent.set(spent.get() + work.seconds());
        }
    }

    /// Seconds of budget left: work or wall clock.
    pub fn remaining(&self) -> f64 {
        match &self.work {
            Some((budget, spent)) if !self.safety_limit_reached() => {
                (budget - spent.get()).max(0.0)
            }
            Some(_) => 0.0,
            None => self
                .deadline
                .saturating_duration_since(Instant::now())
                .as_secs_f64(),
        }
    }

    /// Whether the budget is spent.
    pub fn spent(&self) -> bool {
        match &self.work {
            Some((budget, spent)) => spent.get() >= *budget || self.safety_limit_reached(),
            None => Instant::now() >= self.deadline,
        }
    }

    /// With `budget = "work"`: whether the wall-clock safety limit has
    /// passed (the result then depends on the machine).
    pub fn safety_limit_reached(&self) -> bool {
        self.work.is_some() && Instant::now() >= self.deadline
    }
}

/// `start + budget`, saturating for huge budgets.
pub fn deadline(start: Instant, budget: f64) -> Instant {
    Duration::try_from_secs_f64(budget)
        .ok()
        .and_then(|d| start.checked_add(d))
        .unwrap_or_else(|| start + Duration::from_secs(86_400 * 365))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_work_budget_is_spent_by_charged_work_not_by_waiting() {
        let budget = CallBudget::new(BudgetClock::Work, Instant::now(), 1e-4);
        assert!(budget.counts_work() && !budget.spent());
        std::thread::sleep(Duration::from_millis(2));
        // 2 ms of wall clock is twenty times the budget, and it is not spent.
        assert!(!budget.spent());
        assert!((budget.remaining() - 1e-4).abs() < 1e-15);
        for _ in 0..9 {
            budget.charge(Work::Collision);
        }
        assert!(!budget.spent());
        budget.charge(Work::Checks(1));
        assert!(budget.spent());
        assert_eq!(budget.remaining(), 0.0);
    }

    #[test]
    fn a_wall_clock_budget_ignores_work_and_ends_at_its_deadline() {
        let budget = CallBudget::new(BudgetClock::WallClock, Instant::now(), 0.001);
        budget.charge(Work::PlanIterations(1_000_000));
        assert!(!budget.counts_work());
        assert!(budget.remaining() <= 0.001);
        std::thread::sleep(Duration::from_millis(2));
        assert!(budget.spent());
    }

    #[test]
    fn the_work_safety_limit_ends_a_plugin_that_never_calls_the_host() {
        let budget = CallBudget::new(BudgetClock::Work, Instant::now(), 0.0);
        // A zero budget: spent at once by the work clock.
        assert!(budget.spent());
        // Started a minute ago with a 1 s budget: past 20 × 1 + 5 s (on a
        // machine up for over a minute, as the monotonic clock needs).
        if let Some(a_minute_ago) = Instant::now().checked_sub(Duration::from_secs(60)) {
            let long = CallBudget::new(BudgetClock::Work, a_minute_ago, 1.0);
            assert!(long.safety_limit_reached() && long.spent());
            assert_eq!(long.remaining(), 0.0);
        }
    }
}
