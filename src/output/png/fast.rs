//! The `fast` level: rows Up-filtered and packed by `rows`, coded by `output::deflate`, and
//! the PNG's few chunks written by hand.

use std::io::Write;

use super::encode::EncodeError;
use super::rows::{FILTER_NONE, FILTER_UP, scanlines};
use crate::output::deflate;

/// Largest IDAT chunk written (any size up to 2³¹ − 1 is valid; a 720p frame takes one).
const IDAT_MAX: usize = 1 << 24;

/// The `fast` level: rows Up-filtered and packed to RGB in one pass, coded by
/// [`deflate`] (literals and runs of zeros with a code made from a sample of the frame's
/// own rows), and the few chunks written by hand. Its time follows the bytes it is given, so
/// dropping the alpha of an opaque frame takes a quarter of it away; the png crate would want
/// the RGB in a buffer of its own (a second pass over the frame, 1.2 ms at 720p). Up (each byte
/// minus the one above) is plain SIMD subtraction and on the measured frames as small as Sub or
/// smaller, except surface-rain (+13 %).
pub(super) fn encode_fast(
    out: &mut dyn Write,
    width: u32,
    height: u32,
    rgba: &[u8],
) -> Result<(), EncodeError> {
    let w = width as usize;
    enum Coded {
        /// A row has an alpha below 255: RGB would lose it.
        Translucent,
        /// The stream would be larger than the rows stored as they are (a frame of noise).
        Store,
        Zlib(Vec<u8>),
    }
    let raw = |channels: usize| (1 + w * channels) * height as usize;
    let stored = |channels| fdeflate::StoredOnlyCompressor::<()>::compressed_size(raw(channels));
    let code = |channels| -> std::io::Result<Coded> {
        let mut histogram = deflate::Histogram::default();
        let sample = deflate::SAMPLE_STEP;
        if !scanlines(w, rgba, channels, FILTER_UP, sample, &mut |line| {
            histogram.line(line);
            Ok(())
        })? {
            return Ok(Coded::Translucent);
        }
        let mut z = deflate::Coder::new(&histogram, raw(channels), stored(channels));
        if !scanlines(w, rgba, channels, FILTER_UP, 1, &mut |line| {
            z.line(line);
            Ok(())
        })? {
            return Ok(Coded::Translucent);
        }
        Ok(z.finish().map_or(Coded::Store, Coded::Zlib))
    };
    // RGB until a row shows an alpha below 255 (splash's frames are opaque: never, so far).
    let (channels, coded) = match code(3)? {
        Coded::Translucent => (4, code(4)?),
        coded => (3, coded),
    };
    let zlib = match coded {
        Coded::Zlib(z) => z,
        Coded::Translucent => unreachable!("RGBA keeps every row"),
        // Noise-like frames come out larger than stored: store them then, as the png crate
        // does.
        Coded::Store => {
            let mut z = fdeflate::StoredOnlyCompressor::new(std::io::Cursor::new(Vec::new()))?;
            scanlines(w, rgba, channels, FILTER_NONE, 1, &mut |line| {
                z.write_data(line)
            })?;
            z.finish()?.into_inner()
        }
    };
    out.write_all(&[0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1A, b'\n'])?;
    let mut ihdr = [0u8; 13];
    ihdr[0..4].copy_from_slice(&width.to_be_bytes());
    ihdr[4..8].copy_from_slice(&height.to_be_bytes());
    // 8 bits a sample; colour type 2 (RGB) or 6 (RGBA); deflate, adaptive filtering, no
    // interlace (the three zeros).
    ihdr[8] = 8;
    ihdr[9] = if channels == 3 { 2 } else { 6 };
    chunk(out, b"IHDR", &ihdr)?;
    for part in zlib.chunks(IDAT_MAX) {
        chunk(out, b"IDAT", part)?;
    }
    chunk(out, b"IEND", &[])?;
    Ok(())
}

/// One PNG chunk: length, type, data, and the CRC-32 of type and data.
fn chunk(out: &mut dyn Write, kind: &[u8; 4], data: &[u8]) -> std::io::Result<()> {
    let mut crc = crc32fast::Hasher::new();
    crc.update(kind);
    crc.update(data);
    out.write_all(&(data.len() as u32).to_be_bytes())?;
    out.write_all(kind)?;
    out.write_all(data)?;
    out.write_all(&crc.finalize().to_be_bytes())
}
