//! The `[surface]` and `[rain]` tables: height-field water (thesis ch. 5), stirred by scripted
//! strokes and by rain drops falling on it.

use serde::{Deserialize, Serialize};

use super::flight::{Launch, MAX_LIVE_PARTICLES, MAX_REACH};
use super::validate::{Validator, count, number};

/// Most strokes `surface.strokes` may list.
pub const MAX_STROKES: usize = 10_000;

/// Most points all strokes together may list.
pub const MAX_STROKE_POINTS: usize = 1_000_000;

/// Most cells the initial bumps may visit in all (a drop visits the cells within its reach):
/// about two seconds of set-up.
pub const MAX_SETUP_CELLS: f64 = (1u64 << 28) as f64;

/// How far from its centre a Gaussian bump `amplitude·exp(−r²/(2·width²))` still changes an f32
/// height, m. Beyond it the term is under 2⁻¹⁶⁰ (far below f32's smallest step, 2⁻¹⁴⁹) and
/// rounds to zero, so the set-up skips those cells and the heights stay the same, bit for bit.
pub fn bump_reach(amplitude: f64, width: f64) -> f64 {
    let orders = amplitude.abs().ln() + 160.0 * std::f64::consts::LN_2;
    width * (2.0 * orders.max(0.0)).sqrt()
}

/// Cells along one side of the grid (`n` of them) that a bump of `reach` visits: its reach on
/// both sides, and two cells of margin each way (`HeightField::near`).
pub fn bump_span(reach: f64, cell: f64, n: u32) -> f64 {
    (2.0 * reach / cell + 4.0).min(n as f64)
}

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

/// The initial surface, chosen by `shape` (the thesis chose them with keys 1..n). Every key
/// but `shape` is optional: the defaults are the built-in scenes' values where one uses the
/// shape (`surface-drop`'s bump, `surface-standing`'s mode), so `shape = "bump"` alone shows
/// something.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(tag = "shape", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Initial {
    /// Calm water. (A struct variant, so serde refuses keys given with it.)
    Flat {},
    /// One Gaussian bump `amplitude·exp(−r²/(2·width²))`.
    Bump {
        /// Height of the bump, m.
        #[serde(default = "bump_amplitude")]
        amplitude: f64,
        /// Centre [x, z], m.
        #[serde(default)]
        centre: [f64; 2],
        /// Standard deviation, m.
        #[serde(default = "bump_width")]
        width: f64,
    },
    /// `count` Gaussian bumps at random places.
    Drops {
        #[serde(default = "drops_count")]
        count: u32,
        /// Height of each, m.
        #[serde(default = "drops_amplitude")]
        amplitude: f64,
        /// Standard deviation, m.
        #[serde(default = "drops_width")]
        width: f64,
        #[serde(default = "default_seed")]
        seed: u64,
    },
    /// The standing eigenmode `amplitude·cos(π m (j+½)/cols)·cos(π n (i+½)/rows)`.
    Standing {
        #[serde(default = "standing_amplitude")]
        amplitude: f64,
        #[serde(default = "standing_m")]
        m: u32,
        #[serde(default = "standing_n")]
        n: u32,
    },
    /// A travelling plane wave `amplitude·cos(k·x)` moving along `direction_deg`.
    Plane {
        #[serde(default = "plane_amplitude")]
        amplitude: f64,
        /// Wavelength, m (at least two cells).
        #[serde(default = "plane_wavelength")]
        wavelength: f64,
        /// Direction of travel in the x–z plane, degrees from +x towards +z.
        #[serde(default)]
        direction_deg: f64,
    },
}

impl Initial {
    /// The keys each shape takes besides `shape`, by shape name. `--set
    /// surface.initial.shape=…` drops the file's keys the new shape does not take
    /// (`Scene::read`); a test checks this list against the enum.
    pub(super) const KEYS: &[(&str, &[&str])] = &[
        ("flat", &[]),
        ("bump", &["amplitude", "centre", "width"]),
        ("drops", &["count", "amplitude", "width", "seed"]),
        ("standing", &["amplitude", "m", "n"]),
        ("plane", &["amplitude", "wavelength", "direction_deg"]),
    ];

