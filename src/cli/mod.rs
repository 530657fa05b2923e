//! The `rodflow` command line.

pub mod diagnostics;
pub mod progress;
pub mod sweep;

use crate::config::{overrides, template, Config};
use crate::error::RunError;
use crate::io::{checkpoint, trajectory};
use crate::observe::summary_json::Stopped;
use crate::observe::Column;
use crate::runner::{self, state::RunState, Options, Outcome};
use clap::{Parser, Subcommand};
use miette::{miette, IntoDiagnostic, Report};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Parser, Debug)]
#[command(
    name = "rodflow",
    version,
    about = "DEM rheology of sheared frictional spherocylinders"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// A group of validation checks (`rodflow validate --fail-on`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CheckGroup {
    Lammps,
    Literature,
    Paper,
    Seeds,
    Barostat,
}

impl CheckGroup {
    /// As `validate::Check::group` spells it.
    fn name(self) -> &'static str {
        match self {
            CheckGroup::Lammps => crate::validate::LAMMPS,
            CheckGroup::Literature => crate::validate::LITERATURE,
            CheckGroup::Paper => crate::validate::PAPER,
            CheckGroup::Seeds => crate::validate::seeds::SEEDS,
            CheckGroup::Barostat => crate::validate::barostat::BAROSTAT,
        }
    }
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run one shear simulation (the built-in default without CONFIG).
    Run {
        /// TOML configuration; see `rodflow config` for every key.
        config: Option<PathBuf>,
        /// Output directory (default: runs/<config name>-NNN).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a value, e.g. --set contact.friction=0.2 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// No progress bar or log lines (warnings are still shown).
        #[arg(long)]
        quiet: bool,
    },
    /// Continue an interrupted (or extend a finished) run from its newest
    /// intact checkpoint.
    Resume {
        /// The run directory.
        dir: PathBuf,
        /// Override a value that does not change the state reached, e.g.
        /// --set run.dt=0.01, run.strain=40 (longer run), run.threads=1.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// No progress bar or log lines (warnings are still shown).
        #[arg(long)]
        quiet: bool,
    },
    /// Write one trajectory frame (GSD, HOOMD schema) from a checkpoint.
    Snapshot {
        /// A run directory (its newest intact checkpoint) or a .ckpt file.
        from: PathBuf,
        /// Output file (default: snapshot-<step>.gsd beside the checkpoints).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run a grid of simulations (a sweep file: a configuration plus
    /// [sweep.vary] lists), concurrently; run again to go on after a kill.
    Sweep {
        /// The sweep file (see examples/small-sweep.toml).
        file: PathBuf,
        /// Sweep directory (default: sweeps/<file name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Concurrent runs (default: the file's sweep.jobs, else cores / threads_per_run).
        #[arg(long, default_value_t = 0)]
        jobs: usize,
        /// Run again the runs recorded as failed.
        #[arg(long)]
        retry_failed: bool,
        /// Print the runs and their estimated cost, run nothing.
        #[arg(long)]
        dry_run: bool,
        /// No progress display.
        #[arg(long)]
        quiet: bool,
        /// Run only shard TASK (0-based) of --of N, balanced by estimated
        /// cost (default inside a Slurm job array: from SLURM_ARRAY_TASK_ID
        /// and SLURM_ARRAY_TASK_COUNT).
        #[arg(long, value_name = "TASK")]
        task: Option<usize>,
        /// The number of shards (with --task).
        #[arg(long, value_name = "N")]
        of: Option<usize>,
        /// Seconds without a heartbeat after which another worker takes a
        /// run over (the worker is taken for dead).
        #[arg(long, value_name = "SECONDS", default_value_t = 120.0)]
        stale_after: f64,
        /// Print what the runs of a sweep directory are doing (FILE may be
        /// the directory), run nothing.
        #[arg(long)]
        status: bool,
        /// Take only the runs whose varied KEY has VALUE, e.g.
        /// `--only alpha=2` (repeatable; KEY a varied key or alpha, mup, I).
        /// The sweep stays one directory and one runs.csv.
        #[arg(long, value_name = "KEY=VALUE")]
        only: Vec<String>,
    },
    /// Fit X(I) = X_c + X_1 I^beta for each (alpha, mu_p, ...) of a sweep:
    /// writes fits.csv and fits.json into the sweep directory.
    Fit {
        /// The sweep directory (holding runs.csv).
        dir: PathBuf,
        #[command(flatten)]
        range: FitRange,
        /// Quantities to fit (repeatable; default mu, N1_over_p, N2_over_p, phi, z).
        #[arg(long = "quantity", value_name = "COLUMN")]
        quantities: Vec<String>,
    },
    /// Draw figures (PNG and SVG) into DIR/figures: the paper's from a
    /// sweep, or the time series and distributions of one run.
    Plot {
        /// A sweep directory (holding runs.csv) or a run directory.
        dir: PathBuf,
        #[command(flatten)]
        range: FitRange,
    },
    /// Check rodflow against LAMMPS (committed reference numbers: reruns
    /// the cases) and against published values (on a sweep's fits); prints
    /// the table and writes validation.md, validation.csv and a figure.
    /// Exit code 2 when a check fails.
    Validate {
        /// The quick suite (two LAMMPS cases at one seed, about a minute on
        /// 2 cores) instead of the full one (36 runs, about half an hour).
        #[arg(long)]
        quick: bool,
        /// Where the runs and the report go (default validation/report,
        /// where the last full report is committed, or, with --quick,
        /// validation/last-quick).
        #[arg(long)]
        out: Option<PathBuf>,
        /// The sweep directory of the published checks (default
        /// validation/paper/grid when it is there).
        #[arg(long)]
        sweep: Option<PathBuf>,
        /// A sweep directory for the seed checks: its runs that differ only
        /// in run.seed test the error bars (repeatable; default: the
        /// committed gain scans of validation/barostat/ that are here).
        #[arg(long = "seeds", value_name = "DIR")]
        seeds: Vec<PathBuf>,
        /// Concurrent runs (default: all cores).
        #[arg(long, default_value_t = 0)]
        jobs: usize,
        /// The groups whose failed checks make the exit code 2 (every
        /// failed check is reported either way). The default asks that the
        /// code be right: agree with LAMMPS and with the published limits
        /// of spheres. The paper's findings (`paper`), the seed check of
        /// the error bars (`seeds`) and the barostat's bias (`barostat`)
        /// are results, which a correct code may fail: name them to count
        /// them too.
        #[arg(long, value_delimiter = ',', default_value = "lammps,literature")]
        fail_on: Vec<CheckGroup>,
    },
    /// Recompute a finished run's steady-state statistics from its
    /// timeseries.csv with this version's estimators (steady window, error
    /// bars, drift, power balance) and print them; --write replaces its
    /// summary.json (run record and distributions kept). For runs made
    /// before an estimator changed.
    Summary {
        /// A run directory (with timeseries.csv and config.toml).
        dir: PathBuf,
        /// Replace DIR/summary.json with the recomputed statistics.
        #[arg(long)]
        write: bool,
        /// Print the recomputed summary.json instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Print the full default configuration as commented TOML.
    Config,
    /// Time the step on a steady sheared packing (prepared once, then timed).
    Bench {
        #[arg(long, default_value_t = 1000)]
        particles: usize,
        #[arg(long, default_value_t = 2.0)]
        aspect_ratio: f64,
        #[arg(long, default_value_t = 0.4)]
        friction: f64,
        #[arg(long, default_value_t = 0.1)]
        inertial_number: f64,
        /// Timed steps.
        #[arg(long, default_value_t = 5000)]
        steps: u64,
        /// Shear steps before timing.
        #[arg(long, default_value_t = 2000)]
        warmup: u64,
        /// Measure in full every this many steps, as a run does
        /// (`output.measure_every_steps`; 1: every step).
        #[arg(long, default_value_t = crate::config::DEFAULT_MEASURE_EVERY_STEPS,
              value_parser = clap::value_parser!(u64).range(1..))]
        measure_every: u64,
        /// Worker threads (0: all cores).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Timed repeats (the median is reported).
        #[arg(long, default_value_t = 1)]
        repeats: usize,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
        /// Also write the prepared packing as a LAMMPS data file (spheres).
        #[arg(long, value_name = "FILE")]
        lammps_data: Option<PathBuf>,
        /// Time the state of a checkpoint (a run directory or a .ckpt file)
        /// instead of preparing one: e.g. a large packing made once with
        /// `rodflow run`.
        #[arg(long, value_name = "CHECKPOINT")]
        state: Option<PathBuf>,
        /// Time with this fixed Verlet skin instead (in d; the list is
        /// rebuilt before timing, the skin does not adapt).
        #[arg(long, value_name = "D")]
        skin: Option<f64>,
        /// Time only this many neighbour-list rebuilds of the state (each
        /// a full cell search and history transfer), not steps.
        #[arg(long, value_name = "N")]
        rebuilds: Option<u64>,
    },
}

