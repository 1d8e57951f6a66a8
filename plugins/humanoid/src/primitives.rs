//! The CoM movement primitives U = U^S ∪ U^D ∪ {free} (PLANNERS.md §3):
//! each, realised from a stance and a CoM state, gives a duration, a CoM
//! reference c*(t) at constant height, a swing-foot reference z*_swg(t)
//! and the support polygon at every instant, and no joint motion.
//!
//! - Static step: the CoM moves (quintic, to rest) over the support sole,
//!   stays there while the swing foot moves, then moves to the middle of
//!   the new double support. Its ZMP stays close to the CoM.
//! - Dynamic step: a linear inverted pendulum (ω² = g / z_c) whose
//!   divergent component ξ = c + ċ/ω is steered with the ZMP: in single
//!   support the ZMP is held at p₁ = (ξ₀ e^{ωT} − ξ_T)/(e^{ωT} − 1), which
//!   brings ξ to ξ_T (a point of the new double support, toward the new
//!   foot) at touch-down; in double support the ZMP stays at ξ_T. The step
//!   exists only when p₁ lies inside the support sole (with a margin), so
//!   its ZMP is inside the support polygon by construction.
//! - Free CoM: both feet stay; the CoM first settles on its own ξ (when it
//!   moves) and then moves to rest over a target (the middle, or over a
//!   sole). It is also the safe stop.

use gantry_plugin_api::prelude::nalgebra::{
    Isometry3, Translation3, UnitQuaternion, Vector2, Vector3,
};

/// Left or right, indexing [`Stance::feet`].
pub const LEFT: usize = 0;
/// See [`LEFT`].
pub const RIGHT: usize = 1;

/// A sole on the ground: its frame's position and heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Foot {
    /// Position of the sole frame on the ground, m.
    pub at: Vector2<f64>,
    /// Heading, rad.
    pub yaw: f64,
}

impl Foot {
    /// A point given in the sole frame, in world coordinates.
    pub fn point(&self, local: Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.yaw.sin_cos();
        self.at + Vector2::new(c * local.x - s * local.y, s * local.x + c * local.y)
    }

    /// The sole frame in the world, `height` above the ground, level.
    pub fn pose(&self, height: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.at.x, self.at.y, height),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw),
        )
    }
}

/// The sole's support rectangle, in the sole frame of the left foot (the
/// right foot's is its mirror image in y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sole {
    /// Length (x) and width (y), m.
    pub size: Vector2<f64>,
    /// The rectangle's centre in the left sole frame, m.
    pub center: Vector2<f64>,
}

impl Sole {
    /// The centre of foot `side`'s rectangle in its sole frame.
    pub fn center(&self, side: usize) -> Vector2<f64> {
        if side == LEFT {
            self.center
        } else {
            Vector2::new(self.center.x, -self.center.y)
        }
    }

    /// The rectangle's corners in the world, counter-clockwise, shrunk by
    /// `margin` on every side.
    pub fn corners(&self, foot: &Foot, side: usize, margin: f64) -> [Vector2<f64>; 4] {
        let c = self.center(side);
        let (hx, hy) = (self.size.x / 2.0 - margin, self.size.y / 2.0 - margin);
        [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
            .map(|(x, y)| foot.point(c + Vector2::new(x, y)))
    }
}

/// Where both feet are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stance {
    /// By [`LEFT`] and [`RIGHT`].
    pub feet: [Foot; 2],
}

impl Stance {
    /// The heading half-way between the feet.
    pub fn heading(&self) -> f64 {
        let d = wrap(self.feet[LEFT].yaw - self.feet[RIGHT].yaw);
        wrap(self.feet[RIGHT].yaw + d / 2.0)
    }

    /// The middle of the two soles' rectangles.
    pub fn middle(&self, sole: &Sole) -> Vector2<f64> {
        (self.feet[LEFT].point(sole.center(LEFT)) + self.feet[RIGHT].point(sole.center(RIGHT)))
            / 2.0
    }
}

/// The angle in (−π, π].
pub fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let r = a.rem_euclid(tau);
    if r > std::f64::consts::PI { r - tau } else { r }
}

