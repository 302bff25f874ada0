//! The `splash` commands end to end: `scenes`, `render` and its common flags (size, seed,
//! `--every`, `--start`/`--end`, `--stats`, `--json`), `info` and devices, `compare`, `bench`,
//! `--help`, a standard output that cannot be written, and errors kept to one short line.

use predicates::prelude::*;
use predicates::str::contains;
use splash::scene::BUILTIN;

use crate::common::{file_names, frames, one_line_error, render_small, splash};

#[test]
fn scenes_lists_the_builtins() {
    let out = splash()
        .arg("scenes")
        .assert()
        .success()
        .get_output()
        .clone();
    let listed = String::from_utf8(out.stdout).unwrap();
    for (name, ..) in BUILTIN {
        assert!(listed.contains(name), "{name} missing from:\n{listed}");
    }
}

/// Standard output that cannot be written is one line and exit 1 (a full disk), or a quiet
/// 141 (a reader that went away), never a panic.
#[test]
fn an_unwritable_standard_output_is_an_error_not_a_panic() {
    let scenes = |stdout: std::process::Stdio| {
        std::process::Command::new(assert_cmd::cargo::cargo_bin("splash"))
            .arg("scenes")
            .stdout(stdout)
            .output()
            .unwrap()
    };
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let r = scenes(full.into());
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("cannot write to standard output") && !err.contains("panicked"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let r = scenes(writer.into());
    assert_eq!(
        r.status.code(),
        Some(141),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(
        r.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
}

#[test]
fn render_writes_numbered_pngs_of_the_requested_size() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("new/sub");
    render_small("fountain", "4", "64", "48")
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .stderr(contains("4 frames 64×48").and(contains("frames/s")));
    let names = file_names(&out);
    assert_eq!(
        names,
        [
            ".splash.done.0-3.json",
            "frame_00000.png",
            "frame_00001.png",
            "frame_00002.png",
            "frame_00003.png",
            "render.json"
        ]
    );
    let img = image::open(out.join("frame_00003.png")).unwrap();
    assert_eq!((img.width(), img.height()), (64, 48));
}

#[test]
fn stats_prints_the_stage_breakdown_and_quiet_prints_nothing() {
    let dir = tempfile::tempdir().unwrap();
    render_small("fountain", "3", "32", "32")
        .args(["--stats", "-q"])
        .arg("--out")
        .arg(dir.path())
        .assert()
        .success()
        .stderr(
            contains("simulate")
                .and(contains("draw"))
                .and(contains("readback"))
                .and(contains("encode"))
                .and(contains("frames/s").count(1)),
        );
    render_small("fountain", "2", "16", "16")
        .args(["-q"])
        .arg("--out")
        .arg(dir.path().join("quiet"))
        .assert()
        .success()
        .stderr("");
}

#[test]
fn a_scene_file_path_works_and_seed_overrides_it() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("mine.toml");
    std::fs::write(
        &scene,
        "[output]\nwidth = 40\nheight = 30\nframes = 12\n[fountain]\n",
    )
    .unwrap();
    let render = |seed: &str, out: &str| {
        splash()
            .arg("render")
            .arg(&scene)
            .args(["--seed", seed, "-q", "--out"])
            .arg(dir.path().join(out))
            .assert()
            .success();
        std::fs::read(dir.path().join(out).join("frame_00011.png")).unwrap()
    };
    let a = render("5", "a");
    assert_eq!(a, render("5", "b"));
    assert_ne!(a, render("6", "c"));
}

#[test]
fn info_prints_the_gl_implementation() {
    splash().arg("info").assert().success().stdout(
        contains("EGL vendor")
            .and(contains("GL renderer"))
            .and(contains("GLSL version"))
            .and(contains("chosen device")),
    );
}

#[test]
fn devices_can_be_forced_by_flag_or_environment() {
    splash()
        .args(["info", "--device", "software"])
        .assert()
        .success()
        .stdout(contains("software"));
    splash()
        .arg("info")
        .env("SPLASH_DEVICE", "surfaceless")
        .assert()
        .success()
        .stdout(contains("surfaceless"));
    let out = splash()
        .args(["info", "--device", "42"])
        .assert()
        .failure()
        .get_output()
        .clone();
    let line = one_line_error(&out);
    assert!(
        line.contains("--device 42") && line.contains("give one of auto"),
        "{line}"
    );
    splash()
        .arg("info")
        .env("SPLASH_DEVICE", "tpu")
        .assert()
        .failure()
        .stderr(contains("SPLASH_DEVICE=tpu"));
}

#[test]
fn no_egl_vendor_gives_one_line_naming_the_packages() {
    // glvnd with no vendor library behaves like a machine without Mesa's EGL.
    let out = splash()
        .arg("info")
        .env(
            "__EGL_VENDOR_LIBRARY_FILENAMES",
            "/nonexistent/egl_vendor.json",
        )
        .env("__EGL_VENDOR_LIBRARY_DIRS", "/nonexistent")
        .assert()
        .failure()
        .code(1)
        .get_output()
        .clone();
    let err = one_line_error(&out);
    assert!(
        err.contains("libegl1 libegl-mesa0 libgl1-mesa-dri"),
        "{err}"
    );
}

#[test]
fn compare_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.png");
    let b = dir.path().join("b.png");
    let c = dir.path().join("c.png");
    image::RgbaImage::from_pixel(20, 10, image::Rgba([10, 20, 30, 255]))
        .save(&a)
        .unwrap();
    image::RgbaImage::from_pixel(20, 10, image::Rgba([13, 20, 30, 255]))
        .save(&b)
        .unwrap();
    image::RgbaImage::from_pixel(20, 10, image::Rgba([90, 20, 30, 255]))
        .save(&c)
        .unwrap();
    splash()
        .arg("compare")
        .args([&a, &b])
        .assert()
        .code(0)
        .stdout(contains("PASS"));
    let diff = dir.path().join("d.png");
    splash()
        .arg("compare")
        .args([&a, &c])
        .arg("--diff")
        .arg(&diff)
        .assert()
        .code(1)
        .stdout(contains("FAIL").and(contains("200 of 200")));
    assert!(diff.is_file());
    splash()
        .arg("compare")
        .args([&a, &c])
        .args(["--threshold", "100"])
        .assert()
        .code(0);
    splash()
        .arg("compare")
        .args([&a, &b])
        .args(["--threshold", "1", "--max-fraction", "0.5"])
        .assert()
        .code(1);
    splash()
        .arg("compare")
        .arg(&a)
        .arg(dir.path().join("missing.png"))
        .assert()
        .code(2)
        .stderr(contains("missing.png"));
}

