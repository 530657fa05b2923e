//! Verlet pair list with skin, built on the cell grid.
//!
//! A pair `(i, j)` is listed when the distance of their axis segments is
//! below `R_i + R_j + skin`. The list stays valid while no two surface
//! points can have approached by more than `skin`. Since the last build,
//! any point of rod `i` has moved relative to the mean flow by at most
//! `|u_i| + h_i |e_i - e_i^0|` (`u_i` the non-affine displacement, `h_i`
//! the half length, `e_i` the axis); the mean shear moves two rods whose
//! centres are within the list cutoff `r_list` apart by at most
//! `gamma_dot t r_list` (this covers the change of the Lees-Edwards offset,
//! since the offset is the mean flow across the boundary); the barostat's
//! affine rescaling by at most `max(|L/L^0 - 1|, |ln(L/L^0)|) r_list` per axis. The list is
//! rebuilt when `2 max_i(...) + (gamma_dot t + sum_axes max(|L/L^0 - 1|, |ln L/L^0|)) r_list >= skin`.

use super::history;
use super::pair::{Pair, PairDetail, PairList};
use crate::domain::LeesEdwardsBox;
use crate::geometry::closest_points;
use crate::neighbour::CellGrid;
use crate::particles::Particles;
use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Particles per parallel work item of the search.
const CHUNK: usize = 128;

/// Steps between rebuilds the adaptive skin aims at (rods up to `alpha = 3`).
pub const STEPS_PER_BUILD: f64 = 50.0;

/// Steps between rebuilds the adaptive skin aims at for rods of aspect
/// ratio `alpha`: [`STEPS_PER_BUILD`] up to `alpha = 3`, then
/// `STEPS_PER_BUILD (alpha / 3)^(3/4)` (73 at `alpha = 5`, 123 at 10). A
/// rebuild's cost per rod grows about as the rod length (2.6 times from
/// `alpha = 2` to 5, 6 times to 10), a step's much less, so rarer rebuilds
/// with a larger skin pay for long rods: measured (`rodflow bench --skin`,
/// 1 thread, 3000 rods of `alpha = 10`, `I = 0.01`) a fixed skin of
/// 0.35-0.5 d (100-140 steps per rebuild) costs 0.35 us per particle-step
/// against 0.41 for the 50-step skin (0.16 d). Up to `alpha = 3` the
/// target is as before (the paper's grid runs the same bits).
pub fn steps_per_build(alpha: f64) -> f64 {
    // (An aspect ratio recovered from the particles' sizes may be an ulp
    // off 3: within a part in 1e9 it is 3.)
    let longer = alpha / 3.0;
    if longer <= 1.0 + 1e-9 {
        STEPS_PER_BUILD
    } else {
        STEPS_PER_BUILD * longer.powf(0.75)
    }
}

/// The smallest adaptive skin, in units of d.
pub const MIN_ADAPTIVE_SKIN: f64 = 0.02;

