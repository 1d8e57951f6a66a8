//! Footstep planning on horizontal patches (Cipriano, Ferrari, Scianca,
//! Lanari, Oriolo, "Humanoid motion generation in a world of stairs", RAS
//! 2023): an RRT* over footsteps, grown from the current stance on the map
//! as it is, every footstep satisfying
//!
//! - **R1**: the sole wholly on one horizontal patch (every map cell under
//!   it in the patch, [`Patches::under`]), at the patch's height;
//! - **R2**: stance feasibility — the foot placed, relative to the support
//!   foot, within the kinematic ranges (forward, lateral, turn, height);
//! - **R3**: step feasibility — the swing foot's height change within the
//!   limit, and its path (lifted, carried straight, put down) clearing
//!   the terrain under it by the clearance at an apex no higher than the
//!   swing height above the higher end; unseen terrain is not crossed.
//!
//! Each footstep's cost is one step plus what the [`Objective`] adds. The
//! tree is grown by [`FootstepPlanner::grow`] as long as the caller likes
//! (anytime); [`FootstepPlanner::plan`] gives the cheapest plan to the goal
//! region or, while the goal cannot be reached on what is seen, the plan to
//! the footstep nearest the goal.

use nalgebra::{Rotation2, Vector2, Vector3};

use crate::SplitMix64;
use crate::elevation::Patches;

/// Which foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The left foot.
    Left,
    /// The right foot.
    Right,
}

impl Side {
    /// The other foot.
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// +1 for the left foot, −1 for the right: the sign of the lateral
    /// offset from the other foot.
    pub fn sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

/// A footstep: where a sole's centre stands, heading where, on which patch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footstep {
    /// The sole's centre, m (z: the patch's height).
    pub position: Vector3<f64>,
    /// Heading about the vertical, rad.
    pub heading: f64,
    /// Which foot.
    pub side: Side,
    /// The patch it stands on (index into [`Patches::patches`]).
    pub patch: usize,
    /// Height of the swing foot's path to this footstep, m (for the
    /// start's footsteps, their own height).
    pub apex: f64,
}

impl Footstep {
    /// The sole's corners (length × width, grown by `grow` on every side),
    /// in order round it.
    pub fn corners(&self, sole: [f64; 2], grow: f64) -> [Vector2<f64>; 4] {
        let (hx, hy) = (sole[0] / 2.0 + grow, sole[1] / 2.0 + grow);
        let r = Rotation2::new(self.heading);
        let c = self.position.xy();
        [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)].map(|(x, y)| c + r * Vector2::new(x, y))
    }

    /// The axis-aligned bounding box (lowest, highest corner) of the sole
    /// (length × width, grown by `grow` on every side).
    pub fn sole_bounds(&self, sole: [f64; 2], grow: f64) -> (Vector2<f64>, Vector2<f64>) {
        let corners = self.corners(sole, grow);
        let lo = corners.iter().fold(corners[0], |m, c| m.inf(c));
        let hi = corners.iter().fold(corners[0], |m, c| m.sup(c));
        (lo, hi)
    }

    /// Where `other` stands in this foot's frame: forward, outward (to
    /// `other`'s side), turn, and rise.
    pub fn relative(&self, other: &Footstep) -> [f64; 4] {
        let d = Rotation2::new(-self.heading) * (other.position.xy() - self.position.xy());
        [
            d.x,
            d.y * other.side.sign(),
            wrap_angle(other.heading - self.heading),
            other.position.z - self.position.z,
        ]
    }
}

/// The angle `a` in (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    a - t * ((a + std::f64::consts::PI) / t).floor()
}

/// What a plan minimises besides its number of steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// Only the number of steps.
    Steps,
    /// Plus the height each step climbs or descends (a step per centimetre).
    HeightVariation,
    /// Plus how close each sole comes to its patch's border (a step for a
    /// sole at the border, nothing from [`CLEARANCE_FULL`] in).
    Clearance,
}

/// A sole this far inside its patch's border counts as fully clear, m.
pub const CLEARANCE_FULL: f64 = 0.05;

/// Height change worth one step under [`Objective::HeightVariation`], m.
const HEIGHT_PER_STEP: f64 = 0.01;

/// Candidate placements tried toward each sample.
const CANDIDATES: usize = 8;

