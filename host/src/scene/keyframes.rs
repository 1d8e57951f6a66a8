//! Pose interpolation between keyed waypoints: one piece of code serves both
//! moving-obstacle trajectories (keyed by time) and path objects (keyed by
//! arc-length fraction).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// How poses between keys are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// Piecewise-linear positions, slerp at constant rate.
    Linear,
    /// Cubic Hermite positions with Catmull-Rom tangents (C¹; zero velocity
    /// at the ends of a non-looping sequence) and slerp eased by smoothstep.
    Smooth,
}

/// A sequence of poses at strictly increasing keys.
#[derive(Debug, Clone)]
pub struct Keyframes {
    keys: Vec<f64>,
    poses: Vec<Isometry3<f64>>,
    interpolation: Interpolation,
    looping: bool,
}

impl Keyframes {
    /// Builds the sequence. `keys` must be strictly increasing and as long as
    /// `poses` (at least one); the caller validates this and reports errors.
    pub fn new(
        keys: Vec<f64>,
        poses: Vec<Isometry3<f64>>,
        interpolation: Interpolation,
        looping: bool,
    ) -> Self {
        debug_assert_eq!(keys.len(), poses.len());
        debug_assert!(keys.windows(2).all(|w| w[0] < w[1]));
        Keyframes {
            keys,
            poses,
            interpolation,
            looping,
        }
    }

    /// The same poses with keys scaled to span [0, `span`] (a path's
    /// arc-length fractions as times), looping or not.
    pub fn retimed(&self, span: f64, looping: bool) -> Keyframes {
        let (first, last) = (self.first_key(), self.last_key());
        let scale = if last > first {
            span / (last - first)
        } else {
            0.0
        };
        Keyframes {
            keys: self.keys.iter().map(|k| (k - first) * scale).collect(),
            poses: self.poses.clone(),
            interpolation: self.interpolation,
            looping,
        }
    }

    /// The first key.
    pub fn first_key(&self) -> f64 {
        self.keys[0]
    }

    /// The last key.
    pub fn last_key(&self) -> f64 {
        self.keys[self.keys.len() - 1]
    }

    /// The pose at `key`: clamped to the ends, or wrapped when looping.
    pub fn sample(&self, key: f64) -> Isometry3<f64> {
        let n = self.keys.len();
        if n == 1 {
            return self.poses[0];
        }
        let (first, last) = (self.first_key(), self.last_key());
        let key = if self.looping {
            first + (key - first).rem_euclid(last - first)
        } else {
            key.clamp(first, last)
        };
        // Segment i spans keys[i]..keys[i + 1].
        let i = match self.keys.partition_point(|&k| k <= key) {
            0 => 0,
            p => (p - 1).min(n - 2),
        };
        let (k0, k1) = (self.keys[i], self.keys[i + 1]);
        let u = ((key - k0) / (k1 - k0)).clamp(0.0, 1.0);
        let (a, b) = (&self.poses[i], &self.poses[i + 1]);
        let (position, rotation) = match self.interpolation {
            Interpolation::Linear => (
                a.translation.vector.lerp(&b.translation.vector, u),
                a.rotation.slerp(&b.rotation, u),
            ),
            Interpolation::Smooth => {
                let h = k1 - k0;
                let m0 = self.tangent(i) * h;
                let m1 = self.tangent(i + 1) * h;
                let (u2, u3) = (u * u, u * u * u);
                let p = a.translation.vector * (2.0 * u3 - 3.0 * u2 + 1.0)
                    + m0 * (u3 - 2.0 * u2 + u)
                    + b.translation.vector * (-2.0 * u3 + 3.0 * u2)
                    + m1 * (u3 - u2);
                let eased = u2 * (3.0 - 2.0 * u);
                (p, a.rotation.slerp(&b.rotation, eased))
            }
        };
        Isometry3::from_parts(Translation3::from(position), rotation)
    }

    /// Catmull-Rom tangent (d position / d key) at waypoint `i`.
    fn tangent(&self, i: usize) -> Vector3<f64> {
        let n = self.keys.len();
        let at = |j: usize| self.poses[j].translation.vector;
        let (prev, next) = if i > 0 && i + 1 < n {
            (i - 1, i + 1)
        } else if self.looping && n > 2 {
            // The first and last waypoints are the same instant of the loop.
            (n - 2, 1)
        } else {
            return Vector3::zeros();
        };
        let span = if prev < next {
            self.keys[next] - self.keys[prev]
        } else {
            (self.keys[n - 1] - self.keys[prev]) + (self.keys[next] - self.keys[0])
        };
        (at(next) - at(prev)) / span
    }
}

/// A robot's joint positions at strictly increasing times, linear in
/// between and held before the first and after the last: a scene
/// robot's `trajectory`, or a plan a plugin published.
#[derive(Debug, Clone, PartialEq)]
pub struct JointPath {
    times: Vec<f64>,
    /// One row of joint positions per time, flattened.
    positions: Vec<f64>,
    joints: usize,
}

impl JointPath {
    /// Builds the path; the times must be finite and strictly increasing
    /// (at least one) and `positions` hold `times.len()` rows of `joints`
    /// values, or the error says what is wrong.
    pub fn new(times: Vec<f64>, positions: Vec<f64>, joints: usize) -> Result<Self, String> {
        if times.is_empty() {
            return Err("a joint path needs at least one time".into());
        }
        if positions.len() != times.len() * joints {
            return Err(format!(
                "{} times need {} joint values ({joints} per time), not {}",
                times.len(),
                times.len() * joints,
                positions.len()
            ));
        }
        if let Some(bad) = times.iter().chain(&positions).find(|x| !x.is_finite()) {
            return Err(format!("a joint path holds {bad}"));
        }
        if let Some(w) = times.windows(2).find(|w| w[0] >= w[1]) {
            return Err(format!(
                "times must increase: {} is followed by {}",
                w[0], w[1]
            ));
        }
        Ok(JointPath {
            times,
            positions,
            joints,
        })
    }

