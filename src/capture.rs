//! Collects the messages the FMUs send to the importer's logger, per thread.
//!
//! The `fmi` crate forwards every fmi2CallbackLogger call to the `log` facade (target = the
//! instance name, module path `logger`). An FMU calls its logger synchronously from the thread
//! that made the FMI call, so a thread-local buffer gives each run of a parallel sweep exactly
//! its own messages: they become the "reason" of a failed run.

use std::cell::RefCell;
use std::sync::Once;

use log::{Level, LevelFilter, Log, Metadata, Record};

thread_local! {
    static MESSAGES: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

/// Keeps at most this many messages per thread, so a chatty FMU cannot grow memory unbounded.
const MAX_MESSAGES: usize = 64;

struct Capture;

impl Log for Capture {
    fn enabled(&self, metadata: &Metadata<'_>) -> bool {
        metadata.level() <= Level::Info
    }

    fn log(&self, record: &Record<'_>) {
        if record.module_path() == Some("logger") {
            // A message from an FMU: keep it for the run that is executing on this thread.
            MESSAGES.with(|m| {
                let mut m = m.borrow_mut();
                if m.len() < MAX_MESSAGES {
                    m.push(format!("[{}] {}", record.target(), record.args()));
                }
            });
        } else if record.level() <= Level::Warn {
            // The importer's own warnings and errors.
            eprintln!("{}: {}", record.level(), record.args());
        }
    }

    fn flush(&self) {}
}

static LOGGER: Capture = Capture;
static INSTALL: Once = Once::new();

/// Installs the capturing logger (once per process; later calls do nothing). If another
/// logger was installed first, messages go there instead and failure reasons only carry the
/// FMI status.
pub fn install() {
    INSTALL.call_once(|| {
        if log::set_logger(&LOGGER).is_ok() {
            log::set_max_level(LevelFilter::Info);
        }
    });
}

/// Forgets the messages collected on this thread (call before a run).
pub fn clear() {
    MESSAGES.with(|m| m.borrow_mut().clear());
}

/// Takes the messages collected on this thread since the last `clear`/`take`.
pub fn take() -> Vec<String> {
    MESSAGES.with(|m| std::mem::take(&mut *m.borrow_mut()))
}
