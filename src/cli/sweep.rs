//! `rodflow sweep`, `rodflow fit`, `rodflow plot`: the grid of runs, its
//! progress display and its error messages.

use super::progress::hms;
use crate::analysis::{fit_sweep, FitOptions};
use crate::config::overrides::{locate_key_path, locate_path};
use crate::error::ConfigError;
use crate::runner::Level;
use crate::sweep::{self, Overview, SpecError, Status, SweepMonitor, SweepOptions, SweepSpec};
use indicatif::{ProgressBar, ProgressStyle};
use miette::{miette, LabeledSpan, MietteDiagnostic, NamedSource, Report};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Progress of a sweep on stderr: a bar on a terminal, a line every 10 s
/// otherwise.
struct SweepTerminal {
    quiet: bool,
    bar: Option<ProgressBar>,
    last: Mutex<Option<Instant>>,
    /// Warnings already shown: the same advice for every run of a grid is
    /// printed once (each run's log.txt has all of them).
    shown: Mutex<std::collections::HashSet<String>>,
    /// Runs that warned of a drift (counted, not printed one by one: the
    /// `drift` column of runs.csv lists them).
    drifts: Mutex<std::collections::HashSet<String>>,
}

fn line(o: &Overview) -> String {
    let mut running: Vec<String> = o
        .running
        .iter()
        .take(4)
        .map(|(n, f)| format!("{n} {:.0}%", 100.0 * f))
        .collect();
    if o.running.len() > 4 {
        running.push(format!("+{} more", o.running.len() - 4));
    }
    let elsewhere = if o.elsewhere > 0 {
        format!(", {} elsewhere", o.elsewhere)
    } else {
        String::new()
    };
    // Until a run has reported its pace there is no time to show.
    let left = if o.remaining.is_finite() && o.remaining >= 0.0 {
        format!("{} left", hms(o.remaining))
    } else {
        "time left not yet measured".to_string()
    };
    format!(
        "{}/{} done, {} failed, running {} [{}]{elsewhere}, {left} ({} jobs x {} threads)",
        o.done,
        o.total,
        o.failed,
        o.running.len(),
        running.join(", "),
        o.jobs,
        o.threads_per_run
    )
}

impl SweepMonitor for SweepTerminal {
    fn update(&self, o: &Overview) {
        if self.quiet {
            return;
        }
        if let Some(bar) = &self.bar {
            bar.set_length(o.total as u64);
            bar.set_position((o.done + o.failed) as u64);
            bar.set_message(line(o));
            return;
        }
        let mut last = self.last.lock().expect("lock");
        if last.is_none_or(|t| t.elapsed() > Duration::from_secs(10)) {
            *last = Some(Instant::now());
            eprintln!("{}", line(o));
        }
    }

    fn message(&self, run: &str, level: Level, text: &str) {
        if level == Level::Drift {
            self.drifts.lock().expect("lock").insert(run.to_string());
            return;
        }
        if level == Level::Warning && !self.shown.lock().expect("lock").insert(text.to_string()) {
            return;
        }
        let text = format!("{run}: {}", level.render(text));
        match &self.bar {
            Some(b) => b.println(text),
            None => eprintln!("{text}"),
        }
    }
}

