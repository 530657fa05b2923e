//! The operations of a run on their triggers, in the manner of HOOMD-blue's
//! writers and updaters: after each step of shear the run asks each
//! operation of its list, in order, whether its [`Trigger`] fires, and runs
//! those whose trigger does. The list ([`Operations::new`]):
//!
//! | operation | trigger | what it does |
//! |---|---|---|
//! | [`Accumulate`] | measured steps | the time-series sums and the distribution observers (`observe::observers`) |
//! | [`TimeSeries`] | rows | health check, a row of `timeseries.csv`, the progress line |
//! | [`StopRule`] | end of the schedule | finish, or go on by a block while mu's error bar exceeds `run.target_stderr` |
//! | [`Trajectory`] | start of shear, frames, the last step | a frame of `trajectory.gsd` |
//!
//! An operation that needs the full measurement of a step (stress tensor,
//! powers, contact sums: `contact::Measure::Full`) says so
//! ([`Operation::measures`]); the step is then measured in full. Writers
//! flush their files before each checkpoint ([`Operation::sync`]), so a
//! checkpoint never refers to data that is not on disk. A new writer is one
//! `impl Operation` and one [`Operations::add`] in [`Operations::new`]; a new distribution
//! observable is one `impl Observable` and one line of the observers'
//! registry.

use super::state::{RunState, Schedule};
use super::{Monitor, Progress};
use crate::error::RunError;
use crate::io::gsd::GsdWriter;
use crate::io::{trajectory, write_atomic};
use crate::observe::{col, Row, COLUMNS};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// When an operation runs, on the shear step counter of the run's
/// [`Schedule`] (intervals are counted from its start).
#[derive(Clone, Debug, PartialEq)]
pub enum Trigger {
    /// Every `sample_steps` (`output.sample_strain`): the time-series rows.
    Sample,
    /// Every `measure_steps` (`output.measure_every_steps`).
    Measure,
    /// Every `trajectory_steps` (`trajectory.every_strain`).
    Frame,
    /// The step that reaches the schedule's end (before the stop rule
    /// decides whether the run goes on).
    EndReached,
    /// The run's last step (after the stop rule).
    Finished,
    /// The start of shear (the end of the preparation), before any step
    /// of shear.
    ShearStart,
    /// Any of these.
    Any(Vec<Trigger>),
}

/// Where in the run a trigger is asked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Moment {
    ShearStart,
    /// After shear step `step`; `finished` once the stop rule has ended
    /// the run at it.
    Step {
        step: u64,
        finished: bool,
    },
}

impl Trigger {
    /// Whether the trigger fires at `at` on `schedule`.
    pub fn fires(&self, at: Moment, schedule: &Schedule) -> bool {
        let every = |period: u64, step: u64| (step - schedule.start) % period == 0;
        match (self, at) {
            (Trigger::Any(list), _) => list.iter().any(|t| t.fires(at, schedule)),
            (Trigger::ShearStart, Moment::ShearStart) => true,
            (_, Moment::ShearStart) => false,
            (Trigger::ShearStart, Moment::Step { .. }) => false,
            (Trigger::Sample, Moment::Step { step, .. }) => every(schedule.sample_steps, step),
            (Trigger::Measure, Moment::Step { step, .. }) => every(schedule.measure_steps, step),
            (Trigger::Frame, Moment::Step { step, .. }) => every(schedule.trajectory_steps, step),
            (Trigger::EndReached, Moment::Step { step, .. }) => step >= schedule.end,
            (Trigger::Finished, Moment::Step { finished, .. }) => finished,
        }
    }

    /// The rows of the time series: every sampling interval, and the end.
    pub fn rows() -> Self {
        Trigger::Any(vec![Trigger::Sample, Trigger::EndReached])
    }

    /// The measured steps: every `measure_steps`, and every row's step.
    pub fn measured() -> Self {
        Trigger::Any(vec![Trigger::Measure, Trigger::Sample, Trigger::EndReached])
    }
}

