//! Torque-free rotation of an axisymmetric rigid body, exactly.
//!
//! With world-frame angular momentum `L` (constant without torque), body
//! axis `e = q z`, and moments `I_par`, `I_perp`, the angular velocity is
//! `w = L/I_perp + W_s e`, `W_s = (L.e)(1/I_par - 1/I_perp)`, where `L.e`
//! is conserved. Since `e q = q z`, `dq/dt = (1/2) w q` splits into a
//! constant world-frame rotation and a constant body-frame spin:
//! `q(t) = exp(t L / 2 I_perp) q(0) exp(t W_s z / 2)`.
//! The map is exact, so energy and angular momentum of a free rod are
//! conserved to rounding and the scheme is symplectic and time reversible.

use crate::lanes::{F4, M4, V4, W};
use glam::{DQuat, DVec3};

/// Orientation after free rotation over `dt`, given the body axis
/// `e = q z` (which the particles keep), `inv_perp = 1/I_perp` and
/// `inv_diff = 1/I_par - 1/I_perp`.
#[inline]
pub fn free_rotation(q: DQuat, e: DVec3, l: DVec3, inv_perp: f64, inv_diff: f64, dt: f64) -> DQuat {
    let spin = l.dot(e) * inv_diff;
    let turned = rotation_by(l * (dt * inv_perp)) * q;
    // Spheres (`inv_diff = 0`) and rods without spin skip the body turn.
    renormalise(if spin == 0.0 {
        turned
    } else {
        turned * spin_about_z(spin * dt)
    })
}

pub use crate::particles::body_axis;

/// Back onto the unit sphere. A product of unit quaternions is off by a few
/// rounding errors, `|q|^2 = 1 + eps`; one Newton step for `1/sqrt(|q|^2)`,
/// `q (3 - |q|^2) / 2`, leaves `O(eps^2)`, i.e. exactly unit to rounding,
/// without the square root and the division of `normalize` (which sat on
/// the dependency chain of every particle's drift).
#[inline]
fn renormalise(q: DQuat) -> DQuat {
    let n2 = q.length_squared();
    if (n2 - 1.0).abs() < 1e-8 {
        q * (1.5 - 0.5 * n2)
    } else {
        q.normalize()
    }
}

/// The unit quaternion of the rotation by the vector `v` (angle `|v|`
/// about `v / |v|`): `DQuat::from_scaled_axis(v)` with one division.
#[inline]
fn rotation_by(v: DVec3) -> DQuat {
    let angle2 = v.length_squared();
    if angle2 == 0.0 {
        return DQuat::IDENTITY;
    }
    let angle = angle2.sqrt();
    let (s, c) = half_angle_sin_cos(angle);
    let k = s / angle;
    DQuat::from_xyzw(v.x * k, v.y * k, v.z * k, c)
}

/// The rotation by `angle` about the body axis `z`.
#[inline]
fn spin_about_z(angle: f64) -> DQuat {
    let (s, c) = half_angle_sin_cos(angle.abs());
    DQuat::from_xyzw(0.0, 0.0, s.copysign(angle), c)
}

/// `(sin(a/2), cos(a/2))` for `a >= 0`. A step turns a grain by much less
/// than 0.1 rad, where the Taylor polynomials in `a/2` (to degree 9 for
/// the sine, 10 for the cosine) are exact to rounding (the first omitted term is below `1e-19` relative);
/// they save the library call of `sin_cos` in the drift of every particle.
#[inline]
fn half_angle_sin_cos(a: f64) -> (f64, f64) {
    if a >= 0.1 {
        return (0.5 * a).sin_cos();
    }
    // Nested Horner form; the constant reciprocals fold at compile time.
    let h = 0.5 * a;
    let h2 = h * h;
    let s = h
        * (1.0
            - h2 * (1.0 / 6.0)
                * (1.0
                    - h2 * (1.0 / 20.0) * (1.0 - h2 * (1.0 / 42.0) * (1.0 - h2 * (1.0 / 72.0)))));
    let c = 1.0
        - h2 * 0.5
            * (1.0
                - h2 * (1.0 / 12.0)
                    * (1.0
                        - h2 * (1.0 / 30.0)
                            * (1.0 - h2 * (1.0 / 56.0) * (1.0 - h2 * (1.0 / 90.0)))));
    (s, c)
}

/// Four unit quaternions in lanes (`crate::lanes`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Q4 {
    pub x: F4,
    pub y: F4,
    pub z: F4,
    pub w: F4,
}

impl Q4 {
    #[inline(always)]
    pub fn gather(q: &[DQuat]) -> Self {
        Q4 {
            x: F4::from_fn(|k| q[k].x),
            y: F4::from_fn(|k| q[k].y),
            z: F4::from_fn(|k| q[k].z),
            w: F4::from_fn(|k| q[k].w),
        }
    }

