//! A render split for a job array (issue 14): `--part I/N` re-simulating from t = 0 or
//! starting from `splash simulate --checkpoints-for N`, the parts run at once into one folder,
//! and `splash assemble` building the files made of all frames. Every frame, the animation and
//! the contact sheet must be byte-identical to one uninterrupted run's.

use std::path::Path;
use std::process::{Command as Std, Stdio};

use crate::common::{assert_same_frames, files, frames, one_line_error, require, splash};

/// The scene and size every case renders: an emitter filling a box, whose state at a part's
/// start depends on every frame before it.
pub(crate) const BASE: &[&str] = &[
    "sph-emitter",
    "--frames",
    "18",
    "--width",
    "64",
    "--height",
    "48",
];

pub(crate) fn render(dir: &Path, out: &str, extra: &[&str]) -> std::process::Output {
    splash()
        .current_dir(dir)
        .arg("render")
        .args(BASE)
        .args(["-q", "--out", out])
        .args(extra)
        .output()
        .unwrap()
}

/// The parts `0..n` of a render started at once (as an array's tasks are), each waited for.
fn parts_at_once(dir: &Path, out: &str, n: u64, extra: &[&str]) {
    let bin = assert_cmd::cargo::cargo_bin("splash");
    let children: Vec<_> = (0..n)
        .map(|i| {
            Std::new(&bin)
                .current_dir(dir)
                .env_remove("SPLASH_DEVICE")
                .arg("render")
                .args(BASE)
                .args(["-q", "--out", out, "--part", &format!("{i}/{n}")])
                .args(extra)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
}

/// Nothing but frames, the manifest and the parts' records: the claims and the lock are gone
/// with the parts.
fn assert_clean(out: &Path) {
    for f in files(out) {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name == "render.json"
                || name.starts_with(".splash.done.")
                || (name.starts_with("frame_") && name.ends_with(".png")),
            "{name} left in {}",
            out.display()
        );
    }
}

#[test]
fn parts_run_at_once_rewrite_one_render_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let whole = render(
        d,
        "whole",
        &[
            "--apng",
            "whole-anim.png",
            "--contact-sheet",
            "whole-sheet.png",
        ],
    );
    assert!(whole.status.success(), "{:?}", whole);
    // Re-simulating from t = 0: each part simulates the frames before its own.
    parts_at_once(d, "resim", 4, &[]);
    assert_same_frames(&d.join("whole"), &d.join("resim"));
    assert_clean(&d.join("resim"));
    // Simulated once, without GL: a device that does not exist is never asked for.
    let sim = splash()
        .current_dir(d)
        .env("SPLASH_DEVICE", "99")
        .arg("simulate")
        .args(BASE)
        .args(["--out", "sim", "--checkpoints-for", "4"])
        .output()
        .unwrap();
    assert!(sim.status.success(), "{:?}", sim);
    let ckpts: Vec<_> = files(&d.join("sim/checkpoints"))
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    // 18 frames in 4 parts: 0-4, 5-9, 10-13, 14-17; each later part starts after 4, 9, 13.
    assert_eq!(
        ckpts,
        [
            "ckpt_00000004.splash",
            "ckpt_00000009.splash",
            "ckpt_00000013.splash"
        ]
    );
    parts_at_once(d, "fromck", 4, &["--checkpoints", "sim"]);
    assert_same_frames(&d.join("whole"), &d.join("fromck"));
    assert_clean(&d.join("fromck"));
    // The state of every frame: the parts load and draw, and simulate nothing.
    let all = splash()
        .current_dir(d)
        .arg("simulate")
        .args(BASE)
        .args([
            "--out",
            "states",
            "--checkpoints-for",
            "4",
            "--all-frames",
            "-q",
        ])
        .output()
        .unwrap();
    assert!(all.status.success(), "{all:?}");
    assert_eq!(files(&d.join("states/checkpoints")).len(), 18);
    parts_at_once(d, "drawn", 4, &["--checkpoints", "states"]);
    assert_same_frames(&d.join("whole"), &d.join("drawn"));
    // States of other settings are refused, naming the setting.
    let o = splash()
        .current_dir(d)
        .arg("render")
        .args(BASE)
        .args([
            "-q",
            "--out",
            "other",
            "--part",
            "1/4",
            "--checkpoints",
            "states",
        ])
        .args(["--set", "sph.emitter.speed=2"])
        .output()
        .unwrap();
    let e = one_line_error(&o);
    assert!(e.contains("other settings (sph.emitter.speed"), "{e}");
    // Assembled: the same animation and contact sheet as the one run made.
    let asm = splash()
        .current_dir(d)
        .args(["assemble", "fromck", "--apng", "anim.png"])
        .args(["--contact-sheet", "sheet.png"])
        .output()
        .unwrap();
    assert!(asm.status.success(), "{:?}", asm);
    for (one, assembled) in [
        ("whole-anim.png", "anim.png"),
        ("whole-sheet.png", "sheet.png"),
    ] {
        assert!(
            std::fs::read(d.join(one)).unwrap() == std::fs::read(d.join(assembled)).unwrap(),
            "{assembled} differs from the one run's {one}"
        );
    }
    // --png-compression best: the same pixels, in a smaller file than the default (fast).
    let best = splash()
        .current_dir(d)
        .args(["assemble", "fromck", "--contact-sheet", "best.png", "-q"])
        .args(["--png-compression", "best"])
        .output()
        .unwrap();
    assert!(best.status.success(), "{:?}", best);
    let pixels = |name: &str| image::open(d.join(name)).unwrap().to_rgba8().into_raw();
    assert!(pixels("best.png") == pixels("sheet.png"));
    let size = |name: &str| std::fs::metadata(d.join(name)).unwrap().len();
    assert!(
        size("best.png") < size("sheet.png"),
        "{} >= {}",
        size("best.png"),
        size("sheet.png")
    );
    // The video of the assembled frames: checked where ffmpeg is (required in CI).
    if require("ffmpeg") {
        let v = splash()
            .current_dir(d)
            .args(["assemble", "resim", "--video", "v.mp4", "-q"])
            .output()
            .unwrap();
        assert!(v.status.success(), "{:?}", v);
        let probe = Std::new("ffprobe")
            .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
            .args(["-show_entries", "stream=nb_read_frames", "-of", "csv=p=0"])
            .arg(d.join("v.mp4"))
            .output()
            .unwrap();
        assert_eq!(String::from_utf8_lossy(&probe.stdout).trim(), "18");
    }
}