/// The range of the adaptive skin for a configured skin `skin` (its top
/// for rods up to `alpha = 3`) and aspect ratio `alpha`: from
/// [`MIN_ADAPTIVE_SKIN`] to `skin max(1, alpha / 3)`. A rebuild's cost per
/// rod grows with the rod length (the candidates within a rod length of
/// it), a step's hardly does, so longer rods are better served by a larger
/// skin and rarer rebuilds: measured (`rodflow bench --skin`, 1 thread,
/// `I = 0.1`) the cheapest fixed skin is ~0.4 d at `alpha = 5`, 0.5-1 at
/// 8 and ~0.8 at 10, 1.4-1.9 times cheaper than 0.2 d; at `I = 0.01` the
/// skin stays below 0.2 d anyway. Up to `alpha = 3` the range is as before.
pub fn adaptive_skin_range(skin: f64, alpha: f64) -> (f64, f64) {
    (MIN_ADAPTIVE_SKIN.min(skin), skin * (alpha / 3.0).max(1.0))
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct NeighbourList {
    /// Candidate pairs in the order of their first particle's index (then
    /// the second's); each carries its tangential history.
    pub(crate) pairs: PairList,
    /// `adjacency[adjacency_start[p]..adjacency_start[p+1]]` lists the
    /// pairs of particle `p` as `2 * pair + role` (`role` 0: `p` is `i`).
    pub(crate) adjacency_start: Vec<u32>,
    pub(crate) adjacency: Vec<u32>,
    pub(crate) skin: f64,
    /// The range the skin adapts in (`None`: fixed), see [`Self::adapt_skin`].
    pub(crate) skin_range: Option<(f64, f64)>,
    /// Centre-to-centre cutoff of the search: `2 (R_max + h_max) + skin`.
    pub(crate) r_list: f64,
    /// Non-affine displacement of each particle since the last build.
    pub(crate) displacement: Vec<DVec3>,
    axis_ref: Vec<DVec3>,
    lengths_ref: [f64; 3],
    pub(crate) time_since_build: f64,
    pub(crate) builds: u64,
    /// Touching pairs missing from a new list (must stay 0).
    pub(crate) lost_contacts: u64,
    #[serde(skip)]
    grid: CellGrid,
    #[serde(skip)]
    scratch: PairList,
    #[serde(skip)]
    counts: Vec<u32>,
    /// The new pairs of each chunk of particles, found in one pass and
    /// then concatenated (capacity kept across builds).
    #[serde(skip)]
    chunk_pairs: Vec<Vec<Pair>>,
    #[serde(skip)]
    keys: history::KeyScratch,
}

/// Why the list could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NeighbourError {
    #[error(
        "box side {axis} = {length:.4} is not larger than twice the neighbour cutoff \
         {r_list:.4} (the longest contact distance, a rod's length, plus the skin): the \
         minimum image would not be unique; use more particles or a box closer to cubic"
    )]
    BoxTooSmall {
        axis: char,
        length: f64,
        r_list: f64,
    },
}

impl NeighbourList {
    /// The candidate pairs, each with its contact state and history.
    pub fn pairs(&self) -> &[Pair] {
        &self.pairs.state
    }

    /// What the last measured force evaluation found for each pair (same
    /// order as [`Self::pairs`]): its identity, force, arms and power.
    pub fn details(&self) -> &[PairDetail] {
        &self.pairs.detail
    }

    /// The current skin (adaptive unless fixed).
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// Centre-to-centre cutoff of the search.
    pub fn r_list(&self) -> f64 {
        self.r_list
    }

