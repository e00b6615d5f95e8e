//! Small vector math shared by both backends.
//!
//! Only IEEE-exact operations (`+ - * /` and a correctly rounded `sqrt`) so that the CPU and
//! the GPU can produce identical bits. No fused multiply-add, no approximate intrinsics,
//! no software `sqrt` on the GPU (glam and libm would bring one).

use core::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// The floating-point type of the particle state and of every physics computation:
/// `f32` by default, `f64` with the `f64` feature (the same source, built twice).
#[cfg(not(feature = "f64"))]
pub type Real = f32;
/// The floating-point type of the particle state and of every physics computation:
/// `f32` by default, `f64` with the `f64` feature (the same source, built twice).
#[cfg(feature = "f64")]
pub type Real = f64;

/// The mathematical constants in [`Real`] precision.
#[cfg(not(feature = "f64"))]
pub use core::f32::consts;
/// The mathematical constants in [`Real`] precision.
#[cfg(feature = "f64")]
pub use core::f64::consts;

/// Correctly rounded square root: `sqrt.rn` on the GPU, the hardware one on the CPU.
#[inline(always)]
pub fn sqrt(x: Real) -> Real {
    #[cfg(all(target_arch = "nvptx64", not(feature = "f64")))]
    {
        core::intrinsics::sqrtf32(x)
    }
    #[cfg(all(target_arch = "nvptx64", feature = "f64"))]
    {
        core::intrinsics::sqrtf64(x)
    }
    #[cfg(not(target_arch = "nvptx64"))]
    {
        x.sqrt()
    }
}

/// An integer (a particle's type index) carried bit-exactly in a float lane of a record.
#[inline(always)]
pub fn tag(i: u32) -> Real {
    Real::from_bits(i.into())
}

/// `true` when the x, y or z lane of a record is not zero: a tangential spring in use
/// (the w lane holds an id or nothing).
#[inline(always)]
pub fn nonzero(h: [Real; 4]) -> bool {
    h[0] != 0.0 || h[1] != 0.0 || h[2] != 0.0
}

/// The integer stored by [`tag`].
#[inline(always)]
pub fn untag(x: Real) -> u32 {
    x.to_bits() as u32
}

/// A non-negative value as `f32` bits for a status max-reduction, rounded up so that a
/// threshold test on the host never sees less than the value.
#[inline(always)]
pub fn status_bits(x: Real) -> u32 {
    let f = x as f32;
    (if (f as Real) < x { f.next_up() } else { f }).to_bits()
}

/// `true` unless `x` is NaN or infinite.
#[inline(always)]
#[allow(clippy::eq_op)]
pub fn finite(x: Real) -> bool {
    // (x - x) is NaN for inf and NaN, 0 otherwise; comparison with itself fails on NaN.
    let d = x - x;
    d == d
}

