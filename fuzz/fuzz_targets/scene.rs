//! libFuzzer target: arbitrary bytes through the scene loader, validation, and the simulation
//! built and stepped once, by the very path the proptest in `tests/integration/fuzz_scene.rs`
//! drives (`tests/integration/fuzz_scene/path.rs`).
//! The input is a scene document, lossily UTF-8; lines `%set key=value` are `--set`s and a
//! line `%builtin NAME` loads a built-in scene instead (see `fuzz_path::input`). A panic or
//! a failed check of the promise there is a crash.
#![no_main]

use std::path::PathBuf;
use std::sync::LazyLock;

use libfuzzer_sys::fuzz_target;

#[path = "../../tests/integration/fuzz_scene/path.rs"]
mod fuzz_path;

/// Where an input with `--set`s is written to be loaded as a file: one per process, so that
/// parallel fuzzing jobs (`-jobs`, `-fork`) do not overwrite each other's.
static SCRATCH: LazyLock<PathBuf> =
    LazyLock::new(|| std::env::temp_dir().join(format!("splash-fuzz-{}.toml", std::process::id())));

fuzz_target!(|data: &[u8]| {
    fuzz_path::input(data, &SCRATCH);
});
