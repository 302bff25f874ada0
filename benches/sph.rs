//! SPH throughput and accuracy.
//!
//!   cargo bench --bench sph                 particle-steps/s for 10k, 40k, 160k particles of the
//!                                           dam-break block, 1 and all threads (best and
//!                                           median of 5 repeats)
//!   cargo bench --bench sph -- accuracy     dam-break front error against Martin & Moyce at
//!                                           several resolutions (slow: minutes)
//!
//! A particle-step is one particle through one substep: neighbour search, density, pressures,
//! forces and integration.

use std::time::Instant;

use splash::scene::Scene;
use splash::sim::sph::solver::Solver;
use splash::sim::sph::validation::dam_break_error;

fn dam_break(particles: usize) -> splash::scene::Sph {
    let mut c = Scene::load("sph-dam-break").unwrap().sph.unwrap();
    let a = c.blocks[0][2] - c.blocks[0][0];
    c.spacing = a / (particles as f64).sqrt();
    c
}

/// Best of `REPEATS` runs of the same 0.02 s window of the collapse, each from a copy of the
/// warmed-up state: other tenants of a shared machine only ever slow a run down, so the fastest
/// repeat is the closest to what the code itself costs. The median shows the spread.
const REPEATS: usize = 5;

struct Rate {
    best: f64,
    median: f64,
    substeps: u64,
    dt: f64,
}

fn throughput(particles: usize, threads: usize) -> Rate {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let c = dam_break(particles);
    let mut warm = Solver::new(&c);
    pool.install(|| {
        // Warm up past the first substeps (caches, allocation), then measure the collapse.
        warm.advance_to(0.005, 10_000_000).unwrap();
        let mut rates = Vec::new();
        let mut last = (0, 0.0);
        for _ in 0..REPEATS {
            let mut s = warm.clone();
            let (n0, t_sim) = (s.substeps_particles, s.time);
            let t0 = Instant::now();
            s.advance_to(t_sim + 0.02, 10_000_000).unwrap();
            let secs = t0.elapsed().as_secs_f64();
            let steps = s.substeps_particles - n0;
            rates.push(steps as f64 / secs);
            last = (steps / s.len() as u64, s.last_dt);
        }
        rates.sort_by(f64::total_cmp);
        Rate {
            best: rates[REPEATS - 1],
            median: rates[REPEATS / 2],
            substeps: last.0,
            dt: last.1,
        }
    })
}

fn accuracy() {
    println!("dam break, front Z = x/a against Martin & Moyce over T in [1, 3]");
    println!(
        "{:>9} {:>10} {:>11} {:>11} {:>8}",
        "particles", "spacing m", "worst err", "mean err", "wall s"
    );
    for particles in [400usize, 900, 1600, 3600, 6400] {
        let spacing = 0.4 / (particles as f64).sqrt();
        let t0 = Instant::now();
        let e = dam_break_error(spacing);
        println!(
            "{:>9} {spacing:>10.5} {:>10.1}% {:>10.1}% {:>8.1}",
            e.particles,
            100.0 * e.worst,
            100.0 * e.mean,
            t0.elapsed().as_secs_f64()
        );
    }
}

fn main() {
    if std::env::args().any(|a| a == "accuracy") {
        accuracy();
        return;
    }
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    println!(
        "SPH dam-break block (Wendland, support 3 spacings, Tait), 0.02 s of the collapse, \
         best and median of {REPEATS}"
    );
    println!(
        "{:>9} {:>7} {:>13} {:>13} {:>10} {:>10}",
        "particles", "threads", "best steps/s", "median", "substeps", "dt s"
    );
    for particles in [10_000usize, 40_000, 160_000] {
        for threads in [1, cores] {
            let r = throughput(particles, threads);
            println!(
                "{particles:>9} {threads:>7} {:>13.3e} {:>13.3e} {:>10} {:>10.2e}",
                r.best, r.median, r.substeps, r.dt
            );
        }
    }
}