    /// A path that stays at `q`.
    pub fn still(q: &[f64]) -> Self {
        JointPath {
            times: vec![0.0],
            positions: q.to_vec(),
            joints: q.len(),
        }
    }

    /// The joint positions at time `t`, written into `q`.
    pub fn sample_into(&self, t: f64, q: &mut [f64]) {
        let n = self.joints;
        let row = |i: usize| &self.positions[i * n..(i + 1) * n];
        let i = self.times.partition_point(|&ti| ti <= t);
        if i == 0 {
            q.copy_from_slice(row(0));
        } else if i == self.times.len() {
            q.copy_from_slice(row(i - 1));
        } else {
            let (t0, t1) = (self.times[i - 1], self.times[i]);
            let u = (t - t0) / (t1 - t0);
            for ((x, a), b) in q.iter_mut().zip(row(i - 1)).zip(row(i)) {
                *x = a + (b - a) * u;
            }
        }
    }

    /// Makes this a path that stays at `q` (reusing its buffers).
    pub fn hold(&mut self, q: &[f64]) {
        self.times.clear();
        self.times.push(0.0);
        self.positions.clear();
        self.positions.extend_from_slice(q);
        self.joints = q.len();
    }

    /// Joint values per time.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// The rows of joint positions, in time order.
    pub fn rows(&self) -> impl Iterator<Item = &[f64]> {
        self.positions.chunks(self.joints.max(1))
    }

    /// The time of the last row, s.
    pub fn end_time(&self) -> f64 {
        self.times[self.times.len() - 1]
    }
}

/// Roll-pitch-yaw (URDF convention) to a unit quaternion.
pub fn rpy_to_rotation(rpy: [f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64) -> Isometry3<f64> {
        Isometry3::translation(x, 0.0, 0.0)
    }

    #[test]
    fn a_joint_path_interpolates_linearly_holds_its_ends_and_refuses_bad_input() {
        let path = JointPath::new(vec![1.0, 3.0], vec![0.0, 10.0, 2.0, -10.0], 2).unwrap();
        let mut q = [0.0; 2];
        path.sample_into(2.5, &mut q);
        assert_eq!(q, [1.5, -5.0]);
        path.sample_into(0.0, &mut q);
        assert_eq!(q, [0.0, 10.0]);
        path.sample_into(7.0, &mut q);
        assert_eq!(q, [2.0, -10.0]);
        assert!(JointPath::new(vec![1.0, 1.0], vec![0.0; 4], 2).is_err());
        assert!(JointPath::new(vec![1.0], vec![0.0; 3], 2).is_err());
        assert!(JointPath::new(vec![0.0], vec![f64::NAN], 1).is_err());
    }

    #[test]
    fn linear_interpolates_halfway_and_clamps_outside() {
        let k = Keyframes::new(
            vec![0.0, 2.0],
            vec![at(0.0), at(4.0)],
            Interpolation::Linear,
            false,
        );
        assert!((k.sample(1.0).translation.x - 2.0).abs() < 1e-12);
        assert_eq!(k.sample(-5.0).translation.x, 0.0);
        assert_eq!(k.sample(9.0).translation.x, 4.0);
    }

    #[test]
    fn looping_wraps_by_the_period() {
        let k = Keyframes::new(
            vec![0.0, 1.0, 2.0],
            vec![at(0.0), at(1.0), at(0.0)],
            Interpolation::Linear,
            true,
        );
        assert!((k.sample(2.5).translation.x - 0.5).abs() < 1e-12);
        assert!((k.sample(-0.5).translation.x - 0.5).abs() < 1e-12);
    }

    #[test]
    fn smooth_starts_and_ends_at_rest_and_passes_waypoints() {
        let k = Keyframes::new(
            vec![0.0, 1.0, 3.0],
            vec![at(0.0), at(1.0), at(5.0)],
            Interpolation::Smooth,
            false,
        );
        // Waypoints are interpolated exactly.
        assert!((k.sample(1.0).translation.x - 1.0).abs() < 1e-12);
        // Velocity by central differences: ~0 at the start, and continuous
        // across the middle waypoint (C¹).
        let v =
            |t: f64| (k.sample(t + 1e-6).translation.x - k.sample(t - 1e-6).translation.x) / 2e-6;
        assert!(v(1e-6).abs() < 1e-4);
        let (left, right) = (v(1.0 - 1e-4), v(1.0 + 1e-4));
        assert!((left - right).abs() < 1e-2, "{left} vs {right}");
        // The tangent at the middle is (5 - 0) / (3 - 0), by hand.
        assert!((v(1.0) - 5.0 / 3.0).abs() < 1e-3);
    }

    #[test]
    fn rotation_slerps_at_constant_rate() {
        let a = Isometry3::identity();
        let b = Isometry3::from_parts(Translation3::identity(), rpy_to_rotation([0.0, 0.0, 1.0]));
        let k = Keyframes::new(vec![0.0, 1.0], vec![a, b], Interpolation::Linear, false);
        let yaw = k.sample(0.25).rotation.euler_angles().2;
        assert!((yaw - 0.25).abs() < 1e-12);
    }
}
