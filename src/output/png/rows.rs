//! RGBA rows as PNG scanlines: the Up filter, packing to RGB (in one AVX2 pass where the CPU
//! has it) and the check that every alpha is 255.

/// PNG's filter type bytes.
pub(super) const FILTER_NONE: u8 = 0;
pub(super) const FILTER_UP: u8 = 2;

/// Hand `emit` every `step`th row (the first, then every `step` on) of the `width`-pixel RGBA
/// image `rgba` as a PNG scanline: the filter byte, then the row filtered (`FILTER_UP` or
/// `FILTER_NONE`) with `channels` bytes a pixel (3 drops alpha, 4 keeps it). Packing to RGB
/// stops at the first such row with an alpha below 255 and returns false.
pub(super) fn scanlines(
    width: usize,
    rgba: &[u8],
    channels: usize,
    filter: u8,
    step: usize,
    emit: &mut dyn FnMut(&[u8]) -> std::io::Result<()>,
) -> std::io::Result<bool> {
    let avx2 = crate::cpu::has_avx2();
    scanlines_on(width, rgba, channels, filter, step, avx2, emit)
}

/// [`scanlines`], with the AVX2 path for Up and RGB used or not (`avx2`, which the CPU must
/// then have): the tests hold the two against each other.
fn scanlines_on(
    width: usize,
    rgba: &[u8],
    channels: usize,
    filter: u8,
    step: usize,
    avx2: bool,
    emit: &mut dyn FnMut(&[u8]) -> std::io::Result<()>,
) -> std::io::Result<bool> {
    let stride = width * 4;
    let mut line = vec![0u8; 1 + stride];
    let mut diff = vec![0u8; stride];
    // The row above the first is zeros (PNG's rule for Up).
    let zeros = vec![0u8; stride];
    line[0] = filter;
    let row_at = |y: usize| &rgba[y * stride..(y + 1) * stride];
    for y in (0..rgba.len() / stride).step_by(step.max(1)) {
        let (row, above) = (row_at(y), if y == 0 { &zeros[..] } else { row_at(y - 1) });
        if channels == 3 && filter == FILTER_UP && avx2 {
            // SAFETY: `avx2` is true only where the CPU has it; `row` and `above` are whole
            // rows of `width` pixels and `line[1..]` holds 4 bytes a pixel.
            let opaque = unsafe { up_rgb_avx2(row, above, &mut line[1..]) };
            if !opaque {
                return Ok(false);
            }
            emit(&line[..1 + 3 * width])?;
            continue;
        }
        if channels == 3 && !is_opaque(row) {
            return Ok(false);
        }
        let filtered = if filter == FILTER_UP {
            // Whole-row byte subtraction: vectorised.
            for ((d, c), a) in diff.iter_mut().zip(row).zip(above) {
                *d = c.wrapping_sub(*a);
            }
            &diff[..]
        } else {
            row
        };
        // Up and None act on each byte alone, so filtering RGBA and then dropping alpha is
        // filtering the RGB.
        let n = if channels == 3 {
            pack_rgb(filtered, &mut line[1..1 + 3 * width]);
            3 * width
        } else {
            line[1..].copy_from_slice(filtered);
            stride
        };
        emit(&line[..1 + n])?;
    }
    Ok(true)
}

/// One row of the `fast` level's common case in one pass: each RGBA byte minus the one above
/// (Up), alpha dropped, into `out` (which must hold 3 bytes a pixel and 4 more, or one pixel's
/// worth: the 16-byte stores run 4 bytes past each 12 they keep); returns whether every alpha
/// was 255. The same bytes as Up over the row followed by [`pack_rgb`] and [`is_opaque`], which
/// took three passes over the row: `scanlines` took ~4 % of a surface-rain render's CPU time,
/// one sixth of the encoders'.
///
/// # Safety
/// The CPU must have AVX2, `row` and `above` must be as long as each other and a whole number of
/// pixels, and `out` at least `3 × pixels + 4` bytes long, or `4 × pixels`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn up_rgb_avx2(row: &[u8], above: &[u8], out: &mut [u8]) -> bool {
    use std::arch::x86_64::*;
    let pixels = row.len() / 4;
    assert!(above.len() == row.len() && out.len() >= (3 * pixels + 4).min(4 * pixels));
    let blocks = pixels / 8;
    // Within each 128-bit lane: R G B of its four pixels to the front, alpha bytes dropped.
    let keep_rgb = _mm256_setr_epi8(
        0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1, //
        0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1,
    );
    let mut all = _mm256_set1_epi8(-1);
    // The last block stores 4 bytes past its pixels: only where `out` has them.
    let safe_blocks = if out.len() >= 24 * blocks + 4 {
        blocks
    } else {
        blocks.saturating_sub(1)
    };
    unsafe {
        for b in 0..safe_blocks {
            let c = _mm256_loadu_si256(row.as_ptr().add(32 * b) as *const __m256i);
            let a = _mm256_loadu_si256(above.as_ptr().add(32 * b) as *const __m256i);
            all = _mm256_and_si256(all, c);
            let d = _mm256_shuffle_epi8(_mm256_sub_epi8(c, a), keep_rgb);
            let o = out.as_mut_ptr().add(24 * b);
            _mm_storeu_si128(o as *mut __m128i, _mm256_castsi256_si128(d));
            _mm_storeu_si128(o.add(12) as *mut __m128i, _mm256_extracti128_si256(d, 1));
        }
    }
    let mut lanes = [0u8; 32];
    unsafe { _mm256_storeu_si256(lanes.as_mut_ptr() as *mut __m256i, all) };
    let mut opaque = lanes.chunks_exact(4).all(|p| p[3] == 255);
    for p in 8 * safe_blocks..pixels {
        let (c, a) = (&row[4 * p..4 * p + 4], &above[4 * p..4 * p + 4]);
        opaque &= c[3] == 255;
        for k in 0..3 {
            out[3 * p + k] = c[k].wrapping_sub(a[k]);
        }
    }
    opaque
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn up_rgb_avx2(_: &[u8], _: &[u8], _: &mut [u8]) -> bool {
    unreachable!("only called where cpu::has_avx2()")
}

