//! The liquid's density field, built on the CPU each frame: every particle's footprint (a cubic
//! B-spline) summed on a grid over the box, each cell's depth below the free surface, and the
//! field's gradient, packed four floats a cell so the fragment shader needs one texture fetch.
//!
//! Why on the CPU and not by splatting sprites into a float target: the sum is the same bytes
//! for any thread count and any driver (a GPU's blending order is not), its cost follows the
//! particles, not the pixels, and the depth below the surface (a scan down each column) has no
//! cheap form as a GPU pass on GL 3.1. Measured: docs/throughput.md.
//!
//! Rows run from the box's bottom (row 0) up, like a GL texture's. Every band of rows is summed
//! by one task over its particles in a fixed order, so the floats never depend on how rayon
//! splits the work.

use rayon::prelude::*;

use crate::draw::LiquidDraw;

/// The field value of the free surface: half the density of the full lattice, where a half
/// plane of particles ends (half a spacing past its last row).
pub const THRESHOLD: f32 = 0.5;

/// Most cells of the field (the texture is 16 bytes a cell; 2²² cells are 64 MiB).
pub const MAX_CELLS: usize = 1 << 22;

/// Cells along each side of a tile: the shader runs only over tiles the liquid reaches.
pub const TILE: usize = 16;

#[derive(Default)]
pub struct Field {
    pub cols: usize,
    pub rows: usize,
    /// Cell size along x and y, metres: the cells divide the box exactly.
    pub cell: [f32; 2],
    /// Per cell: the particles' footprints summed, 1 inside a full lattice.
    pub density: Vec<f32>,
    /// Per cell: metres below the free surface straight above (0 outside the liquid).
    pub depth: Vec<f32>,
    /// Per cell: (density, ∂/∂x, ∂/∂y per metre, depth).
    pub texels: Vec<[f32; 4]>,
    /// The tiles the liquid's edge or body can reach, as rectangles in metres, neighbours in a
    /// row of tiles joined.
    pub tiles: Vec<[f32; 4]>,
    // Scratch reused between frames: the particles and their mirror images, and the images
    // sorted into bands of rows.
    points: Vec<[f32; 2]>,
    footprints: Vec<Footprint>,
    order: Vec<u32>,
    starts: Vec<u32>,
}

impl Field {
    /// Cells along x and y for `l`'s box: cells of half the footprint's radius (the spline's
    /// width), fewer where the box would need more than `max_side` along an axis or `MAX_CELLS`
    /// in all.
    pub fn size(l: &LiquidDraw, max_side: usize) -> (usize, usize) {
        let d = l.domain;
        let (w, h) = ((d[2] - d[0]) as f64, (d[3] - d[1]) as f64);
        let mut cell = (0.5 * l.radius).max(1e-6 * w.max(h) as f32) as f64;
        // A box a whole number of cells wide stays so despite rounding (2.4 / 0.005 in f32).
        let cells = |cell: f64| ((w / cell - 1e-3).ceil(), (h / cell - 1e-3).ceil());
        let (c, r) = cells(cell);
        let grow = (c / max_side as f64)
            .max(r / max_side as f64)
            .max((c * r / MAX_CELLS as f64).sqrt());
        if grow > 1.0 {
            cell *= grow;
        }
        let (c, r) = cells(cell);
        (
            (c as usize).clamp(1, max_side),
            (r as usize).clamp(1, max_side),
        )
    }

    pub fn build(&mut self, l: &LiquidDraw, max_side: usize) {
        let (cols, rows) = Field::size(l, max_side);
        let d = l.domain;
        self.cols = cols;
        self.rows = rows;
        self.cell = [(d[2] - d[0]) / cols as f32, (d[3] - d[1]) / rows as f32];
        self.mirror(l);
        self.sum(l);
        self.fill_depth();
        self.pack();
        self.find_tiles(l.domain);
    }

    /// The particles and, within a footprint of a wall, their images across it (and across both
    /// walls of a corner): the field is then even about every wall, so the liquid meets a wall
    /// square instead of thinning towards it.
    fn mirror(&mut self, l: &LiquidDraw) {
        let d = l.domain;
        let r = l.radius;
        self.points.clear();
        for &[x, y] in &l.particles {
            let xs = [
                Some(x),
                (x - d[0] < r).then(|| 2.0 * d[0] - x),
                (d[2] - x < r).then(|| 2.0 * d[2] - x),
            ];
            let ys = [
                Some(y),
                (y - d[1] < r).then(|| 2.0 * d[1] - y),
                (d[3] - y < r).then(|| 2.0 * d[3] - y),
            ];
            for px in xs.into_iter().flatten() {
                for py in ys.into_iter().flatten() {
                    self.points.push([px, py]);
                }
            }
        }
    }

