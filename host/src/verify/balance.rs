//! The scene's `[[balance_check]]`s on an executed run: the ZMP of the
//! recorded motion — the ground wrench the robot's inverse dynamics needs
//! at its free base, for the central-difference velocities and
//! accelerations of three consecutive steps — inside the support polygon
//! of the sole corners on the ground, no corner on the ground sliding, and
//! every sole that touches down wholly on one surface. The scene's pushes
//! (`[[push]]`) on the robot are taken out of that wrench: the ground
//! supplies only the rest.
//!
//! The surfaces a sole may stand on are the ground (z = 0) and the top
//! faces of the static, upright boxes of the scene (steps, landings,
//! platforms: horizontal patches). With corners down at different heights
//! (a foot on a step, the other below), the ZMP is taken on the plane at
//! their mean height.

use nalgebra::{Isometry3, Vector2, Vector3};

use crate::kinematics::Workspace;
use crate::scene::{BalanceCheck, Scene, ShapeSpec};

/// A horizontal face a sole may stand on.
#[derive(Debug, Clone)]
struct Surface {
    /// World to the face's frame (its centre, axes along the box's).
    to_local: Isometry3<f64>,
    /// Half sizes along the box's x and y, m.
    half: Vector2<f64>,
    /// Height, m.
    height: f64,
}

impl Surface {
    /// The top faces of the scene's static boxes that stand upright
    /// (turned about the vertical only).
    fn of(scene: &Scene) -> Vec<Surface> {
        scene
            .obstacles
            .iter()
            .filter(|o| !o.moving && o.free.is_none() && o.collidable)
            .filter_map(|o| {
                let ShapeSpec::Box { size } = o.shape else {
                    return None;
                };
                let pose = o.motion.sample(0.0);
                let up = pose.rotation * Vector3::z();
                (up.z > 1.0 - 1e-9).then(|| Surface {
                    to_local: pose.inverse(),
                    half: Vector2::new(size[0], size[1]) / 2.0,
                    height: pose.translation.vector.z + size[2] / 2.0,
                })
            })
            .collect()
    }

    /// Whether the point lies over the face (x, y within it).
    fn holds(&self, p: &Vector3<f64>) -> bool {
        let local = self.to_local * nalgebra::Point3::from(*p);
        local.x.abs() <= self.half.x && local.y.abs() <= self.half.y
    }
}

/// How deep into a box's top face a corner may be pressed (under physics)
/// and still rest on it, m: deeper, it is in the box, not on it.
const PRESSED_IN: f64 = 0.01;

/// The surface a corner rests on: the highest of the faces under it that
/// it is at most `contact` above (or pressed into), else the ground
/// (`None` inside) when it is at most `contact` above that.
fn resting_on(surfaces: &[Surface], p: &Vector3<f64>, contact: f64) -> Option<Option<usize>> {
    let face = surfaces
        .iter()
        .enumerate()
        .filter(|(_, s)| {
            let above = p.z - s.height;
            above <= contact && above > -PRESSED_IN.max(contact) && s.holds(p)
        })
        .max_by(|a, b| a.1.height.total_cmp(&b.1.height))
        .map(|(k, _)| Some(k));
    face.or_else(|| (p.z <= contact).then_some(None))
}

