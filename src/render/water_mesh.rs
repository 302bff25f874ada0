//! The water's render mesh, and the coarser meshes drawn in its place when they show the same
//! water.
//!
//! The full mesh has up to `MESH_QUADS_MAX`² quads over the grid (`surface`), its vertices
//! displaced by mean heights. On llvmpipe its many small triangles cost more than their count
//! suggests: a 4×4-pixel block that a triangle edge crosses is shaded once for each triangle
//! that touches it, and no 64×64 tile lies inside a triangle whole, where the rasteriser would
//! skip its coverage tests. Mostly the surface is calm at the scale of a quad, and the view
//! rays meet it where a flat quad would put them: there one quad (two triangles) shows the same
//! water. surface-rain at 1280×720 on 2 cores ran at 103.3 frames/s against 89.9 with the full
//! mesh always (the means of 6 alternated runs of `splash render --stats`).
//!
//! Each frame draws the coarsest of the nested meshes (one quad, 2², 4², 8² quads where they
//! divide the full one, then the full mesh) that stays within both of:
//! - `PARALLAX_MAX_CELLS`: where a view ray meets it, in the water's plane, moves by at most
//!   this many cells from where it meets the full mesh. The lighting is sampled there, so this
//!   bounds how far the slopes' detail shifts on screen. For scale: the full mesh itself puts
//!   the rays' hits 3–8 cells from where they meet the simulated heights round a fresh rain
//!   drop, whose crater no mesh this coarse follows.
//! - `SCREEN_MAX_PIXELS`: no vertex of the full mesh moves by more than this on screen (the
//!   silhouette against the pool's walls).
//!
//! The parallax shift is taken to first order, height difference × horizontal distance / drop
//! from the eye: a surface that faces the eye steeply would move the hit further, but a level
//! is only taken where the two surfaces differ by a fraction of a cell's worth of height.
//!
//! Every mesh's vertex heights are the mean of the grid's heights within half of its quad, a
//! box filter as wide as a quad, so a ripple narrower than a quad averages out instead of
//! lifting whichever vertex it happens to pass under (summed over a table of the grid's sums,
//! four reads a vertex however wide). The coarse meshes use vertices of the full one (the same
//! vertex numbering), and their quads split along the same diagonal, so each triangle of the
//! full mesh lies inside one triangle of a coarse mesh and the difference between the two
//! surfaces is linear over it: checking the full mesh's vertices bounds the height difference
//! everywhere.

use std::ops::Range;

use crate::camera::Camera;
use glam::Vec3;

/// Largest shift of a view ray's hit, in cells, that a coarse mesh may make.
pub const PARALLAX_MAX_CELLS: f32 = 0.5;
/// Largest shift of a vertex on screen, in pixels, that a coarse mesh may make.
pub const SCREEN_MAX_PIXELS: f32 = 0.5;

/// One of the nested meshes: every `step`-th vertex of the full mesh along each axis (the one
/// quad spans it whole), as a range of the shared index buffer. The same step along both axes:
/// a coarse quad's b–d diagonal then runs along the full mesh's diagonals, which the bound in
/// `shift` relies on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Level {
    pub step: u32,
    /// Offset into the index buffer, in indices.
    pub first: usize,
    pub count: usize,
}

/// The full mesh's geometry in the world: what the vertex shader makes of vertex (col, row).
#[derive(Debug, Clone, Copy)]
pub struct Placement {
    /// Quads of the full mesh along x and z.
    pub mesh: (u32, u32),
    /// World (x, z) of vertex (0, 0), and from it to vertex (mesh.0, mesh.1).
    pub first: [f32; 2],
    pub span: [f32; 2],
    /// The grid's cells along x and z, and their size, m.
    pub grid: (u32, u32),
    pub cell: f32,
}

impl Placement {
    fn world(&self, c: u32, r: u32, y: f32) -> Vec3 {
        Vec3::new(
            self.first[0] + c as f32 / self.mesh.0 as f32 * self.span[0],
            y,
            self.first[1] + r as f32 / self.mesh.1 as f32 * self.span[1],
        )
    }
}

