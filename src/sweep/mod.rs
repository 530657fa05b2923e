//! Sweeps: a grid of runs over any configuration keys (see [`spec`]),
//! executed by any number of worker processes on any hosts sharing the
//! sweep directory, resumable, indexed in `runs.csv` ([`index`]).
//!
//! Layout of a sweep directory:
//! - `sweep.toml`: a copy of the sweep file; `plan.json`: the runs and
//!   their estimated costs ([`disk::Plan`]);
//! - `runs/<name>/`: one run directory per grid point (a normal run
//!   directory, plus `sweep_status.json`: done or failed with the error,
//!   and the configuration hash it refers to; `log.txt`: the run's messages);
//! - `claims/<name>/<generation>.json`: who ran or runs it, with a
//!   heartbeat ([`claim`]);
//! - `runs.csv`: the index, rebuilt from the files above (by whichever
//!   worker last finished something) and replaced atomically.
//!
//! A worker (`rodflow sweep FILE --out DIR`, any number of them, started at
//! any time, or the ranks of `mpirun`) goes through the runs longest first
//! (only those of its shard with `--task K --of N`, [`shard`]), skips the
//! runs recorded as done (or failed, unless `retry_failed`) for the same
//! configuration, claims each of the others, and resumes it from its
//! checkpoint or starts it. A run claimed by a live worker is left to it;
//! a stale claim (a killed worker) is taken over. Changing a value that
//! changes a run's state (anything outside
//! `config::keys`, the keys marked resumable) makes that run fail with the key
//! named instead of mixing two configurations; a longer `run.strain`
//! extends finished runs.

pub mod claim;
pub mod cost;
pub mod disk;
mod execute;
pub mod index;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod shard;
pub mod spec;
pub mod status;
pub mod work;

pub use shard::Shard;
pub use spec::{PlannedRun, SpecError, SweepSpec};

use crate::io::write_atomic;
use crate::runner::Level;
use claim::{Claim, Claims, Worker};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use work::{Attempt, WorkSource};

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
    /// Concurrent runs in this process (0: the file's `sweep.jobs`, else
    /// cores / threads).
    pub jobs: usize,
    /// Run again the runs recorded as failed (each once per process).
    pub retry_failed: bool,
    /// Raised to stop every run at its next step with a checkpoint.
    pub stop: Option<Arc<AtomicBool>>,
    /// Only the runs of this shard.
    pub shard: Option<Shard>,
    /// Only the runs with these varied values (`--only KEY=VALUE`).
    pub only: Vec<spec::Only>,
    /// Claims older than this are taken over (zero: the default,
    /// [`claim::DEFAULT_STALE_AFTER`]).
    pub stale_after: Duration,
    /// Hand the runs out over MPI (rank 0 to every rank).
    #[cfg(feature = "mpi")]
    pub mpi: bool,
}

impl SweepOptions {
    pub fn stale_after(&self) -> Duration {
        if self.stale_after.is_zero() {
            claim::DEFAULT_STALE_AFTER
        } else {
            self.stale_after
        }
    }
}

/// What the progress display is shown.
#[derive(Clone, Debug)]
pub struct Overview {
    pub total: usize,
    pub done: usize,
    pub failed: usize,
    /// Runs held by other workers.
    pub elsewhere: usize,
    /// Runs running in this process: name and fraction of the strain done.
    pub running: Vec<(String, f64)>,
    /// Estimated seconds left (NaN until something has been measured).
    pub remaining: f64,
    pub jobs: usize,
    pub threads_per_run: usize,
}

pub trait SweepMonitor: Sync {
    fn update(&self, overview: &Overview);
    /// A message of run `run` worth showing (warnings, failures): shown
    /// as `level.render(text)`.
    fn message(&self, run: &str, level: Level, text: &str);
}

/// A monitor that says nothing.
pub struct Quiet;
impl SweepMonitor for Quiet {
    fn update(&self, _: &Overview) {}
    fn message(&self, _: &str, _: Level, _: &str) {}
}

