//! A checkpoint is not trusted: a crafted state (too many particles, particles far away, a
//! batch split or a stroke pointer of any size), a huge or lying header, and a
//! `--from-checkpoint` the run itself would prune are each refused in one line, exit 1, naming
//! what is wrong, under a memory and a time limit (issue 13).
//!
//! Crafted checkpoints are made by a small render with `--checkpoint-every`, their state bytes
//! decoded into mirrors of the simulations' state structs (postcard is not self-describing: the
//! same fields in the same order read the same bytes), edited, re-encoded with a fresh CRC, and
//! given back with `--from-checkpoint`.

use std::path::{Path, PathBuf};

use crate::common::{self, MEM_MIB, assert_refused, assert_unchanged, run_limited, splash};
use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};
use splash::checkpoint;
use splash::sim::particles::{Integrator, Particle};
use splash::sim::rng::SimRng;
use splash::sim::sph::dim::D2;
use splash::sim::sph::fluid::Fluid;
use splash::sim::sph::solver::Progress;
use splash::sim::surface::HeightField;

/// Seconds a case may take: refused after a GL context at most.
const SECS: u64 = 60;

/// `splash::sim::particles::ParticleSystem`, field for field.
#[derive(Serialize, Deserialize)]
struct System {
    particles: Vec<Particle>,
    gravity: DVec3,
    integrator: Integrator,
    floor: f64,
    steps_done: u64,
    born: u64,
    died: u64,
}

/// `splash::sim::fountain::BatchSplit`.
#[derive(Serialize, Deserialize)]
struct Split {
    n: u64,
    shares: Vec<u64>,
    total: i64,
    acc: Vec<i64>,
}

/// The fountain's saved state.
#[derive(Serialize, Deserialize)]
struct FountainState {
    system: System,
    rng: SimRng,
    steps: u64,
    split: Split,
    born_per_layer: Vec<u64>,
}

/// The surface's saved state.
#[derive(Serialize, Deserialize)]
struct SurfaceState {
    field: HeightField,
    steps: u64,
    stroke_last: Vec<Option<(i64, i64)>>,
    rain: Option<(System, SimRng, f64)>,
    energy_ref: f64,
    energy: f64,
    input_since_check: bool,
    brush_cells: u64,
    drops_hit: u64,
}

/// The SPH solver's saved state, and the scene's.
#[derive(Serialize, Deserialize)]
struct SolverState {
    fluid: Fluid<D2>,
    progress: Progress,
}

#[derive(Serialize, Deserialize)]
struct SphState {
    solver: SolverState,
    steps: u64,
    emitted: u64,
    carry: f64,
    last_substeps: u32,
}

const SIZE: [&str; 4] = ["--width", "32", "--height", "32"];

/// A checkpoint of `scene` at frame 2, from a small render into `dir/made`.
fn checkpoint_of(dir: &Path, scene: &str) -> PathBuf {
    let out = dir.join("made");
    let _gl = common::gl_lock();
    splash()
        .args(["render", scene, "--frames", "3", "--checkpoint-every", "1"])
        .args(SIZE)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    checkpoint::folder(&out).join(checkpoint::file_name(2))
}

/// The checkpoint of `scene` with its state edited as `T` by `edit`, resumed: it must be
/// refused in one line that says `names`.
fn resume_edited<T: Serialize + for<'a> Deserialize<'a>>(
    scene: &str,
    edit: impl Fn(&mut T),
    names: &str,
) {
    let dir = tempfile::tempdir().unwrap();
    let path = checkpoint_of(dir.path(), scene);
    let mut c = checkpoint::read(&path).unwrap();
    let mut state: T = postcard::from_bytes(&c.state).unwrap();
    // Re-encoded unedited, the state is the same bytes: the mirror is faithful.
    assert_eq!(postcard::to_stdvec(&state).unwrap(), c.state, "{scene}");
    edit(&mut state);
    c.state = postcard::to_stdvec(&state).unwrap();
    let edited = dir.path().join("edited.splash");
    std::fs::write(&edited, checkpoint::encode(&c)).unwrap();
    let mut args = vec!["render", scene, "--frames", "6", "--out", "again"];
    args.extend(SIZE);
    args.extend(["--from-checkpoint", edited.to_str().unwrap()]);
    let r = run_limited(dir.path(), &args, MEM_MIB, SECS);
    assert_refused(&r, names);
    assert!(r.stderr.contains("cannot resume from"), "{}", r.stderr);
}

#[test]
fn a_fountain_batch_split_of_any_size_is_refused() {
    for n in [1u64 << 40, u64::MAX] {
        resume_edited(
            "fountain",
            |s: &mut FountainState| s.split.n = n,
            "fountain.batch_size is 80",
        );
    }
}

#[test]
fn fountain_particles_far_away_or_too_many_are_refused() {
    resume_edited(
        "fountain",
        |s: &mut FountainState| s.system.particles[0].pos.y = 1e300,
        "reach",
    );
    resume_edited(
        "fountain",
        |s: &mut FountainState| {
            let p = s.system.particles[0];
            s.system.particles.resize(200_000, p);
        },
        "the saved state has 200000 particles alive",
    );
}

#[test]
fn a_stroke_pointer_off_its_path_is_refused() {
    resume_edited(
        "surface-strokes",
        |s: &mut SurfaceState| s.stroke_last[0] = Some((1 << 40, 1 << 40)),
        "surface.strokes[0]",
    );
}

