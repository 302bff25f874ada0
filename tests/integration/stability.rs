//! Property tests over random scene parameters, valid or not, for each simulation: the scene is
//! refused with a named key, or it runs and every frame it hands the renderer is finite (and
//! bounded), or it stops with the documented blow-up error before a bad frame — never a bad frame
//! that passed the guard, never a panic. Runs simulation only (the guard runs before drawing,
//! exactly as in `splash render`). Shrunk failures proptest finds are kept in
//! `tests/integration/stability.proptest-regressions` and replayed first on every run. And a
//! step that needs more substeps than the scene allows is said to be that, not a blow-up.

use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use splash::draw::DrawData;
use splash::scene::{self, Initial, KernelSet, Scene, SolverKind, StateEquation, WallRule};
use splash::sim::{self, SimError};

use crate::common::{assert_refused, run_limited};

#[derive(Debug)]
enum Outcome {
    Refused(String),
    Ran,
    BlewUp(String),
}

/// Run `frames` frames the way the render loop does and check every frame that passes the guard.
fn run(scene: &Scene, frames: u32, bound: f32) -> Outcome {
    if let Err(e) = scene.validate("proptest") {
        return Outcome::Refused(e.to_string());
    }
    let mut s = match sim::build(scene) {
        Ok(s) => s,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    let mut draw = DrawData::default();
    for frame in 0..frames {
        if frame > 0 {
            let stepped = (0..scene.output.steps_per_frame)
                .try_for_each(|_| s.step())
                .and_then(|_| s.end_frame());
            match stepped {
                Ok(()) => {}
                Err(e @ SimError::BlowUp { .. }) => return Outcome::BlewUp(e.to_string()),
                // A documented stop too, naming its key (`sph.max_substeps`).
                Err(e @ SimError::TooManySubsteps { .. }) => {
                    return Outcome::BlewUp(e.to_string());
                }
                Err(e @ SimError::Interrupted { .. }) => panic!("nothing asked to stop: {e}"),
            }
        }
        draw.clear();
        s.draw(&mut draw);
        for p in &draw.points {
            assert!(
                p.pos.iter().all(|x| x.is_finite() && x.abs() <= bound),
                "frame {frame}: a sprite at {:?} passed the guard",
                p.pos
            );
        }
        if let Some(surface) = &draw.surface {
            assert!(
                surface
                    .heights
                    .iter()
                    .all(|h| h.is_finite() && h.abs() <= bound),
                "frame {frame}: a height out of bounds passed the guard"
            );
        }
    }
    Outcome::Ran
}

/// A refusal names the key; a blow-up names what to change (keys under one of `sections`).
fn check(outcome: Outcome, sections: &[&str]) {
    let named = |e: &str| sections.iter().any(|s| e.contains(s));
    match outcome {
        Outcome::Refused(e) => assert!(named(&e), "refusal without the key: {e}"),
        Outcome::BlewUp(e) => assert!(named(&e), "blow-up without a fix: {e}"),
        Outcome::Ran => {}
    }
}

proptest! {
    // Failures are kept beside this file: proptest's default (`SourceParallel`) would put them
    // in tests/proptest-regressions/, as this crate's folder holds a main.rs.
    #![proptest_config(ProptestConfig {
        cases: 96,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn fountain(
        dt in -0.01f64..0.2,
        gravity in -5.0f64..50.0,
        batch_every in 0u32..6,
        batch_size in 0u32..300,
        speed in -1.0f64..20.0,
        elevation in -10.0f64..100.0,
        seed in any::<u64>(),
    ) {
        let mut s = Scene::load("fountain").unwrap();
        let f = s.fountain_mut().unwrap();
        (f.dt, f.gravity, f.batch_every, f.batch_size) = (dt, gravity, batch_every, batch_size);
        f.layers[0].speed = speed;
        f.layers[0].elevation_deg = elevation;
        s.set_seed(seed);
        // Whatever flies is within reach of its launch speed and the floor.
        check(run(&s, 30, 1e4), &["fountain."]);
    }

    #[test]
    fn surface(
        cols in 1u32..48,
        rows in 1u32..48,
        cell in -0.005f64..0.05,
        speed in -0.1f64..3.0,
        dt in -0.001f64..0.05,
        auto in any::<bool>(),
        damping in -0.5f64..1.5,
        amplitude in -0.2f64..0.2,
        width in -0.01f64..0.2,
        rain in prop::option::of((-10.0f64..400.0, -1.0f64..20.0, -0.01f64..0.1)),
    ) {
        let mut s = Scene::load("surface-drop").unwrap();
        let scene::SimConfig::Surface { surface: w, rain: r } = &mut s.sim else {
            panic!("surface-drop is a wave scene")
        };
        (w.cols, w.rows, w.cell_size, w.wave_speed, w.dt) = (cols, rows, cell, speed, dt);
        w.auto_substeps = auto;
        w.damping = damping;
        w.initial = Initial::Bump { amplitude, centre: [0.0, 0.0], width };
        if let Some((rate, impact, radius)) = rain {
            *r = Some(scene::Rain { rate, impact, radius, ..Default::default() });
        }
        check(run(&s, 25, 10.0), &["surface.", "rain."]);
    }

    #[test]
    fn sph(
        spacing in 0.015f64..0.06,
        support in 0.5f64..4.0,
        sound_speed in 0.0f64..40.0,
        viscosity in -0.001f64..0.05,
        cfl in 0.02f64..1.2,
        fixed_dt in prop::option::of(1e-5f64..0.01),
        linear in any::<bool>(),
        kernel in 0usize..3,
        walls in 0usize..4,
        dfsph in any::<bool>(),
        artificial in -0.05f64..0.5,
        wall_friction in -0.01f64..0.05,
        tolerance in -0.001f64..0.05,
        max_iterations in 0u32..200,
    ) {
        let mut s = Scene::load("sph-falling-square").unwrap();
        let c = s.sph_mut().unwrap();
        c.spacing = spacing;
        c.support = support;
        c.sound_speed = sound_speed;
        c.viscosity = viscosity;
        c.cfl = cfl;
        c.fixed_dt = fixed_dt;
        c.state = if linear { StateEquation::Linear } else { StateEquation::Tait };
        c.kernel = [KernelSet::Wendland, KernelSet::Spiky, KernelSet::Muller][kernel];
        c.walls = [WallRule::Particles, WallRule::Reflect, WallRule::NoSlip, WallRule::Slip][walls];
        c.solver = if dfsph { SolverKind::Dfsph } else { SolverKind::Wcsph };
        c.artificial_viscosity = artificial;
        c.wall_friction = wall_friction;
        c.density_tolerance = tolerance;
        c.max_iterations = max_iterations;
        check(run(&s, 12, 100.0), &["sph."]);
    }
}

/// Found by the `surface` property (kept in stability.proptest-regressions too): heavy rain on a
/// 2×3 grid pumped waves metres high, which passed the energy guard because input may add
/// energy. The height guard now stops it, naming the rain's keys.
#[test]
fn regression_heavy_rain_on_a_tiny_grid_stops_instead_of_drawing_metre_high_waves() {
    let mut s = Scene::load("surface-drop").unwrap();
    let scene::SimConfig::Surface { surface: w, rain } = &mut s.sim else {
        panic!("surface-drop is a wave scene")
    };
    (w.cols, w.rows, w.cell_size, w.wave_speed, w.dt) = (
        2,
        3,
        0.005458454159536591,
        0.5288932275811494,
        0.011469656049421724,
    );
    w.auto_substeps = true;
    w.damping = 0.0;
    w.initial = Initial::Bump {
        amplitude: 0.0,
        centre: [0.0, 0.0],
        width: 0.18365251880173758,
    };
    *rain = Some(scene::Rain {
        rate: 196.07072688933945,
        impact: 17.58215592657226,
        radius: 0.0016667768850941356,
        ..Default::default()
    });
    match run(&s, 25, 10.0) {
        Outcome::BlewUp(e) => assert!(e.contains("rain.impact"), "{e}"),
        other => panic!("expected the height guard, got {other:?}"),
    }
}

/// A frame that needs more substeps than `sph.max_substeps` is not a blow-up: the message
/// names the key and about how many the step needed. Too few for any step of the scene is
/// refused before any work; enough for the start but not for the fluid's later speed stops the
/// run when it gets there.
#[test]
fn too_few_substeps_is_reported_as_such_not_as_a_blow_up() {
    let dir = tempfile::tempdir().unwrap();
    let render = |max: &str, frames: &str| {
        run_limited(
            dir.path(),
            &[
                "render",
                "sph-falling-square",
                "--out",
                "o",
                "--width",
                "32",
                "--height",
                "18",
                "--frames",
                frames,
                "--set",
                &format!("sph.max_substeps={max}"),
            ],
            8192,
            120,
        )
    };
    let r = render("1", "2");
    assert_refused(&r, "`sph.max_substeps` is 1");
    assert!(
        r.stderr.contains("raise sph.max_substeps to at least 10")
            && !r.stderr.contains("blew up")
            && !dir.path().join("o").exists(),
        "{}",
        r.stderr
    );
    // 10 cover a step at the expected top speed; the falling square goes faster.
    let r = render("10", "40");
    assert_refused(&r, "sph.max_substeps = 10");
    assert!(
        r.stderr.contains("raise sph.max_substeps to at least") && !r.stderr.contains("blew up"),
        "{}",
        r.stderr
    );
}
