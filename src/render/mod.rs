//! Headless GL rendering of [`DrawData`]: knows cameras and primitives, nothing of physics.

pub mod context;
pub mod liquid;
pub mod liquid_field;
pub mod points;
pub mod scenery;
pub mod shader;
pub mod splat;
pub mod surface;
pub mod target;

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
    #[error("{0}; run `splash info` to list the EGL devices, or use --device auto")]
    NoMatch(String),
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
        self.target.bind();
        let scenery = self.scenery.as_ref();
        let water = data
            .surface
            .as_ref()
            .or(scenery.and_then(|s| s.basin.as_ref()));
        let pool = scenery.and_then(|s| s.pool.as_ref());
        // Depth matters only where a surface or the surroundings are drawn: a frame of sprites
        // alone neither clears nor tests it (llvmpipe spent ~1 ms of a 1280×720 frame clearing
        // it).
        let sky = scenery.filter(|s| s.sky.show);
        let depth = water.is_some() || sky.is_some();
        unsafe {
            gl::ClearColor(background[0], background[1], background[2], 1.0);
            gl::ClearDepth(1.0);
            gl::Clear(if depth {
                gl::COLOR_BUFFER_BIT | gl::DEPTH_BUFFER_BIT
            } else {
                gl::COLOR_BUFFER_BIT
            });
        }
        if let (Some(s), Some(pipeline)) = (sky, &mut self.surroundings) {
            pipeline.draw(&s.sky, pool, camera, s.far);
            self.stats.draw_calls += scenery::Surroundings::draw_calls(pool);
        }
        if let Some(s) = water {
            if self.surface.is_none() {
                self.surface = Some(surface::Surface::new()?);
            }
            let pipeline = self.surface.as_mut().expect("just built");
            let sky = scenery.map_or(NO_SKY, |s| s.sky);
            self.stats.draw_calls += pipeline.draw(s, &sky, pool, camera)?;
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

    /// Read the last drawn frame as RGBA8, top row first.
    pub fn read(&mut self, out: &mut Vec<u8>) -> Result<(), RenderError> {
        let t0 = Instant::now();
        self.target.read(out)?;
        self.stats.readback += t0.elapsed();
        self.stats.frames_read += 1;
        Ok(())
    }
}