#[test]
fn rain_drops_far_away_are_refused() {
    resume_edited(
        "surface-rain",
        |s: &mut SurfaceState| {
            let rain = &mut s.rain.as_mut().unwrap().0;
            rain.particles.push(Particle::new(
                DVec3::new(0.0, -1e300, 0.0),
                DVec3::ZERO,
                0.01,
            ));
        },
        "rain: the saved particle",
    );
}

#[test]
fn sph_particles_outside_the_box_or_piled_up_are_refused() {
    for x in [1e300, -1e300] {
        resume_edited(
            "sph-falling-square",
            |s: &mut SphState| s.solver.fluid.pos[0] = DVec2::splat(x),
            "outside the box",
        );
    }
    resume_edited(
        "sph-falling-square",
        |s: &mut SphState| {
            let p = s.solver.fluid.pos[0];
            (0..200_000).for_each(|_| s.solver.fluid.push(p, DVec2::ZERO, 1000.0));
        },
        "200900 SPH particles; this scene holds 900 to 900",
    );
}

#[test]
fn a_huge_or_lying_checkpoint_is_refused_from_its_header() {
    let dir = tempfile::tempdir().unwrap();
    let good = checkpoint_of(dir.path(), "fountain");
    let bytes = std::fs::read(&good).unwrap();
    let run = |file: &Path, mem: u64| {
        let mut args = vec!["render", "fountain", "--frames", "6", "--out", "again"];
        args.extend(SIZE);
        args.extend(["--from-checkpoint", file.to_str().unwrap()]);
        run_limited(dir.path(), &args, mem, SECS)
    };
    // 3 GB (sparse), declaring all of it: refused from the header in far less memory.
    let huge = dir.path().join("huge.splash");
    let size = 3u64 << 30;
    let mut head = bytes[..20].to_vec();
    head[12..20].copy_from_slice(&(size - 24).to_le_bytes());
    std::fs::write(&huge, &head).unwrap();
    let f = std::fs::OpenOptions::new().write(true).open(&huge).unwrap();
    f.set_len(size).unwrap();
    let r = run(&huge, 1024);
    assert_refused(&r, "more than the 2 GiB");
    // 3 GB of zeros: not a checkpoint, said at once.
    let zeros = dir.path().join("zeros.splash");
    std::fs::File::create(&zeros)
        .unwrap()
        .set_len(size)
        .unwrap();
    assert_refused(&run(&zeros, 1024), "not a splash checkpoint");
    // A length of 2⁶⁴ − 1 is named as it is, not wrapped around.
    let lying = dir.path().join("lying.splash");
    let mut b = bytes.clone();
    b[12..20].copy_from_slice(&u64::MAX.to_le_bytes());
    std::fs::write(&lying, &b).unwrap();
    assert_refused(
        &run(&lying, MEM_MIB),
        "declares a body of 18446744073709551615 bytes",
    );
}

#[test]
fn a_from_checkpoint_the_run_would_prune_is_refused_and_one_it_keeps_is_not() {
    let _gl = common::gl_lock();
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

/// A FIFO named like a checkpoint in `OUT/checkpoints` (or in `--checkpoints DIR`) is judged
/// without being opened for a blocking read: a render, a resume, a part and `simulate` go on or
/// refuse at once instead of waiting for a writer that never comes.
#[test]
fn a_fifo_named_like_a_checkpoint_is_not_waited_on() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let small = ["--frames", "4", "--width", "32", "--height", "24", "-q"];
    let runs: [&[&str]; 5] = [
        &["render", "fountain", "--out", "c"],
        &[
            "render",
            "fountain",
            "--out",
            "c",
            "--checkpoint-every",
            "1",
        ],
        &[
            "render",
            "fountain",
            "--out",
            "c",
            "--checkpoint-every",
            "1",
            "--resume",
        ],
        &["render", "fountain", "--out", "c", "--part", "0/2"],
        &[
            "simulate",
            "fountain",
            "--out",
            "c",
            "--checkpoints-for",
            "2",
        ],
    ];
    for run in runs {
        let fifo = d.join("c/checkpoints/ckpt_00000009.splash");
        std::fs::create_dir_all(fifo.parent().unwrap()).unwrap();
        if !fifo.exists() {
            common::mkfifo(&fifo);
        }
        let args: Vec<&str> = run.iter().chain(&small).copied().collect();
        let r = run_limited(d, &args, MEM_MIB, 20);
        assert!(
            r.status.is_some(),
            "{args:?} waited on the FIFO: {}",
            r.stderr
        );
        assert_eq!(r.status.unwrap().code(), Some(0), "{args:?}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    }
    std::fs::create_dir_all(d.join("sim/checkpoints")).unwrap();
    common::mkfifo(&d.join("sim/checkpoints/ckpt_00000001.splash"));
    let args = [
        "render",
        "fountain",
        "--frames",
        "4",
        "--width",
        "32",
        "--height",
        "24",
        "--out",
        "p",
        "--part",
        "1/2",
        "--checkpoints",
        "sim",
    ];
    let r = run_limited(d, &args, MEM_MIB, 20);
    assert_refused(
        &r,
        "sim/checkpoints/ckpt_00000001.splash is not valid: it is a FIFO",
    );
}