    /// After `--set surface.initial.shape=…` on `doc`: keep only the keys the new shape takes,
    /// so switching the shape of a file's `[surface.initial]` does not fail on the old shape's
    /// keys. An unknown shape is left for the parser to refuse by name.
    pub(super) fn keep_keys_of_shape(doc: &mut toml::Table) {
        let Some(toml::Value::Table(initial)) = doc
            .get_mut("surface")
            .and_then(|s| s.as_table_mut())
            .and_then(|s| s.get_mut("initial"))
        else {
            return;
        };
        let shape = initial.get("shape").and_then(|s| s.as_str()).unwrap_or("");
        let Some((_, keys)) = Initial::KEYS.iter().find(|(name, _)| *name == shape) else {
            return;
        };
        initial.retain(|k, _| k == "shape" || keys.contains(&k));
    }
}

impl Default for Initial {
    fn default() -> Self {
        Initial::Flat {}
    }
}

// The defaults of `Initial`'s keys (serde takes functions), documented in scenes/README.md.
fn bump_amplitude() -> f64 {
    0.05
}
fn bump_width() -> f64 {
    0.04
}
fn drops_count() -> u32 {
    10
}
fn drops_amplitude() -> f64 {
    0.02
}
fn drops_width() -> f64 {
    0.03
}
fn standing_amplitude() -> f64 {
    0.04
}
fn standing_m() -> u32 {
    3
}
fn standing_n() -> u32 {
    2
}
fn plane_amplitude() -> f64 {
    0.02
}
fn plane_wavelength() -> f64 {
    0.25
}
fn default_seed() -> u64 {
    1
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

/// Rain: particles (the fountain's particle system) falling onto the surface.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Rain {
    pub seed: u64,
    /// Drops born per second.
    pub rate: f64,
    /// Where drops are born, [x_min, z_min, x_max, z_max] in m; default: over the whole grid.
    pub area: Option<[f64; 4]>,
    /// Birth height above the rest level, m.
    pub height: f64,
    /// Initial velocity [vx, vy, vz], m/s.
    pub velocity: [f64; 3],
    /// Each velocity component varies uniformly by ± this, m/s.
    pub speed_variance: f64,
    /// Gravitational acceleration along −y, m/s².
    pub gravity: f64,
    /// Drop diameter, m.
    pub size: f32,
    /// Coupling: 1 shares a drop's momentum with a water column of one cell times one brush
    /// radius (the brush's peak impulse is `impact · |v_y| · V_drop / (h² · radius)`).
    pub impact: f64,
    /// Brush radius of a drop's splash, m.
    pub radius: f64,
    /// Drop colour, RGBA 0..1.
    pub colour: [f32; 4],
}

impl Rain {
    /// Where drops are born over `surface`: `area`, or the whole grid.
    pub fn area_over(&self, surface: &Surface) -> [f64; 4] {
        self.area.unwrap_or(surface.corners())
    }

    /// Drops that miss the grid fall on until well below any wave, then die.
    pub fn floor(&self) -> f64 {
        -1.0 - self.height.abs()
    }

    /// How drops are thrown over `surface`.
    pub fn launch(&self, surface: &Surface) -> Launch {
        let a = self.area_over(surface);
        let [vx, vy, vz] = self.velocity;
        let var = self.speed_variance;
        Launch {
            y0: self.height,
            spread: a.iter().fold(0.0, |m, x| m.max(x.abs())),
            vy: [vy - var, vy + var],
            vh: vx.abs().max(vz.abs()) + var,
            gravity: self.gravity,
            floor: self.floor(),
            dt: surface.dt,
        }
    }

    /// Most drops in the air at once (the ones that hit the water die sooner): `None` if they
    /// never fall below the floor.
    pub fn most_alive(&self, surface: &Surface) -> Option<f64> {
        let per_step = (self.rate * surface.dt).floor() + 1.0;
        self.launch(surface).most_alive(per_step, 1.0)
    }
}

