//! Frames of sprites over the still layers, composed in memory on a software driver.
//!
//! A fountain frame on llvmpipe is its still layers (sky, ground, basin: `backdrop.rs`) and its
//! sprites, splatted on the CPU (`splat.rs`). Through GL the layer is uploaded, blended over the
//! frame by one quad that llvmpipe shades pixel by pixel (~14 ns a pixel on 2 cores, the touched
//! box a third of the frame or more), and the frame read back. Here the still layers are read
//! back once per view and each frame is that copy with the layer blended over it by the CPU:
//! no upload, no quad, no readback. The blend is the GL layer's (ONE, ONE_MINUS_SRC_ALPHA on
//! premultiplied 8-bit colour), so the picture is the same to a rounding step.

use super::splat::Layer;

/// Blend the premultiplied sprite `layer` (bottom row first) over `frame` (RGBA8, top row
/// first, the layer's size) where the layer was touched.
pub fn blend_layer(frame: &mut [u8], layer: &Layer) {
    let Some(r) = layer.dirty else { return };
    let (w, h) = (layer.width, layer.height);
    for y in r.y0..r.y1 {
        let row = h - 1 - y;
        let src = &layer.rgba[(y * w + r.x0) * 4..(y * w + r.x1) * 4];
        let dst = &mut frame[(row * w + r.x0) * 4..(row * w + r.x1) * 4];
        for (d, s) in dst.chunks_exact_mut(4).zip(src.chunks_exact(4)) {
            let keep = 255 - s[3] as u32;
            if keep == 255 {
                continue;
            }
            for c in 0..4 {
                // d·keep/255 rounded, without a division: (x + 128 + (x + 128) / 256) / 256.
                let x = d[c] as u32 * keep + 128;
                d[c] = (s[c] as u32 + ((x + (x >> 8)) >> 8)).min(255) as u8;
            }
        }
    }
}

/// A renderer's frames composed in memory: the still layers of the current view, and the
/// sprites of the last frame drawn, blended over a copy of them when the frame is read.
#[derive(Default)]
pub struct CpuFrames {
    /// What the still layers were drawn for.
    pub key: Option<super::backdrop::Key>,
    /// The still layers, RGBA8, top row first.
    pub still: Vec<u8>,
    /// The last frame drawn is this one (no GL frame since): the still layers, with `layer`
    /// over them when `sprites`.
    pub ready: bool,
    pub sprites: bool,
    pub layer: Option<Layer>,
}

impl CpuFrames {
    /// The last frame drawn, into `out`: composed straight into the caller's buffer, with no
    /// frame kept here to copy again.
    pub fn compose(&self, out: &mut Vec<u8>) {
        out.clear();
        out.extend_from_slice(&self.still);
        if let (true, Some(l)) = (self.sprites, &self.layer) {
            blend_layer(out, l);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_division_free_scaling_rounds_exactly() {
        for d in 0..=255u32 {
            for keep in 0..=255u32 {
                let exact = (d as f64 * keep as f64 / 255.0).round() as u32;
                let x = d * keep + 128;
                assert_eq!((x + (x >> 8)) >> 8, exact, "d {d} keep {keep}");
            }
        }
    }

    #[test]
    fn sprites_blend_over_the_still_layers_and_nothing_else_changes() {
        let (w, h) = (8usize, 6usize);
        let mut layer = Layer::new(w as u32, h as u32);
        let sprite = crate::draw::PointSprite {
            pos: [0.0, 0.0, 0.0],
            size: 0.5,
            colour: [1.0, 0.0, 0.0, 0.5],
        };
        // Straight down the axis: the sprite lands in the frame's centre.
        let mvp = glam::Mat4::IDENTITY;
        layer.splat(&[sprite], &mvp, 4.0);
        let r = layer.dirty.expect("the sprite touches the layer");
        let mut frames = CpuFrames {
            still: (0..w * h).flat_map(|i| [i as u8, 100, 200, 255]).collect(),
            layer: Some(layer),
            sprites: true,
            ..Default::default()
        };
        let mut frame = Vec::new();
        frames.compose(&mut frame);
        let layer = frames.layer.as_ref().unwrap();
        let mut changed = 0;
        for row in 0..h {
            for x in 0..w {
                let (o, s) = (
                    &frame[(row * w + x) * 4..][..4],
                    &frames.still[(row * w + x) * 4..][..4],
                );
                let y = h - 1 - row;
                let inside = (r.x0..r.x1).contains(&x) && (r.y0..r.y1).contains(&y);
                let l = &layer.rgba[(y * w + x) * 4..][..4];
                if l[3] == 0 {
                    assert_eq!(o, s, "untouched pixel ({x}, {row}) changed");
                } else {
                    assert!(inside);
                    changed += 1;
                    // Red goes up, blue is scaled by what the sprite leaves.
                    assert!(o[0] >= s[0] && o[2] < s[2], "{o:?} over {s:?}");
                }
            }
        }
        assert!(changed > 0);
        frames.sprites = false;
        frames.compose(&mut frame);
        assert_eq!(frame, frames.still);
    }
}
