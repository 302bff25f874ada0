//! Where the fountain's sprite draw spends its time on the driver at hand (llvmpipe on a CPU
//! server): the 100,000-particle fountain's sprites of one frame drawn at 1280×720 by a set of
//! variants that each change one thing (fragment work, blending, primitive, sprite size, a texture
//! instead of arithmetic), timed draw + glFinish, with the fragments each draws counted by a
//! GL_SAMPLES_PASSED query. Rounds interleave the variants and the best round counts, so a noisy
//! shared machine slows all of them alike.
//!
//!   cargo bench --bench sprites      (SPLASH_BENCH_ROUNDS=N, default 5)

use std::time::Instant;

use gl::types::{GLint, GLuint};
use splash::camera::Camera;
use splash::draw::{DrawData, PointSprite};
use splash::render::points::{Points, SpritePath};
use splash::render::shader::{Program, Source};
use splash::render::splat::Layer;
use splash::render::target::Target;
use splash::render::{DeviceChoice, GlContext};
use splash::scene::Scene;
use splash::sim;

/// CPU seconds of the whole process (every thread: llvmpipe's and rayon's too). On a shared
/// machine wall time is the process's share of the cores; CPU time is the work.
fn cpu_now() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64
}

const W: u32 = 1280;
const H: u32 = 720;

/// The point vertex shader of shaders/points.vert with a size factor, so one variant can draw
/// the same sprites smaller (fill against per-sprite cost).
const POINT_VS: &str = r#"#version 140
uniform mat4 u_mvp;
uniform float u_point_scale;
uniform vec2 u_viewport;
in vec3 a_pos;
in float a_size;
in vec4 a_colour;
out vec4 v_colour;
flat out vec2 v_centre;
flat out float v_radius;
void main() {
    gl_Position = u_mvp * vec4(a_pos, 1.0);
    gl_PointSize = max(a_size * u_point_scale / gl_Position.w, 1.0);
    v_colour = a_colour;
    v_centre = (gl_Position.xy / gl_Position.w * 0.5 + 0.5) * u_viewport;
    v_radius = 0.5 * gl_PointSize;
}
"#;

/// The same with flat colour (no per-fragment interpolation of a constant).
const POINT_FLAT_VS: &str = r#"#version 140
uniform mat4 u_mvp;
uniform float u_point_scale;
uniform vec2 u_viewport;
in vec3 a_pos;
in float a_size;
in vec4 a_colour;
flat out vec4 v_colour;
flat out vec2 v_centre;
flat out float v_radius;
void main() {
    gl_Position = u_mvp * vec4(a_pos, 1.0);
    gl_PointSize = max(a_size * u_point_scale / gl_Position.w, 1.0);
    v_colour = a_colour;
    v_centre = (gl_Position.xy / gl_Position.w * 0.5 + 0.5) * u_viewport;
    v_radius = 0.5 * gl_PointSize;
}
"#;

/// Today's fragment shader (shaders/points.frag).
const DISC_FS: &str = r#"#version 140
in vec4 v_colour;
flat in vec2 v_centre;
flat in float v_radius;
out vec4 frag_colour;
void main() {
    vec2 d = (gl_FragCoord.xy - v_centre) / v_radius;
    d.y = -d.y;
    float r2 = dot(d, d);
    if (r2 > 1.0) { discard; }
    float alpha = v_colour.a * (1.0 - smoothstep(0.35, 1.0, r2));
    vec2 h = d + vec2(0.35, 0.35);
    float highlight = 0.25 * (1.0 - smoothstep(0.0, 0.35, dot(h, h)));
    frag_colour = vec4(min(v_colour.rgb + highlight, vec3(1.0)), alpha);
}
"#;

const DISC_FLAT_FS: &str = r#"#version 140
flat in vec4 v_colour;
flat in vec2 v_centre;
flat in float v_radius;
out vec4 frag_colour;
void main() {
    vec2 d = (gl_FragCoord.xy - v_centre) / v_radius;
    d.y = -d.y;
    float r2 = dot(d, d);
    if (r2 > 1.0) { discard; }
    float alpha = v_colour.a * (1.0 - smoothstep(0.35, 1.0, r2));
    vec2 h = d + vec2(0.35, 0.35);
    float highlight = 0.25 * (1.0 - smoothstep(0.0, 0.35, dot(h, h)));
    frag_colour = vec4(min(v_colour.rgb + highlight, vec3(1.0)), alpha);
}
"#;

