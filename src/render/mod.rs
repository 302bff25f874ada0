//! Headless GL rendering of [`DrawData`]: knows cameras and primitives, nothing of physics.

pub mod backdrop;
pub mod context;
pub mod cpu_frame;
pub mod liquid;
pub mod liquid_field;
pub mod points;
pub mod scenery;
pub mod shader;
pub mod splat;
pub mod surface;
pub mod target;
pub mod texture;
pub mod vertex;
pub mod water_mesh;

use std::time::{Duration, Instant};

pub use crate::camera::Camera;
pub use context::{ContextInfo, DeviceChoice, GlContext};

use crate::draw::{DrawData, Scenery};

/// The Debian packages that provide EGL and Mesa's software rasteriser.
pub const EGL_PACKAGES: &str = "libegl1 libegl-mesa0 libgl1-mesa-dri";

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no usable EGL/OpenGL 3.1 device ({0}); install the Debian packages {EGL_PACKAGES} (apt-get install {EGL_PACKAGES}) and check with `splash info`"
    )]
    NoDevice(String),
    #[error("{file}: shader {stage} failed:\n{log}")]
    Shader {
        file: String,
        stage: &'static str,
        log: String,
    },
    #[error("OpenGL error: {0}")]
    Gl(String),
    #[error("{0}")]
    Config(String),
}

/// Turn pending GL errors into an error naming what was being done.
pub fn check_gl(what: &str) -> Result<(), RenderError> {
    let mut codes = Vec::new();
    loop {
        let e = unsafe { gl::GetError() };
        if e == gl::NO_ERROR || codes.len() > 8 {
            break;
        }
        codes.push(format!("0x{e:04X}"));
    }
    if codes.is_empty() {
        Ok(())
    } else {
        Err(RenderError::Gl(format!(
            "{} while {what}",
            codes.join(", ")
        )))
    }
}

/// Time spent and work done by the renderer.
#[derive(Debug, Clone, Copy, Default)]
pub struct RenderStats {
    pub draw: Duration,
    pub readback: Duration,
    pub frames_drawn: u64,
    pub frames_read: u64,
    pub draw_calls: u64,
    /// Frames composed in memory (`cpu_frame`): their sprites blended by the CPU, no draw
    /// call and no readback.
    pub cpu_frames: u64,
    /// Of `draw_calls`, those that drew the still layers (sky, ground, pool, basin): once per
    /// render when the backdrop copy keeps them, every frame otherwise.
    pub still_draw_calls: u64,
}

/// Clear the bound target to `background`, and its depth with `depth`.
fn clear(background: [f32; 3], depth: bool) {
    unsafe {
        gl::ClearColor(background[0], background[1], background[2], 1.0);
        gl::ClearDepth(1.0);
        gl::Clear(if depth {
            gl::COLOR_BUFFER_BIT | gl::DEPTH_BUFFER_BIT
        } else {
            gl::COLOR_BUFFER_BIT
        });
    }
}

/// The sky a surface reflects in a frame without scenery (one drawn from bare draw data):
/// [`crate::scene::Sky`]'s colours, hidden.
const NO_SKY: crate::draw::SkyDraw = crate::draw::SkyDraw {
    show: false,
    zenith: [0.22, 0.42, 0.72],
    horizon: [0.72, 0.82, 0.92],
    ground: [0.42, 0.43, 0.38],
    sun: [0.0, 0.447_213_6, -0.894_427_2],
};

pub struct Renderer {
    // Pipelines and target hold GL names: dropped before the context (field order).
    points: points::Points,
    /// Built on the first frame that has a surface: a scene without one never compiles it.
    surface: Option<surface::Surface>,
    /// Built with a scenery that shows its sky.
    surroundings: Option<scenery::Surroundings>,
    scenery: Option<Scenery>,
    /// Built on the first frame that has a liquid, like the surface.
    liquid: Option<liquid::Liquid>,
    /// The still layers' copy, made on the first frame that has any; `None` after a failed
    /// allocation too (`backdrop_tried`), and those frames draw every layer.
    backdrop: Option<backdrop::Backdrop>,
    backdrop_tried: bool,
    /// Whether frames of sprites alone are composed in memory (`cpu_frame`): on software
    /// drivers.
    compose_on_cpu: bool,
    cpu: cpu_frame::CpuFrames,
    target: target::Target,
    context: GlContext,
    pub stats: RenderStats,
}

