//! Weakly compressible SPH in 2D (Müller et al. 2003, Harada et al. 2007; Becker & Teschner 2007).
//!
//! One substep: sort the particles into the neighbour grid (and reorder their arrays by cell),
//! sum densities, take pressures from the equation of state, give the wall particles pressures
//! (Adami et al. 2012: the fluid's pressure near them plus the hydrostatic increment across the
//! gap), sum forces — symmetric pressure term, so every pair pushes equally and oppositely, the
//! viscosity Laplacian, gravity — choose the step from the CFL, viscous and force limits, and
//! integrate (symplectic Euler). Every per-particle pass runs in parallel; each particle's sums
//! run over its neighbours in cell order, so results are bit-identical for any thread count.

use glam::DVec2;
use rayon::prelude::*;

use super::grid::Grid;
use super::kernels::Kernels;
use crate::scene::{self, KernelSet, StateEquation, WallRule};
use crate::sim::{SimError, StateError};

/// Particles per parallel task.
const CHUNK: usize = 256;

/// Room for this many fluid neighbours per particle in the lists the density pass records for
/// the force pass (about 28 at support 3; a particle with more falls back to the grid search).
const MAX_NEIGHBOURS: usize = 64;
const OVERFLOW: u32 = u32::MAX;

/// Neighbour-grid cells of h/2 with a 5×5 stencil (measured: fewer candidates than h and 3×3).
const GRID_REACH: usize = 2;

/// The guard's limits: beyond these the run stops (weakly compressible SPH keeps density within
/// about 1 % of rest and speeds well below the speed of sound).
const MAX_DENSITY_RATIO: f64 = 1.5;
const MAX_MACH: f64 = 2.0;

#[derive(Debug, Clone)]
pub struct Solver {
    pub kernels: Kernels,
    /// Particle mass, kg (per metre of depth in 2D), set so a full lattice sums to ρ0.
    pub mass: f64,
    pub rest_density: f64,
    pub sound_speed: f64,
    state: StateEquation,
    kernel: KernelSet,
    gamma: f64,
    /// Tait's B = c0²·ρ0/γ, or the linear k = c0².
    stiffness: f64,
    /// Dynamic viscosity μ = ν·ρ0.
    mu: f64,
    gravity: DVec2,
    gravity_ramp: f64,
    walls: WallRule,
    cfl: f64,
    fixed_dt: Option<f64>,
    /// The box [x_min, y_min, x_max, y_max].
    pub domain: [f64; 4],
    pub spacing: f64,

    pub pos: Vec<DVec2>,
    pub vel: Vec<DVec2>,
    pub density: Vec<f64>,
    pub pressure: Vec<f64>,
    /// Per particle p/ρ² and 1/ρ, computed once per substep instead of once per pair.
    p_term: Vec<f64>,
    inv_rho: Vec<f64>,
    /// Fluid neighbours within h of each particle (excluding itself), `MAX_NEIGHBOURS` slots each,
    /// in grid order, recorded by the density pass so the force pass needs no distance tests.
    neighbours: Vec<u32>,
    /// The distance to each of them (the force pass needs it too; a square root per pair saved).
    neighbour_r: Vec<f64>,
    neighbour_count: Vec<u32>,
    acc: Vec<DVec2>,
    scratch: (Vec<DVec2>, Vec<DVec2>),

    wall_pos: Vec<DVec2>,
    wall_pressure: Vec<f64>,
    wall_density: Vec<f64>,
    /// Wall particles in cell order (built once: they never move).
    wall_grid: Grid,
    grid: Grid,

    pub time: f64,
    pub substeps: u64,
    /// Particle updates done (particles × substeps).
    pub substeps_particles: u64,
    pub last_dt: f64,
    /// Neighbour-grid builds (one per substep).
    pub grid_builds: u64,
    /// Particles put back inside the box by the safety clamp.
    pub clamps: u64,
}

/// The solver's dynamic state. Neighbour lists, grids, accelerations and wall pressures are
/// left out: every substep rebuilds them from positions and velocities before reading them.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct SolverState {
    pos: Vec<DVec2>,
    vel: Vec<DVec2>,
    density: Vec<f64>,
    pressure: Vec<f64>,
    time: f64,
    substeps: u64,
    substeps_particles: u64,
    last_dt: f64,
    grid_builds: u64,
    clamps: u64,
}

