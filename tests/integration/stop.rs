//! Stopping a run: SIGTERM ends it at once wherever it is (a scene file that blocks, one long
//! pressure solve, a frame of a million substeps, `simulate`), exit 130, with whole files and no
//! lock left behind. (SIGINT, and resuming after it, are in `resume`.)

use std::io::Read;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::common;

/// Start `splash args…` in `dir`, send SIGTERM after `after`, and return its exit code (minus
/// the signal's number if one ended it) and stderr, or `None` if it was still running `grace`
/// later (then it is killed).
fn terminate(dir: &Path, args: &[&str], after: Duration, grace: Duration) -> Option<(i32, String)> {
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("splash"))
        .current_dir(dir)
        .args(args)
        .env_remove("SPLASH_DEVICE")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(after);
    // SAFETY: a plain kill(2) of our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let sent = Instant::now();
    while sent.elapsed() < grace {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            // A death by a signal as minus its number: -15 is SIGTERM's own, -6 an abort.
            use std::os::unix::process::ExitStatusExt;
            let code = status.code().or(status.signal().map(|s| -s)).unwrap_or(-1);
            return Some((code, err));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

#[test]
fn a_signal_while_a_scene_file_blocks_ends_the_process_at_once() {
    let dir = tempfile::tempdir().unwrap();
    common::mkfifo(&dir.path().join("scene.toml"));
    let r = terminate(
        dir.path(),
        &["render", "scene.toml", "--out", "o"],
        Duration::from_millis(500),
        Duration::from_secs(3),
    );
    let (code, err) = r.expect("a scene read from a FIFO ignored SIGTERM");
    assert_eq!(code, 130, "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// One substep whose pressure solve runs 10,000 iterations over 160,000 particles (minutes):
/// a signal ends the solve at its next iteration; the lock goes with the run.
#[test]
fn a_signal_inside_one_long_pressure_solve_stops_it_within_the_solve() {
    let dir = tempfile::tempdir().unwrap();
    let r = terminate(
        dir.path(),
        &[
            "render",
            "sph-dam-break",
            "--out",
            "o",
            "--frames",
            "3",
            "--width",
            "8",
            "--height",
            "8",
            "--set",
            "sph.spacing=0.001",
            "--set",
            "sph.min_iterations=10000",
            "--set",
            "sph.max_iterations=10000",
            "--set",
            "sph.density_tolerance=1e-12",
        ],
        Duration::from_secs(4),
        Duration::from_secs(5),
    );
    let (code, err) = r.expect("a long pressure solve ignored SIGTERM");
    assert_eq!(code, 130, "{err}");
    assert!(err.contains("interrupted after frame 0"), "{err}");
    assert!(!dir.path().join("o/.splash.lock").exists());
}

/// `simulate` stops after the frame in flight like `render`, through its own cleanup: whole
/// checkpoints, and no lock file left in the folder.
#[test]
fn an_interrupted_simulate_leaves_no_lock_behind() {
    let dir = tempfile::tempdir().unwrap();
    let r = terminate(
        dir.path(),
        &[
            "simulate",
            "sph-dam-break",
            "--out",
            "o",
            "--checkpoints-for",
            "2",
            "--frames",
            "200",
            "--set",
            "sph.spacing=0.004",
        ],
        Duration::from_secs(2),
        Duration::from_secs(5),
    );
    let (code, err) = r.expect("simulate ignored SIGTERM");
    assert_eq!(code, 130, "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!dir.path().join("o/.splash.lock").exists(), "{err}");
}

#[test]
fn a_signal_inside_a_frame_of_a_million_substeps_stops_it_between_substeps() {
    let dir = tempfile::tempdir().unwrap();
    // About 20,000 substeps a frame: tens of seconds each, valid but slow.
    let r = terminate(
        dir.path(),
        &[
            "render",
            "sph-falling-square",
            "--out",
            "o",
            "--frames",
            "5",
            "--width",
            "32",
            "--height",
            "32",
            "--set",
            "sph.fixed_dt=1e-6",
            "--set",
            "sph.max_substeps=10000000",
            "--apng",
            "a.png",
        ],
        Duration::from_secs(3),
        Duration::from_secs(3),
    );
    let (code, err) = r.expect("a long frame ignored SIGTERM");
    assert_eq!(code, 130, "{err}");
    assert!(err.contains("interrupted after frame 0"), "{err}");
    // Frame 0 was written whole. An APNG announces its frame count up front, so a short one is
    // dropped, not left invalid (a --resume rebuilds it).
    let frame = dir.path().join("o/frame_00000.png");
    assert!(image::open(&frame).is_ok());
    assert!(!dir.path().join("a.png").exists());
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .chain(std::fs::read_dir(dir.path().join("o")).unwrap())
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// A run stopped by SIGTERM at any moment (before its lock, while it probes its folder or
/// publishes a part's claim, between frames, while it finishes) leaves neither the folder's
/// lock nor a claim nor a temporary: a part, a whole render and `simulate` alike.
#[test]
fn a_run_stopped_at_any_moment_leaves_no_lock_claim_or_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let size = ["--width", "32", "--height", "24", "-q"];
    let part = [
        "render", "fountain", "--frames", "24", "--out", "p", "--part", "0/2",
    ];
    let whole = ["render", "fountain", "--frames", "24", "--out", "w"];
    // 200 frames: about 0.15 s to the second part's start.
    let simulate = [
        "simulate",
        "sph-emitter",
        "--frames",
        "200",
        "--out",
        "s",
        "--checkpoints-for",
        "2",
    ];
    for (run, folder) in [(&part[..], "p"), (&whole[..], "w"), (&simulate[..], "s")] {
        let args: Vec<&str> = run.iter().chain(&size).copied().collect();
        let mut stopped = 0;
        // Every 4 ms: setting up a GL context takes about 40 (a signal there once ended in a
        // segfault or an abort, 1 run in 50).
        for ms in (0..=120).step_by(4) {
            let (code, err) = terminate(
                dir.path(),
                &args,
                Duration::from_millis(ms),
                Duration::from_secs(10),
            )
            .unwrap_or_else(|| panic!("{args:?} ignored SIGTERM after {ms} ms"));
            // -15: the signal came before main installed its handler, so it ended the process
            // as SIGTERM does (nothing is written before then). Any other signal is a crash.
            assert!(
                [130, 0, -15].contains(&code),
                "{args:?} after {ms} ms: exit {code}: {err}"
            );
            assert!(!err.contains("panicked"), "{err}");
            stopped += usize::from(code == 130);
            let left: Vec<String> = common::file_names(&dir.path().join(folder))
                .into_iter()
                .filter(|n| n.starts_with('.') && !n.starts_with(".splash.done."))
                .collect();
            assert!(
                left.is_empty(),
                "{args:?} after SIGTERM at {ms} ms: {left:?} left; {err}"
            );
        }
        assert!(
            stopped > 0,
            "{args:?}: no run was stopped before it finished"
        );
    }
}

/// The interruption's lines start at the line's start in a log: the newline that ends a
/// progress bar's line is written only where a bar is drawn (a terminal).
#[test]
fn an_interrupted_run_s_log_has_no_empty_line() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "render", "fountain", "--frames", "4000", "--width", "32", "--height", "24", "--out", "o",
    ];
    let (code, err) = terminate(
        dir.path(),
        &args,
        Duration::from_millis(300),
        Duration::from_secs(10),
    )
    .expect("a render ignored SIGTERM");
    assert_eq!(code, 130, "{err}");
    assert!(err.starts_with("splash: "), "{err:?}");
    assert!(!err.contains("\n\n"), "{err:?}");
}
