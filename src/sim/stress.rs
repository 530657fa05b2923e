//! The stress tensor (Cauchy, tension positive):
//!
//! `sigma_ab = -(1/V) [ sum_i m_i v*_a v*_b + sum_contacts l_a F_b ]`
//!
//! with `v* = v - gamma_dot y x` the velocity relative to the mean flow,
//! `l = x_i - x_j` the minimum-image centre-to-centre vector and `F` the
//! total contact force on `i` from `j`. Repulsion gives `sigma_yy < 0`, so
//! `p_yy = -sigma_yy > 0`; shear with `gamma_dot > 0` gives `sigma_xy > 0`.

use crate::domain::LeesEdwardsBox;
use crate::parallel::{PARTICLES_PER_TASK, SUM_CHUNK as CHUNK};
use crate::particles::Particles;
use glam::DVec3;
use rayon::prelude::*;

pub type Tensor = [[f64; 3]; 3];

/// `sum_i m_i v*_a v*_b` and the translational and rotational kinetic
/// energies (translational relative to the mean flow), summed in fixed
/// chunks so the result does not depend on the thread count. Without
/// `full`, only the diagonal (the same bits) and no rotational energy.
pub fn kinetic_tensor(
    p: &Particles,
    domain: &LeesEdwardsBox,
    full: bool,
    partial: &mut Vec<(Tensor, f64)>,
) -> (Tensor, f64) {
    let n = p.len();
    partial.clear();
    partial.resize(n.div_ceil(CHUNK), ([[0.0; 3]; 3], 0.0));
    partial
        .par_iter_mut()
        .with_min_len(PARTICLES_PER_TASK / CHUNK)
        .enumerate()
        .for_each(|(c, (t, erot))| {
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                let v = p.vel[i] - domain.streaming_velocity(p.pos[i]);
                add_particle((t, erot), v, p.mass[i], (p.ang_mom[i], p.omega[i]), full);
            }
        });
    sum_partial(partial)
}

/// Add particle `i` (velocity relative to the mean flow `v`, mass `m`,
/// angular momentum and velocity `(l, w)`) to a chunk's sums of
/// [`kinetic_tensor`]: the diagonal only without `full`, else every entry
/// and the rotational energy `L.w / 2`.
#[inline(always)]
pub fn add_particle(
    (t, erot): (&mut Tensor, &mut f64),
    v: DVec3,
    m: f64,
    (l, w): (DVec3, DVec3),
    full: bool,
) {
    let v = v.to_array();
    if !full {
        for a in 0..3 {
            t[a][a] += m * v[a] * v[a];
        }
        return;
    }
    for a in 0..3 {
        for b in 0..3 {
            t[a][b] += m * v[a] * v[b];
        }
    }
    *erot += 0.5 * l.dot(w);
}

/// The chunks' sums of [`kinetic_tensor`] added in chunk order.
pub fn sum_partial(partial: &[(Tensor, f64)]) -> (Tensor, f64) {
    let mut total = [[0.0; 3]; 3];
    let mut erot = 0.0;
    for (t, e) in partial {
        add(&mut total, t);
        erot += e;
    }
    (total, erot)
}

pub fn add(a: &mut Tensor, b: &Tensor) {
    for i in 0..3 {
        for j in 0..3 {
            a[i][j] += b[i][j];
        }
    }
}

/// `-(kinetic + virial) / V`.
pub fn cauchy(kinetic: &Tensor, virial: &Tensor, volume: f64) -> Tensor {
    let mut s = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            s[a][b] = -(kinetic[a][b] + virial[a][b]) / volume;
        }
    }
    s
}
