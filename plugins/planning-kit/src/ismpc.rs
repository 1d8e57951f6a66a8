//! IS-MPC gait generation with the 3D motion model (Scianca, De Simone,
//! Lanari, Oriolo, "MPC for humanoid gait generation: stability and
//! feasibility", T-RO 2020; its 3D extension in Cipriano et al., RAS 2023).
//!
//! The CoM p_c moves so that (z̈_c + g)/(z_c − z_z) = η² stays constant,
//! which keeps the dynamics linear on every axis:
//!
//! p̈_c = η² (p_c − p_z) − g,   g = (0, 0, g),
//!
//! so with z̃_c = z_c − g/η² the vertical axis is a linear inverted
//! pendulum like x and y. The input is the ZMP velocity ṗ_z, constant over
//! each of the C steps of δ s of the preview. Each control step solves one
//! QP (Clarabel, its structure kept from step to step, only the data
//! updated):
//!
//! - minimise Σ ‖ṗ_z‖² + β Σ ‖p_z − p_mc‖² (p_mc: the moving constraint's
//!   centre);
//! - subject to the ZMP inside the moving box at every step — the stance
//!   sole's rectangle (shrunk by a margin) in single support, the box
//!   carried from one sole to the next in double support; vertically, the
//!   ZMP within a band round the stance sole's height (its patch);
//! - and IS-MPC's stability constraint on each axis, with the anticipative
//!   tail (the ZMP following the footstep plan after the preview):
//!   Σ_{i≥0} e^{−iηδ} (1 − e^{−ηδ})/η · ṗ_z,i = p_u − p_z,0, where
//!   p_u = p_c + ṗ_c/η is the divergent component of motion.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use nalgebra::{Rotation2, Vector3};

use crate::footsteps::{Footstep, Side};

/// A sole's pose: the centre of its rectangle and its heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolePose {
    /// Centre, m (z: the surface it stands on).
    pub position: Vector3<f64>,
    /// Heading about the vertical, rad.
    pub heading: f64,
}

impl From<&Footstep> for SolePose {
    fn from(f: &Footstep) -> Self {
        SolePose {
            position: f.position,
            heading: f.heading,
        }
    }
}

/// One phase of the gait: the ZMP's box carried from `from` to `to`
/// between `start` and `end` (single support: the same sole twice).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    /// Start, s.
    pub start: f64,
    /// End, s.
    pub end: f64,
    /// Where the box starts.
    pub from: SolePose,
    /// Where it ends.
    pub to: SolePose,
    /// The foot in the air (single support), with where it swings from
    /// and to.
    pub swing: Option<(Side, SolePose, SolePose)>,
}

/// The pose between two soles.
pub fn middle(a: &Footstep, b: &Footstep) -> SolePose {
    SolePose {
        position: (a.position + b.position) / 2.0,
        heading: a.heading + crate::footsteps::wrap_angle(b.heading - a.heading) / 2.0,
    }
}

/// How long the phases of a walk last.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Single support (a swing), s.
    pub single: f64,
    /// Double support between two swings, s.
    pub double: f64,
    /// The first double support, shifting the weight from both feet onto
    /// the support foot, s.
    pub shift: f64,
    /// The swing foot's greatest mean speed over its travel, m/s: a
    /// longer swing gets a longer single support (fast swings of heavy
    /// legs move the whole body's ZMP off the gait's).
    pub swing_speed: f64,
}

impl Timing {
    /// The single support of a swing travelling `travel` m.
    pub fn single_for(&self, travel: f64) -> f64 {
        self.single.max(travel / self.swing_speed)
    }
}

impl Default for Timing {
    fn default() -> Self {
        Timing {
            single: 0.5,
            double: 0.2,
            shift: 0.8,
            swing_speed: f64::INFINITY,
        }
    }
}

/// The timed gait of a footstep plan: the moving box at every instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    /// The phases, in time order, back to back.
    pub phases: Vec<Phase>,
}

