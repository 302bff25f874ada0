//! Every built-in scene simulated for 100× its length stays bounded: the guard never trips and
//! every frame's draw data is finite. Slow (minutes), so ignored by default:
//!
//!     cargo test --release --test integration long_runs -- --ignored --nocapture

use splash::draw::DrawData;
use splash::scene::Scene;
use splash::sim;

fn hundredfold(name: &str) {
    let scene = Scene::load(name).unwrap();
    let mut s = sim::build(&scene).unwrap();
    let frames = 100 * scene.output.frames as u64;
    let mut draw = DrawData::default();
    let t0 = std::time::Instant::now();
    for frame in 1..frames {
        for _ in 0..scene.output.steps_per_frame {
            s.step()
                .unwrap_or_else(|e| panic!("{name}, frame {frame}: {e}"));
        }
        s.end_frame()
            .unwrap_or_else(|e| panic!("{name}, frame {frame}: {e}"));
        draw.clear();
        s.draw(&mut draw);
        assert!(
            draw.points
                .iter()
                .all(|p| p.pos.iter().all(|x| x.is_finite())),
            "{name}, frame {frame}: a sprite is not finite"
        );
        if let Some(surface) = &draw.surface {
            assert!(
                surface.heights.iter().all(|h| h.is_finite()),
                "{name}, frame {frame}"
            );
        }
    }
    let metrics: Vec<String> = s
        .metrics()
        .iter()
        .map(|(k, v)| format!("{k} {v:.4e}"))
        .collect();
    eprintln!(
        "{name}: {frames} frames, {:.1} s simulated in {:.1} s; {}",
        s.time(),
        t0.elapsed().as_secs_f64(),
        metrics.join(", ")
    );
}

macro_rules! long_run {
    ($($test:ident => $scene:literal),* $(,)?) => {$(
        #[test]
        #[ignore = "minutes: cargo test --release --test integration long_runs -- --ignored"]
        fn $test() {
            hundredfold($scene);
        }
    )*};
}

long_run! {
    fountain => "fountain",
    waves_drop => "surface-drop",
    waves_standing => "surface-standing",
    waves_strokes => "surface-strokes",
    waves_rain => "surface-rain",
    sph_falling_square => "sph-falling-square",
    sph_dam_break => "sph-dam-break",
    sph_dam_break_3d => "sph-dam-break-3d",
    sph_emitter => "sph-emitter",
}

/// The list above is every built-in scene.
#[test]
fn every_builtin_scene_has_a_long_run() {
    let src = include_str!("long_runs.rs");
    for (name, _, _) in splash::scene::BUILTIN {
        assert!(
            src.contains(&format!("=> \"{name}\"")),
            "{name} has no long run"
        );
    }
}