/// The disc without discard: the fragments outside it come out fully transparent.
const DISC_NODISCARD_FS: &str = r#"#version 140
flat in vec4 v_colour;
flat in vec2 v_centre;
flat in float v_radius;
out vec4 frag_colour;
void main() {
    vec2 d = (gl_FragCoord.xy - v_centre) / v_radius;
    d.y = -d.y;
    float r2 = dot(d, d);
    float alpha = v_colour.a * (1.0 - smoothstep(0.35, 1.0, min(r2, 1.0)));
    vec2 h = d + vec2(0.35, 0.35);
    float highlight = 0.25 * (1.0 - smoothstep(0.0, 0.35, dot(h, h)));
    frag_colour = vec4(min(v_colour.rgb + highlight, vec3(1.0)), alpha);
}
"#;

/// The cheapest fragment there is: the colour.
const CONST_FS: &str = r#"#version 140
flat in vec4 v_colour;
flat in vec2 v_centre;
flat in float v_radius;
out vec4 frag_colour;
void main() { frag_colour = v_colour; }
"#;

/// The soft drop from a texture at gl_PointCoord: red = highlight, alpha = opacity.
const TEX_POINT_FS: &str = r#"#version 140
uniform sampler2D u_sprite;
flat in vec4 v_colour;
flat in vec2 v_centre;
flat in float v_radius;
out vec4 frag_colour;
void main() {
    vec4 t = texture(u_sprite, gl_PointCoord);
    frag_colour = vec4(min(v_colour.rgb + t.r, vec3(1.0)), v_colour.a * t.a);
}
"#;

/// Instanced camera-facing quads: four corners per sprite, the sprite's attributes per instance.
const QUAD_VS: &str = r#"#version 140
uniform mat4 u_mvp;
uniform float u_point_scale;
uniform vec2 u_viewport;
in vec3 a_pos;
in float a_size;
in vec4 a_colour;
flat out vec4 v_colour;
out vec2 v_uv;
void main() {
    vec2 corner = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1));
    vec4 c = u_mvp * vec4(a_pos, 1.0);
    float px = max(a_size * u_point_scale / c.w, 1.0);
    v_uv = corner;
    c.xy += (corner * 2.0 - 1.0) * px / u_viewport * c.w;
    gl_Position = c;
    v_colour = a_colour;
}
"#;

const QUAD_DISC_FS: &str = r#"#version 140
flat in vec4 v_colour;
in vec2 v_uv;
out vec4 frag_colour;
void main() {
    vec2 d = v_uv * 2.0 - 1.0;
    d.y = -d.y;
    float r2 = dot(d, d);
    if (r2 > 1.0) { discard; }
    float alpha = v_colour.a * (1.0 - smoothstep(0.35, 1.0, r2));
    vec2 h = d + vec2(0.35, 0.35);
    float highlight = 0.25 * (1.0 - smoothstep(0.0, 0.35, dot(h, h)));
    frag_colour = vec4(min(v_colour.rgb + highlight, vec3(1.0)), alpha);
}
"#;

const QUAD_TEX_FS: &str = r#"#version 140
uniform sampler2D u_sprite;
flat in vec4 v_colour;
in vec2 v_uv;
out vec4 frag_colour;
void main() {
    vec4 t = texture(u_sprite, vec2(v_uv.x, 1.0 - v_uv.y));
    frag_colour = vec4(min(v_colour.rgb + t.r, vec3(1.0)), v_colour.a * t.a);
}
"#;

#[derive(Clone, Copy, PartialEq)]
enum Prim {
    Points,
    Quads,
}

struct Variant {
    name: &'static str,
    vs: &'static str,
    fs: &'static str,
    prim: Prim,
    blend: bool,
    /// Sprite size factor (1 = the scene's).
    scale: f32,
    /// Nothing rasterised: vertex work, upload and set-up alone.
    discard_raster: bool,
}

const fn v(name: &'static str, vs: &'static str, fs: &'static str, prim: Prim) -> Variant {
    Variant {
        name,
        vs,
        fs,
        prim,
        blend: true,
        scale: 1.0,
        discard_raster: false,
    }
}