/// The range of inertial numbers the fits use.
#[derive(clap::Args, Debug)]
pub struct FitRange {
    /// Smallest I used in the fits.
    #[arg(long, default_value_t = 1e-3)]
    pub i_min: f64,
    /// Largest I used in the fits.
    #[arg(long, default_value_t = 1e-1)]
    pub i_max: f64,
    /// Fix the exponent beta instead of fitting it (e.g. 1 for few points).
    #[arg(long)]
    pub beta: Option<f64>,
}

impl FitRange {
    fn options(&self, quantities: Vec<String>) -> crate::analysis::FitOptions {
        let mut o = crate::analysis::FitOptions {
            i_min: self.i_min,
            i_max: self.i_max,
            beta: self.beta,
            ..Default::default()
        };
        if !quantities.is_empty() {
            o.quantities = quantities;
        }
        o
    }
}

pub fn main() -> ExitCode {
    quiet_broken_pipe();
    let cli = Cli::parse();
    match dispatch(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Interrupted(text)) => {
            eprintln!("{text}");
            ExitCode::from(130)
        }
        Err(Failure::Partial) => ExitCode::from(2),
        Err(Failure::Report(r)) => {
            eprintln!("{r:?}");
            ExitCode::FAILURE
        }
    }
}

/// The failed checks of the `fail_on` groups, and a line that says how many
/// failed in the others and why they do not count (none when none did).
fn counted_failures(
    checks: &[crate::validate::Check],
    fail_on: &[&str],
) -> (usize, Option<String>) {
    let failed = checks
        .iter()
        .filter(|c| c.outcome == crate::validate::Outcome::Fail);
    let counted = failed
        .clone()
        .filter(|c| fail_on.contains(&c.group))
        .count();
    let mut by_group: Vec<(&str, usize)> = Vec::new();
    for c in failed.filter(|c| !fail_on.contains(&c.group)) {
        match by_group.iter_mut().find(|(g, _)| *g == c.group) {
            Some((_, n)) => *n += 1,
            None => by_group.push((c.group, 1)),
        }
    }
    if by_group.is_empty() {
        return (counted, None);
    }
    let uncounted: usize = by_group.iter().map(|(_, n)| n).sum();
    let groups: Vec<String> = by_group
        .iter()
        .map(|(g, n)| format!("{n} of group {}", g.to_lowercase()))
        .collect();
    let all: Vec<String> = fail_on
        .iter()
        .chain(by_group.iter().map(|(g, _)| g))
        .map(|g| g.to_lowercase())
        .collect();
    let line = format!(
        "{uncounted} failed check{} ({}): results, not faults: the paper's findings the data \
         disagree with (validation/paper/README.md says which and why), the seed check of \
         the error bars (validation/seeds/README.md) or the barostat's bias \
         (validation/barostat/README.md); reported, not counted in the exit code \
         (--fail-on {} counts them)",
        if uncounted == 1 { "" } else { "s" },
        groups.join(", "),
        all.join(",")
    );
    (counted, Some(line))
}