impl Renderer {
    pub fn new(
        device: DeviceChoice,
        width: u32,
        height: u32,
        samples: u32,
    ) -> Result<Renderer, RenderError> {
        let context = GlContext::new(device)?;
        // Core profiles always have point sprites; a compatibility context needs them enabled.
        unsafe {
            let mut mask = 0;
            gl::GetIntegerv(gl::CONTEXT_PROFILE_MASK, &mut mask);
            gl::GetError();
            if mask as u32 & gl::CONTEXT_CORE_PROFILE_BIT == 0 {
                const POINT_SPRITE: u32 = 0x8861;
                gl::Enable(POINT_SPRITE);
                gl::GetError();
            }
            gl::Enable(gl::PROGRAM_POINT_SIZE);
        }
        let target = target::Target::new(width, height, samples)?;
        let points = points::Points::new()?;
        check_gl("setting up the renderer")?;
        Ok(Renderer {
            points,
            surface: None,
            surroundings: None,
            scenery: None,
            liquid: None,
            backdrop: None,
            backdrop_tried: false,
            compose_on_cpu: points::SpritePath::for_current_driver() == points::SpritePath::Auto,
            cpu: cpu_frame::CpuFrames::default(),
            target,
            context,
            stats: RenderStats::default(),
        })
    }

    pub fn info(&self) -> &ContextInfo {
        &self.context.info
    }

    /// Choose how sprites are drawn (`points::SpritePath`; the driver picks by default), so
    /// tests and benches can hold the two ways against each other.
    pub fn set_sprite_path(&mut self, path: points::SpritePath) {
        self.points.path = path;
        // Frames composed in memory have their sprites on the CPU: not with GL points.
        self.compose_on_cpu = match path {
            points::SpritePath::Gl => false,
            points::SpritePath::Cpu => true,
            points::SpritePath::Auto => {
                points::SpritePath::for_current_driver() == points::SpritePath::Auto
            }
        };
    }

    /// Whether read-back rows come top first from the driver (`GL_MESA_pack_invert`) rather
    /// than being flipped afterwards; `set_driver_row_order(false)` makes them flipped, so tests
    /// can hold the two against each other.
    pub fn driver_row_order(&self) -> bool {
        self.target.pack_invert
    }

    pub fn set_driver_row_order(&mut self, on: bool) {
        self.target.pack_invert = on && self.target.pack_invert;
    }

    /// MSAA samples per pixel in use.
    pub fn samples(&self) -> u32 {
        self.target.samples
    }

    /// What surrounds every later frame (the sky, the pool, the fountain's basin), compiling
    /// the pipelines it needs.
    pub fn set_scenery(&mut self, scenery: Option<Scenery>) -> Result<(), RenderError> {
        if scenery.as_ref().is_some_and(|s| s.sky.show) && self.surroundings.is_none() {
            self.surroundings = Some(scenery::Surroundings::new()?);
        }
        self.scenery = scenery;
        if let Some(b) = &mut self.backdrop {
            b.forget();
        }
        self.cpu.key = None;
        check_gl("setting up the scenery")
    }

    /// Draw one frame and wait for it, so the next call reads a finished image.
    pub fn draw(
        &mut self,
        data: &DrawData,
        camera: &Camera,
        background: [f32; 3],
    ) -> Result<(), RenderError> {
        let t0 = Instant::now();
        self.cpu.ready = false;
        if self.compose_on_cpu
            && self.target.samples == 1
            && data.surface.is_none()
            && data.liquid.is_none()
        {
            self.compose(data, camera, background)?;
            self.stats.draw += t0.elapsed();
            self.stats.frames_drawn += 1;
            self.stats.cpu_frames += 1;
            return Ok(());
        }
        self.target.bind();
        let scenery = self.scenery.as_ref();
        // The fountain's basin is still water, drawn where no simulated surface is.
        let basin = match data.surface {
            None => scenery.and_then(|s| s.basin.as_ref()).is_some(),
            Some(_) => false,
        };
        let sky = scenery.is_some_and(|s| s.sky.show);
        let key = backdrop::Key {
            camera: *camera,
            background,
            basin,
        };
        let restored = match &self.backdrop {
            Some(b) if (sky || basin) && b.holds(&key) => {
                b.restore(self.target.draw_fbo());
                self.target.bind();
                true
            }
            _ => false,
        };
        if !restored {
            // Depth matters only where a surface or the surroundings are drawn: a frame of
            // sprites alone neither clears nor tests it (llvmpipe spent ~1 ms of a 1280×720
            // frame clearing it).
            clear(background, data.surface.is_some() || basin || sky);
            if sky || basin {
                let calls = self.draw_still(sky, basin, camera)?;
                self.stats.draw_calls += calls;
                self.stats.still_draw_calls += calls;
                // Before the copy, whose failed allocation clears the errors it leaves.
                check_gl("drawing the still layers")?;
                self.keep_backdrop(key);
            }
        }
        if let Some(s) = &data.surface {
            let scenery = self.scenery.as_ref();
            let pipeline = Self::surface_pipeline(&mut self.surface)?;
            let sky = scenery.map_or(NO_SKY, |s| s.sky);
            let pool = scenery.and_then(|s| s.pool.as_ref());
            let viewport = (self.target.width, self.target.height);
            self.stats.draw_calls += pipeline.draw(s, &sky, pool, camera, viewport)?;
        }
        // Sprites hide behind a simulated surface's waves. The scenery needs no test: the
        // fountain's particles die at its basin's water, above it, and the sky and the ground
        // are behind everything (and untested sprites may take the CPU layer, `points`).
        let hidden_by_waves = data.surface.is_some();
        if let Some(l) = &data.liquid {
            if self.liquid.is_none() {
                self.liquid = Some(liquid::Liquid::new()?);
            }
            let pipeline = self.liquid.as_mut().expect("just built");
            self.stats.draw_calls += pipeline.draw(l, camera)?;
        }
        self.stats.draw_calls += self.points.draw(
            &data.points,
            camera,
            (self.target.width, self.target.height),
            hidden_by_waves,
        )?;
        self.target.resolve();
        unsafe { gl::Finish() };
        check_gl("drawing a frame")?;
        self.stats.draw += t0.elapsed();
        self.stats.frames_drawn += 1;
        Ok(())
    }