#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error("{context}: {source}")]
    Io {
        context: String,
        source: std::io::Error,
    },
    #[error("MPI: {0}")]
    Mpi(String),
}

/// The end of a sweep, for the runs of this worker's shard (all runs
/// without one), as the directory shows them at the end.
#[derive(Clone, Debug)]
pub struct SweepOutcome {
    pub runs: Vec<(String, Status, Option<String>)>,
    pub interrupted: bool,
    /// MPI rank of this process (0 without MPI).
    pub rank: usize,
}

impl SweepOutcome {
    pub fn count(&self, status: Status) -> usize {
        self.runs.iter().filter(|r| r.1 == status).count()
    }
}

struct Slot {
    /// As the directory showed it last (this process's runs: as they go).
    status: Status,
    error: Option<String>,
    /// Running in this process.
    here: bool,
    /// Run (part of the time) by this process in this session.
    ran_here: bool,
    fraction: f64,
    /// Fraction reached when this session picked the run up.
    start_fraction: f64,
    /// Estimated seconds of the whole run on one core.
    cost: f64,
    /// Among the runs this worker may take (its shard, `--only`): what the
    /// progress counts.
    mine: bool,
}

/// A run this process executes: its claim and its own stop flag (raised
/// by Ctrl-C, or when the claim is lost).
struct Active {
    slot: usize,
    claim: Claim,
    stop: Arc<AtomicBool>,
    lost: Arc<AtomicBool>,
    last_beat: Instant,
}

struct Shared {
    slots: Mutex<Vec<Slot>>,
    active: Mutex<Vec<Active>>,
    index_lock: Mutex<()>,
}

fn io_error(context: String) -> impl FnOnce(std::io::Error) -> SweepError {
    move |source| SweepError::Io { context, source }
}

/// Everything a worker thread needs.
struct Context<'a> {
    runs: &'a [PlannedRun],
    out: &'a Path,
    claims: &'a Claims,
    threads: usize,
    retry_failed: bool,
    stop: &'a Arc<AtomicBool>,
    shared: &'a Shared,
    monitor: &'a dyn SweepMonitor,
    /// Failed runs this process has already tried again.
    retried: Mutex<Vec<usize>>,
}

/// Run (or go on with) the sweep `spec` in `out`.
pub fn run_sweep(
    spec: &SweepSpec,
    out: &Path,
    options: &SweepOptions,
    monitor: &dyn SweepMonitor,
) -> Result<SweepOutcome, SweepError> {
    #[cfg(feature = "mpi")]
    if options.mpi {
        return mpi::run(spec, out, options, monitor);
    }
    let runs = spec.plan()?;
    let order = prepare(spec, &runs, out, options)?;
    let source = work::Local(Mutex::new(work::Queue::new(order)));
    drive(spec, &runs, out, options, monitor, &source, None, 0)
}

/// Estimated one-core seconds of each run.
fn costs(runs: &[PlannedRun]) -> Vec<f64> {
    runs.iter()
        .map(|r| cost::estimated_seconds(&r.config))
        .collect()
}

