//! The `[output]` and `[camera]` tables: what every scene has, whatever it simulates.

use serde::{Deserialize, Serialize};

use super::validate::Validator;

/// Farthest a camera point may be from the origin, metres: the scenes are metres across, and
/// f32 view maths at ±3e38 renders blank frames.
pub const MAX_CAMERA_COORD: f32 = 1e6;
/// Nearest clipping plane accepted, metres, and the largest far/near ratio: a 24-bit depth buffer
/// resolves nothing beyond it.
pub const MIN_NEAR: f32 = 1e-4;
pub const MAX_DEPTH_RATIO: f32 = 1e6;

/// Playback rates accepted, frames per second.
pub const MIN_FPS: f64 = 0.01;
pub const MAX_FPS: f64 = 1000.0;

/// Largest frame edge we accept: far above any video format, well below what would make a
/// single frame buffer absurd (16384² RGBA = 1 GiB).
pub const MAX_EDGE: u32 = 16384;

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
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
    /// MSAA samples per pixel (1 = no multisampling); refused above what the driver offers.
    pub samples: u32,
    /// Background colour, RGB in 0..1 (sRGB values as written to the PNG).
    pub background: [f32; 3],
    /// How hard the PNG encoder works; the pixels are the same at every level.
    pub png_compression: PngCompression,
}

/// `output.png_compression`: encoding time against file size (measured in `output::png`).
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum PngCompression {
    /// Fast enough to keep up with the render on two cores.
    #[default]
    Fast,
    /// zlib's default level: a few times smaller frames at many times the time.
    Default,
    /// zlib's best level: a few per cent smaller again at over twice `default`'s time.
    Best,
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
            png_compression: PngCompression::Fast,
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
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

pub(super) fn validate_output(v: &mut Validator, o: &Output) {
    v.range_u32("output.width", o.width, 1, MAX_EDGE);
    v.range_u32("output.height", o.height, 1, MAX_EDGE);
    v.range_u32("output.frames", o.frames, 1, 10_000_000);
    // ffmpeg and the APNG frame delay need a rate a player can show; refused here, not after
    // the render.
    if !(o.fps >= MIN_FPS && o.fps <= MAX_FPS) {
        v.fail(
            "output.fps",
            &format!("must be in {MIN_FPS}..={MAX_FPS} frames/s (got {})", o.fps),
        );
    }
    v.range_u32("output.steps_per_frame", o.steps_per_frame, 1, 1_000_000);
    v.range_u32("output.samples", o.samples, 1, 64);
    v.colour("output.background", &o.background);
}

pub(super) fn validate_camera(v: &mut Validator, c: &Camera) {
    for (name, p) in [("eye", c.eye), ("look_at", c.look_at), ("up", c.up)] {
        for (i, x) in p.iter().enumerate() {
            let key = format!("camera.{name}[{i}]");
            v.finite(&key, *x as f64);
            if x.abs() > MAX_CAMERA_COORD {
                v.fail(
                    &key,
                    &format!("must be within ±{MAX_CAMERA_COORD:e} m (got {x:e})"),
                );
            }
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
    if !(c.near >= MIN_NEAR && c.near.is_finite()) {
        v.fail(
            "camera.near",
            &format!("must be at least {MIN_NEAR} m (got {})", c.near),
        );
    }
    if c.far.is_nan() || c.far <= c.near {
        v.fail(
            "camera.far",
            &format!("must be greater than camera.near (got {})", c.far),
        );
    } else if c.far > MAX_DEPTH_RATIO * c.near {
        v.fail(
            "camera.far",
            &format!(
                "must be at most {MAX_DEPTH_RATIO:e} × camera.near = {} m, or depth is lost (got {})",
                MAX_DEPTH_RATIO * c.near,
                c.far
            ),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::validate::testing::{assert_refused, parse};

    #[test]
    fn bad_output_and_camera_values_name_their_key() {
        assert_refused(&[
            ("[output]\nwidth = 0\n[fountain]\n", "output.width"),
            (
                "[camera]\neye = [0,0,0]\nlook_at = [0,0,0]\n[fountain]\n",
                "camera.look_at",
            ),
            (
                "[camera]\neye = [0,0,4]\nup = [0,0,-1]\n[fountain]\n",
                "camera.up",
            ),
            (
                "[output]\nbackground = [0, 2, 0]\n[fountain]\n",
                "output.background[1]",
            ),
            ("[camera]\nfar = inf\n[fountain]\n", "camera.far"),
            (
                "[camera]\neye = [0, 3e38, 4]\n[fountain]\n",
                "camera.eye[1]",
            ),
            ("[camera]\nnear = 1e-45\n[fountain]\n", "camera.near"),
        ]);
    }

    #[test]
    fn png_compression_takes_its_three_names_and_refuses_others() {
        for (text, level) in [
            ("fast", PngCompression::Fast),
            ("default", PngCompression::Default),
            ("best", PngCompression::Best),
        ] {
            let s = parse(&format!(
                "[output]\npng_compression = \"{text}\"\n[fountain]\n"
            ))
            .unwrap();
            assert_eq!(s.output.png_compression, level);
        }
        let e = parse("[output]\npng_compression = \"max\"\n[fountain]\n")
            .unwrap_err()
            .to_string();
        assert!(!e.contains('\n'), "{e}");
        for word in ["png_compression", "`fast`", "`default`", "`best`"] {
            assert!(e.contains(word), "{e}");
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
        assert_eq!(s.camera, Camera::default());
    }
}