/// What the checks found for one `[[balance_check]]`.
#[derive(Debug, Clone)]
pub struct BalanceVerdict {
    /// The robot's name.
    pub label: String,
    /// The robot, by scene index.
    pub robot: usize,
    /// Steps whose ZMP was checked.
    pub steps: u64,
    /// Steps with the ZMP outside the support polygon.
    pub outside: u64,
    /// The ZMP's smallest distance inside the support polygon, m
    /// (negative: outside).
    pub min_margin: f64,
    /// When that was, s.
    pub worst_at: f64,
    /// Steps with no sole on the ground (or the ground not pushing).
    pub airborne: u64,
    /// The largest movement of a sole on the ground between two steps, m.
    pub max_slide: f64,
    /// Steps on which a sole on the ground moved more than the tolerance.
    pub slides: u64,
    /// Steps on which a sole touching down was not wholly on one surface
    /// (its corners on different ones, or one over no part of it).
    pub off_surface: u64,
    /// The first step that failed (ZMP outside, airborne, sliding or off
    /// its surface), s.
    pub first_failure: Option<f64>,
    /// The last step whose ZMP was found: its time, s, and the ZMP's
    /// distance inside the support polygon, m (negative: outside).
    pub last_margin: Option<(f64, f64)>,
    /// The tolerance, m.
    slide_tolerance: f64,
    /// The last three observations: time, base, q.
    window: Vec<(f64, Isometry3<f64>, Vec<f64>)>,
    /// Each foot's sole corners at the last evaluated step, those on the
    /// ground.
    soles: Vec<[Option<Vector3<f64>>; 4]>,
    /// The faces soles may stand on besides the ground.
    surfaces: Vec<Surface>,
    workspace: Workspace,
}

impl BalanceVerdict {
    /// Whether the robot kept its balance: the ZMP always inside, never
    /// airborne, no sole sliding or off its surface (and something was
    /// checked).
    pub fn passed(&self) -> bool {
        self.steps > 0 && self.failures() == 0
    }

    /// Failed steps, by every count.
    fn failures(&self) -> u64 {
        self.outside + self.airborne + self.slides + self.off_surface
    }

    pub(super) fn new(scene: &Scene, check: &BalanceCheck) -> Self {
        let robot = &scene.robots[check.robot];
        BalanceVerdict {
            label: robot.name.clone(),
            robot: check.robot,
            steps: 0,
            outside: 0,
            min_margin: f64::INFINITY,
            worst_at: 0.0,
            airborne: 0,
            max_slide: 0.0,
            slides: 0,
            off_surface: 0,
            first_failure: None,
            last_margin: None,
            slide_tolerance: check.slide_tolerance,
            window: Vec::with_capacity(3),
            soles: vec![[None; 4]; check.feet.len()],
            surfaces: Surface::of(scene),
            workspace: Workspace::new(&robot.model),
        }
    }

    /// Takes the robot's state at `t`; with three in hand, checks the
    /// middle one.
    pub(super) fn observe(
        &mut self,
        scene: &Scene,
        check: &BalanceCheck,
        t: f64,
        base: Isometry3<f64>,
        q: &[f64],
    ) {
        let failing = self.failures();
        self.evaluate(scene, check, t, base, q);
        // The step just evaluated is the window's middle one.
        if self.first_failure.is_none() && self.failures() > failing {
            self.first_failure = self.window.get(1).map(|w| w.0);
        }
    }

