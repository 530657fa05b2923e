//! Carry the tangential springs from an old pair list to a new one.
//!
//! The lists are in particle-index order (for memory locality of the force
//! loop); the touching pairs of the old list and all pairs of the new one
//! are sorted by their key (particle identities) in scratch arrays and
//! merged in one pass. Every pair in contact at a rebuild is in the new list
//! (its distance is below the list cutoff), so no history is lost.

use super::pair::PairList;

/// Copy the state (`spring`, `flags`, `prepaid`) and the last measured
/// force and arms of pairs present in both lists. Returns the number of
/// touching pairs that were *not* found in the new list (always 0 for a
/// correct neighbour search; reported for diagnostics).
pub fn transfer(old: &PairList, new: &mut PairList, keys: &mut KeyScratch) -> usize {
    // Only pairs with a history need a partner; both sides sorted by key.
    keys.old.clear();
    keys.old.extend(
        old.state
            .iter()
            .zip(&old.detail)
            .enumerate()
            .filter(|(_, (p, _))| p.flags != 0)
            .map(|(k, (_, d))| (d.key, k as u32)),
    );
    keys.old.sort_unstable();
    keys.new.clear();
    keys.new.extend(
        new.detail
            .iter()
            .enumerate()
            .map(|(k, d)| (d.key, k as u32)),
    );
    keys.new.sort_unstable();
    let mut lost = 0;
    let mut k = 0;
    for &(key, at) in &keys.old {
        while k < keys.new.len() && keys.new[k].0 < key {
            k += 1;
        }
        if k < keys.new.len() && keys.new[k].0 == key {
            let (from, to) = (at as usize, keys.new[k].1 as usize);
            let (p, q) = (&old.state[from], &mut new.state[to]);
            q.spring = p.spring;
            q.flags = p.flags;
            q.prepaid = p.prepaid;
            let (p, q) = (&old.detail[from], &mut new.detail[to]);
            q.force = p.force;
            q.arm_i = p.arm_i;
            q.arm_j = p.arm_j;
        } else {
            lost += 1;
        }
    }
    lost
}

/// Reusable `(key, position)` buffers of [`transfer`].
#[derive(Clone, Debug, Default)]
pub struct KeyScratch {
    old: Vec<(u64, u32)>,
    new: Vec<(u64, u32)>,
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
        // New list: indices changed (re-sorted), pair (0,1) gone, (1,2) new.
        let mut new = list(&[(5, 7, 0, 3), (6, 9, 1, 2), (8, 7, 2, 3)]);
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
