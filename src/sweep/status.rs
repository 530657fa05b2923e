//! `rodflow sweep DIR --status`: what a sweep directory's runs are doing,
//! read from its files (any host can ask, while workers run or after).

use super::claim::{self, ClaimRecord, Claims, Worker};
use super::disk::{self, Plan};
use super::spec::SweepSpec;
use super::Status;
use crate::error::DataError;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Duration;

/// One run as the directory shows it.
#[derive(Clone, Debug)]
pub struct RunStatus {
    pub name: String,
    pub status: Status,
    pub error: Option<String>,
    /// The live claim of a running run.
    pub claim: Option<ClaimRecord>,
    pub estimated_seconds: f64,
}

/// The whole directory.
#[derive(Clone, Debug)]
pub struct StatusReport {
    pub runs: Vec<RunStatus>,
    /// Estimated seconds of work left (at the measured one-core rates).
    pub left: f64,
    /// Estimated wall seconds left at the pace of the runs active now
    /// (NaN when no active run has made progress yet).
    pub eta: f64,
    /// Distinct workers holding runs now.
    pub workers: usize,
    pub stale_after: Duration,
}

/// `plan.json` with this version's configuration hashes, from the
/// directory's own `sweep.toml` when it plans the same runs: a plan written
/// by an older version holds that version's hashes, which a run's record
/// matches only through its config.toml read by the same version (the
/// configuration gains keys), so its finished runs would read as pending.
fn current_plan(dir: &Path, plan: Plan) -> Plan {
    let replanned = std::fs::read_to_string(dir.join("sweep.toml"))
        .ok()
        .and_then(|text| SweepSpec::parse(&text, "sweep.toml", dir).ok())
        .and_then(|spec| spec.plan().ok());
    match replanned {
        Some(runs)
            if runs.len() == plan.runs.len()
                && runs.iter().zip(&plan.runs).all(|(r, e)| r.name == e.name) =>
        {
            Plan::of(&runs, plan.threads_per_run)
        }
        _ => plan,
    }
}

/// Read the status of the sweep in `dir`.
pub fn read(dir: &Path, stale_after: Duration) -> Result<StatusReport, DataError> {
    let plan = current_plan(dir, Plan::read(dir)?);
    let claims = Claims::new(dir, Worker::this_process(), stale_after);
    let mut runs = Vec::new();
    let (mut left, mut pace) = (0.0, 0.0);
    let mut workers: Vec<String> = Vec::new();
    for entry in &plan.runs {
        let (status, error, held) = disk::status_of(dir, &entry.name, &entry.config_hash, &claims);
        let fraction = match (&held, status) {
            (_, Status::Done | Status::Failed) => 1.0,
            (Some(c), _) => c.fraction,
            // Interrupted: how far its last claim got.
            _ => claims.current(&entry.name).map_or(0.0, |c| c.fraction),
        };
        if !matches!(status, Status::Done | Status::Failed) {
            left += entry.estimated_seconds * (1.0 - fraction).max(0.0);
        }
        if let Some(c) = &held {
            let busy = c.heartbeat - c.since;
            if busy > 0.0 && c.fraction > c.start_fraction {
                pace += entry.estimated_seconds * (c.fraction - c.start_fraction) / busy;
            }
            if !workers.contains(&c.worker) {
                workers.push(c.worker.clone());
            }
        }
        runs.push(RunStatus {
            name: entry.name.clone(),
            status,
            error,
            claim: held,
            estimated_seconds: entry.estimated_seconds,
        });
    }
    Ok(StatusReport {
        runs,
        left,
        eta: if pace > 0.0 { left / pace } else { f64::NAN },
        workers: workers.len(),
        stale_after,
    })
}