/// The walking robot's footstep ranges and the planner's settings.
#[derive(Debug, Clone)]
pub struct FootstepSettings {
    /// Sole length (along the heading) and width, m.
    pub sole: [f64; 2],
    /// Range of the swing foot's forward placement in the support foot's
    /// frame, m, on level ground.
    pub forward: [f64; 2],
    /// Greatest forward placement with the feet `step_height` apart in
    /// height, m (between, it shrinks linearly from `forward[1]`: up a
    /// step, the rear leg must still reach its sole under a CoM raised
    /// over the front one).
    pub forward_at_step_height: f64,
    /// Range of its outward placement (centre to centre), m.
    pub lateral: [f64; 2],
    /// Greatest turn between the two feet, rad.
    pub turn: f64,
    /// Greatest height change between the feet, and of a swing, m.
    pub step_height: f64,
    /// Room the legs need round a sole, m: nothing within this of the
    /// sole's bounding box may rise more than `knee_height` above it (a
    /// wall or a tall block beside a footstep would meet the knee or the
    /// thigh); 0 checks the sole alone.
    pub leg_room: f64,
    /// The lowest the knee comes over its sole, m (the shank's length less
    /// its bend): what stands within `leg_room` must stay under it.
    pub knee_height: f64,
    /// Greatest apex of a swing over the higher of its two ends, m.
    pub swing_height: f64,
    /// Least height of the swing sole over the terrain it passes, m.
    pub clearance: f64,
    /// What the plan minimises besides its steps.
    pub objective: Objective,
    /// Share of samples drawn at the goal.
    pub goal_bias: f64,
    /// The robot stands at the goal (x, y) with the point between its
    /// soles this close to it, m.
    pub goal_radius: f64,
    /// The height the robot stands at at the goal, if known, m: plans
    /// ending short of the goal are ranked by the steps they still need
    /// ([`FootstepSettings::steps_to`]).
    pub goal_height: Option<f64>,
    /// Radius of the footsteps considered as parents and rewired, m.
    pub neighbourhood: f64,
}

impl FootstepSettings {
    /// R1: `step` put on the one patch under its whole sole, at the
    /// patch's height, if there is one, with room for the legs
    /// (`leg_room`).
    pub fn place(&self, patches: &Patches, mut step: Footstep) -> Option<Footstep> {
        let patch = patches.under(&step.corners(self.sole, 0.0))?;
        step.patch = patch;
        step.position.z = patches.patches[patch].height;
        if self.leg_room > 0.0 {
            let room = Vector2::repeat(self.leg_room);
            let (lo, hi) = step.sole_bounds(self.sole, 0.0);
            if patches.max_height_in(&(lo - room), &(hi + room))?
                > step.position.z + self.knee_height
            {
                return None;
            }
        }
        Some(step)
    }

    /// R2: `step` placed within the ranges from the `support` foot.
    pub fn stance_feasible(&self, support: &Footstep, step: &Footstep) -> bool {
        let [forward, outward, turn, rise] = support.relative(step);
        (self.forward[0]..=self.forward_max(rise)).contains(&forward)
            && (self.lateral[0]..=self.lateral[1]).contains(&outward)
            && turn.abs() <= self.turn
            && rise.abs() <= self.step_height
    }

    /// The greatest forward placement with the feet `rise` apart in
    /// height.
    pub fn forward_max(&self, rise: f64) -> f64 {
        let share = if self.step_height > 0.0 {
            (rise.abs() / self.step_height).min(1.0)
        } else {
            0.0
        };
        self.forward[1] + (self.forward_at_step_height - self.forward[1]) * share
    }

    /// R2 and R3 for the foot swinging from `from` to `to` past the
    /// `support` foot: the swing's apex when feasible.
    pub fn step_apex(
        &self,
        patches: &Patches,
        from: &Footstep,
        support: &Footstep,
        to: &Footstep,
    ) -> Option<f64> {
        self.stance_feasible(support, to).then_some(())?;
        self.swing_apex(patches, from, to)
    }

    /// R3: the apex of the swing from `from` to `to` (lifted, carried in
    /// a straight line while turning evenly, put down) that clears the
    /// terrain under the sole by the clearance, if within the swing height
    /// and the step height.
    pub fn swing_apex(&self, patches: &Patches, from: &Footstep, to: &Footstep) -> Option<f64> {
        if (to.position.z - from.position.z).abs() > self.step_height {
            return None;
        }
        // The terrain under the sole's bounding box at every cell's advance.
        let (a, b) = (from.position.xy(), to.position.xy());
        let turn = wrap_angle(to.heading - from.heading);
        let samples = ((b - a).norm() / patches.resolution()).ceil().max(1.0) as usize;
        let mut top = f64::NEG_INFINITY;
        for k in 0..=samples {
            let f = k as f64 / samples as f64;
            let sole = Footstep {
                position: Vector3::new(a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f, 0.0),
                heading: from.heading + turn * f,
                ..*to
            };
            let (lo, hi) = sole.sole_bounds(self.sole, 0.0);
            top = top.max(patches.max_height_in(&lo, &hi)?);
        }
        let apex = top + self.clearance;
        let highest_end = from.position.z.max(to.position.z);
        (apex <= highest_end + self.swing_height).then_some(apex.max(highest_end))
    }

