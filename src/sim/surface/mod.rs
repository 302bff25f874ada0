//! The water surface: a height field stirred by scripted strokes and rain (thesis ch. 5). The
//! field itself (the wave equation on a grid) is [`HeightField`]; this module drives it.
//!
//! Each step: apply the strokes' brushes for the stretch the pointer covers in this step, update
//! the surface, then move the rain and let drops that reached the water splash. Only what the
//! scene names exists: no particle system without `[rain]`, no stroke work without strokes.

use glam::DVec3;

mod heightfield;

use super::particles::{Particle, ParticleSystem};
use super::rng::SimRng;
use super::{Counters, SimError, Simulation, StateError};
use crate::camera::Camera;
use crate::draw::{DrawData, PointSprite, SurfaceDraw};
use crate::scene::{self, Scene, SceneError};
pub use heightfield::{HeightField, standing_mode};

/// Energy may grow by this factor between two checks without input before the run is stopped
/// (undamped leapfrog energy is constant to round-off; an instability grows exponentially).
const ENERGY_GROWTH_LIMIT: f64 = 1.5;

pub struct Surface {
    field: HeightField,
    cfg: scene::Surface,
    dt: f64,
    steps: u64,
    strokes: Vec<StrokePath>,
    rain: Option<Rain>,
    /// Energy at the last check, or after the last input.
    energy_ref: f64,
    /// The energy the last check measured (what `--metrics` reports, not computed twice).
    energy: f64,
    input_since_check: bool,
    brush_cells: u64,
    drops_hit: u64,
}

impl Surface {
    /// The water of `surface` with `rain` on it; `scene` gives the camera and frame size the
    /// strokes' screen points are aimed with.
    pub fn new(
        scene: &Scene,
        surface: &scene::Surface,
        rain: Option<&scene::Rain>,
    ) -> Result<Surface, SceneError> {
        let cfg = surface.clone();
        let field = HeightField::new(&cfg);
        let camera = Camera::new(&scene.camera, scene.output.width, scene.output.height);
        let strokes = cfg
            .strokes
            .iter()
            .enumerate()
            .map(|(i, s)| StrokePath::new(i, s, &camera, scene, &field))
            .collect::<Result<Vec<_>, _>>()?;
        check_brush_work(&strokes, &cfg, scene)?;
        let rain = rain.map(|r| Rain::new(r, &cfg, &field));
        let energy_ref = field.energy();
        Ok(Surface {
            field,
            dt: cfg.dt,
            cfg,
            steps: 0,
            strokes,
            rain,
            energy_ref,
            energy: energy_ref,
            input_since_check: false,
            brush_cells: 0,
            drops_hit: 0,
        })
    }

    pub fn field(&self) -> &HeightField {
        &self.field
    }

    /// Drops in the air, if the scene has rain.
    pub fn rain_particles(&self) -> Option<&ParticleSystem> {
        self.rain.as_ref().map(|r| &r.system)
    }

    fn apply_strokes(&mut self) {
        let (t0, t1) = (self.time(), self.time() + self.dt);
        for stroke in &mut self.strokes {
            let Some(cells) = stroke.cells_between(t0, t1) else {
                continue;
            };
            for (row, col) in cells {
                self.brush_cells +=
                    self.field
                        .apply_brush(row as f64, col as f64, stroke.strength, stroke.radius);
            }
            self.input_since_check = true;
        }
    }
}

/// What changes as a wave scene runs: the surface, the pointers' last cells, the rain and the
/// guard's reference energy.
#[derive(serde::Serialize, serde::Deserialize)]
struct SurfaceState {
    field: HeightField,
    steps: u64,
    stroke_last: Vec<Option<(i64, i64)>>,
    rain: Option<(ParticleSystem, SimRng, f64)>,
    energy_ref: f64,
    energy: f64,
    input_since_check: bool,
    brush_cells: u64,
    drops_hit: u64,
}

