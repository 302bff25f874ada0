//! Renderer tests against geometry we can predict: where a point lands, how large a sprite is,
//! what the background is, that rows come out top first, that shader errors name their file,
//! that a frame or a sample count the driver cannot hold is refused naming its flags, and that a
//! device choice that is not there names its source and the values there are.

use splash::draw::{DrawData, PointSprite};
use splash::render::shader::{Program, Source};
use splash::render::{Camera, DeviceChoice, GlContext, RenderError, Renderer};
use splash::scene;

use crate::common::{self, MEM_MIB, assert_refused, run_limited};

const W: u32 = 200;
const H: u32 = 160;
const BG: [f32; 3] = [0.0, 0.0, 0.0];

fn camera() -> (scene::Camera, Camera) {
    let s = scene::Camera {
        eye: [0.0, 0.0, 4.0],
        look_at: [0.0, 0.0, 0.0],
        up: [0.0, 1.0, 0.0],
        fov_y_deg: 45.0,
        near: 0.1,
        far: 100.0,
    };
    let c = Camera::new(&s, W, H);
    (s, c)
}

fn white(pos: [f32; 3], size: f32) -> PointSprite {
    PointSprite {
        pos,
        size,
        colour: [1.0, 1.0, 1.0, 1.0],
    }
}

fn draw(points: Vec<PointSprite>, samples: u32) -> Vec<u8> {
    let _gl = common::gl_lock();
    let mut r = Renderer::new(DeviceChoice::Auto, W, H, samples).unwrap();
    let (_, cam) = camera();
    r.draw(
        &DrawData {
            points,
            ..DrawData::default()
        },
        &cam,
        BG,
    )
    .unwrap();
    let mut px = Vec::new();
    r.read(&mut px).unwrap();
    px
}

/// Coverage-weighted centroid (x, y) in pixel coordinates (pixel i spans [i, i+1)), top row 0,
/// and the horizontal extent in pixels of everything brighter than the background.
fn centroid_and_width(px: &[u8]) -> ((f64, f64), u32) {
    let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
    let (mut min_x, mut max_x) = (u32::MAX, 0);
    for y in 0..H {
        for x in 0..W {
            let v = px[((y * W + x) * 4) as usize] as f64;
            if v > 0.0 {
                sx += v * (x as f64 + 0.5);
                sy += v * (y as f64 + 0.5);
                sw += v;
                min_x = min_x.min(x);
                max_x = max_x.max(x);
            }
        }
    }
    assert!(sw > 0.0, "nothing was drawn");
    ((sx / sw, sy / sw), max_x + 1 - min_x)
}

#[test]
fn background_is_the_exact_clear_colour() {
    let _gl = common::gl_lock();
    let mut r = Renderer::new(DeviceChoice::Auto, 17, 9, 4).unwrap();
    let (_, cam) = camera();
    r.draw(&DrawData::default(), &cam, [0.2, 0.4, 0.6]).unwrap();
    let mut px = Vec::new();
    r.read(&mut px).unwrap();
    assert_eq!(px.len(), 17 * 9 * 4);
    assert!(
        px.chunks(4).all(|p| p == [51, 102, 153, 255]),
        "{:?}",
        &px[..8]
    );
    assert_eq!(r.stats.draw_calls, 0, "an empty frame issues no draw call");
}

#[test]
fn a_point_at_look_at_lands_in_the_centre() {
    for samples in [1, 4] {
        let px = draw(vec![white([0.0, 0.0, 0.0], 0.2)], samples);
        let ((x, y), _) = centroid_and_width(&px);
        eprintln!("samples {samples}: centroid {x} {y}");
        // The sprite is symmetric about its centre, which projects to the frame centre.
        assert!((x - W as f64 / 2.0).abs() < 0.3, "samples {samples}: x {x}");
        assert!((y - H as f64 / 2.0).abs() < 0.3, "samples {samples}: y {y}");
    }
}

