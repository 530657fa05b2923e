//! The force kernel: every listed pair is evaluated once, and each touching
//! pair adds its force and torques to its two particles right after its
//! evaluation, in list order. On several threads the list is cut into one
//! range per thread; each particle's contributions from the range of its
//! first pair are added by that range's task, those from later ranges (for
//! the particles with pairs in two ranges: about a sixth at N = 1e4, two
//! threads) are kept in a scratch array and added afterwards, in list order
//! too. No atomics and no thread-dependent summation order, so results are
//! bit-identical for any number of threads.

use super::kernel::{evaluate_pairs, Handover, Measure, PairView, FETCH_AHEAD_FROM};
use super::law::ContactLaw;
use super::sums::ContactSums;
use crate::domain::LeesEdwardsBox;
use crate::neighbour::pair::{Pair, PairDetail};
use crate::neighbour::NeighbourList;
use crate::particles::{Particles, Predicted};
use glam::DVec3;
use rayon::prelude::*;

/// Pairs per parallel work item; also the unit of the deterministic reduction.
pub const PAIR_CHUNK: usize = 512;

/// What one evaluation is asked for.
#[derive(Clone, Copy, Debug)]
struct Eval {
    dt: f64,
    measure: Measure,
    /// Every grain is a sphere.
    spheres: bool,
    /// Fetch the partners' lines ahead (`PairView::fetch_ahead`).
    fetch_ahead: bool,
}

/// Whether every grain is a sphere, looked at again when the list was rebuilt.
#[derive(Clone, Debug, Default)]
struct SphereCheck {
    made_for: Option<(u64, usize)>,
    spheres: bool,
}

impl SphereCheck {
    fn all_spheres(&mut self, particles: &Particles, list: &NeighbourList) -> bool {
        let key = (list.builds, particles.len());
        if self.made_for != Some(key) {
            self.spheres = particles.half_length.iter().all(|&h| h == 0.0);
            self.made_for = Some(key);
        }
        self.spheres
    }
}

/// Reusable buffers of [`evaluate_forces`].
#[derive(Clone, Debug, Default)]
pub struct ForceScratch {
    partial: Vec<ContactSums>,
    predicted: Vec<Predicted>,
    ownership: Ownership,
    spheres: SphereCheck,
    /// Overrides [`MIN_CHUNKS_PER_THREAD`] (tests: 0 always splits).
    pub min_chunks_per_thread: Option<usize>,
    /// Overrides [`FETCH_AHEAD_FROM`] (tests: 0 always fetches ahead).
    pub fetch_ahead_from: Option<usize>,
}

impl ForceScratch {
    /// The velocities at the next evaluation, one per particle (written by
    /// [`predict`] or `integrate::first_half`).
    pub fn predicted_mut(&mut self, n: usize) -> &mut [Predicted] {
        self.predicted.resize(n, Predicted::default());
        &mut self.predicted
    }

    /// Follow a reordering of the particles (`Particles::permute`): the new
    /// entry `k` is the old `order[k]`.
    pub fn permute_predicted(&mut self, order: &[usize]) {
        if self.predicted.len() == order.len() {
            self.predicted = order.iter().map(|&k| self.predicted[k]).collect();
        }
    }
}

/// Ranges of the pair list per worker thread. More ranges balance the load
/// better but leave more particles with pairs in several ranges (to be
/// gathered): at N = 1e4, 19% of the particles for 2 ranges, 31% for 4,
/// 41% for 8; one range per thread was the fastest on two threads.
const RANGES_PER_THREAD: usize = 1;

/// Fewer chunks of [`PAIR_CHUNK`] pairs per thread than this are evaluated
/// on the calling thread alone (N = 1e3 rods, 9 chunks: two threads were
/// not faster than one).
pub const MIN_CHUNKS_PER_THREAD: usize = 8;

/// Which range of the pair list holds the first pairs of each particle,
/// and which particles have pairs in later ranges too.
#[derive(Clone, Debug, Default)]
struct Ownership {
    /// `(builds of the list, pairs, pairs per range, particles)` it was
    /// made for.
    made_for: Option<(u64, usize, usize, usize)>,
    /// The range of the particle's first pair ([`FIRST`] bits), with
    /// [`LATER`] set if it has pairs in later ranges; [`NO_PAIRS`].
    owner: Vec<u32>,
    /// Particles with pairs in several ranges, by increasing index, each
    /// with the range of its adjacency entries (`NeighbourList::adjacency`)
    /// that lie in later ranges than its first.
    boundary: Vec<(u32, std::ops::Range<u32>)>,
    /// What each touching pair handed over (force, torque on `i`, torque
    /// on `j`) if one of its particles has its first pair in an earlier
    /// range, written during the evaluation for the gather after it; other
    /// entries are stale.
    handed: Vec<[DVec3; 3]>,
}

