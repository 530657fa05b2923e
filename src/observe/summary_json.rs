//! `summary.json` as types: what a finished run writes and what `rodflow
//! fit`, `plot`, `sweep` and the command line read back.
//!
//! The file is written through `serde_json::Value`, whose objects keep
//! their keys sorted, so the bytes do not depend on the order of the
//! fields here. Numbers that can be undefined (a mean over no rows, an
//! error without enough rows) are [`Num`]: `null` in the file, NaN in
//! memory. Every field has a default, so summaries written by older
//! versions (without the newer keys) still read.

use super::timeseries::Column;
use crate::sim::timers::StageTimers;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;
use std::path::Path;

/// A number that is `null` in JSON when it is not finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl Default for Num {
    fn default() -> Self {
        Num(f64::NAN)
    }
}

impl Num {
    pub fn get(self) -> f64 {
        self.0
    }

    /// `Some` when finite.
    pub fn finite(self) -> Option<f64> {
        self.0.is_finite().then_some(self.0)
    }
}

impl From<f64> for Num {
    fn from(x: f64) -> Self {
        Num(x)
    }
}

impl Serialize for Num {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0.is_finite() {
            s.serialize_f64(self.0)
        } else {
            s.serialize_none()
        }
    }
}

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(Num(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN)))
    }
}

/// The steady-state statistics of one time-series column.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ColumnSummary {
    pub mean: Num,
    /// The stated error (`observe::blocking::ar1_error`); null where the
    /// window is too short to measure it.
    pub stderr: Num,
    /// Effective number of independent rows, `var / stderr^2`.
    pub n_eff: Num,
    /// For comparison: block averaging (at least 16 blocks) and Sokal's
    /// windowed autocorrelation time, both low when the correlation time
    /// is a good part of the window.
    pub stderr_blocking: Num,
    pub stderr_autocorrelation: Num,
    /// Integrated autocorrelation time in rows that `stderr` implies (null
    /// when not measurable).
    pub tau_rows: Num,
}

/// A column whose two halves of the steady window disagree.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DriftRecord {
    pub column: String,
    pub first_half: Num,
    pub first_half_stderr: Num,
    pub second_half: Num,
    pub second_half_stderr: Num,
    pub sigmas: Num,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SteadyWindow {
    pub from_strain: Num,
    pub to_strain: Num,
    pub rows: usize,
    pub method: String,
    pub cut_at_half_the_run: bool,
    pub drift: Vec<DriftRecord>,
    /// Columns whose drift the window cannot judge: their correlation time
    /// is not measurable there (their error bars are null too).
    pub drift_not_judged: Vec<String>,
}

/// `sigma_xy gamma_dot V` against where its energy goes, over the window
/// (means of the time-series columns).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PowerBalance {
    pub shear_power: Num,
    /// `P_coll + P_slide + P_open`: what the grains dissipate.
    pub dissipation: Num,
    /// `P_coll`, `P_slide`, `P_open` (springs discarded by opening
    /// contacts) and `P_box` (work on the box control).
    pub collisional: Num,
    pub sliding: Num,
    pub opening: Num,
    pub box_control: Num,
    /// `1 - (dissipation + P_box + dE/dt) / shear_power` (see
    /// `observe::summary::power_balance`).
    pub residual: Num,
    pub residual_stderr: Num,
}

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Stopped {
    /// It ran to `run.strain`.
    Strain { strain: f64 },
    /// mu's error bar reached `run.target_stderr`.
    TargetStderr(PrecisionRecord),
    /// It did not, by `run.max_strain`.
    MaxStrain(PrecisionRecord),
}

/// The state of the target quantity's error bar when a run with
/// `run.target_stderr` stopped (the names of the first versions, which
/// targeted mu only, are read too).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PrecisionRecord {
    /// `run.target_quantity`.
    pub quantity: String,
    pub target_stderr: f64,
    #[serde(alias = "mu_stderr")]
    pub stderr: Num,
    #[serde(alias = "mu_drifts")]
    pub drifts: bool,
    #[serde(alias = "mu_error_judged")]
    pub error_judged: bool,
    /// Rods: `S`, `theta` where they still drift or cannot be judged.
    pub unsettled: Vec<String>,
    pub window_cut_at_limit: bool,
    pub min_strain: f64,
    pub max_strain: f64,
}

/// What the last session of the run did, and how long it took.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Session {
    pub started_at_shear_step: u64,
    pub started_at_total_step: u64,
    pub shear_steps: u64,
    pub shear_wall_time_s: f64,
    pub wall_time_s: f64,
    pub stage_seconds: StageTimers,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RunRecord {
    pub particles: usize,
    pub steps: u64,
    pub strain: f64,
    pub averaged_from_strain: Num,
    pub shear_rate: f64,
    pub dt: f64,
    /// The contact law's stiffness scale, which sets `dt` and the
    /// barostat's rate (`ContactModel::stiffness`): written for the laws
    /// other than the linear one (whose scale is `contact.stiffness`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_stiffness: Option<f64>,
    pub threads: usize,
    pub preparation_steps: u64,
    pub preparation_converged: bool,
    pub neighbour_builds: u64,
    pub lost_contacts: u64,
    pub config_hash: String,
    pub stopped: Option<Stopped>,
    pub this_session: Session,
}

/// The whole of `summary.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Summary {
    /// One entry per time-series column but the clock (`step`, `time`,
    /// `strain`): top-level keys of the file.
    #[serde(flatten)]
    pub columns: BTreeMap<String, ColumnSummary>,
    pub steady_window: SteadyWindow,
    pub power_balance: PowerBalance,
    /// What each distribution file holds (`observables.json`'s entries).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distributions: Option<serde_json::Value>,
    /// The packing crystallised or layered (`observe::structure`).
    pub ordered: bool,
    pub run: RunRecord,
    pub particle_steps_per_second: Num,
}

impl Summary {
    /// The statistics of a column (all NaN when the summary has none).
    pub fn column(&self, c: Column) -> ColumnSummary {
        self.column_named(c.name())
    }

    /// [`Summary::column`] of a name read at run time (all NaN for a name
    /// the summary does not have).
    pub fn column_named(&self, name: &str) -> ColumnSummary {
        self.columns.get(name).copied().unwrap_or_default()
    }

    /// `(mean, stderr)` of a column.
    pub fn mean(&self, c: Column) -> (f64, f64) {
        let s = self.column(c);
        (s.mean.get(), s.stderr.get())
    }

    /// The file's text: pretty JSON with sorted keys and a final newline.
    pub fn to_json(&self) -> String {
        let value = serde_json::to_value(self).expect("a summary serialises");
        let mut text = serde_json::to_string_pretty(&value).expect("json");
        text.push('\n');
        text
    }

    /// `dir/summary.json`, if it exists and reads.
    pub fn read(dir: &Path) -> Option<Summary> {
        let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
        serde_json::from_str(&text).ok()
    }
}
