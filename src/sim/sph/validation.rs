//! Experimental reference data and the measurement that compares the solver with it, shared by
//! the tests and `cargo bench --bench sph -- accuracy`.

use super::dim::{D2, Dim};
use super::solver::Solver;
use crate::scene::{self, Scene, SphBox};
use crate::sim::SimError;

/// The times T over which a front is scored against Martin & Moyce (the window: before
/// T = 1 the front has barely moved, after T = 3 the surge reaches the far wall in some setups).
pub const SCORED: std::ops::RangeInclusive<f64> = 1.0..=3.0;

/// Martin & Moyce (1952), collapse of a square column: front position Z = x/a against
/// T = t·√(g/a), as digitised in later papers (`../shared/reference/sph.md`).
pub const MARTIN_MOYCE: [(f64, f64); 18] = [
    (0.43, 1.11),
    (0.62, 1.22),
    (0.80, 1.44),
    (0.97, 1.67),
    (1.14, 1.89),
    (1.29, 2.11),
    (1.45, 2.33),
    (1.62, 2.56),
    (1.76, 2.78),
    (1.93, 3.00),
    (2.07, 3.22),
    (2.24, 3.44),
    (2.40, 3.67),
    (2.54, 3.89),
    (2.71, 4.11),
    (2.87, 4.33),
    (3.04, 4.56),
    (3.21, 4.78),
];

/// How the built-in dam break compares with the experiment over T ∈ [1, 3].
#[derive(Debug, Clone, Copy)]
pub struct DamBreakError {
    pub particles: usize,
    /// Largest |Z_sim/Z_exp − 1| of the rightmost particle.
    pub worst: f64,
    /// Mean |Z_sim/Z_exp − 1| of the rightmost particle.
    pub mean: f64,
    /// The same two for the 99th-percentile x.
    pub worst_p99: f64,
    pub mean_p99: f64,
}

/// A dam break's front at Martin & Moyce's times: (T, Z) of the rightmost particle and of the
/// 99th percentile of x.
#[derive(Debug, Clone)]
pub struct Fronts {
    pub particles: usize,
    pub max: Vec<(f64, f64)>,
    pub p99: Vec<(f64, f64)>,
}

/// The dam break the SPH peers were measured on (`../shared/peers/README.md`): a column
/// a = 0.5 m against the left wall of a tank 8a long and 2a high, `across` particles across the
/// column, with `solver` and the built-in dam break's other settings.
pub fn peers_dam_break(across: u32, solver: scene::SolverKind) -> scene::Sph {
    let mut c = Scene::load("sph-dam-break")
        .expect("the built-in scene is valid")
        .sph()
        .cloned()
        .expect("it is an SPH scene");
    let a = 0.5;
    c.domain = SphBox::d2([0.0, 0.0, 8.0 * a, 2.0 * a]);
    c.blocks = vec![SphBox::d2([0.0, 0.0, a, a])];
    c.spacing = a / across as f64;
    c.solver = solver;
    c
}

/// The 3D dam break SPlisHSPlasH was measured on (`../shared/peers/splishsplash_front3d.py`):
/// a column a × a (a = 0.5 m) spanning the whole width a of a tank 8a long and 1.5a high,
/// `across` particles across the column (across³ particles), DFSPH at support 2 (its 3D
/// support), wall friction 0.0025 (as `sph-dam-break-3d`), the built-in dam break's other
/// settings.
///
/// The friction is the 2D scenes' halved: in 3D the flow drags on the floor and both side
/// walls. Measured (x99 against Martin & Moyce, mean over T ∈ [1, 3], at 20 / 28 / 37 / 58
/// across): 0.005 lags by 5.76 / 4.27 / 3.40 / 2.13 %, by more as the run goes on (at 20
/// across −3.5 % at T = 1.1, −7.6 % at T = 2.9); none runs ahead by more as the resolution
/// rises, 2.19 / 3.02 / 3.79 % at 20 / 28 / 37 (rightmost particle 9–12 %); 0.0025 converges onto
/// the experiment, 2.94 / 1.84 / 1.02 / 0.45 %.
pub fn peers_dam_break_3d(across: u32) -> scene::Sph {
    let mut c = peers_dam_break(across, scene::SolverKind::Dfsph);
    c.wall_friction = 0.0025;
    let a = 0.5;
    c.domain = SphBox::d3([0.0, 0.0, 0.0, 8.0 * a, 1.5 * a, a]);
    c.blocks = vec![SphBox::d3([0.0, 0.0, 0.0, a, a, a])];
    c.support = 2.0;
    c.look = Some(scene::Look::Particles);
    c
}

