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

use super::dim::{Aabb, Dim, Vector, for_each_lattice_point};
use super::grid::Grid;
use super::params::Params;
use crate::scene::{SphLayout, WallRule};

pub use crate::scene::GRID_REACH;

#[derive(Debug, Clone)]
pub struct Boundary<D: Dim> {
    pub rule: WallRule,
    /// Wall particles in cell order (they never move).
    pub pos: Vec<D::V>,
    /// Akinci volume Ψ_b of each, m² (m³ in 3D).
    pub volume: Vec<f64>,
    pub grid: Grid,
    /// The fluid grid's extent: the box and a margin of wall layers and one support.
    pub min: D::V,
    pub max: D::V,
}

impl<D: Dim> Boundary<D> {
    /// The walls of `layout` (the scene's, whose validation bounds its grid and wall
    /// particles) by `rule`.
    pub fn new(p: &Params<D>, layout: &SphLayout, rule: WallRule) -> Boundary<D> {
        let e = layout.extent;
        let (min, max) = (D::from_xyz(e.min()), D::from_xyz(e.max()));
        let pos = wall_points::<D>(layout);
        let mut grid = Grid::subdivided::<D>(p.h(), GRID_REACH, min, max);
        grid.build::<D>(&pos, false);
        let pos: Vec<D::V> = grid.order().map(|i| pos[i]).collect();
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

/// The wall lattice's points outside the box, row by row (rows along x; z, then y, in 3D).
/// Each row of the lattice leaves the box at most once on each side, so a row that crosses the
/// box is walked in from both ends: the work is the walls', not the box's volume.
fn wall_points<D: Dim>(layout: &SphLayout) -> Vec<D::V> {
    if layout.layers == 0 {
        return Vec::new();
    }
    let (lo, hi, dx) = (layout.domain.min(), layout.domain.max(), layout.spacing);
    let l = layout.layers as f64 * dx;
    let [nx, ny, nz] = layout.wall_lattice().map(|n| n as usize);
    let at = |i: usize, j: usize, k: usize| {
        let ijk = [i, j, k];
        D::from_xyz(std::array::from_fn(|a| {
            lo[a] - l + (ijk[a] as f64 + 0.5) * dx
        }))
    };
    let outside = |q: D::V| (0..D::N).any(|a| q[a] < lo[a] || q[a] > hi[a]);
    let mut pos = Vec::new();
    for_each_lattice_point([1, ny, nz], |_, j, k| {
        let left = (0..nx).take_while(|&i| outside(at(i, j, k))).count();
        let right = (left..nx)
            .rev()
            .take_while(|&i| outside(at(i, j, k)))
            .count();
        pos.extend((0..left).chain(nx - right..nx).map(|i| at(i, j, k)));
    });
    pos
}

/// Whether wall particles can lie within h of p (they sit outside the box, so only particles
/// within h of a wall have any): the others skip the wall search.
#[inline]
pub fn near_wall<V: Vector>(p: V, d: &Aabb<V>, n: usize, h: f64) -> bool {
    (0..n).any(|a| p[a] < d.min[a] + h || p[a] > d.max[a] - h)
}

/// Keep a particle in the box by the wall rule; returns 1 if the particle was outside.
pub fn apply_walls<D: Dim>(x: &mut D::V, v: &mut D::V, d: &Aabb<D::V>, rule: WallRule) -> u64 {
    let mut hit = 0;
    for axis in 0..D::N {
        let (lo, hi) = (d.min[axis], d.max[axis]);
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
                *v = D::V::ZERO;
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
    use glam::DVec2;

    use super::*;
    use crate::scene::Scene;
    use crate::sim::sph::dim::D2;
    use crate::sim::sph::params::density_w;

    /// Validation bounds `SphLayout`'s counts; the solver must build exactly those.
    #[test]
    fn the_walls_and_grid_are_what_the_layout_counts() {
        for name in ["sph-dam-break", "sph-falling-square", "sph-emitter"] {
            let mut c = Scene::load(name).unwrap().sph().cloned().unwrap();
            for (support, spacing) in [(3.0, c.spacing), (1.0, 0.013), (6.0, 0.021)] {
                (c.support, c.spacing) = (support, spacing);
                let p = Params::<D2>::new(&c);
                let layout = c.layout();
                let b = Boundary::new(&p, &layout, WallRule::Particles);
                assert_eq!(b.len() as f64, layout.wall_particles(), "{name} {support}");
                let g = &b.grid;
                assert_eq!([g.nx, g.ny, g.nz].map(|n| n as f64), layout.grid_cells());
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
        let p = Params::<D2>::new(&c);
        let layout = SphLayout::new(c.domain, p.spacing, p.h(), WallRule::Particles);
        let (dx, d) = (layout.spacing, c.domain.numbers());
        let l = layout.layers as f64 * dx;
        let [nx, ny, _] = layout.wall_lattice().map(|n| n as usize);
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
        assert_eq!(wall_points::<D2>(&layout), all);
    }

    #[test]
    fn a_particle_against_a_wall_sums_the_rest_density() {
        let c = Scene::load("sph-dam-break")
            .unwrap()
            .sph()
            .cloned()
            .unwrap();
        let p = Params::<D2>::new(&c);
        let b = Boundary::new(&p, &c.layout(), WallRule::Particles);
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
        b.grid.for_each_candidate::<D2>(x, |w| {
            wall += b.volume[w] * density_w(k, p.kernel, (b.pos[w] - x).length_squared());
        });
        let ratio = fluid + wall;
        assert!((ratio - 1.0).abs() < 1e-3, "{ratio}");
    }
}
