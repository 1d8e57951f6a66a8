//! Feasibility-aware plan adaptation, FAPA (Cipriano, Maximo, Scianca,
//! Lanari, Oriolo, "Feasibility-aware plan adaptation in humanoid gait
//! generation", Humanoids 2023; PLANNERS.md §6): before IS-MPC's QP, the
//! next footsteps' positions and the next single supports' durations are
//! changed as little as possible so that the gait's state is in IS-MPC's
//! feasibility region again — after a push, say, where the plan as it was
//! leaves the QP without a solution.
//!
//! The problem: minimise Σ ‖Δp_j‖² + w (T − T̂)² over the displacements
//! Δp_j of the footsteps that may still move and the duration T of the
//! single support under way (or the next), subject to
//!
//! - (a) kinematics: each footstep within the forward and lateral ranges
//!   of the one before (R2), the turns kept;
//! - (b) timing: T between the shortest single support (for the one under
//!   way, no shorter than it has run and its swing needs to end) and
//!   1.5 T̂, no swing faster than the swing speed;
//! - (c) patches: each sole wholly on one horizontal patch (R1) — its own
//!   (F-FAPA), or for the first footstep that may move any patch within
//!   its reach (V-FAPA);
//! - (d) the current footstep: the one being swung to moves at most as far
//!   as the swing's time left allows, and not at all late in the swing;
//! - (e) gait feasibility: the DCM inside [`IsMpc::dcm_bounds`] by a margin.
//!
//! For a given T and choice of patches the DCM bounds are affine in the
//! positions (the moving boxes' centres are), so the problem is a QP in the
//! displacements, solved by Clarabel with the patch as a rectangle round
//! the footstep; the NLP in T is solved over a grid of durations, and
//! V-FAPA's mixed-integer choice of patch by enumeration. Every candidate
//! is checked again with R1–R3 on the patches and the DCM bounds of the
//! schedule it gives; the cheapest that holds is the adaptation.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    SupportedConeT,
};
use nalgebra::{Rotation2, Vector2, Vector3};

use crate::elevation::Patches;
use crate::footsteps::{Footstep, FootstepSettings};
use crate::ismpc::{DcmBounds, GaitState, IsMpc, Resume};

/// Whether the footsteps keep their patches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PatchChoice {
    /// F-FAPA: every footstep on the patch it was planned on.
    Fixed,
    /// V-FAPA: the first footstep that may move on any patch it reaches.
    Variable,
}

/// FAPA's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FapaSettings {
    /// Fixed or variable patches.
    pub patch: PatchChoice,
    /// Footsteps that may move, from the first that can.
    pub footsteps: usize,
    /// The shortest single support, s.
    pub single_min: f64,
    /// Steps of the grid of single-support durations tried besides the
    /// planned one (the grid has one value more).
    pub timings: usize,
    /// Weight of the duration's change, m²/s².
    pub timing_weight: f64,
    /// FAPA adapts the plan when the DCM is less than this inside IS-MPC's
    /// feasibility bounds, m.
    pub trigger: f64,
    /// It brings the DCM this far inside where it can (room for a push
    /// that goes on), else half as far, else just inside, m.
    pub margin: f64,
    /// The farthest a footstep moves, m.
    pub reach: f64,
    /// The swing foot's greatest mean speed over its travel, m/s.
    pub swing_speed: f64,
}

impl Default for FapaSettings {
    fn default() -> Self {
        FapaSettings {
            patch: PatchChoice::Fixed,
            footsteps: 2,
            single_min: 0.5,
            timings: 6,
            timing_weight: 0.1,
            trigger: 0.005,
            margin: 0.01,
            reach: 0.25,
            swing_speed: f64::INFINITY,
        }
    }
}

