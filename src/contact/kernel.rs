//! The pair kernel: geometry and contact law of the listed pairs, four
//! pairs at a time in SIMD lanes (`crate::lanes`).
//!
//! The list is walked in batches of [`BATCH`] pairs, each in two phases:
//! 1. **geometry** of every pair, four per lane group: minimum image, the
//!    closest points of the axes (skipped when every grain is a sphere),
//!    the squared distance. Pairs apart get their record cleared; touching
//!    ones are appended, in list order, to a small structure-of-arrays
//!    buffer;
//! 2. **law** of the touching pairs, four per lane group: normal, lever
//!    arms, relative velocities, the contact law, forces and torques. Then
//!    lane by lane, in list order: the pair record, the contact sums and
//!    the hand-over of the forces to the caller.
//!
//! In systems larger than the caches ([`FETCH_AHEAD_FROM`]) the lines the
//! pairs will read are fetched ahead with prefetch hints: the pair records
//! [`RECORDS_AHEAD`] batches ahead, the next batch's partners' geometry,
//! and each touching pair's partner entries for the law and the caller's
//! force sums as soon as the geometry finds it touching.
//!
//! Branches of the scalar formulas are computed in every lane and selected,
//! with the same IEEE operations in the same order, so the kernel gives the
//! bits of the scalar formulas (`geometry::closest_points`,
//! `LeesEdwardsBox::minimum_image`, `ContactLaw::evaluate`), whatever the
//! instruction set. [`evaluate_pairs`] runs an AVX2 instance of the same
//! code where the processor has AVX2 (one 256-bit register per lane group),
//! and the baseline (SSE2) instance elsewhere: the results are the same.

use super::law::{ContactLanes, ContactLaw};
use super::sums::ContactSums;
use crate::domain::LeesEdwardsBox;
use crate::geometry::segment::{closest_points4, degenerate_normal};
use crate::lanes::{map, F4, M4, V4, W};
use crate::neighbour::pair::{Pair, PairDetail, SLIDING, TOUCHING};
use crate::particles::Particles;
use crate::particles::Predicted;
use glam::DVec3;

/// Pairs per batch of the two phases.
pub const BATCH: usize = 32;

/// How many batches ahead [`PairView::fetch_ahead`] fetches the pair
/// records (the partners' lines are fetched one batch ahead).
const RECORDS_AHEAD: usize = 3;

/// The particle arrays the pair loop reads.
pub struct PairView<'a> {
    pub pos: &'a [DVec3],
    pub vel: &'a [DVec3],
    pub omega: &'a [DVec3],
    pub axis: &'a [DVec3],
    pub radius: &'a [f64],
    pub half_length: &'a [f64],
    pub mass: &'a [f64],
    /// Every grain is a sphere (`h = 0`): the closest points are the centres.
    pub spheres: bool,
    /// What [`PairView::fetch_ahead`] fetches ahead, if it does.
    ahead: Option<Ahead>,
    /// The particle count, the length of every array (private: a view is
    /// made by [`PairView::of`], which checks it).
    n: usize,
}

/// Below this many particles the step's arrays (~500 bytes per particle
/// with the pair records) stay in the caches, and fetching ahead only adds
/// instructions; above it the hints pay (the measurements per host:
/// BENCHMARKS.md, "Measurements behind the kernel's choices").
pub const FETCH_AHEAD_FROM: usize = 8_192;

/// Addresses of arrays only ever prefetched (never read or written
/// through: the caller's force and torque arrays may be written meanwhile).
#[derive(Clone, Copy)]
struct Ahead {
    force: *const DVec3,
    torque: *const DVec3,
    predicted: *const Predicted,
}

// SAFETY: the pointers are never dereferenced, only handed to a prefetch
// hint, which reads nothing.
unsafe impl Send for Ahead {}
unsafe impl Sync for Ahead {}

