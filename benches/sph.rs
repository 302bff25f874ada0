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

const MARTIN_MOYCE: [(f64, f64); 18] = [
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

fn accuracy() {
    println!("dam break, front Z = x/a against Martin & Moyce over T in [1, 3]");
    println!(
        "{:>9} {:>10} {:>12} {:>12} {:>9}",
        "particles", "spacing m", "worst err", "mean |err|", "wall s"
    );
    for particles in [400usize, 900, 1600, 3600, 6400] {
        let c = dam_break(particles);
        let a = c.blocks[0][2] - c.blocks[0][0];
        let mut s = Solver::new(&c);
        let t0 = Instant::now();
        let (mut worst, mut sum, mut n) = (0.0f64, 0.0, 0);
        for (t_star, z) in MARTIN_MOYCE {
            s.advance_to(t_star * (a / c.gravity).sqrt(), 100_000_000)
                .unwrap();
            let front = s.pos.iter().map(|p| p.x).fold(0.0, f64::max) / a;
            if (1.0..=3.0).contains(&t_star) {
                let e = (front / z - 1.0).abs();
                worst = worst.max(e);
                sum += e;
                n += 1;
            }
        }
        println!(
            "{:>9} {:>10.5} {:>11.1}% {:>11.1}% {:>9.1}",
            s.len(),
            c.spacing,
            100.0 * worst,
            100.0 * sum / n as f64,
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
