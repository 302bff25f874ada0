//! PNG encoding of real frames at each `output.png_compression` level, against the encoder used
//! before the levels and the png crate's own fast settings: thread CPU time (not wall time, so
//! other processes on the machine count less) and size per 1280×720 frame.
//!
//!   cargo bench --bench png            (SPLASH_BENCH_REPS=N: repetitions of the fast rows, 7)
//!
//! Frames 60 and 120 of surface-rain, surface-standing, fountain and sph-dam-break, rendered
//! first; each row is the mean over the two of the fastest of its repetitions, the rows taken
//! in turn so that a change of load falls on all of them. Encoded into memory: the file's write
//! and fsync are not encoding.

use std::time::Duration;

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use splash::job::{self, RunOptions};
use splash::output::png::{Compression, encode, thread_cpu_time};
use splash::output::{Frame, MemorySink};
use splash::scene::Scene;

const SCENES: [&str; 4] = [
    "surface-rain",
    "surface-standing",
    "fountain",
    "sph-dam-break",
];
const FRAMES: [u64; 2] = [60, 120];

fn frames(name: &str) -> Vec<Frame> {
    let mut s = Scene::load(name).unwrap();
    s.output.width = 1280;
    s.output.height = 720;
    s.output.frames = FRAMES[1] as u32 + 1;
    let mut sink = MemorySink {
        keep: FRAMES.to_vec(),
        frames: Vec::new(),
    };
    job::render(&s, &RunOptions::default(), &mut sink).unwrap();
    sink.frames
}

/// What `write_png` did before the levels: image's encoder, fdeflate with the Sub filter, RGBA.
fn before(f: &Frame) -> Vec<u8> {
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Sub)
        .write_image(&f.rgba, f.width, f.height, image::ExtendedColorType::Rgba8)
        .unwrap();
    out
}

/// The png crate at one of its simple levels, RGBA.
fn png_crate(f: &Frame, level: png::Compression) -> Vec<u8> {
    let mut out = Vec::new();
    let mut e = png::Encoder::new(&mut out, f.width, f.height);
    e.set_color(png::ColorType::Rgba);
    e.set_depth(png::BitDepth::Eight);
    e.set_compression(level);
    let mut w = e.write_header().unwrap();
    w.write_image_data(&f.rgba).unwrap();
    w.finish().unwrap();
    out
}

fn splash_level(f: &Frame, level: Compression) -> Vec<u8> {
    let mut out = Vec::new();
    encode(&mut out, f.width, f.height, &f.rgba, level).unwrap();
    out
}

type Encoder = Box<dyn Fn(&Frame) -> Vec<u8>>;

fn main() {
    let reps: usize = std::env::var("SPLASH_BENCH_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(7)
        .max(1);
    let rows: Vec<(&str, Encoder, usize)> = vec![
        (
            "before: image, fdeflate + Sub, RGBA",
            Box::new(before),
            reps,
        ),
        (
            "png Fastest (fdeflate + Up), RGBA",
            Box::new(|f| png_crate(f, png::Compression::Fastest)),
            reps,
        ),
        (
            "png Fast (fdeflate + adaptive), RGBA",
            Box::new(|f| png_crate(f, png::Compression::Fast)),
            reps,
        ),
        (
            "fast",
            Box::new(|f| splash_level(f, Compression::Fast)),
            reps,
        ),
        (
            "default",
            Box::new(|f| splash_level(f, Compression::Default)),
            reps.div_ceil(3),
        ),
        (
            "best",
            Box::new(|f| splash_level(f, Compression::Best)),
            reps.div_ceil(7),
        ),
    ];
    // [row][scene] = (ms, KB), means over the frames.
    let mut table = vec![vec![(0.0, 0.0); SCENES.len()]; rows.len()];
    for (si, name) in SCENES.iter().enumerate() {
        let frames = frames(name);
        for frame in &frames {
            let mut fastest = vec![Duration::MAX; rows.len()];
            let mut size = vec![0; rows.len()];
            for rep in 0..reps {
                for (ri, (_, enc, n)) in rows.iter().enumerate() {
                    if rep >= *n {
                        continue;
                    }
                    let t0 = thread_cpu_time();
                    let png = enc(frame);
                    fastest[ri] = fastest[ri].min(thread_cpu_time() - t0);
                    size[ri] = png.len();
                    if rep == 0 {
                        // Every row writes the same pixels (checked, not timed).
                        let back = image::load_from_memory(&png).unwrap().to_rgba8();
                        assert!(back.as_raw() == &frame.rgba, "{name}: {}", rows[ri].0);
                    }
                }
            }
            for ri in 0..rows.len() {
                let n = frames.len() as f64;
                table[ri][si].0 += fastest[ri].as_secs_f64() * 1e3 / n;
                table[ri][si].1 += size[ri] as f64 / 1e3 / n;
            }
        }
    }
    println!(
        "== PNG encoding, 1280×720, frames {FRAMES:?}: thread CPU ms/frame and KB/frame (fastest of {reps}, fewer for default and best) =="
    );
    print!("{:38}", "");
    for s in SCENES {
        print!(" | {s:>18}");
    }
    println!();
    for (ri, (name, _, _)) in rows.iter().enumerate() {
        print!("{name:38}");
        for (ms, kb) in &table[ri] {
            print!(" | {ms:7.2} ms {kb:5.0} KB");
        }
        println!();
    }
    let (fast, old) = (&table[3], &table[0]);
    print!("{:38}", "fast / before");
    for (f, o) in fast.iter().zip(old) {
        print!(" | {:7.2}×   {:5.2}×", f.0 / o.0, f.1 / o.1);
    }
    println!();
}