/// A hint to bring the cache line of `p` into the first-level cache.
#[inline(always)]
fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch neither reads into the program nor faults, at any
    // address.
    #[allow(unused_unsafe)]
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>(p.cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// Lane indices checked to be below the particle count of a [`PairView`]
/// ([`PairView::checked`]): the view's gathers read through them without
/// a bounds check each.
#[derive(Clone, Copy)]
struct Checked([usize; W]);

/// Lane `k` of the gather of `a` at `c` (no bounds check).
///
/// # Safety
/// `a` has at least as many entries as the view `c` was checked against.
#[inline(always)]
unsafe fn gather_at<T: Copy>(a: &[T], c: Checked, k: usize) -> T {
    // SAFETY: `c.0[k] < n <= a.len()` (the caller's promise and `checked`).
    unsafe { *a.get_unchecked(c.0[k]) }
}

impl<'a> PairView<'a> {
    pub fn of(p: &'a Particles, spheres: bool) -> Self {
        let n = p.pos.len();
        assert!(
            [p.vel.len(), p.omega.len(), p.axis.len(), p.radius.len()]
                .into_iter()
                .chain([p.half_length.len(), p.mass.len()])
                .all(|len| len == n),
            "particle arrays of different lengths"
        );
        Self {
            pos: &p.pos,
            vel: &p.vel,
            omega: &p.omega,
            axis: &p.axis,
            radius: &p.radius,
            half_length: &p.half_length,
            mass: &p.mass,
            spheres,
            ahead: None,
            n,
        }
    }

    /// Fetch the partners' lines into the cache ahead of their use if `on`
    /// (where the particles outgrow the caches, [`FETCH_AHEAD_FROM`]): the
    /// geometry arrays of the next batch's partners, and, as soon as a
    /// pair is found touching, the entries of its `j` that the law phase
    /// reads (`predicted`, velocities, mass) and those the caller adds the
    /// forces and torques to (`force`, `torque`: one entry per particle).
    /// In large boxes the additions to a partner far away in memory wait for
    /// its lines (BENCHMARKS.md, "Measurements behind the kernel's
    /// choices"). Hints only: no value changes.
    pub fn fetch_ahead(
        mut self,
        on: bool,
        predicted: &[Predicted],
        force: &[DVec3],
        torque: &[DVec3],
    ) -> Self {
        assert!(
            predicted.len() >= self.n && force.len() >= self.n && torque.len() >= self.n,
            "fewer entries than particles"
        );
        if on {
            self.ahead = Some(Ahead {
                force: force.as_ptr(),
                torque: torque.as_ptr(),
                predicted: predicted.as_ptr(),
            });
        }
        self
    }

    /// [`Self::fetch_ahead`] for a touching pair's `j`.
    #[inline(always)]
    fn fetch_touching(&self, j: usize) {
        if let Some(a) = self.ahead {
            prefetch(a.force.wrapping_add(j));
            prefetch(a.torque.wrapping_add(j));
            prefetch(a.predicted.wrapping_add(j));
            prefetch(self.vel.as_ptr().wrapping_add(j));
            prefetch(self.omega.as_ptr().wrapping_add(j));
            prefetch(self.mass.as_ptr().wrapping_add(j));
        }
    }

    /// [`Self::fetch_ahead`] for the pair records of a batch still to come
    /// (their stream missed the caches when it was read to fetch the
    /// partners ahead; BENCHMARKS.md has the profile).
    #[inline(always)]
    fn fetch_records(&self, pairs: &[Pair]) {
        if self.ahead.is_some() {
            let bytes = std::mem::size_of_val(pairs);
            let start = pairs.as_ptr().cast::<u8>();
            for offset in (0..bytes).step_by(64) {
                prefetch(start.wrapping_add(offset));
            }
        }
    }

    /// [`Self::fetch_ahead`] for the partners of a batch still to come.
    #[inline(always)]
    fn fetch_listed(&self, pairs: &[Pair]) {
        if self.ahead.is_some() {
            for q in pairs {
                let j = q.j as usize;
                prefetch(self.pos.as_ptr().wrapping_add(j));
                prefetch(self.radius.as_ptr().wrapping_add(j));
                if !self.spheres {
                    prefetch(self.axis.as_ptr().wrapping_add(j));
                    prefetch(self.half_length.as_ptr().wrapping_add(j));
                }
            }
        }
    }

    /// `idx`, checked against the particle count (a pair of the list
    /// always passes: its indices are those of the particles it was built
    /// from).
    #[inline(always)]
    fn checked(&self, idx: [usize; W]) -> Checked {
        assert!(
            idx.iter().all(|&k| k < self.n),
            "a listed pair indexes past the particles"
        );
        Checked(idx)
    }
}

/// The gathers of a view's arrays at checked indices, one method per array.
macro_rules! gathers {
    ($($name:ident: $field:ident -> $lanes:ident;)*) => {
        impl PairView<'_> {
            $(
                #[inline(always)]
                fn $name(&self, c: Checked) -> $lanes {
                    // SAFETY: every array of the view has `n` entries (`of`),
                    // `c` was checked against `n`.
                    $lanes::from_fn(|k| unsafe { gather_at(self.$field, c, k) })
                }
            )*
        }
    };
}

