//! The kick and drift stages of the velocity Verlet step, for all particles.

use super::rotation::{body_axis, body_axis4, free_rotation, free_rotation4, Q4};
use crate::domain::LeesEdwardsBox;
use crate::lanes::{F4, V4, W};
use crate::particles::{omega_from, Particles};
use glam::{DQuat, DVec3};
use rayon::prelude::*;

/// Particles per chunk of the drift (a work item's unit).
const MIN_LEN: usize = 512;

/// Particles per parallel task of the per-particle passes: a parallel
/// region costs some 10-30 us of wake-up and join, more than such a pass
/// over a few thousand particles, so below about twice this they run on
/// one thread (at N = 1e3 two threads were slower than one).
pub const PARTICLES_PER_TASK: usize = 4096;

/// The first half kick: `v += F/m h`, `L += T h`. The angular velocity
/// `w` is left stale: the drift that always follows recomputes it from the
/// new `L` and the rotated axis, and nothing reads it in between.
pub fn kick(p: &mut Particles, h: f64) {
    (
        p.vel.par_iter_mut(),
        p.ang_mom.par_iter_mut(),
        p.force.par_iter(),
        p.torque.par_iter(),
        p.inv_mass.par_iter(),
    )
        .into_par_iter()
        .with_min_len(PARTICLES_PER_TASK)
        .for_each(|(v, l, f, t, inv_m)| {
            *v += *f * (h * inv_m);
            *l += *t * h;
        });
}

/// The second half kick of velocity Verlet with the forces just evaluated:
/// the arithmetic of [`kick`], then `w` from the new `L` (the first kick
/// leaves `w` to the drift, which recomputes it before any read).
pub fn second_kick(p: &mut Particles, kick: f64) {
    (
        (
            p.vel.par_iter_mut(),
            p.ang_mom.par_iter_mut(),
            p.omega.par_iter_mut(),
        ),
        (
            p.force.par_iter(),
            p.torque.par_iter(),
            p.inv_mass.par_iter(),
        ),
        (
            p.axis.par_iter(),
            p.inv_inertia_perp.par_iter(),
            p.inv_inertia_diff.par_iter(),
        ),
    )
        .into_par_iter()
        .with_min_len(PARTICLES_PER_TASK)
        .for_each(|((v, l, w), (f, t, inv_m), (e, inv_perp, inv_diff))| {
            *v += *f * (kick * inv_m);
            *l += *t * kick;
            *w = omega_from(*l, *e, *inv_perp, *inv_diff);
        });
}

/// `x += v dt` (and the non-affine displacement `u += (v - gamma_dot y x) dt`
/// for the neighbour list), free rotation of `q` by `dt`, refresh `e` and
/// `w`, and wrap into the box. Four particles at a time in SIMD lanes (the
/// bits of the scalar formulas, see `crate::lanes`), the last few one by one.
///
/// Returns the largest distance a surface point moved relative to the mean
/// flow in this step, `|u_step| + h |e - e_old|`, and the index of that
/// particle (the lowest index on ties; infinite where the state is not
/// finite): the blow-up detector of [`crate::sim::Simulation::step`].
pub fn drift(
    p: &mut Particles,
    displacement: &mut [DVec3],
    domain: &LeesEdwardsBox,
    dt: f64,
) -> (f64, usize) {
    (
        (
            p.pos.par_chunks_mut(MIN_LEN),
            p.vel.par_chunks_mut(MIN_LEN),
            displacement.par_chunks_mut(MIN_LEN),
        ),
        (
            p.orient.par_chunks_mut(MIN_LEN),
            p.axis.par_chunks_mut(MIN_LEN),
            p.omega.par_chunks_mut(MIN_LEN),
        ),
        (
            p.ang_mom.par_chunks(MIN_LEN),
            p.inv_inertia_perp.par_chunks(MIN_LEN),
            p.inv_inertia_diff.par_chunks(MIN_LEN),
            p.half_length.par_chunks(MIN_LEN),
        ),
    )
        .into_par_iter()
        .with_min_len(PARTICLES_PER_TASK / MIN_LEN)
        .enumerate()
        .map(|(c, ((x, v, u), (q, e, w), (l, inv_perp, inv_diff, h)))| {
            let chunk = DriftChunk {
                x,
                v,
                u,
                q,
                e,
                w,
                l,
                inv_perp,
                inv_diff,
                h,
            };
            let (moved, k) = chunk.drift(domain, dt);
            (moved, c * MIN_LEN + k)
        })
        .reduce(|| (0.0, usize::MAX), largest_move)
}

