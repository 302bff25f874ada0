//! Pipeline benchmark: end-to-end frames per second of the fountain at 1280×720, and each stage
//! measured on its own in the same run, so their rates can be compared as ratios.
//!
//!   cargo bench --bench pipeline            (SPLASH_BENCH_FRAMES=N to change the 300 frames)

use std::time::{Duration, Instant};

use splash::draw::DrawData;
use splash::job::{self, RunOptions, RunReport};
use splash::output::png::{Compression, PngSequence, write_png};
use splash::output::{Frame, MemorySink};
use splash::scene::Scene;
use splash::sim;

fn scene(samples: u32, frames: u32) -> Scene {
    named("fountain", samples, frames)
}

fn named(name: &str, samples: u32, frames: u32) -> Scene {
    let mut s = Scene::load(name).unwrap();
    s.output.width = 1280;
    s.output.height = 720;
    s.output.frames = frames;
    s.output.samples = samples;
    s
}

fn best_of<T>(n: usize, mut f: impl FnMut() -> (Duration, T)) -> (Duration, T) {
    let mut best = f();
    for _ in 1..n {
        let r = f();
        if r.0 < best.0 {
            best = r;
        }
    }
    best
}

fn end_to_end(samples: u32, frames: u32) -> RunReport {
    run_best(&scene(samples, frames))
}

fn run_best(scene: &Scene) -> RunReport {
    best_of(3, || {
        let dir = tempfile::tempdir().unwrap();
        let jobs = std::thread::available_parallelism().map_or(2, |n| n.get());
        let mut sink = PngSequence::new(dir.path(), jobs, 1280 * 720 * 4).unwrap();
        let r = job::render(scene, &RunOptions::default(), &mut sink).unwrap();
        (r.wall, r)
    })
    .1
}

