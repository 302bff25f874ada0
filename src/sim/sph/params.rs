//! The numbers a solver runs with, derived once from the scene's `[sph]` table: kernel, particle
//! mass and volume, equation of state, viscosities, gravity, step limits and solver tolerances.

use super::dim::{Aabb, Dim, Vector};
use super::kernels::Kernels;
use crate::scene::{self, KernelSet, SolverKind, StateEquation};

#[derive(Debug, Clone)]
pub struct Params<D: Dim> {
    pub solver: SolverKind,
    pub kernels: Kernels,
    pub kernel: KernelSet,
    pub spacing: f64,
    pub rest_density: f64,
    /// Particle mass, kg (per metre of depth in 2D), set so a full lattice sums to ρ0.
    pub mass: f64,
    /// Rest volume m/ρ0, m² (m³ in 3D).
    pub volume: f64,
    pub eos: Eos,
    /// The speed of sound c0 (WCSPH's stiffness; the scale of the artificial viscosity), m/s.
    pub sound_speed: f64,
    /// The scene's expected top speed (free fall from the highest fluid, or the emitter's), m/s.
    pub top_speed: f64,
    /// Physical kinematic viscosity ν, m²/s.
    pub viscosity: f64,
    /// Artificial viscosity ν_art = α·h·c0/8 for approaching pairs, m²/s.
    pub artificial_viscosity: f64,
    /// Kinematic viscosity against the walls, ν_wall = α_wall·h·c0/8, m²/s.
    pub wall_friction: f64,
    pub gravity: D::V,
    pub gravity_ramp: f64,
    pub cfl: f64,
    pub fixed_dt: Option<f64>,
    /// The box.
    pub domain: Aabb<D::V>,
    pub density_tolerance: f64,
    pub divergence_tolerance: f64,
    pub min_iterations: u32,
    pub max_iterations: u32,
}

impl<D: Dim> Params<D> {
    pub fn new(cfg: &scene::Sph) -> Params<D> {
        debug_assert_eq!(cfg.dims(), D::N);
        let h = cfg.support * cfg.spacing;
        let kernels = Kernels::new::<D>(h);
        let dx = cfg.spacing;
        let c0 = cfg.sound_speed();
        let stiffness = match cfg.state {
            StateEquation::Tait => c0 * c0 * cfg.rest_density / cfg.gamma,
            StateEquation::Linear => c0 * c0,
        };
        // Mass such that a particle inside a full lattice has exactly the rest density.
        let reach = (h / dx).ceil() as i64 + 1;
        let z = if D::N == 3 { reach } else { 0 };
        let mut lattice = 0.0;
        for i in -reach..=reach {
            for j in -reach..=reach {
                for k in -z..=z {
                    let r2 = ((i * i + j * j + k * k) as f64) * dx * dx;
                    lattice += density_w(&kernels, cfg.kernel, r2);
                }
            }
        }
        let volume = 1.0 / lattice;
        Params {
            solver: cfg.solver,
            kernels,
            kernel: cfg.kernel,
            spacing: dx,
            rest_density: cfg.rest_density,
            mass: cfg.rest_density * volume,
            volume,
            eos: Eos {
                state: cfg.state,
                stiffness,
                rest_density: cfg.rest_density,
                gamma: cfg.gamma,
            },
            sound_speed: c0,
            top_speed: cfg.expected_max_speed(),
            viscosity: cfg.viscosity,
            artificial_viscosity: cfg.artificial_viscosity * h * c0 / 8.0,
            wall_friction: cfg.wall_friction * h * c0 / 8.0,
            gravity: D::from_xyz([0.0, -cfg.gravity, 0.0]),
            gravity_ramp: cfg.gravity_ramp,
            cfl: cfg.cfl,
            fixed_dt: cfg.fixed_dt,
            domain: Aabb {
                min: D::from_xyz(cfg.domain.min()),
                max: D::from_xyz(cfg.domain.max()),
            },
            density_tolerance: cfg.density_tolerance,
            divergence_tolerance: cfg.divergence_tolerance,
            min_iterations: cfg.min_iterations,
            max_iterations: cfg.max_iterations,
        }
    }

    pub fn h(&self) -> f64 {
        self.kernels.h
    }

    /// Gravity at time t: eased in as ½(1 − cos(π·t/ramp)) over the ramp.
    pub fn gravity_at(&self, t: f64) -> D::V {
        if t >= self.gravity_ramp {
            self.gravity
        } else {
            self.gravity * (0.5 * (1.0 - (std::f64::consts::PI * t / self.gravity_ramp).cos()))
        }
    }

