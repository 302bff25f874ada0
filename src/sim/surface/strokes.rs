//! Scripted strokes: a pointer dragged along screen points, the cells it crosses on the water
//! each step, and the checks that refuse a stroke that could stir nothing or too much.

use super::HeightField;
use super::StateError;
use crate::camera::Camera;
use crate::scene::{self, Scene, SceneError};

/// A stroke's polyline, parametrised by screen arc length (the pointer moves at constant
/// speed on the screen, as a hand drags a mouse).
pub(super) struct StrokePath {
    /// Screen points in pixels.
    pixels: Vec<[f64; 2]>,
    /// Cumulative arc length at each point, pixels.
    arc: Vec<f64>,
    pub(super) start: f64,
    pub(super) duration: f64,
    pub(super) strength: f64,
    pub(super) radius: f64,
    camera: Camera,
    size: [f64; 2],
    origin: [f64; 2],
    h: f64,
    /// The cells the pointer can be over, [row_min, col_min, row_max, col_max]: the polyline's
    /// points meet the plane in a polygon whose edges are the pointer's paths (a projection maps
    /// segments to segments), so its corners' cells bound them, with two cells of margin for
    /// rounding.
    cells: [i64; 4],
    /// The cell the pointer was over at the end of the previous step.
    pub(super) last: Option<(i64, i64)>,
}

/// How many pool widths off the pool a stroke point may meet the water plane: a point near the
/// horizon meets it kilometres away, and every step would join cells all the way out there.
const STROKE_REACH: f64 = 2.0;

impl StrokePath {
    pub(super) fn new(
        index: usize,
        s: &scene::Stroke,
        camera: &Camera,
        scene: &Scene,
        field: &HeightField,
    ) -> Result<StrokePath, SceneError> {
        let size = [scene.output.width as f64, scene.output.height as f64];
        for (j, p) in s.points.iter().enumerate() {
            if camera.screen_to_plane(*p, 0.0).is_none() {
                return Err(SceneError::Invalid {
                    origin: format!("scene `{}`", scene.name),
                    key: format!("surface.strokes[{index}].points[{j}]"),
                    problem: format!(
                        "{p:?} is above the horizon: its ray never meets the water plane; pick a point lower on the screen or move the camera"
                    ),
                });
            }
        }
        let cells = stroke_cells(index, s, camera, scene, field)?;
        touches_the_grid(index, s, camera, scene, field)?;
        let pixels: Vec<[f64; 2]> = s
            .points
            .iter()
            .map(|p| [p[0] * size[0], p[1] * size[1]])
            .collect();
        let mut arc = vec![0.0];
        for w in pixels.windows(2) {
            let d = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
            arc.push(arc.last().unwrap() + d);
        }
        Ok(StrokePath {
            pixels,
            arc,
            start: s.start,
            duration: s.duration,
            strength: s.strength,
            radius: s.radius,
            camera: *camera,
            size,
            origin: field.origin,
            h: field.h,
            cells,
            last: None,
        })
    }

    /// Whether a restored pointer cell is one this stroke's pointer can be over.
    pub(super) fn check_last(
        &self,
        index: usize,
        last: Option<(i64, i64)>,
    ) -> Result<(), StateError> {
        let [r0, c0, r1, c1] = self.cells;
        match last {
            Some((r, c)) if !((r0..=r1).contains(&r) && (c0..=c1).contains(&c)) => {
                Err(StateError(format!(
                    "the saved pointer of surface.strokes[{index}] is over cell ({r}, {c}), off its path (rows {r0}..={r1}, columns {c0}..={c1})"
                )))
            }
            _ => Ok(()),
        }
    }