/// `h:mm:ss` (`?` when unknown).
pub fn hms(seconds: f64) -> String {
    if !seconds.is_finite() || seconds < 0.0 {
        return "?".into();
    }
    let s = seconds.round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

impl StatusReport {
    pub fn count(&self, status: Status) -> usize {
        self.runs.iter().filter(|r| r.status == status).count()
    }

    /// The report as printed.
    pub fn render(&self, dir: &Path) -> String {
        let mut t = String::new();
        let _ = writeln!(
            t,
            "{}: {} runs: {} done, {} running, {} failed, {} interrupted, {} pending",
            dir.display(),
            self.runs.len(),
            self.count(Status::Done),
            self.count(Status::Running),
            self.count(Status::Failed),
            self.count(Status::Interrupted),
            self.count(Status::Pending),
        );
        let now = claim::now();
        let running: Vec<&RunStatus> = self
            .runs
            .iter()
            .filter(|r| r.status == Status::Running)
            .collect();
        if !running.is_empty() {
            let _ = writeln!(t, "running:");
            for r in running {
                let c = r.claim.as_ref().expect("a running run has a claim");
                // A run that has not reported progress yet is preparing (or
                // was just claimed): no "0 %".
                let done = if c.fraction > 0.0 {
                    format!("{:>4.0}%", 100.0 * c.fraction)
                } else {
                    "starting".to_string()
                };
                let _ = writeln!(
                    t,
                    "  {:<36} {done:>8}  on {} (pid {}), for {}, heartbeat {:.0} s ago",
                    r.name,
                    c.host,
                    c.pid,
                    hms(now - c.since),
                    (now - c.heartbeat).max(0.0),
                );
            }
        }
        for r in self.runs.iter().filter(|r| r.status == Status::Failed) {
            let _ = writeln!(
                t,
                "failed {}: {}",
                r.name,
                r.error.as_deref().unwrap_or("?")
            );
        }
        let interrupted: Vec<&str> = self
            .runs
            .iter()
            .filter(|r| r.status == Status::Interrupted)
            .map(|r| r.name.as_str())
            .collect();
        if !interrupted.is_empty() {
            let _ = writeln!(
                t,
                "interrupted (resumed from their checkpoints by the next worker): {}",
                interrupted.join(", ")
            );
        }
        // One time left: the measured pace where there is one, else the
        // cost model's estimate, and which of the two it is.
        let model = format!(
            "{} of one core at the rates measured on the development machine",
            hms(self.left)
        );
        let stale = self.stale_after.as_secs();
        let plural = if self.workers == 1 { "" } else { "s" };
        let _ = if self.left <= 0.0 {
            writeln!(t, "no work left")
        } else if self.workers == 0 {
            writeln!(
                t,
                "work left: {model}; no worker is active (claims stale after {stale} s)"
            )
        } else if self.eta.is_finite() {
            writeln!(
                t,
                "time left: about {} at the pace of the {} active worker{plural} (the cost \
                 model's estimate: {model}; claims stale after {stale} s)",
                hms(self.eta),
                self.workers,
            )
        } else {
            writeln!(
                t,
                "work left: {model}; the pace of the {} active worker{plural} is not known \
                 until a run reports progress (claims stale after {stale} s)",
                self.workers,
            )
        };
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(fraction: f64, eta: f64) -> StatusReport {
        let now = claim::now();
        StatusReport {
            runs: vec![RunStatus {
                name: "a".into(),
                status: Status::Running,
                error: None,
                claim: Some(ClaimRecord {
                    worker: "w".into(),
                    host: "h".into(),
                    pid: 1,
                    generation: 0,
                    since: now - 8.0,
                    heartbeat: now,
                    start_fraction: 0.0,
                    fraction,
                    released: None,
                }),
                estimated_seconds: 100.0,
            }],
            left: 100.0 * (1.0 - fraction),
            eta,
            workers: 1,
            stale_after: Duration::from_secs(120),
        }
    }

    #[test]
    fn one_time_left_and_no_question_marks() {
        let t = report(0.0, f64::NAN).render(Path::new("d"));
        assert!(t.contains("starting"), "{t}");
        assert!(!t.contains('?') && !t.contains(" 0%"), "{t}");
        assert!(t.contains("not known until a run reports progress"), "{t}");
        let t = report(0.5, 3600.0).render(Path::new("d"));
        assert!(t.contains("time left: about 1:00:00 at the pace"), "{t}");
        assert!(
            t.contains("the cost model's estimate: 0:00:50 of one core"),
            "{t}"
        );
        assert!(t.contains("50%"), "{t}");
    }
}