/// The horizontal state of the CoM (its height is constant).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComState {
    /// Position, m.
    pub p: Vector2<f64>,
    /// Velocity, m/s.
    pub v: Vector2<f64>,
}

/// The three kinds of primitive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A quasi-static step (U^S).
    Static,
    /// A dynamic, inverted-pendulum step (U^D).
    Dynamic,
    /// The free-CoM primitive: both feet stay, the CoM moves to rest over
    /// a point `toward` of the way from the middle to the sole of foot
    /// `swing` (0 = the middle).
    Free {
        /// 0 (the middle) to 1 (over the sole's centre).
        toward: f64,
    },
}

/// One primitive of the catalogue.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Primitive {
    /// Its kind.
    pub kind: Kind,
    /// The foot that swings (free: the side the CoM moves to).
    pub swing: usize,
    /// Where the swing foot lands, in the support sole frame: forward
    /// length, m, and turn, rad (its lateral place is the feet's nominal
    /// separation).
    pub length: f64,
    /// See `length`.
    pub turn: f64,
}

/// What the primitives are made from.
#[derive(Debug, Clone, PartialEq)]
pub struct Gait {
    /// CoM height z_c above the ground, m.
    pub com_height: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// The sole rectangle.
    pub sole: Sole,
    /// Lateral distance between the sole frames in double support, m.
    pub separation: f64,
    /// Swing-foot apex height, m.
    pub step_height: f64,
    /// Forward step lengths, m.
    pub lengths: Vec<f64>,
    /// Turns (heading changes) of a step, rad; a foot turns outward only.
    pub turns: Vec<f64>,
    /// Static step: where the CoM waits while the foot swings, from the
    /// middle of the double support (0) to over the support sole's centre
    /// (1); free CoM: the same for its side targets.
    pub static_hold: f64,
    /// Static step: CoM shift time (each of two), s.
    pub static_shift: f64,
    /// Static step: swing time, s.
    pub static_swing: f64,
    /// Dynamic step: single-support (swing) time, s.
    pub dynamic_swing: f64,
    /// Dynamic step: double-support time, s.
    pub dynamic_double: f64,
    /// Dynamic step: where ξ_T lies, from the new double support's middle
    /// (0) to the new sole's centre (1).
    pub capture: f64,
    /// Free CoM: duration, s.
    pub free_time: f64,
    /// ZMP margin inside the sole rectangles, m.
    pub zmp_margin: f64,
    /// Horizontal gap the two sole rectangles keep along a step, m (0:
    /// not checked here).
    pub foot_gap: f64,
}

impl Gait {
    /// ω of the pendulum, 1/s.
    pub fn omega(&self) -> f64 {
        (self.gravity / self.com_height).sqrt()
    }

    /// The catalogue: static and dynamic steps of every length and turn,
    /// left and right, and the free-CoM primitive (to the middle and over
    /// either sole).
    pub fn catalogue(&self) -> Vec<Primitive> {
        let mut all = Vec::new();
        for kind in [Kind::Static, Kind::Dynamic] {
            for swing in [LEFT, RIGHT] {
                for &length in &self.lengths {
                    for &turn in &self.turns {
                        // A foot turns outward only: the left to the left.
                        let turn = if swing == LEFT {
                            turn.abs()
                        } else {
                            -turn.abs()
                        };
                        let p = Primitive {
                            kind,
                            swing,
                            length,
                            turn,
                        };
                        if !all.contains(&p) {
                            all.push(p);
                        }
                    }
                }
            }
        }
        for (swing, toward) in [
            (LEFT, 0.0),
            (LEFT, self.static_hold),
            (RIGHT, self.static_hold),
        ] {
            all.push(Primitive {
                kind: Kind::Free { toward },
                swing,
                length: 0.0,
                turn: 0.0,
            });
        }
        all
    }

