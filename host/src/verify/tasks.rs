//! The scene's `[[task_check]]`s on an executed run: how far a link (or
//! the centroid of several robots' links) strays from its circle or path,
//! and how much of it was done.

use nalgebra::Vector3;

use crate::scene::{TaskCheck, TaskCurve};

/// What the checks found for one `[[task_check]]`.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskVerdict {
    /// "robot/link", or "a+b+c/link" for a centroid.
    pub label: String,
    /// The robots it checks, by scene index.
    pub robots: Vec<usize>,
    /// The largest distance from the curve, m.
    pub max_error: f64,
    /// The tolerance, m.
    pub tolerance: f64,
    /// How much of the task was done at the last instant: the fraction of
    /// the circle gone round (net), or of the path's length reached.
    pub progress: f64,
    /// Circles: the angle at the last instant, rad.
    last_angle: Option<f64>,
    /// Circles: the net angle gone round, rad.
    turned: f64,
    /// Paths: the distance from the path's end at the last instant, m
    /// (infinite for circles).
    end_distance: f64,
    /// When the task point first strayed past the tolerance, s.
    pub first_off: Option<f64>,
    /// The last instant observed, s.
    pub last_time: f64,
}

impl TaskVerdict {
    /// Whether the task was met: within the tolerance all along, and done
    /// (all the way round, or at the path's end within the tolerance).
    pub fn passed(&self) -> bool {
        self.max_error <= self.tolerance
            && (self.progress >= 1.0 - 1e-3 || self.end_distance <= self.tolerance)
    }

    pub(super) fn new(check: &TaskCheck) -> Self {
        TaskVerdict {
            label: check.label.clone(),
            robots: check.links.iter().map(|(r, _)| *r).collect(),
            max_error: 0.0,
            tolerance: check.tolerance,
            progress: 0.0,
            last_angle: None,
            turned: 0.0,
            end_distance: f64::INFINITY,
            first_off: None,
            last_time: 0.0,
        }
    }

    /// When it failed: the first instant off the curve, or the end of the
    /// run for a task left undone; `None` while it passes.
    pub fn failed_at(&self) -> Option<f64> {
        if self.passed() {
            None
        } else {
            Some(self.first_off.unwrap_or(self.last_time))
        }
    }

    /// Takes the task point `p` at instant `t`.
    pub(super) fn observe(&mut self, curve: &TaskCurve, t: f64, p: Vector3<f64>) {
        self.last_time = t;
        self.trace(curve, p);
        if self.max_error > self.tolerance && self.first_off.is_none() {
            self.first_off = Some(t);
        }
    }

    fn trace(&mut self, curve: &TaskCurve, p: Vector3<f64>) {
        match curve {
            TaskCurve::Circle {
                center,
                radius,
                normal,
            } => {
                let d = p - center;
                let axial = d.dot(normal);
                let radial = d - normal * axial;
                let error = (axial * axial + (radial.norm() - radius).powi(2)).sqrt();
                self.max_error = self.max_error.max(error);
                // The angle in the circle's plane, unwrapped.
                let u = normal.cross(&Vector3::x());
                let u = if u.norm() > 1e-6 {
                    u
                } else {
                    normal.cross(&Vector3::y())
                }
                .normalize();
                let v = normal.cross(&u);
                let angle = radial.dot(&v).atan2(radial.dot(&u));
                if let Some(last) = self.last_angle {
                    let tau = std::f64::consts::TAU;
                    self.turned += (angle - last + std::f64::consts::PI).rem_euclid(tau)
                        - std::f64::consts::PI;
                }
                self.last_angle = Some(angle);
                self.progress = self.turned.abs() / std::f64::consts::TAU;
            }
            TaskCurve::Path { points, .. } => {
                let (error, fraction) = nearest_on_polyline(points, &p);
                self.max_error = self.max_error.max(error);
                self.progress = fraction;
                self.end_distance = (points[points.len() - 1] - p).norm();
            }
        }
    }
}

/// The distance from `p` to a polyline and the arc-length fraction of its
/// nearest point.
fn nearest_on_polyline(points: &[Vector3<f64>], p: &Vector3<f64>) -> (f64, f64) {
    let lengths: Vec<f64> = points.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let total: f64 = lengths.iter().sum();
    let (mut best, mut fraction, mut walked) = (f64::INFINITY, 0.0, 0.0);
    for (w, length) in points.windows(2).zip(&lengths) {
        let along = if *length > 0.0 {
            ((p - w[0]).dot(&(w[1] - w[0])) / (length * length)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let distance = (w[0] + (w[1] - w[0]) * along - p).norm();
        if distance < best {
            best = distance;
            fraction = if total > 0.0 {
                (walked + along * length) / total
            } else {
                1.0
            };
        }
        walked += length;
    }
    (best, fraction)
}
