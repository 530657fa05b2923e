//! The per-particle passes of the velocity Verlet step: [`first_half`]
//! (kick, drift, barostat rescaling, the velocities the forces need) before
//! the force evaluation, [`second_kick_measured`] (kick and kinetic stress)
//! after it. Each is one pass over the particles, one parallel region.

use super::rotation::{body_axis, body_axis4, free_rotation, free_rotation4, Q4};
use crate::domain::LeesEdwardsBox;
use crate::lanes::{F4, V4, W};
use crate::parallel::{PARTICLES_PER_TASK, SUM_CHUNK as CHUNK};
use crate::particles::Predicted;
use crate::particles::{omega_from, Particles};
use crate::sim::stress::{self, Tensor};
use glam::{DQuat, DVec3};
use rayon::prelude::*;

/// Particles per chunk of the drift (a work item's unit).
const MIN_LEN: usize = 512;

/// The second half kick of velocity Verlet with the forces just evaluated,
/// `v += F/m kick`, `L += T kick`, `w` from the new `L`, and in the same
/// pass the kinetic sums of [`crate::sim::stress::kinetic_tensor`] of the
/// kicked particles (the same bits as the two passes one after the other,
/// for any number of threads). `partial` is the chunks' scratch.
pub fn second_kick_measured(
    p: &mut Particles,
    kick: f64,
    domain: &LeesEdwardsBox,
    full: bool,
    partial: &mut Vec<(Tensor, f64)>,
) -> (Tensor, f64) {
    partial.clear();
    partial.resize(p.len().div_ceil(CHUNK), ([[0.0; 3]; 3], 0.0));
    (
        (
            p.vel.par_chunks_mut(CHUNK),
            p.ang_mom.par_chunks_mut(CHUNK),
            p.omega.par_chunks_mut(CHUNK),
            partial.par_iter_mut(),
        ),
        (
            p.force.par_chunks(CHUNK),
            p.torque.par_chunks(CHUNK),
            p.inv_mass.par_chunks(CHUNK),
        ),
        (
            p.axis.par_chunks(CHUNK),
            p.inv_inertia_perp.par_chunks(CHUNK),
            p.inv_inertia_diff.par_chunks(CHUNK),
        ),
        (p.pos.par_chunks(CHUNK), p.mass.par_chunks(CHUNK)),
    )
        .into_par_iter()
        .with_min_len(PARTICLES_PER_TASK / CHUNK)
        .for_each(
            |((v, l, w, (sum, erot)), (f, t, inv_m), (e, inv_perp, inv_diff), (x, m))| {
                for k in 0..v.len() {
                    v[k] += f[k] * (kick * inv_m[k]);
                    l[k] += t[k] * kick;
                    w[k] = omega_from(l[k], e[k], inv_perp[k], inv_diff[k]);
                    let v_rel = v[k] - domain.streaming_velocity(x[k]);
                    stress::add_particle((sum, erot), v_rel, m[k], (l[k], w[k]), full);
                }
            },
        );
    stress::sum_partial(partial)
}

/// What the pass before the forces does besides kick and drift, and the
/// arrays it writes outside the particles.
pub struct FirstHalf<'a> {
    /// Non-affine displacement since the last list build (`u`).
    pub displacement: &'a mut [DVec3],
    /// Axes at the last list build.
    pub axis_ref: &'a [DVec3],
    /// Out: the velocities at the force evaluation (see [`Predicted`]).
    pub predicted: &'a mut [Predicted],
    /// The barostat's affine rescaling of the positions, `x *= scale`
    /// about `y = 0` with `v_x` following the mean flow at the new height
    /// (`None`: no rescaling this step).
    pub rescale: Option<DVec3>,
}

/// What the pass before the forces measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moved {
    /// The largest distance a surface point moved relative to the mean flow
    /// in this step, `|u_step| + h |e - e_old|` (infinite where the state is
    /// not finite): the blow-up detector of [`crate::sim::Simulation::step`].
    pub step: f64,
    /// Its particle (the lowest index on ties).
    pub who: usize,
    /// The largest `|u| + h |e - e_ref|` since the last list build (the
    /// neighbour list's rebuild criterion).
    pub since_build: f64,
}

