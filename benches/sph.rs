//! SPH throughput and accuracy.
//!
//!   cargo bench --bench sph                 particle-steps/s for 10k, 40k, 160k particles of the
//!                                           dam-break block, 1 and all threads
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

fn throughput(particles: usize, threads: usize) -> (f64, u64, f64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let c = dam_break(particles);
    let mut s = Solver::new(&c);
    pool.install(|| {
        // Warm up past the first substeps (caches, allocation), then measure the collapse.
        s.advance_to(0.005, 10_000_000).unwrap();
        let (n0, t_sim) = (s.substeps_particles, s.time);
        let t0 = Instant::now();
        s.advance_to(t_sim + 0.02, 10_000_000).unwrap();
        let secs = t0.elapsed().as_secs_f64();
        let steps = s.substeps_particles - n0;
        (steps as f64 / secs, steps / s.len() as u64, s.last_dt)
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
    println!("SPH dam-break block (Wendland, support 3 spacings, Tait), 0.02 s of the collapse");
    println!(
        "{:>9} {:>7} {:>16} {:>10} {:>10}",
        "particles", "threads", "particle-steps/s", "substeps", "dt s"
    );
    for particles in [10_000usize, 40_000, 160_000] {
        for threads in [1, cores] {
            let (rate, substeps, dt) = throughput(particles, threads);
            println!("{particles:>9} {threads:>7} {rate:>16.3e} {substeps:>10} {dt:>10.2e}");
        }
    }
}
