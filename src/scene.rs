//! Scene files: typed, validated configuration.
//!
//! A scene is a TOML document with one table per concern (`[output]`, `[camera]`) and one per
//! simulation (`[fountain]`, …). Unknown keys are refused by serde, and `Scene::validate` checks
//! every value, so nothing downstream has to re-check a size or guard against a NaN. Every key,
//! its unit and its default is documented in `scenes/README.md`; the `Default` impls here are the
//! single source of those defaults.

use std::path::Path;

use serde::{Deserialize, Serialize};

/// The scenes shipped inside the binary, so `splash render fountain` works from any folder.
pub const BUILTIN: &[(&str, &str, &str)] = &[
    (
        "fountain",
        "two-layer particle fountain (thesis ch. 4)",
        include_str!("../scenes/fountain.toml"),
    ),
    (
        "waves-drop",
        "height-field water: a Gaussian bump spreading into rings (thesis ch. 5)",
        include_str!("../scenes/waves-drop.toml"),
    ),
    (
        "waves-standing",
        "height-field water: a standing cos·cos mode",
        include_str!("../scenes/waves-standing.toml"),
    ),
    (
        "waves-strokes",
        "height-field water: calm water stirred by scripted mouse strokes",
        include_str!("../scenes/waves-strokes.toml"),
    ),
    (
        "waves-rain",
        "height-field water: rain drops (fountain particles) falling on calm water",
        include_str!("../scenes/waves-rain.toml"),
    ),
    (
        "sph-falling-square",
        "2D SPH: a square block of fluid falling in a closed box (thesis ch. 6)",
        include_str!("../scenes/sph-falling-square.toml"),
    ),
    (
        "sph-dam-break",
        "2D SPH: a square water column collapsing along a tank (Martin & Moyce)",
        include_str!("../scenes/sph-dam-break.toml"),
    ),
    (
        "sph-emitter",
        "2D SPH: an empty box filled by an emitter (thesis ch. 6)",
        include_str!("../scenes/sph-emitter.toml"),
    ),
];

/// Largest frame edge we accept: far above any video format, well below what would make a
/// single frame buffer absurd (16384² RGBA = 1 GiB).
pub const MAX_EDGE: u32 = 16384;

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("{origin}: `{key}` {problem}")]
    Invalid {
        origin: String,
        key: String,
        problem: String,
    },
    #[error("cannot read scene file {path}: {cause}")]
    Io { path: String, cause: std::io::Error },
    #[error(
        "unknown scene `{0}`: not a built-in scene (run `splash scenes` to list them) and no such .toml file"
    )]
    Unknown(String),
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Human-readable name; defaults to the file stem or built-in name.
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub output: Output,
    #[serde(default)]
    pub camera: Camera,
    pub fountain: Option<Fountain>,
    pub surface: Option<Surface>,
    /// Rain drops falling onto the `[surface]`.
    pub rain: Option<Rain>,
    /// 2D smoothed-particle hydrodynamics in the x–y plane.
    pub sph: Option<Sph>,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Output {
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Number of frames to write.
    pub frames: u32,
    /// Playback rate in frames per second (metadata for video tools; it does not change physics).
    pub fps: f64,
    /// Physics steps between two output frames.
    pub steps_per_frame: u32,
    /// MSAA samples per pixel (1 = no multisampling); clamped to what the driver offers.
    pub samples: u32,
    /// Background colour, RGB in 0..1 (sRGB values as written to the PNG).
    pub background: [f32; 3],
}

