//! The `[surface]` table: height-field water (thesis ch. 5) and the scripted strokes that stir
//! it, with their defaults and the sizes derived from them. The initial surface, the `[rain]`
//! falling on it and the checks of the table are in their own modules.

use serde::{Deserialize, Serialize};

mod initial;
mod rain;
mod validate;

pub use initial::{Initial, MAX_SETUP_CELLS, bump_reach, bump_span};
pub use rain::Rain;
pub(super) use rain::validate_rain;
pub(super) use validate::validate_surface;

/// Most strokes `surface.strokes` may list.
pub const MAX_STROKES: usize = 10_000;

/// Most points all strokes together may list.
pub const MAX_STROKE_POINTS: usize = 1_000_000;

/// Most cells the brushes may touch in one step: the strokes' (each cell a pointer crosses in
/// a step gets a whole brush) and, separately, the rain's splashes. A brush cell costs two
/// passes with two exponentials each: measured (release, two shared cores), one brush over a
/// whole 2048² grid, 2²² cells, added 0.17 s to each step, so the limit keeps the brushes
/// within a fraction of a second a step, while a brush over the whole default 256² grid is
/// 2¹⁶ cells and a built-in stroke's under 200.
pub const MAX_BRUSH_CELLS: f64 = (1u64 << 22) as f64;

/// Cells a brush of `radius` reaches each way from the pointer's cell on a grid of `cell`
/// (`HeightField::apply_brush`: σ = radius/3, at least a cell; the window is 6σ).
pub fn brush_reach(radius: f64, cell: f64) -> f64 {
    (6.0 * (radius / 3.0 / cell).max(1.0)).ceil()
}

/// Cells one brush of `radius` touches on `s`'s grid: its square window, clipped to the grid.
pub fn brush_cells(radius: f64, s: &Surface) -> f64 {
    let side = 2.0 * brush_reach(radius, s.cell_size) + 1.0;
    side.min(s.cols as f64) * side.min(s.rows as f64)
}

/// Largest stable Courant number `c·dt/h` of the 2D leapfrog wave update.
pub const COURANT_LIMIT: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The Courant number auto-substepping aims for (the course notes' r = 0.5).
pub const COURANT_TARGET: f64 = 0.5;

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Surface {
    /// Cells along x.
    pub cols: u32,
    /// Cells along z.
    pub rows: u32,
    /// Edge of a (square) cell, metres. The grid is centred on the origin of the x–z plane.
    pub cell_size: f64,
    /// Wave speed c, m/s.
    pub wave_speed: f64,
    /// Physics time step, seconds.
    pub dt: f64,
    /// Split each step into equal substeps so that c·dt/h ≤ 0.5, instead of refusing an
    /// unstable dt.
    pub auto_substeps: bool,
    /// Largest number of substeps `auto_substeps` may use.
    pub max_substeps: u32,
    /// Velocity damping rate, 1/s: `v *= exp(−damping·dt)` per step. 0 = undamped.
    pub damping: f64,
    /// Velocity damping factor per step instead (the course notes' 0.99), in (0, 1].
    pub damping_per_step: Option<f64>,
    /// The surface at t = 0.
    pub initial: Initial,
    /// Scripted mouse strokes.
    pub strokes: Vec<Stroke>,
    /// Colour of deep water (RGB 0..1): seen where the pool's bottom is too deep to show, or
    /// everywhere without a pool. The light and what the water reflects are `[sky]`'s.
    pub colour: [f32; 3],
    /// Specular exponent of the highlight.
    pub shininess: f32,
}

impl Default for Surface {
    fn default() -> Self {
        Self {
            cols: 256,
            rows: 256,
            cell_size: 0.01,
            wave_speed: 0.5,
            dt: 0.01,
            auto_substeps: false,
            max_substeps: 16,
            damping: 0.0,
            damping_per_step: None,
            initial: Initial::default(),
            strokes: Vec::new(),
            colour: [0.05, 0.25, 0.45],
            shininess: 100.0,
        }
    }
}

impl Surface {
    /// Courant number r = c·dt/h of one (whole) step.
    pub fn courant(&self) -> f64 {
        self.wave_speed * self.dt / self.cell_size
    }

    /// Substeps per step: 1, or with `auto_substeps` enough to bring r down to 0.5.
    pub fn substeps(&self) -> u32 {
        if self.auto_substeps && self.courant() > COURANT_TARGET {
            (self.courant() / COURANT_TARGET)
                .ceil()
                .min(u32::MAX as f64) as u32
        } else {
            1
        }
    }

    /// Cells the initial surface's bumps visit in all (`HeightField::set_initial`).
    pub fn setup_cells(&self) -> f64 {
        let (count, amplitude, width) = match self.initial {
            Initial::Bump {
                amplitude, width, ..
            } => (1, amplitude, width),
            Initial::Drops {
                count,
                amplitude,
                width,
                ..
            } => (count, amplitude, width),
            _ => return 0.0,
        };
        let reach = bump_reach(amplitude, width);
        let span = |n| bump_span(reach, self.cell_size, n);
        count as f64 * span(self.cols) * span(self.rows)
    }

    /// The grid's corners [x_min, z_min, x_max, z_max], m: centred on the origin.
    pub fn corners(&self) -> [f64; 4] {
        let origin = [
            -0.5 * self.cols as f64 * self.cell_size,
            -0.5 * self.rows as f64 * self.cell_size,
        ];
        let [ex, ez] = self.extent();
        [origin[0], origin[1], origin[0] + ex, origin[1] + ez]
    }

    /// Size of the grid in x and z, metres.
    pub fn extent(&self) -> [f64; 2] {
        [
            self.cols as f64 * self.cell_size,
            self.rows as f64 * self.cell_size,
        ]
    }
}

/// A scripted mouse drag: the pointer moves along `points` at constant screen speed from
/// `start` for `duration` seconds, disturbing every cell it passes.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Stroke {
    /// Polyline in normalised screen coordinates: [0, 0] top left, [1, 1] bottom right.
    pub points: Vec<[f64; 2]>,
    /// Start time, s.
    pub start: f64,
    /// Duration, s (> 0; a click is one point with a short duration).
    pub duration: f64,
    /// Peak downward velocity impulse per cell passed, m/s (negative pulls water up).
    pub strength: f64,
    /// Brush radius, m (the dip's 3σ; a raised ring out to twice this keeps the volume).
    pub radius: f64,
}

impl Default for Stroke {
    fn default() -> Self {
        Self {
            points: Vec::new(),
            start: 0.0,
            duration: 1.0,
            strength: 0.05,
            radius: 0.03,
        }
    }
}
