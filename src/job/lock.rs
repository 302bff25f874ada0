//! One render per output folder, or the parts of one render side by side.
//!
//! `OUT/.splash.lock` is held with a file lock (`File::try_lock`, `flock` on Unix) from the plan
//! until the scene's render has finished. A whole render holds it exclusively: two renders into
//! one folder would interleave their frames and checkpoints, and each would exit 0; the second is
//! refused instead, naming the holder's pid. A part (`--part I/N`) holds it shared, so the parts
//! of an array run at once while a whole render still refuses them and they it; each part also
//! publishes a claim, `OUT/.splash.part.PID.N`, naming its render and frames, and two parts that
//! are of different renders or would write a common frame refuse each other.
//!
//! Every lock belongs to an open file, so the OS drops it when the holder dies, even by SIGKILL:
//! a file left behind is free and the next render takes it (a dead part's claim is removed). A
//! holder that ends normally removes its files while still holding them, so a finished folder
//! holds only the render's outputs.

use std::fs::{self, File, OpenOptions, TryLockError};
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use super::JobError;
use super::paths::file_id;
use crate::output::OutputError;

/// Hidden, so frame globs and `ls` pass over it, and named like no frame, checkpoint or
/// temporary, so no cleaning step removes it and no listing counts it.
pub const FILE_NAME: &str = ".splash.lock";

/// The claims of parts: `.splash.part.PID.N`, published whole (written and locked under a
/// temporary name first), so a claim seen unlocked is one whose holder has died.
pub const PART_PREFIX: &str = ".splash.part.";

/// What a run claims of its folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Claim {
    /// Everything: no other run may write into the folder.
    Whole,
    /// Frames `first..=last` of one render (`render`: the checkpoint fingerprint's hash, so
    /// parts of another scene or other settings are told apart).
    Part {
        render: String,
        part: String,
        first: u64,
        last: u64,
    },
}

/// Opens before giving up when the file keeps being replaced between our open and our lock
/// (each time, another splash finished in between); in practice the second try succeeds.
const TRIES: usize = 8;

/// The lock of one output folder, released (and its file removed) on drop.
#[derive(Debug)]
pub struct FolderLock {
    file: File,
    path: PathBuf,
    /// A part's published claim, held locked and removed on drop.
    claim: Option<(File, PathBuf)>,
}

/// Lock `dir` (created if missing) for this process as `claim` says, or refuse in one line
/// naming the holder. Nothing else is written into `dir` before the lock is held.
pub fn acquire(dir: &Path, claim: &Claim) -> Result<FolderLock, JobError> {
    let path = dir.join(FILE_NAME);
    let failed = |cause| OutputError::Folder {
        path: dir.to_path_buf(),
        cause,
    };
    fs::create_dir_all(dir).map_err(failed)?;
    for _ in 0..TRIES {
        let mut file = open_lock(&path).map_err(failed)?;
        let locked = match claim {
            Claim::Whole => file.try_lock(),
            Claim::Part { .. } => file.try_lock_shared(),
        };
        match locked {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                // A holder that is finishing locks the file alone for a moment to remove it;
                // once it is gone, the next open finds a free one.
                std::thread::sleep(Duration::from_millis(10));
                if still_at(&file, &path) == Some(false) {
                    continue;
                }
                return Err(held(dir, &mut file));
            }
            Err(TryLockError::Error(cause)) => return Err(failed(cause).into()),
        }
        // A holder that finished removed the file after our open: the lock we got is of a file
        // no longer at `path`, which the next splash would not see. Open the new one.
        if still_at(&file, &path) == Some(false) {
            continue;
        }
        let mut lock = FolderLock {
            file,
            path,
            claim: None,
        };
        match claim {
            // A part leaves the pid out: parts share the file, and a whole render that is
            // refused names them from their claims.
            Claim::Whole => write_pid(&lock.file).map_err(failed)?,
            Claim::Part { .. } => {
                let (file, own) = publish(dir, claim).map_err(failed)?;
                lock.claim = Some((file, own.clone()));
                refuse_overlaps(dir, claim, &own)?;
            }
        }
        remember(&lock);
        return Ok(lock);
    }
    Err(failed(io::Error::other(format!(
        "{FILE_NAME} kept being replaced by another process"
    )))
    .into())
}

/// Open (or create) the lock file itself: never through a symbolic link, which would have the pid
/// written into whatever file it names, and never anything but a regular file.
fn open_lock(path: &Path) -> io::Result<File> {
    let mut options = OpenOptions::new();
    options.read(true).write(true).create(true).truncate(false);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // Non-blocking too, so a FIFO planted there cannot hold the open.
        options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let refused = |what: &str| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "{} is {what}, not splash's lock file; remove it and run again",
                path.display()
            ),
        )
    };
    let file = match options.open(path) {
        Ok(f) => f,
        #[cfg(unix)]
        Err(e) if e.raw_os_error() == Some(libc::ELOOP) => {
            return Err(refused("a symbolic link"));
        }
        Err(e) => return Err(e),
    };
    if !file.metadata()?.is_file() {
        return Err(refused("not a regular file"));
    }
    Ok(file)
}

