//! Each scene does only the work it names: the counters a run reports (the same ones `--stats`
//! prints) show which parts of the program ran and how often.

use splash::job::{self, RunOptions, RunReport};
use splash::output::MemorySink;
use splash::scene::Scene;

use crate::common;

fn run(name: &str, frames: u32, every: u64) -> (RunReport, Vec<u64>) {
    let _gl = common::gl_lock();
    let mut scene = Scene::load(name).unwrap();
    scene.output.width = 48;
    scene.output.height = 32;
    scene.output.frames = frames;
    let mut sink = MemorySink::default();
    let opts = RunOptions {
        every,
        ..Default::default()
    };
    let report = job::render(&scene, &opts, &mut sink).unwrap();
    let written = sink.frames.iter().map(|f| f.index).collect();
    (report, written)
}

#[test]
fn the_fountain_builds_no_height_field_and_no_neighbour_grid() {
    let (r, _) = run("fountain", 12, 1);
    let c = &r.counters;
    assert!(c.particle_steps > 0);
    assert_eq!(
        (
            c.surface_cells,
            c.cells_updated,
            c.neighbour_searches,
            c.substeps
        ),
        (0, 0, 0, 0)
    );
    // The still layers (sky, ground, basin) drawn once, on the first frame. Then on a
    // software driver every frame is composed in memory, without a draw call; elsewhere each
    // has one sprite batch (frame 0 is the empty fountain: no call).
    let still = r.render.still_draw_calls;
    assert!(still > 0);
    let per_frame = r.render.draw_calls - still;
    match r.render.cpu_frames {
        0 => assert_eq!(per_frame, 11),
        n => assert_eq!((n, per_frame), (12, 0)),
    }
    let (longer, _) = run("fountain", 24, 1);
    assert_eq!(longer.render.still_draw_calls, still);
}

#[test]
fn a_wave_scene_without_rain_runs_no_particle_system() {
    let (r, _) = run("surface-drop", 6, 1);
    let c = &r.counters;
    assert_eq!((c.particles, c.particle_steps, c.born), (0, 0, 0));
    assert_eq!(c.neighbour_searches, 0);
    assert!(c.surface_cells > 0);
    // Every substep updates every cell once, no more.
    assert_eq!(c.cells_updated % c.surface_cells, 0);
    assert!(c.cells_updated >= c.surface_cells * c.steps);
    // The surface's draw calls only: the same number every frame, no sprite pass (and the
    // still surroundings once).
    let moving = r.render.draw_calls - r.render.still_draw_calls;
    assert_eq!(moving % r.render.frames_drawn, 0);
    let (rain, _) = run("surface-rain", 6, 1);
    assert!(rain.counters.particle_steps > 0);
    assert!(rain.render.draw_calls > r.render.draw_calls);
}

#[test]
fn sph_builds_no_height_field_and_searches_once_per_substep() {
    let (r, _) = run("sph-falling-square", 4, 1);
    let c = &r.counters;
    assert_eq!((c.surface_cells, c.cells_updated), (0, 0));
    assert!(c.substeps > 0);
    assert_eq!(c.neighbour_searches, c.substeps);
    assert_eq!(c.particle_steps, c.substeps * c.particles);
}

#[test]
fn every_k_draws_reads_and_encodes_only_the_frames_it_writes() {
    let (all, _) = run("fountain", 10, 1);
    let (r, written) = run("fountain", 10, 3);
    assert_eq!(written, [0, 3, 6, 9]);
    assert_eq!(r.render.frames_drawn, 4);
    assert_eq!(r.render.frames_read, 4);
    assert_eq!(r.sink.frames, 4);
    assert_eq!(r.frames, 4);
    // The simulation itself still runs every step.
    assert_eq!(r.counters.steps, all.counters.steps);
    assert_eq!(r.simulated_seconds, all.simulated_seconds);
}

#[test]
fn frames_a_sink_does_not_want_are_neither_drawn_nor_read() {
    let _gl = common::gl_lock();
    let mut scene = Scene::load("surface-rain").unwrap();
    scene.output.width = 48;
    scene.output.height = 32;
    scene.output.frames = 8;
    let mut sink = MemorySink {
        keep: vec![2, 7],
        frames: Vec::new(),
    };
    let r = job::render(&scene, &RunOptions::default(), &mut sink).unwrap();
    assert_eq!((r.render.frames_drawn, r.render.frames_read), (2, 2));
}
