//! The sums over the contacts of one force evaluation (virial, powers,
//! elastic energy, counts, overlaps): what the kernel accumulates per
//! chunk and the force evaluation adds in chunk order.

use serde::{Deserialize, Serialize};

/// Sums over the contacts of one force evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactSums {
    /// `sum l_a F_b` over contacts, `l = x_i - x_j` (minimum image), `F` on `i`.
    pub virial: [[f64; 3]; 3],
    /// `sum (k delta - F_n) v_n`: power of the normal damping.
    pub collisional_power: f64,
    /// Power removed by the Coulomb truncation.
    pub sliding_power: f64,
    pub elastic_energy: f64,
    /// `sum |xi|^2` of the tangential springs discarded at this evaluation
    /// because their contacts opened (full steps only, like the powers).
    /// [`crate::contact::ContactModel::released_energy`] turns it into the
    /// energy lost with them.
    pub released_spring: f64,
    /// `sum prepaid |xi|^2` of the same springs (Hertz-Mindlin: twice their
    /// energy, `prepaid` holding the stiffness).
    pub released_weighted: f64,
    /// `sum` of the laws' `spring_power` (Hertz-Mindlin's spring energy
    /// made or lost by its stiffness following the overlap; 0 with the
    /// linear law).
    pub spring_power: f64,
    pub contacts: u64,
    pub sliding: u64,
    /// Sum over the contacts of the overlap relative to the smaller
    /// diameter of the pair (its mean: [`ContactSums::mean_overlap`]).
    pub overlap_sum: f64,
    /// Largest overlap relative to the smaller diameter of the pair.
    pub max_overlap: f64,
    /// Key (`(id_i << 32) | id_j`) of the pair with the largest overlap.
    pub max_overlap_key: u64,
}

impl ContactSums {
    /// Mean overlap of the contacts relative to the smaller diameter of
    /// each pair (0 without contacts).
    pub fn mean_overlap(&self) -> f64 {
        if self.contacts == 0 {
            0.0
        } else {
            self.overlap_sum / self.contacts as f64
        }
    }

    pub(crate) fn add(&mut self, o: &ContactSums) {
        for a in 0..3 {
            for b in 0..3 {
                self.virial[a][b] += o.virial[a][b];
            }
        }
        self.collisional_power += o.collisional_power;
        self.sliding_power += o.sliding_power;
        self.elastic_energy += o.elastic_energy;
        self.released_spring += o.released_spring;
        self.released_weighted += o.released_weighted;
        self.spring_power += o.spring_power;
        self.contacts += o.contacts;
        self.sliding += o.sliding;
        self.overlap_sum += o.overlap_sum;
        // Strictly larger: the earliest chunk wins ties, whatever the threads.
        if o.max_overlap > self.max_overlap {
            self.max_overlap = o.max_overlap;
            self.max_overlap_key = o.max_overlap_key;
        }
    }
}