/// The walk as FAPA finds it at one control step.
#[derive(Debug, Clone, Copy)]
pub struct Situation<'a> {
    /// The gait's state.
    pub state: &'a GaitState,
    /// Now, s.
    pub time: f64,
    /// Where the schedule being walked starts.
    pub resume: &'a Resume,
    /// The footsteps ahead.
    pub plan: &'a [Footstep],
    /// Their single supports, s.
    pub singles: &'a [f64],
    /// The first footstep that may move (those before are landed or too
    /// late in their swing).
    pub movable_from: usize,
    /// How far that footstep may still move, m (the swing's time left,
    /// for one being swung to; `f64::INFINITY` for one not yet started).
    pub first_move: f64,
    /// The single support whose duration may change: the one under way
    /// or the next.
    pub timed_from: usize,
    /// Its shortest duration now, s (for one under way: the time it has
    /// run and the least the swing needs to end).
    pub shortest: f64,
}

/// FAPA's answer: the plan and timing to walk from now on.
#[derive(Debug, Clone, PartialEq)]
pub struct Adaptation {
    /// The footsteps ahead, adapted.
    pub plan: Vec<Footstep>,
    /// Their single supports, s.
    pub singles: Vec<f64>,
    /// Σ ‖Δp‖² + w (T − T̂)².
    pub cost: f64,
    /// Candidates (duration and patches) solved.
    pub candidates: usize,
}

/// The plan adapted so that the DCM is inside IS-MPC's feasibility region
/// again, if it can be (see the module's documentation); `None` when no
/// candidate holds.
pub fn adapt(
    mpc: &IsMpc,
    footsteps: &FootstepSettings,
    patches: &Patches,
    settings: &FapaSettings,
    situation: &Situation<'_>,
) -> Option<Adaptation> {
    let Situation { singles, .. } = *situation;
    let first = situation.movable_from;
    // The footsteps on the patches as they are now (the map's patches are
    // numbered afresh at every segmentation).
    let mut placed = situation.plan.to_vec();
    for f in placed.iter_mut().skip(first) {
        if let Some(p) = footsteps.place(patches, *f) {
            *f = p;
        }
    }
    let plan = &placed[..];
    let situation = &Situation { plan, ..*situation };
    let movable = first..plan.len().min(first + settings.footsteps);
    let dcm = situation.state.dcm(mpc.settings());
    // The durations tried for the single support under way or next: the
    // planned one, then a grid from the shortest allowed to 1.5 times it.
    let planned = singles.get(situation.timed_from).copied();
    let durations: Vec<Option<f64>> = match planned {
        None => vec![None],
        Some(t) => {
            let lo = settings.single_min.max(situation.shortest).min(t);
            let hi = 1.5 * t;
            let n = settings.timings.max(1);
            std::iter::once(Some(t))
                .chain((0..=n).map(|k| Some(lo + (hi - lo) * k as f64 / n as f64)))
                .collect()
        }
    };
    // The patch choices: each movable footstep's own, and for V-FAPA the
    // first one's other patches in reach.
    let mut choices: Vec<Vec<Region>> = Vec::new();
    if !movable.is_empty() {
        let own: Vec<Region> = movable
            .clone()
            .filter_map(|j| Region::on(patches, footsteps, &plan[j], plan[j].patch, settings.reach))
            .collect();
        if own.len() == movable.len() {
            choices.push(own.clone());
            if settings.patch == PatchChoice::Variable {
                let f = &plan[first];
                for k in (0..patches.patches.len()).filter(|&k| k != f.patch) {
                    if let Some(r) = Region::on(patches, footsteps, f, k, settings.reach) {
                        let mut c = own.clone();
                        c[0] = r;
                        choices.push(c);
                    }
                }
            }
        }
    }
    if choices.is_empty() {
        choices.push(Vec::new());
    }
    // Each duration's single supports and feasibility bounds, once for
    // every patch choice and margin.
    let n = choices[0].len();
    let durations: Vec<(Option<f64>, Vec<f64>, Affine)> = durations
        .into_iter()
        .map(|duration| {
            let mut timed = singles.to_vec();
            if let (Some(d), Some(t)) = (duration, timed.get_mut(situation.timed_from)) {
                *t = d;
            }
            let affine = Affine::of(mpc, situation, &timed, n);
            (duration, timed, affine)
        })
        .collect();
    let mut candidates = 0;
    let search = Search {
        mpc,
        footsteps,
        patches,
        settings,
        situation,
        dcm,
        planned,
    };
    [settings.margin, settings.margin / 2.0, 0.0]
        .into_iter()
        .find_map(|margin| {
            search
                .best(margin, &durations, &choices, &mut candidates)
                .map(|b| Adaptation { candidates, ..b })
        })
}

