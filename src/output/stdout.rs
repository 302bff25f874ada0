//! Standard output, written so a reader that goes away (`splash scenes | head -1`) or a full
//! disk (`> /dev/full`) is an outcome, not a panic: `println!` panics on any write error. The
//! first failure is kept; later lines are dropped; `main` reports it once at exit.

use std::io::{self, Write};
use std::sync::Mutex;

static FAILED: Mutex<Option<io::Error>> = Mutex::new(None);

fn failed() -> std::sync::MutexGuard<'static, Option<io::Error>> {
    FAILED.lock().unwrap_or_else(|e| e.into_inner())
}

/// Write one line to standard output; after a failed write, nothing more is written.
pub fn line(text: std::fmt::Arguments) {
    let mut failed = failed();
    if failed.is_some() {
        return;
    }
    let mut out = io::stdout().lock();
    if let Err(e) = writeln!(out, "{text}").and_then(|()| out.flush()) {
        *failed = Some(e);
    }
}

/// Why standard output could not be written, if it could not.
pub fn failure() -> Option<io::Error> {
    failed().take()
}

/// `println!` through [`line`].
#[macro_export]
macro_rules! outln {
    ($($t:tt)*) => {
        $crate::output::stdout::line(format_args!($($t)*))
    };
}