#[test]
fn up_in_the_world_is_up_in_the_image() {
    let (_, cam) = camera();
    let p = [0.0, 0.5, 0.0];
    let px = draw(vec![white(p, 0.2)], 1);
    let ((x, y), _) = centroid_and_width(&px);
    // Where the projection puts it, in image rows counted from the top.
    let clip = cam.mvp() * glam::Vec3::from(p).extend(1.0);
    let expected_y = (1.0 - clip.y / clip.w) as f64 * 0.5 * H as f64;
    assert!(expected_y < H as f64 / 2.0 - 10.0);
    assert!((y - expected_y).abs() < 0.5, "{y} vs {expected_y}");
    assert!((x - W as f64 / 2.0).abs() < 0.5);
}

/// The driver's inverted readback (`GL_MESA_pack_invert`, which llvmpipe has) and the flip on
/// the CPU give the same bytes, top row first, for a frame drawn through GL.
#[test]
fn rows_inverted_by_the_driver_equal_rows_flipped_after() {
    let _gl = common::gl_lock();
    let (_, cam) = camera();
    // Off-centre and of two colours, so a frame upside down or mirrored differs.
    let mut red = white([-0.8, 0.6, 0.0], 0.3);
    red.colour = [1.0, 0.0, 0.0, 1.0];
    let data = DrawData {
        points: vec![red, white([0.5, -0.4, 0.0], 0.2)],
        ..DrawData::default()
    };
    let frame = |driver: bool| {
        let mut r = Renderer::new(DeviceChoice::Auto, W, H, 1).unwrap();
        r.set_sprite_path(splash::render::points::SpritePath::Gl);
        r.set_driver_row_order(driver);
        r.draw(&data, &cam, BG).unwrap();
        let mut px = Vec::new();
        r.read(&mut px).unwrap();
        (r.driver_row_order(), r.info().gl_renderer.clone(), px)
    };
    let (inverted, renderer, by_driver) = frame(true);
    let (flipped, _, by_cpu) = frame(false);
    assert!(!flipped);
    if renderer.contains("llvmpipe") {
        assert!(inverted, "llvmpipe lists GL_MESA_pack_invert");
    }
    assert!(by_cpu.iter().any(|&b| b != 0));
    assert!(by_driver == by_cpu, "the two readbacks differ");
    // The red sprite is up and to the left: in the top half's left half.
    let red_at = by_cpu
        .chunks(4)
        .position(|p| p[0] > 128 && p[1] < 64)
        .expect("a red pixel");
    let (x, y) = (red_at as u32 % W, red_at as u32 / W);
    assert!(x < W / 2 && y < H / 2, "red at ({x}, {y})");
}

#[test]
fn sprites_shrink_with_distance_as_perspective_predicts() {
    let (s, cam) = camera();
    let eye = glam::Vec3::from(s.eye);
    let size = 0.3;
    let mut widths = Vec::new();
    for z in [0.0f32, -4.0] {
        let px = draw(vec![white([0.0, 0.0, z], size)], 1);
        let (_, width) = centroid_and_width(&px);
        let depth = eye.z - z;
        let predicted = size * cam.point_scale(H) / depth;
        // The disc fades to zero at its rim, so its visible width is up to 2 px short.
        assert!(
            width as f32 <= predicted + 1.0 && width as f32 >= predicted - 3.0,
            "depth {depth}: {width} px vs predicted {predicted}"
        );
        widths.push(width as f32);
    }
    assert!(widths[1] < widths[0] * 0.6, "{widths:?}");
}

#[test]
fn translucent_sprites_blend_over_the_background() {
    let mut p = white([0.0, 0.0, 0.0], 0.3);
    p.colour = [1.0, 1.0, 1.0, 0.5];
    let px = draw(vec![p], 1);
    let c = ((H / 2 * W + W / 2) * 4) as usize;
    // Centre of the disc: alpha 0.5 of white over black (the highlight adds nothing there).
    assert!((125..=130).contains(&px[c]), "{:?}", &px[c..c + 4]);
    assert_eq!(px[c + 3], 255, "the frame stays opaque");
}

