//! A PNG sequence `DIR/frame_00000.png, …`, encoded on a pool of worker threads.
//!
//! The render thread hands frames over a bounded queue, so encoding overlaps with simulating and
//! drawing the next frames while memory stays flat however long the run: when the workers fall
//! behind, the render thread waits. Written frames' buffers come back over a second channel and
//! are reused for readback. Each file is put in place by `atomic`, so a run killed at any moment
//! leaves only complete PNGs. The fsyncs that make them survive a power loss run on a thread of
//! their own, a batch at a time, behind the encoders: a sync waits ~10 ms for the disk whatever
//! the file's size, longer than a frame takes to encode, and would otherwise hold a worker idle
//! for it. `flush` and `finish` wait for them, so a checkpoint, or the end of a run, only ever
//! follows frames that are on disk.

use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender, TryRecvError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use std::io::Write;

use super::{Frame, FrameSink, OutputError, SinkStats, atomic};

/// Most bytes of frames waiting in the encoder queue.
const QUEUE_BYTES: usize = 512 << 20;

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
    File::open(dir.join(frame_name(index)))
        .and_then(|mut f| {
            f.seek(SeekFrom::End(-12))?;
            f.read_exact(&mut tail)
        })
        .is_ok_and(|_| tail == IEND)
}

/// The RGBA pixels of frame file `index` in `dir`, with its size; frames up to `max_edge` a
/// side decode ([`open_image`]).
pub fn read_frame(dir: &Path, index: u64, max_edge: u32) -> Result<(u32, u32, Vec<u8>), String> {
    let path = dir.join(frame_name(index));
    let img = open_image(&path, max_edge)
        .map_err(|e| format!("{}: {e}", path.display()))?
        .to_rgba8();
    Ok((img.width(), img.height(), img.into_raw()))
}