/// The larger move; the lower index on ties.
fn largest_move(a: (f64, usize), b: (f64, usize)) -> (f64, usize) {
    if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
        b
    } else {
        a
    }
}

/// The arrays of one chunk of particles.
struct DriftChunk<'a> {
    x: &'a mut [DVec3],
    v: &'a mut [DVec3],
    u: &'a mut [DVec3],
    q: &'a mut [DQuat],
    e: &'a mut [DVec3],
    w: &'a mut [DVec3],
    l: &'a [DVec3],
    inv_perp: &'a [f64],
    inv_diff: &'a [f64],
    h: &'a [f64],
}

impl DriftChunk<'_> {
    /// The drift of the chunk: the largest move and its index in the chunk.
    /// An AVX2 instance of the same code where the processor has AVX2 (no
    /// FMA: the same bits), the baseline instance elsewhere.
    fn drift(self, domain: &LeesEdwardsBox, dt: f64) -> (f64, usize) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above).
            return unsafe { self.drift_avx2(domain, dt) };
        }
        self.drift_lanes(domain, dt)
    }

    /// [`DriftChunk::drift_lanes`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn drift_avx2(self, domain: &LeesEdwardsBox, dt: f64) -> (f64, usize) {
        self.drift_lanes(domain, dt)
    }

    #[inline(always)]
    fn drift_lanes(mut self, domain: &LeesEdwardsBox, dt: f64) -> (f64, usize) {
        let n = self.x.len();
        let mut best = (0.0, usize::MAX);
        let groups = n / W * W;
        for g in (0..groups).step_by(W) {
            let r = g..g + W;
            let (x, v) = (
                V4::from_fn(|k| self.x[g + k]),
                V4::from_fn(|k| self.v[g + k]),
            );
            let l = V4::from_fn(|k| self.l[g + k]);
            let inv_perp = F4::from_fn(|k| self.inv_perp[g + k]);
            let inv_diff = F4::from_fn(|k| self.inv_diff[g + k]);
            let streaming = V4 {
                x: domain.shear_rate * x.y,
                y: F4::splat(0.0),
                z: F4::splat(0.0),
            };
            let du = F4::splat(dt) * (v - streaming);
            let x = x + F4::splat(dt) * v;
            let e_old = V4::from_fn(|k| self.e[g + k]);
            let q = free_rotation4(Q4::gather(&self.q[r]), e_old, l, inv_perp, inv_diff, dt);
            let e = body_axis4(q);
            let w = omega_from4(l, e, inv_perp, inv_diff);
            let h = F4::from_fn(|k| self.h[g + k]);
            let moved = du.length_squared().sqrt() + h * (e - e_old).length_squared().sqrt();
            for k in 0..W {
                let i = g + k;
                self.u[i] += du.lane(k);
                self.x[i] = x.lane(k);
                self.q[i] = q.lane(k);
                self.e[i] = e.lane(k);
                self.w[i] = w.lane(k);
                domain.wrap(&mut self.x[i], &mut self.v[i]);
                best = largest_move(best, (finite_or_infinite(moved.0[k]), i));
            }
        }
        for i in groups..n {
            best = largest_move(best, (self.drift_one(i, domain, dt), i));
        }
        best
    }

    /// The drift of particle `i` alone (the scalar formulas); its move.
    fn drift_one(&mut self, i: usize, domain: &LeesEdwardsBox, dt: f64) -> f64 {
        let du = (self.v[i] - domain.streaming_velocity(self.x[i])) * dt;
        self.u[i] += du;
        self.x[i] += self.v[i] * dt;
        let e_old = self.e[i];
        // `e` is `q z` of the last drift (or of the start).
        self.q[i] = free_rotation(
            self.q[i],
            e_old,
            self.l[i],
            self.inv_perp[i],
            self.inv_diff[i],
            dt,
        );
        self.e[i] = body_axis(self.q[i]);
        self.w[i] = omega_from(self.l[i], self.e[i], self.inv_perp[i], self.inv_diff[i]);
        domain.wrap(&mut self.x[i], &mut self.v[i]);
        finite_or_infinite(du.length() + self.h[i] * (self.e[i] - e_old).length())
    }
}

