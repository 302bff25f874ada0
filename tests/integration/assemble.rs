//! `splash assemble DIR` (issue 30): every frame judged whole (decoded, its size and colour type
//! the render's) with or without files to build, headers read before pixels, a running part
//! refused by the folder's lock, and the files it writes refused wherever `render` would refuse
//! them. Each refusal: exit 1, one `splash: error:` line naming the frame, flag or file, and the
//! file that must not change byte-unchanged.

use std::path::Path;

use splash::job::lock::{self, Claim};

use crate::common::{
    MEM_MIB, SECS, assert_refused, assert_unchanged, bomb, mkfifo, one_line_error, render_small,
    run_limited, splash,
};

/// A finished 4-frame render of 64×48 in `dir/name`.
fn rendered(dir: &Path, name: &str, width: &str) {
    let o = render_small("fountain", "4", width, "48")
        .current_dir(dir)
        .args(["-q", "--out", name])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn assemble(dir: &Path, args: &[&str]) -> std::process::Output {
    splash()
        .current_dir(dir)
        .arg("assemble")
        .args(args)
        .output()
        .unwrap()
}

/// A part's claim of frames 2..=3 of `dir`, held by this test process as a running part holds
/// it, until dropped.
fn hold_a_part(dir: &Path) -> lock::FolderLock {
    let claim = Claim::Part {
        render: "x".into(),
        part: "1/2".into(),
        first: 2,
        last: 3,
    };
    lock::acquire(dir, &claim).unwrap()
}

/// `assemble r` (no file asked) and `assemble r --apng a.png` both exit 1 naming `says`, and
/// write no a.png.
fn refused_both_ways(d: &Path, says: &str) {
    for args in [&["r"][..], &["r", "--apng", "a.png"][..]] {
        let o = assemble(d, args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {o:?}");
        let e = one_line_error(&o);
        assert!(e.contains(says), "{args:?}: {e}");
        assert!(!d.join("a.png").exists(), "{args:?}");
    }
}

#[test]
fn a_damaged_frame_fails_with_or_without_files_naming_the_first() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    rendered(d, "r", "64");
    rendered(d, "small", "32");
    let f2 = d.join("r/frame_00002.png");
    let good = std::fs::read(&f2).unwrap();
    let o = assemble(d, &["r"]);
    assert!(o.status.success(), "{o:?}");
    // Cut short: no end chunk.
    std::fs::write(&f2, &good[..good.len() / 2]).unwrap();
    refused_both_ways(d, "frame 2 (r/frame_00002.png) is damaged");
    // Whole at both ends, its pixels scrambled: only decoding finds it.
    let mut scrambled = good.clone();
    let n = scrambled.len();
    for b in &mut scrambled[60..n - 20] {
        *b ^= 0x5a;
    }
    std::fs::write(&f2, &scrambled).unwrap();
    refused_both_ways(
        d,
        "frame 2 (r/frame_00002.png) is damaged (cannot be decoded",
    );
    // Another render's frame, of another size.
    std::fs::copy(d.join("small/frame_00002.png"), &f2).unwrap();
    refused_both_ways(d, "declares 32×48 where the render's frames are 64×48");
    // A 16-bit grey frame of the right size.
    image::GrayImage::new(64, 48).save(&f2).unwrap();
    let img = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(64, 48);
    img.save(&f2).unwrap();
    refused_both_ways(d, "is 16-bit grey where a render writes 8-bit RGB or RGBA");
    // The first damaged frame is named, not a later one.
    std::fs::write(d.join("r/frame_00001.png"), b"x").unwrap();
    refused_both_ways(d, "frame 1 (");
}

#[test]
fn a_frame_that_declares_a_huge_size_is_refused_from_its_header() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    rendered(d, "r", "64");
    let bomb = bomb(16384, 16384);
    std::fs::write(d.join("r/frame_00003.png"), &bomb).unwrap();
    // 16384² as RGBA is 1 GiB: refused under a quarter of that.
    for args in [
        &["assemble", "r"][..],
        &["assemble", "r", "--apng", "a.png"][..],
    ] {
        let r = run_limited(d, args, 256, SECS);
        assert_refused(&r, "frame 3 (r/frame_00003.png) declares 16384×16384");
    }
    assert_unchanged(&d.join("r/frame_00003.png"), &bomb);
    assert!(!d.join("a.png").exists());
}

/// `splash assemble ARGS` run in `dir` with `dir/r` bound read-only over itself, in a private
/// mount namespace: a folder assemble may read but not write (a read-only mount, an archive).
fn assemble_read_only(dir: &Path, args: &str) -> std::process::Output {
    let script = format!(
        "mount --bind r r && mount -o remount,bind,ro r || exit 99; touch r/x 2>/dev/null && exit 98; exec {} assemble {args}",
        assert_cmd::cargo::cargo_bin("splash").display()
    );
    let o = std::process::Command::new("unshare")
        .current_dir(dir)
        .args(["-rm", "sh", "-c", &script])
        .env_remove("SPLASH_DEVICE")
        .output()
        .unwrap();
    assert_ne!(
        o.status.code(),
        Some(99),
        "the read-only bind failed: {o:?}"
    );
    assert_ne!(o.status.code(), Some(98), "the bind is writable: {o:?}");
    o
}