/// `run --out DIR` into a directory that holds other files and no run
/// (no checkpoints, no config.toml) is refused: the run's files would be
/// mixed with the user's, and its outputs overwrite theirs by name.
fn refuse_foreign_directory(dir: &Path) -> Result<(), Report> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(()); // absent (created by the run) or unreadable (the run says)
    };
    let names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    let is_run = names
        .iter()
        .any(|n| n == "config.toml" || n == "checkpoints");
    if names.is_empty() || is_run {
        return Ok(());
    }
    let mut shown: Vec<&str> = names.iter().map(String::as_str).collect();
    shown.sort_unstable();
    shown.truncate(3);
    Err(miette!(
        help = "give a new or empty directory (or leave --out out: runs/NAME-NNN is made)",
        "--out {} is not empty and holds no run ({}{}): the run's files (config.toml, \
         timeseries.csv, summary.json, ...) would be written among them",
        dir.display(),
        shown.join(", "),
        if names.len() > 3 { ", ..." } else { "" }
    ))
}

/// `rodflow sweep FILE --dry-run | head`: when the reader of stdout has
/// gone, stop quietly (exit 141, as a Unix tool killed by SIGPIPE) instead
/// of panicking with a backtrace.
fn quiet_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let text = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if text.starts_with("failed printing to stdout") && text.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info);
    }));
}

