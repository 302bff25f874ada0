//! A PNG sequence `DIR/frame_00000.png, …`, encoded on a pool of worker threads.
//!
//! The render thread hands frames over a bounded queue, so encoding overlaps with simulating and
//! drawing the next frames while memory stays flat however long the run: when the workers fall
//! behind, the render thread waits. Written frames' buffers come back over a second channel and
//! are reused for readback. Each file is put in place by `atomic`, so a run killed at any moment
//! leaves only complete PNGs.

use std::fs::{self, File};
use std::path::Path;
use std::sync::mpsc::{self, Receiver, Sender, SyncSender, TryRecvError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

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

/// The RGBA pixels of frame file `index` in `dir`, with its size.
pub fn read_frame(dir: &Path, index: u64) -> Result<(u32, u32, Vec<u8>), String> {
    let path = dir.join(frame_name(index));
    let img = image::open(&path)
        .map_err(|e| format!("{}: {e}", path.display()))?
        .to_rgba8();
    Ok((img.width(), img.height(), img.into_raw()))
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

/// Encode `frame` as PNG and write it atomically. fdeflate's fast level with the Sub filter:
/// measured on a 720p surface-rain / fountain / surface-drop frame, Sub encodes in 2.99 / 0.88 /
/// 0.39 ms against Paeth's 3.57 / 1.38 / 0.82 ms (adaptive: 4.2 / 1.9 ms) for files 5–11 %
/// larger, and encoding is a fifth of a render's CPU time.
pub fn write_png(dir: &Path, frame: &Frame) -> Result<u64, OutputError> {
    let path = dir.join(frame_name(frame.index));
    atomic::write(&path, |w| {
        PngEncoder::new_with_quality(w, CompressionType::Fast, FilterType::Sub)
            .write_image(
                &frame.rgba,
                frame.width,
                frame.height,
                image::ExtendedColorType::Rgba8,
            )
            .map_err(|e| match e {
                image::ImageError::IoError(cause) => OutputError::Write {
                    path: path.clone(),
                    cause,
                },
                e => OutputError::Encode {
                    path: path.clone(),
                    message: e.to_string(),
                },
            })
    })
}

struct Done {
    encode: Duration,
    bytes: u64,
}

pub struct PngSequence {
    queue: Option<SyncSender<Frame>>,
    results: Receiver<Result<Done, OutputError>>,
    buffers: Receiver<Vec<u8>>,
    workers: Vec<JoinHandle<()>>,
    in_flight: u64,
    stats: SinkStats,
}

impl PngSequence {
    /// Start `workers` encoder threads writing frames of `frame_bytes` each into `dir` (checked
    /// writable first).
    pub fn new(dir: &Path, workers: usize, frame_bytes: usize) -> Result<PngSequence, OutputError> {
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
        let handles = (0..workers)
            .map(|i| {
                let jobs = Arc::clone(&jobs);
                let result_tx: Sender<_> = result_tx.clone();
                let buffer_tx: Sender<Vec<u8>> = buffer_tx.clone();
                let dir = dir.to_path_buf();
                std::thread::Builder::new()
                    .name(format!("png-{i}"))
                    .spawn(move || {
                        loop {
                            let job = jobs.lock().map(|rx| rx.recv());
                            let Ok(Ok(frame)) = job else { break };
                            let t0 = Instant::now();
                            let r = write_png(&dir, &frame).map(|bytes| Done {
                                encode: t0.elapsed(),
                                bytes,
                            });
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
        Ok(())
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
        first_error.map_or(Ok(self.stats), Err)
    }
}

impl Drop for PngSequence {
    fn drop(&mut self) {
        self.queue = None;
        for h in self.workers.drain(..) {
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