    /// Most cells the pointer's line crosses in one step of `dt` (each gets a brush). Along a
    /// screen segment the pointer's speed on the water changes monotonically (the plane is a
    /// projective image of the screen), so a step strides farthest at one of the segment's
    /// ends; a segment shorter than a step lets one step stride across the whole path's box.
    fn most_cells_per_step(&self, dt: f64) -> f64 {
        let [r0, c0, r1, c1] = self.cells;
        let whole = ((r1 - r0).max(c1 - c0) + 1) as f64;
        let total = *self.arc.last().unwrap();
        if total == 0.0 {
            // A click: the pointer stays on one cell.
            return 1.0;
        }
        let at = |a: f64| self.start + self.duration * a / total;
        let stride = |t0: f64, t1: f64| {
            let (a, b) = (self.cell_at(t0), self.cell_at(t1));
            (a.0 - b.0).abs().max((a.1 - b.1).abs()) as f64
        };
        let mut most: f64 = 0.0;
        for w in self.arc.windows(2) {
            let (ta, tb) = (at(w[0]), at(w[1]));
            if tb == ta {
                continue;
            }
            if tb - ta < dt {
                return whole;
            }
            most = most.max(stride(ta, ta + dt)).max(stride(tb - dt, tb));
        }
        // Cells are the floor of positions: a stride measured between two of them is within a
        // cell of any other step's, and a line of `k` strides holds `k + 1` cells.
        (most + 2.0).min(whole)
    }

    /// The pointer's screen position (normalised) at time t.
    fn screen_at(&self, t: f64) -> [f64; 2] {
        let total = *self.arc.last().unwrap();
        let f = if self.duration > 0.0 {
            ((t - self.start) / self.duration).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let s = f * total;
        let k = self
            .arc
            .partition_point(|&a| a < s)
            .clamp(1, self.pixels.len().max(2) - 1);
        let p = if self.pixels.len() == 1 {
            self.pixels[0]
        } else {
            let (a, b) = (self.pixels[k - 1], self.pixels[k]);
            let len = self.arc[k] - self.arc[k - 1];
            let w = if len > 0.0 {
                (s - self.arc[k - 1]) / len
            } else {
                1.0
            };
            [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])]
        };
        [p[0] / self.size[0], p[1] / self.size[1]]
    }

    /// The cell (row, col) under the pointer at time t; it may lie off the grid.
    fn cell_at(&self, t: f64) -> (i64, i64) {
        let p = self
            .camera
            .screen_to_plane(self.screen_at(t), 0.0)
            .expect("validated: every stroke point meets the plane, so every point between does");
        let col = ((p.x as f64 - self.origin[0]) / self.h).floor() as i64;
        let row = ((p.z as f64 - self.origin[1]) / self.h).floor() as i64;
        (row, col)
    }

    /// Cells the pointer enters during (t0, t1], joined by a line so a fast drag skips none.
    /// `None` when the stroke is not active then.
    pub(super) fn cells_between(&mut self, t0: f64, t1: f64) -> Option<Vec<(i64, i64)>> {
        let end = self.start + self.duration;
        if t1 < self.start || t0 > end || (self.last.is_some() && t0 >= end) {
            return None;
        }
        let to = self.cell_at(t1.min(end));
        let (from, include_first) = match self.last {
            Some(c) => (c, false),
            None => (self.cell_at(t0.max(self.start)), true),
        };
        self.last = Some(to);
        let mut cells = line_cells(from, to);
        if !include_first {
            cells.remove(0);
        }
        Some(cells)
    }
}

/// The cells a stroke's pointer can be over (`StrokePath::cells`); refused if a point meets the
/// water plane more than `STROKE_REACH` pool widths off the pool.
fn stroke_cells(
    index: usize,
    s: &scene::Stroke,
    camera: &Camera,
    scene: &Scene,
    field: &HeightField,
) -> Result<[i64; 4], SceneError> {
    let (rows, cols) = (field.rows as f64, field.cols as f64);
    let mut cells = [i64::MAX, i64::MAX, i64::MIN, i64::MIN];
    for (j, p) in s.points.iter().enumerate() {
        let q = camera
            .screen_to_plane(*p, 0.0)
            .expect("checked: every stroke point meets the plane");
        let col = ((q.x as f64 - field.origin[0]) / field.h).floor();
        let row = ((q.z as f64 - field.origin[1]) / field.h).floor();
        let off = |x: f64, n: f64| x < -STROKE_REACH * n || x >= (1.0 + STROKE_REACH) * n;
        if off(row, rows) || off(col, cols) {
            return Err(SceneError::Invalid {
                origin: format!("scene `{}`", scene.name),
                key: format!("surface.strokes[{index}].points[{j}]"),
                problem: format!(
                    "{p:?} meets the water plane at ({:.1}, {:.1}) m, more than {STROKE_REACH} pool widths off the pool; pick a point nearer the water (lower on the screen) or move the camera",
                    q.x, q.z
                ),
            });
        }
        let (row, col) = (row as i64, col as i64);
        cells = [
            cells[0].min(row - 2),
            cells[1].min(col - 2),
            cells[2].max(row + 2),
            cells[3].max(col + 2),
        ];
    }
    Ok(cells)
}

