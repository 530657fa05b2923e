//! One attempt at one run of a sweep: claim it, run or resume it, record
//! how it ended, let it go.

use super::{
    disk, Active, Attempt, Context, PlannedRun, Record, Shared, Status, SweepMonitor, RECORD,
};
use crate::config::keys::resumable_keys;
use crate::config::Config;
use crate::error::RunError;
use crate::io::{checkpoint, write_atomic};
use crate::runner::{self, state::RunState, Level, Monitor, Options, Progress};
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Try run `i`: skip it if it is settled or held by a live worker, else
/// claim it and execute it.
pub(super) fn attempt(cx: &Context, i: usize) -> Attempt {
    let run = &cx.runs[i];
    let dir = cx.out.join("runs").join(&run.name);
    let hash = disk::hash_of(&run.config);
    let settled = |retry: bool| match disk::settled(&dir, &hash) {
        Some((Status::Done, _)) => true,
        Some((Status::Failed, _)) => !retry,
        _ => false,
    };
    let retry = cx.retry_failed && !cx.retried.lock().expect("retried").contains(&i);
    if settled(retry) {
        return Attempt::Settled;
    }
    if let Some(version) = checkpoint::newer_format(&dir) {
        // Written by a newer rodflow: its record may name a configuration
        // this version hashes differently. Touch nothing.
        cx.monitor.message(
            &run.name,
            Level::Warning,
            &format!(
                "its checkpoints are of format {version}, written by a newer rodflow (this one \
                 reads {}): left as it is; run the sweep with that version",
                checkpoint::FORMAT_VERSION
            ),
        );
        return Attempt::Settled;
    }
    let claim = match cx.claims.try_claim(&run.name, 0.0) {
        Ok(Some(c)) => c,
        Ok(None) => return Attempt::Held,
        Err(e) => {
            cx.monitor.message(
                &run.name,
                Level::Warning,
                &format!("claiming the run: {e}; left to other workers"),
            );
            return Attempt::Settled;
        }
    };
    // Finished by another worker between the look and the claim?
    if settled(retry) {
        let _ = claim.release(1.0);
        return Attempt::Settled;
    }
    if retry {
        cx.retried.lock().expect("retried").push(i);
    }
    let stop = Arc::new(AtomicBool::new(cx.stop.load(Ordering::SeqCst)));
    let lost = Arc::new(AtomicBool::new(false));
    {
        let mut slots = cx.shared.slots.lock().expect("slots");
        let s = &mut slots[i];
        s.status = Status::Running;
        s.here = true;
        s.ran_here = true;
        s.start_fraction = 0.0;
        s.fraction = 0.0;
    }
    cx.shared.active.lock().expect("active").push(Active {
        slot: i,
        claim,
        stop: stop.clone(),
        lost: lost.clone(),
        last_beat: Instant::now(),
    });
    let (mut status, mut error) = execute(run, i, &dir, cx.threads, &stop, cx.shared, cx.monitor);
    let active = {
        let mut active = cx.shared.active.lock().expect("active");
        let k = active.iter().position(|a| a.slot == i).expect("registered");
        active.swap_remove(k)
    };
    if lost.load(Ordering::SeqCst) || active.claim.lost() {
        // The new owner records the run (the same result: runs are
        // deterministic); nothing of it is this worker's to write.
        log(&dir, "abandoned: another worker took the run over");
        cx.monitor.message(
            &run.name,
            Level::Warning,
            "another worker took this run over (this one missed its heartbeats \
             past the stale threshold): abandoned here, nothing recorded",
        );
        (status, error) = (Status::Running, None);
    } else {
        if let Some(e) = &error {
            cx.monitor.message(&run.name, Level::Failure, e);
        }
        if matches!(status, Status::Done | Status::Failed) {
            let record = Record {
                status,
                error: error.clone(),
                config_hash: hash.clone(),
            };
            let text = serde_json::to_string_pretty(&record).expect("json") + "\n";
            if let Err(e) = write_atomic(&dir.join(RECORD), text.as_bytes()) {
                cx.monitor
                    .message(&run.name, Level::Warning, &format!("writing {RECORD}: {e}"));
            }
        }
    }
    let fraction = {
        let mut slots = cx.shared.slots.lock().expect("slots");
        let s = &mut slots[i];
        s.here = false;
        s.status = status;
        s.error = error;
        if status == Status::Done {
            s.fraction = 1.0;
        }
        s.fraction
    };
    if let Err(e) = active.claim.release(fraction) {
        cx.monitor.message(
            &run.name,
            Level::Warning,
            &format!("releasing the claim: {e}"),
        );
    }
    Attempt::Ran
}

/// A line in the run's `log.txt`.
fn log(dir: &Path, text: &str) {
    if let Ok(mut f) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(dir.join("log.txt"))
    {
        let _ = writeln!(f, "{text}");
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
    fn message(&mut self, level: Level, text: &str) {
        if let Some(f) = &mut self.log {
            let _ = writeln!(f, "{}", level.render(text));
        }
        if level != Level::Info {
            self.sweep.message(self.name, level, text);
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
    resumable_keys()
        .iter()
        .filter_map(|key| {
            let (section, name) = key.split_once('.')?;
            let v = table.get(section)?.get(name)?;
            Some(format!("{key}={v}"))
        })
        .collect()
}

/// Run or resume `run` in `dir`: how it ended.
fn execute(
    run: &PlannedRun,
    slot: usize,
    dir: &Path,
    threads: usize,
    stop: &Arc<AtomicBool>,
    shared: &Shared,
    sweep: &dyn SweepMonitor,
) -> (Status, Option<String>) {
    let mut config = run.config.clone();
    config.run.threads = threads;
    let _ = std::fs::remove_file(dir.join(RECORD));
    let _ = std::fs::create_dir_all(dir);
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
        if checkpoint::list(dir).is_empty() {
            runner::run_with(&config, dir, &options, &mut monitor).map(|_| ())
        } else {
            same_run(dir, &config)?;
            runner::resume(dir, &resume_sets(&config), &options, &mut monitor).map(|_| ())
        }
    }));
    let (status, error) = match result {
        Ok(Ok(())) => (Status::Done, None),
        Ok(Err(RunError::Interrupted { .. })) => (Status::Interrupted, None),
        Ok(Err(e)) => (Status::Failed, Some(e.to_string())),
        Err(panic) => (
            Status::Failed,
            Some(format!(
                "panic: {}",
                crate::error::panic_message(panic.as_ref())
            )),
        ),
    };
    if let Some(e) = &error {
        monitor.message(Level::Failure, e);
    }
    (status, error)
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
