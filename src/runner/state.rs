//! The state of a run between two steps: everything a checkpoint holds.
//!
//! A [`RunState`] is the simulation plus the run's own bookkeeping: the
//! phase (compression with its resumable [`Compressor`], shear, finished),
//! the output schedule, the time-series accumulator and rows, the
//! trajectory writer's file state and the step counter. Wall-clock data
//! are deliberately absent, so the checkpoints of one run are the same
//! bytes however often it was interrupted and on however many threads.

use crate::config::{Config, Derived};
use crate::io::gsd::GsdState;
use crate::observe::{Observers, Row, Sampler};
use crate::prepare::{Compression, Compressor};
use crate::sim::Simulation;
use serde::{Deserialize, Serialize};

impl crate::io::checkpoint::Consistent for RunState {
    /// The configuration valid, the simulation consistent and of the
    /// configured size, the time-series rows of the right width.
    fn check(&self) -> Result<(), String> {
        self.config.validate().map_err(|e| e.to_string())?;
        self.sim.check_consistency()?;
        if self.sim.particles.len() != self.config.particles.count {
            return Err(format!(
                "{} particles, the configuration says {}",
                self.sim.particles.len(),
                self.config.particles.count
            ));
        }
        let width = crate::observe::COLUMNS.len();
        if let Some(k) = self.rows.iter().position(|r| r.len() != width) {
            return Err(format!(
                "time-series row {k} has {} values, not {width}",
                self.rows[k].len()
            ));
        }
        Ok(())
    }
}

/// Where a run is. The shear's schedule and observers exist from the start
/// of shear on, so they are part of the phases that have them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Phase {
    Compressing(Compressor),
    Shearing(Shear),
    /// Finished; resumed with more strain it shears on with the same
    /// schedule grid and observers.
    Finished(Shear),
}

/// What the shear phase has beyond the simulation: its output schedule
/// and its distribution observers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Shear {
    pub schedule: Schedule,
    pub observers: Observers,
}

impl Phase {
    /// The shear's schedule and observers (`None` while compressing).
    pub fn shear(&self) -> Option<&Shear> {
        match self {
            Phase::Compressing(_) => None,
            Phase::Shearing(s) | Phase::Finished(s) => Some(s),
        }
    }

    /// [`Phase::shear`], mutable.
    pub fn shear_mut(&mut self) -> Option<&mut Shear> {
        match self {
            Phase::Compressing(_) => None,
            Phase::Shearing(s) | Phase::Finished(s) => Some(s),
        }
    }

    /// The phase after the shear ended: `Shearing` becomes `Finished`
    /// with its schedule and observers (the others stay as they are).
    pub fn finished(self) -> Phase {
        match self {
            Phase::Shearing(s) => Phase::Finished(s),
            other => other,
        }
    }

    pub fn is_finished(&self) -> bool {
        matches!(self, Phase::Finished(_))
    }
}

/// The intervals of the shear phase, in shear steps, that the operations'
/// triggers count (`runner::operations::Trigger`), and the last step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Schedule {
    /// Step from which the intervals are counted.
    pub start: u64,
    pub sample_steps: u64,
    /// Steps between measured steps (every row's step is one too).
    pub measure_steps: u64,
    pub trajectory_steps: u64,
    /// Last step of the run.
    pub end: u64,
}

impl Schedule {
    /// The schedule from the simulation's current step and strain to
    /// `run.strain`; past it, with `run.target_stderr`, to the next check
    /// ([`Schedule::extend`]).
    pub fn new(config: &Config, d: &Derived, sim: &Simulation) -> Self {
        let steps_per_strain = 1.0 / (d.shear_rate * d.dt);
        let left = ((config.run.strain - sim.strain) * steps_per_strain).ceil();
        let mut schedule = Schedule {
            start: sim.step,
            sample_steps: d.sample_steps,
            measure_steps: d.measure_steps,
            trajectory_steps: d.trajectory_steps,
            end: sim.step + left.max(0.0) as u64,
        };
        if config.run.target_stderr > 0.0 && sim.strain >= config.run.strain {
            schedule.extend(config, d, sim);
        }
        schedule
    }

    /// The schedule of a resumed run whose configuration changed: as
    /// [`Schedule::new`], with the rows, measured steps and frames kept on
    /// the grid of `old` (counted from its start), as if the run had had
    /// the new configuration all along.
    pub fn resumed(config: &Config, d: &Derived, sim: &Simulation, old: Schedule) -> Self {
        Schedule {
            start: old.start,
            ..Schedule::new(config, d, sim)
        }
    }

    /// Move the end of a run that stops on `run.target_stderr` one
    /// `output.block_strain` further (at most to `run.max_strain`), from
    /// the simulation's current step; false when there is no strain left.
    pub fn extend(&mut self, config: &Config, d: &Derived, sim: &Simulation) -> bool {
        let steps_per_strain = 1.0 / (d.shear_rate * d.dt);
        let to = (sim.strain + config.output.block_strain).min(config.run.max_strain);
        let more = ((to - sim.strain) * steps_per_strain).round();
        if config.run.target_stderr <= 0.0 || more < 1.0 {
            return false;
        }
        self.end = sim.step + more as u64;
        true
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunState {
    /// The configuration, [`Config::normalised`].
    pub config: Config,
    /// `config.derived()`, computed once (when the run starts and when a
    /// resume changes the configuration) and kept with the state, so a run
    /// resumed on another machine goes on with the values it had (its
    /// `dt` is the simulation's own).
    pub derived: Derived,
    pub phase: Phase,
    pub sim: Simulation,
    pub compression: Option<Compression>,
    pub sampler: Sampler,
    pub rows: Vec<Row>,
    pub trajectory: Option<GsdState>,
    /// Steps taken since the placement (compression and shear).
    pub steps: u64,
}

impl RunState {
    /// The shear's output schedule as it is now (`None` while compressing).
    pub fn schedule(&self) -> Option<Schedule> {
        self.phase.shear().map(|s| s.schedule)
    }
}
