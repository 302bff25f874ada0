//! The two ways `render::points` draws sprites (GL points; splatted on the CPU and blended as
//! one layer) give the same frames to within the golden tolerance, on scenes whose sprites
//! overlap a little (the default fountain) and a lot (100,000 live particles).

mod common;

use splash::compare::{self, Tolerance};
use splash::draw::DrawData;
use splash::render::points::SpritePath;
use splash::render::{Camera, DeviceChoice, Renderer};
use splash::scene::Scene;
use splash::sim;

/// The scene's frame `frame` at `w`×`h`, drawn by each path.
fn both_paths(sets: &[&str], frame: u32, w: u32, h: u32) -> [image::RgbaImage; 2] {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let scene = Scene::load_with("fountain", &sets).unwrap();
    let mut sim = sim::build(&scene).unwrap();
    for _ in 0..frame * scene.output.steps_per_frame {
        sim.step().unwrap();
    }
    let mut data = DrawData::default();
    sim.draw(&mut data);
    assert!(data.points.len() > 100, "the frame has sprites to compare");
    let _gl = common::gl_lock();
    let mut r = Renderer::new(DeviceChoice::Auto, w, h, 1).unwrap();
    let cam = Camera::new(&scene.camera, w, h);
    [SpritePath::Gl, SpritePath::Cpu].map(|path| {
        r.set_sprite_path(path);
        r.draw(&data, &cam, scene.output.background).unwrap();
        let mut px = Vec::new();
        r.read(&mut px).unwrap();
        image::RgbaImage::from_raw(w, h, px).unwrap()
    })
}

fn assert_same(sets: &[&str], frame: u32, w: u32, h: u32) {
    let [gl, cpu] = both_paths(sets, frame, w, h);
    let c = compare::compare(&gl, &cpu, Tolerance::default()).unwrap();
    eprintln!("{sets:?} frame {frame} at {w}×{h}, GL vs CPU: {c}");
    assert!(c.passed(), "GL and CPU sprites differ: {c}");
    let bg = *cpu.get_pixel(0, 0);
    let drawn = cpu.pixels().filter(|p| **p != bg).count();
    assert!(
        drawn > 1000,
        "sprites cover the frame's middle: {drawn} pixels"
    );
}

#[test]
fn the_default_fountain_looks_the_same_either_way() {
    assert_same(&[], 119, 640, 360);
}

#[test]
fn a_dense_fountain_looks_the_same_either_way() {
    assert_same(&["fountain.batch_size=4800"], 100, 320, 180);
}
