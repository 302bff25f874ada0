//! The box's walls: layers of resting boundary particles behind each wall (Akinci et al. 2012),
//! each with a volume Ψ_b that enters densities, DFSPH's α and density changes, and pressure
//! and friction forces; and the safety clamp (or the thesis's reflect / no-slip / slip rules)
//! that keeps every particle in the box.
//!
//! Akinci's Ψ_b = 1/Σ_k W_bk normalises a boundary sampled unevenly. Our walls are the fluid's
//! own lattice continued through the wall, as thick as the support, so every wall particle's
//! neighbourhood is a full lattice and Ψ_b is the fluid's rest volume V. Summing over the wall
//! particles alone (the fluid side missing) gives the layer against the fluid Ψ ≈ 1.8·V and
//! measured the fluid beside the wall 7.9 % over-dense (in a corner 9.6 %) at rest.

use glam::DVec2;

use super::grid::Grid;
use super::params::Params;
use crate::scene::{SphLayout, WallRule};

pub use crate::scene::GRID_REACH;

#[derive(Debug, Clone)]
pub struct Boundary {
    pub rule: WallRule,
    /// Wall particles in cell order (they never move).
    pub pos: Vec<DVec2>,
    /// Akinci volume Ψ_b of each, m².
    pub volume: Vec<f64>,
    pub grid: Grid,
    /// The fluid grid's extent: the box and a margin of wall layers and one support.
    pub min: DVec2,
    pub max: DVec2,
}