enum Failure {
    Interrupted(String),
    /// Finished, but some of the work failed (a sweep's runs): exit code 2.
    Partial,
    Report(miette::Report),
}

impl From<miette::Report> for Failure {
    fn from(r: miette::Report) -> Self {
        Failure::Report(r)
    }
}

/// The main steady-state values of a summary, one per line, with their
/// error bars ("not measurable" where the window cannot give one).
fn summary_table(s: &crate::observe::summary_json::Summary) -> String {
    let w = &s.steady_window;
    let mut out = format!(
        "steady window: strain {:.2} to {:.2} ({} rows; {}{})\n",
        w.from_strain.get(),
        w.to_strain.get(),
        w.rows,
        w.method,
        if w.cut_at_half_the_run {
            "; cut at half the run: run longer"
        } else {
            ""
        }
    );
    // The quantities whose error bars the seed check tests.
    for &q in crate::validate::seeds::QUANTITIES {
        let c = s.column_named(q);
        let err = c.stderr.get();
        out.push_str(&format!(
            "{q:>12} = {:.6} {}\n",
            c.mean.get(),
            if err.is_finite() {
                format!("+- {err:.2e} (tau {:.1} rows)", c.tau_rows.get())
            } else {
                "(error not measurable in the window)".to_string()
            }
        ));
    }
    for d in &w.drift {
        out.push_str(&format!(
            "drift: {} {} -> {} ({:.1} standard errors)\n",
            d.column,
            crate::observe::summary::with_error(d.first_half.get(), d.first_half_stderr.get()),
            crate::observe::summary::with_error(d.second_half.get(), d.second_half_stderr.get()),
            d.sigmas.get()
        ));
    }
    if !w.drift_not_judged.is_empty() {
        out.push_str(&format!(
            "drift not judged (correlation time not measurable): {}\n",
            w.drift_not_judged.join(", ")
        ));
    }
    let b = &s.power_balance;
    out.push_str(&format!(
        "power balance residual: {:+.4} +- {:.4}\n",
        b.residual.get(),
        b.residual_stderr.get()
    ));
    out
}