/// An image file decoded with limits that fit what splash renders: up to `max_edge` pixels a
/// side and its 8-bit RGBA buffer (1 GiB at 16384²; the image crate's default, 512 MiB,
/// refused the largest frames a render writes), and no more.
pub fn open_image(path: &Path, max_edge: u32) -> image::ImageResult<image::DynamicImage> {
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(max_edge);
    limits.max_image_height = Some(max_edge);
    limits.max_alloc = Some(u64::from(max_edge).pow(2) * 4 + (1 << 20));
    let mut reader = image::ImageReader::open(path)?.with_guessed_format()?;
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

/// How hard the frame encoder works: `output.png_compression`. Every level writes the same
/// pixels (an opaque frame as RGB, 25 % fewer bytes to compress; one with any alpha below 255
/// as RGBA); only time and size differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    /// Up-filtered rows packed to RGB in one pass, then literals and runs of zeros under a
    /// Huffman code made for the frame (see [`encode_fast`] and [`super::deflate`]).
    #[default]
    Fast,
    /// zlib level 6 with adaptive filters (the png crate's `Balanced`, its own default).
    Default,
    /// zlib level 9 with adaptive filters (the png crate's `High`).
    Best,
}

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
fn write_png_unsynced(path: &Path, frame: &Frame, level: Compression) -> Result<u64, OutputError> {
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

/// Encode `width × height` RGBA pixels (top row first) as one PNG into `out`.
///
/// Measured in one run of `cargo bench --bench png` (thread CPU ms and KB per 1280×720 frame,
/// the mean of frames 60 and 120 of each scene, encoded into memory; the 2-core machine shared
/// with other work, load 7):
///
/// | level | surface-rain | surface-standing | fountain | sph-dam-break |
/// |---|---|---|---|---|
/// | before the levels: image's encoder, fdeflate + Sub, RGBA | 7.93 ms, 806 KB | 6.71, 357 | 2.70, 233 | 2.64, 293 |
/// | png crate `Fastest` (fdeflate + Up), RGBA | 7.15, 896 | 5.43, 275 | 2.49, 237 | 2.63, 309 |
/// | png crate `Fast` (fdeflate + adaptive), RGBA | 10.39, 706 | 8.35, 260 | 5.36, 221 | 4.96, 272 |
/// | **`fast`** (Up, RGB, packed here) | **6.65, 799** | **5.38, 237** | **3.01, 218** | **3.06, 284** |
/// | **`default`** (zlib 6, adaptive, RGB) | **177.7, 509** | **89.5, 124** | **42.7, 181** | **38.7, 182** |
/// | **`best`** (zlib 9, adaptive, RGB) | **471.8, 500** | **267.1, 114** | **131.2, 182** | **82.1, 182** |
///
/// `fast` against before: 0.84× / 0.80× the time on the surface scenes, whose frames are busy
/// (the ones the render's speed depends on), 1.11× / 1.16× (+0.3–0.4 ms: packing and the alpha
/// check) on the mostly dark fountain and SPH frames, whose runs of zeros fdeflate codes almost
/// for free; files 0.66–0.99× the size. Exploring (same benchmark, other runs): RGB through
/// the png crate (converted first) was no faster than RGBA; Paeth and adaptive filters were
/// 1.2–2× the time for 10–15 % smaller files; flate2 level 1 was 4× the time for no smaller
/// files on surface-rain. Since then `fast` does each row in one pass where the CPU has AVX2
/// (`up_rgb_avx2`), and codes the rows itself instead of through fdeflate (`deflate`): 0.57×
/// fdeflate's time on surface-rain (README's PNG section has the figures of both).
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

/// PNG's filter type bytes.
const FILTER_NONE: u8 = 0;
const FILTER_UP: u8 = 2;
/// Largest IDAT chunk written (any size up to 2³¹ − 1 is valid; a 720p frame takes one).
const IDAT_MAX: usize = 1 << 24;

/// The `fast` level: rows Up-filtered and packed to RGB in one pass, coded by
/// [`super::deflate`] (literals and runs of zeros with a code made from a sample of the frame's
/// own rows), and the few chunks written by hand. Its time follows the bytes it is given, so
/// dropping the alpha of an opaque frame takes a quarter of it away; the png crate would want
/// the RGB in a buffer of its own (a second pass over the frame, 1.2 ms at 720p). Up (each byte
/// minus the one above) is plain SIMD subtraction and on the measured frames as small as Sub or
/// smaller, except surface-rain (+13 %).
fn encode_fast(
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
    let deflate = |channels| -> std::io::Result<Coded> {
        let mut histogram = super::deflate::Histogram::default();
        let sample = super::deflate::SAMPLE_STEP;
        if !scanlines(w, rgba, channels, FILTER_UP, sample, &mut |line| {
            histogram.line(line);
            Ok(())
        })? {
            return Ok(Coded::Translucent);
        }
        let mut z = super::deflate::Coder::new(&histogram, raw(channels), stored(channels));
        if !scanlines(w, rgba, channels, FILTER_UP, 1, &mut |line| {
            z.line(line);
            Ok(())
        })? {
            return Ok(Coded::Translucent);
        }
        Ok(z.finish().map_or(Coded::Store, Coded::Zlib))
    };
    // RGB until a row shows an alpha below 255 (splash's frames are opaque: never, so far).
    let (channels, coded) = match deflate(3)? {
        Coded::Translucent => (4, deflate(4)?),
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

/// Hand `emit` every `step`th row (the first, then every `step` on) of the `width`-pixel RGBA
/// image `rgba` as a PNG scanline: the filter byte, then the row filtered (`FILTER_UP` or
/// `FILTER_NONE`) with `channels` bytes a pixel (3 drops alpha, 4 keeps it). Packing to RGB
/// stops at the first such row with an alpha below 255 and returns false.
fn scanlines(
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
fn to_rgb(rgba: &[u8]) -> Vec<u8> {
    let mut rgb = vec![0u8; rgba.len() / 4 * 3];
    pack_rgb(rgba, &mut rgb);
    rgb
}

/// Whether every alpha in the RGBA pixels is 255: the AND of all 8-byte words (vectorised)
/// holds each pixel's alpha in bytes 3 and 7.
fn is_opaque(rgba: &[u8]) -> bool {
    let (words, tail) = rgba.as_chunks::<8>();
    let all = words
        .iter()
        .fold(!0u64, |acc, w| acc & u64::from_le_bytes(*w));
    const ALPHAS: u64 = 0xFF00_0000_FF00_0000;
    all & ALPHAS == ALPHAS && tail.chunks_exact(4).all(|p| p[3] == 255)
}

struct Done {
    encode: Duration,
    bytes: u64,
}

/// What the encoders and the sink tell the sync thread.
enum ToSync {
    /// A frame file now in place, to be made durable.
    Placed(PathBuf),
    /// Answer, with the time spent syncing so far, once every file sent before this has been
    /// synced (or has failed to, which the shared slot says).
    Barrier(Sender<Duration>),
}

/// Frames placed but not yet synced, at most: the workers wait for the disk beyond it, so a
/// stop or an error never waits for more than this many syncs (on storage whose fsync takes
/// 20 ms, an unbounded queue had a thousand frames waiting a second into a run). The files
/// waiting when the sync thread takes them are synced together, with one folder sync.
const SYNC_QUEUE: usize = 8;

/// The first failure to sync, for the sink to report at its next frame.
type Failed = Arc<Mutex<Option<OutputError>>>;

fn take_failure(failed: &Failed) -> Option<OutputError> {
    failed.lock().unwrap_or_else(|e| e.into_inner()).take()
}

/// The sync thread: makes placed files durable in batches of whatever has arrived, until the
/// sink hangs up. The first failure goes into `failed`, for the sink's next frame or barrier.
fn sync_files(rx: Receiver<ToSync>, failed: Failed) {
    struct Syncer {
        batch: Vec<PathBuf>,
        failed: Failed,
        spent: Duration,
    }
    impl Syncer {
        fn sync(&mut self) {
            if self.batch.is_empty() {
                return;
            }
            let t0 = Instant::now();
            if let Err(e) = atomic::sync_placed(&self.batch) {
                let mut failed = self.failed.lock().unwrap_or_else(|e| e.into_inner());
                failed.get_or_insert(e);
            }
            self.spent += t0.elapsed();
            self.batch.clear();
        }
    }
    let mut s = Syncer {
        batch: Vec::new(),
        failed,
        spent: Duration::ZERO,
    };
    while let Ok(msg) = rx.recv() {
        let mut next = Some(msg);
        // Take what else is waiting, so one folder sync covers it.
        while let Some(msg) = next.take() {
            match msg {
                ToSync::Placed(path) => s.batch.push(path),
                ToSync::Barrier(answer) => {
                    s.sync();
                    let _ = answer.send(s.spent);
                }
            }
            if s.batch.len() < SYNC_QUEUE {
                next = rx.try_recv().ok();
            }
        }
        s.sync();
    }
    s.sync();
}

/// Lower the calling thread's priority to nice 10: an encoder thread.
///
/// Each frame waits for the render thread and the driver's rasteriser threads, while an encoder
/// has frames queued ahead of it and can take whatever time they leave. At one priority the
/// kernel shared the cores evenly among all of them and every draw waited on the encoders.
/// Below them the encoders fill the gaps instead (the render thread's own steps, the end of a
/// draw). `splash render surface-rain --frames 150 --stats` at 1280×720 on 2 cores, llvmpipe,
/// alternated in one session: nice 0 69–76 frames/s, nice 10 76–83, nice 19 84–95. (That was
/// while the water's slopes were still a rayon job on every frame, which encoders at the same
/// priority delayed; with the slopes on the render thread nice 10 and 19 came out level.)
///
/// Not nice 19: it outranks the encoders by everything else at the default priority too. With
/// two busy loops at nice 0 in the same session, surface-rain ran at 4.8–5.4 frames/s with the
/// encoders at nice 19 (starved: the render waits at the bounded queue), against 29.5–31.7 at
/// nice 10 and 29.2–36.5 at nice 0. Linux gives each thread its own nice value, and raising it
/// needs no privilege; a refusal (a sandbox) would only mean a slower render, so it is
/// ignored.
fn yield_to_the_renderer() {
    #[cfg(target_os = "linux")]
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        libc::setpriority(libc::PRIO_PROCESS, tid, ENCODER_NICE);
    }
}

/// CPU time the calling thread has used. An encoder's wall time is no measure of its work: at
/// its lower priority it waits for the cores while the frames are drawn. (`benches/png.rs`
/// times the encoders with it too.)
pub fn thread_cpu_time() -> Duration {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // Cannot fail for this clock on Linux; a zero would only under-count the stat.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    Duration::new(t.tv_sec as u64, t.tv_nsec as u32)
}

/// The encoder threads' nice value (see [`yield_to_the_renderer`]).
const ENCODER_NICE: i32 = 10;

pub struct PngSequence {
    queue: Option<SyncSender<Frame>>,
    results: Receiver<Result<Done, OutputError>>,
    buffers: Receiver<Vec<u8>>,
    workers: Vec<JoinHandle<()>>,
    to_sync: Option<SyncSender<ToSync>>,
    sync_failed: Failed,
    syncer: Option<JoinHandle<()>>,
    in_flight: u64,
    stats: SinkStats,
}

impl PngSequence {
    /// Start `workers` encoder threads writing frames of `frame_bytes` each into `dir` (checked
    /// writable first) at the default level, `fast`.
    pub fn new(dir: &Path, workers: usize, frame_bytes: usize) -> Result<PngSequence, OutputError> {
        Self::with_level(dir, workers, frame_bytes, Compression::default())
    }

    /// [`PngSequence::new`] at `level`.
    pub fn with_level(
        dir: &Path,
        workers: usize,
        frame_bytes: usize,
        level: Compression,
    ) -> Result<PngSequence, OutputError> {
        prepare_folder(dir)?;
        let workers = workers.max(1);
        // Two frames per worker in the queue keep every worker busy while the render thread
        // draws; the bound (and a byte budget for huge frames) keeps memory flat however slow
        // the disk.
        let capacity = (QUEUE_BYTES / frame_bytes.max(1)).clamp(1, 2 * workers);
        let (queue, jobs) = mpsc::sync_channel::<Frame>(capacity);
        let jobs = Arc::new(Mutex::new(jobs));
        let (result_tx, results) = mpsc::channel();
        let (buffer_tx, buffers) = mpsc::channel();
        let (to_sync, sync_rx) = mpsc::sync_channel(SYNC_QUEUE);
        let sync_failed = Failed::default();
        let failed = Arc::clone(&sync_failed);
        let syncer = std::thread::Builder::new()
            .name("png-sync".into())
            .spawn(move || sync_files(sync_rx, failed))
            .expect("spawning the PNG sync thread");
        let handles = (0..workers)
            .map(|i| {
                let jobs = Arc::clone(&jobs);
                let to_sync: SyncSender<ToSync> = to_sync.clone();
                let result_tx: Sender<_> = result_tx.clone();
                let buffer_tx: Sender<Vec<u8>> = buffer_tx.clone();
                let dir = dir.to_path_buf();
                std::thread::Builder::new()
                    .name(format!("png-{i}"))
                    .spawn(move || {
                        yield_to_the_renderer();
                        loop {
                            let job = jobs.lock().map(|rx| rx.recv());
                            let Ok(Ok(frame)) = job else { break };
                            let t0 = thread_cpu_time();
                            let path = dir.join(frame_name(frame.index));
                            let r = write_png_unsynced(&path, &frame, level).map(|bytes| Done {
                                encode: thread_cpu_time().saturating_sub(t0),
                                bytes,
                            });
                            // Before the result: a flush that has every result has queued
                            // every file ahead of its barrier.
                            if r.is_ok() {
                                let _ = to_sync.send(ToSync::Placed(path));
                            }
                            let _ = buffer_tx.send(frame.rgba);
                            if result_tx.send(r).is_err() {
                                break;
                            }
                        }
                    })
                    .expect("spawning a PNG worker thread")
            })
            .collect();
        Ok(PngSequence {
            queue: Some(queue),
            results,
            buffers,
            workers: handles,
            to_sync: Some(to_sync),
            sync_failed,
            syncer: Some(syncer),
            in_flight: 0,
            stats: SinkStats {
                workers,
                ..Default::default()
            },
        })
    }

    fn collect(&mut self, r: Result<Done, OutputError>) -> Result<(), OutputError> {
        self.in_flight -= 1;
        let done = r?;
        self.stats.frames += 1;
        self.stats.encode += done.encode;
        self.stats.bytes += done.bytes;
        Ok(())
    }

    fn drain_ready(&mut self) -> Result<(), OutputError> {
        if let Some(e) = take_failure(&self.sync_failed) {
            return Err(e);
        }
        loop {
            match self.results.try_recv() {
                Ok(r) => self.collect(r)?,
                Err(TryRecvError::Empty) => return Ok(()),
                Err(TryRecvError::Disconnected) => {
                    return if self.in_flight == 0 {
                        Ok(())
                    } else {
                        Err(OutputError::PoolGone)
                    };
                }
            }
        }
    }
}

impl FrameSink for PngSequence {
    fn buffer(&mut self) -> Vec<u8> {
        self.buffers.try_recv().unwrap_or_default()
    }

    fn write(&mut self, frame: Frame) -> Result<(), OutputError> {
        // Report a failed frame as soon as it is known, not at the end of a long run.
        self.drain_ready()?;
        let queue = self.queue.as_ref().ok_or(OutputError::PoolGone)?;
        queue.send(frame).map_err(|_| OutputError::PoolGone)?;
        self.in_flight += 1;
        Ok(())
    }

    fn flush(&mut self) -> Result<(), OutputError> {
        while self.in_flight > 0 {
            let r = self.results.recv().map_err(|_| OutputError::PoolGone)?;
            self.collect(r)?;
        }
        self.synced()
    }

    /// The files are what a resumed run replays from: never written twice.
    fn wants_replay(&self, _index: u64) -> bool {
        false
    }

    fn finish(&mut self) -> Result<SinkStats, OutputError> {
        self.queue = None; // workers exit once the queue is drained
        let mut first_error = None;
        while self.in_flight > 0 {
            let r = self.results.recv().map_err(|_| OutputError::PoolGone);
            let r = r.and_then(|r| self.collect(r));
            if let Err(e) = r {
                first_error.get_or_insert(e);
            }
        }
        for h in self.workers.drain(..) {
            let _ = h.join();
        }
        if let Err(e) = self.synced() {
            first_error.get_or_insert(e);
        }
        self.to_sync = None;
        if let Some(h) = self.syncer.take() {
            let _ = h.join();
        }
        first_error.map_or(Ok(self.stats), Err)
    }
}

impl PngSequence {
    /// Wait until every file placed so far is durable, or say the first that could not be.
    fn synced(&mut self) -> Result<(), OutputError> {
        let (answer, answered) = mpsc::channel();
        let to_sync = self.to_sync.as_ref().ok_or(OutputError::PoolGone)?;
        to_sync
            .send(ToSync::Barrier(answer))
            .map_err(|_| OutputError::PoolGone)?;
        self.stats.sync = answered.recv().map_err(|_| OutputError::PoolGone)?;
        take_failure(&self.sync_failed).map_or(Ok(()), Err)
    }
}

impl Drop for PngSequence {
    fn drop(&mut self) {
        self.queue = None;
        for h in self.workers.drain(..) {
            let _ = h.join();
        }
        // Unfinished (an error, a stop): the frames already placed are still synced, as they
        // were when each was synced on its own.
        self.to_sync = None;
        if let Some(h) = self.syncer.take() {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(index: u64) -> Frame {
        let (w, h) = (37, 21);
        let rgba = (0..w * h * 4)
            .map(|i| (i * 7 + index as u32) as u8)
            .collect();
        Frame {
            index,
            time: 0.0,
            width: w,
            height: h,
            rgba,
        }
    }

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

    #[test]
    fn writes_decodable_frames_and_no_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        let mut sink = PngSequence::new(dir.path(), 2, 37 * 21 * 4).unwrap();
        for i in 0..10 {
            sink.write(frame(i)).unwrap();
        }
        let stats = sink.finish().unwrap();
        assert_eq!(stats.frames, 10);
        let names: Vec<String> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names.len(), 10, "{names:?}");
        let img = image::open(dir.path().join("frame_00003.png"))
            .unwrap()
            .to_rgba8();
        assert_eq!(img.as_raw(), &frame(3).rgba);
    }

    /// The nice value of each of this process's threads named `png-N` (an encoder).
    #[cfg(target_os = "linux")]
    fn encoder_nice_values() -> Vec<i32> {
        let mut out = Vec::new();
        for task in fs::read_dir("/proc/self/task").unwrap() {
            let dir = task.unwrap().path();
            let (Ok(comm), Ok(stat)) = (
                fs::read_to_string(dir.join("comm")),
                fs::read_to_string(dir.join("stat")),
            ) else {
                continue; // the thread ended meanwhile
            };
            let name = comm.trim();
            if name
                .strip_prefix("png-")
                .is_some_and(|n| n.parse::<u32>().is_ok())
            {
                // After the name in parentheses: state is field 3, nice field 19.
                let fields: Vec<&str> = stat
                    .rsplit_once(')')
                    .unwrap()
                    .1
                    .split_whitespace()
                    .collect();
                out.push(fields[16].parse().unwrap());
            }
        }
        out
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn encoders_run_below_the_render_thread() {
        let dir = tempfile::tempdir().unwrap();
        let sink = PngSequence::new(dir.path(), 2, 37 * 21 * 4).unwrap();
        // Other tests' encoders may be starting too; ours are at least two of those at 19.
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            let nice = encoder_nice_values();
            if nice.iter().filter(|&&n| n == ENCODER_NICE).count() >= 2 {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "encoder threads' nice values: {nice:?}"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        drop(sink);
    }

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

    #[test]
    fn a_failed_sync_stops_the_next_frame_and_is_said_once() {
        let dir = tempfile::tempdir().unwrap();
        let mut seq = PngSequence::new(dir.path(), 1, 64).unwrap();
        seq.write(frame(0)).unwrap();
        seq.flush().unwrap();
        // What the sync thread leaves when an fsync fails (EIO on a dying disk).
        let eio = std::io::Error::other("Input/output error");
        *seq.sync_failed.lock().unwrap() = Some(OutputError::Write {
            path: dir.path().join(frame_name(0)),
            cause: eio,
        });
        let e = seq.write(frame(1)).unwrap_err();
        assert!(e.to_string().contains("Input/output error"), "{e}");
        seq.write(frame(2)).unwrap();
        seq.finish().unwrap();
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

    #[test]
    fn unwritable_folder_is_refused_up_front() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a-file");
        fs::write(&file, b"x").unwrap();
        let e = PngSequence::new(&file.join("sub"), 1, 16).err().unwrap();
        assert!(matches!(e, OutputError::Folder { .. }), "{e}");
        assert!(e.to_string().contains("--out"), "{e}");
    }

    #[test]
    fn a_failed_write_is_an_error_not_a_partial_file() {
        let dir = tempfile::tempdir().unwrap();
        let mut sink = PngSequence::new(dir.path(), 1, 37 * 21 * 4).unwrap();
        // A folder where the frame should go makes the rename fail.
        fs::create_dir(dir.path().join(frame_name(1))).unwrap();
        sink.write(frame(0)).unwrap();
        sink.write(frame(1)).unwrap();
        let e = sink.finish().unwrap_err();
        assert!(matches!(e, OutputError::Write { .. }), "{e}");
        assert!(dir.path().join(frame_name(0)).is_file());
        assert!(!dir.path().join(format!(".{}.tmp", frame_name(1))).exists());
    }
}
