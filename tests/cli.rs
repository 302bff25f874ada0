//! End-to-end tests of the `splash` binary: each command, each flag, and the error paths.

mod common;

use common::{one_line_error, render_small, splash};

use predicates::prelude::*;
use predicates::str::contains;

#[test]
fn scenes_lists_the_builtins() {
    splash()
        .arg("scenes")
        .assert()
        .success()
        .stdout(contains("fountain"));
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
    let mut names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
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
fn unknown_scene_key_names_file_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("bad.toml");
    std::fs::write(&scene, "[fountain]\ndt = 0.01\nbatch_sise = 80\n").unwrap();
    let out = splash()
        .arg("render")
        .arg(&scene)
        .arg("--out")
        .arg(dir.path().join("o"))
        .assert()
        .failure()
        .code(1)
        .get_output()
        .clone();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("batch_sise") && err.contains("line 3"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        !dir.path().join("o").exists(),
        "nothing is written for a bad scene"
    );
}

#[test]
fn bad_flag_values_are_refused_with_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let out = splash()
        .args(["render", "fountain", "--width", "0", "--out"])
        .arg(dir.path())
        .assert()
        .failure()
        .get_output()
        .clone();
    assert!(one_line_error(&out).contains("output.width"));
    splash()
        .args(["render", "fountain", "--width=-3", "--out"])
        .arg(dir.path())
        .assert()
        .failure()
        .stderr(contains("--width"));
}

#[test]
fn unknown_scene_says_how_to_list_scenes() {
    let dir = tempfile::tempdir().unwrap();
    let out = splash()
        .args(["render", "fontain", "--out"])
        .arg(dir.path())
        .assert()
        .failure()
        .get_output()
        .clone();
    assert!(one_line_error(&out).contains("splash scenes"));
}

#[test]
fn unwritable_output_folder_fails_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("not-a-folder");
    std::fs::write(&file, b"x").unwrap();
    let out = splash()
        .args(["render", "fountain", "--out"])
        .arg(file.join("frames"))
        // A device that cannot exist: had the folder check come after GL setup, this would
        // fail with the device error instead.
        .args(["--device", "99"])
        .assert()
        .failure()
        .get_output()
        .clone();
    let err = one_line_error(&out);
    assert!(
        err.contains("output folder") && err.contains("--out"),
        "{err}"
    );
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
    assert!(one_line_error(&out).contains("splash info"));
    splash()
        .arg("info")
        .env("SPLASH_DEVICE", "tpu")
        .assert()
        .failure()
        .stderr(contains("SPLASH_DEVICE"));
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

#[test]
fn leftover_frames_from_a_longer_run_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let run = |frames: &str| {
        splash()
            .args([
                "render", "fountain", "--width", "16", "--height", "16", "--frames", frames,
            ])
            .arg("--out")
            .arg(dir.path())
            .assert()
            .success()
            .get_output()
            .stderr
            .clone()
    };
    assert!(!String::from_utf8_lossy(&run("5")).contains("warning"));
    let err = String::from_utf8_lossy(&run("3")).into_owned();
    assert!(
        err.contains("warning") && err.contains("2 frame file(s) numbered 3"),
        "{err}"
    );
}

#[test]
fn an_unstable_wave_scene_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("fast.toml");
    std::fs::write(
        &scene,
        "[surface]\ncell_size = 0.01\nwave_speed = 1.0\ndt = 0.01\n",
    )
    .unwrap();
    let out = splash()
        .arg("render")
        .arg(&scene)
        .arg("--out")
        .arg(dir.path().join("o"))
        .assert()
        .failure()
        .get_output()
        .clone();
    let err = one_line_error(&out);
    assert!(
        err.contains("surface.dt") && err.contains("dt ≤ 0.007071"),
        "{err}"
    );
    assert!(!dir.path().join("o").exists());
}

