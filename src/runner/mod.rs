//! Driving a run: preparation, shear with the observers on their schedule,
//! checkpoints, interruption, resumption, and the output files of the run
//! directory:
//!
//! - `config.toml`: the configuration, every value with its comment;
//! - `timeseries.csv`: one row per sampling interval;
//! - `trajectory.gsd`: frames for OVITO (see [`crate::io::trajectory`]);
//! - `checkpoints/NNNNNNNNNNNN.ckpt`: the newest `checkpoint.keep` states;
//! - `summary.json`: steady-state means with errors, written at the end.
//!
//! A resumed run continues from the newest intact checkpoint: the time
//! series is rewritten from the rows in the checkpoint and the trajectory
//! cut back to the checkpoint's length, so the files of an interrupted and
//! resumed run are byte-identical to those of an uninterrupted one.

mod finish;
pub mod operations;
pub mod state;

use crate::config::{keys, overrides, template, Config};
use crate::contact::Measure;
use crate::error::{ConfigError, RunError};
use crate::io::checkpoint;
use crate::io::write_atomic;
use crate::observe::{summary, Observers, Row, Sampler, Summary};
use crate::prepare::{self, Compression, Compressor};
use crate::sim::Simulation;
use operations::{Context, Operations};
use state::{Phase, RunState, Schedule};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// What a monitor (progress bar, log) is told during a run.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub strain: f64,
    pub target_strain: f64,
    pub mu: f64,
    pub p_yy: f64,
    pub particle_steps_per_second: f64,
    /// Seconds of shear in this session, and the strain it started from.
    pub elapsed: f64,
    pub session_start_strain: f64,
}

impl Progress {
    pub fn fraction(&self) -> f64 {
        (self.strain / self.target_strain).clamp(0.0, 1.0)
    }

    /// Estimated seconds left, at this session's pace (NaN until it has
    /// made progress: a resumed run's earlier strain took no time here).
    pub fn remaining(&self) -> f64 {
        let done = self.strain - self.session_start_strain;
        if done > 0.0 && self.elapsed > 0.0 {
            self.elapsed * (self.target_strain - self.strain).max(0.0) / done
        } else {
            f64::NAN
        }
    }
}

/// What kind of message a monitor is given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// Progress and facts (shown unless quiet).
    Info,
    /// Something to look at (always shown).
    Warning,
    /// A column drifts within the steady window: a warning that sweeps
    /// collect into one line.
    Drift,
    /// A run failed (sweeps).
    Failure,
}

impl Level {
    /// The text as shown and logged: `warning: ...` for warnings and
    /// drifts, `failed: ...` for failures.
    pub fn render(self, text: &str) -> String {
        match self {
            Level::Info => text.to_string(),
            Level::Warning | Level::Drift => format!("warning: {text}"),
            Level::Failure => format!("failed: {text}"),
        }
    }
}

pub trait Monitor: Send {
    fn message(&mut self, level: Level, text: &str);
    fn info(&mut self, text: &str) {
        self.message(Level::Info, text);
    }
    fn warn(&mut self, text: &str) {
        self.message(Level::Warning, text);
    }
    fn preparing(&mut self, _sim: &Simulation) {}
    fn shearing(&mut self, _progress: &Progress) {}
    fn finished(&mut self) {}
}

/// A monitor that says nothing.
pub struct Silent;
impl Monitor for Silent {
    fn message(&mut self, _: Level, _: &str) {}
}

/// How a run is driven, beyond its configuration.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Set (e.g. by a SIGINT/SIGTERM handler) to stop after the current
    /// step with a checkpoint.
    pub stop: Option<Arc<AtomicBool>>,
}

/// Result of a finished run.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub rows: Vec<Row>,
    pub summary: Summary,
    pub simulation: Simulation,
}

/// Run `config` writing into `out` (created if missing).
pub fn run(config: &Config, out: &Path, monitor: &mut dyn Monitor) -> Result<Outcome, RunError> {
    run_with(config, out, &Options::default(), monitor)
}