impl Default for Rain {
    fn default() -> Self {
        Self {
            seed: 1,
            rate: 40.0,
            area: None,
            height: 1.0,
            velocity: [0.0, -2.0, 0.0],
            speed_variance: 0.2,
            gravity: 9.81,
            size: 0.012,
            impact: 1.0,
            radius: 0.02,
            colour: [0.75, 0.85, 1.0, 0.8],
        }
    }
}

pub(super) fn validate_surface(v: &mut Validator, s: &Surface) {
    v.range_u32("surface.cols", s.cols, 2, 8192);
    v.range_u32("surface.rows", s.rows, 2, 8192);
    v.positive("surface.cell_size", s.cell_size);
    v.positive("surface.wave_speed", s.wave_speed);
    v.positive("surface.dt", s.dt);
    v.range_u32("surface.max_substeps", s.max_substeps, 1, 1000);
    v.non_negative("surface.damping", s.damping);
    if let Some(d) = s.damping_per_step {
        if !(d > 0.0 && d <= 1.0) {
            v.fail(
                "surface.damping_per_step",
                &format!("must be in (0, 1] (got {d}); 1 = undamped"),
            );
        }
        if s.damping != 0.0 {
            v.fail(
                "surface.damping_per_step",
                "cannot be combined with surface.damping: give one of them",
            );
        }
    }
    // The Courant number divides by the cell size and needs a positive speed and step.
    if !v.failed() {
        validate_courant(v, s);
        validate_extent(v, s);
    }
    validate_initial(v, &s.initial, s);
    if !v.failed() {
        validate_setup(v, s);
    }
    validate_strokes(v, &s.strokes);
    if !v.failed() {
        validate_stroke_brushes(v, s);
    }
    v.colour("surface.colour", &s.colour);
    v.positive("surface.shininess", s.shininess as f64);
}

/// The leapfrog update is stable up to r = 1/√2: a larger step is refused, or split into
/// substeps where `auto_substeps` allows it.
fn validate_courant(v: &mut Validator, s: &Surface) {
    let r = s.courant();
    let dt_max = COURANT_LIMIT * s.cell_size / s.wave_speed;
    if r > COURANT_LIMIT && !s.auto_substeps {
        v.fail(
            "surface.dt",
            &format!(
                "gives Courant number c·dt/h = {r:.4}, above the 2D stability limit 1/√2 ≈ 0.7071 \
                 (wave_speed {} m/s, cell_size {} m): use dt ≤ {dt_max:.6} s, a smaller \
                 wave_speed or larger cells, or set surface.auto_substeps = true",
                s.wave_speed, s.cell_size
            ),
        );
    } else if s.auto_substeps && s.substeps() > s.max_substeps {
        v.fail(
            "surface.max_substeps",
            &format!(
                "is {} but Courant number {r:.3} needs {} substeps to reach r ≤ {COURANT_TARGET}",
                s.max_substeps,
                s.substeps()
            ),
        );
    }
}

/// The grid is drawn in f32 around the origin: its edges stay where f32 can place them.
fn validate_extent(v: &mut Validator, s: &Surface) {
    let [ex, ez] = s.extent();
    if 0.5 * ex.max(ez) > MAX_REACH {
        v.fail(
            "surface.cell_size",
            &format!(
                "is {} m: the {}×{} grid would be {} m × {} m, its edges more than {MAX_REACH} m from the origin; use smaller cells",
                number(s.cell_size),
                s.cols,
                s.rows,
                number(ex),
                number(ez)
            ),
        );
    }
}

/// The initial bumps are summed into every cell within their reach: bound that work before it
/// starts.
fn validate_setup(v: &mut Validator, s: &Surface) {
    let cells = s.setup_cells();
    if let Initial::Drops {
        count: n,
        amplitude,
        width,
        ..
    } = s.initial
        && cells > MAX_SETUP_CELLS
    {
        v.fail(
            "surface.initial.count",
            &format!(
                "is {n} drops of width {} m: summed into the cells within {:.3} m of each, their set-up would visit {} cells of the {}×{} grid, more than {MAX_SETUP_CELLS}; use fewer or narrower drops, or a smaller grid",
                number(width),
                bump_reach(amplitude, width),
                count(cells),
                s.cols,
                s.rows
            ),
        );
    }
}

