//! Four `f64` lanes: the arithmetic of the force kernel on four pairs at once.
//!
//! [`F4`] is a plain `[f64; 4]` whose operations are element-wise loops that
//! the compiler turns into SIMD instructions: two SSE2 registers on baseline
//! x86-64, one AVX2 register where the force kernel runs in its
//! `#[target_feature(enable = "avx2")]` instance (chosen at run time, see
//! `contact::forces`). Every lane does exactly the IEEE operations a scalar
//! `f64` expression does (no fused multiply-add, no reassociation), so a lane
//! computation gives the same bits as the scalar one, on any processor.
//!
//! [`V4`] is four 3-vectors in structure-of-arrays form, with the operations
//! written in the same order as `glam::DVec3`'s (`dot` is
//! `(x x' + y y') + z z'`, `cross` as glam's), so that lane code gives the
//! bits of the `DVec3` code it replaces.

use glam::DVec3;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Lanes per group.
pub const W: usize = 4;

/// `if a < b { a } else { b }`: the smaller value, as one compare and
/// select. Unlike `f64::min` it has no rule for NaN (it returns `b`) or
/// for the sign of equal zeros, which lets LLVM keep four lanes in one
/// `vminpd` on AVX2 (`f64::min`'s NaN rule cost a compare-unordered, a
/// blend, and two 128-bit halves: the kernel ran 4-10 % faster without
/// it). The scalar formulas the lanes must match use it too.
#[inline(always)]
pub fn min1(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// `if a > b { a } else { b }`: the larger value (see [`min1`]).
#[inline(always)]
pub fn max1(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// Four `f64` lanes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct F4(pub [f64; W]);

/// Four lane conditions, each all ones (true) or all zeros (false), as a
/// vector compare leaves them: selects and logic are then bitwise vector
/// operations, not a branch or a byte per lane.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(C, align(32))]
pub struct M4([u64; W]);

/// The lane mask of a condition.
#[inline(always)]
fn mask(c: bool) -> u64 {
    (c as u64).wrapping_neg()
}

/// Four 3-vectors.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V4 {
    pub x: F4,
    pub y: F4,
    pub z: F4,
}

/// `a.map(f)`, written out: `array::map` goes through `try_map`, which
/// LLVM stopped inlining into the force kernel once it grew (+5 % of the
/// kernel's instructions in calls).
#[inline(always)]
pub fn map<T: Copy, U>(a: [T; W], f: impl Fn(T) -> U) -> [U; W] {
    [f(a[0]), f(a[1]), f(a[2]), f(a[3])]
}

#[inline(always)]
fn zip<T: Copy, U: Copy, V>(a: [T; W], b: [U; W], f: impl Fn(T, U) -> V) -> [V; W] {
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])]
}

impl F4 {
    #[inline(always)]
    pub fn splat(v: f64) -> Self {
        F4([v; W])
    }

    /// `f(k)` for every lane `k`.
    #[inline(always)]
    pub fn from_fn(f: impl Fn(usize) -> f64) -> Self {
        F4([f(0), f(1), f(2), f(3)])
    }

    #[inline(always)]
    pub fn sqrt(self) -> Self {
        F4(map(self.0, f64::sqrt))
    }

    #[inline(always)]
    pub fn abs(self) -> Self {
        F4(map(self.0, f64::abs))
    }

    /// [`min1`] per lane.
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        F4(zip(self.0, o.0, min1))
    }

    /// [`max1`] per lane.
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        F4(zip(self.0, o.0, max1))
    }

    #[inline(always)]
    pub fn lt(self, o: Self) -> M4 {
        M4(zip(self.0, o.0, |a, b| mask(a < b)))
    }

    #[inline(always)]
    pub fn le(self, o: Self) -> M4 {
        M4(zip(self.0, o.0, |a, b| mask(a <= b)))
    }

    #[inline(always)]
    pub fn gt(self, o: Self) -> M4 {
        M4(zip(self.0, o.0, |a, b| mask(a > b)))
    }

    #[inline(always)]
    pub fn ge(self, o: Self) -> M4 {
        M4(zip(self.0, o.0, |a, b| mask(a >= b)))
    }
}

impl M4 {
    #[inline(always)]
    pub fn splat(v: bool) -> Self {
        M4([mask(v); W])
    }

    /// The condition of lane `k`.
    #[inline(always)]
    pub fn lane(self, k: usize) -> bool {
        self.0[k] != 0
    }

    /// `if self { a } else { b }` per lane (the bits of `a` or `b`).
    #[inline(always)]
    pub fn select(self, a: F4, b: F4) -> F4 {
        let pick = |m: u64, x: f64, y: f64| f64::from_bits((x.to_bits() & m) | (y.to_bits() & !m));
        F4([
            pick(self.0[0], a.0[0], b.0[0]),
            pick(self.0[1], a.0[1], b.0[1]),
            pick(self.0[2], a.0[2], b.0[2]),
            pick(self.0[3], a.0[3], b.0[3]),
        ])
    }

    /// [`M4::select`] for vectors.
    #[inline(always)]
    pub fn select_v(self, a: V4, b: V4) -> V4 {
        V4 {
            x: self.select(a.x, b.x),
            y: self.select(a.y, b.y),
            z: self.select(a.z, b.z),
        }
    }

    #[inline(always)]
    pub fn all(self) -> bool {
        self.0[0] & self.0[1] & self.0[2] & self.0[3] != 0
    }

