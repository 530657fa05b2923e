//! Claims: which worker runs which run of a sweep directory shared by many
//! worker processes, on any hosts (a shared filesystem such as NFS: no
//! shared memory, no `/proc` of the other hosts, no locks held by the
//! kernel).
//!
//! The claims of run `NAME` are the files `claims/NAME/G.json` of the sweep
//! directory, one per *generation* `G = 0, 1, 2, ...`; the largest `G` is
//! the current claim. A worker claims a run by creating the next
//! generation's file *exclusively* (a complete temporary file hard-linked
//! to its name, which fails if the name exists: atomic on local
//! filesystems and on NFS), so of two workers claiming at once exactly one
//! succeeds. It may do so only when there is no generation yet, or when
//! the current one is released or *stale*: its heartbeat is older than the
//! threshold ([`DEFAULT_STALE_AFTER`], `--stale-after`), or its owner is
//! a process of the same host that no longer exists (a worker killed on a
//! workstation is taken over at once, not after the threshold).
//!
//! Only the owner ever writes its generation's file: it refreshes the
//! heartbeat (and the run's progress) every [`heartbeat_interval`] by an
//! atomic replacement, and marks it released when the run ends (finished,
//! failed or interrupted with a checkpoint). Before each heartbeat it looks
//! for the next generation's file: if another worker took the run over
//! (this worker was stalled past the threshold: suspended, or its host cut
//! off), it has lost the claim and abandons the run without recording
//! anything. Runs are bit-for-bit deterministic, so whatever such a late
//! worker still writes before it notices (a checkpoint, a row) is the same
//! bytes the new owner writes.
//!
//! The files stay: they are the record of who ran what, when (`since` to
//! the last `heartbeat` or `released`).
//!
//! Staleness compares a heartbeat written by one host with the clock of
//! another: the hosts' clocks must agree to well within the threshold
//! (NTP does this on every cluster).

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// A claim whose heartbeat is older than this is taken over.
pub const DEFAULT_STALE_AFTER: Duration = Duration::from_secs(120);

/// How often a worker refreshes its claims: an eighth of the threshold
/// (at most 15 s), so that a few missed heartbeats (a busy file server)
/// do not make a live claim look stale.
pub fn heartbeat_interval(stale_after: Duration) -> Duration {
    (stale_after / 8).clamp(Duration::from_millis(100), Duration::from_secs(15))
}

/// Seconds since the Unix epoch.
pub fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// The name of this host (Linux: the kernel's; else `$HOSTNAME`).
pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown-host".into())
}

/// One worker process: `host:pid:start` is unique across a cluster.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Worker {
    pub host: String,
    pub pid: u32,
    pub id: String,
}

impl Worker {
    pub fn this_process() -> Self {
        let host = hostname();
        let pid = std::process::id();
        let start = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        Worker {
            id: format!("{host}:{pid}:{start:x}"),
            host,
            pid,
        }
    }
}

/// The content of `claims/NAME/G.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClaimRecord {
    pub worker: String,
    pub host: String,
    pub pid: u32,
    pub generation: u64,
    /// When the claim was made (seconds since the Unix epoch).
    pub since: f64,
    /// The owner's last sign of life.
    pub heartbeat: f64,
    /// Fraction of the run's shear done at `since` and at `heartbeat`.
    pub start_fraction: f64,
    pub fraction: f64,
    /// When the owner let the run go (finished, failed or interrupted).
    pub released: Option<f64>,
}

impl ClaimRecord {
    /// Neither released nor stale at `now`, as seen by `me`: a claim of a
    /// process of this host that no longer exists (killed) is dead at once
    /// (where `/proc` shows the processes).
    pub fn live(&self, now: f64, stale_after: Duration, me: &Worker) -> bool {
        if self.released.is_some() || now - self.heartbeat > stale_after.as_secs_f64() {
            return false;
        }
        let proc = Path::new("/proc");
        let gone = self.host == me.host
            && self.pid != me.pid
            && proc.join("self").exists()
            && !proc.join(self.pid.to_string()).exists();
        !gone
    }
}