impl Solver {
    pub fn state(&self) -> SolverState {
        SolverState {
            pos: self.pos.clone(),
            vel: self.vel.clone(),
            density: self.density.clone(),
            pressure: self.pressure.clone(),
            time: self.time,
            substeps: self.substeps,
            substeps_particles: self.substeps_particles,
            last_dt: self.last_dt,
            grid_builds: self.grid_builds,
            clamps: self.clamps,
        }
    }

    pub fn restore(&mut self, s: SolverState) -> Result<(), StateError> {
        let n = s.pos.len();
        if [s.vel.len(), s.density.len(), s.pressure.len()] != [n; 3] {
            return Err(StateError(
                "the saved SPH particle arrays have different lengths".into(),
            ));
        }
        self.pos = s.pos;
        self.vel = s.vel;
        self.density = s.density;
        self.pressure = s.pressure;
        self.p_term = vec![0.0; n];
        self.inv_rho = vec![0.0; n];
        self.acc = vec![DVec2::ZERO; n];
        self.time = s.time;
        self.substeps = s.substeps;
        self.substeps_particles = s.substeps_particles;
        self.last_dt = s.last_dt;
        self.grid_builds = s.grid_builds;
        self.clamps = s.clamps;
        Ok(())
    }

    pub fn new(cfg: &scene::Sph) -> Solver {
        let h = cfg.support * cfg.spacing;
        let kernels = Kernels::new(h);
        let dx = cfg.spacing;
        let c0 = cfg.sound_speed();
        let stiffness = match cfg.state {
            StateEquation::Tait => c0 * c0 * cfg.rest_density / cfg.gamma,
            StateEquation::Linear => c0 * c0,
        };
        // Mass such that a particle inside a full lattice has exactly the rest density.
        let reach = (h / dx).ceil() as i64 + 1;
        let mut lattice = 0.0;
        for i in -reach..=reach {
            for j in -reach..=reach {
                lattice += density_w(&kernels, cfg.kernel, ((i * i + j * j) as f64) * dx * dx);
            }
        }
        let mass = cfg.rest_density / lattice;

        let d = cfg.domain;
        let layers = if cfg.walls == WallRule::Particles {
            (h / dx).ceil() as usize
        } else {
            0
        };
        let margin = (layers as f64 + 1.0) * dx + h;
        let min = DVec2::new(d[0] - margin, d[1] - margin);
        let max = DVec2::new(d[2] + margin, d[3] + margin);

        let mut wall_pos = Vec::new();
        if layers > 0 {
            let l = layers as f64 * dx;
            let nx = ((d[2] - d[0] + 2.0 * l) / dx).round() as usize;
            let ny = ((d[3] - d[1] + 2.0 * l) / dx).round() as usize;
            for j in 0..ny {
                for i in 0..nx {
                    let p = DVec2::new(
                        d[0] - l + (i as f64 + 0.5) * dx,
                        d[1] - l + (j as f64 + 0.5) * dx,
                    );
                    if p.x < d[0] || p.x > d[2] || p.y < d[1] || p.y > d[3] {
                        wall_pos.push(p);
                    }
                }
            }
        }
        let mut wall_grid = Grid::subdivided(h, GRID_REACH, min, max);
        wall_grid.build(&wall_pos);
        let wall_pos: Vec<DVec2> = wall_grid.order().map(|i| wall_pos[i]).collect();

        let mut pos = Vec::new();
        for b in &cfg.blocks {
            let nx = ((b[2] - b[0]) / dx).round() as usize;
            let ny = ((b[3] - b[1]) / dx).round() as usize;
            for j in 0..ny {
                for i in 0..nx {
                    pos.push(DVec2::new(
                        b[0] + (i as f64 + 0.5) * dx,
                        b[1] + (j as f64 + 0.5) * dx,
                    ));
                }
            }
        }
        let n = pos.len();
        let w = wall_pos.len();
        Solver {
            kernels,
            mass,
            rest_density: cfg.rest_density,
            sound_speed: c0,
            state: cfg.state,
            kernel: cfg.kernel,
            gamma: cfg.gamma,
            stiffness,
            mu: cfg.viscosity * cfg.rest_density,
            gravity: DVec2::new(0.0, -cfg.gravity),
            gravity_ramp: cfg.gravity_ramp,
            walls: cfg.walls,
            cfl: cfg.cfl,
            fixed_dt: cfg.fixed_dt,
            domain: d,
            spacing: dx,
            pos,
            vel: vec![DVec2::ZERO; n],
            density: vec![cfg.rest_density; n],
            pressure: vec![0.0; n],
            p_term: vec![0.0; n],
            inv_rho: vec![0.0; n],
            neighbours: Vec::new(),
            neighbour_r: Vec::new(),
            neighbour_count: Vec::new(),
            acc: vec![DVec2::ZERO; n],
            scratch: (Vec::new(), Vec::new()),
            wall_pos,
            wall_pressure: vec![0.0; w],
            wall_density: vec![cfg.rest_density; w],
            wall_grid,
            grid: Grid::subdivided(h, GRID_REACH, min, max),
            time: 0.0,
            substeps: 0,
            substeps_particles: 0,
            last_dt: 0.0,
            grid_builds: 0,
            clamps: 0,
        }
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Acceleration of particle i from the last `evaluate` (in the current cell order).
    pub fn acc_of(&self, i: usize) -> DVec2 {
        self.acc[i]
    }

    pub fn wall_particles(&self) -> &[DVec2] {
        &self.wall_pos
    }

    pub fn add_particle(&mut self, p: DVec2, v: DVec2) {
        self.pos.push(p);
        self.vel.push(v);
        self.density.push(self.rest_density);
        self.pressure.push(0.0);
        self.p_term.push(0.0);
        self.inv_rho.push(0.0);
        self.acc.push(DVec2::ZERO);
    }

    fn state_equation(&self) -> Eos {
        Eos {
            state: self.state,
            stiffness: self.stiffness,
            rest_density: self.rest_density,
            gamma: self.gamma,
        }
    }

    /// Sort into the grid and reorder the particle arrays by cell.
    fn sort(&mut self) {
        self.grid.build(&self.pos);
        self.grid_builds += 1;
        let (sp, sv) = &mut self.scratch;
        let (pos, vel) = (&self.pos, &self.vel);
        sp.resize(pos.len(), DVec2::ZERO);
        sv.resize(vel.len(), DVec2::ZERO);
        sp.par_iter_mut()
            .zip(sv.par_iter_mut())
            .zip(self.grid.par_order())
            .with_min_len(4 * CHUNK)
            .for_each(|((p, v), i)| {
                *p = pos[i];
                *v = vel[i];
            });
        std::mem::swap(&mut self.pos, sp);
        std::mem::swap(&mut self.vel, sv);
    }

    fn compute_density_pressure<P: KernelPair>(&mut self) {
        let (k, m, grid, pos) = (&self.kernels, self.mass, &self.grid, &self.pos);
        let (wall_grid, wall_pos, domain) = (&self.wall_grid, &self.wall_pos, self.domain);
        let n = pos.len();
        self.neighbours.resize(n * MAX_NEIGHBOURS, 0);
        self.neighbour_r.resize(n * MAX_NEIGHBOURS, 0.0);
        self.neighbour_count.resize(n, 0);
        let eos = self.state_equation();
        // Density, then from it (the particle's own business) pressure, p/ρ² and 1/ρ: one pass.
        self.density
            .par_iter_mut()
            .zip(self.pressure.par_iter_mut())
            .zip(self.p_term.par_iter_mut().zip(self.inv_rho.par_iter_mut()))
            .zip(
                self.neighbours
                    .par_chunks_mut(MAX_NEIGHBOURS)
                    .zip(self.neighbour_r.par_chunks_mut(MAX_NEIGHBOURS))
                    .zip(self.neighbour_count.par_iter_mut()),
            )
            .with_min_len(CHUNK)
            .enumerate()
            .for_each(
                |(i, (((rho, pressure), (p_term, inv_rho)), ((list, dist), count)))| {
                    let p = pos[i];
                    let mut sum = 0.0;
                    let mut c = 0usize;
                    grid.for_each_candidate(p, |j| {
                        let r2 = (pos[j] - p).length_squared();
                        if r2 < k.h2 {
                            let r = r2.sqrt();
                            sum += P::density(k, r2, r);
                            if j != i {
                                if c < MAX_NEIGHBOURS {
                                    list[c] = j as u32;
                                    dist[c] = r;
                                }
                                c += 1;
                            }
                        }
                    });
                    *count = if c <= MAX_NEIGHBOURS {
                        c as u32
                    } else {
                        OVERFLOW
                    };
                    if near_wall(p, domain, k.h) {
                        wall_grid.for_each_candidate(p, |b| {
                            let r2 = (wall_pos[b] - p).length_squared();
                            if r2 < k.h2 {
                                sum += P::density(k, r2, r2.sqrt());
                            }
                        });
                    }
                    let r = m * sum;
                    *rho = r;
                    *pressure = eos.pressure(r);
                    *p_term = *pressure / (r * r);
                    *inv_rho = 1.0 / r;
                },
            );
    }

    /// Wall pressures from the fluid around each wall particle, plus the hydrostatic increment
    /// across the gap (Adami et al. 2012, eq. 27, with gravity as the body force).
    fn compute_wall_pressure(&mut self) {
        if self.wall_pos.is_empty() {
            return;
        }
        let (k, grid, pos, p, rho, g) = (
            &self.kernels,
            &self.grid,
            &self.pos,
            &self.pressure,
            &self.density,
            self.gravity_now(),
        );
        let eos = self.state_equation();
        self.wall_pos
            .par_iter()
            .zip(self.wall_pressure.par_iter_mut())
            .zip(self.wall_density.par_iter_mut())
            .with_min_len(CHUNK)
            .for_each(|((&xb, pb), rho_b)| {
                let (mut wsum, mut psum, mut hsum) = (0.0, 0.0, 0.0);
                grid.for_each_candidate(xb, |f| {
                    let r = xb - pos[f];
                    let w = k.poly6(r.length_squared());
                    wsum += w;
                    psum += p[f] * w;
                    hsum += rho[f] * r.dot(g) * w;
                });
                *pb = if wsum > 0.0 {
                    ((psum + hsum) / wsum).max(0.0)
                } else {
                    0.0
                };
                *rho_b = eos.density(*pb);
            });
    }

    /// Gravity now: eased in as ½(1 − cos(π·t/ramp)) over the ramp.
    fn gravity_now(&self) -> DVec2 {
        if self.time >= self.gravity_ramp {
            self.gravity
        } else {
            self.gravity
                * (0.5 * (1.0 - (std::f64::consts::PI * self.time / self.gravity_ramp).cos()))
        }
    }

    /// Accelerations of every particle; returns the largest |a| and |v| (for the limits on dt).
    fn compute_forces<P: KernelPair>(&mut self) -> (f64, f64) {
        let (k, m, mu, g) = (&self.kernels, self.mass, self.mu, self.gravity_now());
        let (grid, pos, vel, rho, p_term, inv_rho) = (
            &self.grid,
            &self.pos,
            &self.vel,
            &self.density,
            &self.p_term,
            &self.inv_rho,
        );
        let (neighbours, neighbour_r, neighbour_count) =
            (&self.neighbours, &self.neighbour_r, &self.neighbour_count);
        let (wall_grid, wall_pos, wall_p, wall_rho, domain) = (
            &self.wall_grid,
            &self.wall_pos,
            &self.wall_pressure,
            &self.wall_density,
            self.domain,
        );
        self.acc
            .par_iter_mut()
            .with_min_len(CHUNK)
            .enumerate()
            .map(|(i, a)| {
                let (xi, vi, ri) = (pos[i], vel[i], rho[i]);
                let pi_term = p_term[i];
                let mut pressure = DVec2::ZERO;
                let mut viscosity = DVec2::ZERO;
                let mut pair = |j: usize, d: DVec2, r: f64| {
                    pressure += -(pi_term + p_term[j]) * P::grad(k, d, r);
                    viscosity += (vel[j] - vi) * (k.visc_laplacian(r) * inv_rho[j]);
                };
                let count = neighbour_count[i];
                if count != OVERFLOW {
                    let range = i * MAX_NEIGHBOURS..i * MAX_NEIGHBOURS + count as usize;
                    for (&j, &r) in neighbours[range.clone()].iter().zip(&neighbour_r[range]) {
                        pair(j as usize, xi - pos[j as usize], r);
                    }
                } else {
                    // The same neighbours in the same order, found again.
                    grid.for_each_candidate(xi, |j| {
                        let d = xi - pos[j];
                        let r2 = d.length_squared();
                        if r2 < k.h2 && j != i {
                            pair(j, d, r2.sqrt());
                        }
                    });
                }
                if !near_wall(xi, domain, k.h) {
                    *a = g + m * pressure + (mu * m / ri) * viscosity;
                    return (a.length(), vi.length());
                }
                wall_grid.for_each_candidate(xi, |b| {
                    let d = xi - wall_pos[b];
                    let r2 = d.length_squared();
                    if r2 >= k.h2 {
                        return;
                    }
                    let r = r2.sqrt();
                    let pb = wall_p[b] / (wall_rho[b] * wall_rho[b]);
                    pressure += -(pi_term + pb) * P::grad(k, d, r);
                    // The walls are at rest: the same viscosity term with v_b = 0 is wall
                    // friction, weak enough at the fluid's ν that nothing sticks.
                    viscosity -= vi * (k.visc_laplacian(r) / wall_rho[b]);
                });
                *a = g + m * pressure + (mu * m / ri) * viscosity;
                (a.length(), vi.length())
            })
            .reduce(|| (0.0, 0.0), |x, y| (x.0.max(y.0), x.1.max(y.1)))
    }

    /// The substep the limits allow now: CFL `λ·h/(c0 + v_max)`, viscous `0.125·h²/ν`, force
    /// `0.25·√(h/a_max)` (Monaghan; PySPH).
    fn stable_dt(&self, a_max: f64, v_max: f64) -> f64 {
        let h = self.kernels.h;
        let mut dt = self.cfl * h / (self.sound_speed + v_max);
        if self.mu > 0.0 {
            dt = dt.min(0.125 * h * h * self.rest_density / self.mu);
        }
        if a_max > 0.0 {
            dt = dt.min(0.25 * (h / a_max).sqrt());
        }
        dt
    }

    pub fn max_speed(&self) -> f64 {
        self.vel
            .par_iter()
            .with_min_len(CHUNK)
            .map(|v| v.length())
            .reduce(|| 0.0, f64::max)
    }

    fn integrate(&mut self, dt: f64) {
        let d = self.domain;
        let rule = self.walls;
        let clamps: u64 = self
            .pos
            .par_iter_mut()
            .zip(self.vel.par_iter_mut())
            .zip(self.acc.par_iter())
            .with_min_len(CHUNK)
            .map(|((x, v), a)| {
                *v += *a * dt;
                *x += *v * dt;
                apply_walls(x, v, d, rule)
            })
            .sum();
        self.clamps += clamps;
    }

    /// Everything up to the forces for the current positions (density, pressures, forces);
    /// returns the largest acceleration and speed.
    pub fn evaluate(&mut self) -> (f64, f64) {
        match self.kernel {
            KernelSet::Wendland => self.evaluate_with::<Wendland>(),
            KernelSet::Spiky => self.evaluate_with::<Spiky>(),
            KernelSet::Muller => self.evaluate_with::<Muller>(),
        }
    }

    fn evaluate_with<P: KernelPair>(&mut self) -> (f64, f64) {
        self.sort();
        self.compute_density_pressure::<P>();
        self.compute_wall_pressure();
        self.compute_forces::<P>()
    }

    /// Advance to `t_end` in substeps. `max_substeps` bounds the work so a collapsing step size
    /// ends in an error instead of a hang.
    pub fn advance_to(&mut self, t_end: f64, max_substeps: u32) -> Result<u32, SimError> {
        let mut n = 0;
        while self.time < t_end - 1e-12 {
            if self.is_empty() {
                self.time = t_end;
                break;
            }
            let (a_max, v_max) = self.evaluate();
            let remaining = t_end - self.time;
            let limit = self
                .fixed_dt
                .unwrap_or_else(|| self.stable_dt(a_max, v_max));
            // Two equal steps rather than a long one and a sliver.
            let dt = if limit >= remaining {
                remaining
            } else if 2.0 * limit >= remaining {
                0.5 * remaining
            } else {
                limit
            };
            if dt.is_nan() || dt <= 0.0 || dt.is_infinite() {
                return Err(self.blow_up("the time step became zero or not a number".into()));
            }
            self.integrate(dt);
            self.time += dt;
            self.last_dt = dt;
            self.substeps += 1;
            self.substeps_particles += self.len() as u64;
            n += 1;
            if n > max_substeps {
                return Err(SimError::BlowUp {
                    time: self.time,
                    what: format!(
                        "a step needed more than sph.max_substeps = {max_substeps} substeps (dt {dt:.3e} s)"
                    ),
                    fix: "the fluid is moving far faster than expected: lower sph.sound_speed or raise sph.max_substeps; check sph.spacing and sph.gravity".into(),
                });
            }
        }
        Ok(n)
    }

    fn blow_up(&self, what: String) -> SimError {
        SimError::BlowUp {
            time: self.time,
            what,
            fix: "lower sph.cfl or sph.fixed_dt, raise sph.sound_speed (stiffness k = c0²), \
                  or use a larger sph.support (h) relative to sph.spacing (particle mass)"
                .into(),
        }
    }

    /// Stop on NaN/inf, a speed far above the speed of sound, or a density far from rest.
    pub fn check(&self) -> Result<(), SimError> {
        let finite = self
            .pos
            .par_iter()
            .zip(self.vel.par_iter())
            .all(|(x, v)| x.is_finite() && v.is_finite());
        if !finite {
            return Err(self.blow_up("a position or velocity became NaN or infinite".into()));
        }
        let v = self.max_speed();
        if v > MAX_MACH * self.sound_speed {
            return Err(self.blow_up(format!(
                "max speed {v:.3} m/s is over {MAX_MACH}× the speed of sound {:.3} m/s",
                self.sound_speed
            )));
        }
        let worst = self
            .density
            .par_iter()
            .map(|r| r / self.rest_density)
            .reduce(|| 1.0, f64::max);
        if worst > MAX_DENSITY_RATIO {
            return Err(self.blow_up(format!(
                "density reached {worst:.3} × the rest density (limit {MAX_DENSITY_RATIO})"
            )));
        }
        Ok(())
    }

    /// Σ ½·m·|v|², J per metre of depth.
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.mass * self.vel.iter().map(|v| v.length_squared()).sum::<f64>()
    }

