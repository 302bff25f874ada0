//! One frame to one PNG file: the size check, the zlib levels through the png crate, the
//! errors of encoding, and the frame's atomic write; the `fast` level's own coder is in `fast`.

use std::io::Write;
use std::path::Path;

use super::fast::encode_fast;
use super::rows::{is_opaque, to_rgb};
use super::{Compression, frame_name};
use crate::output::{Frame, OutputError, atomic};

/// Why a frame could not be encoded: writing failed, or the png crate refused the image.
#[derive(Debug)]
pub enum EncodeError {
    Io(std::io::Error),
    Format(String),
}

impl From<std::io::Error> for EncodeError {
    fn from(e: std::io::Error) -> Self {
        EncodeError::Io(e)
    }
}

impl From<png::EncodingError> for EncodeError {
    fn from(e: png::EncodingError) -> Self {
        match e {
            png::EncodingError::IoError(e) => EncodeError::Io(e),
            e => EncodeError::Format(e.to_string()),
        }
    }
}

/// Encode `frame` as PNG at `level` and write it atomically and durably.
pub fn write_png(dir: &Path, frame: &Frame, level: Compression) -> Result<u64, OutputError> {
    let path = dir.join(frame_name(frame.index));
    atomic::write(&path, |w| encode_into(w, &path, frame, level))
}

/// [`write_png`] without the fsyncs (`atomic::write_unsynced`): the caller syncs the file.
pub(super) fn write_png_unsynced(
    path: &Path,
    frame: &Frame,
    level: Compression,
) -> Result<u64, OutputError> {
    atomic::write_unsynced(path, |w| encode_into(w, path, frame, level))
}

fn encode_into(
    w: &mut dyn Write,
    path: &Path,
    frame: &Frame,
    level: Compression,
) -> Result<(), OutputError> {
    encode(w, frame.width, frame.height, &frame.rgba, level).map_err(|e| match e {
        EncodeError::Io(cause) => OutputError::Write {
            path: path.to_path_buf(),
            cause,
        },
        EncodeError::Format(message) => OutputError::Encode {
            path: path.to_path_buf(),
            message,
        },
    })
}

