//! Sweeps: a grid of runs over any configuration keys (see [`spec`]),
//! executed concurrently, resumable, indexed in `runs.csv` ([`index`]).
//!
//! Layout of a sweep directory:
//! - `sweep.toml`: a copy of the sweep file;
//! - `runs/<name>/`: one run directory per grid point (a normal run
//!   directory, plus `sweep_status.json`: done or failed with the error,
//!   and the configuration hash it refers to; `log.txt`: the run's messages);
//! - `runs.csv`: the index, rewritten whenever a run ends;
//! - `sweep.lock`: the process id of the sweep running in it.
//!
//! Starting the same sweep again skips runs recorded as done (or failed,
//! unless `retry_failed`) for the same configuration, resumes runs that
//! have checkpoints, and starts the others. Changing a value that changes
//! a run's state (anything outside [`crate::runner::RESUMABLE_KEYS`]) makes
//! that run fail with the key named instead of mixing two configurations;
//! a longer `run.strain` extends finished runs.

pub mod index;
pub mod spec;

pub use spec::{PlannedRun, SpecError, SweepSpec};

use crate::config::Config;
use crate::error::RunError;
use crate::io::{checkpoint, write_atomic};
use crate::runner::{self, state::RunState, Monitor, Options, Progress, RESUMABLE_KEYS};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Pending,
    Running,
    Done,
    Failed,
    Interrupted,
}

impl Status {
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Pending => "pending",
            Status::Running => "running",
            Status::Done => "done",
            Status::Failed => "failed",
            Status::Interrupted => "interrupted",
        }
    }
}

/// `runs/<name>/sweep_status.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Record {
    status: Status,
    error: Option<String>,
    config_hash: String,
}

const RECORD: &str = "sweep_status.json";

/// How a sweep is driven beyond its file.
#[derive(Clone, Debug, Default)]
pub struct SweepOptions {
    /// Concurrent runs (0: the file's `sweep.jobs`, else cores / threads).
    pub jobs: usize,
    /// Run again the runs recorded as failed.
    pub retry_failed: bool,
    /// Raised to stop every run at its next step with a checkpoint.
    pub stop: Option<Arc<AtomicBool>>,
}

/// What the progress display is shown.
#[derive(Clone, Debug)]
pub struct Overview {
    pub total: usize,
    pub done: usize,
    pub failed: usize,
    /// Running runs: name and fraction of the strain done.
    pub running: Vec<(String, f64)>,
    /// Estimated seconds left (NaN until something has been measured).
    pub remaining: f64,
    pub jobs: usize,
    pub threads_per_run: usize,
}

pub trait SweepMonitor: Sync {
    fn update(&self, overview: &Overview);
    /// A message of run `run` worth showing (warnings, failures).
    fn message(&self, run: &str, text: &str);
}

/// A monitor that says nothing.
pub struct Quiet;
impl SweepMonitor for Quiet {
    fn update(&self, _: &Overview) {}
    fn message(&self, _: &str, _: &str) {}
}

#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error(
        "{dir} is in use by another sweep (process {pid}); wait for it or stop it \
         (if no such process runs, remove {dir}/sweep.lock)"
    )]
    InUse { dir: PathBuf, pid: String },
    #[error("{context}: {source}")]
    Io {
        context: String,
        source: std::io::Error,
    },
}

/// The end of a sweep.
#[derive(Clone, Debug)]
pub struct SweepOutcome {
    pub runs: Vec<(String, Status, Option<String>)>,
    pub interrupted: bool,
}

impl SweepOutcome {
    pub fn count(&self, status: Status) -> usize {
        self.runs.iter().filter(|r| r.1 == status).count()
    }
}

struct Slot {
    status: Status,
    error: Option<String>,
    fraction: f64,
    /// Fraction reached when this session picked the run up.
    start_fraction: f64,
    /// Estimated particle-steps of the whole run.
    cost: f64,
}

struct Shared {
    slots: Mutex<Vec<Slot>>,
    index_lock: Mutex<()>,
}

