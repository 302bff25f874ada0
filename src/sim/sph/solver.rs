//! The SPH solver: the fluid's particles, the walls, the step's neighbour lists, and a pressure
//! solver behind the `PressureSolver` seam.
//!
//! One step: sort the particles into the neighbour grid (and reorder their arrays by cell),
//! build the neighbour lists and densities once, then hand the step to the pressure solver
//! (WCSPH or DFSPH), which chooses its length and moves the particles. Every per-particle pass
//! runs over fixed blocks (in parallel for large fluids, see `par`); each particle's sums run
//! over its neighbours in cell order, so results are bit-identical for any thread count.

use std::ops::RangeInclusive;

use serde::{Deserialize, Serialize};

use super::boundary::Boundary;
use super::dim::{Aabb, Dim, Vector, for_each_lattice_point};
use super::fluid::{self, Fluid};
use super::grid::Grid;
use super::neighbours::{GradSums, Neighbours};
use super::par::Exec;
use super::params::{Muller, Params, Spiky, Wendland, density_w};
use super::pressure::{PressureSolver, StepReport, Work, max_speed};
use super::roofline::PairEvals;
use crate::scene::{self, KernelSet, SolverKind};
use crate::sim::{Interrupt, SimError, StateError};

pub use super::boundary::GRID_REACH;

/// The guard's limits: beyond these the run stops (SPH keeps density within about 1 % of rest
/// and speeds well below the speed of sound).
const MAX_DENSITY_RATIO: f64 = 1.5;
const MAX_MACH: f64 = 2.0;

/// Time, counters, and the solver figures of the current frame: what besides the particles a
/// checkpoint has to carry.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    pub time: f64,
    pub substeps: u64,
    /// Particle updates done (particles × substeps).
    pub substeps_particles: u64,
    pub last_dt: f64,
    /// Neighbour-grid builds (one per substep).
    pub grid_builds: u64,
    /// Particles put back inside the box by the safety clamp.
    pub clamps: u64,
    /// Density and divergence solve iterations, all steps.
    pub density_iterations: u64,
    pub divergence_iterations: u64,
    /// Since the last `take_window`.
    pub window: Window,
}

/// Solver figures summed or maximised over the steps since the window was last taken.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Window {
    pub steps: u32,
    pub density_iterations: u32,
    pub divergence_iterations: u32,
    /// Largest mean density error a density solve ended with.
    pub density_error: f64,
    /// Largest mean density change a divergence solve ended with.
    pub divergence_error: f64,
    pub closed: bool,
}

#[derive(Debug, Clone)]
pub struct Solver<D: Dim> {
    pub params: Params<D>,
    pub fluid: Fluid<D>,
    pub progress: Progress,
    pub boundary: Boundary<D>,
    /// Pair evaluations by kind since the solver was made (a work counter for the benches,
    /// not part of the saved state).
    pub pair_evals: PairEvals,
    work: Work<D>,
    pressure: PressureSolver<D>,
    scratch: fluid::Scratch<D>,
    /// Parallel passes forced on or off whatever the size (`cargo bench --bench sph --
    /// threshold` measures where they pay); None: `Exec::for_len`.
    parallel: Option<bool>,
}

/// The solver's dynamic state, borrowed for saving.
#[derive(Serialize)]
#[serde(bound = "")]
pub struct StateRef<'a, D: Dim> {
    fluid: &'a Fluid<D>,
    progress: &'a Progress,
}

/// The same, owned, for restoring (and, in tests, for saving edited).
#[derive(Deserialize, Serialize)]
#[serde(bound = "")]
pub struct State<D: Dim> {
    pub fluid: Fluid<D>,
    pub progress: Progress,
}

impl<D: Dim> State<D> {
    pub fn time(&self) -> f64 {
        self.progress.time
    }
}

impl Progress {
    /// The figures a step reads or extends are finite and not negative.
    fn check(&self) -> Result<(), StateError> {
        let w = &self.window;
        for (name, x) in [
            ("time", self.time),
            ("last step", self.last_dt),
            ("density error", w.density_error),
            ("divergence error", w.divergence_error),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(StateError(format!(
                    "the saved SPH {name} is {x:?}; a run keeps it finite and ≥ 0"
                )));
            }
        }
        Ok(())
    }
}

