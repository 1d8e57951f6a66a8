//! The hand tasks: a point to reach (y*(t_f)), a path to follow (y*(s),
//! its timing the planner's) and a trajectory to follow (y*(t)), and what
//! each asks of the hand during one primitive.

use gantry_planning_kit::task::TaskPath;
use gantry_plugin_api::prelude::nalgebra::{Vector2, Vector3};

use crate::body::HandTarget;

/// Which task.
#[derive(Debug, Clone, PartialEq)]
pub enum TaskKind {
    /// Reach `Task::target` once, anywhere in time.
    Point,
    /// Follow the path, at the planner's pace.
    Path,
    /// Follow the path from `start` for `duration` seconds, at constant
    /// pace in s.
    Trajectory {
        /// When the hand must be at y*(0), s.
        start: f64,
        /// How long the path takes, s.
        duration: f64,
    },
}

/// The task and how it is done.
#[derive(Debug, Clone)]
pub struct Task {
    /// Which.
    pub kind: TaskKind,
    /// The point (point tasks).
    pub target: Vector3<f64>,
    /// The path (path and trajectory tasks).
    pub path: Option<TaskPath>,
    /// The hand is on the task within this distance, m.
    pub tolerance: f64,
    /// The hand's speed toward a point, m/s.
    pub hand_speed: f64,
    /// The hand reaches for a point once the CoM is this close to it
    /// (horizontally), m ...
    pub engage: f64,
    /// ... and the hand this close, m.
    pub reach: f64,
}

/// How far a vertex has come with the task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Path parameter reached, once the hand is on the path.
    pub s: Option<f64>,
    /// Done.
    pub reached: bool,
}

impl Task {
    /// Where the hand is going next: the point, the path's start, or the
    /// path at `progress`.
    pub fn goal(&self, progress: &Progress) -> Vector3<f64> {
        match (&self.path, progress.s) {
            (Some(path), Some(s)) => path.position(s),
            (Some(path), None) => path.position(0.0),
            (None, _) => self.target,
        }
    }

    /// The path parameter a trajectory asks for at time `t`.
    fn scheduled(&self, t: f64) -> Option<f64> {
        match self.kind {
            TaskKind::Trajectory { start, duration } => {
                Some(((t - start) / duration).clamp(0.0, 1.0))
            }
            _ => None,
        }
    }

    /// The path's length (0 for a point).
    pub fn length(&self) -> f64 {
        self.path.as_ref().map_or(0.0, TaskPath::length)
    }

    /// The hand reference during a primitive of `duration` from time `t0`
    /// with the hand at `hand0` and the CoM at `com0`; `ds` is the path
    /// advance the planner chose (path tasks). Returns the reference and
    /// the tolerance it must be kept within (none while approaching).
    pub fn reference(
        &self,
        progress: &Progress,
        t0: f64,
        duration: f64,
        ds: f64,
        hand0: Vector3<f64>,
        com0: Vector2<f64>,
    ) -> (Box<dyn Fn(f64) -> HandTarget + '_>, Option<f64>) {
        let path = self.path.as_ref();
        match (progress.s, &self.kind) {
            (Some(s0), TaskKind::Path) => {
                let path = path.expect("path tasks have a path");
                let f = move |tau: f64| Some(path.position((s0 + ds * tau / duration).min(1.0)));
                (Box::new(f), Some(self.tolerance))
            }
            (Some(_), TaskKind::Trajectory { .. }) => {
                let path = path.expect("trajectory tasks have a path");
                let f =
                    move |tau: f64| Some(path.position(self.scheduled(t0 + tau).unwrap_or(1.0)));
                (Box::new(f), Some(self.tolerance))
            }
            _ => {
                let goal = self.goal(progress);
                let offset = goal - hand0;
                let far = offset.norm();
                let near = (com0 - goal.xy()).norm() <= self.engage && far <= self.reach;
                let speed = self.hand_speed;
                let f = move |tau: f64| {
                    near.then(|| {
                        let u = if far > 0.0 {
                            (speed * tau / far).min(1.0)
                        } else {
                            1.0
                        };
                        hand0 + offset * u
                    })
                };
                (Box::new(f), None)
            }
        }
    }

    /// The progress after a primitive ending at `t_end` with the hand
    /// `final_error` from its reference (`None`: the hand was free).
    pub fn after(
        &self,
        progress: &Progress,
        t_end: f64,
        ds: f64,
        final_error: Option<f64>,
    ) -> Progress {
        let on = final_error.is_some_and(|e| e <= self.tolerance);
        match (progress.s, &self.kind) {
            (_, _) if progress.reached => *progress,
            (None, TaskKind::Point) => Progress {
                s: None,
                reached: on,
            },
            (None, _) if on => {
                let s = self.scheduled(t_end).unwrap_or(0.0);
                Progress {
                    s: Some(s),
                    reached: s >= 1.0,
                }
            }
            (None, _) => *progress,
            (Some(s0), TaskKind::Path) => {
                let s = (s0 + ds).min(1.0);
                Progress {
                    s: Some(s),
                    reached: s >= 1.0 - 1e-9,
                }
            }
            (Some(_), _) => {
                let s = self.scheduled(t_end).unwrap_or(1.0);
                Progress {
                    s: Some(s),
                    reached: s >= 1.0,
                }
            }
        }
    }
}