/// The number type the sphere contact model is written over: [`Real`] (one contact: the
/// GPU, and the CPU everywhere else) or a bundle of lanes (several contacts at once: the
/// CPU's pair pass, [`crate::force::lanes`]). Only IEEE-exact lane-wise operations, so a
/// lane gives the bits the scalar code gives for the same contact. Branches of the model
/// are written as `select`s behind an `any`/`all` test: for `Real` the test is the branch
/// itself and the select picks one side, so the scalar code keeps its branches.
pub trait Scalar:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + core::ops::Div<Output = Self> + Neg<Output = Self>
{
    /// The result of a comparison, per lane.
    type Mask: Copy;
    /// Every lane `x`.
    fn splat(x: Real) -> Self;
    /// Correctly rounded square root.
    fn sqrt(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// `self > o`.
    fn gt(self, o: Self) -> Self::Mask;
    /// `self >= o`.
    fn ge(self, o: Self) -> Self::Mask;
    /// `self == o`.
    fn eq(self, o: Self) -> Self::Mask;
    /// Lane-wise `a || b`.
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Lane-wise `a && b`.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Lane-wise `!m`.
    fn not(m: Self::Mask) -> Self::Mask;
    /// `true` when some lane of `m` is set.
    fn any(m: Self::Mask) -> bool;
    /// `true` when every lane of `m` is set.
    fn all(m: Self::Mask) -> bool;
    /// `a` where `m` is set, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
}

impl Scalar for Real {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: Real) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // The inherent one (the sign bit cleared), not this trait's.
        Real::abs(self)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn or(a: bool, b: bool) -> bool {
        a || b
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a && b
    }
    #[inline(always)]
    fn not(m: bool) -> bool {
        !m
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn all(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
}

/// A 3-vector, laid out as three consecutive numbers: of [`Real`] unless it holds lanes
/// (see [`Scalar`]).
#[derive(Clone, Copy, Default, Debug, PartialEq)]
#[repr(C)]
pub struct Vec3<S = Real> {
    /// x component
    pub x: S,
    /// y component
    pub y: S,
    /// z component
    pub z: S,
}

impl<S> Vec3<S> {
    /// Builds a vector from components.
    #[inline(always)]
    pub const fn new(x: S, y: S, z: S) -> Self {
        Vec3 { x, y, z }
    }
}

impl<S: Scalar> Vec3<S> {
    /// Every component `x`.
    #[inline(always)]
    pub fn splat(x: Real) -> Self {
        let s = S::splat(x);
        Vec3 { x: s, y: s, z: s }
    }
    /// Dot product.
    #[inline(always)]
    pub fn dot(self, o: Self) -> S {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Cross product.
    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        Vec3 {
            x: self.y * o.z - self.z * o.y,
            y: self.z * o.x - self.x * o.z,
            z: self.x * o.y - self.y * o.x,
        }
    }
    /// Squared length.
    #[inline(always)]
    pub fn length_squared(self) -> S {
        self.dot(self)
    }
    /// `a` where `m` is set, else `b`, per component.
    #[inline(always)]
    pub fn select(m: S::Mask, a: Self, b: Self) -> Self {
        Vec3 { x: S::select(m, a.x, b.x), y: S::select(m, a.y, b.y), z: S::select(m, a.z, b.z) }
    }
}

impl Vec3 {
    /// The zero vector.
    pub const ZERO: Vec3 = Vec3 { x: 0.0, y: 0.0, z: 0.0 };

    /// The first three lanes of a 16-byte record.
    #[inline(always)]
    pub fn from4(a: [Real; 4]) -> Self {
        Vec3 { x: a[0], y: a[1], z: a[2] }
    }
    /// A 16-byte record with `w` in the fourth lane.
    #[inline(always)]
    pub fn to4(self, w: Real) -> [Real; 4] {
        [self.x, self.y, self.z, w]
    }
    /// From an array.
    #[inline(always)]
    pub fn from3(a: [Real; 3]) -> Self {
        Vec3 { x: a[0], y: a[1], z: a[2] }
    }
    /// Length.
    #[inline(always)]
    pub fn length(self) -> Real {
        sqrt(self.length_squared())
    }
    /// Component-wise product.
    #[inline(always)]
    pub fn mul_elem(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x * o.x, self.y * o.y, self.z * o.z)
    }
    /// `true` when every component is finite.
    #[inline(always)]
    pub fn is_finite(self) -> bool {
        finite(self.x) & finite(self.y) & finite(self.z)
    }
}

impl<S: Scalar> Add for Vec3<S> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl<S: Scalar> Sub for Vec3<S> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl<S: Scalar> Neg for Vec3<S> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Vec3::new(-self.x, -self.y, -self.z)
    }
}
impl<S: Scalar> Mul<S> for Vec3<S> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: S) -> Self {
        Vec3::new(self.x * s, self.y * s, self.z * s)
    }
}
impl<S: Scalar> AddAssign for Vec3<S> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<S: Scalar> SubAssign for Vec3<S> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

/// Maps an `f32` to a `u32` whose unsigned order is the float order, so that min/max
/// reductions can use exact integer atomics (deterministic, unlike float atomics).
#[inline(always)]
pub fn f32_to_ordered(x: f32) -> u32 {
    let b = x.to_bits();
    if b & 0x8000_0000 != 0 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// Inverse of [`f32_to_ordered`].
#[inline(always)]
pub fn ordered_to_f32(u: u32) -> f32 {
    if u & 0x8000_0000 != 0 {
        f32::from_bits(u & 0x7fff_ffff)
    } else {
        f32::from_bits(!u)
    }
}

/// The ordered keys ([`f32_to_ordered`]) of the nearest `f32` at or below and at or above
/// `x`, so that a bounding box reduced in `f32` still holds every `f64` position.
#[inline(always)]
pub fn ordered_bounds(x: Real) -> (u32, u32) {
    let f = x as f32;
    let lo = if (f as Real) > x { f.next_down() } else { f };
    let hi = if (f as Real) < x { f.next_up() } else { f };
    (f32_to_ordered(lo), f32_to_ordered(hi))
}

/// A unit quaternion `w + x i + y j + z k`: the orientation of a body (body -> world).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Quat {
    /// Scalar part.
    pub w: Real,
    /// Vector part, x.
    pub x: Real,
    /// Vector part, y.
    pub y: Real,
    /// Vector part, z.
    pub z: Real,
}

