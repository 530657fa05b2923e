//! Uniform cell grid over the box for the pair search.
//!
//! Cells are sized by the particle density: about [`PER_CELL`] particles
//! each, never wider than the search cutoff `r_cut` nor narrower than a
//! quarter of it. For spheres and short rods that is a cutoff-wide cell
//! (finer cells cost more per visited row than they save in candidates);
//! for long rods, whose cutoff is a rod length, a cutoff-wide cell holds a
//! hundred rods and a box a few rod lengths wide would be scanned whole. A
//! search visits, row by row (cells of one `y` and `z`, consecutive in
//! memory), only the cells that can hold a point within `r_cut`: rows whose
//! band is farther than `r_cut` from the point are skipped and each row is
//! cut to the chord of the cutoff sphere. Rows and columns are counted
//! unwrapped, so each visited cell is one periodic image of a cell of the
//! box, its image shift (the Lees-Edwards offset for rows across the
//! sheared boundary) known before its particles are read: a candidate costs
//! three subtractions and a square, not a minimum image, and the
//! candidates within the cutoff are gathered without a branch before they
//! are tested exactly. The pair list searches half of this
//! ([`CellGrid::for_each_forward_neighbour`]: the rows after a particle's
//! own, each pair found once). The particles' positions are copied in cell order at
//! the build, so a row is read as one contiguous run. The cells change
//! which particles are read, never which are found nor their separation's
//! bits.

use crate::domain::LeesEdwardsBox;
use glam::DVec3;

#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    /// The cells of the search.
    cells: Lattice,
    /// The cells of [`Self::spatial_order`]: `r_cut` wide.
    order: Lattice,
    /// `start[c]..start[c+1]` indexes `slots` for cell `c`.
    start: Vec<u32>,
    /// The particles, cell by cell (by index within a cell).
    slots: Vec<Slot>,
    cell_of: Vec<u32>,
}

/// A particle's position and index, as the search reads them: one
/// aligned 32-byte record.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
struct Slot {
    pos: [f64; 3],
    index: u64,
}

/// Cells over the box: how many per axis, and their widths.
#[derive(Clone, Copy, Debug, Default)]
struct Lattice {
    n: [usize; 3],
    width: [f64; 3],
}

impl Lattice {
    /// Cells at least `width` wide (see [`dims`]).
    fn new(l: [f64; 3], width: f64, particles: usize) -> Self {
        let n = dims(l, width, particles);
        Self {
            n,
            width: std::array::from_fn(|d| l[d] / n[d] as f64),
        }
    }

    /// The cell of a position in the primary box.
    #[inline]
    fn coords(&self, p: DVec3, domain: &LeesEdwardsBox) -> [usize; 3] {
        let y = p.y + 0.5 * domain.ly;
        let c = |v: f64, d: usize| (floor(v / self.width[d]).max(0) as usize).min(self.n[d] - 1);
        [c(p.x, 0), c(y, 1), c(p.z, 2)]
    }

    #[inline]
    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }
}

/// Particles per cell the search aims at: cells of `PER_CELL / density`
/// (between [`search_width`]'s bounds). A search visits the rows of cells
/// that can hold a point within the cutoff and tests every particle in
/// them: wide cells test many particles outside the cutoff sphere, narrow
/// ones visit many short rows. Measured (`rodflow bench --rebuilds`,
/// 1 thread, 3000 grains, I = 0.01): cells as wide as the cutoff are the
/// cheapest at alpha = 2 (~24 grains per cell; half as wide: 1.6 times
/// the cost), half the cutoff at alpha = 10 (where a cutoff-wide cell
/// holds ~110 grains and a box of three per axis is scanned whole).
const PER_CELL: f64 = 12.0;

/// The narrowest search cell, as a fraction of the cutoff.
const MIN_CELL: f64 = 0.25;

/// The width of the search's cells for a cutoff `r_cut`: wide enough to
/// hold [`PER_CELL`] particles on average, between `MIN_CELL r_cut` and
/// `r_cut`.
fn search_width(l: [f64; 3], r_cut: f64, particles: usize) -> f64 {
    let density = particles as f64 / (l[0] * l[1] * l[2]);
    (PER_CELL / density).cbrt().clamp(MIN_CELL * r_cut, r_cut)
}

