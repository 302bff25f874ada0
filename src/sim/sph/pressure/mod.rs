//! Pressure solvers behind one seam. Each takes the step after the neighbour search (lists,
//! densities) through to the moved particles: WCSPH from an equation of state in short substeps,
//! DFSPH by two Jacobi solves in steps set by the flow speed. A new solver (IISPH, PBF) is one
//! file here and one variant of `PressureSolver`.

pub mod dfsph;
pub mod wcsph;

use super::boundary::{Boundary, apply_walls};
use super::dim::{Dim, Vector};
use super::fluid::Fluid;
use super::grid::Grid;
use super::neighbours::{GradSums, Neighbours};
use super::par::{Exec, max_of};
use super::params::Params;
use crate::scene::SolverKind;

/// What a step of any solver works with besides the fluid: this step's neighbour lists and the
/// arrays every solver fills.
#[derive(Debug, Clone)]
pub struct Work<D: Dim> {
    pub grid: Grid,
    pub neighbours: Neighbours<D>,
    /// ρ/ρ0 of each particle at the step's start.
    pub ratio: Vec<f64>,
    /// Each particle's kernel-gradient sums (DFSPH's factor).
    pub grads: Vec<GradSums<D>>,
    /// Non-pressure (WCSPH: total) acceleration of each particle.
    pub acc: Vec<D::V>,
    pub exec: Exec,
    /// A stop request: an iterative solve ends at its next iteration, and the step it was in
    /// is thrown away (`Solver::advance_interruptible`), so one long solve does not hold the
    /// process after a signal.
    pub interrupt: crate::sim::Interrupt,
}

/// What one step did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepReport {
    pub dt: f64,
    pub density_iterations: u32,
    pub divergence_iterations: u32,
    /// The mean density error the density solve reached (fraction of ρ0).
    pub density_error: f64,
    /// The mean density change over the step the divergence solve reached (fraction of ρ0).
    pub divergence_error: f64,
    /// Particles the safety clamp put back in the box.
    pub clamps: u64,
    /// The step's passes over the fluid–fluid neighbour lists after the search.
    pub sweeps: Sweeps,
}

/// Passes over every fluid–fluid pair of the neighbour lists, by the arithmetic each does per
/// pair (the work counters of `Solver::pair_evals` and the roofline's kinds).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Sweeps {
    /// Viscosity: Morris's term with artificial viscosity (one dot product, one division).
    pub viscosity: u32,
    /// A density change: Σ (v_i − v_j)·∇W_ij.
    pub rate: u32,
    /// A symmetric push: Σ (a_i + a_j)·∇W_ij (DFSPH's velocity updates, WCSPH's pressure).
    pub apply: u32,
}

#[derive(Debug, Clone)]
pub enum PressureSolver<D: Dim> {
    Wcsph(wcsph::Wcsph<D>),
    Dfsph(dfsph::Dfsph<D>),
}

impl<D: Dim> PressureSolver<D> {
    pub fn new(kind: SolverKind) -> PressureSolver<D> {
        match kind {
            SolverKind::Wcsph => PressureSolver::Wcsph(wcsph::Wcsph::default()),
            SolverKind::Dfsph => PressureSolver::Dfsph(dfsph::Dfsph::default()),
        }
    }

    /// What a user changes when a run of this solver blows up.
    pub fn blow_up_fix(&self) -> &'static str {
        match self {
            PressureSolver::Wcsph(_) => wcsph::BLOW_UP_FIX,
            PressureSolver::Dfsph(_) => dfsph::BLOW_UP_FIX,
        }
    }

    /// The speed past which a run has blown up, `mach` times the solver's reference speed, and
    /// that bound in words.
    pub fn speed_bound(&self, p: &Params<D>, mach: f64) -> (f64, String) {
        match self {
            PressureSolver::Wcsph(_) => wcsph::speed_bound(p, mach),
            PressureSolver::Dfsph(_) => dfsph::speed_bound(p, mach),
        }
    }

    /// One step from the searched state at time `t`, no longer than `remaining` seconds (a
    /// step that would leave a sliver is split in two equal ones). `last_dt` is the previous
    /// step's length (0 at the start).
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
        match self {
            PressureSolver::Wcsph(s) => s.step(p, fluid, walls, work, t, remaining),
            PressureSolver::Dfsph(s) => s.step(p, fluid, walls, work, t, remaining, last_dt),
        }
    }
}

/// The step to take under `limit` with `remaining` seconds left: two equal steps rather than a
/// long one and a sliver.
pub fn fit(limit: f64, remaining: f64) -> f64 {
    if limit >= remaining {
        remaining
    } else if 2.0 * limit >= remaining {
        0.5 * remaining
    } else {
        limit
    }
}

/// The largest |v|.
pub fn max_speed<V: Vector>(vel: &[V], exec: Exec) -> f64 {
    let parts = exec.map_chunks(vel, |_, v| v.iter().map(|v| v.length()).fold(0.0, f64::max));
    max_of(&parts)
}

/// v += dt·a, the accelerations of `acc`.
pub fn kick<V: Vector>(vel: &mut [V], acc: &[V], dt: f64, exec: Exec) {
    exec.chunks(vel, |first, v| {
        for (k, v) in v.iter_mut().enumerate() {
            *v += acc[first + k] * dt;
        }
    });
}

/// x += dt·v, then the wall rule; returns how many particles the clamp put back.
pub fn advect<D: Dim>(
    fluid: &mut Fluid<D>,
    dt: f64,
    p: &Params<D>,
    walls: &Boundary<D>,
    exec: Exec,
) -> u64 {
    let (d, rule) = (&p.domain, walls.rule);
    let parts = exec.chunks2(&mut fluid.pos, &mut fluid.vel, |_, x, v| {
        x.iter_mut()
            .zip(v.iter_mut())
            .map(|(x, v)| {
                *x += *v * dt;
                apply_walls::<D>(x, v, d, rule)
            })
            .sum::<u64>()
    });
    parts.iter().sum()
}