#[test]
fn with_every_the_written_frames_are_split() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(render(d, "whole", &["--every", "4"]).status.success());
    parts_at_once(d, "parts", 3, &["--every", "4"]);
    assert_same_frames(&d.join("whole"), &d.join("parts"));
    // 0, 4, 8, 12, 16 in three parts: two, two and one frame.
    let asm = splash()
        .current_dir(d)
        .args(["assemble", "parts"])
        .output()
        .unwrap();
    assert!(asm.status.success());
    let said = String::from_utf8_lossy(&asm.stderr);
    assert!(said.contains("all 5 frames (0..=16, every 4)"), "{said}");
}

#[test]
fn bad_parts_and_incomplete_folders_are_refused_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (extra, says) in [
        (&["--part", "4/4"][..], "the last of 4 is 3/4"),
        (&["--part", "0/0"][..], "1 to 100000"),
        (&["--part", "auto"][..], "neither is set"),
        (&["--part", "0/19"][..], "at most 18 parts"),
        (
            &["--part", "1/4", "--video", "v.mp4"][..],
            "splash assemble",
        ),
        (
            &["--part", "1/4", "--resume"][..],
            "--resume continues a whole render",
        ),
        (&["--checkpoints", "sim"][..], "give --part I/N"),
        (
            &["--part", "2/4", "--checkpoints", "nowhere"][..],
            "needs the checkpoint of frame 9",
        ),
    ] {
        let o = render(d, "o", extra);
        assert!(!o.status.success(), "{extra:?}");
        let e = one_line_error(&o);
        assert!(e.contains(says), "{extra:?}: {e}");
    }
    // Kubernetes gives the index; the count is the Job's.
    let o = splash()
        .current_dir(d)
        .env("JOB_COMPLETION_INDEX", "1")
        .arg("render")
        .args(BASE)
        .args(["-q", "--out", "k8s", "--part", "auto"])
        .output()
        .unwrap();
    assert!(one_line_error(&o).contains("--part auto/N"));
    let o = splash()
        .current_dir(d)
        .env("JOB_COMPLETION_INDEX", "1")
        .arg("render")
        .args(BASE)
        .args(["-q", "--out", "k8s", "--part", "auto/3"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    assert_eq!(frames(&d.join("k8s")).len(), 6);
    // Assembling a folder that a part has not finished names the first missing frame and its
    // part.
    let o = splash()
        .current_dir(d)
        .args(["assemble", "k8s", "--apng", "a.png"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = one_line_error(&o);
    assert!(
        e.contains("frame 0 ") && e.contains("missing") && e.contains("part 0/3"),
        "{e}"
    );
    assert!(!d.join("a.png").exists());
    // A frame cut short is damaged, not complete.
    let f6 = d.join("k8s/frame_00006.png");
    let bytes = std::fs::read(&f6).unwrap();
    std::fs::write(&f6, &bytes[..bytes.len() / 2]).unwrap();
    std::fs::copy(d.join("k8s/frame_00007.png"), d.join("k8s/frame_00000.png")).unwrap();
    for i in 1..6 {
        std::fs::copy(
            d.join("k8s/frame_00007.png"),
            d.join(format!("k8s/frame_{i:05}.png")),
        )
        .unwrap();
    }
    let o = splash()
        .current_dir(d)
        .args(["assemble", "k8s"])
        .output()
        .unwrap();
    assert!(one_line_error(&o).contains("frame 6 (k8s/frame_00006.png) is damaged"));
    let o = splash()
        .current_dir(d)
        .args(["assemble", "nowhere"])
        .output()
        .unwrap();
    assert!(one_line_error(&o).contains("not a folder splash rendered into"));
    let o = splash()
        .current_dir(d)
        .args(["assemble", "k8s", "--apng", "k8s/frame_00003.png"])
        .output()
        .unwrap();
    assert!(one_line_error(&o).contains("would replace the render's own frame"));
}

#[test]
fn a_part_that_is_running_refuses_its_twin_and_a_whole_render() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Part 1/2 of a long render at 8×8: minutes of work, ended by the kill below.
    let bin = assert_cmd::cargo::cargo_bin("splash");
    let mut first = Std::new(&bin)
        .current_dir(d)
        .env_remove("SPLASH_DEVICE")
        .args(["render", "fountain", "--frames", "1000000", "--width", "8"])
        .args(["--height", "8", "-q", "--out", "o", "--part", "1/2"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    let claimed = || {
        files(&d.join("o")).iter().any(|f| {
            let n = f.file_name().unwrap().to_string_lossy().into_owned();
            n.starts_with(".splash.part.") && !n.ends_with(".tmp")
        })
    };
    while !claimed() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let pid = first.id().to_string();
    let run = |extra: &[&str]| {
        splash()
            .current_dir(d)
            .args(["render", "fountain", "--frames", "1000000", "--width", "8"])
            .args(["--height", "8", "-q", "--out", "o"])
            .args(extra)
            .output()
            .unwrap()
    };
    let twin = run(&["--part", "1/2"]);
    let e = one_line_error(&twin);
    assert!(
        e.contains(&format!("pid {pid}")) && e.contains("writing frames"),
        "{e}"
    );
    let whole = run(&[]);
    let e = one_line_error(&whole);
    assert!(e.contains("in parts") && e.contains(&pid), "{e}");
    // Another render's part, even of other frames, is refused too.
    let other = run(&["--part", "0/2", "--set", "fountain.gravity=5"]);
    assert!(one_line_error(&other).contains("another scene or other settings"));
    first.kill().unwrap();
    first.wait().unwrap();
}

/// `assemble` builds its files at the level the render's frames were written at (render.json
/// says it) unless told otherwise.
#[test]
fn assemble_takes_the_renders_png_level_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let r = splash()
        .current_dir(d)
        .args(["render", "fountain", "--out", "f", "--frames", "8"])
        .args([
            "--width",
            "64",
            "--height",
            "48",
            "--png-compression",
            "best",
            "-q",
        ])
        .output()
        .unwrap();
    assert!(r.status.success(), "{r:?}");
    let assemble = |sheet: &str, level: Option<&str>| {
        let mut c = splash();
        c.current_dir(d)
            .args(["assemble", "f", "--contact-sheet", sheet, "-q"]);
        if let Some(l) = level {
            c.args(["--png-compression", l]);
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{o:?}");
        std::fs::read(d.join(sheet)).unwrap()
    };
    let implied = assemble("implied.png", None);
    assert!(implied == assemble("best.png", Some("best")));
    assert!(implied != assemble("fast.png", Some("fast")));
}

/// An fps out of range is blamed on where it came from: `--fps`, or the render's render.json
/// when no flag gave one (an edited record).
#[test]
fn assemble_names_where_an_out_of_range_fps_came_from() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let r = splash()
        .current_dir(d)
        .args(["render", "fountain", "--out", "f", "--frames", "3"])
        .args(["--width", "32", "--height", "32", "-q"])
        .output()
        .unwrap();
    assert!(r.status.success(), "{r:?}");
    let assemble = |extra: &[&str]| {
        splash()
            .current_dir(d)
            .args(["assemble", "f", "--apng", "a.png", "-q"])
            .args(extra)
            .output()
            .unwrap()
    };
    let o = assemble(&["--fps", "100000"]);
    assert!(
        one_line_error(&o).contains("--fps 100000 is outside"),
        "{o:?}"
    );
    let manifest = d.join("f/render.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["fps"] = serde_json::json!(100000.0);
    std::fs::write(&manifest, json.to_string()).unwrap();
    let o = assemble(&[]);
    let line = one_line_error(&o);
    assert!(
        line.contains("render.json's fps 100000 is outside") && line.contains("give --fps"),
        "{line}"
    );
    assert!(!line.contains("--fps 100000"), "{line}");
    // A flag in range overrides the record.
    let o = assemble(&["--fps", "30"]);
    assert!(o.status.success(), "{o:?}");
}

/// A part of another render (another --set, scene, --seed or size) is refused by a folder whose
/// render.json is of the first, though the first's parts have all finished; render.json and
/// the frames stay as they were.
#[test]
fn a_part_of_another_render_is_refused_after_the_first_has_finished() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(render(d, "out", &["--part", "0/2"]).status.success());
    let manifest = d.join("out/render.json");
    let before = std::fs::read(&manifest).unwrap();
    let frames_before: Vec<Vec<u8>> = frames(&d.join("out"))
        .iter()
        .map(|f| std::fs::read(f).unwrap())
        .collect();
    let m = splash::job::manifest::read(&d.join("out")).unwrap();
    assert!(m.scene_digest.starts_with("crc32:"), "{m:?}");
    assert_eq!((m.samples, m.seed), (1, None));
    for (extra, says) in [
        (
            &["--set", "sph.emitter.speed=2"][..],
            "--set none vs sph.emitter.speed=2",
        ),
        (&["--samples", "2"][..], "samples 1 vs 2"),
        (&["--end", "9"][..], "frames 0..=17"),
    ] {
        let o = render(d, "out", &[&["--part", "1/2"][..], extra].concat());
        assert_eq!(o.status.code(), Some(1), "{extra:?}");
        let e = one_line_error(&o);
        assert!(
            e.contains("--part 1/2") && e.contains("out holds another render") && e.contains(says),
            "{extra:?}: {e}"
        );
        assert!(e.contains("scene `sph-emitter`"), "{e}");
        crate::common::assert_unchanged(&manifest, &before);
    }
    // Another scene (a file named like none), and a seed: the fountain's.
    let fountain = |out: &str, extra: &[&str]| {
        splash()
            .current_dir(d)
            .args(["render", "fountain", "--frames", "6", "--height", "24"])
            .args(["-q", "--out", out])
            .args(extra)
            .output()
            .unwrap()
    };
    let o = fountain("out", &["--part", "1/2", "--width", "64"]);
    assert_eq!(o.status.code(), Some(1));
    let e = one_line_error(&o);
    assert!(e.contains("scene sph-emitter vs fountain"), "{e}");
    let o = fountain("seeded", &["--part", "0/2", "--seed", "1", "--width", "32"]);
    assert!(o.status.success());
    let o = fountain("seeded", &["--part", "1/2", "--seed", "1", "--width", "40"]);
    assert!(one_line_error(&o).contains("size 32×24 vs 40×24"));
    std::fs::remove_dir_all(d.join("seeded")).unwrap();
    assert!(
        fountain("seeded", &["--part", "0/2", "--seed", "1"])
            .status
            .success()
    );
    let seeded = std::fs::read(d.join("seeded/render.json")).unwrap();
    let o = fountain("seeded", &["--part", "1/2", "--seed", "2"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(one_line_error(&o).contains("seed 1 vs 2"));
    crate::common::assert_unchanged(&d.join("seeded/render.json"), &seeded);
    // Its own render's other part joins.
    assert!(
        fountain("seeded", &["--part", "1/2", "--seed", "1"])
            .status
            .success()
    );
    assert_eq!(frames(&d.join("seeded")).len(), 6);
    // Each finished part's record vouches for its frames: none is of another render.
    let m = splash::job::manifest::read(&d.join("seeded")).unwrap();
    assert_eq!(
        splash::job::manifest::foreign_frames(&d.join("seeded"), &m),
        Vec::<u64>::new()
    );
    let m = splash::job::manifest::read(&d.join("out")).unwrap();
    assert_eq!(
        splash::job::manifest::foreign_frames(&d.join("out"), &m),
        (9..18).collect::<Vec<u64>>(),
        "part 1/2 of out never ran"
    );
    let after: Vec<Vec<u8>> = frames(&d.join("out"))
        .iter()
        .map(|f| std::fs::read(f).unwrap())
        .collect();
    assert_eq!(after, frames_before, "the first render's frames");
}

/// A FIFO named like a part's claim is refused at once (not waited on forever), naming it; the
/// part leaves no lock or claim of its own behind.
#[test]
fn a_fifo_named_like_a_claim_is_refused_without_blocking() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let fifo = out.join(".splash.part.4242.0");
    crate::common::mkfifo(&fifo);
    let mut args = vec!["render"];
    args.extend(BASE);
    args.extend(["-q", "--out", "out", "--part", "0/2"]);
    let r = crate::common::run_limited(dir.path(), &args, crate::common::MEM_MIB, 30);
    crate::common::assert_refused(&r, ".splash.part.4242.0");
    use std::os::unix::fs::FileTypeExt;
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    let left: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
    assert_eq!(left.len(), 1, "only the FIFO: {left:?}");
}

/// `SLURM_ARRAY_TASK_STEP=0` is no array's: refused naming the variable, nothing made.
#[test]
fn a_slurm_step_of_zero_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let o = splash()
        .current_dir(dir.path())
        .env("SLURM_ARRAY_TASK_ID", "2")
        .env("SLURM_ARRAY_TASK_STEP", "0")
        .env("SLURM_ARRAY_TASK_COUNT", "4")
        .arg("render")
        .args(BASE)
        .args(["-q", "--out", "out", "--part", "auto"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = one_line_error(&o);
    assert!(e.contains("$SLURM_ARRAY_TASK_STEP is 0"), "{e}");
    assert!(!e.contains("step 1"), "{e}");
    assert!(!dir.path().join("out").exists());
}

/// An interrupted part says to run the same --part again (parts refuse --resume), and leaves
/// its frames, no lock and no claim.
#[test]
fn an_interrupted_part_says_to_run_it_again_not_to_resume() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let bin = assert_cmd::cargo::cargo_bin("splash");
    let child = Std::new(&bin)
        .current_dir(d)
        .env_remove("SPLASH_DEVICE")
        .args(["render", "fountain", "--frames", "1000000", "--width", "8"])
        .args(["--height", "8", "-q", "--out", "o", "--part", "1/2"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while frames(&d.join("o")).is_empty() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: a plain kill(2) of our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(
        err.contains("run the same --part 1/2 again") && !err.contains("--resume"),
        "{err}"
    );
    assert_clean(&d.join("o"));
}
