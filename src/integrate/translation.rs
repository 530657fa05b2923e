//! The kick and drift stages of the velocity Verlet step, for all particles.

use super::rotation::{body_axis, free_rotation};
use crate::domain::LeesEdwardsBox;
use crate::particles::{omega_from, Particles};
use glam::DVec3;
use rayon::prelude::*;

const MIN_LEN: usize = 512;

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
        .with_min_len(MIN_LEN)
        .for_each(|(v, l, f, t, inv_m)| {
            *v += *f * (h * inv_m);
            *l += *t * h;
        });
}

/// `x += v dt` (and the non-affine displacement `u += (v - gamma_dot y x) dt`
/// for the neighbour list), free rotation of `q` by `dt`, refresh `e` and
/// `w`, and wrap into the box.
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
        p.pos.par_iter_mut(),
        p.vel.par_iter_mut(),
        displacement.par_iter_mut(),
        p.orient.par_iter_mut(),
        p.axis.par_iter_mut(),
        p.omega.par_iter_mut(),
        p.ang_mom.par_iter(),
        p.inv_inertia_perp.par_iter(),
        p.inv_inertia_diff.par_iter(),
        p.half_length.par_iter(),
    )
        .into_par_iter()
        .with_min_len(MIN_LEN)
        .enumerate()
        .map(|(k, (x, v, u, q, e, w, l, inv_perp, inv_diff, h))| {
            let du = (*v - domain.streaming_velocity(*x)) * dt;
            *u += du;
            *x += *v * dt;
            let e_old = *e;
            // `e` is `q z` of the last drift (or of the start).
            *q = free_rotation(*q, e_old, *l, *inv_perp, *inv_diff, dt);
            *e = body_axis(*q);
            *w = omega_from(*l, *e, *inv_perp, *inv_diff);
            domain.wrap(x, v);
            let moved = du.length() + h * (*e - e_old).length();
            (
                if moved.is_finite() {
                    moved
                } else {
                    f64::INFINITY
                },
                k,
            )
        })
        .reduce(
            || (0.0, usize::MAX),
            |a, b| {
                if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
                    b
                } else {
                    a
                }
            },
        )
}