impl Schedule {
    /// The gait that walks `plan` from the stance (`support` stays first,
    /// `swing` moves first), from time `start`: a double support moving
    /// the box from between the feet to the support sole (`timing.shift`
    /// s), then for every footstep a single support while it swings and a
    /// double support to it; at the end the box moves to between the last
    /// two soles and stays.
    pub fn walk(
        support: &Footstep,
        swing: &Footstep,
        plan: &[Footstep],
        start: f64,
        timing: &Timing,
    ) -> Self {
        let middle = middle(support, swing);
        Schedule::resume(middle, timing.shift, support, swing, plan, start, timing)
    }

    /// [`Schedule::walk`] from a box at `from` moved to the support sole
    /// in `first` s: after a swing has landed on `support` (the box was
    /// on `swing`'s sole, `first` the double support), the gait goes on
    /// with no jump in the box.
    pub fn resume(
        from: SolePose,
        first: f64,
        support: &Footstep,
        swing: &Footstep,
        plan: &[Footstep],
        start: f64,
        timing: &Timing,
    ) -> Self {
        let singles = Schedule::singles(swing, support, plan, timing);
        Resume {
            from,
            first,
            support: *support,
            swing: *swing,
            start,
            double: timing.double,
        }
        .schedule(plan, &singles)
    }

    /// The single supports [`Schedule::resume`] gives `plan`'s swings:
    /// [`Timing::single_for`] each one's travel.
    pub fn singles(
        swing: &Footstep,
        support: &Footstep,
        plan: &[Footstep],
        timing: &Timing,
    ) -> Vec<f64> {
        let mut behind = *swing;
        let mut stance = *support;
        plan.iter()
            .map(|f| {
                let travel = (f.position.xy() - behind.position.xy()).norm();
                behind = stance;
                stance = *f;
                timing.single_for(travel)
            })
            .collect()
    }

    /// When the last phase ends (the box stays after), s.
    pub fn end(&self) -> f64 {
        self.phases.last().map_or(0.0, |p| p.end)
    }

    /// The phase at time `t` (the last after the end, the first before
    /// the start).
    pub fn phase(&self, t: f64) -> &Phase {
        let k = self.phases.partition_point(|p| p.end <= t);
        &self.phases[k.min(self.phases.len() - 1)]
    }

    /// The moving box's centre and heading at time `t`.
    pub fn box_at(&self, t: f64) -> SolePose {
        let p = self.phase(t);
        let s = ((t - p.start) / (p.end - p.start)).clamp(0.0, 1.0);
        SolePose {
            position: p.from.position + (p.to.position - p.from.position) * s,
            heading: p.from.heading
                + crate::footsteps::wrap_angle(p.to.heading - p.from.heading) * s,
        }
    }
}

/// Where a schedule starts: what [`Schedule::resume`] is given but the
/// plan and its timing, kept to build the schedule again for a changed
/// plan (plan adaptation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resume {
    /// Where the ZMP's box starts.
    pub from: SolePose,
    /// The first double support (the box moved to the support sole), s.
    pub first: f64,
    /// The support foot.
    pub support: Footstep,
    /// The other foot, which swings first.
    pub swing: Footstep,
    /// When the schedule starts, s.
    pub start: f64,
    /// Every later double support, s.
    pub double: f64,
}

impl Resume {
    /// The schedule walking `plan` with each swing's single support given
    /// (`singles[k]` for `plan[k]`).
    pub fn schedule(&self, plan: &[Footstep], singles: &[f64]) -> Schedule {
        let mut phases = Vec::with_capacity(2 * plan.len() + 2);
        let mut t = self.start;
        let mut push = |from: SolePose, to: SolePose, d: f64, swing| {
            phases.push(Phase {
                start: t,
                end: t + d,
                from,
                to,
                swing,
            });
            t += d;
        };
        push(self.from, (&self.support).into(), self.first, None);
        let (mut stance, mut behind) = (self.support, self.swing);
        for (f, &single) in plan.iter().zip(singles) {
            let s = SolePose::from(&stance);
            push(s, s, single, Some((f.side, (&behind).into(), f.into())));
            push(s, f.into(), self.double, None);
            behind = stance;
            stance = *f;
        }
        push(
            (&stance).into(),
            middle(&stance, &behind),
            self.double,
            None,
        );
        Schedule { phases }
    }
}