    /// The viscous step limit `0.125·h²/ν` for the largest viscosity any pair sees.
    pub fn viscous_dt(&self) -> f64 {
        let nu = (self.viscosity + self.artificial_viscosity).max(self.wall_friction);
        if nu > 0.0 {
            0.125 * self.kernels.h2 / nu
        } else {
            f64::INFINITY
        }
    }
}

/// The equation of state (WCSPH).
#[derive(Debug, Clone, Copy)]
pub struct Eos {
    pub state: StateEquation,
    /// Tait's B = c0²·ρ0/γ, or the linear k = c0².
    pub stiffness: f64,
    pub rest_density: f64,
    pub gamma: f64,
}

impl Eos {
    pub fn pressure(&self, rho: f64) -> f64 {
        let p = match self.state {
            StateEquation::Tait => {
                let x = rho / self.rest_density;
                // γ is almost always a whole number (7): powi is a few multiplies, powf a
                // library call that showed as 5 % of a substep.
                let xg = if self.gamma.fract() == 0.0 {
                    x.powi(self.gamma as i32)
                } else {
                    x.powf(self.gamma)
                };
                self.stiffness * (xg - 1.0)
            }
            StateEquation::Linear => self.stiffness * (rho - self.rest_density),
        };
        // No tension: negative pressures at the free surface would pull particles into clumps.
        p.max(0.0)
    }

    /// The density with pressure p (the inverse, for wall particles).
    pub fn density(&self, p: f64) -> f64 {
        match self.state {
            StateEquation::Tait => {
                self.rest_density * (p / self.stiffness + 1.0).powf(1.0 / self.gamma)
            }
            StateEquation::Linear => self.rest_density + p / self.stiffness,
        }
    }
}

/// A scene's choice of density kernel and pressure-gradient kernel, as a type: the neighbour
/// search is compiled once per choice, with no per-pair dispatch on the scene's setting.
pub trait KernelPair {
    /// The density kernel at distance r < h (and r² = r·r, whichever the kernel wants).
    fn density(k: &Kernels, r2: f64, r: f64) -> f64;
    /// The gradient at `d = x_i − x_j`, `r = |d|`.
    fn grad<V: Vector>(k: &Kernels, d: V, r: f64) -> V;
}

pub struct Wendland;
pub struct Spiky;
/// Müller et al.: poly6 for density, spiky for the pressure gradient.
pub struct Muller;

impl KernelPair for Wendland {
    #[inline(always)]
    fn density(k: &Kernels, _r2: f64, r: f64) -> f64 {
        k.wendland(r)
    }
    #[inline(always)]
    fn grad<V: Vector>(k: &Kernels, d: V, r: f64) -> V {
        k.wendland_grad(d, r)
    }
}

impl KernelPair for Spiky {
    #[inline(always)]
    fn density(k: &Kernels, _r2: f64, r: f64) -> f64 {
        k.spiky(r)
    }
    #[inline(always)]
    fn grad<V: Vector>(k: &Kernels, d: V, r: f64) -> V {
        k.spiky_grad(d, r)
    }
}

impl KernelPair for Muller {
    #[inline(always)]
    fn density(k: &Kernels, r2: f64, _r: f64) -> f64 {
        k.poly6(r2)
    }
    #[inline(always)]
    fn grad<V: Vector>(k: &Kernels, d: V, r: f64) -> V {
        k.spiky_grad(d, r)
    }
}

/// The density kernel of `kind` at r² (0 outside the support).
pub fn density_w(k: &Kernels, kind: KernelSet, r2: f64) -> f64 {
    if r2 >= k.h2 {
        return 0.0;
    }
    let r = r2.sqrt();
    match kind {
        KernelSet::Wendland => Wendland::density(k, r2, r),
        KernelSet::Spiky => Spiky::density(k, r2, r),
        KernelSet::Muller => Muller::density(k, r2, r),
    }
}

/// The gradient kernel of `kind` at `d`.
pub fn grad_w<V: Vector>(k: &Kernels, kind: KernelSet, d: V, r: f64) -> V {
    match kind {
        KernelSet::Wendland => Wendland::grad(k, d, r),
        KernelSet::Spiky => Spiky::grad(k, d, r),
        KernelSet::Muller => Muller::grad(k, d, r),
    }
}