/// Everything per particle between two force evaluations but the second
/// half kick, in one pass (one parallel region), particle by particle:
/// 1. the first half kick `v += F/m dt/2`, `L += T dt/2` (the angular
///    velocity `w` is refreshed by the drift, nothing reads it before);
/// 2. the drift: `x += v dt` (and the non-affine displacement
///    `u += (v - gamma_dot y x) dt`), free rotation of `q` by `dt`, refresh
///    `e` and `w`, wrap into the box;
/// 3. the barostat's rescaling (`FirstHalf::rescale`);
/// 4. the velocities at the next force evaluation, `v + F dt/2m` and `w`
///    from `L + T dt/2` (the forces are those of the last evaluation), then
///    the forces and torques cleared for the next sums;
/// 5. the moves ([`Moved`]).
///
/// The same bits as these stages one after the other over all particles.
/// The drift runs four particles at a time in SIMD lanes (the bits of the
/// scalar formulas, see `crate::lanes`), the last few one by one.
pub fn first_half(p: &mut Particles, out: FirstHalf, domain: &LeesEdwardsBox, dt: f64) -> Moved {
    let n = p.len();
    assert!(
        out.displacement.len() == n && out.axis_ref.len() == n && out.predicted.len() == n,
        "first half: arrays of different lengths"
    );
    let rescale = out.rescale;
    (
        (
            p.pos.par_chunks_mut(MIN_LEN),
            p.vel.par_chunks_mut(MIN_LEN),
            out.displacement.par_chunks_mut(MIN_LEN),
            out.predicted.par_chunks_mut(MIN_LEN),
        ),
        (
            p.orient.par_chunks_mut(MIN_LEN),
            p.axis.par_chunks_mut(MIN_LEN),
            p.omega.par_chunks_mut(MIN_LEN),
            p.ang_mom.par_chunks_mut(MIN_LEN),
        ),
        (
            p.force.par_chunks_mut(MIN_LEN),
            p.torque.par_chunks_mut(MIN_LEN),
            p.inv_mass.par_chunks(MIN_LEN),
            out.axis_ref.par_chunks(MIN_LEN),
        ),
        (
            p.inv_inertia_perp.par_chunks(MIN_LEN),
            p.inv_inertia_diff.par_chunks(MIN_LEN),
            p.half_length.par_chunks(MIN_LEN),
        ),
    )
        .into_par_iter()
        .with_min_len(PARTICLES_PER_TASK / MIN_LEN)
        .enumerate()
        .map(
            |(
                c,
                ((x, v, u, pred), (q, e, w, l), (f, t, inv_m, e_ref), (inv_perp, inv_diff, h)),
            )| {
                let chunk = DriftChunk {
                    x,
                    v,
                    u,
                    pred,
                    q,
                    e,
                    w,
                    l,
                    f,
                    t,
                    inv_m,
                    e_ref,
                    inv_perp,
                    inv_diff,
                    h,
                };
                let mut moved = chunk.run(domain, rescale, dt);
                moved.who += c * MIN_LEN;
                moved
            },
        )
        .reduce(
            || Moved {
                step: 0.0,
                who: usize::MAX,
                since_build: 0.0,
            },
            |a, b| {
                let (step, who) = largest_move((a.step, a.who), (b.step, b.who));
                Moved {
                    step,
                    who,
                    since_build: a.since_build.max(b.since_build),
                }
            },
        )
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
    pred: &'a mut [Predicted],
    q: &'a mut [DQuat],
    e: &'a mut [DVec3],
    w: &'a mut [DVec3],
    l: &'a mut [DVec3],
    f: &'a mut [DVec3],
    t: &'a mut [DVec3],
    inv_m: &'a [f64],
    e_ref: &'a [DVec3],
    inv_perp: &'a [f64],
    inv_diff: &'a [f64],
    h: &'a [f64],
}