    #[inline(always)]
    pub fn lane(&self, k: usize) -> DQuat {
        DQuat::from_xyzw(self.x.0[k], self.y.0[k], self.z.0[k], self.w.0[k])
    }

    #[inline(always)]
    fn set_lane(&mut self, k: usize, q: DQuat) {
        (self.x.0[k], self.y.0[k], self.z.0[k], self.w.0[k]) = (q.x, q.y, q.z, q.w);
    }

    /// `self * rhs`, as `DQuat::mul_quat`.
    #[inline(always)]
    fn mul(self, r: Q4) -> Q4 {
        let (x0, y0, z0, w0) = (self.x, self.y, self.z, self.w);
        let (x1, y1, z1, w1) = (r.x, r.y, r.z, r.w);
        Q4 {
            x: w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
            y: w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
            z: w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1,
            w: w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
        }
    }

    #[inline(always)]
    fn select(m: M4, a: Q4, b: Q4) -> Q4 {
        Q4 {
            x: m.select(a.x, b.x),
            y: m.select(a.y, b.y),
            z: m.select(a.z, b.z),
            w: m.select(a.w, b.w),
        }
    }
}

/// [`free_rotation`] of four particles (the same bits, lane by lane).
#[inline(always)]
pub fn free_rotation4(q: Q4, e: V4, l: V4, inv_perp: F4, inv_diff: F4, dt: f64) -> Q4 {
    let spin = l.dot(e) * inv_diff;
    let turned = rotation_by4((dt * inv_perp) * l).mul(q);
    let spun = turned.mul(spin_about_z4(spin * dt));
    renormalise4(Q4::select(spin.0.map(|s| s == 0.0).into(), turned, spun))
}

/// [`body_axis`] of four quaternions.
#[inline(always)]
pub fn body_axis4(q: Q4) -> V4 {
    let (x, y, z, w) = (q.x, q.y, q.z, q.w);
    V4 {
        x: 2.0 * (x * z + w * y),
        y: 2.0 * (y * z - w * x),
        z: 1.0 - 2.0 * (x * x + y * y),
    }
}

#[inline(always)]
fn renormalise4(q: Q4) -> Q4 {
    let n2 = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
    let f = 1.5 - 0.5 * n2;
    let mut r = Q4 {
        x: q.x * f,
        y: q.y * f,
        z: q.z * f,
        w: q.w * f,
    };
    let near = (n2 - 1.0).abs().lt(F4::splat(1e-8));
    if !near.all() {
        for k in 0..W {
            if !near.lane(k) {
                r.set_lane(k, q.lane(k).normalize());
            }
        }
    }
    r
}

#[inline(always)]
fn rotation_by4(v: V4) -> Q4 {
    let angle2 = v.length_squared();
    let angle = angle2.sqrt();
    let (s, c) = half_angle_sin_cos4(angle);
    let k = s / angle;
    let turn = Q4 {
        x: v.x * k,
        y: v.y * k,
        z: v.z * k,
        w: c,
    };
    let (zero, one) = (F4::splat(0.0), F4::splat(1.0));
    let identity = Q4 {
        x: zero,
        y: zero,
        z: zero,
        w: one,
    };
    Q4::select(angle2.0.map(|a| a == 0.0).into(), identity, turn)
}

#[inline(always)]
fn spin_about_z4(angle: F4) -> Q4 {
    let (s, c) = half_angle_sin_cos4(angle.abs());
    let zero = F4::splat(0.0);
    Q4 {
        x: zero,
        y: zero,
        z: F4::from_fn(|k| s.0[k].copysign(angle.0[k])),
        w: c,
    }
}

