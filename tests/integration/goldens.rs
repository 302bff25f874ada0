//! Golden-image tests: built-in scenes rendered small on Mesa llvmpipe and compared with the
//! images in `golden/` under `compare::Tolerance`. On failure the actual and a diff image are
//! written under `target/golden-failures/` and the numbers printed.
//! `SPLASH_BLESS=1 cargo test --release --test integration goldens -- --nocapture` rewrites the
//! goldens that no longer match (on purpose only: say why in the commit and quote the old-vs-new
//! numbers it prints).

use std::path::Path;

use image::RgbaImage;
use splash::compare::{self, Tolerance};
use splash::job::{self, RunOptions};
use splash::output::{MemorySink, png::PngSequence};
use splash::scene::{Look, Scene};

use crate::common::{self, root};

fn small(name: &str, size: u32, frames: u32) -> Scene {
    let mut s = Scene::load(name).unwrap();
    s.output.width = size;
    s.output.height = size;
    s.output.frames = frames;
    s
}

fn render_kept(scene: &Scene, keep: &[u64]) -> Vec<(u64, RgbaImage)> {
    let _gl = common::gl_lock();
    let mut sink = MemorySink {
        keep: keep.to_vec(),
        frames: Vec::new(),
    };
    let report = job::render(scene, &RunOptions::default(), &mut sink).unwrap();
    eprintln!("renderer: {}", report.info.gl_renderer);
    assert_eq!(
        report.render.frames_read,
        keep.len() as u64,
        "only kept frames are read back"
    );
    sink.frames
        .into_iter()
        .map(|f| {
            (
                f.index,
                RgbaImage::from_raw(f.width, f.height, f.rgba).unwrap(),
            )
        })
        .collect()
}