/// One FAPA problem, searched over durations and patch choices.
struct Search<'a> {
    mpc: &'a IsMpc,
    footsteps: &'a FootstepSettings,
    patches: &'a Patches,
    settings: &'a FapaSettings,
    situation: &'a Situation<'a>,
    dcm: Vector3<f64>,
    /// The planned duration of the single support that may change.
    planned: Option<f64>,
}

impl Search<'_> {
    /// The cheapest candidate bringing the DCM `margin` inside the bounds.
    fn best(
        &self,
        margin: f64,
        durations: &[(Option<f64>, Vec<f64>, Affine)],
        choices: &[Vec<Region>],
        candidates: &mut usize,
    ) -> Option<Adaptation> {
        let Search {
            mpc,
            footsteps,
            patches,
            settings,
            situation,
            planned,
            ..
        } = *self;
        let dcm = self.dcm;
        let plan = situation.plan;
        let mut best: Option<Adaptation> = None;
        for (duration, timed, affine) in durations {
            let timing_cost = match (duration, planned) {
                (Some(d), Some(p)) => settings.timing_weight * (d - p).powi(2),
                _ => 0.0,
            };
            for regions in choices {
                if best.as_ref().is_some_and(|b| b.cost <= timing_cost) {
                    continue;
                }
                *candidates += 1;
                let Some(moved) = solve(
                    footsteps, settings, situation, timed, regions, affine, &dcm, margin,
                ) else {
                    continue;
                };
                let cost = timing_cost
                    + moved
                        .iter()
                        .zip(plan)
                        .map(|(m, f)| (m.position.xy() - f.position.xy()).norm_squared())
                        .sum::<f64>();
                if best.as_ref().is_some_and(|b| b.cost <= cost) {
                    continue;
                }
                let Some(moved) = checked(
                    mpc, footsteps, patches, settings, situation, moved, timed, &dcm, margin,
                ) else {
                    continue;
                };
                best = Some(Adaptation {
                    plan: moved,
                    singles: timed.clone(),
                    cost,
                    candidates: 0,
                });
            }
        }
        best
    }
}

/// Where a footstep's centre may go on a patch: a rectangle of
/// displacements from where it was planned (world axes), found by moving
/// the sole from a seed on the patch along each axis while R1 holds.
#[derive(Debug, Clone, Copy)]
struct Region {
    /// The footstep on the patch at the seed (its height, its patch).
    seed: Footstep,
    /// Lowest and highest displacement from the planned position, m.
    lo: Vector2<f64>,
    hi: Vector2<f64>,
}

