//! The compact encoding of lifecycle messages and host calls between the
//! host and a plugin child: little-endian numbers, length-prefixed strings
//! and vectors, and the ABI's plain `#[repr(C)]` values as their bytes
//! (both ends are the same `gantry` build, so their layouts agree).

use abi_stable::std_types::{RErr, ROk, ROption, RResult, RString, RVec};
use gantry_plugin_api::abi::{
    self, CenterOfMass, DepthCameraInfo, FrameId, IkReply, ImageSize, JointLimits, LimitedPlan,
    MotionPlanSettings, ObjectRef, PlannedPath, Pose, Proximity, Rgb, RobotId, SensorDetection,
    Wrench,
};

/// A message that does not decode: a bug in Gantry, or a child that died
/// mid-write.
#[derive(Debug, thiserror::Error)]
#[error("malformed message between the host and a plugin process")]
pub struct Malformed;

/// Writes values into a buffer.
pub struct Writer<'a> {
    buffer: &'a mut [u8],
    len: usize,
    /// Set when the buffer was too small.
    pub overflowed: bool,
}

impl<'a> Writer<'a> {
    /// A writer at the start of `buffer`.
    pub fn new(buffer: &'a mut [u8]) -> Self {
        Writer {
            buffer,
            len: 0,
            overflowed: false,
        }
    }

    /// Bytes written.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Appends raw bytes.
    pub fn bytes(&mut self, bytes: &[u8]) {
        match self.buffer.get_mut(self.len..self.len + bytes.len()) {
            Some(slot) => {
                slot.copy_from_slice(bytes);
                self.len += bytes.len();
            }
            None => self.overflowed = true,
        }
    }

    /// Appends one value.
    pub fn put<T: Wire + ?Sized>(&mut self, value: &T) -> &mut Self {
        value.put(self);
        self
    }
}

/// Reads values from a message.
pub struct Reader<'a> {
    bytes: &'a [u8],
}

impl<'a> Reader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Reader { bytes }
    }

    /// Takes `n` raw bytes.
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], Malformed> {
        if n > self.bytes.len() {
            return Err(Malformed);
        }
        let (head, rest) = self.bytes.split_at(n);
        self.bytes = rest;
        Ok(head)
    }

    /// Reads one value.
    pub fn get<T: Unwire>(&mut self) -> Result<T, Malformed> {
        T::get(self)
    }
}

/// A value that crosses the process boundary.
pub trait Wire {
    /// Appends it.
    fn put(&self, w: &mut Writer<'_>);
}

/// A value read back from the other process.
pub trait Unwire: Sized {
    /// Reads it.
    fn get(r: &mut Reader<'_>) -> Result<Self, Malformed>;
}

/// Plain values sent as their bytes: numbers and the ABI's `#[repr(C)]`
/// structs of numbers only (no enum or bool whose bytes could be invalid).
macro_rules! plain {
    ($($t:ty),* $(,)?) => {$(
        impl Wire for $t {
            fn put(&self, w: &mut Writer<'_>) {
                // SAFETY: a Copy value of numbers only, read as its bytes.
                let bytes = unsafe {
                    std::slice::from_raw_parts(
                        (self as *const $t).cast::<u8>(),
                        std::mem::size_of::<$t>(),
                    )
                };
                w.bytes(bytes);
            }
        }

        impl Unwire for $t {
            fn get(r: &mut Reader<'_>) -> Result<Self, Malformed> {
                let bytes = r.take(std::mem::size_of::<$t>())?;
                // SAFETY: any bytes are a valid value of a struct of
                // numbers.
                Ok(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<$t>()) })
            }
        }
    )*};
}

plain!(
    f64,
    u64,
    u32,
    RobotId,
    FrameId,
    Pose,
    CenterOfMass,
    Rgb,
    Wrench,
    ImageSize,
    DepthCameraInfo
);

/// `#[repr(u8)]` enums as their discriminant, checked when read (the other
/// process may be corrupt).
macro_rules! enums {
    ($($t:ty => [$($v:ident),*]);* $(;)?) => {$(
        impl Wire for $t {
            fn put(&self, w: &mut Writer<'_>) {
                w.bytes(&[*self as u8]);
            }
        }

        impl Unwire for $t {
            fn get(r: &mut Reader<'_>) -> Result<Self, Malformed> {
                let byte = r.take(1)?[0];
                [$(<$t>::$v),*]
                    .into_iter()
                    .find(|v| *v as u8 == byte)
                    .ok_or(Malformed)
            }
        }
    )*};
}