    fn evaluate(
        &mut self,
        scene: &Scene,
        check: &BalanceCheck,
        t: f64,
        base: Isometry3<f64>,
        q: &[f64],
    ) {
        if self.window.len() == 3 {
            self.window.remove(0);
        }
        self.window.push((t, base, q.to_vec()));
        if self.window.len() < 3 {
            return;
        }
        let model = &scene.robots[check.robot].model;
        let [(t0, b0, q0), (t1, b1, q1), (t2, b2, q2)] =
            [&self.window[0], &self.window[1], &self.window[2]];
        let (h0, h1) = (t1 - t0, t2 - t1);
        if !(h0 > 0.0 && h1 > 0.0) {
            return;
        }
        // Central differences: base origin, base rotation (world angular
        // velocity from the relative rotations), joints.
        let (p0, p1, p2) = (
            b0.translation.vector,
            b1.translation.vector,
            b2.translation.vector,
        );
        let w01 = (b1.rotation * b0.rotation.inverse()).scaled_axis() / h0;
        let w12 = (b2.rotation * b1.rotation.inverse()).scaled_axis() / h1;
        let mut v = Vec::with_capacity(q1.len() + 6);
        let mut a = Vec::with_capacity(q1.len() + 6);
        v.extend(((p2 - p0) / (h0 + h1)).iter());
        v.extend(((w01 + w12) / 2.0).iter());
        a.extend((((p2 - p1) / h1 - (p1 - p0) / h0) * (2.0 / (h0 + h1))).iter());
        a.extend(((w12 - w01) * (2.0 / (h0 + h1))).iter());
        v.resize(6 + q1.len(), 0.0);
        a.resize(6 + q1.len(), 0.0);
        super::central_differences((q0, q1, q2), (h0, h1), &mut v[6..], &mut a[6..]);
        let ws = &mut self.workspace;
        let mut tau = vec![0.0; v.len()];
        let gravity = Vector3::from(scene.settings.gravity);
        if ws.forward(model, b1, q1).is_err()
            || ws
                .inverse_dynamics(model, &v, &a, &gravity, &mut tau)
                .is_err()
        {
            return;
        }
        self.steps += 1;
        // The sole corners on the ground or a step and their polygon: a
        // sole flat on the ground gives four, one rolling over an edge (or
        // touching down on it) two.
        let mut corners = Vec::new();
        let mut heights = 0.0;
        let mut slid = false;
        let mut off = false;
        for (k, (body, sole)) in check.feet.iter().enumerate() {
            let frame = ws.frames[*body];
            let world = sole
                .map(|c| frame * nalgebra::Point3::from(c))
                .map(|p| p.coords);
            // Under the surface (a sole pressed in under physics) or at
            // most `contact_height` above it.
            let on = world.map(|c| resting_on(&self.surfaces, &c, check.contact_height));
            let down = on.map(|s| s.is_some());
            // A sole down is wholly on one surface: every corner over it.
            if let Some(surface) = on.iter().flatten().next() {
                off |= on.iter().flatten().any(|s| s != surface)
                    || surface.is_some_and(|s| !world.iter().all(|c| self.surfaces[s].holds(c)));
            }
            for (c, corner) in world.iter().enumerate() {
                if !down[c] {
                    continue;
                }
                if let Some(before) = self.soles[k][c] {
                    let slide = (corner.xy() - before.xy()).norm();
                    self.max_slide = self.max_slide.max(slide);
                    slid |= slide > self.slide_tolerance;
                }
                corners.push(corner.xy());
                heights += match on[c] {
                    Some(Some(s)) => self.surfaces[s].height,
                    _ => 0.0,
                };
            }
            self.soles[k] = [0, 1, 2, 3].map(|c| down[c].then_some(world[c]));
        }
        self.off_surface += u64::from(off);
        self.slides += u64::from(slid);
        let (mut force, mut moment) = (
            Vector3::new(tau[0], tau[1], tau[2]),
            Vector3::new(tau[3], tau[4], tau[5]),
        );
        // The ground supplies what the motion needs less what the scene's
        // pushes give: each counted over the two steps the central
        // differences span.
        for push in scene.pushes.iter().filter(|p| p.robot == check.robot) {
            let share = (f64::from(u8::from(push.acts_at(*t0)))
                + f64::from(u8::from(push.acts_at(*t1))))
                / 2.0;
            if share > 0.0 {
                let at = ws.frames[push.body] * nalgebra::Point3::from(push.point);
                force -= push.force * share;
                moment -= (at.coords - p1).cross(&push.force) * share;
            }
        }
        if corners.len() < 3 || force.z <= 0.0 {
            self.airborne += 1;
            return;
        }
        // The point on the contacts' plane (their mean height) about which
        // the wrench has no horizontal moment.
        let o = p1;
        let dz = o.z - heights / corners.len() as f64;
        let zmp = Vector2::new(
            o.x - (moment.y + dz * force.x) / force.z,
            o.y + (moment.x - dz * force.y) / force.z,
        );
        let margin = margin_in_hull(&corners, &zmp);
        self.last_margin = Some((*t1, margin));
        if margin < self.min_margin {
            self.min_margin = margin;
            self.worst_at = *t1;
        }
        self.outside += u64::from(margin < 0.0);
    }
}