    #[inline(always)]
    pub fn any(self) -> bool {
        self.0[0] | self.0[1] | self.0[2] | self.0[3] != 0
    }
}

macro_rules! binary {
    ($trait:ident, $f:ident, $op:tt) => {
        impl $trait for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4(zip(self.0, o.0, |a, b| a $op b))
            }
        }
        impl $trait<f64> for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: f64) -> F4 {
                F4(map(self.0, |a| a $op o))
            }
        }
        impl $trait<F4> for f64 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4(map(o.0, |b| self $op b))
            }
        }
    };
}
binary!(Add, add, +);
binary!(Sub, sub, -);
binary!(Mul, mul, *);
binary!(Div, div, /);

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        F4(map(self.0, |a| -a))
    }
}

impl From<[bool; W]> for M4 {
    #[inline(always)]
    fn from(m: [bool; W]) -> M4 {
        // `array::map` here, not [`map`]: with it the drift pass runs 16 %
        // fewer instructions (770 against 918 million, 2000 steps of 1000
        // rods, cachegrind); the kernel inlines either.
        M4(m.map(mask))
    }
}

impl BitAnd for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitand(self, o: M4) -> M4 {
        M4(zip(self.0, o.0, |a, b| a & b))
    }
}

impl BitOr for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitor(self, o: M4) -> M4 {
        M4(zip(self.0, o.0, |a, b| a | b))
    }
}

impl Not for M4 {
    type Output = M4;
    #[inline(always)]
    fn not(self) -> M4 {
        M4(map(self.0, |a| !a))
    }
}

impl V4 {
    #[inline(always)]
    pub fn splat(v: DVec3) -> Self {
        V4 {
            x: F4::splat(v.x),
            y: F4::splat(v.y),
            z: F4::splat(v.z),
        }
    }

    /// `f(k)` for every lane `k`.
    #[inline(always)]
    pub fn from_fn(f: impl Fn(usize) -> DVec3) -> Self {
        let v = [f(0), f(1), f(2), f(3)];
        V4 {
            x: F4(map(v, |v| v.x)),
            y: F4(map(v, |v| v.y)),
            z: F4(map(v, |v| v.z)),
        }
    }

    /// Lane `k`.
    #[inline(always)]
    pub fn lane(&self, k: usize) -> DVec3 {
        DVec3::new(self.x.0[k], self.y.0[k], self.z.0[k])
    }

    /// `(x x' + y y') + z z'`, as `DVec3::dot`.
    #[inline(always)]
    pub fn dot(self, o: V4) -> F4 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    #[inline(always)]
    pub fn length_squared(self) -> F4 {
        self.dot(self)
    }

    /// As `DVec3::cross`.
    #[inline(always)]
    pub fn cross(self, o: V4) -> V4 {
        V4 {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }
}

impl Add for V4 {
    type Output = V4;
    #[inline(always)]
    fn add(self, o: V4) -> V4 {
        V4 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

impl Sub for V4 {
    type Output = V4;
    #[inline(always)]
    fn sub(self, o: V4) -> V4 {
        V4 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

impl Neg for V4 {
    type Output = V4;
    #[inline(always)]
    fn neg(self) -> V4 {
        V4 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

/// `s v` per lane (as `f64 * DVec3`).
impl Mul<V4> for F4 {
    type Output = V4;
    #[inline(always)]
    fn mul(self, v: V4) -> V4 {
        V4 {
            x: self * v.x,
            y: self * v.y,
            z: self * v.z,
        }
    }
}

/// `v / s` per lane (as `DVec3 / f64`).
impl Div<F4> for V4 {
    type Output = V4;
    #[inline(always)]
    fn div(self, s: F4) -> V4 {
        V4 {
            x: self.x / s,
            y: self.y / s,
            z: self.z / s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_give_the_bits_of_dvec3() {
        let a = [
            DVec3::new(0.1, -2.3, 7.7),
            DVec3::new(1e-9, 3.3, -0.4),
            DVec3::new(-5.0, 0.25, 1.0 / 3.0),
            DVec3::new(2.0f64.sqrt(), -1e5, 0.7),
        ];
        let b = [
            DVec3::new(-0.3, 0.9, 1.1),
            DVec3::new(4.0, -1.0 / 7.0, 2.2),
            DVec3::new(1e-3, 8.0, -6.5),
            DVec3::new(0.5, 0.5, -0.125),
        ];
        let (va, vb) = (V4::from_fn(|k| a[k]), V4::from_fn(|k| b[k]));
        let s = F4::from_fn(|k| a[k].x - 0.3 * k as f64);
        for k in 0..W {
            assert_eq!(va.dot(vb).0[k].to_bits(), a[k].dot(b[k]).to_bits());
            assert_eq!(va.cross(vb).lane(k), a[k].cross(b[k]));
            assert_eq!((s * va + vb).lane(k), s.0[k] * a[k] + b[k]);
            assert_eq!((va / s - vb).lane(k), a[k] / s.0[k] - b[k]);
            assert_eq!(va.length_squared().sqrt().0[k], a[k].length());
        }
        let m = s.gt(F4::splat(0.0));
        assert_eq!(m, M4::from([true, false, false, true]));
        assert_eq!(
            m.select(F4::splat(1.0), F4::splat(-1.0)),
            F4([1.0, -1.0, -1.0, 1.0])
        );
        assert!(m.any() && !(!m & m).any());
    }
}