fn variants() -> Vec<Variant> {
    vec![
        v("points, disc (today)", POINT_VS, DISC_FS, Prim::Points),
        v(
            "points, disc, flat colour",
            POINT_FLAT_VS,
            DISC_FLAT_FS,
            Prim::Points,
        ),
        v(
            "points, disc, no discard",
            POINT_FLAT_VS,
            DISC_NODISCARD_FS,
            Prim::Points,
        ),
        Variant {
            blend: false,
            ..v(
                "points, disc, no blend",
                POINT_FLAT_VS,
                DISC_FLAT_FS,
                Prim::Points,
            )
        },
        v(
            "points, constant colour",
            POINT_FLAT_VS,
            CONST_FS,
            Prim::Points,
        ),
        Variant {
            blend: false,
            ..v(
                "points, constant, no blend",
                POINT_FLAT_VS,
                CONST_FS,
                Prim::Points,
            )
        },
        v(
            "points, texture 32²",
            POINT_FLAT_VS,
            TEX_POINT_FS,
            Prim::Points,
        ),
        Variant {
            scale: 0.5,
            ..v(
                "points, disc, half size",
                POINT_FLAT_VS,
                DISC_FLAT_FS,
                Prim::Points,
            )
        },
        Variant {
            scale: 0.01,
            ..v(
                "points, disc, 1 px",
                POINT_FLAT_VS,
                DISC_FLAT_FS,
                Prim::Points,
            )
        },
        Variant {
            discard_raster: true,
            ..v(
                "points, rasterizer discard",
                POINT_FLAT_VS,
                DISC_FLAT_FS,
                Prim::Points,
            )
        },
        v("quads, disc", QUAD_VS, QUAD_DISC_FS, Prim::Quads),
        v("quads, texture 32²", QUAD_VS, QUAD_TEX_FS, Prim::Quads),
    ]
}

/// The fountain's sprites after `frames` frames, with `sets` (`--set`) applied.
fn sprites(sets: &[&str], frames: u32) -> (Scene, Vec<PointSprite>) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let scene = Scene::load_with("fountain", &sets).unwrap();
    let mut sim = sim::build(&scene).unwrap();
    for _ in 0..frames * scene.output.steps_per_frame {
        sim.step().unwrap();
    }
    let mut d = DrawData::default();
    sim.draw(&mut d);
    (scene, d.points)
}

/// A soft drop as the disc shader draws it, 32×32: red = highlight, alpha = opacity.
fn drop_texture(n: usize) -> Vec<u8> {
    let smooth = |a: f32, b: f32, x: f32| {
        let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    };
    let mut px = vec![0u8; n * n * 4];
    for j in 0..n {
        for i in 0..n {
            let dx = (i as f32 + 0.5) / n as f32 * 2.0 - 1.0;
            let dy = -((j as f32 + 0.5) / n as f32 * 2.0 - 1.0);
            let r2 = dx * dx + dy * dy;
            let a = if r2 > 1.0 {
                0.0
            } else {
                1.0 - smooth(0.35, 1.0, r2)
            };
            let (hx, hy) = (dx + 0.35, dy + 0.35);
            let hl = 0.25 * (1.0 - smooth(0.0, 0.35, hx * hx + hy * hy));
            let o = (j * n + i) * 4;
            px[o] = (hl * 255.0).round() as u8;
            px[o + 3] = (a * 255.0).round() as u8;
        }
    }
    px
}

struct Pipeline {
    program: Program,
    vao: GLuint,
    u_mvp: GLint,
    u_scale: GLint,
    u_viewport: GLint,
}

fn pipeline(var: &Variant, vbo: GLuint) -> Pipeline {
    let leak = |s: &'static str| Source {
        file: "bench",
        text: s,
    };
    let program = Program::new(leak(var.vs), leak(var.fs)).unwrap();
    let get = |n: &str| {
        let c = std::ffi::CString::new(n).unwrap();
        unsafe { gl::GetUniformLocation(program.id, c.as_ptr()) }
    };
    let (u_mvp, u_scale, u_viewport) = (get("u_mvp"), get("u_point_scale"), get("u_viewport"));
    let mut vao = 0;
    unsafe {
        gl::GenVertexArrays(1, &mut vao);
        gl::BindVertexArray(vao);
        gl::BindBuffer(gl::ARRAY_BUFFER, vbo);
        let stride = size_of::<PointSprite>() as i32;
        for (name, n, off) in [("a_pos", 3, 0usize), ("a_size", 1, 12), ("a_colour", 4, 16)] {
            let c = std::ffi::CString::new(name).unwrap();
            let loc = gl::GetAttribLocation(program.id, c.as_ptr());
            if loc < 0 {
                continue;
            }
            gl::EnableVertexAttribArray(loc as u32);
            gl::VertexAttribPointer(loc as u32, n, gl::FLOAT, gl::FALSE, stride, off as *const _);
            if var.prim == Prim::Quads {
                gl::VertexAttribDivisor(loc as u32, 1);
            }
        }
        gl::BindVertexArray(0);
    }
    Pipeline {
        program,
        vao,
        u_mvp,
        u_scale,
        u_viewport,
    }
}