/// The claims of one sweep directory, as seen by one worker.
#[derive(Clone, Debug)]
pub struct Claims {
    root: PathBuf,
    pub worker: Worker,
    pub stale_after: Duration,
}

/// A run this worker holds.
#[derive(Debug)]
pub struct Claim {
    dir: PathBuf,
    record: ClaimRecord,
}

fn generation_path(dir: &Path, g: u64) -> PathBuf {
    dir.join(format!("{g}.json"))
}

/// Every generation of the claims in `dir`, by increasing generation
/// (unreadable files are left out).
pub fn history(dir: &Path) -> Vec<ClaimRecord> {
    let mut gens: Vec<u64> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .filter_map(|e| {
                    let name = e.file_name().into_string().ok()?;
                    name.strip_suffix(".json")?.parse::<u64>().ok()
                })
                .collect()
        })
        .unwrap_or_default();
    gens.sort_unstable();
    gens.into_iter()
        .filter_map(|g| read(&generation_path(dir, g)))
        .collect()
}

fn read(path: &Path) -> Option<ClaimRecord> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

fn write_new(dir: &Path, record: &ClaimRecord, exclusive: bool) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(record).expect("json") + "\n";
    let path = generation_path(dir, record.generation);
    if !exclusive {
        return crate::io::write_atomic(&path, text.as_bytes());
    }
    // A complete file under a private name, then linked to the claim's
    // name: the link fails if the name exists, and a reader never sees the
    // claim half written.
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        record.generation,
        record.worker.replace([':', '/'], "_")
    ));
    std::fs::write(&tmp, text.as_bytes())?;
    let linked = std::fs::hard_link(&tmp, &path);
    let _ = std::fs::remove_file(&tmp);
    linked
}

impl Claims {
    pub fn new(sweep_dir: &Path, worker: Worker, stale_after: Duration) -> Self {
        Claims {
            root: sweep_dir.join("claims"),
            worker,
            stale_after,
        }
    }

    pub fn dir_of(&self, run: &str) -> PathBuf {
        self.root.join(run)
    }

    /// The current claim of `run`, if any.
    pub fn current(&self, run: &str) -> Option<ClaimRecord> {
        history(&self.dir_of(run)).pop()
    }

    /// Whether some worker holds `run` now (a live claim).
    pub fn held(&self, run: &str) -> Option<ClaimRecord> {
        self.current(run)
            .filter(|c| c.live(now(), self.stale_after, &self.worker))
    }

    /// Claim `run` if no live claim holds it; `Ok(None)` if one does (or
    /// another worker claimed it first).
    pub fn try_claim(&self, run: &str, fraction: f64) -> std::io::Result<Option<Claim>> {
        let dir = self.dir_of(run);
        std::fs::create_dir_all(&dir)?;
        let t = now();
        let generation = match history(&dir).pop() {
            None => 0,
            Some(c) if !c.live(t, self.stale_after, &self.worker) => c.generation + 1,
            Some(_) => return Ok(None),
        };
        // A generation file that exists but could not be read (being
        // written by hand, say) also blocks the claim: the link fails.
        let record = ClaimRecord {
            worker: self.worker.id.clone(),
            host: self.worker.host.clone(),
            pid: self.worker.pid,
            generation,
            since: t,
            heartbeat: t,
            start_fraction: fraction,
            fraction,
            released: None,
        };
        match write_new(&dir, &record, true) {
            Ok(()) => Ok(Some(Claim { dir, record })),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(None),
            Err(e) => Err(e),
        }
    }
}

impl Claim {
    pub fn record(&self) -> &ClaimRecord {
        &self.record
    }

