//! Scene files: typed, validated configuration.
//!
//! A scene is a TOML document with one table per concern (`[output]`, `[camera]`, in `view`) and
//! one per simulation (`[fountain]`, `[surface]` with `[rain]`, `[sph]`, each in its module beside
//! its checks). Unknown keys are refused by serde; the document is then turned into a [`Scene`]
//! whose [`SimConfig`] holds exactly one simulation, and `Scene::validate` checks every value, so
//! nothing downstream has to re-check a size, guard against a NaN, or ask which tables are
//! there. Every key, its unit and its default is documented in `scenes/README.md`; the
//! `Default` impls are the single source of those defaults.

mod flight;
mod fountain;
mod liquid;
mod look;
mod overrides;
mod shape;
mod sph;
mod surface;
mod validate;
mod view;

use std::path::Path;

use serde::{Deserialize, Serialize};

pub use flight::{Flight, Launch, MAX_LIVE_PARTICLES, MAX_REACH};
pub use fountain::{Fountain, Layer, MAX_LAYERS};
pub use liquid::{FOAM_SPEED_FRACTION, Liquid, Look};
pub use look::{MAX_POOL_SIZE, Pool, Sky};
pub use sph::{
    ColourBy, Emitter, GRID_REACH, KernelSet, MAX_BLOCKS, MAX_GRID_CELLS, MAX_PARTICLES,
    MAX_WALL_PARTICLES, SolverKind, Sph, SphLayout, StateEquation, WallRule, block_lattice,
    grid_dims,
};
pub use surface::{
    COURANT_LIMIT, COURANT_TARGET, Initial, MAX_BRUSH_CELLS, MAX_SETUP_CELLS, MAX_STROKE_POINTS,
    MAX_STROKES, Rain, Stroke, Surface, brush_cells, brush_reach, bump_reach, bump_span,
};
pub use view::{Camera, MAX_EDGE, MAX_FPS, MIN_FPS, Output, PngCompression};

use validate::Validator;

/// The scenes shipped inside the binary, so `splash render fountain` works from any folder.
pub const BUILTIN: &[(&str, &str, &str)] = &[
    (
        "fountain",
        "two-layer particle fountain (thesis ch. 4)",
        include_str!("../../scenes/fountain.toml"),
    ),
    (
        "surface-drop",
        "height-field water: a Gaussian bump spreading into rings (thesis ch. 5)",
        include_str!("../../scenes/surface-drop.toml"),
    ),
    (
        "surface-standing",
        "height-field water: a standing cos·cos mode",
        include_str!("../../scenes/surface-standing.toml"),
    ),
    (
        "surface-strokes",
        "height-field water: calm water stirred by scripted mouse strokes",
        include_str!("../../scenes/surface-strokes.toml"),
    ),
    (
        "surface-rain",
        "height-field water: rain drops (fountain particles) falling on calm water",
        include_str!("../../scenes/surface-rain.toml"),
    ),
    (
        "sph-falling-square",
        "2D SPH: a square block of fluid falling in a closed box (thesis ch. 6)",
        include_str!("../../scenes/sph-falling-square.toml"),
    ),
    (
        "sph-dam-break",
        "2D SPH: a square water column collapsing along a tank (Martin & Moyce)",
        include_str!("../../scenes/sph-dam-break.toml"),
    ),
    (
        "sph-emitter",
        "2D SPH: an empty box filled by an emitter (thesis ch. 6)",
        include_str!("../../scenes/sph-emitter.toml"),
    ),
];

/// Most bytes a scene file may have. The TOML parser takes some 60 bytes of memory per byte of
/// a file of strokes: 16 MiB (a million stroke points) parse in about a gigabyte.
pub const MAX_SCENE_BYTES: u64 = 16 << 20;

/// The names the built-in surface scenes had before every name of the height-field simulation
/// became "surface"; still accepted, so scripts that render `waves-rain` keep working (the scene
/// is named, and its folder called, by its new name).
pub const RENAMED: &[(&str, &str)] = &[
    ("waves-drop", "surface-drop"),
    ("waves-standing", "surface-standing"),
    ("waves-strokes", "surface-strokes"),
    ("waves-rain", "surface-rain"),
];

/// Longest scene name: it becomes a folder name and is printed in every summary.
const MAX_NAME: usize = 200;

/// A name is printed to terminals and logs and names folders: control characters (an ANSI
/// escape) would be sent raw, and a path separator would escape `--out`.
fn validate_name(v: &mut Validator, name: &str) {
    if name.chars().count() > MAX_NAME {
        v.fail("name", &format!("must be at most {MAX_NAME} characters"));
    } else if name.chars().any(|c| c.is_control()) {
        v.fail(
            "name",
            &format!(
                "must not hold control characters such as escapes (got {})",
                name.escape_debug()
            ),
        );
    }
}