impl Default for Output {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            frames: 300,
            fps: 50.0,
            steps_per_frame: 2,
            samples: 4,
            background: [0.02, 0.03, 0.06],
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Camera {
    /// Eye position, metres.
    pub eye: [f32; 3],
    /// Point the camera looks at, metres.
    pub look_at: [f32; 3],
    /// Up direction (need not be unit length; must not be parallel to the view direction).
    pub up: [f32; 3],
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    /// Near clipping plane distance, metres.
    pub near: f32,
    /// Far clipping plane distance, metres.
    pub far: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            eye: [0.0, 1.0, 4.0],
            look_at: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 45.0,
            near: 0.1,
            far: 100.0,
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Fountain {
    /// Seed of the random generator (azimuths, speed and angle variances).
    pub seed: u64,
    /// Physics time step, seconds.
    pub dt: f64,
    /// Gravitational acceleration along −y, m/s².
    pub gravity: f64,
    /// A batch of particles is born every this many steps.
    pub batch_every: u32,
    /// Particles per batch, split between the layers in proportion to their `share`.
    pub batch_size: u32,
    /// Particles die when their height drops below this, metres (the basin's water level).
    pub floor: f64,
    /// Point sprite diameter, metres (it shrinks with distance like any object).
    pub point_size: f32,
    /// Particle colour, RGBA in 0..1 (alpha is the opacity of the disc's centre).
    pub colour: [f32; 4],
    /// The fountain's layers (the thesis: a lower, wider one and an upper, higher one).
    pub layers: Vec<Layer>,
}

impl Default for Fountain {
    fn default() -> Self {
        Self {
            seed: 1,
            dt: 0.01,
            gravity: 9.81,
            batch_every: 4,
            batch_size: 80,
            floor: 0.0,
            point_size: 0.035,
            colour: [0.25, 0.5, 1.0, 0.7],
            layers: vec![
                Layer {
                    share: 2,
                    speed: 4.2,
                    speed_variance: 0.15,
                    elevation_deg: 58.0,
                    elevation_variance_deg: 2.0,
                },
                Layer {
                    share: 1,
                    speed: 5.6,
                    speed_variance: 0.15,
                    elevation_deg: 82.0,
                    elevation_variance_deg: 2.0,
                },
            ],
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Layer {
    /// Relative share of each batch (integer weight; 2 and 1 give the thesis's 2/3 : 1/3).
    pub share: u32,
    /// Mean launch speed, m/s.
    pub speed: f64,
    /// Launch speed varies uniformly in `speed ± speed_variance`, m/s.
    pub speed_variance: f64,
    /// Mean launch angle above the horizontal, degrees (90 = straight up).
    pub elevation_deg: f64,
    /// Launch angle varies uniformly in `elevation_deg ± elevation_variance_deg`, degrees.
    pub elevation_variance_deg: f64,
}

impl Default for Layer {
    fn default() -> Self {
        Self {
            share: 1,
            speed: 5.0,
            speed_variance: 0.1,
            elevation_deg: 75.0,
            elevation_variance_deg: 2.0,
        }
    }
}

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
    /// Water colour (RGB 0..1) seen looking straight down.
    pub colour: [f32; 3],
    /// Sky colour (RGB 0..1) reflected at grazing angles.
    pub sky_colour: [f32; 3],
    /// Direction towards the light (need not be unit length).
    pub light_dir: [f32; 3],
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
            sky_colour: [0.65, 0.78, 0.92],
            light_dir: [0.0, 0.5, -1.0],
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

    /// Size of the grid in x and z, metres.
    pub fn extent(&self) -> [f64; 2] {
        [
            self.cols as f64 * self.cell_size,
            self.rows as f64 * self.cell_size,
        ]
    }
}

/// The initial surface, chosen by `shape` (the thesis chose them with keys 1..n).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(tag = "shape", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Initial {
    /// Calm water. (A struct variant, so serde refuses keys given with it.)
    Flat {},
    /// One Gaussian bump `amplitude·exp(−r²/(2·width²))`.
    Bump {
        /// Height of the bump, m.
        amplitude: f64,
        /// Centre [x, z], m.
        #[serde(default)]
        centre: [f64; 2],
        /// Standard deviation, m.
        width: f64,
    },
    /// `count` Gaussian bumps at random places.
    Drops {
        count: u32,
        /// Height of each, m.
        amplitude: f64,
        /// Standard deviation, m.
        width: f64,
        #[serde(default = "default_seed")]
        seed: u64,
    },
    /// The standing eigenmode `amplitude·cos(π m (j+½)/cols)·cos(π n (i+½)/rows)`.
    Standing { amplitude: f64, m: u32, n: u32 },
    /// A travelling plane wave `amplitude·cos(k·x)` moving along `direction_deg`.
    Plane {
        amplitude: f64,
        /// Wavelength, m (at least two cells).
        wavelength: f64,
        /// Direction of travel in the x–z plane, degrees from +x towards +z.
        #[serde(default)]
        direction_deg: f64,
    },
}

impl Default for Initial {
    fn default() -> Self {
        Initial::Flat {}
    }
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

/// How the SPH fluid meets the box walls.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum WallRule {
    /// Layers of boundary particles behind each wall that take part in density and pressure
    /// (Akinci et al. 2012, with Adami et al. 2012 pressures): no sticking, leaking or piling up.
    Particles,
    /// The thesis's first rule: mirror the wall-normal velocity (elastic).
    Reflect,
    /// The thesis's second rule: stop a particle that reaches a wall.
    NoSlip,
    /// The thesis's third rule: zero only the wall-normal velocity.
    Slip,
}

/// The equation of state.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum StateEquation {
    /// The thesis's `p = k·(ρ − ρ0)`, with k = c0² (c0 the speed of sound).
    Linear,
    /// Tait: `p = B·((ρ/ρ0)^γ − 1)`, `B = c0²·ρ0/γ`.
    Tait,
}

/// The kernels for density and pressure gradient (viscosity always uses Müller's Laplacian).
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum KernelSet {
    /// Wendland quintic C2 for both: smooth at the origin, the most accurate pressure
    /// gradients on disordered particles (hydrostatic pressure within 5 %).
    Wendland,
    /// Müller's spiky kernel for both (consistent, but its cusp biases pressure gradients).
    Spiky,
    /// The thesis's pair: poly6 density, spiky gradient (inconsistent; jitters at rest).
    Muller,
}

/// How the SPH pressure is found.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum SolverKind {
    /// Weakly compressible SPH: pressure from an equation of state, substeps limited by the
    /// speed of sound (Becker & Teschner 2007).
    Wcsph,
    /// Divergence-free SPH (Bender & Koschier 2015/2017): two Jacobi solves per step keep the
    /// density at rest and the velocity divergence-free; the step is limited by the flow speed.
    Dfsph,
}

/// What the particle colour shows.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ColourBy {
    Speed,
    Density,
    Pressure,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Sph {
    /// Seed (the emitter's jitter).
    pub seed: u64,
    /// The closed box [x_min, y_min, x_max, y_max], m.
    pub domain: [f64; 4],
    /// Fluid blocks [x_min, y_min, x_max, y_max] filled with particles at `spacing`, m.
    pub blocks: Vec<[f64; 4]>,
    /// Particle spacing, m.
    pub spacing: f64,
    /// Kernel support radius h in spacings.
    pub support: f64,
    /// Rest density ρ0, kg/m³.
    pub rest_density: f64,
    /// The pressure solver.
    pub solver: SolverKind,
    /// DFSPH: the density solve iterates until the mean density error is under this fraction
    /// of ρ0 (0.0005 = 0.05 %).
    pub density_tolerance: f64,
    /// DFSPH: the divergence solve iterates until the mean density change over one step is
    /// under this fraction of ρ0.
    pub divergence_tolerance: f64,
    /// DFSPH: fewest iterations of the density solve per step.
    pub min_iterations: u32,
    /// DFSPH: most iterations of each solve per step (the step goes on with the error reached).
    pub max_iterations: u32,
    pub state: StateEquation,
    pub kernel: KernelSet,
    /// Speed of sound c0, m/s; 0 = 10 × the largest expected speed (√(2·g·H) of the highest
    /// fluid, or the emitter's speed).
    pub sound_speed: f64,
    /// Tait exponent γ.
    pub gamma: f64,
    /// Physical kinematic viscosity ν, m²/s (water: 1.0e-6).
    pub viscosity: f64,
    /// Monaghan's artificial viscosity α: approaching pairs get ν_art = α·h·c0/8 on top of ν,
    /// which vanishes as the spacing (and h) goes to zero.
    pub artificial_viscosity: f64,
    /// Wall friction α_wall: the fluid sliding along a wall feels the viscosity
    /// ν_wall = α_wall·h·c0/8 against it, a drag whose stress does not depend on the spacing.
    pub wall_friction: f64,
    /// Gravitational acceleration along −y, m/s².
    pub gravity: f64,
    /// Seconds over which gravity eases in from zero (0 = at once). A resting column released
    /// at full gravity rings with an acoustic mode; easing in does not excite it (PySPH's
    /// hydrostatic tank does the same).
    pub gravity_ramp: f64,
    pub walls: WallRule,
    /// Time advanced per step, s (a frame is `output.steps_per_frame` steps); each step is made
    /// of CFL-limited substeps.
    pub dt: f64,
    /// CFL number λ in `dt ≤ λ·h/(c0 + v_max)`.
    pub cfl: f64,
    /// A fixed substep instead of the adaptive one, s (checked against the same limits).
    pub fixed_dt: Option<f64>,
    /// Most substeps one step may take before the run stops as stuck.
    pub max_substeps: u32,
    /// An emitter adding particles over time.
    pub emitter: Option<Emitter>,
    pub colour_by: ColourBy,
    /// Values mapped to the ends of the colour map; default per quantity (speed 0..√(2gH),
    /// density ρ0·(1 ± 2 %), pressure 0..ρ0·g·H).
    pub colour_range: Option<[f64; 2]>,
    /// Sprite diameter, m; default 1.5 × spacing.
    pub point_size: Option<f32>,
}

impl Default for Sph {
    fn default() -> Self {
        Self {
            seed: 1,
            domain: [0.0, 0.0, 1.0, 1.0],
            blocks: Vec::new(),
            spacing: 0.02,
            support: 3.0,
            rest_density: 1000.0,
            solver: SolverKind::Wcsph,
            density_tolerance: 0.0005,
            divergence_tolerance: 0.001,
            min_iterations: 2,
            max_iterations: 100,
            state: StateEquation::Tait,
            kernel: KernelSet::Wendland,
            sound_speed: 0.0,
            gamma: 7.0,
            viscosity: 1.0e-6,
            artificial_viscosity: 0.1,
            wall_friction: 0.005,
            gravity: 9.81,
            gravity_ramp: 0.0,
            walls: WallRule::Particles,
            dt: 0.01,
            cfl: 0.4,
            fixed_dt: None,
            max_substeps: 10_000,
            emitter: None,
            colour_by: ColourBy::Speed,
            colour_range: None,
            point_size: None,
        }
    }
}

impl Sph {
    /// Height of the highest fluid above the floor (blocks' tops, or the emitter), m.
    pub fn fluid_height(&self) -> f64 {
        let floor = self.domain[1];
        let blocks = self.blocks.iter().map(|b| b[3] - floor).fold(0.0, f64::max);
        let emitter = self.emitter.as_ref().map_or(0.0, |e| e.position[1] - floor);
        blocks.max(emitter).max(self.spacing)
    }

