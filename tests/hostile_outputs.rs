//! Issue 13, classes 4 and 5: outputs that would clobber an input, another output or a file the
//! render writes itself are refused before any work in one line naming the flags, with the
//! endangered file byte-unchanged; and a second render into a folder another splash is
//! rendering into is refused naming that process, until it dies.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{Limited, assert_refused, files, gl_lock, root, run_limited};

/// Address space for a refused case, as in tests/hostile.rs.
const MEM_MIB: u64 = 4096;
/// Seconds a refused case may take: it must fail before any real work.
const SECS: u64 = 30;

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

fn assert_unchanged(path: &Path, bytes: &[u8]) {
    assert!(
        std::fs::read(path).unwrap() == bytes,
        "{} was changed",
        path.display()
    );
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

#[test]
fn a_from_checkpoint_the_run_would_prune_is_refused_and_one_it_keeps_is_not() {
    let _gl = gl_lock();
    let dir = tempfile::tempdir().unwrap();
    let base = ["--frames", "10", "--width", "16", "--height", "16", "-q"];
    let run = |extra: &[&str]| {
        let args: Vec<&str> = ["render", "fountain", "--out", "o"]
            .into_iter()
            .chain(base)
            .chain(extra.iter().copied())
            .collect();
        run_limited(dir.path(), &args, MEM_MIB, 120)
    };
    let r = run(&["--end", "4", "--checkpoint-every", "2"]);
    assert_eq!(r.status.and_then(|s| s.code()), Some(0), "{}", r.stderr);
    let ckpt = dir.path().join("o/checkpoints/ckpt_00000004.splash");
    let bytes = std::fs::read(&ckpt).unwrap();
    let from = ["--from-checkpoint", "o/checkpoints/ckpt_00000004.splash"];
    let mut rotating = from.to_vec();
    rotating.extend(["--checkpoint-every", "2"]);
    assert_refused(&run(&rotating), "--keep-checkpoints 0");
    assert_unchanged(&ckpt, &bytes);
    // Without pruning, a part of a job array may start from its own folder's checkpoint.
    rotating.extend(["--keep-checkpoints", "0"]);
    for extra in [&from[..], &rotating[..]] {
        let r = run(extra);
        assert_eq!(r.status.and_then(|s| s.code()), Some(0), "{}", r.stderr);
        assert_unchanged(&ckpt, &bytes);
    }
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