    /// The primitive realised from `stance` and `com`, or `None` when it
    /// does not exist from there (a dynamic step whose ZMP would leave the
    /// support sole, a reference ZMP outside the support polygon).
    pub fn realise(&self, p: &Primitive, stance: &Stance, com: &ComState) -> Option<Realised> {
        let omega = self.omega();
        let support = 1 - p.swing;
        let over = |side: usize| stance.feet[side].point(self.sole.center(side));
        let landing = {
            let s = &stance.feet[support];
            let lateral = if p.swing == LEFT {
                self.separation
            } else {
                -self.separation
            };
            Foot {
                at: s.point(Vector2::new(p.length, lateral)),
                yaw: wrap(s.yaw + p.turn),
            }
        };
        let mut after = *stance;
        after.feet[p.swing] = landing;
        let mut segments = Vec::new();
        let swing;
        match p.kind {
            Kind::Static => {
                let middle = stance.middle(&self.sole);
                let hold = middle + (over(support) - middle) * self.static_hold;
                segments.push(Segment::quintic(self.static_shift, com.p, com.v, hold));
                segments.push(Segment::quintic(
                    self.static_swing,
                    hold,
                    Vector2::zeros(),
                    hold,
                ));
                segments.push(Segment::quintic(
                    self.static_shift,
                    hold,
                    Vector2::zeros(),
                    after.middle(&self.sole),
                ));
                swing = Some(Swing {
                    side: p.swing,
                    from: stance.feet[p.swing],
                    to: landing,
                    lift: self.static_shift,
                    land: self.static_shift + self.static_swing,
                });
            }
            Kind::Dynamic => {
                let xi0 = com.p + com.v / omega;
                let middle = after.middle(&self.sole);
                let xi_t =
                    middle + (landing.point(self.sole.center(p.swing)) - middle) * self.capture;
                let grow = (omega * self.dynamic_swing).exp();
                let zmp = (xi0 * grow - xi_t) / (grow - 1.0);
                if !inside(
                    &self
                        .sole
                        .corners(&stance.feet[support], support, self.zmp_margin),
                    &zmp,
                ) {
                    return None;
                }
                let single = Segment::pendulum(self.dynamic_swing, zmp, com.p, com.v, omega);
                let (c1, v1) = single.at(self.dynamic_swing, omega);
                segments.push(single);
                segments.push(Segment::pendulum(self.dynamic_double, xi_t, c1, v1, omega));
                swing = Some(Swing {
                    side: p.swing,
                    from: stance.feet[p.swing],
                    to: landing,
                    lift: 0.0,
                    land: self.dynamic_swing,
                });
            }
            Kind::Free { toward } => {
                after = *stance;
                let middle = stance.middle(&self.sole);
                let target = middle + (over(p.swing) - middle) * toward;
                let mut c = com.p;
                let mut v = com.v;
                if v.norm() > 1e-3 {
                    // Settle first: the ZMP held at ξ, where the CoM goes.
                    let xi = com.p + com.v / omega;
                    let settle = Segment::pendulum(self.free_time / 2.0, xi, c, v, omega);
                    (c, v) = settle.at(self.free_time / 2.0, omega);
                    segments.push(settle);
                }
                segments.push(Segment::quintic(self.free_time / 2.0, c, v, target));
                swing = None;
            }
        }
        let realised = Realised {
            primitive: *p,
            before: *stance,
            after,
            segments,
            swing,
        };
        if self.foot_gap > 0.0 {
            // Closer than the gap only where the feet already were.
            let start = sole_gap(
                &self.sole.corners(&stance.feet[LEFT], LEFT, 0.0),
                &self.sole.corners(&stance.feet[RIGHT], RIGHT, 0.0),
            );
            if realised.feet_gap(&self.sole) < self.foot_gap.min(start - 1e-9) {
                return None;
            }
        }
        // The reference ZMP must stay in the support polygon (every 10 ms).
        let end = realised.duration();
        let steps = (end / 0.01).ceil() as usize;
        let polygons = Polygons::new(self, &realised);
        (0..=steps)
            .map(|k| end * k as f64 / steps as f64)
            .all(|t| inside(polygons.at(&realised, t), &realised.reference_zmp(t, omega)))
            .then_some(realised)
    }
}

