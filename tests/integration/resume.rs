//! Long renders: checkpoints, --resume, --from-checkpoint, SIGKILL and SIGINT at random points,
//! and several scenes per call. Every resumed run is compared byte for byte with an
//! uninterrupted one.

use std::path::{Path, PathBuf};
use std::process::{Command as Std, Stdio};
use std::time::{Duration, Instant};

use assert_cmd::cargo::cargo_bin;
use predicates::prelude::PredicateBooleanExt;
use predicates::str::contains;

use crate::common::{
    assert_same_files, files, frames, one_line_error, render_small, require, splash,
};

/// The same render as `splash()` but as a plain child process, to be killed.
fn spawn(args: &[&str], out: &Path) -> std::process::Child {
    Std::new(cargo_bin("splash"))
        .env_remove("SPLASH_DEVICE")
        .args(args)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// What a killed run may leave: complete PNGs (they decode), valid checkpoints (they load
/// through `--resume`'s reader), temporaries under hidden names only, and the folder's lock
/// file (a dead holder's lock is free; the next run takes it and removes it when done).
fn assert_only_complete_files(out: &Path) {
    for f in files(out) {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        if name == splash::job::lock::FILE_NAME {
            continue;
        }
        if name == splash::job::manifest::FILE_NAME {
            splash::job::manifest::read(out).unwrap();
            continue;
        }
        if name.starts_with('.') {
            assert!(name.ends_with(".tmp"), "{name}");
            continue;
        }
        assert!(
            name.starts_with("frame_") && name.ends_with(".png"),
            "{name}"
        );
        image::open(&f).unwrap_or_else(|e| panic!("{name} is not a complete PNG: {e}"));
    }
    for (_, c) in splash::checkpoint::list(&out.join("checkpoints")) {
        splash::checkpoint::read(&c).unwrap();
    }
}

const DAM: &[&str] = &[
    "render",
    "sph-dam-break",
    "--frames",
    "40",
    "--width",
    "96",
    "--height",
    "72",
];

/// The small dam break with `extra` flags.
fn dam<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    DAM.iter().chain(extra).copied().collect()
}

fn reference(dir: &Path, args: &[&str]) -> PathBuf {
    let out = dir.join("reference");
    splash()
        .args(args)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    out
}

#[test]
fn resumed_runs_write_the_same_bytes_as_an_uninterrupted_one() {
    // Each simulation: the fountain's RNG, rain drops in flight, the emitter mid-stream.
    for (scene, frames, stop) in [
        ("fountain", "30", "13"),
        ("surface-rain", "30", "17"),
        ("sph-emitter", "24", "11"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let base = [
            "render", scene, "--frames", frames, "--width", "80", "--height", "60", "-q",
        ];
        let whole = dir.path().join("whole");
        splash()
            .args(base)
            .arg("--out")
            .arg(&whole)
            .arg("--metrics")
            .arg(dir.path().join("whole.jsonl"))
            .assert()
            .success();
        let out = dir.path().join("parts");
        let metrics = dir.path().join("parts.jsonl");
        let run = |extra: &[&str]| {
            splash()
                .args(base)
                .args(["--checkpoint-every", "4"])
                .args(extra)
                .arg("--out")
                .arg(&out)
                .arg("--metrics")
                .arg(&metrics)
                .assert()
                .success()
        };
        // Stopped after frame `stop` (checkpoints at 4, 8, 12, … and `stop`), then resumed.
        run(&["--end", stop]);
        let o = run(&["--resume", "--json"]).get_output().stdout.clone();
        let report: serde_json::Value = serde_json::from_slice(&o).unwrap();
        // The last frame of the stopped run has a checkpoint too.
        assert_eq!(
            report["resumed_from"],
            stop.parse::<u64>().unwrap(),
            "{scene}: {report}"
        );
        assert_same_files(&whole, &out);
        assert_eq!(
            std::fs::read_to_string(dir.path().join("whole.jsonl")).unwrap(),
            std::fs::read_to_string(&metrics).unwrap(),
            "{scene}: metrics"
        );
    }
}

#[test]
fn sigkill_at_random_moments_loses_and_duplicates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let args = dam(&["--checkpoint-every", "3"]);
    let whole = reference(dir.path(), &args);
    let out = dir.path().join("killed");
    // Fixed "random" moments (xorshift from a constant): the first run is killed during
    // start-up, each later one after 1-7 more frames are out plus 0-40 ms, so a kill can land
    // in a frame's encoding, a rename, or a checkpoint's write. Each run resumes the last.
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let mut kills = 0;
    for round in 0..6 {
        let mut args = args.clone();
        args.extend(["--resume", "-q"]);
        let before = files(&out).len();
        let target = (before + 1 + (next() % 7) as usize).min(38);
        let mut child = spawn(&args, &out);
        let t0 = Instant::now();
        while round > 0
            && files(&out).len() < target
            && child.try_wait().unwrap().is_none()
            && t0.elapsed() < Duration::from_secs(60)
        {
            std::thread::sleep(Duration::from_millis(2));
        }
        std::thread::sleep(Duration::from_millis(next() % 40));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
        assert_only_complete_files(&out);
    }
    eprintln!("{kills} of 6 runs killed mid-render");
    assert!(
        kills >= 5,
        "only {kills} of the runs were still going when killed"
    );
    let mut args = args.clone();
    args.extend(["--resume", "-q"]);
    splash()
        .args(&args)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    assert_same_files(&whole, &out);
}