    /// Every image's footprint: a cubic B-spline per axis whose knots are the cells (its width
    /// h is the cell, its support ±2h four cells): separable, so a particle costs four weights
    /// per axis and sixteen multiply-adds; and copies of it on a lattice of spacing h (or h/2)
    /// sum to exactly 1, so a full lattice gives a body without ripples.
    fn sum(&mut self, l: &LiquidDraw) {
        let (cols, rows) = (self.cols, self.rows);
        let [cx, cy] = self.cell;
        let d = l.domain;
        // Each particle stands for spacing² of fluid; the spline integrates to cx·cy.
        let scale = l.spacing * l.spacing / (cx * cy);
        self.points
            .par_iter()
            .map(|&[x, y]| {
                let (c0, nc, wx) = spline_weights(x, d[0], cx, cols);
                let (k0, nk, wy) = spline_weights(y, d[1], cy, rows);
                Footprint {
                    k0,
                    nk,
                    c0,
                    nc,
                    wx,
                    wy: wy.map(|w| scale * w),
                }
            })
            .collect_into_vec(&mut self.footprints);
        // Bands of rows, each summed by one task: the footprints sorted into the bands they
        // reach (one or two each), stable, so every band adds them in input order.
        let band = BAND_ROWS.min(rows);
        let bands = rows.div_ceil(band);
        let reach = |f: &Footprint| (f.k0 / band, (f.k0 + f.nk.max(1) - 1) / band);
        self.starts.clear();
        self.starts.resize(bands + 1, 0);
        for f in self.footprints.iter().filter(|f| f.nk > 0 && f.nc > 0) {
            let (b0, b1) = reach(f);
            for b in b0..=b1.min(bands - 1) {
                self.starts[b + 1] += 1;
            }
        }
        for b in 0..bands {
            self.starts[b + 1] += self.starts[b];
        }
        self.order.resize(self.starts[bands] as usize, 0);
        let mut next = self.starts.clone();
        for (i, f) in self.footprints.iter().enumerate() {
            if f.nk == 0 || f.nc == 0 {
                continue;
            }
            let (b0, b1) = reach(f);
            for slot in &mut next[b0..=b1.min(bands - 1)] {
                self.order[*slot as usize] = i as u32;
                *slot += 1;
            }
        }
        self.density.clear();
        self.density.resize(cols * rows, 0.0);
        let (footprints, order, starts) = (&self.footprints, &self.order, &self.starts);
        self.density
            .par_chunks_mut(cols * band)
            .enumerate()
            .for_each(|(b, out)| {
                let first = b * band;
                let last = first + out.len() / cols;
                for &i in &order[starts[b] as usize..starts[b + 1] as usize] {
                    let f = &footprints[i as usize];
                    let wx = &f.wx[..f.nc];
                    for k in f.k0.max(first)..(f.k0 + f.nk).min(last) {
                        let wy = f.wy[k - f.k0];
                        let row = &mut out[(k - first) * cols + f.c0..][..f.nc];
                        for (cell, w) in row.iter_mut().zip(wx) {
                            *cell += wy * w;
                        }
                    }
                }
            });
    }

    /// Depth below the free surface, scanning each column down from the lid: the surface is
    /// where the field last rose through `THRESHOLD`, placed between the two cell centres by
    /// linear interpolation so the tint moves smoothly as the surface does. Above the lid
    /// counts as air.
    fn fill_depth(&mut self) {
        let (cols, rows) = (self.cols, self.rows);
        let cy = self.cell[1];
        self.depth.clear();
        self.depth.resize(cols * rows, 0.0);
        // Per column: the field of the row above, and the height of the surface over it
        // (rows' centres in cells from the box's bottom).
        let mut above = vec![0.0f32; cols];
        let mut surface = vec![rows as f32; cols];
        for k in (0..rows).rev() {
            let f = &self.density[k * cols..][..cols];
            let out = &mut self.depth[k * cols..][..cols];
            let centre = k as f32 + 0.5;
            for c in 0..cols {
                let (a, b) = (above[c], f[c]);
                if b >= THRESHOLD {
                    if a < THRESHOLD {
                        surface[c] = centre + (b - THRESHOLD) / (b - a);
                    }
                    out[c] = (surface[c] - centre) * cy;
                }
                above[c] = b;
            }
        }
    }

