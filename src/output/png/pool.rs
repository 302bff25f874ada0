//! The PNG sequence sink: frames handed to a pool of encoder threads over a bounded queue,
//! their buffers handed back, and the files synced behind them (`sync`).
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

use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender, TryRecvError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use super::encode::write_png_unsynced;
use super::sync::{Failed, SYNC_QUEUE, ToSync, sync_files, take_failure};
use super::{Compression, frame_name, prepare_folder};
use crate::output::{Frame, FrameSink, OutputError, SinkStats};

/// Most bytes of frames waiting in the encoder queue.
const QUEUE_BYTES: usize = 512 << 20;

struct Done {
    encode: Duration,
    bytes: u64,
}

/// One encoder thread's ends of the sink's channels, and what it writes.
struct Encoder {
    jobs: Arc<Mutex<Receiver<Frame>>>,
    to_sync: SyncSender<ToSync>,
    results: Sender<Result<Done, OutputError>>,
    buffers: Sender<Vec<u8>>,
    dir: PathBuf,
    level: Compression,
}

impl Encoder {
    /// Encode and place frames until the queue closes or the sink hangs up.
    fn run(self) {
        yield_to_the_renderer();
        loop {
            let job = self.jobs.lock().map(|rx| rx.recv());
            let Ok(Ok(frame)) = job else { break };
            let t0 = thread_cpu_time();
            let path = self.dir.join(frame_name(frame.index));
            let r = write_png_unsynced(&path, &frame, self.level).map(|bytes| Done {
                encode: thread_cpu_time().saturating_sub(t0),
                bytes,
            });
            // Before the result: a flush that has every result has queued every file ahead of
            // its barrier.
            if r.is_ok() {
                let _ = self.to_sync.send(ToSync::Placed(path));
            }
            let _ = self.buffers.send(frame.rgba);
            if self.results.send(r).is_err() {
                break;
            }
        }
    }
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
                let encoder = Encoder {
                    jobs: Arc::clone(&jobs),
                    to_sync: to_sync.clone(),
                    results: result_tx.clone(),
                    buffers: buffer_tx.clone(),
                    dir: dir.to_path_buf(),
                    level,
                };
                std::thread::Builder::new()
                    .name(format!("png-{i}"))
                    .spawn(move || encoder.run())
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
    use std::fs;
    use std::time::Instant;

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