    /// The largest speed expected: free fall from the highest fluid, or the emitter's speed.
    pub fn expected_max_speed(&self) -> f64 {
        let fall = (2.0 * self.gravity.abs() * self.fluid_height()).sqrt();
        let emit = self.emitter.as_ref().map_or(0.0, |e| e.speed + fall);
        fall.max(emit)
    }

    /// The speed of sound in use, m/s.
    pub fn sound_speed(&self) -> f64 {
        if self.sound_speed > 0.0 {
            self.sound_speed
        } else {
            (10.0 * self.expected_max_speed()).max(1e-3)
        }
    }

    /// The largest kinematic viscosity any pair sees: ν + ν_art, or the wall friction, m²/s.
    pub fn max_viscosity(&self) -> f64 {
        let h = self.support * self.spacing;
        let scale = h * self.sound_speed() / 8.0;
        (self.viscosity + self.artificial_viscosity * scale).max(self.wall_friction * scale)
    }

    /// The substep limit at the expected maximum speed: CFL (WCSPH: `cfl·h/(c0 + v)`; DFSPH:
    /// `cfl·spacing/v`), viscous and force terms, s.
    pub fn dt_limit(&self) -> f64 {
        let h = self.support * self.spacing;
        let cfl = match self.solver {
            SolverKind::Wcsph => self.cfl * h / (self.sound_speed() + self.expected_max_speed()),
            SolverKind::Dfsph => self.cfl * self.spacing / self.expected_max_speed().max(1e-9),
        };
        let nu = self.max_viscosity();
        let viscous = if nu > 0.0 {
            0.125 * h * h / nu
        } else {
            f64::INFINITY
        };
        let force = if self.gravity != 0.0 {
            0.25 * (h / self.gravity.abs()).sqrt()
        } else {
            f64::INFINITY
        };
        cfl.min(viscous).min(force)
    }
}

/// Particles emitted one at a time from a nozzle.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Emitter {
    /// Nozzle position [x, y], m.
    pub position: [f64; 2],
    /// Direction, degrees from +x towards +y.
    pub direction_deg: f64,
    /// Exit speed, m/s.
    pub speed: f64,
    /// Particles per second.
    pub rate: f64,
    /// Stop emitting at this many particles in the scene.
    pub max_particles: u32,
    /// Start time, s.
    pub start: f64,
}

