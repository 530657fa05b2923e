//! One candidate pair of the neighbour list: identities, tangential history
//! and the results of the last force evaluation.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Pair state flags.
pub const TOUCHING: u8 = 1;
pub const SLIDING: u8 = 2;

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pair {
    /// Particle indices; `id[i] < id[j]`.
    pub i: u32,
    pub j: u32,
    /// `(id_i << 32) | id_j`: the identity of the contact, stable under
    /// re-sorting, rebuilds and periodic wrapping.
    pub key: u64,
    /// Tangential spring force on `i` (the contact history); zero when apart.
    pub spring: DVec3,
    /// Total contact force on `i` from `j` in the last evaluation.
    pub force: DVec3,
    /// Contact point relative to the centre of `i`.
    pub arm_i: DVec3,
    /// Contact point relative to the centre of the image of `j`.
    pub arm_j: DVec3,
    /// Fraction of the next step's damping window already applied (see
    /// `contact::law`).
    pub prepaid: f64,
    /// Power dissipated by the contact in the last evaluation (collisional
    /// plus sliding), for the surface maps; single precision keeps the
    /// record at 128 bytes.
    pub power: f32,
    /// `TOUCHING | SLIDING` bits.
    pub flags: u8,
}

impl Pair {
    pub fn new(i: u32, j: u32, id_i: u32, id_j: u32) -> Self {
        debug_assert!(id_i < id_j);
        Self {
            i,
            j,
            key: pair_key(id_i, id_j),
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

#[inline]
pub fn pair_key(id_a: u32, id_b: u32) -> u64 {
    ((id_a.min(id_b) as u64) << 32) | id_a.max(id_b) as u64
}
