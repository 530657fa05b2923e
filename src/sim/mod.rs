//! The simulation state and the step pipeline.
//!
//! One [`Simulation`] owns all state; [`Simulation::step`] advances it by
//! `dt` through fixed stages:
//!
//! 1. **kick**: `v += F/m dt/2`, `L += T dt/2` (old forces), after the
//!    Lees-Edwards image offset has advanced by `gamma_dot L_y dt`;
//! 2. **drift**: `x += v dt`, exact free rotation of `q`, Lees-Edwards wrap
//!    with the offset of the new time;
//! 3. **box control**: barostat: rescale the controlled sides and positions
//!    by `exp(rate dt)` from the last measured pressure (`v_x` follows the
//!    mean flow);
//!
//!    (1 to 3, with the velocities the forces will need, are one pass over
//!    the particles: `integrate::first_half`.)
//! 4. **neighbours**: rebuild the pair list if the skin may be exhausted;
//! 5. **forces**: evaluate every pair (contact law, history, dissipation,
//!    virial) and gather forces and torques per particle;
//! 6. **kick**: second half kick with the new forces, and in the same pass
//!    the kinetic stress (needed by the barostat) of the step's stress
//!    tensor (`integrate::second_kick_measured`).
//!
//! Observers and writers (time series, summaries) run outside the step on
//! their own schedule and only read the state.

pub mod stress;
pub mod timers;

use crate::contact::forces::ForceScratch;
use crate::contact::{predict, ContactModel, ContactSums, Measure};
use crate::domain::{BoxControl, LeesEdwardsBox, Sides};
use crate::error::SimError;
use crate::integrate::{self, FirstHalf};
use crate::neighbour::NeighbourList;
use crate::particles::Particles;
use serde::{Deserialize, Serialize};
use stress::{cauchy, kinetic_tensor, Tensor};
use timers::{Lap, StageTimers};

/// Particles are re-sorted along a space-filling curve every this many
/// neighbour-list builds (results stay independent of the thread count;
/// the contact history follows the particle identities).
pub const SORT_EVERY_BUILDS: u64 = 10;

/// Default of [`Simulation::max_overlap`] (`run.max_overlap`).
pub const DEFAULT_MAX_OVERLAP: f64 = 0.1;

/// Default of [`Simulation::max_overlap_ratio`] (`run.max_overlap_ratio`):
/// the largest overlap of a step is 5-10 times the mean of its contacts in
/// every regime measured at alpha 1 to 8, mu_p 0 to 10 and I 0.1 to 1 (at
/// most 12.3; an exponential force tail over ~1e3 contacts, ~13 for 1e5),
/// and up to 20 at alpha 15 (3700 rods, I = 0.1: long rods loaded as
/// levers); a time step of t_c / 3 makes outliers of ~30 (and moves beyond
/// the skin a few steps later, which the displacement check stops).
pub const DEFAULT_MAX_OVERLAP_RATIO: f64 = 30.0;

/// An overlap of half the smaller diameter (the radius) is a blow-up
/// whatever the distribution: grains that deep into each other are no
/// longer a contact of the model.
pub const OVERLAP_CEILING: f64 = 0.5;

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Simulation {
    pub(crate) particles: Particles,
    pub(crate) domain: LeesEdwardsBox,
    pub(crate) box_control: BoxControl,
    pub(crate) neighbours: NeighbourList,
    pub(crate) law: ContactModel,
    pub(crate) dt: f64,
    pub(crate) step: u64,
    pub(crate) time: f64,
    /// Accumulated shear strain `integral gamma_dot dt`.
    pub(crate) strain: f64,
    /// Contact sums of the last force evaluation.
    pub(crate) contacts: ContactSums,
    /// `sum m v* v*` after the last step.
    pub(crate) kinetic: Tensor,
    /// Rotational kinetic energy after the last step.
    pub(crate) rotational_energy: f64,
    /// Energy the box control took out of the grains in the last step:
    /// `p dV`, `p` the pressure it acted on, `dV` the change of volume.
    pub(crate) box_work: f64,
    /// Blow-up limit on the overlap relative to the smaller diameter of
    /// the pair, checked after every force evaluation.
    pub(crate) max_overlap: f64,
    /// An overlap above `max_overlap` is a blow-up only if it is also more
    /// than this many times the mean overlap of the step's contacts (0: any
    /// overlap above `max_overlap` is); see [`Simulation::overlap_is_blow_up`].
    pub(crate) max_overlap_ratio: f64,
    /// Wall-clock seconds per stage: not part of the state (checkpoints of
    /// the same run are identical whatever the machine did).
    #[serde(skip)]
    pub(crate) timers: StageTimers,
    #[serde(skip)]
    scratch_pairs: ForceScratch,
    #[serde(skip)]
    scratch_kinetic: Vec<(Tensor, f64)>,
}

