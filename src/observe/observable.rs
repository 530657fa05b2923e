//! What a distribution observer of the shear phase is: the [`Observable`]
//! and [`Merge`] traits its type implements in its own file, and the CSV
//! writer the observers share. The list of observers is
//! `observers.rs`'s `registry!`.

use crate::config::Config;
use crate::io::write_atomic;
use crate::sim::Simulation;
use serde_json::Value;
use std::path::Path;

/// A distribution observable of the shear phase.
pub trait Observable: Merge {
    /// The file it writes (and its entry in `observables.json`).
    const FILE: &'static str;
    /// A fresh accumulator and the strain between two samples, or `None`
    /// when the configuration switches it off.
    fn from_config(config: &Config) -> Option<(Self, f64)>;
    /// Add one sample of the current state.
    fn sample(&mut self, sim: &Simulation, config: &Config);
    /// Write [`Self::FILE`] into `dir` and return its description for
    /// `observables.json`; `window` says which blocks were summed.
    fn write(&self, dir: &Path, config: &Config, window: Value) -> std::io::Result<Value>;
}

/// Sum of two accumulators of one kind.
pub trait Merge: Clone {
    fn merge_from(&mut self, other: &Self);
    /// An empty accumulator to start the next block with (it may take
    /// over state that must go on, like the autocorrelation's frames).
    fn next_block(&mut self) -> Self;
}

/// `Merge` for an accumulator with an inherent `merge(&mut self, &Self)`,
/// and `next_block` from the closure given.
macro_rules! mergeable {
    ($t:ty, $new:expr) => {
        impl $crate::observe::observable::Merge for $t {
            fn merge_from(&mut self, other: &Self) {
                self.merge(other)
            }
            fn next_block(&mut self) -> Self {
                let f: fn(&mut $t) -> $t = $new;
                f(self)
            }
        }
    };
}
pub(crate) use mergeable;

/// A CSV file of rows of numbers, written atomically.
pub(crate) fn write_csv<const K: usize>(
    path: &Path,
    header: &[&str],
    rows: &[[f64; K]],
) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).expect("in memory");
    for r in rows {
        w.write_record(r.iter().map(|v| v.to_string()))
            .expect("in memory");
    }
    write_atomic(path, &w.into_inner().expect("in memory"))
}
