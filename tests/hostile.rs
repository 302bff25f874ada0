//! Hostile and careless input (issue 13): each case runs the release binary under a memory and
//! a time limit and must end refused with one line naming the key or flag, or finish within the
//! limits, with no input or other output changed. One case of each class; the classes and their
//! examples are in the issue.

mod common;

use std::io::Read;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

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

/// Start `splash args…` in `dir`, send SIGTERM after `after`, and return its exit code and
/// stderr, or `None` if it was still running `grace` later (then it is killed).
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
            return Some((status.code().unwrap_or(-1), err));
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

#[test]
fn shapes_serde_would_read_short_are_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    for (text, key) in [
        ("[camera]\neye = [0, 1, 4, 7]\n[fountain]\n", "camera.eye"),
        (
            "[output]\nbackground = [0.1, 0, 0, \"junk\", { a = 1 }, nan]\n[fountain]\n",
            "output.background",
        ),
        ("output = [16, 8, 3]\n[fountain]\n", "`output`"),
        ("[camera]\nfar = inf\n[fountain]\n", "camera.far"),
        (
            "[camera]\neye = [0, 3e38, 4]\n[fountain]\n",
            "camera.eye[1]",
        ),
        ("[camera]\nnear = 1e-45\n[fountain]\n", "camera.near"),
    ] {
        std::fs::write(dir.path().join("s.toml"), text).unwrap();
        let r = run_limited(
            dir.path(),
            &["render", "s.toml", "--out", "o", "--frames", "1"],
            MEM_MIB,
            SECS,
        );
        assert_refused(&r, key);
        assert!(!dir.path().join("o/frame_00000.png").exists(), "{text}");
    }
}

#[test]
fn a_set_path_thousands_of_levels_deep_is_refused_not_a_stack_overflow() {
    let dir = tempfile::tempdir().unwrap();
    let deep = format!("--set={}=1", vec!["a"; 30_000].join("."));
    let r = run_limited(
        dir.path(),
        &["render", "fountain", "--out", "o", deep.as_str()],
        MEM_MIB,
        SECS,
    );
    assert_refused(&r, "levels deep");
}

#[test]
fn messages_are_one_short_line_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| run_limited(dir.path(), args, MEM_MIB, SECS);
    std::fs::write(
        dir.path().join("typo.toml"),
        "[fountain]\nseed = 3\nbatch_sise = 2\n",
    )
    .unwrap();
    assert_refused(&run(&["render", "typo.toml", "--out", "o"]), "batch_sise");
    std::fs::write(
        dir.path().join("ansi.toml"),
        "name = \"\\u001b[2J\"\n[fountain]\n",
    )
    .unwrap();
    let r = run(&["render", "ansi.toml", "--out", "o"]);
    assert_refused(&r, "`name`");
    assert!(!r.stderr.contains('\u{1b}'), "{}", r.stderr);
    let r = run(&[
        "render",
        "surface-rain",
        "--out",
        "o",
        "--set",
        "rain.rate=1e308",
    ]);
    assert_refused(&r, "rain.rate");
    assert!(r.stderr.len() < 300, "{}", r.stderr);
    // Refused before any frame, not after the render.
    let r = run(&[
        "render", "fountain", "--out", "o", "--fps", "1e-300", "--video", "v.mp4",
    ]);
    assert_refused(&r, "output.fps");
    assert!(!dir.path().join("o").exists() && !dir.path().join("v.mp4").exists());
}