gathers! {
    pos4: pos -> V4;
    vel4: vel -> V4;
    omega4: omega -> V4;
    axis4: axis -> V4;
    radius4: radius -> F4;
    half_length4: half_length -> F4;
    mass4: mass -> F4;
}

/// What a step measures beyond the forces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measure {
    /// Everything in [`ContactSums`] and the per-pair power (steps that an
    /// observer samples).
    Full,
    /// What the step itself needs: the diagonal of the virial (the
    /// barostat's pressure), the contact count and the largest overlap (the
    /// blow-up check).
    Minimal,
}

/// What one touching pair hands over to its particles: `force` and
/// `torque_i` to `i`, `-force` and `torque_j` to `j`.
#[derive(Clone, Copy, Debug)]
pub struct Handover {
    /// Position of the pair in the slice given to [`evaluate_pairs`].
    pub pair: usize,
    pub i: usize,
    pub j: usize,
    pub force: DVec3,
    pub torque_i: DVec3,
    pub torque_j: DVec3,
}

/// The touching pairs of one batch between the two phases, in list order.
struct Touching {
    len: usize,
    /// Position in the batch.
    at: [usize; BATCH],
    dr: [[f64; BATCH]; 3],
    sep: [[f64; BATCH]; 3],
    t: [f64; BATCH],
    ny: [f64; BATCH],
}

impl Touching {
    fn new() -> Self {
        Touching {
            len: 0,
            at: [0; BATCH],
            dr: [[0.0; BATCH]; 3],
            sep: [[0.0; BATCH]; 3],
            t: [0.0; BATCH],
            ny: [0.0; BATCH],
        }
    }

    #[inline(always)]
    fn load3(a: &[[f64; BATCH]; 3], g: usize) -> V4 {
        V4 {
            x: F4::from_fn(|k| a[0][g + k]),
            y: F4::from_fn(|k| a[1][g + k]),
            z: F4::from_fn(|k| a[2][g + k]),
        }
    }
}

/// Evaluate `pairs` in order (see the module documentation), calling
/// `add` with the [`Handover`] of every touching pair in list order.
/// `details` (the pairs' second records, same length) are written only
/// with [`Measure::Full`].
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn evaluate_pairs<L: ContactLaw>(
    law: &L,
    p: &PairView,
    predicted: &[Predicted],
    domain: &LeesEdwardsBox,
    dt: f64,
    measure: Measure,
    records: (&mut [Pair], &mut [PairDetail]),
    sums: &mut ContactSums,
    add: impl FnMut(Handover),
) {
    assert_eq!(
        records.0.len(),
        records.1.len(),
        "the two records of the pairs"
    );
    // The law phase gathers `predicted` without bounds checks.
    assert!(
        predicted.len() >= p.n,
        "predicted velocities of fewer particles"
    );
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2 (checked just above).
        unsafe {
            return evaluate_pairs_avx2(law, p, predicted, domain, dt, measure, records, sums, add);
        }
    }
    evaluate_pairs_lanes(law, p, predicted, domain, dt, measure, records, sums, add)
}

