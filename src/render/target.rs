//! The off-screen render target: a framebuffer object with colour and depth, multisampled and
//! resolved into a single-sample colour buffer that is read back.

use gl::types::{GLint, GLuint};

use super::{RenderError, check_gl};

pub struct Target {
    pub width: u32,
    pub height: u32,
    /// Samples per pixel in use (the request; refused above `GL_MAX_SAMPLES`).
    pub samples: u32,
    /// Where drawing goes: the multisampled FBO, or the resolve FBO itself without MSAA.
    draw_fbo: GLuint,
    resolve_fbo: GLuint,
    renderbuffers: Vec<GLuint>,
    /// Whether the driver returns rows top first itself (`GL_MESA_pack_invert`), so the
    /// readback needs no flip of its own (`Renderer::set_driver_row_order` turns it off).
    pub(super) pack_invert: bool,
}

/// `GL_PACK_INVERT_MESA` (GL_MESA_pack_invert): glReadPixels writes the rows top first.
const PACK_INVERT_MESA: u32 = 0x8758;

/// Whether the current context lists `name` among its extensions.
fn has_extension(name: &str) -> bool {
    unsafe {
        let mut n: GLint = 0;
        gl::GetIntegerv(gl::NUM_EXTENSIONS, &mut n);
        (0..n.max(0) as u32).any(|i| {
            let s = gl::GetStringi(gl::EXTENSIONS, i);
            !s.is_null() && std::ffi::CStr::from_ptr(s as *const _).to_bytes() == name.as_bytes()
        })
    }
}

/// A frame of `width`×`height` at `samples` per pixel against a driver's `GL_MAX_SAMPLES` and
/// `GL_MAX_RENDERBUFFER_SIZE`. Refused, not clamped: a clamped render is not the picture that
/// was asked for, and the same scene would look different on another driver without a word.
pub fn check_limits(
    width: u32,
    height: u32,
    samples: u32,
    max_samples: i32,
    max_size: i32,
) -> Result<(), RenderError> {
    let max_samples = max_samples.max(1) as u32;
    if samples > max_samples {
        return Err(RenderError::Config(format!(
            "output.samples (--samples) is {samples}, above this driver's maximum of {max_samples} samples per pixel; use a value from 1 to {max_samples}"
        )));
    }
    let max_size = max_size.max(0) as u32;
    if width > max_size || height > max_size {
        return Err(RenderError::Config(format!(
            "frame {width}×{height} exceeds the driver's largest render buffer ({max_size}×{max_size}); choose a smaller --width/--height"
        )));
    }
    Ok(())
}

impl Target {
    pub fn new(width: u32, height: u32, samples: u32) -> Result<Target, RenderError> {
        unsafe {
            let mut max_samples: GLint = 1;
            gl::GetIntegerv(gl::MAX_SAMPLES, &mut max_samples);
            let mut max_size: GLint = 0;
            gl::GetIntegerv(gl::MAX_RENDERBUFFER_SIZE, &mut max_size);
            check_limits(width, height, samples, max_samples, max_size)?;
            let samples = samples.max(1);
            let mut t = Target {
                width,
                height,
                samples,
                draw_fbo: 0,
                resolve_fbo: 0,
                renderbuffers: Vec::new(),
                pack_invert: has_extension("GL_MESA_pack_invert"),
            };
            let (w, h) = (width as i32, height as i32);
            gl::GenFramebuffers(1, &mut t.resolve_fbo);
            gl::BindFramebuffer(gl::FRAMEBUFFER, t.resolve_fbo);
            let colour = t.renderbuffer(1, gl::RGBA8, w, h);
            gl::FramebufferRenderbuffer(
                gl::FRAMEBUFFER,
                gl::COLOR_ATTACHMENT0,
                gl::RENDERBUFFER,
                colour,
            );
            if !complete() || check_gl("creating the framebuffer").is_err() {
                return Err(RenderError::Config(too_big(width, height, 1)));
            }
            if samples > 1 {
                gl::GenFramebuffers(1, &mut t.draw_fbo);
                gl::BindFramebuffer(gl::FRAMEBUFFER, t.draw_fbo);
                let colour = t.renderbuffer(samples, gl::RGBA8, w, h);
                gl::FramebufferRenderbuffer(
                    gl::FRAMEBUFFER,
                    gl::COLOR_ATTACHMENT0,
                    gl::RENDERBUFFER,
                    colour,
                );
            } else {
                t.draw_fbo = t.resolve_fbo;
            }
            let depth = t.renderbuffer(samples, gl::DEPTH_COMPONENT24, w, h);
            gl::FramebufferRenderbuffer(
                gl::FRAMEBUFFER,
                gl::DEPTH_ATTACHMENT,
                gl::RENDERBUFFER,
                depth,
            );
            // A driver that cannot allocate the buffers reports an incomplete framebuffer or
            // GL_OUT_OF_MEMORY; both mean the frame is too big for it at these samples.
            if !complete() || check_gl("creating the framebuffer").is_err() {
                return Err(RenderError::Config(too_big(width, height, samples)));
            }
            Ok(t)
        }
    }

    unsafe fn renderbuffer(&mut self, samples: u32, format: u32, w: i32, h: i32) -> GLuint {
        let rb = renderbuffer(samples, format, w, h);
        self.renderbuffers.push(rb);
        rb
    }

    /// The framebuffer draw calls go to.
    pub fn draw_fbo(&self) -> GLuint {
        self.draw_fbo
    }