impl Surface {
    /// A restored state checked against this scene as a scene file is: the same grid and
    /// strokes, values the run could have reached (`HeightField::check_like`), pointers on
    /// their strokes' paths, drops as many and as near as the rain's flight allows.
    fn check_state(&self, s: &SurfaceState) -> Result<(), StateError> {
        if s.stroke_last.len() != self.strokes.len() || s.rain.is_some() != self.rain.is_some() {
            return Err(StateError(format!(
                "the saved surface ({} strokes, rain: {}) is not this scene's ({}, {})",
                s.stroke_last.len(),
                s.rain.is_some(),
                self.strokes.len(),
                self.rain.is_some()
            )));
        }
        s.field.check_like(&self.field).map_err(StateError)?;
        for (i, (stroke, last)) in self.strokes.iter().zip(&s.stroke_last).enumerate() {
            stroke.check_last(i, *last)?;
        }
        if let (Some(rain), Some((system, _, carry))) = (&self.rain, &s.rain) {
            system
                .check_like(&rain.system, rain.most_alive, rain.reach)
                .map_err(|e| StateError(format!("rain: {e}")))?;
            if !(0.0..1.0).contains(carry) {
                return Err(StateError(format!(
                    "the saved rain carries {carry:?} drops; a run carries less than one"
                )));
            }
        }
        for (name, e) in [("energy", s.energy), ("reference energy", s.energy_ref)] {
            if !e.is_finite() {
                return Err(StateError(format!(
                    "the saved surface {name} is {e:?}; a run keeps it finite"
                )));
            }
        }
        Ok(())
    }
}

impl Simulation for Surface {
    fn save_state(&self) -> Vec<u8> {
        super::encode(&SurfaceState {
            field: self.field.clone(),
            steps: self.steps,
            stroke_last: self.strokes.iter().map(|s| s.last).collect(),
            rain: self
                .rain
                .as_ref()
                .map(|r| (r.system.clone(), r.rng.clone(), r.carry)),
            energy_ref: self.energy_ref,
            energy: self.energy,
            input_since_check: self.input_since_check,
            brush_cells: self.brush_cells,
            drops_hit: self.drops_hit,
        })
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), StateError> {
        let s: SurfaceState = super::decode(bytes)?;
        self.check_state(&s)?;
        self.field = s.field;
        self.steps = s.steps;
        for (stroke, last) in self.strokes.iter_mut().zip(s.stroke_last) {
            stroke.last = last;
        }
        if let (Some(rain), Some((system, rng, carry))) = (&mut self.rain, s.rain) {
            rain.system = system;
            rain.rng = rng;
            rain.carry = carry;
        }
        self.energy_ref = s.energy_ref;
        self.energy = s.energy;
        self.input_since_check = s.input_since_check;
        self.brush_cells = s.brush_cells;
        self.drops_hit = s.drops_hit;
        Ok(())
    }

    fn step(&mut self) -> Result<(), SimError> {
        if !self.strokes.is_empty() {
            self.apply_strokes();
        }
        self.field.step();
        // Drops move after the surface, so at the end of a step (when frames are drawn) no
        // live drop is below the water; their splashes act from the next step on.
        if let Some(rain) = &mut self.rain {
            let splashes = rain.step(self.dt, &self.field);
            for s in &splashes {
                self.brush_cells += self
                    .field
                    .apply_brush(s.row, s.col, s.strength, rain.radius);
            }
            self.drops_hit += splashes.len() as u64;
            self.input_since_check |= !splashes.is_empty();
        }
        self.steps += 1;
        Ok(())
    }

    /// The blow-up guard, once per output frame: heights must stay finite and within the linear
    /// model's reach (under half the basin's smaller side), and, without input, the energy must
    /// not grow.
    fn end_frame(&mut self) -> Result<(), SimError> {
        let e = self.field.energy();
        self.energy = e;
        let fix = format!(
            "lower surface.dt (Courant number c·dt/h is {:.3}; the limit is 0.7071), \
             surface.wave_speed or the stroke/rain strengths",
            self.field.courant()
        );
        // A NaN or infinite height or velocity makes the energy NaN or infinite too.
        if !e.is_finite() {
            return Err(SimError::BlowUp {
                time: self.time(),
                what: format!("a height became NaN or infinite by step {}", self.steps),
                fix,
            });
        }
        if self.input_since_check {
            self.energy_ref = self.energy_ref.max(e.abs());
            self.input_since_check = false;
        } else if e.abs() > ENERGY_GROWTH_LIMIT * self.energy_ref + 1e-30 {
            return Err(SimError::BlowUp {
                time: self.time(),
                what: format!(
                    "the surface energy grew from {:.3e} to {:.3e} without input by step {}",
                    self.energy_ref, e, self.steps
                ),
                fix,
            });
        } else {
            // Damping lowers the reference, so a later growth is measured from where it starts.
            self.energy_ref = e.abs();
        }
        // Input may add energy without bound (a strong enough rain keeps pumping); the height
        // field is a small-amplitude model, so waves as tall as the basin are garbage frames.
        let f = &self.field;
        let reach = f.reach();
        let tallest = f.heights().iter().fold(0.0f32, |m, &u| m.max(u.abs())) as f64;
        if tallest > reach {
            return Err(SimError::BlowUp {
                time: self.time(),
                what: format!(
                    "a wave {tallest:.3} m high by step {}, over half the basin's smaller side \
                     ({reach:.3} m), beyond what a height field models",
                    self.steps
                ),
                fix: format!(
                    "lower rain.impact or rain.rate, the stroke strengths (surface.strokes) or \
                     the initial amplitude, or use more or larger cells (surface.cols, \
                     surface.cell_size); or {fix}"
                ),
            });
        }
        Ok(())
    }