/// A folder assemble cannot write (its lock cannot be made there) is read without one, unless a
/// render holds the lock file it finds there: that one is still refused, naming the part.
#[test]
fn a_read_only_folder_is_assembled_unless_a_render_holds_it() {
    if !crate::common::require("unshare") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    rendered(d, "r", "64");
    let o = assemble(d, &["r", "--apng", "writable.png", "-q"]);
    assert!(o.status.success(), "{o:?}");
    let part = hold_a_part(&d.join("r"));
    let o = assemble_read_only(d, "r --apng held.png");
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    assert!(
        one_line_error(&o).contains("a part still rendering into it"),
        "{o:?}"
    );
    assert!(!d.join("held.png").exists());
    drop(part);
    let o = assemble_read_only(d, "r --apng read-only.png -q");
    assert!(o.status.success(), "{o:?}");
    assert!(
        std::fs::read(d.join("read-only.png")).unwrap()
            == std::fs::read(d.join("writable.png")).unwrap()
    );
}

#[cfg(unix)]
#[test]
fn a_frame_that_is_a_folder_fifo_or_link_is_said_to_be_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    rendered(d, "r", "64");
    let f1 = d.join("r/frame_00001.png");
    let saved = d.join("saved.png");
    std::fs::rename(&f1, &saved).unwrap();
    std::fs::create_dir(&f1).unwrap();
    refused_both_ways(d, "frame 1 (r/frame_00001.png) is a folder");
    std::fs::remove_dir(&f1).unwrap();
    mkfifo(&f1);
    let r = run_limited(d, &["assemble", "r"], MEM_MIB, SECS);
    assert_refused(&r, "frame 1 (r/frame_00001.png) is a FIFO");
    std::fs::remove_file(&f1).unwrap();
    std::os::unix::fs::symlink(&saved, &f1).unwrap();
    refused_both_ways(d, "frame 1 (r/frame_00001.png) is a symbolic link");
    std::fs::remove_file(&f1).unwrap();
    refused_both_ways(d, "frame 1 (r/frame_00001.png) is missing");
}

#[cfg(unix)]
#[test]
fn a_fifo_as_render_json_is_refused_not_waited_on() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    rendered(d, "r", "64");
    std::fs::remove_file(d.join("r/render.json")).unwrap();
    mkfifo(&d.join("r/render.json"));
    let r = run_limited(d, &["assemble", "r"], MEM_MIB, 10);
    assert_refused(&r, "r/render.json is a FIFO");
}

#[test]
fn a_folder_a_part_still_renders_into_is_refused_naming_its_pid() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    rendered(d, "r", "64");
    let manifest = std::fs::read(d.join("r/render.json")).unwrap();
    // This test process holds a part's claim, as a running part does.
    let part = hold_a_part(&d.join("r"));
    let o = assemble(d, &["r", "--apng", "a.png"]);
    assert_eq!(o.status.code(), Some(1));
    let e = one_line_error(&o);
    assert!(
        e.contains(&format!(
            "a part still rendering into it (pid {})",
            std::process::id()
        )) && e.contains("assemble it when the part ends")
            && !e.contains("render it again"),
        "{e}"
    );
    assert!(!d.join("a.png").exists());
    drop(part);
    // A whole render holding it is named by the pid in the lock.
    let whole = lock::acquire(&d.join("r"), &Claim::Whole).unwrap();
    let e = one_line_error(&assemble(d, &["r"]));
    assert!(
        e.contains(&format!(
            "being rendered by another splash (pid {})",
            std::process::id()
        )),
        "{e}"
    );
    drop(whole);
    let o = assemble(d, &["r", "--apng", "a.png", "-q"]);
    assert!(o.status.success(), "{o:?}");
    assert_unchanged(&d.join("r/render.json"), &manifest);
    assert!(
        !d.join("r/.splash.lock").exists(),
        "assemble releases its lock"
    );
}