#[test]
fn sigint_stops_after_a_frame_with_a_playable_video_and_resume_finishes() {
    // The video part of the test where ffmpeg is (required in CI).
    let ffmpeg = require("ffmpeg");
    let dir = tempfile::tempdir().unwrap();
    let mut args = dam(&["--checkpoint-every", "5"]);
    let whole = reference(dir.path(), &args);
    let out = dir.path().join("interrupted");
    let video = dir.path().join("dam.mp4");
    let video_arg = video.to_str().unwrap();
    if ffmpeg {
        args.extend(["--video", video_arg]);
    }
    let mut child = spawn(&args, &out);
    // Interrupt once a few frames are out.
    let t0 = Instant::now();
    while files(&out).len() < 4 && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    Std::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted after frame") && err.contains("--resume"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let written = frames(&out).len();
    assert!(
        written < 40,
        "the run was not stopped early: {written} frames"
    );
    assert_only_complete_files(&out);
    if ffmpeg {
        // The video is complete and holds exactly the frames written.
        assert_eq!(probe_frames(&video), written as u64, "{err}");
    }
    splash()
        .args(&args)
        .args(["--resume", "-q"])
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    assert_same_files(&whole, &out);
    if ffmpeg {
        assert_eq!(probe_frames(&video), 40);
    }
}

fn probe_frames(video: &Path) -> u64 {
    let o = Std::new("ffprobe")
        .args([
            "-v",
            "error",
            "-count_frames",
            "-show_entries",
            "stream=nb_read_frames",
            "-of",
            "csv=p=0",
        ])
        .arg(video)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).trim().parse().unwrap()
}

#[test]
fn a_damaged_checkpoint_is_passed_over_and_another_scene_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let args = dam(&["--checkpoint-every", "6"]);
    let whole = reference(dir.path(), &args);
    let out = dir.path().join("damaged");
    splash()
        .args(&args)
        .args(["--end", "20"])
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let ckpts = splash::checkpoint::list(&out.join("checkpoints"));
    assert_eq!(ckpts.iter().map(|c| c.0).collect::<Vec<_>>(), [20, 18]);
    // One flipped byte in the newest.
    let mut bytes = std::fs::read(&ckpts[0].1).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 1;
    std::fs::write(&ckpts[0].1, bytes).unwrap();
    // Another scene (a changed setting) is refused, naming the setting.
    splash()
        .args(&args)
        .args(["--resume", "--set", "sph.viscosity=0.003"])
        .arg("--out")
        .arg(&out)
        .assert()
        .failure()
        .stderr(contains("sph.viscosity").and(contains("delete")));
    splash()
        .args(&args)
        .arg("--resume")
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .stderr(contains("checksum mismatch").and(contains("resuming after frame 18")));
    assert_same_files(&whole, &out);
}

#[test]
fn a_job_array_part_starts_from_a_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let args = dam(&["-q"]);
    let whole = reference(dir.path(), &args);
    let first = dir.path().join("first");
    splash()
        .args(&args)
        .args(["--end", "19", "--checkpoint-every", "50"])
        .arg("--out")
        .arg(&first)
        .assert()
        .success();
    let ckpt = first.join("checkpoints/ckpt_00000019.splash");
    let second = dir.path().join("second");
    splash()
        .args(&args)
        .arg("--from-checkpoint")
        .arg(&ckpt)
        .arg("--out")
        .arg(&second)
        .assert()
        .success();
    // Frames 20..=39, each the same as the uninterrupted run's.
    let names = frames(&second);
    assert_eq!(names.len(), 20);
    for f in names {
        let name = f.file_name().unwrap();
        assert!(std::fs::read(&f).unwrap() == std::fs::read(whole.join(name)).unwrap());
    }
    splash()
        .args(&args)
        .args(["--start", "10"])
        .arg("--from-checkpoint")
        .arg(&ckpt)
        .arg("--out")
        .arg(&second)
        .assert()
        .failure()
        .stderr(contains("--start 10 is not after frame 19"));
}