impl Region {
    fn on(
        patches: &Patches,
        footsteps: &FootstepSettings,
        f: &Footstep,
        patch: usize,
        reach: f64,
    ) -> Option<Region> {
        let p = &patches.patches[patch];
        let at = |xy: Vector2<f64>| {
            let step = Footstep {
                position: Vector3::new(xy.x, xy.y, p.height),
                ..*f
            };
            (patches.under(&step.corners(footsteps.sole, 0.0)) == Some(patch))
                .then_some(Footstep { patch, ..step })
        };
        // The seed: the planned position, else the nearest point of the
        // patch's bounding box (inset by half the sole's diagonal), else
        // its centre.
        let half = Vector2::new(footsteps.sole[0], footsteps.sole[1]).norm() / 2.0;
        let inset = |a: usize| (p.min[a] + half, p.max[a] - half);
        let clamped = Vector2::from_fn(|a, _| {
            let (lo, hi) = inset(a);
            if lo <= hi {
                f.position[a].clamp(lo, hi)
            } else {
                p.center[a]
            }
        });
        let planned = f.position.xy();
        let seed = [planned, clamped, p.center.xy().coords]
            .into_iter()
            .filter(|s| (s - planned).norm() <= reach)
            .find_map(at)?;
        // How far the sole goes along an axis and stays on the patch, to
        // a cell: by bisection (the patch taken to have no holes on the
        // way).
        let extent = |axis: usize, sign: f64| {
            let mut unit = Vector2::zeros();
            unit[axis] = sign;
            let holds = |d: f64| at(seed.position.xy() + unit * d).is_some();
            if holds(reach) {
                return reach;
            }
            let (mut inside, mut outside) = (0.0, reach);
            while outside - inside > patches.resolution() {
                let mid = (inside + outside) / 2.0;
                if holds(mid) {
                    inside = mid;
                } else {
                    outside = mid;
                }
            }
            inside
        };
        let offset = seed.position.xy() - planned;
        Some(Region {
            seed,
            lo: offset - Vector2::new(extent(0, -1.0), extent(1, -1.0)),
            hi: offset + Vector2::new(extent(0, 1.0), extent(1, 1.0)),
        })
    }
}

/// IS-MPC's feasibility bounds as an affine function of the
/// displacements (x, y of each footstep that may move): their value at
/// none and their change per metre along each. They depend on the
/// footsteps' positions in the plane only, not on their patches.
struct Affine {
    b0: DcmBounds,
    gradients: Vec<(Vector2<f64>, Vector2<f64>)>,
}

impl Affine {
    /// The bounds for `situation`'s plan with `singles`, `n` footsteps
    /// from the first movable one moving.
    fn of(mpc: &IsMpc, situation: &Situation<'_>, singles: &[f64], n: usize) -> Affine {
        let first = situation.movable_from;
        let bounds = |moved: Option<usize>| {
            let mut plan = situation.plan.to_vec();
            if let Some(i) = moved {
                plan[first + i / 2].position[i % 2] += PROBE;
            }
            let schedule = situation.resume.schedule(&plan, singles);
            mpc.dcm_bounds(&situation.state.zmp, situation.time, &schedule)
        };
        const PROBE: f64 = 0.01;
        let b0 = bounds(None);
        let gradients = (0..2 * n)
            .map(|i| {
                let b = bounds(Some(i));
                ((b.lo - b0.lo) / PROBE, (b.hi - b0.hi) / PROBE)
            })
            .collect();
        Affine { b0, gradients }
    }
}

