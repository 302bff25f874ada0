//! Divergence-free SPH (Bender & Koschier 2015; TVCG 2017).
//!
//! After the neighbour search and densities of a step:
//! 1. the factor α_i = 1/(|Σ_j V∇W_ij + Σ_b Ψ_b∇W_ib|² + Σ_j |V∇W_ij|²) of each particle, from
//!    the gradient sums the neighbour search made;
//! 2. the divergence solve: Jacobi iterations of a velocity potential μ until the mean density
//!    change the velocities would make over a step is under `divergence_tolerance`;
//! 3. non-pressure accelerations (gravity, viscosity, wall friction), the step from the CFL
//!    condition on the spacing, and the velocity prediction v* = v + Δt·a; the accelerations
//!    are made in the divergence solve's first sweep (the same lists and velocities) and made
//!    again only if the solve iterates;
//! 4. the constant-density solve: relaxed Jacobi iterations of the pressure k = ρ0·p/ρ²,
//!    accelerated by a Chebyshev semi-iteration, until the mean predicted density error is
//!    under `density_tolerance` (at least `min_iterations`, at most `max_iterations`);
//! 5. positions x += Δt·v.
//!
//! Both solves start from half of the last step's values (warm start, as SPlisHSPlasH does).
//! Each Jacobi update is projected onto k ≥ 0 (no tension), so a particle at the free surface,
//! under-dense, lets its pressure fall to zero; the Chebyshev blend can overshoot below zero,
//! and a closing pass releases that. Walls enter the
//! densities, α and the density changes through the wall particles' Akinci volumes Ψ_b, and
//! push with the fluid particle's own pressure (pressure mirroring).
//!
//! The pair terms are exactly antisymmetric, so without walls and gravity momentum is kept.

use super::super::boundary::Boundary;
use super::super::dim::{Dim, Vector};
use super::super::fluid::Fluid;
use super::super::forces::{self, NonPressure};
use super::super::neighbours::{Block, GradSums, Neighbours, sum_pairs};
use super::super::par::{Exec, max_of, sum_of};
use super::super::params::Params;
use super::{StepReport, Sweeps, Work, advect, fit, kick, max_speed};

/// What a user changes when a DFSPH run blows up.
pub const BLOW_UP_FIX: &str = "lower sph.cfl or sph.fixed_dt, lower sph.density_tolerance or raise \
     sph.max_iterations, or use a larger sph.support (h) relative to sph.spacing";

#[derive(Debug, Clone)]
pub struct Dfsph<D: Dim> {
    factor: Vec<f64>,
    /// This iteration's increment of k (or μ).
    dk: Vec<f64>,
    /// The density solve's iterates before this iteration and before the last one, for the
    /// Chebyshev blend.
    now: Iterate<D>,
    before: Iterate<D>,
    /// This step's passes over the pairs, so far.
    sweeps: Sweeps,
}

impl<D: Dim> Default for Dfsph<D> {
    fn default() -> Self {
        Dfsph {
            factor: Vec::new(),
            dk: Vec::new(),
            now: Iterate::default(),
            before: Iterate::default(),
            sweeps: Sweeps::default(),
        }
    }
}

/// One iterate of the density solve: the pressures and the velocities they leave.
#[derive(Debug, Clone)]
struct Iterate<D: Dim> {
    kappa: Vec<f64>,
    vel: Vec<D::V>,
}

impl<D: Dim> Default for Iterate<D> {
    fn default() -> Self {
        Iterate {
            kappa: Vec::new(),
            vel: Vec::new(),
        }
    }
}

/// What the divergence solve did, and whether `Work::acc` already holds the non-pressure
/// accelerations for the velocities it ended with (their largest magnitude, if so).
struct Divergence {
    iterations: u32,
    error: f64,
    forces_max: Option<f64>,
}

/// Jacobi relaxation ω. With the support of 3 spacings a particle has ~28 neighbours, and the
/// plain update (ω = 1, SPlisHSPlasH's, whose 2D support is 2 spacings) diverged on the first
/// step of the dam break; ω = 0.7 diverged in the resting tank; 0.5 converges in both.
const RELAX: f64 = 0.5;

