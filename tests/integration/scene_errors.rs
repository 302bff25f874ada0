//! Scenes, `--set`s and flags that are refused: each runs the release binary (most under a
//! memory and a time limit) and must end refused with one line naming the file, key or flag and
//! why, before any work, or (valid input near a limit) finish within the limits. Careless and
//! hostile values (issue 13) sit beside the plain mistakes, and so do the sizes a scene's values
//! drive (grid cells, wall particles, strokes, drops), which are bounded before anything is
//! allocated.

use std::io::Write;
use std::path::Path;

use crate::common::{
    MEM_MIB, SECS, assert_refused, one_line_error, render_small, run_limited, splash,
};
use predicates::str::contains;

/// Seconds a size case may take: refused before any work, or a small render near the limit.
const SIZE_SECS: u64 = 60;

/// A misspelt key (the one scene-key typo tested) is named with its file and line, and nothing
/// is written.
#[test]
fn unknown_scene_key_names_file_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.toml"),
        "[fountain]\ndt = 0.01\nbatch_sise = 80\n",
    )
    .unwrap();
    let r = run_limited(
        dir.path(),
        &["render", "bad.toml", "--out", "o"],
        MEM_MIB,
        SECS,
    );
    assert_refused(&r, "batch_sise");
    assert!(
        r.stderr.contains("bad.toml") && r.stderr.contains("line 3"),
        "{}",
        r.stderr
    );
    assert!(
        !dir.path().join("o").exists(),
        "nothing is written for a bad scene"
    );
}

/// A flag's value goes through the scene's checks (named by its key); one clap cannot parse is
/// named by the flag.
#[test]
fn bad_flag_values_are_refused_with_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let r = run_limited(
        dir.path(),
        &["render", "fountain", "--out", "o", "--width", "0"],
        MEM_MIB,
        SECS,
    );
    assert_refused(&r, "output.width");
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

// Careless and hostile values (issue 13): accepted and doing nothing, or refused with the
// wrong words, or shaped to crash a parser.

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

// Sizes a scene's values drive: bounded before anything is allocated.

fn refused(dir: &Path, args: &[&str], names: &str) {
    let r = run_limited(dir, args, MEM_MIB, SIZE_SECS);
    assert_refused(&r, names);
}

/// `render SCENE` at 32×32, one frame, with `--set`s.
fn render_set(scene: &str, sets: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = ["render", scene, "--out", "o", "--frames", "2"]
        .map(String::from)
        .to_vec();
    args.extend(["--width", "32", "--height", "32"].map(String::from));
    for s in sets {
        args.extend(["--set".to_string(), s.to_string()]);
    }
    args
}

fn refused_set(scene: &str, sets: &[&str], names: &str) {
    let dir = tempfile::tempdir().unwrap();
    let args = render_set(scene, sets);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    refused(dir.path(), &args, names);
}

#[test]
fn an_sph_domain_whose_grid_or_walls_are_too_large_is_refused() {
    let small = "sph.blocks=[[0,0,0.1,0.1]]";
    for (domain, extra, names) in [
        ("[0,0,1e300,1e300]", "sph.walls=reflect", "sph.domain"),
        ("[0,0,1e20,1]", "sph.walls=slip", "sph.domain"),
        ("[0,0,1e6,1e6]", "sph.walls=particles", "sph.domain"),
        ("[0,0,1000,1000]", "sph.spacing=0.001", "sph.domain"),
        // A long thin tank: its grid within the limit, its walls 7.5 million particles.
        ("[0,0,25000,0.2]", "sph.spacing=0.02", "sph.walls"),
    ] {
        let domain = format!("sph.domain={domain}");
        refused_set("sph-dam-break", &[&domain, extra, small], names);
    }
    // The limit and the fix are in the line.
    let dir = tempfile::tempdir().unwrap();
    let args = render_set("sph-dam-break", &["sph.domain=[0,0,1e6,1e6]"]);
    let r = run_limited(dir.path(), &args, MEM_MIB, SIZE_SECS);
    assert!(
        r.stderr.contains("more than 16777216") && r.stderr.contains("larger sph.spacing"),
        "{}",
        r.stderr
    );
}