enums!(
    abi::PlanStatus => [Ready, ExactSolution, ApproximateSolution, Timeout, InvalidStart, InvalidGoal, Infeasible, Crashed];
    abi::PlanStop => [Finished, TimeLimit, IterationLimit, Cancelled];
    abi::IkOutcome => [Converged, LimitBound, Stalled, MaxIterations];
    abi::HostErrorKind => [UnknownObject, NotAssigned, SizeMismatch, InvalidValue];
    abi::ObjectKind => [Robot, Obstacle, Path];
    abi::JointKind => [Revolute, Continuous, Prismatic];
    abi::BuiltinPlanner => [Rrt, RrtConnect, Prm, RrtStar];
    abi::IkGoalKind => [Position, Orientation, Pose];
);

impl Wire for bool {
    fn put(&self, w: &mut Writer<'_>) {
        w.bytes(&[u8::from(*self)]);
    }
}

impl Unwire for bool {
    fn get(r: &mut Reader<'_>) -> Result<Self, Malformed> {
        match r.take(1)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(Malformed),
        }
    }
}

/// Structs with enum fields, field by field.
macro_rules! fields {
    ($($t:ty { $($f:ident),* });* $(;)?) => {$(
        impl Wire for $t {
            fn put(&self, w: &mut Writer<'_>) {
                $(self.$f.put(w);)*
            }
        }

        impl Unwire for $t {
            fn get(r: &mut Reader<'_>) -> Result<Self, Malformed> {
                Ok(Self { $($f: r.get()?),* })
            }
        }
    )*};
}

fields!(
    ObjectRef { kind, index };
    JointLimits { kind, lower, upper, velocity, effort };
    MotionPlanSettings { planner, time_limit, range, resolution, seed, time };
    abi::IkRequest { target, goal, restarts, seed };
    abi::HostError { kind, message };
    PlannedPath { status, waypoints, collision_checks, seconds };
    LimitedPlan { path, iterations, stopped_by };
    IkReply { q, outcome, error, iterations };
    abi::PlanOutcome { status, message };
    abi::Param { name, value };
);

impl<T: Wire, const N: usize> Wire for [T; N] {
    fn put(&self, w: &mut Writer<'_>) {
        for item in self {
            item.put(w);
        }
    }
}

impl<T: Unwire + Copy + Default, const N: usize> Unwire for [T; N] {
    fn get(r: &mut Reader<'_>) -> Result<Self, Malformed> {
        let mut out = [T::default(); N];
        for slot in &mut out {
            *slot = r.get()?;
        }
        Ok(out)
    }
}

fields!(
    Proximity { distance, link, obstacle, link_point, obstacle_point };
    SensorDetection { distance, point, object };
);

impl Wire for str {
    fn put(&self, w: &mut Writer<'_>) {
        (self.len() as u64).put(w);
        w.bytes(self.as_bytes());
    }
}

impl Wire for String {
    fn put(&self, w: &mut Writer<'_>) {
        self.as_str().put(w);
    }
}

impl Unwire for String {
    fn get(r: &mut Reader<'_>) -> Result<Self, Malformed> {
        let len = r.get::<u64>()? as usize;
        let bytes = r.take(len)?;
        String::from_utf8(bytes.to_vec()).map_err(|_| Malformed)
    }
}

impl Wire for RString {
    fn put(&self, w: &mut Writer<'_>) {
        self.as_str().put(w);
    }
}

impl Unwire for RString {
    fn get(r: &mut Reader<'_>) -> Result<Self, Malformed> {
        Ok(r.get::<String>()?.into())
    }
}

impl<T: Wire> Wire for [T] {
    fn put(&self, w: &mut Writer<'_>) {
        (self.len() as u64).put(w);
        for item in self {
            item.put(w);
        }
    }
}

impl<T: Wire> Wire for Vec<T> {
    fn put(&self, w: &mut Writer<'_>) {
        self.as_slice().put(w);
    }
}

impl<T: Unwire> Unwire for Vec<T> {
    fn get(r: &mut Reader<'_>) -> Result<Self, Malformed> {
        let len = r.get::<u64>()? as usize;
        // Each item takes at least a byte: a bad length fails here, not in
        // the allocator.
        if len > r.bytes.len() {
            return Err(Malformed);
        }
        (0..len).map(|_| r.get()).collect()
    }
}