/// How far a coarse level moves the water: (cells in the water's plane, pixels on screen).
type Shift = (f32, f32);

/// Sums of the grid's heights over every rectangle that starts at its first cell, so a box
/// mean costs four reads however wide the box.
#[derive(Default)]
pub struct HeightSums {
    cols: usize,
    /// (cols + 1) × (rows + 1): entry (r, c) sums rows 0..r of columns 0..c.
    sums: Vec<f64>,
}

impl HeightSums {
    pub fn fill(&mut self, heights: &[f32], cols: usize, rows: usize) {
        self.cols = cols;
        self.sums.clear();
        self.sums.resize((cols + 1) * (rows + 1), 0.0);
        for r in 0..rows {
            let mut run = 0.0f64;
            for c in 0..cols {
                run += heights[r * cols + c] as f64;
                self.sums[(r + 1) * (cols + 1) + c + 1] = self.sums[r * (cols + 1) + c + 1] + run;
            }
        }
    }

    fn mean(&self, rows: Range<usize>, cols: Range<usize>) -> f32 {
        let w = self.cols + 1;
        let at = |r: usize, c: usize| self.sums[r * w + c];
        let sum = at(rows.end, cols.end) - at(rows.start, cols.end) - at(rows.end, cols.start)
            + at(rows.start, cols.start);
        (sum / (rows.len() * cols.len()) as f64) as f32
    }
}

/// The height of each vertex of the mesh that takes every `step`-th vertex of the full one:
/// the mean of the grid's heights within half of its quad. Written at the vertex's place in the
/// full mesh's numbering ((mesh.0 + 1) × (mesh.1 + 1) entries, row by row); the full mesh's
/// other vertices are left as they are.
pub fn vertex_heights(
    out: &mut Vec<f32>,
    sums: &HeightSums,
    grid: (u32, u32),
    mesh: (u32, u32),
    step: u32,
) {
    let (cols, rows) = (grid.0 as usize, grid.1 as usize);
    let (mx, mz) = (mesh.0 as usize, mesh.1 as usize);
    let s = step as usize;
    // The cell under vertex i of n along an axis of `cells`, and the window round it.
    let window = |i: usize, n: usize, cells: usize| {
        let per_quad = (cells - 1) as f64 / n as f64;
        let centre = (i as f64 * per_quad).round() as usize;
        let half = (0.5 * per_quad).floor() as usize;
        centre.saturating_sub(half)..(centre + half + 1).min(cells)
    };
    out.resize((mx + 1) * (mz + 1), 0.0);
    for r in 0..=mz / s {
        let rs = window(r, mz / s, rows);
        for c in 0..=mx / s {
            let cs = window(c, mx / s, cols);
            out[r * s * (mx + 1) + c * s] = sums.mean(rs.clone(), cs);
        }
    }
}

/// The nested meshes' indices, coarsest first and the full mesh last, all in one buffer:
/// two triangles a quad, (a, d, b) and (b, d, e) for corners a top left, b top right, d
/// bottom left, e bottom right, so every quad splits along its b–d diagonal.
pub fn build(mesh: (u32, u32)) -> (Vec<Level>, Vec<u32>) {
    let (mx, mz) = mesh;
    let mut steps = Vec::new();
    // One quad only where the mesh is square (see `Level`).
    if mx == mz && mx > 1 {
        steps.push(mx);
    }
    for s in [8, 4, 2] {
        if s < mx && s < mz && mx % s == 0 && mz % s == 0 {
            steps.push(s);
        }
    }
    steps.push(1);
    let mut indices = Vec::new();
    let levels = steps
        .into_iter()
        .map(|step| {
            let first = indices.len();
            for r in (0..mz).step_by(step as usize) {
                for c in (0..mx).step_by(step as usize) {
                    let a = r * (mx + 1) + c;
                    let (b, d) = (a + step, a + step * (mx + 1));
                    indices.extend_from_slice(&[a, d, b, b, d, d + step]);
                }
            }
            Level {
                step,
                first,
                count: indices.len() - first,
            }
        })
        .collect();
    (levels, indices)
}