#[test]
fn particles_that_pile_up_or_fly_off_are_refused() {
    refused_set(
        "fountain",
        &["fountain.batch_size=1000000", "fountain.batch_every=1"],
        "fountain.batch_size",
    );
    refused_set("fountain", &["fountain.gravity=-9.81"], "fountain.gravity");
    refused_set("fountain", &["fountain.floor=-1e300"], "fountain.floor");
    refused_set("surface-rain", &["rain.gravity=-9.81"], "rain.gravity");
    refused_set(
        "surface-rain",
        &["rain.velocity=[0,1e6,0]"],
        "rain.velocity",
    );
    refused_set(
        "surface-rain",
        &["rain.rate=1000000", "rain.velocity=[0,20,0]"],
        "rain.rate",
    );
}

#[test]
fn a_huge_scene_file_is_refused_before_it_is_parsed() {
    let dir = tempfile::tempdir().unwrap();
    // 100 MB of strokes: refused by its size, without reading it all.
    let path = dir.path().join("strokes.toml");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    f.write_all(b"[surface]\n").unwrap();
    let stroke = b"[[surface.strokes]]\npoints = [[0.5, 0.5], [0.6, 0.6]]\n";
    for _ in 0..100_000_000 / stroke.len() {
        f.write_all(stroke).unwrap();
    }
    drop(f);
    let p = path.to_str().unwrap();
    let r = run_limited(dir.path(), &["render", p, "--out", "o"], 512, SIZE_SECS);
    assert_refused(&r, "16 MiB");
    assert!(r.elapsed.as_secs() < 10, "{:?}", r.elapsed);
    let r = run_limited(
        dir.path(),
        &["render", "/dev/zero", "--out", "o"],
        512,
        SIZE_SECS,
    );
    assert_refused(&r, "/dev/zero is larger than 16 MiB");
}

/// Under the size limit, the counts of strokes and points bound what the parsed scene may
/// hold: refused after parsing, within about a gigabyte.
#[test]
fn a_scene_of_too_many_strokes_or_points_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let strokes = "[[surface.strokes]]\npoints = [[0.5, 0.5]]\n".repeat(10_001);
    let points = format!(
        "[[surface.strokes]]\npoints = [{}]\n",
        "[0.5, 0.5],".repeat(1_000_001)
    );
    for (name, body, says) in [
        ("strokes.toml", strokes, "10001 strokes, more than 10000"),
        (
            "points.toml",
            points,
            "1000001 points in all, more than 1000000",
        ),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, format!("[surface]\n{body}")).unwrap();
        let p = path.to_str().unwrap();
        let r = run_limited(dir.path(), &["render", p, "--out", "o"], MEM_MIB, SIZE_SECS);
        assert_refused(&r, "surface.strokes");
        assert!(r.stderr.contains(says), "{}", r.stderr);
    }
}

#[test]
fn drops_whose_set_up_is_unbounded_are_refused_and_narrow_ones_are_cheap() {
    let grid = ["surface.cols=8192", "surface.rows=8192"];
    let wide = "surface.initial={shape=\"drops\",count=10000,amplitude=0.01,width=1.0}";
    refused_set(
        "surface-drop",
        &[grid[0], grid[1], wide],
        "surface.initial.count",
    );
    // Narrow drops on a large grid set up in seconds (each visits only the cells near it).
    let dir = tempfile::tempdir().unwrap();
    let narrow = "surface.initial={shape=\"drops\",count=10000,amplitude=0.01,width=0.01}";
    let cols = ["surface.cols=2048", "surface.rows=2048"];
    let mut args = render_set("surface-drop", &[cols[0], cols[1], narrow]);
    args[5] = "1".into();
    let r = run_limited(dir.path(), &args, MEM_MIB, SIZE_SECS);
    assert_eq!(r.status.and_then(|s| s.code()), Some(0), "{}", r.stderr);
}