/// The gait generator's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcSettings {
    /// η, 1/s (√(g/h) for a CoM h above the ZMP).
    pub eta: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Control period δ, s.
    pub delta: f64,
    /// Preview steps C.
    pub horizon: usize,
    /// Half-sizes of the ZMP box (along and across the sole), m.
    pub half_box: [f64; 2],
    /// Half-height of the vertical ZMP band about the sole's height, m.
    pub half_band: f64,
    /// Weight β of the ZMP's distance from the box centre.
    pub beta: f64,
}

impl Default for MpcSettings {
    /// A NAO-sized robot (CoM 0.26 m over the soles, 16 × 9 cm soles with
    /// 2 cm margins), at 100 Hz with a 1 s preview.
    fn default() -> Self {
        MpcSettings {
            eta: (9.81f64 / 0.26).sqrt(),
            gravity: 9.81,
            delta: 0.01,
            horizon: 100,
            half_box: [0.06, 0.025],
            half_band: 0.04,
            beta: 100.0,
        }
    }
}

/// The CoM and ZMP state: per axis (x, y, z), position, velocity, ZMP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitState {
    /// CoM position, m.
    pub com: Vector3<f64>,
    /// CoM velocity, m/s.
    pub velocity: Vector3<f64>,
    /// ZMP, m.
    pub zmp: Vector3<f64>,
}

impl GaitState {
    /// The state `dt` s later with the ZMP moving at `zmp_velocity`, in
    /// closed form (on each axis, e = p_c − p_z obeys ë = η² e).
    pub fn advance(&self, zmp_velocity: &Vector3<f64>, dt: f64, s: &MpcSettings) -> GaitState {
        self.advance_disturbed(zmp_velocity, &Vector3::zeros(), dt, s)
    }

    /// [`GaitState::advance`] under a constant disturbance: p̈_c = η²(p_c −
    /// p_z) − g + `disturbance` (see [`disturbance`]).
    pub fn advance_disturbed(
        &self,
        zmp_velocity: &Vector3<f64>,
        disturbance: &Vector3<f64>,
        dt: f64,
        s: &MpcSettings,
    ) -> GaitState {
        let (ch, sh) = ((s.eta * dt).cosh(), (s.eta * dt).sinh());
        let mut next = *self;
        for a in 0..3 {
            // The vertical axis's pendulum is about z̃_c = z_c − g/η²; a
            // disturbance d moves every axis's pendulum by −d/η².
            let offset = if a == 2 {
                s.gravity / (s.eta * s.eta)
            } else {
                0.0
            } - disturbance[a] / (s.eta * s.eta);
            let e0 = self.com[a] - offset - self.zmp[a];
            let de0 = self.velocity[a] - zmp_velocity[a];
            let e = e0 * ch + de0 / s.eta * sh;
            next.zmp[a] = self.zmp[a] + zmp_velocity[a] * dt;
            next.com[a] = e + next.zmp[a] + offset;
            next.velocity[a] = e0 * s.eta * sh + de0 * ch + zmp_velocity[a];
        }
        next
    }

    /// The divergent component of motion p_u = p̃_c + ṗ_c/η.
    pub fn dcm(&self, s: &MpcSettings) -> Vector3<f64> {
        let mut u = self.com + self.velocity / s.eta;
        u.z -= s.gravity / (s.eta * s.eta);
        u
    }
}