#[test]
fn help_documents_every_render_flag() {
    let help = splash()
        .args(["render", "--help"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let help = String::from_utf8(help).unwrap();
    for flag in [
        "--out",
        "--frames",
        "--width",
        "--height",
        "--seed",
        "--samples",
        "--device",
        "--jobs",
        "--stats",
        "--quiet",
        "--set",
        "--json",
        "--start",
        "--end",
        "--apng",
        "--video",
        "--fps",
        "--contact-sheet",
        "--sheet-frames",
        "--checkpoint-every",
        "--keep-checkpoints",
        "--resume",
        "--from-checkpoint",
    ] {
        assert!(help.contains(flag), "{flag} missing from:\n{help}");
    }
}

/// Every built-in scene, as the program lists them, renders a few small frames.
#[test]
fn every_builtin_scene_renders() {
    let dir = tempfile::tempdir().unwrap();
    for (name, ..) in BUILTIN {
        render_small(name, "3", "48", "32")
            .args(["-q"])
            .arg("--out")
            .arg(dir.path().join(name))
            .assert()
            .success();
        assert!(
            dir.path().join(name).join("frame_00002.png").is_file(),
            "{name}"
        );
    }
}

#[test]
fn every_k_writes_only_those_frames_and_zero_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f");
    splash()
        .args([
            "render", "fountain", "--frames", "7", "--every", "3", "--width", "32", "--height",
            "32", "-q",
        ])
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let names = file_names(&out);
    assert_eq!(
        names,
        [
            ".splash.done.0-6.json",
            "frame_00000.png",
            "frame_00003.png",
            "frame_00006.png",
            "render.json"
        ]
    );
    splash()
        .args(["render", "fountain", "--every", "0", "--out"])
        .arg(dir.path().join("g"))
        .assert()
        .failure()
        .stderr(contains("--every"));
}

#[test]
fn bench_writes_a_table_a_csv_and_a_plot() {
    let dir = tempfile::tempdir().unwrap();
    let out = splash()
        .args(["bench", "fountain", "--quick", "--out"])
        .arg(dir.path())
        .assert()
        .success()
        .get_output()
        .clone();
    let table = String::from_utf8(out.stdout).unwrap();
    assert!(table.contains("semi-implicit Euler"), "{table}");
    assert!(table.contains("default: "), "{table}");
    let csv = std::fs::read_to_string(dir.path().join("fountain.csv")).unwrap();
    let mut rows = csv.lines();
    assert_eq!(
        rows.next(),
        Some("method,setting,wall_s,error,error2,pareto")
    );
    assert_eq!(rows.count(), 6);
    let plot = image::open(dir.path().join("fountain.png")).unwrap();
    assert!(plot.width() > 100 && plot.height() > 100);
}

#[test]
fn bench_refuses_an_unwritable_folder_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let out = splash()
        .args(["bench", "sph", "--out"])
        .arg(file.join("sub"))
        .timeout(std::time::Duration::from_secs(20))
        .assert()
        .failure()
        .get_output()
        .clone();
    assert!(one_line_error(&out).contains("a-file"));
}

