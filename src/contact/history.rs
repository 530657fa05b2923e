//! Carry the tangential springs from an old pair list to a new one.
//!
//! Both lists are sorted by the pair key (particle identities), so the
//! transfer is one linear merge. Every pair in contact at a rebuild is in
//! the new list (its distance is below the list cutoff), so no history is lost.

use super::pair::Pair;

/// Copy `spring` and `flags` of pairs present in both lists. Returns the
/// number of touching pairs that were *not* found in the new list (always 0
/// for a correct neighbour search; reported for diagnostics).
pub fn transfer(old: &[Pair], new: &mut [Pair]) -> usize {
    debug_assert!(old.windows(2).all(|w| w[0].key < w[1].key));
    debug_assert!(new.windows(2).all(|w| w[0].key < w[1].key));
    let mut lost = 0;
    let mut k = 0;
    for p in old {
        while k < new.len() && new[k].key < p.key {
            k += 1;
        }
        if k < new.len() && new[k].key == p.key {
            new[k].spring = p.spring;
            new[k].flags = p.flags;
            new[k].prepaid = p.prepaid;
            new[k].force = p.force;
            new[k].arm_i = p.arm_i;
            new[k].arm_j = p.arm_j;
        } else if p.touching() {
            lost += 1;
        }
    }
    lost
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn springs_follow_their_keys() {
        let mut old = vec![
            Pair::new(0, 1, 0, 1),
            Pair::new(0, 3, 0, 3),
            Pair::new(2, 3, 2, 3),
        ];
        old[1].spring = DVec3::X;
        old[1].flags = 1;
        old[2].spring = DVec3::Y;
        old[2].flags = 1;
        // New list: indices changed (re-sorted), pair (0,1) gone, (1,2) new.
        let mut new = vec![
            Pair::new(5, 7, 0, 3),
            Pair::new(6, 9, 1, 2),
            Pair::new(8, 7, 2, 3),
        ];
        new.sort_by_key(|p| p.key);
        let lost = transfer(&old, &mut new);
        assert_eq!(lost, 0);
        let by_key = |a, b| {
            new.iter()
                .find(|p| p.key == super::super::pair::pair_key(a, b))
                .unwrap()
        };
        assert_eq!(by_key(0, 3).spring, DVec3::X);
        assert_eq!(by_key(2, 3).spring, DVec3::Y);
        assert_eq!(by_key(1, 2).spring, DVec3::ZERO);
    }

    #[test]
    fn a_lost_contact_is_reported() {
        let mut old = vec![Pair::new(0, 1, 0, 1)];
        old[0].flags = 1;
        let mut new = vec![Pair::new(0, 2, 0, 2)];
        assert_eq!(transfer(&old, &mut new), 1);
    }
}