/// The disturbance a wrench on the robot puts into the 3D model: with
/// `force` and `moment` (about the CoM) acting on a robot of `mass` kg,
/// the ground's wrench balancing the rest, p̈_c = η²(p_c − p_z) − g + d
/// with d = (F_x/m + M_y/(m h), F_y/m − M_x/(m h), F_z/m), h = z_c − z_z
/// (from the moments about the CoM: a push above the CoM tips the robot
/// as a larger one at it would).
pub fn disturbance(
    state: &GaitState,
    force: &Vector3<f64>,
    moment: &Vector3<f64>,
    mass: f64,
) -> Vector3<f64> {
    let h = (state.com.z - state.zmp.z).max(1e-3);
    Vector3::new(
        force.x / mass + moment.y / (mass * h),
        force.y / mass - moment.x / (mass * h),
        force.z / mass,
    )
}

/// Where the divergent component of motion may be, on x and y, for the
/// IS-MPC QP to have a solution (see [`IsMpc::dcm_bounds`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DcmBounds {
    /// Lowest (x, y), m.
    pub lo: nalgebra::Vector2<f64>,
    /// Highest (x, y), m.
    pub hi: nalgebra::Vector2<f64>,
}

impl DcmBounds {
    /// How far `dcm` is inside the bounds on the axis where it is least
    /// (negative: outside), m.
    pub fn margin(&self, dcm: &Vector3<f64>) -> f64 {
        let d = dcm.xy();
        (d - self.lo).min().min((self.hi - d).min())
    }
}

/// Why a control step found no input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MpcError {
    /// The QP has no solution: the gait is not feasible from the state.
    #[error("the IS-MPC QP is infeasible at t = {time:.2} s ({status})")]
    Infeasible {
        /// When, s.
        time: f64,
        /// The solver's status.
        status: String,
    },
}

/// The gait generator: one QP per control step.
pub struct IsMpc {
    settings: MpcSettings,
    solver: DefaultSolver<f64>,
    /// Stability-row weights a_i = e^{−iηδ}(1 − e^{−ηδ})/η.
    weights: Vec<f64>,
    /// A's values, in its fixed sparsity pattern.
    a_values: Vec<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    /// The moving box at each preview step, refilled every control step.
    boxes: Vec<SolePose>,
}