/// [`evaluate_pairs_lanes`] compiled for AVX2 (no FMA: the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn evaluate_pairs_avx2<L: ContactLaw>(
    law: &L,
    p: &PairView,
    predicted: &[Predicted],
    domain: &LeesEdwardsBox,
    dt: f64,
    measure: Measure,
    records: (&mut [Pair], &mut [PairDetail]),
    sums: &mut ContactSums,
    add: impl FnMut(Handover),
) {
    evaluate_pairs_lanes(law, p, predicted, domain, dt, measure, records, sums, add)
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn evaluate_pairs_lanes<L: ContactLaw>(
    law: &L,
    p: &PairView,
    predicted: &[Predicted],
    domain: &LeesEdwardsBox,
    dt: f64,
    measure: Measure,
    (pairs, details): (&mut [Pair], &mut [PairDetail]),
    sums: &mut ContactSums,
    mut add: impl FnMut(Handover),
) {
    macro_rules! walk {
        ($ahead:literal) => {
            walk::<L, $ahead>(
                law,
                p,
                predicted,
                domain,
                dt,
                measure,
                (pairs, details),
                sums,
                &mut add,
            )
        };
    }
    if p.ahead.is_some() {
        walk!(true)
    } else {
        walk!(false)
    }
}

/// The batches of [`evaluate_pairs_lanes`], with the prefetch hints of
/// [`PairView::fetch_ahead`] compiled in only if `AHEAD`: the instance for
/// systems that fit the caches is the kernel without them (with a run-time
/// test instead, the grown kernel lost the inlining of `array::map`, +5 %
/// of its instructions; see `lanes::map`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn walk<L: ContactLaw, const AHEAD: bool>(
    law: &L,
    p: &PairView,
    predicted: &[Predicted],
    domain: &LeesEdwardsBox,
    dt: f64,
    measure: Measure,
    (pairs, details): (&mut [Pair], &mut [PairDetail]),
    sums: &mut ContactSums,
    add: &mut impl FnMut(Handover),
) {
    let mut touching = Touching::new();
    // Where the largest overlap so far is, if in these pairs: its key is
    // read once at the end (a record line the minimal steps do not touch).
    let mut max_at = None;
    let len = pairs.len();
    for b in 0..len.div_ceil(BATCH) {
        let (from, to) = (b * BATCH, (b * BATCH + BATCH).min(len));
        if AHEAD {
            let ahead =
                |k: usize| &pairs[(to + k * BATCH).min(len)..(to + (k + 1) * BATCH).min(len)];
            p.fetch_records(ahead(RECORDS_AHEAD));
            p.fetch_listed(ahead(0));
        }
        let (batch, detail) = (&mut pairs[from..to], &mut details[from..to]);
        touching.len = 0;
        if measure == Measure::Full {
            let (xi2, weighted) = if p.spheres {
                geometry::<true, AHEAD, true>(p, domain, batch, &mut touching)
            } else {
                geometry::<false, AHEAD, true>(p, domain, batch, &mut touching)
            };
            sums.released_spring += xi2;
            sums.released_weighted += weighted;
            let records = (b * BATCH, batch, detail);
            let out = (&mut *sums, &mut max_at);
            law_phase::<L, true>(law, p, predicted, domain, dt, records, &touching, out, add);
        } else {
            if p.spheres {
                geometry::<true, AHEAD, false>(p, domain, batch, &mut touching);
            } else {
                geometry::<false, AHEAD, false>(p, domain, batch, &mut touching);
            }
            let records = (b * BATCH, batch, detail);
            let out = (&mut *sums, &mut max_at);
            law_phase::<L, false>(law, p, predicted, domain, dt, records, &touching, out, add);
        }
    }
    if let Some(at) = max_at {
        sums.max_overlap_key = details[at].key;
    }
}

/// Indices of lane group `g` (lanes past `len` repeat the first pair).
#[inline(always)]
fn group_indices(len: usize, g: usize, index: impl Fn(usize) -> usize) -> [usize; W] {
    let first = index(g);
    map(
        [0, 1, 2, 3],
        |k| if g + k < len { index(g + k) } else { first },
    )
}

/// Lanes `g..g + 4` of `a`, those past `len` repeating lane `g`. A function,
/// not a closure: a closure the compiler does not inline is compiled without
/// the AVX2 of the kernel that calls it (and called across a `vzeroupper`).
#[inline(always)]
fn pad(a: &[f64; BATCH], g: usize, len: usize) -> F4 {
    F4::from_fn(|k| a[if g + k < len { g + k } else { g }])
}

/// [`pad`] of three coordinate arrays.
#[inline(always)]
fn pad3(a: &[[f64; BATCH]; 3], g: usize, len: usize) -> V4 {
    if g + W <= len {
        Touching::load3(a, g)
    } else {
        V4 {
            x: pad(&a[0], g, len),
            y: pad(&a[1], g, len),
            z: pad(&a[2], g, len),
        }
    }
}

