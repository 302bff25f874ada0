//! Neighbour search on a uniform grid of cell size h, rebuilt every step, in 2D or 3D.
//!
//! A sort puts the particles in cell order (stable, so ties keep index order); the
//! solver then reorders its arrays by that permutation, so each cell's particles are contiguous
//! in memory and a particle's neighbours lie in short runs (one per stencil row: 3 in 2D, 9 in
//! 3D). Any particle within h of p is in p's cell or one of its neighbours, so the 3×3 (3×3×3)
//! stencil is complete (the solver uses cells of h/2 and a 5×5 (5×5×5) stencil, complete for
//! the same reason and with fewer candidates); the cell order fixes the order in which
//! neighbours are summed, which makes every sum the same on every run and thread count.
//!
//! Cells are numbered `(cz·ny + cy)·nx + cx`; a 2D grid has nz = 1 and cz = 0.

use rayon::prelude::*;

use super::dim::Dim;
use crate::scene;

/// Cells per parallel task when filling the cell ranges.
const CELL_BLOCK: usize = 4096;

#[derive(Debug, Clone)]
pub struct Grid {
    pub cell: f64,
    /// Stencil half-width in cells: the search radius is `reach · cell`.
    reach: usize,
    origin: [f64; 3],
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
    /// `cell_start[c]..cell_start[c + 1]` are the sorted positions of cell c's particles.
    cell_start: Vec<u32>,
    /// The sort keys, `cell << 32 | original index`, in cell order.
    keys: Vec<u64>,
}

impl Grid {
    /// A grid for searches within `radius` over `[min, max]`, with cells of `radius` and a 3×3
    /// stencil. Positions outside it are counted in the nearest edge cell.
    pub fn new<D: Dim>(radius: f64, min: D::V, max: D::V) -> Grid {
        Grid::subdivided::<D>(radius, 1, min, max)
    }

    /// Cells of `radius / reach` and a (2·reach + 1)^d stencil: with reach 2 the candidates
    /// cover 6.25 r² instead of 9 r² in 2D (15.6 r³ instead of 27 r³ in 3D), far fewer distance
    /// tests.
    pub fn subdivided<D: Dim>(radius: f64, reach: usize, min: D::V, max: D::V) -> Grid {
        let cell = radius / reach as f64;
        // The scene's validation bounds these very dimensions (`scene::MAX_GRID_CELLS`).
        let n = scene::grid_dims(radius, reach, D::N, D::xyz(min), D::xyz(max));
        let [nx, ny, nz] = n.map(|n| n as usize);
        Grid {
            cell,
            reach,
            origin: D::xyz(min),
            nx,
            ny,
            nz,
            cell_start: vec![0; nx * ny * nz + 1],
            keys: Vec::new(),
        }
    }

    /// The cell of `p` along each axis (the nearest edge cell for a point outside).
    #[inline]
    fn coords<D: Dim>(&self, p: D::V) -> [usize; 3] {
        let p = D::xyz(p);
        let n = [self.nx, self.ny, self.nz];
        // Per axis as the 2D grid did it: (p − origin)/cell, floored and clamped; a 2D grid's
        // one layer along z needs no floor (this runs for every particle of every search).
        std::array::from_fn(|a| {
            if a >= D::N {
                return 0;
            }
            let q = (p[a] - self.origin[a]) / self.cell;
            (q.floor().max(0.0) as usize).min(n[a] - 1)
        })
    }

