//! The distribution observers of the shear phase, each on its own strain
//! schedule, and their output files.
//!
//! An observer is an accumulator that implements [`Observable`] and
//! [`Merge`] (`observable.rs`) in its own file (`orientation.rs`,
//! `velocity.rs`, `deformation.rs`, `surface.rs`) and has one line in
//! [`registry!`] below: how it is made
//! from the configuration (or not, when switched off), what it samples,
//! how two blocks merge and what file it writes. [`Observers`] holds the
//! list of those switched on; the runner calls it on every measured step
//! and at the end.
//!
//! Each observer accumulates into blocks of `output.block_strain`; at the
//! end of the run the blocks that start at or after the end of the
//! transient are summed, so the distributions cover the same steady window
//! as the means of `summary.json`. Off (`enabled = false`), an observer
//! is not in the list.
//!
//! Files (written at the end, atomically), described with their units and
//! normalisation in `observables.json`:
//! - `orientation_histograms.csv`: `angle_deg, p_theta, p_phi` (pdfs per radian);
//! - `velocity_distribution.csv`: `v_over_rms, p_x, p_y, p_z`;
//! - `velocity_autocorrelation.csv`: `strain_lag, C, C_x, C_y, C_z`;
//! - `local_deformation.csv`: `rate_over_gamma_dot, p_eps, p_omega`;
//! - `surface_map.csv`: one row per surface element (see `observe::surface`).

use super::deformation::RateHistograms;
use super::observable::{Merge, Observable};
use super::orientation::AngleHistograms;
use super::surface::SurfaceMap;
use super::velocity::{Autocorrelation, VelocityHistogram};
use crate::config::Config;
use crate::io::write_atomic;
use crate::sim::Simulation;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::path::Path;

/// An accumulator split in blocks of strain, on its own schedule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Blocked<T> {
    /// `(start strain, accumulator)`.
    pub blocks: Vec<(f64, T)>,
    pub every_strain: f64,
    /// Strain of the next sample.
    pub next: f64,
}

impl<T: Merge> Blocked<T> {
    fn new(first: T, every_strain: f64) -> Self {
        Self {
            blocks: vec![(0.0, first)],
            every_strain,
            next: 0.0,
        }
    }

    /// The accumulator to add a sample at `strain` to, if one is due.
    fn due(&mut self, strain: f64, block: f64) -> Option<&mut T> {
        if strain < self.next {
            return None;
        }
        self.next += self.every_strain
            * ((strain - self.next) / self.every_strain).floor().max(0.0)
            + self.every_strain;
        let start = (strain / block).floor() * block;
        let last = self.blocks.last().expect("one block").0;
        if start > last {
            let fresh = self.blocks.last_mut().unwrap().1.next_block();
            self.blocks.push((start, fresh));
        }
        Some(&mut self.blocks.last_mut().unwrap().1)
    }

    /// Sum of the blocks starting at or after `from` (the last block if
    /// none does), with the strain window and number of blocks.
    fn total(&self, from: f64) -> (T, f64, usize) {
        let eps = 1e-9 * self.every_strain;
        let mut chosen = self.blocks.iter().filter(|b| b.0 >= from - eps);
        let (start, mut sum, mut n) = match chosen.next() {
            Some(b) => (b.0, b.1.clone(), 1),
            None => {
                let b = self.blocks.last().expect("one block");
                (b.0, b.1.clone(), 1)
            }
        };
        for b in chosen {
            sum.merge_from(&b.1);
            n += 1;
        }
        (sum, start, n)
    }
}

/// The registry: one line per observable, `Variant(Type)`, in the order
/// they sample and write. Adding an observable is a type implementing
/// [`Observable`] and a line here.
macro_rules! registry {
    ($($variant:ident($ty:ty)),* $(,)?) => {
        /// One switched-on observer with its blocks.
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        pub enum Slot {
            $($variant(Blocked<$ty>),)*
        }

        impl Slot {
            /// The observers the configuration switches on, in registry order.
            fn all(config: &Config) -> Vec<Slot> {
                let mut list = Vec::new();
                $(
                    if let Some((first, every)) = <$ty as Observable>::from_config(config) {
                        list.push(Slot::$variant(Blocked::new(first, every)));
                    }
                )*
                list
            }

            fn observe(&mut self, sim: &Simulation, config: &Config, block: f64) {
                match self {
                    $(Slot::$variant(b) => {
                        if let Some(a) = b.due(sim.strain, block) {
                            a.sample(sim, config);
                        }
                    })*
                }
            }

            /// `(file, description)` after writing the file.
            fn write(
                &self,
                dir: &Path,
                from: f64,
                config: &Config,
                block: f64,
            ) -> std::io::Result<(&'static str, Value)> {
                match self {
                    $(Slot::$variant(b) => {
                        let (sum, start, n) = b.total(from);
                        let window = json!({"from_strain": start, "blocks": n, "block_strain": block});
                        Ok((<$ty as Observable>::FILE, sum.write(dir, config, window)?))
                    })*
                }
            }
        }
    };
}

registry!(
    Orientation(AngleHistograms),
    Velocity(VelocityHistogram),
    Autocorrelation(Autocorrelation),
    Deformation(RateHistograms),
    Surface(SurfaceMap),
);

/// The switched-on observers of a run (part of its checkpoints).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Observers {
    pub block_strain: f64,
    list: Vec<Slot>,
}

impl Observers {
    pub fn new(config: &Config) -> Self {
        Self {
            block_strain: config.output.block_strain,
            list: Slot::all(config),
        }
    }

    /// Sample whatever is due at the current strain (every measured shear step).
    pub fn observe(&mut self, sim: &Simulation, config: &Config) {
        for slot in &mut self.list {
            slot.observe(sim, config, self.block_strain);
        }
    }

    /// Write the distribution files over the blocks from strain `from` and
    /// return their description (also written as `observables.json`).
    pub fn write(&self, dir: &Path, from: f64, config: &Config) -> std::io::Result<Value> {
        let mut files = serde_json::Map::new();
        for slot in &self.list {
            let (file, description) = slot.write(dir, from, config, self.block_strain)?;
            files.insert(file.into(), description);
        }
        let description = Value::Object(files);
        let mut text = serde_json::to_string_pretty(&description).expect("json");
        text.push('\n');
        write_atomic(&dir.join("observables.json"), text.as_bytes())?;
        Ok(description)
    }
}