    /// Where the robot stands with the other foot set beside `step` (its
    /// heading, the middle of the lateral range): the point between the
    /// soles.
    pub fn stance_centre(&self, step: &Footstep) -> Vector2<f64> {
        let inward = -(self.lateral[0] + self.lateral[1]) / 4.0 * step.side.sign();
        step.position.xy() + Rotation2::new(step.heading) * Vector2::new(0.0, inward)
    }

    /// The fewest footsteps from `step` to `goal` at the least: a step
    /// advances no more than `forward[1]` and, with the goal's height
    /// known, rises no more than `step_height` (so the floor beside a
    /// block the goal stands on ranks behind the stairs up to it).
    pub fn steps_to(&self, step: &Footstep, goal: &Vector2<f64>) -> f64 {
        let along = (step.position.xy() - goal).norm() / self.forward[1].max(1e-9);
        let up = self.goal_height.map_or(0.0, |z| {
            (z - step.position.z).abs() / self.step_height.max(1e-9)
        });
        along.max(up)
    }

    /// Whether the robot, the other foot set beside `step`, stands within
    /// the goal radius of `goal`.
    pub fn stands_at(&self, step: &Footstep, goal: &Vector2<f64>) -> bool {
        (self.stance_centre(step) - goal).norm() <= self.goal_radius
    }

    /// Whether `plan` ends at `goal`: the robot stands there at its last
    /// footstep, or at the one before the feet were set side by side.
    pub fn reaches(&self, plan: &[Footstep], goal: &Vector2<f64>) -> bool {
        plan.iter().rev().take(2).any(|f| self.stands_at(f, goal))
    }

    /// The footstep that sets the foot at `behind` beside `last` (its
    /// heading, the middle of the lateral range), if it can go there
    /// (R1–R3): where a plan ends, the feet side by side.
    pub fn closing(
        &self,
        patches: &Patches,
        behind: &Footstep,
        last: &Footstep,
    ) -> Option<Footstep> {
        let outward = (self.lateral[0] + self.lateral[1]) / 2.0 * behind.side.sign();
        let xy = last.position.xy() + Rotation2::new(last.heading) * Vector2::new(0.0, outward);
        let step = Footstep {
            position: Vector3::new(xy.x, xy.y, 0.0),
            heading: last.heading,
            ..*behind
        };
        let mut step = self.place(patches, step)?;
        step.apex = self.step_apex(patches, behind, last, &step)?;
        Some(step)
    }

    /// Re-checks `plan` walked from the stance (`support` stays, `swing`
    /// moves first) on newer `patches`: every footstep put on the patch
    /// now under it (R1, at its height) and R2 and R3 again, the apexes
    /// updated. False when a footstep no longer holds.
    pub fn revalidate(
        &self,
        patches: &Patches,
        support: &Footstep,
        swing: &Footstep,
        plan: &mut [Footstep],
    ) -> bool {
        let (mut behind, mut stance) = (*swing, *support);
        for f in plan.iter_mut() {
            let Some(placed) = self.place(patches, *f) else {
                return false;
            };
            *f = placed;
            let Some(apex) = self.step_apex(patches, &behind, &stance, f) else {
                return false;
            };
            f.apex = apex;
            behind = stance;
            stance = *f;
        }
        true
    }
}

impl Default for FootstepSettings {
    /// A NAO-sized robot's ranges (sole 16 × 9 cm), with the long forward
    /// reach it needs to climb treads longer than its sole.
    fn default() -> Self {
        FootstepSettings {
            sole: [0.16, 0.09],
            forward: [-0.06, 0.2],
            forward_at_step_height: 0.2,
            lateral: [0.10, 0.16],
            turn: 0.3,
            step_height: 0.04,
            leg_room: 0.0,
            knee_height: 0.15,
            swing_height: 0.06,
            clearance: 0.015,
            objective: Objective::Steps,
            goal_bias: 0.1,
            goal_radius: 0.1,
            goal_height: None,
            neighbourhood: 0.3,
        }
    }
}

/// A tree node: a footstep, its parent, the plan's cost to it.
#[derive(Debug, Clone)]
struct Node {
    step: Footstep,
    parent: Option<usize>,
    cost: f64,
}

/// Why a footstep plan cannot start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StartError {
    /// A start foot is not wholly on one patch.
    #[error("the {0:?} foot does not stand wholly on one horizontal patch of the map")]
    OffPatch(Side),
    /// The two start feet are the same foot.
    #[error("the support and swing feet are both the {0:?} foot")]
    SameSide(Side),
}

