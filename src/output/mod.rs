//! Frame sinks: where read-back frames go (a PNG sequence; in tests, memory).

pub mod apng;
pub mod diagnostics;
pub mod png;
pub mod sheet;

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
    #[error("the PNG encoder pool stopped unexpectedly")]
    PoolGone,
}

/// What a sink did, for the run summary.
#[derive(Debug, Clone, Copy, Default)]
pub struct SinkStats {
    pub frames: u64,
    /// Encoding time summed over all workers (CPU time, not wall time).
    pub encode: Duration,
    pub bytes: u64,
    pub workers: usize,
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