const FIRST: u32 = u32::MAX >> 1;
const LATER: u32 = !FIRST;
const NO_PAIRS: u32 = FIRST;

impl Ownership {
    fn update(&mut self, list: &NeighbourList, n: usize, range_len: usize) {
        let key = (list.builds, list.pairs.len(), range_len, n);
        if self.made_for == Some(key) {
            return;
        }
        self.owner.clear();
        self.owner.resize(n, NO_PAIRS);
        for (k, pair) in list.pairs.state.iter().enumerate() {
            let r = (k / range_len) as u32;
            for q in [pair.i as usize, pair.j as usize] {
                let o = &mut self.owner[q];
                if *o == NO_PAIRS {
                    *o = r;
                } else if *o & FIRST != r {
                    *o |= LATER;
                }
            }
        }
        self.boundary.clear();
        let (owner, start, adj) = (&self.owner, &list.adjacency_start, &list.adjacency);
        self.boundary
            .extend((0..n).filter(|&k| owner[k] & LATER != 0).map(|k| {
                // The entries are in list order: those of pairs from
                // the range after the first one on.
                let later = ((owner[k] & FIRST) as usize + 1) * range_len;
                let entries = &adj[start[k] as usize..start[k + 1] as usize];
                let first_later = entries.partition_point(|&e| ((e >> 1) as usize) < later);
                (k as u32, start[k] + first_later as u32..start[k + 1])
            }));
        self.handed.resize(list.pairs.len(), [DVec3::ZERO; 3]);
        self.made_for = Some(key);
    }
}

/// An array written from several tasks at disjoint indices (the particle
/// arrays are cleared to zero before: adding to zero is setting).
#[derive(Clone, Copy)]
struct Disjoint<T>(*mut T);
// SAFETY: only used for accesses at indices that one task owns (see
// `scatter_parallel`).
unsafe impl<T> Send for Disjoint<T> {}
unsafe impl<T> Sync for Disjoint<T> {}

impl Disjoint<DVec3> {
    /// # Safety
    /// `k` is in bounds and no other task accesses entry `k` meanwhile.
    #[inline]
    unsafe fn add(&self, k: usize, v: DVec3) {
        *self.0.add(k) += v;
    }
}

impl<T> Disjoint<T> {
    /// # Safety
    /// `k` is in bounds and no other task accesses entry `k` meanwhile.
    #[inline]
    unsafe fn set(&self, k: usize, v: T) {
        *self.0.add(k) = v;
    }

    /// # Safety
    /// `k` is in bounds and no other task writes entry `k` meanwhile.
    #[inline]
    unsafe fn get(&self, k: usize) -> T
    where
        T: Copy,
    {
        *self.0.add(k)
    }
}

/// The velocities at the evaluation time, once per particle, from the
/// forces of the last evaluation, which are then cleared for the sums of
/// the next: `v(t + dt/2) + F(t) dt/2m` (and `w` from `L + T dt/2`)
/// removes the half-step lag of the velocity-dependent forces. The step
/// does this inside its drift pass (`integrate::first_half`).
pub fn predict(particles: &mut Particles, dt: f64, scratch: &mut ForceScratch) {
    let h = 0.5 * dt;
    let p = &mut *particles;
    (
        (
            scratch.predicted_mut(p.len()).par_iter_mut(),
            p.force.par_iter_mut(),
            p.torque.par_iter_mut(),
        ),
        (p.vel.par_iter(), p.ang_mom.par_iter(), p.axis.par_iter()),
        (
            p.inv_mass.par_iter(),
            p.inv_inertia_perp.par_iter(),
            p.inv_inertia_diff.par_iter(),
        ),
    )
        .into_par_iter()
        .with_min_len(crate::parallel::PARTICLES_PER_TASK)
        .for_each(|((out, f, t), (v, l, e), (inv_m, inv_perp, inv_diff))| {
            *out = Predicted::ahead(h, (*v, *f, *inv_m), (*l, *t, *e, *inv_perp, *inv_diff));
            *f = DVec3::ZERO;
            *t = DVec3::ZERO;
        });
}