#[cfg(unix)]
#[test]
fn the_files_assemble_writes_are_refused_where_render_refuses_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    rendered(d, "r", "64");
    rendered(d, "other", "64");
    std::fs::create_dir_all(d.join("other/checkpoints")).unwrap();
    std::fs::write(d.join("other/checkpoints/keep.bin"), b"state").unwrap();
    std::fs::create_dir(d.join("locked")).unwrap();
    std::fs::write(d.join("locked/.splash.lock"), b"").unwrap();
    std::fs::write(d.join("locked/notes.png"), b"mine").unwrap();
    std::fs::write(d.join("target.png"), b"linked").unwrap();
    std::os::unix::fs::symlink(d.join("target.png"), d.join("link.png")).unwrap();
    std::fs::hard_link(d.join("r/frame_00001.png"), d.join("hard.png")).unwrap();
    for (flag, file, says) in [
        (
            "--apng",
            "other/frame_00002.png",
            "would replace a file of the render in",
        ),
        (
            "--contact-sheet",
            "other/render.json",
            "would replace a file of the render in",
        ),
        (
            "--apng",
            "other/checkpoints/keep.bin",
            "would replace a file of the render in",
        ),
        ("--apng", "link.png", "is a symbolic link"),
        (
            "--contact-sheet",
            "hard.png",
            "is frame 1 of r (a hard link to it)",
        ),
        (
            "--apng",
            "r/frame_00003.png",
            "would replace the render's own frame",
        ),
        (
            "--apng",
            "r/render.json",
            "would replace the render's own render.json",
        ),
        (
            "--apng",
            "locked/notes.png",
            "the output folder of another render",
        ),
        (
            "--video",
            "locked/v.mp4",
            "the output folder of another render",
        ),
    ] {
        let before = std::fs::read(d.join(file)).ok();
        let o = assemble(d, &["r", flag, file]);
        assert_eq!(o.status.code(), Some(1), "{flag} {file}: {o:?}");
        let e = one_line_error(&o);
        assert!(
            e.contains(&format!("{flag} {file}")) && e.contains(says),
            "{e}"
        );
        if let Some(before) = before {
            assert_unchanged(&d.join(file), &before);
        }
    }
    assert!(
        std::fs::symlink_metadata(d.join("link.png"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_unchanged(&d.join("target.png"), b"linked");
}

/// While assemble runs (here held in its ffmpeg check by a slow stand-in for ffmpeg), the
/// folder is locked: a part started meanwhile is refused naming assemble's pid, and writes
/// nothing.
#[cfg(unix)]
#[test]
fn a_part_started_while_assemble_runs_is_refused() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    rendered(d, "r", "64");
    let manifest = std::fs::read(d.join("r/render.json")).unwrap();
    let frame = std::fs::read(d.join("r/frame_00000.png")).unwrap();
    let fake = d.join("slow-ffmpeg");
    std::fs::write(
        &fake,
        "#!/bin/sh\nsleep 4\necho ' V....D libx264 H.264'\ncat >/dev/null\nexit 1\n",
    )
    .unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("splash"))
        .current_dir(d)
        .env("SPLASH_FFMPEG", &fake)
        .args(["assemble", "r", "--video", "v.mp4", "-q"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let lock = d.join("r/.splash.lock");
    let start = std::time::Instant::now();
    while !std::fs::read_to_string(&lock).is_ok_and(|t| !t.trim().is_empty()) {
        assert!(
            start.elapsed().as_secs() < 20,
            "assemble never took the lock"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let o = render_small("sph-emitter", "4", "64", "48")
        .current_dir(d)
        .args(["-q", "--out", "r", "--part", "0/2"])
        .output()
        .unwrap();
    let _ = child.kill();
    let _ = child.wait();
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    let e = one_line_error(&o);
    assert!(
        e.contains(&format!("another splash (pid {})", child.id())),
        "{e}"
    );
    assert_unchanged(&d.join("r/render.json"), &manifest);
    assert_unchanged(&d.join("r/frame_00000.png"), &frame);
}

/// `--part I/2` of a 4-frame 64×48 fountain with `--seed seed` into `dir/name`.
fn part(dir: &Path, name: &str, part: &str, seed: &str) {
    let o = render_small("fountain", "4", "64", "48")
        .current_dir(dir)
        .args(["-q", "--out", name, "--part", part, "--seed", seed])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn frames_another_renders_part_wrote_are_refused_naming_both_renders() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    part(d, "r", "0/2", "1");
    part(d, "r", "1/2", "1");
    assert!(assemble(d, &["r"]).status.success());
    // Part 1 of another seed, its frames and its record copied over r's own.
    part(d, "other", "1/2", "2");
    for e in std::fs::read_dir(d.join("other")).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        if name.starts_with("frame_") || name.starts_with(".splash.done.") {
            std::fs::copy(d.join("other").join(&name), d.join("r").join(&name)).unwrap();
        }
    }
    let manifest = std::fs::read(d.join("r/render.json")).unwrap();
    let o = assemble(d, &["r", "--apng", "a.png"]);
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    let e = one_line_error(&o);
    assert!(
        e.contains("frame(s) (2..=3)") && e.contains("seed 1"),
        "{e}"
    );
    assert!(e.contains("part 1/2 of render"), "{e}");
    assert!(!d.join("a.png").exists());
    assert_unchanged(&d.join("r/render.json"), &manifest);
}
