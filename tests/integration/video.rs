//! `--video`: MP4 through ffmpeg. The encoding tests need ffmpeg and ffprobe: without them they
//! are skipped with a line, or fail where `SPLASH_REQUIRE` names ffmpeg (CI installs it); the
//! missing-ffmpeg error is tested everywhere.

use predicates::prelude::PredicateBooleanExt;
use predicates::str::contains;

use crate::common::{one_line_error, render_small, require, splash};

/// (frames, width, height, frame rate, pixel format, codec) as ffprobe reads them.
fn probe(path: &std::path::Path) -> (u64, u32, u32, String, String, String) {
    let out = std::process::Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-count_frames",
            "-show_entries",
            "stream=nb_read_frames,width,height,r_frame_rate,pix_fmt,codec_name",
            "-of",
            "json",
        ])
        .arg(path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let s = &v["streams"][0];
    let text = |k: &str| s[k].as_str().unwrap().to_string();
    (
        text("nb_read_frames").parse().unwrap(),
        s["width"].as_u64().unwrap() as u32,
        s["height"].as_u64().unwrap() as u32,
        text("r_frame_rate"),
        text("pix_fmt"),
        text("codec_name"),
    )
}

#[test]
fn video_has_every_frame_at_the_scene_rate_beside_the_pngs() {
    if !require("ffmpeg") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mp4 = dir.path().join("report/fountain.mp4");
    render_small("fountain", "12", "64", "48")
        .args(["-q"])
        .arg("--out")
        .arg(dir.path().join("f"))
        .arg("--video")
        .arg(&mp4)
        .assert()
        .success();
    assert_eq!(
        probe(&mp4),
        (12, 64, 48, "50/1".into(), "yuv420p".into(), "h264".into())
    );
    // The PNG sequence is complete too (beside the render's render.json and the record that it
    // finished), and no temporary file is left beside the video.
    assert_eq!(std::fs::read_dir(dir.path().join("f")).unwrap().count(), 14);
    assert_eq!(
        std::fs::read_dir(dir.path().join("report"))
            .unwrap()
            .count(),
        1
    );
}

#[test]
fn odd_sizes_are_padded_and_fps_overrides_the_scene() {
    if !require("ffmpeg") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mp4 = dir.path().join("odd.mp4");
    render_small("surface-drop", "7", "63", "37")
        .args(["--fps", "24", "--every", "2", "-q"])
        .arg("--out")
        .arg(dir.path().join("w"))
        .arg("--video")
        .arg(&mp4)
        .assert()
        .success();
    // Frames 0, 2, 4, 6; 63×37 padded to the next even size.
    assert_eq!(
        probe(&mp4),
        (4, 64, 38, "24/1".into(), "yuv420p".into(), "h264".into())
    );
}

#[test]
fn missing_ffmpeg_is_refused_before_any_work_with_the_install_command() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let o = splash()
        .env("SPLASH_FFMPEG", dir.path().join("no-ffmpeg-here"))
        .args(["render", "sph-dam-break", "--video", "a.mp4"])
        .arg("--out")
        .arg(&out)
        .assert()
        .failure()
        .stderr(contains("apt-get install ffmpeg"))
        .get_output()
        .clone();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(!out.exists(), "no work was done, not even the folder");
}

#[test]
fn ffmpeg_without_libx264_and_wrong_extensions_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    // An "ffmpeg" that runs but lists no encoders.
    let fake = dir.path().join("ffmpeg");
    std::fs::write(&fake, "#!/bin/sh\nexit 0\n").unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    splash()
        .env("SPLASH_FFMPEG", &fake)
        .args(["render", "fountain", "--video", "a.mp4"])
        .arg("--out")
        .arg(dir.path().join("x"))
        .assert()
        .failure()
        .stderr(contains("libx264"));
    splash()
        .args(["render", "fountain", "--video", "a.webm"])
        .arg("--out")
        .arg(dir.path().join("x"))
        .assert()
        .failure()
        .stderr(contains("must end in .mp4"));
}

#[test]
fn an_ffmpeg_that_fails_mid_run_is_one_error_and_leaves_no_partial_video() {
    let dir = tempfile::tempdir().unwrap();
    // Lists libx264 (so the check passes), then fails when asked to encode.
    let fake = dir.path().join("ffmpeg");
    std::fs::write(
        &fake,
        "#!/bin/sh\ncase \"$*\" in *-encoders*) echo ' V....D libx264 H.264';; *) echo 'boom' >&2; exit 1;; esac\n",
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let videos = dir.path().join("v");
    let o = splash()
        .env("SPLASH_FFMPEG", &fake)
        .args([
            "render", "fountain", "--frames", "30", "--width", "64", "--height", "48", "-q",
        ])
        .arg("--out")
        .arg(dir.path().join("f"))
        .arg("--video")
        .arg(videos.join("a.mp4"))
        .assert()
        .failure()
        .stderr(contains("video").and(contains("failed")))
        .get_output()
        .clone();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(std::fs::read_dir(&videos).unwrap().count(), 0, "{err}");
}

/// A rate of none, below none, not a number or too small to time a frame (1e-300 would make
/// each frame last 10³⁰⁰ s) is refused before any frame, not after the render: no folder, no
/// video.
#[test]
fn a_bad_frame_rate_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let mp4 = dir.path().join("v.mp4");
    for fps in ["0", "-5", "nan", "1e-300"] {
        let o = splash()
            .args(["render", "fountain", &format!("--fps={fps}"), "--video"])
            .arg(&mp4)
            .arg("--out")
            .arg(dir.path().join("x"))
            .assert()
            .failure()
            .code(1)
            .stderr(contains("output.fps"))
            .get_output()
            .clone();
        one_line_error(&o);
    }
    assert!(!dir.path().join("x").exists() && !mp4.exists());
}
