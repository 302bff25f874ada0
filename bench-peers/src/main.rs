//! splash's SPH against salva2d (dimforge, DFSPH) on the same dam-break block, same run.
//!
//!   cargo run --release -p splash-peers
//!
//! Both simulate the block of `sph-dam-break` (a 0.4 m square column in a 2.4 m × 0.8 m tank) at
//! the same particle spacing, from rest, for 0.02 s after a 0.005 s warm-up, each choosing its
//! own substeps (splash: CFL-limited WCSPH; salva2d: its CFL timestep manager with DFSPH). The
//! figure is particle-steps per second: particles × substeps / wall time.

use std::time::Instant;

use salva2d::LiquidWorld;
use salva2d::math::Vector;
use salva2d::object::interaction_groups::InteractionGroups;
use salva2d::object::{Boundary, Fluid};
use salva2d::solver::DFSPHSolver;
use splash::scene::Scene;
use splash::sim::sph::solver::Solver;

fn block(particles: usize) -> splash::scene::Sph {
    let mut c = Scene::load("sph-dam-break").unwrap().sph.unwrap();
    let a = c.blocks[0][2] - c.blocks[0][0];
    c.spacing = a / (particles as f64).sqrt();
    c
}

/// (particle-steps per second, wall seconds for the 0.02 s simulated).
fn splash_rate(c: &splash::scene::Sph) -> (f64, f64) {
    let mut s = Solver::new(c);
    s.advance_to(0.005, u32::MAX).unwrap();
    let n0 = s.progress.substeps_particles;
    let t0 = Instant::now();
    s.advance_to(0.025, u32::MAX).unwrap();
    let wall = t0.elapsed().as_secs_f64();
    ((s.progress.substeps_particles - n0) as f64 / wall, wall)
}

fn salva_world(c: &splash::scene::Sph) -> (LiquidWorld, usize) {
    let dx = c.spacing as f32;
    let r = dx / 2.0;
    // Kernel radius 4r = 2 spacings, SPlisHSPlasH's convention, which salva follows.
    let mut world = LiquidWorld::new(
        DFSPHSolver::<salva2d::kernel::CubicSplineKernel, salva2d::kernel::CubicSplineKernel>::new(
        ),
        r,
        2.0,
        1.0,
    );
    let b = c.blocks[0];
    let (nx, ny) = (
        ((b[2] - b[0]) / c.spacing).round() as usize,
        ((b[3] - b[1]) / c.spacing).round() as usize,
    );
    let mut fluid = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            fluid.push(Vector::new(
                b[0] as f32 + (i as f32 + 0.5) * dx,
                b[1] as f32 + (j as f32 + 0.5) * dx,
            ));
        }
    }
    let n = fluid.len();
    world.add_fluid(Fluid::new(
        fluid,
        r,
        c.rest_density as f32,
        InteractionGroups::default(),
    ));
    // Three layers of boundary particles around the tank, as splash's walls.
    let d = c.domain;
    let layers = 3;
    let (w, h) = (
        ((d[2] - d[0]) / c.spacing).round() as i64,
        ((d[3] - d[1]) / c.spacing).round() as i64,
    );
    let mut wall = Vec::new();
    for j in -layers..h + layers {
        for i in -layers..w + layers {
            if i < 0 || j < 0 || i >= w || j >= h {
                wall.push(Vector::new(
                    d[0] as f32 + (i as f32 + 0.5) * dx,
                    d[1] as f32 + (j as f32 + 0.5) * dx,
                ));
            }
        }
    }
    world.add_boundary(Boundary::new(wall, InteractionGroups::default()));
    (world, n)
}

fn salva_rate(c: &splash::scene::Sph) -> (f64, f64) {
    let (mut world, n) = salva_world(c);
    let g = Vector::new(0.0, -c.gravity as f32);
    world.step(0.005, &g);
    // The counters restart with every step: add them up.
    let mut substeps = 0;
    let t0 = Instant::now();
    for _ in 0..20 {
        world.step(0.001, &g);
        substeps += world.counters.nsubsteps;
    }
    let wall = t0.elapsed().as_secs_f64();
    ((n * substeps) as f64 / wall, wall)
}

/// Worst |Z/Z_exp − 1| of salva2d's dam-break front over T ∈ [1, 3] (front: rightmost particle).
fn salva_dam_break_error(c: &splash::scene::Sph) -> f64 {
    use splash::sim::sph::validation::MARTIN_MOYCE;
    let (mut world, _) = salva_world(c);
    let g = Vector::new(0.0, -c.gravity as f32);
    let a = c.blocks[0][2] - c.blocks[0][0];
    let (mut t, mut worst) = (0.0f64, 0.0f64);
    for (t_star, z) in MARTIN_MOYCE {
        let target = t_star * (a / c.gravity).sqrt();
        while t < target - 1e-9 {
            let dt = (target - t).min(0.001);
            world.step(dt as f32, &g);
            t += dt;
        }
        let front = world.fluids().as_slice()[0]
            .positions
            .iter()
            .map(|p| p.x as f64)
            .fold(0.0, f64::max);
        if (1.0..=3.0).contains(&t_star) {
            worst = worst.max((front / a / z - 1.0).abs());
        }
    }
    worst
}

fn main() {
    if std::env::args().any(|a| a == "accuracy") {
        println!("dam break front vs Martin & Moyce, worst error over T in [1, 3]");
        for particles in [400usize, 1600] {
            let c = block(particles);
            let ours = splash::sim::sph::validation::dam_break_error(c.spacing).worst;
            let theirs = salva_dam_break_error(&c);
            println!(
                "{particles:>6} particles: splash {:.1} %, salva2d {:.1} %",
                100.0 * ours,
                100.0 * theirs
            );
        }
        return;
    }
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    println!(
        "dam-break block from rest, 0.02 s; particle-steps/s (particles × substeps / s), \
         best of 3 interleaved runs (1 at 160k)"
    );
    println!("(DFSPH is incompressible and takes longer substeps, so the wall time for the same");
    println!(" simulated 0.02 s is shown too)");
    println!(
        "{:>9} {:>7} {:>14} {:>20} {:>7} {:>11} {:>11}",
        "particles",
        "threads",
        "splash WCSPH",
        "salva2d 0.11 DFSPH",
        "ratio",
        "splash s",
        "salva2d s"
    );
    for particles in [10_000usize, 40_000, 160_000] {
        // Shared machines only ever slow a run down: the best of a few interleaved repeats is
        // the fairest figure for both (one at 160k, where a salva2d run takes a minute).
        let repeats = if particles > 40_000 { 1 } else { 3 };
        for threads in [1, cores] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let c = block(particles);
            let (mut ours, mut our_wall) = (0.0f64, f64::INFINITY);
            let (mut theirs, mut their_wall) = (0.0f64, f64::INFINITY);
            for _ in 0..repeats {
                let (rate, wall) = pool.install(|| splash_rate(&c));
                (ours, our_wall) = (ours.max(rate), our_wall.min(wall));
                let (rate, wall) = pool.install(|| salva_rate(&c));
                (theirs, their_wall) = (theirs.max(rate), their_wall.min(wall));
            }
            println!(
                "{particles:>9} {threads:>7} {ours:>14.3e} {theirs:>20.3e} {:>6.2}x {our_wall:>11.2} {their_wall:>11.2}",
                ours / theirs
            );
        }
    }
}
