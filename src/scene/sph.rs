//! The `[sph]` table: 2D smoothed-particle hydrodynamics in the x–y plane (thesis ch. 6), its
//! solver choices, and the physics derived from it (expected speeds, the substep limit) that
//! both the validation and the solver use.

use serde::{Deserialize, Serialize};

use super::liquid::{Liquid, Look, validate_liquid};
use super::validate::{Validator, count, number, short};

/// Most particles a scene may hold.
pub const MAX_PARTICLES: u64 = 5_000_000;

/// Most cells of the neighbour grid. The solver keeps two such grids (the fluid's and the
/// walls'), 4 bytes a cell each, and walks every cell of the fluid's once a substep: 2²⁴ cells
/// are 128 MiB and a few milliseconds a substep, already far more cells than particles.
pub const MAX_GRID_CELLS: u64 = 1 << 24;

/// Most wall particles `walls = "particles"` may put around the box (each is searched and
/// summed like a fluid particle near the walls).
pub const MAX_WALL_PARTICLES: u64 = MAX_PARTICLES;

/// Most blocks `sph.blocks` may list.
pub const MAX_BLOCKS: usize = 10_000;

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
    /// Kept so that files and checkpoints written with it still load, but only at its default:
    /// SPH draws no random numbers (the blocks are lattices, the emitter a steady stream), so a
    /// seed could change no frame, and `validate_sph` refuses any other value.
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
    /// A liquid body or the particles themselves.
    pub look: Look,
    /// The liquid look's colours and foam.
    pub liquid: Liquid,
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
            look: Look::Liquid,
            liquid: Liquid::default(),
        }
    }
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

    /// The fewest substeps any step of `dt` takes, and the longest substep they can have: the
    /// fixed one, or the limits that hold at any speed of the fluid (WCSPH's CFL with the fluid
    /// at rest, `cfl·h/c0`; DFSPH's with its speed floored at the expected top speed, as the
    /// solver floors it; the viscous limit). The force limit is left out: it follows the
    /// accelerations the run meets (and a gravity ramp starts at none). So a run refused on this
    /// would have failed at its first frame, after all the work of it.
    pub fn fewest_substeps(&self) -> (f64, f64) {
        let longest = match self.fixed_dt {
            Some(fixed) => fixed,
            None => {
                let fluid_speed = match self.solver {
                    SolverKind::Wcsph => 0.0,
                    SolverKind::Dfsph => self.expected_max_speed(),
                };
                self.cfl_dt(fluid_speed).min(self.viscous_dt())
            }
        };
        // Rounding of an exact multiple is not a substep more.
        ((self.dt / longest * (1.0 - 1e-9)).ceil(), longest)
    }

    /// The substep limit at the expected maximum speed: CFL, viscous and force terms, s.
    pub fn dt_limit(&self) -> f64 {
        let h = self.support * self.spacing;
        let force = if self.gravity != 0.0 {
            0.25 * (h / self.gravity.abs()).sqrt()
        } else {
            f64::INFINITY
        };
        self.cfl_dt(self.expected_max_speed())
            .min(self.viscous_dt())
            .min(force)
    }

    /// The CFL limit with the fluid at speed `v`: WCSPH `cfl·h/(c0 + v)`, DFSPH `cfl·spacing/v`.
    fn cfl_dt(&self, v: f64) -> f64 {
        match self.solver {
            SolverKind::Wcsph => self.cfl * self.support * self.spacing / (self.sound_speed() + v),
            SolverKind::Dfsph => self.cfl * self.spacing / v.max(1e-9),
        }
    }

    /// The viscous limit `0.125·h²/ν` for the largest viscosity any pair sees (none: no limit).
    fn viscous_dt(&self) -> f64 {
        let h = self.support * self.spacing;
        let nu = self.max_viscosity();
        if nu > 0.0 {
            0.125 * h * h / nu
        } else {
            f64::INFINITY
        }
    }
}

/// Most substeps a step may be allowed (`sph.max_substeps`).
const MAX_SUBSTEPS: u32 = 10_000_000;

/// Non-fatal advice on an SPH table: settings that work but sit close to a limit.
pub(super) fn sph_warnings(s: &Sph) -> Vec<String> {
    let mut w = Vec::new();
    if s.sound_speed > 0.0 && s.solver == SolverKind::Wcsph {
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
    /// Stop emitting at this many particles in the scene, the blocks' included.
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
            // Under speed / (0.8 · spacing) = 93.75 at the default spacing, as the rule asks.
            rate: 90.0,
            max_particles: 1000,
            start: 0.0,
        }
    }
}