/// serde names what it expected by Rust type (`expected u32`, `expected struct Layer`, `a
/// sequence`): a scene's writer reads TOML, so each is said in TOML's words, with the range of
/// a whole number written out. TOML's integers are 64-bit signed, so a 64-bit unsigned field
/// takes what TOML can write: up to 2⁶³ − 1 (a larger number is not an integer to TOML, and
/// `--set` reads it as a string).
fn plain_words(message: &str) -> String {
    const WORDS: &[(&str, &str)] = &[
        ("u8", "a whole number from 0 to 255"),
        ("u16", "a whole number from 0 to 65535"),
        ("u32", "a whole number from 0 to 4294967295"),
        ("u64", "a whole number from 0 to 9223372036854775807"),
        ("usize", "a whole number from 0 to 9223372036854775807"),
        ("i32", "a whole number from -2147483648 to 2147483647"),
        (
            "i64",
            "a whole number from -9223372036854775808 to 9223372036854775807",
        ),
        ("f32", "a number"),
        ("f64", "a number"),
        ("a sequence", "an array"),
        ("a map", "a table"),
        ("a borrowed string", "a string"),
    ];
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(at) = rest.find("expected ") {
        let (head, tail) = rest.split_at(at + "expected ".len());
        out += head;
        // The whole word only: `u32` but not `u32s`.
        let ends = |w: &str| {
            tail.strip_prefix(w)
                .is_some_and(|r| !r.starts_with(|c: char| c.is_alphanumeric() || c == '_'))
        };
        rest = if let Some((w, plain)) = WORDS.iter().find(|(w, _)| ends(w)) {
            out += plain;
            &tail[w.len()..]
        } else if let Some(r) = tail.strip_prefix("struct ") {
            out += "a table";
            r.trim_start_matches(|c: char| c.is_alphanumeric() || c == '_')
        } else {
            tail
        };
    }
    (out + rest)
        .replace("invalid type: sequence", "invalid type: array")
        .replace("invalid type: map", "invalid type: table")
        .replace(
            "invalid type: floating point",
            "invalid type: decimal number",
        )
}

/// Text echoed from a document or the command line, for a one-line message: control characters
/// (a carriage return in a quoted key, a line break in a `--set`, an ANSI escape) escaped, so
/// the terminal prints them as written instead of acting on them.
fn printable(text: &str) -> String {
    text.chars()
        .map(|c| match c.is_control() {
            true => c.escape_debug().to_string(),
            false => c.to_string(),
        })
        .collect()
}

/// toml's error as one line: where (line and column of its span in `text`) and what. Its own
/// message draws the line and a caret over several lines, and an error is one line here.
fn one_line(e: &toml::de::Error, text: &str) -> String {
    let what = printable(&plain_words(
        &e.message()
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect::<Vec<_>>()
            .join("; "),
    ));
    let Some(at) = e.span().map(|s| s.start.min(text.len())) else {
        return what;
    };
    let before = &text[..text.floor_char_boundary(at)];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    // The line itself names the key; long lines are cut, control characters escaped.
    let source = printable(
        &text
            .lines()
            .nth(line - 1)
            .unwrap_or("")
            .trim()
            .chars()
            .take(80)
            .collect::<String>(),
    );
    format!("line {line}, column {column} (`{source}`): {what}")
}

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("{origin}: `{key}` {problem}")]
    Invalid {
        origin: String,
        key: String,
        problem: String,
    },
    #[error("cannot read scene file {path}: {cause}")]
    Io { path: String, cause: std::io::Error },
    #[error(
        "scene file {path} is larger than {} MiB, the most a scene file may be; a scene is a few kilobytes of TOML (is this the right file?)",
        MAX_SCENE_BYTES >> 20
    )]
    TooLarge { path: String },
    #[error(
        "unknown scene `{0}`: not a built-in scene (run `splash scenes` to list them) and no such .toml file"
    )]
    Unknown(String),
}

/// A scene: its view, and the one simulation it runs. The loaders hand it out validated; code
/// that edits one afterwards (a study, a property test) calls `validate` itself.
///
/// It serialises as the file's flat shape (`fountain`, `surface`, `rain`, `sph`, the absent ones
/// `null`), because `checkpoint::fingerprint` is that JSON and `checkpoint::difference` names
/// its keys (`sph.spacing`): a checkpoint written before `SimConfig` existed still matches.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(into = "SceneFile")]
pub struct Scene {
    /// Human-readable name; defaults to the file stem or built-in name.
    pub name: String,
    pub output: Output,
    pub camera: Camera,
    pub sim: SimConfig,
    /// `[sky]`: the environment of a surface or fountain scene (SPH scenes refuse the table).
    pub sky: Sky,
    /// `[pool]`: the pool round a surface scene's water, or the fountain's basin.
    pub pool: Pool,
}