/// ω in 3D (support 2 spacings, ~33 neighbours). On the peers' 3D dam break at 24 across,
/// density iterations a step over the first 0.1 s: 9.84 at 0.5, 8.21 at 0.6, 7.03 at 0.7, and
/// at 0.8 the run blew up; the front moved by 0.02 points (x99 mean 2.30 → 2.32 %). 0.6 keeps
/// a margin below the blow-up; the resting tank (8,000 particles, 4 s) settles as at 0.5
/// (kinetic energy 7.6e-7 of the potential scale, pressure within 2.76 % against 2.93 %).
const RELAX_3D: f64 = 0.6;

/// ω for the dimension `D`.
fn relax<D: Dim>() -> f64 {
    if D::N == 3 { RELAX_3D } else { RELAX }
}

/// The share of the last step's density-solve pressure the next step starts from.
const WARM_START: f64 = 0.5;

/// ρ of the Chebyshev semi-iteration on the density solve (Wang 2015, for Jacobi-style
/// solvers): iterate k+1 is ω_(k+1)·(Jacobi's iterate − iterate k−1) + iterate k−1, with
/// ω_1 = 1, ω_2 = 2/(2 − ρ²), ω_(k+1) = 4/(4 − ρ²ω_k). It speeds up the long waves relaxed
/// Jacobi leaves for last. Measured on the peers' dam break at 6,400 particles: iterations a
/// step 5.67 without it, 3.62 / 3.26 / 3.94 at ρ = 0.8 / 0.9 / 0.95, the front unchanged; the
/// resting tank's averaged pressure stays within 0.8–1.2 % from 400 to 6,400 particles.
const CHEBYSHEV: f64 = 0.8;

/// The blend is dropped for the rest of a solve once an iteration's error exceeds this
/// multiple of the last one's. With far more neighbours than the default support gives (h = 6
/// spacings, ~113) ρ = 0.8 over-extrapolates and the falling square blew up within 0.8 s; a
/// guard at 1.0 (any growth) stops that but trips on the error's normal ups and downs (4.63
/// iterations a step on the dam break instead of 3.58), 1.5 stops it and costs nothing there.
const GUARD: f64 = 1.5;

