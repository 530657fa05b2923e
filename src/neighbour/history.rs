//! Carry the tangential springs from an old pair list to a new one.
//!
//! Both lists hold the current particle indices (a re-sorting of the
//! particles renumbers the old list's pairs, `Simulation::reorder`), and a
//! pair is oriented the same way in both (`i` has the smaller identity), so
//! a pair is the same contact in both lists exactly when its `(i, j)` is.
//! A new list is in `(i, j)` order (built particle by particle, partners by
//! index); the touching pairs of the old one are collected and sorted by
//! `(i, j)`, which costs one pass when the particles were not re-sorted
//! since the old list was built (the sort finds them in order), and the
//! two are merged in one pass. Every pair in contact at a rebuild is in the
//! new list (its distance is below the list cutoff), so no history is lost.

use super::pair::PairList;

/// `(i, j)` as one number, ordered as the pairs of a new list.
#[inline]
fn index_key(i: u32, j: u32) -> u64 {
    ((i as u64) << 32) | j as u64
}

/// Copy both records of the pairs present in both lists: the state
/// (`spring`, `flags`, `prepaid`; the same `(i, j)`) and the detail of the
/// last measured evaluation (the same key). Returns the number of
/// touching pairs that were *not* found in the new list (always 0 for a
/// correct neighbour search; reported for diagnostics).
pub fn transfer(old: &PairList, new: &mut PairList, keys: &mut KeyScratch) -> usize {
    debug_assert!(
        new.state
            .windows(2)
            .all(|w| index_key(w[0].i, w[0].j) < index_key(w[1].i, w[1].j)),
        "a new list is in (i, j) order"
    );
    // Only pairs with a history need a partner.
    keys.old.clear();
    keys.old.extend(
        old.state
            .iter()
            .enumerate()
            .filter(|(_, p)| p.flags != 0)
            .map(|(k, p)| (index_key(p.i, p.j), k as u32)),
    );
    keys.old.sort_unstable();
    let mut lost = 0;
    let mut k = 0;
    for &(key, at) in &keys.old {
        let new_key = |k: usize| index_key(new.state[k].i, new.state[k].j);
        while k < new.len() && new_key(k) < key {
            k += 1;
        }
        if k < new.len() && new_key(k) == key {
            let from = at as usize;
            debug_assert_eq!(old.detail[from].key, new.detail[k].key);
            new.state[k] = old.state[from];
            new.detail[k] = old.detail[from];
        } else {
            lost += 1;
        }
    }
    lost
}

/// Reusable `((i, j), position)` buffer of [`transfer`].
#[derive(Clone, Debug, Default)]
pub struct KeyScratch {
    old: Vec<(u64, u32)>,
}

#[cfg(test)]
mod tests {
    use super::super::pair::{pair_key, Pair, PairDetail};
    use super::*;
    use glam::DVec3;

    /// A list of pairs `(i, j, id_i, id_j)`.
    fn list(pairs: &[(u32, u32, u32, u32)]) -> PairList {
        PairList {
            state: pairs.iter().map(|&(i, j, _, _)| Pair::new(i, j)).collect(),
            detail: pairs
                .iter()
                .map(|&(_, _, a, b)| PairDetail::new(a, b))
                .collect(),
        }
    }

    #[test]
    fn springs_follow_their_keys() {
        let mut old = list(&[(0, 1, 0, 1), (0, 3, 0, 3), (2, 3, 2, 3)]);
        old.state[1].spring = DVec3::X;
        old.state[1].flags = 1;
        old.detail[1].force = DVec3::Z;
        old.state[2].spring = DVec3::Y;
        old.state[2].flags = 1;
        // The particles re-sorted (old index 0 is now 5, 1 is 6, 2 is 8,
        // 3 is 7, the old list renumbered), pair (0,1) gone, (1,2) new.
        let renumber = [5, 6, 8, 7];
        for p in &mut old.state {
            (p.i, p.j) = (renumber[p.i as usize], renumber[p.j as usize]);
        }
        let mut new = list(&[(5, 7, 0, 3), (6, 8, 1, 2), (8, 7, 2, 3)]);
        let lost = transfer(&old, &mut new, &mut KeyScratch::default());
        assert_eq!(lost, 0);
        let by_key = |a, b| {
            let k = new
                .detail
                .iter()
                .position(|d| d.key == pair_key(a, b))
                .unwrap();
            (new.state[k], new.detail[k])
        };
        assert_eq!(by_key(0, 3).0.spring, DVec3::X);
        assert_eq!(by_key(0, 3).1.force, DVec3::Z);
        assert_eq!(by_key(2, 3).0.spring, DVec3::Y);
        assert_eq!(by_key(1, 2).0.spring, DVec3::ZERO);
    }

    #[test]
    fn a_lost_contact_is_reported() {
        let mut old = list(&[(0, 1, 0, 1)]);
        old.state[0].flags = 1;
        let mut new = list(&[(0, 2, 0, 2)]);
        assert_eq!(transfer(&old, &mut new, &mut KeyScratch::default()), 1);
    }
}