    /// Builds so far.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Touching pairs missing from a new list (must stay 0).
    pub fn lost_contacts(&self) -> u64 {
        self.lost_contacts
    }

    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            ..Default::default()
        }
    }

    /// Particle order along a space-filling curve over the cells of the
    /// last build (see [`CellGrid::spatial_order`]).
    pub fn spatial_order(&self, particles: &Particles, domain: &LeesEdwardsBox) -> Vec<usize> {
        self.grid.spatial_order(&particles.pos, domain)
    }

    /// Bytes held by the list, its history, the grid and scratch buffers.
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        (self.pairs.state.capacity()
            + self.scratch.state.capacity()
            + self.chunk_pairs.iter().map(Vec::capacity).sum::<usize>())
            * size_of::<Pair>()
            + (self.pairs.detail.capacity() + self.scratch.detail.capacity())
                * size_of::<PairDetail>()
            + 4 * (self.adjacency_start.capacity()
                + self.adjacency.capacity()
                + self.counts.capacity())
            + size_of::<DVec3>() * (self.displacement.capacity() + self.axis_ref.capacity())
            + self.grid.heap_bytes()
    }

    /// The displacements since the last build (to be advanced by the
    /// drift) and the axes at the last build, for `n` particles. Arrays of
    /// another length (a list not built for these particles) are reset, and
    /// the list marked for a rebuild.
    pub fn moves_mut(&mut self, n: usize) -> (&mut [DVec3], &[DVec3]) {
        if self.displacement.len() != n || self.axis_ref.len() != n {
            self.displacement = vec![DVec3::ZERO; n];
            self.axis_ref = vec![DVec3::Z; n];
            self.invalidate();
        }
        (&mut self.displacement, &self.axis_ref)
    }

    /// Mark the list as not matching the particles (e.g. after they were
    /// re-ordered and the rebuild failed): the next [`Self::needs_rebuild`]
    /// says so, and nothing may evaluate it before.
    pub fn invalidate(&mut self) {
        self.adjacency_start.clear();
    }

    /// Before a rebuild that the criterion asked for, `steps` after the
    /// last one: scale the skin by `sqrt(target / steps)` (at most a factor 2
    /// either way), within [`Self::skin_range`]. The skin a particle's
    /// motion uses up grows about linearly with time between rebuilds, so
    /// this steers towards a rebuild every `target` steps
    /// ([`steps_per_build`]; [`STEPS_PER_BUILD`] up to `alpha = 3`):
    /// measured (`rodflow bench --skin`, instruction counts) to be near
    /// the cheapest for rods and spheres at `I = 1e-3` to `0.1`, where a
    /// fixed skin of 0.2 d costs 2-7% more and rebuilds fast flows too
    /// often. Deterministic: the skin depends on the state only.
    ///
    /// `room` is the largest skin the box allows (its narrowest side is to
    /// stay wider than twice the list cutoff, see [`Self::room`]): the
    /// skin is kept below it, so that a packing that densifies lists with
    /// a smaller skin instead of failing.
    pub fn adapt_skin(&mut self, steps: f64, room: f64, target: f64) {
        let Some((lo, hi)) = self.skin_range else {
            return;
        };
        if !(steps >= 1.0) {
            return;
        }
        let factor = (target / steps).sqrt().clamp(0.5, 2.0);
        self.skin = (self.skin * factor).clamp(lo, hi.min(room).max(lo));
    }

    /// The largest skin for which the box's narrowest side stays wider than
    /// twice the list cutoff, with 5 % to spare.
    pub fn room(particles: &Particles, domain: &LeesEdwardsBox) -> f64 {
        let narrowest = domain.lx.min(domain.ly).min(domain.lz);
        0.95 * (0.5 * narrowest - particles.max_contact_distance())
    }

    /// Does any listed contact risk being missed at the current state?
    /// `max_move` is the largest `|u| + h |e - e_ref|` over the particles
    /// (the non-affine displacement and the turn of the axis ends since the
    /// last build, [`Self::moves_mut`]), which the drift pass measures.
    pub fn needs_rebuild(&self, max_move: f64, particles: usize, domain: &LeesEdwardsBox) -> bool {
        if self.adjacency_start.len() != particles + 1 {
            return true;
        }
        let l = domain.lengths().to_array();
        // Largest relative change of a distance under the affine rescaling.
        let strain: f64 = (0..3)
            .map(|d| {
                let s = l[d] / self.lengths_ref[d];
                (s - 1.0).abs().max(s.ln().abs())
            })
            .sum();
        let shear = domain.shear_rate.abs() * self.time_since_build;
        2.0 * max_move + (shear + strain) * self.r_list >= self.skin
    }

    /// Rebuild the pair list, carrying the tangential history over.
    pub fn build(
        &mut self,
        particles: &Particles,
        domain: &LeesEdwardsBox,
    ) -> Result<(), NeighbourError> {
        let n = particles.len();
        self.r_list = particles.max_contact_distance() + self.skin;
        for (axis, length) in [('x', domain.lx), ('y', domain.ly), ('z', domain.lz)] {
            if length <= 2.0 * self.r_list {
                return Err(NeighbourError::BoxTooSmall {
                    axis,
                    length,
                    r_list: self.r_list,
                });
            }
        }
        self.grid.build(&particles.pos, domain, self.r_list);

        // One pass: each chunk of the grid's slots collects the pairs its
        // particles find in their half of the search (each pair once, as
        // (lower identity, higher)), then the chunks are concatenated and
        // the pairs put in order of their first particle's index, then the
        // second's.
        let (grid, skin, r_list) = (&self.grid, self.skin, self.r_list);
        self.chunk_pairs.resize_with(n.div_ceil(CHUNK), Vec::new);
        self.chunk_pairs
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, out)| {
                out.clear();
                for s in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    for_each_partner(grid, particles, domain, skin, r_list, s, |i, j| {
                        out.push(Pair::new(i as u32, j as u32));
                    });
                }
                // A doubling of the buffer is given back (rarely: the
                // pair count per chunk hardly changes), so the buffers
                // hold about one list, not two.
                if out.capacity() > out.len() + out.len() / 4 + 64 {
                    out.shrink_to(out.len() + out.len() / 8 + 64);
                }
            });
        let mut new = std::mem::take(&mut self.scratch);
        new.clear();
        self.in_order(n, &mut new.state);
        let id = &particles.id;
        new.detail.extend(
            new.state
                .iter()
                .map(|p| PairDetail::new(id[p.i as usize], id[p.j as usize])),
        );
        // The list stays in particle-index order (spatially coherent after
        // the Morton re-sorting); the history is matched by `(i, j)`.
        self.lost_contacts += history::transfer(&self.pairs, &mut new, &mut self.keys) as u64;
        std::mem::swap(&mut self.pairs, &mut new);
        self.scratch = new;

        self.build_adjacency(n);
        self.displacement.clear();
        self.displacement.resize(n, DVec3::ZERO);
        self.axis_ref.clear();
        self.axis_ref.extend_from_slice(&particles.axis);
        self.lengths_ref = domain.lengths().to_array();
        self.time_since_build = 0.0;
        self.builds += 1;
        Ok(())
    }

    /// The chunks' pairs into `out` by first index, then second: a
    /// counting sort by the first, then each particle's few partners in
    /// order. (Identical pairs never come twice: the order is total, the
    /// same for any thread count.)
    fn in_order(&mut self, n: usize, out: &mut Vec<Pair>) {
        self.counts.clear();
        self.counts.resize(n + 1, 0);
        for p in self.chunk_pairs.iter().flatten() {
            self.counts[p.i as usize + 1] += 1;
        }
        for k in 0..n {
            self.counts[k + 1] += self.counts[k];
        }
        let total = self.counts[n] as usize;
        out.resize(total, Pair::new(0, 0));
        for p in self.chunk_pairs.iter().flatten() {
            let slot = &mut self.counts[p.i as usize];
            out[*slot as usize] = *p;
            *slot += 1;
        }
        // `counts[k]` is now where particle k's pairs end.
        let mut begin = 0;
        for k in 0..n {
            let end = self.counts[k] as usize;
            out[begin..end].sort_unstable_by_key(|p| p.j);
            begin = end;
        }
    }

    fn build_adjacency(&mut self, n: usize) {
        self.adjacency_start.clear();
        self.adjacency_start.resize(n + 1, 0);
        for p in &self.pairs.state {
            self.adjacency_start[p.i as usize + 1] += 1;
            self.adjacency_start[p.j as usize + 1] += 1;
        }
        for k in 0..n {
            self.adjacency_start[k + 1] += self.adjacency_start[k];
        }
        self.adjacency.resize(2 * self.pairs.len(), 0);
        self.counts.clear();
        self.counts.extend_from_slice(&self.adjacency_start[..n]);
        for (k, p) in self.pairs.state.iter().enumerate() {
            for (role, q) in [(0, p.i), (1, p.j)] {
                let slot = &mut self.counts[q as usize];
                self.adjacency[*slot as usize] = 2 * k as u32 + role;
                *slot += 1;
            }
        }
    }

    /// Whether the list can describe `n` particles of identities `id`
    /// (a decoded checkpoint's): indices in range, keys of those
    /// identities, an adjacency that indexes the pairs, finite records.
    pub fn check(&self, id: &[u32]) -> Result<(), String> {
        let n = id.len();
        if !(self.skin > 0.0 && self.skin.is_finite() && self.r_list.is_finite()) {
            return Err(format!(
                "neighbour skin {} / cutoff {}",
                self.skin, self.r_list
            ));
        }
        if let Some((lo, hi)) = self.skin_range {
            if !(lo > 0.0 && lo <= hi && hi.is_finite()) {
                return Err(format!("adaptive skin range [{lo}, {hi}]"));
            }
        }
        if self.pairs.detail.len() != self.pairs.len() {
            return Err("the pair list's two records differ in length".into());
        }
        for (k, (p, d)) in self.pairs.state.iter().zip(&self.pairs.detail).enumerate() {
            let (i, j) = (p.i as usize, p.j as usize);
            if i >= n || j >= n || i == j {
                return Err(format!("pair {k} joins particles {i} and {j} of {n}"));
            }
            if d.key != super::pair::pair_key(id[i], id[j]) {
                return Err(format!(
                    "pair {k}: its key is not that of particles {i} and {j}"
                ));
            }
            let finite = [p.spring, d.force, d.arm_i, d.arm_j]
                .iter()
                .all(|v| v.is_finite())
                && p.prepaid.is_finite();
            if !finite {
                return Err(format!("pair {k}: non-finite contact history"));
            }
        }
        if self.adjacency_start.is_empty() {
            return Ok(()); // invalidated: rebuilt before use
        }
        let entries = 2 * self.pairs.len();
        let monotone = self.adjacency_start.windows(2).all(|w| w[0] <= w[1]);
        if self.adjacency_start.len() != n + 1
            || !monotone
            || self.adjacency_start[0] != 0
            || self.adjacency_start[n] as usize != entries
            || self.adjacency.len() != entries
        {
            return Err("the adjacency of the pair list does not match its pairs".into());
        }
        for (q, w) in self.adjacency_start.windows(2).enumerate() {
            for &e in &self.adjacency[w[0] as usize..w[1] as usize] {
                let pair = self.pairs.state.get((e >> 1) as usize);
                let ok = pair.is_some_and(|p| (if e & 1 == 0 { p.i } else { p.j }) as usize == q);
                if !ok {
                    return Err(format!(
                        "adjacency entry {e} of particle {q} is not one of its pairs"
                    ));
                }
            }
        }
        if self.displacement.len() != n || self.axis_ref.len() != n {
            return Err("the list's per-particle arrays do not match the particle count".into());
        }
        if !self.displacement.iter().all(|u| u.is_finite()) || !self.time_since_build.is_finite() {
            return Err("non-finite displacements since the last rebuild".into());
        }
        Ok(())
    }
}

