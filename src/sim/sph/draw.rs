//! How an SPH run is drawn: its particles as coloured sprites, or one body of liquid with
//! walls and foam.

use super::SphSim;
use super::dim::{Dim, Vector};
use crate::draw::{DrawData, PointSprite};
use crate::scene::{ColourBy, FOAM_SPEED_FRACTION};

impl<D: Dim> SphSim<D> {
    /// Each particle a sprite coloured by `colour_by`; in 2D the wall particles dim dots.
    pub(super) fn draw_particles(&self, out: &mut DrawData) {
        let s = &self.solver;
        // The walls' particles, dim, so the box is visible. In 3D they would stand in front
        // of the fluid (layers of them on every side of the box): the fluid alone is drawn.
        let wall_size = s.spacing() as f32;
        if D::N == 2 {
            out.points
                .extend(s.wall_particles().iter().map(|&p| PointSprite {
                    pos: D::xyz32(p),
                    size: wall_size,
                    colour: [0.35, 0.38, 0.45, 1.0],
                }));
        }
        let [lo, hi] = self.colour_range;
        let f = &s.fluid;
        out.points.extend((0..s.len()).map(|i| {
            let value = match self.cfg.colour_by {
                ColourBy::Speed => f.vel[i].length(),
                ColourBy::Density => f.density[i],
                ColourBy::Pressure => f.pressure[i],
            };
            let c = colour_map(((value - lo) / (hi - lo)) as f32);
            PointSprite {
                pos: D::xyz32(f.pos[i]),
                size: self.point_size,
                colour: [c[0], c[1], c[2], 1.0],
            }
        }));
    }

    /// The particles as one body of water (the renderer builds it from their positions), solid
    /// walls, and a foam sprite on each particle with few neighbours or a high speed. 2D only
    /// (validation refuses the liquid look in 3D): the body is the x–y plane's.
    pub(super) fn draw_liquid(&self, out: &mut DrawData) {
        let s = &self.solver;
        let l = &self.cfg.liquid;
        let spacing = s.spacing();
        let b = s.domain();
        let (lo, hi) = (D::xyz(b.min), D::xyz(b.max));
        let d = [lo[0], lo[1], hi[0], hi[1]];
        let t = self.cfg.support * spacing;
        let body = out.liquid.get_or_insert_with(Default::default);
        let f = &s.fluid;
        body.particles.extend(f.pos.iter().map(|&p| {
            let [x, y, _] = D::xyz32(p);
            [x, y]
        }));
        body.spacing = spacing as f32;
        body.radius = (l.radius * spacing) as f32;
        body.domain = d.map(|x| x as f32);
        // The box is closed on all four sides (the solver's walls are), each wall as thick as
        // the wall particles' layers; the floor and lid span the corners.
        body.walls.extend(
            [
                [d[0] - t, d[1] - t, d[2] + t, d[1]],
                [d[0] - t, d[3], d[2] + t, d[3] + t],
                [d[0] - t, d[1], d[0], d[3]],
                [d[2], d[1], d[2] + t, d[3]],
            ]
            .map(|r| r.map(|x| x as f32)),
        );
        body.colour = l.colour;
        body.deep_colour = l.deep_colour;
        body.depth = l.depth as f32;
        body.rim_colour = l.rim_colour;
        body.wall_colour = l.wall_colour;
        // Foam fades in over a quarter of its density threshold and half its speed threshold,
        // so a particle crossing one does not pop in or out between frames.
        let rho0 = self.cfg.rest_density;
        let fd = l.foam_density;
        let fs = l
            .foam_speed
            .unwrap_or(FOAM_SPEED_FRACTION * self.cfg.expected_max_speed());
        let [r, g, b, a] = l.foam_colour;

        out.points.extend((0..s.len()).filter_map(|i| {
            let ramp = |x: f64, edge: f64| {
                if edge > 0.0 {
                    (x / edge).clamp(0.0, 1.0)
                } else {
                    0.0
                }
            };
            let ratio = f.density[i] / rho0;
            let sparse = ramp(fd - ratio, 0.25 * fd);
            // Speed makes foam only where the particle lacks neighbours (on the surface of a
            // surge, not inside it): the body's particles sit at ρ0 within 0.1 %, those on a
            // moving surface 5–30 % under it (measured on the dam break).
            let fast = ramp(f.vel[i].length() - fs, 0.5 * fs) * ramp(1.0 - ratio, 0.1);
            let alpha = a * sparse.max(fast) as f32;
            // Spray a little wider than a spacing, so a thin jet (the emitter's, its drops
            // 1.25 spacings apart) reads as a stream rather than a dotted line.
            (alpha > 0.02).then(|| PointSprite {
                pos: D::xyz32(f.pos[i]),
                size: ((1.2 + 0.5 * sparse) * spacing) as f32,
                colour: [r, g, b, alpha],
            })
        }));
    }
}

/// A perceptually ordered blue → cyan → yellow → white map on [0, 1] (clamped), close to the
/// "ice-fire" maps used for fluid speeds; dark ends stay visible on a dark background.
pub fn colour_map(t: f32) -> [f32; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.10, 0.25, 0.75],
        [0.15, 0.55, 0.95],
        [0.35, 0.85, 0.90],
        [0.95, 0.90, 0.35],
        [1.00, 1.00, 0.95],
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) } * (STOPS.len() - 1) as f32;
    let k = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - k as f32;
    std::array::from_fn(|c| STOPS[k][c] + f * (STOPS[k + 1][c] - STOPS[k][c]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_map_is_clamped_and_ordered() {
        assert_eq!(colour_map(-1.0), colour_map(0.0));
        assert_eq!(colour_map(2.0), colour_map(1.0));
        assert_eq!(colour_map(f32::NAN), colour_map(0.0));
        let lum = |c: [f32; 3]| 0.3 * c[0] + 0.6 * c[1] + 0.1 * c[2];
        assert!(
            (0..10)
                .all(|k| lum(colour_map(k as f32 / 10.0)) < lum(colour_map((k + 1) as f32 / 10.0)))
        );
    }
}
