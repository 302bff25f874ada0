//! What an SPH table makes the solver allocate: the neighbour grids, the wall particles and
//! the blocks' lattices, computed by the formulas the solver allocates them with.

use super::{Sph, WallRule};

/// Neighbour-grid cells of h/2 with a 5×5 stencil (measured: fewer candidates than h and 3×3).
pub const GRID_REACH: usize = 2;

/// The sizes an SPH solver allocates, computed by the formulas it allocates them with, so that
/// validation bounds exactly what the solver would build, before anything is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphLayout {
    /// The box [x_min, y_min, x_max, y_max], m.
    pub domain: [f64; 4],
    pub spacing: f64,
    /// The kernel support radius h, m.
    pub h: f64,
    /// Layers of wall particles behind each wall: as thick as the support (0 unless
    /// `walls = "particles"`).
    pub layers: usize,
    /// The neighbour grids' extent [x_min, y_min, x_max, y_max]: the box, the wall layers and
    /// a support beyond, so every particle's stencil lies on the grid.
    pub extent: [f64; 4],
}

impl SphLayout {
    pub fn new(domain: [f64; 4], spacing: f64, h: f64, walls: WallRule) -> SphLayout {
        let layers = if walls == WallRule::Particles {
            (h / spacing).ceil() as usize
        } else {
            0
        };
        let margin = (layers as f64 + 1.0) * spacing + h;
        let d = domain;
        SphLayout {
            domain,
            spacing,
            h,
            layers,
            extent: [d[0] - margin, d[1] - margin, d[2] + margin, d[3] + margin],
        }
    }

    /// Cells along x and y of the neighbour grids (cells of h / `GRID_REACH`).
    pub fn grid_cells(&self) -> [f64; 2] {
        let e = self.extent;
        grid_dims(self.h, GRID_REACH, [e[0], e[1]], [e[2], e[3]])
    }

    /// Points along x and y of the wall lattice: the fluid's lattice continued `layers`
    /// spacings past every wall, the box included (its points inside the box are skipped).
    pub fn wall_lattice(&self) -> [f64; 2] {
        let (d, l) = (self.domain, self.layers as f64 * self.spacing);
        [
            ((d[2] - d[0] + 2.0 * l) / self.spacing).round(),
            ((d[3] - d[1] + 2.0 * l) / self.spacing).round(),
        ]
    }

    /// The wall particles: the lattice's points outside the box, `layers` deep on each side
    /// (to a row, as the lattice's ends round).
    pub fn wall_particles(&self) -> f64 {
        if self.layers == 0 {
            return 0.0;
        }
        let [nx, ny] = self.wall_lattice();
        let rim = 2.0 * self.layers as f64;
        nx * ny - (nx - rim).max(0.0) * (ny - rim).max(0.0)
    }
}

/// Cells along x and y of a grid over `[min, max]` with cells of `radius / reach` (at least
/// one each way). Reals, so that validation compares a size too large to allocate, or to count
/// in a `usize`, before the grid casts it.
pub fn grid_dims(radius: f64, reach: usize, min: [f64; 2], max: [f64; 2]) -> [f64; 2] {
    let cell = radius / reach as f64;
    [
        ((max[0] - min[0]) / cell).ceil().max(1.0),
        ((max[1] - min[1]) / cell).ceil().max(1.0),
    ]
}

/// Particles along x and y of a block's cell-centred lattice at `spacing`.
pub fn block_lattice(b: &[f64; 4], spacing: f64) -> [f64; 2] {
    [
        ((b[2] - b[0]) / spacing).round().max(0.0),
        ((b[3] - b[1]) / spacing).round().max(0.0),
    ]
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
        let per = |b: &[f64; 4]| {
            let [nx, ny] = block_lattice(b, self.spacing);
            (nx * ny) as u64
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
        assert_eq!(l.wall_lattice(), [246.0, 86.0]);
        assert_eq!(l.wall_particles(), 246.0 * 86.0 - 240.0 * 80.0);
        // A margin of the layers, one spacing and a support (0.07 m) on every side, in cells
        // of h/2.
        assert_eq!(l.grid_cells(), [170.0, 63.0]);
        let slip = SphLayout::new(l.domain, l.spacing, l.h, WallRule::Slip);
        assert_eq!((slip.layers, slip.wall_particles()), (0, 0.0));
    }
}