/// Call `f(i, j)` for each pair of the particle in grid slot `s` in its
/// half of the search ([`CellGrid::for_each_forward_neighbour`]) whose axis
/// segments are within `R_i + R_j + skin`, `i` the one of lower identity.
/// The pair is tested as from `i`: with `dr = x_i - x_j` (the negated
/// image of the other side is the same bits) and `i`'s segment first, so
/// that the list is the one a search from every particle finds.
#[inline]
fn for_each_partner(
    grid: &CellGrid,
    particles: &Particles,
    domain: &LeesEdwardsBox,
    skin: f64,
    r_list: f64,
    s: usize,
    mut f: impl FnMut(usize, usize),
) {
    let own = grid.particle_at(s);
    let id = &particles.id;
    grid.for_each_forward_neighbour(s, domain, r_list, |other, dr| {
        if other == own {
            return;
        }
        let (i, j, dr) = if id[own] < id[other] {
            (own, other, dr)
        } else {
            (other, own, -dr)
        };
        let (hi, hj) = (particles.half_length[i], particles.half_length[j]);
        let reach = particles.radius[i] + particles.radius[j] + skin;
        let centre = hi + hj + reach;
        if dr.length_squared() >= centre * centre {
            return;
        }
        let (ei, ej) = (particles.axis[i], particles.axis[j]);
        let sep = closest_points(dr, ei, hi, ej, hj).separation(dr, ei, ej);
        if sep.length_squared() < reach * reach {
            f(i, j);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_skin_adapts_towards_a_rebuild_every_50_steps_within_its_range() {
        let mut list = NeighbourList::new(0.2);
        list.adapt_skin(10.0, f64::INFINITY, STEPS_PER_BUILD);
        assert_eq!(list.skin, 0.2, "fixed without a range");
        list.skin_range = Some((0.02, 0.2));
        list.adapt_skin(200.0, f64::INFINITY, STEPS_PER_BUILD); // slow: shrink by sqrt(50/200) = 1/2
        assert_eq!(list.skin, 0.1);
        list.adapt_skin(12.5, f64::INFINITY, STEPS_PER_BUILD); // fast: grow by 2, capped at the top
        assert_eq!(list.skin, 0.2);
        list.adapt_skin(50.0, f64::INFINITY, STEPS_PER_BUILD);
        assert_eq!(list.skin, 0.2);
        for _ in 0..10 {
            list.adapt_skin(1e6, f64::INFINITY, STEPS_PER_BUILD); // at most a factor 2 per rebuild, floored
        }
        assert_eq!(list.skin, 0.02);
        list.adapt_skin(0.0, f64::INFINITY, STEPS_PER_BUILD); // a rebuild at the same step: no information
        assert_eq!(list.skin, 0.02);
    }

    #[test]
    fn long_rods_may_take_a_larger_skin_that_the_box_limits() {
        // Up to alpha = 3 the range is the configured skin's.
        assert_eq!(adaptive_skin_range(0.2, 1.0), (0.02, 0.2));
        assert_eq!(adaptive_skin_range(0.2, 3.0), (0.02, 0.2));
        assert_eq!(adaptive_skin_range(0.01, 2.0), (0.01, 0.01));
        let (_, hi) = adaptive_skin_range(0.2, 9.0);
        assert!((hi - 0.6).abs() < 1e-12, "{hi}");
        let mut list = NeighbourList::new(0.2);
        list.skin_range = Some((0.02, 0.6));
        list.adapt_skin(5.0, f64::INFINITY, STEPS_PER_BUILD);
        assert_eq!(list.skin, 0.4);
        // A box that leaves room for 0.3 d only.
        list.adapt_skin(5.0, 0.3, STEPS_PER_BUILD);
        assert_eq!(list.skin, 0.3);
        // No room at all: the smallest skin (the build then says why).
        list.adapt_skin(5.0, -1.0, STEPS_PER_BUILD);
        assert_eq!(list.skin, 0.02);
    }

    #[test]
    fn long_rods_aim_at_rarer_rebuilds() {
        assert_eq!(steps_per_build(1.0), STEPS_PER_BUILD);
        assert_eq!(steps_per_build(3.0), STEPS_PER_BUILD);
        assert_eq!(steps_per_build(3.0 * (1.0 + 1e-12)), STEPS_PER_BUILD);
        assert!((steps_per_build(10.0) - 123.4).abs() < 0.1);
        let mut list = NeighbourList::new(0.2);
        list.skin_range = Some((0.02, 0.6));
        // 50 steps since the last rebuild: right for alpha 2, too few for
        // alpha 10 (whose skin grows by sqrt(123 / 50)).
        list.adapt_skin(50.0, f64::INFINITY, steps_per_build(2.0));
        assert_eq!(list.skin, 0.2);
        list.adapt_skin(50.0, f64::INFINITY, steps_per_build(10.0));
        assert!((list.skin - 0.2 * (steps_per_build(10.0) / 50.0).sqrt()).abs() < 1e-12);
    }
}
