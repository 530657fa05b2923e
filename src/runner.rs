//! One shear run from a configuration: preparation, shear with the
//! time-series observer on its schedule, and the output files
//! (`config.toml`, `timeseries.csv`, `summary.json`) in the run directory.

use crate::config::{template, Config};
use crate::error::RunError;
use crate::io::write_atomic;
use crate::observe::{summary, Row, Sampler, COLUMNS};
use crate::prepare::{self, Compression};
use crate::sim::Simulation;
use serde_json::json;
use std::path::Path;
use std::time::Instant;

/// What a monitor (progress bar, log) is told during a run.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub strain: f64,
    pub target_strain: f64,
    pub mu: f64,
    pub p_yy: f64,
    pub particle_steps_per_second: f64,
    pub elapsed: f64,
}

impl Progress {
    pub fn fraction(&self) -> f64 {
        (self.strain / self.target_strain).clamp(0.0, 1.0)
    }

    /// Estimated seconds left.
    pub fn remaining(&self) -> f64 {
        let f = self.fraction();
        if f > 0.0 {
            self.elapsed * (1.0 - f) / f
        } else {
            f64::NAN
        }
    }
}

pub trait Monitor: Send {
    fn message(&mut self, text: &str);
    fn preparing(&mut self, _sim: &Simulation) {}
    fn shearing(&mut self, _progress: &Progress) {}
    fn finished(&mut self) {}
}

/// A monitor that says nothing.
pub struct Silent;
impl Monitor for Silent {
    fn message(&mut self, _text: &str) {}
}

/// Result of a finished run.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub rows: Vec<Row>,
    pub summary: serde_json::Value,
    pub simulation: Simulation,
}

/// Run `config` writing into `out` (created if missing), on a pool of
/// `run.threads` threads.
pub fn run(config: &Config, out: &Path, monitor: &mut dyn Monitor) -> Result<Outcome, RunError> {
    let threads = config.run.threads;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    pool.install(|| run_in_pool(config, out, monitor, pool.current_num_threads()))
}

fn run_in_pool(
    config: &Config,
    out: &Path,
    monitor: &mut dyn Monitor,
    threads: usize,
) -> Result<Outcome, RunError> {
    std::fs::create_dir_all(out).map_err(RunError::io(format!("creating {}", out.display())))?;
    let config_path = out.join("config.toml");
    write_atomic(&config_path, template::commented(config).as_bytes())
        .map_err(RunError::io(format!("writing {}", config_path.display())))?;
    let d = config.derived();
    monitor.message(&format!(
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

    let wall = Instant::now();
    let (mut sim, compression) = prepare::compressed_packing(config, |s| monitor.preparing(s))?;
    report_compression(monitor, &compression);
    prepare::start_shear(&mut sim, config);
    let prep_wall = wall.elapsed().as_secs_f64();

    let ts_path = out.join("timeseries.csv");
    let file = std::fs::File::create(&ts_path)
        .map_err(RunError::io(format!("creating {}", ts_path.display())))?;
    let mut csv = csv::Writer::from_writer(std::io::BufWriter::new(file));
    let csv_err = |e: csv::Error| RunError::Io {
        context: format!("writing {}", ts_path.display()),
        source: e.into(),
    };
    csv.write_record(COLUMNS).map_err(csv_err)?;

    let mut sampler = Sampler::default();
    let mut rows: Vec<Row> = Vec::new();
    let shear_wall = Instant::now();
    let n = sim.particles.len() as f64;
    while sim.step < d.shear_steps {
        sim.step()?;
        sampler.accumulate(&sim);
        if sim.step % d.sample_steps == 0 || sim.step == d.shear_steps {
            sim.check_health(0.5)?;
            let row = sampler.row(&sim, config);
            csv.write_record(row.iter().map(|v| v.to_string()))
                .map_err(csv_err)?;
            csv.flush()
                .map_err(RunError::io(format!("writing {}", ts_path.display())))?;
            let elapsed = shear_wall.elapsed().as_secs_f64();
            monitor.shearing(&Progress {
                strain: sim.strain,
                target_strain: config.run.strain,
                mu: row[column("mu")],
                p_yy: row[column("p_yy")],
                particle_steps_per_second: n * sim.step as f64 / elapsed.max(1e-9),
                elapsed,
            });
            rows.push(row);
        }
    }
    csv.flush()
        .map_err(RunError::io(format!("writing {}", ts_path.display())))?;
    drop(csv);
    monitor.finished();

    let shear_wall = shear_wall.elapsed().as_secs_f64();
    let mut summary = summary::averages(&rows, config.output.average_from * config.run.strain);
    let rate = n * sim.step as f64 / shear_wall;
    summary.insert(
        "run".into(),
        json!({
            "particles": sim.particles.len(),
            "steps": sim.step,
            "strain": sim.strain,
            "averaged_from_strain": config.output.average_from * config.run.strain,
            "shear_rate": d.shear_rate,
            "dt": d.dt,
            "threads": threads,
            "preparation_steps": compression.steps,
            "preparation_converged": compression.converged,
            "preparation_wall_time_s": prep_wall,
            "shear_wall_time_s": shear_wall,
            "wall_time_s": wall.elapsed().as_secs_f64(),
            "neighbour_builds": sim.neighbours.builds,
            "lost_contacts": sim.neighbours.lost_contacts,
            "stage_seconds": sim.timers,
        }),
    );
    summary.insert("wall_time_s".into(), json!(wall.elapsed().as_secs_f64()));
    summary.insert("particle_steps_per_second".into(), json!(rate));
    let summary = serde_json::Value::Object(summary);
    let summary_path = out.join("summary.json");
    let mut text = serde_json::to_string_pretty(&summary).expect("json");
    text.push('\n');
    write_atomic(&summary_path, text.as_bytes())
        .map_err(RunError::io(format!("writing {}", summary_path.display())))?;
    Ok(Outcome {
        rows,
        summary,
        simulation: sim,
    })
}

/// Index of a time-series column.
fn column(name: &str) -> usize {
    COLUMNS
        .iter()
        .position(|c| *c == name)
        .expect("known column")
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
    monitor.message(&text);
}
