//! One render per output folder: `OUT/.splash.lock`, held with an exclusive file lock
//! (`File::try_lock`, `flock` on Unix) from the plan until the scene's render has finished.
//! Two renders into one folder would interleave their frames and checkpoints, and each would
//! exit 0; the second is refused instead, naming the holder's pid.
//!
//! The lock belongs to the open file, so the OS drops it when the holder dies, even by SIGKILL:
//! a file left behind is free and the next render takes it. A holder that ends normally removes
//! the file while still holding it, so a finished folder holds only the render's outputs.

use std::fs::{self, File, OpenOptions, TryLockError};
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use super::JobError;
use super::paths::file_id;
use crate::output::OutputError;

/// Hidden, so frame globs and `ls` pass over it, and named like no frame, checkpoint or
/// temporary, so no cleaning step removes it and no listing counts it.
pub const FILE_NAME: &str = ".splash.lock";

/// Opens before giving up when the file keeps being replaced between our open and our lock
/// (each time, another splash finished in between); in practice the second try succeeds.
const TRIES: usize = 8;

/// The lock of one output folder, released (and its file removed) on drop.
#[derive(Debug)]
pub struct FolderLock {
    file: File,
    path: PathBuf,
}

/// Lock `dir` (created if missing) for this process, or refuse in one line naming the holder.
/// Nothing else is written into `dir` before the lock is held.
pub fn acquire(dir: &Path) -> Result<FolderLock, JobError> {
    let path = dir.join(FILE_NAME);
    let failed = |cause| OutputError::Folder {
        path: dir.to_path_buf(),
        cause,
    };
    fs::create_dir_all(dir).map_err(failed)?;
    for _ in 0..TRIES {
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(failed)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => return Err(held(dir, &mut file)),
            Err(TryLockError::Error(cause)) => return Err(failed(cause).into()),
        }
        // A holder that finished removed the file after our open: the lock we got is of a file
        // no longer at `path`, which the next splash would not see. Open the new one.
        if still_at(&file, &path) != Some(false) {
            write_pid(&file).map_err(failed)?;
            return Ok(FolderLock { file, path });
        }
    }
    Err(failed(io::Error::other(format!(
        "{FILE_NAME} kept being replaced by another process"
    )))
    .into())
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Removed while still held, so no other splash holds it now; and only if it is still
        // ours (if someone deleted it, another render may have made and locked a new one).
        if still_at(&self.file, &self.path) == Some(true) {
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// The refusal, naming the holder's pid as it wrote it into the file.
fn held(dir: &Path, file: &mut File) -> JobError {
    let pid = holder(file).map_or("pid unknown".into(), |p| format!("pid {p}"));
    JobError::invalid(format!(
        "{} is being rendered by another splash ({pid}); wait for it or choose another --out",
        dir.display()
    ))
}

/// The pid in the lock file. The holder writes it just after taking the lock, so an empty file
/// is read again for a moment before giving up.
fn holder(file: &mut File) -> Option<u32> {
    for _ in 0..20 {
        let mut text = String::new();
        let read = file
            .seek(SeekFrom::Start(0))
            .and_then(|_| file.read_to_string(&mut text));
        if let Some(pid) = read.ok().and_then(|_| text.trim().parse().ok()) {
            return Some(pid);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    None
}

fn write_pid(mut file: &File) -> io::Result<()> {
    file.set_len(0)?;
    file.seek(SeekFrom::Start(0))?;
    writeln!(file, "{}", std::process::id())
}

/// Whether the open `file` is still the one at `path`; `None` where the platform has no file
/// ids to compare. Then the file is trusted at the lock and never removed: a lock file left
/// behind is free anyway.
fn still_at(file: &File, path: &Path) -> Option<bool> {
    let open = file_id(&file.metadata().ok()?)?;
    let named = fs::metadata(path).ok().and_then(|m| file_id(&m));
    Some(named == Some(open))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_is_refused_naming_the_pid_until_the_first_is_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let first = acquire(dir.path()).unwrap();
        let text = fs::read_to_string(dir.path().join(FILE_NAME)).unwrap();
        assert_eq!(text.trim(), std::process::id().to_string());
        // A second open file description conflicts even within one process.
        let e = acquire(dir.path()).unwrap_err().to_string();
        assert!(
            e.contains(&format!("another splash (pid {})", std::process::id()))
                && e.contains("--out"),
            "{e}"
        );
        drop(first);
        assert!(!dir.path().join(FILE_NAME).exists(), "removed on release");
        let again = acquire(dir.path()).unwrap();
        drop(again);
    }

    #[test]
    fn a_left_over_file_of_a_dead_holder_is_taken() {
        let dir = tempfile::tempdir().unwrap();
        fs::write(dir.path().join(FILE_NAME), "999999\n").unwrap();
        let lock = acquire(dir.path()).unwrap();
        let text = fs::read_to_string(dir.path().join(FILE_NAME)).unwrap();
        assert_eq!(text.trim(), std::process::id().to_string());
        drop(lock);
    }
}