impl<T: Wire> Wire for RVec<T> {
    fn put(&self, w: &mut Writer<'_>) {
        self.as_slice().put(w);
    }
}

impl<T: Unwire> Unwire for RVec<T> {
    fn get(r: &mut Reader<'_>) -> Result<Self, Malformed> {
        Ok(r.get::<Vec<T>>()?.into())
    }
}

impl Wire for f32 {
    fn put(&self, w: &mut Writer<'_>) {
        w.bytes(&self.to_le_bytes());
    }
}

impl Unwire for f32 {
    fn get(r: &mut Reader<'_>) -> Result<Self, Malformed> {
        let bytes = r.take(4)?;
        Ok(f32::from_le_bytes(bytes.try_into().map_err(|_| Malformed)?))
    }
}

impl<T: Wire> Wire for ROption<T> {
    fn put(&self, w: &mut Writer<'_>) {
        match self {
            ROption::RSome(value) => {
                true.put(w);
                value.put(w);
            }
            ROption::RNone => false.put(w),
        }
    }
}

impl<T: Unwire> Unwire for ROption<T> {
    fn get(r: &mut Reader<'_>) -> Result<Self, Malformed> {
        Ok(if r.get::<bool>()? {
            ROption::RSome(r.get()?)
        } else {
            ROption::RNone
        })
    }
}

impl<T: Wire, E: Wire> Wire for RResult<T, E> {
    fn put(&self, w: &mut Writer<'_>) {
        match self {
            ROk(value) => {
                true.put(w);
                value.put(w);
            }
            RErr(error) => {
                false.put(w);
                error.put(w);
            }
        }
    }
}

impl<T: Unwire, E: Unwire> Unwire for RResult<T, E> {
    fn get(r: &mut Reader<'_>) -> Result<Self, Malformed> {
        Ok(if r.get::<bool>()? {
            ROk(r.get()?)
        } else {
            RErr(r.get()?)
        })
    }
}

impl Wire for () {
    fn put(&self, _: &mut Writer<'_>) {}
}

impl Unwire for () {
    fn get(_: &mut Reader<'_>) -> Result<Self, Malformed> {
        Ok(())
    }
}

impl Wire for abi::ParamValue {
    fn put(&self, w: &mut Writer<'_>) {
        use abi::ParamValue as V;
        match self {
            V::Number(x) => w.put(&0u32).put(x),
            V::Integer(i) => w.put(&1u32).put(&(*i as u64)),
            V::Bool(b) => w.put(&2u32).put(b),
            V::Text(t) => w.put(&3u32).put(t),
            V::Numbers(v) => w.put(&4u32).put(v),
        };
    }
}

impl Unwire for abi::ParamValue {
    fn get(r: &mut Reader<'_>) -> Result<Self, Malformed> {
        use abi::ParamValue as V;
        Ok(match r.get::<u32>()? {
            0 => V::Number(r.get()?),
            1 => V::Integer(r.get::<u64>()? as i64),
            2 => V::Bool(r.get()?),
            3 => V::Text(r.get()?),
            4 => V::Numbers(r.get()?),
            _ => return Err(Malformed),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_come_back_as_they_were_sent() {
        let mut buffer = vec![0u8; 4096];
        let pose = Pose {
            position: [1.0, -2.0, 3.5],
            orientation: [0.0, 0.0, 0.6, 0.8],
        };
        let result: RResult<Pose, abi::HostError> = ROk(pose);
        let refused: RResult<RVec<f64>, abi::HostError> = RErr(abi::HostError {
            kind: abi::HostErrorKind::SizeMismatch,
            message: "robot `a`: 3 values, 7 needed".into(),
        });
        let mut w = Writer::new(&mut buffer);
        w.put(&result)
            .put(&refused)
            .put("naïve")
            .put(&vec![1.5f32, 2.5]);
        let len = w.len();
        let mut r = Reader::new(&buffer[..len]);
        assert_eq!(r.get::<RResult<Pose, abi::HostError>>().unwrap(), result);
        assert_eq!(
            r.get::<RResult<RVec<f64>, abi::HostError>>().unwrap(),
            refused
        );
        assert_eq!(r.get::<String>().unwrap(), "naïve");
        assert_eq!(r.get::<Vec<f32>>().unwrap(), [1.5, 2.5]);
        assert!(r.get::<u64>().is_err(), "nothing is left");
        let mut tiny = [0u8; 4];
        let mut w = Writer::new(&mut tiny);
        w.put(&1.0f64);
        assert!(w.overflowed);
    }
}