impl Quat {
    /// No rotation.
    pub const IDENTITY: Quat = Quat { w: 1.0, x: 0.0, y: 0.0, z: 0.0 };

    /// From a stored `[w, x, y, z]` record.
    #[inline(always)]
    pub fn from4(a: [Real; 4]) -> Quat {
        Quat { w: a[0], x: a[1], y: a[2], z: a[3] }
    }

    /// As a stored `[w, x, y, z]` record.
    #[inline(always)]
    pub fn to4(self) -> [Real; 4] {
        [self.w, self.x, self.y, self.z]
    }

    /// Rotates a body-frame vector into the world frame.
    #[inline(always)]
    pub fn rotate(self, v: Vec3) -> Vec3 {
        let u = Vec3::new(self.x, self.y, self.z);
        let t = u.cross(v) * 2.0;
        v + t * self.w + u.cross(t)
    }

    /// Rotates a world-frame vector into the body frame.
    #[inline(always)]
    pub fn rotate_inv(self, v: Vec3) -> Vec3 {
        Quat { w: self.w, x: -self.x, y: -self.y, z: -self.z }.rotate(v)
    }

    /// The same rotation with unit norm restored (rounding drifts it slowly).
    #[inline(always)]
    pub fn normalized(self) -> Quat {
        let s = 1.0 / sqrt(self.w * self.w + self.x * self.x + self.y * self.y + self.z * self.z);
        Quat { w: self.w * s, x: self.x * s, y: self.y * s, z: self.z * s }
    }
}

impl Mul for Quat {
    type Output = Quat;
    /// Hamilton product `self * o` (apply `o` first, in the body frame).
    #[inline(always)]
    fn mul(self, o: Quat) -> Quat {
        Quat {
            w: self.w * o.w - self.x * o.x - self.y * o.y - self.z * o.z,
            x: self.w * o.x + self.x * o.w + self.y * o.z - self.z * o.y,
            y: self.w * o.y - self.x * o.z + self.y * o.w + self.z * o.x,
            z: self.w * o.z + self.x * o.y - self.y * o.x + self.z * o.w,
        }
    }
}

/// Several [`Real`]s at once (SIMD lanes, CPU only): what the CPU's pair pass evaluates
/// contacts in (`force::lanes`).
#[cfg(all(not(target_arch = "nvptx64"), not(feature = "f64")))]
pub type Lanes = wide::f32x8;
/// Several [`Real`]s at once (SIMD lanes, CPU only): what the CPU's pair pass evaluates
/// contacts in (`force::lanes`).
#[cfg(all(not(target_arch = "nvptx64"), feature = "f64"))]
pub type Lanes = wide::f64x4;
/// The number of lanes in [`Lanes`].
#[cfg(not(target_arch = "nvptx64"))]
pub const LANES: usize = core::mem::size_of::<Lanes>() / core::mem::size_of::<Real>();

/// Lane-wise, with the mask a lane of all ones or all zeros (as `wide` makes it).
#[cfg(not(target_arch = "nvptx64"))]
impl Scalar for Lanes {
    type Mask = Lanes;
    #[inline(always)]
    fn splat(x: Real) -> Self {
        Lanes::splat(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Lanes::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Lanes::abs(self)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Lanes {
        self.simd_gt(o)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Lanes {
        self.simd_ge(o)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Lanes {
        self.simd_eq(o)
    }
    #[inline(always)]
    fn or(a: Lanes, b: Lanes) -> Lanes {
        a | b
    }
    #[inline(always)]
    fn and(a: Lanes, b: Lanes) -> Lanes {
        a & b
    }
    #[inline(always)]
    fn not(m: Lanes) -> Lanes {
        !m
    }
    #[inline(always)]
    fn any(m: Lanes) -> bool {
        m.any()
    }
    #[inline(always)]
    fn all(m: Lanes) -> bool {
        m.all()
    }
    #[inline(always)]
    fn select(m: Lanes, a: Self, b: Self) -> Self {
        m.select(a, b)
    }
}
