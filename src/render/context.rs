//! A headless OpenGL ≥ 3.1 context: no window, no display server.
//!
//! The main path is glutin's EGL device display (`EGL_EXT_platform_device`) made current with no
//! surface: it reaches Mesa's llvmpipe on a CPU server and the vendor driver on a GPU server, from
//! one binary. Devices are chosen by their extensions rather than by list order, because with
//! libglvnd a GPU server also lists Mesa's software device. Where device enumeration is missing
//! (or every device fails), Mesa's surfaceless platform is tried through khronos-egl, since glutin
//! has no display for it.

use std::ffi::{CStr, CString};
use std::fmt;
use std::str::FromStr;

use glutin::api::egl::{context::PossiblyCurrentContext, device::Device, display::Display};
use glutin::config::{Api, ConfigSurfaceTypes, ConfigTemplateBuilder};
use glutin::context::{ContextApi, ContextAttributesBuilder, GlProfile, Version};
use glutin::display::{AsRawDisplay, GlDisplay, RawDisplay};

use super::RenderError;

/// Environment variable that chooses the device when `--device` is not given.
pub const DEVICE_ENV: &str = "SPLASH_DEVICE";

/// What `--device` and `SPLASH_DEVICE` accept, as their errors say it.
const DEVICE_WORDS: &str = "auto|hardware|software|surfaceless|N (N a device index)";

const MESA_SOFTWARE: &str = "EGL_MESA_device_software";
const PLATFORM_SURFACELESS_MESA: khronos_egl::Enum = 0x31DD;

/// Which EGL device to render on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DeviceChoice {
    /// A hardware device if there is one, else the software one, else Mesa surfaceless.
    #[default]
    Auto,
    /// Only a hardware (non-software) device.
    Hardware,
    /// Only Mesa's software device (llvmpipe).
    Software,
    /// The device with this index in `splash info`'s list.
    Index(usize),
    /// Mesa's surfaceless platform instead of a device display.
    Surfaceless,
}

impl FromStr for DeviceChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        // Only the words listed: an alias such as `gpu` taken silently as `hardware` hides a
        // typo or a wrong guess (a user meaning "the GPU with index 0", say).
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" | "" => Ok(Self::Auto),
            "hardware" => Ok(Self::Hardware),
            "software" => Ok(Self::Software),
            "surfaceless" => Ok(Self::Surfaceless),
            n => n
                .parse()
                .map(Self::Index)
                .map_err(|_| format!("unknown device `{s}`: give {DEVICE_WORDS}")),
        }
    }
}

impl fmt::Display for DeviceChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Auto => write!(f, "auto"),
            Self::Hardware => write!(f, "hardware"),
            Self::Software => write!(f, "software"),
            Self::Index(i) => write!(f, "{i}"),
            Self::Surfaceless => write!(f, "surfaceless"),
        }
    }
}

impl DeviceChoice {
    /// `explicit` if given, else `$SPLASH_DEVICE`, else auto.
    pub fn resolve(explicit: Option<DeviceChoice>) -> Result<DeviceChoice, RenderError> {
        if let Some(c) = explicit {
            return Ok(c);
        }
        match std::env::var(DEVICE_ENV) {
            Ok(v) => v.parse().map_err(|_: String| {
                RenderError::Config(format!(
                    "{DEVICE_ENV}={v} is not a device: set it to {DEVICE_WORDS}, or unset it"
                ))
            }),
            Err(std::env::VarError::NotPresent) => Ok(DeviceChoice::Auto),
            Err(std::env::VarError::NotUnicode(v)) => Err(RenderError::Config(format!(
                "{DEVICE_ENV}={v:?} is not a device (not even UTF-8): set it to {DEVICE_WORDS}, or unset it"
            ))),
        }
    }
}

/// What `splash info` prints and what a run logs beside its frames.
#[derive(Debug, Clone, Default)]
pub struct ContextInfo {
    pub egl_vendor: String,
    pub egl_version: String,
    /// The chosen device, in words.
    pub device: String,
    /// Every device EGL listed, in words, with its index.
    pub devices: Vec<String>,
    pub gl_version: String,
    pub gl_renderer: String,
    pub gl_vendor: String,
    pub glsl_version: String,
    /// `GL_MAX_SAMPLES`: the most MSAA samples per pixel `output.samples` may ask for.
    pub max_samples: i32,
    /// `GL_MAX_RENDERBUFFER_SIZE`: the widest and tallest frame.
    pub max_frame_edge: i32,
    /// Why candidates before the chosen one were passed over.
    pub notes: Vec<String>,
}

