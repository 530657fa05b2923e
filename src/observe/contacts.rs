//! Contact statistics of the current state.
//!
//! - `z`: contacts per particle, `2 C / N`;
//! - `z` without rattlers: particles with fewer than 2 contacts are removed
//!   with their contacts, repeatedly, until none is left; `2 C' / N'`;
//! - the fraction of contact ends on the cylindrical belt of the grain (the
//!   contact point projects strictly inside the axis segment) rather than
//!   on a cap;
//! - the sliding fraction and the mean friction mobilisation
//!   `zeta = |F_t| / (mu_p |F_n|)` over contacts (`F_n` along the contact
//!   normal, recomputed from the geometry of the last force evaluation).

use crate::geometry::{closest_points, contact_normal};
use crate::sim::Simulation;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactStats {
    pub contacts: usize,
    pub z: f64,
    pub z_no_rattlers: f64,
    pub rattler_fraction: f64,
    pub belt_fraction: f64,
    pub sliding_fraction: f64,
    pub mobilisation: f64,
}

/// Whether a contact point at `arm` from the centre of a rod with axis `e`
/// and half length `h` lies on its cylindrical belt.
pub fn on_belt(arm: glam::DVec3, e: glam::DVec3, h: f64) -> bool {
    h > 0.0 && arm.dot(e).abs() < h * (1.0 - 1e-9)
}

/// Particles left after removing rattlers (fewer than `min` contacts),
/// repeatedly; returns `(particles, contacts)` left.
pub fn without_rattlers(n: usize, edges: &[(usize, usize)], min: u32) -> (usize, usize) {
    let mut degree = vec![0u32; n];
    let mut adjacent: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &(a, b) in edges {
        degree[a] += 1;
        degree[b] += 1;
        adjacent[a].push(b);
        adjacent[b].push(a);
    }
    let mut removed = vec![false; n];
    let mut stack: Vec<usize> = (0..n).filter(|&k| degree[k] < min).collect();
    let mut edges_left = edges.len();
    while let Some(k) = stack.pop() {
        if removed[k] {
            continue;
        }
        removed[k] = true;
        for &m in &adjacent[k] {
            if !removed[m] {
                edges_left -= 1;
                degree[m] -= 1;
                if degree[m] < min {
                    stack.push(m);
                }
            }
        }
    }
    (removed.iter().filter(|r| !**r).count(), edges_left)
}

pub fn contact_stats(sim: &Simulation) -> ContactStats {
    let p = &sim.particles;
    let n = p.len();
    let mu = sim.law.friction();
    let mut edges = Vec::new();
    let (mut belt, mut sliding, mut zeta_sum, mut zeta_n) = (0usize, 0usize, 0.0, 0usize);
    for (pair, detail) in sim.neighbours.pairs.touching() {
        let (i, j) = (pair.i as usize, pair.j as usize);
        edges.push((i, j));
        belt += on_belt(detail.arm_i, p.axis[i], p.half_length[i]) as usize;
        belt += on_belt(detail.arm_j, p.axis[j], p.half_length[j]) as usize;
        sliding += pair.sliding() as usize;
        if mu > 0.0 {
            let (dr, _) = sim.domain.minimum_image(p.pos[i] - p.pos[j]);
            let cp = closest_points(dr, p.axis[i], p.half_length[i], p.axis[j], p.half_length[j]);
            let sep = cp.separation(dr, p.axis[i], p.axis[j]);
            let reach = p.radius[i] + p.radius[j];
            let (normal, _) = contact_normal(sep, reach, p.axis[i], p.axis[j]);
            let fn_ = detail.force.dot(normal);
            if fn_ > 0.0 {
                let ft = (detail.force - fn_ * normal).length();
                zeta_sum += ft / (mu * fn_);
                zeta_n += 1;
            }
        }
    }
    let c = edges.len();
    let (n_left, c_left) = without_rattlers(n, &edges, 2);
    let ratio = |a: usize, b: usize| if b > 0 { a as f64 / b as f64 } else { 0.0 };
    ContactStats {
        contacts: c,
        z: 2.0 * ratio(c, n),
        z_no_rattlers: 2.0 * ratio(c_left, n_left),
        rattler_fraction: 1.0 - ratio(n_left, n),
        belt_fraction: ratio(belt, 2 * c),
        sliding_fraction: ratio(sliding, c),
        mobilisation: if zeta_n > 0 {
            zeta_sum / zeta_n as f64
        } else {
            0.0
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rattlers_are_removed_iteratively() {
        // A triangle 0-1-2 with a chain 2-3-4 hanging off it: 4 has one
        // contact, then 3 has one: both go; the triangle stays.
        let edges = [(0, 1), (1, 2), (2, 0), (2, 3), (3, 4)];
        assert_eq!(without_rattlers(6, &edges, 2), (3, 3));
        // A chain dissolves completely.
        assert_eq!(without_rattlers(3, &[(0, 1), (1, 2)], 2), (0, 0));
    }

    #[test]
    fn belt_and_cap() {
        let e = glam::DVec3::Z;
        assert!(on_belt(glam::DVec3::new(0.5, 0.0, 0.3), e, 0.5));
        assert!(!on_belt(glam::DVec3::new(0.1, 0.0, 0.9), e, 0.5));
        assert!(!on_belt(glam::DVec3::new(0.5, 0.0, 0.0), e, 0.0));
    }
}
