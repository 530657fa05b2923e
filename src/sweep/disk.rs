//! What a sweep directory says about its runs, read from the files alone
//! (any worker on any host sees the same): `runs/NAME/sweep_status.json`
//! (done or failed, for a configuration hash), the claims (running, where)
//! and the checkpoints (interrupted); and `plan.json`, the list of runs
//! with their estimated costs that `rodflow sweep DIR --status` reads.

use super::claim::{ClaimRecord, Claims};
use super::spec::PlannedRun;
use super::{Record, Status, RECORD};
use crate::config::Config;
use crate::error::DataError;
use crate::io::{checkpoint, write_atomic};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The hash a run's record refers to.
pub fn hash_of(config: &Config) -> String {
    format!("{:016x}", config.hash())
}

/// The record of a run directory, if it refers to the configuration of
/// hash `hash`: recorded with that hash, or by an older version whose
/// configuration had fewer keys (the hash is of the whole text, so every
/// key added since changes it), when the directory's `config.toml`, read by
/// this version (the new keys at their defaults), hashes to `hash`. Without
/// this a new version would take a finished campaign for pending and run
/// it all again.
fn record_for(dir: &Path, hash: &str) -> Option<Record> {
    let record: Record =
        serde_json::from_str(&std::fs::read_to_string(dir.join(RECORD)).ok()?).ok()?;
    if record.config_hash == hash {
        return Some(record);
    }
    let text = std::fs::read_to_string(dir.join("config.toml")).ok()?;
    let config = Config::from_toml(&text).ok()?;
    (hash_of(&config) == hash).then_some(record)
}

/// Done or failed (with the error) by its record, else `None`.
pub fn settled(dir: &Path, hash: &str) -> Option<(Status, Option<String>)> {
    let r = record_for(dir, hash)?;
    match r.status {
        Status::Done if dir.join("summary.json").exists() => Some((Status::Done, None)),
        Status::Failed => Some((Status::Failed, r.error)),
        _ => None,
    }
}

/// The status of one run as the directory shows it, and its live claim.
pub fn status_of(
    out: &Path,
    name: &str,
    hash: &str,
    claims: &Claims,
) -> (Status, Option<String>, Option<ClaimRecord>) {
    let dir = out.join("runs").join(name);
    // Done needs no look at the claims (most runs of a long sweep).
    let recorded = settled(&dir, hash);
    if let Some((Status::Done, _)) = recorded {
        return (Status::Done, None, None);
    }
    let held = claims.held(name);
    if let Some((status, error)) = recorded {
        // Failed, unless it is being retried: then it shows as running.
        if held.is_none() {
            return (status, error, None);
        }
    }
    if held.is_some() {
        return (Status::Running, None, held);
    }
    if !checkpoint::list(&dir).is_empty() {
        return (Status::Interrupted, None, None);
    }
    (Status::Pending, None, None)
}

/// One run of `plan.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PlanEntry {
    pub name: String,
    pub particle_steps: f64,
    /// On one core, at the measured rates (`sweep::cost`).
    pub estimated_seconds: f64,
    pub config_hash: String,
}

/// `plan.json`: written by every worker as it starts (the same bytes for
/// the same sweep file).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Plan {
    pub runs: Vec<PlanEntry>,
    pub threads_per_run: usize,
}

impl Plan {
    pub fn of(runs: &[PlannedRun], threads_per_run: usize) -> Self {
        Plan {
            runs: runs
                .iter()
                .map(|r| PlanEntry {
                    name: r.name.clone(),
                    particle_steps: super::cost::particle_steps(&r.config),
                    estimated_seconds: super::cost::estimated_seconds(&r.config),
                    config_hash: hash_of(&r.config),
                })
                .collect(),
            threads_per_run,
        }
    }

    pub fn write(&self, out: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).expect("json") + "\n";
        write_atomic(&out.join("plan.json"), text.as_bytes())
    }

    pub fn read(out: &Path) -> Result<Self, DataError> {
        let path = out.join("plan.json");
        let text = std::fs::read_to_string(&path).map_err(|e| DataError::Read {
            path: path.clone(),
            source: e.into(),
            hint: Some(format!(
                "is {} a sweep directory? a worker writes it as it starts",
                out.display()
            )),
        })?;
        serde_json::from_str(&text).map_err(DataError::read(&path))
    }
}
