//! Image comparison with tolerances, for golden tests and `splash compare`.
//!
//! Two thresholds, after Skia Gold's "fuzzy" matcher and Masonry's per-channel tolerance: a pixel
//! *differs* when any channel differs by more than `channel`; the images *match* when at most
//! `max_fraction` of the pixels differ. The small per-channel slack absorbs the low-bit noise
//! rasterisers show between CPUs (llvmpipe's vector width, approximate rcp/rsqrt); the pixel
//! budget absorbs a few anti-aliased edge pixels. A shifted or recoloured image fails both.

use std::fmt;
use std::path::Path;

use image::{Rgba, RgbaImage};

use crate::output::{OutputError, atomic};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Largest per-channel difference (0..255) that still counts as equal.
    pub channel: u8,
    /// Largest fraction of pixels (0..1) allowed to differ by more than `channel`.
    pub max_fraction: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Self {
            channel: 8,
            max_fraction: 0.001,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    pub width: u32,
    pub height: u32,
    /// Largest channel difference anywhere.
    pub max_delta: u8,
    /// Pixels with a channel difference above the tolerance.
    pub differing: u64,
    /// `differing` over all pixels.
    pub fraction: f64,
    /// Mean absolute channel difference over all channels.
    pub mean_abs: f64,
    pub tolerance: Tolerance,
}

impl Comparison {
    pub fn passed(&self) -> bool {
        self.fraction <= self.tolerance.max_fraction
    }
}

impl fmt::Display for Comparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} of {} pixels ({:.4} %) differ by more than {} (allowed {:.4} %); max channel delta {}, mean abs delta {:.4}",
            if self.passed() { "PASS" } else { "FAIL" },
            self.differing,
            self.width as u64 * self.height as u64,
            100.0 * self.fraction,
            self.tolerance.channel,
            100.0 * self.tolerance.max_fraction,
            self.max_delta,
            self.mean_abs,
        )
    }
}

#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("images differ in size: {0}×{1} vs {2}×{3}")]
    Size(u32, u32, u32, u32),
    #[error("cannot read image {path}: {message}")]
    Read { path: String, message: String },
}

pub fn compare(
    expected: &RgbaImage,
    actual: &RgbaImage,
    tolerance: Tolerance,
) -> Result<Comparison, CompareError> {
    let (w, h) = expected.dimensions();
    if actual.dimensions() != (w, h) {
        let (aw, ah) = actual.dimensions();
        return Err(CompareError::Size(w, h, aw, ah));
    }
    let mut max_delta = 0u8;
    let mut differing = 0u64;
    let mut sum = 0u64;
    for (a, b) in expected.pixels().zip(actual.pixels()) {
        let d = pixel_delta(a, b);
        let worst = *d.iter().max().unwrap();
        max_delta = max_delta.max(worst);
        differing += (worst > tolerance.channel) as u64;
        sum += d.iter().map(|&x| x as u64).sum::<u64>();
    }
    let pixels = (w as u64 * h as u64).max(1);
    Ok(Comparison {
        width: w,
        height: h,
        max_delta,
        differing,
        fraction: differing as f64 / pixels as f64,
        mean_abs: sum as f64 / (4 * pixels) as f64,
        tolerance,
    })
}

fn pixel_delta(a: &Rgba<u8>, b: &Rgba<u8>) -> [u8; 4] {
    std::array::from_fn(|i| a.0[i].abs_diff(b.0[i]))
}

/// A picture of where two images differ: differing pixels in red (brighter for larger
/// differences), the rest a dimmed grey copy of `expected` for orientation.
pub fn diff_image(expected: &RgbaImage, actual: &RgbaImage, tolerance: Tolerance) -> RgbaImage {
    let (w, h) = expected.dimensions();
    RgbaImage::from_fn(w, h, |x, y| {
        let a = expected.get_pixel(x, y);
        let Some(b) = actual.get_pixel_checked(x, y) else {
            return Rgba([255, 0, 255, 255]);
        };
        let worst = *pixel_delta(a, b).iter().max().unwrap();
        if worst > tolerance.channel {
            Rgba([128u8.saturating_add(worst / 2), 0, 0, 255])
        } else {
            let grey = ((a.0[0] as u32 + a.0[1] as u32 + a.0[2] as u32) / 12) as u8;
            Rgba([grey, grey, grey, 255])
        }
    })
}

/// Save `img` (a diff image) atomically, in the format `path`'s extension names, as
/// `RgbaImage::save` would.
pub fn save(img: &RgbaImage, path: &Path) -> Result<u64, OutputError> {
    let encode = |e: image::ImageError| OutputError::Encode {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let format = image::ImageFormat::from_path(path).map_err(encode)?;
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), format)
        .map_err(encode)?;
    atomic::write_bytes(path, &bytes)
}

/// The largest image `compare` decodes, a side: the largest frame splash renders
/// ([`crate::scene::MAX_EDGE`], 16384², 1 GiB as RGBA). A file that declares more is refused
/// from its header, before anything is allocated.
pub const MAX_EDGE: u32 = crate::scene::MAX_EDGE;

