//! Structural order of the packing: has it crystallised or layered?
//!
//! Sheared frictionless monodisperse spheres order (the paper's caution
//! about frictionless grains, and the reason the default packing is
//! polydisperse); an ordered packing has other rheology, so the time series
//! says when it happens. Two measures of the centres, in the time series
//! (`q6`, `layering`):
//!
//! - **`q6`**: the averaged local bond-orientational order of Lechner &
//!   Dellago (J. Chem. Phys. 129, 114707, 2008), Steinhardt's `l = 6`, over
//!   the 12 nearest centres of each grain (freud's
//!   `Steinhardt(6, average=True)` with 12 neighbours):
//!   `q_6m(i) = <Y_6m(r_ij)>_{j in N(i)}`, `qbar_6m(i)` its mean over `i`
//!   and its neighbours, `q6(i) = sqrt(4 pi / 13 sum_m |qbar_6m(i)|^2)`,
//!   averaged over the grains. Amorphous packings give about 0.15-0.2,
//!   fcc 0.55 and hcp 0.48 when perfect, 0.35-0.45 for a sheared crystal
//!   with defects. For rods it measures the centres only (it stays low in
//!   a nematic), read it with `S`.
//! - **`layering`**: the strongest Fourier mode of the centres' `y`
//!   (the gradient direction, across which sheared packings layer),
//!   `max_k |1/N sum_j exp(i k y_j)|` over `k = 2 pi n / L_y` with
//!   wavelengths `L_y / n` from 0.6 to 1.5 mean diameters `d` (the layer
//!   spacing of spheres, and of rods lying in the flow). About
//!   `1 / sqrt(N)` without layers, towards 1 with sharp ones.

use crate::neighbour::cells::CellGrid;
use crate::sim::Simulation;
use glam::DVec3;

/// Neighbours per grain of the bond-orientational order.
pub const NEIGHBOURS: usize = 12;

const L: usize = 6;

/// `sqrt((2l + 1)/(4 pi) (l - m)! / (l + m)!)` for `l = 6`, `m = 0..=6`.
fn normalisation() -> [f64; L + 1] {
    let mut out = [0.0; L + 1];
    for (m, n) in out.iter_mut().enumerate() {
        let ratio: f64 = ((L - m + 1)..=(L + m)).map(|k| 1.0 / k as f64).product();
        *n = ((2 * L + 1) as f64 / (4.0 * std::f64::consts::PI) * ratio).sqrt();
    }
    out
}

/// `Y_6m(r)` for `m = 0..=6` as `(re, im)` (those for `m < 0` follow from
/// `Y_l,-m = (-1)^m conj(Y_lm)`), up to a sign per `m` that no `|q_6m|`
/// sees. Written through `w = (x + i y) / r` and `c = z / r`:
/// `Y_6m = N_6m Q_6m(c) w^m` with `Q_6m = P_6m / sin^m`, the associated
/// Legendre polynomials with their `sin^m` factor taken out.
fn harmonics(r: DVec3, norm: &[f64; L + 1]) -> [(f64, f64); L + 1] {
    let inv = 1.0 / r.length();
    let (c, wr, wi) = (r.z * inv, r.x * inv, r.y * inv);
    let c2 = c * c;
    let q = [
        (((231.0 * c2 - 315.0) * c2 + 105.0) * c2 - 5.0) / 16.0,
        21.0 / 8.0 * c * ((33.0 * c2 - 30.0) * c2 + 5.0),
        105.0 / 8.0 * ((33.0 * c2 - 18.0) * c2 + 1.0),
        315.0 / 2.0 * c * (11.0 * c2 - 3.0),
        945.0 / 2.0 * (11.0 * c2 - 1.0),
        10395.0 * c,
        10395.0,
    ];
    let mut out = [(0.0, 0.0); L + 1];
    let (mut pr, mut pi) = (1.0, 0.0);
    for m in 0..=L {
        if m > 0 {
            (pr, pi) = (pr * wr - pi * wi, pr * wi + pi * wr);
        }
        let a = norm[m] * q[m];
        out[m] = (a * pr, a * pi);
    }
    out
}

/// `sum_m |q_m|^2` over `m = -6..=6` from `m = 0..=6`.
fn power(q: &[(f64, f64); L + 1]) -> f64 {
    let sq = |(re, im): (f64, f64)| re * re + im * im;
    sq(q[0]) + 2.0 * q[1..].iter().map(|&v| sq(v)).sum::<f64>()
}

