//! Height-field update throughput, in cells per second, beside a plain memory copy measured in
//! the same run (the update is memory-bound: per cell it reads u and v and writes u' and v).
//!
//!   cargo bench --bench surface
//!
//! Bandwidth is counted as bytes read + written: 16 B per cell for the update (four f32), 8 B
//! per f32 copied for the copy. Both run single-threaded and on all cores.

use std::hint::black_box;
use std::time::{Duration, Instant};

use rayon::prelude::*;
use splash::scene::Initial;
use splash::sim::surface::HeightField;

fn time_it(min: Duration, mut f: impl FnMut()) -> f64 {
    f();
    let mut n = 0u64;
    let t0 = Instant::now();
    while t0.elapsed() < min {
        f();
        n += 1;
    }
    t0.elapsed().as_secs_f64() / n as f64
}

fn copy_rate(len: usize, pool: &rayon::ThreadPool) -> f64 {
    let src = vec![1.0f32; len];
    let mut dst = vec![0.0f32; len];
    let chunk = len / pool.current_num_threads();
    let t = pool.install(|| {
        time_it(Duration::from_millis(400), || {
            dst.par_chunks_mut(chunk)
                .zip(src.par_chunks(chunk))
                .for_each(|(d, s)| d.copy_from_slice(s));
            black_box(&dst);
        })
    });
    8.0 * len as f64 / t
}

fn main() {
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    println!("surface update, f32 cells, r = 0.5; bandwidth = bytes read + written");
    println!(
        "{:>6} {:>7} {:>12} {:>10} {:>12} {:>7}",
        "grid", "threads", "Mcells/s", "GB/s", "copy GB/s", "ratio"
    );
    let mut diagnostics = Vec::new();
    for n in [256usize, 1024, 2048] {
        for threads in [1, cores] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut f = HeightField::with_parameters(n, n, 0.01, 0.5, 0.01, 0.999);
            f.set_initial(&Initial::Bump {
                amplitude: 0.01,
                centre: [0.0, 0.0],
                width: 0.1,
            });
            let t = pool.install(|| time_it(Duration::from_millis(600), || f.step()));
            let cells = (n * n) as f64 / t;
            let gbs = 16.0 * cells / 1e9;
            // The copy moves as many f32 as the update streams through (u, v in; u', v out).
            let copy = copy_rate(2 * n * n, &pool) / 1e9;
            let te = pool.install(|| {
                time_it(Duration::from_millis(200), || {
                    black_box(f.energy());
                })
            });
            diagnostics.push((n, threads, te));
            println!(
                "{:>5}² {threads:>7} {:>12.1} {gbs:>10.2} {copy:>12.2} {:>6.0}%",
                n,
                cells / 1e6,
                100.0 * gbs / copy
            );
        }
    }
    println!("\nper-frame blow-up guard (the conserved energy, f64)");
    for (n, threads, te) in diagnostics {
        println!("{n:>5}² {threads:>2} threads: {:8.3} ms", 1e3 * te);
    }
}