    /// Central differences (one-sided at the box's edges), packed with the density and depth.
    fn pack(&mut self) {
        let (cols, rows) = (self.cols, self.rows);
        let (ix, iy) = (0.5 / self.cell[0], 0.5 / self.cell[1]);
        let (f, depth) = (&self.density, &self.depth);
        self.texels.resize(cols * rows, [0.0; 4]);
        self.texels
            .par_chunks_mut(cols)
            .enumerate()
            .for_each(|(k, out)| {
                let row = &f[k * cols..][..cols];
                let down = &f[k.saturating_sub(1) * cols..][..cols];
                let up = &f[(k + 1).min(rows - 1) * cols..][..cols];
                let dep = &depth[k * cols..][..cols];
                for (c, t) in out.iter_mut().enumerate() {
                    let gx = (row[(c + 1).min(cols - 1)] - row[c.saturating_sub(1)]) * ix;
                    let gy = (up[c] - down[c]) * iy;
                    *t = [row[c], gx, gy, dep[c]];
                }
            });
    }
}

impl Field {
    /// Tiles where some cell, or a cell bordering the tile, is over half the threshold: a
    /// pixel's bilinear field mixes the four cells around it, so a pixel outside every such tile
    /// lies far below the threshold and is never liquid.
    fn find_tiles(&mut self, d: [f32; 4]) {
        let (cols, rows) = (self.cols, self.rows);
        let (tx, ty) = (cols.div_ceil(TILE), rows.div_ceil(TILE));
        let low = 0.5 * THRESHOLD;
        // Per row of cells, per tile column: whether a cell of the tile's columns or the two
        // bordering them is over `low`.
        let density = &self.density;
        let mut row_hot = vec![false; rows * tx];
        row_hot.par_chunks_mut(tx).enumerate().for_each(|(k, out)| {
            let row = &density[k * cols..][..cols];
            for (s, hot) in out.iter_mut().enumerate() {
                let span = &row[(s * TILE).saturating_sub(1)..((s + 1) * TILE + 1).min(cols)];
                *hot = span.iter().fold(0.0f32, |m, &f| m.max(f)) > low;
            }
        });
        let mut hot = vec![false; tx * ty];
        for t in 0..ty {
            for k in (t * TILE).saturating_sub(1)..((t + 1) * TILE + 1).min(rows) {
                for s in 0..tx {
                    hot[t * tx + s] |= row_hot[k * tx + s];
                }
            }
        }
        let [cx, cy] = self.cell;
        let edge =
            |n: usize, side: usize, cell: f32, lo: f32| lo + (n * TILE).min(side) as f32 * cell;
        self.tiles.clear();
        for t in 0..ty {
            let mut s = 0;
            while s < tx {
                if !hot[t * tx + s] {
                    s += 1;
                    continue;
                }
                let start = s;
                while s < tx && hot[t * tx + s] {
                    s += 1;
                }
                self.tiles.push([
                    edge(start, cols, cx, d[0]),
                    edge(t, rows, cy, d[1]),
                    edge(s, cols, cx, d[0]),
                    edge(t + 1, rows, cy, d[1]),
                ]);
            }
        }
    }
}

/// Rows of cells one task sums.
const BAND_ROWS: usize = 32;

/// One image's cells and weights: rows k0..k0 + nk, columns c0..c0 + nc, and the spline's
/// value at each (the row weights scaled).
#[derive(Clone, Copy)]
struct Footprint {
    k0: usize,
    nk: usize,
    c0: usize,
    nc: usize,
    wx: [f32; 4],
    wy: [f32; 4],
}