/// The distance between two convex polygons (counter-clockwise), 0 where
/// they overlap.
pub fn sole_gap(a: &[Vector2<f64>; 4], b: &[Vector2<f64>; 4]) -> f64 {
    // Separating axes: the edges' normals of both; none separates them
    // when they overlap.
    let separated = [a, b].iter().any(|p| {
        (0..4).any(|i| {
            let edge = p[(i + 1) % 4] - p[i];
            let normal = Vector2::new(edge.y, -edge.x);
            let (lo_a, hi_a) = extent(a, &normal);
            let (lo_b, hi_b) = extent(b, &normal);
            hi_a < lo_b || hi_b < lo_a
        })
    });
    if !separated {
        return 0.0;
    }
    // Apart, the nearest points include a corner of one.
    let corner_to_edges = |p: &[Vector2<f64>; 4], q: &[Vector2<f64>; 4]| {
        p.iter()
            .flat_map(|c| (0..4).map(move |i| point_to_segment(c, &q[i], &q[(i + 1) % 4])))
            .fold(f64::INFINITY, f64::min)
    };
    corner_to_edges(a, b).min(corner_to_edges(b, a))
}

/// The least and greatest of `corners` along `axis`.
fn extent(corners: &[Vector2<f64>; 4], axis: &Vector2<f64>) -> (f64, f64) {
    corners
        .iter()
        .map(|c| c.dot(axis))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        })
}

/// The distance from `p` to the segment from `a` to `b`.
fn point_to_segment(p: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    let ab = b - a;
    let u = ((p - a).dot(&ab) / ab.norm_squared().max(1e-18)).clamp(0.0, 1.0);
    (p - (a + ab * u)).norm()
}

/// Whether `point` lies in the convex polygon `corners` (counter-clockwise).
pub fn inside(corners: &[Vector2<f64>], point: &Vector2<f64>) -> bool {
    margin_inside(corners, point) >= 0.0
}

/// The signed distance from `point` to the edges of the convex polygon
/// `corners` (counter-clockwise): positive inside.
pub fn margin_inside(corners: &[Vector2<f64>], point: &Vector2<f64>) -> f64 {
    let n = corners.len();
    (0..n)
        .map(|i| {
            let (a, b) = (corners[i], corners[(i + 1) % n]);
            let edge = (b - a).normalize();
            let d = point - a;
            edge.x * d.y - edge.y * d.x
        })
        .fold(f64::INFINITY, f64::min)
}

/// The convex hull of `points`, counter-clockwise (Andrew's monotone chain).
pub fn convex_hull(mut points: Vec<Vector2<f64>>) -> Vec<Vector2<f64>> {
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut hull: Vec<Vector2<f64>> = Vec::with_capacity(points.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Vector2<f64>>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for p in iter {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(*p);
        }
        hull.pop();
    }
    hull
}

/// The support polygons of a realised primitive, shrunk by the gait's
/// margin: before lift-off, in single support, after touch-down.
pub struct Polygons {
    before: Vec<Vector2<f64>>,
    single: Vec<Vector2<f64>>,
    after: Vec<Vector2<f64>>,
}

impl Polygons {
    /// The polygons of `r`.
    pub fn new(gait: &Gait, r: &Realised) -> Self {
        let m = gait.zmp_margin;
        let single = match &r.swing {
            Some(s) => gait
                .sole
                .corners(&r.before.feet[1 - s.side], 1 - s.side, m)
                .to_vec(),
            None => Vec::new(),
        };
        Polygons {
            before: double_support(gait, &r.before, m),
            single,
            after: double_support(gait, &r.after, m),
        }
    }

    /// The one at time `t`: one sole in single support, both soles' hull
    /// otherwise.
    pub fn at(&self, r: &Realised, t: f64) -> &[Vector2<f64>] {
        match &r.swing {
            Some(s) if t > s.lift && t < s.land => &self.single,
            Some(s) if t >= s.land => &self.after,
            _ => &self.before,
        }
    }
}

/// Both soles' hull, shrunk by `margin`.
pub fn double_support(gait: &Gait, stance: &Stance, margin: f64) -> Vec<Vector2<f64>> {
    let mut points = gait.sole.corners(&stance.feet[LEFT], LEFT, margin).to_vec();
    points.extend(gait.sole.corners(&stance.feet[RIGHT], RIGHT, margin));
    convex_hull(points)
}