/// The footstep tree, grown from one stance.
#[derive(Debug, Clone)]
pub struct FootstepPlanner {
    settings: FootstepSettings,
    /// Where the first swing foot starts from.
    swing_start: Footstep,
    /// Node 0: the support foot.
    nodes: Vec<Node>,
    /// Samples drawn.
    iterations: u64,
}

impl FootstepPlanner {
    /// A tree rooted at the stance: `support` stays, `swing` moves first.
    /// The feet are put on the patches they stand on (their heights taken
    /// from the patches); errors when one is not wholly on a patch.
    pub fn new(
        settings: FootstepSettings,
        patches: &Patches,
        support: Footstep,
        swing: Footstep,
    ) -> Result<Self, StartError> {
        if support.side == swing.side {
            return Err(StartError::SameSide(support.side));
        }
        let land = |f: Footstep| {
            let mut f = settings
                .place(patches, f)
                .ok_or(StartError::OffPatch(f.side))?;
            f.apex = f.position.z;
            Ok(f)
        };
        let (support, swing) = (land(support)?, land(swing)?);
        Ok(FootstepPlanner {
            settings,
            swing_start: swing,
            nodes: vec![Node {
                step: support,
                parent: None,
                cost: 0.0,
            }],
            iterations: 0,
        })
    }

    /// The settings the tree is grown with.
    pub fn settings(&self) -> &FootstepSettings {
        &self.settings
    }

    /// Footsteps in the tree (the support foot included).
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the tree holds only the support foot.
    pub fn is_empty(&self) -> bool {
        self.nodes.len() == 1
    }

    /// Samples drawn so far.
    pub fn iterations(&self) -> u64 {
        self.iterations
    }