fn io_error(context: String) -> impl FnOnce(std::io::Error) -> SweepError {
    move |source| SweepError::Io { context, source }
}

/// `DIR/sweep.lock` holding the process id while a sweep runs in DIR: a
/// second sweep in the same directory is refused. The file appears with
/// its content (a complete temporary file hard-linked into place), so it is
/// never seen empty. A lock whose process is gone (killed) is taken over by
/// an atomic rename, then read back: of two sweeps taking over at once,
/// the one whose id is not in the file gives up. Liveness is read from
/// `/proc` of this host (where there is no `/proc` every lock counts as
/// stale; a sweep on another host sharing the directory is not seen).
struct Lock(PathBuf);

impl Lock {
    fn take(dir: &Path) -> Result<Self, SweepError> {
        let path = dir.join("sweep.lock");
        let me = std::process::id().to_string();
        let tmp = dir.join(format!("sweep.lock.{me}"));
        std::fs::write(&tmp, &me).map_err(io_error(format!("writing {}", tmp.display())))?;
        let holder = |path: &Path| -> Option<String> {
            let pid = std::fs::read_to_string(path).ok()?.trim().to_string();
            (!pid.is_empty() && pid != me && Path::new("/proc").join(&pid).exists()).then_some(pid)
        };
        let result = match std::fs::hard_link(&tmp, &path) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => match holder(&path) {
                Some(pid) => Err(pid),
                None => {
                    // Stale: replace it, then see who holds it.
                    std::fs::rename(&tmp, &path)
                        .map_err(io_error(format!("replacing {}", path.display())))?;
                    std::thread::sleep(Duration::from_millis(50));
                    match holder(&path) {
                        Some(pid) => Err(pid),
                        None => Ok(()),
                    }
                }
            },
            Err(e) => return Err(io_error(format!("creating {}", path.display()))(e)),
        };
        let _ = std::fs::remove_file(&tmp);
        match result {
            Ok(()) => Ok(Lock(path)),
            Err(pid) => Err(SweepError::InUse {
                dir: dir.to_path_buf(),
                pid,
            }),
        }
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Run (or go on with) the sweep `spec` in `out`.
pub fn run_sweep(
    spec: &SweepSpec,
    out: &Path,
    options: &SweepOptions,
    monitor: &dyn SweepMonitor,
) -> Result<SweepOutcome, SweepError> {
    let runs = spec.plan()?;
    let runs_dir = out.join("runs");
    std::fs::create_dir_all(&runs_dir)
        .map_err(io_error(format!("creating {}", runs_dir.display())))?;
    let _lock = Lock::take(out)?;
    write_atomic(&out.join("sweep.toml"), spec.text.as_bytes())
        .map_err(io_error(format!("writing {}/sweep.toml", out.display())))?;
    let threads = spec.threads_per_run.max(1);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = match (options.jobs, spec.jobs) {
        (0, 0) => (cores / threads).max(1),
        (0, j) | (j, _) => j,
    }
    .min(runs.len())
    .max(1);

    let slots: Vec<Slot> = runs
        .iter()
        .map(|r| {
            let (status, error) =
                recorded(&runs_dir.join(&r.name), &r.config, options.retry_failed);
            let d = r.config.derived();
            Slot {
                status,
                error,
                fraction: if status == Status::Done { 1.0 } else { 0.0 },
                start_fraction: 0.0,
                cost: r.config.particles.count as f64 * d.shear_steps as f64,
            }
        })
        .collect();
    // Longest runs first: the last ones to finish are then short.
    let mut todo: Vec<usize> = (0..runs.len())
        .filter(|&i| !matches!(slots[i].status, Status::Done | Status::Failed))
        .collect();
    todo.sort_by(|&a, &b| slots[b].cost.total_cmp(&slots[a].cost).then(a.cmp(&b)));
    let shared = Shared {
        slots: Mutex::new(slots),
        index_lock: Mutex::new(()),
    };
    write_index(out, &runs, &shared)?;

    let next = AtomicUsize::new(0);
    let working = AtomicUsize::new(jobs);
    let started = Instant::now();
    let stop = options.stop.clone().unwrap_or_default();
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                // Counted down however the worker ends (a panic outside a
                // run included), so the display loop below always ends.
                struct Done<'a>(&'a AtomicUsize);
                impl Drop for Done<'_> {
                    fn drop(&mut self) {
                        self.0.fetch_sub(1, Ordering::SeqCst);
                    }
                }
                let _done = Done(&working);
                loop {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&i) = todo.get(k) else { break };
                    execute(&runs[i], i, &runs_dir, threads, &stop, &shared, monitor);
                    if let Err(e) = write_index(out, &runs, &shared) {
                        monitor.message(&runs[i].name, &format!("warning: {e}"));
                    }
                }
            });
        }
        while working.load(Ordering::SeqCst) > 0 {
            monitor.update(&overview(&runs, &shared, started, jobs, threads));
            std::thread::sleep(Duration::from_millis(200));
        }
        monitor.update(&overview(&runs, &shared, started, jobs, threads));
    });
    write_index(out, &runs, &shared)?;
    let slots = shared.slots.lock().expect("slots");
    Ok(SweepOutcome {
        runs: runs
            .iter()
            .zip(slots.iter())
            .map(|(r, s)| (r.name.clone(), s.status, s.error.clone()))
            .collect(),
        interrupted: stop.load(Ordering::SeqCst),
    })
}

