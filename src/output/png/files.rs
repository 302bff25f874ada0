//! The frame files in an output folder and PNG files read back: their names, whether one is
//! whole, its header judged before its pixels are decoded, and those left over from a longer run.

use std::fs::{self, File};
use std::io::{self, BufRead, BufReader, Seek};
use std::path::Path;

use crate::output::{OutputError, atomic};

/// `frame_00000.png`: ffmpeg reads the sequence with `-i frame_%05d.png`.
pub fn frame_name(index: u64) -> String {
    format!("frame_{index:05}.png")
}

/// Check that `dir` exists or can be created, and that a file can be written and renamed in it.
pub fn prepare_folder(dir: &Path) -> Result<(), OutputError> {
    atomic::probe_folder(dir)
}

/// Whether `dir` holds a complete frame file `index` (it ends with PNG's IEND chunk). Frames are
/// renamed into place only when written, so this fails only for a damaged or foreign file.
pub fn is_complete(dir: &Path, index: u64) -> bool {
    use std::io::{Read, Seek, SeekFrom};
    const IEND: [u8; 12] = [0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xAE, 0x42, 0x60, 0x82];
    let mut tail = [0u8; 12];
    open_regular(&dir.join(frame_name(index)))
        .and_then(|mut f| {
            f.seek(SeekFrom::End(-12))?;
            f.read_exact(&mut tail)
        })
        .is_ok_and(|_| tail == IEND)
}

/// The RGBA pixels of frame file `index` in `dir`, which must be `width`×`height`: a frame of
/// another size is refused from its header, before anything is allocated.
pub fn read_frame(dir: &Path, index: u64, width: u32, height: u32) -> Result<Vec<u8>, String> {
    let path = dir.join(frame_name(index));
    let (_, rgba) = decode_rgba(&path, |h| {
        if (h.width, h.height) != (width, height) {
            return Err(format!(
                "it declares {}×{}, this run is {width}×{height}",
                h.width, h.height
            ));
        }
        Ok(())
    })
    .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(rgba)
}

/// What a PNG file's header (`IHDR`) declares, read before any pixel is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    pub width: u32,
    pub height: u32,
    pub color: ::png::ColorType,
    pub bit_depth: ::png::BitDepth,
}

impl Header {
    /// Whether it is what a render writes: 8-bit RGB (every alpha 255) or 8-bit RGBA.
    pub fn is_frame_format(&self) -> bool {
        self.bit_depth == ::png::BitDepth::Eight
            && matches!(self.color, ::png::ColorType::Rgb | ::png::ColorType::Rgba)
    }

    /// The colour type and depth in words (`8-bit RGB`).
    pub fn format(&self) -> String {
        let color = match self.color {
            ::png::ColorType::Grayscale => "grey",
            ::png::ColorType::Rgb => "RGB",
            ::png::ColorType::Indexed => "palette",
            ::png::ColorType::GrayscaleAlpha => "grey+alpha",
            ::png::ColorType::Rgba => "RGBA",
        };
        format!("{}-bit {color}", self.bit_depth as u8)
    }
}

/// Open `path` for reading only if it is a regular file. Opened non-blocking, so a FIFO named
/// like an input cannot hold the open until a writer comes, then refused by its metadata (of
/// the file opened, so nothing can be swapped in between).
pub fn open_regular(path: &Path) -> io::Result<File> {
    let mut options = fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        let kind = atomic::special_kind(&meta).unwrap_or("not a regular file");
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("it is {kind}, not a file"),
        ));
    }
    Ok(file)
}

/// The header of PNG file `path`: its first chunk, read without decoding anything else.
pub fn read_header(path: &Path) -> Result<Header, String> {
    let file = open_regular(path).map_err(|e| e.to_string())?;
    let mut decoder = ::png::Decoder::new(BufReader::new(file));
    header_of(&mut decoder)
}

fn header_of<R: BufRead + Seek>(decoder: &mut ::png::Decoder<R>) -> Result<Header, String> {
    let info = decoder
        .read_header_info()
        .map_err(|e| format!("not a PNG file ({e})"))?;
    Ok(Header {
        width: info.width,
        height: info.height,
        color: info.color_type,
        bit_depth: info.bit_depth,
    })
}

/// PNG file `path` decoded to 8-bit RGBA, top row first, once `accept` has passed its header:
/// the declared size is judged before the pixels' buffer is allocated, so a small file that
/// declares a huge image (a "bomb") costs nothing. The pixels are decoded into the RGBA buffer
/// itself and widened in place, so the peak is the RGBA image alone (not a copy beside it).
pub fn decode_rgba(
    path: &Path,
    accept: impl FnOnce(&Header) -> Result<(), String>,
) -> Result<(Header, Vec<u8>), String> {
    let file = open_regular(path).map_err(|e| e.to_string())?;
    let mut decoder = ::png::Decoder::new(BufReader::new(file));
    let header = header_of(&mut decoder)?;
    accept(&header)?;
    // Palettes and low depths expanded to 8 bits; 16 bits kept, and rounded below as the image
    // crate rounds them (the png crate's STRIP_16 would truncate).
    decoder.set_transformations(::png::Transformations::EXPAND);
    let mut reader = decoder
        .read_info()
        .map_err(|e| format!("cannot be decoded ({e})"))?;
    let (color, depth) = reader.output_color_type();
    let native = reader
        .output_buffer_size()
        .ok_or("cannot be decoded (its size overflows)")?;
    let pixels = header.width as usize * header.height as usize;
    let mut rgba = vec![0u8; (pixels * 4).max(native)];
    reader
        .next_frame(&mut rgba[..native])
        .map_err(|e| format!("cannot be decoded ({e})"))?;
    if depth == ::png::BitDepth::Sixteen {
        // Sample k moves from 2k to k: forward, each is read before anything lands on it.
        for k in 0..native / 2 {
            let v = u16::from_be_bytes([rgba[2 * k], rgba[2 * k + 1]]);
            rgba[k] = ((u32::from(v) + 128) / 257) as u8;
        }
    }
    widen_to_rgba(&mut rgba, pixels, color);
    rgba.truncate(pixels * 4);
    Ok((header, rgba))
}