/// The averaged local `q6` of points in the box (see the module
/// documentation), with the `k` nearest neighbours of each within `r_cut`
/// (fewer where fewer are that close; points without any are left out).
pub fn averaged_q6(pos: &[DVec3], domain: &crate::domain::LeesEdwardsBox, r_cut: f64) -> f64 {
    use rayon::prelude::*;
    let n = pos.len();
    if n < 2 {
        return f64::NAN;
    }
    if !(r_cut.is_finite() && r_cut > 0.0) {
        return f64::NAN;
    }
    let norm = normalisation();
    let mut grid = CellGrid::default();
    grid.build(pos, domain, r_cut);
    // Per point, in parallel (each independent of the others, collected in
    // order: the same bits for any thread count): the nearest neighbours
    // and q_6m.
    type Near = (f64, u32, DVec3);
    let local: Vec<([u32; NEIGHBOURS], usize, [(f64, f64); L + 1])> = (0..n)
        .into_par_iter()
        .map_init(Vec::<Near>::new, |near, i| {
            let p = pos[i];
            near.clear();
            grid.for_each_neighbour(p, domain, r_cut, |j, dr| {
                // (The minimum image of pos_j - p: dr negated, exactly.)
                let d2 = dr.length_squared();
                if j != i && d2 > 0.0 {
                    near.push((d2, j as u32, -dr));
                }
            });
            // The nearest, ties by index: the same neighbours whatever the
            // order the cells were visited in.
            let order = |a: &Near, b: &Near| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
            if near.len() > NEIGHBOURS {
                near.select_nth_unstable_by(NEIGHBOURS - 1, order);
                near.truncate(NEIGHBOURS);
            }
            // Summed nearest first: the same bits whatever the visiting order.
            near.sort_unstable_by(order);
            let mut ids = [0u32; NEIGHBOURS];
            let mut sum = [(0.0, 0.0); L + 1];
            for (k, &(_, j, d)) in near.iter().enumerate() {
                ids[k] = j;
                for (s, y) in sum.iter_mut().zip(harmonics(d, &norm)) {
                    s.0 += y.0;
                    s.1 += y.1;
                }
            }
            let k = near.len().max(1) as f64;
            (ids, near.len(), sum.map(|(re, im)| (re / k, im / k)))
        })
        .collect();
    let q6: Vec<Option<f64>> = local
        .par_iter()
        .map(|(ids, count, q)| {
            if *count == 0 {
                return None;
            }
            let mut avg = *q;
            for &j in &ids[..*count] {
                for (a, b) in avg.iter_mut().zip(local[j as usize].2) {
                    a.0 += b.0;
                    a.1 += b.1;
                }
            }
            let k = (count + 1) as f64;
            let avg = avg.map(|(re, im)| (re / k, im / k));
            Some((4.0 * std::f64::consts::PI / (2 * L + 1) as f64 * power(&avg)).sqrt())
        })
        .collect();
    let (total, counted) = q6
        .iter()
        .flatten()
        .fold((0.0, 0usize), |(t, c), v| (t + v, c + 1));
    if counted == 0 {
        f64::NAN
    } else {
        total / counted as f64
    }
}

/// The layering of `y` (see the module documentation): the largest
/// `|1/N sum_j exp(i k y_j)|` over `k = 2 pi n / L_y` with `L_y / n` in
/// `[lo, hi]`.
pub fn layering(y: impl Iterator<Item = f64>, ly: f64, lo: f64, hi: f64) -> f64 {
    // (A box of over a million layers is not a packing: no answer.)
    if !(ly.is_finite() && lo > 0.0 && hi >= lo && ly / lo < 1e6) {
        return f64::NAN;
    }
    let n_lo = (ly / hi).ceil().max(1.0) as usize;
    let n_hi = (ly / lo).floor() as usize;
    if n_hi < n_lo {
        return f64::NAN;
    }
    // sum_j exp(i k_m y_j) for m = n_lo..=n_hi, through powers of
    // exp(i k_1 y_j) (one sin/cos per point).
    let mut sums = vec![(0.0, 0.0); n_hi + 1];
    let mut count = 0usize;
    for v in y {
        let (s1, c1) = (2.0 * std::f64::consts::PI * v / ly).sin_cos();
        let (mut c, mut s) = (1.0, 0.0);
        for sum in sums.iter_mut().skip(1) {
            (c, s) = (c * c1 - s * s1, c * s1 + s * c1);
            sum.0 += c;
            sum.1 += s;
        }
        count += 1;
    }
    if count == 0 {
        return f64::NAN;
    }
    sums[n_lo..]
        .iter()
        .map(|(c, s)| (c * c + s * s).sqrt() / count as f64)
        .fold(0.0, f64::max)
}

