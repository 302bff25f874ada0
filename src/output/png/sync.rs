//! The sync thread behind the encoders: placed frame files made durable in batches, and the
//! first failure kept for the sink to report.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::output::{OutputError, atomic};

/// What the encoders and the sink tell the sync thread.
pub(super) enum ToSync {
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
pub(super) const SYNC_QUEUE: usize = 8;

/// The first failure to sync, for the sink to report at its next frame.
pub(super) type Failed = Arc<Mutex<Option<OutputError>>>;

pub(super) fn take_failure(failed: &Failed) -> Option<OutputError> {
    failed.lock().unwrap_or_else(|e| e.into_inner()).take()
}

/// The sync thread: makes placed files durable in batches of whatever has arrived, until the
/// sink hangs up. The first failure goes into `failed`, for the sink's next frame or barrier.
pub(super) fn sync_files(rx: Receiver<ToSync>, failed: Failed) {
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