#[test]
fn json_prints_the_run_summary_as_one_object() {
    let dir = tempfile::tempdir().unwrap();
    let out = splash()
        .args([
            "render", "fountain", "--frames", "4", "--every", "2", "--width", "32", "--height",
            "32", "-q", "--json",
        ])
        .arg("--out")
        .arg(dir.path().join("f"))
        .assert()
        .success()
        .get_output()
        .clone();
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.trim_end().lines().count(), 1, "{text}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["scene"], "fountain");
    assert_eq!(v["frames"], 2);
    assert_eq!(v["output"]["frames_written"], 2);
    assert_eq!(v["render"]["frames_read"], 2);
    assert!(v["counters"]["particle_steps"].as_u64().unwrap() > 0);
    assert!(v["gl"]["renderer"].as_str().is_some_and(|r| !r.is_empty()));
    for stage in ["simulate", "draw", "readback", "encode_cpu", "wall"] {
        assert!(v["ms_per_frame"][stage].is_number(), "{stage}");
    }
    assert!(v["output"]["folder"].as_str().unwrap().ends_with("f"));
}

#[test]
fn start_and_end_write_the_same_frames_as_a_full_run() {
    let dir = tempfile::tempdir().unwrap();
    let render = |out: &str, extra: &[&str]| {
        render_small("surface-rain", "6", "48", "32")
            .args(["-q"])
            .args(extra)
            .arg("--out")
            .arg(dir.path().join(out))
            .assert()
            .success();
    };
    render("all", &[]);
    render("part", &["--start", "2", "--end", "4"]);
    let names = file_names(&dir.path().join("part"));
    assert_eq!(
        names,
        [
            ".splash.done.2-4.json",
            "frame_00002.png",
            "frame_00003.png",
            "frame_00004.png",
            "render.json"
        ]
    );
    // The manifests differ: each says which frames its run wrote.
    for name in names.iter().filter(|n| n.ends_with(".png")) {
        assert!(
            std::fs::read(dir.path().join("all").join(name)).unwrap()
                == std::fs::read(dir.path().join("part").join(name)).unwrap(),
            "{name} differs from the full run's"
        );
    }
    for (args, says) in [
        (["--start", "4", "--end", "2"], "--start 4 is after --end 2"),
        (
            ["--start", "0", "--end", "6"],
            "past the scene's last frame 5",
        ),
    ] {
        let out = splash()
            .args(["render", "surface-rain", "--frames", "6"])
            .args(args)
            .arg("--out")
            .arg(dir.path().join("bad"))
            .assert()
            .failure()
            .get_output()
            .clone();
        assert!(one_line_error(&out).contains(says));
    }
}