/// Phase 1: the geometry of every pair of the batch. A pair found apart
/// that was touching has its tangential spring discarded: with `FULL`
/// ([`Measure::Full`]) the sums of their `|xi|^2` and `prepaid |xi|^2` are
/// returned (the contact law turns one of them into energy; 0 otherwise:
/// the minimal steps' loop is the one without it, which carried no
/// floating-point sum from pair to pair).
#[inline(always)]
fn geometry<const SPHERES: bool, const AHEAD: bool, const FULL: bool>(
    p: &PairView,
    domain: &LeesEdwardsBox,
    batch: &mut [Pair],
    out: &mut Touching,
) -> (f64, f64) {
    let mut released = (0.0, 0.0);
    let len = batch.len();
    for g in (0..len).step_by(W) {
        let i = p.checked(group_indices(len, g, |k| batch[k].i as usize));
        let j = p.checked(group_indices(len, g, |k| batch[k].j as usize));
        let (dr, ny) = domain.minimum_image4(p.pos4(i) - p.pos4(j));
        let (ri, rj) = (p.radius4(i), p.radius4(j));
        let (sep, t) = if SPHERES {
            // s = t = 0 (to the sign of a zero): the centres.
            (dr, F4::splat(0.0))
        } else {
            let (ei, ej) = (p.axis4(i), p.axis4(j));
            let (hi, hj) = (p.half_length4(i), p.half_length4(j));
            let (s, t) = closest_points4(dr, ei, hi, ej, hj);
            (dr + s * ei - t * ej, t)
        };
        let reach = ri + rj;
        let apart = sep.length_squared().ge(reach * reach);
        for k in 0..W.min(len - g) {
            let pair = &mut batch[g + k];
            if apart.lane(k) {
                // Apart: clear the record once, then leave its cache line clean.
                if pair.flags != 0 || pair.prepaid != 0.0 {
                    if FULL {
                        let (xi2, weighted) = release(pair);
                        released.0 += xi2;
                        released.1 += weighted;
                    } else {
                        pair.flags = 0;
                        pair.prepaid = 0.0;
                        pair.spring = DVec3::ZERO;
                    }
                }
            } else {
                if AHEAD {
                    p.fetch_touching(j.0[k]);
                }
                let n = out.len;
                out.at[n] = g + k;
                for (a, v) in [(0, dr.x), (1, dr.y), (2, dr.z)] {
                    out.dr[a][n] = v.0[k];
                }
                for (a, v) in [(0, sep.x), (1, sep.y), (2, sep.z)] {
                    out.sep[a][n] = v.0[k];
                }
                out.t[n] = t.0[k];
                out.ny[n] = ny.0[k];
                out.len += 1;
            }
        }
    }
    released
}

/// Clear the record of a pair that was touching and is apart: its `|xi|^2`
/// and `prepaid |xi|^2` (the spring discarded: the linear law's energy is
/// `|xi|^2 / 2k_t`, Hertz-Mindlin's `k_t |s|^2 / 2`, its stiffness in
/// `prepaid`). Out of line and cold, so that the loop of full steps keeps
/// the rare branch a branch.
#[cold]
#[inline(never)]
fn release(pair: &mut Pair) -> (f64, f64) {
    let xi2 = pair.spring.length_squared();
    let weighted = pair.prepaid * xi2;
    pair.flags = 0;
    pair.prepaid = 0.0;
    pair.spring = DVec3::ZERO;
    (xi2, weighted)
}

