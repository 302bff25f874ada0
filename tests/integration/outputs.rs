//! What a render writes beside its frames, and where: `--metrics`, `--export-particles`,
//! `--apng`, `--contact-sheet`, the PNG encoder threads, a leftover longer run, a disk that fills.
//! Outputs that would clobber an input, another output or a file the render writes itself are
//! refused before any work in one line naming the flags, with the endangered file byte-unchanged
//! (issue 13, classes 4 and 5); and a second render into a folder another splash is rendering
//! into is refused naming that process, until it dies.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use assert_cmd::cargo::cargo_bin;
use predicates::str::contains;

use crate::common::{
    self, Limited, MEM_MIB, SECS, assert_refused, assert_unchanged, files, gl_lock, one_line_error,
    render_small, require, root, run_limited, splash,
};

/// A small render's flags, after `render SCENE`.
const SMALL: [&str; 6] = ["--frames", "3", "--width", "16", "--height", "16"];

/// `splash render scene SMALL… extra…` run in `dir` under the limits.
fn render(dir: &Path, scene: &str, extra: &[&str]) -> Limited {
    let args: Vec<&str> = ["render", scene]
        .into_iter()
        .chain(SMALL)
        .chain(extra.iter().copied())
        .collect();
    run_limited(dir, &args, MEM_MIB, SECS)
}

/// Write `bytes` at `dir/name` (folders created) and return its path.
fn put(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(&path, bytes).unwrap();
    path
}

fn scene_text() -> Vec<u8> {
    std::fs::read(root().join("scenes/fountain.toml")).unwrap()
}

#[test]
fn metrics_over_the_scene_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let scene = put(dir.path(), "scene.toml", &scene_text());
    let r = render(
        dir.path(),
        "scene.toml",
        &["--out", "o", "--metrics", "scene.toml"],
    );
    assert_refused(&r, "--metrics scene.toml is the scene file");
    assert_unchanged(&scene, &scene_text());
    assert!(!dir.path().join("o").exists(), "refused before any work");
}

#[test]
fn a_scene_file_named_like_a_frame_inside_out_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let scene = put(dir.path(), "o/frame_00001.png", &scene_text());
    let r = render(dir.path(), "o/frame_00001.png", &["--out", "o"]);
    assert_refused(&r, "--out");
    assert!(r.stderr.contains("frame 1"), "{}", r.stderr);
    assert_unchanged(&scene, &scene_text());
    assert_eq!(files(&dir.path().join("o")), [scene]);
}

#[test]
fn an_apng_over_a_frame_of_the_render_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let frame = put(dir.path(), "o/frame_00001.png", b"an earlier frame");
    let r = render(
        dir.path(),
        "fountain",
        &["--out", "o", "--apng", "o/frame_00001.png"],
    );
    assert_refused(&r, "--apng");
    assert!(r.stderr.contains("frame 1 of --out o"), "{}", r.stderr);
    assert_unchanged(&frame, b"an earlier frame");
}

#[test]
fn an_apng_and_a_contact_sheet_on_one_file_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let x = put(dir.path(), "x.png", b"keep");
    let r = render(
        dir.path(),
        "fountain",
        &["--out", "o", "--apng", "x.png", "--contact-sheet", "x.png"],
    );
    assert_refused(
        &r,
        "--apng x.png and --contact-sheet x.png are the same file",
    );
    assert_unchanged(&x, b"keep");
    assert!(!dir.path().join("o").exists(), "refused before any work");
}

#[test]
fn metrics_and_a_video_on_one_file_are_refused() {
    // Refused before ffmpeg is looked for, so this runs where ffmpeg is missing too.
    let dir = tempfile::tempdir().unwrap();
    let v = put(dir.path(), "v.mp4", b"an earlier video");
    let r = render(
        dir.path(),
        "fountain",
        &["--out", "o", "--metrics", "v.mp4", "--video", "v.mp4"],
    );
    assert_refused(&r, "--video v.mp4 and --metrics v.mp4 are the same file");
    assert_unchanged(&v, b"an earlier video");
}

