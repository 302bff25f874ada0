//! The free surface of a liquid found in a rendered frame: in each pixel column, how far down
//! from the top the liquid begins, to a fraction of a pixel (the anti-aliased edge's coverage
//! counts as part of a pixel).

use image::RgbaImage;

/// How much of a pixel is water, from how much bluer than red it is: the background (b − r
/// ≈ 10), the walls (≈ 20) and white foam (≤ 20) count as none, the water under the surface
/// (≈ 160 at the default colours) as all of it, its anti-aliased edge in between.
pub fn liquid_fraction(p: &image::Rgba<u8>) -> f32 {
    let [r, _, b, _] = p.0;
    ((b as f32 - r as f32 - 20.0) / 80.0).clamp(0.0, 1.0)
}

/// Per column, the surface's row measured from the top (rows of no water above the first row
/// that is all water, fractions of partly covered pixels added); `None` where the column holds
/// no pixel that is all water.
pub fn surface_line(img: &RgbaImage) -> Vec<Option<f32>> {
    (0..img.width())
        .map(|x| {
            let mut dry = 0.0;
            for y in 0..img.height() {
                let l = liquid_fraction(img.get_pixel(x, y));
                if l >= 1.0 {
                    return Some(dry);
                }
                dry += 1.0 - l;
            }
            None
        })
        .collect()
}

/// The largest move of the surface line between consecutive frames over the columns that have
/// one in every frame, and how many columns those are.
pub fn largest_move(frames: &[RgbaImage]) -> (f32, usize) {
    let lines: Vec<Vec<Option<f32>>> = frames.iter().map(surface_line).collect();
    let width = lines.first().map_or(0, |l| l.len());
    let mut worst = 0.0f32;
    let mut columns = 0;
    for x in 0..width {
        let ys: Option<Vec<f32>> = lines.iter().map(|l| l[x]).collect();
        let Some(ys) = ys else { continue };
        columns += 1;
        for pair in ys.windows(2) {
            worst = worst.max((pair[1] - pair[0]).abs());
        }
    }
    (worst, columns)
}

/// The frame as it would look with a hard, aliased edge: every pixel all water or none (at half
/// coverage), so the surface line can only move in whole pixels.
pub fn hard_edges(img: &RgbaImage) -> RgbaImage {
    let mut out = img.clone();
    for p in out.pixels_mut() {
        p.0 = if liquid_fraction(p) >= 0.5 {
            [40, 130, 200, 255]
        } else {
            [5, 8, 15, 255]
        };
    }
    out
}
