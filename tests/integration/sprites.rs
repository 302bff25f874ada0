//! The two ways `render::points` draws sprites (GL points; splatted on the CPU and blended as
//! one layer, over the frame in memory: `render::cpu_frame`) give the same frames to within the
//! golden tolerance, on scenes whose sprites overlap a little (the default fountain) and a lot
//! (100,000 live particles), over a bare background and over the scene's sky and basin.

use splash::compare::{self, Tolerance};
use splash::draw::DrawData;
use splash::render::points::SpritePath;
use splash::render::{Camera, DeviceChoice, Renderer};
use splash::scene::Scene;
use splash::sim;

use crate::common;

/// The scene's frame `frame` at `w`×`h`, drawn by each path, and the frame without its
/// sprites; over the scene's sky and basin with `scenery`.
fn both_paths(sets: &[&str], frame: u32, w: u32, h: u32, scenery: bool) -> [image::RgbaImage; 3] {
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
    if scenery {
        r.set_scenery(splash::scenery::of(&scene)).unwrap();
    }
    let cam = Camera::new(&scene.camera, w, h);
    let empty = DrawData::default();
    [
        (SpritePath::Gl, &data),
        (SpritePath::Cpu, &data),
        (SpritePath::Gl, &empty),
    ]
    .map(|(path, data)| {
        r.set_sprite_path(path);
        r.draw(data, &cam, scene.output.background).unwrap();
        let mut px = Vec::new();
        r.read(&mut px).unwrap();
        image::RgbaImage::from_raw(w, h, px).unwrap()
    })
}

fn assert_same(sets: &[&str], frame: u32, w: u32, h: u32, scenery: bool) {
    let [gl, cpu, none] = both_paths(sets, frame, w, h, scenery);
    let c = compare::compare(&gl, &cpu, Tolerance::default()).unwrap();
    eprintln!("{sets:?} frame {frame} at {w}×{h}, scenery {scenery}, GL vs CPU: {c}");
    assert!(c.passed(), "GL and CPU sprites differ: {c}");
    let drawn = cpu
        .pixels()
        .zip(none.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        drawn > 1000,
        "sprites cover the frame's middle: {drawn} pixels"
    );
}

#[test]
fn the_default_fountain_looks_the_same_either_way() {
    assert_same(&[], 119, 640, 360, false);
    assert_same(&[], 119, 640, 360, true);
}

#[test]
fn a_dense_fountain_looks_the_same_either_way() {
    assert_same(&["fountain.batch_size=4800"], 100, 320, 180, false);
    assert_same(&["fountain.batch_size=4800"], 100, 320, 180, true);
}
