//! `mpirun -n R rodflow sweep FILE --out DIR` (cargo feature `mpi`): rank 0
//! hands the runs out, longest first, to the ranks as they become free
//! (itself included); every rank runs one run at a time with the sweep's
//! `threads_per_run` threads. The claims and `runs.csv` work as for any
//! worker, so MPI ranks, job-array tasks and plain workers can share one
//! sweep directory, and rerunning the same command carries on.
//!
//! Only the thread that called [`run`] talks MPI (`MPI_THREAD_FUNNELED`):
//! the run threads hand their requests to it. Messages (tag
//! [`REQUEST`], rank > 0 to rank 0): `[leaving, run, attempt, run, attempt,
//! ...]`: the reports of the runs tried since the last request, and whether
//! the rank is stopping (SIGTERM) and only wants to be let go. Answer (tag
//! [`ANSWER`]): the next run, or -1: nothing more for this rank, which
//! then ends. Rank 0 ends once every rank has had its -1.

use super::work::{Attempt, Queue, WorkSource};
use super::{
    drive, prepare, Quiet, SweepError, SweepMonitor, SweepOptions, SweepOutcome, SweepSpec,
};
use ::mpi::topology::{Communicator, SimpleCommunicator};
use ::mpi::traits::*;
use std::path::Path;
use std::sync::{Condvar, Mutex};

const REQUEST: i32 = 11;
const ANSWER: i32 = 12;

/// Run the sweep as one rank of an MPI job.
pub fn run(
    spec: &SweepSpec,
    out: &Path,
    options: &SweepOptions,
    monitor: &dyn SweepMonitor,
) -> Result<SweepOutcome, SweepError> {
    let (universe, _) = ::mpi::initialize_with_threading(::mpi::Threading::Funneled)
        .ok_or_else(|| SweepError::Mpi("MPI was initialised already".into()))?;
    let world = universe.world();
    let (rank, size) = (world.rank() as usize, world.size() as usize);
    let runs = spec.plan()?;
    // Rank 0 makes the directory and the order; the others wait for it.
    let order = if rank == 0 {
        prepare(spec, &runs, out, options)
    } else {
        Ok(Vec::new())
    };
    let mut ok = order.is_ok() as i32;
    world.process_at_rank(0).broadcast_into(&mut ok);
    if ok == 0 {
        return match order {
            Err(e) => Err(e),
            Ok(_) => Err(SweepError::Mpi(
                "rank 0 could not prepare the sweep directory (see its message)".into(),
            )),
        };
    }
    let outcome = if rank == 0 {
        let hub = Hub {
            world: &world,
            queue: Mutex::new(Queue::new(order?)),
            let_go: Mutex::new(0),
            ranks: size,
        };
        drive(spec, &runs, out, options, monitor, &hub, Some(1), 0)
    } else {
        let rank_source = Rank {
            world: &world,
            state: Mutex::new(RankState::default()),
            changed: Condvar::new(),
        };
        drive(
            spec,
            &runs,
            out,
            options,
            &Quiet,
            &rank_source,
            Some(1),
            rank,
        )
    };
    // Every rank has finished with the directory before rank 0 returns
    // (and writes the final index).
    world.barrier();
    outcome
}

/// Rank 0: the queue, for its own run thread and for the other ranks.
struct Hub<'a> {
    world: &'a SimpleCommunicator,
    queue: Mutex<Queue>,
    /// Ranks that had their -1.
    let_go: Mutex<usize>,
    ranks: usize,
}

// SAFETY: `SimpleCommunicator` is not `Sync` because MPI calls from several
// threads at once need MPI_THREAD_MULTIPLE. The `world` of a `Hub` is used
// in `poll` only, and the sweep calls `poll` (and `finished`) from its
// driving thread alone (`sweep::drive`); the run threads reach the hub
// through `next` and `report`, which touch the `Mutex`ed queue and never the
// communicator. So at most one thread ever calls MPI through it.
unsafe impl Sync for Hub<'_> {}