/// How far `level`, with vertex heights `coarse`, moves the water from the full mesh with
/// vertex heights `full` (both (mesh.0 + 1) × (mesh.1 + 1), row by row, as `vertex_heights`
/// writes them) as seen from `camera`: the largest shift of a view ray's hit in cells and of a
/// vertex on screen in pixels, over the full mesh's vertices. `None` where the eye is not
/// above every vertex (the bound below needs rays going down), or where a figure is not finite.
fn shift(
    level: &Level,
    full: &[f32],
    coarse: &[f32],
    place: &Placement,
    camera: &Camera,
    viewport: (u32, u32),
) -> Option<Shift> {
    let (mx, mz) = place.mesh;
    let s = level.step;
    let at = |c: u32, r: u32| coarse[(r * (mx + 1) + c) as usize];
    // The height difference is linear over each triangle of the full mesh, so the largest is at
    // a vertex; the horizontal distance is not, but it grows by at most a quad's diagonal from
    // any of a triangle's vertices, so adding that bounds it over the triangle.
    let diagonal = Vec3::new(place.span[0] / mx as f32, 0.0, place.span[1] / mz as f32).length();
    let mvp = camera.mvp();
    let eye = Vec3::from(camera.eye);
    let half = Vec3::new(0.5 * viewport.0 as f32, 0.5 * viewport.1 as f32, 0.0);
    let (mut cells, mut pixels) = (0.0f32, 0.0f32);
    for r in 0..=mz {
        for c in 0..=mx {
            // The coarse quad holding this vertex, and where in it (0..=1 along each axis).
            let (c0, r0) = ((c / s).min(mx / s - 1) * s, (r / s).min(mz / s - 1) * s);
            let (fx, fz) = ((c - c0) as f32 / s as f32, (r - r0) as f32 / s as f32);
            let (a, b) = (at(c0, r0), at(c0 + s, r0));
            let (d, e) = (at(c0, r0 + s), at(c0 + s, r0 + s));
            let hc = if fx + fz <= 1.0 {
                a + fx * (b - a) + fz * (d - a)
            } else {
                e + (1.0 - fx) * (d - e) + (1.0 - fz) * (b - e)
            };
            let hf = full[(r * (mx + 1) + c) as usize];
            let p = place.world(c, r, hf);
            let below = eye.y - hf.max(hc);
            if below <= 0.0 {
                return None;
            }
            // A ray falling `below` over a horizontal distance `across` moves across/below per
            // unit of height.
            let across = (p - eye).with_y(0.0).length() + diagonal;
            let moved = (hf - hc).abs() * across / below / place.cell;
            let (s0, s1) = (mvp.project_point3(p), mvp.project_point3(p.with_y(hc)));
            let on_screen = ((s1 - s0) * half).abs().max_element();
            // `max` would pass over a NaN (a vertex on the eye's plane projects to one).
            if !moved.is_finite() || !on_screen.is_finite() {
                return None;
            }
            cells = cells.max(moved);
            pixels = pixels.max(on_screen);
        }
    }
    Some((cells, pixels))
}

