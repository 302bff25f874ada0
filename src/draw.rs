//! Draw data: what a simulation hands to the renderer. Plain, GL-free, laid out for upload.

/// One point sprite, laid out exactly as the vertex buffer expects it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointSprite {
    /// World position, metres.
    pub pos: [f32; 3],
    /// World-space diameter, metres.
    pub size: f32,
    /// RGBA in 0..1.
    pub colour: [f32; 4],
}

/// Everything one frame draws. Reused between frames so its buffers are allocated once.
#[derive(Debug, Default, Clone)]
pub struct DrawData {
    pub points: Vec<PointSprite>,
}

impl DrawData {
    pub fn clear(&mut self) {
        self.points.clear();
    }
}
