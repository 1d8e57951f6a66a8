//! Task paths y_d(s), s ∈ [0, 1], for the end-effector position, with
//! their first and second derivatives in s, and tolerances Δy(s).

use nalgebra::{Unit, UnitQuaternion, Vector3};

/// A desired task path in 3D.
#[derive(Debug, Clone, PartialEq)]
pub enum TaskPath {
    /// From `from` to `to` at constant speed.
    Line {
        /// y_d(0).
        from: Vector3<f64>,
        /// y_d(1).
        to: Vector3<f64>,
    },
    /// A full circle (once round) about `center`, in the plane normal to
    /// `normal`, starting at `center + radius · start` and turning
    /// counter-clockwise about `normal`.
    Circle {
        /// Centre.
        center: Vector3<f64>,
        /// Radius, m.
        radius: f64,
        /// Plane normal.
        normal: Unit<Vector3<f64>>,
        /// Unit direction from the centre to y_d(0) (orthogonal to
        /// `normal`).
        start: Unit<Vector3<f64>>,
    },
    /// Straight segments through the points, s proportional to arc length
    /// (also the form of a sampled scene path); build it with
    /// [`TaskPath::polyline`].
    Polyline {
        /// At least two points.
        points: Vec<Vector3<f64>>,
        /// The arc length from the first point to each point, m.
        cumulative: Vec<f64>,
    },
}

impl TaskPath {
    /// A circle of `radius` about `center` in the plane normal to
    /// `normal`, starting in the direction closest to `toward` (projected
    /// into the plane).
    pub fn circle(
        center: Vector3<f64>,
        radius: f64,
        normal: Vector3<f64>,
        toward: Vector3<f64>,
    ) -> Self {
        let normal = Unit::new_normalize(normal);
        let mut start = toward - normal.into_inner() * toward.dot(&normal);
        if start.norm() < 1e-9 {
            start = normal.cross(&Vector3::x());
            if start.norm() < 1e-9 {
                start = normal.cross(&Vector3::y());
            }
        }
        TaskPath::Circle {
            center,
            radius,
            normal,
            start: Unit::new_normalize(start),
        }
    }

    /// Straight segments through `points` (at least two).
    pub fn polyline(points: Vec<Vector3<f64>>) -> Self {
        let mut cumulative = Vec::with_capacity(points.len());
        let mut walked = 0.0;
        cumulative.push(0.0);
        for w in points.windows(2) {
            walked += (w[1] - w[0]).norm();
            cumulative.push(walked);
        }
        TaskPath::Polyline { points, cumulative }
    }

    /// y_d(s), s clamped to [0, 1].
    pub fn position(&self, s: f64) -> Vector3<f64> {
        let s = s.clamp(0.0, 1.0);
        match self {
            TaskPath::Line { from, to } => from + (to - from) * s,
            TaskPath::Circle {
                center,
                radius,
                normal,
                start,
            } => {
                let (u, v) = (start.into_inner(), normal.cross(start));
                let a = std::f64::consts::TAU * s;
                center + (u * a.cos() + v * a.sin()) * *radius
            }
            TaskPath::Polyline { points, cumulative } => {
                let (i, u) = segment(cumulative, s);
                points[i] + (points[i + 1] - points[i]) * u
            }
        }
    }

    /// dy_d/ds at s.
    pub fn derivative(&self, s: f64) -> Vector3<f64> {
        let s = s.clamp(0.0, 1.0);
        match self {
            TaskPath::Line { from, to } => to - from,
            TaskPath::Circle {
                radius,
                normal,
                start,
                ..
            } => {
                let (u, v) = (start.into_inner(), normal.cross(start));
                let a = std::f64::consts::TAU * s;
                (v * a.cos() - u * a.sin()) * (std::f64::consts::TAU * radius)
            }
            TaskPath::Polyline { points, cumulative } => {
                let (i, _) = segment(cumulative, s);
                let d = points[i + 1] - points[i];
                d / d.norm().max(1e-12) * cumulative[cumulative.len() - 1]
            }
        }
    }

    /// d²y_d/ds² at s (zero on lines and polyline segments).
    pub fn second_derivative(&self, s: f64) -> Vector3<f64> {
        match self {
            TaskPath::Circle { center, .. } => {
                let tau = std::f64::consts::TAU;
                (center - self.position(s)) * (tau * tau)
            }
            _ => Vector3::zeros(),
        }
    }

    /// The total length of the path, m.
    pub fn length(&self) -> f64 {
        match self {
            TaskPath::Line { from, to } => (to - from).norm(),
            TaskPath::Circle { radius, .. } => std::f64::consts::TAU * radius,
            TaskPath::Polyline { cumulative, .. } => cumulative[cumulative.len() - 1],
        }
    }
}