pub(super) fn validate_sph(v: &mut Validator, s: &Sph) {
    validate_box_and_fluid(v, s);
    validate_solver(v, s);
    validate_liquid(v, &s.liquid);
    if s.blocks.is_empty() && s.emitter.is_none() {
        v.fail(
            "sph.blocks",
            "is empty and there is no [sph.emitter]: the scene has no fluid",
        );
    }
    if s.blocks.len() > MAX_BLOCKS {
        v.fail(
            "sph.blocks",
            &format!(
                "lists {} blocks, more than {MAX_BLOCKS}; join neighbouring blocks into larger ones",
                s.blocks.len()
            ),
        );
    }
    // Counting particles divides by the spacing, and the limits below derive from values
    // checked above: only on a table whose values passed.
    if v.failed() {
        return;
    }
    let blocks = validate_blocks(v, s);
    // The emitter stops at `max_particles` in all, the blocks' included.
    let count = blocks.max(validate_emitter(v, s, blocks));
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
    validate_layout(v, s);
    validate_stiffness(v, s);
}

/// The neighbour grids and the wall particles the domain needs at this spacing: each is
/// allocated and walked every substep, so they count against limits as the particles do.
fn validate_layout(v: &mut Validator, s: &Sph) {
    let layout = s.layout();
    let [nx, ny] = layout.grid_cells();
    let d = s.domain;
    let size = format!("{} m × {} m", number(d[2] - d[0]), number(d[3] - d[1]));
    if nx * ny > MAX_GRID_CELLS as f64 {
        v.fail(
            "sph.domain",
            &format!(
                "is {size}: at sph.spacing = {} its neighbour grid (cells of h/{GRID_REACH} = {} m) would have {} cells, more than {MAX_GRID_CELLS}; use a smaller domain or a larger sph.spacing",
                s.spacing,
                layout.h / GRID_REACH as f64,
                count(nx * ny)
            ),
        );
    }
    let walls = layout.wall_particles();
    if walls > MAX_WALL_PARTICLES as f64 {
        v.fail(
            "sph.walls",
            &format!(
                "= \"particles\" puts {} wall particles ({} layers at sph.spacing = {}) around a domain of {size}, more than {MAX_WALL_PARTICLES}; use a smaller sph.domain, a larger sph.spacing, or walls = \"slip\"",
                count(walls),
                layout.layers,
                s.spacing
            ),
        );
    }
}

/// The box, the particles' spacing and kernel, and the fluid's material.
fn validate_box_and_fluid(v: &mut Validator, s: &Sph) {
    let d = s.domain;
    v.finite_all("sph.domain", &d);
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
            &format!(
                "must be in 1..=6 spacings (got {}); 3 is the default (2 underestimates pressure gradients)",
                s.support
            ),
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
}

