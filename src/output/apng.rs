//! `--apng FILE.png`: every written frame in one animated PNG (pure Rust, the `png` crate), for
//! reports and browsers without ffmpeg. Written under a temporary name (an `atomic::Pending`)
//! and put in place when complete, so an interrupted run never leaves a truncated animation
//! under the final name.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::atomic::Pending;
use super::png::Compression;
use super::{Frame, FrameSink, OutputError, SinkStats};

pub struct Apng {
    path: PathBuf,
    // Declared before `tmp`, so the file is closed before its temporary name is removed.
    writer: Option<png::Writer<BufWriter<File>>>,
    /// `None` once the animation is in place or discarded.
    tmp: Option<Pending>,
    frames: u32,
    written: u32,
    stats: SinkStats,
}

impl Apng {
    /// An animation of exactly `frames` frames of `width × height` at `fps`, compressed at
    /// `level` (RGBA whatever the frames: the header, written first, fixes the colour type).
    pub fn create(
        path: &Path,
        width: u32,
        height: u32,
        frames: u32,
        fps: f64,
        level: Compression,
    ) -> Result<Apng, OutputError> {
        let tmp = Pending::create(path)?;
        let encode = |e: png::EncodingError| OutputError::Encode {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let mut enc = png::Encoder::new(tmp.writer()?, width, height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(match level {
            // fdeflate with adaptive filters, as before the levels.
            Compression::Fast => png::Compression::Fast,
            Compression::Default => png::Compression::Balanced,
            Compression::Best => png::Compression::High,
        });
        enc.set_animated(frames.max(1), 0).map_err(encode)?;
        // The delay is a fraction of a second: frames/s as a ratio of small integers.
        let (num, den) = delay(fps);
        enc.set_frame_delay(num, den).map_err(encode)?;
        let writer = enc.write_header().map_err(encode)?;
        Ok(Apng {
            path: path.to_path_buf(),
            writer: Some(writer),
            tmp: Some(tmp),
            frames,
            written: 0,
            stats: SinkStats {
                workers: 1,
                ..Default::default()
            },
        })
    }

    fn encode_err(&self, e: png::EncodingError) -> OutputError {
        OutputError::Encode {
            path: self.path.clone(),
            message: e.to_string(),
        }
    }
}

/// 1/fps as numerator/denominator of u16, e.g. 50 fps → 1/50, 29.97 → 100/2997.
fn delay(fps: f64) -> (u16, u16) {
    if fps.fract() == 0.0 && fps >= 1.0 && fps <= u16::MAX as f64 {
        return (1, fps as u16);
    }
    let den = (fps * 100.0).round().clamp(1.0, u16::MAX as f64) as u16;
    (100, den)
}

impl FrameSink for Apng {
    fn write(&mut self, frame: Frame) -> Result<(), OutputError> {
        let t0 = Instant::now();
        let w = self.writer.as_mut().ok_or(OutputError::PoolGone)?;
        w.write_image_data(&frame.rgba)
            .map_err(|e| OutputError::Encode {
                path: self.path.clone(),
                message: e.to_string(),
            })?;
        self.written += 1;
        self.stats.frames += 1;
        self.stats.encode += t0.elapsed();
        Ok(())
    }

    /// An APNG announces its frame count up front, so a short one would be invalid: dropped
    /// (a `--resume` rebuilds it whole).
    fn stopped_early(&mut self) {
        self.writer = None;
        self.tmp = None;
    }

    fn finish(&mut self) -> Result<SinkStats, OutputError> {
        if let Some(w) = self.writer.take() {
            if self.written != self.frames {
                drop(w);
                self.tmp = None;
                return Err(OutputError::Encode {
                    path: self.path.clone(),
                    message: format!(
                        "{} of the {} frames announced were written; the animation was discarded",
                        self.written, self.frames
                    ),
                });
            }
            w.finish().map_err(|e| self.encode_err(e))?;
            if let Some(tmp) = self.tmp.take() {
                self.stats.bytes = tmp.commit()?;
            }
        }
        Ok(self.stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_delays_are_exact_for_whole_rates() {
        assert_eq!(delay(50.0), (1, 50));
        assert_eq!(delay(29.97), (100, 2997));
    }

    #[test]
    fn an_animation_round_trips_and_a_short_one_is_discarded() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.png");
        let mut a = Apng::create(&path, 4, 2, 3, 25.0, Compression::Fast).unwrap();
        for i in 0..3u8 {
            a.write(Frame {
                index: i as u64,
                time: 0.0,
                width: 4,
                height: 2,
                rgba: vec![i * 40; 32],
            })
            .unwrap();
        }
        a.finish().unwrap();
        let decoder = png::Decoder::new(std::io::BufReader::new(File::open(&path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let info = reader.info();
        assert_eq!(info.animation_control.map(|c| c.num_frames), Some(3));
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        for i in 0..3u8 {
            reader.next_frame(&mut buf).unwrap();
            assert!(buf[..32].iter().all(|&b| b == i * 40), "frame {i}");
        }

        let short = dir.path().join("b.png");
        let mut b = Apng::create(&short, 4, 2, 3, 25.0, Compression::Fast).unwrap();
        b.write(Frame {
            index: 0,
            time: 0.0,
            width: 4,
            height: 2,
            rgba: vec![0; 32],
        })
        .unwrap();
        assert!(b.finish().is_err());
        assert!(!short.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