#[test]
fn several_scenes_render_into_their_own_folders() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let o = splash()
        .args([
            "render",
            "fountain",
            "surface-drop",
            "--frames",
            "3",
            "--width",
            "32",
            "--height",
            "24",
            "--json",
            "-q",
        ])
        .arg("--out")
        .arg(&out)
        .arg("--apng")
        .arg(dir.path().join("anim.png"))
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    for name in ["fountain", "surface-drop"] {
        assert_eq!(frames(&out.join(name)).len(), 3, "{name}");
        assert!(dir.path().join(format!("anim-{name}.png")).is_file());
    }
    let lines: Vec<serde_json::Value> = String::from_utf8(o)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[1]["scene"], "surface-drop");
    // A bad scene anywhere in the list stops the call before any renders.
    let out2 = dir.path().join("none");
    splash()
        .args(["render", "fountain", "no-such-scene"])
        .arg("--out")
        .arg(&out2)
        .assert()
        .failure()
        .stderr(contains("no-such-scene"));
    assert!(!out2.exists());
    splash()
        .args(["render", "fountain", "fountain"])
        .arg("--out")
        .arg(&out2)
        .assert()
        .failure()
        .stderr(contains("both render into"));
    // A name that is no folder of its own is refused, not rendered beside OUT.
    splash()
        .args(["render", "fountain", "surface-drop", "--set", "name=.."])
        .arg("--out")
        .arg(&out2)
        .assert()
        .failure()
        .stderr(contains("cannot be its folder"));
    assert!(!out2.exists() && std::fs::read_dir(dir.path()).unwrap().count() == 3);
}

#[test]
fn checkpoint_flags_refuse_bad_input_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let garbage = dir.path().join("g.splash");
    std::fs::write(&garbage, b"not a checkpoint").unwrap();
    for (extra, says) in [
        (
            vec!["--from-checkpoint", "/nonexistent/c.splash"],
            "cannot read checkpoint",
        ),
        (
            vec!["--from-checkpoint", garbage.to_str().unwrap()],
            "not a splash checkpoint",
        ),
    ] {
        let o = splash()
            .args(["render", "fountain"])
            .args(&extra)
            .arg("--out")
            .arg(&out)
            .assert()
            .failure()
            .stderr(contains(says))
            .get_output()
            .clone();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(!out.exists(), "refused before any work");
    }
    for bad in [
        vec!["--checkpoint-every", "0"],
        vec!["--resume", "--from-checkpoint", "x"],
        vec!["--keep-checkpoints", "-1"],
    ] {
        splash()
            .args(["render", "fountain"])
            .args(&bad)
            .arg("--out")
            .arg(&out)
            .assert()
            .code(2);
    }
    // --keep-checkpoints 0 keeps every one.
    render_small("fountain", "12", "16", "16")
        .args(["--checkpoint-every", "2", "--keep-checkpoints", "0", "-q"])
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let kept: Vec<u64> = splash::checkpoint::list(&out.join("checkpoints"))
        .iter()
        .map(|c| c.0)
        .collect();
    assert_eq!(kept, [11, 10, 8, 6, 4, 2]);
}

#[test]
fn a_resume_with_fewer_frames_or_another_every_keeps_what_it_should() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let base = [
        "render",
        "surface-rain",
        "--width",
        "32",
        "--height",
        "24",
        "-q",
    ];
    let run = |extra: &[&str]| {
        splash()
            .args(base)
            .args(extra)
            .arg("--out")
            .arg(&out)
            .assert()
            .success()
    };
    run(&["--frames", "30", "--checkpoint-every", "10"]);
    let frames = |dir: &Path| -> Vec<u64> {
        splash::checkpoint::list(&dir.join("checkpoints"))
            .iter()
            .map(|c| c.0)
            .collect()
    };
    assert_eq!(frames(&out), [29, 20]);
    // A shorter resumed run keeps its own checkpoints (pruning spares the longer run's, which
    // still hold for the frames on disk).
    run(&["--frames", "15", "--checkpoint-every", "5", "--resume"]);
    assert_eq!(frames(&out), [29, 20, 14, 10]);
    // Resumed with --every 2: the animation gets exactly this run's frames, replayed or new,
    // and the metrics only those lines.
    let anim = dir.path().join("a.png");
    let metrics = dir.path().join("m.jsonl");
    run(&[
        "--frames",
        "15",
        "--every",
        "1",
        "--end",
        "6",
        "--checkpoint-every",
        "3",
    ]);
    splash()
        .args(base)
        .args([
            "--frames",
            "15",
            "--every",
            "1",
            "--end",
            "6",
            "--checkpoint-every",
            "3",
        ])
        .arg("--metrics")
        .arg(&metrics)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    splash()
        .args(base)
        .args([
            "--frames",
            "15",
            "--every",
            "2",
            "--checkpoint-every",
            "3",
            "--resume",
        ])
        .arg("--apng")
        .arg(&anim)
        .arg("--metrics")
        .arg(&metrics)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let reader = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&anim).unwrap()))
        .read_info()
        .unwrap();
    assert_eq!(reader.info().animation_control.unwrap().num_frames, 8);
    let lines: Vec<u64> = std::fs::read_to_string(&metrics)
        .unwrap()
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["frame"]
                .as_u64()
                .unwrap()
        })
        .collect();
    assert_eq!(lines, [0, 2, 4, 6, 8, 10, 12, 14]);
}