/// The share of the swing, at each end, in which the sole only moves
/// vertically.
const VERTICAL: f64 = 0.1;

/// The swing foot's motion in a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Swing {
    /// Which foot.
    pub side: usize,
    /// Where it lifts off.
    pub from: Foot,
    /// Where it lands.
    pub to: Foot,
    /// Lift-off time in the primitive, s.
    pub lift: f64,
    /// Touch-down time, s.
    pub land: f64,
}

/// One piece of a CoM reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Segment {
    /// Quintic from (c₀, v₀, 0) to (c₁, 0, 0) in `duration`.
    Quintic {
        /// Duration, s.
        duration: f64,
        /// Start position.
        c0: Vector2<f64>,
        /// Start velocity.
        v0: Vector2<f64>,
        /// End position (at rest).
        c1: Vector2<f64>,
    },
    /// The pendulum with its ZMP held at `zmp`: c = p + A e^{ωt} + B e^{−ωt}.
    Pendulum {
        /// Duration, s.
        duration: f64,
        /// The ZMP.
        zmp: Vector2<f64>,
        /// A.
        a: Vector2<f64>,
        /// B.
        b: Vector2<f64>,
    },
}

impl Segment {
    fn quintic(duration: f64, c0: Vector2<f64>, v0: Vector2<f64>, c1: Vector2<f64>) -> Self {
        Segment::Quintic {
            duration,
            c0,
            v0,
            c1,
        }
    }

    fn pendulum(
        duration: f64,
        zmp: Vector2<f64>,
        c0: Vector2<f64>,
        v0: Vector2<f64>,
        omega: f64,
    ) -> Self {
        let d = c0 - zmp;
        Segment::Pendulum {
            duration,
            zmp,
            a: (d + v0 / omega) / 2.0,
            b: (d - v0 / omega) / 2.0,
        }
    }

    fn duration(&self) -> f64 {
        match self {
            Segment::Quintic { duration, .. } | Segment::Pendulum { duration, .. } => *duration,
        }
    }

    /// Position and velocity at `t` in the segment.
    fn at(&self, t: f64, omega: f64) -> (Vector2<f64>, Vector2<f64>) {
        let (c, v, _) = self.with_acceleration(t, omega);
        (c, v)
    }

    fn with_acceleration(&self, t: f64, omega: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        match *self {
            Segment::Quintic {
                duration,
                c0,
                v0,
                c1,
            } => {
                // c(t) = c0 + v0 t + k3 t³ + k4 t⁴ + k5 t⁵ with c(T) = c1,
                // ċ(T) = 0, c̈(T) = 0 and c̈(0) = 0.
                let tt = duration;
                let d = c1 - c0 - v0 * tt;
                let (t2, t3, t4, t5) = (tt * tt, tt.powi(3), tt.powi(4), tt.powi(5));
                let k3 = d * (10.0 / t3) - v0 * (6.0 / t2);
                let k4 = d * (-15.0 / t4) + v0 * (8.0 / t3);
                let k5 = d * (6.0 / t5) - v0 * (3.0 / t4);
                let t = t.clamp(0.0, tt);
                (
                    c0 + v0 * t + k3 * t.powi(3) + k4 * t.powi(4) + k5 * t.powi(5),
                    v0 + k3 * (3.0 * t * t) + k4 * (4.0 * t.powi(3)) + k5 * (5.0 * t.powi(4)),
                    k3 * (6.0 * t) + k4 * (12.0 * t * t) + k5 * (20.0 * t.powi(3)),
                )
            }
            Segment::Pendulum {
                duration,
                zmp,
                a,
                b,
            } => {
                let t = t.clamp(0.0, duration);
                let (e, f) = ((omega * t).exp(), (-omega * t).exp());
                let c = zmp + a * e + b * f;
                (c, (a * e - b * f) * omega, (c - zmp) * (omega * omega))
            }
        }
    }
}

