//! Which run a worker thread tries next: a queue of the runs still to do,
//! longest first, handed out in this process ([`Local`]) or by MPI rank 0
//! (`super::mpi`).

use std::collections::VecDeque;
use std::sync::Mutex;

/// What became of a run handed out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Attempt {
    /// This worker claimed and executed it (whatever the result).
    Ran,
    /// Another worker holds it: worth trying again later, in case that
    /// worker stops or dies.
    Held,
    /// Nothing to do: finished or failed meanwhile (or claiming failed).
    Settled,
}

impl Attempt {
    pub fn code(self) -> i64 {
        match self {
            Attempt::Ran => 0,
            Attempt::Held => 1,
            Attempt::Settled => 2,
        }
    }

    pub fn from_code(c: i64) -> Self {
        match c {
            0 => Attempt::Ran,
            1 => Attempt::Held,
            _ => Attempt::Settled,
        }
    }
}

/// The runs to try, in order. A run held by another worker goes to the
/// back; once the queue is empty those are tried again, as long as the
/// last pass ran something (so a worker does not spin on runs that live
/// workers hold, and exits instead).
#[derive(Debug, Default)]
pub struct Queue {
    order: VecDeque<usize>,
    held: Vec<usize>,
    ran_in_pass: bool,
}

impl Queue {
    pub fn new(order: Vec<usize>) -> Self {
        Queue {
            order: order.into(),
            ..Default::default()
        }
    }

    pub fn pop(&mut self) -> Option<usize> {
        if self.order.is_empty() && self.ran_in_pass && !self.held.is_empty() {
            self.order = std::mem::take(&mut self.held).into();
            self.ran_in_pass = false;
        }
        self.order.pop_front()
    }

    pub fn report(&mut self, run: usize, attempt: Attempt) {
        match attempt {
            Attempt::Ran => self.ran_in_pass = true,
            Attempt::Held => self.held.push(run),
            Attempt::Settled => {}
        }
    }
}

/// Hands out runs to the worker threads of this process.
pub trait WorkSource: Sync {
    /// The next run to try (an index into the plan); `None`: this worker
    /// thread is done. May block.
    fn next(&self) -> Option<usize>;
    /// What became of a run `next` gave.
    fn report(&self, run: usize, attempt: Attempt);
    /// Called every tick (~100 ms) by the thread that drives the sweep
    /// (where MPI talks).
    fn poll(&self, _stopping: bool) {}
    /// After the worker threads ended: whether the sweep's thread may
    /// return (MPI rank 0 waits until every rank has been let go).
    fn finished(&self, _stopping: bool) -> bool {
        true
    }
}

/// A queue in this process.
pub struct Local(pub Mutex<Queue>);

impl WorkSource for Local {
    fn next(&self) -> Option<usize> {
        self.0.lock().expect("queue").pop()
    }
    fn report(&self, run: usize, attempt: Attempt) {
        self.0.lock().expect("queue").report(run, attempt);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn held_runs_come_back_after_a_pass_that_ran_something() {
        let mut q = Queue::new(vec![3, 1, 2]);
        assert_eq!(q.pop(), Some(3));
        q.report(3, Attempt::Held);
        assert_eq!(q.pop(), Some(1));
        q.report(1, Attempt::Ran);
        assert_eq!(q.pop(), Some(2));
        q.report(2, Attempt::Settled);
        // 3 again: something ran since it was held.
        assert_eq!(q.pop(), Some(3));
        q.report(3, Attempt::Held);
        // Nothing ran in that pass: done.
        assert_eq!(q.pop(), None);
    }
}