fn validate_strokes(v: &mut Validator, strokes: &[Stroke]) {
    if strokes.len() > MAX_STROKES {
        v.fail(
            "surface.strokes",
            &format!("lists {} strokes, more than {MAX_STROKES}", strokes.len()),
        );
        return;
    }
    let points: usize = strokes.iter().map(|s| s.points.len()).sum();
    if points > MAX_STROKE_POINTS {
        v.fail(
            "surface.strokes",
            &format!(
                "list {points} points in all, more than {MAX_STROKE_POINTS}; fewer points along each drag trace the same path"
            ),
        );
        return;
    }
    for (i, st) in strokes.iter().enumerate() {
        let k = |x: &str| format!("surface.strokes[{i}].{x}");
        if st.points.is_empty() {
            v.fail(&k("points"), "must list at least one [x, y] screen point");
        }
        // Screen points: off the screen a pointer cannot be, and far off it the ray meets the
        // water kilometres away or not at all.
        for (j, p) in st.points.iter().enumerate() {
            if !p.iter().all(|x| (0.0..=1.0).contains(x)) {
                v.fail(
                    &format!("surface.strokes[{i}].points[{j}]"),
                    &format!(
                        "is [{}, {}]: screen points are in 0..=1 on both axes ([0, 0] top left, [1, 1] bottom right); move it onto the screen",
                        number(p[0]),
                        number(p[1])
                    ),
                );
            }
        }
        v.non_negative(&k("start"), st.start);
        v.positive(&k("duration"), st.duration);
        v.finite(&k("strength"), st.strength);
        v.positive(&k("radius"), st.radius);
    }
}

/// Each brush alone within `MAX_BRUSH_CELLS`; how many cells a pointer crosses in a step
/// depends on the camera, and is bounded where the strokes are aimed
/// (`sim::surface::Surface::new`).
fn validate_stroke_brushes(v: &mut Validator, s: &Surface) {
    for (i, st) in s.strokes.iter().enumerate() {
        let cells = brush_cells(st.radius, s);
        if cells > MAX_BRUSH_CELLS {
            v.fail(
                &format!("surface.strokes[{i}].radius"),
                &format!(
                    "is {} m: its brush reaches {} cells each way on cells of {} m and touches {} cells at every cell the pointer passes, more than {MAX_BRUSH_CELLS} a step; use a radius of at most {} m",
                    number(st.radius),
                    count(brush_reach(st.radius, s.cell_size)),
                    number(s.cell_size),
                    count(cells),
                    number(largest_radius(s))
                ),
            );
        }
    }
}

/// The largest brush radius whose window (unclipped) is within `MAX_BRUSH_CELLS`: a side of
/// 2·reach + 1 cells, reach = 2·radius/h.
fn largest_radius(s: &Surface) -> f64 {
    let reach = ((MAX_BRUSH_CELLS.sqrt() - 1.0) / 2.0).floor();
    reach / 2.0 * s.cell_size
}

fn validate_initial(v: &mut Validator, init: &Initial, s: &Surface) {
    match init {
        Initial::Flat {} => {}
        Initial::Bump {
            amplitude,
            centre,
            width,
        } => {
            v.finite("surface.initial.amplitude", *amplitude);
            v.finite("surface.initial.centre[0]", centre[0]);
            v.finite("surface.initial.centre[1]", centre[1]);
            v.positive("surface.initial.width", *width);
        }
        Initial::Drops {
            count,
            amplitude,
            width,
            seed: _,
        } => {
            v.range_u32("surface.initial.count", *count, 1, 10_000);
            v.finite("surface.initial.amplitude", *amplitude);
            v.positive("surface.initial.width", *width);
        }
        Initial::Standing { amplitude, m, n } => {
            v.finite("surface.initial.amplitude", *amplitude);
            v.range_u32("surface.initial.m", *m, 0, s.cols.saturating_sub(1));
            v.range_u32("surface.initial.n", *n, 0, s.rows.saturating_sub(1));
        }
        Initial::Plane {
            amplitude,
            wavelength,
            direction_deg,
        } => {
            v.finite("surface.initial.amplitude", *amplitude);
            v.finite("surface.initial.direction_deg", *direction_deg);
            if !(wavelength.is_finite() && *wavelength >= 2.0 * s.cell_size) {
                v.fail(
                    "surface.initial.wavelength",
                    &format!(
                        "must be at least two cells ({} m) so the grid can carry it (got {wavelength})",
                        2.0 * s.cell_size
                    ),
                );
            }
        }
    }
}

