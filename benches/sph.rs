//! SPH throughput, time to solution and accuracy, on the run a user makes.
//!
//!   cargo bench --bench sph                 per solver, the built-in dam-break block (column
//!                                           0.4 m in a 2.4 m × 0.8 m tank, walls included) at
//!                                           10k and 40k particles, the whole collapse to
//!                                           T = 3.2: particle-steps/s, simulated seconds per
//!                                           wall second, steps and solver iterations; then
//!                                           `peers3d` at 37 and 58 across (50,653 and 195,112
//!                                           particles)
//!   cargo bench --bench sph -- peers        the peers' dam break (a = 0.5 m, tank 8a × 2a,
//!                                           6,400 particles, to T = 3.2): wall time and front
//!                                           error (rightmost particle and 99th-percentile x)
//!                                           against Martin & Moyce, per solver
//!   cargo bench --bench sph -- peers3d [N…] the peers' 3D dam break (a = 0.5 m column across the
//!                                           whole width of a tank 8a × 1.5a × a, N particles
//!                                           across a, N³ particles; default 37 and 58): wall
//!                                           time, particle-steps/s and front error, DFSPH
//!   cargo bench --bench sph -- slab [N…]    a 3D slab of the dam break's column 4 spacings deep
//!                                           against the 2D run at the same spacing (default
//!                                           20, 40 and 80 across): front difference, x99 and max x
//!   cargo bench --bench sph -- hydrostatic3d
//!                                           a 3D resting tank at 0.025 and 0.0167 m: pressure
//!                                           against the weight above, worst depth band
//!   cargo bench --bench sph -- roofline     the dense rate of each kind of pair pass (the search,
//!                                           viscosity, density changes, pushes) at 2D 10k/40k and
//!                                           3D 50k/200k particles: what `pairs/s` is set against
//!   cargo bench --bench sph -- threshold    serial against parallel passes on small fluids
//!                                           (the size at which `par::PARALLEL_MIN` pays)
//!   cargo bench --bench sph -- accuracy     the built-in dam break's front error at several
//!                                           resolutions, per solver (slow: minutes)
//!   cargo bench --bench sph -- convergence [REF]
//!                                           the peers' dam break at 1.6k, 6.4k and 25.6k
//!                                           particles per solver: front error against the
//!                                           experiment and against a converged DFSPH run at
//!                                           REF particles across (default 320: 102,400
//!                                           particles; slow: tens of minutes)
//!
//! A particle-step is one particle through one (sub)step: neighbour search, densities, the
//! pressure solver's passes, forces and integration.

use std::time::Instant;

use splash::scene::{Scene, SolverKind, SphBox};
use splash::sim::sph::dim::{D2, D3, Dim};
use splash::sim::sph::roofline::Roofline;
use splash::sim::sph::solver::Solver;
use splash::sim::sph::validation::{
    Fronts, dam_break_front, dam_break_run, experiment_error, front_error, hydrostatic,
    peers_dam_break, peers_dam_break_3d, slab_and_flat,
};

const SOLVERS: [(SolverKind, &str); 2] =
    [(SolverKind::Wcsph, "wcsph"), (SolverKind::Dfsph, "dfsph")];

fn dam_break(particles: usize, solver: SolverKind) -> splash::scene::Sph {
    let mut c = Scene::load("sph-dam-break")
        .unwrap()
        .sph()
        .cloned()
        .unwrap();
    let a = c.blocks[0].size()[0];
    c.spacing = a / (particles as f64).sqrt();
    c.solver = solver;
    c
}

