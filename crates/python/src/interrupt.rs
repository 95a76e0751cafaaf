//! Ctrl-C during a long computation. Python runs signal handlers only on its main thread and
//! only when that thread holds the GIL, so the computation runs on a worker thread while the
//! calling thread, GIL released, wakes every few milliseconds to run the handlers; when one
//! raises (`KeyboardInterrupt`) it sets the stop flag the computation polls, waits for it to
//! stop at its next check, and raises the exception.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use pyo3::prelude::*;

use crate::errors::Failure;

/// How long a raised signal waits, at most, to be seen (the computation then stops at its
/// next check: a stylization's next iteration).
const POLL: Duration = Duration::from_millis(10);

/// The flag a computation polls: set once a signal handler raised.
pub struct Stop(AtomicBool);

impl Stop {
    /// Whether the computation should stop.
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Runs `work` with the GIL released, stopping it (through the [`Stop`] it polls) when a
/// signal handler raises; the handler's exception is then the result. Called from a thread
/// other than Python's main thread, no handler runs and `work` runs to its end.
pub fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&Stop) -> Result<T, Failure> + Send,
) -> Result<T, Failure> {
    py.detach(|| {
        let stop = Stop(AtomicBool::new(false));
        let mut raised = None;
        let out = std::thread::scope(|s| {
            let (done, finished) = mpsc::channel();
            let stop = &stop;
            let worker = s.spawn(move || {
                let out = work(stop);
                let _ = done.send(());
                out
            });
            while let Err(mpsc::RecvTimeoutError::Timeout) = finished.recv_timeout(POLL) {
                if raised.is_none()
                    && let Err(e) = Python::attach(|py| py.check_signals())
                {
                    raised = Some(e);
                    stop.0.store(true, Ordering::Relaxed);
                }
            }
            worker.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
        });
        match raised {
            Some(e) => Err(Failure::Python(e)),
            None => out,
        }
    })
}