/// The segment of a polyline (by its cumulative lengths) holding
/// arc-length fraction s: (index, fraction along it), by bisection.
fn segment(cumulative: &[f64], s: f64) -> (usize, f64) {
    let total = cumulative[cumulative.len() - 1];
    let along = s * total;
    let last = cumulative.len() - 2;
    let i = cumulative
        .partition_point(|&c| c <= along)
        .saturating_sub(1)
        .min(last);
    let length = cumulative[i + 1] - cumulative[i];
    let u = if length > 0.0 {
        ((along - cumulative[i]) / length).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (i, u)
}

/// The samples s_0 = 0 < s_1 < … < s_N = 1, evenly spaced.
pub fn samples(n: usize) -> Vec<f64> {
    let n = n.max(1);
    (0..=n).map(|i| i as f64 / n as f64).collect()
}

/// A per-component task tolerance Δy(s) ≥ 0 (constant here).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Δy per component, m.
    pub per_component: Vector3<f64>,
}

impl Tolerance {
    /// Whether the task error `e` is within the tolerance.
    pub fn admits(&self, e: &Vector3<f64>) -> bool {
        e.iter()
            .zip(self.per_component.iter())
            .all(|(x, d)| x.abs() <= *d)
    }

    /// max_i |e_i| / Δy_i (∞ when a component with zero tolerance errs).
    pub fn ratio(&self, e: &Vector3<f64>) -> f64 {
        e.iter()
            .zip(self.per_component.iter())
            .map(|(x, d)| {
                if *d > 0.0 {
                    x.abs() / d
                } else if *x == 0.0 {
                    0.0
                } else {
                    f64::INFINITY
                }
            })
            .fold(0.0, f64::max)
    }
}

/// A task tolerance Δy(s) that varies along the path: per-component
/// tolerances at increasing s, linear in between and held beyond the ends
/// (one key: constant).
#[derive(Debug, Clone, PartialEq)]
pub struct ToleranceProfile {
    keys: Vec<(f64, Vector3<f64>)>,
}

impl ToleranceProfile {
    /// The same tolerance all along.
    pub fn constant(per_component: Vector3<f64>) -> Self {
        ToleranceProfile {
            keys: vec![(0.0, per_component)],
        }
    }

    /// Through `keys` (s, Δy) at strictly increasing s, or an error saying
    /// what is wrong.
    pub fn through(keys: Vec<(f64, Vector3<f64>)>) -> Result<Self, String> {
        if keys.is_empty() {
            return Err("a tolerance profile needs at least one (s, Δy)".into());
        }
        if let Some(w) = keys.windows(2).find(|w| w[0].0 >= w[1].0) {
            return Err(format!(
                "its s must increase: {} is followed by {}",
                w[0].0, w[1].0
            ));
        }
        if keys
            .iter()
            .any(|(_, d)| d.iter().any(|x| !(x.is_finite() && *x >= 0.0)))
        {
            return Err("tolerances must be finite and not negative".into());
        }
        Ok(ToleranceProfile { keys })
    }

    /// Δy(s).
    pub fn at(&self, s: f64) -> Tolerance {
        let i = self.keys.partition_point(|(k, _)| *k <= s);
        let per_component = if i == 0 {
            self.keys[0].1
        } else if i == self.keys.len() {
            self.keys[i - 1].1
        } else {
            let ((s0, a), (s1, b)) = (self.keys[i - 1], self.keys[i]);
            a + (b - a) * ((s - s0) / (s1 - s0))
        };
        Tolerance { per_component }
    }
}

/// An orientation task R_d(s), s ∈ [0, 1]: rotations at equal steps of
/// s, slerped in between (one rotation: constant).
#[derive(Debug, Clone, PartialEq)]
pub struct OrientationPath {
    rotations: Vec<UnitQuaternion<f64>>,
}

impl OrientationPath {
    /// Keeps `rotation` all along.
    pub fn constant(rotation: UnitQuaternion<f64>) -> Self {
        OrientationPath {
            rotations: vec![rotation],
        }
    }

    /// Through `rotations` at s = i / (len − 1) (at least one).
    pub fn through(rotations: Vec<UnitQuaternion<f64>>) -> Self {
        assert!(
            !rotations.is_empty(),
            "an orientation path needs a rotation"
        );
        OrientationPath { rotations }
    }

    /// R_d(s), s clamped into [0, 1].
    pub fn at(&self, s: f64) -> UnitQuaternion<f64> {
        let last = self.rotations.len() - 1;
        if last == 0 {
            return self.rotations[0];
        }
        let x = s.clamp(0.0, 1.0) * last as f64;
        let i = (x.floor() as usize).min(last - 1);
        self.rotations[i].slerp(&self.rotations[i + 1], x - i as f64)
    }

    /// The rotation vector from R_d(a) to R_d(b) (world frame), rad.
    pub fn turn(&self, a: f64, b: f64) -> Vector3<f64> {
        (self.at(b) * self.at(a).inverse()).scaled_axis()
    }
}