/// `splash ARGS` with its stdout redirected by the shell (`>/dev/full`, `>&-`, `>/dev/null`), so
/// the case is exactly the one a user types.
fn with_stdout(redirect: &str, args: &[&std::ffi::OsStr]) -> std::process::Output {
    std::process::Command::new("sh")
        .arg("-c")
        .arg(format!("exec \"$0\" \"$@\" {redirect}"))
        .arg(assert_cmd::cargo::cargo_bin("splash"))
        .args(args)
        .env_remove("SPLASH_DEVICE")
        .env_remove("SPLASH_FFMPEG")
        .output()
        .unwrap()
}

/// A `compare` whose result cannot be written cannot compare (2), not "the images differ" (1);
/// the same for a `--diff` that cannot be written.
#[test]
fn compare_that_cannot_write_its_result_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.png");
    image::RgbaImage::from_pixel(8, 4, image::Rgba([10, 20, 30, 255]))
        .save(&a)
        .unwrap();
    let before = std::fs::read(&a).unwrap();
    let args = ["compare".as_ref(), a.as_os_str(), a.as_os_str()];
    for redirect in [">/dev/full", ">&-"] {
        let r = with_stdout(redirect, &args);
        assert_eq!(r.status.code(), Some(2), "{redirect}: {r:?}");
        assert!(
            one_line_error(&r).contains("cannot write to standard output"),
            "{redirect}: {r:?}"
        );
    }
    // /dev/null chosen, write-only (a shell's `>`) or read-write (Python's DEVNULL, `1<>`):
    // not a closed stdout, though the runtime's stand-in for one is the same file.
    for redirect in [">/dev/null", "1<>/dev/null"] {
        let r = with_stdout(redirect, &args);
        assert_eq!(r.status.code(), Some(0), "{redirect}: {r:?}");
        assert!(r.stderr.is_empty(), "{redirect}: {r:?}");
    }
    // A folder that cannot be made: a file is in its place.
    std::fs::write(dir.path().join("file"), b"x").unwrap();
    let diff = dir.path().join("file/d.png");
    let r = splash()
        .arg("compare")
        .args([&a, &a])
        .arg("--diff")
        .arg(&diff)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2), "{r:?}");
    assert!(one_line_error(&r).contains("d.png"), "{r:?}");
    crate::common::assert_unchanged(&a, &before);
}

/// A `--json` that cannot be written (a full disk, a closed stdout) is exit 1 and one error line,
/// after the frames are written; the summary stays on stderr, so `-q` leaves only the error.
#[test]
fn a_json_that_cannot_be_written_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    for (k, redirect) in [">/dev/full", ">&-"].into_iter().enumerate() {
        let out = dir.path().join(format!("r{k}"));
        let base = [
            "render", "fountain", "--frames", "1", "--width", "16", "--height", "16", "--json",
        ];
        let mut args: Vec<&std::ffi::OsStr> = base.iter().map(|a| a.as_ref()).collect();
        args.extend(["--out".as_ref(), out.as_os_str()]);
        let loud = with_stdout(redirect, &args);
        assert_eq!(loud.status.code(), Some(1), "{redirect}: {loud:?}");
        let err = String::from_utf8_lossy(&loud.stderr);
        assert_eq!(err.matches("splash: error: ").count(), 1, "{err}");
        assert!(err.contains("cannot write to standard output"), "{err}");
        assert_eq!(
            file_names(&out)
                .iter()
                .filter(|n| n.ends_with(".png"))
                .count(),
            1
        );
        args.push("-q".as_ref());
        let quiet = with_stdout(redirect, &args);
        assert_eq!(quiet.status.code(), Some(1), "{redirect}: {quiet:?}");
        assert!(one_line_error(&quiet).contains("standard output"));
    }
}

