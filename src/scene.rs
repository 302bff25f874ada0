//! Scene files: typed, validated configuration.
//!
//! A scene is a TOML document with one table per concern (`[output]`, `[camera]`) and one per
//! simulation (`[fountain]`, …). Unknown keys are refused by serde, and `Scene::validate` checks
//! every value, so nothing downstream has to re-check a size or guard against a NaN. Every key,
//! its unit and its default is documented in `scenes/README.md`; the `Default` impls here are the
//! single source of those defaults.

use std::path::Path;

use serde::Deserialize;

/// The scenes shipped inside the binary, so `splash render fountain` works from any folder.
pub const BUILTIN: &[(&str, &str, &str)] = &[(
    "fountain",
    "two-layer particle fountain (thesis ch. 4)",
    include_str!("../scenes/fountain.toml"),
)];

/// Largest frame edge we accept: far above any video format, well below what would make a
/// single frame buffer absurd (16384² RGBA = 1 GiB).
pub const MAX_EDGE: u32 = 16384;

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
        "unknown scene `{0}`: not a built-in scene (run `splash scenes` to list them) and no such .toml file"
    )]
    Unknown(String),
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Human-readable name; defaults to the file stem or built-in name.
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub output: Output,
    #[serde(default)]
    pub camera: Camera,
    pub fountain: Option<Fountain>,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Output {
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Number of frames to write.
    pub frames: u32,
    /// Playback rate in frames per second (metadata for video tools; it does not change physics).
    pub fps: f64,
    /// Physics steps between two output frames.
    pub steps_per_frame: u32,
    /// MSAA samples per pixel (1 = no multisampling); clamped to what the driver offers.
    pub samples: u32,
    /// Background colour, RGB in 0..1 (sRGB values as written to the PNG).
    pub background: [f32; 3],
}

impl Default for Output {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            frames: 300,
            fps: 50.0,
            steps_per_frame: 2,
            samples: 4,
            background: [0.02, 0.03, 0.06],
        }
    }
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Camera {
    /// Eye position, metres.
    pub eye: [f32; 3],
    /// Point the camera looks at, metres.
    pub look_at: [f32; 3],
    /// Up direction (need not be unit length; must not be parallel to the view direction).
    pub up: [f32; 3],
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    /// Near clipping plane distance, metres.
    pub near: f32,
    /// Far clipping plane distance, metres.
    pub far: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            eye: [0.0, 1.0, 4.0],
            look_at: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 45.0,
            near: 0.1,
            far: 100.0,
        }
    }
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Fountain {
    /// Seed of the random generator (azimuths, speed and angle variances).
    pub seed: u64,
    /// Physics time step, seconds.
    pub dt: f64,
    /// Gravitational acceleration along −y, m/s².
    pub gravity: f64,
    /// A batch of particles is born every this many steps.
    pub batch_every: u32,
    /// Particles per batch, split between the layers in proportion to their `share`.
    pub batch_size: u32,
    /// Particles die when their height drops below this, metres (the basin's water level).
    pub floor: f64,
    /// Point sprite diameter, metres (it shrinks with distance like any object).
    pub point_size: f32,
    /// Particle colour, RGBA in 0..1 (alpha is the opacity of the disc's centre).
    pub colour: [f32; 4],
    /// The fountain's layers (the thesis: a lower, wider one and an upper, higher one).
    pub layers: Vec<Layer>,
}

impl Default for Fountain {
    fn default() -> Self {
        Self {
            seed: 1,
            dt: 0.01,
            gravity: 9.81,
            batch_every: 4,
            batch_size: 80,
            floor: 0.0,
            point_size: 0.035,
            colour: [0.25, 0.5, 1.0, 0.7],
            layers: vec![
                Layer {
                    share: 2,
                    speed: 4.2,
                    speed_variance: 0.15,
                    elevation_deg: 58.0,
                    elevation_variance_deg: 2.0,
                },
                Layer {
                    share: 1,
                    speed: 5.6,
                    speed_variance: 0.15,
                    elevation_deg: 82.0,
                    elevation_variance_deg: 2.0,
                },
            ],
        }
    }
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Layer {
    /// Relative share of each batch (integer weight; 2 and 1 give the thesis's 2/3 : 1/3).
    pub share: u32,
    /// Mean launch speed, m/s.
    pub speed: f64,
    /// Launch speed varies uniformly in `speed ± speed_variance`, m/s.
    pub speed_variance: f64,
    /// Mean launch angle above the horizontal, degrees (90 = straight up).
    pub elevation_deg: f64,
    /// Launch angle varies uniformly in `elevation_deg ± elevation_variance_deg`, degrees.
    pub elevation_variance_deg: f64,
}

impl Default for Layer {
    fn default() -> Self {
        Self {
            share: 1,
            speed: 5.0,
            speed_variance: 0.1,
            elevation_deg: 75.0,
            elevation_variance_deg: 2.0,
        }
    }
}

impl Scene {
    /// Parse and validate a scene document. `origin` names it in errors (a path or `built-in x`).
    pub fn from_toml(text: &str, origin: &str, default_name: &str) -> Result<Scene, SceneError> {
        let mut scene: Scene = toml::from_str(text).map_err(|e| SceneError::Parse {
            origin: origin.to_string(),
            message: e.to_string().trim_end().replace('\n', "\n  "),
        })?;
        if scene.name.is_empty() {
            scene.name = default_name.to_string();
        }
        scene.validate(origin)?;
        Ok(scene)
    }