/// What an operation sees when it runs.
pub struct Context<'a> {
    pub state: &'a mut RunState,
    pub out: &'a Path,
    pub monitor: &'a mut dyn Monitor,
    /// The newest checkpoint, for the diagnosis of a blow-up.
    pub last_checkpoint: &'a Option<PathBuf>,
    /// Wall clock, shear step and strain at which this session's shear
    /// began.
    pub session: (Instant, u64, f64),
    /// Set by [`StopRule`] on the run's last step.
    pub finished: bool,
}

impl<'a> Context<'a> {
    pub fn new(
        state: &'a mut RunState,
        out: &'a Path,
        monitor: &'a mut dyn Monitor,
        last_checkpoint: &'a Option<PathBuf>,
        session: (Instant, u64, f64),
    ) -> Self {
        Context {
            state,
            out,
            monitor,
            last_checkpoint,
            session,
            finished: false,
        }
    }
}

/// An operation of the run (its trigger is given where it is registered,
/// [`Operations::add`]).
pub trait Operation: Send {
    /// Whether the steps it runs on must be measured in full.
    fn measures(&self) -> bool {
        false
    }
    fn run(&mut self, ctx: &mut Context<'_>) -> Result<(), RunError>;
    /// Flush what it has written (before each checkpoint and at the end).
    fn sync(&mut self) -> Result<(), RunError> {
        Ok(())
    }
}

/// The operations of a run with their triggers, in the order they run.
pub struct Operations {
    list: Vec<(Trigger, Box<dyn Operation>)>,
}

impl Operations {
    /// The list for `state` writing into `out`: a fresh run's files are
    /// created; a resumed run's are reopened as its checkpoint left them
    /// (the time series rewritten from its rows, the trajectory cut back to
    /// its length; a trajectory that cannot be restored starts again).
    pub fn new(
        out: &Path,
        state: &mut RunState,
        monitor: &mut dyn Monitor,
    ) -> Result<Self, RunError> {
        let mut ops = Self { list: Vec::new() };
        ops.add(Trigger::measured(), Accumulate);
        ops.add(Trigger::rows(), TimeSeries::open(out, &state.rows)?);
        ops.add(Trigger::EndReached, StopRule);
        if state.config.trajectory.enabled {
            let frames = Trigger::Any(vec![Trigger::ShearStart, Trigger::Frame, Trigger::Finished]);
            ops.add(frames, Trajectory::restore(out, state, monitor));
        }
        Ok(ops)
    }

    /// Register `op` to run, after those registered before it, whenever
    /// `trigger` fires.
    pub fn add(&mut self, trigger: Trigger, op: impl Operation + 'static) {
        self.list.push((trigger, Box::new(op)));
    }

    /// Whether shear step `step` must be measured in full.
    pub fn measured(&self, step: u64, schedule: &Schedule) -> bool {
        let at = Moment::Step {
            step,
            finished: false,
        };
        self.list
            .iter()
            .any(|(trigger, op)| op.measures() && trigger.fires(at, schedule))
    }

    /// Run the operations whose triggers fire at the start of shear.
    pub fn at_shear_start(&mut self, ctx: &mut Context<'_>) -> Result<(), RunError> {
        let Some(schedule) = ctx.state.schedule() else {
            debug_assert!(false, "the shear starts with its schedule");
            return Ok(());
        };
        for (trigger, op) in &mut self.list {
            if trigger.fires(Moment::ShearStart, &schedule) {
                op.run(ctx)?;
            }
        }
        Ok(())
    }

    /// Run the operations whose triggers fire after shear step `step`;
    /// true when the run finished at it.
    pub fn after_step(&mut self, step: u64, ctx: &mut Context<'_>) -> Result<bool, RunError> {
        for (trigger, op) in &mut self.list {
            // The schedule as it is now: the stop rule may move its end.
            let Some(schedule) = ctx.state.schedule() else {
                debug_assert!(false, "a shear step has its schedule");
                break;
            };
            let at = Moment::Step {
                step,
                finished: ctx.finished,
            };
            if trigger.fires(at, &schedule) {
                op.run(ctx)?;
            }
        }
        Ok(ctx.finished)
    }