impl<D: Dim> Solver<D> {
    /// The solver of a scene whose `sph.domain` has `D`'s dimension.
    pub fn new(cfg: &scene::Sph) -> Solver<D> {
        let params = Params::new(cfg);
        let boundary = Boundary::new(&params, &cfg.layout(), cfg.walls);
        let dx = cfg.spacing;
        let mut fluid = Fluid::default();
        for b in &cfg.blocks {
            let n = scene::block_lattice(b, dx).map(|n| n as usize);
            let lo = b.min();
            for_each_lattice_point(n, |i, j, k| {
                let ijk = [i, j, k];
                let p = D::from_xyz(std::array::from_fn(|a| lo[a] + (ijk[a] as f64 + 0.5) * dx));
                fluid.push(p, D::V::ZERO, cfg.rest_density);
            });
        }
        let grid = Grid::subdivided::<D>(params.h(), GRID_REACH, boundary.min, boundary.max);
        Solver {
            work: Work {
                grid,
                neighbours: Neighbours::default(),
                ratio: Vec::new(),
                grads: Vec::new(),
                acc: Vec::new(),
                exec: Exec::for_len(fluid.len()),
                interrupt: Default::default(),
            },
            pressure: PressureSolver::new(cfg.solver),
            parallel: None,
            params,
            fluid,
            progress: Progress::default(),
            pair_evals: PairEvals::default(),
            boundary,
            scratch: fluid::Scratch::default(),
        }
    }

