//! Ctrl-C during `cubist run`: the first press asks the pipeline to stop before its next stage
//! or at the next stylize or refine iteration, so the stage in progress caches and writes
//! nothing and the command exits with status 130; a second press exits at once (a decimation
//! is not interrupted in the middle). Other commands keep the default: Ctrl-C ends them at
//! once, and their outputs appear only whole anyway.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

use signal_hook::consts::SIGINT;

/// The exit status of an interrupted command (128 + SIGINT, as a shell reports it).
pub const STATUS: u8 = 130;

static PRESSED: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// Installs the handler. If the operating system refuses it, Ctrl-C keeps its default (the
/// process ends at once), which loses nothing but the clean stop.
pub fn install() {
    let flag = PRESSED.get_or_init(|| Arc::new(AtomicBool::new(false)));
    // The conditional shutdown first: it exits when the flag is already set, that is on the
    // second press; the flag's own handler then sets it on the first.
    if signal_hook::flag::register_conditional_shutdown(SIGINT, i32::from(STATUS), Arc::clone(flag)).is_ok() {
        let _ = signal_hook::flag::register(SIGINT, Arc::clone(flag));
    }
}

/// Whether Ctrl-C was pressed since [`install`].
pub fn requested() -> bool {
    PRESSED.get().is_some_and(|f| f.load(Ordering::Relaxed))
}