/// [`half_angle_sin_cos`] of four angles: the polynomials in lanes, the
/// library `sin_cos` for a lane at or above 0.1 rad.
#[inline(always)]
fn half_angle_sin_cos4(a: F4) -> (F4, F4) {
    let h = 0.5 * a;
    let h2 = h * h;
    let mut s = h
        * (1.0
            - h2 * (1.0 / 6.0)
                * (1.0
                    - h2 * (1.0 / 20.0) * (1.0 - h2 * (1.0 / 42.0) * (1.0 - h2 * (1.0 / 72.0)))));
    let mut c = 1.0
        - h2 * 0.5
            * (1.0
                - h2 * (1.0 / 12.0)
                    * (1.0
                        - h2 * (1.0 / 30.0)
                            * (1.0 - h2 * (1.0 / 56.0) * (1.0 - h2 * (1.0 / 90.0)))));
    let large = a.ge(F4::splat(0.1));
    if large.any() {
        for k in 0..W {
            if large.lane(k) {
                (s.0[k], c.0[k]) = (0.5 * a.0[k]).sin_cos();
            }
        }
    }
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::omega_from;

    #[test]
    fn body_axis_is_q_z() {
        for q in [
            DQuat::IDENTITY,
            DQuat::from_xyzw(0.1, -0.7, 0.3, 0.5).normalize(),
            DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 2.7),
        ] {
            assert!((body_axis(q) - q * DVec3::Z).length() < 4.0 * f64::EPSILON);
        }
    }

    #[test]
    fn renormalised_quaternions_are_unit_to_rounding() {
        let q = DQuat::from_xyzw(0.1, -0.7, 0.3, 0.5).normalize();
        for eps in [0.0, 1e-16, -3e-16, 2e-12, -5e-9, 1e-3] {
            let r = renormalise(q * (1.0 + eps));
            assert!(
                (r.length_squared() - 1.0).abs() < 4.0 * f64::EPSILON,
                "{eps}"
            );
            assert!((r - q).length() < 4.0 * f64::EPSILON, "{eps}");
        }
    }

    /// Many steps of free rotation stay unit and keep `L.e` and the energy.
    #[test]
    fn long_free_rotation_stays_unit() {
        let (ip, it) = (0.15, 0.4);
        let (inv_perp, inv_diff) = (1.0 / it, 1.0 / ip - 1.0 / it);
        let l = DVec3::new(0.3, -0.2, 0.5);
        let mut q = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 0.7);
        let e0 = q * DVec3::Z;
        let energy = |e: DVec3| 0.5 * l.dot(omega_from(l, e, inv_perp, inv_diff));
        for _ in 0..1_000_000 {
            q = free_rotation(q, q * DVec3::Z, l, inv_perp, inv_diff, 1e-3);
        }
        let e = q * DVec3::Z;
        assert!((q.length() - 1.0).abs() < 1e-14);
        assert!((l.dot(e) - l.dot(e0)).abs() < 1e-11);
        assert!((energy(e) - energy(e0)).abs() < 1e-11);
    }

    #[test]
    fn half_angle_polynomials_match_the_library() {
        for k in 0..=2000 {
            let a = 0.1 * k as f64 / 2000.0;
            let (s, c) = half_angle_sin_cos(a);
            let (s0, c0) = (0.5 * a).sin_cos();
            assert!(
                (s - s0).abs() <= 2.0 * f64::EPSILON * s0,
                "sin at {a}: {s} {s0}"
            );
            assert!((c - c0).abs() <= 2.0 * f64::EPSILON, "cos at {a}: {c} {c0}");
        }
    }

    #[test]
    fn rotations_are_the_scaled_axis_quaternions() {
        for angle in [0.0, 1e-12, -3e-7, 2e-3, -0.7, 1.3, -3.0] {
            let a = spin_about_z(angle);
            let b = DQuat::from_scaled_axis(DVec3::new(0.0, 0.0, angle));
            assert!((a - b).length() < 4e-16, "{angle}: {a} {b}");
            let v = DVec3::new(0.3, -1.1, 0.6) * angle;
            let (a, b) = (rotation_by(v), DQuat::from_scaled_axis(v));
            assert!((a - b).length() < 4e-16, "{angle}: {a} {b}");
        }
    }

    /// Small-step integration of dq/dt = w q / 2 converges to the exact map.
    #[test]
    fn agrees_with_fine_explicit_integration() {
        let (ip, it) = (0.15, 0.4);
        let l = DVec3::new(0.3, -0.2, 0.5);
        let q0 = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 0.7);
        let exact = free_rotation(q0, q0 * DVec3::Z, l, 1.0 / it, 1.0 / ip - 1.0 / it, 1.0);
        let mut q = q0;
        let n = 200_000;
        let h = 1.0 / n as f64;
        for _ in 0..n {
            let w = omega_from(l, q * DVec3::Z, 1.0 / it, 1.0 / ip - 1.0 / it);
            // Midpoint rule on the quaternion ODE.
            let wq = DQuat::from_xyzw(w.x, w.y, w.z, 0.0) * q;
            let qm = (q + wq * (0.25 * h)).normalize();
            let wm = omega_from(l, qm * DVec3::Z, 1.0 / it, 1.0 / ip - 1.0 / it);
            q = (q + DQuat::from_xyzw(wm.x, wm.y, wm.z, 0.0) * qm * (0.5 * h)).normalize();
        }
        let d = (q.dot(exact)).abs();
        assert!((1.0 - d) < 1e-10, "dot = {d}");
    }
}