    /// Make this target the destination of draw calls.
    pub fn bind(&self) {
        unsafe {
            gl::BindFramebuffer(gl::FRAMEBUFFER, self.draw_fbo);
            gl::Viewport(0, 0, self.width as i32, self.height as i32);
        }
    }

    /// Resolve the samples into the single-sample buffer (a no-op without MSAA).
    pub fn resolve(&self) {
        if self.draw_fbo == self.resolve_fbo {
            return;
        }
        let (w, h) = (self.width as i32, self.height as i32);
        unsafe {
            gl::BindFramebuffer(gl::READ_FRAMEBUFFER, self.draw_fbo);
            gl::BindFramebuffer(gl::DRAW_FRAMEBUFFER, self.resolve_fbo);
            gl::BlitFramebuffer(0, 0, w, h, 0, 0, w, h, gl::COLOR_BUFFER_BIT, gl::NEAREST);
        }
    }

    /// Read the resolved colour into `out` as RGBA8, top row first.
    ///
    /// GL's rows run bottom up. Where the driver can invert them as it copies (Mesa's
    /// `GL_MESA_pack_invert`, llvmpipe included) it does; otherwise the rows are swapped here,
    /// a second pass over the frame on the render thread (0.17–0.23 ms at 1280×720).
    pub fn read(&self, out: &mut Vec<u8>) -> Result<(), RenderError> {
        let invert_in_driver = self.pack_invert;
        let row = self.width as usize * 4;
        out.resize(row * self.height as usize, 0);
        unsafe {
            gl::BindFramebuffer(gl::READ_FRAMEBUFFER, self.resolve_fbo);
            gl::PixelStorei(gl::PACK_ALIGNMENT, 1);
            if invert_in_driver {
                gl::PixelStorei(PACK_INVERT_MESA, gl::TRUE as GLint);
            }
            gl::ReadPixels(
                0,
                0,
                self.width as i32,
                self.height as i32,
                gl::RGBA,
                gl::UNSIGNED_BYTE,
                out.as_mut_ptr() as *mut _,
            );
        }
        if invert_in_driver {
            unsafe { gl::PixelStorei(PACK_INVERT_MESA, gl::FALSE as GLint) };
        }
        check_gl("reading the frame back")?;
        if !invert_in_driver {
            flip_rows(out, row);
        }
        Ok(())
    }
}

impl Drop for Target {
    fn drop(&mut self) {
        unsafe {
            gl::BindFramebuffer(gl::FRAMEBUFFER, 0);
            if self.draw_fbo != self.resolve_fbo {
                gl::DeleteFramebuffers(1, &self.draw_fbo);
            }
            gl::DeleteFramebuffers(1, &self.resolve_fbo);
            gl::DeleteRenderbuffers(self.renderbuffers.len() as i32, self.renderbuffers.as_ptr());
        }
    }
}

/// A new render buffer of `format`, `w`×`h` at `samples` per pixel (1: not multisampled).
pub(super) fn renderbuffer(samples: u32, format: u32, w: i32, h: i32) -> GLuint {
    unsafe {
        let mut rb = 0;
        gl::GenRenderbuffers(1, &mut rb);
        gl::BindRenderbuffer(gl::RENDERBUFFER, rb);
        if samples > 1 {
            gl::RenderbufferStorageMultisample(gl::RENDERBUFFER, samples as i32, format, w, h);
        } else {
            gl::RenderbufferStorage(gl::RENDERBUFFER, format, w, h);
        }
        rb
    }
}

/// The one-line refusal when the driver cannot allocate the frame's buffers.
fn too_big(width: u32, height: u32, samples: u32) -> String {
    // Colour (RGBA8) and depth (24-bit, stored in 32) per sample, plus the resolve buffer.
    let bytes =
        width as f64 * height as f64 * (8.0 * samples as f64 + if samples > 1 { 4.0 } else { 0.0 });
    let fix = if samples > 1 {
        "lower output.samples (--samples) or --width/--height"
    } else {
        "choose a smaller --width/--height"
    };
    format!(
        "the driver could not allocate a {width}×{height} frame at {samples} sample{} per pixel ({:.1} GiB of buffers); {fix}",
        if samples == 1 { "" } else { "s" },
        bytes / (1u64 << 30) as f64
    )
}

unsafe fn complete() -> bool {
    unsafe { gl::CheckFramebufferStatus(gl::FRAMEBUFFER) == gl::FRAMEBUFFER_COMPLETE }
}

/// GL returns rows bottom-up; images are stored top-down.
pub fn flip_rows(pixels: &mut [u8], row: usize) {
    let rows = pixels.len() / row;
    let (top, bottom) = pixels.split_at_mut(rows / 2 * row);
    let bottom_start = bottom.len() - rows / 2 * row;
    for (a, b) in top
        .chunks_exact_mut(row)
        .zip(bottom[bottom_start..].chunks_exact_mut(row).rev())
    {
        a.swap_with_slice(b);
    }
}

#[cfg(test)]
mod tests {
    use super::flip_rows;

    #[test]
    fn flips_odd_and_even_heights() {
        let mut even = vec![1, 1, 2, 2, 3, 3, 4, 4];
        flip_rows(&mut even, 2);
        assert_eq!(even, [4, 4, 3, 3, 2, 2, 1, 1]);
        let mut odd = vec![1, 2, 3];
        flip_rows(&mut odd, 1);
        assert_eq!(odd, [3, 2, 1]);
    }
}
