//! Wall-clock time spent in each stage of the step, part of every run's output.

use serde::{Deserialize, Serialize};
use std::time::Instant;

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StageTimers {
    pub integration: f64,
    pub box_control: f64,
    pub neighbours: f64,
    pub forces: f64,
    pub measurement: f64,
    /// Observers and writers of the run (time series, distributions,
    /// trajectory), timed by the runner.
    pub observers: f64,
}

impl StageTimers {
    pub fn total(&self) -> f64 {
        self.integration
            + self.box_control
            + self.neighbours
            + self.forces
            + self.measurement
            + self.observers
    }
}

/// Adds the time since the last `lap` to a counter.
pub struct Lap(Instant);

impl Lap {
    pub fn start() -> Self {
        Lap(Instant::now())
    }

    pub fn lap(&mut self, counter: &mut f64) {
        let now = Instant::now();
        *counter += (now - self.0).as_secs_f64();
        self.0 = now;
    }
}
