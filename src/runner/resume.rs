//! Resuming a run: the newest intact checkpoint (unreadable ones set
//! aside, never overwritten), the overrides a resume may make
//! (`config::keys`: resumable keys only, a run never shortened), the
//! loaded state brought in line with them, and the loop again.

use super::state::{Phase, RunState, Schedule};
use super::{
    announce, describe, drive, in_pool, pool_size, read_run_config, run_with, write_config,
};
use super::{Monitor, Options, Outcome};
use crate::config::{keys, overrides, Config};
use crate::error::{ConfigError, RunError};
use crate::io::checkpoint;
use crate::observe::summary;
use crate::prepare::Compressor;
use std::path::{Path, PathBuf};

/// Continue the run in `dir` from its newest intact checkpoint, with the
/// overrides `sets` (only values that do not change the state, see
/// [`resumable_change`]). Without any checkpoint the run starts again from
/// `dir/config.toml`.
pub fn resume(
    dir: &Path,
    sets: &[String],
    options: &Options,
    monitor: &mut dyn Monitor,
) -> Result<Outcome, RunError> {
    if !dir.is_dir() {
        return Err(RunError::NothingToResume {
            dir: dir.to_path_buf(),
            reason: "no such directory".into(),
        });
    }
    let original = read_run_config(dir);
    let Some(loaded) = checkpoint::newest_valid::<RunState>(dir) else {
        let found = checkpoint::list(dir);
        if !found.is_empty() {
            // Never overwrite a run's outputs because its checkpoints cannot
            // be read (corrupt, or written by another format version).
            let reasons: Vec<String> = found
                .iter()
                .map(|(_, path)| {
                    let why = std::fs::read(path)
                        .map_err(checkpoint::CheckpointError::from)
                        .and_then(|b| checkpoint::decode_checked::<RunState>(&b).map(|_| ()))
                        .err()
                        .map_or("readable".to_string(), |e| e.to_string());
                    format!("{}: {why}", path.display())
                })
                .collect();
            return Err(RunError::NothingToResume {
                dir: dir.to_path_buf(),
                reason: format!(
                    "none of its checkpoints can be used ({}); to start it again, \
                     `rodflow run {}/config.toml --out NEW_DIR`",
                    reasons.join("; "),
                    dir.display()
                ),
            });
        }
        let text = match &original {
            Some(Ok(text)) => text.clone(),
            _ => {
                return Err(RunError::NothingToResume {
                    dir: dir.to_path_buf(),
                    reason: "it has neither checkpoints nor config.toml".into(),
                })
            }
        };
        // Killed before its first checkpoint: nothing to lose by starting again.
        monitor.info(&format!(
            "{}: no checkpoint yet; starting the run again from config.toml",
            dir.display()
        ));
        let config = overrides::resolve(&text, sets)?;
        return run_with(&config, dir, options, monitor);
    };
    for (path, why) in &loaded.skipped {
        monitor.warn(&format!("skipping checkpoint {}: {why}", path.display()));
    }
    let skipped: Vec<(u64, PathBuf)> = loaded.skipped.iter().map(|(p, _)| (0, p.clone())).collect();
    set_aside(&skipped, monitor)?;
    let mut state = loaded.state;
    // The thread count is not part of the state: take it from --set or
    // from the run's config.toml.
    let mut base = state.config.clone();
    if let Some(Ok(text)) = &original {
        if let Ok(c) = toml::from_str::<Config>(text) {
            base.run.threads = c.run.threads;
        }
    }
    let base_text = toml::to_string(&base).expect("config serialises");
    let config = overrides::resolve(&base_text, sets)?;
    resumable_change(&state.config, &config)?;
    // A run cannot be shortened: refuse before anything is written, so the
    // directory keeps describing the run it holds.
    if config.run.strain < state.config.run.strain && config.run.strain < state.sim.strain {
        return Err(ConfigError::OutOfRange {
            key: "run.strain".into(),
            value: config.run.strain.to_string(),
            allowed: format!(
                "at least the strain this run has reached, {:.4} (a run cannot be shortened; \
                 its steady state is in summary.json)",
                state.sim.strain
            ),
        }
        .into());
    }
    let loaded_step = state.steps;
    in_pool(pool_size(config.run.threads, monitor), |threads| {
        monitor.info(&format!(
            "resuming {} from {} (step {loaded_step}, {}){}",
            dir.display(),
            loaded.path.display(),
            describe(&state),
            if sets.is_empty() {
                String::new()
            } else {
                format!(" with {}", sets.join(" "))
            }
        ));
        let changed = state.config != config.normalised();
        if apply_changes(&mut state, &config) {
            monitor.info(&format!(
                "the run stopped at strain {:.4} before its rows meet the stop rule of \
                 run.target_stderr (as this version judges it): it shears on, by \
                 output.block_strain, until they do or run.max_strain = {}",
                state.sim.strain, config.run.max_strain
            ));
        }
        if state.phase.is_finished() {
            monitor.info(&format!(
                "the run is finished at strain {:.4}; extend it with --set run.strain=... \
                 (summary.json is written again)",
                state.sim.strain
            ));
        }
        write_config(dir, &config)?;
        announce(monitor, &config, threads);
        // A changed configuration is saved at once (no checkpoint argument
        // makes `drive` write one), so a kill cannot undo it.
        let last = (!changed).then(|| loaded.path.clone());
        drive(state, dir, last, options, threads, monitor)
    })
}

