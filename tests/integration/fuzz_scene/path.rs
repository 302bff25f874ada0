//! The one path both fuzzers drive: text (and `--set`s and flags) → `Scene` → validation → the
//! simulation built and stepped once, with the promise checked on the way. Shared, word for
//! word, by `tests/integration/fuzz_scene.rs` (proptest, in `cargo test`) and
//! `fuzz/fuzz_targets/scene.rs` (libFuzzer, which includes this file by path), so a crash either
//! finds replays in the other.
//!
//! The promise: any input gives a `SceneError` of one line that names where (the origin) and,
//! for a refused value, the key; or a scene that validates again, reads back the same when
//! written out, and builds (and steps) without a panic. Building and stepping are skipped above
//! a work budget, not because a big valid scene is a bug but because a fuzzer that spends
//! seconds per input finds nothing: the budgets sit far above the built-in scenes and far below
//! the validation limits, so both the cheap and the refused sides are covered.
#![allow(dead_code)]

use std::path::Path;

use splash::draw::DrawData;
use splash::scene::{BUILTIN, RENAMED, Scene, SceneError, SimConfig, SolverKind};
use splash::sim;

/// How the document is named in errors.
pub const ORIGIN: &str = "fuzz.toml";

/// How far one input got: what the proptest counts to show it reaches every stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Outcome {
    /// Refused with a well-formed error.
    Refused,
    /// Valid, over the work budget: not built.
    Valid,
    /// Built; stepping it would be over the budget.
    Built,
    /// Built, and one step (with its end of frame and draw) ran: the simulation's name.
    Stepped(&'static str),
}

/// The command line's flags that edit a loaded scene (`job::plan::load`).
#[derive(Debug, Clone, Default)]
pub struct Flags {
    pub frames: Option<u32>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub samples: Option<u32>,
    pub fps: Option<f64>,
    pub seed: Option<u64>,
}

impl Flags {
    fn apply(&self, scene: &mut Scene) {
        let o = &mut scene.output;
        o.frames = self.frames.unwrap_or(o.frames);
        o.width = self.width.unwrap_or(o.width);
        o.height = self.height.unwrap_or(o.height);
        o.samples = self.samples.unwrap_or(o.samples);
        o.fps = self.fps.unwrap_or(o.fps);
        if let Some(seed) = self.seed {
            scene.set_seed(seed);
        }
    }
}

/// A scene document's text, as `Scene::from_toml` reads it.
pub fn document(text: &str) -> Outcome {
    match Scene::from_toml(text, ORIGIN, "fuzz") {
        Err(e) => refused(&e, &[ORIGIN]),
        Ok(scene) => accepted(&scene),
    }
}

/// A built-in scene or a file (`spec`) with `--set`s and flags, as `splash render` loads it.
pub fn loaded(spec: &str, sets: &[String], flags: &Flags) -> Outcome {
    match Scene::load_edited(spec, sets, |s| flags.apply(s)) {
        // The origin is the spec (a path, or `built-in scene `x``), the `--set` that failed to
        // apply, or the flags.
        Err(e) => refused(
            &e,
            &[spec, "built-in scene `", "--set ", "command-line flags: "],
        ),
        Ok(scene) => accepted(&scene),
    }
}

/// The libFuzzer target's input: a document, except lines that start with `%set ` (each one
/// `--set`, with `\n` in it a line break, so a set can hold one as a shell argument can) and a
/// line `%builtin NAME` (load that built-in scene instead of the document; a name that is not
/// one is left in the document, which then does not parse: a spec that is a path could name
/// any file on the machine). With
/// neither the document goes through `document`; with sets it is written to `scratch` as bytes
/// (not UTF-8 checked) and loaded from there like a file on the command line.
pub fn input(bytes: &[u8], scratch: &Path) -> Outcome {
    let text = String::from_utf8_lossy(bytes);
    let mut sets = Vec::new();
    let mut builtin = None;
    for line in text.lines() {
        if let Some(set) = line.strip_prefix("%set ") {
            sets.push(set.replace("\\n", "\n"));
        } else if let Some(name) = line.strip_prefix("%builtin ") {
            let name = name.trim();
            let known = BUILTIN
                .iter()
                .map(|b| b.0)
                .chain(RENAMED.iter().map(|r| r.0));
            if known.into_iter().any(|n| n == name) {
                builtin = Some(name.to_string());
            }
        }
    }
    if let Some(name) = builtin {
        return loaded(&name, &sets, &Flags::default());
    }
    if sets.is_empty() {
        return document(&text);
    }
    let doc: Vec<&[u8]> = bytes
        .split(|&b| b == b'\n')
        .filter(|l| !l.starts_with(b"%set "))
        .collect();
    std::fs::write(scratch, doc.join(&b'\n')).expect("writing the scratch scene file");
    loaded(
        scratch.to_str().expect("a UTF-8 temp path"),
        &sets,
        &Flags::default(),
    )
}

/// An error is one line, starts with one of `origins`, and names what it is about.
fn refused(e: &SceneError, origins: &[&str]) -> Outcome {
    let shown = e.to_string();
    assert!(
        !shown.contains(['\n', '\r']),
        "an error is one line: {shown:?}"
    );
    match e {
        SceneError::Parse { message, .. } => {
            assert!(
                !message.trim().is_empty(),
                "a parse error says what: {shown:?}"
            )
        }
        SceneError::Invalid { key, problem, .. } => {
            assert!(
                !key.is_empty() && !problem.trim().is_empty(),
                "a refusal names a key and a problem: {shown:?}"
            );
            assert!(
                shown.contains(&format!("`{key}`")),
                "a refusal names its key: {shown:?}"
            );
        }
        // Only a scratch file that is not UTF-8 can be unreadable.
        SceneError::Io { cause, .. } => {
            assert_eq!(cause.kind(), std::io::ErrorKind::InvalidData, "{shown:?}")
        }
        other => panic!("no such error can come from this input: {other:?}"),
    }
    // `Io` names the file after its own words.
    let named = origins.iter().any(|o| shown.starts_with(o))
        || (matches!(e, SceneError::Io { .. }) && shown.starts_with("cannot read scene file "));
    assert!(
        named,
        "an error starts by naming its origin {origins:?}: {shown:?}"
    );
    Outcome::Refused
}