fn whole_run() {
    let threads = rayon::current_num_threads();
    println!(
        "SPH dam-break block, walls included, the whole collapse to T = 3.2 ({threads} threads, one run each; p-steps/s = particle-steps per second)"
    );
    println!(
        "{:>6} {:>9} {:>8} {:>13} {:>11} {:>8} {:>11} {:>11} {:>11} {:>11} {:>7}",
        "solver",
        "particles",
        "wall s",
        "p-steps/s",
        "sim s/s",
        "steps",
        "dens it",
        "div it",
        "pairs/s",
        "roofline",
        "share"
    );
    for particles in [10_000usize, 40_000] {
        for (solver, name) in SOLVERS {
            let c = dam_break(particles, solver);
            let a = c.blocks[0].size()[0];
            let t_end = 3.2 * (a / c.gravity).sqrt();
            let mut s = Solver::<D2>::new(&c);
            let t0 = Instant::now();
            s.advance_to(t_end, u32::MAX).unwrap();
            let wall = t0.elapsed().as_secs_f64();
            let p = &s.progress;
            let (pairs, roof) = pair_rates(&s, wall);
            println!(
                "{name:>6} {:>9} {wall:>8.2} {:>13.3e} {:>11.4} {:>8} {:>11.1} {:>11.1} {pairs:>11.3e} {roof:>11.3e} {:>6.1}%",
                s.len(),
                p.substeps_particles as f64 / wall,
                t_end / wall,
                p.substeps,
                p.density_iterations as f64 / p.substeps as f64,
                p.divergence_iterations as f64 / p.substeps as f64,
                100.0 * pairs / roof
            );
        }
    }
    // 3D: the peers' dam break at ~50k and ~200k particles.
    peers3d(&[37, 58]);
}

/// A finished run's pair evaluations per second, and the dense roofline's rate for the same mix
/// of kinds, measured now at the run's size and mean neighbour count.
fn pair_rates<D: Dim>(s: &Solver<D>, wall: f64) -> (f64, f64) {
    let e = &s.pair_evals;
    let neighbours = e.search as f64 / s.progress.substeps_particles.max(1) as f64;
    let roof = Roofline::measure::<D>(s.len(), neighbours.round() as usize);
    (e.total() as f64 / wall, roof.rate_for(e))
}

fn peers() {
    println!(
        "peers' dam break: a = 0.5 m, tank 8a x 2a, to T = 3.2 (t = 0.722 s), simulation only, {} threads",
        rayon::current_num_threads()
    );
    println!(
        "front error vs Martin & Moyce over T in [1, 3], mean (worst): rightmost particle, 99th-percentile x"
    );
    for across in [80u32] {
        for (solver, name) in SOLVERS {
            let c = peers_dam_break(across, solver);
            let t0 = Instant::now();
            let f = dam_break_front::<D2>(&c).unwrap();
            let wall = t0.elapsed().as_secs_f64();
            let e = experiment_error(&f);
            println!(
                "{name:>6} {:>6} particles  wall {wall:>7.2} s  max x {:>5.2} % ({:>5.2} %)  x99 {:>5.2} % ({:>5.2} %)",
                f.particles,
                100.0 * e.mean,
                100.0 * e.worst,
                100.0 * e.mean_p99,
                100.0 * e.worst_p99
            );
        }
    }
}

fn peers3d(across: &[u32]) {
    println!(
        "peers' 3D dam break: a = 0.5 m across the whole width of a tank 8a x 1.5a x a, to T = 3.2 (t = 0.722 s), DFSPH, support 2, walls included, {} threads",
        rayon::current_num_threads()
    );
    for &n in across {
        let c = peers_dam_break_3d(n);
        let t0 = Instant::now();
        let run = dam_break_run::<D3>(&c).unwrap();
        // The steps' wall apart, the rest of the run is the set-up and the front measurements.
        let (s, wall) = (&run.solver, run.wall);
        let setup = t0.elapsed().as_secs_f64() - wall;
        let (pairs, roof) = pair_rates(s, wall);
        let p = &s.progress;
        let e = experiment_error(&run.fronts);
        println!(
            "{n:>4} across {:>7} particles ({} wall)  set-up and fronts {setup:.2} s  steps {wall:.2} s  {} steps  {:.3e} particle-steps/s  {:.2} density iterations a step  {pairs:.3e} pair evaluations/s ({:.1} % of the dense roofline's {roof:.3e})  x99 {:.2} % ({:.2} %)  max x {:.2} % ({:.2} %)",
            s.len(),
            s.boundary.len(),
            p.substeps,
            p.substeps_particles as f64 / wall,
            p.density_iterations as f64 / p.substeps as f64,
            100.0 * pairs / roof,
            100.0 * e.mean_p99,
            100.0 * e.worst_p99,
            100.0 * e.mean,
            100.0 * e.worst
        );
    }
}