impl IsMpc {
    /// The generator with its QP's structure set up.
    pub fn new(settings: MpcSettings) -> Self {
        let c = settings.horizon;
        let decay = (-settings.eta * settings.delta).exp();
        let weights: Vec<f64> = (0..c)
            .map(|i| decay.powi(i as i32) * (1.0 - decay) / settings.eta)
            .collect();
        let p = hessian(&settings);
        let (a, cones) = constraint_pattern(c);
        let n = 3 * c;
        let solver_settings = DefaultSettings {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            // Millimetre-level answers: far below what the sole margins
            // and the control period resolve.
            tol_gap_abs: 1e-6,
            tol_gap_rel: 1e-6,
            tol_feas: 1e-6,
            // The KKT solves refined over and over took half the time
            // (1.9 → 1.0 ms per solve) for accuracy the tolerances above
            // do not need.
            iterative_refinement_enable: false,
            // The data are scaled already (metres, unit coefficients on
            // the boxes, the stability rows' of order one): rescaling
            // them at every solve cost 0.84 → 0.71 ms per solve for the
            // same iterations (`cargo bench --bench ismpc`).
            equilibrate_enable: false,
            ..DefaultSettings::default()
        };
        let q = vec![0.0; n];
        let b = vec![0.0; a.m];
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, solver_settings)
            .expect("the IS-MPC QP is well formed");
        IsMpc {
            settings,
            solver,
            weights,
            a_values: a.nzval.clone(),
            q,
            b,
            boxes: Vec::with_capacity(c),
        }
    }

    /// Interior-point iterations of the last solve.
    pub fn iterations(&self) -> u32 {
        self.solver.info.iterations
    }

    /// The settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// The ZMP velocity for the next δ from `state` at time `t` along
    /// `schedule`.
    pub fn step(
        &mut self,
        state: &GaitState,
        t: f64,
        schedule: &Schedule,
    ) -> Result<Vector3<f64>, MpcError> {
        let s = self.settings;
        let c = s.horizon;
        let dt = s.delta;
        let k2 = 2.0 / (dt * dt);
        self.boxes.clear();
        self.boxes
            .extend((1..=c).map(|i| schedule.box_at(t + i as f64 * dt)));
        // Cost: the linear terms.
        for (i, centre) in self.boxes.iter().enumerate() {
            for a in 0..3 {
                let mut q = -2.0 * s.beta * centre.position[a];
                if i == 0 {
                    q -= k2 * state.zmp[a];
                }
                self.q[a * c + i] = q;
            }
        }
        // Stability: Σ coefficient_j V_j = p_u − p_z0 − tail + a_0 p_z0/δ.
        let tail = self.tail(t, schedule);
        let u = state.dcm(&s);
        for a in 0..3 {
            self.b[a] = u[a] - state.zmp[a] - tail[a] + self.weights[0] * state.zmp[a] / dt;
        }
        // The moving boxes, row by row (see `constraint_pattern`).
        let mut v = 0;
        for a in 0..3 {
            for j in 0..c {
                let next = self.weights.get(j + 1).copied().unwrap_or(0.0);
                self.a_values[v] = (self.weights[j] - next) / dt;
                v += 1;
                let (sin, cos) = self.boxes[j].heading.sin_cos();
                let coefficients: &[f64] = match a {
                    0 => &[cos, -cos, -sin, sin],
                    1 => &[sin, -sin, cos, -cos],
                    _ => &[1.0, -1.0],
                };
                for &x in coefficients {
                    self.a_values[v] = x;
                    v += 1;
                }
            }
        }
        for (j, b) in self.boxes.iter().enumerate() {
            let local = Rotation2::new(-b.heading) * b.position.xy();
            let row = 3 + 6 * j;
            let [hx, hy] = s.half_box;
            self.b[row] = local.x + hx;
            self.b[row + 1] = -(local.x - hx);
            self.b[row + 2] = local.y + hy;
            self.b[row + 3] = -(local.y - hy);
            self.b[row + 4] = b.position.z + s.half_band;
            self.b[row + 5] = -(b.position.z - s.half_band);
        }
        let updated = self.solver.update_q(&self.q).and_then(|_| {
            self.solver.update_A(&self.a_values)?;
            self.solver.update_b(&self.b)
        });
        updated.expect("the QP's structure is kept from step to step");
        self.solver.solve();
        let status = self.solver.solution.status;
        if !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
            return Err(MpcError::Infeasible {
                time: t,
                status: format!("{status:?}"),
            });
        }
        let x = &self.solver.solution.x;
        Ok((Vector3::new(x[0], x[c], x[2 * c]) - state.zmp) / dt)
    }

    /// IS-MPC's feasibility region at time `t` with the ZMP at `zmp`: the
    /// range of the DCM on x and y over which the QP's stability
    /// constraint can be met with the ZMP in the moving boxes along
    /// `schedule` (each box taken as the largest one along the world axes
    /// inside it of its proportions: exact for soles along or across the
    /// axes, a little narrower for turned ones, so that the QP is feasible
    /// wherever the DCM is inside). From the
    /// constraint Σ_j c_j V_j = p_u − p_z0 − tail + a_0 p_z0/δ, c_j =
    /// (a_j − a_{j+1})/δ > 0: its sum is least with every V_j at its lower
    /// bound, greatest at its upper. Linear in the footsteps' positions.
    pub fn dcm_bounds(&self, zmp: &Vector3<f64>, t: f64, schedule: &Schedule) -> DcmBounds {
        let s = &self.settings;
        let c = s.horizon;
        let dt = s.delta;
        let tail = self.tail(t, schedule);
        let [hx, hy] = s.half_box;
        let base = zmp.xy() + tail.xy() - zmp.xy() * (self.weights[0] / dt);
        let (mut lo, mut hi) = (base, base);
        for j in 0..c {
            let next = self.weights.get(j + 1).copied().unwrap_or(0.0);
            let coefficient = (self.weights[j] - next) / dt;
            let b = schedule.box_at(t + (j + 1) as f64 * dt);
            // The box scaled down to fit inside the turned one along the
            // world axes: its corner (λ hx, λ hy) turned back must stay in.
            let (sin, cos) = b.heading.sin_cos();
            let (sin, cos) = (sin.abs(), cos.abs());
            let scale = (hx / (hx * cos + hy * sin)).min(hy / (hx * sin + hy * cos));
            let extent = nalgebra::Vector2::new(hx, hy) * scale;
            lo += (b.position.xy() - extent) * coefficient;
            hi += (b.position.xy() + extent) * coefficient;
        }
        DcmBounds { lo, hi }
    }

    /// The anticipative tail: Σ_{i≥C} a_i ṗ_mc,i, the ZMP following the
    /// moving box's centre after the preview, to the schedule's end.
    fn tail(&self, t: f64, schedule: &Schedule) -> Vector3<f64> {
        let s = &self.settings;
        let decay = (-s.eta * s.delta).exp();
        let mut sum = Vector3::zeros();
        let mut i = s.horizon;
        let mut weight = decay.powi(i as i32) * (1.0 - decay) / s.eta;
        let at = |k: usize| schedule.box_at(t + k as f64 * s.delta).position;
        let mut here = at(i);
        while t + i as f64 * s.delta < schedule.end() && weight > 1e-12 {
            let next = at(i + 1);
            sum += (next - here) / s.delta * weight;
            here = next;
            weight *= decay;
            i += 1;
        }
        sum
    }
}