    /// Sort `pos` into cells: fills `order` and the cell ranges. Parallel: the keys
    /// `cell << 32 | index` are unique, so any sort of them gives the one stable order; and the
    /// particles arrive almost in cell order already (the solver reorders them every step), the
    /// case pattern-defeating quicksort finishes in about linear time.
    ///
    /// `parallel = false` does the same on the calling thread (small fluids, where handing
    /// the work to the pool costs more than it saves); the result is the same either way.
    pub fn build<D: Dim>(&mut self, pos: &[D::V], parallel: bool) {
        let cells = self.nx * self.ny * self.nz;
        let mut keys = std::mem::take(&mut self.keys);
        let key = |(i, &p): (usize, &D::V)| {
            let [cx, cy, cz] = self.coords::<D>(p);
            (((cz * self.ny + cy) * self.nx + cx) as u64) << 32 | i as u64
        };
        if parallel {
            pos.par_iter()
                .enumerate()
                .map(key)
                .collect_into_vec(&mut keys);
            keys.par_sort_unstable();
        } else {
            keys.clear();
            keys.extend(pos.iter().enumerate().map(key));
            keys.sort_unstable();
        }
        self.keys = keys;
        let keys = &self.keys;
        // cell_start[c] = the first sorted position whose cell is ≥ c; blocks of cells in
        // parallel, each finding its first particle by bisection and walking on from there.
        self.cell_start.resize(cells + 1, 0);
        let fill = |(b, block): (usize, &mut [u32])| {
            let c0 = (b * CELL_BLOCK) as u64;
            let mut k = keys.partition_point(|&key| key >> 32 < c0);
            for (c, start) in (c0..).zip(block.iter_mut()) {
                while k < keys.len() && keys[k] >> 32 < c {
                    k += 1;
                }
                *start = k as u32;
            }
        };
        if parallel {
            self.cell_start
                .par_chunks_mut(CELL_BLOCK)
                .enumerate()
                .for_each(fill);
        } else {
            self.cell_start
                .chunks_mut(CELL_BLOCK)
                .enumerate()
                .for_each(fill);
        }
    }

    /// The most particles any one cell holds (after `build`).
    pub fn most_in_a_cell(&self) -> usize {
        let starts = self.cell_start.windows(2);
        starts.map(|w| (w[1] - w[0]) as usize).max().unwrap_or(0)
    }

    /// The original index of the k-th particle in cell order.
    #[inline]
    pub fn original(&self, k: usize) -> usize {
        self.keys[k] as u32 as usize
    }