fn check_goldens(dir: &str, frames: &[(u64, RgbaImage)]) {
    let golden = root().join("golden").join(dir);
    let bless = std::env::var_os("SPLASH_BLESS").is_some_and(|v| v == "1");
    let tol = Tolerance::default();
    let mut failures = Vec::new();
    for (index, actual) in frames {
        let name = format!("frame_{index:05}.png");
        let path = golden.join(&name);
        if bless {
            // Only goldens that no longer match (or are missing) are rewritten, so a bless
            // never churns files over invisible low-bit noise.
            if path.exists() {
                let old = compare::load(&path).unwrap();
                match compare::compare(&old, actual, tol) {
                    Ok(c) if c.passed() => {
                        eprintln!("bless {dir}/{name}: kept, still matches: {c}");
                        continue;
                    }
                    Ok(c) => eprintln!("bless {dir}/{name}: rewritten, old vs new {c}"),
                    Err(e) => eprintln!("bless {dir}/{name}: rewritten, {e}"),
                }
            } else {
                eprintln!("bless {dir}/{name}: new");
            }
            std::fs::create_dir_all(&golden).unwrap();
            actual.save(&path).unwrap();
            continue;
        }
        assert!(
            path.exists(),
            "missing golden {}; create it with SPLASH_BLESS=1 cargo test --release --test integration goldens",
            path.display()
        );
        let expected = compare::load(&path).unwrap();
        let c = compare::compare(&expected, actual, tol).unwrap();
        eprintln!("{dir}/{name}: {c}");
        if !c.passed() {
            let out = root().join("target/golden-failures").join(dir);
            std::fs::create_dir_all(&out).unwrap();
            let a = out.join(format!("frame_{index:05}.actual.png"));
            let d = out.join(format!("frame_{index:05}.diff.png"));
            actual.save(&a).unwrap();
            compare::diff_image(&expected, actual, tol)
                .save(&d)
                .unwrap();
            failures.push(format!(
                "{dir}/{name}: {c}\n  actual: {}\n  diff:   {}",
                a.display(),
                d.display()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "golden mismatch:\n{}",
        failures.join("\n")
    );
}

#[test]
fn fountain_matches_goldens() {
    let scene = small("fountain", 256, 120);
    check_goldens("fountain", &render_kept(&scene, &[0, 10, 40, 119]));
}

#[test]
fn fountain_with_msaa_matches_goldens() {
    let mut scene = small("fountain", 256, 60);
    scene.output.samples = 4;
    check_goldens("fountain-msaa4", &render_kept(&scene, &[30, 59]));
}

#[test]
fn frames_show_the_fountain_growing_then_levelling_off() {
    // The particles alone on the background, so every lit pixel is a particle.
    let mut scene = small("fountain", 128, 200);
    scene.sky.show = false;
    let frames = render_kept(&scene, &[0, 5, 100, 199]);
    let lit = |img: &RgbaImage| img.pixels().filter(|p| p.0[2] > 60).count();
    let counts: Vec<usize> = frames.iter().map(|(_, i)| lit(i)).collect();
    assert_eq!(counts[0], 0, "frame 0 is t = 0: nothing born yet");
    assert!(counts[1] > 0 && counts[1] < counts[2], "{counts:?}");
    let steady = (counts[2] as f64 - counts[3] as f64).abs() / counts[2] as f64;
    assert!(steady < 0.25, "coverage should level off: {counts:?}");
}

fn png_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().into_string().unwrap(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// Same seed → byte-identical PNG files, whatever the number of simulation or encoder threads.
#[test]
fn same_seed_gives_byte_identical_pngs_for_any_thread_count() {
    let mut scene = small("fountain", 96, 25);
    // Enough particles (≈ 40k alive) that the particle update takes its parallel path.
    let f = scene.fountain_mut().unwrap();
    f.batch_size = 2000;
    let run_with = |scene: &Scene, sim_threads: usize, encoders: usize| {
        let dir = tempfile::tempdir().unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(sim_threads)
            .build()
            .unwrap();
        let _gl = common::gl_lock();
        let mut sink = PngSequence::new(dir.path(), encoders, 96 * 96 * 4).unwrap();
        let report = pool
            .install(|| job::render(scene, &RunOptions::default(), &mut sink))
            .unwrap();
        assert!(
            report.counters.particles > 8192,
            "{}",
            report.counters.particles
        );
        png_bytes(dir.path())
    };
    let a = run_with(&scene, 1, 1);
    assert_eq!(a.len(), 25);
    assert!(
        a == run_with(&scene, 2, 2),
        "frames differ between 1 and 2 threads"
    );
    assert!(
        a == run_with(&scene, 1, 2),
        "frames differ between two identical runs"
    );
    let mut other = scene.clone();
    other.fountain_mut().unwrap().seed += 1;
    assert!(
        a != run_with(&other, 1, 1),
        "another seed must give other frames"
    );
}

#[test]
fn waves_drop_matches_goldens() {
    let scene = small("surface-drop", 256, 61);
    check_goldens("surface-drop", &render_kept(&scene, &[0, 20, 60]));
}

#[test]
fn waves_standing_matches_goldens() {
    let scene = small("surface-standing", 256, 51);
    check_goldens("surface-standing", &render_kept(&scene, &[0, 25, 50]));
}

#[test]
fn waves_strokes_matches_goldens() {
    let scene = small("surface-strokes", 256, 151);
    check_goldens("surface-strokes", &render_kept(&scene, &[30, 90, 150]));
}

#[test]
fn waves_rain_matches_goldens() {
    let scene = small("surface-rain", 256, 121);
    check_goldens("surface-rain", &render_kept(&scene, &[50, 120]));
}

/// An SPH scene drawn as it was before `sph.look` (each particle a sprite, the walls dots):
/// the goldens of that look stay as they were.
fn particles(name: &str, size: u32, frames: u32) -> Scene {
    let mut s = small(name, size, frames);
    s.sph_mut().unwrap().look = Some(Look::Particles);
    s
}

#[test]
fn sph_falling_square_matches_goldens() {
    let scene = particles("sph-falling-square", 256, 51);
    check_goldens("sph-falling-square", &render_kept(&scene, &[0, 25, 50]));
}

#[test]
fn sph_dam_break_matches_goldens() {
    let scene = particles("sph-dam-break", 256, 41);
    check_goldens("sph-dam-break", &render_kept(&scene, &[0, 20, 40]));
}

/// 3D: the particles through the perspective camera (the scene's own look).
#[test]
fn sph_dam_break_3d_matches_goldens() {
    let scene = small("sph-dam-break-3d", 256, 41);
    check_goldens("sph-dam-break-3d", &render_kept(&scene, &[0, 20, 40]));
}

#[test]
fn sph_emitter_matches_goldens() {
    let scene = particles("sph-emitter", 256, 121);
    check_goldens("sph-emitter", &render_kept(&scene, &[40, 120]));
}

// The built-in SPH scenes as they render by default: liquid.

#[test]
fn sph_falling_square_liquid_matches_goldens() {
    let scene = small("sph-falling-square", 256, 51);
    check_goldens(
        "sph-falling-square-liquid",
        &render_kept(&scene, &[0, 25, 50]),
    );
}

#[test]
fn sph_dam_break_liquid_matches_goldens() {
    let scene = small("sph-dam-break", 256, 61);
    check_goldens(
        "sph-dam-break-liquid",
        &render_kept(&scene, &[0, 20, 40, 60]),
    );
}

#[test]
fn sph_emitter_liquid_matches_goldens() {
    let scene = small("sph-emitter", 256, 121);
    check_goldens("sph-emitter-liquid", &render_kept(&scene, &[40, 120]));
}