    /// Σ m·v.
    pub fn momentum(&self) -> DVec2 {
        self.mass * self.vel.iter().copied().sum::<DVec2>()
    }

    /// Mean and max of |ρ/ρ0 − 1| over the particles.
    pub fn density_error(&self) -> (f64, f64) {
        if self.density.is_empty() {
            return (0.0, 0.0);
        }
        let (mut sum, mut max) = (0.0, 0.0f64);
        for r in &self.density {
            let e = (r / self.rest_density - 1.0).abs();
            sum += e;
            max = max.max(e);
        }
        (sum / self.density.len() as f64, max)
    }
}

/// The symmetric pressure term of particle i from j (per unit mass of j), with `d = x_i − x_j`
/// and `p/ρ²` of each: `−(p_i/ρ_i² + p_j/ρ_j²)·∇W(d)`. Swapping i and j negates it exactly (the
/// sum commutes and ∇W is odd), so pairs push equally and oppositely and momentum is conserved.
/// The solver's force pass computes the same expression inline.
pub fn pressure_pair(
    k: &Kernels,
    kind: KernelSet,
    d: DVec2,
    r: f64,
    pi_term: f64,
    pj_term: f64,
) -> DVec2 {
    let grad = match kind {
        KernelSet::Wendland => Wendland::grad(k, d, r),
        KernelSet::Spiky => Spiky::grad(k, d, r),
        KernelSet::Muller => Muller::grad(k, d, r),
    };
    -(pi_term + pj_term) * grad
}