    /// A built-in scene by name, or a `.toml` file by path.
    pub fn load(spec: &str) -> Result<Scene, SceneError> {
        if let Some((name, _, text)) = BUILTIN.iter().find(|(n, _, _)| *n == spec) {
            return Scene::from_toml(text, &format!("built-in scene `{name}`"), name);
        }
        let path = Path::new(spec);
        if !path.exists() {
            return Err(SceneError::Unknown(spec.to_string()));
        }
        let text = std::fs::read_to_string(path).map_err(|cause| SceneError::Io {
            path: spec.to_string(),
            cause,
        })?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".into());
        Scene::from_toml(&text, spec, &stem)
    }

    /// Check every value; the error names the key and what would be accepted.
    pub fn validate(&self, origin: &str) -> Result<(), SceneError> {
        let mut v = Validator {
            origin,
            error: None,
        };
        let o = &self.output;
        v.range_u32("output.width", o.width, 1, MAX_EDGE);
        v.range_u32("output.height", o.height, 1, MAX_EDGE);
        v.range_u32("output.frames", o.frames, 1, 10_000_000);
        v.positive("output.fps", o.fps);
        v.range_u32("output.steps_per_frame", o.steps_per_frame, 1, 1_000_000);
        v.range_u32("output.samples", o.samples, 1, 64);
        for (i, c) in o.background.iter().enumerate() {
            v.unit(&format!("output.background[{i}]"), *c as f64);
        }

        let c = &self.camera;
        for (name, p) in [("eye", c.eye), ("look_at", c.look_at), ("up", c.up)] {
            for (i, x) in p.iter().enumerate() {
                v.finite(&format!("camera.{name}[{i}]"), *x as f64);
            }
        }
        let eye = glam::Vec3::from(c.eye);
        let dir = glam::Vec3::from(c.look_at) - eye;
        if dir.length() < 1e-6 {
            v.fail("camera.look_at", "must differ from camera.eye");
        } else if dir.normalize().cross(glam::Vec3::from(c.up)).length() < 1e-4 {
            v.fail(
                "camera.up",
                "must not be zero or parallel to the view direction (look_at − eye)",
            );
        }
        if !(c.fov_y_deg > 0.5 && c.fov_y_deg < 179.0) {
            v.fail(
                "camera.fov_y_deg",
                &format!("must be in (0.5, 179) degrees (got {})", c.fov_y_deg),
            );
        }
        v.positive("camera.near", c.near as f64);
        if c.far.is_nan() || c.far <= c.near {
            v.fail(
                "camera.far",
                &format!("must be greater than camera.near (got {})", c.far),
            );
        }

        match &self.fountain {
            Some(f) => validate_fountain(&mut v, f),
            None => v.fail(
                "fountain",
                "is missing: a scene needs at least one simulation table ([fountain])",
            ),
        }
        v.error.map_or(Ok(()), Err)
    }