/// `(q6, layering)` of the simulation's centres.
pub fn structure(sim: &Simulation, diameter: f64) -> (f64, f64) {
    let p = &sim.particles;
    // 1.1 times the radius of the sphere that holds 12 centres at the
    // packing's number density: 1.5 d for spheres at phi = 0.58 (the 12th
    // neighbour of a dense packing is within ~1.4 d), 2.1 d for rods of
    // alpha = 2; a grain with fewer than 12 centres that close uses those.
    let density = p.len() as f64 / sim.domain.volume();
    let r_cut = 1.1 * (NEIGHBOURS as f64 / (4.0 / 3.0 * std::f64::consts::PI * density)).cbrt();
    let q6 = averaged_q6(&p.pos, &sim.domain, r_cut);
    let layers = layering(
        p.pos.iter().map(|x| x.y),
        sim.domain.ly,
        0.6 * diameter,
        1.5 * diameter,
    );
    (q6, layers)
}

/// Mean `q6` above which the packing has (partly) crystallised: amorphous
/// packings of spheres stay at 0.14-0.20, rods lower; a perfect fcc is 0.575.
pub const Q6_ORDERED: f64 = 0.25;

/// Mean `layering` above which the packing has layered: `0.3`, or five
/// times the `1/sqrt(N)` of uncorrelated centres for small packings.
pub fn layering_ordered(particles: usize) -> f64 {
    0.3f64.max(5.0 / (particles.max(1) as f64).sqrt())
}

