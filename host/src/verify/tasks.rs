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
    /// The largest distance from the curve, m (for a point to reach: the
    /// distance from it at the last instant).
    pub max_error: f64,
    /// The tolerance, m.
    pub tolerance: f64,
    /// With a per-axis tolerance: the largest max_i |offset_i| / Δ_i(s)
    /// over the run (1 is the tolerance).
    pub max_axis_ratio: Option<f64>,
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
    /// Whether the task is a point to reach (no curve to stay on).
    point: bool,
    /// The last instant observed, s.
    pub last_time: f64,
}

impl TaskVerdict {
    /// Whether the task was met: within the tolerance all along, and done
    /// (all the way round, or at the path's end within the tolerance).
    pub fn passed(&self) -> bool {
        self.within() && (self.progress >= 1.0 - 1e-3 || self.end_distance <= self.tolerance)
    }

    /// Whether the task point stayed within the tolerance: per axis, or
    /// within the distance.
    fn within(&self) -> bool {
        if self.point {
            return true;
        }
        match self.max_axis_ratio {
            Some(ratio) => ratio <= 1.0,
            None => self.max_error <= self.tolerance,
        }
    }

    pub(super) fn new(check: &TaskCheck) -> Self {
        TaskVerdict {
            label: check.label.clone(),
            robots: check.links.iter().map(|(r, _)| *r).collect(),
            max_error: 0.0,
            tolerance: check.tolerance,
            max_axis_ratio: check.per_axis.as_ref().map(|_| 0.0),
            progress: 0.0,
            last_angle: None,
            turned: 0.0,
            end_distance: f64::INFINITY,
            first_off: None,
            last_time: 0.0,
            point: matches!(check.curve, TaskCurve::Point(_)),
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
    pub(super) fn observe(&mut self, check: &TaskCheck, t: f64, p: Vector3<f64>) {
        self.last_time = t;
        self.trace(check, p);
        if !self.within() && self.first_off.is_none() {
            self.first_off = Some(t);
        }
    }

    fn trace(&mut self, check: &TaskCheck, p: Vector3<f64>) {
        match &check.curve {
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
            TaskCurve::Point(at) => {
                self.end_distance = (p - at).norm();
                self.max_error = self.end_distance;
                self.progress = f64::from(u8::from(self.end_distance <= self.tolerance));
            }
            TaskCurve::Path { points, .. } => {
                let nearest = nearest_on_polyline(points, &p);
                self.max_error = self.max_error.max(nearest.distance);
                self.progress = nearest.fraction;
                let end = points[points.len() - 1];
                self.end_distance = (end - p).norm();
                if let (Some(keys), Some(ratio)) = (&check.per_axis, &mut self.max_axis_ratio) {
                    // Inside the tolerance box of some point of the path:
                    // the least, over the path's points and the nearest
                    // one, of max_i |offset_i| / Δ_i(s).
                    let pieces = (points.len() - 1).max(1) as f64;
                    let box_ratio = |at: &Vector3<f64>, s: f64| {
                        let allowed = TaskCheck::per_axis_at(keys, s);
                        (p - at)
                            .iter()
                            .zip(allowed.iter())
                            .map(|(o, d)| match (*o == 0.0, *d > 0.0) {
                                (true, _) => 0.0,
                                (false, true) => o.abs() / d,
                                (false, false) => f64::INFINITY,
                            })
                            .fold(0.0, f64::max)
                    };
                    let best = points
                        .iter()
                        .enumerate()
                        .map(|(i, at)| box_ratio(at, i as f64 / pieces))
                        .fold(box_ratio(&nearest.point, nearest.s), f64::min);
                    *ratio = ratio.max(best);
                    // At the end within the end's tolerance box counts as
                    // done.
                    let at_end = TaskCheck::per_axis_at(keys, 1.0);
                    let inside = (end - p)
                        .iter()
                        .zip(at_end.iter())
                        .all(|(o, d)| o.abs() <= *d);
                    self.end_distance = if inside { 0.0 } else { f64::INFINITY };
                }
            }
        }
    }
}

/// The nearest point of a polyline.
struct Nearest {
    /// Its distance from the point asked about, m.
    distance: f64,
    /// The arc-length fraction of the polyline up to it.
    fraction: f64,
    /// The polyline's parameter there, with its points at equal steps of s
    /// from 0 to 1.
    s: f64,
    /// The point itself.
    point: Vector3<f64>,
}

/// The point of a polyline nearest to `p`.
fn nearest_on_polyline(points: &[Vector3<f64>], p: &Vector3<f64>) -> Nearest {
    let lengths: Vec<f64> = points.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let total: f64 = lengths.iter().sum();
    let pieces = lengths.len().max(1) as f64;
    let mut best = Nearest {
        distance: f64::INFINITY,
        fraction: 0.0,
        s: 0.0,
        point: points[0],
    };
    let mut walked = 0.0;
    for (i, (w, length)) in points.windows(2).zip(&lengths).enumerate() {
        let along = if *length > 0.0 {
            ((p - w[0]).dot(&(w[1] - w[0])) / (length * length)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let point = w[0] + (w[1] - w[0]) * along;
        let distance = (point - p).norm();
        if distance < best.distance {
            best = Nearest {
                distance,
                fraction: if total > 0.0 {
                    (walked + along * length) / total
                } else {
                    1.0
                },
                s: (i as f64 + along) / pieces,
                point,
            };
        }
        walked += length;
    }
    best
}