/// Make the directory, write `sweep.toml` and `plan.json`, and return the
/// runs this worker is to try (its shard's, not settled), in `sweep.order`.
fn prepare(
    spec: &SweepSpec,
    runs: &[PlannedRun],
    out: &Path,
    options: &SweepOptions,
) -> Result<Vec<usize>, SweepError> {
    let runs_dir = out.join("runs");
    std::fs::create_dir_all(&runs_dir)
        .map_err(io_error(format!("creating {}", runs_dir.display())))?;
    write_atomic(&out.join("sweep.toml"), spec.text.as_bytes())
        .map_err(io_error(format!("writing {}/sweep.toml", out.display())))?;
    disk::Plan::of(runs, spec.threads_per_run.max(1))
        .write(out)
        .map_err(io_error(format!("writing {}/plan.json", out.display())))?;
    let costs = costs(runs);
    let mut order: Vec<usize> = selected(runs, &costs, options)
        .into_iter()
        .filter(|&i| {
            let dir = runs_dir.join(&runs[i].name);
            match disk::settled(&dir, &disk::hash_of(&runs[i].config)) {
                Some((Status::Done, _)) => false,
                Some((Status::Failed, _)) => options.retry_failed,
                _ => true,
            }
        })
        .collect();
    // Longest runs first: the last ones to finish are then short (or the
    // shortest first, when asked).
    match spec.order {
        spec::Order::Longest => {
            order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]).then(a.cmp(&b)))
        }
        spec::Order::Shortest => {
            order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]).then(a.cmp(&b)))
        }
    }
    Ok(order)
}

/// The runs this worker may take: those of its shard (all without one)
/// with the `--only` values.
fn selected(runs: &[PlannedRun], costs: &[f64], options: &SweepOptions) -> Vec<usize> {
    in_shard(costs, options.shard)
        .into_iter()
        .filter(|&i| options.only.iter().all(|o| o.matches(&runs[i])))
        .collect()
}

/// The runs of this worker's shard (all without one), from the runs'
/// estimated `costs`.
pub fn in_shard(costs: &[f64], shard: Option<Shard>) -> Vec<usize> {
    match shard {
        None => (0..costs.len()).collect(),
        Some(s) => {
            let of = shard::assign(costs, s.of);
            (0..costs.len()).filter(|&i| of[i] == s.task).collect()
        }
    }
}

/// Drive the worker threads of this process: `jobs` threads take runs from
/// `source`; this thread refreshes the claims' heartbeats, passes Ctrl-C on
/// to every run, shows the progress and polls `source`.
#[allow(clippy::too_many_arguments)]
fn drive(
    spec: &SweepSpec,
    runs: &[PlannedRun],
    out: &Path,
    options: &SweepOptions,
    monitor: &dyn SweepMonitor,
    source: &dyn WorkSource,
    jobs: Option<usize>,
    rank: usize,
) -> Result<SweepOutcome, SweepError> {
    let threads = spec.threads_per_run.max(1);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = jobs
        .unwrap_or(match (options.jobs, spec.jobs) {
            (0, 0) => (cores / threads).max(1),
            (0, j) | (j, _) => j,
        })
        .min(runs.len())
        .max(1);
    let stale_after = options.stale_after();
    let claims = Claims::new(out, Worker::this_process(), stale_after);
    let costs = costs(runs);
    let mine = selected(runs, &costs, options);
    let slots: Vec<Slot> = costs
        .iter()
        .enumerate()
        .map(|(i, &cost)| Slot {
            status: Status::Pending,
            error: None,
            here: false,
            ran_here: false,
            fraction: 0.0,
            start_fraction: 0.0,
            cost,
            mine: mine.binary_search(&i).is_ok(),
        })
        .collect();
    let shared = Shared {
        slots: Mutex::new(slots),
        active: Mutex::new(Vec::new()),
        index_lock: Mutex::new(()),
    };
    let stop = options.stop.clone().unwrap_or_default();
    let cx = Context {
        runs,
        out,
        claims: &claims,
        threads,
        retry_failed: options.retry_failed,
        stop: &stop,
        shared: &shared,
        monitor,
        retried: Mutex::new(Vec::new()),
    };
    write_index(&cx)?;

    let working = AtomicUsize::new(jobs);
    let started = Instant::now();
    let beat_every = claim::heartbeat_interval(stale_after);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                // Counted down however the worker ends (a panic outside a
                // run included), so the loop below always ends.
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
                    let Some(i) = source.next() else { break };
                    let attempt = execute::attempt(&cx, i);
                    source.report(i, attempt);
                    if attempt == Attempt::Ran {
                        if let Err(e) = write_index(&cx) {
                            monitor.message(&runs[i].name, Level::Warning, &e.to_string());
                        }
                    }
                }
            });
        }
        let mut last_refresh = Instant::now();
        loop {
            let stopping = stop.load(Ordering::SeqCst);
            heartbeats(&shared, stopping, beat_every, monitor, runs);
            source.poll(stopping);
            if working.load(Ordering::SeqCst) == 0 && source.finished(stopping) {
                break;
            }
            if last_refresh.elapsed() > Duration::from_secs(5) {
                last_refresh = Instant::now();
                refresh(&cx);
            }
            monitor.update(&overview(runs, &shared, started, jobs, threads));
            std::thread::sleep(Duration::from_millis(100));
        }
    });
    write_index(&cx)?;
    monitor.update(&overview(runs, &shared, started, jobs, threads));
    let slots = shared.slots.lock().expect("slots");
    Ok(SweepOutcome {
        runs: selected(runs, &costs, options)
            .into_iter()
            .map(|i| {
                (
                    runs[i].name.clone(),
                    slots[i].status,
                    slots[i].error.clone(),
                )
            })
            .collect(),
        interrupted: stop.load(Ordering::SeqCst),
        rank,
    })
}