/// The verdict on the steady window's mean `q6` and `layering`: `None`
/// when amorphous, else the warning to show.
pub fn ordered(q6: f64, layering: f64, particles: usize) -> Option<String> {
    let crystal = q6 > Q6_ORDERED;
    let layers = layering > layering_ordered(particles);
    if !(crystal || layers) {
        return None;
    }
    let what = match (crystal, layers) {
        (true, true) => "crystallised and layered",
        (true, false) => "crystallised",
        _ => "layered",
    };
    Some(format!(
        "the packing {what} in the steady window (q6 = {q6:.3}: amorphous ~0.14-0.2, fcc \
         0.575, ordered above {Q6_ORDERED}; layering = {layering:.3}, ordered above {:.2}): its \
         rheology is that of an ordered packing, not of a dense amorphous flow; polydispersity \
         (particles.polydispersity >= 0.1) or friction keeps it amorphous",
        layering_ordered(particles)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::LeesEdwardsBox;
    use rand::{RngExt, SeedableRng};

    /// fcc: `cells^3` unit cells of side `a` (nearest neighbours at `a / sqrt 2`).
    fn fcc(cells: usize, a: f64) -> (Vec<DVec3>, LeesEdwardsBox) {
        let basis = [
            DVec3::ZERO,
            DVec3::new(0.5, 0.5, 0.0),
            DVec3::new(0.5, 0.0, 0.5),
            DVec3::new(0.0, 0.5, 0.5),
        ];
        let mut pos = Vec::new();
        for i in 0..cells {
            for j in 0..cells {
                for k in 0..cells {
                    for b in basis {
                        let mut p = (DVec3::new(i as f64, j as f64, k as f64) + b) * a;
                        p.y -= 0.5 * cells as f64 * a; // y in [-L/2, L/2)
                        pos.push(p + DVec3::splat(1e-9));
                    }
                }
            }
        }
        let l = cells as f64 * a;
        (pos, LeesEdwardsBox::new(l, l, l, 0.0))
    }

    /// `|Y_6m|` from the recurrence of the associated Legendre functions.
    fn oracle(r: DVec3) -> [f64; L + 1] {
        let c = r.z / r.length();
        let s = (1.0 - c * c).max(0.0).sqrt();
        let norm = normalisation();
        let mut out = [0.0; L + 1];
        for m in 0..=L {
            // P_mm = (2m - 1)!! s^m, then up in l.
            let mut p_mm: f64 = (1..=m).map(|k| (2 * k - 1) as f64).product();
            p_mm *= s.powi(m as i32);
            let (mut lo, mut p) = (0.0, p_mm);
            for l in (m + 1)..=L {
                let next = if l == m + 1 {
                    c * (2 * m + 1) as f64 * p
                } else {
                    ((2 * l - 1) as f64 * c * p - (l + m - 1) as f64 * lo) / (l - m) as f64
                };
                (lo, p) = (p, next);
            }
            out[m] = (norm[m] * p).abs();
        }
        out
    }

    #[test]
    fn harmonics_match_the_legendre_recurrence() {
        let norm = normalisation();
        for r in [
            DVec3::new(0.3, -0.4, 0.8),
            DVec3::new(-1.0, 2.0, 0.1),
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::new(1.0, 1.0, -1.0),
        ] {
            let y = harmonics(r, &norm);
            let o = oracle(r);
            for m in 0..=L {
                let mag = (y[m].0 * y[m].0 + y[m].1 * y[m].1).sqrt();
                assert!(
                    (mag - o[m]).abs() < 1e-12 * (1.0 + o[m]),
                    "m = {m}: {mag} vs {}",
                    o[m]
                );
            }
        }
    }

    #[test]
    fn one_bond_has_q6_one_and_harmonics_are_normalised() {
        let norm = normalisation();
        for r in [DVec3::X, DVec3::new(0.3, -0.4, 0.8), DVec3::Z] {
            let y = harmonics(r, &norm);
            let total = power(&y);
            assert!(
                (total - 13.0 / (4.0 * std::f64::consts::PI)).abs() < 1e-12,
                "{total}"
            );
        }
        // Y_60 on the axis: sqrt(13 / 4 pi).
        let y = harmonics(DVec3::Z, &norm);
        assert!((y[0].0 - (13.0 / (4.0 * std::f64::consts::PI)).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn fcc_and_an_ideal_gas() {
        let (pos, b) = fcc(5, 1.5);
        let q = averaged_q6(&pos, &b, 1.6);
        // Steinhardt's q6 of fcc is 0.5745; averaging keeps a perfect crystal's.
        assert!((q - 0.5745).abs() < 2e-3, "fcc q6 = {q}");
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let l = b.lx;
        let gas: Vec<DVec3> = (0..pos.len())
            .map(|_| {
                DVec3::new(
                    rng.random::<f64>() * l,
                    (rng.random::<f64>() - 0.5) * l,
                    rng.random::<f64>() * l,
                )
            })
            .collect();
        let q = averaged_q6(&gas, &b, 3.0);
        assert!(q < 0.25, "ideal gas q6 = {q}");
    }

    #[test]
    fn fcc_layers_and_a_gas_does_not() {
        let (pos, b) = fcc(6, 1.5);
        // (010) planes every a/2 = 0.75.
        let s = layering(pos.iter().map(|p| p.y), b.ly, 0.6, 1.5);
        assert!(s > 0.99, "{s}");
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(4);
        let y: Vec<f64> = (0..pos.len())
            .map(|_| (rng.random::<f64>() - 0.5) * b.ly)
            .collect();
        let s = layering(y.iter().copied(), b.ly, 0.6, 1.5);
        assert!(s < 4.0 / (pos.len() as f64).sqrt(), "{s}");
    }

    #[test]
    fn verdict() {
        assert_eq!(ordered(0.15, 0.05, 1000), None);
        assert!(ordered(0.4, 0.05, 1000)
            .unwrap()
            .contains("crystallised in"));
        assert!(ordered(0.15, 0.6, 1000).unwrap().contains("layered in"));
        // 100 grains: layering up to 0.5 is noise.
        assert_eq!(ordered(0.15, 0.4, 100), None);
    }

    #[test]
    fn lees_edwards_images_count() {
        // The same crystal seen through a sheared boundary: an offset that
        // is a multiple of the lattice spacing leaves it a perfect crystal.
        let (pos, mut b) = fcc(5, 1.5);
        b.offset = 1.5;
        let q = averaged_q6(&pos, &b, 1.6);
        assert!((q - 0.5745).abs() < 2e-3, "{q}");
    }
}
