//! Periodic box with Lees-Edwards boundaries in `y` (the velocity gradient).
//!
//! Positions live in `[0, L_x) x [-L_y/2, L_y/2) x [0, L_z)`; the mean flow is
//! `v_x = gamma_dot y`. The image of the box above (`n_y = +1`) is shifted by
//! `+offset` in `x` and moves at `+gamma_dot L_y`; `offset` is the integral
//! of `gamma_dot L_y dt` (mod `L_x`), accumulated because `L_y` changes under
//! pressure control. The boundary rules live here:
//! [`LeesEdwardsBox::minimum_image`] and [`LeesEdwardsBox::wrap`]; two hot
//! loops use them in unrolled form and say so: the cell search
//! (`neighbour/cells.rs`, each visited cell one image with its shift) and
//! the position update (`integrate/translation.rs`, which wraps as it
//! moves).

use crate::lanes::{F4, M4, V4};
use glam::DVec3;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct LeesEdwardsBox {
    pub lx: f64,
    pub ly: f64,
    pub lz: f64,
    /// Lees-Edwards image offset in `x`, in `[0, L_x)`.
    pub offset: f64,
    /// Imposed shear rate `gamma_dot` (may be 0).
    pub shear_rate: f64,
}

impl LeesEdwardsBox {
    pub fn new(lx: f64, ly: f64, lz: f64, shear_rate: f64) -> Self {
        Self {
            lx,
            ly,
            lz,
            offset: 0.0,
            shear_rate,
        }
    }

    pub fn volume(&self) -> f64 {
        self.lx * self.ly * self.lz
    }

    pub fn lengths(&self) -> DVec3 {
        DVec3::new(self.lx, self.ly, self.lz)
    }

    /// Minimum-image vector of `dr = x_i - x_j` and the image index `n_y` of
    /// `j`: the image sits at `x_j + n_y (offset, L_y, 0)` (mod `L_x`, `L_z`)
    /// and moves with `v_j + n_y gamma_dot L_y x`. Unique when every box side
    /// exceeds twice the distance of interest.
    #[inline]
    pub fn minimum_image(&self, mut dr: DVec3) -> (DVec3, i32) {
        let ny = nearest_multiple(dr.y, self.ly);
        dr.y -= ny * self.ly;
        dr.x -= ny * self.offset;
        dr.x -= self.lx * nearest_multiple(dr.x, self.lx);
        dr.z -= self.lz * nearest_multiple(dr.z, self.lz);
        (dr, ny as i32)
    }

    /// [`LeesEdwardsBox::minimum_image`] of four vectors (the same bits,
    /// lane by lane); `n_y` as a float.
    #[inline(always)]
    pub fn minimum_image4(&self, mut dr: V4) -> (V4, F4) {
        let ny = nearest_multiple4(dr.y, self.ly);
        dr.y = dr.y - ny * self.ly;
        dr.x = dr.x - ny * self.offset;
        dr.x = dr.x - self.lx * nearest_multiple4(dr.x, self.lx);
        dr.z = dr.z - self.lz * nearest_multiple4(dr.z, self.lz);
        (dr, ny)
    }

    /// [`LeesEdwardsBox::image_velocity`] of four velocities.
    #[inline(always)]
    pub fn image_velocity4(&self, v: V4, ny: F4) -> V4 {
        V4 {
            x: v.x + ny * self.shear_rate * self.ly,
            y: v.y + 0.0,
            z: v.z + 0.0,
        }
    }

    /// Velocity of the `n_y` image of a particle moving at `v`.
    #[inline]
    pub fn image_velocity(&self, v: DVec3, ny: i32) -> DVec3 {
        v + DVec3::new(ny as f64 * self.shear_rate * self.ly, 0.0, 0.0)
    }

