//! `--contact-sheet FILE.png`: evenly spaced frames of a run in one grid image, each labelled
//! with its frame number and simulated time, for a printed report.

use std::path::{Path, PathBuf};

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ImageEncoder, RgbaImage, imageops};
use plotters::prelude::*;

use super::png::Compression;
use super::{Frame, FrameSink, OutputError, SinkStats, atomic};

/// Widest a tile is drawn, px (frames are scaled down to it, never up).
const TILE_MAX: u32 = 480;
const LABEL: u32 = 22;
const GAP: u32 = 6;

pub struct ContactSheet {
    path: PathBuf,
    /// The frame numbers on the sheet, in order.
    chosen: Vec<u64>,
    tiles: Vec<(u64, f64, RgbaImage)>,
    stats: SinkStats,
    level: Compression,
}

/// `n` frames evenly spaced over `written` (first and last included).
pub fn pick(written: &[u64], n: usize) -> Vec<u64> {
    let n = n.min(written.len());
    match n {
        0 => Vec::new(),
        1 => vec![written[0]],
        _ => (0..n)
            .map(|k| written[k * (written.len() - 1) / (n - 1)])
            .collect(),
    }
}

impl ContactSheet {
    /// A sheet of the frames `chosen`, written at the `fast` level.
    pub fn new(path: &Path, chosen: Vec<u64>) -> Result<ContactSheet, OutputError> {
        Self::with_level(path, chosen, Compression::Fast)
    }

    /// [`ContactSheet::new`] at `level`, through image's encoder: `fast` is the fdeflate level
    /// with adaptive filters the sheet always had (its bytes unchanged), the others zlib's.
    pub fn with_level(
        path: &Path,
        chosen: Vec<u64>,
        level: Compression,
    ) -> Result<ContactSheet, OutputError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|cause| OutputError::Write {
                path: dir.to_path_buf(),
                cause,
            })?;
        }
        Ok(ContactSheet {
            path: path.to_path_buf(),
            chosen,
            tiles: Vec::new(),
            stats: SinkStats::default(),
            level,
        })
    }

    fn compose(&self) -> Result<Vec<u8>, String> {
        let (fw, fh) = self.tiles.first().map_or((1, 1), |t| t.2.dimensions());
        let tw = fw.min(TILE_MAX);
        let th = (fh as u64 * tw as u64 / fw as u64).max(1) as u32;
        let n = self.tiles.len() as u32;
        let cols = (n as f64).sqrt().ceil().max(1.0) as u32;
        let rows = n.div_ceil(cols).max(1);
        let (w, h) = (cols * (tw + GAP) + GAP, rows * (th + LABEL + GAP) + GAP);
        let mut sheet = image::RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
        for (k, (_, _, img)) in self.tiles.iter().enumerate() {
            let (c, r) = (k as u32 % cols, k as u32 / cols);
            let tile = imageops::resize(img, tw, th, imageops::FilterType::Triangle);
            let rgb = image::DynamicImage::ImageRgba8(tile).to_rgb8();
            imageops::replace(
                &mut sheet,
                &rgb,
                (GAP + c * (tw + GAP)) as i64,
                (GAP + r * (th + LABEL + GAP) + LABEL) as i64,
            );
        }
        let mut raw = sheet.into_raw();
        {
            crate::font::register();
            let root = BitMapBackend::with_buffer(&mut raw, (w, h)).into_drawing_area();
            let style = ("sans-serif", 15).into_font().color(&BLACK);
            for (k, (index, time, _)) in self.tiles.iter().enumerate() {
                let (c, r) = (k as u32 % cols, k as u32 / cols);
                let (x, y) = (GAP + c * (tw + GAP), GAP + r * (th + LABEL + GAP) + 3);
                root.draw_text(
                    &format!("frame {index}   t = {time:.3} s"),
                    &style,
                    (x as i32, y as i32),
                )
                .map_err(|e| e.to_string())?;
            }
            root.present().map_err(|e| e.to_string())?;
        }
        let img = image::RgbImage::from_raw(w, h, raw).ok_or("sheet buffer size")?;
        let compression = match self.level {
            Compression::Fast => CompressionType::Fast,
            Compression::Default => CompressionType::Default,
            Compression::Best => CompressionType::Best,
        };
        let mut png = Vec::new();
        PngEncoder::new_with_quality(&mut png, compression, FilterType::Adaptive)
            .write_image(img.as_raw(), w, h, image::ExtendedColorType::Rgb8)
            .map_err(|e| e.to_string())?;
        Ok(png)
    }
}

impl FrameSink for ContactSheet {
    /// A sheet of the frames so far would stand in for the whole run: none is written (an
    /// earlier complete sheet stays; `--resume` makes the whole one).
    fn stopped_early(&mut self) {
        self.tiles.clear();
    }

    fn wants(&self, index: u64) -> bool {
        self.chosen.contains(&index)
    }
    fn write(&mut self, frame: Frame) -> Result<(), OutputError> {
        let img = RgbaImage::from_raw(frame.width, frame.height, frame.rgba).ok_or_else(|| {
            OutputError::Encode {
                path: self.path.clone(),
                message: "frame buffer size".into(),
            }
        })?;
        self.tiles.push((frame.index, frame.time, img));
        self.stats.frames += 1;
        Ok(())
    }
    fn finish(&mut self) -> Result<SinkStats, OutputError> {
        if self.tiles.is_empty() {
            return Ok(self.stats);
        }
        let png = self.compose().map_err(|message| OutputError::Encode {
            path: self.path.clone(),
            message,
        })?;
        self.stats.bytes = atomic::write_bytes(&self.path, &png)?;
        Ok(self.stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_are_evenly_spaced_with_both_ends() {
        let written: Vec<u64> = (0..100).collect();
        assert_eq!(pick(&written, 5), [0, 24, 49, 74, 99]);
        assert_eq!(pick(&[0, 3, 6], 9), [0, 3, 6]);
        assert_eq!(pick(&[4, 5], 1), [4]);
        assert!(pick(&[], 4).is_empty());
    }

    #[test]
    fn a_sheet_that_cannot_be_put_in_place_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sheet.png");
        // A folder where the sheet should go makes the rename fail.
        std::fs::create_dir(&path).unwrap();
        let mut sheet = ContactSheet::new(&path, vec![0]).unwrap();
        sheet
            .write(Frame {
                index: 0,
                time: 0.0,
                width: 8,
                height: 6,
                rgba: vec![200; 8 * 6 * 4],
            })
            .unwrap();
        let e = sheet.finish().unwrap_err();
        assert!(matches!(e, OutputError::Write { .. }), "{e}");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["sheet.png"]);
    }
}