fn dispatch(command: Command) -> Result<(), Failure> {
    match command {
        Command::Config => {
            print!("{}", template::default_toml());
            Ok(())
        }
        Command::Summary { dir, write, json } => {
            let summary =
                crate::observe::summary::restate(&dir).map_err(|e| miette::miette!("{e}"))?;
            if json {
                print!("{}", summary.to_json());
            } else {
                print!("{}", summary_table(&summary));
            }
            if write {
                let path = dir.join("summary.json");
                crate::io::write_atomic(&path, summary.to_json().as_bytes())
                    .map_err(|e| miette::miette!("writing {}: {e}", path.display()))?;
                eprintln!("wrote {}", path.display());
            }
            Ok(())
        }
        Command::Validate {
            quick,
            out,
            sweep,
            seeds,
            jobs,
            fail_on,
        } => {
            let out = out.unwrap_or_else(|| {
                PathBuf::from(if quick {
                    "validation/last-quick"
                } else {
                    "validation/report"
                })
            });
            let options = crate::validate::Options {
                quick,
                jobs,
                out: out.clone(),
                sweep,
                seeds,
            };
            let say = |s: &str| eprintln!("{s}");
            let checks = crate::validate::run(&options, &say).map_err(|e| miette!("{e}"))?;
            let title = if quick {
                "rodflow validate --quick"
            } else {
                "rodflow validate"
            };
            let written =
                crate::validate::report::write(&out, &checks, title).map_err(|e| miette!("{e}"))?;
            print!("{}", crate::validate::report::text(&checks));
            let (pass, fail, none) = crate::validate::report::counts(&checks);
            println!(
                "{pass} passed, {fail} failed, {none} without data; report in {}",
                written
                    .first()
                    .map_or(out.display().to_string(), |p| p.display().to_string())
            );
            let groups: Vec<&str> = fail_on.iter().map(|g| g.name()).collect();
            let (counted, uncounted) = counted_failures(&checks, &groups);
            if let Some(line) = uncounted {
                println!("{line}");
            }
            if counted > 0 {
                Err(Failure::Partial)
            } else {
                Ok(())
            }
        }
        Command::Run {
            config,
            out,
            set,
            quiet,
        } => {
            if let Err(e) = overrides::check_syntax(&set) {
                return Err(diagnostics::report(
                    &e,
                    &diagnostics::Source {
                        name: "the command line".to_string(),
                        text: "",
                        sets: &set,
                    },
                )
                .into());
            }
            let (text, stem, name) = match &config {
                Some(path) => (
                    std::fs::read_to_string(path)
                        .into_diagnostic()
                        .map_err(|e| e.wrap_err(format!("reading {}", path.display())))?,
                    path.file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or("run".into()),
                    path.display().to_string(),
                ),
                None => (
                    String::new(),
                    "default".to_string(),
                    "the built-in default".to_string(),
                ),
            };
            let cfg = overrides::resolve(&text, &set).map_err(|e| {
                diagnostics::report(
                    &e,
                    &diagnostics::Source {
                        name,
                        text: &text,
                        sets: &set,
                    },
                )
            })?;
            if let Some(dir) = &out {
                refuse_foreign_directory(dir)?;
            }
            let out =
                out.unwrap_or_else(|| crate::io::run_dir::fresh(&PathBuf::from("runs"), &stem));
            let mut monitor = progress::Terminal::new(quiet);
            let options = interruptible();
            let outcome = runner::run_with(&cfg, &out, &options, &mut monitor);
            finish(outcome, &out, quiet)
        }
        Command::Resume { dir, set, quiet } => {
            let mut monitor = progress::Terminal::new(quiet);
            let options = interruptible();
            let outcome = runner::resume(&dir, &set, &options, &mut monitor);
            if let Err(RunError::Config(e)) = &outcome {
                let text = toml_of_checkpoint(&dir);
                return Err(diagnostics::report(
                    e,
                    &diagnostics::Source {
                        name: format!("{}/config.toml", dir.display()),
                        text: &text,
                        sets: &set,
                    },
                )
                .into());
            }
            finish(outcome, &dir, quiet)
        }
        Command::Snapshot { from, out } => snapshot(&from, out),
        Command::Sweep {
            file,
            out,
            jobs,
            retry_failed,
            dry_run,
            quiet,
            task,
            of,
            stale_after,
            status,
            only,
        } => {
            if dry_run {
                return Ok(sweep::dry_run(&file, &only, task, of)?);
            }
            let stale_after = sweep::stale_after(stale_after)?;
            if status {
                return Ok(sweep::status(&file, out, stale_after)?);
            }
            let request = sweep::Request {
                file,
                out,
                jobs,
                retry_failed,
                quiet,
                task,
                of,
                stale_after,
                only,
                stop: interruptible().stop,
            };
            match sweep::sweep(request)? {
                sweep::Ended::Complete => Ok(()),
                sweep::Ended::WithFailures => Err(Failure::Partial),
                sweep::Ended::Interrupted => Err(Failure::Interrupted(String::new())),
            }
        }
        Command::Fit {
            dir,
            range,
            quantities,
        } => Ok(sweep::fit(&dir, &range.options(quantities))?),
        Command::Plot { dir, range } => Ok(sweep::plot(&dir, &range.options(Vec::new()))?),
        Command::Bench {
            particles,
            aspect_ratio,
            friction,
            inertial_number,
            steps,
            warmup,
            measure_every,
            threads,
            repeats,
            json,
            lammps_data,
            state,
            skin,
            rebuilds,
        } => {
            let workload = crate::bench::Workload {
                particles,
                aspect_ratio,
                friction,
                inertial_number,
                threads,
                warmup,
            };
            let state = match state {
                Some(from) => Some(load_checkpoint(&from)?.1.sim),
                None => None,
            };
            if let Some(s) = skin {
                if !(s > 0.0 && s <= 5.0) {
                    return Err(
                        miette!("--skin {s}: allowed is 0 < skin <= 5 (in units of d)").into(),
                    );
                }
            }
            bench(
                &workload,
                (state, skin, rebuilds),
                (steps, measure_every),
                repeats.max(1),
                json,
                lammps_data.as_deref(),
            )
        }
    }
}