/// The four cells around `at` along one axis (cells of `cell` from `lo`, `n` of them) and the
/// cubic B-spline's weights there, clipped to the grid: (first cell, how many, weights).
fn spline_weights(at: f32, lo: f32, cell: f32, n: usize) -> (usize, usize, [f32; 4]) {
    // In cell-centre units; clamped so a point far outside has no cells, not a wrapped index.
    let u = ((at - lo) / cell - 0.5).clamp(-3.0, n as f32 + 2.0) + 3.0;
    // floor(u) by truncation (u ≥ 0): f32::floor is a library call on baseline x86-64.
    let i = u as usize;
    let t = u - i as f32;
    let s = 1.0 - t;
    let w = [
        s * s * s,
        4.0 - 6.0 * t * t + 3.0 * t * t * t,
        1.0 + 3.0 * t + 3.0 * t * t - 3.0 * t * t * t,
        t * t * t,
    ]
    .map(|w| w * (1.0 / 6.0));
    // Cells floor(u) − 1 ..= floor(u) + 2 in grid indices (u was shifted by 3).
    let first = i as isize - 4;
    let start = first.max(0);
    let end = (first + 3).min(n as isize - 1);
    if end < start {
        return (0, 0, [0.0; 4]);
    }
    let skip = (start - first) as usize;
    let mut out = [0.0; 4];
    out[..4 - skip].copy_from_slice(&w[skip..]);
    (start as usize, (end - start + 1) as usize, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(spacing: f32, domain: [f32; 4], fluid: [f32; 4]) -> LiquidDraw {
        let mut l = LiquidDraw {
            spacing,
            radius: 2.0 * spacing,
            domain,
            ..Default::default()
        };
        let nx = ((fluid[2] - fluid[0]) / spacing).round() as usize;
        let ny = ((fluid[3] - fluid[1]) / spacing).round() as usize;
        for j in 0..ny {
            for i in 0..nx {
                l.particles.push([
                    fluid[0] + (i as f32 + 0.5) * spacing,
                    fluid[1] + (j as f32 + 0.5) * spacing,
                ]);
            }
        }
        l
    }

    fn at(f: &Field, v: &[f32], x: f32, y: f32, d: [f32; 4]) -> f32 {
        let c = ((x - d[0]) / f.cell[0]) as usize;
        let k = ((y - d[1]) / f.cell[1]) as usize;
        v[k * f.cols + c]
    }

    /// A block of lattice filling the bottom of a box: 1 inside (to the walls, thanks to the
    /// mirror images), the threshold half a spacing over the top row, depth measured from it.
    #[test]
    fn a_lattice_block_fills_to_its_edge_and_the_walls() {
        let s = 0.02;
        let d = [0.0, 0.0, 1.0, 1.0];
        let l = block(s, d, [0.0, 0.0, 1.0, 0.4]);
        let mut f = Field::default();
        f.build(&l, 4096);
        assert_eq!((f.cols, f.rows), (50, 50));
        for x in [0.005, 0.3, 0.995] {
            for y in [0.005, 0.2, 0.35] {
                let v = at(&f, &f.density, x, y, d);
                assert!((v - 1.0).abs() < 0.03, "field at ({x}, {y}) = {v}");
            }
        }
        // The surface: where the field falls through THRESHOLD, along a column.
        let c = f.cols / 3;
        let k = (0..f.rows - 1)
            .find(|&k| f.density[(k + 1) * f.cols + c] < THRESHOLD)
            .unwrap();
        let (a, b) = (f.density[k * f.cols + c], f.density[(k + 1) * f.cols + c]);
        let y = (k as f32 + 0.5 + (a - THRESHOLD) / (a - b)) * f.cell[1];
        assert!((y - 0.4).abs() < 0.25 * s, "surface at {y}");
        // Depth at the centre of the cell at y = 0.1.
        let centre = ((0.1 / f.cell[1]).floor() + 0.5) * f.cell[1];
        let depth = at(&f, &f.depth, 0.3, 0.1, d);
        assert!((depth - (0.4 - centre)).abs() < 0.25 * s, "depth {depth}");
        assert_eq!(at(&f, &f.depth, 0.3, 0.6, d), 0.0);
    }

    #[test]
    fn the_field_is_the_same_bytes_for_any_thread_count() {
        let d = [0.0, 0.0, 2.4, 0.8];
        let mut l = block(0.005, d, [0.0, 0.0, 0.4, 0.4]);
        // Disorder the lattice so sums are not symmetric.
        for (i, p) in l.particles.iter_mut().enumerate() {
            let k = (i as f32 * 0.618_034).fract() - 0.5;
            p[0] += 0.002 * k;
            p[1] += 0.003 * (0.5 - k) * k;
        }
        let run = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut f = Field::default();
            pool.install(|| f.build(&l, 4096));
            (f.density, f.texels)
        };
        let one = run(1);
        assert!(one.0.iter().any(|&v| v > 0.9));
        assert!(one == run(2) && one == run(3));
    }

    #[test]
    fn a_large_box_gets_coarser_cells() {
        let l = LiquidDraw {
            spacing: 0.001,
            radius: 0.002,
            domain: [0.0, 0.0, 100.0, 1.0],
            ..Default::default()
        };
        let (c, r) = Field::size(&l, 4096);
        assert_eq!(c, 4096);
        assert!(r >= 40 && c * r <= MAX_CELLS, "{c}×{r}");
        let l = LiquidDraw {
            domain: [0.0, 0.0, 50.0, 50.0],
            ..l
        };
        let (c, r) = Field::size(&l, 4096);
        assert!(c * r <= MAX_CELLS + 4096 * 2, "{c}×{r}");
    }
}