    pub fn state(&self) -> StateRef<'_, D> {
        StateRef {
            fluid: &self.fluid,
            progress: &self.progress,
        }
    }

    /// Restore a saved state of the same scene, checked as a scene is: `particles` is how many
    /// the scene can hold, every value must be finite and inside the box, no neighbour cell
    /// more crowded than the density guard allows (the search would be quadratic in it), and
    /// the guard itself must pass, as it did when the state was saved.
    pub fn restore(
        &mut self,
        s: State<D>,
        particles: RangeInclusive<usize>,
    ) -> Result<(), StateError> {
        s.fluid.check_lengths()?;
        let n = s.fluid.len();
        if !particles.contains(&n) {
            return Err(StateError(format!(
                "the saved state has {n} SPH particles; this scene holds {} to {} (its sph.blocks at sph.spacing, and what its emitter adds)",
                particles.start(),
                particles.end()
            )));
        }
        s.fluid.check_values(&self.params.domain)?;
        s.progress.check()?;
        self.check_crowding(&s.fluid.pos)?;
        self.guard(&s.fluid)
            .map_err(|e| StateError(format!("the saved state fails the run's guard: {e}")))?;
        self.fluid = s.fluid;
        self.progress = s.progress;
        Ok(())
    }

    /// The most particles one neighbour cell can hold in a state the guard passed, twice over
    /// (particles move for a step after their densities are taken). Particles sharing a cell of
    /// h/`GRID_REACH` are within its diagonal of each other, so each of k of them has a density
    /// of at least k·m·W(diagonal), which the guard bounds by `MAX_DENSITY_RATIO`·ρ0.
    pub fn crowding_limit(&self) -> usize {
        let p = &self.params;
        let diagonal = D::CELL_DIAGONAL * p.h() / GRID_REACH as f64;
        let w = density_w(&p.kernels, p.kernel, diagonal * diagonal);
        let most = 2.0 * MAX_DENSITY_RATIO * p.rest_density / (p.mass * w);
        most.ceil().max(1.0) as usize
    }

    /// Refuse particles piled into one cell: the neighbour search of k particles in a cell is
    /// k², so 200,000 particles at one point would take hours and all memory.
    fn check_crowding(&mut self, pos: &[D::V]) -> Result<(), StateError> {
        let limit = self.crowding_limit();
        let grid = &mut self.work.grid;
        grid.build::<D>(pos, false);
        let most = grid.most_in_a_cell();
        if most > limit {
            return Err(StateError(format!(
                "the saved state has {most} SPH particles in one neighbour cell ({} m wide); the density guard allows at most {limit}",
                grid.cell
            )));
        }
        Ok(())
    }

    pub fn solver_kind(&self) -> SolverKind {
        self.params.solver
    }

    pub fn time(&self) -> f64 {
        self.progress.time
    }

    pub fn len(&self) -> usize {
        self.fluid.len()
    }

    pub fn is_empty(&self) -> bool {
        self.fluid.is_empty()
    }

    pub fn spacing(&self) -> f64 {
        self.params.spacing
    }

    pub fn domain(&self) -> Aabb<D::V> {
        self.params.domain
    }

    pub fn wall_particles(&self) -> &[D::V] {
        &self.boundary.pos
    }

    pub fn add_particle(&mut self, p: D::V, v: D::V) {
        self.fluid.push(p, v, self.params.rest_density);
    }

    /// Acceleration of particle i from the last step (non-pressure and, for WCSPH, pressure;
    /// in the current cell order).
    pub fn acc_of(&self, i: usize) -> D::V {
        self.work.acc[i]
    }

    /// Run the passes in parallel (or not) whatever the fluid's size, for measuring where
    /// parallel passes pay; the results are the same either way.
    pub fn force_parallel(&mut self, parallel: bool) {
        self.parallel = Some(parallel);
    }

    /// Sort into the grid, reorder the particles by cell, and build the neighbour lists,
    /// densities and gradient sums.
    pub fn search(&mut self) {
        let n = self.fluid.len();
        let exec = match self.parallel {
            Some(parallel) => Exec { parallel },
            None => Exec::for_len(n),
        };
        self.work.exec = exec;
        self.work.grid.build::<D>(&self.fluid.pos, exec.parallel);
        self.progress.grid_builds += 1;
        // The grid's cell ranges index the sorted order, which the arrays now follow.
        self.fluid.reorder(&self.work.grid, &mut self.scratch);
        self.work.ratio.resize(n, 1.0);
        self.work.acc.resize(n, D::V::ZERO);
        self.work.grads.resize(n, GradSums::default());
        // The search is compiled once per kernel pair; the scene's choice picks the copy.
        let build = match self.params.kernel {
            KernelSet::Wendland => Neighbours::build::<Wendland>,
            KernelSet::Spiky => Neighbours::build::<Spiky>,
            KernelSet::Muller => Neighbours::build::<Muller>,
        };
        let w = &mut self.work;
        build(
            &mut w.neighbours,
            &self.params,
            &w.grid,
            &self.fluid.pos,
            &self.boundary,
            &mut w.ratio,
            &mut w.grads,
            exec,
        );
    }

    /// One step of the pressure solver, no longer than `remaining`.
    pub fn step(&mut self, remaining: f64) -> StepReport {
        self.search();
        let r = self.pressure.step(
            &self.params,
            &mut self.fluid,
            &self.boundary,
            &mut self.work,
            self.progress.time,
            remaining,
            self.progress.last_dt,
        );
        self.pair_evals
            .add_step(self.work.neighbours.pairs, r.sweeps);
        let pr = &mut self.progress;
        pr.clamps += r.clamps;
        pr.density_iterations += r.density_iterations as u64;
        pr.divergence_iterations += r.divergence_iterations as u64;
        let w = &mut pr.window;
        if w.closed {
            *w = Window::default();
        }
        w.steps += 1;
        w.density_iterations += r.density_iterations;
        w.divergence_iterations += r.divergence_iterations;
        w.density_error = w.density_error.max(r.density_error);
        w.divergence_error = w.divergence_error.max(r.divergence_error);
        r
    }

    /// Advance to `t_end` in substeps. `max_substeps` bounds the work so a collapsing step size
    /// ends in an error instead of a hang.
    pub fn advance_to(&mut self, t_end: f64, max_substeps: u32) -> Result<u32, SimError> {
        self.advance_observed(t_end, max_substeps, |_, _| {})
    }

    /// `advance_to`, ending early with `SimError::Interrupted` once `interrupt` is requested.
    pub fn advance_interruptible(
        &mut self,
        t_end: f64,
        max_substeps: u32,
        interrupt: &Interrupt,
    ) -> Result<u32, SimError> {
        self.advance_loop(t_end, max_substeps, |_, _| {}, interrupt)
    }

    /// `advance_to`, calling `observe(self, dt)` after every substep (validation averages
    /// over substeps with it).
    pub fn advance_observed(
        &mut self,
        t_end: f64,
        max_substeps: u32,
        observe: impl FnMut(&Solver<D>, f64) + Send,
    ) -> Result<u32, SimError> {
        self.advance_loop(t_end, max_substeps, observe, &Interrupt::default())
    }

    /// The substeps to `t_end`, run on a thread of the pool, so their parallel passes are the
    /// pool's own joins: called from outside it, each pass (tens a substep) was handed over
    /// and waited for through the kernel, and a third of a 2D render's samples were that
    /// (rayon's sleep and wake-ups, `perf record` on the dam break). Measured at 1280×720
    /// (`--stats`, before / after, two runs each): falling square 44.1 / 75.2 and 57.2 / 83.3
    /// frames/s, dam break 54.3 / 74.1 and 49.2 / 62.3, emitter 76.1 / 94.3 and 69.0 / 103.6.
    fn advance_loop(
        &mut self,
        t_end: f64,
        max_substeps: u32,
        observe: impl FnMut(&Solver<D>, f64) + Send,
        interrupt: &Interrupt,
    ) -> Result<u32, SimError> {
        rayon::scope(|_| self.substeps(t_end, max_substeps, observe, interrupt))
    }

    fn substeps(
        &mut self,
        t_end: f64,
        max_substeps: u32,
        mut observe: impl FnMut(&Solver<D>, f64),
        interrupt: &Interrupt,
    ) -> Result<u32, SimError> {
        let mut n = 0;
        self.work.interrupt = interrupt.clone();
        while self.progress.time < t_end - 1e-12 {
            if interrupt.requested() {
                return Err(SimError::Interrupted {
                    time: self.progress.time,
                });
            }
            if self.is_empty() {
                self.progress.time = t_end;
                break;
            }
            let r = self.step(t_end - self.progress.time);
            // A solve cut short by a stop request: the step is not the method's, and the run
            // ends here (nothing is drawn or saved of it).
            if interrupt.requested() {
                return Err(SimError::Interrupted {
                    time: self.progress.time,
                });
            }
            let dt = r.dt;
            if dt.is_nan() || dt <= 0.0 || dt.is_infinite() {
                return Err(self.blow_up("the time step became zero or not a number".into()));
            }
            let pr = &mut self.progress;
            pr.time += dt;
            pr.last_dt = dt;
            pr.substeps += 1;
            pr.substeps_particles += self.fluid.len() as u64;
            observe(self, dt);
            n += 1;
            if n > max_substeps {
                // A fluid that went wrong says so first (the guard runs only once a frame).
                // Otherwise it is no blow-up: the step needs more substeps than allowed, at
                // the present substep about this many.
                self.check()?;
                let left = ((t_end - self.progress.time) / dt).ceil().max(0.0);
                return Err(SimError::TooManySubsteps {
                    time: self.progress.time,
                    key: "sph.max_substeps",
                    max: max_substeps as u64,
                    needed: n as f64 + left,
                    dt,
                });
            }
        }
        Ok(n)
    }

    /// Close the current window of solver figures: the next step starts a new one.
    pub fn close_window(&mut self) -> Window {
        self.progress.window.closed = true;
        self.progress.window
    }

    fn blow_up(&self, what: String) -> SimError {
        let fix = self.pressure.blow_up_fix();
        SimError::BlowUp {
            time: self.progress.time,
            what,
            fix: fix.into(),
        }
    }

    /// Stop on NaN/inf, a speed far above the speed of sound, or a density far from rest.
    pub fn check(&self) -> Result<(), SimError> {
        self.guard(&self.fluid)
    }

    /// `check` of the particles `f`.
    fn guard(&self, f: &Fluid<D>) -> Result<(), SimError> {
        let finite = f
            .pos
            .iter()
            .zip(&f.vel)
            .all(|(x, v)| x.is_finite() && v.is_finite());
        if !finite {
            return Err(self.blow_up("a position or velocity became NaN or infinite".into()));
        }
        let v = max_speed(&f.vel, Exec::for_len(f.len()));
        let (bound, what) = self.pressure.speed_bound(&self.params, MAX_MACH);
        if v > bound {
            return Err(self.blow_up(format!("max speed {v:.3} m/s is over {what}")));
        }
        let worst = f
            .density
            .iter()
            .map(|r| r / self.params.rest_density)
            .fold(1.0, f64::max);
        if worst > MAX_DENSITY_RATIO {
            return Err(self.blow_up(format!(
                "density reached {worst:.3} × the rest density (limit {MAX_DENSITY_RATIO})"
            )));
        }
        Ok(())
    }

    pub fn max_speed(&self) -> f64 {
        max_speed(&self.fluid.vel, Exec::for_len(self.fluid.len()))
    }

    /// Σ ½·m·|v|², J (per metre of depth in 2D).
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.params.mass
            * self
                .fluid
                .vel
                .iter()
                .map(|v| v.length_squared())
                .sum::<f64>()
    }

    /// Σ m·v.
    pub fn momentum(&self) -> D::V {
        self.fluid.vel.iter().copied().sum::<D::V>() * self.params.mass
    }

    /// Mean and max of |ρ/ρ0 − 1| over the particles.
    pub fn density_error(&self) -> (f64, f64) {
        let d = &self.fluid.density;
        if d.is_empty() {
            return (0.0, 0.0);
        }
        let (mut sum, mut max) = (0.0, 0.0f64);
        for r in d {
            let e = (r / self.params.rest_density - 1.0).abs();
            sum += e;
            max = max.max(e);
        }
        (sum / d.len() as f64, max)
    }
}