/// Issue 13, classes 7 and 8: input that was accepted and did nothing, or refused with the
/// wrong words. Each is refused in one line naming its key, with the words that say why.
#[test]
fn careless_values_are_refused_naming_the_key_and_why() {
    let dir = tempfile::tempdir().unwrap();
    let render = |scene: &str, sets: &[&str]| {
        let mut args = vec![
            "render", scene, "--out", "o", "--width", "64", "--height", "36", "--frames", "2",
        ];
        for s in sets {
            args.extend(["--set", s]);
        }
        run_limited(dir.path(), &args, MEM_MIB, SECS)
    };
    let huge = ["surface.cols=8192", "surface.rows=8192"];
    for (scene, sets, key, says) in [
        // A key the new shape does not take, set after the switch.
        (
            "surface-drop",
            &["surface.initial.shape=flat", "surface.initial.width=1"][..],
            "width",
            "surface.initial",
        ),
        (
            "sph-falling-square",
            &["sph.support=0.5"],
            "sph.support",
            "3 is the default",
        ),
        (
            "sph-emitter",
            &["sph.seed=2"],
            "sph.seed",
            "no random numbers",
        ),
        (
            "surface-strokes",
            &["surface.strokes[0].points=[[-3, 0.5], [1.5, 0.5]]"],
            "surface.strokes[0].points[0]",
            "0..=1",
        ),
        // Along the top of the screen: on the water plane, but behind the pool.
        (
            "surface-strokes",
            &["surface.strokes[0].points=[[0.1, 0.0], [0.9, 0.0]]"],
            "surface.strokes[0].points",
            "touches no cell",
        ),
        (
            "fountain",
            &["output.frames=-1"],
            "output.frames",
            "a whole number from 0 to 4294967295",
        ),
        (
            "sph-dam-break",
            &[
                "sph.emitter.max_particles=10",
                "sph.emitter.position=[0.5, 0.5]",
            ],
            "sph.emitter.max_particles",
            "already hold 1600 particles",
        ),
        (
            "surface-strokes",
            &["surface.strokes[0].radius=100", huge[0], huge[1]],
            "surface.strokes[0].radius",
            "more than 4194304",
        ),
        (
            "surface-rain",
            &["rain.radius=1000", huge[0], huge[1]],
            "rain.radius",
            "more than 4194304",
        ),
    ] {
        let r = render(scene, sets);
        assert_refused(&r, key);
        assert!(r.stderr.contains(says), "{sets:?}: {}", r.stderr);
        for rust in ["u32", "u64", "struct ", "sequence"] {
            assert!(!r.stderr.contains(rust), "{sets:?}: {}", r.stderr);
        }
    }
    // `--seed` on a simulation with no random input is refused as the flag's.
    let r = run_limited(
        dir.path(),
        &["render", "sph-emitter", "--out", "o", "--seed", "2"],
        MEM_MIB,
        SECS,
    );
    assert_refused(&r, "command-line flags: `sph.seed`");
    // A surface with neither rain nor random drops has no seed to take.
    let r = run_limited(
        dir.path(),
        &["render", "surface-standing", "--out", "o", "--seed", "2"],
        MEM_MIB,
        SECS,
    );
    assert_refused(&r, "--seed 2");
    assert!(r.stderr.contains("change nothing"), "{}", r.stderr);
}

#[test]
fn a_shape_switched_by_set_and_a_bare_shape_render() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("plane.toml"),
        "[surface]\n[surface.initial]\nshape = \"plane\"\n",
    )
    .unwrap();
    for args in [
        &["surface-drop", "--set", "surface.initial.shape=flat"][..],
        &["surface-drop", "--set", "surface.initial.shape=standing"],
        &["plane.toml"],
    ] {
        let mut all = vec!["render"];
        all.extend(args);
        all.extend([
            "--out", "o", "--width", "32", "--height", "18", "--frames", "1",
        ]);
        let r = run_limited(dir.path(), &all, 8192, 120);
        assert_eq!(
            r.status.and_then(|s| s.code()),
            Some(0),
            "{args:?}: {}",
            r.stderr
        );
    }
}

/// A frame that needs more substeps than `sph.max_substeps` is not a blow-up: the message
/// names the key and about how many the step needed. Too few for any step of the scene is
/// refused before any work; enough for the start but not for the fluid's later speed stops the
/// run when it gets there.
#[test]
fn too_few_substeps_is_reported_as_such_not_as_a_blow_up() {
    let dir = tempfile::tempdir().unwrap();
    let render = |max: &str, frames: &str| {
        run_limited(
            dir.path(),
            &[
                "render",
                "sph-falling-square",
                "--out",
                "o",
                "--width",
                "32",
                "--height",
                "18",
                "--frames",
                frames,
                "--set",
                &format!("sph.max_substeps={max}"),
            ],
            8192,
            120,
        )
    };
    let r = render("1", "2");
    assert_refused(&r, "`sph.max_substeps` is 1");
    assert!(
        r.stderr.contains("raise sph.max_substeps to at least 10")
            && !r.stderr.contains("blew up")
            && !dir.path().join("o").exists(),
        "{}",
        r.stderr
    );
    // 10 cover a step at the expected top speed; the falling square goes faster.
    let r = render("10", "40");
    assert_refused(&r, "sph.max_substeps = 10");
    assert!(
        r.stderr.contains("raise sph.max_substeps to at least") && !r.stderr.contains("blew up"),
        "{}",
        r.stderr
    );
}