/// Write this part's claim and lock it under a temporary name, then rename it into place: a
/// claim is never seen unlocked while its holder lives.
fn publish(dir: &Path, claim: &Claim) -> io::Result<(File, PathBuf)> {
    // The pid, and a count for the claims of one process (tests claim several parts at once).
    static CLAIMS: AtomicU64 = AtomicU64::new(0);
    let n = CLAIMS.fetch_add(1, Ordering::Relaxed);
    let pid = std::process::id();
    let path = dir.join(format!("{PART_PREFIX}{pid}.{n}"));
    let tmp = dir.join(format!("{PART_PREFIX}{pid}.{n}.tmp"));
    let mut file = File::create(&tmp)?;
    file.lock()?;
    file.write_all(claim_text(claim).as_bytes())?;
    fs::rename(&tmp, &path)?;
    Ok((file, path))
}

fn claim_text(claim: &Claim) -> String {
    match claim {
        Claim::Whole => String::new(),
        Claim::Part {
            render,
            part,
            first,
            last,
        } => format!(
            "{}\n{render}\n{part}\n{first}\n{last}\n",
            std::process::id()
        ),
    }
}

/// A live part's claim as read back: pid, render, part, frames.
struct Seen {
    pid: String,
    render: String,
    part: String,
    first: u64,
    last: u64,
}

/// The claims of the live parts in `dir` but `own`; those of dead parts are removed on the way.
fn live_claims(dir: &Path, own: Option<&Path>) -> Vec<Seen> {
    let Ok(entries) = fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut seen = Vec::new();
    for e in entries.filter_map(|e| e.ok()) {
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.starts_with(PART_PREFIX)
            || name.ends_with(".tmp")
            || Some(e.path().as_path()) == own
        {
            continue;
        }
        let Ok(mut file) = File::open(e.path()) else {
            continue;
        };
        if file.try_lock_shared().is_ok() {
            // Its holder is gone (a published claim is locked while it lives).
            let _ = fs::remove_file(e.path());
            continue;
        }
        let mut text = String::new();
        if file.read_to_string(&mut text).is_err() {
            continue;
        }
        let l: Vec<&str> = text.lines().collect();
        if let [pid, render, part, first, last] = l[..]
            && let (Ok(first), Ok(last)) = (first.parse(), last.parse())
        {
            seen.push(Seen {
                pid: pid.into(),
                render: render.into(),
                part: part.into(),
                first,
                last,
            });
        }
    }
    seen.sort_by_key(|s| s.first);
    seen
}

/// Refuse when another live part is of another render or shares a frame with this one. Two
/// that start at the same moment may both see the other and both refuse: they conflict anyway.
fn refuse_overlaps(dir: &Path, claim: &Claim, own: &Path) -> Result<(), JobError> {
    let Claim::Part {
        render,
        part,
        first,
        last,
    } = claim
    else {
        return Ok(());
    };
    for s in live_claims(dir, Some(own)) {
        if s.render != *render {
            return Err(JobError::invalid(format!(
                "{} is being rendered by another splash (pid {}, part {} of another scene or other settings); wait for it or choose another --out",
                dir.display(),
                s.pid,
                s.part
            )));
        }
        if s.first <= *last && *first <= s.last {
            return Err(JobError::invalid(format!(
                "--part {part} writes frames {first}..={last}, and another splash (pid {}, part {}) is writing frames {}..={} into {}: each part of a render runs once at a time",
                s.pid,
                s.part,
                s.first,
                s.last,
                dir.display()
            )));
        }
    }
    Ok(())
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        held_here().retain(|h| h.path != self.path);
        let claim = self.claim.take();
        release(&self.file, &self.path, claim.as_ref());
    }
}

/// Remove a lock's files while still holding it: the part's claim, then the folder's lock file
/// when no other part holds it (only then does an exclusive lock succeed: flock converts this
/// file's shared lock in place). Removed while held, so no other splash holds it now; and only
/// if still ours (if someone deleted it, another render may have made and locked a new one).
fn release(file: &File, path: &Path, claim: Option<&(File, PathBuf)>) {
    if let Some((claim_file, claim_path)) = claim {
        if still_at(claim_file, claim_path) == Some(true) {
            let _ = fs::remove_file(claim_path);
        }
        if file.try_lock().is_err() {
            return;
        }
    }
    if still_at(file, path) == Some(true) {
        let _ = fs::remove_file(path);
    }
}

/// The locks this process holds, as handles of the same open files: a process that exits at
/// once (a second Ctrl-C, a signal before the frame loop) releases them with [`release_held`],
/// since no `Drop` runs then.
struct Held {
    file: File,
    path: PathBuf,
    claim: Option<(File, PathBuf)>,
}

static HELD: std::sync::Mutex<Vec<Held>> = std::sync::Mutex::new(Vec::new());

fn held_here() -> std::sync::MutexGuard<'static, Vec<Held>> {
    HELD.lock().unwrap_or_else(|e| e.into_inner())
}