/// Evaluate all pairs, write `force`/`torque` of every particle and return
/// the contact sums (the second half kick with these forces is
/// `integrate::second_kick_measured`). Before it, [`predict`] (or the
/// step's drift pass, `integrate::first_half`) has put the velocities at
/// the evaluation time into `scratch` and cleared the forces and torques.
///
/// With [`Measure::Minimal`] only what the step itself needs is summed
/// (the diagonal of the virial, the contact count, the largest overlap;
/// the other sums are zero) and the pairs' `power` is left as it was: the forces, torques
/// and contact histories are the same bits either way.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_forces<L: ContactLaw>(
    law: &L,
    particles: &mut Particles,
    list: &mut NeighbourList,
    domain: &LeesEdwardsBox,
    dt: f64,
    measure: Measure,
    scratch: &mut ForceScratch,
) -> ContactSums {
    let n = particles.len();
    // The parallel path writes through raw pointers, bounded by `n`: the
    // arrays must really have that length (checked here, not assumed).
    assert!(
        particles.force.len() == n && particles.torque.len() == n,
        "force/torque arrays do not match the particle count"
    );
    assert!(
        list.adjacency_start.len() == n + 1,
        "the neighbour list does not match the particles (rebuild it first)"
    );
    assert!(
        scratch.predicted.len() == n,
        "no predicted velocities for these particles (predict first)"
    );
    let nchunks = list.pairs.len().div_ceil(PAIR_CHUNK);
    let partial = &mut scratch.partial;
    partial.clear();
    partial.resize(nchunks, ContactSums::default());
    let eval = Eval {
        dt,
        measure,
        spheres: scratch.spheres.all_spheres(particles, list),
        fetch_ahead: n >= scratch.fetch_ahead_from.unwrap_or(FETCH_AHEAD_FROM),
    };
    let threads = rayon::current_num_threads();
    // Both paths give the same bits: small lists stay on one thread, where
    // splitting costs more than it saves.
    let min_chunks = scratch
        .min_chunks_per_thread
        .unwrap_or(MIN_CHUNKS_PER_THREAD);
    let sums = if threads == 1 || nchunks < min_chunks * threads {
        scatter_serial(
            law,
            particles,
            (&mut list.pairs.state, &mut list.pairs.detail),
            &scratch.predicted,
            domain,
            eval,
            partial,
        )
    } else {
        let per = nchunks.div_ceil(RANGES_PER_THREAD * threads).max(1);
        scratch
            .ownership
            .update(list, particles.len(), per * PAIR_CHUNK);
        scatter_parallel(
            law,
            particles,
            list,
            (&scratch.predicted, &mut scratch.ownership),
            domain,
            eval,
            (partial, per),
        )
    };
    sums
}

/// Several threads: the pair list is cut into ranges of `per` chunks,
/// evaluated as parallel tasks. Each particle gets the contributions of
/// the range of its first pair added by that range's task as the pairs
/// are evaluated (in list order, from zero, as on one thread); those of
/// later ranges (for particles with pairs in several ranges, a minority
/// after the spatial sorting) are kept in `Ownership::handed` and added
/// afterwards, in the order of the particle's adjacency list, which is
/// list order too: every particle's sums are those of the serial path,
/// bit for bit, for any number of threads and ranges.
#[allow(clippy::too_many_arguments)]
fn scatter_parallel<L: ContactLaw>(
    law: &L,
    particles: &mut Particles,
    list: &mut NeighbourList,
    (predicted, ownership): (&[Predicted], &mut Ownership),
    domain: &LeesEdwardsBox,
    eval: Eval,
    (partial, per): (&mut [ContactSums], usize),
) -> ContactSums {
    let (force, torque) = (
        Disjoint(particles.force.as_mut_ptr()),
        Disjoint(particles.torque.as_mut_ptr()),
    );
    let view = PairView::of(particles, eval.spheres).fetch_ahead(
        eval.fetch_ahead,
        predicted,
        &particles.force,
        &particles.torque,
    );
    let (owner, range_len) = (&ownership.owner, per * PAIR_CHUNK);
    assert_eq!(ownership.handed.len(), list.pairs.len());
    let handed = Disjoint(ownership.handed.as_mut_ptr());
    let pairs = &mut list.pairs;
    pairs
        .state
        .par_chunks_mut(range_len)
        .zip(pairs.detail.par_chunks_mut(range_len))
        .zip(partial.par_chunks_mut(per))
        .enumerate()
        .for_each(|(r, (records, sums))| {
            let (base, r) = (r * range_len, r as u32);
            evaluate_chunks(law, &view, predicted, domain, eval, (records, sums), |h| {
                let (oi, oj) = (owner[h.i] & FIRST, owner[h.j] & FIRST);
                // SAFETY: `owner` maps each particle to one value, so
                // `owner[k] & FIRST == r` holds for one range `r` and only
                // that range's task writes entry `k` (`k < n`, the length
                // of `owner`, `force` and `torque`); nothing else touches
                // these arrays during this loop.
                unsafe {
                    if oi == r {
                        force.add(h.i, h.force);
                        torque.add(h.i, h.torque_i);
                    }
                    if oj == r {
                        force.add(h.j, -h.force);
                        torque.add(h.j, h.torque_j);
                    }
                }
                // A particle of this pair had its first pair in an
                // earlier range: it has `LATER` set and gathers this one.
                if oi != r || oj != r {
                    // SAFETY: the pair at `base + h.pair` lies in this
                    // range alone (`< pairs`, the length of `handed`).
                    unsafe { handed.set(base + h.pair, [h.force, h.torque_i, h.torque_j]) };
                }
            });
        });
    let (state, adj) = (&list.pairs.state, &list.adjacency);
    let handed = &ownership.handed;
    ownership
        .boundary
        .par_iter()
        .with_min_len(64)
        .for_each(|(k, later)| {
            let k = *k as usize;
            // The pairs after the first range of `k`, in list order, added
            // to what that range summed.
            // SAFETY: the boundary list holds each particle once; nothing
            // else reads or writes its entries meanwhile.
            let (mut fs, mut ts) = unsafe { (force.get(k), torque.get(k)) };
            for &entry in &adj[later.start as usize..later.end as usize] {
                let at = (entry >> 1) as usize;
                if !state[at].touching() {
                    continue;
                }
                let [f, torque_i, torque_j] = handed[at];
                // `x + (-y)` is `x - y`: the bits of the serial path.
                if entry & 1 == 0 {
                    fs += f;
                    ts += torque_i;
                } else {
                    fs -= f;
                    ts += torque_j;
                }
            }
            // SAFETY: as above.
            unsafe {
                force.set(k, fs);
                torque.set(k, ts);
            }
        });
    sum_chunks(partial)
}