/// The signed distance of `p` inside the convex hull of `points`
/// (negative outside), by Andrew's monotone chain.
fn margin_in_hull(points: &[Vector2<f64>], p: &Vector2<f64>) -> f64 {
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| (a - o).perp(&(b - o));
    let mut hull: Vec<Vector2<f64>> = Vec::new();
    for pass in [false, true] {
        let start = hull.len();
        let ordered: Vec<&Vector2<f64>> = if pass {
            sorted.iter().rev().collect()
        } else {
            sorted.iter().collect()
        };
        for q in ordered {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(*q);
        }
        hull.pop();
    }
    if hull.len() < 3 {
        return f64::NEG_INFINITY;
    }
    (0..hull.len())
        .map(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            (b - a).normalize().perp(&(p - a))
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `scenes/stairs-up.toml`'s robot standing still, pushed forward then
    /// back by `force` N on the torso, and the scene.
    fn pushed(force: f64) -> Scene {
        let file =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/stairs-up.toml");
        let text = std::fs::read_to_string(&file).unwrap()
            + &format!(
                "[[push]]\nrobot = \"hrp4\"\nlink = \"torso\"\nforce = [{force}, 0, 0]\nat = 0.05\n\n\
                 [[push]]\nrobot = \"hrp4\"\nlink = \"torso\"\nforce = [{}, 0, 0]\nat = 0.25\n",
                -force
            );
        crate::scene::parse_scene(&file, &text).unwrap()
    }

    #[test]
    fn a_push_moves_the_zmp_of_a_robot_standing_still_by_its_moment_over_the_weight() {
        // Standing still, the ground balances the weight m g at the CoM and
        // the push F at height h: the ZMP moves along F by F h / (m g).
        // Pushed forward, the margin is to the soles' front edge, pushed
        // back to their rear edge; the two margins add up to the soles'
        // length less twice the shift, wherever the ZMP rests.
        let force = 30.0;
        let scene = pushed(force);
        let check = &scene.balance_checks[0];
        let robot = &scene.robots[0];
        let mut ws = Workspace::new(&robot.model);
        ws.forward(&robot.model, &robot.base, &robot.initial)
            .unwrap();
        let (mass, _) = ws.center_of_mass(&robot.model);
        let torso = robot.model.body_index("torso").unwrap();
        let height = ws.frames[torso].translation.vector.z;
        let xs: Vec<f64> = check
            .feet
            .iter()
            .flat_map(|(body, sole)| sole.map(|c| (ws.frames[*body] * nalgebra::Point3::from(c)).x))
            .collect();
        let length = xs.iter().copied().fold(f64::MIN, f64::max)
            - xs.iter().copied().fold(f64::MAX, f64::min);
        let mut verdict = BalanceVerdict::new(&scene, check);
        let mut margins = Vec::new();
        for k in 0..40 {
            let t = k as f64 * 0.01;
            verdict.observe(&scene, check, t, robot.base, &robot.initial);
            margins.push(verdict.last_margin.map(|(_, m)| m));
        }
        // Samples 7 and 27 lie wholly inside the pushes (the steps from 0.06
        // and 0.07 s, and from 0.26 and 0.27 s): the margin observed after
        // sample k + 1 is sample k's.
        let (forward, back) = (margins[8].unwrap(), margins[28].unwrap());
        let shift = force * height / (mass * 9.81);
        let measured = (length - forward - back) / 2.0;
        assert!(
            (measured - shift).abs() < 1e-6,
            "shift {measured} m, by hand {shift} m (F {force} N, h {height} m, m {mass} kg)"
        );
        // Between the pushes the ZMP is back where it rests.
        let rest = margins[18].unwrap();
        assert!(rest > forward + shift - 1e-6 && rest > back, "{margins:?}");
    }

    #[test]
    fn the_world_tells_plugins_the_push_acting_over_the_step() {
        let mut world = crate::world::World::new(pushed(30.0));
        let robot = gantry_plugin_api::abi::RobotId(0);
        let mut forces = Vec::new();
        for _ in 0..40 {
            forces.push(world.external_wrench(robot).unwrap().0.x);
            world.advance();
        }
        let expected: Vec<f64> = (0..40)
            .map(|k| match k {
                5..=14 => 30.0,
                25..=34 => -30.0,
                _ => 0.0,
            })
            .collect();
        assert_eq!(forces, expected);
    }
}