enum Backend {
    Device {
        // Field order is drop order: the context goes before its display.
        _context: PossiblyCurrentContext,
        _display: Display,
    },
    Surfaceless {
        egl: Box<khronos_egl::DynamicInstance<khronos_egl::EGL1_5>>,
        display: khronos_egl::Display,
        context: khronos_egl::Context,
    },
}

/// A current GL context on this thread, with the `gl` function pointers loaded.
pub struct GlContext {
    backend: Backend,
    pub info: ContextInfo,
}

impl Drop for GlContext {
    fn drop(&mut self) {
        if let Backend::Surfaceless {
            egl,
            display,
            context,
        } = &self.backend
        {
            let _ = egl.make_current(*display, None, None, None);
            let _ = egl.destroy_context(*display, *context);
        }
    }
}

/// A device choice that no device answers, said with where the choice came from and the values
/// that would work here. Not "run `splash info`": that is the command that may have failed.
fn no_match(choice: DeviceChoice, devices: &[Candidate], listed: &[String]) -> RenderError {
    // --device wins over the variable; the variable is named when it holds this very choice,
    // the commonest way to reach a device that is not there (a job script's SPLASH_DEVICE=1).
    let from = match std::env::var(DEVICE_ENV) {
        Ok(v) if v.parse() == Ok(choice) => format!("{DEVICE_ENV}={v}"),
        _ => format!("--device {choice}"),
    };
    let mut values = vec!["auto".to_string()];
    if devices.iter().any(|c| !c.software) {
        values.push("hardware".into());
    }
    if devices.iter().any(|c| c.software) {
        values.push("software".into());
    }
    values.push("surfaceless".into());
    values.extend(devices.iter().map(|c| c.index.to_string()));
    let found = if listed.is_empty() {
        "EGL lists no devices".to_string()
    } else {
        format!("EGL lists {}", listed.join("; "))
    };
    RenderError::Config(format!(
        "{from}: no EGL device matches `{choice}` ({found}); give one of {}",
        values.join(", ")
    ))
}

struct Candidate {
    index: usize,
    device: Device,
    software: bool,
}

fn describe(index: usize, d: &Device, software: bool) -> String {
    let kind = if software {
        "software (Mesa llvmpipe)"
    } else {
        "hardware"
    };
    let mut s = format!("device {index}: {kind}");
    if let Some(v) = d.vendor() {
        s += &format!(", vendor {v}");
    }
    if let Some(n) = d.name() {
        s += &format!(", {n}");
    }
    if let Some(p) = d.drm_render_device_node_path().or(d.drm_device_node_path()) {
        s += &format!(", {}", p.display());
    }
    s
}

impl GlContext {
    /// Create a headless context on the chosen device and make it current on this thread.
    pub fn new(choice: DeviceChoice) -> Result<GlContext, RenderError> {
        let mut notes = Vec::new();
        let (devices, listed) = match Device::query_devices() {
            Ok(it) => {
                let all: Vec<Candidate> = it
                    .enumerate()
                    .map(|(index, device)| Candidate {
                        index,
                        software: device.extensions().contains(MESA_SOFTWARE),
                        device,
                    })
                    .collect();
                let listed = all
                    .iter()
                    .map(|c| describe(c.index, &c.device, c.software))
                    .collect::<Vec<_>>();
                (all, listed)
            }
            Err(e) => {
                notes.push(format!("EGL device enumeration unavailable: {e}"));
                (Vec::new(), Vec::new())
            }
        };

        let mut order: Vec<&Candidate> = match choice {
            DeviceChoice::Auto => {
                let mut v: Vec<&Candidate> = devices.iter().filter(|c| !c.software).collect();
                v.extend(devices.iter().filter(|c| c.software));
                v
            }
            DeviceChoice::Hardware => devices.iter().filter(|c| !c.software).collect(),
            DeviceChoice::Software => devices.iter().filter(|c| c.software).collect(),
            DeviceChoice::Index(i) => devices.iter().filter(|c| c.index == i).collect(),
            DeviceChoice::Surfaceless => Vec::new(),
        };
        if order.is_empty() && choice != DeviceChoice::Surfaceless && choice != DeviceChoice::Auto {
            return Err(no_match(choice, &devices, &listed));
        }

        for cand in order.drain(..) {
            match Self::on_device(&cand.device) {
                Ok((backend, mut info)) => {
                    info.device = describe(cand.index, &cand.device, cand.software);
                    info.devices = listed;
                    info.notes = notes;
                    return Self::finish(backend, info);
                }
                Err(e) => notes.push(format!(
                    "{} failed: {e}",
                    describe(cand.index, &cand.device, cand.software)
                )),
            }
        }

        if matches!(choice, DeviceChoice::Auto | DeviceChoice::Surfaceless) {
            match Self::surfaceless() {
                Ok((backend, mut info)) => {
                    info.device =
                        "Mesa surfaceless platform (EGL_MESA_platform_surfaceless)".into();
                    info.devices = listed;
                    info.notes = notes;
                    return Self::finish(backend, info);
                }
                Err(e) => notes.push(format!("Mesa surfaceless platform failed: {e}")),
            }
        }
        Err(RenderError::NoDevice(notes.join("; ")))
    }