/// Image file `path` decoded to RGBA, its declared size judged against [`MAX_EDGE`] first. Only
/// a regular file is opened (a FIFO is refused, not waited on).
pub fn load(path: &Path) -> Result<RgbaImage, CompareError> {
    let read = |message: String| CompareError::Read {
        path: path.display().to_string(),
        message,
    };
    let (h, rgba) =
        crate::output::png::decode_rgba(path, |h| within_bound(h.width, h.height)).map_err(read)?;
    RgbaImage::from_raw(h.width, h.height, rgba)
        .ok_or_else(|| read("its pixels do not fill its declared size".into()))
}

/// Both images, their headers checked against each other (same size) and the bound before
/// either is decoded: two files of different sizes cost two headers.
pub fn load_pair(expected: &Path, actual: &Path) -> Result<(RgbaImage, RgbaImage), CompareError> {
    let header = |path: &Path| {
        let read = |message: String| CompareError::Read {
            path: path.display().to_string(),
            message,
        };
        let h = crate::output::png::read_header(path).map_err(read)?;
        within_bound(h.width, h.height).map_err(read)?;
        Ok((h.width, h.height))
    };
    let ((w, h), (aw, ah)) = (header(expected)?, header(actual)?);
    if (w, h) != (aw, ah) {
        return Err(CompareError::Size(w, h, aw, ah));
    }
    Ok((load(expected)?, load(actual)?))
}

fn within_bound(width: u32, height: u32) -> Result<(), String> {
    if width > MAX_EDGE || height > MAX_EDGE {
        return Err(format!(
            "it declares {width}×{height} pixels, above the limit of {MAX_EDGE}×{MAX_EDGE} (the largest frame splash renders)"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scene-like test picture: dark background with soft blue discs.
    fn picture() -> RgbaImage {
        RgbaImage::from_fn(64, 48, |x, y| {
            let mut c = [5u8, 8, 15, 255];
            for (cx, cy) in [(20.0, 20.0), (40.0, 30.0), (10.0, 40.0)] {
                let d = ((x as f32 - cx).powi(2) + (y as f32 - cy).powi(2)).sqrt();
                if d < 6.0 {
                    let k = 1.0 - d / 6.0;
                    c[0] = (c[0] as f32 + 60.0 * k) as u8;
                    c[1] = (c[1] as f32 + 120.0 * k) as u8;
                    c[2] = (c[2] as f32 + 240.0 * k) as u8;
                }
            }
            Rgba(c)
        })
    }

    #[test]
    fn identical_images_pass_with_zero_difference() {
        let c = compare(&picture(), &picture(), Tolerance::default()).unwrap();
        assert!(c.passed());
        assert_eq!((c.differing, c.max_delta), (0, 0));
    }

    #[test]
    fn low_bit_noise_within_tolerance_passes() {
        let mut noisy = picture();
        for (i, p) in noisy.pixels_mut().enumerate() {
            if i % 3 == 0 {
                p.0[2] = p.0[2].saturating_add(2);
            }
        }
        // A couple of pixels far off (an anti-aliased edge) are within the pixel budget.
        noisy.put_pixel(1, 1, Rgba([255, 255, 255, 255]));
        let tol = Tolerance {
            channel: 8,
            max_fraction: 0.001,
        };
        let c = compare(&picture(), &noisy, tol).unwrap();
        assert!(c.passed(), "{c}");
        assert_eq!(c.differing, 1);
    }

    #[test]
    fn a_shifted_image_fails() {
        let a = picture();
        let shifted = RgbaImage::from_fn(64, 48, |x, y| *a.get_pixel(x.saturating_sub(2), y));
        let c = compare(&a, &shifted, Tolerance::default()).unwrap();
        assert!(!c.passed(), "{c}");
    }

    #[test]
    fn a_recoloured_image_fails() {
        let a = picture();
        let mut red = a.clone();
        for p in red.pixels_mut() {
            p.0.swap(0, 2);
        }
        let c = compare(&a, &red, Tolerance::default()).unwrap();
        assert!(!c.passed(), "{c}");
        assert!(c.max_delta > 100);
    }

    #[test]
    fn different_sizes_are_an_error() {
        let small = RgbaImage::new(10, 10);
        assert!(matches!(
            compare(&picture(), &small, Tolerance::default()),
            Err(CompareError::Size(64, 48, 10, 10))
        ));
    }

    #[test]
    fn diff_image_marks_only_differing_pixels() {
        let a = picture();
        let mut b = a.clone();
        b.put_pixel(5, 6, Rgba([255, 255, 255, 255]));
        let d = diff_image(&a, &b, Tolerance::default());
        assert!(d.get_pixel(5, 6).0[0] >= 128 && d.get_pixel(5, 6).0[1] == 0);
        let p = d.get_pixel(30, 30).0;
        assert_eq!(p[0], p[1]);
    }

    #[test]
    fn a_saved_image_loads_back_as_image_save_writes_it() {
        let dir = tempfile::tempdir().unwrap();
        let (ours, theirs) = (dir.path().join("a.png"), dir.path().join("b.png"));
        save(&picture(), &ours).unwrap();
        picture().save(&theirs).unwrap();
        assert_eq!(
            std::fs::read(&ours).unwrap(),
            std::fs::read(&theirs).unwrap()
        );
        assert_eq!(load(&ours).unwrap(), picture());
    }
}