#[test]
fn a_fresh_run_deletes_checkpoints_of_another_scene_it_overwrites() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let base = [
        "render",
        "fountain",
        "--frames",
        "12",
        "--width",
        "32",
        "--height",
        "24",
        "--checkpoint-every",
        "4",
    ];
    splash()
        .args(base)
        .args(["--seed", "1"])
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    // Same scene again: its checkpoints hold for the same frames and stay.
    splash()
        .args(base)
        .args(["--seed", "1", "--end", "5"])
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .stderr(contains("deleted").not());
    splash()
        .args(base)
        .args(["--seed", "7", "--end", "9"])
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .stderr(contains("deleted").and(contains("seed")));
    // Only the new run's checkpoints are left, and a resume of it works.
    let left: Vec<u64> = splash::checkpoint::list(&out.join("checkpoints"))
        .iter()
        .map(|c| c.0)
        .collect();
    assert_eq!(left, [9, 8]);
    splash()
        .args(base)
        .args(["--seed", "7", "--resume"])
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .stderr(contains("resuming after frame 9"));
}

/// A checkpoint of another scene is named as such, with both scenes and the flag, not as the
/// first setting that differs (`camera.eye`).
#[test]
fn a_checkpoint_of_another_scene_names_both_scenes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f");
    let small = ["--frames", "3", "--width", "32", "--height", "24"];
    splash()
        .args(["render", "fountain", "--checkpoint-every", "1", "-q"])
        .args(small)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let ckpt = out
        .join("checkpoints")
        .join(splash::checkpoint::file_name(1));
    let o = splash()
        .args(["render", "sph-emitter"])
        .args(small)
        .arg("--out")
        .arg(dir.path().join("e"))
        .arg("--from-checkpoint")
        .arg(&ckpt)
        .assert()
        .failure()
        .get_output()
        .clone();
    let e = one_line_error(&o);
    assert!(
        e.contains("--from-checkpoint")
            && e.contains("is of scene `fountain` (a fountain), but this run renders `sph-emitter` (an SPH simulation)"),
        "{e}"
    );
    assert!(!e.contains("camera.eye"), "{e}");
    let o = splash()
        .args(["render", "surface-drop", "--resume"])
        .args(small)
        .arg("--out")
        .arg(&out)
        .assert()
        .failure()
        .get_output()
        .clone();
    let e = one_line_error(&o);
    assert!(
        e.contains("--resume")
            && e.contains("`fountain` (a fountain)")
            && e.contains("`surface-drop`"),
        "{e}"
    );
}

/// An earlier run's frame that a resumed run reads back for its animation is judged by its
/// header: one declaring 16384² in a 32×24 render is refused before it is decoded (it took
/// 1 GiB before), naming the frame and both sizes, and no animation is written.
#[test]
fn an_earlier_frame_declaring_another_size_is_refused_from_its_header() {
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "render",
        "surface-rain",
        "--width",
        "32",
        "--height",
        "24",
        "-q",
        "--checkpoint-every",
        "10",
        "--out",
        "o",
    ];
    splash()
        .current_dir(dir.path())
        .args(base)
        .args(["--frames", "30"])
        .assert()
        .success();
    let bomb = crate::common::bomb(16384, 16384);
    std::fs::write(dir.path().join("o/frame_00003.png"), &bomb).unwrap();
    let args: Vec<&str> = base
        .iter()
        .copied()
        .chain(["--frames", "40", "--resume", "--apng", "a.png"])
        .collect();
    // 1 GiB of address space: enough for the GL context, not for the declared frame's pixels.
    let r = crate::common::run_limited(dir.path(), &args, 1024, crate::common::SECS);
    crate::common::assert_refused(
        &r,
        "o/frame_00003.png: it declares 16384×16384, this run is 32×24",
    );
    assert!(!dir.path().join("a.png").exists());
    crate::common::assert_unchanged(&dir.path().join("o/frame_00003.png"), &bomb);
}