/// The 3D slab (four spacings deep) against the 2D dam break at the same spacing.
fn slab(across: &[u32]) {
    println!(
        "3D slab 4 spacings deep against the 2D dam break at the same spacing (support 2, no wall friction), DFSPH, front over T in [1, 3], mean (worst), {} threads",
        rayon::current_num_threads()
    );
    let pct = |(worst, mean): (f64, f64)| format!("{:.2} % ({:.2} %)", 100.0 * mean, 100.0 * worst);
    for &n in across {
        let (flat, slab) = slab_and_flat(n, 4);
        let t0 = Instant::now();
        let f2 = dam_break_front::<D2>(&flat).unwrap();
        let f3 = dam_break_front::<D3>(&slab).unwrap();
        println!(
            "{n:>4} across  2D {:>6} / 3D {:>7} particles  x99 {}  max x {}  ({:.1} s)",
            f2.particles,
            f3.particles,
            pct(front_error(&f3.p99, |k| f2.p99[k].1)),
            pct(front_error(&f3.max, |k| f2.max[k].1)),
            t0.elapsed().as_secs_f64()
        );
    }
}

/// A 3D resting tank, the 2D hydrostatic study's column (0.5 m, in a 0.5 m wide tank) as a cube:
/// pressure averaged over the last second against the weight above, worst of four depth bands.
fn hydrostatic_3d() {
    println!(
        "3D resting tank: a 0.5 m cube of fluid in a 0.5 m x 0.7 m x 0.5 m tank, gravity eased in over 0.5 s, 4 s, DFSPH, support 2, {} threads",
        rayon::current_num_threads()
    );
    for spacing in [0.025, 0.0167] {
        let mut c = dam_break(1600, SolverKind::Dfsph);
        c.domain = SphBox::d3([0.0, 0.0, 0.0, 0.5, 0.7, 0.5]);
        c.blocks = vec![SphBox::d3([0.0, 0.0, 0.0, 0.5, 0.5, 0.5])];
        (c.spacing, c.support, c.gravity_ramp, c.sound_speed) = (spacing, 2.0, 0.5, 0.0);
        c.look = Some(splash::scene::Look::Particles);
        let t0 = Instant::now();
        let r = hydrostatic::<D3>(&c, 4.0).unwrap();
        println!(
            "spacing {spacing} m  {:>6} particles  pressure vs weight above, worst band {:.2} %  interior density {:.3} %  ({:.0} s)",
            r.particles,
            100.0 * r.pressure_error,
            100.0 * r.density_error,
            t0.elapsed().as_secs_f64()
        );
    }
}

/// The dense rates of each kind of pair pass at the benches' sizes.
fn roofline() {
    println!(
        "dense pair arithmetic (no index lists, no grid), pair evaluations/s, {} threads",
        rayon::current_num_threads()
    );
    println!(
        "{:>3} {:>9} {:>10} {:>11} {:>11} {:>11} {:>11}",
        "dim", "particles", "neighbours", "search", "viscosity", "rate", "apply"
    );
    let row = |dim: &str, n: usize, k: usize, r: Roofline| {
        println!(
            "{dim:>3} {n:>9} {k:>10} {:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e}",
            r.search, r.viscosity, r.rate, r.apply
        )
    };
    for n in [10_000, 40_000] {
        row("2D", n, 28, Roofline::measure::<D2>(n, 28));
    }
    for n in [50_000, 200_000] {
        row("3D", n, 32, Roofline::measure::<D3>(n, 32));
    }
}

fn threshold() {
    let threads = rayon::current_num_threads();
    println!(
        "serial against parallel passes, {threads} threads: falling-square block, DFSPH, 0.2 s, best of 3 interleaved"
    );
    println!(
        "{:>9} {:>10} {:>10} {:>7}",
        "particles", "serial s", "parallel s", "ratio"
    );
    for across in [20u32, 25, 28, 30, 40, 50, 60, 80] {
        let mut c = Scene::load("sph-falling-square")
            .unwrap()
            .sph()
            .cloned()
            .unwrap();
        c.solver = SolverKind::Dfsph;
        c.spacing = c.blocks[0].size()[0] / across as f64;
        let time = |parallel| {
            let mut s = Solver::<D2>::new(&c);
            s.force_parallel(parallel);
            let t0 = Instant::now();
            s.advance_to(0.2, u32::MAX).unwrap();
            t0.elapsed().as_secs_f64()
        };
        let (mut serial, mut parallel) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..3 {
            serial = serial.min(time(false));
            parallel = parallel.min(time(true));
        }
        println!(
            "{:>9} {serial:>10.4} {parallel:>10.4} {:>6.2}x",
            across * across,
            serial / parallel
        );
    }
}

