//! Hostile and careless input (issue 13): each case runs the release binary under a memory and
//! a time limit and must end refused with one line naming the key or flag, or finish within the
//! limits, with no input or other output changed. One case of each class; the classes and their
//! examples are in the issue.

mod common;

use common::{assert_refused, run_limited};

/// Address space for a refused case: far below what the unbounded inputs would take.
const MEM_MIB: u64 = 4096;
/// Seconds a refused case may take: it must fail before any real work.
const SECS: u64 = 30;

#[test]
fn a_bad_flag_value_is_refused_in_one_line_naming_its_key() {
    let dir = tempfile::tempdir().unwrap();
    let r = run_limited(
        dir.path(),
        &["render", "fountain", "--out", "o", "--width", "0"],
        MEM_MIB,
        SECS,
    );
    assert_refused(&r, "output.width");
}