/// Read access to the state, one method per part.
macro_rules! getters {
    (refs { $($(#[$rd:meta])* $r:ident: $rt:ty;)* } values { $($(#[$vd:meta])* $v:ident / $f:ident: $vt:ty;)* }) => {
        impl Simulation {
            $($(#[$rd])* #[inline] pub fn $r(&self) -> &$rt { &self.$r })*
            $($(#[$vd])* #[inline] pub fn $v(&self) -> $vt { self.$f })*
        }
    };
}

getters! {
    refs {
    particles: Particles;
    /// The Lees-Edwards box (lengths, image offset, shear rate).
    domain: LeesEdwardsBox;
    /// What holds the box (barostat, imposed volume, nothing).
    box_control: BoxControl;
    /// The Verlet list with the pairs' tangential history.
    neighbours: NeighbourList;
    /// The contact law.
    law: ContactModel;
    /// Contact sums of the last force evaluation.
    contacts: ContactSums;
    /// `sum m v* v*` after the last step.
    kinetic: Tensor;
    /// Wall-clock seconds per stage (this process).
    timers: StageTimers;
    }
    values {
    /// The time step.
    dt / dt: f64;
    /// Steps taken (since the simulation was assembled).
    step_count / step: u64;
    time / time: f64;
    /// Accumulated shear strain.
    strain / strain: f64;
    /// Rotational kinetic energy after the last step.
    rotational_energy / rotational_energy: f64;
    /// Energy the box control took out of the grains in the last step
    /// (`p dV`).
    box_work / box_work: f64;
    /// The blow-up limit on overlaps (`run.max_overlap`).
    max_overlap / max_overlap: f64;
    /// How far above the mean overlap an overlap beyond `max_overlap` must
    /// lie to be a blow-up (`run.max_overlap_ratio`).
    max_overlap_ratio / max_overlap_ratio: f64;
    }
}

/// The rule of [`Simulation::overlap_is_blow_up`] for the largest overlap
/// `max` of a step whose contacts' mean overlap is `mean` (both relative to
/// the smaller diameter of the pair), the limit `limit` and the ratio
/// `ratio` (0: `limit` alone).
pub fn overlap_blows_up(max: f64, mean: f64, limit: f64, ratio: f64) -> bool {
    if max <= limit {
        return false;
    }
    if !(max < OVERLAP_CEILING) || ratio <= 0.0 {
        return true;
    }
    max > ratio * mean
}

impl Simulation {
    /// Assemble a simulation and evaluate the initial forces.
    pub fn new(
        particles: Particles,
        domain: LeesEdwardsBox,
        law: impl Into<ContactModel>,
        box_control: BoxControl,
        skin: f64,
        dt: f64,
    ) -> Result<Self, SimError> {
        let mut sim = Simulation {
            particles,
            domain,
            box_control,
            neighbours: NeighbourList::new(skin),
            law: law.into(),
            dt,
            step: 0,
            time: 0.0,
            strain: 0.0,
            contacts: ContactSums::default(),
            kinetic: [[0.0; 3]; 3],
            rotational_energy: 0.0,
            box_work: 0.0,
            max_overlap: DEFAULT_MAX_OVERLAP,
            max_overlap_ratio: DEFAULT_MAX_OVERLAP_RATIO,
            timers: StageTimers::default(),
            scratch_pairs: ForceScratch::default(),
            scratch_kinetic: Vec::new(),
        };
        sim.particles.update_derived();
        sim.neighbours.build(&sim.particles, &sim.domain)?;
        predict(&mut sim.particles, sim.dt, &mut sim.scratch_pairs);
        sim.contacts = sim.law.evaluate_forces(
            &mut sim.particles,
            &mut sim.neighbours,
            &sim.domain,
            sim.dt,
            Measure::Full,
            &mut sim.scratch_pairs,
        );
        sim.measure();
        Ok(sim)
    }

    /// Set `run.max_overlap_ratio` (0: `max_overlap` alone).
    pub fn set_max_overlap_ratio(&mut self, ratio: f64) {
        self.max_overlap_ratio = ratio;
    }

    /// Change the pressure the barostat holds (`shear.pressure`; no
    /// effect on other box controls).
    pub fn set_target_pressure(&mut self, p: f64) {
        self.box_control.set_target_pressure(p);
    }

    /// Rebuild the neighbour list now (a benchmark's stage; the step
    /// rebuilds it when the particles have moved far enough).
    pub fn rebuild_neighbours(&mut self) -> Result<(), SimError> {
        self.neighbours.build(&self.particles, &self.domain)?;
        Ok(())
    }

    /// Advance by one time step, measuring everything
    /// ([`Simulation::step_measured`] with [`Measure::Full`]).
    pub fn step(&mut self) -> Result<(), SimError> {
        self.step_measured(Measure::Full)
    }

    /// Advance by one time step. With [`Measure::Minimal`] the step sums
    /// only what it needs itself: the diagonal of the contact virial and of
    /// the kinetic tensor (the barostat's pressure), the contact count and
    /// the largest overlap; the other entries of [`Simulation::contacts`]
    /// and [`Simulation::kinetic`] are zero and
    /// [`Simulation::rotational_energy`] is left as it was. The motion is
    /// the same bits either way: only observers read what is skipped.
    pub fn step_measured(&mut self, measure: Measure) -> Result<(), SimError> {
        let dt = self.dt;
        let mut lap = Lap::start();
        // The offset moves first: particles crossing the sheared boundary
        // during the drift are wrapped with the offset of the new time.
        self.domain.advance_offset(dt);
        self.strain += self.domain.shear_rate * dt;
        // Kick, drift, the barostat's rescaling (from the last measured
        // pressure) and the velocities the forces need: one pass.
        let (rescale, box_pressure) = self.box_rescaling();
        let n = self.particles.len();
        let (displacement, axis_ref) = self.neighbours.moves_mut(n);
        let moved = integrate::first_half(
            &mut self.particles,
            FirstHalf {
                displacement,
                axis_ref,
                predicted: self.scratch_pairs.predicted_mut(n),
                rescale,
            },
            &self.domain,
            dt,
        );
        lap.lap(&mut self.timers.integration);
        self.box_work = 0.0;
        if let Some(scale) = rescale {
            let volume = self.domain.volume();
            self.domain.lx *= scale.x;
            self.domain.ly *= scale.y;
            self.domain.lz *= scale.z;
            self.domain.offset *= scale.x;
            self.box_work = box_pressure * (self.domain.volume() - volume);
        }
        if !(moved.step <= self.neighbours.skin) {
            return Err(self.displacement_error(moved.step, moved.who));
        }
        self.neighbours.time_since_build += dt;
        lap.lap(&mut self.timers.box_control);

        if self
            .neighbours
            .needs_rebuild(moved.since_build, n, &self.domain)
        {
            let steps = (self.neighbours.time_since_build / dt).round();
            let room = NeighbourList::room(&self.particles, &self.domain);
            let alpha = self.particles.max_contact_distance() / (2.0 * self.particles.max_radius());
            let target = crate::neighbour::verlet::steps_per_build(alpha);
            self.neighbours.adapt_skin(steps, room, target);
            self.neighbours.build(&self.particles, &self.domain)?;
            // Keep particles that are close in space close in memory.
            if self.neighbours.builds % SORT_EVERY_BUILDS == 0 {
                let order = self.neighbours.spatial_order(&self.particles, &self.domain);
                self.reorder(&order)?;
                self.scratch_pairs.permute_predicted(&order);
            }
        }
        lap.lap(&mut self.timers.neighbours);

        self.contacts = self.law.evaluate_forces(
            &mut self.particles,
            &mut self.neighbours,
            &self.domain,
            dt,
            measure,
            &mut self.scratch_pairs,
        );
        lap.lap(&mut self.timers.forces);
        // The second half kick and the kinetic stress in one pass.
        let full = measure == Measure::Full;
        let (kinetic, erot) = integrate::second_kick_measured(
            &mut self.particles,
            0.5 * dt,
            &self.domain,
            full,
            &mut self.scratch_kinetic,
        );
        self.kinetic = kinetic;
        if full {
            self.rotational_energy = erot;
        }
        lap.lap(&mut self.timers.integration);
        if self.overlap_is_blow_up() {
            return Err(self.overlap_error());
        }

        self.step += 1;
        self.time += dt;
        lap.lap(&mut self.timers.measurement);
        Ok(())
    }

    /// Reorder the particles (e.g. along a space-filling curve): the new
    /// particle `k` is the old `order[k]`. The pair list is rebuilt and the
    /// contact history follows the particle identities.
    pub fn reorder(&mut self, order: &[usize]) -> Result<(), SimError> {
        let mut new_index = vec![0u32; order.len()];
        for (k, &old) in order.iter().enumerate() {
            new_index[old] = k as u32;
        }
        self.particles.permute(order);
        for pair in &mut self.neighbours.pairs.state {
            pair.i = new_index[pair.i as usize];
            pair.j = new_index[pair.j as usize];
        }
        if let Err(e) = self.neighbours.build(&self.particles, &self.domain) {
            // The list still describes the old order: never use it again.
            self.neighbours.invalidate();
            return Err(e.into());
        }
        Ok(())
    }

    /// Split the force loop over the threads even for lists shorter than
    /// [`crate::contact::forces::MIN_CHUNKS_PER_THREAD`] chunks per thread
    /// (`0`: always; `None`: the default). Results are the same either way:
    /// for tests of exactly that, and for tuning.
    pub fn set_min_chunks_per_thread(&mut self, chunks: Option<usize>) {
        self.scratch_pairs.min_chunks_per_thread = chunks;
    }

    /// Fetch the pairs' data ahead into the cache from this many particles
    /// on ([`crate::contact::kernel::FETCH_AHEAD_FROM`] with `None`).
    /// Prefetch hints change no value: for tests of exactly that, and for
    /// tuning.
    pub fn set_fetch_ahead_from(&mut self, particles: Option<usize>) {
        self.scratch_pairs.fetch_ahead_from = particles;
    }

    /// Recompute the kinetic part of the stress after the state was edited.
    pub fn refresh_measurement(&mut self) {
        self.measure();
    }

    /// The kinetic stress and rotational energy of the current state (the
    /// step computes them in its second half kick).
    fn measure(&mut self) {
        let (k, erot) = kinetic_tensor(
            &self.particles,
            &self.domain,
            true,
            &mut self.scratch_kinetic,
        );
        self.kinetic = k;
        self.rotational_energy = erot;
    }

    /// The barostat's scale factors of the box sides for this step,
    /// `exp(rate dt)` from the last measured pressure (`None`: no change),
    /// and that pressure. The step applies them to the positions in its
    /// drift pass (`integrate::FirstHalf::rescale`) and then to the box.
    fn box_rescaling(&self) -> (Option<glam::DVec3>, f64) {
        let Some(sides) = self.box_control.sides() else {
            return (None, 0.0);
        };
        let p = match sides {
            Sides::Y => self.pressure_yy(),
            Sides::All => self.pressure(),
        };
        let rate = self.box_control.strain_rate(p, self.domain.ly, self.dt);
        if rate == 0.0 {
            return (None, p);
        }
        let s = (rate * self.dt).exp();
        let scale = match sides {
            Sides::Y => glam::DVec3::new(1.0, s, 1.0),
            Sides::All => glam::DVec3::splat(s),
        };
        (Some(scale), p)
    }

    /// Cauchy stress of the last step (contact part from the last force
    /// evaluation, kinetic part from the current velocities).
    pub fn stress(&self) -> Tensor {
        cauchy(&self.kinetic, &self.contacts.virial, self.domain.volume())
    }

    /// `p_yy = -sigma_yy`.
    pub fn pressure_yy(&self) -> f64 {
        self.stress()[1][1] * -1.0
    }

    /// `-tr(sigma) / 3`.
    pub fn pressure(&self) -> f64 {
        let s = self.stress();
        -(s[0][0] + s[1][1] + s[2][2]) / 3.0
    }

    /// Translational kinetic energy relative to the mean flow.
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * (self.kinetic[0][0] + self.kinetic[1][1] + self.kinetic[2][2])
    }

    /// Volume fraction.
    pub fn volume_fraction(&self) -> f64 {
        self.particles.total_volume() / self.domain.volume()
    }

    /// Total linear momentum (lab frame).
    pub fn momentum(&self) -> glam::DVec3 {
        self.particles
            .vel
            .iter()
            .zip(&self.particles.mass)
            .map(|(v, m)| *v * *m)
            .sum()
    }

    /// Collision time of a pair of particle `i` with its twin.
    fn collision_time_of(&self, i: usize) -> f64 {
        self.law.collision_time(0.5 * self.particles.mass[i])
    }

    fn displacement_error(&self, moved: f64, i: usize) -> SimError {
        let i = i.min(self.particles.len().saturating_sub(1));
        let id = self.particles.id[i];
        if !moved.is_finite() {
            let p = &self.particles;
            let what = if !p.vel[i].is_finite() {
                "velocity"
            } else if !p.ang_mom[i].is_finite() {
                "angular momentum"
            } else if !p.pos[i].is_finite() {
                "position"
            } else {
                "orientation"
            };
            return SimError::NonFinite {
                step: self.step + 1,
                particle: id,
                what,
                steps_per_collision: self.collision_time_of(i) / self.dt,
            };
        }
        SimError::Displacement {
            step: self.step + 1,
            particle: id,
            distance: moved,
            skin: self.neighbours.skin,
            speed: (moved / self.dt),
            steps_per_collision: self.collision_time_of(i) / self.dt,
        }
    }

    /// Whether the largest overlap of the last force evaluation is a
    /// blow-up: above `max_overlap` (relative to the smaller diameter of
    /// its pair) and either more than `max_overlap_ratio` times the mean
    /// overlap of the contacts (an outlier of the step's own distribution,
    /// which a time step too long for the stiffness makes), or deeper than
    /// [`OVERLAP_CEILING`], or not a number. The ordinary tail of the
    /// forces stays below: its scale is the load per contact, which grows
    /// with the rod length and the friction (alpha 8 has 5 times the mean
    /// overlap of alpha 2 at the same pressure), not the diameter.
    pub fn overlap_is_blow_up(&self) -> bool {
        let c = &self.contacts;
        overlap_blows_up(
            c.max_overlap,
            c.mean_overlap(),
            self.max_overlap,
            self.max_overlap_ratio,
        )
    }

    fn overlap_error(&self) -> SimError {
        let key = self.contacts.max_overlap_key;
        let (a, b) = ((key >> 32) as u32, key as u32);
        let i = self
            .particles
            .id
            .iter()
            .position(|&id| id == a)
            .unwrap_or(0);
        SimError::Overlap {
            step: self.step + 1,
            particles: (a, b),
            overlap: self.contacts.max_overlap,
            limit: self.max_overlap,
            mean: self.contacts.mean_overlap(),
            ratio: self.max_overlap_ratio,
            steps_per_collision: self.collision_time_of(i) / self.dt,
        }
    }

    /// Whether the state holds together (a decoded checkpoint's): the
    /// particles ([`Particles::check`]) inside a box they fit, a time step,
    /// a valid pair list. Says what is wrong.
    pub fn check_consistency(&self) -> Result<(), String> {
        let p = &self.particles;
        p.check()?;
        let d = &self.domain;
        let sides = [d.lx, d.ly, d.lz];
        if !sides.iter().all(|l| *l > 0.0 && l.is_finite())
            || !(d.offset.is_finite() && d.shear_rate.is_finite())
        {
            return Err(format!(
                "the box {} x {} x {} (offset {})",
                d.lx, d.ly, d.lz, d.offset
            ));
        }
        // Grains near the primary box (the wrap keeps them inside).
        let outside = p.pos.iter().position(|x| {
            !(x.x.abs() <= 2.0 * d.lx && x.y.abs() <= d.ly && x.z.abs() <= 2.0 * d.lz)
        });
        if let Some(k) = outside {
            return Err(format!("particle {k} at {} is outside the box", p.pos[k]));
        }
        let phi = self.volume_fraction();
        if !(phi > 1e-6 && phi < 1.0) {
            return Err(format!(
                "volume fraction {phi:.3e} (the box does not fit the grains)"
            ));
        }
        if !(self.dt > 0.0 && self.dt.is_finite())
            || !(self.max_overlap > 0.0)
            || !(self.max_overlap_ratio >= 0.0)
        {
            return Err(format!(
                "time step {} / overlap limit {} / overlap ratio {}",
                self.dt, self.max_overlap, self.max_overlap_ratio
            ));
        }
        self.neighbours.check(&p.id)
    }

    /// Check that positions, velocities and angular momenta are finite and
    /// that no overlap is a blow-up ([`Simulation::overlap_is_blow_up`]).
    pub fn check_health(&self) -> Result<(), SimError> {
        let p = &self.particles;
        for i in 0..p.len() {
            if !(p.pos[i].is_finite() && p.vel[i].is_finite() && p.ang_mom[i].is_finite()) {
                return Err(self.displacement_error(f64::INFINITY, i));
            }
        }
        if self.overlap_is_blow_up() {
            return Err(self.overlap_error());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_overlap_is_a_blow_up_when_it_stands_out_of_its_step() {
        // Below the limit: never, whatever the mean.
        assert!(!overlap_blows_up(
            0.09,
            1e-6,
            0.1,
            DEFAULT_MAX_OVERLAP_RATIO
        ));
        // Above the limit, inside the load's tail (12x the mean): goes on.
        assert!(!overlap_blows_up(
            0.2,
            0.2 / 12.0,
            0.1,
            DEFAULT_MAX_OVERLAP_RATIO
        ));
        // Above the limit and 40x the mean: an outlier.
        assert!(overlap_blows_up(0.2, 0.005, 0.1, DEFAULT_MAX_OVERLAP_RATIO));
        // Ratio 0: the limit alone.
        assert!(overlap_blows_up(0.2, 0.2 / 12.0, 0.1, 0.0));
        assert!(overlap_blows_up(2e-7, 1e-7, 1e-7, 0.0));
        // Half a diameter, or not a number: always.
        assert!(overlap_blows_up(
            OVERLAP_CEILING,
            0.25,
            0.1,
            DEFAULT_MAX_OVERLAP_RATIO
        ));
        assert!(overlap_blows_up(
            f64::NAN,
            0.01,
            0.1,
            DEFAULT_MAX_OVERLAP_RATIO
        ));
        assert!(!overlap_blows_up(0.0, 0.0, 0.1, DEFAULT_MAX_OVERLAP_RATIO));
    }
}