/// The status a run starts the session with, from its record.
fn recorded(dir: &Path, config: &Config, retry_failed: bool) -> (Status, Option<String>) {
    let record: Option<Record> = std::fs::read_to_string(dir.join(RECORD))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let hash = format!("{:016x}", config.hash());
    match record {
        Some(r) if r.config_hash == hash => match r.status {
            Status::Done if dir.join("summary.json").exists() => (Status::Done, None),
            Status::Failed if !retry_failed => (Status::Failed, r.error),
            _ => (Status::Pending, None),
        },
        _ => (Status::Pending, None),
    }
}

fn write_index(out: &Path, runs: &[PlannedRun], shared: &Shared) -> Result<(), SweepError> {
    let _guard = shared.index_lock.lock().expect("index lock");
    let statuses: Vec<(Status, Option<String>)> = shared
        .slots
        .lock()
        .expect("slots")
        .iter()
        .map(|s| (s.status, s.error.clone()))
        .collect();
    index::write(out, runs, &statuses)
        .map_err(io_error(format!("writing {}/runs.csv", out.display())))
}

fn overview(
    runs: &[PlannedRun],
    shared: &Shared,
    started: Instant,
    jobs: usize,
    threads_per_run: usize,
) -> Overview {
    let slots = shared.slots.lock().expect("slots");
    let count = |s: Status| slots.iter().filter(|x| x.status == s).count();
    let worked: f64 = slots
        .iter()
        .map(|s| s.cost * (s.fraction - s.start_fraction).max(0.0))
        .sum();
    let left: f64 = slots
        .iter()
        .filter(|s| !matches!(s.status, Status::Done | Status::Failed))
        .map(|s| s.cost * (1.0 - s.fraction))
        .sum();
    let elapsed = started.elapsed().as_secs_f64();
    Overview {
        total: runs.len(),
        done: count(Status::Done),
        failed: count(Status::Failed),
        running: runs
            .iter()
            .zip(slots.iter())
            .filter(|(_, s)| s.status == Status::Running)
            .map(|(r, s)| (r.name.clone(), s.fraction))
            .collect(),
        remaining: if worked > 0.0 {
            left * elapsed / worked
        } else {
            f64::NAN
        },
        jobs,
        threads_per_run,
    }
}

/// Tells the sweep how far one run has come, and logs its messages.
struct RunMonitor<'a> {
    slot: usize,
    name: &'a str,
    shared: &'a Shared,
    log: Option<std::fs::File>,
    sweep: &'a dyn SweepMonitor,
}