/// A sweep-file error as a diagnostic pointing into the sweep file.
fn spec_report(e: &SpecError, spec_text: &str, name: &str) -> Report {
    let at = |message: String, span: Option<std::ops::Range<usize>>, label: &str| {
        let mut d = MietteDiagnostic::new(message)
            .with_help("see the sweep-file format in README.md or examples/small-sweep.toml");
        if let Some(span) = span {
            d = d.with_label(LabeledSpan::at(span, label.to_string()));
            return Report::new(d)
                .with_source_code(NamedSource::new(name.to_string(), spec_text.to_string()));
        }
        Report::new(d)
    };
    match e {
        SpecError::Parse { message, span } => {
            at(format!("invalid sweep file {name}"), span.clone(), message)
        }
        SpecError::Value { path, message } => {
            let p: Vec<&str> = path.iter().map(String::as_str).collect();
            // An unknown key is blamed on its name, a bad value on the value.
            if message.starts_with("unknown key") {
                at(message.clone(), locate_key_path(spec_text, &p), "this key")
            } else {
                at(message.clone(), locate_path(spec_text, &p), "here")
            }
        }
        SpecError::Run { run, error } => {
            let key = match error {
                ConfigError::OutOfRange { key, .. } => Some(key.clone()),
                ConfigError::Override { arg, .. } => {
                    arg.split_once('=').map(|(k, _)| k.trim().to_string())
                }
                ConfigError::Parse { key, .. } => key.clone(),
            };
            // A `[sweep.vary]` value reaches the configuration as an
            // override, but the user wrote no `--set`: say it in the file's
            // terms (the message names the key).
            let text = match error {
                ConfigError::Override { message, .. } => format!("run {run}: {message}"),
                _ => format!("run {run}: {error}"),
            };
            // An unknown key is blamed on its name, a bad value on the value.
            let unknown = text.contains("unknown key");
            let find = if unknown {
                locate_key_path
            } else {
                locate_path
            };
            let span = key.and_then(|k| {
                let parts: Vec<&str> = k.split('.').collect();
                let mut vary = vec!["sweep", "vary"];
                vary.extend(&parts);
                // A `[[sweep.where]]` entry's setting, else the file's own.
                let in_where = || {
                    (0..)
                        .map(|i: usize| i.to_string())
                        .take_while(|i| {
                            locate_path(spec_text, &["sweep", "where", i.as_str()]).is_some()
                        })
                        .find_map(|i| {
                            let mut path = vec!["sweep", "where", i.as_str()];
                            path.extend(&parts);
                            find(spec_text, &path)
                        })
                };
                find(spec_text, &vary)
                    .or_else(|| find(spec_text, &["sweep", "vary", &k]))
                    .or_else(in_where)
                    .or_else(|| find(spec_text, &parts))
            });
            at(text, span, if unknown { "this key" } else { "this value" })
        }
        SpecError::Io { .. } => at(e.to_string(), None, ""),
    }
}

/// How `rodflow sweep` ended: exit code 0, 2 and 130.
pub enum Ended {
    Complete,
    WithFailures,
    Interrupted,
}

fn read_spec(file: &Path) -> Result<(SweepSpec, Vec<sweep::PlannedRun>, String, String), Report> {
    let text =
        std::fs::read_to_string(file).map_err(|e| miette!("reading {}: {e}", file.display()))?;
    let name = file.display().to_string();
    let dir = file.parent().unwrap_or(Path::new("."));
    let spec = SweepSpec::parse(&text, &name, dir).map_err(|e| spec_report(&e, &text, &name))?;
    let runs = spec.plan().map_err(|e| spec_report(&e, &text, &name))?;
    Ok((spec, runs, text, name))
}

/// `--only KEY=VALUE` options, checked against the sweep's axes.
fn parse_only(spec: &sweep::SweepSpec, only: &[String]) -> Result<Vec<sweep::spec::Only>, Report> {
    only.iter()
        .map(|o| spec.only(o).map_err(|e| miette!("{e}")))
        .collect()
}