/// The pressure solve, the time step and the colouring.
fn validate_solver(v: &mut Validator, s: &Sph) {
    // Measured: seeds 1 and 2 rendered byte-identical frames; nothing in the solver draws a
    // random number. A seed that changes nothing is refused rather than silently ignored.
    if s.seed != Sph::default().seed {
        v.fail(
            "sph.seed",
            &format!(
                "is {}, but the SPH simulation draws no random numbers (its blocks are lattices and its emitter a steady stream), so no seed changes its frames; remove sph.seed (and --seed) for an SPH scene",
                s.seed
            ),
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
    v.range_u32("sph.max_substeps", s.max_substeps, 1, MAX_SUBSTEPS);
    // Only on settings valid so far (the limits are made of them); a bad sph.fixed_dt is
    // refused on its own below.
    if !v.failed() {
        let (needed, longest) = s.fewest_substeps();
        if longest > 0.0 && needed > s.max_substeps as f64 {
            let (bound, fix) = match (s.fixed_dt, s.solver) {
                (Some(_), _) => ("sph.fixed_dt".to_string(), "raise sph.fixed_dt"),
                (None, SolverKind::Wcsph) => (
                    format!(
                        "the CFL limit at the speed of sound {} m/s, and the viscous limit",
                        short(s.sound_speed())
                    ),
                    "lower sph.sound_speed or raise sph.cfl",
                ),
                (None, SolverKind::Dfsph) => (
                    format!(
                        "the CFL limit at the expected top speed {} m/s, and the viscous limit",
                        short(s.expected_max_speed())
                    ),
                    "raise sph.cfl, or lower the top speed (sph.gravity, the emitter's speed)",
                ),
            };
            let raise = match needed <= MAX_SUBSTEPS as f64 {
                true => format!("raise sph.max_substeps to at least {}, ", count(needed)),
                false => format!("more than sph.max_substeps may be ({MAX_SUBSTEPS}): "),
            };
            v.fail(
                "sph.max_substeps",
                &format!(
                    "is {}, but each step of sph.dt = {} s needs at least {} substeps of at most {} s ({bound}, whatever the fluid does): {raise}lower sph.dt, or {fix}",
                    s.max_substeps,
                    number(s.dt),
                    count(needed),
                    short(longest),
                ),
            );
        }
    }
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
}

/// Each block inside the box; returns the particles they hold.
fn validate_blocks(v: &mut Validator, s: &Sph) -> u64 {
    let d = s.domain;
    let mut count = 0u64;
    for (i, b) in s.blocks.iter().enumerate() {
        v.finite_all(&format!("sph.blocks[{i}]"), b);
        if !(b[2] > b[0] && b[3] > b[1]) {
            v.fail(
                &format!("sph.blocks[{i}]"),
                "must be [x_min, y_min, x_max, y_max] with max > min",
            );
        }
        if b[0] < d[0] || b[1] < d[1] || b[2] > d[2] || b[3] > d[3] {
            v.fail(&format!("sph.blocks[{i}]"), "must lie inside sph.domain");
        }
        let [nx, ny] = block_lattice(b, s.spacing);
        count += (nx * ny) as u64;
    }
    count
}

/// The emitter inside the box, not too dense, and with room to emit above the `blocks`
/// particles the blocks hold; returns the particles the scene may hold with it.
fn validate_emitter(v: &mut Validator, s: &Sph, blocks: u64) -> u64 {
    let d = s.domain;
    let Some(e) = &s.emitter else {
        return 0;
    };
    v.finite_all("sph.emitter.position", &e.position);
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
    // It emits while the scene holds fewer than `max_particles`: at or under what the blocks
    // hold it would never emit, silently.
    if e.max_particles as u64 <= blocks {
        v.fail(
            "sph.emitter.max_particles",
            &format!(
                "is {}, but sph.blocks already hold {blocks} particles at sph.spacing = {}: the emitter stops at this many particles in the scene, blocks included, so it would emit none; raise it above {blocks} (to emit N particles, {blocks} + N) or remove [sph.emitter]",
                e.max_particles, s.spacing
            ),
        );
    }
    e.max_particles as u64
}

/// The speed of sound against the flow, and a fixed step against the stability limit.
fn validate_stiffness(v: &mut Validator, s: &Sph) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SceneError;
    use crate::scene::validate::testing::{assert_refused, parse};

    #[test]
    fn grids_and_walls_too_large_for_the_domain_are_refused() {
        let scene = |domain: &str, extra: &str| {
            format!("[sph]\ndomain = {domain}\nblocks = [[0, 0, 0.1, 0.1]]\n{extra}")
        };
        assert_refused(&[
            (
                &scene("[0, 0, 1e300, 1e300]", "walls = \"reflect\"\n"),
                "sph.domain",
            ),
            (
                &scene("[0, 0, 1e20, 1]", "walls = \"slip\"\n"),
                "sph.domain",
            ),
            (&scene("[0, 0, 1e6, 1e6]", ""), "sph.domain"),
            (
                &scene("[0, 0, 1000, 1000]", "spacing = 0.001\n"),
                "sph.domain",
            ),
            // A long thin tank: a grid within its limit, but walls of 10⁷ particles.
            (&scene("[0, 0, 25000, 0.2]", ""), "sph.walls"),
        ]);
        let blocks = "[0, 0, 0.1, 0.1], ".repeat(MAX_BLOCKS + 1);
        assert_refused(&[(&format!("[sph]\nblocks = [{blocks}]\n"), "sph.blocks")]);
        // The messages name the limit and the way out.
        let e = parse(&scene("[0, 0, 1e6, 1e6]", ""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("1.11e15 cells, more than 16777216"), "{e}");
        assert!(e.contains("larger sph.spacing"), "{e}");
        let e = parse(&scene("[0, 0, 1e300, 1e300]", ""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("1e300 m × 1e300 m"), "{e}");
    }

    #[test]
    fn a_seed_and_an_emitter_that_could_change_nothing_are_refused() {
        let base = "[sph]\ndomain = [0, 0, 1, 1]\nblocks = [[0, 0, 0.4, 0.4]]\n";
        // SPH draws no random number: only the default seed, which old files write, passes.
        parse(&format!("{base}seed = 1\n")).unwrap();
        let e = parse(&format!("{base}seed = 2\n")).unwrap_err().to_string();
        assert!(
            e.contains("`sph.seed` is 2") && e.contains("no random"),
            "{e}"
        );
        // The blocks hold 400 particles: an emitter stopping at 400 in all would add none.
        let emitter = |max: u32| format!("{base}[sph.emitter]\nmax_particles = {max}\n");
        let e = parse(&emitter(400)).unwrap_err().to_string();
        assert!(
            e.contains("`sph.emitter.max_particles` is 400")
                && e.contains("sph.blocks already hold 400 particles"),
            "{e}"
        );
        parse(&emitter(401)).unwrap();
        assert_refused(&[(
            "[sph]\n[sph.emitter]\nmax_particles = 0\n",
            "sph.emitter.max_particles",
        )]);
        let e = parse(&format!("{base}support = 0.5\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("3 is the default") && !e.contains("2 is usual"),
            "{e}"
        );
    }

    /// Steps that need more substeps than allowed whatever the fluid does are refused before
    /// any work, with the count; the bound is the solver's own, so the count itself passes.
    #[test]
    fn steps_that_cannot_fit_in_max_substeps_are_refused_up_front() {
        let base = "[sph]\ndomain = [0, 0, 1, 1]\nblocks = [[0, 0, 0.2, 0.2]]\nspacing = 0.02\n";
        let with = |extra: &str| parse(&format!("{base}{extra}"));
        // A fixed substep: exactly dt / fixed_dt of them.
        let e = with("fixed_dt = 1e-4\nmax_substeps = 99\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`sph.max_substeps` is 99")
                && e.contains("at least 100 substeps")
                && e.contains("raise sph.max_substeps to at least 100"),
            "{e}"
        );
        with("fixed_dt = 1e-4\nmax_substeps = 100\n").unwrap();
        // Adaptive: the CFL limit at the expected top speed (DFSPH), at the speed of sound
        // (WCSPH).
        for solver in ["dfsph", "wcsph"] {
            let s = with(&format!("solver = \"{solver}\"\n")).unwrap();
            let (needed, longest) = s.sph().unwrap().fewest_substeps();
            // Never more than the substeps at the full limit (which adds the force term and,
            // for WCSPH, the fluid's speed to the sound's).
            assert!(
                needed >= 2.0 && longest >= s.sph().unwrap().dt_limit(),
                "{needed} {longest}"
            );
            let e = with(&format!(
                "solver = \"{solver}\"\nmax_substeps = {}\n",
                needed - 1.0
            ))
            .unwrap_err()
            .to_string();
            assert!(e.contains("sph.max_substeps") && e.contains("CFL"), "{e}");
            with(&format!("solver = \"{solver}\"\nmax_substeps = {needed}\n")).unwrap();
        }
        // Beyond what sph.max_substeps may be: the message does not ask for it.
        let e = with("gravity = 1e30\n").unwrap_err().to_string();
        assert!(
            e.contains("more than sph.max_substeps may be (10000000)")
                && !e.contains("raise sph.max_substeps"),
            "{e}"
        );
    }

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
        let limit = parse(base).unwrap().sph().unwrap().dt_limit();
        let e = parse(&format!("{base}fixed_dt = {}\n", 1.2 * limit)).unwrap_err();
        assert!(e.to_string().contains("stability limit"), "{e}");
        assert!(parse(&format!("{base}fixed_dt = {}\n", 0.99 * limit)).is_ok());
        // A slow speed of sound: under 2× the top speed refused, under 10× a warning.
        let top = parse(base).unwrap().sph().unwrap().expected_max_speed();
        let e = parse(&format!("{base}sound_speed = {}\n", 1.5 * top)).unwrap_err();
        assert!(e.to_string().contains("sph.sound_speed"), "{e}");
        let s = parse(&format!("{base}sound_speed = {}\n", 5.0 * top)).unwrap();
        assert_eq!(s.warnings().len(), 1, "{:?}", s.warnings());
        assert!(parse(base).unwrap().warnings().is_empty());
    }
}