impl Default for Emitter {
    fn default() -> Self {
        Self {
            position: [0.1, 0.8],
            direction_deg: -30.0,
            speed: 1.5,
            rate: 100.0,
            max_particles: 1000,
            start: 0.0,
        }
    }
}

impl Scene {
    /// Parse and validate a scene document. `origin` names it in errors (a path or `built-in x`).
    pub fn from_toml(text: &str, origin: &str, default_name: &str) -> Result<Scene, SceneError> {
        let mut scene: Scene = toml::from_str(text).map_err(|e| SceneError::Parse {
            origin: origin.to_string(),
            message: e.to_string().trim_end().replace('\n', "\n  "),
        })?;
        if scene.name.is_empty() {
            scene.name = default_name.to_string();
        }
        scene.validate(origin)?;
        Ok(scene)
    }

    /// A built-in scene by name, or a `.toml` file by path.
    pub fn load(spec: &str) -> Result<Scene, SceneError> {
        Scene::load_with(spec, &[])
    }

    /// `load`, with `key.path=value` overrides (`--set`) applied to the document before it is
    /// read, so they pass the same checks as the file. A value is TOML (`0.01`, `[0, 2, 5]`,
    /// `true`, `"text"`); a bare word is taken as a string (`sph.state=linear`). Tables that do
    /// not exist are created (`--set rain.rate=50` adds rain).
    pub fn load_with(spec: &str, overrides: &[String]) -> Result<Scene, SceneError> {
        let (text, origin, stem) = Scene::source(spec)?;
        if overrides.is_empty() {
            return Scene::from_toml(&text, &origin, &stem);
        }
        let parse_err = |origin: &str, message: String| SceneError::Parse {
            origin: origin.to_string(),
            message,
        };
        let mut doc: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| parse_err(&origin, e.to_string().trim_end().into()))?;
        for o in overrides {
            crate::overrides::apply(&mut doc, o)
                .map_err(|problem| parse_err(&format!("--set {o}"), problem))?;
        }
        let origin = format!("{origin} with --set {}", overrides.join(" --set "));
        let mut scene = Scene::deserialize(toml::Value::Table(doc))
            .map_err(|e| parse_err(&origin, e.to_string().trim_end().replace('\n', " ")))?;
        if scene.name.is_empty() {
            scene.name = stem;
        }
        scene.validate(&origin)?;
        Ok(scene)
    }

    /// The text of a built-in scene or a file, how errors name it, and its default name.
    fn source(spec: &str) -> Result<(String, String, String), SceneError> {
        if let Some((name, _, text)) = BUILTIN.iter().find(|(n, _, _)| *n == spec) {
            return Ok((
                text.to_string(),
                format!("built-in scene `{name}`"),
                name.to_string(),
            ));
        }
        let path = Path::new(spec);
        if !path.exists() {
            return Err(SceneError::Unknown(spec.to_string()));
        }
        let text = std::fs::read_to_string(path).map_err(|cause| SceneError::Io {
            path: spec.to_string(),
            cause,
        })?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".into());
        Ok((text, spec.to_string(), stem))
    }

    /// Check every value; the error names the key and what would be accepted.
    pub fn validate(&self, origin: &str) -> Result<(), SceneError> {
        let mut v = Validator {
            origin,
            error: None,
        };
        let o = &self.output;
        v.range_u32("output.width", o.width, 1, MAX_EDGE);
        v.range_u32("output.height", o.height, 1, MAX_EDGE);
        v.range_u32("output.frames", o.frames, 1, 10_000_000);
        v.positive("output.fps", o.fps);
        v.range_u32("output.steps_per_frame", o.steps_per_frame, 1, 1_000_000);
        v.range_u32("output.samples", o.samples, 1, 64);
        for (i, c) in o.background.iter().enumerate() {
            v.unit(&format!("output.background[{i}]"), *c as f64);
        }

        let c = &self.camera;
        for (name, p) in [("eye", c.eye), ("look_at", c.look_at), ("up", c.up)] {
            for (i, x) in p.iter().enumerate() {
                v.finite(&format!("camera.{name}[{i}]"), *x as f64);
            }
        }
        let eye = glam::Vec3::from(c.eye);
        let dir = glam::Vec3::from(c.look_at) - eye;
        if dir.length() < 1e-6 {
            v.fail("camera.look_at", "must differ from camera.eye");
        } else if dir.normalize().cross(glam::Vec3::from(c.up)).length() < 1e-4 {
            v.fail(
                "camera.up",
                "must not be zero or parallel to the view direction (look_at − eye)",
            );
        }
        if !(c.fov_y_deg > 0.5 && c.fov_y_deg < 179.0) {
            v.fail(
                "camera.fov_y_deg",
                &format!("must be in (0.5, 179) degrees (got {})", c.fov_y_deg),
            );
        }
        v.positive("camera.near", c.near as f64);
        if c.far.is_nan() || c.far <= c.near {
            v.fail(
                "camera.far",
                &format!("must be greater than camera.near (got {})", c.far),
            );
        }

        match (&self.fountain, &self.surface, &self.sph) {
            (Some(f), None, None) => validate_fountain(&mut v, f),
            (None, Some(s), None) => validate_surface(&mut v, s),
            (None, None, Some(s)) => validate_sph(&mut v, s),
            (None, None, None) => v.fail(
                "fountain",
                "is missing: a scene needs one simulation table ([fountain], [surface] or [sph])",
            ),
            (_, _, _) => v.fail(
                if self.sph.is_some() { "sph" } else { "surface" },
                "cannot be combined with another simulation table: a scene runs one simulation",
            ),
        }
        if let Some(r) = &self.rain {
            match &self.surface {
                Some(s) => validate_rain(&mut v, r, s),
                None => v.fail("rain", "needs a [surface] to fall on"),
            }
        }
        v.error.map_or(Ok(()), Err)
    }

    /// Give every random generator of the scene this seed (`--seed`).
    pub fn set_seed(&mut self, seed: u64) {
        if let Some(f) = &mut self.fountain {
            f.seed = seed;
        }
        if let Some(r) = &mut self.rain {
            r.seed = seed;
        }
        if let Some(s) = &mut self.sph {
            s.seed = seed;
        }
        if let Some(Initial::Drops { seed: s, .. }) = self.surface.as_mut().map(|s| &mut s.initial)
        {
            *s = seed;
        }
    }

    /// Non-fatal advice: settings that work but sit close to a limit.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if let Some(s) = self
            .sph
            .as_ref()
            .filter(|s| s.sound_speed > 0.0 && s.solver == SolverKind::Wcsph)
        {
            let v = s.expected_max_speed();
            if s.sound_speed < 10.0 * v {
                w.push(format!(
                    "sph.sound_speed = {} m/s is under 10× the expected top speed {v:.2} m/s: expect density errors of several per cent (0 picks 10×)",
                    s.sound_speed
                ));
            }
        }
        w
    }
}

