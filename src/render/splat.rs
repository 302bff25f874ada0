//! Point sprites splatted on the CPU into a premultiplied RGBA8 layer, for a software GL driver.
//!
//! On Mesa's llvmpipe each GL point costs about a microsecond of set-up, binning and per-4×4-block
//! shader calls whatever its size: 100,000 one-pixel points take a third of the time of the
//! fountain's 8-pixel sprites, so no fragment shader can bring 100k sprites under ~30 ms
//! (`cargo bench --bench sprites` has the table). Here each sprite costs its covered pixels and
//! little more, on all cores. The layer is then blended over the frame in one quad
//! (`points.rs`), which is the same picture: "over" is associative, so sprites composited into
//! a transparent premultiplied layer and the layer over the frame equal the sprites over the
//! frame one by one.
//!
//! The disc is shaders/points.frag's, evaluated at the same pixel centres with the same centre
//! and radius shaders/points.vert computes; the `render` and `sprites` modules of
//! `tests/integration/` hold the two to the golden tolerance of each other.

use glam::{Mat4, Vec4};
use rayon::prelude::*;

use crate::draw::PointSprite;

/// Rows per band: bands are splatted in parallel, each with the sprites that touch it, in
/// order, so every pixel sees its sprites in draw order.
const BAND_ROWS: usize = 16;

/// A sprite in window pixels (x right, y up from the bottom row, as gl_FragCoord).
#[derive(Clone, Copy)]
struct Disc {
    cx: f32,
    cy: f32,
    radius: f32,
    colour: [f32; 4],
}

/// Pixels touched this frame, in layer rows (row 0 at the bottom) and columns, ends exclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rect {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Rect {
    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }
    pub fn height(&self) -> usize {
        self.y1 - self.y0
    }
}

/// The sprites of one frame, premultiplied RGBA8, bottom row first (a GL texture's order).
pub struct Layer {
    pub width: usize,
    pub height: usize,
    pub rgba: Vec<u8>,
    /// What the last `render` touched; everything outside it is transparent black.
    pub dirty: Option<Rect>,
    /// What the discs `project` placed will touch.
    pending: Option<Rect>,
    /// Sprites are blended in f32 (premultiplied) and rounded to 8 bits once, at the end.
    /// Planar by row, so LANES pixels of one channel are one SIMD vector: each row is its red,
    /// green, blue and alpha runs of `stride` floats (the width padded by LANES, so a run of
    /// lanes that starts inside a row never leaves it). Outside a `splat` it is all zero.
    acc: Vec<f32>,
    stride: usize,
    discs: Vec<Disc>,
    bands: Vec<Vec<u32>>,
}

fn union(a: Option<Rect>, b: Rect) -> Rect {
    match a {
        None => b,
        Some(o) => Rect {
            x0: o.x0.min(b.x0),
            y0: o.y0.min(b.y0),
            x1: o.x1.max(b.x1),
            y1: o.y1.max(b.y1),
        },
    }
}

impl Layer {
    pub fn new(width: u32, height: u32) -> Layer {
        let (width, height) = (width as usize, height as usize);
        Layer {
            width,
            height,
            rgba: vec![0; width * height * 4],
            dirty: None,
            pending: None,
            acc: vec![0.0; (width + LANES) * 4 * height],
            stride: width + LANES,
            discs: Vec::new(),
            bands: vec![Vec::new(); height.div_ceil(BAND_ROWS)],
        }
    }

    /// Replace the layer's contents with `points` drawn in order, as points.vert places them
    /// under `mvp` with `point_scale` (`Camera::point_scale`).
    pub fn splat(&mut self, points: &[PointSprite], mvp: &Mat4, point_scale: f32) {
        self.project(points, mvp, point_scale);
        self.render();
    }

