//! What `splash assemble` holds while it reads a folder whole: the folder's lock where it may
//! write there, or, where it may not, the lock file a render left locked through a read-only
//! open.

use std::fs::{File, OpenOptions, TryLockError};
use std::io;
use std::path::Path;

use super::error::JobError;
use super::lock::{self, Claim, FILE_NAME, FolderLock};
use crate::output::OutputError;

/// What `splash assemble` holds while it reads a folder: its lock, as a whole render holds it;
/// or, in a folder it cannot write (a read-only mount, an archive of another user), where no
/// render can take the lock either, the lock file left there locked through a read-only open
/// (refused while a render holds it), or nothing where there is none.
#[derive(Debug)]
pub enum ReadLock {
    Folder(FolderLock),
    ReadOnly(Option<File>),
}

/// Lock `dir` for reading it whole; see [`ReadLock`].
pub fn acquire(dir: &Path) -> Result<ReadLock, JobError> {
    if !read_only(dir) {
        return lock::acquire(dir, &Claim::Whole).map(ReadLock::Folder);
    }
    let path = dir.join(FILE_NAME);
    let mut options = OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let mut file = match options.open(&path) {
        Ok(f) if f.metadata().is_ok_and(|m| m.is_file()) => f,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(ReadLock::ReadOnly(None)),
        Ok(_) | Err(_) => {
            return Err(JobError::invalid(format!(
                "{} is not splash's lock file (a link, a special file, or unreadable); remove it and run again",
                path.display()
            )));
        }
    };
    // flock takes no account of the open's mode; a file system that emulates it with record
    // locks may want a shared lock from a read-only open.
    let locked = match file.try_lock() {
        Err(TryLockError::Error(_)) => file.try_lock_shared(),
        other => other,
    };
    match locked {
        Ok(()) => Ok(ReadLock::ReadOnly(Some(file))),
        Err(TryLockError::WouldBlock) => Err(lock::held(dir, &mut file)),
        Err(TryLockError::Error(cause)) => Err(OutputError::Folder {
            path: dir.to_path_buf(),
            cause,
        }
        .into()),
    }
}

/// Whether `dir` exists and this process may not write into it.
fn read_only(dir: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        let Ok(c) = std::ffi::CString::new(dir.as_os_str().as_bytes()) else {
            return false;
        };
        // SAFETY: access(2) reads the NUL-terminated path and nothing else.
        dir.is_dir() && unsafe { libc::access(c.as_ptr(), libc::W_OK) } != 0
    }
    #[cfg(not(unix))]
    {
        std::fs::metadata(dir).is_ok_and(|m| m.permissions().readonly())
    }
}
