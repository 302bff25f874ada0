//! What an SPH table makes the solver allocate: the neighbour grids, the wall particles and
//! the blocks' lattices, computed by the formulas the solver allocates them with.

use super::{Sph, SphBox, WallRule};

/// Neighbour-grid cells of h/2 with a 5×5 stencil (measured: fewer candidates than h and 3×3).
pub const GRID_REACH: usize = 2;

/// The sizes an SPH solver allocates, computed by the formulas it allocates them with, so that
/// validation bounds exactly what the solver would build, before anything is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphLayout {
    /// The box, m.
    pub domain: SphBox,
    pub spacing: f64,
    /// The kernel support radius h, m.
    pub h: f64,
    /// Layers of wall particles behind each wall: as thick as the support (0 unless
    /// `walls = "particles"`).
    pub layers: usize,
    /// The neighbour grids' extent: the box, the wall layers and a support beyond, so every
    /// particle's stencil lies on the grid.
    pub extent: SphBox,
}

impl SphLayout {
    pub fn new(domain: SphBox, spacing: f64, h: f64, walls: WallRule) -> SphLayout {
        let layers = if walls == WallRule::Particles {
            (h / spacing).ceil() as usize
        } else {
            0
        };
        let margin = (layers as f64 + 1.0) * spacing + h;
        SphLayout {
            domain,
            spacing,
            h,
            layers,
            extent: domain.grown(margin),
        }
    }

    /// Cells along x, y and z of the neighbour grids (cells of h / `GRID_REACH`; one along z
    /// in 2D).
    pub fn grid_cells(&self) -> [f64; 3] {
        let e = self.extent;
        grid_dims(self.h, GRID_REACH, e.dims(), e.min(), e.max())
    }

    /// Points along each axis of the wall lattice: the fluid's lattice continued `layers`
    /// spacings past every wall, the box included (its points inside the box are skipped);
    /// one along z in 2D.
    pub fn wall_lattice(&self) -> [f64; 3] {
        let (size, l) = (self.domain.size(), self.layers as f64 * self.spacing);
        std::array::from_fn(|a| match a < self.domain.dims() {
            true => ((size[a] + 2.0 * l) / self.spacing).round(),
            false => 1.0,
        })
    }

    /// The wall particles: the lattice's points outside the box, `layers` deep on each side
    /// (to a row, as the lattice's ends round).
    pub fn wall_particles(&self) -> f64 {
        if self.layers == 0 {
            return 0.0;
        }
        let n = &self.wall_lattice()[..self.domain.dims()];
        let rim = 2.0 * self.layers as f64;
        let inside: f64 = n.iter().map(|n| (n - rim).max(0.0)).product();
        n.iter().product::<f64>() - inside
    }
}

/// Cells along each axis of a grid over `[min, max]` with cells of `radius / reach` (at least
/// one each way; one along the axes past `dims`). Reals, so that validation compares a size too
/// large to allocate, or to count in a `usize`, before the grid casts it.
pub fn grid_dims(radius: f64, reach: usize, dims: usize, min: [f64; 3], max: [f64; 3]) -> [f64; 3] {
    let cell = radius / reach as f64;
    std::array::from_fn(|a| match a < dims {
        true => ((max[a] - min[a]) / cell).ceil().max(1.0),
        false => 1.0,
    })
}

/// Particles along each axis of a block's cell-centred lattice at `spacing` (one along z in
/// 2D).
pub fn block_lattice(b: &SphBox, spacing: f64) -> [f64; 3] {
    let size = b.size();
    std::array::from_fn(|a| match a < b.dims() {
        true => (size[a] / spacing).round().max(0.0),
        false => 1.0,
    })
}

impl Sph {
    /// What the solver of this table allocates: grids and wall particles.
    pub fn layout(&self) -> SphLayout {
        SphLayout::new(
            self.domain,
            self.spacing,
            self.support * self.spacing,
            self.walls,
        )
    }

    /// Particles the blocks hold at the start.
    pub fn block_particles(&self) -> u64 {
        let per = |b: &SphBox| {
            let [nx, ny, nz] = block_lattice(b, self.spacing);
            (nx * ny * nz) as u64
        };
        self.blocks.iter().map(per).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::validate::testing::parse;

    #[test]
    fn the_layout_counts_what_the_walls_hold() {
        let s = parse(
            "[sph]\ndomain = [0, 0, 2.4, 0.8]\nblocks = [[0, 0, 0.4, 0.4]]\nspacing = 0.01\n",
        )
        .unwrap();
        let l = s.sph().unwrap().layout();
        assert_eq!(l.layers, 3);
        // 246 × 86 lattice points, less the 240 × 80 inside the box.
        assert_eq!(l.wall_lattice(), [246.0, 86.0, 1.0]);
        assert_eq!(l.wall_particles(), 246.0 * 86.0 - 240.0 * 80.0);
        // A margin of the layers, one spacing and a support (0.07 m) on every side, in cells
        // of h/2.
        assert_eq!(l.grid_cells(), [170.0, 63.0, 1.0]);
        let slip = SphLayout::new(l.domain, l.spacing, l.h, WallRule::Slip);
        assert_eq!((slip.layers, slip.wall_particles()), (0, 0.0));
    }
}