/// A scene's choice of density kernel and pressure-gradient kernel, as a type: the hot passes are
/// compiled once per choice, with no per-pair dispatch on the scene's setting.
trait KernelPair {
    /// The density kernel at distance r < h (and r² = r·r, whichever the kernel wants).
    fn density(k: &Kernels, r2: f64, r: f64) -> f64;
    /// The gradient used for pressure at `d = x_i − x_j`, `r = |d|`.
    fn grad(k: &Kernels, d: DVec2, r: f64) -> DVec2;
}

struct Wendland;
struct Spiky;
/// Müller et al.: poly6 for density, spiky for the pressure gradient.
struct Muller;

impl KernelPair for Wendland {
    #[inline(always)]
    fn density(k: &Kernels, _r2: f64, r: f64) -> f64 {
        k.wendland(r)
    }
    #[inline(always)]
    fn grad(k: &Kernels, d: DVec2, r: f64) -> DVec2 {
        k.wendland_grad(d, r)
    }
}

impl KernelPair for Spiky {
    #[inline(always)]
    fn density(k: &Kernels, _r2: f64, r: f64) -> f64 {
        k.spiky(r)
    }
    #[inline(always)]
    fn grad(k: &Kernels, d: DVec2, r: f64) -> DVec2 {
        k.spiky_grad(d, r)
    }
}