    /// Seconds of simulated time between two output frames.
    pub fn frame_time(&self) -> f64 {
        let dt = self.fountain.as_ref().map_or(0.0, |f| f.dt);
        dt * self.output.steps_per_frame as f64
    }
}

fn validate_fountain(v: &mut Validator, f: &Fountain) {
    v.positive("fountain.dt", f.dt);
    if f.dt > 1.0 {
        v.fail(
            "fountain.dt",
            &format!("must be at most 1 s (got {})", f.dt),
        );
    }
    v.finite("fountain.gravity", f.gravity);
    v.range_u32("fountain.batch_every", f.batch_every, 1, 1_000_000);
    v.range_u32("fountain.batch_size", f.batch_size, 0, 1_000_000);
    v.finite("fountain.floor", f.floor);
    v.positive("fountain.point_size", f.point_size as f64);
    for (i, c) in f.colour.iter().enumerate() {
        v.unit(&format!("fountain.colour[{i}]"), *c as f64);
    }
    if f.layers.is_empty() {
        v.fail("fountain.layers", "must list at least one layer");
    }
    if f.layers.iter().map(|l| l.share as u64).sum::<u64>() == 0 {
        v.fail("fountain.layers", "need a total share above 0");
    }
    for (i, l) in f.layers.iter().enumerate() {
        let k = |s: &str| format!("fountain.layers[{i}].{s}");
        v.range_u32(&k("share"), l.share, 0, 1_000_000);
        v.positive(&k("speed"), l.speed);
        v.non_negative(&k("speed_variance"), l.speed_variance);
        if l.speed_variance >= l.speed {
            v.fail(
                &k("speed_variance"),
                "must be smaller than speed (a launch speed must stay positive)",
            );
        }
        v.finite(&k("elevation_deg"), l.elevation_deg);
        v.non_negative(&k("elevation_variance_deg"), l.elevation_variance_deg);
        let lo = l.elevation_deg - l.elevation_variance_deg;
        let hi = l.elevation_deg + l.elevation_variance_deg;
        if !(lo > 0.0 && hi <= 90.0) {
            v.fail(
                &k("elevation_deg"),
                &format!(
                    "± elevation_variance_deg must stay within (0, 90] degrees so particles rise (got {lo}..{hi})"
                ),
            );
        }
    }
}

/// Collects the first validation failure with its key.
struct Validator<'a> {
    origin: &'a str,
    error: Option<SceneError>,
}

impl Validator<'_> {
    fn fail(&mut self, key: &str, problem: &str) {
        if self.error.is_none() {
            self.error = Some(SceneError::Invalid {
                origin: self.origin.to_string(),
                key: key.to_string(),
                problem: problem.to_string(),
            });
        }
    }
    fn finite(&mut self, key: &str, x: f64) {
        if !x.is_finite() {
            self.fail(key, &format!("must be a finite number (got {x})"));
        }
    }
    fn positive(&mut self, key: &str, x: f64) {
        if !(x.is_finite() && x > 0.0) {
            self.fail(key, &format!("must be a finite number > 0 (got {x})"));
        }
    }
    fn non_negative(&mut self, key: &str, x: f64) {
        if !(x.is_finite() && x >= 0.0) {
            self.fail(key, &format!("must be a finite number ≥ 0 (got {x})"));
        }
    }
    fn unit(&mut self, key: &str, x: f64) {
        if !(0.0..=1.0).contains(&x) {
            self.fail(key, &format!("must be in 0..1 (got {x})"));
        }
    }
    fn range_u32(&mut self, key: &str, x: u32, lo: u32, hi: u32) {
        if x < lo || x > hi {
            self.fail(key, &format!("must be in {lo}..={hi} (got {x})"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scene, SceneError> {
        Scene::from_toml(text, "test.toml", "test")
    }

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
    }

    #[test]
    fn bad_values_name_their_key() {
        let cases = [
            ("[output]\nwidth = 0\n[fountain]\n", "output.width"),
            ("[fountain]\ndt = -0.01\n", "fountain.dt"),
            ("[fountain]\ndt = nan\n", "fountain.dt"),
            (
                "[camera]\neye = [0,0,0]\nlook_at = [0,0,0]\n[fountain]\n",
                "camera.look_at",
            ),
            (
                "[camera]\neye = [0,0,4]\nup = [0,0,-1]\n[fountain]\n",
                "camera.up",
            ),
            (
                "[fountain]\n[[fountain.layers]]\nspeed = 1\nspeed_variance = 2\n",
                "fountain.layers[0].speed_variance",
            ),
            (
                "[output]\nbackground = [0, 2, 0]\n[fountain]\n",
                "output.background[1]",
            ),
            ("[output]\n", "fountain"),
        ];
        for (text, key) in cases {
            match parse(text) {
                Err(SceneError::Invalid { key: k, .. }) => assert_eq!(k, key, "{text}"),
                other => panic!("{text}: expected invalid {key}, got {other:?}"),
            }
        }
    }

    #[test]
    fn negative_size_is_a_parse_error_naming_the_key() {
        let e = parse("[output]\nwidth = -5\n[fountain]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("width"), "{e}");
    }

    #[test]
    fn defaults_fill_missing_keys() {
        let s = parse("[fountain]\n").unwrap();
        assert_eq!(s.output, Output::default());
        assert_eq!(s.fountain.unwrap(), Fountain::default());
    }

    #[test]
    fn unknown_scene_name_says_how_to_list() {
        let e = Scene::load("no-such-scene").unwrap_err().to_string();
        assert!(e.contains("splash scenes"), "{e}");
    }
}