#[test]
fn outputs_onto_a_device_a_fifo_or_a_symlink_are_refused_and_left_as_they_are() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo");
    common::mkfifo(&fifo);
    let r = render(dir.path(), "fountain", &["--out", "o", "--metrics", "fifo"]);
    assert_refused(&r, "--metrics fifo is a FIFO, not a regular file");
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    let r = render(
        dir.path(),
        "fountain",
        &["--out", "o", "--apng", "/dev/null"],
    );
    assert_refused(&r, "--apng /dev/null is a device");
    assert!(
        std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
    let target = put(dir.path(), "t.png", b"keep");
    std::os::unix::fs::symlink(&target, dir.path().join("link.png")).unwrap();
    let r = render(
        dir.path(),
        "fountain",
        &["--out", "o", "--contact-sheet", "link.png"],
    );
    assert_refused(&r, "--contact-sheet link.png is a symbolic link");
    assert_unchanged(&target, b"keep");
    assert!(
        std::fs::symlink_metadata(dir.path().join("link.png"))
            .unwrap()
            .is_symlink()
    );
    assert!(!dir.path().join("o").exists(), "refused before any work");
}

#[test]
fn a_side_output_over_a_finished_render_s_own_files_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let done = render(dir.path(), "fountain", &["--out", "done"]);
    assert_eq!(done.status.unwrap().code(), Some(0), "{}", done.stderr);
    let manifest = std::fs::read(dir.path().join("done/render.json")).unwrap();
    for (flag, path) in [
        ("--metrics", "done/render.json"),
        ("--apng", "done/frame_00001.png"),
        ("--contact-sheet", "done/checkpoints/sheet.png"),
    ] {
        let r = render(dir.path(), "fountain", &["--out", "o", flag, path]);
        assert_refused(
            &r,
            &format!("{flag} {path} would replace a file of the render in"),
        );
    }
    assert_unchanged(&dir.path().join("done/render.json"), &manifest);
    // A file of its own beside them is not the render's.
    let r = render(
        dir.path(),
        "fountain",
        &["--out", "o", "--apng", "done/anim.png"],
    );
    assert_eq!(r.status.unwrap().code(), Some(0), "{}", r.stderr);
}

/// A render the driver refuses (here a device that is not there) leaves the render already in
/// its folder as it was: its manifest and its checkpoints.
#[test]
fn a_render_the_driver_refuses_leaves_the_folder_s_render_alone() {
    let _gl = gl_lock();
    let dir = tempfile::tempdir().unwrap();
    let first = render(
        dir.path(),
        "fountain",
        &["--out", "o", "--checkpoint-every", "1"],
    );
    assert_eq!(first.status.unwrap().code(), Some(0), "{}", first.stderr);
    let listed = || {
        let o = dir.path().join("o");
        [files(&o), files(&o.join("checkpoints"))].concat()
    };
    let before = listed();
    assert!(
        before
            .iter()
            .any(|p| p.ends_with("checkpoints/ckpt_00000002.splash")),
        "{before:?}"
    );
    let manifest = std::fs::read(dir.path().join("o/render.json")).unwrap();
    let r = render(dir.path(), "surface-drop", &["--out", "o", "--device", "7"]);
    assert_refused(&r, "--device");
    assert_eq!(listed(), before);
    assert_unchanged(&dir.path().join("o/render.json"), &manifest);
}