/// A scene the loaders accepted: it is valid, written back it reads the same, and within the
/// budget it builds and steps.
fn accepted(scene: &Scene) -> Outcome {
    if let Err(e) = scene.validate("revalidated") {
        panic!("a loaded scene is refused when validated again: {e}");
    }
    // `shape::check` relies on it, and so does a scene saved for a study: the accepted scene
    // written as TOML is a document that gives it back. (A `--seed` above i64::MAX has no TOML
    // integer: such a scene cannot be written, and is not compared.)
    if let Ok(text) = toml::to_string(scene) {
        match Scene::from_toml(&text, "written back", &scene.name) {
            Ok(again) => assert!(
                again == *scene,
                "written back, the scene reads differently:\n{text}"
            ),
            Err(e) => panic!("written back, the scene is refused: {e}\n{text}"),
        }
    }
    if !cheap_to_build(scene) {
        return Outcome::Valid;
    }
    let mut s = match sim::build(scene) {
        Ok(s) => s,
        // A stroke point that misses the water is only found with the camera: refused at
        // build, naming the scene.
        Err(e) => return refused(&e, &["scene `"]),
    };
    if !cheap_to_step(scene) {
        return Outcome::Built;
    }
    // A blow-up is an error the run reports, not a crash: either `Result` is fine here.
    let stepped = s.step().and_then(|_| s.end_frame());
    let mut draw = DrawData::default();
    s.draw(&mut draw);
    // A checkpoint is written after a frame that passed its guard (a state from inside a failed
    // step is refused, rightly): such a state is taken back by the simulation that saved it.
    if stepped.is_ok() {
        let state = s.save_state();
        if let Err(e) = s.load_state(&state) {
            panic!("a simulation refuses its own state after a good step: {e}");
        }
    }
    Outcome::Stepped(match scene.sim {
        SimConfig::Fountain(_) => "fountain",
        SimConfig::Surface { .. } => "surface",
        SimConfig::Sph(_) => "sph",
    })
}

/// Most cells, particles or grid cells one input may build.
const BUILD_BUDGET: f64 = (1 << 20) as f64;
/// Most particle- or cell-updates one step may take (about 10 ms of work).
const STEP_BUDGET: f64 = 2e7;

fn cheap_to_build(scene: &Scene) -> bool {
    match &scene.sim {
        // A fountain starts empty.
        SimConfig::Fountain(_) => true,
        SimConfig::Surface { surface, .. } => {
            let cells = surface.cols as f64 * surface.rows as f64;
            cells <= BUILD_BUDGET && surface.setup_cells() <= 4.0 * BUILD_BUDGET
        }
        SimConfig::Sph(s) => {
            let layout = s.layout();
            let [gx, gy, _] = layout.grid_cells();
            gx * gy <= BUILD_BUDGET
                && s.block_particles() as f64 + layout.wall_particles() <= BUILD_BUDGET / 4.0
        }
    }
}

/// Cells a brush of `radius` touches on a grid of `cell`, at most all `cells` (the raised ring
/// reaches twice the radius).
fn brush_cells(radius: f64, cell: f64, cells: f64) -> f64 {
    let side = 4.0 * radius / cell + 2.0;
    (side * side).min(cells)
}

fn cheap_to_step(scene: &Scene) -> bool {
    match &scene.sim {
        SimConfig::Fountain(f) => (f.batch_size as f64) <= STEP_BUDGET / 100.0,
        SimConfig::Surface { surface, rain } => {
            let cells = surface.cols as f64 * surface.rows as f64;
            let lines = 5.0 * (surface.cols as f64 + surface.rows as f64);
            let strokes: f64 = surface
                .strokes
                .iter()
                .filter(|k| k.start < surface.dt)
                .map(|k| lines * brush_cells(k.radius, surface.cell_size, cells))
                .sum();
            let drops = rain.as_ref().map_or(0.0, |r| {
                (r.rate * surface.dt + 1.0) * brush_cells(r.radius, surface.cell_size, cells)
            });
            cells * surface.substeps() as f64 + strokes + drops <= STEP_BUDGET
        }
        SimConfig::Sph(s) => {
            let layout = s.layout();
            let [gx, gy, _] = layout.grid_cells();
            let emitted = s
                .emitter
                .as_ref()
                .map_or(0.0, |e| (e.rate * s.dt + 1.0).min(e.max_particles as f64));
            let particles = s.block_particles() as f64 + emitted + layout.wall_particles();
            let substep = s.fixed_dt.unwrap_or_else(|| s.dt_limit());
            let substeps = (s.dt / substep).ceil().clamp(1.0, s.max_substeps as f64);
            let iterations = match s.solver {
                SolverKind::Wcsph => 1.0,
                SolverKind::Dfsph => 2.0 * s.max_iterations as f64,
            };
            let neighbours = (2.0 * s.support).powi(2);
            substeps * (particles * iterations * neighbours + gx * gy) <= 10.0 * STEP_BUDGET
        }
    }
}
