//! SPH drawn as liquid: at rest its free surface stands still. A block of fluid settles at the
//! bottom of a box; consecutive frames after that are rendered, and in every pixel column the
//! surface line found in the image (`common::surface_line`) must move by under one pixel from
//! one frame to the next. The same frames with their edge made hard (each pixel all water or
//! none) fail the check: the water still creeps by hundredths of a pixel a frame as it settles,
//! and an aliased edge turns that into whole-pixel jumps.

use image::RgbaImage;
use splash::job::{self, RunOptions};
use splash::output::MemorySink;
use splash::scene::{Look, Scene};

use crate::common::{
    self,
    surface_line::{hard_edges, largest_move, surface_line},
};

/// Frames rendered after the tank has settled (3 s at 50 frames/s, gravity eased in over the
/// first half second).
const SETTLED: u64 = 150;
const FRAMES: u64 = 12;
const SIZE: u32 = 512;

/// A 0.5 m × 0.5 m box holding fluid 0.25 m deep, 1,250 particles, seen whole at 512×512
/// (about 0.8 mm a pixel).
fn resting_tank(look: Look) -> Scene {
    let text = format!(
        r#"
[output]
frames = {frames}
fps = 50
steps_per_frame = 2
width = {SIZE}
height = {SIZE}

[camera]
eye = [0.25, 0.25, 1.1]
look_at = [0.25, 0.25, 0.0]
fov_y_deg = 30.0

[sph]
domain = [0.0, 0.0, 0.5, 0.5]
blocks = [[0.0, 0.0, 0.5, 0.25]]
spacing = 0.01
solver = "dfsph"
gravity_ramp = 0.5
look = "{look}"
"#,
        frames = SETTLED + FRAMES,
        look = match look {
            Look::Liquid => "liquid",
            Look::Particles => "particles",
        }
    );
    Scene::from_toml(&text, "resting-tank.toml", "resting-tank").unwrap()
}

fn settled_frames(scene: &Scene) -> Vec<RgbaImage> {
    let _gl = common::gl_lock();
    let mut sink = MemorySink {
        keep: (SETTLED..SETTLED + FRAMES).collect(),
        frames: Vec::new(),
    };
    job::render(scene, &RunOptions::default(), &mut sink).unwrap();
    sink.frames
        .into_iter()
        .map(|f| RgbaImage::from_raw(f.width, f.height, f.rgba).unwrap())
        .collect()
}

/// Columns of the tank's inside: 0.5 m of the 0.59 m the view spans at the box.
fn inside_columns() -> usize {
    let view = 2.0 * 1.1 * (15.0f64).to_radians().tan();
    (0.5 / view * SIZE as f64) as usize
}

#[test]
fn a_resting_tanks_surface_moves_under_a_pixel_between_frames() {
    let frames = settled_frames(&resting_tank(Look::Liquid));
    assert_eq!(frames.len(), FRAMES as usize);
    let (worst, columns) = largest_move(&frames);
    eprintln!(
        "liquid: surface line in {columns} columns (the tank's inside is {}), largest move between frames {worst:.3} px",
        inside_columns()
    );
    // The line is there all across the tank, half-way down the frame (the camera looks at the
    // fluid's top).
    assert!(columns + 8 >= inside_columns(), "{columns} columns");
    let middle = surface_line(&frames[0])[SIZE as usize / 2].unwrap();
    let half = SIZE as f32 / 2.0;
    assert!(
        (middle - half).abs() < 0.03 * SIZE as f32,
        "surface at row {middle}"
    );
    assert!(
        worst < 1.0,
        "the surface moved {worst:.3} px between frames"
    );

    // The check has teeth: with aliased edges the same frames jump by whole pixels.
    let hard: Vec<RgbaImage> = frames.iter().map(hard_edges).collect();
    let (jump, _) = largest_move(&hard);
    eprintln!("the same frames with hard edges: largest move {jump:.3} px");
    assert!(jump >= 1.0, "hard edges moved only {jump:.3} px");

    // The particle look of the same tank, for comparison (its top sprites are as still).
    let particles = settled_frames(&resting_tank(Look::Particles));
    let (p, _) = largest_move(&particles);
    eprintln!("the particle look of the same tank: largest move {p:.3} px");
}