fn bench(
    workload: &crate::bench::Workload,
    (state, skin, rebuilds): (Option<crate::Simulation>, Option<f64>, Option<u64>),
    (steps, measure_every): (u64, u64),
    repeats: usize,
    json: bool,
    lammps_data: Option<&Path>,
) -> Result<(), Failure> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(workload.threads)
        .build()
        .map_err(|e| miette!("thread pool: {e}"))?;
    pool.install(|| {
        let mut sim = match state {
            Some(sim) => {
                eprintln!(
                    "timing a checkpointed state of {} particles on {} threads",
                    sim.particles.len(),
                    rayon::current_num_threads()
                );
                sim
            }
            None => {
                eprintln!(
                    "preparing {} rods (alpha = {}, mu_p = {}, I = {}) and {} shear steps on {} threads",
                    workload.particles,
                    workload.aspect_ratio,
                    workload.friction,
                    workload.inertial_number,
                    workload.warmup,
                    rayon::current_num_threads()
                );
                workload.prepare().map_err(|e| miette!("{e}"))?
            }
        };
        if let Some(skin) = skin {
            sim.neighbours.skin = skin;
            sim.neighbours.skin_range = None;
            sim.neighbours.invalidate();
        }
        if let Some(path) = lammps_data {
            let config = workload.config().map_err(|e| miette!("{e}"))?;
            let params = path.with_extension("params");
            crate::bench::write_lammps_data(&sim, config.particles.density, path)
                .and_then(|_| crate::bench::write_lammps_parameters(&sim, &config, &params))
                .into_diagnostic()
                .map_err(|e| e.wrap_err(format!("writing {}", path.display())))?;
            eprintln!("wrote {} and {}", path.display(), params.display());
        }
        if let Some(count) = rebuilds {
            let mut times = Vec::new();
            for _ in 0..repeats {
                let start = std::time::Instant::now();
                for _ in 0..count {
                    sim.rebuild_neighbours().map_err(|e| miette!("{e}"))?;
                }
                times.push(start.elapsed().as_secs_f64());
            }
            times.sort_by(f64::total_cmp);
            let n = sim.particles.len();
            println!(
                "{n} particles, {count} rebuilds, {} threads: {:.3} us per particle per rebuild \
                 (median of {repeats}; {:.2} listed pairs per particle, skin {:.4} d)",
                rayon::current_num_threads(),
                1e6 * times[times.len() / 2] / (count.max(1) as f64 * n as f64),
                sim.neighbours.pairs.len() as f64 / n as f64,
                sim.neighbours.skin(),
            );
            return Ok(());
        }
        let mut reports = Vec::new();
        for _ in 0..repeats {
            reports.push(crate::bench::time(&mut sim, steps, measure_every).map_err(|e| miette!("{e}"))?);
        }
        reports.sort_by(|a, b| a.seconds.total_cmp(&b.seconds));
        let r = &reports[reports.len() / 2];
        if json {
            println!("{}", serde_json::to_string_pretty(r).expect("json"));
        } else {
            let t = &r.stage_seconds;
            println!(
                "{} particles, {} steps, {} threads: {:.3e} particle-steps/s ({:.3} us per particle-step)",
                r.particles, r.steps, r.threads, r.particle_steps_per_second, r.microseconds_per_particle_step
            );
            println!(
                "stages (s): forces {:.3}, neighbours {:.3} ({} rebuilds), integration {:.3}, box {:.3}, measurement {:.3}",
                t.forces, t.neighbours, r.rebuilds, t.integration, t.box_control, t.measurement
            );
            println!(
                "contacts {:.2} and listed pairs {:.2} per particle; memory {:.0} B/particle in the engine, {} resident",
                r.contacts_per_particle,
                r.pairs_per_particle,
                r.engine_bytes_per_particle,
                r.resident_bytes_per_particle
                    .map(|b| format!("{b:.0} B/particle"))
                    .unwrap_or("unknown".into())
            );
        }
        Ok(())
    })
}