/// P (upper triangle) of Σ ((V_{i+1} − V_i)/δ)² + β Σ (V_i − m_i)² on
/// each axis: tridiagonal.
fn hessian(s: &MpcSettings) -> CscMatrix<f64> {
    let c = s.horizon;
    let k = 2.0 / (s.delta * s.delta);
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for a in 0..3 {
        for j in 0..c {
            if j > 0 {
                rowval.push(a * c + j - 1);
                nzval.push(-k);
            }
            rowval.push(a * c + j);
            nzval.push(if j + 1 < c { 2.0 * k } else { k } + 2.0 * s.beta);
            colptr.push(rowval.len());
        }
    }
    CscMatrix::new(3 * c, 3 * c, colptr, rowval, nzval)
}

/// A's sparsity pattern (values zero) and the cones: rows 0–2 the
/// stability equalities of x, y, z; then per preview step j six rows
/// (3 + 6j …): the ZMP along the box's heading below its upper and above
/// its lower bound, across it the same, and vertically the same.
/// Columns: x's C ZMP values, then y's, then z's.
fn constraint_pattern(c: usize) -> (CscMatrix<f64>, Vec<SupportedConeT<f64>>) {
    let (mut colptr, mut rowval) = (vec![0], Vec::new());
    for a in 0..3 {
        for j in 0..c {
            rowval.push(a);
            let row = 3 + 6 * j;
            if a < 2 {
                rowval.extend([row, row + 1, row + 2, row + 3]);
            } else {
                rowval.extend([row + 4, row + 5]);
            }
            colptr.push(rowval.len());
        }
    }
    let nz = rowval.len();
    let a = CscMatrix::new(3 + 6 * c, 3 * c, colptr, rowval, vec![0.0; nz]);
    (a, vec![ZeroConeT(3), NonnegativeConeT(6 * c)])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn foot(x: f64, y: f64, z: f64, side: Side) -> Footstep {
        Footstep {
            position: Vector3::new(x, y, z),
            heading: 0.0,
            side,
            patch: 0,
            apex: z,
        }
    }

    /// The gait from the feet side by side at x = 0 up to a footstep
    /// `first` m high 0.2 m ahead, then both feet `second` m high 0.4 m
    /// ahead.
    fn up_steps(first: f64, second: f64) -> Schedule {
        let (left, right) = (
            foot(0.0, 0.06, 0.0, Side::Left),
            foot(0.0, -0.06, 0.0, Side::Right),
        );
        let plan = [
            foot(0.2, -0.06, first, Side::Right),
            foot(0.4, 0.06, second, Side::Left),
            foot(0.4, -0.06, second, Side::Right),
        ];
        Schedule::walk(&left, &right, &plan, 0.0, &Timing::default())
    }

    /// The pendulum integrated by RK4 in small steps: p̈ = η²(p − p_z) − g
    /// with the ZMP moving at a constant velocity.
    fn rk4(
        state: &GaitState,
        v: &Vector3<f64>,
        d: &Vector3<f64>,
        dt: f64,
        s: &MpcSettings,
    ) -> GaitState {
        let g = Vector3::new(0.0, 0.0, s.gravity);
        let f = |p: Vector3<f64>, dp: Vector3<f64>, z: Vector3<f64>| {
            (dp, (p - z) * s.eta * s.eta - g + d)
        };
        let (mut p, mut dp, mut z) = (state.com, state.velocity, state.zmp);
        let h = dt / 100.0;
        for _ in 0..100 {
            let (k1p, k1v) = f(p, dp, z);
            let (k2p, k2v) = f(p + k1p * h / 2.0, dp + k1v * h / 2.0, z + v * h / 2.0);
            let (k3p, k3v) = f(p + k2p * h / 2.0, dp + k2v * h / 2.0, z + v * h / 2.0);
            let (k4p, k4v) = f(p + k3p * h, dp + k3v * h, z + v * h);
            p += (k1p + k2p * 2.0 + k3p * 2.0 + k4p) * h / 6.0;
            dp += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * h / 6.0;
            z += v * h;
        }
        GaitState {
            com: p,
            velocity: dp,
            zmp: z,
        }
    }

    #[test]
    fn the_closed_form_step_is_the_pendulum_integrated() {
        let s = MpcSettings::default();
        let state = GaitState {
            com: Vector3::new(0.01, -0.02, 0.29),
            velocity: Vector3::new(0.1, 0.05, -0.02),
            zmp: Vector3::new(0.0, 0.0, 0.01),
        };
        let v = Vector3::new(0.3, -0.2, 0.05);
        for d in [Vector3::zeros(), Vector3::new(1.5, -0.8, 0.3)] {
            let a = state.advance_disturbed(&v, &d, 0.05, &s);
            let b = rk4(&state, &v, &d, 0.05, &s);
            assert!(
                (a.com - b.com).norm() < 1e-9 && (a.velocity - b.velocity).norm() < 1e-8,
                "{a:?} {b:?}"
            );
        }
    }

    #[test]
    fn the_qp_is_feasible_exactly_inside_the_dcm_bounds() {
        // Mid-swing and in a double support of a walk up a step: the DCM
        // moved 2 mm inside each bound the QP solves, 2 mm outside it has
        // no solution.
        let s = MpcSettings::default();
        let schedule = up_steps(0.03, 0.03);
        let mut mpc = IsMpc::new(s);
        let h = s.gravity / (s.eta * s.eta);
        for t in [1.05, 1.4] {
            let zmp = schedule.box_at(t).position;
            let bounds = mpc.dcm_bounds(&zmp, t, &schedule);
            assert!(bounds.hi.x - bounds.lo.x > 0.01 && bounds.hi.y - bounds.lo.y > 0.01);
            for axis in 0..2 {
                for (edge, inward) in [(bounds.lo[axis], 1.0), (bounds.hi[axis], -1.0)] {
                    for (offset, feasible) in [(0.002, true), (-0.002, false)] {
                        let mut velocity = Vector3::zeros();
                        let mut com = Vector3::new(zmp.x, zmp.y, zmp.z + h);
                        // DCM on this axis at the edge moved by the offset,
                        // the other axis's in the middle of its range.
                        let other = 1 - axis;
                        com[other] = (bounds.lo[other] + bounds.hi[other]) / 2.0;
                        velocity[axis] = (edge + inward * offset - com[axis]) * s.eta;
                        let state = GaitState { com, velocity, zmp };
                        let margin = bounds.margin(&state.dcm(&s));
                        assert!((margin - offset).abs() < 1e-9, "{margin} {offset}");
                        assert_eq!(
                            mpc.step(&state, t, &schedule).is_ok(),
                            feasible,
                            "t {t}, axis {axis}, edge {edge}, offset {offset}"
                        );
                    }
                }
            }
        }
    }

    /// Walks up two 3 cm steps (footsteps 0.2 m apart) and checks the
    /// ZMP, the 3D model and the end state.
    #[test]
    fn the_gait_walks_up_steps_with_the_zmp_in_the_moving_box() {
        let s = MpcSettings::default();
        let schedule = up_steps(0.03, 0.06);
        let h = s.gravity / (s.eta * s.eta);
        let mut state = GaitState {
            com: Vector3::new(0.0, 0.0, h),
            velocity: Vector3::zeros(),
            zmp: Vector3::zeros(),
        };
        let mut mpc = IsMpc::new(s);
        let steps = ((schedule.end() + 1.0) / s.delta) as usize;
        let mut heights = Vec::new();
        for k in 0..steps {
            let t = k as f64 * s.delta;
            let v = mpc.step(&state, t, &schedule).expect("a feasible gait");
            state = state.advance(&v, s.delta, &s);
            // The ZMP in the box (its rectangle about the moving centre).
            let b = schedule.box_at(t + s.delta);
            let local = Rotation2::new(-b.heading) * (state.zmp.xy() - b.position.xy());
            assert!(
                local.x.abs() <= s.half_box[0] + 1e-6 && local.y.abs() <= s.half_box[1] + 1e-6,
                "t = {t}: {local:?}"
            );
            assert!((state.zmp.z - b.position.z).abs() <= s.half_band + 1e-6);
            heights.push(state.com.z - state.zmp.z);
        }
        // The CoM ends over the last two soles' middle, at rest, up the steps.
        let end = Vector3::new(0.4, 0.0, 0.06 + h);
        assert!((state.com - end).norm() < 0.01, "{:?}", state.com);
        assert!(state.velocity.norm() < 0.05, "{:?}", state.velocity);
        // It climbed the 6 cm with the CoM's height over the ZMP near h.
        assert!(heights.iter().all(|d| (d - h).abs() < 0.03), "{heights:?}");
    }

    #[test]
    fn the_schedule_carries_the_box_from_sole_to_sole() {
        let (left, right) = (
            foot(0.0, 0.06, 0.0, Side::Left),
            foot(0.0, -0.06, 0.0, Side::Right),
        );
        let plan = [foot(0.2, -0.06, 0.03, Side::Right)];
        let schedule = Schedule::walk(&left, &right, &plan, 1.0, &Timing::default());
        // Between the feet, over the left (support) sole, to the new right sole, between the last two.
        assert_eq!(schedule.box_at(1.0).position, Vector3::new(0.0, 0.0, 0.0));
        assert_eq!(schedule.box_at(1.8).position, left.position);
        assert!(schedule.phase(2.0).swing.is_some_and(|(side, _, to)| side == Side::Right && to.position == plan[0].position));
        assert_eq!(schedule.box_at(2.5).position, plan[0].position);
        assert!((schedule.end() - 2.7).abs() < 1e-12);
        assert_eq!(
            schedule.box_at(5.0).position,
            (left.position + plan[0].position) / 2.0
        );
    }
}