/// Refuse strokes whose brushes would touch more than `MAX_BRUSH_CELLS` in some step: each
/// stroke's brush window times the cells its pointer crosses in a step, summed over the strokes
/// active at once (validation has bounded each window; the crossing needs the camera).
pub(super) fn check_brush_work(
    strokes: &[StrokePath],
    cfg: &scene::Surface,
    scene: &Scene,
) -> Result<(), SceneError> {
    let cost: Vec<f64> = strokes
        .iter()
        .zip(&cfg.strokes)
        .map(|(p, s)| p.most_cells_per_step(cfg.dt) * scene::brush_cells(s.radius, cfg))
        .collect();
    // Starts before ends at the same moment: strokes that meet there count together.
    let mut events: Vec<(f64, bool, usize)> = strokes
        .iter()
        .enumerate()
        .flat_map(|(i, p)| [(p.start, false, i), (p.start + p.duration, true, i)])
        .collect();
    events.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut active = 0.0;
    for (time, end, i) in events {
        if end {
            active -= cost[i];
            continue;
        }
        active += cost[i];
        if active > scene::MAX_BRUSH_CELLS {
            let s = &cfg.strokes[i];
            return Err(SceneError::Invalid {
                origin: format!("scene `{}`", scene.name),
                key: format!("surface.strokes[{i}].radius"),
                problem: format!(
                    "is {} m: its brush touches {} cells at each of the up to {} cells its pointer crosses in a step, and with the strokes active with it at t = {time} s the brushes would touch {:.0} cells in one step, more than {}; use a smaller radius, a longer duration (a slower drag), or fewer strokes at once",
                    s.radius,
                    scene::brush_cells(s.radius, cfg),
                    strokes[i].most_cells_per_step(cfg.dt),
                    active,
                    scene::MAX_BRUSH_CELLS
                ),
            });
        }
    }
    Ok(())
}

/// Refuse a stroke whose path and brush stay off the grid: it would stir nothing, silently.
/// Its path on the water is the polyline of its points' images (a projection maps segments to
/// segments); the brush reaches `brush_reach` cells beyond it, two more allowing for rounding.
fn touches_the_grid(
    index: usize,
    s: &scene::Stroke,
    camera: &Camera,
    scene: &Scene,
    field: &HeightField,
) -> Result<(), SceneError> {
    let to_cells = |p: &[f64; 2]| {
        let q = camera
            .screen_to_plane(*p, 0.0)
            .expect("checked: every stroke point meets the plane");
        [
            (q.z as f64 - field.origin[1]) / field.h,
            (q.x as f64 - field.origin[0]) / field.h,
        ]
    };
    let path: Vec<[f64; 2]> = s.points.iter().map(to_cells).collect();
    let reach = scene::brush_reach(s.radius, field.h) + 2.0;
    let lo = [-reach, -reach];
    let hi = [field.rows as f64 + reach, field.cols as f64 + reach];
    let first = [path[0], path[0]];
    let meets = std::iter::once(&first[..])
        .chain(path.windows(2))
        .any(|w| segment_meets_box(w[0], w[1], lo, hi));
    if meets {
        return Ok(());
    }
    let [x0, z0, x1, z1] = [
        field.origin[0],
        field.origin[1],
        field.origin[0] + field.cols as f64 * field.h,
        field.origin[1] + field.rows as f64 * field.h,
    ];
    Err(SceneError::Invalid {
        origin: format!("scene `{}`", scene.name),
        key: format!("surface.strokes[{index}].points"),
        problem: format!(
            "meet the water plane only off the grid (x {x0:.2}..{x1:.2} m, z {z0:.2}..{z1:.2} m): with its brush of radius {} m the stroke touches no cell and would stir nothing; move its points onto the water or move the camera",
            s.radius
        ),
    })
}