#[test]
fn shader_errors_name_the_file_and_carry_the_driver_log() {
    let _gl = common::gl_lock();
    let _ctx = GlContext::new(DeviceChoice::Auto).unwrap();
    let vs = Source {
        file: "shaders/ok.vert",
        text: "#version 140\nin vec3 p;\nvoid main() { gl_Position = vec4(p, 1.0); }\n",
    };
    let broken = Source {
        file: "shaders/broken.frag",
        text: "#version 140\nout vec4 c;\nvoid main() { c = undefined_thing; }\n",
    };
    let err = Program::new(vs, broken).err().expect("must not compile");
    let msg = err.to_string();
    assert!(matches!(err, RenderError::Shader { .. }));
    assert!(
        msg.contains("shaders/broken.frag") && msg.contains("undefined_thing"),
        "{msg}"
    );
}

/// A sprite whose centre is behind the eye, nearer than the near plane or past the far one is
/// dropped, on the GL path and the CPU splat alike: projected naively it would land mirrored in
/// the frame (behind the eye) or cover all of it (at the near plane).
#[test]
fn sprites_outside_the_view_depth_draw_nothing_on_either_path() {
    use splash::render::points::SpritePath;
    let _gl = common::gl_lock();
    let (_, cam) = camera();
    // The eye is at z = 4 looking down -z, near 0.1, far 100.
    let outside = [[0.0, 0.0, 6.0], [0.0, 0.0, 3.95], [0.0, 0.0, -200.0]];
    for path in [SpritePath::Gl, SpritePath::Cpu] {
        let mut r = Renderer::new(DeviceChoice::Auto, W, H, 1).unwrap();
        r.set_sprite_path(path);
        let mut frame = |points: Vec<PointSprite>| {
            r.draw(
                &DrawData {
                    points,
                    ..DrawData::default()
                },
                &cam,
                BG,
            )
            .unwrap();
            let mut px = Vec::new();
            r.read(&mut px).unwrap();
            px
        };
        for pos in outside {
            let px = frame(vec![white(pos, 0.2)]);
            assert!(
                px.chunks(4).all(|p| p == [0, 0, 0, 255]),
                "{path:?}: a sprite at {pos:?} was drawn"
            );
        }
        // The same renderer does draw one inside the view: the empty frames above are not
        // empty for another reason.
        let px = frame(vec![white([0.0, 0.0, 0.0], 0.2)]);
        assert!(px.chunks(4).any(|p| p[0] > 0), "{path:?}: nothing drawn");
    }
}

/// The still layers (sky, ground, pool, basin) are drawn on the first frame and copied in
/// under the later ones: a frame drawn that way is the frame drawn whole, pixel for pixel
/// (nothing of the frame before it shows), and a new camera draws them again rather than
/// showing the old view's copy.
#[test]
fn frames_over_the_kept_still_layers_equal_frames_drawn_whole() {
    let _gl = common::gl_lock();
    use splash::render::points::SpritePath;
    // The fountain both through GL (the copy blitted under GL points) and composed in memory
    // (the copy read back once, the software driver's way).
    for (name, samples, path) in [
        ("fountain", 1, SpritePath::Gl),
        ("fountain", 1, SpritePath::Cpu),
        ("surface-rain", 1, SpritePath::Auto),
        ("surface-standing", 4, SpritePath::Auto),
    ] {
        let mut s = scene::Scene::load(name).unwrap();
        s.output.width = 96;
        s.output.height = 64;
        let mut sim = splash::sim::build(&s).unwrap();
        let mut frames = Vec::new();
        for _ in 0..2 {
            for _ in 0..40 {
                sim.step().unwrap();
            }
            let mut data = DrawData::default();
            sim.draw(&mut data);
            frames.push(data);
        }
        let cam = Camera::new(&s.camera, 96, 64);
        let mut moved = s.camera.clone();
        moved.eye[0] += 0.4;
        let cam2 = Camera::new(&moved, 96, 64);
        let setup = || {
            let mut r = Renderer::new(DeviceChoice::Auto, 96, 64, samples).unwrap();
            r.set_sprite_path(path);
            r.set_scenery(splash::scenery::of(&s)).unwrap();
            r
        };
        let mut px = Vec::new();
        let mut whole = |data: &DrawData, cam: &Camera| {
            let mut r = setup();
            r.draw(data, cam, s.output.background).unwrap();
            r.read(&mut px).unwrap();
            px.clone()
        };
        // Each renderer has its own context: the whole frames are drawn before the one that
        // keeps its layers is made current.
        let (whole1, whole2) = (whole(&frames[1], &cam), whole(&frames[1], &cam2));
        assert!(whole1 != whole2, "{name}: the two views look the same");
        assert!(
            whole1 != whole(&frames[0], &cam),
            "{name}: the two frames look the same"
        );
        let mut r = setup();
        r.draw(&frames[0], &cam, s.output.background).unwrap();
        let still = r.stats.still_draw_calls;
        assert!(still > 0, "{name}: no still layer drawn");
        r.draw(&frames[1], &cam, s.output.background).unwrap();
        assert_eq!(
            r.stats.still_draw_calls, still,
            "{name}: still layers drawn again"
        );
        r.read(&mut px).unwrap();
        assert!(
            px == whole1,
            "{name} {path:?}: the kept layers differ from a whole frame"
        );
        r.draw(&frames[1], &cam2, s.output.background).unwrap();
        assert_eq!(
            r.stats.still_draw_calls,
            2 * still,
            "{name}: a new view kept the old"
        );
        r.read(&mut px).unwrap();
        assert!(
            px == whole2,
            "{name}: the new view differs from a whole frame"
        );
    }
}