/// Copy RGBA pixels into RGB, dropping alpha: four pixels as three 32-bit words at a time (a
/// byte-wise loop took 1.2 ms a 720p frame).
fn pack_rgb(rgba: &[u8], rgb: &mut [u8]) {
    let (quads, tail) = rgba.as_chunks::<16>();
    let (out, _) = rgb.as_chunks_mut::<12>();
    let word = |q: &[u8; 16], i: usize| {
        u32::from_le_bytes([q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]])
    };
    for (q, d) in quads.iter().zip(out.iter_mut()) {
        let (a, b, c, e) = (word(q, 0), word(q, 1), word(q, 2), word(q, 3));
        d[0..4].copy_from_slice(&((a & 0xFF_FFFF) | (b << 24)).to_le_bytes());
        d[4..8].copy_from_slice(&(((b >> 8) & 0xFFFF) | (c << 16)).to_le_bytes());
        d[8..12].copy_from_slice(&(((c >> 16) & 0xFF) | (e << 8)).to_le_bytes());
    }
    let done = quads.len() * 12;
    for (p, d) in tail.chunks_exact(4).zip(rgb[done..].chunks_exact_mut(3)) {
        d.copy_from_slice(&p[..3]);
    }
}

/// RGBA pixels as RGB, alpha dropped.
pub(super) fn to_rgb(rgba: &[u8]) -> Vec<u8> {
    let mut rgb = vec![0u8; rgba.len() / 4 * 3];
    pack_rgb(rgba, &mut rgb);
    rgb
}

/// Whether every alpha in the RGBA pixels is 255: the AND of all 8-byte words (vectorised)
/// holds each pixel's alpha in bytes 3 and 7.
pub(super) fn is_opaque(rgba: &[u8]) -> bool {
    let (words, tail) = rgba.as_chunks::<8>();
    let all = words
        .iter()
        .fold(!0u64, |acc, w| acc & u64::from_le_bytes(*w));
    const ALPHAS: u64 = 0xFF00_0000_FF00_0000;
    all & ALPHAS == ALPHAS && tail.chunks_exact(4).all(|p| p[3] == 255)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 row pass gives the scanlines of the three-pass one, byte for byte: every width
    /// round the 8-pixel blocks and their 4-byte overrun, rows opaque and not (where packing
    /// must stop at the same row).
    #[test]
    fn avx2_scanlines_equal_the_plain_ones() {
        if !crate::cpu::has_avx2() {
            eprintln!("no AVX2 on this CPU: only the plain path runs");
            return;
        }
        let collect = |w: usize, rgba: &[u8], avx2: bool| {
            let mut lines = Vec::new();
            let whole = scanlines_on(w, rgba, 3, FILTER_UP, 1, avx2, &mut |l| {
                lines.push(l.to_vec());
                Ok(())
            })
            .unwrap();
            (whole, lines)
        };
        for w in [1, 3, 4, 5, 7, 8, 9, 15, 16, 17, 31, 33, 64, 1280] {
            let h = 5;
            let mut rgba: Vec<u8> = (0..w * h * 4)
                .map(|i| (i as u32).wrapping_mul(2_654_435_761).rotate_left(7) as u8)
                .collect();
            for p in rgba.chunks_exact_mut(4) {
                p[3] = 255;
            }
            assert_eq!(
                collect(w, &rgba, true),
                collect(w, &rgba, false),
                "width {w}"
            );
            let (whole, lines) = collect(w, &rgba, true);
            assert!(whole && lines.len() == h && lines[0].len() == 1 + 3 * w);
            // One translucent pixel on row 3, at the start, in a block or in the tail.
            for x in [0, w / 2, w - 1] {
                let mut t = rgba.clone();
                t[(3 * w + x) * 4 + 3] = 254;
                let (whole, lines) = collect(w, &t, true);
                assert_eq!(
                    (whole, &lines),
                    (false, &collect(w, &t, false).1),
                    "width {w}, x {x}"
                );
                assert_eq!(lines.len(), 3, "packing stops at the translucent row");
            }
        }
    }
}