    /// Has another worker taken the run over?
    pub fn lost(&self) -> bool {
        generation_path(&self.dir, self.record.generation + 1).exists()
    }

    /// Refresh the heartbeat with the run's progress. `Ok(false)`: the
    /// claim was lost (nothing written).
    pub fn beat(&mut self, fraction: f64) -> std::io::Result<bool> {
        if self.lost() {
            return Ok(false);
        }
        self.record.heartbeat = now();
        if fraction.is_finite() {
            self.record.fraction = fraction;
        }
        write_new(&self.dir, &self.record, false)?;
        Ok(true)
    }

    /// Let the run go (unless the claim was lost meanwhile).
    pub fn release(mut self, fraction: f64) -> std::io::Result<()> {
        if self.lost() {
            return Ok(());
        }
        let t = now();
        self.record.heartbeat = t;
        self.record.released = Some(t);
        if fraction.is_finite() {
            self.record.fraction = fraction;
        }
        write_new(&self.dir, &self.record, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn worker(name: &str) -> Worker {
        Worker {
            host: "h".into(),
            pid: 1,
            id: name.into(),
        }
    }

    #[test]
    fn one_claim_at_a_time_then_release_and_takeover() {
        let tmp = tempfile::tempdir().unwrap();
        let a = Claims::new(tmp.path(), worker("a"), Duration::from_secs(60));
        let b = Claims::new(tmp.path(), worker("b"), Duration::from_secs(60));
        let mut ca = a.try_claim("r", 0.0).unwrap().expect("free");
        assert!(b.try_claim("r", 0.0).unwrap().is_none(), "held by a");
        assert_eq!(b.held("r").unwrap().worker, "a");
        assert!(ca.beat(0.5).unwrap());
        ca.release(0.5).unwrap();
        assert!(b.held("r").is_none());
        let cb = b.try_claim("r", 0.5).unwrap().expect("released");
        assert_eq!(cb.record().generation, 1);
        let h = history(&a.dir_of("r"));
        assert_eq!(h.len(), 2);
        assert_eq!(h[0].fraction, 0.5);
        assert!(h[0].released.unwrap() <= h[1].since);
    }

    #[test]
    fn a_stale_claim_is_taken_over_and_its_owner_notices() {
        let tmp = tempfile::tempdir().unwrap();
        let a = Claims::new(tmp.path(), worker("a"), Duration::from_secs(60));
        let b = Claims::new(tmp.path(), worker("b"), Duration::from_secs(60));
        let mut ca = a.try_claim("r", 0.0).unwrap().unwrap();
        // Age a's heartbeat past the threshold.
        let path = generation_path(&a.dir_of("r"), 0);
        let mut rec = read(&path).unwrap();
        rec.heartbeat -= 61.0;
        std::fs::write(&path, serde_json::to_string(&rec).unwrap()).unwrap();
        assert!(b.held("r").is_none());
        let cb = b.try_claim("r", 0.0).unwrap().expect("stale");
        assert_eq!(cb.record().generation, 1);
        // a finds out, and writes nothing more.
        assert!(ca.lost());
        assert!(!ca.beat(0.9).unwrap());
        ca.release(0.9).unwrap();
        assert_eq!(read(&path).unwrap(), rec);
        assert_eq!(b.held("r").unwrap().worker, "b");
    }

    #[test]
    fn racing_claims_give_one_owner() {
        let tmp = tempfile::tempdir().unwrap();
        let won: usize = std::thread::scope(|s| {
            let handles: Vec<_> = (0..8)
                .map(|k| {
                    let p = tmp.path().to_path_buf();
                    s.spawn(move || {
                        let c = Claims::new(&p, worker(&format!("w{k}")), Duration::from_secs(60));
                        c.try_claim("r", 0.0).unwrap().is_some() as usize
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).sum()
        });
        assert_eq!(won, 1);
        assert_eq!(history(&tmp.path().join("claims/r")).len(), 1);
    }
}