    fn time(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    fn draw(&self, out: &mut DrawData) {
        let f = &self.field;
        let s = out.surface.get_or_insert_with(SurfaceDraw::default);
        s.cols = f.cols as u32;
        s.rows = f.rows as u32;
        s.cell_size = f.h as f32;
        s.origin = [f.origin[0] as f32, f.origin[1] as f32];
        s.heights.clear();
        s.heights.extend_from_slice(f.heights());
        s.colour = self.cfg.colour;
        s.shininess = self.cfg.shininess;
        if let Some(rain) = &self.rain {
            let colour = rain.colour;
            out.points
                .extend(rain.system.particles().iter().map(|p| PointSprite {
                    pos: p.pos.as_vec3().to_array(),
                    size: p.size,
                    colour,
                }));
        }
    }

    fn counters(&self) -> Counters {
        let rain = self.rain.as_ref().map(|r| &r.system);
        Counters {
            steps: self.steps,
            particles: rain.map_or(0, |r| r.len() as u64),
            particle_steps: rain.map_or(0, |r| r.steps_done),
            born: rain.map_or(0, |r| r.born),
            died: rain.map_or(0, |r| r.died),
            surface_cells: (self.field.cols * self.field.rows) as u64,
            cells_updated: self.field.cells_updated,
            brush_cells: self.brush_cells,
            drops_hit: self.drops_hit,
            ..Default::default()
        }
    }

    fn metrics(&self) -> Vec<(&'static str, f64)> {
        vec![("energy", self.energy), ("volume", self.field.volume())]
    }
}

/// A stroke's polyline, parametrised by screen arc length (the pointer moves at constant
/// speed on the screen, as a hand drags a mouse).
struct StrokePath {
    /// Screen points in pixels.
    pixels: Vec<[f64; 2]>,
    /// Cumulative arc length at each point, pixels.
    arc: Vec<f64>,
    start: f64,
    duration: f64,
    strength: f64,
    radius: f64,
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
    last: Option<(i64, i64)>,
}

/// How many pool widths off the pool a stroke point may meet the water plane: a point near the
/// horizon meets it kilometres away, and every step would join cells all the way out there.
const STROKE_REACH: f64 = 2.0;

impl StrokePath {
    fn new(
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
    fn check_last(&self, index: usize, last: Option<(i64, i64)>) -> Result<(), StateError> {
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
    fn cells_between(&mut self, t0: f64, t1: f64) -> Option<Vec<(i64, i64)>> {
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
fn check_brush_work(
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

struct Splash {
    row: f64,
    col: f64,
    strength: f64,
}

struct Rain {
    system: ParticleSystem,
    rng: SimRng,
    rate: f64,
    /// Most drops in the air at once and the farthest they get (`scene::Rain::launch`): what a
    /// restored state is checked against.
    most_alive: f64,
    reach: f64,
    /// Drops owed from fractional rates of earlier steps.
    carry: f64,
    area: [f64; 4],
    height: f64,
    velocity: DVec3,
    variance: f64,
    size: f32,
    colour: [f32; 4],
    /// Peak brush impulse per (m/s of impact speed).
    impulse_per_speed: f64,
    radius: f64,
}

impl Rain {
    fn new(r: &scene::Rain, surface: &scene::Surface, field: &HeightField) -> Rain {
        let volume = std::f64::consts::PI / 6.0 * (r.size as f64).powi(3);
        Rain {
            // The floor and area the validation bounded the drops' flight with.
            system: ParticleSystem::new(DVec3::new(0.0, -r.gravity, 0.0), r.floor()),
            rng: SimRng::new(r.seed),
            rate: r.rate,
            most_alive: r.most_alive(surface).unwrap_or(0.0),
            reach: r.launch(surface).flight().map_or(0.0, |f| f.reach),
            carry: 0.0,
            area: r.area_over(surface),
            height: r.height,
            velocity: DVec3::from(r.velocity),
            variance: r.speed_variance,
            size: r.size,
            colour: r.colour,
            impulse_per_speed: r.impact * volume / (field.h * field.h * r.radius),
            radius: r.radius,
        }
    }

    fn step(&mut self, dt: f64, field: &HeightField) -> Vec<Splash> {
        self.carry += self.rate * dt;
        let n = self.carry.floor();
        self.carry -= n;
        for _ in 0..n as u64 {
            let x = self.area[0] + (self.area[2] - self.area[0]) * self.rng.unit();
            let z = self.area[1] + (self.area[3] - self.area[1]) * self.rng.unit();
            let v = self.velocity
                + self.variance
                    * DVec3::new(self.rng.signed(), self.rng.signed(), self.rng.signed());
            self.system
                .spawn(Particle::new(DVec3::new(x, self.height, z), v, self.size));
        }
        self.system.step(dt);
        let mut splashes = Vec::new();
        let k = self.impulse_per_speed;
        self.system.retain(|p| {
            let Some((row, col)) = field.cell_at(p.pos.x, p.pos.z) else {
                return true;
            };
            if p.pos.y > field.height(row, col) as f64 {
                return true;
            }
            let (r, c) = field.to_cells(p.pos.x, p.pos.z);
            splashes.push(Splash {
                row: r,
                col: c,
                strength: k * p.vel.y.abs(),
            });
            false
        });
        splashes
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Initial;

    fn scene(text: &str) -> Scene {
        Scene::from_toml(text, "test.toml", "test").unwrap()
    }

    /// The waves of a wave scene.
    fn waves(s: &Scene) -> Result<Surface, SceneError> {
        Surface::new(s, s.surface().expect("a wave scene"), s.rain())
    }

    const BASE: &str = "[output]\nwidth = 320\nheight = 180\n[camera]\neye = [0.0, 1.55, 2.25]\nlook_at = [0.0, -0.25, -0.15]\n[surface]\ncols = 96\nrows = 96\ncell_size = 0.02\n";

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
    fn a_scene_without_rain_or_strokes_runs_neither() {
        let mut w = waves(&scene(BASE)).unwrap();
        for _ in 0..20 {
            w.step().unwrap();
        }
        assert!(
            w.rain_particles().is_none(),
            "no particle system without [rain]"
        );
        let c = w.counters();
        assert_eq!((c.brush_cells, c.particles, c.particle_steps), (0, 0, 0));
        assert_eq!(c.cells_updated, 20 * 96 * 96);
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
    fn strokes_and_rain_conserve_volume() {
        let text = format!(
            "{BASE}[[surface.strokes]]\npoints = [[0.3, 0.5], [0.6, 0.7], [0.4, 0.8]]\nstart = 0.05\nduration = 0.5\n[rain]\nrate = 200.0\nheight = 0.3\n"
        );
        let mut w = waves(&scene(&text)).unwrap();
        let v0 = w.field().volume();
        for _ in 0..150 {
            w.step().unwrap();
        }
        let c = w.counters();
        assert!(c.drops_hit > 20 && c.brush_cells > 1000, "{c:?}");
        let f = w.field();
        let displaced: f64 = f.heights().iter().map(|&u| u.abs() as f64).sum::<f64>() * f.h * f.h;
        let error = (f.volume() - v0).abs() / displaced;
        assert!(
            error < 1e-4,
            "volume changed by {error:e} of the displaced volume"
        );
        assert!(f.energy() > 0.0);
    }

    #[test]
    fn rain_drops_die_at_the_water_and_splash() {
        let text =
            format!("{BASE}[rain]\nrate = 500.0\nheight = 0.2\nvelocity = [0.0, -1.0, 0.0]\n");
        let mut w = waves(&scene(&text)).unwrap();
        for _ in 0..60 {
            w.step().unwrap();
            let f = w.field();
            for p in w.rain_particles().unwrap().particles() {
                if let Some((r, c)) = f.cell_at(p.pos.x, p.pos.z) {
                    assert!(
                        p.pos.y > f.height(r, c) as f64,
                        "a drop below the water lives on"
                    );
                }
            }
        }
        let c = w.counters();
        assert_eq!(c.born, c.died + c.particles);
        assert!(c.drops_hit > 100 && c.drops_hit <= c.died, "{c:?}");
    }

    /// `BASE` with a camera looking level, so the horizon crosses the middle of the screen.
    fn level(strokes: &str) -> String {
        let base = BASE.replace(
            "look_at = [0.0, -0.25, -0.15]",
            "look_at = [0.0, 1.55, 0.0]",
        );
        format!("{base}{strokes}")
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

    /// A state edited after it was saved is refused naming what is wrong, never run.
    #[test]
    fn a_restored_state_is_checked_against_the_scene() {
        let text = format!(
            "{BASE}[[surface.strokes]]\npoints = [[0.3, 0.5], [0.6, 0.7]]\nstart = 0.0\nduration = 0.5\n[rain]\nrate = 200.0\nheight = 0.3\n"
        );
        let s = scene(&text);
        let mut w = waves(&s).unwrap();
        (0..30).for_each(|_| w.step().unwrap());
        let saved = w.save_state();
        let load = |edit: fn(&mut SurfaceState)| {
            let mut state: SurfaceState = postcard::from_bytes(&saved).unwrap();
            edit(&mut state);
            let mut fresh = waves(&s).unwrap();
            fresh
                .load_state(&super::super::encode(&state))
                .map_err(|e| e.to_string())
        };
        load(|_| {}).unwrap();
        type Edit = fn(&mut SurfaceState);
        let cases: [(Edit, &str); 6] = [
            (
                |s| s.stroke_last[0] = Some((1 << 40, 3)),
                "surface.strokes[0]",
            ),
            (
                |s| {
                    let n = s.field.cols * s.field.rows;
                    s.field.set_state(&vec![1e30; n], None);
                },
                "height",
            ),
            (
                |s| {
                    let rain = &mut s.rain.as_mut().unwrap().0;
                    rain.spawn(Particle::new(DVec3::splat(-1e300), DVec3::ZERO, 0.01));
                },
                "rain: the saved particle",
            ),
            (|s| s.rain.as_mut().unwrap().2 = 1e300, "carries"),
            (|s| s.energy_ref = f64::NAN, "reference energy"),
            (
                |s| s.field = HeightField::with_parameters(96, 96, 0.02, 0.5, 1e-9, 1.0),
                "not this scene's",
            ),
        ];
        for (i, (edit, says)) in cases.into_iter().enumerate() {
            let e = load(edit).unwrap_err();
            assert!(e.contains(says), "case {i}: {e}");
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

    #[test]
    fn a_blow_up_stops_the_run_with_the_step_and_the_fix() {
        // Bypass validation (as a scene built in code could): r = 0.9 is unstable.
        let mut s = scene(BASE);
        let surface = s.surface_mut().unwrap();
        surface.dt = 0.9 * surface.cell_size / surface.wave_speed;
        surface.initial = Initial::Drops {
            count: 3,
            amplitude: 0.01,
            width: 0.05,
            seed: 2,
        };
        let mut w = waves(&s).unwrap();
        let err = (0..500)
            .find_map(|_| {
                (0..2).for_each(|_| w.step().unwrap());
                w.end_frame().err()
            })
            .expect("the instability must be caught");
        let msg = err.to_string();
        assert!(
            msg.contains("step") && msg.contains("surface.dt") && msg.contains("0.900"),
            "{msg}"
        );
    }

    #[test]
    fn a_stable_run_never_trips_the_guard() {
        let text = format!(
            "{BASE}[surface.initial]\nshape = \"drops\"\ncount = 5\namplitude = 0.02\nwidth = 0.04\n[[surface.strokes]]\npoints = [[0.3, 0.5], [0.7, 0.6]]\n"
        );
        let mut w = waves(&scene(&text)).unwrap();
        for _ in 0..400 {
            w.step().unwrap();
            w.step().unwrap();
            w.end_frame().unwrap();
        }
    }
}