/// A primitive realised from one state: its references in time.
#[derive(Debug, Clone, PartialEq)]
pub struct Realised {
    /// Which primitive.
    pub primitive: Primitive,
    /// The stance it starts from.
    pub before: Stance,
    /// The stance it ends in.
    pub after: Stance,
    /// The CoM reference, piece after piece.
    pub segments: Vec<Segment>,
    /// The swing foot, for steps.
    pub swing: Option<Swing>,
}

impl Realised {
    /// Its duration T, s.
    pub fn duration(&self) -> f64 {
        self.segments.iter().map(Segment::duration).sum()
    }

    fn segment_at(&self, t: f64) -> (&Segment, f64) {
        let mut start = 0.0;
        for (i, s) in self.segments.iter().enumerate() {
            if t < start + s.duration() || i + 1 == self.segments.len() {
                return (s, t - start);
            }
            start += s.duration();
        }
        unreachable!("a realised primitive has segments")
    }

    /// c*(t) and ċ*(t), horizontal.
    pub fn com(&self, t: f64, omega: f64) -> (Vector2<f64>, Vector2<f64>) {
        let (s, local) = self.segment_at(t);
        s.at(local, omega)
    }

    /// The reference ZMP c* − c̈*/ω² at `t`.
    pub fn reference_zmp(&self, t: f64, omega: f64) -> Vector2<f64> {
        let (s, local) = self.segment_at(t);
        let (c, _, a) = s.with_acceleration(local, omega);
        c - a / (omega * omega)
    }

    /// The CoM state at the end.
    pub fn end_state(&self, omega: f64) -> ComState {
        let (p, v) = self.com(self.duration(), omega);
        ComState { p, v }
    }

    /// The swing sole's pose at `t` while it is in the air: `None` while
    /// both feet are down.
    pub fn swing_foot(&self, t: f64, height: f64) -> Option<Isometry3<f64>> {
        let (foot, bump) = self.swing_place(t)?;
        Some(foot.pose(height * bump))
    }

    /// The least horizontal gap between the sole rectangles over the
    /// swing (sampled every 2 % of it) and in the stance it ends in
    /// (infinite without a swing).
    pub fn feet_gap(&self, sole: &Sole) -> f64 {
        let Some(s) = self.swing.as_ref() else {
            return f64::INFINITY;
        };
        let support = 1 - s.side;
        let still = sole.corners(&self.before.feet[support], support, 0.0);
        let gap = |foot: &Foot| sole_gap(&sole.corners(foot, s.side, 0.0), &still);
        (1..50)
            .filter_map(|k| self.swing_place(s.lift + (s.land - s.lift) * k as f64 / 50.0))
            .map(|(foot, _)| gap(&foot))
            .fold(gap(&s.to), f64::min)
    }

