//! The job queue behind a narrow trait (a shared broker could replace it). The local one
//! is a bounded in-memory FIFO of job ids: durability comes from the store, which the
//! queue is refilled from at start-up.

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex, MutexGuard};

/// The queue is at capacity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QueueFull;

pub trait JobQueue: Send + Sync {
    /// Adds a job at the back, unless the queue is full.
    fn push(&self, id: String) -> Result<(), QueueFull>;
    /// Adds a job found in the store at start-up: never refused.
    fn push_recovered(&self, id: String);
    /// The next job, waiting for one; None once the queue is closed.
    fn pop(&self) -> Option<String>;
    /// Drops a queued job (it was cancelled); true when it was there.
    fn remove(&self, id: &str) -> bool;
    fn len(&self) -> usize;
    /// Wakes every waiting `pop` with None.
    fn close(&self);
}

pub struct BoundedQueue {
    capacity: usize,
    state: Mutex<State>,
    ready: Condvar,
}

struct State {
    ids: VecDeque<String>,
    closed: bool,
}

impl BoundedQueue {
    pub fn new(capacity: usize) -> BoundedQueue {
        BoundedQueue {
            capacity,
            state: Mutex::new(State {
                ids: VecDeque::new(),
                closed: false,
            }),
            ready: Condvar::new(),
        }
    }

    fn state(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl JobQueue for BoundedQueue {
    fn push(&self, id: String) -> Result<(), QueueFull> {
        let mut s = self.state();
        if s.ids.len() >= self.capacity {
            return Err(QueueFull);
        }
        s.ids.push_back(id);
        self.ready.notify_one();
        Ok(())
    }

    fn push_recovered(&self, id: String) {
        self.state().ids.push_back(id);
        self.ready.notify_one();
    }

    fn pop(&self) -> Option<String> {
        let mut s = self.state();
        loop {
            if s.closed {
                return None;
            }
            if let Some(id) = s.ids.pop_front() {
                return Some(id);
            }
            s = self.ready.wait(s).unwrap_or_else(|e| e.into_inner());
        }
    }

    fn remove(&self, id: &str) -> bool {
        let mut s = self.state();
        let before = s.ids.len();
        s.ids.retain(|q| q != id);
        s.ids.len() != before
    }

    fn len(&self) -> usize {
        self.state().ids.len()
    }

    fn close(&self) {
        self.state().closed = true;
        self.ready.notify_all();
    }
}