/// Refuse a resumed configuration that differs from the checkpoint's in a
/// key that is not resumable (`config::keys`: they change how the run goes
/// on, not the state it has reached).
pub fn resumable_change(old: &Config, new: &Config) -> Result<(), ConfigError> {
    let a = toml::Table::try_from(old).expect("config serialises");
    let b = toml::Table::try_from(new).expect("config serialises");
    for (section, values) in &a {
        let (Some(values), Some(other)) = (values.as_table(), b[section].as_table()) else {
            continue;
        };
        for (key, value) in values {
            let name = format!("{section}.{key}");
            if keys::resumable(&name) {
                continue;
            }
            if other.get(key) != Some(value) {
                return Err(ConfigError::OutOfRange {
                    key: name,
                    value: other.get(key).map(|v| v.to_string()).unwrap_or_default(),
                    allowed: format!(
                        "the checkpoint's value {value}: it is part of the state of the run \
                         (start a new run to change it; on resume only {} may change)",
                        keys::resumable_keys().join(", ")
                    ),
                });
            }
        }
    }
    Ok(())
}

/// Bring a loaded state in line with a resumed configuration; a finished
/// run that stops on `run.target_stderr` and whose rows do not meet the
/// stop rule (as this version judges it: a run made by a version whose
/// rule stopped earlier) shears on, by blocks, up to `run.max_strain`, with
/// the rows it would have had had it not stopped: true when that is why it
/// goes on.
fn apply_changes(state: &mut RunState, config: &Config) -> bool {
    let old = state.config.clone();
    let new = config.normalised();
    if old == new {
        return reopen_unmet(state, config);
    }
    let d = config.derived();
    state.sim.dt = d.dt;
    state.sim.max_overlap = config.run.max_overlap;
    state.sim.max_overlap_ratio = config.run.max_overlap_ratio;
    if let Phase::Compressing(c) = &mut state.phase {
        if state.derived.dt != d.dt {
            *c = Compressor::new(config, state.sim.step);
        }
    }
    let reschedule = state.derived != d
        || old.run.strain != new.run.strain
        || old.run.target_stderr != new.run.target_stderr
        || old.run.max_strain != new.run.max_strain;
    // A run that already meets a (new) error-bar target stays finished.
    let met = state.phase.is_finished() && meets_target(state, config);
    if reschedule {
        match &mut state.phase {
            Phase::Compressing(_) => {}
            Phase::Shearing(shear) => {
                shear.schedule = Schedule::resumed(config, &d, &state.sim, shear.schedule)
            }
            Phase::Finished(shear) => {
                let s = Schedule::resumed(config, &d, &state.sim, shear.schedule);
                if s.end > state.sim.step && !met {
                    // Once per resume: the observers go on from where they were.
                    let mut reopened = shear.clone();
                    reopened.schedule = s;
                    state.phase = Phase::Shearing(reopened);
                }
            }
        }
    }
    state.config = new;
    state.derived = d;
    reopen_unmet(state, config)
}

/// Whether `rows` meet `config`'s stop rule: an error-bar target that
/// the run's rows reach, past `run.strain`.
fn meets_target(state: &RunState, config: &Config) -> bool {
    config.run.target_stderr > 0.0
        && state.sim.strain >= config.run.strain
        && summary::Precision::of(&state.rows, config).meets(config.run.target_stderr)
}

/// A finished run with `run.target_stderr` whose rows do not meet it and
/// which has strain left before `run.max_strain` goes on by a block (the
/// judgement of the stop rule, `operations::StopRule`, and its extension;
/// true when it reopened).
fn reopen_unmet(state: &mut RunState, config: &Config) -> bool {
    let Phase::Finished(shear) = &state.phase else {
        return false;
    };
    let target = config.run.target_stderr;
    if target <= 0.0 || summary::Precision::of(&state.rows, config).meets(target) {
        return false;
    }
    let mut reopened = shear.clone();
    if reopened.schedule.extend(config, &state.derived, &state.sim) {
        state.phase = Phase::Shearing(reopened);
        return true;
    }
    false
}

/// Rename unreadable checkpoints to `*.ckpt.unreadable`: kept for
/// inspection, out of the way of the rotation.
fn set_aside(paths: &[(u64, PathBuf)], monitor: &mut dyn Monitor) -> Result<(), RunError> {
    for (_, path) in paths {
        let mut aside = path.clone().into_os_string();
        aside.push(".unreadable");
        std::fs::rename(path, &aside)
            .map_err(RunError::io(format!("renaming {}", path.display())))?;
        monitor.info(&format!("  kept as {}", PathBuf::from(aside).display()));
    }
    Ok(())
}
