//! `rodflow sweep`, `rodflow fit`, `rodflow plot`: the grid of runs, its
//! progress display and its error messages.

use super::progress::hms;
use crate::analysis::{fit_sweep, FitOptions};
use crate::config::overrides::locate_path;
use crate::error::ConfigError;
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
    format!(
        "{}/{} done, {} failed, running {} [{}], {} left ({} jobs x {} threads)",
        o.done,
        o.total,
        o.failed,
        o.running.len(),
        running.join(", "),
        hms(o.remaining),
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

    fn message(&self, run: &str, text: &str) {
        if text.starts_with("warning") && !self.shown.lock().expect("lock").insert(text.to_string())
        {
            return;
        }
        let text = format!("{run}: {text}");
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
            at(message.clone(), locate_path(spec_text, &p), "here")
        }
        SpecError::Run { run, error } => {
            let key = match error {
                ConfigError::OutOfRange { key, .. } => Some(key.clone()),
                ConfigError::Override { arg, .. } => {
                    arg.split_once('=').map(|(k, _)| k.trim().to_string())
                }
                ConfigError::Parse { .. } => None,
            };
            let span = key.and_then(|k| {
                let parts: Vec<&str> = k.split('.').collect();
                let mut vary = vec!["sweep", "vary"];
                vary.extend(&parts);
                locate_path(spec_text, &vary)
                    .or_else(|| locate_path(spec_text, &["sweep", "vary", &k]))
                    .or_else(|| locate_path(spec_text, &parts))
            });
            at(format!("run {run}: {error}"), span, "this value")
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

/// Cost of a particle-step on one core against the aspect ratio, for the
/// estimate of `--dry-run`: `rodflow bench --particles 1000 --aspect-ratio A
/// --friction 0.4 --inertial-number 0.001 --threads 1 --steps 3000
/// --repeats 3` on the development machine (BENCHMARKS.md). `I = 1e-3`,
/// because the lowest inertial number dominates a grid's cost (100 times
/// the steps per strain of `I = 0.1`); at `I = 0.1` they are 5-15% higher
/// (more neighbour rebuilds), so the estimate of a grid is a few percent low.
const MEASURED_US_PER_PARTICLE_STEP: &[(f64, f64)] = &[
    (1.0, 0.169),
    (1.5, 0.241),
    (2.0, 0.253),
    (2.5, 0.268),
    (3.0, 0.275),
];

/// Seconds per particle-step at aspect ratio `alpha`: linear between the
/// measured points, the nearest end outside them.
fn seconds_per_particle_step(alpha: f64) -> f64 {
    let t = MEASURED_US_PER_PARTICLE_STEP;
    let us = match t.iter().position(|&(a, _)| a >= alpha) {
        Some(0) => t[0].1,
        None => t[t.len() - 1].1,
        Some(k) => {
            let ((a0, c0), (a1, c1)) = (t[k - 1], t[k]);
            c0 + (c1 - c0) * (alpha - a0) / (a1 - a0)
        }
    };
    us * 1e-6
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

/// `rodflow sweep FILE --dry-run`: the runs and their estimated cost.
pub fn dry_run(file: &Path) -> Result<(), Report> {
    let (_, runs, _, _) = read_spec(file)?;
    let (mut total, mut seconds) = (0.0, 0.0);
    println!(
        "{:<40} {:>9} {:>12} {:>14} {:>9}",
        "run", "particles", "shear steps", "particle-steps", "h:mm:ss"
    );
    for r in &runs {
        let d = r.config.derived();
        let cost = r.config.particles.count as f64 * d.shear_steps as f64;
        let time = cost * seconds_per_particle_step(r.config.particles.aspect_ratio);
        total += cost;
        seconds += time;
        println!(
            "{:<40} {:>9} {:>12} {:>14.3e} {:>9}",
            r.name,
            r.config.particles.count,
            d.shear_steps,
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
    Ok(())
}

/// `rodflow sweep FILE`.
pub fn sweep(
    file: &Path,
    out: Option<PathBuf>,
    jobs: usize,
    retry_failed: bool,
    quiet: bool,
    stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
) -> Result<Ended, Report> {
    let (spec, runs, text, name) = read_spec(file)?;
    let out = out.unwrap_or_else(|| {
        PathBuf::from("sweeps").join(
            file.file_stem()
                .map_or("sweep".into(), |s| s.to_string_lossy().into_owned()),
        )
    });
    if !quiet {
        eprintln!(
            "sweep {}: {} runs into {}",
            file.display(),
            runs.len(),
            out.display()
        );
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
    };
    let options = SweepOptions {
        jobs,
        retry_failed,
        stop,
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
    println!(
        "{}: {done} of {} runs done, {failed} failed; index in {}",
        out.display(),
        outcome.runs.len(),
        out.join("runs.csv").display()
    );
    for (name, status, error) in &outcome.runs {
        if *status == Status::Failed {
            println!("  failed {name}: {}", error.as_deref().unwrap_or("?"));
        }
    }
    if outcome.interrupted {
        eprintln!(
            "interrupted: every running run wrote a checkpoint; `rodflow sweep {} --out {}` goes on",
            file.display(),
            out.display()
        );
        return Ok(Ended::Interrupted);
    }
    if failed > 0 {
        println!(
            "failed runs are skipped when the sweep is started again; add --retry-failed to run them again"
        );
    } else if done == outcome.runs.len() {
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
        match &f.fit {
            Some(p) => println!(
                "{:<28} {:<10} X_c = {:.4} ± {:.4}, X_1 = {:.4} ± {:.4}, beta = {:.3} ± {:.3}, chi2/dof = {}, p = {:.3}",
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
    println!(
        "{ok} of {} fits written to {} and {}",
        fits.len(),
        dir.join("fits.csv").display(),
        dir.join("fits.json").display()
    );
    Ok(())
}

pub fn plot(dir: &Path, options: &FitOptions) -> Result<(), Report> {
    let report = crate::plot::plot_sweep(dir, options).map_err(|e| miette!("{e}"))?;
    for s in &report.skipped {
        eprintln!("{s}");
    }
    for p in &report.written {
        println!("wrote {}", p.display());
    }
    Ok(())
}
