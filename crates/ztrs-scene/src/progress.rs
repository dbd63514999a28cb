//! Progress of long jobs, as the library functions report it: a job asks its [`Progress`] for one
//! [`Task`] per phase (a length and a name) and advances it from any thread. The driver draws bars
//! (`xtask` with indicatif); tests and library callers pass [`Silent`]. Progress never changes a result.

/// Where a long job reports what it is doing.
pub trait Progress: Send + Sync {
    /// A phase of `len` steps called `what` begins.
    fn task(&self, what: &str, len: u64) -> Box<dyn Task>;

    /// A line of its own, shown as it happens (what a job is about to do); nothing by default.
    fn note(&self, _line: &str) {}
}

/// One phase of a job: advanced from any thread, finished once.
pub trait Task: Send + Sync {
    /// `n` more steps are done.
    fn advance(&self, n: u64);
    /// A short note beside the count (the current file, a running score).
    fn message(&self, text: &str);
    /// The phase is over; its display is cleared.
    fn finish(&self);

    /// The phase's length is known only now (or changed); `done` steps are behind.
    fn restart(&self, _len: u64, _done: u64) {}

    /// A line shown above the phase's display while it runs (a validation result); nothing by
    /// default, and nothing where the display is hidden (no terminal).
    fn note(&self, _line: &str) {}
}

/// Progress that shows nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {
    fn task(&self, _what: &str, _len: u64) -> Box<dyn Task> {
        Box::new(Silent)
    }
}

impl Task for Silent {
    fn advance(&self, _n: u64) {}
    fn message(&self, _text: &str) {}
    fn finish(&self) {}
}