fn accuracy() {
    println!("built-in dam break, front Z = x/a against Martin & Moyce over T in [1, 3]");
    println!(
        "{:>6} {:>9} {:>10} {:>11} {:>11} {:>8}",
        "solver", "particles", "spacing m", "worst err", "mean err", "wall s"
    );
    for (solver, name) in SOLVERS {
        for particles in [400usize, 900, 1600, 3600, 6400] {
            let spacing = 0.4 / (particles as f64).sqrt();
            let t0 = Instant::now();
            let mut c = dam_break(particles, solver);
            c.spacing = spacing;
            let e = experiment_error(&dam_break_front::<D2>(&c).unwrap());
            println!(
                "{name:>6} {:>9} {spacing:>10.5} {:>10.1}% {:>10.1}% {:>8.1}",
                e.particles,
                100.0 * e.worst,
                100.0 * e.mean,
                t0.elapsed().as_secs_f64()
            );
        }
    }
}

fn convergence(reference: u32) {
    println!(
        "peers' dam break to T = 3.2, front error over T in [1, 3], mean (worst), {} threads",
        rayon::current_num_threads()
    );
    let run = |across: u32, solver: SolverKind| -> (Fronts, f64) {
        let t0 = Instant::now();
        let f = dam_break_front::<D2>(&peers_dam_break(across, solver)).unwrap();
        (f, t0.elapsed().as_secs_f64())
    };
    let (converged, wall) = run(reference, SolverKind::Dfsph);
    println!(
        "converged run: DFSPH, {} particles ({wall:.0} s)",
        converged.particles
    );
    println!(
        "{:>6} {:>9} {:>8} {:>17} {:>17} {:>17} {:>17}",
        "solver",
        "particles",
        "wall s",
        "max x vs exp",
        "x99 vs exp",
        "max x vs conv",
        "x99 vs conv"
    );
    let pct =
        |(worst, mean): (f64, f64)| format!("{:>6.2} ({:>5.2}) %", 100.0 * mean, 100.0 * worst);
    for (solver, name) in SOLVERS {
        for across in [40u32, 80, 160] {
            let (f, wall) = run(across, solver);
            let e = experiment_error(&f);
            println!(
                "{name:>6} {:>9} {wall:>8.1} {:>17} {:>17} {:>17} {:>17}",
                f.particles,
                pct((e.worst, e.mean)),
                pct((e.worst_p99, e.mean_p99)),
                pct(front_error(&f.max, |k| converged.max[k].1)),
                pct(front_error(&f.p99, |k| converged.p99[k].1)),
            );
        }
    }
}

/// The particle counts across given after the mode word at `k`, or `default` if none.
fn across_after(args: &[String], k: usize, default: &[u32]) -> Vec<u32> {
    let across: Vec<u32> = args[k + 1..]
        .iter()
        .filter_map(|v| v.parse().ok())
        .collect();
    if across.is_empty() {
        default.to_vec()
    } else {
        across
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let has = |w: &str| args.iter().any(|a| a == w);
    if let Some(k) = args.iter().position(|a| a == "convergence") {
        let reference = args.get(k + 1).and_then(|v| v.parse().ok()).unwrap_or(320);
        convergence(reference);
    } else if has("accuracy") {
        accuracy();
    } else if has("peers") {
        peers();
    } else if let Some(k) = args.iter().position(|a| a == "peers3d") {
        peers3d(&across_after(&args, k, &[37, 58]));
    } else if let Some(k) = args.iter().position(|a| a == "slab") {
        slab(&across_after(&args, k, &[20, 40, 80]));
    } else if has("hydrostatic3d") {
        hydrostatic_3d();
    } else if has("roofline") {
        roofline();
    } else if has("threshold") {
        threshold();
    } else {
        whole_run();
    }
}