/// Whether the segment from `a` to `b` meets the box [lo, hi] (Liang–Barsky clipping).
fn segment_meets_box(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let d = b[k] - a[k];
        if d == 0.0 {
            if a[k] < lo[k] || a[k] > hi[k] {
                return false;
            }
            continue;
        }
        let (mut u, mut w) = ((lo[k] - a[k]) / d, (hi[k] - a[k]) / d);
        if u > w {
            std::mem::swap(&mut u, &mut w);
        }
        t0 = t0.max(u);
        t1 = t1.min(w);
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Cells on the 8-connected line from `a` to `b` (Bresenham), both ends included.
pub fn line_cells(a: (i64, i64), b: (i64, i64)) -> Vec<(i64, i64)> {
    let (mut r, mut c) = a;
    let (dr, dc) = ((b.0 - a.0).abs(), -(b.1 - a.1).abs());
    let (sr, sc) = ((b.0 - a.0).signum(), (b.1 - a.1).signum());
    let mut err = dr + dc;
    let mut out = Vec::with_capacity((dr - dc + 1) as usize);
    loop {
        out.push((r, c));
        if (r, c) == b {
            return out;
        }
        let e2 = 2 * err;
        if e2 >= dc {
            err += dc;
            r += sr;
        }
        if e2 <= dr {
            err += dr;
            c += sc;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{BASE, level, scene, waves};
    use super::*;

    #[test]
    fn bresenham_lines_are_8_connected_and_complete() {
        for (a, b) in [
            ((0, 0), (7, 3)),
            ((5, 5), (-2, 9)),
            ((3, 3), (3, 3)),
            ((0, 0), (0, -6)),
        ] {
            let cells = line_cells(a, b);
            assert_eq!(cells[0], a);
            assert_eq!(*cells.last().unwrap(), b);
            for w in cells.windows(2) {
                let (dr, dc) = ((w[1].0 - w[0].0).abs(), (w[1].1 - w[0].1).abs());
                assert!(dr <= 1 && dc <= 1 && dr + dc > 0, "{a:?}→{b:?}: {w:?}");
            }
            let len = (b.0 - a.0).abs().max((b.1 - a.1).abs()) as usize + 1;
            assert_eq!(cells.len(), len);
        }
    }

    #[test]
    fn a_fast_drag_disturbs_every_cell_on_its_path() {
        // One step long: the pointer crosses the screen between two samples.
        let text = format!(
            "{BASE}[[surface.strokes]]\npoints = [[0.35, 0.6], [0.65, 0.6]]\nstart = 0.0\nduration = 0.01\nstrength = 0.1\nradius = 0.06\n"
        );
        let s = scene(&text);
        let mut w = waves(&s).unwrap();
        w.apply_strokes();
        let cam = Camera::new(&s.camera, 320, 180);
        let f = w.field();
        let (a, b) = (
            cam.screen_to_plane([0.35, 0.6], 0.0).unwrap(),
            cam.screen_to_plane([0.65, 0.6], 0.0).unwrap(),
        );
        // Every cell on the segment between the two projected points has been pushed down.
        for k in 0..=100 {
            let p = a + (b - a) * (k as f32 / 100.0);
            let (row, col) = f.cell_at(p.x as f64, p.z as f64).unwrap();
            let v = f.velocities()[row * f.cols + col];
            assert!(v < -0.05, "cell ({row}, {col}) at {p} has v = {v}");
        }
        // …and the disturbance sums to zero.
        let sum: f64 = f.velocities().iter().map(|&v| v as f64).sum();
        let abs: f64 = f.velocities().iter().map(|&v| v.abs() as f64).sum();
        assert!(sum.abs() < 1e-5 * abs, "{sum} / {abs}");
    }

    #[test]
    fn a_stroke_point_far_off_the_pool_is_refused_with_its_key() {
        // Just below the horizon: the ray meets the water far away.
        let text = level("[[surface.strokes]]\npoints = [[0.5, 0.9], [0.5, 0.51]]\n");
        let s = scene(&text);
        let cam = Camera::new(&s.camera, 320, 180);
        let far = cam.screen_to_plane([0.5, 0.51], 0.0).unwrap();
        assert!(far.length() > 10.0, "{far}");
        match waves(&s) {
            Err(SceneError::Invalid { key, problem, .. }) => {
                assert_eq!(key, "surface.strokes[0].points[1]");
                assert!(problem.contains("pool widths"), "{problem}");
            }
            other => panic!("{:?}", other.err()),
        }
    }

    #[test]
    fn a_stroke_that_touches_no_cell_is_refused() {
        // The level camera at 1.55 m: the bottom of the screen meets the water 3.7 m ahead,
        // beyond the 1.92 m pool's far edge but within two pool widths of it.
        let text = level("[[surface.strokes]]\npoints = [[0.1, 0.95], [0.9, 0.95]]\n");
        match waves(&scene(&text)) {
            Err(SceneError::Invalid { key, problem, .. }) => {
                assert_eq!(key, "surface.strokes[0].points");
                assert!(problem.contains("touches no cell"), "{problem}");
            }
            other => panic!("{:?}", other.err()),
        }
        // A stroke that crosses the pool, or ends on it, is kept.
        for points in ["[[0.5, 0.1], [0.5, 0.9]]", "[[0.5, 0.6]]"] {
            let text = format!("{BASE}[[surface.strokes]]\npoints = {points}\n");
            waves(&scene(&text)).unwrap();
        }
        assert!(segment_meets_box(
            [-5.0, 1.0],
            [5.0, 1.0],
            [0.0, 0.0],
            [2.0, 2.0]
        ));
        assert!(!segment_meets_box(
            [-5.0, 3.0],
            [5.0, 3.0],
            [0.0, 0.0],
            [2.0, 2.0]
        ));
        assert!(!segment_meets_box(
            [-5.0, 4.0],
            [-1.0, 8.0],
            [0.0, 0.0],
            [2.0, 2.0]
        ));
    }

    #[test]
    fn brushes_that_would_touch_too_many_cells_in_a_step_are_refused() {
        // A brush over the whole default grid, dragged slowly, is fine.
        let text = "[surface]\n[[surface.strokes]]\npoints = [[0.3, 0.6], [0.7, 0.6]]\nduration = 2\nradius = 2\n";
        waves(&scene(text)).unwrap();
        // On a large grid a brush of 0.5 m is 1001² cells: one slow drag is fine, three at
        // once are too many.
        let big = "[surface]\ncols = 2048\nrows = 2048\ncell_size = 0.002\ndt = 0.002\n";
        let stroke =
            "[[surface.strokes]]\npoints = [[0.3, 0.6], [0.7, 0.6]]\nduration = 8\nradius = 0.5\n";
        waves(&scene(&format!("{big}{stroke}"))).unwrap();
        match waves(&scene(&format!("{big}{}", stroke.repeat(3)))) {
            Err(SceneError::Invalid { key, problem, .. }) => {
                assert!(key.ends_with("].radius"), "{key}");
                assert!(problem.contains("more than 4194304"), "{problem}");
            }
            other => panic!("{:?}", other.err()),
        }
    }

    #[test]
    fn a_stroke_above_the_horizon_is_refused_with_its_key() {
        let text = level("[[surface.strokes]]\npoints = [[0.5, 0.9], [0.5, 0.3]]\n");
        match waves(&scene(&text)) {
            Err(SceneError::Invalid { key, problem, .. }) => {
                assert_eq!(key, "surface.strokes[0].points[1]");
                assert!(problem.contains("horizon"), "{problem}");
            }
            other => panic!("{:?}", other.err()),
        }
    }
}