    /// Put a particle back into the primary box. Crossing the top (bottom)
    /// boundary moves it by `-(+) offset` in `x` and changes `v_x` by
    /// `-(+) gamma_dot L_y`, so its velocity relative to the mean flow is kept.
    #[inline]
    pub fn wrap(&self, pos: &mut DVec3, vel: &mut DVec3) {
        let half = 0.5 * self.ly;
        if pos.y >= half || pos.y < -half {
            let ny = ((pos.y + half) / self.ly).floor();
            pos.y -= ny * self.ly;
            pos.x -= ny * self.offset;
            vel.x -= ny * self.shear_rate * self.ly;
            if pos.y >= half {
                pos.y -= self.ly; // rounding at the boundary
            }
        }
        pos.x -= self.lx * floor_multiple(pos.x, self.lx);
        pos.z -= self.lz * floor_multiple(pos.z, self.lz);
        if pos.x >= self.lx {
            pos.x -= self.lx;
        }
        if pos.z >= self.lz {
            pos.z -= self.lz;
        }
    }

    /// Mean-flow velocity `gamma_dot y x` at position `pos`.
    #[inline]
    pub fn streaming_velocity(&self, pos: DVec3) -> DVec3 {
        DVec3::new(self.shear_rate * pos.y, 0.0, 0.0)
    }

    /// Advance the image offset by `gamma_dot L_y dt`.
    pub fn advance_offset(&mut self, dt: f64) {
        self.offset += self.shear_rate * self.ly * dt;
        self.offset -= self.lx * (self.offset / self.lx).floor();
        if self.offset >= self.lx {
            self.offset -= self.lx;
        }
    }
}

/// `round(x / l)`, by comparisons in the common case `|x| < 2.5 l` (the
/// difference of two wrapped coordinates): `round` and `floor` are library
/// calls on baseline x86-64, and this runs for every pair at every step.
#[inline]
fn nearest_multiple(x: f64, l: f64) -> f64 {
    let h = 0.5 * l;
    if x >= -h && x < h {
        0.0
    } else if x >= h && x < 3.0 * h {
        1.0
    } else if x < -h && x >= -3.0 * h {
        -1.0
    } else {
        (x / l).round()
    }
}

/// [`nearest_multiple`] of four values: the comparisons in lanes, the
/// library `round` only for a lane outside `[-3l/2, 3l/2)` (never for the
/// difference of two wrapped coordinates along y and z).
#[inline(always)]
fn nearest_multiple4(x: F4, l: f64) -> F4 {
    let h = 0.5 * l;
    let (lo, hi) = (F4::splat(-h), F4::splat(h));
    let (lo3, hi3) = (F4::splat(-3.0 * h), F4::splat(3.0 * h));
    // Inside [-3h, 3h): 1 from h on, -1 below -h, else 0 (the scalar
    // branches' values; a NaN is outside).
    let inside = x.ge(lo3) & x.lt(hi3);
    let zero = F4::splat(0.0);
    // Two selects against zero and a sum (1 + 0, 0 + -1, 0 + 0: the same
    // values), which LLVM keeps in vector registers; a chained select kept
    // them too, but not with the fallback written into `m` lane by lane.
    let m = x.ge(hi).select(F4::splat(1.0), zero) + x.lt(lo).select(F4::splat(-1.0), zero);
    if inside.all() {
        m
    } else {
        rounded_outside(x, l, inside, m)
    }
}

/// [`nearest_multiple4`]'s lanes outside `[-3h, 3h)`: `round(x / l)`. Out
/// of line and pure (values in, values out): written into the caller's
/// lanes in place, it made the compiler keep them in memory, one by one.
#[cold]
#[inline(never)]
fn rounded_outside(x: F4, l: f64, inside: M4, m: F4) -> F4 {
    F4::from_fn(|k| {
        if inside.lane(k) {
            m.0[k]
        } else {
            (x.0[k] / l).round()
        }
    })
}