/// Phase 2: the contact law of the touching pairs of the batch. `FULL`
/// ([`Measure::Full`]) also writes the pairs' detail records and sums the
/// whole virial and the powers; without it the compiler drops what only
/// those need (the law's powers and elastic energy; what that saves is in
/// BENCHMARKS.md).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn law_phase<L: ContactLaw, const FULL: bool>(
    law: &L,
    p: &PairView,
    predicted: &[Predicted],
    domain: &LeesEdwardsBox,
    dt: f64,
    (base, batch, detail): (usize, &mut [Pair], &mut [PairDetail]),
    tb: &Touching,
    (sums, max_at): (&mut ContactSums, &mut Option<usize>),
    add: &mut impl FnMut(Handover),
) {
    let len = tb.len;
    for g in (0..len).step_by(W) {
        let at = group_indices(len, g, |k| tb.at[k]);
        let i = p.checked(map(at, |a| batch[a].i as usize));
        let j = p.checked(map(at, |a| batch[a].j as usize));
        // Lanes past `len` repeat lane 0's pair: computed, never stored.
        let (dr, sep) = (pad3(&tb.dr, g, len), pad3(&tb.sep, g, len));
        let (t, ny) = (pad(&tb.t, g, len), pad(&tb.ny, g, len));
        let (ri, rj) = (p.radius4(i), p.radius4(j));
        let reach = ri + rj;
        let dist = sep.length_squared().sqrt();
        let degenerate = !dist.gt(1e-12 * reach);
        let normal = if degenerate.any() {
            degenerate_normals(p, i, j, degenerate, sep / dist)
        } else {
            sep / dist
        };
        let overlap = reach - dist;
        // Contact point, relative to the centre of i: p_j + (R_j - delta/2) n.
        let arm_i = if p.spheres {
            -dr + (rj - 0.5 * overlap) * normal
        } else {
            -dr + t * p.axis4(j) + (rj - 0.5 * overlap) * normal
        };
        let arm_j = arm_i + dr;
        // SAFETY: `predicted` has `n` entries (checked by `evaluate_pairs`),
        // `i` and `j` were checked against `n`.
        let pv = |c: Checked| V4::from_fn(|k| unsafe { gather_at(predicted, c, k) }.velocity);
        let pw = |c: Checked| V4::from_fn(|k| unsafe { gather_at(predicted, c, k) }.omega);
        let vi = pv(i) + pw(i).cross(arm_i);
        let vj = domain.image_velocity4(pv(j), ny) + pw(j).cross(arm_j);
        let step_vi = p.vel4(i) + p.omega4(i).cross(arm_i);
        let step_vj = domain.image_velocity4(p.vel4(j), ny) + p.omega4(j).cross(arm_j);
        let (mi, mj) = (p.mass4(i), p.mass4(j));
        let mut spring = V4::from_fn(|k| batch[at[k]].spring);
        let input = ContactLanes {
            overlap,
            normal,
            velocity: vi - vj,
            step_velocity: step_vi - step_vj,
            reduced_mass: mi * mj / (mi + mj),
            effective_radius: ri * rj / reach,
            new_contact: M4::from(map(at, |a| !batch[a].touching())),
            prepaid: F4::from_fn(|k| batch[at[k]].prepaid),
        };
        let out = law.evaluate4(&input, &mut spring, dt);
        let relative_overlap = overlap / (2.0 * ri.min(rj));
        let f = out.force;
        let torque_i = arm_i.cross(f);
        let torque_j = -arm_j.cross(f);
        let power = out.collisional_power + out.sliding_power;
        for k in 0..W.min(len - g) {
            let pair = &mut batch[at[k]];
            let force = f.lane(k);
            pair.spring = spring.lane(k);
            pair.prepaid = out.prepay_next.0[k];
            pair.flags = TOUCHING | if out.sliding.lane(k) { SLIDING } else { 0 };
            let l = dr.lane(k).to_array();
            if FULL {
                let d = &mut detail[at[k]];
                d.force = force;
                d.arm_i = arm_i.lane(k);
                d.arm_j = arm_j.lane(k);
                d.power = power.0[k] as f32;
                let f = force.to_array();
                for a in 0..3 {
                    for b in 0..3 {
                        sums.virial[a][b] += l[a] * f[b];
                    }
                }
                sums.collisional_power += out.collisional_power.0[k];
                sums.sliding_power += out.sliding_power.0[k];
                sums.elastic_energy += out.elastic_energy.0[k];
                sums.spring_power += out.spring_power.0[k];
                sums.sliding += out.sliding.lane(k) as u64;
            } else {
                let f = force.to_array();
                for a in 0..3 {
                    sums.virial[a][a] += l[a] * f[a];
                }
            }
            sums.contacts += 1;
            sums.overlap_sum += relative_overlap.0[k];
            if relative_overlap.0[k] > sums.max_overlap {
                sums.max_overlap = relative_overlap.0[k];
                *max_at = Some(base + at[k]);
            }
            add(Handover {
                pair: base + at[k],
                i: i.0[k],
                j: j.0[k],
                force,
                torque_i: torque_i.lane(k),
                torque_j: torque_j.lane(k),
            });
        }
    }
}

/// `normal` with the lanes of pairs whose axes intersect (distance ~0,
/// `degenerate`) replaced by [`degenerate_normal`]. Out of line and pure:
/// lanes written in place in the kernel made the compiler keep the normal
/// in memory.
#[cold]
#[inline(never)]
fn degenerate_normals(p: &PairView, i: Checked, j: Checked, degenerate: M4, normal: V4) -> V4 {
    V4::from_fn(|k| {
        if degenerate.lane(k) {
            degenerate_normal(p.axis[i.0[k]], p.axis[j.0[k]])
        } else {
            normal.lane(k)
        }
    })
}