impl<D: Dim> Dfsph<D> {
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        p: &Params<D>,
        fluid: &mut Fluid<D>,
        walls: &Boundary<D>,
        work: &mut Work<D>,
        t: f64,
        remaining: f64,
        last_dt: f64,
    ) -> StepReport {
        let exec = work.exec;
        let n = fluid.len();
        self.sweeps = Sweeps::default();
        self.factor.resize(n, 0.0);
        self.dk.resize(n, 0.0);
        let rho0 = p.rest_density;
        let ratio = &work.ratio;
        exec.chunks(&mut fluid.density, |first, rho| {
            for (k, r) in rho.iter_mut().enumerate() {
                *r = rho0 * ratio[first + k];
            }
        });
        self.compute_factor(p, work);

        // The divergence solve measures its error over the step about to be taken; its length
        // is not known before the solve, so the last step's (or the force limit's) stands in.
        let h = p.h();
        let dt_hint = if last_dt > 0.0 {
            last_dt
        } else {
            (0.25 * (h / p.gravity.length().max(1e-9)).sqrt()).min(remaining)
        };
        let forces = NonPressure::new(p, t);
        let divergence = self.divergence_solve(p, fluid, walls, work, &forces, dt_hint);
        let (divergence_iterations, divergence_error) = (divergence.iterations, divergence.error);
        let a_max = match divergence.forces_max {
            Some(a_max) => a_max,
            None => {
                self.sweeps.viscosity += u32::from(forces::viscous(p));
                forces::non_pressure(
                    p,
                    t,
                    &work.neighbours,
                    walls,
                    &fluid.pos,
                    &fluid.vel,
                    &work.ratio,
                    &mut work.acc,
                    exec,
                )
            }
        };
        let v_max = max_speed(&fluid.vel, exec);
        let limit = p.fixed_dt.unwrap_or_else(|| stable_dt(p, a_max, v_max));
        let dt = fit(limit, remaining);
        kick(&mut fluid.vel, &work.acc, dt, exec);

        let (density_iterations, density_error) = self.density_solve(p, fluid, work, dt);

        // Pressure for output: p = k·ρ²/ρ0.
        let (kappa, rho) = (&fluid.kappa, &fluid.density);
        exec.chunks(&mut fluid.pressure, |first, pr| {
            for (m, pr) in pr.iter_mut().enumerate() {
                let i = first + m;
                *pr = kappa[i] * rho[i] * rho[i] / rho0;
            }
        });
        let clamps = advect(fluid, dt, p, walls, exec);
        StepReport {
            dt,
            density_iterations,
            divergence_iterations,
            density_error,
            divergence_error,
            clamps,
            sweeps: self.sweeps,
        }
    }

    /// α_i = 1/(|Σ V∇W|² + Σ |V∇W|²) from the sums the neighbour search made.
    fn compute_factor(&mut self, p: &Params<D>, work: &Work<D>) {
        // An isolated particle (no gradient to push along) gets no pressure.
        let floor = 1e-9 / p.kernels.h2;
        let grads = &work.grads;
        work.exec.chunks(&mut self.factor, |first, f| {
            for (f, g) in f.iter_mut().zip(&grads[first..]) {
                let s = g.sum.length_squared() + g.sq;
                *f = if s > floor { 1.0 / s } else { 0.0 };
            }
        });
    }

    /// Make the velocity field divergence-free where the fluid is at or above rest density;
    /// returns the iterations, the error reached (mean Δt·Dρ/Dt/ρ0) and, when the first sweep's
    /// non-pressure accelerations in `work.acc` still hold, their largest magnitude.
    ///
    /// A step whose solve iterates throws those accelerations away and pays for the forces'
    /// own pass as well, one pass more than unfused; on the peers' dam break no step iterates
    /// (0.00 iterations per step), so the fusion saves a pass on every step there.
    fn divergence_solve(
        &mut self,
        p: &Params<D>,
        fluid: &mut Fluid<D>,
        walls: &Boundary<D>,
        work: &mut Work<D>,
        forces: &NonPressure<D>,
        dt: f64,
    ) -> Divergence {
        let (nb, exec, n) = (&work.neighbours, work.exec, fluid.len() as f64);
        // Warm start: half of the last step's potential.
        self.sweeps.apply += u32::from(warm_start(
            p,
            work,
            &mut fluid.vel,
            &mut fluid.kappa_v,
            &mut self.dk,
            0.5,
            1.0,
        ));
        let mut iterations = 0;
        let mut forces_max = None;
        loop {
            let (factor, ratio, vel, pos) = (&self.factor, &work.ratio, &fluid.vel, &fluid.pos);
            let grads = &work.grads;
            let rate = |block: &Block<D>, k: usize, i: usize, dk: &mut f64| -> f64 {
                if ratio[i] < 1.0 {
                    *dk = 0.0;
                    return 0.0;
                }
                let rate = density_rate(p, block, k, vel, grads[i].wall, vel[i]).max(0.0);
                *dk = rate * factor[i];
                rate
            };
            self.sweeps.rate += 1;
            let error = if iterations == 0 {
                self.sweeps.viscosity += u32::from(forces::viscous(p));
                // The first sweep reads the same lists and velocities as the non-pressure
                // forces: both in one pass. Mostly the solve stops here (the error after the
                // warm start is under the tolerance), and the forces' own pass is saved.
                let parts = exec.chunks2(&mut self.dk, &mut work.acc, |first, dk, acc| {
                    let block = nb.block(first);
                    let (mut err, mut a_max) = (0.0, 0.0f64);
                    for (k, (dk, a)) in dk.iter_mut().zip(acc.iter_mut()).enumerate() {
                        let i = first + k;
                        *a = forces.at(block, k, i, walls, pos, vel, ratio);
                        a_max = a_max.max(a.length());
                        err += rate(block, k, i, dk);
                    }
                    (err, a_max)
                });
                let (errors, maxima): (Vec<f64>, Vec<f64>) = parts.into_iter().unzip();
                forces_max = Some(max_of(&maxima));
                sum_of(&errors) * dt / n
            } else {
                let parts = exec.chunks(&mut self.dk, |first, dk| {
                    let block = nb.block(first);
                    let mut err = 0.0;
                    for (k, dk) in dk.iter_mut().enumerate() {
                        err += rate(block, k, first + k, dk);
                    }
                    err
                });
                sum_of(&parts) * dt / n
            };
            if error <= p.divergence_tolerance
                || iterations >= p.max_iterations
                || work.interrupt.requested()
            {
                return Divergence {
                    iterations,
                    error,
                    // Forces of the velocities the solve ends with: those of the first sweep
                    // only if it changed nothing since.
                    forces_max: forces_max.filter(|_| iterations == 0),
                };
            }
            self.sweeps.apply += 1;
            apply(
                p,
                nb,
                &work.grads,
                &mut fluid.vel,
                &mut fluid.kappa_v,
                &self.dk,
                1.0,
                exec,
            );
            iterations += 1;
        }
    }

    /// Correct the predicted velocities so the densities they lead to after `dt` are at rest;
    /// returns the iterations and the mean density error reached.
    fn density_solve(
        &mut self,
        p: &Params<D>,
        fluid: &mut Fluid<D>,
        work: &Work<D>,
        dt: f64,
    ) -> (u32, f64) {
        let (nb, exec, n) = (&work.neighbours, work.exec, fluid.len() as f64);
        // Warm start: half of the last step's pressure (all of it made a resting tank ring
        // up: kinetic energy grew to ~2 J/m within a second, where half lets it decay).
        self.sweeps.apply += u32::from(warm_start(
            p,
            work,
            &mut fluid.vel,
            &mut fluid.kappa,
            &mut self.dk,
            WARM_START,
            dt,
        ));
        let (inv_dt2, relax) = (1.0 / (dt * dt), relax::<D>());
        let mut iterations = 0;
        let mut omega = 1.0;
        let (mut blend, mut last_error) = (true, f64::INFINITY);
        loop {
            let (factor, ratio, vel, kappa) = (&self.factor, &work.ratio, &fluid.vel, &fluid.kappa);
            let grads = &work.grads;
            self.sweeps.rate += 1;
            let parts = exec.chunks(&mut self.dk, |first, dk| {
                let block = nb.block(first);
                let mut err = 0.0;
                for (k, dk) in dk.iter_mut().enumerate() {
                    let i = first + k;
                    let predicted =
                        ratio[i] + dt * density_rate(p, block, k, vel, grads[i].wall, vel[i]);
                    let residual = predicted - 1.0;
                    err += residual.max(0.0);
                    let ki = kappa[i];
                    *dk = (ki + relax * residual * factor[i] * inv_dt2).max(0.0) - ki;
                }
                err
            });
            let error = sum_of(&parts) / n;
            let done = error <= p.density_tolerance && iterations >= p.min_iterations;
            if done || iterations >= p.max_iterations || work.interrupt.requested() {
                // The error is the blended iterate's, measured before the closing pass; on
                // the dam break at 1,600 particles that pass moved it by −0.5 % on average
                // (4.70e-4 → 4.68e-4) and never above the tolerance.
                self.release_tension(p, fluid, work, dt);
                return (iterations, error);
            }
            blend &= error <= GUARD * last_error;
            last_error = error;
            // A solve that dropped the blend never reads its iterates again.
            if blend {
                let now = &mut self.now;
                now.kappa.clear();
                now.kappa.extend_from_slice(&fluid.kappa);
                now.vel.clear();
                now.vel.extend_from_slice(&fluid.vel);
            }
            self.sweeps.apply += 1;
            apply(
                p,
                nb,
                &work.grads,
                &mut fluid.vel,
                &mut fluid.kappa,
                &self.dk,
                dt,
                exec,
            );
            // The velocities are linear in k, so blending both keeps them consistent.
            omega = match iterations {
                0 => 1.0,
                1 => 2.0 / (2.0 - CHEBYSHEV * CHEBYSHEV),
                _ => 4.0 / (4.0 - CHEBYSHEV * CHEBYSHEV * omega),
            };
            if iterations > 0 && blend {
                let before = &self.before;
                exec.chunks2(&mut fluid.kappa, &mut fluid.vel, |first, kappa, vel| {
                    let (k0, v0) = (&before.kappa[first..], &before.vel[first..]);
                    for (m, (k, v)) in kappa.iter_mut().zip(vel.iter_mut()).enumerate() {
                        *k = omega * (*k - k0[m]) + k0[m];
                        *v = (*v - v0[m]) * omega + v0[m];
                    }
                });
            }
            std::mem::swap(&mut self.now, &mut self.before);
            iterations += 1;
        }
    }

    /// The Chebyshev blend extrapolates, so a particle whose Jacobi update was cut at k = 0
    /// (at the free surface) can end below it: tension. Set those k to 0 and take their push
    /// back out of the velocities (one pass, only when some k is negative).
    fn release_tension(&mut self, p: &Params<D>, fluid: &mut Fluid<D>, work: &Work<D>, dt: f64) {
        let mut any = false;
        for (dk, &k) in self.dk.iter_mut().zip(&fluid.kappa) {
            *dk = (-k).max(0.0);
            any |= *dk > 0.0;
        }
        if any {
            self.sweeps.apply += 1;
            apply(
                p,
                &work.neighbours,
                &work.grads,
                &mut fluid.vel,
                &mut fluid.kappa,
                &self.dk,
                dt,
                work.exec,
            );
        }
    }
}