/// Cells per axis, each at least `width` wide and no more than a few per
/// particle: in a dilute box wider cells find the same pairs, and the
/// grid's memory stays bounded by the particle count whatever the box.
fn dims(l: [f64; 3], width: f64, particles: usize) -> [usize; 3] {
    let mut n = [1; 3];
    for d in 0..3 {
        // (At most 2^20 per axis: the Morton key's bits.)
        n[d] = ((l[d] / width).floor().min((1 << 20) as f64) as usize).max(1);
    }
    let limit = (8 * particles).max(64);
    while n[0] * n[1] * n[2] > limit {
        let d = (0..3).max_by_key(|&d| n[d]).expect("three axes");
        n[d] = (n[d] / 2).max(1);
    }
    n
}

/// Distance from `v` to the band `[b w, (b + 1) w)` (zero inside).
#[inline(always)]
fn gap(v: f64, b: isize, w: f64) -> f64 {
    let lo = b as f64 * w;
    (lo - v).max(v - (lo + w)).max(0.0)
}

impl CellGrid {
    /// Bytes held by the grid.
    pub fn heap_bytes(&self) -> usize {
        4 * (self.start.capacity() + self.cell_of.capacity())
            + std::mem::size_of::<Slot>() * self.slots.capacity()
    }

    /// Sort the particles into cells for searches of radius `r_cut`.
    /// Positions must be in the primary box (as the drift leaves them).
    pub fn build(&mut self, pos: &[DVec3], domain: &LeesEdwardsBox, r_cut: f64) {
        let l = [domain.lx, domain.ly, domain.lz];
        self.cells = Lattice::new(l, search_width(l, r_cut, pos.len()), pos.len());
        self.order = Lattice::new(l, r_cut, pos.len());
        let cells = self.cells;
        let ncell = cells.n[0] * cells.n[1] * cells.n[2];
        self.start.clear();
        self.start.resize(ncell + 1, 0);
        self.cell_of.resize(pos.len(), 0);
        for (i, p) in pos.iter().enumerate() {
            let c = cells.index(cells.coords(*p, domain));
            self.cell_of[i] = c as u32;
            self.start[c + 1] += 1;
        }
        for c in 0..ncell {
            self.start[c + 1] += self.start[c];
        }
        self.slots.resize(pos.len(), Slot::default());
        // Counting sort, stable in particle index: deterministic.
        let mut cursor: Vec<u32> = self.start[..ncell].to_vec();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.slots[cursor[c as usize] as usize] = Slot {
                pos: pos[i].to_array(),
                index: i as u64,
            };
            cursor[c as usize] += 1;
        }
    }

    /// Particle indices ordered along a Morton (Z-order) curve over cells
    /// as wide as the last build's cutoff, ties by index: neighbours in space become
    /// neighbours in memory.
    pub fn spatial_order(&self, pos: &[DVec3], domain: &LeesEdwardsBox) -> Vec<usize> {
        fn spread(v: usize) -> u64 {
            // Bits of v at every third position.
            let mut x = v as u64 & 0x1f_ffff;
            x = (x | x << 32) & 0x1f00000000ffff;
            x = (x | x << 16) & 0x1f0000ff0000ff;
            x = (x | x << 8) & 0x100f00f00f00f00f;
            x = (x | x << 4) & 0x10c30c30c30c30c3;
            (x | x << 2) & 0x1249249249249249
        }
        let mut keyed: Vec<(u64, usize)> = pos
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let c = self.order.coords(*p, domain);
                (spread(c[0]) | spread(c[1]) << 1 | spread(c[2]) << 2, i)
            })
            .collect();
        keyed.sort_unstable();
        keyed.into_iter().map(|(_, i)| i).collect()
    }

    /// Call `f(j, dr)` for every periodic image of a particle `j` within
    /// `r_cut` of the point `p` (including, possibly, the particle at `p`
    /// itself), `dr = p - image`: the bits of
    /// [`LeesEdwardsBox::minimum_image`]`(p - pos_j)`. Where the box is
    /// more than `2 r_cut` wide in each direction that image is unique and
    /// each `j` comes at most once.
    #[inline]
    pub fn for_each_neighbour(
        &self,
        p: DVec3,
        domain: &LeesEdwardsBox,
        r_cut: f64,
        f: impl FnMut(usize, DVec3),
    ) {
        self.scan::<false>(p, 0, domain, r_cut, f);
    }

    /// The particle in slot `s` (slots are in cell order).
    #[inline]
    pub(crate) fn particle_at(&self, s: usize) -> usize {
        self.slots[s].index as usize
    }

    /// Half of [`Self::for_each_neighbour`] for the particle in slot `s`:
    /// every pair within `r_cut` comes from exactly one of its two
    /// particles, with the bits of that particle's minimum image. A
    /// particle takes the rows after its own (in `z`, then `y`, counted
    /// unwrapped: their offsets from the particle's row are whole numbers
    /// of cells in both directions, so seen from the partner they are
    /// before its own), and in its own row the images to the right and,
    /// in the row itself, the slots after its own. The box must be more
    /// than `2 r_cut` wide in each direction (each pair's image unique).
    #[inline]
    pub fn for_each_forward_neighbour(
        &self,
        s: usize,
        domain: &LeesEdwardsBox,
        r_cut: f64,
        f: impl FnMut(usize, DVec3),
    ) {
        let p = DVec3::from_array(self.slots[s].pos);
        self.scan::<true>(p, s, domain, r_cut, f);
    }

    /// The search around `p`, all of it or (`FORWARD`) the half of the
    /// particle in slot `own`.
    #[inline(always)]
    fn scan<const FORWARD: bool>(
        &self,
        p: DVec3,
        own: usize,
        domain: &LeesEdwardsBox,
        r_cut: f64,
        mut f: impl FnMut(usize, DVec3),
    ) {
        let [nx, ny, nz] = self.cells.n.map(|n| n as isize);
        // The row of the particle in slot `own` (unwrapped: in the box).
        let (own_z, own_y) = if FORWARD {
            let cell = self.cell_of[self.slots[own].index as usize] as isize;
            (cell / (nx * ny), (cell / nx) % ny)
        } else {
            (isize::MIN, isize::MIN)
        };
        let [wx, wy, wz] = self.cells.width;
        // Scan a hair wider than the cutoff: a position can sit an
        // ulp outside the band of its cell (the test below is exact).
        let r = r_cut * (1.0 + 1e-12) + 1e-12 * (wx + wy + wz);
        let (cut2, scan2) = (r_cut * r_cut, r * r);
        let yy = p.y + 0.5 * domain.ly;
        let span = |v: f64, w: f64| (floor((v - r) / w), floor((v + r) / w));
        let (z_lo, z_hi) = span(p.z, wz);
        let (y_lo, y_hi) = span(yy, wy);
        for c in z_lo..=z_hi {
            if FORWARD && c < own_z {
                continue;
            }
            let gz = gap(p.z, c, wz);
            let (cz, kz) = wrap(c, nz);
            let kz = kz as f64;
            for b in y_lo..=y_hi {
                if FORWARD && c == own_z && b < own_y {
                    continue;
                }
                let own_row = FORWARD && c == own_z && b == own_y;
                let gy = gap(yy, b, wy);
                let left = scan2 - gy * gy - gz * gz;
                if left < 0.0 {
                    continue;
                }
                let chord = left.sqrt();
                let (by, w) = wrap(b, ny);
                let w = w as f64;
                let xs = p.x - w * domain.offset;
                let (a_lo, a_hi) = (floor((xs - chord) / wx), floor((xs + chord) / wx));
                let row = ((cz * ny + by) * nx) as usize;
                // The image shift of the row in y and z; the point moved by
                // it for the first test (an ulp off the minimum image, which
                // the scan radius covers).
                let (shift_y, shift_z) = (w * domain.ly, domain.lz * kz);
                // Runs of columns with the same image in x: the first from
                // where the chord starts, the next ones from column 0.
                let (mut first, mut kx) = wrap(a_lo, nx);
                let mut left_cols = a_hi - a_lo + 1;
                while left_cols > 0 {
                    let last = (first + left_cols - 1).min(nx - 1);
                    let image_x = domain.lx * kx as f64;
                    let (px, py, pz) = (xs - image_x, p.y - shift_y, p.z - shift_z);
                    let mut run = self.start[row + first as usize] as usize
                        ..self.start[row + last as usize + 1] as usize;
                    if own_row {
                        // Its own row: the images to the right, and in the
                        // row itself the slots after its own.
                        if kx < 0 {
                            run.end = run.start;
                        } else if kx == 0 {
                            run.start = run.start.max(own + 1).min(run.end);
                        }
                    }
                    // In blocks: the slots within the scan radius are
                    // gathered without a branch (which one passes is
                    // unpredictable), then tested exactly.
                    for block in self.slots[run].chunks(BLOCK) {
                        let mut near = [0u8; BLOCK];
                        let mut count = 0;
                        for (k, slot) in block.iter().enumerate() {
                            let [qx, qy, qz] = slot.pos;
                            let (dx, dy, dz) = (px - qx, py - qy, pz - qz);
                            near[count] = k as u8;
                            count += (dx * dx + dy * dy + dz * dz < scan2) as usize;
                        }
                        for &k in &near[..count] {
                            let slot = &block[k as usize];
                            // The operations of the minimum image, in its order.
                            let mut dr = p - DVec3::from_array(slot.pos);
                            dr.y -= shift_y;
                            dr.x -= w * domain.offset;
                            dr.x -= image_x;
                            dr.z -= shift_z;
                            if dr.length_squared() < cut2 {
                                f(slot.index as usize, dr);
                            }
                        }
                    }
                    left_cols -= last - first + 1;
                    first = 0;
                    kx += 1;
                }
            }
        }
    }
}

