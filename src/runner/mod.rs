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
//!
//! Here: the entry points and the loop (`drive`: steps, the operations on
//! their triggers, checkpoints); `operations.rs`: the operations;
//! `state.rs`: what a checkpoint holds; `resume.rs`: resuming;
//! `finish.rs`: the summary.

mod finish;
pub mod operations;
mod resume;
pub mod state;

use crate::config::{template, Config};
use crate::contact::Measure;
use crate::error::{Remedy, RunError};
use crate::io::checkpoint;
use crate::io::write_atomic;
use crate::observe::{Observers, Row, Sampler, Summary};
use crate::prepare::{self, Compression, Compressor};
use crate::sim::Simulation;
use operations::{Context, Operations};
pub use resume::{resumable_change, resume};
use state::{Phase, RunState, Schedule, Shear};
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
    /// The configuration it ran with (a resumed run's, with its `--set`s).
    pub config: Config,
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
    in_pool(pool_size(config.run.threads, monitor), |threads| {
        std::fs::create_dir_all(out)
            .map_err(RunError::io(format!("creating {}", out.display())))?;
        write_config(out, config)?;
        announce(monitor, config, threads);
        let sim = prepare::initial_packing(config)?;
        let state = RunState {
            config: config.normalised(),
            derived: config.derived(),
            phase: Phase::Compressing(Compressor::new(config, 0)),
            sim,
            compression: None,
            sampler: Sampler::default(),
            rows: Vec::new(),
            trajectory: None,
            steps: 0,
        };
        drive(state, out, None, options, threads, monitor)
    })
}

fn describe(state: &RunState) -> String {
    match &state.phase {
        Phase::Compressing(_) => "compressing".into(),
        Phase::Shearing(_) => format!("shearing, strain {:.4}", state.sim.strain),
        Phase::Finished(_) => format!("finished at strain {:.4}", state.sim.strain),
    }
}

/// `run.threads` (0: every core), at most the cores this process may use
/// (more only slow the run: results do not depend on the count), with a
/// warning when the request is cut.
pub(crate) fn pool_size(requested: usize, monitor: &mut dyn Monitor) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if requested > cores {
        monitor.warn(&format!(
            "run.threads = {requested} is more than the {cores} cores this process may use: \
             running on {cores} (results do not depend on the thread count; more threads than \
             cores would only slow the run down)"
        ));
        return cores;
    }
    requested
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
    let c = &config.contact;
    let law = match c.law {
        crate::config::LawKind::Linear => String::new(),
        crate::config::LawKind::HertzMindlin => format!(
            ", Hertz-Mindlin (E = {}, nu = {}, x_t = {}; k_ref = {:.4})",
            c.youngs_modulus, c.poisson_ratio, c.tangential_damping, d.stiffness
        ),
    };
    monitor.info(&format!(
        "{} particles, alpha = {}, mu_p = {}{law}, I = {}: gamma_dot = {:.4e}, dt = {:.4e} (t_c = {:.4}), {} steps, {} threads",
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
            Phase::Finished(_) => break,
            Phase::Compressing(compressor) => {
                let done = compressor.advance(&mut state.sim).map_err(|e| {
                    blow_up(e, "preparation", &last_checkpoint, out, &state.sim, None)
                })?;
                let window_closed = done.is_none() && state.sim.step % 1000 == 0;
                state.steps += 1;
                if let Some(report) = done {
                    report_compression(monitor, &report);
                    prepare::start_shear(&mut state.sim, &state.config);
                    if let Some(w) = prepare::thinning_warning(&state.sim, &state.config) {
                        monitor.warn(&w);
                    }
                    state.compression = Some(report);
                    state.phase = Phase::Shearing(Shear {
                        schedule: Schedule::new(&state.config, &state.derived, &state.sim),
                        observers: Observers::new(&state.config),
                    });
                    let session = (Instant::now(), state.sim.step, state.sim.strain);
                    let ctx =
                        &mut Context::new(&mut state, out, monitor, &last_checkpoint, session);
                    ops.at_shear_start(ctx)?;
                    force_save = true;
                } else if window_closed {
                    monitor.preparing(&state.sim);
                }
            }
            Phase::Shearing(shear) => {
                let schedule = shear.schedule;
                let session =
                    *shear_wall.get_or_insert((Instant::now(), state.sim.step, state.sim.strain));
                let measure = if ops.measured(state.sim.step + 1, &schedule) {
                    Measure::Full
                } else {
                    Measure::Minimal
                };
                step(
                    &mut state.sim,
                    measure,
                    "shear",
                    &last_checkpoint,
                    out,
                    state.compression.as_ref(),
                )?;
                state.steps += 1;
                let observing = Instant::now();
                let s = state.sim.step;
                let ctx = &mut Context::new(&mut state, out, monitor, &last_checkpoint, session);
                let finished = ops.after_step(s, ctx)?;
                state.sim.timers.observers += observing.elapsed().as_secs_f64();
                if finished {
                    state.phase = state.phase.finished();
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
        if interrupted && !state.phase.is_finished() {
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
    compression: Option<&Compression>,
) -> Result<(), RunError> {
    sim.step_measured(measure)
        .map_err(|e| blow_up(e, phase, last, out, sim, compression))
}

fn blow_up(
    error: crate::error::SimError,
    phase: &'static str,
    last: &Option<PathBuf>,
    out: &Path,
    sim: &Simulation,
    compression: Option<&Compression>,
) -> RunError {
    use crate::neighbour::verlet::NeighbourError;
    // A box too thin for the list: the time step is not the cause; as
    // many more particles as keep it wide enough up to the volume fraction
    // of prepare::thinning_warning (from the prepared one, `compression`'s;
    // in the preparation, the present one; at imposed volume, the
    // imposed one), and at least 10 % wider than now.
    let remedy = match &error {
        crate::error::SimError::Neighbour(NeighbourError::BoxTooSmall {
            length, r_list, ..
        }) => {
            let n = sim.particles.len();
            let phi = sim.volume_fraction();
            let wider = prepare::count_for_width(n, *length, 2.0 * r_list);
            let count = if let crate::domain::BoxControl::Volume(v) = &sim.box_control {
                prepare::count_for_width(n, v.target_ly.min(*length), 2.0 * r_list)
            } else {
                let prepared = compression.map_or(phi, |c| c.volume_fraction);
                let safe = prepare::safe_volume_fraction(prepared);
                prepare::safe_count(n, phi * length / (2.0 * r_list), safe)
            };
            Remedy::MoreParticles {
                count: count.max(wider),
            }
        }
        _ => Remedy::ShorterStep { dt: 0.5 * sim.dt },
    };
    RunError::BlowUp {
        source: error,
        phase,
        checkpoint: last.clone(),
        dir: out.to_path_buf(),
        remedy,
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