/// A stderr that cannot be written (`2>/dev/full`, a reader gone) is no panic (exit 101, as
/// `eprintln!` gave): the frames are written, and a run whose summary was lost exits 1
/// (`compare` 2); `-q`, which asks for no summary, exits 0.
#[test]
fn an_unwritable_standard_error_is_an_exit_code_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str], stderr: std::process::Stdio| {
        std::process::Command::new(assert_cmd::cargo::cargo_bin("splash"))
            .current_dir(dir.path())
            .args(args)
            .env_remove("SPLASH_DEVICE")
            .stdout(std::process::Stdio::null())
            .stderr(stderr)
            .status()
            .unwrap()
            .code()
    };
    let full = || -> std::process::Stdio {
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap()
            .into()
    };
    let gone = || -> std::process::Stdio {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        writer.into()
    };
    fn render(out: &'static str, extra: &[&'static str]) -> Vec<&'static str> {
        let mut a = vec!["render", "fountain", "--out", out];
        a.extend(["--frames", "2", "--width", "16", "--height", "16"]);
        a.extend(extra);
        a
    }
    assert_eq!(run(&render("full", &[]), full()), Some(1));
    assert_eq!(frames(&dir.path().join("full")).len(), 2);
    assert_eq!(run(&render("gone", &[]), gone()), Some(1));
    assert_eq!(frames(&dir.path().join("gone")).len(), 2);
    assert_eq!(run(&render("quiet", &["-q"]), full()), Some(0));
    assert_eq!(frames(&dir.path().join("quiet")).len(), 2);
    // An error that cannot be said is still an error, not a panic's 101.
    assert_eq!(
        run(&["render", "no-such-scene", "--out", "zero"], full()),
        Some(1)
    );
    let a = "full/frame_00000.png";
    assert_eq!(
        run(&["compare", a, a], full()),
        Some(0),
        "compare says nothing on stderr"
    );
    assert_eq!(run(&["assemble", "full"], full()), Some(1));
    assert_eq!(run(&["assemble", "full", "-q"], full()), Some(0));
}

/// Help and version that cannot be written (`>/dev/full`, `>&-`) are an error, like any other
/// stdout; a stderr closed at the start (`2>&-`) loses the summary, so the run exits 1 (`-q`:
/// 0, nothing was to be said).
#[test]
fn help_version_and_a_closed_stderr_are_judged_like_any_stream() {
    for redirect in [">/dev/full", ">&-"] {
        for args in [
            &["--help"][..],
            &["render", "--help"][..],
            &["--version"][..],
        ] {
            let args: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_ref()).collect();
            let r = with_stdout(redirect, &args);
            assert_eq!(r.status.code(), Some(1), "{redirect} {args:?}: {r:?}");
            assert!(one_line_error(&r).contains("cannot write to standard output"));
        }
    }
    let ok = with_stdout(">/dev/null", &["--help".as_ref()]);
    assert_eq!(ok.status.code(), Some(0), "{ok:?}");
    let dir = tempfile::tempdir().unwrap();
    let closed = |quiet: &str| {
        let out = dir.path().join(format!("r{quiet}"));
        std::process::Command::new("sh")
            .arg("-c")
            .arg("exec \"$0\" \"$@\" 2>&-")
            .arg(assert_cmd::cargo::cargo_bin("splash"))
            .args([
                "render", "fountain", "--frames", "2", "--width", "16", "--height", "16",
            ])
            .arg("--out")
            .arg(&out)
            .args((!quiet.is_empty()).then_some(quiet))
            .env_remove("SPLASH_DEVICE")
            .status()
            .unwrap()
            .code()
    };
    assert_eq!(closed(""), Some(1));
    assert_eq!(closed("-q"), Some(0));
}

/// A variable splash reads that is not UTF-8 is refused naming it, not passed over for the
/// default (a device or an ffmpeg the user did not choose).
#[test]
fn an_environment_value_that_is_not_utf8_is_refused_by_name() {
    use std::os::unix::ffi::OsStrExt;
    let dir = tempfile::tempdir().unwrap();
    let bad = std::ffi::OsStr::from_bytes(b"\xff");
    let r = splash()
        .current_dir(dir.path())
        .env("SPLASH_DEVICE", bad)
        .args(["render", "fountain", "--frames", "1", "--out", "o"])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1));
    assert!(
        one_line_error(&r).contains("SPLASH_DEVICE=\"\\xFF\""),
        "{r:?}"
    );
    let r = splash()
        .current_dir(dir.path())
        .env("SPLASH_FFMPEG", bad)
        .args([
            "render", "fountain", "--frames", "1", "--out", "v", "--video", "v.mp4",
        ])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1));
    assert!(
        one_line_error(&r).contains("$SPLASH_FFMPEG is not valid UTF-8"),
        "{r:?}"
    );
    assert!(!dir.path().join("o").exists() && !dir.path().join("v.mp4").exists());
}