/// `floor(x / l)`, by comparisons when `-l <= x < 2 l` (a coordinate after
/// one step).
#[inline]
fn floor_multiple(x: f64, l: f64) -> f64 {
    if x >= 0.0 && x < l {
        0.0
    } else if x >= l && x < 2.0 * l {
        1.0
    } else if x < 0.0 && x >= -l {
        -1.0
    } else {
        (x / l).floor()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::W;
    use approx::assert_relative_eq;

    #[test]
    fn nearest_multiple_in_lanes_has_the_bits_of_the_scalar_branches() {
        let l: f64 = 7.3;
        let h: f64 = 0.5 * l;
        let mut xs = vec![0.0, -0.0, f64::NAN, f64::INFINITY, -f64::INFINITY, 1e300];
        for edge in [h, -h, 3.0 * h, -3.0 * h, 5.0 * h, -5.0 * h] {
            xs.extend([edge, edge.next_up(), edge.next_down()]);
        }
        xs.extend((-400..400).map(|k| k as f64 * 0.05 + 0.013));
        for chunk in xs.chunks(W) {
            let x = F4::from_fn(|k| chunk[k % chunk.len()]);
            let m = nearest_multiple4(x, l);
            for k in 0..W {
                let want = nearest_multiple(x.0[k], l);
                assert_eq!(m.0[k].to_bits(), want.to_bits(), "x = {}", x.0[k]);
            }
        }
    }

    fn sheared() -> LeesEdwardsBox {
        let mut b = LeesEdwardsBox::new(10.0, 8.0, 6.0, 0.01);
        b.offset = 3.0;
        b
    }

    #[test]
    fn crossing_the_top_shifts_position_and_velocity() {
        let b = sheared();
        let mut p = DVec3::new(1.0, 4.2, 2.0);
        let mut v = DVec3::new(0.05, 0.01, 0.0);
        let v_rel_before = v - b.streaming_velocity(p);
        b.wrap(&mut p, &mut v);
        assert_relative_eq!(p.y, 4.2 - 8.0, epsilon = 1e-12);
        assert_relative_eq!(p.x, 1.0 - 3.0 + 10.0, epsilon = 1e-12);
        assert_relative_eq!(v.x, 0.05 - 0.01 * 8.0, epsilon = 1e-15);
        let v_rel_after = v - b.streaming_velocity(p);
        assert!((v_rel_after - v_rel_before).length() < 1e-15);
    }

    #[test]
    fn crossing_the_bottom_shifts_the_other_way() {
        let b = sheared();
        let mut p = DVec3::new(9.5, -4.5, 2.0);
        let mut v = DVec3::ZERO;
        b.wrap(&mut p, &mut v);
        assert_relative_eq!(p.y, 3.5, epsilon = 1e-12);
        assert_relative_eq!(p.x, 9.5 + 3.0 - 10.0, epsilon = 1e-12);
        assert_relative_eq!(v.x, 0.08, epsilon = 1e-15);
    }

    #[test]
    fn minimum_image_across_the_shear_boundary() {
        let b = sheared();
        // i near the top, j near the bottom: j's upper image is at y + 8, x + 3.
        let xi = DVec3::new(4.5, 3.8, 1.0);
        let xj = DVec3::new(1.0, -3.9, 1.2);
        let (dr, ny) = b.minimum_image(xi - xj);
        assert_eq!(ny, 1);
        let image = xj + DVec3::new(3.0, 8.0, 0.0);
        assert!((dr - (xi - image)).length() < 1e-12, "{dr:?}");
        // The image moves with the upper box.
        let vi = b.image_velocity(DVec3::ZERO, ny);
        assert_relative_eq!(vi.x, 0.08);
        // Relative velocity of two particles at rest in the mean flow is the
        // mean flow difference gamma_dot * dy.
        let v_i = b.streaming_velocity(xi);
        let v_j = b.image_velocity(b.streaming_velocity(xj), ny);
        assert_relative_eq!((v_i - v_j).x, 0.01 * dr.y, epsilon = 1e-15);
    }

    #[test]
    fn multiples_agree_with_round_and_floor() {
        let l = 3.7;
        for k in -2000..2000 {
            let x = k as f64 * 0.00731 * l;
            assert_eq!(nearest_multiple(x, l), (x / l).round(), "{x}");
            assert_eq!(floor_multiple(x, l), (x / l).floor(), "{x}");
        }
    }

    #[test]
    fn offset_accumulates_modulo_lx() {
        let mut b = sheared();
        for _ in 0..1000 {
            b.advance_offset(1.0);
        }
        assert!(b.offset >= 0.0 && b.offset < b.lx);
        let expect = (3.0 + 0.01 * 8.0 * 1000.0) % 10.0;
        assert_relative_eq!(b.offset, expect, epsilon = 1e-9);
    }
}