/// Draw once; returns seconds and fragments that reached the target.
fn draw(var: &Variant, p: &Pipeline, cam: &Camera, vbo: GLuint, pts: &[PointSprite]) -> (f64, u64) {
    let mut query = 0;
    unsafe {
        gl::GenQueries(1, &mut query);
        gl::ClearColor(0.02, 0.03, 0.06, 1.0);
        gl::Clear(gl::COLOR_BUFFER_BIT);
        gl::Finish();
        let t0 = Instant::now();
        gl::BeginQuery(gl::SAMPLES_PASSED, query);
        gl::UseProgram(p.program.id);
        gl::UniformMatrix4fv(p.u_mvp, 1, gl::FALSE, cam.mvp().as_ref().as_ptr());
        gl::Uniform1f(p.u_scale, var.scale * cam.point_scale(H));
        gl::Uniform2f(p.u_viewport, W as f32, H as f32);
        gl::BindVertexArray(p.vao);
        gl::BindBuffer(gl::ARRAY_BUFFER, vbo);
        gl::BufferData(
            gl::ARRAY_BUFFER,
            size_of_val(pts) as isize,
            pts.as_ptr() as *const _,
            gl::STREAM_DRAW,
        );
        if var.blend {
            gl::Enable(gl::BLEND);
            gl::BlendFuncSeparate(
                gl::SRC_ALPHA,
                gl::ONE_MINUS_SRC_ALPHA,
                gl::ONE,
                gl::ONE_MINUS_SRC_ALPHA,
            );
        } else {
            gl::Disable(gl::BLEND);
        }
        if var.discard_raster {
            gl::Enable(gl::RASTERIZER_DISCARD);
        }
        gl::Disable(gl::DEPTH_TEST);
        gl::DepthMask(gl::FALSE);
        match var.prim {
            Prim::Points => gl::DrawArrays(gl::POINTS, 0, pts.len() as i32),
            Prim::Quads => gl::DrawArraysInstanced(gl::TRIANGLE_STRIP, 0, 4, pts.len() as i32),
        }
        gl::EndQuery(gl::SAMPLES_PASSED);
        gl::Finish();
        let dt = t0.elapsed().as_secs_f64();
        gl::Disable(gl::RASTERIZER_DISCARD);
        gl::Disable(gl::BLEND);
        gl::DepthMask(gl::TRUE);
        let mut n: u64 = 0;
        gl::GetQueryObjectui64v(query, gl::QUERY_RESULT, &mut n);
        gl::DeleteQueries(1, &query);
        (dt, n)
    }
}

/// Best wall and best CPU seconds of `rounds` calls of `f` (each with its own minimum).
fn best(rounds: usize, mut f: impl FnMut()) -> (f64, f64) {
    let (mut wall, mut cpu) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..rounds {
        let (t0, c0) = (Instant::now(), cpu_now());
        f();
        wall = wall.min(t0.elapsed().as_secs_f64());
        cpu = cpu.min(cpu_now() - c0);
    }
    (wall, cpu)
}

/// src/render/points.rs itself on `pts`: both paths, and the CPU splat alone (no upload or
/// blend), interleaved round by round.
fn paths(label: &str, pts: &[PointSprite], cam: &Camera, rounds: usize) {
    let mut points = Points::new().unwrap();
    let mut layer = Layer::new(W, H);
    let mut t = [(f64::INFINITY, f64::INFINITY); 4];
    let min = |a: (f64, f64), b: (f64, f64)| (a.0.min(b.0), a.1.min(b.1));
    for _ in 0..rounds {
        for (k, path) in [
            (0, SpritePath::Gl),
            (1, SpritePath::Cpu),
            (3, SpritePath::Auto),
        ] {
            points.path = path;
            unsafe {
                gl::Clear(gl::COLOR_BUFFER_BIT);
                gl::Finish();
            }
            let r = best(1, || {
                points.draw(pts, cam, (W, H), false).unwrap();
                unsafe { gl::Finish() };
            });
            t[k] = min(t[k], r);
        }
        let r = best(1, || layer.splat(pts, &cam.mvp(), cam.point_scale(H)));
        t[2] = min(t[2], r);
    }
    let r = layer.dirty.map_or(0, |r| r.width() * r.height());
    println!(
        "\n{label}: {} sprites, the layer's touched box {:.2}M pixels",
        pts.len(),
        r as f64 / 1e6
    );
    println!(
        "{:<44} {:>9} {:>9} {:>8}",
        "src/render/points.rs", "ms/draw", "CPU ms", "× GL"
    );
    for (name, (wall, cpu)) in [
        ("Points, SpritePath::Gl", t[0]),
        ("Points, SpritePath::Cpu (splat+upload+blend)", t[1]),
        ("  of which splat::Layer::splat", t[2]),
        ("Points, SpritePath::Auto (llvmpipe's default)", t[3]),
    ] {
        println!(
            "{name:<44} {:>9.2} {:>9.2} {:>8.2}",
            1e3 * wall,
            1e3 * cpu,
            wall / t[0].0
        );
    }
}