/// Options whose stop flag is raised by SIGINT or SIGTERM; a second
/// signal exits at once.
fn interruptible() -> Options {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let installed = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            eprintln!("second interrupt: exiting without a checkpoint");
            std::process::exit(130);
        }
        eprintln!("interrupt: writing a checkpoint after this step (interrupt again to exit now)");
    });
    if let Err(e) = installed {
        eprintln!("warning: no signal handler ({e}): an interrupt will not write a checkpoint");
    }
    Options { stop: Some(stop) }
}

fn toml_of_checkpoint(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("config.toml")).unwrap_or_default()
}

fn finish(outcome: Result<Outcome, RunError>, out: &Path, quiet: bool) -> Result<(), Failure> {
    let outcome = match outcome {
        Ok(o) => o,
        Err(e @ RunError::Interrupted { .. }) => return Err(Failure::Interrupted(e.to_string())),
        Err(e) => return Err(miette!("{e}").into()),
    };
    if !quiet {
        let s = &outcome.summary;
        let get = |k: Column| s.column(k).mean.get();
        let err = |k: Column| s.column(k).stderr.get();
        let p = outcome.config.shear.pressure;
        // `+- ?` where the window was too short for an error bar.
        let pm = |mean: f64, e: f64, digits: usize| {
            if e.is_finite() {
                format!("{mean:.digits$} +- {e:.digits$}")
            } else {
                format!("{mean:.digits$} +- ? (too few rows for an error bar)")
            }
        };
        let from = s.run.averaged_from_strain.get();
        eprintln!(
            "steady state (strain >= {from:.2}): mu = {}, p_yy/p_y = {}, phi = {}, z = {}",
            pm(get(Column::mu), err(Column::mu), 4),
            pm(get(Column::p_yy) / p, err(Column::p_yy) / p, 4),
            pm(get(Column::phi), err(Column::phi), 4),
            pm(get(Column::z), err(Column::z), 3),
        );
        let strain = s.run.strain;
        let json = |x: f64| serde_json::json!(x);
        // Records of the first versions name no quantity: they targeted mu.
        let quantity = |e: &crate::observe::summary_json::PrecisionRecord| {
            if e.quantity.is_empty() {
                Column::mu.name().to_string()
            } else {
                e.quantity.clone()
            }
        };
        match &s.run.stopped {
            Some(Stopped::TargetStderr(e)) => eprintln!(
                "stopped at strain {strain:.2}: the standard error of {} reached run.target_stderr = {}",
                quantity(e),
                json(e.target_stderr)
            ),
            Some(Stopped::MaxStrain(e)) => {
                let mut why = Vec::new();
                if !e.error_judged {
                    why.push("its error is not measurable in the window".to_string());
                }
                if e.drifts {
                    why.push(format!("{} drifts within the window", quantity(e)));
                }
                if !e.unsettled.is_empty() {
                    why.push(format!(
                        "{} still drift or cannot be judged: the rods are still aligning",
                        e.unsettled.join(" and ")
                    ));
                }
                eprintln!(
                    "warning: stopped at run.max_strain = {strain:.2} before the standard error of {} \
                     ({}) reached run.target_stderr = {}{}",
                    quantity(e),
                    json(e.stderr.get()),
                    json(e.target_stderr),
                    if why.is_empty() {
                        String::new()
                    } else {
                        format!(" ({})", why.join("; "))
                    }
                )
            }
            _ => {}
        }
        if s.steady_window.cut_at_half_the_run {
            eprintln!(
                "warning: the start-up transient may be longer than half the run (MSER cut at its \
                 limit): extend it with `rodflow resume DIR --set run.strain=...`"
            );
        }
        let rate = s.particle_steps_per_second.finite().unwrap_or(0.0);
        if rate > 0.0 {
            eprintln!(
                "{rate:.3e} particle-steps per second; outputs in {}",
                out.display()
            );
        } else {
            eprintln!("outputs in {}", out.display());
        }
    }
    // The run's figures: a second or so, and what a user looks at first.
    match crate::plot::run::plot_run(out) {
        Ok(r) if !quiet => {
            if let Some(first) = r
                .written
                .iter()
                .find(|p| p.extension().is_some_and(|e| e == "png"))
            {
                eprintln!(
                    "figures in {} (e.g. {}); `rodflow plot {}` draws them again",
                    out.join("figures").display(),
                    first
                        .file_name()
                        .map_or(String::new(), |n| n.to_string_lossy().into_owned()),
                    out.display()
                );
            }
        }
        Ok(_) => {}
        Err(e) => eprintln!("warning: the run's figures were not drawn: {e}"),
    }
    println!("{}", out.display());
    Ok(())
}