#[test]
fn every_builtin_scene_renders() {
    let dir = tempfile::tempdir().unwrap();
    for name in [
        "fountain",
        "surface-drop",
        "surface-standing",
        "surface-strokes",
        "surface-rain",
    ] {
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
fn metrics_and_particle_export_for_sph() {
    let dir = tempfile::tempdir().unwrap();
    let (metrics, export) = (dir.path().join("m/run.jsonl"), dir.path().join("csv"));
    render_small("sph-falling-square", "3", "32", "32")
        .args(["-q"])
        .arg("--out")
        .arg(dir.path().join("f"))
        .arg("--metrics")
        .arg(&metrics)
        .arg("--export-particles")
        .arg(&export)
        .assert()
        .success();
    let text = std::fs::read_to_string(&metrics).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    for key in [
        "frame",
        "time",
        "particles",
        "substeps",
        "dt",
        "max_speed",
        "kinetic_energy",
        "density_error_mean",
        "density_error_max",
    ] {
        assert!(
            lines[2].get(key).is_some_and(|v| v.is_number()),
            "{key} in {}",
            lines[2]
        );
    }
    assert_eq!(lines[2]["frame"], 2);
    assert_eq!(lines[2]["particles"], 900);
    let csv = std::fs::read_to_string(export.join("frame_00002.csv")).unwrap();
    let mut rows = csv.lines();
    assert_eq!(rows.next(), Some("x,y,vx,vy,density,pressure"));
    let rows: Vec<&str> = rows.collect();
    assert_eq!(rows.len(), 900);
    assert!(
        rows.iter()
            .all(|r| r.split(',').count() == 6 && r.split(',').all(|x| x.parse::<f64>().is_ok()))
    );
}

#[test]
fn particle_export_as_vtk() {
    let dir = tempfile::tempdir().unwrap();
    let export = dir.path().join("vtk");
    render_small("sph-falling-square", "2", "32", "32")
        .args(["-q", "--export-format", "vtk"])
        .arg("--out")
        .arg(dir.path().join("f"))
        .arg("--export-particles")
        .arg(&export)
        .assert()
        .success();
    assert!(!export.join("frame_00001.csv").exists());
    let vtk = std::fs::read_to_string(export.join("frame_00001.vtk")).unwrap();
    let lines: Vec<&str> = vtk.lines().collect();
    assert_eq!(lines[0], "# vtk DataFile Version 3.0");
    assert_eq!(lines[4], "POINTS 900 double");
    for section in [
        "VERTICES 900 1800",
        "POINT_DATA 900",
        "VECTORS velocity double",
        "SCALARS density double 1",
        "SCALARS pressure double 1",
    ] {
        assert!(lines.contains(&section), "{section}");
    }
    // A format without a folder to write it to is a usage error.
    splash()
        .args(["render", "sph-falling-square", "--export-format", "both"])
        .arg("--out")
        .arg(dir.path().join("g"))
        .assert()
        .failure()
        .stderr(predicates::str::contains("--export-particles"));
}

#[test]
fn metrics_for_a_wave_scene_and_export_refused_without_sph() {
    let dir = tempfile::tempdir().unwrap();
    let metrics = dir.path().join("w.jsonl");
    render_small("surface-drop", "2", "32", "32")
        .args(["-q"])
        .arg("--out")
        .arg(dir.path().join("f"))
        .arg("--metrics")
        .arg(&metrics)
        .assert()
        .success();
    let line: serde_json::Value = serde_json::from_str(
        std::fs::read_to_string(&metrics)
            .unwrap()
            .lines()
            .last()
            .unwrap(),
    )
    .unwrap();
    assert!(
        line["energy"].is_number() && line["volume"].is_number(),
        "{line}"
    );
    let out = splash()
        .args(["render", "fountain", "--frames", "2", "--export-particles"])
        .arg(dir.path().join("csv"))
        .arg("--out")
        .arg(dir.path().join("g"))
        .assert()
        .failure()
        .get_output()
        .clone();
    assert!(one_line_error(&out).contains("--export-particles"));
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
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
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
        .stderr(predicates::str::contains("--every"));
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
fn set_overrides_scene_values_through_the_same_checks() {
    let dir = tempfile::tempdir().unwrap();
    let metrics = dir.path().join("m.jsonl");
    render_small("sph-falling-square", "1", "32", "32")
        .args([
            "-q",
            "--set",
            "sph.spacing=0.02",
            "--set",
            "camera.eye=[0, 0.5, 3]",
        ])
        .arg("--out")
        .arg(dir.path().join("f"))
        .arg("--metrics")
        .arg(&metrics)
        .assert()
        .success();
    let line: serde_json::Value =
        serde_json::from_str(std::fs::read_to_string(&metrics).unwrap().trim()).unwrap();
    // The 0.3 m block at 0.02 m spacing.
    assert_eq!(line["particles"], 225);
    for (set, says) in [
        ("sph.spacin=0.02", "unknown field `spacin`"),
        ("sph.spacing=-1", "`sph.spacing` must be"),
        ("sph.blocks[4][0]=1", "past the end"),
        ("sph.spacing", "key.path=value"),
    ] {
        let out = splash()
            .args(["render", "sph-falling-square", "--set", set, "--out"])
            .arg(dir.path().join("g"))
            .assert()
            .failure()
            .get_output()
            .clone();
        let err = one_line_error(&out);
        assert!(err.contains(says), "{set}: {err}");
    }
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
    let mut names: Vec<String> = std::fs::read_dir(dir.path().join("part"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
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

#[test]
fn apng_holds_every_written_frame_beside_the_png_sequence() {
    let dir = tempfile::tempdir().unwrap();
    let anim = dir.path().join("report/anim.png");
    splash()
        .args([
            "render", "fountain", "--frames", "9", "--every", "2", "--width", "40", "--height",
            "30", "-q",
        ])
        .arg("--out")
        .arg(dir.path().join("f"))
        .arg("--apng")
        .arg(&anim)
        .assert()
        .success();
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&anim).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let control = reader.info().animation_control.unwrap();
    assert_eq!(control.num_frames, 5);
    let (w, h) = (reader.info().width, reader.info().height);
    assert_eq!((w, h), (40, 30));
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let mut frames = 0;
    while reader.next_frame(&mut buf).is_ok() {
        frames += 1;
        // The same pixels as the frame file of that number.
        let file = image::open(
            dir.path()
                .join(format!("f/frame_{:05}.png", 2 * (frames - 1))),
        )
        .unwrap()
        .to_rgba8();
        assert!(file.as_raw()[..] == buf[..], "frame {frames}");
    }
    assert_eq!(frames, 5);
    // fountain plays at 50 frames/s.
    let fc = reader.info().frame_control.unwrap();
    assert_eq!((fc.delay_num, fc.delay_den), (1, 50));
    assert_eq!(
        std::fs::read_dir(dir.path().join("report"))
            .unwrap()
            .count(),
        1
    );
}

#[test]
fn contact_sheet_tiles_evenly_spaced_frames_in_a_grid() {
    let dir = tempfile::tempdir().unwrap();
    let sheet = dir.path().join("sheet.png");
    render_small("fountain", "20", "64", "32")
        .args(["-q", "--sheet-frames", "5"])
        .arg("--out")
        .arg(dir.path().join("f"))
        .arg("--contact-sheet")
        .arg(&sheet)
        .assert()
        .success();
    let img = image::open(&sheet).unwrap();
    // 5 tiles: 3 columns × 2 rows of 64×32 frames, each under a 22 px label, 6 px gaps.
    assert_eq!(
        (img.width(), img.height()),
        (3 * (64 + 6) + 6, 2 * (32 + 22 + 6) + 6)
    );
    // The PNG sequence is unaffected: all 20 frames, and the render's manifest.
    assert_eq!(std::fs::read_dir(dir.path().join("f")).unwrap().count(), 21);
    // A sheet needs a file to go to.
    splash()
        .args(["render", "fountain", "--sheet-frames", "4", "--out"])
        .arg(dir.path().join("g"))
        .assert()
        .failure()
        .stderr(predicates::str::contains("--contact-sheet"));
}