/// Slots per block of the branch-free scan.
const BLOCK: usize = 64;

/// `floor(v)` as an integer, for `|v| < 2^53` (the library's `floor` is a
/// function call on the baseline x86-64 target).
#[inline(always)]
fn floor(v: f64) -> isize {
    let t = v as isize;
    t - ((t as f64) > v) as isize
}

/// Cell `c` of an unwrapped row of `n` as (the cell in the box, the image
/// index): `c = cell + n image`. Comparisons in the common case.
#[inline(always)]
fn wrap(c: isize, n: isize) -> (isize, isize) {
    if c >= 0 && c < n {
        (c, 0)
    } else if c < 0 && c >= -n {
        (c + n, -1)
    } else if c >= n && c < 2 * n {
        (c - n, 1)
    } else {
        (c.rem_euclid(n), c.div_euclid(n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// `count` points uniform in the box (`y` centred on 0).
    fn random_points(
        rng: &mut rand_xoshiro::Xoshiro256PlusPlus,
        count: usize,
        b: &LeesEdwardsBox,
    ) -> Vec<DVec3> {
        (0..count)
            .map(|_| {
                DVec3::new(
                    rng.random_range(0.0..b.lx),
                    rng.random_range(-b.ly / 2.0..b.ly / 2.0),
                    rng.random_range(0.0..b.lz),
                )
            })
            .collect()
    }

    /// Every particle within `r_cut` (Lees-Edwards minimum image) comes,
    /// exactly once and with the minimum image's bits, and no other, for
    /// all grid sizes including tiny ones.
    #[test]
    fn neighbours_are_all_close_pairs_exactly_once() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let mut finer = 0;
        for (lx, ly, lz) in [
            (10.0, 9.0, 8.0),
            (5.0, 5.0, 5.0),
            (7.0, 3.1, 12.0),
            (3.2, 3.3, 3.4),
        ] {
            for &offset in &[0.0, 1.3, 4.9, -2.2] {
                let mut b = LeesEdwardsBox::new(lx, ly, lz, 0.01);
                b.offset = offset % lx;
                // The last: a cutoff near half the box, dense (as long rods
                // are in units of their cutoff): search cells finer than it.
                let wide = 0.45 * lx.min(ly).min(lz);
                for (r_cut, count) in [(1.5, 300), (0.7, 300), (wide, 600)] {
                    let pos = random_points(&mut rng, count, &b);
                    let mut g = CellGrid::default();
                    g.build(&pos, &b, r_cut);
                    finer += g.cells.width.iter().all(|&w| w < 0.8 * r_cut) as usize;
                    for i in 0..pos.len() {
                        let mut seen = vec![0u32; pos.len()];
                        g.for_each_neighbour(pos[i], &b, r_cut, |j, dr| {
                            seen[j] += 1;
                            let (mi, _) = b.minimum_image(pos[i] - pos[j]);
                            assert_eq!(
                                dr.to_array().map(f64::to_bits),
                                mi.to_array().map(f64::to_bits)
                            );
                            assert!(dr.length() < r_cut);
                        });
                        for j in 0..pos.len() {
                            let (dr, _) = b.minimum_image(pos[i] - pos[j]);
                            let expected = (dr.length() < r_cut) as u32;
                            assert_eq!(
                                seen[j], expected,
                                "pair {i} {j} in box {lx} {ly} {lz}, offset {offset}"
                            );
                        }
                    }
                }
            }
        }
        assert!(finer >= 8, "finer search cells in {finer} cases only");
    }

    /// The forward half: every pair within the cutoff comes once, from one
    /// of its two particles, with that side's minimum image; fine and
    /// coarse cells, boxes just over twice the cutoff, sheared.
    #[test]
    fn forward_halves_find_every_close_pair_once() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
        for (lx, ly, lz) in [(10.0, 9.0, 8.0), (7.0, 3.2, 12.0), (3.2, 3.3, 3.4)] {
            for &offset in &[0.0, 1.3, -2.2] {
                let mut b = LeesEdwardsBox::new(lx, ly, lz, 0.01);
                b.offset = offset % lx;
                let wide = 0.49 * lx.min(ly).min(lz);
                for (r_cut, count) in [(1.5f64.min(wide), 300), (wide, 600)] {
                    let pos = random_points(&mut rng, count, &b);
                    let mut g = CellGrid::default();
                    g.build(&pos, &b, r_cut);
                    let mut seen = std::collections::BTreeMap::new();
                    for s in 0..pos.len() {
                        let i = g.particle_at(s);
                        g.for_each_forward_neighbour(s, &b, r_cut, |j, dr| {
                            assert_ne!(i, j, "a particle is not its own neighbour");
                            let (mi, _) = b.minimum_image(pos[i] - pos[j]);
                            assert_eq!(
                                dr.to_array().map(f64::to_bits),
                                mi.to_array().map(f64::to_bits)
                            );
                            *seen.entry((i.min(j), i.max(j))).or_insert(0) += 1;
                        });
                    }
                    for i in 0..count {
                        for j in i + 1..count {
                            let (dr, _) = b.minimum_image(pos[i] - pos[j]);
                            let expected = (dr.length() < r_cut) as u32;
                            let got = seen.get(&(i, j)).copied().unwrap_or(0);
                            assert_eq!(
                                got, expected,
                                "pair {i} {j} in box {lx} {ly} {lz}, offset {offset}, cutoff {r_cut}"
                            );
                        }
                    }
                }
            }
        }
    }

    /// A box narrower than twice the cutoff: every image within it comes.
    #[test]
    fn small_boxes_give_every_image_within_the_cutoff() {
        let b = LeesEdwardsBox::new(2.0, 10.0, 10.0, 0.0);
        let pos = vec![DVec3::new(0.5, 0.0, 5.0), DVec3::new(1.0, 0.0, 5.0)];
        let mut g = CellGrid::default();
        g.build(&pos, &b, 1.6);
        let mut found = Vec::new();
        g.for_each_neighbour(pos[0], &b, 1.6, |j, dr| found.push((j, dr.x)));
        found.sort_by(|a, b| a.partial_cmp(b).unwrap());
        // Itself at 0 only (its images are 2 away), the other at -0.5 and 1.5.
        assert_eq!(found, vec![(0, 0.0), (1, -0.5), (1, 1.5)]);
    }

    #[test]
    fn spatial_order_is_a_permutation_that_groups_cells() {
        let domain = LeesEdwardsBox::new(10.0, 10.0, 10.0, 0.0);
        let pos: Vec<DVec3> = (0..500)
            .map(|k| {
                let t = k as f64;
                DVec3::new(
                    (t * 0.618).fract() * 10.0,
                    (t * 0.414).fract() * 10.0 - 5.0,
                    (t * 0.732).fract() * 10.0,
                )
            })
            .collect();
        let mut grid = CellGrid::default();
        grid.build(&pos, &domain, 2.5);
        let order = grid.spatial_order(&pos, &domain);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..500).collect::<Vec<_>>());
        // Particles of one cell are consecutive.
        let cells: Vec<usize> = order
            .iter()
            .map(|&i| grid.order.index(grid.order.coords(pos[i], &domain)))
            .collect();
        let mut runs = 1;
        for w in cells.windows(2) {
            runs += (w[0] != w[1]) as usize;
        }
        assert_eq!(grid.order.n, [4, 4, 4]);
        assert_eq!(runs, 64, "one run per occupied cell");
    }
}
