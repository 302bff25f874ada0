//! What splash prints: standard output, written so a reader that goes away (`splash scenes |
//! head -1`) or a full disk (`> /dev/full`) is an outcome, not a panic (`println!` panics on any
//! write error), and the messages on stderr, each escaped to one line ([`one_line`]) and written
//! the same way (`eprintln!` panics too: `2>/dev/full` ended a finished render with exit 101).
//! The first failure of stdout is kept; later lines are dropped; `main` reports it once at exit.
//! A standard output closed before the start (`>&-`) is a failure too, though every write
//! "succeeds". A failed stderr is kept as a flag: there is nowhere left to say it, and `main`
//! turns a success into an error exit, since a summary or a warning asked for was lost.

use std::io::{self, Write};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

static FAILED: Mutex<Option<io::Error>> = Mutex::new(None);

fn failed() -> std::sync::MutexGuard<'static, Option<io::Error>> {
    FAILED.lock().unwrap_or_else(|e| e.into_inner())
}

static CLOSED_AT_START: AtomicBool = AtomicBool::new(false);
static ERR_CLOSED_AT_START: AtomicBool = AtomicBool::new(false);

/// Notes whether standard output (fd 1) or standard error (fd 2) is closed. Rust's runtime
/// opens `/dev/null` on a closed fd 0-2 before `main`, after which a closed stream swallows
/// every line with success and cannot be told from a chosen `> /dev/null`; so the binary calls
/// this from a constructor that runs before the runtime (`main.rs`). Called later, it sees the
/// runtime's `/dev/null`.
pub fn probe_closed() {
    // SAFETY: F_GETFD only asks whether fd 1 is open; it touches no memory of ours.
    if unsafe { libc::fcntl(libc::STDOUT_FILENO, libc::F_GETFD) } == -1 {
        CLOSED_AT_START.store(true, Ordering::Relaxed);
    }
    // SAFETY: as above, for fd 2: a stderr closed with `2>&-` loses every message.
    if unsafe { libc::fcntl(libc::STDERR_FILENO, libc::F_GETFD) } == -1 {
        ERR_CLOSED_AT_START.store(true, Ordering::Relaxed);
    }
}

/// Whether standard output was closed when the process started ([`probe_closed`]).
pub fn closed_at_start() -> bool {
    CLOSED_AT_START.load(Ordering::Relaxed)
}

/// Write one line to standard output; after a failed write, nothing more is written.
pub fn line(text: std::fmt::Arguments) {
    static CHECKED: std::sync::Once = std::sync::Once::new();
    let mut failed = failed();
    CHECKED.call_once(|| {
        if CLOSED_AT_START.load(Ordering::Relaxed) {
            *failed = Some(io::Error::other(
                "it is closed (`>&-`), so what was asked for there would be lost",
            ));
        }
    });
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

static ERR_FAILED: AtomicBool = AtomicBool::new(false);

/// Write one message to standard error, escaped to one line ([`one_line`]).
pub fn err_line(text: &str) {
    err_raw(format_args!("{}", one_line(text)));
}

/// Write `text` and a newline to standard error as it is: a table of several lines, or a line
/// that starts by ending the progress bar's. A failed write is kept ([`err_failed`]).
pub fn err_raw(text: std::fmt::Arguments) {
    if ERR_CLOSED_AT_START.load(Ordering::Relaxed) {
        ERR_FAILED.store(true, Ordering::Relaxed);
        return;
    }
    let mut err = io::stderr().lock();
    if writeln!(err, "{text}").and_then(|()| err.flush()).is_err() {
        ERR_FAILED.store(true, Ordering::Relaxed);
    }
}

/// Whether a message could not be written to standard error.
pub fn err_failed() -> bool {
    ERR_FAILED.load(Ordering::Relaxed)
}

/// `eprintln!` through [`err_line`]: one line, escaped, and no panic when stderr fails.
#[macro_export]
macro_rules! errln {
    ($($t:tt)*) => {
        $crate::output::stdout::err_line(&format!($($t)*))
    };
}

/// `println!` through [`line()`].
#[macro_export]
macro_rules! outln {
    ($($t:tt)*) => {
        $crate::output::stdout::line(format_args!($($t)*))
    };
}

/// Runs of digits longer than this are shortened in a message: no real path or count has them,
/// while an f64 such as `--fps 1e300` prints as 301 digits.
const MAX_DIGITS: usize = 32;

/// `text` as one line a reader can take in: each control character a value brought in (a
/// newline or tab in `--out`, an escape in `SPLASH_DEVICE`) written as Rust writes it in a
/// string (`\n`, `\t`, `\u{1b}`), so a message stays one line and cannot move the cursor;
/// and a run of more than 32 digits cut to its first 8 and its length.
pub fn one_line(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if c.is_ascii_digit() {
            let mut run = String::from(c);
            while let Some(&d) = chars.peek().filter(|d| d.is_ascii_digit()) {
                run.push(d);
                chars.next();
            }
            if run.len() > MAX_DIGITS {
                out += &format!("{}… ({} digits)", &run[..8], run.len());
            } else {
                out += &run;
            }
        } else if c.is_control() {
            out.extend(c.escape_debug());
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::one_line;

    #[test]
    fn control_characters_are_escaped_and_long_numbers_cut() {
        assert_eq!(
            one_line("a\nb\tc\u{1b}[2Jd\re\0"),
            "a\\nb\\tc\\u{1b}[2Jd\\re\\0"
        );
        assert_eq!(
            one_line("frame_00012.png, 1e300 ok"),
            "frame_00012.png, 1e300 ok"
        );
        let long = format!("--fps 1{} is outside", "0".repeat(300));
        assert_eq!(one_line(&long), "--fps 10000000… (301 digits) is outside");
        let edge = "9".repeat(32);
        assert_eq!(one_line(&edge), edge);
        assert_eq!(one_line("é ü ✓ →"), "é ü ✓ →");
    }
}