/// The built-in dam break at `across` particles across its column in 2D, and the same column
/// as a 3D slab `layers` spacings deep between walls (the 3D scene's z walls give every particle
/// its full neighbourhood, and nothing drives motion along z): both at support 2 (3D DFSPH's)
/// and without wall friction, so the slab must reproduce the 2D front.
pub fn slab_and_flat(across: u32, layers: u32) -> (scene::Sph, scene::Sph) {
    let mut flat = Scene::load("sph-dam-break")
        .expect("the built-in scene is valid")
        .sph()
        .cloned()
        .expect("it is an SPH scene");
    let a = flat.blocks[0].size()[0];
    flat.spacing = a / across as f64;
    (flat.wall_friction, flat.support) = (0.0, 2.0);
    let mut slab = flat.clone();
    let depth = f64::from(layers) * flat.spacing;
    let ([x0, y0, _], [x1, y1, _]) = (flat.domain.min(), flat.domain.max());
    slab.domain = SphBox::d3([x0, y0, 0.0, x1, y1, depth]);
    slab.blocks = vec![SphBox::d3([x0, y0, 0.0, x0 + a, y0 + a, depth])];
    slab.look = Some(scene::Look::Particles);
    (flat, slab)
}

/// Run the built-in `sph-dam-break` at `spacing` (the front is the rightmost particle).
pub fn dam_break_error(spacing: f64) -> DamBreakError {
    let mut c = Scene::load("sph-dam-break")
        .expect("the built-in scene is valid")
        .sph()
        .cloned()
        .expect("it is an SPH scene");
    c.spacing = spacing;
    let f = dam_break_front::<D2>(&c).expect("the built-in dam break is stable");
    experiment_error(&f)
}

/// The error of `f` against Martin & Moyce.
pub fn experiment_error(f: &Fronts) -> DamBreakError {
    let (worst, mean) = front_error(&f.max, |k| MARTIN_MOYCE[k].1);
    let (worst_p99, mean_p99) = front_error(&f.p99, |k| MARTIN_MOYCE[k].1);
    DamBreakError {
        particles: f.particles,
        worst,
        mean,
        worst_p99,
        mean_p99,
    }
}

/// The front Z = x/a of a dam break set up by `c` (2D or 3D, `D`) at each of Martin & Moyce's
/// times T. The column is `c.blocks[0]`, against the left wall.
pub fn dam_break_front<D: Dim>(c: &scene::Sph) -> Result<Fronts, SimError> {
    dam_break_run::<D>(c).map(|run| run.fronts)
}

/// A finished dam-break run: its fronts, the solver as it ended (its work counters), and the
/// wall seconds of its steps alone (the front measurements apart).
pub struct DamBreakRun<D: Dim> {
    pub fronts: Fronts,
    pub solver: Solver<D>,
    pub wall: f64,
}

/// `dam_break_front`, keeping the solver and timing the steps.
pub fn dam_break_run<D: Dim>(c: &scene::Sph) -> Result<DamBreakRun<D>, SimError> {
    let a = c.blocks[0].size()[0];
    let x0 = c.domain.min()[0];
    let mut s = Solver::<D>::new(c);
    let (mut max, mut p99) = (Vec::new(), Vec::new());
    let mut xs = Vec::new();
    let mut wall = 0.0;
    for (t_star, _) in MARTIN_MOYCE {
        let t0 = std::time::Instant::now();
        s.advance_to(
            t_star * (a / c.gravity).sqrt(),
            c.max_substeps.saturating_mul(1000),
        )?;
        wall += t0.elapsed().as_secs_f64();
        s.check()?;
        xs.clear();
        xs.extend(s.fluid.pos.iter().map(|&p| D::xyz(p)[0] - x0));
        xs.sort_by(f64::total_cmp);
        let last = xs.len() - 1;
        max.push((t_star, xs[last] / a));
        p99.push((t_star, xs[(0.99 * last as f64).round() as usize] / a));
    }
    Ok(DamBreakRun {
        fronts: Fronts {
            particles: s.len(),
            max,
            p99,
        },
        solver: s,
        wall,
    })
}

/// Worst and mean |Z/Z_ref − 1| over T ∈ [1, 3], with `reference(k)` the reference Z at the
/// k-th of Martin & Moyce's times.
pub fn front_error(front: &[(f64, f64)], reference: impl Fn(usize) -> f64) -> (f64, f64) {
    let (mut worst, mut sum, mut n) = (0.0f64, 0.0, 0);
    for (k, &(t_star, z)) in front.iter().enumerate() {
        if SCORED.contains(&t_star) {
            let e = (z / reference(k) - 1.0).abs();
            worst = worst.max(e);
            sum += e;
            n += 1;
        }
    }
    (worst, sum / n.max(1) as f64)
}

