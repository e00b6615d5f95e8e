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

/// A 3-vector of [`Real`], laid out as three consecutive floats.
#[derive(Clone, Copy, Default, Debug, PartialEq)]
#[repr(C)]
pub struct Vec3 {
    /// x component
    pub x: Real,
    /// y component
    pub y: Real,
    /// z component
    pub z: Real,
}

impl Vec3 {
    /// The zero vector.
    pub const ZERO: Vec3 = Vec3 { x: 0.0, y: 0.0, z: 0.0 };

    /// Builds a vector from components.
    #[inline(always)]
    pub const fn new(x: Real, y: Real, z: Real) -> Self {
        Vec3 { x, y, z }
    }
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
    /// Dot product.
    #[inline(always)]
    pub fn dot(self, o: Vec3) -> Real {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Cross product.
    #[inline(always)]
    pub fn cross(self, o: Vec3) -> Vec3 {
        Vec3 { x: self.y * o.z - self.z * o.y, y: self.z * o.x - self.x * o.z, z: self.x * o.y - self.y * o.x }
    }
    /// Squared length.
    #[inline(always)]
    pub fn length_squared(self) -> Real {
        self.dot(self)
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

impl Add for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn add(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl Sub for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl Neg for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn neg(self) -> Vec3 {
        Vec3::new(-self.x, -self.y, -self.z)
    }
}
impl Mul<Real> for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn mul(self, s: Real) -> Vec3 {
        Vec3::new(self.x * s, self.y * s, self.z * s)
    }
}
impl AddAssign for Vec3 {
    #[inline(always)]
    fn add_assign(&mut self, o: Vec3) {
        *self = *self + o;
    }
}
impl SubAssign for Vec3 {
    #[inline(always)]
    fn sub_assign(&mut self, o: Vec3) {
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