/// The simulation a scene runs, with its tables.
#[derive(Debug, Clone, PartialEq)]
pub enum SimConfig {
    /// `[fountain]`: the two-layer particle fountain.
    Fountain(Fountain),
    /// `[surface]`: height-field water, with `[rain]` falling on it if the file has one.
    Surface {
        surface: Surface,
        rain: Option<Rain>,
    },
    /// `[sph]`: 2D smoothed-particle hydrodynamics in the x–y plane.
    Sph(Sph),
}

/// The document as written: every simulation table optional. Only `into_scene` reads it, so the
/// rule of one simulation per scene is written once.
#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename = "Scene")]
struct SceneFile {
    #[serde(default)]
    name: String,
    #[serde(default)]
    output: Output,
    #[serde(default)]
    camera: Camera,
    fountain: Option<Fountain>,
    surface: Option<Surface>,
    /// Rain drops falling onto the `[surface]`.
    rain: Option<Rain>,
    /// 2D smoothed-particle hydrodynamics in the x–y plane.
    sph: Option<Sph>,
    /// Absent from SPH scenes' documents, which refuse them.
    #[serde(skip_serializing_if = "Option::is_none")]
    sky: Option<Sky>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pool: Option<Pool>,
}

impl SceneFile {
    /// The scene these tables describe: exactly one simulation table, `[rain]` only with a
    /// `[surface]`. `origin` names the document in the error.
    fn into_scene(self, origin: &str, default_name: &str) -> Result<Scene, SceneError> {
        let invalid = |key: &str, problem: &str| SceneError::Invalid {
            origin: origin.to_string(),
            key: key.to_string(),
            problem: problem.to_string(),
        };
        let SceneFile {
            name,
            output,
            camera,
            fountain,
            surface,
            mut rain,
            sph,
            sky,
            pool,
        } = self;
        let sim = match (fountain, surface, sph) {
            (Some(f), None, None) => SimConfig::Fountain(f),
            (None, Some(surface), None) => SimConfig::Surface {
                surface,
                rain: rain.take(),
            },
            (None, None, Some(s)) => SimConfig::Sph(s),
            (None, None, None) if rain.is_some() => {
                return Err(invalid(
                    "rain",
                    "needs a [surface] to fall on: add a [surface] table (rain is part of the surface simulation)",
                ));
            }
            (None, None, None) => {
                return Err(invalid(
                    "fountain",
                    "is missing: a scene needs one simulation table ([fountain], [surface] or [sph])",
                ));
            }
            (_, _, sph) => {
                return Err(invalid(
                    if sph.is_some() { "sph" } else { "surface" },
                    "cannot be combined with another simulation table: a scene runs one simulation",
                ));
            }
        };
        if rain.is_some() {
            return Err(invalid("rain", "needs a [surface] to fall on"));
        }
        if matches!(sim, SimConfig::Sph(_)) {
            for (key, table) in [("sky", sky.is_some()), ("pool", pool.is_some())] {
                if table {
                    return Err(invalid(
                        key,
                        "is for the surface and fountain scenes: an SPH scene is a 2D side view of its tank; remove the table",
                    ));
                }
            }
        }
        let name = if name.is_empty() {
            default_name.to_string()
        } else {
            name
        };
        Ok(Scene {
            name,
            output,
            camera,
            sim,
            sky: sky.unwrap_or_default(),
            pool: pool.unwrap_or_default(),
        })
    }
}

impl From<Scene> for SceneFile {
    fn from(scene: Scene) -> SceneFile {
        let (mut fountain, mut surface, mut rain, mut sph) = (None, None, None, None);
        let surroundings = !matches!(scene.sim, SimConfig::Sph(_));
        match scene.sim {
            SimConfig::Fountain(f) => fountain = Some(f),
            SimConfig::Surface {
                surface: s,
                rain: r,
            } => (surface, rain) = (Some(s), r),
            SimConfig::Sph(s) => sph = Some(s),
        }
        SceneFile {
            name: scene.name,
            output: scene.output,
            camera: scene.camera,
            fountain,
            surface,
            rain,
            sph,
            sky: surroundings.then_some(scene.sky),
            pool: surroundings.then_some(scene.pool),
        }
    }
}