/// `bench --out DIR` holds DIR's lock while it runs, as a render holds its folder: refused
/// while another splash holds it, and nothing of its own is left when it ends.
#[test]
fn bench_holds_its_folder_like_a_render() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b");
    let held = splash::job::lock::acquire(&out, &splash::job::lock::Claim::Whole).unwrap();
    let r = splash()
        .args(["bench", "fountain", "--quick", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1));
    assert!(
        one_line_error(&r).contains("being rendered by another splash"),
        "{r:?}"
    );
    drop(held);
    let r = splash()
        .args(["bench", "fountain", "--quick", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{r:?}");
    assert_eq!(file_names(&out), ["fountain.csv", "fountain.png"]);
}

/// `simulate`'s summary is on stderr like `render`'s: stdout is for what a script reads.
#[test]
fn simulate_prints_its_summary_on_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let r = splash()
        .args([
            "simulate",
            "fountain",
            "--checkpoints-for",
            "2",
            "--frames",
            "4",
        ])
        .arg("--out")
        .arg(dir.path().join("sim"))
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(0), "{r:?}");
    assert!(r.stdout.is_empty(), "{r:?}");
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("simulated frames 0..=1"),
        "{r:?}"
    );
}

/// Bytes that would break a message (a newline, a tab, an escape) come out escaped, so every
/// error stays one line; so does the summary, which echoes --out.
#[test]
fn control_characters_in_an_echoed_path_stay_on_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("f\nile");
    std::fs::write(&file, b"keep").unwrap();
    let r = render_small("fountain", "1", "16", "16")
        .arg("--out")
        .arg(file.join("sub"))
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1), "{r:?}");
    let line = one_line_error(&r);
    assert!(
        line.contains("f\\nile/sub") && line.contains("--out"),
        "{line}"
    );
    crate::common::assert_unchanged(&file, b"keep");
    let out = dir.path().join("o\tu\u{1b}[2Jt");
    let r = render_small("fountain", "1", "16", "16")
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(0), "{r:?}");
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("o\\tu\\u{1b}[2Jt") && !err.contains('\u{1b}'),
        "{err}"
    );
}

/// A 300-digit --fps is said in a few words: the limit, the fix, the number cut short.
#[test]
fn a_huge_fps_gets_a_short_message() {
    let dir = tempfile::tempdir().unwrap();
    let huge = "9".repeat(300);
    let out = dir.path().join("f");
    let r = render_small("fountain", "2", "16", "16")
        .arg("--out")
        .arg(&out)
        .args(["--apng", "a.png", "--fps", &huge])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1), "{r:?}");
    let line = one_line_error(&r);
    assert!(line.contains("0.01..=1000") && line.len() < 160, "{line}");
    render_small("fountain", "2", "16", "16")
        .arg("--out")
        .arg(&out)
        .args(["-q"])
        .assert()
        .success();
    let manifest = std::fs::read(out.join("render.json")).unwrap();
    let r = splash()
        .arg("assemble")
        .arg(&out)
        .args(["--apng", "a.png", "--fps", &huge, "-q"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1), "{r:?}");
    let line = one_line_error(&r);
    assert!(
        line.contains("--fps 10000000… (301 digits)")
            && line.contains("0.01..=1000")
            && line.len() < 160,
        "{line}"
    );
    assert!(!dir.path().join("a.png").exists());
    crate::common::assert_unchanged(&out.join("render.json"), &manifest);
    // Not a number at all: clap's message, the value cut the same way.
    let r = render_small("fountain", "2", "16", "16")
        .arg("--out")
        .arg(&out)
        .args(["--fps", &format!("{huge}x")])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2), "{r:?}");
    let line = one_line_error(&r);
    assert!(
        line.contains("'99999999… (300 digits)x' for '--fps") && line.len() < 160,
        "{line}"
    );
}

/// A flag's value with a newline in it is echoed escaped, on one line, as given.
#[test]
fn a_flag_value_with_a_newline_is_echoed_escaped() {
    let o = splash()
        .args(["render", "fountain", "--out", "x", "--device", "x\ny"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(one_line_error(&o).contains("'x\\ny'"), "{o:?}");
}