impl KernelPair for Muller {
    #[inline(always)]
    fn density(k: &Kernels, r2: f64, _r: f64) -> f64 {
        k.poly6(r2)
    }
    #[inline(always)]
    fn grad(k: &Kernels, d: DVec2, r: f64) -> DVec2 {
        k.spiky_grad(d, r)
    }
}

/// The equation of state, copied out of the solver so parallel passes can use it.
#[derive(Debug, Clone, Copy)]
struct Eos {
    state: StateEquation,
    stiffness: f64,
    rest_density: f64,
    gamma: f64,
}

impl Eos {
    fn pressure(&self, rho: f64) -> f64 {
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
    fn density(&self, p: f64) -> f64 {
        match self.state {
            StateEquation::Tait => {
                self.rest_density * (p / self.stiffness + 1.0).powf(1.0 / self.gamma)
            }
            StateEquation::Linear => self.rest_density + p / self.stiffness,
        }
    }
}

/// Whether wall particles can lie within h of p (they sit outside the box, so only particles
/// within h of a wall have any): the others skip the wall search.
#[inline]
fn near_wall(p: DVec2, d: [f64; 4], h: f64) -> bool {
    p.x < d[0] + h || p.y < d[1] + h || p.x > d[2] - h || p.y > d[3] - h
}

fn density_w(k: &Kernels, kind: KernelSet, r2: f64) -> f64 {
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

/// Keep a particle in the box by the wall rule; returns 1 if the particle was outside.
fn apply_walls(x: &mut DVec2, v: &mut DVec2, d: [f64; 4], rule: WallRule) -> u64 {
    let mut hit = 0;
    for axis in 0..2 {
        let (lo, hi) = (d[axis], d[axis + 2]);
        let (wall, inward) = if x[axis] < lo {
            (lo, 1.0)
        } else if x[axis] > hi {
            (hi, -1.0)
        } else {
            continue;
        };
        hit = 1;
        match rule {
            WallRule::Reflect => {
                x[axis] = (2.0 * wall - x[axis]).clamp(lo, hi);
                v[axis] = -v[axis];
            }
            WallRule::NoSlip => {
                x[axis] = wall;
                *v = DVec2::ZERO;
            }
            // The boundary particles keep the fluid off the walls; this is only the safety net
            // that guarantees no particle ever leaves the box.
            WallRule::Slip | WallRule::Particles => {
                x[axis] = wall;
                if v[axis] * inward < 0.0 {
                    v[axis] = 0.0;
                }
            }
        }
    }
    hit
}