/// Dρ_i/Dt / ρ0 = Σ_j V (v_i − v_j)·∇W_ij + Σ_b Ψ_b v_i·∇W_ib (the walls at rest), with
/// `wall` = Σ_b Ψ_b ∇W_ib from the search.
#[inline]
fn density_rate<D: Dim>(
    p: &Params<D>,
    block: &Block<D>,
    k: usize,
    vel: &[D::V],
    wall: D::V,
    vi: D::V,
) -> f64 {
    // Component by component: the dot product's parts are added once, after the sum.
    let fluid = sum_pairs(block.fluid(k), |q| (vi - vel[q.index()]) * q.grad());
    p.volume * fluid.component_sum() + vi.dot(wall)
}

/// Start a solve from `share` of the last step's `total` (k or μ): that much is applied to the
/// velocities again and becomes the new total. Whether it walked the pairs to do so.
fn warm_start<D: Dim>(
    p: &Params<D>,
    work: &Work<D>,
    vel: &mut [D::V],
    total: &mut [f64],
    dk: &mut [f64],
    share: f64,
    dt: f64,
) -> bool {
    let mut any = false;
    for (dk, t) in dk.iter_mut().zip(total.iter_mut()) {
        *dk = share * *t;
        *t = 0.0;
        any |= *dk != 0.0;
    }
    // Nothing to apply (the divergence solve of a step that did not iterate leaves μ at zero,
    // so on the peers' dam break this is every step): the pass would subtract zeros.
    if !any {
        return false;
    }
    apply(
        p,
        &work.neighbours,
        &work.grads,
        vel,
        total,
        dk,
        dt,
        work.exec,
    );
    true
}