/// The depth of rest-density fluid that the particles above height `y` would fill in a tank
/// whose floor is `area` (its width in 2D): each particle's volume `cell` (spacing² in 2D,
/// spacing³ in 3D) spread over a slab one spacing high around it.
/// ρ0·g times this is the weight above per unit width, the pressure hydrostatics asks for.
/// `heights` are the particles' y, sorted: those a half spacing or more above `y` count whole,
/// and only the row around `y` needs its share worked out (the average over substeps calls
/// this for every band particle of every substep, so one walk of all particles each time
/// would make it quadratic).
fn weight_depth(heights: &[f64], y: f64, spacing: f64, cell: f64, area: f64) -> f64 {
    let half = 0.5 * spacing;
    let (lo, hi) = (
        heights.partition_point(|&q| q <= y - half),
        heights.partition_point(|&q| q < y + half),
    );
    let row: f64 = heights[lo..hi]
        .iter()
        .map(|q| ((q + half - y) / spacing).clamp(0.0, 1.0))
        .sum();
    let above = (heights.len() - hi) as f64 + row;
    above * cell / area
}

/// The height of the top particle plus half a spacing: where the lattice put the surface.
fn top_surface<D: Dim>(pos: &[D::V], spacing: f64) -> f64 {
    pos.iter().map(|p| p[1]).fold(f64::MIN, f64::max) + 0.5 * spacing
}

/// A particle's volume at rest on the lattice, and the tank's floor area (its width in 2D).
fn cell_and_floor<D: Dim>(c: &scene::Sph) -> (f64, f64) {
    let (dx, size) = (c.spacing, c.domain.size());
    match D::N {
        3 => (dx * dx * dx, size[0] * size[2]),
        _ => (dx * dx, size[0]),
    }
}

/// Whether `p` is more than `margin` from every side wall (x, and z in 3D).
fn away_from_side_walls<D: Dim>(c: &scene::Sph, p: D::V, margin: f64) -> bool {
    let (lo, hi, p) = (c.domain.min(), c.domain.max(), D::xyz(p));
    let axes: &[usize] = if D::N == 3 { &[0, 2] } else { &[0] };
    axes.iter()
        .all(|&a| p[a] > lo[a] + margin && p[a] < hi[a] - margin)
}

/// The four depth bands of a resting tank now (away from the surface, the floor and the side
/// walls): per band Σp, Σ ρ0·g·(depth of the weight above) and Σ ρ0·g·(depth below the top
/// particle + half a spacing) over the particles in it.
fn band_sums<D: Dim>(c: &scene::Sph, s: &Solver<D>) -> [[f64; 3]; 4] {
    let (rho0, g, h) = (c.rest_density, c.gravity, s.params.h());
    let f = &s.fluid;
    let (cell, floor) = cell_and_floor::<D>(c);
    let depth = c.blocks[0].size()[1];
    let top = top_surface::<D>(&f.pos, c.spacing);
    let band = (depth - 4.0 * h) / 4.0;
    let mut heights: Vec<f64> = f.pos.iter().map(|p| p[1]).collect();
    heights.sort_by(f64::total_cmp);
    let mut sums = [[0.0; 3]; 4];
    for (k, sums) in sums.iter_mut().enumerate() {
        let (d0, d1) = (2.0 * h + k as f64 * band, 2.0 * h + (k + 1) as f64 * band);
        for i in 0..s.len() {
            let (y, d) = (f.pos[i][1], top - f.pos[i][1]);
            if d >= d0 && d < d1 && away_from_side_walls::<D>(c, f.pos[i], 2.0 * h) {
                sums[0] += f.pressure[i];
                sums[1] += rho0 * g * weight_depth(&heights, y, c.spacing, cell, floor);
                sums[2] += rho0 * g * d;
            }
        }
    }
    sums
}

/// The worst band's |Σp/Σρ0·g·d − 1|, against the weight above and against the depth below
/// the top particle.
fn band_errors(sums: &[[f64; 3]; 4]) -> (f64, f64) {
    let (mut worst, mut worst_geometric) = (0.0f64, 0.0f64);
    for [p, weight, geometric] in sums {
        if *weight > 0.0 {
            worst = worst.max((p / weight - 1.0).abs());
            worst_geometric = worst_geometric.max((p / geometric - 1.0).abs());
        }
    }
    (worst, worst_geometric)
}