impl WorkSource for Hub<'_> {
    fn next(&self) -> Option<usize> {
        self.queue.lock().expect("queue").pop()
    }

    fn report(&self, run: usize, attempt: Attempt) {
        self.queue.lock().expect("queue").report(run, attempt);
    }

    fn poll(&self, stopping: bool) {
        while let Some(status) = self.world.any_process().immediate_probe_with_tag(REQUEST) {
            let from = self.world.process_at_rank(status.source_rank());
            let (msg, _) = from.receive_vec_with_tag::<i64>(REQUEST);
            let leaving = msg.first().copied().unwrap_or(1) != 0;
            let mut queue = self.queue.lock().expect("queue");
            for pair in msg[1.min(msg.len())..].chunks_exact(2) {
                queue.report(pair[0] as usize, Attempt::from_code(pair[1]));
            }
            let answer = if leaving || stopping {
                None
            } else {
                queue.pop()
            };
            drop(queue);
            let answer = answer.map_or(-1, |i| i as i64);
            if answer < 0 {
                *self.let_go.lock().expect("let go") += 1;
            }
            from.send_with_tag(&answer, ANSWER);
        }
    }

    fn finished(&self, _stopping: bool) -> bool {
        *self.let_go.lock().expect("let go") + 1 >= self.ranks
    }
}

#[derive(Default)]
struct RankState {
    reports: Vec<i64>,
    /// A run thread waits for an answer.
    asking: bool,
    /// The request went out; the answer is awaited.
    sent: bool,
    answer: Option<i64>,
    /// Had its -1.
    let_go: bool,
}

/// A rank other than 0: asks rank 0 for each run.
struct Rank<'a> {
    world: &'a SimpleCommunicator,
    state: Mutex<RankState>,
    changed: Condvar,
}

// SAFETY: as for `Hub`: the communicator is used in `exchange` only, which
// `poll` and `finished` call, and the sweep calls those from its driving
// thread alone; the run threads (`next`, `report`) only wait on and change
// the `Mutex`/`Condvar` state. One thread calls MPI, and with the state's
// lock held.
unsafe impl Sync for Rank<'_> {}

impl WorkSource for Rank<'_> {
    fn next(&self) -> Option<usize> {
        let mut s = self.state.lock().expect("state");
        if s.let_go {
            return None;
        }
        s.asking = true;
        while s.answer.is_none() {
            s = self.changed.wait(s).expect("state");
        }
        let a = s.answer.take().expect("answer");
        s.asking = false;
        if a < 0 {
            s.let_go = true;
            None
        } else {
            Some(a as usize)
        }
    }

    fn report(&self, run: usize, attempt: Attempt) {
        let mut s = self.state.lock().expect("state");
        s.reports.extend([run as i64, attempt.code()]);
    }

    fn poll(&self, stopping: bool) {
        let mut s = self.state.lock().expect("state");
        let leaving = stopping || !s.asking;
        self.exchange(&mut s, leaving);
    }

    fn finished(&self, _stopping: bool) -> bool {
        // The run thread has ended: say goodbye (with the last reports)
        // unless rank 0 let this rank go already.
        let mut s = self.state.lock().expect("state");
        if !s.let_go {
            s.asking = true;
            self.exchange(&mut s, true);
        }
        s.let_go
    }
}

impl Rank<'_> {
    /// Send the pending request (`leaving`: only to be let go) and pick up
    /// the answer if it came.
    fn exchange(&self, s: &mut RankState, leaving: bool) {
        let root = self.world.process_at_rank(0);
        if s.asking && !s.sent && s.answer.is_none() {
            let mut msg = vec![leaving as i64];
            msg.append(&mut s.reports);
            root.send_with_tag(&msg[..], REQUEST);
            s.sent = true;
        }
        if s.sent && root.immediate_probe_with_tag(ANSWER).is_some() {
            let (a, _) = root.receive_with_tag::<i64>(ANSWER);
            s.sent = false;
            if a < 0 {
                s.let_go = true;
            }
            s.answer = Some(a);
            self.changed.notify_all();
        }
    }
}