/// The newest intact checkpoint of a run directory, or a checkpoint file.
fn load_checkpoint(from: &Path) -> Result<(PathBuf, RunState), Failure> {
    if from.is_dir() {
        let loaded = checkpoint::newest_valid::<RunState>(from)
            .ok_or_else(|| miette!("{} has no readable checkpoint", from.display()))?;
        for (p, why) in &loaded.skipped {
            eprintln!("warning: skipping checkpoint {}: {why}", p.display());
        }
        Ok((loaded.path, loaded.state))
    } else {
        let bytes = std::fs::read(from)
            .into_diagnostic()
            .map_err(|e| e.wrap_err(format!("reading {}", from.display())))?;
        let (_, state) = checkpoint::decode_checked::<RunState>(&bytes)
            .map_err(|e| miette!("{}: {e}", from.display()))?;
        Ok((from.to_path_buf(), state))
    }
}

fn snapshot(from: &Path, out: Option<PathBuf>) -> Result<(), Failure> {
    let (path, state) = load_checkpoint(from)?;
    let out = out.unwrap_or_else(|| {
        path.parent()
            .unwrap_or(Path::new("."))
            .join(format!("snapshot-{:012}.gsd", state.steps))
    });
    write_snapshot(&state.sim, &state.config, &out)
        .into_diagnostic()
        .map_err(|e| e.wrap_err(format!("writing {}", out.display())))?;
    println!("{}", out.display());
    Ok(())
}

/// One frame of `sim` as a GSD file.
pub fn write_snapshot(sim: &crate::Simulation, config: &Config, out: &Path) -> std::io::Result<()> {
    // Written beside the target and renamed: never a half-written file.
    let mut tmp = out.as_os_str().to_owned();
    tmp.push(".partial");
    let tmp = PathBuf::from(tmp);
    let mut w = trajectory::create(&tmp)?;
    w.write_frame(&trajectory::frame(sim, config, true))?;
    w.sync()?;
    drop(w);
    std::fs::rename(&tmp, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::{Check, Outcome, Reference, LAMMPS, PAPER};

    fn check(group: &'static str, outcome: Outcome) -> Check {
        Check {
            group,
            case: "c".into(),
            quantity: "mu".into(),
            value: 0.0,
            error: 0.0,
            reference: Reference::Range {
                low: 0.0,
                high: 1.0,
            },
            tolerance: 0.0,
            outcome,
            note: String::new(),
        }
    }

    /// `validate`'s exit code counts the code's own checks by default; the
    /// paper's failed findings are said to be results, with the flag that
    /// would count them.
    #[test]
    fn failed_findings_are_reported_as_results() {
        let checks = [
            check(LAMMPS, Outcome::Pass),
            check(PAPER, Outcome::Fail),
            check(PAPER, Outcome::Fail),
            check(crate::validate::seeds::SEEDS, Outcome::Fail),
        ];
        let default = [LAMMPS, crate::validate::LITERATURE];
        let (counted, line) = counted_failures(&checks, &default);
        assert_eq!(counted, 0);
        let line = line.expect("a line for the uncounted failures");
        assert!(
            line.starts_with(
                "3 failed checks (2 of group paper, 1 of group seeds): results, not faults"
            ),
            "{line}"
        );
        assert!(
            line.ends_with("(--fail-on lammps,literature,paper,seeds counts them)"),
            "{line}"
        );
        let (counted, line) = counted_failures(&checks, &[PAPER]);
        assert_eq!(counted, 2);
        assert!(line
            .unwrap()
            .starts_with("1 failed check (1 of group seeds): results"));
        let (counted, line) = counted_failures(&checks[..1], &default);
        assert_eq!((counted, line), (0, None));
    }
}