/// Encode `width × height` RGBA pixels (top row first) as one PNG into `out`, at `level` (the
/// levels are described in [`super`]'s docs; `cargo bench --bench png` times and sizes them).
///
/// An opaque frame goes to the png crate as RGB: a quarter fewer bytes for zlib to work
/// through, and the same pixels back. The zlib levels keep the png crate's adaptive filters;
/// `fast` keeps to Up, since trying Paeth and adaptive filters there cost 1.2–2× the time for
/// files only 10–15 % smaller.
pub fn encode(
    out: &mut dyn Write,
    width: u32,
    height: u32,
    rgba: &[u8],
    level: Compression,
) -> Result<(), EncodeError> {
    if width == 0 || height == 0 || rgba.len() != width as usize * height as usize * 4 {
        return Err(EncodeError::Format(format!(
            "a {width}×{height} frame needs {} bytes of RGBA, got {}",
            width as usize * height as usize * 4,
            rgba.len()
        )));
    }
    let zlib_level = match level {
        Compression::Fast => return encode_fast(out, width, height, rgba),
        Compression::Default => png::Compression::Balanced,
        Compression::Best => png::Compression::High,
    };
    let opaque = is_opaque(rgba);
    let rgb;
    let (colour, data) = if opaque {
        rgb = to_rgb(rgba);
        (png::ColorType::Rgb, &rgb[..])
    } else {
        (png::ColorType::Rgba, rgba)
    };
    let mut enc = png::Encoder::new(out, width, height);
    enc.set_color(colour);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(zlib_level);
    let mut writer = enc.write_header()?;
    writer.write_image_data(data)?;
    writer.finish()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::fs;

    use super::*;

    const LEVELS: [Compression; 3] = [Compression::Fast, Compression::Default, Compression::Best];

    fn encoded(w: u32, h: u32, rgba: &[u8], level: Compression) -> Vec<u8> {
        let mut out = Vec::new();
        encode(&mut out, w, h, rgba, level).unwrap();
        out
    }

    /// The decoded RGBA pixels and the colour type the file stores.
    fn decoded(png: &[u8]) -> (Vec<u8>, png::ColorType) {
        let colour = png::Decoder::new(std::io::Cursor::new(png))
            .read_info()
            .unwrap()
            .info()
            .color_type;
        (
            image::load_from_memory(png).unwrap().to_rgba8().into_raw(),
            colour,
        )
    }

    /// A smooth opaque picture with some edges, like a rendered one.
    fn opaque(w: u32, h: u32) -> Vec<u8> {
        (0..w * h)
            .flat_map(|i| {
                let (x, y) = (i % w, i / w);
                [
                    (x * 3) as u8,
                    (y * 5 + x / 7) as u8,
                    ((x ^ y) & 0xF0) as u8,
                    255,
                ]
            })
            .collect()
    }

    #[test]
    fn every_level_decodes_to_the_same_pixels_at_any_width() {
        // Widths around the four-pixel packing, one row to many.
        for (w, h) in [
            (1, 1),
            (2, 3),
            (3, 1),
            (4, 4),
            (5, 2),
            (7, 9),
            (37, 21),
            (1280, 3),
        ] {
            let rgba = opaque(w, h);
            for level in LEVELS {
                let (back, colour) = decoded(&encoded(w, h, &rgba, level));
                assert_eq!(back, rgba, "{w}×{h} at {level:?}");
                assert_eq!(colour, png::ColorType::Rgb, "{w}×{h} at {level:?}");
            }
        }
    }

    #[test]
    fn an_alpha_below_255_anywhere_keeps_rgba_at_every_level() {
        let (w, h) = (37, 21);
        for at in [0, 18 * 37 + 36, (w * h - 1) as usize] {
            let mut rgba = opaque(w, h);
            rgba[4 * at + 3] = 254;
            for level in LEVELS {
                let (back, colour) = decoded(&encoded(w, h, &rgba, level));
                assert_eq!(back, rgba, "pixel {at} at {level:?}");
                assert_eq!(colour, png::ColorType::Rgba, "pixel {at} at {level:?}");
            }
        }
    }

    #[test]
    fn noise_is_stored_not_inflated_and_still_decodes() {
        let (w, h) = (64u32, 64u32);
        let mut x = 0x9E37_79B9u32;
        let rgba: Vec<u8> = (0..w * h * 4)
            .map(|i| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                if i % 4 == 3 { 255 } else { x as u8 }
            })
            .collect();
        let png = encoded(w, h, &rgba, Compression::Fast);
        assert_eq!(decoded(&png).0, rgba);
        // Literals of noise take 8 bits a byte or more (every symbol has a code, so some take
        // 9); stored blocks cost 5 bytes per 64 KiB. The chunks and signature are 57 bytes.
        let raw = ((1 + 3 * w) * h) as usize;
        assert!(
            png.len() <= raw + 5 + 6 + 57,
            "{} bytes for {raw} raw",
            png.len()
        );
    }

    #[test]
    fn a_wrong_buffer_size_is_an_encode_error() {
        for (w, h, len) in [(0, 4, 0), (4, 4, 63), (4, 4, 65)] {
            let mut out = Vec::new();
            let e = encode(&mut out, w, h, &vec![0; len], Compression::Fast).unwrap_err();
            assert!(matches!(e, EncodeError::Format(_)), "{w}×{h}, {len} bytes");
        }
    }

    /// Real rendered frames: every golden image, at each level.
    #[test]
    fn golden_frames_decode_unchanged_at_every_level() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("golden");
        let mut checked = 0;
        for scene in fs::read_dir(&root).unwrap() {
            for file in fs::read_dir(scene.unwrap().path()).unwrap() {
                let path = file.unwrap().path();
                let img = image::open(&path).unwrap().to_rgba8();
                let (w, h) = img.dimensions();
                for level in LEVELS {
                    let (back, _) = decoded(&encoded(w, h, img.as_raw(), level));
                    assert!(back == *img.as_raw(), "{} at {level:?}", path.display());
                }
                checked += 1;
            }
        }
        assert!(checked >= 20, "only {checked} golden frames");
    }
}
