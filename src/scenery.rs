//! The scenery of a scene: its `[sky]` and `[pool]` tables turned into draw data, once per
//! render. SPH scenes have none (they are side views of a tank and draw their own walls).

use crate::draw::{PoolDraw, Scenery, SkyDraw, SurfaceDraw};
use crate::scene::{Fountain, Scene, SimConfig};

/// How much wider than the farthest landing point the fountain's basin is by default.
const BASIN_MARGIN: f64 = 1.2;

pub fn of(scene: &Scene) -> Option<Scenery> {
    let s = &scene.sky;
    let sky = SkyDraw {
        show: s.show,
        zenith: s.zenith,
        horizon: s.horizon,
        ground: s.ground,
        sun: glam::Vec3::from(s.sun)
            .normalize_or(glam::Vec3::Y)
            .to_array(),
    };
    let p = &scene.pool;
    let pool = |centre: [f64; 2], half: [f64; 2], level: f64| PoolDraw {
        centre: centre.map(|x| x as f32),
        half: half.map(|x| x as f32),
        level: level as f32,
        depth: p.depth as f32,
        rim: p.rim as f32,
        deck: p.deck as f32,
        tile: p.tile as f32,
        colour: p.colour,
        grout: p.grout,
        deck_colour: p.deck_colour,
        clarity: p.clarity as f32,
    };
    let show = s.show && p.show;
    match &scene.sim {
        SimConfig::Sph(_) => None,
        SimConfig::Surface { surface, .. } => {
            // The grid is centred on the origin (`HeightField`), its rest level y = 0.
            let half = [
                0.5 * surface.cols as f64 * surface.cell_size,
                0.5 * surface.rows as f64 * surface.cell_size,
            ];
            Some(Scenery {
                sky,
                pool: show.then(|| pool([0.0, 0.0], half, 0.0)),
                basin: None,
                far: scene.camera.far,
            })
        }
        SimConfig::Fountain(f) => {
            let half = p
                .size
                .map(|[x, z]| [0.5 * x, 0.5 * z])
                .unwrap_or_else(|| [basin_half(f); 2]);
            let pool = show.then(|| pool([0.0, 0.0], half, f.floor));
            let basin = pool.map(|pool| flat_water(&pool));
            Some(Scenery {
                sky,
                pool,
                basin,
                far: scene.camera.far,
            })
        }
    }
}

/// Half the side of a square basin that holds every landing point: per layer, its fastest
/// horizontal speed times the flight of its highest throw down to the floor, and a margin.
/// Layers that throw nothing, or a fountain whose particles never fall back, get a 1 m basin.
fn basin_half(f: &Fountain) -> f64 {
    let g = f.gravity;
    let farthest = f
        .layers
        .iter()
        .filter(|l| l.share > 0)
        .map(|l| {
            let fast = l.speed + l.speed_variance;
            let angle = |deg: f64| deg.clamp(0.0, 90.0).to_radians();
            let vh = fast * angle(l.elevation_deg - l.elevation_variance_deg).cos();
            let vy = fast * angle(l.elevation_deg + l.elevation_variance_deg).sin();
            // Thrown from y = 0 up at vy, it meets y = floor after t: floor = vy·t − g·t²/2.
            let t = (vy + (vy * vy - 2.0 * g * f.floor).max(0.0).sqrt()) / g;
            vh * t
        })
        .fold(0.0f64, f64::max);
    if g > 0.0 && farthest.is_finite() && farthest > 0.0 {
        (BASIN_MARGIN * farthest).min(crate::scene::MAX_POOL_SIZE)
    } else {
        1.0
    }
}

/// Still water filling `pool` at its level: a 2 × 2 grid whose cell centres are the corners.
fn flat_water(pool: &PoolDraw) -> SurfaceDraw {
    let cell = 2.0 * pool.half[0].max(pool.half[1]);
    SurfaceDraw {
        cols: 2,
        rows: 2,
        cell_size: cell,
        origin: [pool.centre[0] - cell, pool.centre[1] - cell],
        heights: vec![pool.level; 4],
        colour: [0.05, 0.25, 0.45],
        shininess: 100.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fountains_basin_holds_every_landing_point() {
        let scene = Scene::load("fountain").unwrap();
        let SimConfig::Fountain(f) = &scene.sim else {
            panic!("the fountain is a fountain");
        };
        let scenery = of(&scene).unwrap();
        let pool = scenery.pool.unwrap();
        // The farthest throw: the flatter layer at its fastest, landing where it meets the floor.
        let l = &f.layers[0];
        let v = l.speed + l.speed_variance;
        let range = v * v * (2.0 * l.elevation_deg.to_radians()).sin() / f.gravity;
        assert!(pool.half[0] as f64 > range, "{} ≤ {range}", pool.half[0]);
        let water = scenery.basin.unwrap();
        assert_eq!(water.heights, vec![f.floor as f32; 4]);
    }

    #[test]
    fn sph_scenes_have_no_scenery_and_a_hidden_sky_hides_the_pool() {
        assert!(of(&Scene::load("sph-dam-break").unwrap()).is_none());
        let mut scene = Scene::load("surface-rain").unwrap();
        assert!(of(&scene).unwrap().pool.is_some());
        scene.sky.show = false;
        let scenery = of(&scene).unwrap();
        assert!(scenery.pool.is_none() && !scenery.sky.show);
    }
}