    fn on_device(device: &Device) -> Result<(Backend, ContextInfo), String> {
        // SAFETY: the device comes from EGL's own enumeration and outlives the display.
        let display = unsafe { Display::with_device(device, None) }.map_err(|e| e.to_string())?;
        let template = ConfigTemplateBuilder::new()
            .with_surface_type(ConfigSurfaceTypes::empty())
            // Explicit, or some NVIDIA drivers hand back a GLES-only config first.
            .with_api(Api::OPENGL)
            .build();
        let config = unsafe { display.find_configs(template) }
            .map_err(|e| e.to_string())?
            .next()
            .ok_or("no OpenGL config without surfaces")?;
        let attempts = [
            ContextAttributesBuilder::new()
                .with_context_api(ContextApi::OpenGl(Some(Version::new(3, 3))))
                .with_profile(GlProfile::Core)
                .build(None),
            ContextAttributesBuilder::new()
                .with_context_api(ContextApi::OpenGl(Some(Version::new(3, 1))))
                .build(None),
        ];
        let mut last = String::new();
        for attrs in &attempts {
            match unsafe { display.create_context(&config, attrs) } {
                Ok(ctx) => {
                    let ctx = ctx.make_current_surfaceless().map_err(|e| e.to_string())?;
                    gl::load_with(|s| {
                        let c = CString::new(s).expect("GL symbol names have no NUL");
                        display.get_proc_address(&c)
                    });
                    let mut info = ContextInfo {
                        egl_version: display.version_string(),
                        ..Default::default()
                    };
                    let RawDisplay::Egl(ptr) = display.raw_display();
                    info.egl_vendor = egl_vendor(ptr);
                    return Ok((
                        Backend::Device {
                            _context: ctx,
                            _display: display,
                        },
                        info,
                    ));
                }
                Err(e) => last = e.to_string(),
            }
        }
        Err(format!("no OpenGL 3.1+ context: {last}"))
    }