    pub fn sync(&mut self) -> Result<(), RunError> {
        self.list.iter_mut().try_for_each(|(_, op)| op.sync())
    }
}

/// The time-series sums and the distribution observers, on the measured
/// steps.
pub struct Accumulate;

impl Operation for Accumulate {
    fn measures(&self) -> bool {
        true
    }
    fn run(&mut self, ctx: &mut Context<'_>) -> Result<(), RunError> {
        let state = &mut *ctx.state;
        state.sampler.accumulate(&state.sim);
        if let Some(shear) = state.phase.shear_mut() {
            shear.observers.observe(&state.sim, &state.config);
        }
        Ok(())
    }
}

/// `timeseries.csv`: on each row's step, the health check of the state,
/// the row (kept in the state too, for the summary and the checkpoint)
/// and the progress line.
pub struct TimeSeries {
    writer: csv::Writer<std::io::BufWriter<std::fs::File>>,
    path: PathBuf,
}

impl TimeSeries {
    /// Write the header and `rows` (a resumed run's), then append.
    fn open(out: &Path, rows: &[Row]) -> Result<Self, RunError> {
        let path = out.join("timeseries.csv");
        let io = |what: &str| RunError::io(format!("{what} {}", path.display()));
        let mut text = csv::Writer::from_writer(Vec::new());
        text.write_record(COLUMNS).expect("in memory");
        for row in rows {
            text.write_record(row.iter().map(|v| v.to_string()))
                .expect("in memory");
        }
        let bytes = text.into_inner().expect("in memory");
        write_atomic(&path, &bytes).map_err(io("writing"))?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(io("opening"))?;
        Ok(Self {
            writer: csv::Writer::from_writer(std::io::BufWriter::new(file)),
            path,
        })
    }