#[cfg(test)]
mod tests {
    use super::{OrientationPath, ToleranceProfile};

    #[test]
    fn a_tolerance_profile_is_linear_between_its_keys_and_held_beyond() {
        use nalgebra::Vector3;
        let profile = ToleranceProfile::through(vec![
            (0.2, Vector3::repeat(0.01)),
            (0.6, Vector3::new(0.05, 0.01, 0.03)),
        ])
        .unwrap();
        let mid = profile.at(0.4).per_component;
        assert!(
            (mid - Vector3::new(0.03, 0.01, 0.02)).norm() < 1e-12,
            "{mid}"
        );
        assert_eq!(profile.at(0.0).per_component, Vector3::repeat(0.01));
        assert_eq!(
            profile.at(1.0).per_component,
            Vector3::new(0.05, 0.01, 0.03)
        );
        assert!(
            ToleranceProfile::through(vec![(0.5, Vector3::zeros()), (0.5, Vector3::zeros())])
                .is_err()
        );
        assert!(ToleranceProfile::through(vec![(0.5, Vector3::repeat(-1.0))]).is_err());
    }

    #[test]
    fn an_orientation_path_slerps_between_its_rotations() {
        use nalgebra::{UnitQuaternion, Vector3};
        let start = UnitQuaternion::identity();
        let end = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.0);
        let path = OrientationPath::through(vec![start, end]);
        assert!((path.at(0.25).angle() - 0.25).abs() < 1e-12);
        assert!((path.turn(0.0, 0.5) - Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-12);
        assert!(path.at(7.0).angle_to(&end) < 1e-12);
        let still = OrientationPath::constant(end);
        assert_eq!(still.turn(0.1, 0.9), Vector3::zeros());
    }

    use super::*;

    fn paths() -> Vec<TaskPath> {
        vec![
            TaskPath::Line {
                from: Vector3::new(0.1, 0.2, 0.3),
                to: Vector3::new(0.5, -0.2, 0.4),
            },
            TaskPath::circle(
                Vector3::new(0.5, 0.0, 0.4),
                0.1,
                Vector3::new(0.0, 0.3, 1.0),
                Vector3::x(),
            ),
            TaskPath::polyline(vec![
                Vector3::zeros(),
                Vector3::new(0.3, 0.0, 0.0),
                Vector3::new(0.3, 0.4, 0.0),
            ]),
        ]
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let h = 1e-6;
        for path in paths() {
            for s in [0.05, 0.2, 0.41, 0.77, 0.95] {
                let fd = (path.position(s + h) - path.position(s - h)) / (2.0 * h);
                assert!((fd - path.derivative(s)).norm() < 1e-6, "{path:?} at {s}");
                let fd2 = (path.derivative(s + h) - path.derivative(s - h)) / (2.0 * h);
                assert!(
                    (fd2 - path.second_derivative(s)).norm() < 1e-4,
                    "{path:?} at {s}"
                );
            }
        }
    }

    #[test]
    fn a_circle_keeps_its_radius_its_plane_and_closes() {
        let TaskPath::Circle {
            center,
            radius,
            normal,
            ..
        } = paths()[1].clone()
        else {
            unreachable!()
        };
        let path = &paths()[1];
        for s in samples(40) {
            let p = path.position(s);
            assert!(((p - center).norm() - radius).abs() < 1e-12);
            assert!((p - center).dot(&normal).abs() < 1e-12);
        }
        assert!((path.position(0.0) - path.position(1.0)).norm() < 1e-12);
        // Starts toward +x projected into the plane.
        assert!((path.position(0.0) - center).x > 0.09);
        assert!((path.length() - std::f64::consts::TAU * 0.1).abs() < 1e-12);
    }

    #[test]
    fn a_polyline_is_parameterised_by_arc_length() {
        let path = &paths()[2];
        // Length 0.7: s = 3/7 is the corner.
        assert!((path.position(3.0 / 7.0) - Vector3::new(0.3, 0.0, 0.0)).norm() < 1e-12);
        assert!((path.position(1.0) - Vector3::new(0.3, 0.4, 0.0)).norm() < 1e-12);
        assert!((path.derivative(0.2).norm() - 0.7).abs() < 1e-12);
    }

    #[test]
    fn tolerances_admit_and_rate_errors() {
        let t = Tolerance {
            per_component: Vector3::new(0.01, 0.02, 0.0),
        };
        assert!(t.admits(&Vector3::new(0.005, -0.02, 0.0)));
        assert!(!t.admits(&Vector3::new(0.005, 0.0, 1e-9)));
        assert!((t.ratio(&Vector3::new(0.005, -0.01, 0.0)) - 0.5).abs() < 1e-12);
    }
}