impl Monitor for RunMonitor<'_> {
    fn message(&mut self, text: &str) {
        if let Some(f) = &mut self.log {
            let _ = writeln!(f, "{text}");
        }
        if text.starts_with("warning") {
            self.sweep.message(self.name, text);
        }
    }

    fn shearing(&mut self, p: &Progress) {
        let mut slots = self.shared.slots.lock().expect("slots");
        let s = &mut slots[self.slot];
        if s.status == Status::Running && s.fraction == 0.0 && s.start_fraction == 0.0 {
            // First report of a resumed run: its earlier work was not this
            // session's.
            s.start_fraction = p.fraction();
        }
        s.fraction = p.fraction();
    }
}

/// The `--set` values that a resumed run takes from the plan.
fn resume_sets(config: &Config) -> Vec<String> {
    let table = toml::Table::try_from(config).expect("config serialises");
    RESUMABLE_KEYS
        .iter()
        .filter_map(|key| {
            let (section, name) = key.split_once('.')?;
            let v = table.get(section)?.get(name)?;
            Some(format!("{key}={v}"))
        })
        .collect()
}

fn execute(
    run: &PlannedRun,
    slot: usize,
    runs_dir: &Path,
    threads: usize,
    stop: &Arc<AtomicBool>,
    shared: &Shared,
    sweep: &dyn SweepMonitor,
) {
    let dir = runs_dir.join(&run.name);
    let mut config = run.config.clone();
    config.run.threads = threads;
    {
        let mut slots = shared.slots.lock().expect("slots");
        slots[slot].status = Status::Running;
        slots[slot].start_fraction = 0.0;
        slots[slot].fraction = 0.0;
    }
    let _ = std::fs::remove_file(dir.join(RECORD));
    let _ = std::fs::create_dir_all(&dir);
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(dir.join("log.txt"))
        .ok();
    let mut monitor = RunMonitor {
        slot,
        name: &run.name,
        shared,
        log,
        sweep,
    };
    let options = Options {
        stop: Some(stop.clone()),
    };
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        if checkpoint::list(&dir).is_empty() {
            runner::run_with(&config, &dir, &options, &mut monitor).map(|_| ())
        } else {
            same_run(&dir, &config)?;
            runner::resume(&dir, &resume_sets(&config), &options, &mut monitor).map(|_| ())
        }
    }));
    let (status, error) = match result {
        Ok(Ok(())) => (Status::Done, None),
        Ok(Err(RunError::Interrupted { .. })) => (Status::Interrupted, None),
        Ok(Err(e)) => (Status::Failed, Some(e.to_string())),
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown".into());
            (Status::Failed, Some(format!("panic: {what}")))
        }
    };
    if let Some(e) = &error {
        monitor.message(&format!("failed: {e}"));
        sweep.message(&run.name, &format!("failed: {e}"));
    }
    if matches!(status, Status::Done | Status::Failed) {
        let record = Record {
            status,
            error: error.clone(),
            config_hash: format!("{:016x}", run.config.hash()),
        };
        let text = serde_json::to_string_pretty(&record).expect("json") + "\n";
        if let Err(e) = write_atomic(&dir.join(RECORD), text.as_bytes()) {
            sweep.message(&run.name, &format!("warning: writing {RECORD}: {e}"));
        }
    }
    let mut slots = shared.slots.lock().expect("slots");
    slots[slot].status = status;
    slots[slot].error = error;
    if status == Status::Done {
        slots[slot].fraction = 1.0;
    }
}

/// Refuse to resume a run directory made with another configuration: the
/// configuration of its newest intact checkpoint (what a resume continues)
/// must differ from the plan in resumable keys only. Without a readable
/// checkpoint `runner::resume` decides (and refuses unreadable ones).
fn same_run(dir: &Path, planned: &Config) -> Result<(), RunError> {
    let Some(loaded) = checkpoint::newest_valid::<RunState>(dir) else {
        return Ok(());
    };
    runner::resumable_change(&loaded.state.config, &planned.normalised()).map_err(|e| {
        RunError::NothingToResume {
            dir: dir.to_path_buf(),
            reason: format!(
                "it holds a run made with another configuration ({e}); move it away to run \
                 the sweep's configuration"
            ),
        }
    })
}
