//! Where a scene comes from and how it is read: the built-in scenes, scene files read within
//! their limit, and `--set` overrides and flag edits applied before the one validation.

use std::path::Path;

use serde::Deserialize;

use super::error::{one_line, plain_words, printable};
use super::file::SceneFile;
use super::{Initial, Scene, SceneError, overrides, shape};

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
        "sph-dam-break-3d",
        "3D SPH dam break: a cubic column across a tank's width, drawn as particles",
        include_str!("../../scenes/sph-dam-break-3d.toml"),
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::validate::testing::parse;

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