/// Refresh the heartbeat of every claim this process holds that is due;
/// stop the runs whose claim was lost; pass a stop on to every run.
fn heartbeats(
    shared: &Shared,
    stopping: bool,
    every: Duration,
    monitor: &dyn SweepMonitor,
    runs: &[PlannedRun],
) {
    // (A lost claim is reported by the run's thread when the run stops.)
    let mut active = shared.active.lock().expect("active");
    for a in active.iter_mut() {
        if stopping {
            a.stop.store(true, Ordering::SeqCst);
        }
        if a.lost.load(Ordering::SeqCst) || a.last_beat.elapsed() < every {
            continue;
        }
        a.last_beat = Instant::now();
        let fraction = shared.slots.lock().expect("slots")[a.slot].fraction;
        match a.claim.beat(fraction) {
            Ok(true) => {}
            Ok(false) => {
                a.lost.store(true, Ordering::SeqCst);
                a.stop.store(true, Ordering::SeqCst);
            }
            Err(e) => monitor.message(
                &runs[a.slot].name,
                Level::Warning,
                &format!("refreshing the claim's heartbeat: {e}"),
            ),
        }
    }
}

/// The statuses of the runs not running here, from the directory.
fn refresh(cx: &Context) -> Vec<(Status, Option<String>)> {
    let statuses: Vec<(Status, Option<String>)> = cx
        .runs
        .iter()
        .map(|r| {
            let (s, e, _) = disk::status_of(cx.out, &r.name, &disk::hash_of(&r.config), cx.claims);
            (s, e)
        })
        .collect();
    let mut slots = cx.shared.slots.lock().expect("slots");
    for (slot, (s, e)) in slots.iter_mut().zip(&statuses) {
        if !slot.here {
            slot.status = *s;
            slot.error = e.clone();
            if *s == Status::Done {
                slot.fraction = 1.0;
            }
        }
    }
    statuses
}

/// Rebuild `runs.csv` from the directory.
fn write_index(cx: &Context) -> Result<(), SweepError> {
    let _guard = cx.shared.index_lock.lock().expect("index lock");
    let statuses = refresh(cx);
    index::write(cx.out, cx.runs, &statuses)
        .map_err(io_error(format!("writing {}/runs.csv", cx.out.display())))
}