    /// Place `points` on the layer (`splat`'s first half) and say what they will touch, so a
    /// caller can still choose GL for them; the layer's pixels are unchanged until `render`.
    pub fn project(
        &mut self,
        points: &[PointSprite],
        mvp: &Mat4,
        point_scale: f32,
    ) -> Option<Rect> {
        let (w, h) = (self.width as f32, self.height as f32);
        self.discs.clear();
        self.discs.extend(points.iter().filter_map(|p| {
            let c = *mvp * Vec4::new(p.pos[0], p.pos[1], p.pos[2], 1.0);
            // GL drops a point whose centre is outside the clip volume.
            if !(c.w > 0.0 && c.x.abs() <= c.w && c.y.abs() <= c.w && c.z.abs() <= c.w) {
                return None;
            }
            let size = (p.size * point_scale / c.w).max(1.0);
            Some(Disc {
                cx: (c.x / c.w * 0.5 + 0.5) * w,
                cy: (c.y / c.w * 0.5 + 0.5) * h,
                radius: 0.5 * size,
                colour: p.colour,
            })
        }));
        for b in &mut self.bands {
            b.clear();
        }
        let mut dirty: Option<Rect> = None;
        for (i, d) in self.discs.iter().enumerate() {
            let Some(r) = span(d, self.width, self.height) else {
                continue;
            };
            for b in (r.y0 / BAND_ROWS)..=((r.y1 - 1) / BAND_ROWS) {
                self.bands[b].push(i as u32);
            }
            dirty = Some(union(dirty, r));
        }
        self.pending = dirty;
        dirty
    }

    /// Draw the discs `project` placed (`splat`'s second half).
    pub fn render(&mut self) {
        // The 8-bit pixels to write: this frame's, and last frame's to make transparent again.
        let rewrite = match (self.dirty, self.pending) {
            (old, Some(new)) => Some(union(old, new)),
            (old, None) => old,
        };
        self.dirty = self.pending.take();
        let Some(rewrite) = rewrite else {
            return;
        };
        let (width, height, discs, bands) = (self.width, self.height, &self.discs, &self.bands);
        let stride = self.stride;
        let avx2 = crate::cpu::has_avx2();
        self.acc
            .par_chunks_mut(BAND_ROWS * 4 * stride)
            .zip(self.rgba.par_chunks_mut(BAND_ROWS * width * 4))
            .zip(bands.par_iter())
            .enumerate()
            .for_each(|(b, ((acc, rgba), list))| {
                let y0 = b * BAND_ROWS;
                let y1 = (y0 + BAND_ROWS).min(height);
                for &i in list {
                    let d = &discs[i as usize];
                    #[cfg(target_arch = "x86_64")]
                    if avx2 {
                        // SAFETY: cpu::has_avx2() found the CPU feature the function is built for.
                        unsafe { draw_disc_avx2(d, acc, stride, width, y0, y1) };
                        continue;
                    }
                    draw_disc(d, acc, stride, width, y0, y1);
                }
                let (x0, x1) = (rewrite.x0, rewrite.x1);
                for y in rewrite.y0.max(y0)..rewrite.y1.min(y1) {
                    let row = &mut acc[(y - y0) * 4 * stride..][..4 * stride];
                    let (red, rest) = row.split_at_mut(stride);
                    let (green, rest) = rest.split_at_mut(stride);
                    let (blue, alpha) = rest.split_at_mut(stride);
                    let (red, green) = (&mut red[x0..x1], &mut green[x0..x1]);
                    let (blue, alpha) = (&mut blue[x0..x1], &mut alpha[x0..x1]);
                    let out = &mut rgba[((y - y0) * width + x0) * 4..][..(x1 - x0) * 4];
                    // max/min (not clamp) send a NaN to 0, so the value is always in
                    // 0.5..=255.5 and the unchecked conversion, which vectorises where the
                    // saturating `as` does not, is exact.
                    #[allow(clippy::manual_clamp)] // clamp keeps a NaN, max/min do not
                    let byte = |v: f32| {
                        let x = v.max(0.0).min(1.0) * 255.0 + 0.5;
                        // SAFETY: x is finite and within 0.5..=255.5, so it fits an i32.
                        unsafe { x.to_int_unchecked::<i32>() as u8 }
                    };
                    for (i, o) in out.chunks_exact_mut(4).enumerate() {
                        o[0] = byte(red[i]);
                        o[1] = byte(green[i]);
                        o[2] = byte(blue[i]);
                        o[3] = byte(alpha[i]);
                    }
                    for plane in [red, green, blue, alpha] {
                        plane.fill(0.0);
                    }
                }
            });
    }
}

/// The pixels whose centres the disc may cover, clipped to the layer; `None` if none.
fn span(d: &Disc, width: usize, height: usize) -> Option<Rect> {
    // Pixel i's centre is i + 0.5: covered centres satisfy |i + 0.5 - c| <= radius.
    let lo = |c: f32| (c - d.radius - 0.5).ceil().max(0.0);
    let hi = |c: f32, n: usize| (c + d.radius - 0.5).floor().min(n as f32 - 1.0);
    let (x0, x1) = (lo(d.cx), hi(d.cx, width));
    let (y0, y1) = (lo(d.cy), hi(d.cy, height));
    if x1 < x0 || y1 < y0 {
        return None;
    }
    Some(Rect {
        x0: x0 as usize,
        y0: y0 as usize,
        x1: x1 as usize + 1,
        y1: y1 as usize + 1,
    })
}