pub(super) fn validate_rain(v: &mut Validator, r: &Rain, s: &Surface) {
    v.non_negative("rain.rate", r.rate);
    if r.rate * s.dt > 100_000.0 {
        v.fail(
            "rain.rate",
            &format!("gives {} drops per step; at most 100000", r.rate * s.dt),
        );
    }
    if let Some(a) = r.area {
        v.finite_all("rain.area", &a);
        if !(a[2] > a[0] && a[3] > a[1]) {
            v.fail(
                "rain.area",
                "must be [x_min, z_min, x_max, z_max] with max > min",
            );
        }
    }
    v.finite("rain.height", r.height);
    v.finite_all("rain.velocity", &r.velocity);
    v.non_negative("rain.speed_variance", r.speed_variance);
    v.finite("rain.gravity", r.gravity);
    v.positive("rain.size", r.size as f64);
    v.non_negative("rain.impact", r.impact);
    v.positive("rain.radius", r.radius);
    v.colour("rain.colour", &r.colour);
    if !v.failed() {
        validate_rain_flight(v, r, s);
    }
    if !v.failed() {
        validate_splashes(v, r, s);
    }
}

/// Drops land about as fast as they are born: their splashes, a brush each, within
/// `MAX_BRUSH_CELLS` a step.
fn validate_splashes(v: &mut Validator, r: &Rain, s: &Surface) {
    if r.rate == 0.0 {
        return;
    }
    let per_step = (r.rate * s.dt).floor() + 1.0;
    let brush = brush_cells(r.radius, s);
    let cells = per_step * brush;
    if brush > MAX_BRUSH_CELLS {
        v.fail(
            "rain.radius",
            &format!(
                "is {} m: one splash touches {} cells, more than {MAX_BRUSH_CELLS} a step; use a rain.radius of at most {} m",
                number(r.radius),
                count(brush),
                number(largest_radius(s))
            ),
        );
    } else if cells > MAX_BRUSH_CELLS {
        v.fail(
            "rain.rate",
            &format!(
                "is {} drops/s: up to {} drops land a step (rain.rate · dt + 1), each splashing {} cells (rain.radius = {} m), {} cells a step, more than {MAX_BRUSH_CELLS}; lower rain.rate or rain.radius",
                number(r.rate),
                count(per_step),
                count(brush),
                number(r.radius),
                count(cells)
            ),
        );
    }
}