/// v_i −= dt·(Σ_j V (dk_i + dk_j) ∇W_ij + Σ_b Ψ_b dk_i ∇W_ib), and total += dk.
#[allow(clippy::too_many_arguments)]
fn apply<D: Dim>(
    p: &Params<D>,
    nb: &Neighbours<D>,
    grads: &[GradSums<D>],
    vel: &mut [D::V],
    total: &mut [f64],
    dk: &[f64],
    dt: f64,
    exec: Exec,
) {
    let v = p.volume;
    exec.chunks2(vel, total, |first, vel, total| {
        let block = nb.block(first);
        for k in 0..vel.len() {
            let i = first + k;
            let di = dk[i];
            let fluid = sum_pairs(block.fluid(k), |q| q.grad() * (di + dk[q.index()]));
            vel[k] -= (fluid * v + grads[i].wall * di) * dt;
            total[k] += di;
        }
    });
}

/// The step the limits allow now: CFL `λ·spacing/max(v_max, v_top)` (SPlisHSPlasH's, on the
/// particle diameter, with the scene's expected top speed as a floor), the viscous limit and
/// the force limit `0.25·√(h/a_max)`. The floor plays the part of SPlisHSPlasH's largest step:
/// with the fluid at rest the CFL term alone allowed 10 ms steps, in which the Jacobi solves
/// left a resting tank ringing (kinetic energy ~1–10 J/m instead of decaying).
pub fn stable_dt<D: Dim>(p: &Params<D>, a_max: f64, v_max: f64) -> f64 {
    let mut dt = p.viscous_dt();
    let v = v_max.max(p.top_speed);
    if v > 0.0 {
        dt = dt.min(p.cfl * p.spacing / v);
    }
    if a_max > 0.0 {
        dt = dt.min(0.25 * (p.h() / a_max).sqrt());
    }
    dt
}

/// DFSPH has no speed of sound: a run has blown up past `mach` times the default WCSPH one,
/// c0 = 10 × the expected top speed.
pub fn speed_bound<D: Dim>(p: &Params<D>, mach: f64) -> (f64, String) {
    let bound = mach * 10.0;
    (
        bound * p.top_speed,
        format!("{bound}× the expected top speed {:.3} m/s", p.top_speed),
    )
}