fn main() {
    let rounds: usize = std::env::var("SPLASH_BENCH_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5);
    let ctx = GlContext::new(DeviceChoice::resolve(None).unwrap()).unwrap();
    unsafe { gl::Enable(gl::PROGRAM_POINT_SIZE) };
    let target = Target::new(W, H, 1).unwrap();
    target.bind();
    let (scene, pts) = sprites(&["fountain.batch_size=4800"], 200);
    let cam = Camera::new(&scene.camera, W, H);
    let diam: Vec<f32> = pts
        .iter()
        .map(|p| {
            let c = cam.mvp() * glam::Vec3::from(p.pos).extend(1.0);
            (p.size * cam.point_scale(H) / c.w).max(1.0)
        })
        .collect();
    let mean = diam.iter().sum::<f32>() / diam.len() as f32;
    let most = diam.iter().cloned().fold(0.0, f32::max);
    println!(
        "renderer: {} | {} sprites, diameter mean {mean:.1} px, largest {most:.1} px, {W}×{H}; CPU splat on {} threads",
        ctx.info.gl_renderer,
        pts.len(),
        rayon::current_num_threads()
    );
    let mut vbo = 0;
    unsafe { gl::GenBuffers(1, &mut vbo) };
    let mut tex = 0;
    let n = 32;
    let texels = drop_texture(n);
    unsafe {
        gl::GenTextures(1, &mut tex);
        gl::ActiveTexture(gl::TEXTURE0);
        gl::BindTexture(gl::TEXTURE_2D, tex);
        gl::TexImage2D(
            gl::TEXTURE_2D,
            0,
            gl::RGBA8 as i32,
            n as i32,
            n as i32,
            0,
            gl::RGBA,
            gl::UNSIGNED_BYTE,
            texels.as_ptr() as *const _,
        );
        gl::TexParameteri(gl::TEXTURE_2D, gl::TEXTURE_MIN_FILTER, gl::LINEAR as i32);
        gl::TexParameteri(gl::TEXTURE_2D, gl::TEXTURE_MAG_FILTER, gl::LINEAR as i32);
        gl::TexParameteri(gl::TEXTURE_2D, gl::TEXTURE_WRAP_S, gl::CLAMP_TO_EDGE as i32);
        gl::TexParameteri(gl::TEXTURE_2D, gl::TEXTURE_WRAP_T, gl::CLAMP_TO_EDGE as i32);
    }
    let vars = variants();
    let pipes: Vec<Pipeline> = vars.iter().map(|v| pipeline(v, vbo)).collect();
    let mut wall = vec![f64::INFINITY; vars.len()];
    let mut cpu = vec![f64::INFINITY; vars.len()];
    let mut frags = vec![0u64; vars.len()];
    for _ in 0..rounds {
        for (i, (var, p)) in vars.iter().zip(&pipes).enumerate() {
            let c0 = cpu_now();
            let (t, f) = draw(var, p, &cam, vbo, &pts);
            cpu[i] = cpu[i].min(cpu_now() - c0);
            wall[i] = wall[i].min(t);
            frags[i] = f;
        }
    }
    println!(
        "{:<32} {:>9} {:>9} {:>8} {:>10} {:>9}",
        "GL variant", "ms/draw", "CPU ms", "× today", "fragments", "ns/frag"
    );
    for (i, var) in vars.iter().enumerate() {
        println!(
            "{:<32} {:>9.2} {:>9.2} {:>8.2} {:>9.2}M {:>9.2}",
            var.name,
            1e3 * wall[i],
            1e3 * cpu[i],
            wall[i] / wall[0],
            frags[i] as f64 / 1e6,
            1e9 * wall[i] / frags[i].max(1) as f64
        );
    }
    println!(
        "(fragments: GL_SAMPLES_PASSED, after discard; the frame is {:.2}M pixels; CPU ms: every thread of the process, llvmpipe's included)",
        (W * H) as f64 / 1e6
    );
    paths(
        "the fountain with batch_size=4800, frame 200",
        &pts,
        &cam,
        rounds,
    );
    let (_, few) = sprites(&[], 300);
    paths("the default fountain, frame 300", &few, &cam, 4 * rounds);
}