    /// Append a row, flushed at once.
    fn write(&mut self, row: &Row) -> Result<(), RunError> {
        self.writer
            .write_record(row.iter().map(|v| v.to_string()))
            .map_err(|e| RunError::Io {
                context: format!("writing {}", self.path.display()),
                source: e.into(),
            })?;
        self.sync()
    }
}

impl Operation for TimeSeries {
    fn measures(&self) -> bool {
        true
    }
    fn run(&mut self, ctx: &mut Context<'_>) -> Result<(), RunError> {
        let state = &mut *ctx.state;
        state.sim.check_health().map_err(|e| {
            super::blow_up(
                e,
                "shear",
                ctx.last_checkpoint,
                ctx.out,
                &state.sim,
                state.compression.as_ref(),
            )
        })?;
        let row = state.sampler.row(&state.sim, &state.config);
        self.write(&row)?;
        let end = state.schedule().map_or(state.sim.step, |s| s.end);
        let d = state.derived;
        let (started, step0, strain0) = ctx.session;
        let s = state.sim.step;
        let elapsed = started.elapsed().as_secs_f64();
        ctx.monitor.shearing(&Progress {
            strain: state.sim.strain,
            target_strain: state.sim.strain + end.saturating_sub(s) as f64 * d.shear_rate * d.dt,
            mu: row[col::mu],
            p_yy: row[col::p_yy],
            particle_steps_per_second: state.sim.particles.len() as f64 * (s - step0) as f64
                / elapsed.max(1e-9),
            elapsed,
            session_start_strain: strain0,
        });
        state.rows.push(row);
        Ok(())
    }
    fn sync(&mut self) -> Result<(), RunError> {
        self.writer
            .flush()
            .map_err(RunError::io(format!("writing {}", self.path.display())))
    }
}

/// At the end of the schedule: the run finishes, unless it stops on
/// `run.target_stderr`, mu's error bar is not there yet and strain is
/// left; then the schedule moves on by a block (`Schedule::extend`).
pub struct StopRule;

impl Operation for StopRule {
    fn run(&mut self, ctx: &mut Context<'_>) -> Result<(), RunError> {
        let state = &mut *ctx.state;
        let config = &state.config;
        let go_on = config.run.target_stderr > 0.0
            && !crate::observe::summary::Precision::of(&state.rows, config)
                .meets(config.run.target_stderr)
            && state
                .phase
                .shear_mut()
                .is_some_and(|s| s.schedule.extend(config, &state.derived, &state.sim));
        ctx.finished = !go_on;
        Ok(())
    }
}

/// `trajectory.gsd`: a frame at the start of shear, on the frame schedule
/// and of the final state.
pub struct Trajectory {
    writer: Option<GsdWriter>,
    path: PathBuf,
}

impl Trajectory {
    /// The writer of a resumed run, cut back to the checkpoint's frames;
    /// none yet for a fresh run (the first frame creates the file) or when
    /// the file cannot be restored (then a new trajectory starts).
    fn restore(out: &Path, state: &mut RunState, monitor: &mut dyn Monitor) -> Self {
        let path = out.join("trajectory.gsd");
        let writer = state.trajectory.as_ref().and_then(|gsd| {
            GsdWriter::restore(&path, gsd.clone())
                .map_err(|e| {
                    monitor.warn(&format!(
                        "cannot restore {} ({e}); starting a new trajectory",
                        path.display()
                    ))
                })
                .ok()
        });
        if writer.is_none() {
            state.trajectory = None;
        }
        Self { writer, path }
    }
}

impl Operation for Trajectory {
    fn run(&mut self, ctx: &mut Context<'_>) -> Result<(), RunError> {
        let path = &self.path;
        if self.writer.is_none() {
            let w = trajectory::create(path)
                .map_err(RunError::io(format!("creating {}", path.display())))?;
            self.writer = Some(w);
        }
        let w = self.writer.as_mut().expect("opened");
        let state = &mut *ctx.state;
        let first_frame = w.state().frames == 0;
        w.write_frame(&trajectory::frame(&state.sim, &state.config, first_frame))
            .map_err(RunError::io(format!("writing {}", path.display())))?;
        state.trajectory = Some(w.state().clone());
        Ok(())
    }
    fn sync(&mut self) -> Result<(), RunError> {
        match &self.writer {
            Some(w) => w
                .sync()
                .map_err(RunError::io(format!("writing {}", w.path().display()))),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schedule() -> Schedule {
        Schedule {
            start: 100,
            sample_steps: 10,
            measure_steps: 5,
            trajectory_steps: 20,
            end: 145,
        }
    }

    fn at(step: u64) -> Moment {
        Moment::Step {
            step,
            finished: false,
        }
    }

    #[test]
    fn triggers_count_from_the_start_of_the_schedule_and_fire_at_its_end() {
        let s = schedule();
        let fired = |t: &Trigger| {
            (100..=150)
                .filter(|&k| t.fires(at(k), &s))
                .collect::<Vec<_>>()
        };
        assert_eq!(fired(&Trigger::Sample), [100, 110, 120, 130, 140, 150]);
        assert_eq!(
            fired(&Trigger::rows()),
            [100, 110, 120, 130, 140, 145, 146, 147, 148, 149, 150]
        );
        assert_eq!(
            fired(&Trigger::measured()),
            [100, 105, 110, 115, 120, 125, 130, 135, 140, 145, 146, 147, 148, 149, 150]
        );
        assert_eq!(fired(&Trigger::Frame), [100, 120, 140]);
        assert!(!Trigger::Finished.fires(at(145), &s));
        let finished = Moment::Step {
            step: 145,
            finished: true,
        };
        assert!(Trigger::Finished.fires(finished, &s));
        assert!(Trigger::ShearStart.fires(Moment::ShearStart, &s));
        assert!(!Trigger::rows().fires(Moment::ShearStart, &s));
        assert!(
            Trigger::Any(vec![Trigger::Frame, Trigger::ShearStart]).fires(Moment::ShearStart, &s)
        );
    }
}