/// The QP for one duration and choice of patches: the footsteps moved,
/// the DCM `margin` inside the bounds.
#[allow(clippy::too_many_arguments)]
fn solve(
    footsteps: &FootstepSettings,
    settings: &FapaSettings,
    situation: &Situation<'_>,
    singles: &[f64],
    regions: &[Region],
    affine: &Affine,
    dcm: &Vector3<f64>,
    margin: f64,
) -> Option<Vec<Footstep>> {
    let plan = situation.plan;
    let first = situation.movable_from;
    let n = regions.len();
    // The plan with the footsteps on their patches' seeds' heights.
    let mut base = plan.to_vec();
    for (k, r) in regions.iter().enumerate() {
        base[first + k].position.z = r.seed.position.z;
        base[first + k].patch = r.seed.patch;
    }
    let moved = |delta: &[f64]| {
        let mut p = base.clone();
        for k in 0..n {
            p[first + k].position.x += delta[2 * k];
            p[first + k].position.y += delta[2 * k + 1];
        }
        p
    };
    let Affine { b0, gradients } = affine;
    // Rows of A x ≤ b.
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    let m = margin;
    for axis in 0..2 {
        // lo0 + G_lo x + m ≤ u  and  u ≤ hi0 + G_hi x − m.
        rows.push((
            gradients.iter().map(|g| g.0[axis]).collect(),
            dcm[axis] - b0.lo[axis] - m,
        ));
        rows.push((
            gradients.iter().map(|g| -g.1[axis]).collect(),
            b0.hi[axis] - m - dcm[axis],
        ));
    }
    for (k, r) in regions.iter().enumerate() {
        let limit = if k == 0 {
            situation.first_move.min(settings.reach)
        } else {
            settings.reach
        };
        for axis in 0..2 {
            let mut row = vec![0.0; 2 * n];
            row[2 * k + axis] = 1.0;
            rows.push((row.clone(), r.hi[axis].min(limit)));
            row[2 * k + axis] = -1.0;
            rows.push((row, (-r.lo[axis]).min(limit)));
        }
    }
    // R2 from each footstep to the next, where either may move: forward
    // and outward in the earlier one's frame.
    let stance = |j: usize| {
        if j == 0 {
            situation.resume.support
        } else {
            base[j - 1]
        }
    };
    for (j, &f) in base.iter().enumerate().take(first + n + 1).skip(first) {
        let prev = stance(j);
        let rot = Rotation2::new(-prev.heading);
        let (ax, ay) = (rot.matrix()[(0, 0)], rot.matrix()[(0, 1)]);
        let (bx, by) = (rot.matrix()[(1, 0)], rot.matrix()[(1, 1)]);
        let sign = f.side.sign();
        let [forward, outward, _, rise] = prev.relative(&f);
        let forward_max = footsteps.forward_max(rise);
        let mut along = vec![0.0; 2 * n];
        let mut across = vec![0.0; 2 * n];
        for (index, s) in [(j, 1.0), (j.wrapping_sub(1), -1.0)] {
            if index >= first && index < first + n {
                let k = index - first;
                along[2 * k] += s * ax;
                along[2 * k + 1] += s * ay;
                across[2 * k] += s * sign * bx;
                across[2 * k + 1] += s * sign * by;
            }
        }
        let negated = |r: &Vec<f64>| r.iter().map(|x| -x).collect::<Vec<f64>>();
        rows.push((along.clone(), forward_max - forward));
        rows.push((negated(&along), forward - footsteps.forward[0]));
        rows.push((across.clone(), footsteps.lateral[1] - outward));
        rows.push((negated(&across), outward - footsteps.lateral[0]));
    }
    // No swing faster than the swing speed: ‖p_j − p_behind‖ ≤ v T_j for
    // each moved footstep (p_behind: where its foot swings from, two
    // footsteps back), a second-order cone.
    let mut cones: Vec<[(Vec<f64>, f64); 3]> = Vec::new();
    let before = |j: usize| match j {
        0 => situation.resume.swing,
        1 => situation.resume.support,
        _ => base[j - 2],
    };
    if settings.swing_speed.is_finite() {
        for k in 0..n {
            let j = first + k;
            let behind = before(j);
            let d = base[j].position.xy() - behind.position.xy();
            let mut cone = [
                (vec![0.0; 2 * n], settings.swing_speed * singles[j]),
                (vec![0.0; 2 * n], d.x),
                (vec![0.0; 2 * n], d.y),
            ];
            for axis in 0..2 {
                cone[1 + axis].0[2 * k + axis] = -1.0;
                if j >= first + 2 {
                    cone[1 + axis].0[2 * (k - 2) + axis] = 1.0;
                }
            }
            cones.push(cone);
        }
    }
    let x = minimum_norm(2 * n, &rows, &cones)?;
    Some(moved(&x))
}

