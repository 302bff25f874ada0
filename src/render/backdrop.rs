//! The frame's still layers, drawn once and copied in under every frame.
//!
//! The sky, the ground, the pool's walls and the fountain's still basin do not change while the
//! camera and the scenery stay as they are, yet on a software rasteriser they cost as much per
//! pixel as the water itself (the sky alone covers most of a 1280×720 frame). So the first frame
//! draws them into the target and keeps a copy, colour and depth, in a framebuffer of the same
//! size and samples; every later frame starts from that copy instead of a clear, and draws only
//! what moves. A same-format, same-size blit is a plain copy in Mesa (llvmpipe copies the
//! buffers' memory), 0.1–0.3 ms for a 720p frame against the ~10 ms of the layers.

use gl::types::GLuint;

use super::{Camera, check_gl};

/// What the copied layers were drawn from besides the scenery (a new scenery is a new
/// backdrop, [`Backdrop::forget`]): a frame whose key differs redraws them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key {
    pub camera: Camera,
    pub background: [f32; 3],
    /// Whether the still basin is among the layers (not where a simulated surface is).
    pub basin: bool,
}

pub struct Backdrop {
    fbo: GLuint,
    renderbuffers: [GLuint; 2],
    size: (i32, i32),
    key: Option<Key>,
}

impl Backdrop {
    /// A copy buffer for a `width`×`height` target at `samples` per pixel; `None` where the
    /// driver cannot allocate it (a frame near the driver's limits), and the frames are then
    /// drawn whole every time, as before.
    pub fn new(width: u32, height: u32, samples: u32) -> Option<Backdrop> {
        let (w, h) = (width as i32, height as i32);
        let mut b = Backdrop {
            fbo: 0,
            renderbuffers: [0; 2],
            size: (w, h),
            key: None,
        };
        unsafe {
            gl::GenFramebuffers(1, &mut b.fbo);
            gl::BindFramebuffer(gl::FRAMEBUFFER, b.fbo);
            let formats = [gl::RGBA8, gl::DEPTH_COMPONENT24];
            let attachments = [gl::COLOR_ATTACHMENT0, gl::DEPTH_ATTACHMENT];
            for ((rb, format), attachment) in
                b.renderbuffers.iter_mut().zip(formats).zip(attachments)
            {
                *rb = super::target::renderbuffer(samples, format, w, h);
                gl::FramebufferRenderbuffer(gl::FRAMEBUFFER, attachment, gl::RENDERBUFFER, *rb);
            }
            let complete = gl::CheckFramebufferStatus(gl::FRAMEBUFFER) == gl::FRAMEBUFFER_COMPLETE;
            if !complete || check_gl("allocating the backdrop").is_err() {
                return None; // dropped: deletes what was made
            }
        }
        Some(b)
    }

    /// Whether the copy holds the still layers of a frame with `key`.
    pub fn holds(&self, key: &Key) -> bool {
        self.key.as_ref() == Some(key)
    }

    /// Drop the copy: the scenery it shows has changed.
    pub fn forget(&mut self) {
        self.key = None;
    }

    /// Keep what framebuffer `from` holds now (the still layers, just drawn) as the copy for
    /// frames with `key`.
    pub fn keep(&mut self, from: GLuint, key: Key) {
        self.blit(from, self.fbo);
        self.key = Some(key);
    }

    /// Put the copy into framebuffer `to`, in place of a clear.
    pub fn restore(&self, to: GLuint) {
        self.blit(self.fbo, to);
    }

    fn blit(&self, from: GLuint, to: GLuint) {
        let (w, h) = self.size;
        unsafe {
            gl::BindFramebuffer(gl::READ_FRAMEBUFFER, from);
            gl::BindFramebuffer(gl::DRAW_FRAMEBUFFER, to);
            gl::BlitFramebuffer(
                0,
                0,
                w,
                h,
                0,
                0,
                w,
                h,
                gl::COLOR_BUFFER_BIT | gl::DEPTH_BUFFER_BIT,
                gl::NEAREST,
            );
        }
    }
}

impl Drop for Backdrop {
    fn drop(&mut self) {
        unsafe {
            gl::DeleteFramebuffers(1, &self.fbo);
            gl::DeleteRenderbuffers(2, self.renderbuffers.as_ptr());
        }
    }
}