fn overview(
    runs: &[PlannedRun],
    shared: &Shared,
    started: Instant,
    jobs: usize,
    threads_per_run: usize,
) -> Overview {
    let all = shared.slots.lock().expect("slots");
    let slots: Vec<&Slot> = all.iter().filter(|s| s.mine).collect();
    let count = |s: Status| slots.iter().filter(|x| x.status == s).count();
    let worked: f64 = slots
        .iter()
        .filter(|s| s.ran_here)
        .map(|s| s.cost * (s.fraction - s.start_fraction).max(0.0))
        .sum();
    let left: f64 = slots
        .iter()
        .filter(|s| !matches!(s.status, Status::Done | Status::Failed))
        .map(|s| s.cost * (1.0 - s.fraction))
        .sum();
    let elapsed = started.elapsed().as_secs_f64();
    Overview {
        total: slots.len(),
        done: count(Status::Done),
        failed: count(Status::Failed),
        elsewhere: slots
            .iter()
            .filter(|s| s.status == Status::Running && !s.here)
            .count(),
        running: runs
            .iter()
            .zip(all.iter())
            .filter(|(_, s)| s.here)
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

/// The sweep directory a sweep file's workers use by default.
pub fn default_dir(file: &Path) -> PathBuf {
    PathBuf::from("sweeps").join(
        file.file_stem()
            .map_or("sweep".into(), |s| s.to_string_lossy().into_owned()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sweep.order` decides which runs a worker starts first: by
    /// estimated cost, I = 1e-3 the longest.
    #[test]
    fn the_order_of_the_runs_follows_sweep_order() {
        let dir = tempfile::tempdir().unwrap();
        let order = |o: &str, only: &[&str]| {
            let text = format!(
                "[sweep]\n{o}\n[sweep.vary]\nshear.inertial_number = [0.01, 0.001, 0.1]\n\
                 [particles]\ncount = 100\n"
            );
            let spec = SweepSpec::parse(&text, "s.toml", dir.path()).unwrap();
            let runs = spec.plan().unwrap();
            let only: Vec<spec::Only> = only.iter().map(|o| spec.only(o).unwrap()).collect();
            let out = dir.path().join(o.replace(['=', '"', ' '], ""));
            let options = SweepOptions {
                jobs: 1,
                retry_failed: false,
                stop: None,
                shard: None,
                only: only.clone(),
                stale_after: Duration::ZERO,
                #[cfg(feature = "mpi")]
                mpi: false,
            };
            let order = prepare(&spec, &runs, &out, &options).unwrap();
            order
                .iter()
                .map(|&i| runs[i].config.shear.inertial_number)
                .collect::<Vec<_>>()
        };
        assert_eq!(order("", &[]), vec![0.001, 0.01, 0.1]);
        assert_eq!(order("order = \"longest\"", &[]), vec![0.001, 0.01, 0.1]);
        assert_eq!(order("order = \"shortest\"", &[]), vec![0.1, 0.01, 0.001]);
        // --only, by short or full name, numbers compared as numbers.
        assert_eq!(order("", &["I=1e-2"]), vec![0.01]);
        assert_eq!(order("", &["shear.inertial_number=0.1"]), vec![0.1]);
    }

    #[test]
    fn only_names_the_varied_keys_and_their_values() {
        let text = "[sweep.vary]\nparticles.aspect_ratio = [1.0, 2.0]\ncontact.friction = [0.1]\n";
        let spec = SweepSpec::parse(text, "s.toml", Path::new(".")).unwrap();
        let runs = spec.plan().unwrap();
        let alpha2 = spec.only("alpha=2").unwrap();
        assert_eq!(alpha2.key, "particles.aspect_ratio");
        let picked: Vec<&str> = runs
            .iter()
            .filter(|r| alpha2.matches(r))
            .map(|r| r.name.as_str())
            .collect();
        assert_eq!(picked, vec!["alpha2_mup0.1"]);
        let e = spec.only("alpha=3").unwrap_err();
        assert!(e.contains("takes the values 1.0, 2.0"), "{e}");
        let e = spec.only("shear.inertial_number=0.1").unwrap_err();
        assert!(
            e.contains("not varied") && e.contains("contact.friction"),
            "{e}"
        );
        assert!(spec.only("alpha").unwrap_err().contains("KEY=VALUE"));
    }
}