/// One fountain frame of `size`² at `samples` from the release binary, under the limits (a GL
/// context is made before a frame the driver cannot hold is refused).
fn render_one(size: &str, samples: &str) -> crate::common::Limited {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "render",
        "fountain",
        "--out",
        "o",
        "--frames",
        "1",
        "--width",
        size,
        "--height",
        size,
        "--samples",
        samples,
    ];
    run_limited(dir.path(), &args, MEM_MIB, 60)
}

#[test]
fn a_frame_too_big_for_the_driver_names_samples_and_size() {
    // 16384² at 2 samples needs 5 GiB of buffers: more than the limit lets the driver allocate.
    assert_refused(&render_one("16384", "2"), "--samples");
}

#[test]
fn more_samples_than_the_driver_offers_is_refused_not_clamped() {
    let r = render_one("32", "64");
    assert_refused(&r, "--samples");
    assert!(r.stderr.contains("maximum"), "{}", r.stderr);
}

/// A device choice that is not there names where it came from, the value and the values that
/// exist, not "run `splash info`" (the command that may have failed); an unknown word such as
/// `gpu` is refused, not taken as `hardware`; a control character in it stays escaped.
#[test]
fn a_bad_device_choice_names_the_variable_and_the_values() {
    let missing = common::splash()
        .arg("info")
        .env("SPLASH_DEVICE", "99")
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(1), "{missing:?}");
    let line = common::one_line_error(&missing);
    assert!(
        line.contains("SPLASH_DEVICE=99")
            && line.contains("give one of auto")
            && line.contains("surfaceless")
            && !line.contains("splash info"),
        "{line}"
    );
    for (value, shown) in [
        ("gpu", "SPLASH_DEVICE=gpu"),
        ("cpu", "SPLASH_DEVICE=cpu"),
        ("x\ny\u{1b}[2J", "SPLASH_DEVICE=x\\ny\\u{1b}[2J"),
    ] {
        let r = common::splash()
            .arg("info")
            .env("SPLASH_DEVICE", value)
            .output()
            .unwrap();
        assert_eq!(r.status.code(), Some(1), "{r:?}");
        let line = common::one_line_error(&r);
        assert!(
            line.contains(shown) && line.contains("auto|hardware|software|surfaceless|N"),
            "{line}"
        );
    }
    let r = common::splash()
        .args(["info", "--device", "gpu"])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2), "{r:?}");
    assert!(common::one_line_error(&r).contains("auto|hardware|software|surfaceless|N"));
    // A render refused for its device leaves the folder's files as they were.
    let dir = tempfile::tempdir().unwrap();
    let keep = dir.path().join("keep.txt");
    std::fs::write(&keep, b"keep").unwrap();
    let r = common::render_small("fountain", "1", "16", "16")
        .arg("--out")
        .arg(dir.path())
        .env("SPLASH_DEVICE", "gpu")
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1), "{r:?}");
    assert!(common::one_line_error(&r).contains("SPLASH_DEVICE=gpu"));
    common::assert_unchanged(&keep, b"keep");
    assert!(common::frames(dir.path()).is_empty());
}