/// The coarsest level within `PARALLAX_MAX_CELLS` and `SCREEN_MAX_PIXELS` (`levels` coarsest
/// first, ending with the full mesh, which is taken when none is), against the full mesh's
/// vertex heights `full`. A coarse level's heights are left in `coarse`.
pub fn choose(
    levels: &[Level],
    full: &[f32],
    coarse: &mut Vec<f32>,
    sums: &HeightSums,
    place: &Placement,
    camera: &Camera,
    viewport: (u32, u32),
) -> Level {
    let last = *levels.last().expect("the full mesh is always a level");
    for level in &levels[..levels.len() - 1] {
        vertex_heights(coarse, sums, place.grid, place.mesh, level.step);
        let within =
            shift(level, full, coarse, place, camera, viewport).is_some_and(|(cells, pixels)| {
                cells <= PARALLAX_MAX_CELLS && pixels <= SCREEN_MAX_PIXELS
            });
        if within {
            return *level;
        }
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene;

    fn camera() -> Camera {
        let c = scene::Camera {
            eye: [0.0, 4.0, 9.0],
            look_at: [0.0, 0.0, 0.0],
            ..scene::Camera::default()
        };
        Camera::new(&c, 1280, 720)
    }

    /// A 256² grid of 3.7 cm cells centred on the origin, as the default wave scenes have.
    const GRID: (u32, u32) = (256, 256);
    const CELL: f32 = 0.037;
    const PLACE: Placement = Placement {
        mesh: (16, 16),
        first: [-127.5 * CELL, -127.5 * CELL],
        span: [255.0 * CELL, 255.0 * CELL],
        grid: GRID,
        cell: CELL,
    };

    /// The grid's heights from `f(x, z)` at the cell centres, their sums and the full mesh's
    /// vertex heights.
    fn water(f: impl Fn(f32, f32) -> f32) -> (Vec<f32>, HeightSums, Vec<f32>) {
        let mut cells = Vec::new();
        for r in 0..GRID.1 {
            for c in 0..GRID.0 {
                let (x, z) = (
                    PLACE.first[0] + c as f32 * CELL,
                    PLACE.first[1] + r as f32 * CELL,
                );
                cells.push(f(x, z));
            }
        }
        let mut sums = HeightSums::default();
        sums.fill(&cells, GRID.0 as usize, GRID.1 as usize);
        let mut full = Vec::new();
        vertex_heights(&mut full, &sums, GRID, PLACE.mesh, 1);
        (cells, sums, full)
    }

    fn pick(f: impl Fn(f32, f32) -> f32) -> (Level, Option<Shift>, Vec<Shift>) {
        let (levels, _) = build(PLACE.mesh);
        let (_, sums, full) = water(f);
        let cam = camera();
        let mut coarse = Vec::new();
        let got = choose(
            &levels,
            &full,
            &mut coarse,
            &sums,
            &PLACE,
            &cam,
            (1280, 720),
        );
        let of = |l: &Level| {
            let mut h = full.clone();
            vertex_heights(&mut h, &sums, GRID, PLACE.mesh, l.step);
            shift(l, &full, &h, &PLACE, &cam, (1280, 720))
        };
        let coarser = levels
            .iter()
            .filter(|l| l.step > got.step)
            .map(|l| of(l).unwrap_or((f32::INFINITY, f32::INFINITY)))
            .collect();
        (got, of(&got), coarser)
    }

    #[test]
    fn levels_nest_and_cover_the_full_mesh() {
        let (levels, indices) = build((16, 16));
        let steps: Vec<_> = levels.iter().map(|l| l.step).collect();
        assert_eq!(steps, [16, 8, 4, 2, 1]);
        for l in &levels {
            let quads = (16 / l.step) * (16 / l.step);
            assert_eq!(l.count, 6 * quads as usize, "{l:?}");
            assert!(indices[l.first..][..l.count].iter().all(|&i| i < 17 * 17));
        }
        assert_eq!(levels.last().unwrap().first + 6 * 256, indices.len());
        for l in &levels {
            let s = l.step;
            let idx = &indices[l.first..][..l.count];
            // Nested: only every s-th vertex of the full mesh along each axis.
            assert!(
                idx.iter().all(|&i| (i % 17) % s == 0 && (i / 17) % s == 0),
                "{l:?}"
            );
            // Covering: the triangles' areas (in full-mesh quads) add up to the whole mesh.
            let area: u32 = idx
                .chunks_exact(3)
                .map(|t| {
                    let p: Vec<_> = t
                        .iter()
                        .map(|i| ((i % 17) as i64, (i / 17) as i64))
                        .collect();
                    let cross = (p[1].0 - p[0].0) * (p[2].1 - p[0].1)
                        - (p[1].1 - p[0].1) * (p[2].0 - p[0].0);
                    cross.unsigned_abs() as u32
                })
                .sum();
            assert_eq!(area, 2 * 256, "{l:?}");
            // Each quad splits along its b–d diagonal, as the full mesh's do: (a, d, b),
            // (b, d, e) with a its top left corner.
            let a = idx[0];
            let (b, d) = (a + s, a + 17 * s);
            assert_eq!(idx[..6], [a, d, b, b, d, d + s], "{l:?}");
        }
        // A mesh that no coarser one divides is drawn whole; a non-square one has only the
        // square steps that divide both sides.
        let (levels, _) = build((7, 5));
        assert_eq!(levels.iter().map(|l| l.step).collect::<Vec<_>>(), [1]);
        let (levels, _) = build((16, 12));
        assert_eq!(levels.iter().map(|l| l.step).collect::<Vec<_>>(), [4, 2, 1]);
    }

    #[test]
    fn vertex_heights_are_box_means_of_the_grid() {
        let (cells, sums, _) = water(|x, z| 0.01 * (3.1 * x).sin() + 0.004 * (1.3 * z).cos());
        for step in [1, 4, 16] {
            let mut got = vec![f32::NAN; 17 * 17];
            vertex_heights(&mut got, &sums, GRID, PLACE.mesh, step);
            for r in (0..=16).step_by(step as usize) {
                for c in (0..=16).step_by(step as usize) {
                    // Vertex (c, r) of a mesh of 16 / step quads: its cell and half a quad round it.
                    let n = 16 / step as usize;
                    let per = 255.0 / n as f64;
                    let half = (0.5 * per).floor() as usize;
                    let centre = |i: usize| ((i / step as usize) as f64 * per).round() as usize;
                    let span =
                        |i: usize| centre(i).saturating_sub(half)..(centre(i) + half + 1).min(256);
                    let mut sum = 0.0f64;
                    let mut n_cells = 0;
                    for rr in span(r) {
                        for cc in span(c) {
                            sum += cells[rr * 256 + cc] as f64;
                            n_cells += 1;
                        }
                    }
                    let want = (sum / n_cells as f64) as f32;
                    let have = got[r * 17 + c];
                    assert!(
                        (have - want).abs() <= 1e-7,
                        "{step:?} ({c}, {r}): {have} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn vertex_heights_on_a_small_grid() {
        // 9×9 cells, heights 10·row + col: a mesh of 8 quads, and its 2-quad level (step 4).
        let cells: Vec<f32> = (0..81).map(|i| (10 * (i / 9) + i % 9) as f32).collect();
        let mut sums = HeightSums::default();
        sums.fill(&cells, 9, 9);
        let mut full = Vec::new();
        vertex_heights(&mut full, &sums, (9, 9), (8, 8), 1);
        // One cell a quad, no room for a window: each vertex is its own cell.
        assert_eq!(full, cells);
        let mut coarse = vec![-1.0; 81];
        vertex_heights(&mut coarse, &sums, (9, 9), (8, 8), 4);
        // Four cells a quad, windows of two cells either side, cut at the grid's edges:
        // columns 0..3, 2..7 and 6..9 round vertices 0, 4 and 8 (means 1, 4 and 7), and the
        // same rows (10, 40, 70).
        let mean = |r: f32, c: f32| 10.0 * r + c;
        for (r, mr) in [(0, 1.0), (4, 4.0), (8, 7.0)] {
            for (c, mc) in [(0, 1.0), (4, 4.0), (8, 7.0)] {
                assert_eq!(coarse[r * 9 + c], mean(mr, mc), "({c}, {r})");
            }
        }
        // The full mesh's other vertices are left as they were.
        assert_eq!(coarse[1], -1.0);
        // The fountain's basin: a 2×2 grid, one quad.
        let mut sums = HeightSums::default();
        sums.fill(&[0.5, 0.5, 0.5, 0.5], 2, 2);
        let mut one = Vec::new();
        vertex_heights(&mut one, &sums, (2, 2), (1, 1), 1);
        assert_eq!(one, [0.5; 4]);
    }

    #[test]
    fn calm_water_takes_one_quad_and_waves_the_full_mesh() {
        let (got, bound, _) = pick(|_, _| 0.01);
        assert_eq!(got.step, 16);
        assert_eq!(bound, Some((0.0, 0.0)));
        // The pool's third standing mode, 5 cm high: only the full mesh follows it.
        let third = |x: f32, _| 0.05 * (3.0 * std::f32::consts::PI * x / (256.0 * CELL)).cos();
        assert_eq!(pick(third).0.step, 1);
        // A swell that a mesh of a few quads follows: the choice is the coarsest level within
        // both bounds, and every coarser one is outside them.
        let swell = |x: f32, _| 0.01 * (2.0 * std::f32::consts::PI * x / (256.0 * CELL)).cos();
        let (got, bound, coarser) = pick(swell);
        assert!(got.step > 1 && got.step < 16, "{got:?}");
        let (cells, pixels) = bound.unwrap();
        assert!(cells <= PARALLAX_MAX_CELLS && pixels <= SCREEN_MAX_PIXELS);
        for (cells, pixels) in coarser {
            assert!(cells > PARALLAX_MAX_CELLS || pixels > SCREEN_MAX_PIXELS);
        }
        // Seen from below the water, no bound holds: the full mesh.
        assert_eq!(pick(|_, _| 5.0).0.step, 1);
    }

    #[test]
    fn the_bound_holds_between_the_vertices() {
        // Check the claim that the full mesh's vertices bound the height difference: sample
        // both piecewise-linear surfaces densely and compare.
        let (levels, _) = build((16, 16));
        let (_, sums, full) = water(|x, z| 0.003 * (1.7 * x).sin() * (2.3 * z).cos());
        let surface = |h: &[f32], step: u32, u: f32, v: f32| {
            // u, v in full-mesh vertex units.
            let (c0, r0) = (
                ((u / step as f32) as u32).min(16 / step - 1) * step,
                ((v / step as f32) as u32).min(16 / step - 1) * step,
            );
            let at = |c: u32, r: u32| h[(r * 17 + c) as usize];
            let (fx, fz) = ((u - c0 as f32) / step as f32, (v - r0 as f32) / step as f32);
            let (a, b) = (at(c0, r0), at(c0 + step, r0));
            let (d, e) = (at(c0, r0 + step), at(c0 + step, r0 + step));
            if fx + fz <= 1.0 {
                a + fx * (b - a) + fz * (d - a)
            } else {
                e + (1.0 - fx) * (d - e) + (1.0 - fz) * (b - e)
            }
        };
        for level in &levels[..levels.len() - 1] {
            let s = level.step;
            let mut coarse = full.clone();
            vertex_heights(&mut coarse, &sums, GRID, PLACE.mesh, level.step);
            let gap = |u: f32, v: f32| (surface(&full, 1, u, v) - surface(&coarse, s, u, v)).abs();
            let at_vertices = (0..=16u32)
                .flat_map(|r| (0..=16u32).map(move |c| (c, r)))
                .map(|(c, r)| gap(c as f32, r as f32))
                .fold(0.0f32, f32::max);
            let mut dense = 0.0f32;
            for i in 0..=320 {
                for j in 0..=320 {
                    dense = dense.max(gap(i as f32 / 20.0, j as f32 / 20.0));
                }
            }
            assert!(at_vertices > 0.0);
            assert!(
                dense <= at_vertices * 1.0001 + 1e-7,
                "step {s}: {dense} > {at_vertices}"
            );
        }
    }
}