/// A scene file's text, read no further than `MAX_SCENE_BYTES` (so `/dev/zero` or a huge file
/// is refused at once); `Err(None)`: it is longer.
fn read_limited(path: &Path) -> Result<String, Option<std::io::Error>> {
    use std::io::Read;
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    file.take(MAX_SCENE_BYTES + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_SCENE_BYTES {
        return Err(None);
    }
    String::from_utf8(bytes)
        .map_err(|e| Some(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))
}

impl Scene {
    /// Parse and validate a scene document. `origin` names it in errors (a path or `built-in x`).
    pub fn from_toml(text: &str, origin: &str, default_name: &str) -> Result<Scene, SceneError> {
        let scene = Scene::parse(text, origin, default_name)?;
        scene.validate(origin)?;
        Ok(scene)
    }

    /// A built-in scene by name, or a `.toml` file by path.
    pub fn load(spec: &str) -> Result<Scene, SceneError> {
        Scene::load_with(spec, &[])
    }

    /// `load`, with `key.path=value` overrides (`--set`) applied to the document before it is
    /// read, so they pass the same checks as the file. A value is TOML (`0.01`, `[0, 2, 5]`,
    /// `true`, `"text"`); a bare word is taken as a string (`sph.state=linear`). Tables that do
    /// not exist are created (`--set rain.rate=50` adds rain).
    pub fn load_with(spec: &str, overrides: &[String]) -> Result<Scene, SceneError> {
        let (scene, origin) = Scene::read(spec, overrides)?;
        scene.validate(&origin)?;
        Ok(scene)
    }

    /// `load_with`, then `edit` (the command line's flags: `--width`, `--seed`, …) on the typed
    /// scene, then the one validation of the result, so a flag passes the same checks as the
    /// file, and a file value a flag replaces is not checked. An error about a value the edit
    /// set names the origin `command-line flags`; one about a value from the file names the
    /// file (and its `--set`s), as `load_with` would.
    pub fn load_edited(
        spec: &str,
        sets: &[String],
        edit: impl FnOnce(&mut Scene),
    ) -> Result<Scene, SceneError> {
        let (mut scene, origin) = Scene::read(spec, sets)?;
        let unedited = serde_json::to_value(&scene).expect("a scene serialises to JSON");
        edit(&mut scene);
        scene.validate(&origin).map_err(|e| match e {
            SceneError::Invalid { key, problem, .. } => {
                let edited = serde_json::to_value(&scene).expect("a scene serialises to JSON");
                let set_by_edit =
                    overrides::lookup(&edited, &key) != overrides::lookup(&unedited, &key);
                SceneError::Invalid {
                    origin: if set_by_edit {
                        "command-line flags".into()
                    } else {
                        origin
                    },
                    key,
                    problem,
                }
            }
            other => other,
        })?;
        Ok(scene)
    }

    /// A document's tables as a scene, not yet validated.
    fn parse(text: &str, origin: &str, default_name: &str) -> Result<Scene, SceneError> {
        let file: SceneFile = toml::from_str(text).map_err(|e| SceneError::Parse {
            origin: origin.to_string(),
            message: one_line(&e, text),
        })?;
        let scene = file.into_scene(origin, default_name)?;
        // It parsed as a scene, so it parses as a table.
        if let Ok(doc) = text.parse::<toml::Table>() {
            shape::check(&doc, &scene, origin)?;
        }
        Ok(scene)
    }

    /// The scene `spec` names with `overrides` applied, not yet validated, and how errors name
    /// it.
    fn read(spec: &str, overrides: &[String]) -> Result<(Scene, String), SceneError> {
        let (text, origin, stem) = Scene::source(spec)?;
        if overrides.is_empty() {
            let scene = Scene::parse(&text, &origin, &stem)?;
            return Ok((scene, origin));
        }
        let parse_err = |origin: &str, message: String| SceneError::Parse {
            origin: origin.to_string(),
            message,
        };
        let mut doc: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| parse_err(&origin, one_line(&e, &text)))?;
        // A `--set` is echoed in every message: a line break in it would break the one line.
        for o in overrides {
            overrides::apply(&mut doc, o).map_err(|problem| {
                parse_err(&format!("--set {}", printable(o)), printable(&problem))
            })?;
            // A new shape does not take the old one's keys (a bump's `width` on flat water):
            // switching the shape drops them, as writing the table anew would.
            if o.split_once('=')
                .is_some_and(|(k, _)| k.trim() == "surface.initial.shape")
            {
                Initial::keep_keys_of_shape(&mut doc);
            }
        }
        let origin = format!(
            "{origin} with --set {}",
            printable(&overrides.join(" --set "))
        );
        // Edited, the document has lost its line numbers: the message is one line.
        let file = SceneFile::deserialize(toml::Value::Table(doc.clone())).map_err(|e| {
            parse_err(
                &origin,
                printable(&plain_words(&e.to_string().trim_end().replace('\n', " "))),
            )
        })?;
        let scene = file.into_scene(&origin, &stem)?;
        shape::check(&doc, &scene, &origin)?;
        Ok((scene, origin))
    }

    /// The text of a built-in scene or a file, how errors name it, and its default name.
    fn source(spec: &str) -> Result<(String, String, String), SceneError> {
        let builtin = RENAMED
            .iter()
            .find(|(old, _)| *old == spec)
            .map_or(spec, |(_, new)| new);
        if let Some((name, _, text)) = BUILTIN.iter().find(|(n, _, _)| *n == builtin) {
            return Ok((
                text.to_string(),
                format!("built-in scene `{name}`"),
                name.to_string(),
            ));
        }
        let path = Path::new(spec);
        if !path.exists() {
            return Err(SceneError::Unknown(spec.to_string()));
        }
        let text = read_limited(path).map_err(|cause| match cause {
            None => SceneError::TooLarge {
                path: spec.to_string(),
            },
            Some(cause) => SceneError::Io {
                path: spec.to_string(),
                cause,
            },
        })?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".into());
        Ok((text, spec.to_string(), stem))
    }

    /// Check every value; the error names the key and what would be accepted.
    pub fn validate(&self, origin: &str) -> Result<(), SceneError> {
        let mut v = Validator::new(origin);
        validate_name(&mut v, &self.name);
        view::validate_output(&mut v, &self.output);
        view::validate_camera(&mut v, &self.camera);
        match &self.sim {
            SimConfig::Fountain(f) => fountain::validate_fountain(&mut v, f),
            SimConfig::Surface { surface, rain } => {
                surface::validate_surface(&mut v, surface);
                if let Some(r) = rain {
                    surface::validate_rain(&mut v, r, surface);
                }
            }
            SimConfig::Sph(s) => sph::validate_sph(&mut v, s),
        }
        if !matches!(self.sim, SimConfig::Sph(_)) {
            look::validate_sky(&mut v, &self.sky);
            let surface = matches!(self.sim, SimConfig::Surface { .. });
            look::validate_pool(&mut v, &self.pool, surface);
        }
        v.finish()
    }

    /// Give every random generator of the scene this seed (`--seed`). SPH has none: its seed is
    /// set anyway, so that validation refuses a `--seed` that could change nothing, naming it.
    pub fn set_seed(&mut self, seed: u64) {
        match &mut self.sim {
            SimConfig::Fountain(f) => f.seed = seed,
            SimConfig::Surface { surface, rain } => {
                if let Some(r) = rain {
                    r.seed = seed;
                }
                if let Initial::Drops { seed: s, .. } = &mut surface.initial {
                    *s = seed;
                }
            }
            SimConfig::Sph(s) => s.seed = seed,
        }
    }

    /// Whether the simulation draws random numbers, so a seed changes its frames: the
    /// fountain's spray, rain, random drops. SPH and a surface without them draw none.
    pub fn is_random(&self) -> bool {
        match &self.sim {
            SimConfig::Fountain(_) => true,
            SimConfig::Surface { surface, rain } => {
                rain.is_some() || matches!(surface.initial, Initial::Drops { .. })
            }
            SimConfig::Sph(_) => false,
        }
    }

    /// Non-fatal advice: settings that work but sit close to a limit.
    pub fn warnings(&self) -> Vec<String> {
        match &self.sim {
            SimConfig::Sph(s) => sph::sph_warnings(s),
            SimConfig::Fountain(_) | SimConfig::Surface { .. } => Vec::new(),
        }
    }

    // Projections for code that knows which simulation it holds (tests, benches, a study
    // editing one table); code that handles every simulation matches on `sim`.

    pub fn fountain(&self) -> Option<&Fountain> {
        match &self.sim {
            SimConfig::Fountain(f) => Some(f),
            _ => None,
        }
    }

    pub fn fountain_mut(&mut self) -> Option<&mut Fountain> {
        match &mut self.sim {
            SimConfig::Fountain(f) => Some(f),
            _ => None,
        }
    }

    pub fn surface(&self) -> Option<&Surface> {
        match &self.sim {
            SimConfig::Surface { surface, .. } => Some(surface),
            _ => None,
        }
    }

    pub fn surface_mut(&mut self) -> Option<&mut Surface> {
        match &mut self.sim {
            SimConfig::Surface { surface, .. } => Some(surface),
            _ => None,
        }
    }

    /// The rain of a wave scene that has one.
    pub fn rain(&self) -> Option<&Rain> {
        match &self.sim {
            SimConfig::Surface { rain, .. } => rain.as_ref(),
            _ => None,
        }
    }

    pub fn sph(&self) -> Option<&Sph> {
        match &self.sim {
            SimConfig::Sph(s) => Some(s),
            _ => None,
        }
    }

    pub fn sph_mut(&mut self) -> Option<&mut Sph> {
        match &mut self.sim {
            SimConfig::Sph(s) => Some(s),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use validate::testing::{assert_refused, parse};

    #[test]
    fn builtin_scenes_parse_and_validate() {
        for (name, _, _) in BUILTIN {
            let s = Scene::load(name).unwrap();
            assert_eq!(&s.name, name);
        }
    }

    #[test]
    fn unknown_key_is_refused_with_its_name_and_line() {
        let e = parse("[fountain]\nseed = 3\nsped = 2\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("test.toml"), "{e}");
        assert!(e.contains("sped"), "{e}");
        assert!(e.contains("line 3"), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
        let e = parse("[fountain]\nseed = \n").unwrap_err().to_string();
        assert!(e.contains("line 2, column 8"), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }

    #[test]
    fn a_scene_runs_exactly_one_simulation() {
        let sph = "[sph]\ndomain = [0, 0, 1, 1]\nblocks = [[0, 0, 0.5, 0.5]]\n";
        assert_refused(&[
            ("[output]\n", "fountain"),
            ("[rain]\n[fountain]\n", "rain"),
            ("[rain]\n", "rain"),
            ("[surface]\n[fountain]\n", "surface"),
            (&format!("{sph}[fountain]\n"), "sph"),
            (&format!("{sph}[surface]\n[rain]\n"), "sph"),
        ]);
        // The wording a user sees is what it was before `SimConfig`.
        let problem = |text: &str| match parse(text) {
            Err(SceneError::Invalid { problem, .. }) => problem,
            other => panic!("{text}: {other:?}"),
        };
        assert_eq!(
            problem("[output]\n"),
            "is missing: a scene needs one simulation table ([fountain], [surface] or [sph])"
        );
        assert_eq!(
            problem("[surface]\n[fountain]\n"),
            "cannot be combined with another simulation table: a scene runs one simulation"
        );
        assert_eq!(
            problem("[rain]\n[fountain]\n"),
            "needs a [surface] to fall on"
        );
        let s = parse("[surface]\n[rain]\n").unwrap();
        assert!(matches!(s.sim, SimConfig::Surface { rain: Some(_), .. }));
    }

    #[test]
    fn seed_reaches_every_generator() {
        let mut s = parse("[surface]\n[surface.initial]\nshape = \"drops\"\ncount = 2\namplitude = 0.01\nwidth = 0.02\n[rain]\n").unwrap();
        s.set_seed(77);
        assert_eq!(s.rain().unwrap().seed, 77);
        assert!(matches!(
            s.surface().unwrap().initial,
            Initial::Drops { seed: 77, .. }
        ));
    }

    #[test]
    fn rust_types_in_parse_errors_are_said_in_words() {
        let e = parse("[output]\nframes = -3\n[fountain]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("expected a whole number from 0 to 4294967295") && !e.contains("u32"),
            "{e}"
        );
        let sets = |set: &str| {
            Scene::load_with("fountain", &[set.to_string()])
                .unwrap_err()
                .to_string()
        };
        let e = sets("fountain.seed=-5");
        assert!(
            e.contains("from 0 to 9223372036854775807") && !e.contains("u64"),
            "{e}"
        );
        assert!(e.contains("`fountain.seed`"), "{e}");
        // Beyond TOML's integers: the message gives the limit it can take.
        let e = sets("fountain.seed=18446744073709551615");
        assert!(e.contains("from 0 to 9223372036854775807"), "{e}");
        let e = sets("fountain.layers=[1]");
        assert!(
            e.contains("expected a table") && !e.contains("struct"),
            "{e}"
        );
        let e = sets("fountain.layers=1");
        assert!(
            e.contains("expected an array") && !e.contains("sequence"),
            "{e}"
        );
        let e = sets("output.samples=1.5");
        assert!(e.contains("decimal number `1.5`, expected a whole"), "{e}");
        // Only whole words are rewritten.
        assert_eq!(plain_words("expected u32s"), "expected u32s");
    }

    #[test]
    fn every_initial_key_is_optional_and_the_shape_switches_by_set() {
        for (shape, keys) in Initial::KEYS {
            let text = format!("[surface]\n[surface.initial]\nshape = \"{shape}\"\n");
            let s = parse(&text).unwrap();
            // Written back, the shape has exactly the keys the list names.
            let toml::Value::Table(t) =
                toml::Value::try_from(&s.surface().unwrap().initial).unwrap()
            else {
                panic!("{shape}");
            };
            let mut written: Vec<&str> = t.keys().map(String::as_str).collect();
            let mut listed: Vec<&str> = keys.iter().copied().chain(["shape"]).collect();
            written.sort();
            listed.sort();
            assert_eq!(written, listed, "{shape}");
        }
        let set = |sets: &[&str]| {
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            Scene::load_with("surface-drop", &sets).map(|s| s.surface().unwrap().initial.clone())
        };
        assert_eq!(
            set(&["surface.initial.shape=flat"]).unwrap(),
            Initial::Flat {}
        );
        // A key both shapes take is kept; a key set after the switch is read.
        assert_eq!(
            set(&[
                "surface.initial.shape=plane",
                "surface.initial.wavelength=0.5"
            ])
            .unwrap(),
            Initial::Plane {
                amplitude: 0.05,
                wavelength: 0.5,
                direction_deg: 0.0
            }
        );
        // A key the new shape does not take, set after the switch, is still refused.
        let e = set(&["surface.initial.shape=flat", "surface.initial.width=1"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("width"), "{e}");
        let e = set(&["surface.initial.shape=wobbly"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("wobbly"), "{e}");
    }

    #[test]
    fn a_name_with_an_escape_or_of_a_page_is_refused() {
        let e = parse("name = \"a\\u001b[31mred\"\n[fountain]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`name`") && e.contains("\\u{1b}"), "{e}");
        assert!(!e.contains('\u{1b}'), "{e}");
        let long = format!("name = \"{}\"\n[fountain]\n", "n".repeat(201));
        assert!(parse(&long).unwrap_err().to_string().contains("`name`"));
    }

    #[test]
    fn the_old_surface_scene_names_load_the_renamed_scenes() {
        for (old, new) in RENAMED {
            let s = Scene::load(old).unwrap();
            assert_eq!(&s.name, new);
            assert_eq!(s, Scene::load(new).unwrap());
        }
    }

    #[test]
    fn a_scene_file_is_read_no_further_than_its_limit() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("huge.toml");
        // Sparse: 16 MiB and one byte of zeros, on no disk.
        let file = std::fs::File::create(&path).unwrap();
        file.set_len(MAX_SCENE_BYTES + 1).unwrap();
        for spec in [path.to_str().unwrap(), "/dev/zero"] {
            let e = Scene::load(spec).unwrap_err();
            assert!(matches!(e, SceneError::TooLarge { .. }), "{e}");
            assert!(e.to_string().contains("16 MiB"), "{e}");
        }
        // At the limit it is read (and refused as TOML: it is zeros).
        file.set_len(MAX_SCENE_BYTES).unwrap();
        let e = Scene::load(path.to_str().unwrap()).unwrap_err();
        assert!(matches!(e, SceneError::Parse { .. }), "{e}");
    }

    #[test]
    fn unknown_scene_name_says_how_to_list() {
        let e = Scene::load("no-such-scene").unwrap_err().to_string();
        assert!(e.contains("splash scenes"), "{e}");
    }

    /// What `checkpoint::fingerprint` hashes into every checkpoint: computed on the scene as it
    /// was before `SimConfig` (one optional field per table), so old checkpoints still resume.
    #[test]
    fn a_scene_serialises_in_the_flat_file_shape() {
        let rain = Scene::load("surface-rain").unwrap();
        assert_eq!(
            serde_json::to_string(&rain).unwrap(),
            r#"{"name":"surface-rain","output":{"width":1280,"height":720,"frames":300,"fps":50.0,"steps_per_frame":2,"samples":1,"background":[0.02,0.03,0.06],"png_compression":"fast"},"camera":{"eye":[0.0,1.55,2.25],"look_at":[0.0,-0.25,-0.15],"up":[0.0,1.0,0.0],"fov_y_deg":45.0,"near":0.1,"far":100.0},"fountain":null,"surface":{"cols":256,"rows":256,"cell_size":0.01,"wave_speed":0.5,"dt":0.01,"auto_substeps":false,"max_substeps":16,"damping":0.3,"damping_per_step":null,"initial":{"shape":"flat"},"strokes":[],"colour":[0.05,0.25,0.45],"shininess":100.0},"rain":{"seed":1,"rate":25.0,"area":null,"height":1.2,"velocity":[0.0,-1.5,0.0],"speed_variance":0.2,"gravity":9.81,"size":0.015,"impact":1.0,"radius":0.025,"colour":[0.75,0.85,1.0,0.8]},"sph":null,"sky":{"show":true,"zenith":[0.22,0.42,0.72],"horizon":[0.72,0.82,0.92],"ground":[0.42,0.43,0.38],"sun":[0.0,0.5,-1.0]},"pool":{"show":true,"depth":0.3,"rim":0.05,"deck":0.6,"tile":0.16,"size":null,"colour":[0.45,0.72,0.8],"grout":[0.88,0.92,0.92],"deck_colour":[0.66,0.62,0.55],"clarity":0.6}}"#
        );
        let emitter = Scene::load("sph-emitter").unwrap();
        assert_eq!(
            crate::checkpoint::fingerprint(&emitter),
            r#"{"camera":{"eye":[0.5,0.5,2.0999999046325684],"far":100.0,"fov_y_deg":30.0,"look_at":[0.5,0.5,0.0],"near":0.10000000149011612,"up":[0.0,1.0,0.0]},"fountain":null,"name":"sph-emitter","output":{"background":[0.019999999552965164,0.029999999329447746,0.05999999865889549],"height":720,"samples":1,"steps_per_frame":2,"width":1280},"rain":null,"sph":{"artificial_viscosity":0.1,"blocks":[],"cfl":0.4,"colour_by":"speed","colour_range":null,"density_tolerance":0.0005,"divergence_tolerance":0.001,"domain":[0.0,0.0,1.0,1.0],"dt":0.01,"emitter":{"direction_deg":-15.0,"max_particles":1200,"position":[0.08,0.85],"rate":120.0,"speed":1.5,"start":0.0},"fixed_dt":null,"gamma":7.0,"gravity":9.81,"gravity_ramp":0.0,"kernel":"wendland","liquid":{"colour":[0.1599999964237213,0.5199999809265137,0.800000011920929],"deep_colour":[0.019999999552965164,0.10000000149011612,0.30000001192092896],"depth":0.25,"foam_colour":[0.9200000166893005,0.9599999785423279,1.0,0.8500000238418579],"foam_density":0.5,"foam_speed":null,"radius":2.0,"rim_colour":[0.800000011920929,0.9300000071525574,1.0],"wall_colour":[0.41999998688697815,0.44999998807907104,0.5]},"look":"liquid","max_iterations":100,"max_substeps":10000,"min_iterations":2,"point_size":null,"rest_density":1000.0,"seed":1,"solver":"dfsph","sound_speed":0.0,"spacing":0.01,"state":"tait","support":3.0,"viscosity":1e-6,"wall_friction":0.005,"walls":"particles"},"surface":null}"#
        );
        let mut finer = emitter.clone();
        finer.sph_mut().unwrap().spacing = 0.005;
        let now = crate::checkpoint::fingerprint(&finer);
        let saved = crate::checkpoint::fingerprint(&emitter);
        let d = crate::checkpoint::difference(&saved, &now).unwrap();
        assert!(d.starts_with("sph.spacing: 0.01"), "{d}");
    }

    #[test]
    fn an_edit_is_validated_once_with_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("narrow.toml");
        std::fs::write(&path, "[output]\nwidth = 0\n[fountain]\ndt = nan\n").unwrap();
        let spec = path.to_str().unwrap();
        // The file alone is refused, naming it and nothing else.
        let e = Scene::load_edited(spec, &[], |_| {})
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(&format!("{spec}: `output.width`")), "{e}");
        // An edit that fixes both values makes it valid: it was not checked before the edit.
        let s = Scene::load_edited(spec, &[], |s| {
            s.output.width = 64;
            s.fountain_mut().unwrap().dt = 0.01;
        })
        .unwrap();
        assert_eq!(s.output.width, 64);
        // A bad value the edit set is named as the flags'; one from the file, as the file's.
        let e = Scene::load_edited("fountain", &[], |s| s.output.width = 0)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("command-line flags: `output.width`"), "{e}");
        let sets = ["fountain.dt=-1".to_string()];
        let e = Scene::load_edited("fountain", &sets, |s| s.output.frames = 3)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("built-in scene `fountain` with --set fountain.dt=-1: `fountain.dt`"),
            "{e}"
        );
        let e = Scene::load_edited(spec, &[], |s| s.output.width = 64)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(&format!("{spec}: `fountain.dt`")), "{e}");
    }
}