impl DriftChunk<'_> {
    /// The pass over the chunk ([`first_half`]); `who` indexes the chunk.
    /// An AVX2 instance of the same code where the processor has AVX2 (no
    /// FMA: the same bits), the baseline instance elsewhere.
    fn run(self, domain: &LeesEdwardsBox, rescale: Option<DVec3>, dt: f64) -> Moved {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above).
            return unsafe { self.run_avx2(domain, rescale, dt) };
        }
        self.run_lanes(domain, rescale, dt)
    }

    /// [`DriftChunk::run_lanes`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(self, domain: &LeesEdwardsBox, rescale: Option<DVec3>, dt: f64) -> Moved {
        self.run_lanes(domain, rescale, dt)
    }

    #[inline(always)]
    fn run_lanes(mut self, domain: &LeesEdwardsBox, rescale: Option<DVec3>, dt: f64) -> Moved {
        let n = self.x.len();
        let half = 0.5 * dt;
        let mut best = (0.0, usize::MAX);
        let mut since_build = 0.0f64;
        let groups = n / W * W;
        for i in 0..n {
            self.kick(i, half);
        }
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
            let moved = self.drift_one(i, domain, dt);
            best = largest_move(best, (moved, i));
        }
        for i in 0..n {
            since_build = since_build.max(self.after_drift(i, domain, rescale, half));
        }
        Moved {
            step: best.0,
            who: best.1,
            since_build,
        }
    }

    /// The half kick of particle `i` by `h` with its forces.
    #[inline(always)]
    fn kick(&mut self, i: usize, h: f64) {
        self.v[i] += self.f[i] * (h * self.inv_m[i]);
        self.l[i] += self.t[i] * h;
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

    /// Steps 3 and 4 of [`first_half`] for particle `i` (`h = dt/2`); its
    /// move since the last list build.
    #[inline(always)]
    fn after_drift(
        &mut self,
        i: usize,
        domain: &LeesEdwardsBox,
        rescale: Option<DVec3>,
        h: f64,
    ) -> f64 {
        if let Some(scale) = rescale {
            let x = &mut self.x[i];
            self.v[i].x += domain.shear_rate * (scale.y - 1.0) * x.y;
            *x *= scale;
        }
        self.pred[i] = Predicted::ahead(
            h,
            (self.v[i], self.f[i], self.inv_m[i]),
            (
                self.l[i],
                self.t[i],
                self.e[i],
                self.inv_perp[i],
                self.inv_diff[i],
            ),
        );
        self.f[i] = DVec3::ZERO;
        self.t[i] = DVec3::ZERO;
        self.u[i].length() + self.h[i] * (self.e[i] - self.e_ref[i]).length()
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
    fn first_half_in_lanes_gives_the_bits_of_the_scalar_stages() {
        let domain = LeesEdwardsBox {
            offset: 3.3,
            ..LeesEdwardsBox::new(10.0, 8.0, 6.0, 0.05)
        };
        let n = 11; // two lane groups and three particles alone
        let dt = 0.05;
        let (mut a, mut b) = (particles(n), particles(n));
        for p in [&mut a, &mut b] {
            for k in 0..n {
                let f = k as f64;
                p.force[k] = DVec3::new(0.1 * f, -0.2, 0.03 * f * f);
                p.torque[k] = DVec3::new(-0.05, 0.01 * f, 0.2);
            }
        }
        let e_ref: Vec<DVec3> = a
            .axis
            .iter()
            .map(|e| (*e + 0.01 * DVec3::X).normalize())
            .collect();
        let (mut ua, mut ub) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
        let (mut pa, mut pb) = (vec![Predicted::default(); n], vec![Predicted::default(); n]);
        let rescale = Some(DVec3::new(1.0, 1.0 + 1e-4, 1.0));
        let out = FirstHalf {
            displacement: &mut ua,
            axis_ref: &e_ref,
            predicted: &mut pa,
            rescale,
        };
        let moved = first_half(&mut a, out, &domain, dt);
        let mut chunk = DriftChunk {
            x: &mut b.pos,
            v: &mut b.vel,
            u: &mut ub,
            pred: &mut pb,
            q: &mut b.orient,
            e: &mut b.axis,
            w: &mut b.omega,
            l: &mut b.ang_mom,
            f: &mut b.force,
            t: &mut b.torque,
            inv_m: &b.inv_mass,
            e_ref: &e_ref,
            inv_perp: &b.inv_inertia_perp,
            inv_diff: &b.inv_inertia_diff,
            h: &b.half_length,
        };
        let mut best = (0.0, usize::MAX);
        let mut since_build = 0.0f64;
        for i in 0..n {
            chunk.kick(i, 0.5 * dt);
            best = largest_move(best, (chunk.drift_one(i, &domain, dt), i));
            since_build = since_build.max(chunk.after_drift(i, &domain, rescale, 0.5 * dt));
        }
        assert_eq!(
            moved,
            Moved {
                step: best.0,
                who: best.1,
                since_build
            }
        );
        assert_eq!(a, b);
        assert_eq!(ua, ub);
        assert_eq!(pa, pb);
        // The forces are cleared for the next evaluation, the predicted
        // velocities are ahead of the velocities by half a kick.
        assert!(a.force.iter().chain(&a.torque).all(|f| *f == DVec3::ZERO));
        assert!(pa.iter().zip(&a.vel).all(|(p, v)| p.velocity != *v));
        // The test covers wrapping in y and a fast spin.
        assert!(a.pos.iter().any(|x| x.y < 0.0) && a.pos.iter().all(|x| x.y < 4.0));
    }
}