/// How a resting tank compares with hydrostatics after settling.
#[derive(Debug, Clone, Copy)]
pub struct Hydrostatic {
    pub particles: usize,
    /// Worst |p̄/(ρ0·g·d̄) − 1| over four depth bands (away from the surface, the floor and the
    /// side walls), with p̄ the pressure averaged over every substep of the last second
    /// (weighted by the step: the impulse the fluid feels, what a gauge reads) and d the depth
    /// the fluid above would fill at rest density (its weight per unit width over ρ0·g:
    /// hydrostatics itself, wherever the particles put the surface).
    pub pressure_error: f64,
    /// The same with d measured from the top particle plus half a spacing. The particles of
    /// the top layer miss neighbours above, so they settle closer together than the spacing
    /// (DFSPH: 0.4 spacing lower) and this depth under-counts the weight above them.
    pub pressure_error_geometric: f64,
    /// The worst band of three instantaneous snapshots (the end of the run, 0.5 s and 1 s
    /// before it), against the weight above. A DFSPH step's pressure is whatever its solve
    /// needed to correct that step's compression, so one step's field scatters around the
    /// mean far more than WCSPH's.
    pub pressure_error_snapshot: f64,
    /// Largest |ρ/ρ0 − 1| below the surface layer.
    pub density_error: f64,
    /// Mean of max(ρ/ρ0 − 1, 0) over every particle: the measure DFSPH's tolerance bounds.
    pub density_error_mean: f64,
    /// Kinetic energy at a fifth of the settling time and at its end, J (per metre of depth in
    /// 2D).
    pub kinetic_early: f64,
    pub kinetic_late: f64,
    /// ρ0·g·H²/2 times the tank's width (its floor area in 3D): the column's potential energy
    /// scale.
    pub potential: f64,
}

/// Settle the fluid of `c` (one block filling the tank's width from the floor) for `seconds`
/// and measure pressure against the weight above, averaged over the last second and in three
/// snapshots of it. Frame ends alone do not average a DFSPH tank's pressure: the last steps of
/// a frame are shortened to land on its time, and a short step's solve stops with less
/// pressure (its compression is smaller): at 400 and 1,600 particles the frame ends' mean read
/// 0.6–2.5 % off where the substeps' read 0.7–1.5 %.
pub fn hydrostatic<D: Dim>(c: &scene::Sph, seconds: f64) -> Result<Hydrostatic, SimError> {
    let mut s = Solver::<D>::new(c);
    let frame = 0.02;
    let mut early = 0.0;
    let frames = (seconds / frame).ceil() as usize;
    let per_half_second = (0.5 / frame).round() as usize;
    let snapshots = [
        frames.saturating_sub(2 * per_half_second),
        frames.saturating_sub(per_half_second),
        frames,
    ];
    let mut snapshot = 0.0f64;
    let mut averaged = [[0.0; 3]; 4];
    for k in 1..=frames {
        // Over the last second every substep enters the average, weighted by its length.
        if k > snapshots[0] {
            s.advance_observed(k as f64 * frame, c.max_substeps, |s, dt| {
                for (total, now) in averaged.iter_mut().zip(&band_sums(c, s)) {
                    for (t, v) in total.iter_mut().zip(now) {
                        *t += dt * v;
                    }
                }
            })?;
        } else {
            s.advance_to(k as f64 * frame, c.max_substeps)?;
        }
        s.check()?;
        if k == frames / 5 {
            early = s.kinetic_energy();
        }
        if snapshots.contains(&k) {
            snapshot = snapshot.max(band_errors(&band_sums(c, &s)).0);
        }
    }
    let (worst, worst_geometric) = band_errors(&averaged);
    let late = s.kinetic_energy();
    let rho0 = c.rest_density;
    let f = &s.fluid;
    let floor = cell_and_floor::<D>(c).1;
    let depth = c.blocks[0].size()[1];
    let h = s.params.h();
    let top = top_surface::<D>(&f.pos, c.spacing);
    let density_error = (0..s.len())
        .filter(|&i| top - f.pos[i][1] > 2.0 * h)
        .map(|i| (f.density[i] / rho0 - 1.0).abs())
        .fold(0.0, f64::max);
    let density_error_mean = f
        .density
        .iter()
        .map(|r| (r / rho0 - 1.0).max(0.0))
        .sum::<f64>()
        / s.len() as f64;
    Ok(Hydrostatic {
        particles: s.len(),
        pressure_error: worst,
        pressure_error_geometric: worst_geometric,
        pressure_error_snapshot: snapshot,
        density_error,
        density_error_mean,
        kinetic_early: early,
        kinetic_late: late,
        potential: 0.5 * rho0 * c.gravity * depth * depth * floor,
    })
}