/// [`run`] with [`Options`].
pub fn run_with(
    config: &Config,
    out: &Path,
    options: &Options,
    monitor: &mut dyn Monitor,
) -> Result<Outcome, RunError> {
    if !checkpoint::list(out).is_empty() {
        return Err(RunError::DirInUse {
            dir: out.to_path_buf(),
        });
    }
    in_pool(config.run.threads, |threads| {
        std::fs::create_dir_all(out)
            .map_err(RunError::io(format!("creating {}", out.display())))?;
        write_config(out, config)?;
        announce(monitor, config, threads);
        let sim = prepare::initial_packing(config)?;
        let state = RunState {
            config: config.normalised(),
            phase: Phase::Compressing(Compressor::new(config, 0)),
            sim,
            compression: None,
            schedule: None,
            sampler: Sampler::default(),
            rows: Vec::new(),
            observers: None,
            trajectory: None,
            steps: 0,
        };
        drive(state, out, None, options, threads, monitor)
    })
}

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
    in_pool(config.run.threads, |threads| {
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
        apply_changes(&mut state, &config);
        if state.phase == Phase::Finished {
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

/// Bring a loaded state in line with a resumed configuration.
fn apply_changes(state: &mut RunState, config: &Config) {
    let old = state.config.clone();
    let new = config.normalised();
    if old == new {
        return;
    }
    let d = config.derived();
    state.sim.dt = d.dt;
    state.sim.max_overlap = config.run.max_overlap;
    if let Phase::Compressing(c) = &mut state.phase {
        if old.derived().dt != d.dt {
            *c = Compressor::new(config, state.sim.step);
        }
    }
    let reschedule = old.derived() != d
        || old.run.strain != new.run.strain
        || old.run.target_stderr != new.run.target_stderr
        || old.run.max_strain != new.run.max_strain;
    if reschedule {
        match state.phase {
            Phase::Compressing(_) => {}
            Phase::Shearing => {
                state.schedule = Some(Schedule::resumed(config, &state.sim, state.schedule))
            }
            Phase::Finished => {
                let s = Schedule::resumed(config, &state.sim, state.schedule);
                // A run that already meets a (new) error-bar target stays
                // finished.
                let met = config.run.target_stderr > 0.0
                    && state.sim.strain >= config.run.strain
                    && summary::Precision::of(&state.rows, config).meets(config.run.target_stderr);
                if s.end > state.sim.step && !met {
                    state.phase = Phase::Shearing;
                    state.schedule = Some(s);
                }
            }
        }
    }
    state.config = new;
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

fn describe(state: &RunState) -> String {
    match &state.phase {
        Phase::Compressing(_) => "compressing".into(),
        Phase::Shearing => format!("shearing, strain {:.4}", state.sim.strain),
        Phase::Finished => format!("finished at strain {:.4}", state.sim.strain),
    }
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce(usize) -> T + Send) -> T {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    pool.install(|| f(rayon::current_num_threads()))
}

fn write_config(out: &Path, config: &Config) -> Result<(), RunError> {
    let path = out.join("config.toml");
    write_atomic(&path, template::commented(config).as_bytes())
        .map_err(RunError::io(format!("writing {}", path.display())))
}

fn read_run_config(dir: &Path) -> Option<std::io::Result<String>> {
    let path = dir.join("config.toml");
    path.exists().then(|| std::fs::read_to_string(path))
}

fn announce(monitor: &mut dyn Monitor, config: &Config, threads: usize) {
    let d = config.derived();
    monitor.info(&format!(
        "{} particles, alpha = {}, mu_p = {}, I = {}: gamma_dot = {:.4e}, dt = {:.4e} (t_c = {:.4}), {} steps, {} threads",
        config.particles.count,
        config.particles.aspect_ratio,
        config.contact.friction,
        config.shear.inertial_number,
        d.shear_rate,
        d.dt,
        d.collision_time,
        d.shear_steps,
        threads
    ));
    for w in config.warnings() {
        monitor.warn(&w);
    }
}

/// Write a checkpoint of `state`, the writers' files flushed first.
fn save(state: &RunState, out: &Path, ops: &mut Operations) -> Result<PathBuf, RunError> {
    ops.sync()?;
    let bytes = checkpoint::encode(state, state.config.hash(), state.steps);
    checkpoint::write(out, state.steps, &bytes, state.config.checkpoint.keep).map_err(RunError::io(
        format!(
            "writing a checkpoint in {}",
            checkpoint::folder(out).display()
        ),
    ))
}

/// The main loop: step, run the operations whose triggers fire,
/// checkpoint, until the run is finished; then the summary.
fn drive(
    mut state: RunState,
    out: &Path,
    mut last_checkpoint: Option<PathBuf>,
    options: &Options,
    threads: usize,
    monitor: &mut dyn Monitor,
) -> Result<Outcome, RunError> {
    let wall = Instant::now();
    let segment_start = (state.sim.step, state.steps);
    let mut ops = Operations::new(out, &mut state, monitor)?;
    let mut shear_wall: Option<(Instant, u64, f64)> = None;
    let mut last_save = Instant::now();
    if last_checkpoint.is_none() {
        last_checkpoint = Some(save(&state, out, &mut ops)?);
    }
    let cp = state.config.checkpoint.clone();
    let stop = options.stop.clone().unwrap_or_default();

    loop {
        let mut force_save = false;
        match &mut state.phase {
            Phase::Finished => break,
            Phase::Compressing(compressor) => {
                step(
                    &mut state.sim,
                    Measure::Full,
                    "preparation",
                    &last_checkpoint,
                    out,
                )?;
                let done = compressor
                    .after_step(&mut state.sim)
                    .map_err(|e| blow_up(e, "preparation", &last_checkpoint, out, state.sim.dt))?;
                let window_closed = done.is_none() && state.sim.step % 1000 == 0;
                state.steps += 1;
                if let Some(report) = done {
                    report_compression(monitor, &report);
                    prepare::start_shear(&mut state.sim, &state.config);
                    state.compression = Some(report);
                    state.schedule = Some(Schedule::new(&state.config, &state.sim));
                    state.observers = Some(Observers::new(&state.config));
                    state.phase = Phase::Shearing;
                    let session = (Instant::now(), state.sim.step, state.sim.strain);
                    ops.at_shear_start(&mut Context {
                        state: &mut state,
                        out,
                        monitor,
                        last_checkpoint: &last_checkpoint,
                        session,
                        finished: false,
                    })?;
                    force_save = true;
                } else if window_closed {
                    monitor.preparing(&state.sim);
                }
            }
            Phase::Shearing => {
                let session =
                    *shear_wall.get_or_insert((Instant::now(), state.sim.step, state.sim.strain));
                let schedule = state.schedule.expect("shearing has a schedule");
                let measure = if ops.measured(state.sim.step + 1, &schedule) {
                    Measure::Full
                } else {
                    Measure::Minimal
                };
                step(&mut state.sim, measure, "shear", &last_checkpoint, out)?;
                state.steps += 1;
                let observing = Instant::now();
                let s = state.sim.step;
                let finished = ops.after_step(
                    s,
                    &mut Context {
                        state: &mut state,
                        out,
                        monitor,
                        last_checkpoint: &last_checkpoint,
                        session,
                        finished: false,
                    },
                )?;
                state.sim.timers.observers += observing.elapsed().as_secs_f64();
                if finished {
                    state.phase = Phase::Finished;
                    force_save = true;
                }
            }
        }
        let interrupted = stop.load(Ordering::Relaxed);
        let due = force_save
            || interrupted
            || (cp.every_steps > 0 && state.steps % cp.every_steps == 0)
            || (cp.wall_minutes > 0.0
                && last_save.elapsed().as_secs_f64() >= 60.0 * cp.wall_minutes);
        if due {
            last_checkpoint = Some(save(&state, out, &mut ops)?);
            last_save = Instant::now();
        }
        if interrupted && state.phase != Phase::Finished {
            monitor.finished();
            return Err(RunError::Interrupted {
                dir: out.to_path_buf(),
                checkpoint: last_checkpoint.unwrap_or_default(),
                progress: describe(&state),
            });
        }
    }
    ops.sync()?;
    monitor.finished();
    let session = finish::Session {
        wall,
        segment_start,
        shear_wall,
        threads,
    };
    finish::summarise(state, out, &session, monitor)
}

/// One step, with a blow-up turned into a diagnosis.
fn step(
    sim: &mut Simulation,
    measure: Measure,
    phase: &'static str,
    last: &Option<PathBuf>,
    out: &Path,
) -> Result<(), RunError> {
    let dt = sim.dt;
    sim.step_measured(measure)
        .map_err(|e| blow_up(e, phase, last, out, dt))
}

fn blow_up(
    error: crate::error::SimError,
    phase: &'static str,
    last: &Option<PathBuf>,
    out: &Path,
    dt: f64,
) -> RunError {
    RunError::BlowUp {
        source: error,
        phase,
        checkpoint: last.clone(),
        dir: out.to_path_buf(),
        suggested_dt: 0.5 * dt,
    }
}

fn report_compression(monitor: &mut dyn Monitor, c: &Compression) {
    let mut text = format!(
        "prepared in {} steps: phi = {:.4}, p = {:.4e}",
        c.steps, c.volume_fraction, c.pressure
    );
    if !c.converged {
        text.push_str(
            " (did not meet the stability tolerances within preparation.max_time; shearing anyway)",
        );
    }
    monitor.info(&text);
}

#[cfg(test)]
mod tests {
    use super::Progress;

    #[test]
    fn time_left_is_unknown_until_this_session_has_made_progress() {
        let mut p = Progress {
            strain: 2.0,
            target_strain: 4.0,
            mu: 0.5,
            p_yy: 1e-3,
            particle_steps_per_second: 1e6,
            elapsed: 0.5,
            session_start_strain: 2.0,
        };
        // Resumed at strain 2: the first line knows no pace yet.
        assert!(p.remaining().is_nan());
        // 0.5 strain in 10 s: 1.5 left take 30 s.
        p.strain = 2.5;
        p.elapsed = 10.0;
        assert!((p.remaining() - 30.0).abs() < 1e-9);
    }
}