impl Boundary {
    pub fn new(p: &Params, rule: WallRule) -> Boundary {
        // The scene's validation bounds this layout's grid and wall particles.
        let layout = SphLayout::new(p.domain, p.spacing, p.h(), rule);
        let e = layout.extent;
        let (min, max) = (DVec2::new(e[0], e[1]), DVec2::new(e[2], e[3]));
        let pos = wall_points(&layout);
        let mut grid = Grid::subdivided(p.h(), GRID_REACH, min, max);
        grid.build(&pos, false);
        let pos: Vec<DVec2> = grid.order().map(|i| pos[i]).collect();
        let volume = vec![p.volume; pos.len()];
        Boundary {
            rule,
            pos,
            volume,
            grid,
            min,
            max,
        }
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
}

/// The wall lattice's points outside the box, row by row. Each row of the lattice leaves the
/// box at most once on each side, so a row that crosses the box is walked in from both ends:
/// the work is the walls', not the box's area.
fn wall_points(layout: &SphLayout) -> Vec<DVec2> {
    if layout.layers == 0 {
        return Vec::new();
    }
    let (d, dx) = (layout.domain, layout.spacing);
    let l = layout.layers as f64 * dx;
    let [nx, ny] = layout.wall_lattice().map(|n| n as usize);
    let at = |i: usize, j: usize| {
        DVec2::new(
            d[0] - l + (i as f64 + 0.5) * dx,
            d[1] - l + (j as f64 + 0.5) * dx,
        )
    };
    let outside = |q: DVec2| q.x < d[0] || q.x > d[2] || q.y < d[1] || q.y > d[3];
    let mut pos = Vec::new();
    for j in 0..ny {
        let left = (0..nx).take_while(|&i| outside(at(i, j))).count();
        let right = (left..nx).rev().take_while(|&i| outside(at(i, j))).count();
        pos.extend((0..left).chain(nx - right..nx).map(|i| at(i, j)));
    }
    pos
}

/// Whether wall particles can lie within h of p (they sit outside the box, so only particles
/// within h of a wall have any): the others skip the wall search.
#[inline]
pub fn near_wall(p: DVec2, d: [f64; 4], h: f64) -> bool {
    p.x < d[0] + h || p.y < d[1] + h || p.x > d[2] - h || p.y > d[3] - h
}

/// Keep a particle in the box by the wall rule; returns 1 if the particle was outside.
pub fn apply_walls(x: &mut DVec2, v: &mut DVec2, d: [f64; 4], rule: WallRule) -> u64 {
    let mut hit = 0;
    for axis in 0..2 {
        let (lo, hi) = (d[axis], d[axis + 2]);
        let (wall, inward) = if x[axis] < lo {
            (lo, 1.0)
        } else if x[axis] > hi {
            (hi, -1.0)
        } else {
            continue;
        };
        hit = 1;
        match rule {
            WallRule::Reflect => {
                x[axis] = (2.0 * wall - x[axis]).clamp(lo, hi);
                v[axis] = -v[axis];
            }
            WallRule::NoSlip => {
                x[axis] = wall;
                *v = DVec2::ZERO;
            }
            // Mirrored back inside rather than put on the wall line: particles sliding into a
            // corner would otherwise all land on the corner point, where no kernel gradient can
            // part them (measured: the falling square under DFSPH reached 25× the rest density
            // there at 0.82 s).
            WallRule::Slip => {
                x[axis] = (2.0 * wall - x[axis]).clamp(lo, hi);
                if v[axis] * inward < 0.0 {
                    v[axis] = 0.0;
                }
            }
            // The boundary particles keep the fluid off the walls; this is only the safety net
            // that guarantees no particle ever leaves the box.
            WallRule::Particles => {
                x[axis] = wall;
                if v[axis] * inward < 0.0 {
                    v[axis] = 0.0;
                }
            }
        }
    }
    hit
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use crate::sim::sph::params::density_w;

    /// Validation bounds `SphLayout`'s counts; the solver must build exactly those.
    #[test]
    fn the_walls_and_grid_are_what_the_layout_counts() {
        for name in ["sph-dam-break", "sph-falling-square", "sph-emitter"] {
            let mut c = Scene::load(name).unwrap().sph().cloned().unwrap();
            for (support, spacing) in [(3.0, c.spacing), (1.0, 0.013), (6.0, 0.021)] {
                (c.support, c.spacing) = (support, spacing);
                let p = Params::new(&c);
                let b = Boundary::new(&p, WallRule::Particles);
                let layout = c.layout();
                assert_eq!(b.len() as f64, layout.wall_particles(), "{name} {support}");
                assert_eq!([b.grid.nx as f64, b.grid.ny as f64], layout.grid_cells());
            }
        }
    }

    /// The walls walked in from both ends of each row are the points the whole lattice has
    /// outside the box, in the same order.
    #[test]
    fn the_wall_walk_finds_every_lattice_point_outside_the_box() {
        let c = Scene::load("sph-dam-break")
            .unwrap()
            .sph()
            .cloned()
            .unwrap();
        let p = Params::new(&c);
        let layout = SphLayout::new(p.domain, p.spacing, p.h(), WallRule::Particles);
        let (d, dx) = (layout.domain, layout.spacing);
        let l = layout.layers as f64 * dx;
        let [nx, ny] = layout.wall_lattice().map(|n| n as usize);
        let mut all = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let q = DVec2::new(
                    d[0] - l + (i as f64 + 0.5) * dx,
                    d[1] - l + (j as f64 + 0.5) * dx,
                );
                if q.x < d[0] || q.x > d[2] || q.y < d[1] || q.y > d[3] {
                    all.push(q);
                }
            }
        }
        assert_eq!(wall_points(&layout), all);
    }

    #[test]
    fn a_particle_against_a_wall_sums_the_rest_density() {
        let c = Scene::load("sph-dam-break")
            .unwrap()
            .sph()
            .cloned()
            .unwrap();
        let p = Params::new(&c);
        let b = Boundary::new(&p, WallRule::Particles);
        // A fluid particle half a spacing above the floor, with a full fluid lattice above it
        // and the wall below: Σ V·W (fluid) + Σ Ψ·W (wall) = 1.
        let x = DVec2::new(1.2, 0.5 * p.spacing);
        let (k, dx) = (&p.kernels, p.spacing);
        let mut fluid = 0.0;
        for i in -5i32..=5 {
            for j in 0..=5 {
                let q = DVec2::new(x.x + i as f64 * dx, x.y + j as f64 * dx);
                fluid += p.volume * density_w(k, p.kernel, (q - x).length_squared());
            }
        }
        let mut wall = 0.0;
        b.grid.for_each_candidate(x, |w| {
            wall += b.volume[w] * density_w(k, p.kernel, (b.pos[w] - x).length_squared());
        });
        let ratio = fluid + wall;
        assert!((ratio - 1.0).abs() < 1e-3, "{ratio}");
    }
}