    /// The original index of each particle in cell order.
    pub fn order(&self) -> impl ExactSizeIterator<Item = usize> + '_ {
        self.keys.iter().map(|&key| key as u32 as usize)
    }

    /// The same, in parallel.
    pub fn par_order(&self) -> impl IndexedParallelIterator<Item = usize> + '_ {
        self.keys.par_iter().map(|&key| key as u32 as usize)
    }

    /// Call `f(k)` for every particle k (a position in cell order) in the stencil's cells
    /// around `p`, in a fixed order. The caller checks the distance.
    #[inline]
    pub fn for_each_candidate<D: Dim>(&self, p: D::V, mut f: impl FnMut(usize)) {
        self.for_each_run::<D>(p, |run| run.for_each(&mut f));
    }

    /// Call `f(start..end)` for each stencil row around `p`, in a fixed order (z, then y): the
    /// cells of one row are contiguous in cell order, so each row's candidates are one run of
    /// positions.
    #[inline]
    pub fn for_each_run<D: Dim>(&self, p: D::V, mut f: impl FnMut(std::ops::Range<usize>)) {
        let [cx, cy, cz] = self.coords::<D>(p);
        let r = self.reach;
        let (x0, x1) = (cx.saturating_sub(r), (cx + r).min(self.nx - 1));
        let (y0, y1) = (cy.saturating_sub(r), (cy + r).min(self.ny - 1));
        for z in cz.saturating_sub(r)..=(cz + r).min(self.nz - 1) {
            for y in y0..=y1 {
                let row = (z * self.ny + y) * self.nx;
                let start = self.cell_start[row + x0] as usize;
                let end = self.cell_start[row + x1 + 1] as usize;
                f(start..end);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::{DVec2, DVec3};

    use super::*;
    use crate::sim::rng::SimRng;
    use crate::sim::sph::dim::{D2, D3};

    fn neighbours_by_grid(
        grid: &Grid,
        sorted: &[DVec2],
        orig: &[u32],
        p: DVec2,
        h: f64,
    ) -> Vec<u32> {
        let mut v = Vec::new();
        grid.for_each_candidate::<D2>(p, |k| {
            if (sorted[k] - p).length_squared() < h * h {
                v.push(orig[k]);
            }
        });
        v.sort();
        v
    }

    #[test]
    fn grid_neighbours_equal_brute_force() {
        let h = 0.1;
        let (min, max) = (DVec2::new(-0.5, 0.0), DVec2::new(0.7, 0.43));
        let mut rng = SimRng::new(11);
        for trial in 0..20 {
            let n = 50 + 40 * trial;
            let mut pos: Vec<DVec2> = (0..n)
                .map(|_| {
                    DVec2::new(
                        min.x + (max.x - min.x) * rng.unit(),
                        min.y + (max.y - min.y) * rng.unit(),
                    )
                })
                .collect();
            // Exactly on cell edges, on the domain border and its corners, and just outside.
            for k in 0..10 {
                pos.push(DVec2::new(min.x + k as f64 * h, min.y + (k % 4) as f64 * h));
            }
            pos.extend([
                min,
                max,
                DVec2::new(min.x, max.y),
                DVec2::new(max.x + 0.01, min.y - 0.02),
            ]);
            for reach in [1, 2, 3] {
                let mut grid = Grid::subdivided::<D2>(h, reach, min, max);
                grid.build::<D2>(&pos, reach == 2);
                let sorted: Vec<DVec2> = grid.order().map(|i| pos[i]).collect();
                let orig: Vec<u32> = grid.order().map(|i| i as u32).collect();
                for (i, &p) in pos.iter().enumerate() {
                    let mut brute: Vec<u32> = (0..pos.len() as u32)
                        .filter(|&j| (pos[j as usize] - p).length_squared() < h * h)
                        .collect();
                    brute.sort();
                    assert_eq!(
                        neighbours_by_grid(&grid, &sorted, &orig, p, h),
                        brute,
                        "trial {trial}, reach {reach}, particle {i} at {p}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_sort_is_a_stable_permutation() {
        let pos = vec![
            DVec2::new(0.35, 0.05),
            DVec2::new(0.05, 0.05),
            DVec2::new(0.36, 0.06),
            DVec2::new(0.05, 0.25),
        ];
        let mut g = Grid::new::<D2>(0.1, DVec2::ZERO, DVec2::new(1.0, 1.0));
        g.build::<D2>(&pos, false);
        assert_eq!(g.order().collect::<Vec<_>>(), vec![1, 0, 2, 3]);
    }

    #[test]
    fn grid_neighbours_equal_brute_force_in_3d() {
        let h = 0.1;
        let (min, max) = (DVec3::new(-0.3, 0.0, 0.1), DVec3::new(0.4, 0.33, 0.52));
        let mut rng = SimRng::new(5);
        let mut pos: Vec<DVec3> = (0..1500)
            .map(|_| {
                DVec3::from_array(std::array::from_fn(|a| {
                    min[a] + (max[a] - min[a]) * rng.unit()
                }))
            })
            .collect();
        pos.extend([
            min,
            max,
            DVec3::new(min.x, max.y, min.z),
            max + DVec3::splat(0.02),
        ]);
        for reach in [1, 2] {
            let mut grid = Grid::subdivided::<D3>(h, reach, min, max);
            grid.build::<D3>(&pos, reach == 2);
            let sorted: Vec<DVec3> = grid.order().map(|i| pos[i]).collect();
            for (i, &p) in pos.iter().enumerate() {
                let mut by_grid = Vec::new();
                grid.for_each_candidate::<D3>(p, |k| {
                    if (sorted[k] - p).length_squared() < h * h {
                        by_grid.push(grid.original(k));
                    }
                });
                by_grid.sort();
                let brute: Vec<usize> = (0..pos.len())
                    .filter(|&j| (pos[j] - p).length_squared() < h * h)
                    .collect();
                assert_eq!(by_grid, brute, "reach {reach}, particle {i} at {p}");
            }
        }
    }
}
