//! The end of a run: the steady window, the means with their errors, the
//! drift and order warnings, the distributions written, and
//! `summary.json` (`observe::summary_json::Summary`).

use super::state::RunState;
use super::{Level, Monitor, Outcome};
use crate::error::RunError;
use crate::io::write_atomic;
use crate::observe::summary_json::{RunRecord, Session as SessionRecord};
use crate::observe::{summary, Column, Summary};
use crate::prepare::Compression;
use std::path::Path;
use std::time::Instant;

/// This session of the run, for the summary's timings.
#[derive(Clone, Copy, Debug)]
pub struct Session {
    /// When the session began.
    pub wall: Instant,
    /// Shear step and total step at which it began.
    pub segment_start: (u64, u64),
    /// Wall clock, shear step and strain at its first shear step.
    pub shear_wall: Option<(Instant, u64, f64)>,
    pub threads: usize,
}

/// Write the summary of the finished run `state` into `out`.
pub fn summarise(
    state: RunState,
    out: &Path,
    session: &Session,
    monitor: &mut dyn Monitor,
) -> Result<Outcome, RunError> {
    let Session {
        wall,
        segment_start,
        shear_wall,
        threads,
    } = *session;
    let n = state.sim.particles.len() as f64;
    let config = &state.config;
    let sim = &state.sim;
    let window = summary::steady_window(&state.rows, config);
    let averaged_from = window.from_strain;
    let check = summary::drift(
        summary::kept(&state.rows, &window),
        config.particles.aspect_ratio,
    );
    let mut summary = summary::averages(&state.rows, &window, &check);
    for d in &check.drifts {
        monitor.message(
            Level::Drift,
            &format!(
                "{} drifts within the steady window: {} in its first half, {} in its second \
             ({:.1} standard errors apart); it wanders on times comparable to the run, so its \
             error bar is too small: run longer (`rodflow resume DIR --set run.strain=...`) or \
             compare seeds",
                d.column,
                summary::with_error(d.first.0, d.first.1),
                summary::with_error(d.second.0, d.second.1),
                d.sigmas
            ),
        );
    }
    let verdict = crate::observe::structure::ordered(
        summary.column(Column::q6).mean.get(),
        summary.column(Column::layering).mean.get(),
        sim.particles.len(),
    );
    if let Some(w) = &verdict {
        monitor.warn(w);
    }
    summary.ordered = verdict.is_some();
    if let Some(shear) = state.phase.shear() {
        let files = shear
            .observers
            .write(out, averaged_from, config)
            .map_err(RunError::io(format!(
                "writing the observables in {}",
                out.display()
            )))?;
        summary.distributions = Some(files);
    }
    let (shear_wall_s, shear_steps) = shear_wall
        .map(|(t, s0, _)| (t.elapsed().as_secs_f64(), sim.step - s0))
        .unwrap_or((0.0, 0));
    let rate = n * shear_steps as f64 / shear_wall_s.max(1e-9);
    let compression = state.compression.unwrap_or(Compression {
        steps: 0,
        time: 0.0,
        converged: false,
        pressure: f64::NAN,
        volume_fraction: f64::NAN,
    });
    let d = state.derived;
    summary.run = RunRecord {
        particles: sim.particles.len(),
        steps: sim.step,
        strain: sim.strain,
        averaged_from_strain: averaged_from.into(),
        shear_rate: d.shear_rate,
        dt: sim.dt,
        contact_stiffness: (config.contact.law != crate::config::LawKind::Linear)
            .then_some(d.stiffness),
        threads,
        preparation_steps: compression.steps,
        preparation_converged: compression.converged,
        neighbour_builds: sim.neighbours.builds,
        lost_contacts: sim.neighbours.lost_contacts,
        config_hash: format!("{:016x}", config.hash()),
        stopped: Some(summary::stop_reason(&state.rows, config)),
        this_session: SessionRecord {
            started_at_shear_step: segment_start.0,
            started_at_total_step: segment_start.1,
            shear_steps,
            shear_wall_time_s: shear_wall_s,
            wall_time_s: wall.elapsed().as_secs_f64(),
            stage_seconds: sim.timers,
        },
    };
    summary.particle_steps_per_second = rate.into();
    if shear_steps == 0 {
        // Nothing was sheared in this session (a finished run resumed):
        // keep the timing of the session that did the work.
        if let Some(old) = Summary::read(out) {
            summary.particle_steps_per_second = old.particle_steps_per_second;
            summary.run.this_session = old.run.this_session;
        }
    }
    let summary_path = out.join("summary.json");
    write_atomic(&summary_path, summary.to_json().as_bytes())
        .map_err(RunError::io(format!("writing {}", summary_path.display())))?;
    Ok(Outcome {
        rows: state.rows,
        summary,
        simulation: state.sim,
        config: config.clone(),
    })
}