/// Most particles a scene may hold.
pub const MAX_PARTICLES: u64 = 5_000_000;

fn validate_sph(v: &mut Validator, s: &Sph) {
    let d = s.domain;
    for (i, x) in d.iter().enumerate() {
        v.finite(&format!("sph.domain[{i}]"), *x);
    }
    if !(d[2] > d[0] && d[3] > d[1]) {
        v.fail(
            "sph.domain",
            "must be [x_min, y_min, x_max, y_max] with max > min",
        );
    }
    v.positive("sph.spacing", s.spacing);
    if !(s.support >= 1.0 && s.support <= 6.0) {
        v.fail(
            "sph.support",
            &format!("must be in 1..=6 spacings (got {}); 2 is usual", s.support),
        );
    }
    // Measured (`splash bench stability`, particle mass × support): DFSPH at 1.07 spacings
    // blew up on the falling square (a particle then has four neighbours at the edge of its
    // kernel, and the solves have nothing to push with); 1.9 and above ran.
    if s.solver == SolverKind::Dfsph && s.support < 1.5 {
        v.fail(
            "sph.support",
            &format!(
                "is {} spacings, too few neighbours for sph.solver = \"dfsph\" (at least 1.5; 3 is the default)",
                s.support
            ),
        );
    }
    v.positive("sph.rest_density", s.rest_density);
    v.non_negative("sph.sound_speed", s.sound_speed);
    if !(s.gamma >= 1.0 && s.gamma <= 10.0) {
        v.fail("sph.gamma", &format!("must be in 1..=10 (got {})", s.gamma));
    }
    v.non_negative("sph.viscosity", s.viscosity);
    v.non_negative("sph.artificial_viscosity", s.artificial_viscosity);
    if s.artificial_viscosity > 1.0 {
        v.fail(
            "sph.artificial_viscosity",
            &format!(
                "must be in 0..=1 (got {}); 0.01 to 0.1 is usual",
                s.artificial_viscosity
            ),
        );
    }
    v.non_negative("sph.wall_friction", s.wall_friction);
    if s.wall_friction > 1.0 {
        v.fail(
            "sph.wall_friction",
            &format!("must be in 0..=1 (got {})", s.wall_friction),
        );
    }
    for (key, tol) in [
        ("sph.density_tolerance", s.density_tolerance),
        ("sph.divergence_tolerance", s.divergence_tolerance),
    ] {
        if !(tol > 0.0 && tol <= 0.1) {
            v.fail(
                key,
                &format!("must be a fraction of the rest density in (0, 0.1] (got {tol}); 0.0005 = 0.05 % is usual"),
            );
        }
    }
    v.range_u32("sph.max_iterations", s.max_iterations, 1, 10_000);
    if s.min_iterations > s.max_iterations {
        v.fail(
            "sph.min_iterations",
            &format!(
                "is {}, more than sph.max_iterations = {}; lower it or raise sph.max_iterations",
                s.min_iterations, s.max_iterations
            ),
        );
    }
    v.finite("sph.gravity", s.gravity);
    v.non_negative("sph.gravity_ramp", s.gravity_ramp);
    v.positive("sph.dt", s.dt);
    if !(s.cfl > 0.0 && s.cfl <= 1.0) {
        v.fail(
            "sph.cfl",
            &format!("must be in (0, 1] (got {}); 0.4 is usual", s.cfl),
        );
    }
    v.range_u32("sph.max_substeps", s.max_substeps, 1, 10_000_000);
    if let Some(r) = s.colour_range {
        v.finite("sph.colour_range[0]", r[0]);
        v.finite("sph.colour_range[1]", r[1]);
        if r[1] <= r[0] {
            v.fail("sph.colour_range", "must be [low, high] with high > low");
        }
    }
    if let Some(p) = s.point_size {
        v.positive("sph.point_size", p as f64);
    }
    if s.blocks.is_empty() && s.emitter.is_none() {
        v.fail(
            "sph.blocks",
            "is empty and there is no [sph.emitter]: the scene has no fluid",
        );
    }
    if v.error.is_some() {
        return;
    }
    let mut count = 0u64;
    for (i, b) in s.blocks.iter().enumerate() {
        for (c, x) in b.iter().enumerate() {
            v.finite(&format!("sph.blocks[{i}][{c}]"), *x);
        }
        if !(b[2] > b[0] && b[3] > b[1]) {
            v.fail(
                &format!("sph.blocks[{i}]"),
                "must be [x_min, y_min, x_max, y_max] with max > min",
            );
        }
        if b[0] < d[0] || b[1] < d[1] || b[2] > d[2] || b[3] > d[3] {
            v.fail(&format!("sph.blocks[{i}]"), "must lie inside sph.domain");
        }
        let nx = ((b[2] - b[0]) / s.spacing).round().max(0.0);
        let ny = ((b[3] - b[1]) / s.spacing).round().max(0.0);
        count += (nx * ny) as u64;
    }
    if let Some(e) = &s.emitter {
        v.finite("sph.emitter.position[0]", e.position[0]);
        v.finite("sph.emitter.position[1]", e.position[1]);
        let p = e.position;
        if !(p[0] > d[0] && p[0] < d[2] && p[1] > d[1] && p[1] < d[3]) {
            v.fail("sph.emitter.position", "must lie inside sph.domain");
        }
        v.finite("sph.emitter.direction_deg", e.direction_deg);
        v.positive("sph.emitter.speed", e.speed);
        v.positive("sph.emitter.rate", e.rate);
        v.non_negative("sph.emitter.start", e.start);
        // Particles born closer than about a spacing apart overlap and explode.
        let max_rate = e.speed / (0.8 * s.spacing);
        if e.rate > max_rate {
            v.fail(
                "sph.emitter.rate",
                &format!(
                    "is {} particles/s, but at speed {} m/s particles would be born closer than 0.8 spacings apart; use rate ≤ {max_rate:.1} or a higher speed",
                    e.rate, e.speed
                ),
            );
        }
        count += e.max_particles as u64;
    }
    if count > MAX_PARTICLES {
        v.fail(
            "sph.spacing",
            &format!("gives {count} particles, more than {MAX_PARTICLES}; use a larger spacing"),
        );
    }
    if count == 0 {
        v.fail(
            "sph.blocks",
            "hold no particle at this spacing: make them larger or the spacing smaller",
        );
    }
    // Measured (`splash bench stability`, SPH stiffness × time step): on the falling square a
    // fixed step 1.8× the limit blew up, and so did every speed of sound under the top speed.
    let top = s.expected_max_speed();
    if s.solver == SolverKind::Wcsph && s.sound_speed > 0.0 && s.sound_speed < 2.0 * top {
        v.fail(
            "sph.sound_speed",
            &format!(
                "is {} m/s, under twice the expected top speed {top:.2} m/s (√(2·g·H) of the fluid's height): the fluid would be supersonic and blow up; use at least {:.1} m/s, 10× for density errors under 1 %, or 0 for 10× automatically",
                s.sound_speed,
                2.0 * top
            ),
        );
    }
    if let Some(fixed) = s.fixed_dt {
        v.positive("sph.fixed_dt", fixed);
        let limit = s.dt_limit();
        if fixed > limit {
            v.fail(
                "sph.fixed_dt",
                &format!(
                    "is {fixed} s, above the stability limit {limit:.3e} s ({} CFL {} with c0 = {:.2} m/s, h = {} m and top speed {top:.2} m/s, viscous and force limits); lower it, or remove it to let the step adapt",
                    match s.solver {
                        SolverKind::Wcsph => "WCSPH",
                        SolverKind::Dfsph => "DFSPH",
                    },
                    s.cfl,
                    s.sound_speed(),
                    s.support * s.spacing
                ),
            );
        }
    }
}