fn main() {
    if std::env::var_os("SPLASH_BENCH_ONLY_LIQUID").is_some() {
        liquid_draw();
        return;
    }
    if std::env::var_os("SPLASH_BENCH_ONLY_SURFACE").is_some() {
        surface_draw();
        return;
    }
    // `cargo bench` passes --bench; nothing here takes arguments.
    let frames: u32 = std::env::var("SPLASH_BENCH_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);

    println!("== end to end: splash render fountain, 1280×720, {frames} frames (best of 3) ==");
    let plain = end_to_end(1, frames);
    println!("{}\n", plain.stage_table());
    let msaa = end_to_end(4, frames);
    println!("-- same with 4x MSAA --\n{}\n", msaa.stage_table());

    println!("== end to end: splash render surface-rain, 1280×720, {frames} frames (best of 3) ==");
    let rain = run_best(&named("surface-rain", 1, frames));
    println!("{}\n", rain.stage_table());

    println!("== stages alone (fountain) ==");
    // Simulation only: the fountain's frames without any rendering.
    let s = scene(1, frames);
    let (sim_time, steps) = best_of(3, || {
        let mut sim = sim::build(&s).unwrap();
        let mut draw = DrawData::default();
        let t0 = Instant::now();
        for _ in 0..frames * s.output.steps_per_frame {
            sim.step().unwrap();
        }
        draw.clear();
        sim.draw(&mut draw);
        (t0.elapsed(), sim.counters().steps)
    });
    println!(
        "simulate    {:8.3} ms/frame  ({:.0} steps/s)",
        1e3 * sim_time.as_secs_f64() / frames as f64,
        steps as f64 / sim_time.as_secs_f64()
    );

    // Rendering and readback without encoding, into memory (keeping nothing).
    let mut keep_last = MemorySink {
        keep: vec![frames as u64 - 1],
        frames: Vec::new(),
    };
    let r = job::render(&s, &RunOptions::default(), &mut keep_last).unwrap();
    let frame: Frame = keep_last.frames.pop().unwrap();
    println!(
        "(the in-memory run reads back only its last frame: {} drawn, {} read)",
        r.render.frames_drawn, r.render.frames_read
    );

    // PNG encoding of a real fountain frame on one thread.
    let dir = tempfile::tempdir().unwrap();
    let n = 40;
    let (enc, bytes) = best_of(3, || {
        let t0 = Instant::now();
        let mut bytes = 0;
        for i in 0..n {
            let mut f = frame.clone();
            f.index = i;
            bytes = write_png(dir.path(), &f, Compression::Fast).unwrap();
        }
        (t0.elapsed(), bytes)
    });
    let enc_ms = 1e3 * enc.as_secs_f64() / n as f64;
    println!(
        "encode      {enc_ms:8.3} ms/frame on one thread ({:.0} KB per frame, the fast level)",
        bytes as f64 / 1e3
    );
    // The stages overlap: the render thread simulates, draws and reads back while the workers
    // encode, so the end-to-end rate should approach the slower of the two, not their sum.
    let per = |d: Duration, n: u64| 1e3 * d.as_secs_f64() / n.max(1) as f64;
    let render_thread = per(plain.simulate, plain.frames)
        + per(plain.render.draw, plain.frames)
        + per(plain.render.readback, plain.frames);
    let encode_pool = per(plain.sink.encode, plain.frames) / plain.sink.workers as f64;
    let bound = render_thread.max(encode_pool);
    let sum = render_thread + per(plain.sink.encode, plain.frames);
    println!(
        "\nrender thread {render_thread:.3} ms/frame, encoder pool {encode_pool:.3} ms/frame ({} workers)",
        plain.sink.workers
    );
    println!(
        "end to end {:.3} ms/frame = {:.2}x the slowest stage ({bound:.3} ms), {:.2}x the serial sum ({sum:.3} ms)",
        per(plain.wall, plain.frames),
        per(plain.wall, plain.frames) / bound,
        per(plain.wall, plain.frames) / sum
    );
    println!(
        "4x MSAA costs {:.2}x the plain end-to-end time ({:.1} vs {:.1} frames/s)",
        plain.fps() / msaa.fps(),
        msaa.fps(),
        plain.fps()
    );
    dense_fountain();
    liquid_draw();
    surface_draw();
}

/// Median and best of `n` draws of the same frame, ms.
fn redraw(
    renderer: &mut splash::render::Renderer,
    data: &DrawData,
    camera: &splash::render::Camera,
    bg: [f32; 3],
    n: usize,
) -> (f64, f64) {
    renderer.draw(data, camera, bg).unwrap();
    let mut times: Vec<f64> = (0..n)
        .map(|_| {
            let before = renderer.stats.draw;
            renderer.draw(data, camera, bg).unwrap();
            1e3 * (renderer.stats.draw - before).as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    (times[n / 2], times[0])
}

/// The wave surface's draw alone (issue 15): one mid-run frame of surface-rain at 1280×720
/// (frame 60: rings of several drops on the water), drawn 200 times over its kept still
/// layers, then the same frame with the surroundings hidden, and the still layers themselves.
fn surface_draw() {
    use splash::render::{Camera, DeviceChoice, Renderer};
    let scene = named("surface-rain", 1, 100);
    println!("\n== the wave surface's draw alone: surface-rain frame 60, 1280×720 ==");
    let mut sim = sim::build(&scene).unwrap();
    for _ in 0..60 * scene.output.steps_per_frame {
        sim.step().unwrap();
    }
    let mut data = DrawData::default();
    sim.draw(&mut data);
    let camera = Camera::new(&scene.camera, 1280, 720);
    let bg = scene.output.background;
    let n = 200;
    let mut renderer = Renderer::new(DeviceChoice::Auto, 1280, 720, 1).unwrap();
    renderer.set_scenery(splash::scenery::of(&scene)).unwrap();
    let (median, best) = redraw(&mut renderer, &data, &camera, bg, n);
    println!("over the kept sky and pool: median {median:.3} ms, best {best:.3} ms ({n} draws)");
    let empty = DrawData::default();
    let mut still = Renderer::new(DeviceChoice::Auto, 1280, 720, 1).unwrap();
    // Through GL: a frame without water would otherwise be composed in memory, no copy made.
    still.set_sprite_path(splash::render::points::SpritePath::Gl);
    still.set_scenery(splash::scenery::of(&scene)).unwrap();
    let (median, best) = redraw(&mut still, &empty, &camera, bg, n);
    println!("  the kept layers alone (copy, no water): median {median:.3} ms, best {best:.3} ms");
    drop(still);
    let mut bare = Renderer::new(DeviceChoice::Auto, 1280, 720, 1).unwrap();
    let (median, best) = redraw(&mut bare, &data, &camera, bg, n);
    // The water's pixels: llvmpipe's cost is per pixel shaded, so this is what the draw pays.
    let mut px = Vec::new();
    bare.read(&mut px).unwrap();
    let bg8 = bg.map(|c| (c * 255.0).round() as u8);
    let covered = px.chunks(4).filter(|p| p[..3] != bg8).count();
    println!(
        "  the water on a cleared frame, no pool seen through it ({covered} pixels, {:.1} ns a pixel at the median): median {median:.3} ms, best {best:.3} ms",
        1e6 * median / covered.max(1) as f64
    );
}

/// The fountain with 100,000 live particles (`--set fountain.batch_size=4800`), 200 frames at
/// 1280×720 as `splash render fountain --frames 200 --set fountain.batch_size=4800 --stats`:
/// end-to-end frames/s and the draw stage, whose sprites are what this scene stresses.
fn dense_fountain() {
    let frames = 200;
    let mut s = Scene::load_with("fountain", &["fountain.batch_size=4800".to_string()]).unwrap();
    s.output.width = 1280;
    s.output.height = 720;
    s.output.frames = frames;
    println!(
        "\n== end to end: fountain with batch_size=4800, 1280×720, {frames} frames (best of 3) =="
    );
    let r = run_best(&s);
    println!("{}", r.stage_table());
    println!(
        "live particles at the last frame: {}; {:.1} frames/s end to end, draw {:.2} ms/frame",
        r.counters.particles,
        r.fps(),
        1e3 * r.render.draw.as_secs_f64() / r.frames.max(1) as f64
    );
}

/// SPH drawn as liquid (issue 15): sph-dam-break at 1280×720 with 6,400 particles
/// (`sph.spacing = 0.005`, half the default). First the `draw` row of a whole render, as
/// `splash render sph-dam-break --width 1280 --height 720 --frames 100 --stats` prints it (the
/// first frame compiles the liquid's shaders, as every render's does); then the draw alone of
/// one mid-run frame (the front half-way down the tank), repeated, split into the liquid's
/// parts. `SPLASH_BENCH_LIQUID_QUICK=1` skips the whole render (it simulates for about a
/// minute).
fn liquid_draw() {
    use splash::render::{Camera, DeviceChoice, Renderer};
    let mut scene = named("sph-dam-break", 1, 100);
    scene.sph_mut().unwrap().spacing = 0.005;
    println!("\n== SPH as liquid: sph-dam-break, 1280×720, sph.spacing = 0.005 ==");
    if std::env::var_os("SPLASH_BENCH_LIQUID_QUICK").is_none() {
        let dir = tempfile::tempdir().unwrap();
        let jobs = std::thread::available_parallelism().map_or(2, |n| n.get());
        let mut sink = PngSequence::new(dir.path(), jobs, 1280 * 720 * 4).unwrap();
        let r = job::render(&scene, &RunOptions::default(), &mut sink).unwrap();
        println!(
            "whole render, {} frames, {} particles: draw {:.3} ms/frame (target ≤ 5)",
            r.frames,
            r.counters.particles,
            1e3 * r.render.draw.as_secs_f64() / r.render.frames_drawn.max(1) as f64
        );
    }
    let mut sim = sim::build(&scene).unwrap();
    for _ in 0..30 * scene.output.steps_per_frame {
        sim.step().unwrap();
    }
    let mut data = DrawData::default();
    sim.draw(&mut data);
    let mut renderer = Renderer::new(DeviceChoice::Auto, 1280, 720, 1).unwrap();
    let camera = Camera::new(&scene.camera, 1280, 720);
    let bg = scene.output.background;
    renderer.draw(&data, &camera, bg).unwrap();
    let n = 200;
    let mut times: Vec<f64> = (0..n)
        .map(|_| {
            let before = renderer.stats.draw;
            renderer.draw(&data, &camera, bg).unwrap();
            1e3 * (renderer.stats.draw - before).as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let foam = data.points.len();
    println!(
        "one frame ({} particles, {foam} foam sprites) drawn {n} times: median {:.3} ms, best {:.3} ms",
        data.liquid.as_ref().map_or(0, |l| l.particles.len()),
        times[n / 2],
        times[0]
    );
    // The field alone (the CPU's share of the draw).
    let l = data.liquid.as_ref().unwrap();
    let mut field = splash::render::liquid_field::Field::default();
    let mut f: Vec<f64> = (0..n)
        .map(|_| {
            let t0 = Instant::now();
            field.build(l, 4096);
            1e3 * t0.elapsed().as_secs_f64()
        })
        .collect();
    f.sort_by(f64::total_cmp);
    println!(
        "  of which the density field on the CPU ({}×{} cells, {} tiles drawn): median {:.3} ms, best {:.3} ms",
        field.cols,
        field.rows,
        field.tiles.len(),
        f[n / 2],
        f[0]
    );
}