/// Drops live until they hit the water or fall below the floor: bound how far they get and how
/// many are in the air at once, as the fountain's particles are.
fn validate_rain_flight(v: &mut Validator, r: &Rain, s: &Surface) {
    if r.height.abs() > MAX_REACH {
        v.fail(
            "rain.height",
            &format!(
                "is {} m; it must be within ±{MAX_REACH} m",
                number(r.height)
            ),
        );
    }
    if r.area_over(s).iter().any(|x| x.abs() > MAX_REACH) {
        v.fail(
            "rain.area",
            &format!("must lie within ±{MAX_REACH} m of the origin"),
        );
    }
    if r.rate == 0.0 || v.failed() {
        return;
    }
    let Some(flight) = r.launch(s).flight() else {
        v.fail(
            "rain.gravity",
            &format!(
                "is {} m/s² with rain.velocity {:?}: drops would never fall to the water, and pile up without end; use a gravity > 0",
                number(r.gravity),
                r.velocity
            ),
        );
        return;
    };
    if flight.reach > MAX_REACH {
        v.fail(
            "rain.velocity",
            &format!(
                "is {:?} m/s: under rain.gravity = {} m/s² drops would fly {} m from the origin in their {:.4} s of flight, more than {MAX_REACH} m; throw them slower or downwards",
                r.velocity,
                r.gravity,
                count(flight.reach),
                flight.lifetime
            ),
        );
        return;
    }
    let alive = r.most_alive(s).unwrap_or(f64::INFINITY);
    if alive > MAX_LIVE_PARTICLES {
        v.fail(
            "rain.rate",
            &format!(
                "is {} drops/s: with up to {:.4} s of flight that is up to {} drops in the air at once, more than {MAX_LIVE_PARTICLES}; lower rain.rate or rain.height",
                r.rate,
                flight.lifetime,
                count(alive)
            ),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::validate::testing::{assert_refused, parse};

    #[test]
    fn sizes_derived_from_surface_values_are_bounded() {
        let drops = |count: u32, width: f64| {
            format!(
                "[surface]\ncols = 8192\nrows = 8192\n[surface.initial]\nshape = \"drops\"\ncount = {count}\namplitude = 0.01\nwidth = {width}\n"
            )
        };
        let stroke = "[[surface.strokes]]\npoints = [[0.5, 0.5]]\n";
        assert_refused(&[
            (&drops(10_000, 1.0), "surface.initial.count"),
            ("[surface]\ncell_size = 1e300\n", "surface.cell_size"),
            (
                &format!("[surface]\n{}", stroke.repeat(MAX_STROKES + 1)),
                "surface.strokes",
            ),
        ]);
        // A million points, given in code rather than as 12 MB of TOML.
        let mut s = parse(&format!("[surface]\n{stroke}")).unwrap();
        s.surface_mut().unwrap().strokes[0].points = vec![[0.5, 0.5]; MAX_STROKE_POINTS + 1];
        match s.validate("test") {
            Err(crate::scene::SceneError::Invalid { key, problem, .. }) => {
                assert_eq!(key, "surface.strokes", "{problem}");
                assert!(problem.contains("1000001 points"), "{problem}");
            }
            other => panic!("{other:?}"),
        }
        // Narrow drops visit the cells near them only: 10,000 on the largest grid are fine.
        let s = parse(&drops(10_000, 0.02)).unwrap();
        assert!(s.surface().unwrap().setup_cells() < 1e8);
    }

    #[test]
    fn brushes_over_too_many_cells_a_step_are_refused() {
        let big = "[surface]\ncols = 8192\nrows = 8192\n";
        assert_refused(&[
            (
                &format!("{big}[[surface.strokes]]\npoints = [[0.5, 0.5]]\nradius = 100\n"),
                "surface.strokes[0].radius",
            ),
            (&format!("{big}[rain]\nradius = 100\n"), "rain.radius"),
            // 3001 drops a step, each splashing 41² cells.
            (
                "[surface]\n[rain]\nrate = 300000\nradius = 0.1\n",
                "rain.rate",
            ),
        ]);
        // On the default grid any brush is clipped to its 65,536 cells, and passes.
        parse("[surface]\n[[surface.strokes]]\npoints = [[0.5, 0.5]]\nradius = 1e300\n").unwrap();
        let e = parse(&format!("{big}[rain]\nradius = 100\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("more than 4194304") && e.contains("at most 5.115 m"),
            "{e}"
        );
    }

    #[test]
    fn rain_that_never_lands_or_flies_off_is_refused() {
        assert_refused(&[
            ("[surface]\n[rain]\ngravity = -9.81\n", "rain.gravity"),
            (
                "[surface]\n[rain]\ngravity = 0\nvelocity = [0, 1, 0]\n",
                "rain.gravity",
            ),
            (
                "[surface]\n[rain]\nvelocity = [0, 1e6, 0]\n",
                "rain.velocity",
            ),
            ("[surface]\n[rain]\nheight = 1e300\n", "rain.height"),
            ("[surface]\n[rain]\narea = [-1e300, 0, 1, 1]\n", "rain.area"),
            (
                "[surface]\n[rain]\nrate = 10000000\nvelocity = [0, 20, 0]\n",
                "rain.rate",
            ),
        ]);
        // No rain at all may have any gravity; falling at a constant speed lands.
        parse("[surface]\n[rain]\nrate = 0\ngravity = -1\n").unwrap();
        parse("[surface]\n[rain]\ngravity = 0\nvelocity = [0, -2, 0]\n").unwrap();
    }

    #[test]
    fn a_bump_reaches_as_far_as_it_changes_an_f32() {
        let (a, w) = (0.05, 0.04);
        let r = bump_reach(a, w);
        let at = |x: f64| (a * (-x * x / (2.0 * w * w)).exp()) as f32;
        assert_eq!(at(r), 0.0);
        assert!(at(0.8 * r) > 0.0, "not far beyond: {r}");
        assert_eq!(bump_reach(0.0, w), 0.0);
    }

    #[test]
    fn unstable_courant_number_is_refused_with_the_largest_stable_dt() {
        // c·dt/h = 0.5·0.0142/0.01 = 0.71 > 1/√2.
        let e = parse("[surface]\ncell_size = 0.01\nwave_speed = 0.5\ndt = 0.0142\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("surface.dt") && e.contains("0.7100"), "{e}");
        assert!(e.contains("dt ≤ 0.014142"), "{e}");
        // Just under the limit is accepted.
        parse("[surface]\ncell_size = 0.01\nwave_speed = 0.5\ndt = 0.01414\n").unwrap();
    }

    #[test]
    fn auto_substeps_split_an_unstable_step() {
        let s = parse(
            "[surface]\ncell_size = 0.01\nwave_speed = 2.0\ndt = 0.01\nauto_substeps = true\n",
        )
        .unwrap();
        let surf = s.surface().unwrap();
        assert_eq!(surf.substeps(), 4, "r = 2 needs 4 substeps to reach 0.5");
        let e = parse(
            "[surface]\ncell_size = 0.01\nwave_speed = 20.0\ndt = 0.01\nauto_substeps = true\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("surface.max_substeps"), "{e}");
    }

    #[test]
    fn surface_tables_are_checked() {
        assert_refused(&[
            (
                "[surface]\ndamping = 0.1\ndamping_per_step = 0.99\n",
                "surface.damping_per_step",
            ),
            (
                "[surface]\ndamping_per_step = 1.5\n",
                "surface.damping_per_step",
            ),
            ("[surface]\ncols = 1\n", "surface.cols"),
            (
                "[surface]\n[surface.initial]\nshape = \"bump\"\namplitude = 0.1\nwidth = 0\n",
                "surface.initial.width",
            ),
            (
                "[surface]\n[surface.initial]\nshape = \"standing\"\namplitude = 0.1\nm = 300\nn = 1\n",
                "surface.initial.m",
            ),
            (
                "[surface]\n[surface.initial]\nshape = \"plane\"\namplitude = 0.1\nwavelength = 0.001\n",
                "surface.initial.wavelength",
            ),
            (
                "[surface]\n[[surface.strokes]]\npoints = []\n",
                "surface.strokes[0].points",
            ),
            (
                "[surface]\n[[surface.strokes]]\npoints = [[0.5, 0.5]]\nduration = 0\n",
                "surface.strokes[0].duration",
            ),
            ("[surface]\n[rain]\narea = [1, 1, 0, 2]\n", "rain.area"),
            (
                "[surface]\n[[surface.strokes]]\npoints = [[0.5, 0.5], [1.5, 0.5]]\n",
                "surface.strokes[0].points[1]",
            ),
            (
                "[surface]\n[[surface.strokes]]\npoints = [[0.5, nan]]\n",
                "surface.strokes[0].points[0]",
            ),
        ]);
        let e = parse("[surface]\n[surface.initial]\nshape = \"wobbly\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("wobbly") && e.contains("bump"), "{e}");
        let e = parse("[surface]\n[surface.initial]\nshape = \"flat\"\namplitude = 1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("amplitude"), "{e}");
    }
}