/// Largest stable Courant number `c·dt/h` of the 2D leapfrog wave update.
pub const COURANT_LIMIT: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The Courant number auto-substepping aims for (the course notes' r = 0.5).
pub const COURANT_TARGET: f64 = 0.5;

fn validate_surface(v: &mut Validator, s: &Surface) {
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
    if v.error.is_none() {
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
    validate_initial(v, &s.initial, s);
    for (i, st) in s.strokes.iter().enumerate() {
        let k = |x: &str| format!("surface.strokes[{i}].{x}");
        if st.points.is_empty() {
            v.fail(&k("points"), "must list at least one [x, y] screen point");
        }
        for (j, p) in st.points.iter().enumerate() {
            for (c, x) in p.iter().enumerate() {
                v.finite(&format!("surface.strokes[{i}].points[{j}][{c}]"), *x);
            }
        }
        v.non_negative(&k("start"), st.start);
        v.positive(&k("duration"), st.duration);
        v.finite(&k("strength"), st.strength);
        v.positive(&k("radius"), st.radius);
    }
    for (i, c) in s.colour.iter().chain(&s.sky_colour).enumerate() {
        let key = if i < 3 {
            "surface.colour"
        } else {
            "surface.sky_colour"
        };
        v.unit(&format!("{key}[{}]", i % 3), *c as f64);
    }
    for (i, x) in s.light_dir.iter().enumerate() {
        v.finite(&format!("surface.light_dir[{i}]"), *x as f64);
    }
    if glam::Vec3::from(s.light_dir).length() < 1e-6 {
        v.fail("surface.light_dir", "must not be the zero vector");
    }
    v.positive("surface.shininess", s.shininess as f64);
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

fn validate_rain(v: &mut Validator, r: &Rain, s: &Surface) {
    v.non_negative("rain.rate", r.rate);
    if r.rate * s.dt > 100_000.0 {
        v.fail(
            "rain.rate",
            &format!("gives {} drops per step; at most 100000", r.rate * s.dt),
        );
    }
    if let Some(a) = r.area {
        for (i, x) in a.iter().enumerate() {
            v.finite(&format!("rain.area[{i}]"), *x);
        }
        if !(a[2] > a[0] && a[3] > a[1]) {
            v.fail(
                "rain.area",
                "must be [x_min, z_min, x_max, z_max] with max > min",
            );
        }
    }
    v.finite("rain.height", r.height);
    for (i, x) in r.velocity.iter().enumerate() {
        v.finite(&format!("rain.velocity[{i}]"), *x);
    }
    v.non_negative("rain.speed_variance", r.speed_variance);
    v.finite("rain.gravity", r.gravity);
    v.positive("rain.size", r.size as f64);
    v.non_negative("rain.impact", r.impact);
    v.positive("rain.radius", r.radius);
    for (i, c) in r.colour.iter().enumerate() {
        v.unit(&format!("rain.colour[{i}]"), *c as f64);
    }
}

fn validate_fountain(v: &mut Validator, f: &Fountain) {
    v.positive("fountain.dt", f.dt);
    if f.dt > 1.0 {
        v.fail(
            "fountain.dt",
            &format!("must be at most 1 s (got {})", f.dt),
        );
    }
    v.finite("fountain.gravity", f.gravity);
    v.range_u32("fountain.batch_every", f.batch_every, 1, 1_000_000);
    v.range_u32("fountain.batch_size", f.batch_size, 0, 1_000_000);
    v.finite("fountain.floor", f.floor);
    v.positive("fountain.point_size", f.point_size as f64);
    for (i, c) in f.colour.iter().enumerate() {
        v.unit(&format!("fountain.colour[{i}]"), *c as f64);
    }
    if f.layers.is_empty() {
        v.fail("fountain.layers", "must list at least one layer");
    }
    if f.layers.iter().map(|l| l.share as u64).sum::<u64>() == 0 {
        v.fail("fountain.layers", "need a total share above 0");
    }
    for (i, l) in f.layers.iter().enumerate() {
        let k = |s: &str| format!("fountain.layers[{i}].{s}");
        v.range_u32(&k("share"), l.share, 0, 1_000_000);
        v.positive(&k("speed"), l.speed);
        v.non_negative(&k("speed_variance"), l.speed_variance);
        if l.speed_variance >= l.speed {
            v.fail(
                &k("speed_variance"),
                "must be smaller than speed (a launch speed must stay positive)",
            );
        }
        v.finite(&k("elevation_deg"), l.elevation_deg);
        v.non_negative(&k("elevation_variance_deg"), l.elevation_variance_deg);
        let lo = l.elevation_deg - l.elevation_variance_deg;
        let hi = l.elevation_deg + l.elevation_variance_deg;
        if !(lo > 0.0 && hi <= 90.0) {
            v.fail(
                &k("elevation_deg"),
                &format!(
                    "± elevation_variance_deg must stay within (0, 90] degrees so particles rise (got {lo}..{hi})"
                ),
            );
        }
    }
}

/// Collects the first validation failure with its key.
struct Validator<'a> {
    origin: &'a str,
    error: Option<SceneError>,
}

impl Validator<'_> {
    fn fail(&mut self, key: &str, problem: &str) {
        if self.error.is_none() {
            self.error = Some(SceneError::Invalid {
                origin: self.origin.to_string(),
                key: key.to_string(),
                problem: problem.to_string(),
            });
        }
    }
    fn finite(&mut self, key: &str, x: f64) {
        if !x.is_finite() {
            self.fail(key, &format!("must be a finite number (got {x})"));
        }
    }
    fn positive(&mut self, key: &str, x: f64) {
        if !(x.is_finite() && x > 0.0) {
            self.fail(key, &format!("must be a finite number > 0 (got {x})"));
        }
    }
    fn non_negative(&mut self, key: &str, x: f64) {
        if !(x.is_finite() && x >= 0.0) {
            self.fail(key, &format!("must be a finite number ≥ 0 (got {x})"));
        }
    }
    fn unit(&mut self, key: &str, x: f64) {
        if !(0.0..=1.0).contains(&x) {
            self.fail(key, &format!("must be in 0..1 (got {x})"));
        }
    }
    fn range_u32(&mut self, key: &str, x: u32, lo: u32, hi: u32) {
        if x < lo || x > hi {
            self.fail(key, &format!("must be in {lo}..={hi} (got {x})"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scene, SceneError> {
        Scene::from_toml(text, "test.toml", "test")
    }

    #[test]
    fn builtin_scenes_parse_and_validate() {
        for (name, _, _) in BUILTIN {
            let s = Scene::load(name).unwrap();
            assert_eq!(&s.name, name);
        }
    }

    #[test]
    fn unknown_key_is_refused_with_its_name_and_line() {
        let e = parse("[fountain]\nseed = 3\nsped = 2\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("test.toml"), "{e}");
        assert!(e.contains("sped"), "{e}");
        assert!(e.contains("line 3"), "{e}");
    }

    #[test]
    fn bad_values_name_their_key() {
        let cases = [
            ("[output]\nwidth = 0\n[fountain]\n", "output.width"),
            ("[fountain]\ndt = -0.01\n", "fountain.dt"),
            ("[fountain]\ndt = nan\n", "fountain.dt"),
            (
                "[camera]\neye = [0,0,0]\nlook_at = [0,0,0]\n[fountain]\n",
                "camera.look_at",
            ),
            (
                "[camera]\neye = [0,0,4]\nup = [0,0,-1]\n[fountain]\n",
                "camera.up",
            ),
            (
                "[fountain]\n[[fountain.layers]]\nspeed = 1\nspeed_variance = 2\n",
                "fountain.layers[0].speed_variance",
            ),
            (
                "[output]\nbackground = [0, 2, 0]\n[fountain]\n",
                "output.background[1]",
            ),
            ("[output]\n", "fountain"),
        ];
        for (text, key) in cases {
            match parse(text) {
                Err(SceneError::Invalid { key: k, .. }) => assert_eq!(k, key, "{text}"),
                other => panic!("{text}: expected invalid {key}, got {other:?}"),
            }
        }
    }

    #[test]
    fn negative_size_is_a_parse_error_naming_the_key() {
        let e = parse("[output]\nwidth = -5\n[fountain]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("width"), "{e}");
    }

    #[test]
    fn defaults_fill_missing_keys() {
        let s = parse("[fountain]\n").unwrap();
        assert_eq!(s.output, Output::default());
        assert_eq!(s.fountain.unwrap(), Fountain::default());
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
        let surf = s.surface.unwrap();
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
        let cases = [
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
            ("[rain]\n[fountain]\n", "rain"),
            ("[surface]\n[rain]\narea = [1, 1, 0, 2]\n", "rain.area"),
            ("[surface]\n[fountain]\n", "surface"),
        ];
        for (text, key) in cases {
            match parse(text) {
                Err(SceneError::Invalid { key: k, .. }) => assert_eq!(k, key, "{text}"),
                other => panic!("{text}: expected invalid {key}, got {other:?}"),
            }
        }
        let e = parse("[surface]\n[surface.initial]\nshape = \"wobbly\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("wobbly") && e.contains("bump"), "{e}");
        let e = parse("[surface]\n[surface.initial]\nshape = \"flat\"\namplitude = 1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("amplitude"), "{e}");
    }

    #[test]
    fn seed_reaches_every_generator() {
        let mut s = parse("[surface]\n[surface.initial]\nshape = \"drops\"\ncount = 2\namplitude = 0.01\nwidth = 0.02\n[rain]\n").unwrap();
        s.set_seed(77);
        assert_eq!(s.rain.as_ref().unwrap().seed, 77);
        assert!(matches!(
            s.surface.unwrap().initial,
            Initial::Drops { seed: 77, .. }
        ));
    }

    #[test]
    fn sph_tables_are_checked() {
        let base = "[sph]\ndomain = [0, 0, 1, 1]\nblocks = [[0, 0, 0.5, 0.5]]\n";
        let cases = [
            ("fixed_dt = 0.01\n", "sph.fixed_dt"),
            ("support = 0.5\n", "sph.support"),
            ("cfl = 1.5\n", "sph.cfl"),
            ("spacing = 0.0001\n", "sph.spacing"),
            (
                "[sph.emitter]\nspeed = 1.0\nrate = 1000.0\n",
                "sph.emitter.rate",
            ),
            (
                "[sph.emitter]\nposition = [2, 0.5]\n",
                "sph.emitter.position",
            ),
            ("density_tolerance = -0.001\n", "sph.density_tolerance"),
            ("density_tolerance = 0.0\n", "sph.density_tolerance"),
            ("divergence_tolerance = 0.5\n", "sph.divergence_tolerance"),
            ("max_iterations = 0\n", "sph.max_iterations"),
            (
                "min_iterations = 20\nmax_iterations = 10\n",
                "sph.min_iterations",
            ),
            ("artificial_viscosity = -0.1\n", "sph.artificial_viscosity"),
            ("artificial_viscosity = 2.0\n", "sph.artificial_viscosity"),
            ("wall_friction = -1.0\n", "sph.wall_friction"),
            ("solver = \"dfsph\"\nsupport = 1.2\n", "sph.support"),
        ];
        for (extra, key) in cases {
            let text = format!("{base}{extra}");
            match parse(&text) {
                Err(SceneError::Invalid {
                    key: k, problem, ..
                }) => {
                    assert_eq!(k, key, "{text}: {problem}")
                }
                other => panic!("{text}: expected invalid {key}, got {other:?}"),
            }
        }
        let e = parse("[sph]\ndomain = [0, 0, 1, 1]\nblocks = [[0, 0, 2, 0.5]]\n").unwrap_err();
        assert!(e.to_string().contains("sph.blocks[0]"), "{e}");
        let e = parse(&format!("{base}solver = \"iisph\"\n")).unwrap_err();
        assert!(
            e.to_string().contains("solver") && e.to_string().contains("dfsph"),
            "{e}"
        );
        // Over the limit is refused, naming it; at the limit it runs.
        let limit = parse(base).unwrap().sph.unwrap().dt_limit();
        let e = parse(&format!("{base}fixed_dt = {}\n", 1.2 * limit)).unwrap_err();
        assert!(e.to_string().contains("stability limit"), "{e}");
        assert!(parse(&format!("{base}fixed_dt = {}\n", 0.99 * limit)).is_ok());
        // A slow speed of sound: under 2× the top speed refused, under 10× a warning.
        let top = parse(base).unwrap().sph.unwrap().expected_max_speed();
        let e = parse(&format!("{base}sound_speed = {}\n", 1.5 * top)).unwrap_err();
        assert!(e.to_string().contains("sph.sound_speed"), "{e}");
        let s = parse(&format!("{base}sound_speed = {}\n", 5.0 * top)).unwrap();
        assert_eq!(s.warnings().len(), 1, "{:?}", s.warnings());
        assert!(parse(base).unwrap().warnings().is_empty());
    }

    #[test]
    fn unknown_scene_name_says_how_to_list() {
        let e = Scene::load("no-such-scene").unwrap_err().to_string();
        assert!(e.contains("splash scenes"), "{e}");
    }
}