#[test]
fn a_diff_over_either_compared_image_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.png");
    let b = dir.path().join("b.png");
    image::RgbaImage::from_pixel(4, 4, image::Rgba([10, 20, 30, 255]))
        .save(&a)
        .unwrap();
    image::RgbaImage::from_pixel(4, 4, image::Rgba([90, 20, 30, 255]))
        .save(&b)
        .unwrap();
    let (bytes_a, bytes_b) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // The second spelling reaches b.png through a folder that does not exist and `..`.
    for (diff, names) in [
        ("a.png", "the expected image"),
        ("new/../b.png", "the actual image"),
    ] {
        let r = run_limited(
            dir.path(),
            &["compare", "a.png", "b.png", "--diff", diff],
            MEM_MIB,
            SECS,
        );
        // `compare` keeps its codes: 1 says the images differ, so a refusal is 2, "cannot
        // compare", like any other error of compare's.
        assert_eq!(r.status.and_then(|s| s.code()), Some(2), "{}", r.stderr);
        let lines: Vec<&str> = r.stderr.trim_end().lines().collect();
        assert_eq!(lines.len(), 1, "{}", r.stderr);
        assert!(
            lines[0].starts_with("splash: error: --diff") && lines[0].contains(names),
            "{}",
            r.stderr
        );
        assert!(
            r.stdout.is_empty(),
            "refused before comparing: {}",
            r.stdout
        );
    }
    assert_unchanged(&a, &bytes_a);
    assert_unchanged(&b, &bytes_b);
    assert!(!dir.path().join("new").exists());
}