fn describe_only(only: &[sweep::spec::Only]) -> String {
    only.iter()
        .map(|o| format!("{} = {}", o.key, o.value))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `rodflow sweep FILE --dry-run [--only KEY=VALUE] [--task K --of N]`:
/// the runs (of the shard, as a worker with the same arguments would take
/// them) and their estimated cost.
pub fn dry_run(
    file: &Path,
    only: &[String],
    task: Option<usize>,
    of: Option<usize>,
) -> Result<(), Report> {
    let (spec, runs, _, _) = read_spec(file)?;
    let only = parse_only(&spec, only)?;
    let shard =
        sweep::Shard::resolve(task, of, |v| std::env::var(v).ok()).map_err(|e| miette!("{e}"))?;
    let costs: Vec<f64> = runs
        .iter()
        .map(|r| sweep::cost::estimated_seconds(&r.config))
        .collect();
    let mine = sweep::in_shard(&costs, shard.map(|(s, _)| s));
    if let Some((s, from)) = shard {
        println!(
            "shard {} of {} (0-based, from {from}): {} of the {} runs",
            s.task,
            s.of,
            mine.len(),
            runs.len()
        );
    }
    let runs: Vec<_> = runs
        .into_iter()
        .enumerate()
        .filter(|(i, r)| mine.contains(i) && only.iter().all(|o| o.matches(r)))
        .map(|(_, r)| r)
        .collect();
    let (mut total, mut seconds) = (0.0, 0.0);
    println!(
        "{:<40} {:>9} {:>12} {:>14} {:>9}",
        "run", "particles", "shear steps", "particle-steps", "h:mm:ss"
    );
    for r in &runs {
        let d = r.config.derived();
        let cost = sweep::cost::particle_steps(&r.config);
        let time = sweep::cost::estimated_seconds(&r.config);
        total += cost;
        seconds += time;
        println!(
            "{:<40} {:>9} {:>12} {:>14.3e} {:>9}",
            r.name,
            r.config.particles.count,
            d.max_shear_steps,
            cost,
            hms(time)
        );
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "{} runs, {total:.3e} particle-steps of shear (plus preparation): roughly {} (h:mm:ss, \
         {:.0} core-hours) on one core at the rates measured per aspect ratio on the \
         development machine ({:.2} us per particle-step on average), {} on the {cores} cores here",
        runs.len(),
        hms(seconds),
        seconds / 3600.0,
        1e6 * seconds / total.max(1.0),
        hms(seconds / cores as f64),
    );
    if runs.iter().any(|r| r.config.run.target_stderr > 0.0) {
        println!(
            "(runs with run.target_stderr are counted to run.max_strain, the most they can take: \
             an upper bound)"
        );
    }
    Ok(())
}

/// What `rodflow sweep FILE` was asked.
pub struct Request {
    pub file: PathBuf,
    pub out: Option<PathBuf>,
    pub jobs: usize,
    pub retry_failed: bool,
    pub quiet: bool,
    pub task: Option<usize>,
    pub of: Option<usize>,
    pub stale_after: Duration,
    /// `--only KEY=VALUE`: only the runs with these varied values.
    pub only: Vec<String>,
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// `--stale-after SECONDS`, checked.
pub fn stale_after(seconds: f64) -> Result<Duration, Report> {
    if !(seconds.is_finite() && (1.0..=86400.0).contains(&seconds)) {
        return Err(miette!(
            "--stale-after {seconds}: allowed is 1 to 86400 seconds (a claim must outlive a few \
             heartbeats, at an eighth of it)"
        ));
    }
    Ok(Duration::from_secs_f64(seconds))
}

/// `rodflow sweep DIR --status` (or `FILE [--out DIR] --status`).
pub fn status(path: &Path, out: Option<PathBuf>, stale_after: Duration) -> Result<(), Report> {
    let dir = match out {
        Some(d) => d,
        None if path.is_dir() => path.to_path_buf(),
        None => sweep::default_dir(path),
    };
    let report = sweep::status::read(&dir, stale_after).map_err(|e| miette!("{e}"))?;
    print!("{}", report.render(&dir));
    Ok(())
}

/// Whether this process was started by an MPI launcher (`mpirun`, `srun`
/// with PMI/PMIx).
#[cfg(feature = "mpi")]
fn under_mpi() -> bool {
    [
        "OMPI_COMM_WORLD_SIZE",
        "PMI_SIZE",
        "PMIX_RANK",
        "MPI_LOCALNRANKS",
    ]
    .iter()
    .any(|v| std::env::var_os(v).is_some())
}

/// `rodflow sweep FILE`.
pub fn sweep(request: Request) -> Result<Ended, Report> {
    let Request {
        file,
        out,
        jobs,
        retry_failed,
        quiet,
        task,
        of,
        stale_after,
        only,
        stop,
    } = request;
    let (spec, runs, text, name) = read_spec(&file)?;
    let only = parse_only(&spec, &only)?;
    // The same slice when the command is given again.
    let again: String = only
        .iter()
        .map(|o| format!(" --only {}={}", o.key, o.value))
        .collect();
    let out = out.unwrap_or_else(|| sweep::default_dir(&file));
    let shard =
        sweep::Shard::resolve(task, of, |v| std::env::var(v).ok()).map_err(|e| miette!("{e}"))?;
    #[cfg(feature = "mpi")]
    let mpi = under_mpi();
    #[cfg(not(feature = "mpi"))]
    let mpi = false;
    // Only MPI rank 0 talks (the others' runs still log into their log.txt).
    let rank: usize = ["OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"]
        .iter()
        .find_map(|v| std::env::var(v).ok()?.parse().ok())
        .filter(|_| mpi)
        .unwrap_or(0);
    let quiet = quiet || rank != 0;
    if !quiet {
        let mut what = format!(
            "sweep {}: {} runs into {}",
            file.display(),
            runs.len(),
            out.display()
        );
        if let Some((s, from)) = shard {
            what += &format!(", shard {} of {} (0-based, from {from})", s.task, s.of);
        }
        if !only.is_empty() {
            let n = runs
                .iter()
                .filter(|r| only.iter().all(|o| o.matches(r)))
                .count();
            what += &format!(", only the {n} with {}", describe_only(&only));
        }
        if mpi {
            what += ", runs handed out over MPI by rank 0";
        }
        eprintln!("{what}");
    }
    let monitor = SweepTerminal {
        quiet,
        bar: (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::new(runs.len() as u64);
            b.set_style(ProgressStyle::with_template("{bar:30} {msg}").expect("template"));
            b
        }),
        last: Mutex::new(None),
        shown: Mutex::new(Default::default()),
        drifts: Mutex::new(Default::default()),
    };
    let options = SweepOptions {
        jobs,
        retry_failed,
        stop,
        shard: shard.map(|s| s.0),
        only,
        stale_after,
        #[cfg(feature = "mpi")]
        mpi,
    };
    let outcome = sweep::run_sweep(&spec, &out, &options, &monitor).map_err(|e| match e {
        sweep::SweepError::Spec(s) => spec_report(&s, &text, &name),
        other => miette!("{other}"),
    })?;
    if let Some(b) = &monitor.bar {
        b.finish_and_clear();
    }
    let done = outcome.count(Status::Done);
    let failed = outcome.count(Status::Failed);
    let elsewhere = outcome.count(Status::Running);
    if outcome.rank == 0 {
        let whose = match shard {
            Some((s, _)) => format!(" of shard {} of {}", s.task, s.of),
            None => String::new(),
        };
        println!(
            "{}: {done} of {} runs{whose} done, {failed} failed; index in {}",
            out.display(),
            outcome.runs.len(),
            out.join("runs.csv").display()
        );
        for (name, status, error) in &outcome.runs {
            if *status == Status::Failed {
                println!("  failed {name}: {}", error.as_deref().unwrap_or("?"));
            }
        }
        // All the directory's drifting runs (runs.csv), not only this
        // worker's; those it ran itself said so as they finished.
        let mine = monitor.drifts.lock().expect("lock").len();
        let drifts = crate::sweep::index::RunsTable::read(&out)
            .map(|t| t.done().filter(|r| !r.drift.is_empty()).count())
            .unwrap_or(mine);
        if drifts > 0 {
            println!(
                "{drifts} of the done runs drift within their steady window ({mine} of them run \
                 by this worker; the `drift` column of runs.csv says in what, each run's log.txt \
                 has the numbers): their error bars there are too small; run longer (raise \
                 run.strain in the sweep file and start it again)"
            );
        }
        if elsewhere > 0 && !outcome.interrupted {
            println!(
                "{elsewhere} runs are held by other workers; `rodflow sweep {} --status` shows them",
                out.display()
            );
        }
    }
    if outcome.interrupted {
        if outcome.rank == 0 {
            eprintln!(
                "interrupted: every running run wrote a checkpoint; `rodflow sweep {} --out {}{again}` goes on",
                file.display(),
                out.display()
            );
        }
        return Ok(Ended::Interrupted);
    }
    if outcome.rank != 0 {
        return Ok(if failed > 0 {
            Ended::WithFailures
        } else {
            Ended::Complete
        });
    }
    if failed > 0 {
        println!(
            "failed runs are skipped when the sweep is started again; add --retry-failed to run them again"
        );
    } else if done == outcome.runs.len() && shard.is_none() {
        println!("next: rodflow fit {0} && rodflow plot {0}", out.display());
    }
    Ok(if failed > 0 {
        Ended::WithFailures
    } else {
        Ended::Complete
    })
}

pub fn fit(dir: &Path, options: &FitOptions) -> Result<(), Report> {
    let fits = fit_sweep(dir, options).map_err(|e| miette!("{e}"))?;
    let ok = fits.iter().filter(|f| f.fit.is_some()).count();
    for f in &fits {
        let group: Vec<String> = f
            .labels
            .iter()
            .map(|(k, v)| format!("{}={v}", k.rsplit('.').next().unwrap_or(k)))
            .collect();
        let undetermined = if f.undetermined.is_empty() {
            String::new()
        } else {
            format!("  [not determined: {}]", f.undetermined.join("; "))
        };
        match &f.fit {
            Some(p) => println!(
                "{:<28} {:<10} X_c = {:.4} ± {:.4}, X_1 = {:.4} ± {:.4}, beta = {:.3} ± {:.3}, chi2/dof = {}, p = {:.3}{undetermined}",
                group.join(" "),
                f.quantity,
                p.x_c,
                p.x_c_err,
                p.x_1,
                p.x_1_err,
                p.beta,
                p.beta_err,
                if p.dof > 0 { format!("{:.2}/{}", p.chi2, p.dof) } else { "-".into() },
                p.p_value
            ),
            None => println!("{:<28} {:<10} no fit: {}", group.join(" "), f.quantity, f.reason.as_deref().unwrap_or("")),
        }
    }
    let undetermined = fits.iter().filter(|f| !f.undetermined.is_empty()).count();
    println!(
        "{ok} of {} fits written to {} and {}{}",
        fits.len(),
        dir.join("fits.csv").display(),
        dir.join("fits.json").display(),
        if undetermined > 0 {
            format!(
                "; {undetermined} of them not determined by the data (marked; drawn dashed, \
                 their limits left out): {}",
                crate::analysis::undetermined_advice(options)
            )
        } else {
            String::new()
        }
    );
    Ok(())
}

pub fn plot(dir: &Path, options: &FitOptions) -> Result<(), Report> {
    // A sweep has runs.csv; a run directory its time series.
    if !dir.join("runs.csv").exists() && !dir.join("timeseries.csv").exists() {
        return Err(miette!(
            help = "`rodflow plot` takes a sweep directory (the --out of `rodflow sweep`, with \
                    runs.csv) or a run directory (the --out of `rodflow run`, with timeseries.csv)",
            "{} has neither runs.csv nor timeseries.csv: nothing to plot{}",
            dir.display(),
            if dir.exists() {
                ""
            } else {
                " (it does not exist)"
            }
        ));
    }
    let report = if !dir.join("runs.csv").exists() && dir.join("timeseries.csv").exists() {
        crate::plot::run::plot_run(dir)
    } else {
        crate::plot::plot_sweep(dir, options)
    }
    .map_err(|e| miette!("{e}"))?;
    for s in &report.skipped {
        eprintln!("{s}");
    }
    for p in &report.written {
        println!("wrote {}", p.display());
    }
    Ok(())
}
