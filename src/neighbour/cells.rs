//! Uniform cell grid over the box for the pair search.
//!
//! Cells are at least `r_cut` wide, so every partner within `r_cut` of a
//! particle lies in the three rows of cells around it in `y` and `z`. In `x`
//! the columns are chosen from the particle's own position shifted by the
//! Lees-Edwards offset of the row (`x_i - w offset`, `w` the image index of
//! the row), so rows across the sheared boundary are searched at the right
//! place: still at most three columns. Dimensions with fewer than three cells
//! are searched whole, so a candidate is never visited twice.

use crate::domain::LeesEdwardsBox;
use glam::DVec3;

#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    n: [usize; 3],
    width: [f64; 3],
    /// `start[c]..start[c+1]` indexes `items` for cell `c`.
    start: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
}

impl CellGrid {
    /// Bytes held by the grid.
    pub fn heap_bytes(&self) -> usize {
        4 * (self.start.capacity() + self.items.capacity() + self.cell_of.capacity())
    }

    /// Sort the particles into cells of width at least `r_cut`.
    pub fn build(&mut self, pos: &[DVec3], domain: &LeesEdwardsBox, r_cut: f64) {
        let l = [domain.lx, domain.ly, domain.lz];
        for d in 0..3 {
            // (At most 2^20 per axis: the Morton key's bits.)
            self.n[d] = ((l[d] / r_cut).floor().min((1 << 20) as f64) as usize).max(1);
        }
        // No more cells than a few per particle: in a dilute box wider
        // cells find the same pairs, and the grid's memory stays bounded
        // by the particle count whatever the box.
        let limit = (8 * pos.len()).max(64);
        while self.n[0] * self.n[1] * self.n[2] > limit {
            let d = (0..3).max_by_key(|&d| self.n[d]).expect("three axes");
            self.n[d] = (self.n[d] / 2).max(1);
        }
        for d in 0..3 {
            self.width[d] = l[d] / self.n[d] as f64;
        }
        let ncell = self.n[0] * self.n[1] * self.n[2];
        self.start.clear();
        self.start.resize(ncell + 1, 0);
        self.cell_of.resize(pos.len(), 0);
        for (i, p) in pos.iter().enumerate() {
            let c = self.index(self.coords(*p, domain));
            self.cell_of[i] = c as u32;
            self.start[c + 1] += 1;
        }
        for c in 0..ncell {
            self.start[c + 1] += self.start[c];
        }
        self.items.resize(pos.len(), 0);
        // Counting sort, stable in particle index: deterministic.
        let mut cursor: Vec<u32> = self.start[..ncell].to_vec();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.items[cursor[c as usize] as usize] = i as u32;
            cursor[c as usize] += 1;
        }
    }

    /// Particle indices ordered along a Morton (Z-order) curve over the
    /// cells of the last build, ties by index: neighbours in space become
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
                let c = self.coords(*p, domain);
                (spread(c[0]) | spread(c[1]) << 1 | spread(c[2]) << 2, i)
            })
            .collect();
        keyed.sort_unstable();
        keyed.into_iter().map(|(_, i)| i).collect()
    }

    #[inline]
    fn coords(&self, p: DVec3, domain: &LeesEdwardsBox) -> [usize; 3] {
        let y = p.y + 0.5 * domain.ly;
        let c =
            |v: f64, d: usize| ((v / self.width[d]).floor().max(0.0) as usize).min(self.n[d] - 1);
        [c(p.x, 0), c(y, 1), c(p.z, 2)]
    }

    #[inline]
    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }

    /// Call `f(j)` for every particle `j` that may lie within `r_cut` of the
    /// point `p` (including, possibly, the particle at `p` itself).
    #[inline]
    pub fn for_each_candidate(
        &self,
        p: DVec3,
        domain: &LeesEdwardsBox,
        r_cut: f64,
        mut f: impl FnMut(usize),
    ) {
        let [_, cy, cz] = self.coords(p, domain);
        let ny = self.n[1] as isize;
        let (rows, all_y): (&[isize], bool) = if self.n[1] >= 3 {
            (&[-1, 0, 1], false)
        } else {
            (&[0, 1][..self.n[1]], true)
        };
        for &dy in rows {
            let (row, w) = if all_y {
                (dy, 0.0)
            } else {
                let r = cy as isize + dy;
                if r < 0 {
                    (r + ny, -1.0)
                } else if r >= ny {
                    (r - ny, 1.0)
                } else {
                    (r, 0.0)
                }
            };
            // Columns: all of them when the rows are not resolved in y (the
            // image shift is then ambiguous) or when there are fewer than 3;
            // otherwise the (at most 3) columns within r_cut of the shifted x.
            let nx = self.n[0] as isize;
            let (lo, count) = if all_y || self.n[0] < 3 {
                (0, self.n[0])
            } else {
                let xs = p.x - w * domain.offset;
                let lo = ((xs - r_cut) / self.width[0]).floor() as isize;
                let hi = ((xs + r_cut) / self.width[0]).floor() as isize;
                (lo, (hi - lo + 1) as usize)
            };
            let zs: &[isize] = if self.n[2] >= 3 {
                &[-1, 0, 1]
            } else {
                &[0, 1][..self.n[2]]
            };
            for &dz in zs {
                let z = if self.n[2] >= 3 {
                    (cz as isize + dz).rem_euclid(self.n[2] as isize) as usize
                } else {
                    dz as usize
                };
                for k in 0..count {
                    let x = (lo + k as isize).rem_euclid(nx) as usize;
                    let c = self.index([x, row as usize, z]);
                    for &j in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                        f(j as usize);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Every particle within `r_cut` (Lees-Edwards minimum image) is a
    /// candidate, exactly once, for all grid sizes including tiny ones.
    #[test]
    fn candidates_cover_all_close_pairs_exactly_once() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        for (lx, ly, lz) in [
            (10.0, 9.0, 8.0),
            (5.0, 5.0, 5.0),
            (7.0, 3.1, 12.0),
            (3.2, 3.3, 3.4),
        ] {
            for &offset in &[0.0, 1.3, 4.9] {
                let mut b = LeesEdwardsBox::new(lx, ly, lz, 0.01);
                b.offset = offset % lx;
                let r_cut = 1.5;
                let pos: Vec<DVec3> = (0..300)
                    .map(|_| {
                        DVec3::new(
                            rng.random_range(0.0..lx),
                            rng.random_range(-ly / 2.0..ly / 2.0),
                            rng.random_range(0.0..lz),
                        )
                    })
                    .collect();
                let mut g = CellGrid::default();
                g.build(&pos, &b, r_cut);
                for i in 0..pos.len() {
                    let mut seen = vec![0u32; pos.len()];
                    g.for_each_candidate(pos[i], &b, r_cut, |j| seen[j] += 1);
                    for j in 0..pos.len() {
                        assert!(seen[j] <= 1, "visited twice");
                        let (dr, _) = b.minimum_image(pos[i] - pos[j]);
                        if dr.length() < r_cut {
                            assert_eq!(seen[j], 1, "missed pair {i} {j} in box {lx} {ly} {lz}");
                        }
                    }
                }
            }
        }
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
            .map(|&i| grid.index(grid.coords(pos[i], &domain)))
            .collect();
        let mut runs = 1;
        for w in cells.windows(2) {
            runs += (w[0] != w[1]) as usize;
        }
        assert_eq!(runs, 64, "one run per occupied cell");
    }
}
