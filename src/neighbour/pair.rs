//! One candidate pair of the neighbour list, in two records: the state the
//! dynamics carries from step to step ([`Pair`]: indices, tangential
//! history, flags), which the force kernel reads and writes at every step,
//! and what the last measured evaluation found ([`PairDetail`]: identity,
//! force, lever arms, power), which only observers read. Kept apart, the
//! kernel streams 48 bytes per pair instead of 128 (see BENCHMARKS.md).

use glam::DVec3;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Pair state flags.
pub const TOUCHING: u8 = 1;
pub const SLIDING: u8 = 2;

/// The dynamic state of a pair, read and written by every force evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pair {
    /// Particle indices; `id[i] < id[j]`.
    pub i: u32,
    pub j: u32,
    /// Tangential spring on `i` (the contact history; the linear law's is
    /// a force, Hertz-Mindlin's a displacement); zero when apart.
    pub spring: DVec3,
    /// The law's scalar of the pair: the linear law's fraction of the next
    /// step's damping window already applied (see `contact::law`);
    /// Hertz-Mindlin's tangential stiffness at the last evaluation (see
    /// `contact::hertz`). Zero when apart.
    pub prepaid: f64,
    /// `TOUCHING | SLIDING` bits.
    pub flags: u8,
}

/// What the last measured force evaluation (`contact::Measure::Full`)
/// found for a pair, and the pair's identity. Written only on measured
/// steps: on the others the entries are left as they were, so read them
/// only after a measured step, and only for touching pairs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairDetail {
    /// `(id_i << 32) | id_j`: the identity of the contact, stable under
    /// re-sorting, rebuilds and periodic wrapping.
    pub key: u64,
    /// Total contact force on `i` from `j`.
    pub force: DVec3,
    /// Contact point relative to the centre of `i`.
    pub arm_i: DVec3,
    /// Contact point relative to the centre of the image of `j`.
    pub arm_j: DVec3,
    /// Power dissipated by the contact (collisional plus sliding), for the
    /// surface maps.
    pub power: f32,
}

impl Pair {
    pub fn new(i: u32, j: u32) -> Self {
        Self {
            i,
            j,
            ..Default::default()
        }
    }

    #[inline]
    pub fn touching(&self) -> bool {
        self.flags & TOUCHING != 0
    }

    #[inline]
    pub fn sliding(&self) -> bool {
        self.flags & SLIDING != 0
    }
}

impl PairDetail {
    pub fn new(id_i: u32, id_j: u32) -> Self {
        debug_assert!(id_i < id_j);
        Self {
            key: pair_key(id_i, id_j),
            ..Default::default()
        }
    }
}

#[inline]
pub fn pair_key(id_a: u32, id_b: u32) -> u64 {
    ((id_a.min(id_b) as u64) << 32) | id_a.max(id_b) as u64
}

/// The pairs of a neighbour list: `state[k]` and `detail[k]` are the two
/// records of pair `k`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PairList {
    pub state: Vec<Pair>,
    pub detail: Vec<PairDetail>,
}

impl PairList {
    pub fn len(&self) -> usize {
        self.state.len()
    }

    pub fn is_empty(&self) -> bool {
        self.state.is_empty()
    }

    pub fn clear(&mut self) {
        self.state.clear();
        self.detail.clear();
    }

    /// Both records of every touching pair, in list order.
    pub fn touching(&self) -> impl Iterator<Item = (&Pair, &PairDetail)> {
        self.state
            .iter()
            .zip(&self.detail)
            .filter(|(p, _)| p.touching())
    }
}

/// One pair as checkpoints store it: both records in one, in the field
/// order of checkpoint format 8 (the layout from before the split, so
/// that the files did not change).
#[derive(Serialize, Deserialize)]
struct Record {
    i: u32,
    j: u32,
    key: u64,
    spring: DVec3,
    force: DVec3,
    arm_i: DVec3,
    arm_j: DVec3,
    prepaid: f64,
    power: f32,
    flags: u8,
}

impl Serialize for PairList {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = s.serialize_seq(Some(self.len()))?;
        for (p, d) in self.state.iter().zip(&self.detail) {
            seq.serialize_element(&Record {
                i: p.i,
                j: p.j,
                key: d.key,
                spring: p.spring,
                force: d.force,
                arm_i: d.arm_i,
                arm_j: d.arm_j,
                prepaid: p.prepaid,
                power: d.power,
                flags: p.flags,
            })?;
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for PairList {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let records = Vec::<Record>::deserialize(d)?;
        let (state, detail) = records
            .iter()
            .map(|r| {
                let state = Pair {
                    i: r.i,
                    j: r.j,
                    spring: r.spring,
                    prepaid: r.prepaid,
                    flags: r.flags,
                };
                let detail = PairDetail {
                    key: r.key,
                    force: r.force,
                    arm_i: r.arm_i,
                    arm_j: r.arm_j,
                    power: r.power,
                };
                (state, detail)
            })
            .unzip();
        Ok(PairList { state, detail })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_state_record_is_48_bytes() {
        assert_eq!(std::mem::size_of::<Pair>(), 48);
    }

    #[test]
    fn a_list_round_trips_through_its_checkpoint_records() {
        let mut list = PairList::default();
        for k in 0..3u32 {
            let mut p = Pair::new(k, k + 1);
            p.spring = DVec3::new(k as f64, 0.5, -1.0);
            p.prepaid = 0.25 * k as f64;
            p.flags = TOUCHING | (k as u8 & SLIDING);
            let mut d = PairDetail::new(10 + k, 20 + k);
            d.force = DVec3::splat(k as f64 + 0.5);
            d.arm_i = DVec3::X;
            d.arm_j = -DVec3::Y;
            d.power = 1.5;
            list.state.push(p);
            list.detail.push(d);
        }
        let bytes = postcard::to_stdvec(&list).unwrap();
        let back: PairList = postcard::from_bytes(&bytes).unwrap();
        assert_eq!(back, list);
    }
}