/// GLSL's smoothstep with `1 / (e1 - e0)` given, so the per-pixel work has no division.
#[inline(always)]
fn smoothstep(e0: f32, inv_width: f32, x: f32) -> f32 {
    let t = ((x - e0) * inv_width).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

const INV_065: f32 = 1.0 / 0.65;
const INV_035: f32 = 1.0 / 0.35;

/// Pixels a row's inner loop shades at once: plain arrays of this length that the compiler
/// turns into SIMD (a scalar loop took ~25 ns a pixel here).
const LANES: usize = 8;

/// The LANES floats of a channel's run from `x`.
#[inline(always)]
fn run(plane: &mut [f32], x: usize) -> &mut [f32; LANES] {
    (&mut plane[x..x + LANES]).try_into().expect("LANES long")
}

/// `draw_disc` compiled for AVX (8 lanes in one vector; rounding in one instruction, not a
/// libm call), for the CPUs that have it: on this kind of machine it halves the splat's time.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn draw_disc_avx2(d: &Disc, acc: &mut [f32], stride: usize, width: usize, y0: usize, y1: usize) {
    draw_disc(d, acc, stride, width, y0, y1)
}

/// Blend one disc over the band of rows `y0..y1` (`acc` holds exactly those rows, `stride`
/// floats a channel).
#[inline(always)]
fn draw_disc(d: &Disc, acc: &mut [f32], stride: usize, width: usize, y0: usize, y1: usize) {
    let Some(r) = span(d, width, y1) else {
        return;
    };
    let inv = 1.0 / d.radius;
    let [cr, cg, cb, ca] = d.colour;
    let mut lane = [0.0f32; LANES];
    for (l, v) in lane.iter_mut().enumerate() {
        *v = l as f32 * inv;
    }
    for y in r.y0.max(y0)..r.y1 {
        // points.frag's frame: x right, y down, in radii.
        let dy = -((y as f32 + 0.5 - d.cy) * inv);
        let dy2 = dy * dy;
        if dy2 > 1.0 {
            continue;
        }
        let hy2 = (dy + 0.35) * (dy + 0.35);
        // The highlight is a disc of radius √0.35 about (−0.35, −0.35): most rows miss it.
        let lit = hy2 < 0.35;
        // Runs of lanes over this row's part of the disc only; lanes a run carries past it
        // are outside the disc, opacity 0, and change nothing (the row is padded for them).
        let half = d.radius * (1.0 - dy2).sqrt();
        let xa = ((d.cx - half - 0.5).ceil().max(r.x0 as f32)) as usize;
        let xb = ((d.cx + half - 0.5).floor() + 1.0)
            .min(r.x1 as f32)
            .max(0.0) as usize;
        let row = &mut acc[(y - y0) * 4 * stride..][..4 * stride];
        let (red, rest) = row.split_at_mut(stride);
        let (green, rest) = rest.split_at_mut(stride);
        let (blue, alpha_run) = rest.split_at_mut(stride);
        let mut x = xa;
        while x < xb {
            let dx0 = (x as f32 + 0.5 - d.cx) * inv;
            let mut alpha = [0.0f32; LANES];
            let mut highlight = [0.0f32; LANES];
            for l in 0..LANES {
                let dx = dx0 + lane[l];
                // Outside the disc (r2 > 1, where points.frag discards) the opacity is 0.
                alpha[l] = ca * (1.0 - smoothstep(0.35, INV_065, dx * dx + dy2));
            }
            if lit {
                for l in 0..LANES {
                    let hx = dx0 + lane[l] + 0.35;
                    highlight[l] = 0.25 * (1.0 - smoothstep(0.0, INV_035, hx * hx + hy2));
                }
            }
            for (plane, c) in [(&mut *red, cr), (&mut *green, cg), (&mut *blue, cb)] {
                let p = run(plane, x);
                for l in 0..LANES {
                    p[l] = (c + highlight[l]).min(1.0) * alpha[l] + p[l] * (1.0 - alpha[l]);
                }
            }
            let p = run(alpha_run, x);
            for l in 0..LANES {
                p[l] = alpha[l] + p[l] * (1.0 - alpha[l]);
            }
            x += LANES;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sprite(pos: [f32; 3], size: f32, colour: [f32; 4]) -> PointSprite {
        PointSprite { pos, size, colour }
    }

    /// Identity view: clip = world, so a sprite at (x, y) lands at window ((x+1)/2·W, (y+1)/2·H)
    /// and its size in pixels is size · point_scale.
    fn layer_with(points: &[PointSprite]) -> Layer {
        let mut l = Layer::new(32, 16);
        l.splat(points, &Mat4::IDENTITY, 1.0);
        l
    }

    fn px(l: &Layer, x: usize, y: usize) -> [u8; 4] {
        let o = (y * l.width + x) * 4;
        l.rgba[o..o + 4].try_into().unwrap()
    }

    #[test]
    fn an_opaque_disc_is_opaque_in_the_middle_and_clear_outside() {
        // Centre at pixel (16, 8)'s corner, 9 px across.
        let l = layer_with(&[sprite([0.0, 0.0, 0.0], 9.0, [1.0, 0.0, 0.0, 1.0])]);
        let [r, g, b, a] = px(&l, 16, 8);
        assert_eq!((r, a), (255, 255));
        assert!(g == b && g < 20, "a faint highlight only: {g} {b}");
        assert_eq!(px(&l, 0, 0), [0, 0, 0, 0]);
        assert_eq!(
            px(&l, 21, 8),
            [0, 0, 0, 0],
            "the 4.5 px radius ends before pixel 21"
        );
        // Pixels 11 and 20 have their centres on the rim (opacity 0), so they are in the box.
        assert_eq!(px(&l, 20, 8), [0, 0, 0, 0]);
        let r = l.dirty.unwrap();
        assert_eq!((r.x0, r.x1, r.y0, r.y1), (11, 21, 3, 13));
    }

    #[test]
    fn premultiplied_over_is_order_dependent_and_exact_for_one_sprite() {
        let red = sprite([0.0, 0.0, 0.0], 9.0, [1.0, 0.0, 0.0, 0.5]);
        let blue = sprite([0.0, 0.0, 0.0], 9.0, [0.0, 0.0, 1.0, 0.5]);
        let a = layer_with(&[red, blue]);
        let b = layer_with(&[blue, red]);
        // Blue over red: blue dominates; the other order, red.
        assert!(px(&a, 16, 8)[2] > px(&a, 16, 8)[0]);
        assert!(px(&b, 16, 8)[0] > px(&b, 16, 8)[2]);
        // Two half-opaque layers: alpha 1 - 0.5² = 0.75.
        assert!((px(&a, 16, 8)[3] as i32 - 191).abs() <= 1);
        // One half-opaque red: premultiplied red 0.5 (no highlight at the centre's right).
        let one = layer_with(&[red]);
        assert_eq!(px(&one, 17, 8)[0], px(&one, 17, 8)[3]);
    }

    #[test]
    fn a_new_frame_starts_transparent() {
        let mut l = layer_with(&[sprite([0.5, 0.5, 0.0], 6.0, [1.0; 4])]);
        l.splat(
            &[sprite([-0.5, -0.5, 0.0], 6.0, [1.0; 4])],
            &Mat4::IDENTITY,
            1.0,
        );
        assert_eq!(
            px(&l, 24, 12),
            [0, 0, 0, 0],
            "the first frame's sprite is gone"
        );
        assert_eq!(px(&l, 8, 4)[3], 255);
    }

    #[test]
    fn points_outside_the_clip_volume_are_dropped_and_edges_clipped() {
        // Centre just outside x = 1: GL drops the whole point, even its part on screen.
        let l = layer_with(&[sprite([1.01, 0.0, 0.0], 8.0, [1.0; 4])]);
        assert_eq!(l.dirty, None);
        // Centre just inside: the half on screen is drawn, clipped at the last column.
        let l = layer_with(&[sprite([0.99, 0.0, 0.0], 8.0, [1.0; 4])]);
        let r = l.dirty.unwrap();
        assert_eq!(r.x1, 32);
        assert!(px(&l, 31, 8)[3] > 200);
    }

    #[test]
    fn bands_do_not_cut_a_sprite() {
        // A sprite across the band edge at row 16 of a taller layer is whole on both sides.
        let mut l = Layer::new(32, 32);
        let s = sprite([0.0, 0.0, 0.0], 10.0, [1.0; 4]);
        l.splat(&[s], &Mat4::IDENTITY, 1.0);
        for d in 0..4 {
            assert_eq!(
                px(&l, 16, 15 - d),
                px(&l, 16, 16 + d),
                "symmetric about the centre"
            );
        }
        assert!(px(&l, 16, 12)[3] > 0);
    }
}