    /// Grows the tree by `iterations` samples toward `goal` (x, y), drawn
    /// over the map's patches' bounds, on the map's `patches`.
    pub fn grow(
        &mut self,
        patches: &Patches,
        goal: &Vector2<f64>,
        iterations: u64,
        rng: &mut SplitMix64,
    ) {
        let Some((lo, hi)) = bounds(patches) else {
            return;
        };
        for _ in 0..iterations {
            self.iterations += 1;
            let sample = if rng.unit() < self.settings.goal_bias {
                *goal
            } else {
                Vector2::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y))
            };
            self.extend(patches, &sample, rng);
        }
    }

    /// One RRT* extension toward `sample`: of the nearest footstep's
    /// candidate placements toward it, the nearest it that is feasible,
    /// joined to the cheapest feasible parent nearby, then the footsteps
    /// nearby rewired through it.
    fn extend(&mut self, patches: &Patches, sample: &Vector2<f64>, rng: &mut SplitMix64) {
        let nearest = (0..self.nodes.len())
            .min_by(|&a, &b| {
                let d = |k: usize| (self.nodes[k].step.position.xy() - sample).norm_squared();
                d(a).total_cmp(&d(b))
            })
            .expect("the tree holds its root");
        let support = self.nodes[nearest].step;
        let s = &self.settings;
        let side = support.side.other();
        // Candidates turned toward the sample (within the turn limit), by
        // a random share of the turn.
        let toward = sample - support.position.xy();
        let wanted = wrap_angle(toward.y.atan2(toward.x) - support.heading).clamp(-s.turn, s.turn);
        let mut candidates: [(f64, Footstep); CANDIDATES] = std::array::from_fn(|_| {
            let dx = rng.range(s.forward[0], s.forward[1]);
            let dy = rng.range(s.lateral[0], s.lateral[1]) * side.sign();
            let heading = support.heading + wanted * rng.unit();
            let xy = support.position.xy() + Rotation2::new(support.heading) * Vector2::new(dx, dy);
            let step = Footstep {
                position: Vector3::new(xy.x, xy.y, 0.0),
                heading,
                side,
                patch: 0,
                apex: 0.0,
            };
            ((xy - sample).norm_squared(), step)
        });
        // The nearest the sample of those feasible (by an edge or a
        // corner, the nearest often is not: at a tread's end only a step
        // back or aside is).
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        let Some((mut step, p, cost, apex)) = candidates
            .iter()
            .find_map(|(_, candidate)| self.join(patches, nearest, *candidate))
        else {
            return;
        };
        step.apex = apex;
        let new = self.nodes.len();
        self.nodes.push(Node {
            step,
            parent: Some(p),
            cost,
        });
        self.rewire(patches, new);
    }

    /// `step` put on its patch (R1) and joined to the cheapest parent
    /// nearby it is feasible from (R2, R3), `nearest` among them: the step
    /// at its height, the parent, the cost through it and the swing apex.
    fn join(
        &self,
        patches: &Patches,
        nearest: usize,
        mut step: Footstep,
    ) -> Option<(Footstep, usize, f64, f64)> {
        let s = &self.settings;
        step = s.place(patches, step)?;
        let placement = self.placement_cost(patches, &step);
        let r2 = s.neighbourhood * s.neighbourhood;
        let mut parent: Option<(usize, f64, f64)> = None;
        for (k, n) in self.nodes.iter().enumerate() {
            let near = (n.step.position.xy() - step.position.xy()).norm_squared() <= r2;
            if n.step.side == step.side || !(near || k == nearest) {
                continue;
            }
            let Some(apex) = self.feasible(patches, k, &step) else {
                continue;
            };
            let cost = n.cost + self.edge_cost(&n.step, &step, placement);
            if parent.is_none_or(|(_, c, _)| cost < c) {
                parent = Some((k, cost, apex));
            }
        }
        parent.map(|(p, cost, apex)| (step, p, cost, apex))
    }

    /// Makes `new` the parent of the footsteps nearby that get cheaper
    /// through it, where they and their own children stay feasible.
    fn rewire(&mut self, patches: &Patches, new: usize) {
        let r2 = self.settings.neighbourhood * self.settings.neighbourhood;
        let here = self.nodes[new].step;
        for m in 1..new {
            let step = self.nodes[m].step;
            if step.side == here.side
                || (step.position.xy() - here.position.xy()).norm_squared() > r2
            {
                continue;
            }
            let placement = self.placement_cost(patches, &step);
            let cost = self.nodes[new].cost + self.edge_cost(&here, &step, placement);
            if cost >= self.nodes[m].cost - 1e-12 {
                continue;
            }
            let Some(apex) = self.feasible(patches, new, &step) else {
                continue;
            };
            // Its children's swings would start from `new` instead.
            let children: Vec<usize> = (1..self.nodes.len())
                .filter(|&c| self.nodes[c].parent == Some(m))
                .collect();
            let swings: Option<Vec<f64>> = children
                .iter()
                .map(|&c| {
                    self.settings
                        .swing_apex(patches, &here, &self.nodes[c].step)
                })
                .collect();
            let Some(swings) = swings else {
                continue;
            };
            for (&c, apex) in children.iter().zip(swings) {
                self.nodes[c].step.apex = apex;
            }
            let delta = cost - self.nodes[m].cost;
            self.nodes[m].parent = Some(new);
            self.nodes[m].step.apex = apex;
            self.shift_costs(m, delta);
        }
    }

    /// Adds `delta` to the cost of `root` and of every footstep after it.
    fn shift_costs(&mut self, root: usize, delta: f64) {
        let mut stack = vec![root];
        while let Some(k) = stack.pop() {
            self.nodes[k].cost += delta;
            stack.extend((1..self.nodes.len()).filter(|&c| self.nodes[c].parent == Some(k)));
        }
    }

    /// R2 and R3 for `step` after the footstep of node `support`: the
    /// swing's apex when feasible.
    fn feasible(&self, patches: &Patches, support: usize, step: &Footstep) -> Option<f64> {
        let n = &self.nodes[support];
        let from = match n.parent {
            Some(p) => &self.nodes[p].step,
            None => &self.swing_start,
        };
        self.settings.step_apex(patches, from, &n.step, step)
    }

    /// What the objective adds for standing at `step`.
    fn placement_cost(&self, patches: &Patches, step: &Footstep) -> f64 {
        if self.settings.objective != Objective::Clearance {
            return 0.0;
        }
        let sole = self.settings.sole;
        let cells = (CLEARANCE_FULL / patches.resolution()).round().max(1.0) as usize;
        let inside = (1..=cells)
            .take_while(|&k| {
                let grow = k as f64 * patches.resolution();
                patches.under(&step.corners(sole, grow)) == Some(step.patch)
            })
            .count();
        1.0 - inside as f64 / cells as f64
    }

    /// The cost of the step from `from` to `to`: one, plus the objective's.
    fn edge_cost(&self, from: &Footstep, to: &Footstep, placement: f64) -> f64 {
        let height = match self.settings.objective {
            Objective::HeightVariation => (to.position.z - from.position.z).abs() / HEIGHT_PER_STEP,
            _ => 0.0,
        };
        1.0 + height + placement
    }

    /// The cheapest footstep within the goal radius, if any.
    fn at_goal(&self, goal: &Vector2<f64>) -> Option<usize> {
        (1..self.nodes.len())
            .filter(|&k| self.settings.stands_at(&self.nodes[k].step, goal))
            .min_by(|&a, &b| self.nodes[a].cost.total_cmp(&self.nodes[b].cost))
    }

    /// The plan from the stance: the cheapest to a footstep where the robot
    /// stands at the goal ([`FootstepSettings::stands_at`]), the other foot
    /// then set beside it where it can be (R1–R3),
    /// or, when no footstep reaches the goal, the one to the footstep
    /// that needs the fewest steps to it at the least
    /// ([`FootstepSettings::steps_to`]; the nearest one when the goal's
    /// height is not known), toward what is not seen yet. Empty when the
    /// tree has no footstep.
    pub fn plan(&self, patches: &Patches, goal: &Vector2<f64>) -> Vec<Footstep> {
        let distance = |k: usize| (self.nodes[k].step.position.xy() - goal).norm();
        let steps = |k: usize| self.settings.steps_to(&self.nodes[k].step, goal);
        let reached = self.at_goal(goal);
        let end = reached.or_else(|| {
            (1..self.nodes.len()).min_by(|&a, &b| {
                steps(a)
                    .total_cmp(&steps(b))
                    .then(distance(a).total_cmp(&distance(b)))
                    .then(self.nodes[a].cost.total_cmp(&self.nodes[b].cost))
            })
        });
        let mut plan = Vec::new();
        let mut k = end;
        while let Some(n) = k.filter(|&n| n != 0) {
            plan.push(self.nodes[n].step);
            k = self.nodes[n].parent;
        }
        plan.reverse();
        if reached.is_some() {
            let behind = match plan.len() {
                0 => None,
                1 => Some(self.nodes[0].step),
                n => Some(plan[n - 2]),
            };
            if let (Some(behind), Some(last)) = (behind, plan.last()) {
                plan.extend(self.settings.closing(patches, &behind, last));
            }
        }
        plan
    }

    /// The cost of the cheapest plan reaching the goal, if one does.
    pub fn cost(&self, goal: &Vector2<f64>) -> Option<f64> {
        self.at_goal(goal).map(|k| self.nodes[k].cost)
    }

    /// Whether the plan ends at the goal: its last footstep, or the one
    /// before the feet were set side by side, within the goal radius.
    pub fn reaches(&self, plan: &[Footstep], goal: &Vector2<f64>) -> bool {
        self.settings.reaches(plan, goal)
    }
}