    fn surfaceless() -> Result<(Backend, ContextInfo), String> {
        use khronos_egl as egl;
        let egl = unsafe { egl::DynamicInstance::<egl::EGL1_5>::load_required() }
            .map_err(|e| format!("cannot load libEGL with EGL 1.5: {e}"))?;
        let display = unsafe {
            egl.get_platform_display(
                PLATFORM_SURFACELESS_MESA,
                egl::DEFAULT_DISPLAY,
                &[egl::ATTRIB_NONE],
            )
        }
        .map_err(|e| format!("no surfaceless display: {e}"))?;
        let (major, minor) = egl
            .initialize(display)
            .map_err(|e| format!("eglInitialize: {e}"))?;
        egl.bind_api(egl::OPENGL_API)
            .map_err(|e| format!("eglBindAPI(OpenGL): {e}"))?;
        let config = egl
            .choose_first_config(
                display,
                &[
                    egl::SURFACE_TYPE,
                    0,
                    egl::RENDERABLE_TYPE,
                    egl::OPENGL_BIT,
                    egl::NONE,
                ],
            )
            .map_err(|e| format!("eglChooseConfig: {e}"))?
            .ok_or("no OpenGL config without surfaces")?;
        let attempts: [&[egl::Int]; 2] = [
            &[
                egl::CONTEXT_MAJOR_VERSION,
                3,
                egl::CONTEXT_MINOR_VERSION,
                3,
                egl::CONTEXT_OPENGL_PROFILE_MASK,
                egl::CONTEXT_OPENGL_CORE_PROFILE_BIT,
                egl::NONE,
            ],
            &[
                egl::CONTEXT_MAJOR_VERSION,
                3,
                egl::CONTEXT_MINOR_VERSION,
                1,
                egl::NONE,
            ],
        ];
        let mut last = String::new();
        for attrs in attempts {
            match egl.create_context(display, config, None, attrs) {
                Ok(context) => {
                    egl.make_current(display, None, None, Some(context))
                        .map_err(|e| format!("eglMakeCurrent: {e}"))?;
                    gl::load_with(|s| {
                        egl.get_proc_address(s)
                            .map_or(std::ptr::null(), |f| f as *const std::ffi::c_void)
                    });
                    let info = ContextInfo {
                        egl_version: format!("EGL {major}.{minor}"),
                        egl_vendor: egl_vendor(display.as_ptr()),
                        ..Default::default()
                    };
                    return Ok((
                        Backend::Surfaceless {
                            egl: Box::new(egl),
                            display,
                            context,
                        },
                        info,
                    ));
                }
                Err(e) => last = e.to_string(),
            }
        }
        Err(format!("no OpenGL 3.1+ context: {last}"))
    }

    fn finish(backend: Backend, mut info: ContextInfo) -> Result<GlContext, RenderError> {
        info.gl_version = gl_string(gl::VERSION);
        info.gl_renderer = gl_string(gl::RENDERER);
        info.gl_vendor = gl_string(gl::VENDOR);
        info.glsl_version = gl_string(gl::SHADING_LANGUAGE_VERSION);
        unsafe {
            gl::GetIntegerv(gl::MAX_SAMPLES, &mut info.max_samples);
            gl::GetIntegerv(gl::MAX_RENDERBUFFER_SIZE, &mut info.max_frame_edge);
        }
        let ctx = GlContext { backend, info };
        let (mut major, mut minor) = (0, 0);
        unsafe {
            gl::GetIntegerv(gl::MAJOR_VERSION, &mut major);
            gl::GetIntegerv(gl::MINOR_VERSION, &mut minor);
        }
        if (major, minor) < (3, 1) {
            return Err(RenderError::NoDevice(format!(
                "the context is OpenGL {major}.{minor} ({}), splash needs 3.1 or newer",
                ctx.info.gl_renderer
            )));
        }
        Ok(ctx)
    }
}

/// `EGL_VENDOR` of an initialised display. glutin has no call for it, so khronos-egl asks.
fn egl_vendor(display: *const std::ffi::c_void) -> String {
    let Ok(egl) = (unsafe { khronos_egl::DynamicInstance::<khronos_egl::EGL1_4>::load_required() })
    else {
        return "unknown".into();
    };
    let display = unsafe { khronos_egl::Display::from_ptr(display as khronos_egl::EGLDisplay) };
    egl.query_string(Some(display), khronos_egl::VENDOR)
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|_| "unknown".into())
}

fn gl_string(name: gl::types::GLenum) -> String {
    unsafe {
        let p = gl::GetString(name);
        if p.is_null() {
            return "unknown".into();
        }
        CStr::from_ptr(p as *const _).to_string_lossy().into_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn device_choice_parses() {
        assert_eq!("auto".parse(), Ok(DeviceChoice::Auto));
        assert_eq!("Hardware".parse(), Ok(DeviceChoice::Hardware));
        assert_eq!("software".parse(), Ok(DeviceChoice::Software));
        assert_eq!("2".parse(), Ok(DeviceChoice::Index(2)));
        assert_eq!("surfaceless".parse(), Ok(DeviceChoice::Surfaceless));
        // No aliases: a word not listed is refused, naming the words that are.
        for word in ["tpu", "gpu", "cpu", "llvmpipe", "-1"] {
            let e = word.parse::<DeviceChoice>().unwrap_err();
            assert!(e.contains("auto|hardware|software|surfaceless|N"), "{e}");
        }
    }
}