    /// The swing foot's horizontal place at `t` and its height as a share
    /// of the apex, while it is off the ground.
    fn swing_place(&self, t: f64) -> Option<(Foot, f64)> {
        let s = self.swing.as_ref()?;
        if t <= s.lift || t >= s.land {
            return None;
        }
        let u = (t - s.lift) / (s.land - s.lift);
        // The apex bump 64 u³ (1 − u)³, and the horizontal blend σ with
        // zero velocity and acceleration at both ends, over the middle of
        // the swing only: the sole lifts and lands vertically (it would
        // scuff the ground otherwise).
        let bump = 64.0 * u.powi(3) * (1.0 - u).powi(3);
        let w = ((u - VERTICAL) / (1.0 - 2.0 * VERTICAL)).clamp(0.0, 1.0);
        let sigma = w.powi(3) * (10.0 - 15.0 * w + 6.0 * w * w);
        let foot = Foot {
            at: s.from.at + (s.to.at - s.from.at) * sigma,
            yaw: s.from.yaw + wrap(s.to.yaw - s.from.yaw) * sigma,
        };
        Some((foot, bump))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unit square's corners moved by `(x, y)` and turned by `yaw`
    /// about its centre.
    fn square(x: f64, y: f64, yaw: f64) -> [Vector2<f64>; 4] {
        let foot = Foot {
            at: Vector2::new(x, y),
            yaw,
        };
        [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]
            .map(|(a, b)| foot.point(Vector2::new(a, b)))
    }

    #[test]
    fn the_gap_between_soles_is_the_distance_measured_by_hand() {
        let a = square(0.0, 0.0, 0.0);
        // Side by side: the edges 0.5 apart.
        assert!((sole_gap(&a, &square(1.5, 0.3, 0.0)) - 0.5).abs() < 1e-12);
        // Diagonally: corner to corner, √(0.5² + 0.5²).
        let corner = sole_gap(&a, &square(1.5, 1.5, 0.0));
        assert!((corner - 0.5f64.hypot(0.5)).abs() < 1e-12);
        // Turned by 45°, its corner 0.2 from the edge x = 0.5.
        let half_diagonal = 0.5f64.hypot(0.5);
        let turned = square(0.7 + half_diagonal, 0.1, std::f64::consts::FRAC_PI_4);
        assert!((sole_gap(&a, &turned) - 0.2).abs() < 1e-12);
        assert!((sole_gap(&turned, &a) - 0.2).abs() < 1e-12);
        // Overlapping, and one inside the other.
        assert_eq!(sole_gap(&a, &square(0.9, 0.2, 0.3)), 0.0);
        assert_eq!(sole_gap(&a, &square(0.0, 0.0, 0.1).map(|c| c * 0.5)), 0.0);
        // Turned 45° and set diagonally off a's corner (0.5, 0.5) by d on
        // each axis: its facing edge is half a side from its centre, so
        // the gap is √2 d − 0.5; with d = 0.6/√2 it is 0.1 though their
        // bounding boxes overlap.
        let d = 0.6 / 2f64.sqrt();
        let near = square(0.5 + d, 0.5 + d, std::f64::consts::FRAC_PI_4);
        let expected = 0.1;
        assert!((sole_gap(&a, &near) - expected).abs() < 1e-12);
    }

    #[test]
    fn a_step_is_refused_when_its_swing_sole_passes_within_the_gap() {
        let sole = Sole {
            size: Vector2::new(0.16, 0.088),
            center: Vector2::new(0.02, 0.005),
        };
        let gait = |foot_gap| Gait {
            com_height: 0.26,
            gravity: 9.81,
            sole,
            separation: 0.1,
            step_height: 0.02,
            lengths: vec![0.0],
            turns: vec![0.0],
            static_hold: 0.7,
            static_shift: 0.6,
            static_swing: 0.6,
            dynamic_swing: 0.4,
            dynamic_double: 0.1,
            capture: 0.9,
            free_time: 1.0,
            zmp_margin: 0.015,
            foot_gap,
        };
        let stance = Stance {
            feet: [
                Foot {
                    at: Vector2::new(0.0, 0.05),
                    yaw: 0.0,
                },
                Foot {
                    at: Vector2::new(0.0, -0.05),
                    yaw: 0.0,
                },
            ],
        };
        // A left step turned 0.25 rad outward: its heel swings in toward
        // the right sole. By hand: the heel's inner corner, (−0.06, −0.039)
        // from the left sole frame, lands at
        // 0.1 − 0.06 sin 0.25 − 0.039 cos 0.25 across from the right sole
        // frame, whose inner edge is at 0.039 (8.4 mm).
        let p = Primitive {
            kind: Kind::Static,
            swing: LEFT,
            length: 0.0,
            turn: 0.25,
        };
        let com = ComState {
            p: stance.middle(&sole),
            v: Vector2::zeros(),
        };
        let landed = 0.1 - 0.06 * 0.25f64.sin() - 0.039 * 0.25f64.cos() - 0.039;
        let realised = gait(0.0)
            .realise(&p, &stance, &com)
            .expect("the step exists");
        // Mid-swing the heel is only part-way turned, so the landing is the
        // nearest.
        assert!((realised.feet_gap(&sole) - landed).abs() < 1e-9);
        assert!(gait(landed - 1e-4).realise(&p, &stance, &com).is_some());
        assert!(gait(landed + 1e-4).realise(&p, &stance, &com).is_none());
    }
}