/// The chunk sums added in chunk order (the same order for any threads).
fn sum_chunks(partial: &[ContactSums]) -> ContactSums {
    let mut total = ContactSums::default();
    for s in partial {
        total.add(s);
    }
    total
}

/// One thread: each touching pair adds its force and torques to its two
/// particles as soon as it is evaluated. The pairs are visited in list
/// order, so every particle receives its contributions in the order of its
/// adjacency list, from zero: the same sums, bit for bit, as the gather of
/// the parallel path, without its second pass over the pairs.
fn scatter_serial<L: ContactLaw>(
    law: &L,
    particles: &mut Particles,
    records: (&mut [Pair], &mut [PairDetail]),
    predicted: &[Predicted],
    domain: &LeesEdwardsBox,
    eval: Eval,
    partial: &mut [ContactSums],
) -> ContactSums {
    // Out of the particles while the pairs read them (moves, no copies).
    let (mut force, mut torque) = (
        std::mem::take(&mut particles.force),
        std::mem::take(&mut particles.torque),
    );
    let view = PairView::of(particles, eval.spheres).fetch_ahead(
        eval.fetch_ahead,
        predicted,
        &force,
        &torque,
    );
    evaluate_chunks(
        law,
        &view,
        predicted,
        domain,
        eval,
        (records, partial),
        |h| {
            force[h.i] += h.force;
            torque[h.i] += h.torque_i;
            force[h.j] += -h.force;
            torque[h.j] += h.torque_j;
        },
    );
    particles.force = force;
    particles.torque = torque;
    sum_chunks(partial)
}

/// Evaluate the pairs (both records) chunk by chunk of [`PAIR_CHUNK`]
/// (the sums of chunk `c` into `sums[c]`) and hand every touching pair's
/// [`Handover`] to `add` in list order (its `pair` counted from the
/// start of `records`).
#[inline]
fn evaluate_chunks<L: ContactLaw>(
    law: &L,
    view: &PairView,
    predicted: &[Predicted],
    domain: &LeesEdwardsBox,
    eval: Eval,
    ((pairs, details), sums): ((&mut [Pair], &mut [PairDetail]), &mut [ContactSums]),
    mut add: impl FnMut(Handover),
) {
    let chunks = pairs
        .chunks_mut(PAIR_CHUNK)
        .zip(details.chunks_mut(PAIR_CHUNK));
    for (c, ((chunk, detail), s)) in chunks.zip(sums.iter_mut()).enumerate() {
        let mut local = ContactSums::default();
        let base = c * PAIR_CHUNK;
        evaluate_pairs(
            law,
            view,
            predicted,
            domain,
            eval.dt,
            eval.measure,
            (chunk, detail),
            &mut local,
            |h| {
                add(Handover {
                    pair: base + h.pair,
                    ..h
                })
            },
        );
        *s = local;
    }
}