/// The least ‖x‖² with every `a·x ≤ b` of `rows` and every `cones`'
/// (b₀ − a₀·x, b₁ − a₁·x, b₂ − a₂·x) in the second-order cone, if any, by
/// Clarabel.
fn minimum_norm(
    n: usize,
    rows: &[(Vec<f64>, f64)],
    cones: &[[(Vec<f64>, f64); 3]],
) -> Option<Vec<f64>> {
    if n == 0 {
        let inside = cones.iter().all(|c| c[0].1 >= c[1].1.hypot(c[2].1));
        return (inside && rows.iter().all(|(_, b)| *b >= 0.0)).then(Vec::new);
    }
    let p = CscMatrix::new(n, n, (0..=n).collect(), (0..n).collect(), vec![2.0; n]);
    let all: Vec<&(Vec<f64>, f64)> = rows.iter().chain(cones.iter().flatten()).collect();
    let dense: Vec<Vec<f64>> = all.iter().map(|(a, _)| a.clone()).collect();
    let a = CscMatrix::from(&dense);
    let b: Vec<f64> = all.iter().map(|(_, b)| *b).collect();
    let mut kinds: Vec<SupportedConeT<f64>> = vec![NonnegativeConeT(rows.len())];
    kinds.extend(cones.iter().map(|_| SecondOrderConeT(3)));
    let settings = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &vec![0.0; n], &a, &b, &kinds, settings).ok()?;
    solver.solve();
    matches!(solver.solution.status, SolverStatus::Solved).then(|| solver.solution.x.clone())
}