/// The rectangle holding every patch, if any.
fn bounds(patches: &Patches) -> Option<(Vector2<f64>, Vector2<f64>)> {
    patches.patches.iter().fold(None, |acc, p| {
        Some(match acc {
            None => (p.min, p.max),
            Some((lo, hi)) => (p.min.inf(&lo), p.max.sup(&hi)),
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_terrain::{Block, block, known};

    /// Three steps up of 4 cm (treads 0.3 m deep from x = 0.5), a landing.
    fn stairs() -> Vec<Block> {
        vec![
            block([0.5, 2.5], [-1.0, 1.0], 0.04),
            block([0.8, 2.5], [-1.0, 1.0], 0.08),
            block([1.1, 2.5], [-1.0, 1.0], 0.12),
        ]
    }

    /// The feet side by side at x = 0, facing +x.
    fn stance() -> (Footstep, Footstep) {
        let foot = |y: f64, side: Side| Footstep {
            position: Vector3::new(0.0, y, 0.0),
            heading: 0.0,
            side,
            patch: 0,
            apex: 0.0,
        };
        (foot(0.06, Side::Left), foot(-0.06, Side::Right))
    }

    /// The true height under every corner of the sole, if all the same:
    /// the highest block holding the point, or the ground.
    fn true_height(blocks: &[Block], p: &Vector2<f64>) -> f64 {
        blocks
            .iter()
            .filter(|b| p.x > b.min.x && p.x < b.max.x && p.y > b.min.y && p.y < b.max.y)
            .map(|b| b.top)
            .fold(0.0, f64::max)
    }

    /// Checks a plan against the true terrain and the ranges.
    fn check(
        plan: &[Footstep],
        start: (Footstep, Footstep),
        blocks: &[Block],
        s: &FootstepSettings,
    ) {
        let mut stance = [start.1, start.0];
        for f in plan {
            // R1: every corner on the same true surface, at its height.
            for c in f.corners(s.sole, 0.0) {
                let h = true_height(blocks, &c);
                assert!(
                    (h - f.position.z).abs() < 1e-6,
                    "{f:?}: corner {c:?} on {h}"
                );
            }
            // R2 in the support foot's frame.
            let support = stance[1];
            assert_eq!(support.side, f.side.other());
            let [fwd, out, turn, rise] = support.relative(f);
            assert!(
                fwd >= s.forward[0] - 1e-9 && fwd <= s.forward_max(rise) + 1e-9,
                "{fwd}"
            );
            assert!(
                out >= s.lateral[0] - 1e-9 && out <= s.lateral[1] + 1e-9,
                "{out}"
            );
            assert!(turn.abs() <= s.turn + 1e-9 && rise.abs() <= s.step_height + 1e-6);
            // R3: the swing's height change, and its apex clear of the
            // true terrain along the way.
            let from = stance[0];
            assert!((f.position.z - from.position.z).abs() <= s.step_height + 1e-6);
            for k in 0..=50 {
                // The sole carried straight, turning evenly.
                let g = k as f64 / 50.0;
                let carried = Footstep {
                    position: from.position + (f.position - from.position) * g,
                    heading: from.heading + wrap_angle(f.heading - from.heading) * g,
                    ..*f
                };
                for p in carried.corners(s.sole, 0.0) {
                    assert!(
                        f.apex >= true_height(blocks, &p) + s.clearance - 1e-6,
                        "{f:?}"
                    );
                }
            }
            stance = [support, *f];
        }
    }

    fn plan_on(
        blocks: &[Block],
        goal: Vector2<f64>,
        s: FootstepSettings,
        iterations: u64,
    ) -> (FootstepPlanner, Vec<Footstep>) {
        let patches = known(blocks);
        let (left, right) = stance();
        let mut planner =
            FootstepPlanner::new(s, &patches, left, right).expect("the start stands on the ground");
        planner.grow(&patches, &goal, iterations, &mut SplitMix64::new(7));
        let plan = planner.plan(&patches, &goal);
        (planner, plan)
    }

    #[test]
    fn the_plan_climbs_the_stairs_one_tread_at_a_time() {
        let blocks = stairs();
        let goal = Vector2::new(1.6, 0.0);
        let s = FootstepSettings::default();
        let (planner, plan) = plan_on(&blocks, goal, s.clone(), 3000);
        assert!(
            planner.reaches(&plan, &goal),
            "{} footsteps, ends at {:?}",
            planner.len(),
            plan.last()
        );
        check(&plan, stance(), &blocks, &s);
        assert!((plan.last().unwrap().position.z - 0.12).abs() < 1e-6);
    }

    #[test]
    fn a_step_higher_than_the_limit_is_not_climbed() {
        let blocks = vec![block([0.5, 2.5], [-1.0, 1.0], 0.06)];
        let goal = Vector2::new(1.2, 0.0);
        let s = FootstepSettings::default();
        let (planner, plan) = plan_on(&blocks, goal, s.clone(), 1500);
        assert!(!planner.reaches(&plan, &goal));
        check(&plan, stance(), &blocks, &s);
        assert!(plan.iter().all(|f| f.position.z == 0.0));
        // It gets as near as the ground allows: to the riser's foot.
        let last = plan.last().expect("a plan toward the goal");
        assert!(last.position.x > 0.3, "{last:?}");
    }

    #[test]
    fn a_stepping_stone_too_small_for_a_sole_and_a_gap_are_stepped_round() {
        // A floor at 10 cm with a trench 12 cm wide (down to the ground)
        // across the straight way, a bridge over it at y > 0.15, and a
        // 6 × 6 cm stone 3 cm up on the way.
        let terrain = vec![
            block([-0.5, 0.6], [-1.0, 1.0], 0.1),
            block([0.72, 2.5], [-1.0, 1.0], 0.1),
            block([0.6, 0.72], [0.15, 1.0], 0.1),
            block([0.3, 0.36], [-0.03, 0.03], 0.13),
        ];
        let goal = Vector2::new(1.2, 0.0);
        let s = FootstepSettings::default();
        let patches = known(&terrain);
        let (left, right) = stance();
        let lift = |mut f: Footstep| {
            f.position.z = 0.1;
            f
        };
        let mut planner =
            FootstepPlanner::new(s.clone(), &patches, lift(left), lift(right)).unwrap();
        planner.grow(&patches, &goal, 5000, &mut SplitMix64::new(3));
        let plan = planner.plan(&patches, &goal);
        assert!(
            planner.reaches(&plan, &goal),
            "{} {:?}",
            planner.len(),
            plan.last()
        );
        check(&plan, (lift(left), lift(right)), &terrain, &s);
        // Round the trench: over the bridge at y > 0.15 (this bug trap
        // takes the tree 5000 samples on 4 seeds of 1-7, seed 3 among them).
        assert!(plan.iter().all(|f| (f.position.z - 0.1).abs() < 1e-6));
        assert!(plan.iter().any(|f| f.position.y > 0.15));
    }

    #[test]
    fn growing_the_tree_longer_never_makes_the_plan_dearer() {
        // A 4 cm platform 0.3 m square in the way, ground round it; the
        // height objective weighs going over it against going round.
        let blocks = vec![block([0.3, 0.6], [-0.15, 0.15], 0.04)];
        let goal = Vector2::new(0.9, 0.0);
        let s = FootstepSettings {
            objective: Objective::HeightVariation,
            ..FootstepSettings::default()
        };
        let patches = known(&blocks);
        let (left, right) = stance();
        let mut planner = FootstepPlanner::new(s.clone(), &patches, left, right).unwrap();
        let mut rng = SplitMix64::new(5);
        let mut costs = Vec::new();
        for _ in 0..6 {
            planner.grow(&patches, &goal, 500, &mut rng);
            costs.push(planner.cost(&goal));
        }
        assert!(costs.iter().all(Option::is_some), "{costs:?}");
        assert!(costs.windows(2).all(|w| w[1] <= w[0]), "{costs:?}");
        // The cost is what the objective says of the plan.
        let plan = planner.plan(&patches, &goal);
        check(&plan, stance(), &blocks, &s);
        let mut support = left;
        let mut expected = 0.0;
        // Up to the footstep at the goal (the other foot is set beside it
        // after).
        let at_goal = plan
            .iter()
            .position(|f| s.stands_at(f, &goal))
            .expect("the plan reaches the goal");
        for f in &plan[..=at_goal] {
            expected += 1.0 + (f.position.z - support.position.z).abs() / HEIGHT_PER_STEP;
            support = *f;
        }
        assert!(
            (costs[5].unwrap() - expected).abs() < 1e-6,
            "{costs:?} vs {expected}"
        );
    }

    #[test]
    fn a_footstep_beside_a_tall_block_leaves_the_legs_room_or_is_refused() {
        // A 48 cm block whose side is at y = 0.2; the left sole (9 cm wide,
        // heading along x) on the ground beside it, its edge 1, then 6 cm
        // from the block. With 5 cm of leg room and the knee 15 cm up at
        // the lowest, the nearer one is refused; a 12 cm block that near
        // (under the knee) is not.
        let s = FootstepSettings {
            leg_room: 0.05,
            knee_height: 0.15,
            ..FootstepSettings::default()
        };
        let step = |edge_gap: f64| Footstep {
            position: Vector3::new(1.0, 0.2 - edge_gap - 0.045, 0.0),
            heading: 0.0,
            side: Side::Left,
            patch: 0,
            apex: 0.0,
        };
        let tall = known(&[block([0.5, 1.5], [0.2, 0.8], 0.48)]);
        assert!(s.place(&tall, step(0.01)).is_none());
        assert!(s.place(&tall, step(0.06)).is_some());
        let no_room = FootstepSettings {
            leg_room: 0.0,
            ..s.clone()
        };
        assert!(no_room.place(&tall, step(0.01)).is_some());
        let low = known(&[block([0.5, 1.5], [0.2, 0.8], 0.12)]);
        assert!(s.place(&low, step(0.01)).is_some());
    }

    #[test]
    fn with_the_goals_height_a_step_up_to_it_ranks_before_the_floor_beside_it() {
        // A goal 0.48 m up at (2, 2.1); steps of at most 0.35 m forward and
        // 0.1 m up. The floor 0.7 m from it needs max(0.7/0.35, 0.48/0.1)
        // = 4.8 steps at the least; a stair 0.32 m up, 1.2 m away,
        // max(3.43, 1.6) = 3.43. Without the height, the floor is nearer.
        let mut s = FootstepSettings {
            forward: [-0.1, 0.35],
            step_height: 0.1,
            goal_height: Some(0.48),
            ..FootstepSettings::default()
        };
        let at = |x: f64, y: f64, z: f64| Footstep {
            position: Vector3::new(x, y, z),
            heading: 0.0,
            side: Side::Left,
            patch: 0,
            apex: 0.0,
        };
        let goal = Vector2::new(2.0, 2.1);
        let (floor, stair) = (at(1.3, 2.1, 0.0), at(2.0, 0.9, 0.32));
        assert!((s.steps_to(&floor, &goal) - 4.8).abs() < 1e-9);
        assert!((s.steps_to(&stair, &goal) - 1.2 / 0.35).abs() < 1e-9);
        s.goal_height = None;
        assert!((s.steps_to(&floor, &goal) - 2.0).abs() < 1e-9);
        assert!(s.steps_to(&floor, &goal) < s.steps_to(&stair, &goal));
    }

    #[test]
    fn a_start_foot_off_the_patches_is_refused() {
        let patches = known(&stairs());
        let (mut left, right) = stance();
        left.position.x = 0.5; // across the first riser
        let e =
            FootstepPlanner::new(FootstepSettings::default(), &patches, left, right).unwrap_err();
        assert_eq!(e, StartError::OffPatch(Side::Left));
    }
}