/// Widen `pixels` 8-bit pixels of `color` at the front of `buf` to RGBA in place, from the last
/// pixel back: pixel `i`'s RGBA bytes start at `4i`, never before its source at `channels·i`, and
/// every later pixel is written above it, so no source is overwritten before it is read.
fn widen_to_rgba(buf: &mut [u8], pixels: usize, color: ::png::ColorType) {
    use ::png::ColorType;
    let channels = match color {
        ColorType::Rgba => return,
        ColorType::Rgb => 3,
        ColorType::GrayscaleAlpha => 2,
        // `normalize_to_color8` expands a palette to RGB(A): only grey is left.
        ColorType::Grayscale | ColorType::Indexed => 1,
    };
    for i in (0..pixels).rev() {
        let s = &buf[channels * i..channels * (i + 1)];
        let px = match channels {
            3 => [s[0], s[1], s[2], 255],
            2 => [s[0], s[0], s[0], s[1]],
            _ => [s[0], s[0], s[0], 255],
        };
        buf[4 * i..4 * i + 4].copy_from_slice(&px);
    }
}

/// An image file decoded with limits that fit what splash renders: up to `max_edge` pixels a
/// side and its 8-bit RGBA buffer (1 GiB at 16384²; the image crate's default, 512 MiB,
/// refused the largest frames a render writes), and no more. PNG files are read with
/// [`decode_rgba`], which judges the header first and holds one buffer.
pub fn open_image(path: &Path, max_edge: u32) -> image::ImageResult<image::DynamicImage> {
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(max_edge);
    limits.max_image_height = Some(max_edge);
    limits.max_alloc = Some(u64::from(max_edge).pow(2) * 4 + (1 << 20));
    let file = open_regular(path)?;
    let mut reader = image::ImageReader::new(BufReader::new(file)).with_guessed_format()?;
    reader.limits(limits);
    reader.decode()
}

/// How many `frame_NNNNN.png` files in `dir` have `NNNNN >= frames`: left from an earlier, longer
/// run, they would be mistaken for part of this one.
pub fn stale_frames(dir: &Path, frames: u64) -> usize {
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            name.strip_prefix("frame_")?
                .strip_suffix(".png")?
                .parse::<u64>()
                .ok()
        })
        .filter(|&n| n >= frames)
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_colour_type_decodes_to_the_rgba_image_decodes_to() {
        let dir = tempfile::tempdir().unwrap();
        let rgba = image::RgbaImage::from_fn(7, 5, |x, y| {
            image::Rgba([x as u8 * 30, y as u8 * 40, 200, (x * y) as u8 * 9])
        });
        let p = dir.path().join("a.png");
        let images = [
            image::DynamicImage::ImageRgba8(rgba.clone()),
            image::DynamicImage::ImageRgb8(image::DynamicImage::ImageRgba8(rgba.clone()).to_rgb8()),
            image::DynamicImage::ImageLuma8(
                image::DynamicImage::ImageRgba8(rgba.clone()).to_luma8(),
            ),
            image::DynamicImage::ImageLumaA8(
                image::DynamicImage::ImageRgba8(rgba.clone()).to_luma_alpha8(),
            ),
            image::DynamicImage::ImageLuma16(image::DynamicImage::ImageRgba8(rgba).to_luma16()),
        ];
        for img in images {
            img.save(&p).unwrap();
            let (h, got) = decode_rgba(&p, |_| Ok(())).unwrap();
            assert_eq!((h.width, h.height), (7, 5));
            assert_eq!(got, img.to_rgba8().into_raw(), "{:?}", img.color());
        }
        // Refused from the header: nothing decoded.
        let e = decode_rgba(&p, |h| Err(h.format())).unwrap_err();
        assert_eq!(e, "16-bit grey");
        let e = decode_rgba(dir.path(), |_| Ok(())).unwrap_err();
        assert!(e.contains("a folder"), "{e}");
    }

    #[test]
    fn stale_frames_from_a_longer_run_are_counted() {
        let dir = tempfile::tempdir().unwrap();
        for i in [0, 1, 5, 9] {
            fs::write(dir.path().join(frame_name(i)), b"x").unwrap();
        }
        fs::write(dir.path().join("frame_notes.png"), b"x").unwrap();
        assert_eq!(stale_frames(dir.path(), 5), 2);
        assert_eq!(stale_frames(dir.path(), 10), 0);
    }
}