/// A candidate checked again as it would be walked: R1–R3 for every
/// moved footstep and the one after (their swing apexes updated; the one
/// being swung to may not need a higher one), no swing faster than the
/// swing speed, and the DCM inside the bounds of the schedule it gives (by
/// half the `margin` the QP was solved for).
#[allow(clippy::too_many_arguments)]
fn checked(
    mpc: &IsMpc,
    footsteps: &FootstepSettings,
    patches: &Patches,
    settings: &FapaSettings,
    situation: &Situation<'_>,
    mut plan: Vec<Footstep>,
    singles: &[f64],
    dcm: &Vector3<f64>,
    margin: f64,
) -> Option<Vec<Footstep>> {
    let first = situation.movable_from;
    let last = (first + settings.footsteps + 1).min(plan.len());
    let (mut behind, mut stance) = (situation.resume.swing, situation.resume.support);
    for j in 0..last {
        let f = &mut plan[j];
        if j >= first {
            let on = footsteps.place(patches, *f)?;
            if on.patch != f.patch || (on.position.z - f.position.z).abs() > 1e-9 {
                return None;
            }
            let apex = footsteps.step_apex(patches, &behind, &stance, f)?;
            let swinging = j == first && situation.first_move.is_finite();
            if swinging {
                (apex <= f.apex + 1e-9).then_some(())?;
            } else {
                f.apex = apex;
            }
            let travel = (f.position.xy() - behind.position.xy()).norm();
            // (The QP's cone holds to its tolerance.)
            (travel <= settings.swing_speed * singles[j] + 1e-6).then_some(())?;
        }
        behind = stance;
        stance = *f;
    }
    let schedule = situation.resume.schedule(&plan, singles);
    let bounds = mpc.dcm_bounds(&situation.state.zmp, situation.time, &schedule);
    (bounds.margin(dcm) >= margin / 2.0 - 1e-6).then_some(plan)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::footsteps::Side;
    use crate::ismpc::{MpcSettings, Schedule, Timing, middle};
    use crate::test_terrain::{block, known};

    /// Where the walk goes: the patches, the ranges, the soles' height
    /// and their distance from the walk's centre line.
    struct Terrain {
        patches: Patches,
        footsteps: FootstepSettings,
        height: f64,
        half_track: f64,
    }

    impl Terrain {
        /// Flat ground.
        fn flat() -> Self {
            Terrain {
                patches: known(&[]),
                footsteps: FootstepSettings::default(),
                height: 0.0,
                half_track: 0.06,
            }
        }

        /// Three 2 cm high strips along x with 2 cm gaps between: the
        /// left foot's (y from 0.01 to 0.13 m), the right foot's, 3 cm
        /// wider than its sole (−0.13 to −0.01 m), and beyond it another
        /// (−0.34 to −0.15 m), within the lateral reach.
        fn strips() -> Self {
            let x = [-0.3, 1.0];
            Terrain {
                patches: known(&[
                    block(x, [0.01, 0.13], 0.02),
                    block(x, [-0.13, -0.01], 0.02),
                    block(x, [-0.34, -0.15], 0.02),
                ]),
                footsteps: FootstepSettings {
                    lateral: [0.10, 0.30],
                    ..FootstepSettings::default()
                },
                height: 0.02,
                half_track: 0.07,
            }
        }

        fn foot(&self, x: f64, y: f64, side: Side) -> Footstep {
            Footstep {
                position: Vector3::new(x, y, self.height),
                heading: 0.0,
                side,
                patch: 0,
                // Swings clear the strips by the clearance.
                apex: self.height + self.footsteps.clearance,
            }
        }
    }

    /// FAPA with single supports down to 0.3 s.
    fn fapa(patch: PatchChoice) -> FapaSettings {
        FapaSettings {
            patch,
            single_min: 0.3,
            ..FapaSettings::default()
        }
    }

    /// What a walk did.
    struct Walked {
        /// The plan as walked.
        plan: Vec<Footstep>,
        /// Their single supports.
        singles: Vec<f64>,
        /// Adaptations made.
        adaptations: usize,
        /// The state at the end.
        end: GaitState,
    }

    /// Five 0.15 m footsteps on flat ground from the feet side by side,
    /// the DCM pushed sideways (toward the swing foot) by a disturbance of
    /// `push` m/s² for 0.1 s from t = 1.0 s, 0.2 s into the first swing;
    /// with FAPA or without. Err: when the QP failed.
    fn walk(terrain: &Terrain, push: f64, fapa: Option<FapaSettings>) -> Result<Walked, f64> {
        let s = MpcSettings::default();
        let (footsteps, patches) = (&terrain.footsteps, &terrain.patches);
        let foot = |x, side: Side| terrain.foot(x, side.sign() * terrain.half_track, side);
        let (left, right) = (foot(0.0, Side::Left), foot(0.0, Side::Right));
        let mut plan = vec![
            foot(0.15, Side::Right),
            foot(0.3, Side::Left),
            foot(0.45, Side::Right),
            foot(0.6, Side::Left),
            foot(0.6, Side::Right),
        ];
        let timing = Timing::default();
        let resume = Resume {
            from: middle(&left, &right),
            first: timing.shift,
            support: left,
            swing: right,
            start: 0.0,
            double: timing.double,
        };
        let mut singles = Schedule::singles(&right, &left, &plan, &timing);
        let mut schedule = resume.schedule(&plan, &singles);
        let h = s.gravity / (s.eta * s.eta);
        let mut state = GaitState {
            com: Vector3::new(0.0, 0.0, h + terrain.height),
            velocity: Vector3::zeros(),
            zmp: Vector3::new(0.0, 0.0, terrain.height),
        };
        let mut mpc = IsMpc::new(s);
        let settings = fapa.unwrap_or_default();
        let mut adaptations = 0;
        let steps = ((schedule.end() + 1.0) / s.delta) as usize;
        for k in 0..steps {
            let t = k as f64 * s.delta;
            if fapa.is_some() {
                // Phase 0 is the first double support, then a single and a
                // double support per footstep.
                let phase = schedule.phases.partition_point(|p| p.end <= t + 1e-9);
                let (movable_from, timed_from, shortest) = if phase % 2 == 1 {
                    let swing = &schedule.phases[phase];
                    let late = swing.end - t < 0.1;
                    (
                        phase / 2 + usize::from(late),
                        phase / 2,
                        t - swing.start + 0.1,
                    )
                } else {
                    (phase / 2, phase / 2, 0.0)
                };
                let bounds = mpc.dcm_bounds(&state.zmp, t, &schedule);
                if bounds.margin(&state.dcm(&s)) < settings.trigger && movable_from < plan.len() {
                    let situation = Situation {
                        state: &state,
                        time: t,
                        resume: &resume,
                        plan: &plan,
                        singles: &singles,
                        movable_from,
                        first_move: if phase % 2 == 1 { 0.25 } else { f64::INFINITY },
                        timed_from,
                        shortest,
                    };
                    if let Some(a) = adapt(&mpc, footsteps, patches, &settings, &situation) {
                        plan = a.plan;
                        singles = a.singles;
                        schedule = resume.schedule(&plan, &singles);
                        adaptations += 1;
                    }
                }
            }
            let v = mpc.step(&state, t, &schedule).map_err(|_| t)?;
            let d = if (1.0..1.1 - 1e-9).contains(&t) {
                Vector3::new(0.0, -push, 0.0)
            } else {
                Vector3::zeros()
            };
            state = state.advance_disturbed(&v, &d, s.delta, &s);
        }
        Ok(Walked {
            plan,
            singles,
            adaptations,
            end: state,
        })
    }

    #[test]
    fn unpushed_the_plan_is_walked_as_planned() {
        let walked =
            walk(&Terrain::flat(), 0.0, Some(fapa(PatchChoice::Fixed))).expect("a feasible walk");
        assert_eq!(walked.adaptations, 0);
    }

    #[test]
    fn fapa_keeps_the_gait_feasible_after_a_push_plain_is_mpc_cannot_absorb() {
        let push = 2.0;
        let failed = walk(&Terrain::flat(), push, None)
            .err()
            .expect("plain IS-MPC loses the gait");
        assert!(failed > 1.0, "{failed}");
        for choice in [PatchChoice::Fixed, PatchChoice::Variable] {
            let walked = walk(&Terrain::flat(), push, Some(fapa(choice))).expect("FAPA keeps it");
            assert!(walked.adaptations > 0);
            // The right foot landed sooner and farther out, within the
            // placement ranges from each footstep to the next.
            assert!(walked.singles[0] < 0.45, "{:?}", walked.singles);
            assert!(walked.plan[0].position.y < -0.062, "{:?}", walked.plan[0]);
            let terrain = Terrain::flat();
            let mut stance = terrain.foot(0.0, 0.06, Side::Left);
            for f in &walked.plan {
                assert!(
                    terrain.footsteps.stance_feasible(&stance, f),
                    "{stance:?} → {f:?}"
                );
                stance = *f;
            }
            // It ends at rest over the middle of its last two soles.
            let n = walked.plan.len();
            let centre = (walked.plan[n - 1].position + walked.plan[n - 2].position) / 2.0;
            assert!(
                (walked.end.com.xy() - centre.xy()).norm() < 0.01,
                "{:?}",
                walked.end.com
            );
            assert!(walked.end.velocity.norm() < 0.05);
        }
    }

    #[test]
    fn v_fapa_steps_onto_the_next_patch_where_f_fapa_finds_no_room() {
        // On the strips, with the swings' durations kept: the right foot's
        // strip leaves its sole a centimetre and a half each side, so the
        // plan cannot change enough on it; V-FAPA puts the right foot down
        // on the strip beyond, within R1–R3.
        let terrain = Terrain::strips();
        let kept = |patch| FapaSettings {
            patch,
            single_min: 0.5,
            ..FapaSettings::default()
        };
        let push = 1.5;
        assert!(walk(&terrain, push, None).is_err());
        assert!(walk(&terrain, push, Some(kept(PatchChoice::Fixed))).is_err());
        let walked =
            walk(&terrain, push, Some(kept(PatchChoice::Variable))).expect("V-FAPA keeps the gait");
        let right = walked.plan[0];
        assert!(
            right.position.y < -0.2 && right.position.y > -0.3,
            "{right:?}"
        );
        assert_eq!(
            terrain
                .patches
                .under(&right.corners(terrain.footsteps.sole, 0.0)),
            Some(right.patch)
        );
        assert!((terrain.patches.patches[right.patch].height - 0.02).abs() < 1e-6);
        let mut stance = terrain.foot(0.0, terrain.half_track, Side::Left);
        for f in &walked.plan {
            assert!(
                terrain.footsteps.stance_feasible(&stance, f),
                "{stance:?} → {f:?}"
            );
            stance = *f;
        }
    }
}