/// `compare --diff`, `bench --out` and `simulate --out` go through render's own refusals (issue
/// 30): a frame or `render.json` of a finished render, a symbolic link, a folder another render
/// holds. Each is refused before any work with the command's error code, the file unchanged.
#[test]
fn compare_bench_and_simulate_refuse_what_render_refuses() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let done = render(d, "fountain", &["-q", "--out", "done"]);
    assert_eq!(
        done.status.and_then(|s| s.code()),
        Some(0),
        "{}",
        done.stderr
    );
    let manifest = std::fs::read(d.join("done/render.json")).unwrap();
    let frame = std::fs::read(d.join("done/frame_00002.png")).unwrap();
    put(d, "held/.splash.lock", b"");
    // A folder this test process holds, as a running render does.
    let _running =
        splash::job::lock::acquire(&d.join("running"), &splash::job::lock::Claim::Whole).unwrap();
    let kept = put(d, "kept.csv", b"kept");
    std::fs::create_dir(d.join("b")).unwrap();
    std::os::unix::fs::symlink(&kept, d.join("b/fountain.csv")).unwrap();
    let compare = |diff: &str| -> Vec<String> {
        [
            "compare",
            "done/frame_00000.png",
            "done/frame_00001.png",
            "--diff",
            diff,
        ]
        .map(String::from)
        .to_vec()
    };
    let cases: Vec<(Vec<String>, i32, &str)> = vec![
        (
            compare("done/frame_00002.png"),
            2,
            "would replace a file of the render in",
        ),
        (
            compare("done/render.json"),
            2,
            "would replace a file of the render in",
        ),
        (compare("b/fountain.csv"), 2, "is a symbolic link"),
        (
            compare("held/diff.png"),
            2,
            "the output folder of another render",
        ),
        (
            // Its own folder it locks, as a render does: refused while another holds it.
            ["bench", "fountain", "--quick", "--out", "running"]
                .map(String::from)
                .to_vec(),
            1,
            "being rendered by another splash",
        ),
        (
            ["bench", "fountain", "--quick", "--out", "b"]
                .map(String::from)
                .to_vec(),
            1,
            "b/fountain.csv is a symbolic link",
        ),
        (
            [
                "simulate",
                "sph-emitter",
                "--checkpoints-for",
                "2",
                "--out",
                "held/sim",
            ]
            .map(String::from)
            .to_vec(),
            1,
            "--out held/sim is inside",
        ),
    ];
    for (args, code, names) in cases {
        let r = run_limited(d, &args, MEM_MIB, SECS);
        assert_eq!(
            r.status.and_then(|s| s.code()),
            Some(code),
            "{args:?}: {}",
            r.stderr
        );
        let lines: Vec<&str> = r.stderr.trim_end().lines().collect();
        assert_eq!(lines.len(), 1, "{args:?}: {}", r.stderr);
        assert!(
            lines[0].starts_with("splash: error: ") && lines[0].contains(names),
            "{args:?} names `{names}`: {}",
            r.stderr
        );
        assert!(
            r.stdout.is_empty(),
            "{args:?} refused before work: {}",
            r.stdout
        );
    }
    assert_unchanged(&d.join("done/render.json"), &manifest);
    assert_unchanged(&d.join("done/frame_00002.png"), &frame);
    assert_unchanged(&kept, b"kept");
    assert!(
        std::fs::symlink_metadata(d.join("b/fountain.csv"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(common::file_names(&d.join("held")), [".splash.lock"]);
    assert!(!d.join("b/fountain.png").exists());
}

#[test]
fn a_symlink_or_dots_do_not_hide_an_input() {
    let dir = tempfile::tempdir().unwrap();
    let scene = put(dir.path(), "scene.toml", &scene_text());
    std::os::unix::fs::symlink("scene.toml", dir.path().join("link.jsonl")).unwrap();
    for metrics in ["link.jsonl", "no/such/folder/../../../scene.toml"] {
        let r = render(
            dir.path(),
            "scene.toml",
            &["--out", "o", "--metrics", metrics],
        );
        assert_refused(&r, "is the scene file scene.toml");
    }
    assert_unchanged(&scene, &scene_text());
}

#[test]
fn an_input_in_another_scene_s_folder_of_the_call_is_refused() {
    // The scene file is named `fountain`, so it renders into o/fountain; surface-drop's frames
    // would overwrite it in o/surface-drop.
    let dir = tempfile::tempdir().unwrap();
    let scene = put(dir.path(), "o/surface-drop/frame_00002.png", &scene_text());
    let r = render(
        dir.path(),
        "o/surface-drop/frame_00002.png",
        &["surface-drop", "--out", "o"],
    );
    assert_refused(&r, "frame 2 of --out o/surface-drop");
    assert_unchanged(&scene, &scene_text());
}

/// A render that is killed when dropped, so a failed assertion leaves no process behind.
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Wait until `path` exists and holds `text`.
fn wait_for(path: &Path, text: &str) {
    let t0 = Instant::now();
    while std::fs::read_to_string(path).map_or(true, |t| t.trim() != text) {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "{} never held {text}",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_second_render_into_a_folder_being_rendered_is_refused_until_the_first_dies() {
    let _gl = gl_lock();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("all/fountain");
    // A million frames at 8×8: minutes of work, ended by the kill below.
    let first = Command::new(assert_cmd::cargo::cargo_bin("splash"))
        .current_dir(dir.path())
        .env_remove("SPLASH_DEVICE")
        .args(["render", "fountain", "--frames", "1000000", "--width", "8"])
        .args([
            "--height",
            "8",
            "-q",
            "--out",
            "all/fountain",
            "--metrics",
            "m.jsonl",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut first = Running(first);
    let pid = first.0.id().to_string();
    let lock = out.join(splash::job::lock::FILE_NAME);
    wait_for(&lock, &pid);
    let frame0 = out.join("frame_00000.png");
    let t0 = Instant::now();
    while !frame0.is_file() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let frame0_bytes = std::fs::read(&frame0).unwrap();
    // Another scene into the same folder, with the same metrics file.
    let second = render(
        dir.path(),
        "surface-drop",
        &["--out", "all/fountain", "--metrics", "m.jsonl"],
    );
    assert_refused(&second, &format!("another splash (pid {pid})"));
    assert!(second.stderr.contains("--out"), "{}", second.stderr);
    // Several scenes, one of whose folders is taken: refused before the other renders.
    let several = render(dir.path(), "surface-drop", &["fountain", "--out", "all"]);
    assert_refused(&several, &format!("(pid {pid})"));
    assert!(files(&dir.path().join("all/surface-drop")).is_empty());
    // A side output, or a render's folder, inside the running render's folder.
    let inside = render(
        dir.path(),
        "surface-drop",
        &["--out", "other", "--metrics", "all/fountain/m.jsonl"],
    );
    assert_refused(&inside, "the output folder of another render");
    let nested = render(dir.path(), "surface-drop", &["--out", "all/fountain/sub"]);
    assert_refused(&nested, "--out all/fountain/sub is inside");
    assert!(
        !dir.path().join("other").exists(),
        "refused before any work"
    );
    assert_unchanged(&frame0, &frame0_bytes);
    // SIGKILL: the file stays, the lock goes with the process.
    first.0.kill().unwrap();
    first.0.wait().unwrap();
    assert!(lock.is_file());
    let third = render(dir.path(), "surface-drop", &["--out", "all/fountain", "-q"]);
    assert_eq!(
        third.status.and_then(|s| s.code()),
        Some(0),
        "{}",
        third.stderr
    );
    assert!(!lock.exists(), "a finished render removes its lock file");
    drop(first);
}

#[test]
fn too_many_encoder_threads_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let r = render(dir.path(), "fountain", &["--out", "o", "--jobs", "30000"]);
    assert_refused(&r, "--jobs 30000");
    assert!(r.stderr.contains("at most 256"), "{}", r.stderr);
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
        .stderr(contains("--export-particles"));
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
    // The PNG sequence is unaffected: all 20 frames, the render's manifest and its record.
    assert_eq!(std::fs::read_dir(dir.path().join("f")).unwrap().count(), 22);
    // A sheet needs a file to go to.
    splash()
        .args(["render", "fountain", "--sheet-frames", "4", "--out"])
        .arg(dir.path().join("g"))
        .assert()
        .failure()
        .stderr(contains("--contact-sheet"));
}

/// Run the shell commands `body(mnt, dir)` gives with a tmpfs of `size` mounted at `mnt`, in a
/// private mount namespace (root or unprivileged user namespaces), beside the folder `dir` it
/// returns. `None` where this machine has no such namespaces (`require("unshare")`: skipped
/// with a line, or failed under `SPLASH_REQUIRE=unshare`). Exit code 98 from the commands means
/// their own set-up failed.
fn in_a_small_tmpfs(size: &str, body: impl Fn(&str, &str) -> String) -> Option<tempfile::TempDir> {
    if !require("unshare") {
        return None;
    }
    let dir = tempfile::tempdir().unwrap();
    let mnt = dir.path().join("mnt");
    std::fs::create_dir(&mnt).unwrap();
    let (m, d) = (mnt.display().to_string(), dir.path().display().to_string());
    let script = format!(
        "mount -t tmpfs -o size={size} tmpfs {m} || exit 99; {}",
        body(&m, &d)
    );
    let s = Command::new("unshare")
        .args(["-rm", "sh", "-c", &script])
        .status()
        .unwrap();
    assert_ne!(s.code(), Some(99), "mounting the tmpfs failed");
    assert_ne!(s.code(), Some(98), "setting up in the tmpfs failed");
    Some(dir)
}

/// `--metrics` on a disk that fills part-way through a line: the run stops with one line, and
/// the file holds whole lines only (the one that did not fit is cut off, not left half).
#[test]
fn a_metrics_file_on_a_full_disk_is_left_whole_lines() {
    // 64 pages of tmpfs, 63 taken: the lines fill the last page and one crosses its end.
    let Some(dir) = in_a_small_tmpfs("256k", |m, d| {
        format!(
            "dd if=/dev/zero of={m}/fill bs=4096 count=63 2>/dev/null || exit 98; \
             {bin} render fountain --frames 400 --width 16 --height 16 -q --out {d}/f \
               --metrics {m}/metrics.jsonl 2> {d}/err; \
             echo $? > {d}/rc; cp {m}/metrics.jsonl {d}/copy.jsonl",
            bin = cargo_bin("splash").display()
        )
    }) else {
        return;
    };
    let rc = std::fs::read_to_string(dir.path().join("rc")).unwrap();
    let err = std::fs::read_to_string(dir.path().join("err")).unwrap();
    assert_eq!(rc.trim(), "1", "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    let text = std::fs::read_to_string(dir.path().join("copy.jsonl")).unwrap();
    assert!(
        text.len() > 1000 && text.ends_with('\n'),
        "{} bytes",
        text.len()
    );
    for (i, line) in text.lines().enumerate() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(v["frame"], i as u64, "{line}");
    }
}

#[test]
fn a_disk_that_fills_during_a_run_stops_it_with_the_frames_intact() {
    let Some(dir) = in_a_small_tmpfs("1m", |m, d| {
        format!(
            "{bin} render fountain --frames 200 --width 320 --height 240 -q --out {m}/f 2> {d}/err; \
             echo $? > {d}/rc; cp -r {m}/f {d}/copy",
            bin = cargo_bin("splash").display()
        )
    }) else {
        return;
    };
    let copy = dir.path().join("copy");
    let rc = std::fs::read_to_string(dir.path().join("rc")).unwrap();
    let err = std::fs::read_to_string(dir.path().join("err")).unwrap();
    assert_eq!(rc.trim(), "1", "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    assert!(
        err.contains("frames written before it are complete"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    let frames: Vec<_> = files(&copy)
        .into_iter()
        .filter(|f| !f.ends_with(splash::job::manifest::FILE_NAME))
        .collect();
    assert!(
        !frames.is_empty() && frames.len() < 200,
        "{} frames",
        frames.len()
    );
    // Only whole frames, no temporaries: the one that did not fit was removed.
    for f in &frames {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with("frame_"), "{name}");
        let img = image::open(f).unwrap();
        assert_eq!((img.width(), img.height()), (320, 240));
    }
}

/// A finished render's own names beside its frames (its records, a lock, a claim) are no
/// file to write over from another render: the record would stop vouching for its frames,
/// a planted lock would make its folder look held (issue 30, hostile round 2).
#[test]
fn a_finished_render_s_records_lock_and_claims_are_not_written_over() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let done = render(d, "fountain", &["-q", "--out", "a"]);
    assert_eq!(
        done.status.and_then(|s| s.code()),
        Some(0),
        "{}",
        done.stderr
    );
    let record = std::fs::read(d.join("a/.splash.done.0-2.json")).unwrap();
    for target in [
        "a/.splash.done.0-2.json",
        "a/.splash.lock",
        "a/.splash.part.1.0",
    ] {
        for flag in ["--apng", "--metrics"] {
            let r = render(d, "fountain", &["--out", "b", flag, target]);
            assert_refused(&r, "would replace a file of the render in");
        }
    }
    assert_unchanged(&d.join("a/.splash.done.0-2.json"), &record);
    assert_eq!(
        common::file_names(&d.join("a"))
            .iter()
            .filter(|n| n.starts_with(".splash.") && !n.starts_with(".splash.done."))
            .count(),
        0
    );
    // Its own record, in its own folder, is named as one.
    let r = render(
        d,
        "fountain",
        &["--out", "a", "--apng", "a/.splash.done.0-2.json"],
    );
    assert_refused(&r, "a record of a finished run of --out a");
}

/// `OUT/checkpoints` may be a link to a folder of its own (checkpoints on another disk), not to
/// another render's checkpoint folder (whose checkpoints splash would delete and replace), nor
/// to nothing; `simulate` is held to the same rule.
#[test]
fn a_checkpoint_folder_linked_elsewhere_must_be_this_render_s_own() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let a = render(
        d,
        "fountain",
        &["-q", "--out", "a", "--checkpoint-every", "1"],
    );
    assert_eq!(a.status.and_then(|s| s.code()), Some(0), "{}", a.stderr);
    let kept: Vec<(PathBuf, Vec<u8>)> = files(&d.join("a/checkpoints"))
        .into_iter()
        .map(|p| (p.clone(), std::fs::read(&p).unwrap()))
        .collect();
    std::fs::create_dir(d.join("s")).unwrap();
    std::os::unix::fs::symlink("../a/checkpoints", d.join("s/checkpoints")).unwrap();
    for run in [
        vec![
            "render",
            "fountain",
            "--seed",
            "5",
            "--out",
            "s",
            "--checkpoint-every",
            "1",
        ],
        vec![
            "simulate",
            "fountain",
            "--out",
            "s",
            "--checkpoints-for",
            "2",
        ],
    ] {
        let args: Vec<&str> = run.into_iter().chain(SMALL).collect();
        let r = run_limited(d, &args, MEM_MIB, SECS);
        assert_refused(&r, "the checkpoint folder of the output in");
    }
    for (p, bytes) in &kept {
        assert_unchanged(p, bytes);
    }
    assert_eq!(files(&d.join("a/checkpoints")).len(), kept.len());
    // A finished `simulate`'s checkpoint folder, and a render's folder itself, are no more this
    // render's own.
    let sim = run_limited(
        d,
        &[
            "simulate",
            "fountain",
            "--out",
            "sim",
            "--checkpoints-for",
            "2",
            "--frames",
            "3",
        ],
        MEM_MIB,
        SECS,
    );
    assert_eq!(sim.status.and_then(|s| s.code()), Some(0), "{}", sim.stderr);
    std::fs::create_dir(d.join("v")).unwrap();
    std::os::unix::fs::symlink("../sim/checkpoints", d.join("v/checkpoints")).unwrap();
    let r = render(
        d,
        "fountain",
        &["--seed", "7", "--out", "v", "--checkpoint-every", "1"],
    );
    assert_refused(&r, "the checkpoint folder of the output in");
    assert_eq!(
        files(&d.join("sim/checkpoints")).len(),
        1,
        "simulate's checkpoint is kept"
    );
    std::fs::create_dir(d.join("w")).unwrap();
    std::os::unix::fs::symlink("../a", d.join("w/checkpoints")).unwrap();
    assert_refused(
        &render(d, "fountain", &["--out", "w"]),
        "the output folder of a render",
    );
    std::fs::create_dir(d.join("t")).unwrap();
    std::os::unix::fs::symlink("../nowhere", d.join("t/checkpoints")).unwrap();
    assert_refused(
        &render(d, "fountain", &["--out", "t"]),
        "which is not a folder",
    );
    assert!(!d.join("t/frame_00000.png").exists());
    // A link to a folder of its own is kept and used.
    std::fs::create_dir_all(d.join("disk/ckpt")).unwrap();
    std::fs::create_dir(d.join("u")).unwrap();
    std::os::unix::fs::symlink("../disk/ckpt", d.join("u/checkpoints")).unwrap();
    let u = render(
        d,
        "fountain",
        &["-q", "--out", "u", "--checkpoint-every", "1"],
    );
    assert_eq!(u.status.and_then(|s| s.code()), Some(0), "{}", u.stderr);
    assert!(!files(&d.join("disk/ckpt")).is_empty());
}

/// `--export-particles` into a folder another render holds is refused like any other output
/// there, through a link too; and a folder or FIFO at the name of a frame this run writes (its
/// PNG or its particle file) is refused before any frame is written, not on reaching it.
#[test]
fn particles_in_a_held_folder_and_special_files_at_frame_names_are_refused_first() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    put(d, "held/.splash.lock", b"");
    std::os::unix::fs::symlink("held", d.join("link")).unwrap();
    for target in ["held", "held/sub", "link"] {
        let r = render(
            d,
            "sph-dam-break",
            &["--out", "w", "--export-particles", target],
        );
        assert_refused(&r, "the output folder of another render");
    }
    assert_eq!(common::file_names(&d.join("held")), [".splash.lock"]);
    std::fs::create_dir(d.join("d")).unwrap();
    common::mkfifo(&d.join("d/frame_00002.png"));
    assert_refused(
        &render(d, "fountain", &["--out", "d"]),
        "d/frame_00002.png is a FIFO",
    );
    std::fs::create_dir_all(d.join("f/frame_00001.png")).unwrap();
    assert_refused(
        &render(d, "fountain", &["--out", "f"]),
        "f/frame_00001.png is a folder",
    );
    std::fs::create_dir(d.join("ep")).unwrap();
    common::mkfifo(&d.join("ep/frame_00001.csv"));
    let r = render(
        d,
        "sph-dam-break",
        &["--out", "e", "--export-particles", "ep"],
    );
    assert_refused(&r, "ep/frame_00001.csv is a FIFO");
    let in_d: Vec<String> = std::fs::read_dir(d.join("d"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(in_d, ["frame_00002.png"], "nothing written beside the FIFO");
    assert!(common::frames(&d.join("f")).is_empty());
    assert!(!d.join("e").exists());
}