    /// A frame of sprites composed in memory: the still layers, drawn and read back once per
    /// view, with the sprites splatted and blended over them by the CPU (`cpu_frame`).
    fn compose(
        &mut self,
        data: &DrawData,
        camera: &Camera,
        background: [f32; 3],
    ) -> Result<(), RenderError> {
        let scenery = self.scenery.as_ref();
        let basin = scenery.is_some_and(|s| s.basin.is_some());
        let sky = scenery.is_some_and(|s| s.sky.show);
        let key = backdrop::Key {
            camera: *camera,
            background,
            basin,
        };
        if self.cpu.key != Some(key) {
            self.target.bind();
            clear(background, true);
            let calls = self.draw_still(sky, basin, camera)?;
            self.stats.draw_calls += calls;
            self.stats.still_draw_calls += calls;
            unsafe { gl::Finish() };
            check_gl("drawing the still layers")?;
            self.target.read(&mut self.cpu.still)?;
            self.cpu.key = Some(key);
        }
        let sprites = !data.points.is_empty();
        if sprites {
            let (w, h) = (self.target.width, self.target.height);
            let layer = self
                .cpu
                .layer
                .get_or_insert_with(|| splat::Layer::new(w, h));
            layer.splat(&data.points, &camera.mvp(), camera.point_scale(h));
        }
        self.cpu.sprites = sprites;
        self.cpu.ready = true;
        Ok(())
    }

    fn surface_pipeline(
        slot: &mut Option<surface::Surface>,
    ) -> Result<&mut surface::Surface, RenderError> {
        if slot.is_none() {
            *slot = Some(surface::Surface::new()?);
        }
        Ok(slot.as_mut().expect("just built"))
    }

    /// The layers that stay the same from frame to frame: the surroundings (with `sky`) and
    /// the still basin (with `basin`). Returns the draw calls made.
    fn draw_still(&mut self, sky: bool, basin: bool, camera: &Camera) -> Result<u64, RenderError> {
        let Some(scenery) = self.scenery.as_ref() else {
            return Ok(0);
        };
        let pool = scenery.pool.as_ref();
        let mut calls = 0;
        if let (true, Some(pipeline)) = (sky, &mut self.surroundings) {
            pipeline.draw(&scenery.sky, pool, camera, scenery.far);
            calls += scenery::Surroundings::draw_calls(pool);
        }
        if let (true, Some(water)) = (basin, scenery.basin.as_ref()) {
            let pipeline = Self::surface_pipeline(&mut self.surface)?;
            let viewport = (self.target.width, self.target.height);
            calls += pipeline.draw(water, &scenery.sky, pool, camera, viewport)?;
        }
        Ok(calls)
    }

    /// Copy the still layers just drawn for frames with `key`, making the copy on first use.
    fn keep_backdrop(&mut self, key: backdrop::Key) {
        if !self.backdrop_tried {
            self.backdrop_tried = true;
            let t = &self.target;
            self.backdrop = backdrop::Backdrop::new(t.width, t.height, t.samples);
            // A failed allocation leaves an error behind that is not the frame's.
            while unsafe { gl::GetError() } != gl::NO_ERROR {}
        }
        if let Some(b) = &mut self.backdrop {
            b.keep(self.target.draw_fbo(), key);
        }
        self.target.bind();
    }

    /// Read the last drawn frame as RGBA8, top row first.
    pub fn read(&mut self, out: &mut Vec<u8>) -> Result<(), RenderError> {
        let t0 = Instant::now();
        if self.cpu.ready {
            // Composed in memory: nothing to read from GL.
            self.cpu.compose(out);
        } else {
            self.target.read(out)?;
        }
        self.stats.readback += t0.elapsed();
        self.stats.frames_read += 1;
        Ok(())
    }
}