fn remember(lock: &FolderLock) {
    let claim = lock
        .claim
        .as_ref()
        .and_then(|(f, p)| Some((f.try_clone().ok()?, p.clone())));
    if let Ok(file) = lock.file.try_clone() {
        held_here().push(Held {
            file,
            path: lock.path.clone(),
            claim,
        });
    }
}

/// Remove the files of every lock this process holds; for a process about to exit without
/// unwinding (the locks themselves go with the process).
pub fn release_held() {
    for h in held_here().drain(..) {
        release(&h.file, &h.path, h.claim.as_ref());
    }
}

/// The refusal, naming the holder: the parts rendering into `dir`, or the whole render's pid
/// as it wrote it into the file.
fn held(dir: &Path, file: &mut File) -> JobError {
    let parts = live_claims(dir, None);
    if !parts.is_empty() {
        let pids: Vec<&str> = parts.iter().map(|s| s.pid.as_str()).collect();
        return JobError::invalid(format!(
            "{} is being rendered in parts by other splash processes (pid {}); wait for them or choose another --out",
            dir.display(),
            pids.join(", ")
        ));
    }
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
        let first = acquire(dir.path(), &Claim::Whole).unwrap();
        let text = fs::read_to_string(dir.path().join(FILE_NAME)).unwrap();
        assert_eq!(text.trim(), std::process::id().to_string());
        // A second open file description conflicts even within one process.
        let e = acquire(dir.path(), &Claim::Whole).unwrap_err().to_string();
        assert!(
            e.contains(&format!("another splash (pid {})", std::process::id()))
                && e.contains("--out"),
            "{e}"
        );
        drop(first);
        assert!(!dir.path().join(FILE_NAME).exists(), "removed on release");
        let again = acquire(dir.path(), &Claim::Whole).unwrap();
        drop(again);
    }

    #[test]
    fn a_lock_that_is_a_symbolic_link_is_refused_and_its_target_left_alone() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        fs::create_dir(&out).unwrap();
        let precious = dir.path().join("precious.txt");
        fs::write(&precious, "keep me").unwrap();
        std::os::unix::fs::symlink(&precious, out.join(FILE_NAME)).unwrap();
        let e = acquire(&out, &Claim::Whole).unwrap_err().to_string();
        assert!(
            e.contains("symbolic link") && e.contains("remove it"),
            "{e}"
        );
        assert_eq!(fs::read_to_string(&precious).unwrap(), "keep me");
        assert!(
            fs::symlink_metadata(out.join(FILE_NAME))
                .unwrap()
                .is_symlink()
        );
    }

    #[test]
    fn a_left_over_file_of_a_dead_holder_is_taken() {
        let dir = tempfile::tempdir().unwrap();
        fs::write(dir.path().join(FILE_NAME), "999999\n").unwrap();
        let lock = acquire(dir.path(), &Claim::Whole).unwrap();
        let text = fs::read_to_string(dir.path().join(FILE_NAME)).unwrap();
        assert_eq!(text.trim(), std::process::id().to_string());
        drop(lock);
    }

    fn part(render: &str, part: &str, first: u64, last: u64) -> Claim {
        Claim::Part {
            render: render.into(),
            part: part.into(),
            first,
            last,
        }
    }

    #[test]
    fn parts_of_one_render_share_the_folder_and_refuse_overlaps_and_strangers() {
        let dir = tempfile::tempdir().unwrap();
        let a = acquire(dir.path(), &part("r1", "0/2", 0, 49)).unwrap();
        let b = acquire(dir.path(), &part("r1", "1/2", 50, 99)).unwrap();
        let e = acquire(dir.path(), &part("r1", "1/2", 50, 99))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("writing frames 50..=99") && e.contains("part 1/2"),
            "{e}"
        );
        let e = acquire(dir.path(), &part("r2", "2/3", 200, 299))
            .unwrap_err()
            .to_string();
        assert!(e.contains("another scene or other settings"), "{e}");
        let e = acquire(dir.path(), &Claim::Whole).unwrap_err().to_string();
        assert!(
            e.contains("in parts") && e.contains(&std::process::id().to_string()),
            "{e}"
        );
        drop(a);
        // The folder's lock stays while a part holds it.
        assert!(dir.path().join(FILE_NAME).exists());
        assert!(acquire(dir.path(), &Claim::Whole).is_err());
        drop(b);
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0, "all removed");
        let whole = acquire(dir.path(), &Claim::Whole).unwrap();
        let e = acquire(dir.path(), &part("r1", "0/2", 0, 49))
            .unwrap_err()
            .to_string();
        assert!(e.contains("by another splash (pid"), "{e}");
        drop(whole);
    }

    #[test]
    fn a_dead_parts_claim_is_removed_and_its_frames_taken() {
        let dir = tempfile::tempdir().unwrap();
        // Published by a part that was killed: in place, unlocked.
        let stale = dir.path().join(format!("{PART_PREFIX}999999.0"));
        fs::write(&stale, "999999\nr1\n0/2\n0\n49\n").unwrap();
        let a = acquire(dir.path(), &part("r1", "0/2", 0, 49)).unwrap();
        assert!(!stale.exists());
        drop(a);
    }
}
