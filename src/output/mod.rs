//! Frame sinks: where read-back frames go (a PNG sequence, an MP4 through ffmpeg, an animated PNG,
//! a contact sheet, several at once through a tee; in tests, memory).

pub mod apng;
pub mod atomic;
pub mod deflate;
pub mod diagnostics;
pub mod png;
pub mod sheet;
pub mod stdout;
pub mod video;

use std::path::PathBuf;
use std::time::Duration;

/// One rendered frame, RGBA8, top row first.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Output frame number (0-based).
    pub index: u64,
    /// Simulated time shown, seconds.
    pub time: f64,
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error(
        "cannot use output folder {path}: {cause}; choose another --out or fix its permissions"
    )]
    Folder {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("cannot write {path}: {cause} (frames written before it are complete)")]
    Write {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("PNG encoding of {path} failed: {message}")]
    Encode { path: PathBuf, message: String },
    #[error("video {path} failed: {message}")]
    Video { path: PathBuf, message: String },
    #[error("the PNG encoder pool stopped unexpectedly")]
    PoolGone,
}

impl OutputError {
    /// The I/O failure underneath, for callers that name the file in their own words
    /// (checkpoints, the bench).
    pub fn into_io(self) -> std::io::Error {
        match self {
            OutputError::Folder { cause, .. } | OutputError::Write { cause, .. } => cause,
            other => std::io::Error::other(other.to_string()),
        }
    }
}

/// What a sink did, for the run summary.
#[derive(Debug, Clone, Copy, Default)]
pub struct SinkStats {
    pub frames: u64,
    /// Encoding time summed over all workers (CPU time, not wall time).
    pub encode: Duration,
    pub bytes: u64,
    pub workers: usize,
    /// Wall time spent making the written files durable (fsync), on a thread of its own
    /// beside the encoders; zero for sinks that sync as they write.
    pub sync: Duration,
}

pub trait FrameSink {
    /// Whether frame `index` will be written; frames nobody wants are neither drawn nor read back.
    fn wants(&self, _index: u64) -> bool {
        true
    }
    /// An empty buffer to read the next frame into (sinks may recycle written frames' buffers).
    fn buffer(&mut self) -> Vec<u8> {
        Vec::new()
    }
    fn write(&mut self, frame: Frame) -> Result<(), OutputError>;
    /// Wait for everything submitted to be written.
    fn finish(&mut self) -> Result<SinkStats, OutputError>;
    /// Wait until every frame handed over so far is on disk (before a checkpoint says so).
    fn flush(&mut self) -> Result<(), OutputError> {
        Ok(())
    }
    /// Whether a resumed run must hand this sink frame `index` again, read from the earlier
    /// run's PNG file: a video or an animation is rebuilt whole, the PNG files are the source.
    fn wants_replay(&self, index: u64) -> bool {
        self.wants(index)
    }
    /// Frame `index` of the earlier run, for a sink that `wants_replay` it.
    fn replay(&mut self, frame: Frame) -> Result<(), OutputError> {
        self.write(frame)
    }
    /// The run stops before its last frame (an interrupt): keep what is playable, drop what
    /// would be wrong.
    fn stopped_early(&mut self) {}
}

/// Hands every frame to each of its sinks (PNG frames and an animation in one run).
pub struct Tee<'a> {
    pub sinks: Vec<Box<dyn FrameSink + 'a>>,
}

impl Tee<'_> {
    /// Copies for all but the last of `to`, which takes the frame.
    fn hand(&mut self, frame: Frame, to: Vec<usize>) -> Result<(), OutputError> {
        if let Some((&last, rest)) = to.split_last() {
            for &k in rest {
                self.sinks[k].write(frame.clone())?;
            }
            self.sinks[last].write(frame)?;
        }
        Ok(())
    }
}

impl FrameSink for Tee<'_> {
    fn wants(&self, index: u64) -> bool {
        self.sinks.iter().any(|s| s.wants(index))
    }
    fn buffer(&mut self) -> Vec<u8> {
        self.sinks
            .first_mut()
            .map(|s| s.buffer())
            .unwrap_or_default()
    }
    fn write(&mut self, frame: Frame) -> Result<(), OutputError> {
        let to = (0..self.sinks.len())
            .filter(|&k| self.sinks[k].wants(frame.index))
            .collect();
        self.hand(frame, to)
    }
    fn replay(&mut self, frame: Frame) -> Result<(), OutputError> {
        let to = (0..self.sinks.len())
            .filter(|&k| self.sinks[k].wants_replay(frame.index))
            .collect();
        self.hand(frame, to)
    }
    fn flush(&mut self) -> Result<(), OutputError> {
        self.sinks.iter_mut().try_for_each(|s| s.flush())
    }
    fn wants_replay(&self, index: u64) -> bool {
        self.sinks.iter().any(|s| s.wants_replay(index))
    }
    fn stopped_early(&mut self) {
        self.sinks.iter_mut().for_each(|s| s.stopped_early());
    }
    fn finish(&mut self) -> Result<SinkStats, OutputError> {
        let mut total = SinkStats::default();
        for s in &mut self.sinks {
            let st = s.finish()?;
            total.frames = total.frames.max(st.frames);
            total.encode += st.encode;
            total.bytes += st.bytes;
            total.workers += st.workers;
            total.sync += st.sync;
        }
        Ok(total)
    }
}

/// Keeps chosen frames in memory (golden tests, `compare` round trips).
#[derive(Debug, Default)]
pub struct MemorySink {
    /// Frame indices to keep; empty keeps all.
    pub keep: Vec<u64>,
    pub frames: Vec<Frame>,
}

impl FrameSink for MemorySink {
    fn wants(&self, index: u64) -> bool {
        self.keep.is_empty() || self.keep.contains(&index)
    }
    fn write(&mut self, frame: Frame) -> Result<(), OutputError> {
        self.frames.push(frame);
        Ok(())
    }
    fn finish(&mut self) -> Result<SinkStats, OutputError> {
        Ok(SinkStats {
            frames: self.frames.len() as u64,
            ..Default::default()
        })
    }
}
