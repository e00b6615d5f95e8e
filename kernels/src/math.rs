//! Small vector math shared by both backends.
//!
//! Only IEEE-exact operations (`+ - * /` and a correctly rounded `sqrt`) so that the CPU and
//! the GPU can produce identical bits. No fused multiply-add, no approximate intrinsics,
//! no software `sqrt` on the GPU (glam and libm would bring one).

use core::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// Correctly rounded square root: `sqrt.rn.f32` on the GPU, the hardware one on the CPU.
#[inline(always)]
pub fn sqrt(x: f32) -> f32 {
    #[cfg(target_arch = "nvptx64")]
    {
        core::intrinsics::sqrtf32(x)
    }
    #[cfg(not(target_arch = "nvptx64"))]
    {
        std::primitive::f32::sqrt(x)
    }
}

/// `true` unless `x` is NaN or infinite.
#[inline(always)]
#[allow(clippy::eq_op)]
pub fn finite(x: f32) -> bool {
    // (x - x) is NaN for inf and NaN, 0 otherwise; comparison with itself fails on NaN.
    let d = x - x;
    d == d
}

/// A 3-vector of `f32`, laid out as three consecutive floats.
#[derive(Clone, Copy, Default, Debug, PartialEq)]
#[repr(C)]
pub struct Vec3 {
    /// x component
    pub x: f32,
    /// y component
    pub y: f32,
    /// z component
    pub z: f32,
}

impl Vec3 {
    /// The zero vector.
    pub const ZERO: Vec3 = Vec3 { x: 0.0, y: 0.0, z: 0.0 };

    /// Builds a vector from components.
    #[inline(always)]
    pub const fn new(x: f32, y: f32, z: f32) -> Self {
        Vec3 { x, y, z }
    }
    /// The first three lanes of a 16-byte record.
    #[inline(always)]
    pub fn from4(a: [f32; 4]) -> Self {
        Vec3 { x: a[0], y: a[1], z: a[2] }
    }
    /// A 16-byte record with `w` in the fourth lane.
    #[inline(always)]
    pub fn to4(self, w: f32) -> [f32; 4] {
        [self.x, self.y, self.z, w]
    }
    /// From an array.
    #[inline(always)]
    pub fn from3(a: [f32; 3]) -> Self {
        Vec3 { x: a[0], y: a[1], z: a[2] }
    }
    /// Dot product.
    #[inline(always)]
    pub fn dot(self, o: Vec3) -> f32 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Cross product.
    #[inline(always)]
    pub fn cross(self, o: Vec3) -> Vec3 {
        Vec3 {
            x: self.y * o.z - self.z * o.y,
            y: self.z * o.x - self.x * o.z,
            z: self.x * o.y - self.y * o.x,
        }
    }
    /// Squared length.
    #[inline(always)]
    pub fn length_squared(self) -> f32 {
        self.dot(self)
    }
    /// Length.
    #[inline(always)]
    pub fn length(self) -> f32 {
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
impl Mul<f32> for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn mul(self, s: f32) -> Vec3 {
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

/// A unit quaternion `w + x i + y j + z k`: the orientation of a body (body -> world).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Quat {
    /// Scalar part.
    pub w: f32,
    /// Vector part, x.
    pub x: f32,
    /// Vector part, y.
    pub y: f32,
    /// Vector part, z.
    pub z: f32,
}

impl Quat {
    /// No rotation.
    pub const IDENTITY: Quat = Quat { w: 1.0, x: 0.0, y: 0.0, z: 0.0 };

    /// From a stored `[w, x, y, z]` record.
    #[inline(always)]
    pub fn from4(a: [f32; 4]) -> Quat {
        Quat { w: a[0], x: a[1], y: a[2], z: a[3] }
    }

    /// As a stored `[w, x, y, z]` record.
    #[inline(always)]
    pub fn to4(self) -> [f32; 4] {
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