#[inline(always)]
fn finite_or_infinite(moved: f64) -> f64 {
    if moved.is_finite() {
        moved
    } else {
        f64::INFINITY
    }
}

/// [`omega_from`] of four particles.
#[inline(always)]
fn omega_from4(l: V4, e: V4, inv_perp: F4, inv_diff: F4) -> V4 {
    inv_perp * l + (inv_diff * l.dot(e)) * e
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Spherocylinder;
    use glam::DQuat;

    /// Rods and spheres, spinning fast and slow, some crossing the box.
    fn particles(n: usize) -> Particles {
        let mut p = Particles::default();
        for k in 0..n {
            let f = k as f64;
            let shape = if k % 3 == 0 {
                Spherocylinder::new(1.0, 1.0, 1.0)
            } else {
                Spherocylinder::new(1.0 + 0.1 * f, 2.0 + 0.3 * f, 1.0)
            };
            let axis = DVec3::new(0.3 + f, -1.0, 0.1 * f).normalize();
            p.push(
                &shape,
                DVec3::new(0.7 * f % 10.0, 3.99 - 0.5 * f, 5.9),
                DQuat::from_axis_angle(axis, 0.4 * f),
            );
            p.vel[k] = DVec3::new(0.01 * f, 0.3 - 0.05 * f, 0.02);
            // Spins from 1e-3 to beyond 0.1 rad per step (the sin/cos branch).
            p.ang_mom[k] = DVec3::new(0.02 * f, -0.5, 3.0 * (k % 4) as f64);
        }
        p.update_derived();
        p
    }

    #[test]
    fn drift_in_lanes_gives_the_bits_of_the_scalar_drift() {
        let domain = LeesEdwardsBox {
            offset: 3.3,
            ..LeesEdwardsBox::new(10.0, 8.0, 6.0, 0.05)
        };
        let n = 11; // two lane groups and three particles alone
        let (mut a, mut b) = (particles(n), particles(n));
        let (mut ua, mut ub) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
        let moved = drift(&mut a, &mut ua, &domain, 0.05);
        let mut chunk = DriftChunk {
            x: &mut b.pos,
            v: &mut b.vel,
            u: &mut ub,
            q: &mut b.orient,
            e: &mut b.axis,
            w: &mut b.omega,
            l: &b.ang_mom,
            inv_perp: &b.inv_inertia_perp,
            inv_diff: &b.inv_inertia_diff,
            h: &b.half_length,
        };
        let mut best = (0.0, usize::MAX);
        for i in 0..n {
            best = largest_move(best, (chunk.drift_one(i, &domain, 0.05), i));
        }
        assert_eq!(moved, best);
        assert_eq!(a, b);
        assert_eq!(ua, ub);
        // The test covers wrapping in y and a fast spin.
        assert!(a.pos.iter().any(|x| x.y < 0.0) && a.pos.iter().all(|x| x.y < 4.0));
    }
}
