//! The cancellation check that long stages (resampling, the spline solve, the surface
//! build) ask between blocks of work; the job layer builds it from its progress callback.

/// Asked between blocks of work: answering false stops the work with a `Cancelled` error.
/// Copy and `Sync`, so parallel blocks share it; it is never asked per sample.
#[derive(Clone, Copy)]
pub struct Cancel<'a> {
    keep_going: Option<&'a (dyn Fn() -> bool + Sync)>,
}

impl<'a> Cancel<'a> {
    /// A check that never cancels.
    pub const NEVER: Cancel<'static> = Cancel { keep_going: None };

    /// A check that cancels once `keep_going` answers false.
    pub fn new(keep_going: &'a (dyn Fn() -> bool + Sync)) -> Self {
        Cancel {
            keep_going: Some(keep_going),
        }
    }

    /// True while the work should go on.
    #[inline]
    pub fn keep_going(&self) -> bool {
        self.keep_going.is_none_or(|f| f())
    }

    /// `Err(Cancelled)` once the work should stop.
    #[inline]
    pub fn check(&self) -> Result<(), Cancelled> {
        if self.keep_going() {
            Ok(())
        } else {
            Err(Cancelled)
        }
    }
}

impl std::fmt::Debug for Cancel<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.keep_going.is_some() {
            "Cancel(check)"
        } else {
            "Cancel(never)"
        })
    }
}

/// The work was stopped by its cancellation check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the work was cancelled")]
pub struct Cancelled;

#[cfg(test)]
pub(crate) mod test_support {
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A check that answers true `n` times, then false; `calls` counts every call.
    pub struct CancelAfter {
        pub n: usize,
        pub calls: AtomicUsize,
    }

    impl CancelAfter {
        pub fn new(n: usize) -> Self {
            CancelAfter {
                n,
                calls: AtomicUsize::new(0),
            }
        }

        pub fn keep_going(&self) -> bool {
            self.calls.fetch_add(1, Ordering::Relaxed) < self.n
        }

        pub fn calls(&self) -> usize {
            self.calls.load(Ordering::Relaxed)
        }
    }
}
