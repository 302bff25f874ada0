//! The `[sph]` table: smoothed-particle hydrodynamics in the x–y plane (thesis ch. 6) or in 3D, its
//! solver choices and its defaults. What it makes the solver allocate is in `layout`, the
//! physics derived from it (expected speeds, the substep limit) in `physics`, its checks in
//! `validate`.

use serde::{Deserialize, Serialize};

mod layout;
mod physics;
mod region;
mod validate;

use super::liquid::{Liquid, Look};
pub use layout::{GRID_REACH, SphLayout, block_lattice, grid_dims};
pub use region::SphBox;
pub use validate::{MAX_BLOCKS, MAX_GRID_CELLS, MAX_PARTICLES, MAX_WALL_PARTICLES};
pub(super) use validate::{sph_warnings, validate_sph};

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
    /// The closed box [x_min, y_min, x_max, y_max], m; six numbers
    /// [x_min, y_min, z_min, x_max, y_max, z_max] make the scene 3D.
    pub domain: SphBox,
    /// Fluid blocks filled with particles at `spacing`, boxes of the domain's dimension, m.
    pub blocks: Vec<SphBox>,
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
    /// A liquid body or the particles themselves; unset, a liquid in 2D and the particles in
    /// 3D (which the liquid look does not draw yet).
    pub look: Option<Look>,
    /// The liquid look's colours and foam.
    pub liquid: Liquid,
}

impl Sph {
    /// 2 or 3: the number of the domain's numbers, halved.
    pub fn dims(&self) -> usize {
        self.domain.dims()
    }

    /// The look in effect (`look`, or the dimension's default).
    pub fn look(&self) -> Look {
        self.look.unwrap_or(match self.dims() {
            3 => Look::Particles,
            _ => Look::Liquid,
        })
    }
}

impl Default for Sph {
    fn default() -> Self {
        Self {
            seed: 1,
            domain: SphBox::d2([0.0, 0.0, 1.0, 1.0]),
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
            look: None,
            liquid: Liquid::default(),
        }
    }
}

/// Particles emitted from a nozzle: in 2D one at a time from a point, in 3D a disc of them at
/// a time (the nozzle's cross-section on a lattice of `spacing`).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Emitter {
    /// Nozzle position [x, y] (2D) or [x, y, z] (3D), m.
    pub position: Vec<f64>,
    /// Direction, degrees from +x towards +y (2D; in 3D the direction in the x–y plane
    /// unless `direction` is given).
    pub direction_deg: f64,
    /// 3D: the direction as a vector [x, y, z] (any length but zero).
    pub direction: Option<[f64; 3]>,
    /// 3D: the nozzle's radius, m (default one spacing: five particles a disc).
    pub radius: Option<f64>,
    /// Exit speed, m/s.
    pub speed: f64,
    /// Particles per second (2D); discs per second (3D).
    pub rate: f64,
    /// Stop emitting at this many particles in the scene, the blocks' included.
    pub max_particles: u32,
    /// Start time, s.
    pub start: f64,
}

impl Emitter {
    /// The 3D nozzle's radius, m: `radius`, or one spacing.
    pub fn nozzle_radius(&self, spacing: f64) -> f64 {
        self.radius.unwrap_or(spacing)
    }

    /// The 3D direction, unit length: `direction`, or `direction_deg` in the x–y plane.
    pub fn direction_3d(&self) -> [f64; 3] {
        let d = self.direction.unwrap_or_else(|| {
            let (s, c) = self.direction_deg.to_radians().sin_cos();
            [c, s, 0.0]
        });
        let n = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        d.map(|x| x / n)
    }

    /// The 3D nozzle's particles as offsets (u, v) in its plane, m: the points of a square
    /// lattice of `spacing` within its radius, row by row. Validation bounds the radius
    /// (`MAX_NOZZLE_SPACINGS`), and so the disc, before any is made.
    pub fn disc(&self, spacing: f64) -> Vec<[f64; 2]> {
        let reach = self.nozzle_radius(spacing) / spacing;
        let m = (reach + 1e-9).floor() as i64;
        let mut points = Vec::new();
        for j in -m..=m {
            for i in -m..=m {
                if ((i * i + j * j) as f64) <= reach * reach + 1e-9 {
                    points.push([i as f64 * spacing, j as f64 * spacing]);
                }
            }
        }
        points
    }
}

impl Default for Emitter {
    fn default() -> Self {
        Self {
            position: vec![0.1, 0.8],
            direction_deg: -30.0,
            direction: None,
            radius: None,
            speed: 1.5,
            // Under speed / (0.8 · spacing) = 93.75 at the default spacing, as the rule asks.
            rate: 90.0,
            max_particles: 1000,
            start: 0.0,
        }
    }
}
