//! Helpers shared by the end-to-end tests. Each test file includes this module (`mod common;`)
//! and uses what it needs, so unused ones are allowed.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use assert_cmd::Command;

/// The `splash` binary with no device or ffmpeg chosen from the environment.
pub fn splash() -> Command {
    let mut c = Command::cargo_bin("splash").unwrap();
    c.env_remove("SPLASH_DEVICE").env_remove("SPLASH_FFMPEG");
    c
}

/// `splash render SCENE --frames F --width W --height H`: the small render most tests make; add
/// flags and `--out` to it.
pub fn render_small(scene: &str, frames: &str, width: &str, height: &str) -> Command {
    let mut c = splash();
    c.args([
        "render", scene, "--frames", frames, "--width", width, "--height", height,
    ]);
    c
}

/// The one line of a failed command's stderr, checked: no panic, one line, `splash: error: `.
pub fn one_line_error(output: &std::process::Output) -> String {
    let err = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one error line: {err}");
    assert!(err.starts_with("splash: error: "), "{err}");
    err
}

static GL: Mutex<()> = Mutex::new(());

/// One GL context at a time in a test binary: the tests compete for two cores with llvmpipe's
/// own threads. A test that panicked while holding it does not poison the others.
pub fn gl_lock() -> MutexGuard<'static, ()> {
    GL.lock().unwrap_or_else(|e| e.into_inner())
}

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The files of a folder (not subfolders), sorted by name.
pub fn files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| {
            d.map(|e| e.unwrap().path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Whether `tool -version` runs.
pub fn have(tool: &str) -> bool {
    std::process::Command::new(tool)
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Whether ffmpeg and ffprobe are installed; says so when not (CI installs them).
pub fn ffmpeg_present() -> bool {
    let ok = have("ffmpeg") && have("ffprobe");
    if !ok {
        eprintln!(
            "ffmpeg/ffprobe not installed: video encoding not tested here (CI installs them)"
        );
    }
    ok
}
