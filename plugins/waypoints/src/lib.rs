//! Example Gantry plugin `waypoints`: an offline planner in miniature.
//!
//! In `start` it checks the joint-space waypoints given as a parameter
//! against each robot's joint limits (reporting `InvalidStart` or
//! `InvalidGoal` like a real planner) and times a piecewise-linear path
//! through them, each segment as fast as the slowest joint allows at
//! `speed_scale` of its velocity limit. In `step` it plays the path back.
//! Every robot of the instance follows the same waypoints, from its own
//! start configuration.

use gantry_plugin_api::prelude::*;

settings! {
    /// What a `waypoints` controller is tuned by.
    pub struct WaypointsSettings {
        /// Joint positions, one waypoint after another (a multiple of the
        /// joint count), rad or m.
        waypoints: Vec<f64> = Vec::new(), range(-1e3, 1e3);
        /// Fraction of each joint's velocity limit to move at.
        speed_scale: f64 = 0.5, range(1e-3, 1.0);
        /// A link whose path to draw in the replay viewer (none by default).
        trace_link: String = String::new();
    }
}

/// What a `waypoints` controller reports.
#[derive(serde::Serialize)]
struct WaypointsReport {
    /// Waypoints after the start.
    waypoints: usize,
    /// The longest robot's path, s.
    path_duration_s: f64,
    /// Whether the run lasted the whole path.
    finished: bool,
}

/// The timed path of one robot: configurations and the times to reach them.
struct Timed {
    robot: RobotId,
    /// Waypoints, the robot's initial configuration first.
    points: Vec<Vec<f64>>,
    /// Arrival time at each point, s (0 for the first).
    times: Vec<f64>,
    /// Target buffer reused at every step.
    targets: Vec<f64>,
    /// Joint positions read at every step.
    positions: Vec<f64>,
    /// The graph stream of its tracking error.
    stream: String,
}

impl Timed {
    /// The configuration at time `t` (the last point after the end).
    fn sample(&mut self, t: f64) -> &[f64] {
        let last = self.times.len() - 1;
        let i = self
            .times
            .partition_point(|&ti| ti <= t)
            .clamp(1, last.max(1));
        if last == 0 || t >= self.times[last] {
            self.targets.copy_from_slice(&self.points[last]);
        } else {
            let (t0, t1) = (self.times[i - 1], self.times[i]);
            let u = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
            for (j, target) in self.targets.iter_mut().enumerate() {
                let (a, b) = (self.points[i - 1][j], self.points[i][j]);
                *target = a + (b - a) * u;
            }
        }
        &self.targets
    }
}

/// The plugin's state.
pub struct WaypointsPlugin {
    settings: WaypointsSettings,
    paths: Vec<Timed>,
}

impl Plugin for WaypointsPlugin {
    fn manifest() -> Manifest {
        Manifest::new("waypoints")
            .description("Times a joint-space path through waypoints offline and plays it back.")
            .settings::<WaypointsSettings>()
    }

    fn create(context: &CreateContext) -> Result<Self, PluginError> {
        Ok(WaypointsPlugin {
            settings: context.settings()?,
            paths: Vec::new(),
        })
    }

    fn start(&mut self, host: &mut Host<'_, '_>) -> Result<Outcome, PluginError> {
        for robot in host.robots() {
            let limits = host.joint_limits(robot)?;
            let n = limits.len();
            let name = host.robot_name(robot)?;
            if n == 0 || !self.settings.waypoints.len().is_multiple_of(n) {
                return Ok(Outcome::new(
                    PlanStatus::InvalidGoal,
                    format!(
                        "{} waypoint values are not a multiple of `{name}`'s {n} joints",
                        self.settings.waypoints.len()
                    ),
                ));
            }
            let mut start = vec![0.0; n];
            host.joint_positions(robot, &mut start)?;
            let mut points = vec![start];
            for (k, point) in self.settings.waypoints.chunks(n).enumerate() {
                if let Some((j, l)) = point
                    .iter()
                    .zip(&limits)
                    .enumerate()
                    .find_map(|(j, (q, l))| (!(l.lower..=l.upper).contains(q)).then_some((j, l)))
                {
                    return Ok(Outcome::new(
                        PlanStatus::InvalidGoal,
                        format!(
                            "waypoint {} puts joint {j} of `{name}` at {}, outside [{}, {}]",
                            k + 1,
                            point[j],
                            l.lower,
                            l.upper
                        ),
                    ));
                }
                points.push(point.to_vec());
            }
            let mut times = vec![0.0];
            for pair in points.windows(2) {
                let slowest = pair[0]
                    .iter()
                    .zip(&pair[1])
                    .zip(&limits)
                    .map(|((a, b), l)| (b - a).abs() / (self.settings.speed_scale * l.velocity))
                    .fold(0.0, f64::max);
                times.push(times.last().copied().unwrap_or(0.0) + slowest);
            }
            let mut path = Timed {
                robot,
                targets: points[0].clone(),
                positions: points[0].clone(),
                points,
                times,
                stream: format!("{name}/tracking_error"),
            };
            if !self.settings.trace_link.is_empty() {
                draw_link_path(host, &mut path, &self.settings.trace_link, &name)?;
            }
            self.paths.push(path);
        }
        let total = self
            .paths
            .iter()
            .map(|p| p.times.last().copied().unwrap_or(0.0))
            .fold(0.0, f64::max);
        Ok(Outcome::new(
            PlanStatus::ExactSolution,
            format!("path of {total:.3} s"),
        ))
    }

    fn step(&mut self, host: &mut Host<'_, '_>) -> Result<(), PluginError> {
        let now = host.time();
        for path in &mut self.paths {
            let robot = path.robot;
            // How far the robot is from where the path says it should be
            // now (the largest joint error), as a graph stream.
            host.joint_positions(robot, &mut path.positions)?;
            let positions = std::mem::take(&mut path.positions);
            let error = path
                .sample(now)
                .iter()
                .zip(&positions)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            path.positions = positions;
            host.record_value(&path.stream, error)?;
            host.set_joint_targets(robot, path.sample(now + host.dt()))?;
        }
        Ok(())
    }

    fn end(&mut self, host: &mut Host<'_, '_>) -> Result<Report, PluginError> {
        let duration = self
            .paths
            .iter()
            .map(|p| p.times.last().copied().unwrap_or(0.0))
            .fold(0.0, f64::max);
        report(&WaypointsReport {
            waypoints: self.paths.first().map_or(0, |p| p.points.len() - 1),
            path_duration_s: duration,
            finished: host.time() >= duration,
        })
    }
}

/// Draws the path `link` takes along `path` (100 samples) as the viewer
/// overlay `<robot>/path`.
fn draw_link_path(
    host: &mut Host<'_, '_>,
    path: &mut Timed,
    link: &str,
    robot_name: &str,
) -> Result<(), PluginError> {
    let frame = host.find_frame(path.robot, link)?;
    let total = path.times.last().copied().unwrap_or(0.0);
    let mut points = Vec::with_capacity(101);
    for k in 0..=100 {
        let q = path.sample(total * f64::from(k) / 100.0).to_vec();
        points.push(host.frame_pose(path.robot, frame, &q)?.translation.vector);
    }
    let segments: Vec<_> = points.windows(2).map(|w| (w[0], w[1])).collect();
    host.draw_lines(&format!("{robot_name}/path"), &segments, [0.3, 0.9, 0.4])?;
    Ok(())
}

export_plugin!(WaypointsPlugin);
