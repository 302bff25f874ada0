//! One render per output folder, or the parts of one render side by side.
//!
//! `OUT/.splash.lock` is held with a file lock (`File::try_lock`, `flock` on Unix) from the plan
//! until the scene's render has finished. A whole render holds it exclusively: two renders into
//! one folder would interleave their frames and checkpoints, and each would exit 0; the second is
//! refused instead, naming the holder's pid (the file holds it). A part (`--part I/N`) holds it
//! shared and adds its pid on a line of its own (so the file lists the parts that took it, a
//! finished one until the last leaves), so the parts
//! of an array run at once while a whole render still refuses them and they it; each part also
//! publishes a claim, `OUT/.splash.part.PID.N`, naming its render and frames, and two parts that
//! are of different renders or would write a common frame refuse each other.
//!
//! Every lock belongs to an open file, so the OS drops it when the holder dies, even by SIGKILL:
//! a file left behind is free and the next render takes it (a dead part's claim is removed). A
//! holder that ends normally removes its files while still holding them, so a finished folder
//! holds only the render's outputs.

use std::fs::{self, File, Metadata, OpenOptions, TryLockError};
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use super::error::JobError;
use super::files;
use crate::output::OutputError;

/// The lock file, named in the list of a run's files ([`files::LOCK`]).
pub const FILE_NAME: &str = files::LOCK;

/// The claims of parts: `.splash.part.PID.N` ([`files::PART_PREFIX`]), published whole
/// (written and locked under a temporary name first), so a claim seen unlocked is one whose
/// holder has died.
pub const PART_PREFIX: &str = files::PART_PREFIX;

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
    // Held from before the lock file is opened until the lock is on the list: a signal that
    // exits at once meanwhile waits for it, then removes what this made ([`release_held`]).
    let mut registry = held_here();
    for _ in 0..TRIES {
        let mut file = open_lock(&path).map_err(failed)?;
        // A part that finds the file free takes it alone for a moment, to replace what a dead
        // holder left with its own pid, then shares it; the next parts add theirs.
        let mut alone = false;
        let locked = match claim {
            Claim::Whole => file.try_lock(),
            Claim::Part { .. } => match file.try_lock() {
                Ok(()) => {
                    alone = true;
                    Ok(())
                }
                Err(TryLockError::WouldBlock) => file.try_lock_shared(),
                Err(e) => Err(e),
            },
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
        match claim {
            Claim::Whole => write_pid(&file).map_err(failed)?,
            Claim::Part { .. } if alone => {
                write_pid(&file).map_err(failed)?;
                // flock converts in place; should another take the file in between, start over.
                if file.try_lock_shared().is_err() {
                    continue;
                }
            }
            Claim::Part { .. } => add_pid(&file, &path).map_err(failed)?,
        }
        let published = match claim {
            Claim::Whole => None,
            Claim::Part { .. } => match publish(dir, claim) {
                Ok(p) => Some(p),
                Err(e) => {
                    release(&file, &path, None);
                    return Err(failed(e).into());
                }
            },
        };
        let lock = FolderLock {
            file,
            path,
            claim: published,
        };
        // Known to the signal handler before the check reads the other claims, so a signal
        // meanwhile removes the lock and the claim too. The list is let go before the lock can
        // be dropped (a refusal below): its drop takes the list itself.
        remember(&mut registry, &lock);
        drop(registry);
        if let Some((_, own)) = &lock.claim {
            refuse_overlaps(dir, claim, own)?;
        }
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
    let written = File::create(&tmp).and_then(|mut file| {
        file.lock()?;
        file.write_all(claim_text(claim).as_bytes())?;
        fs::rename(&tmp, &path)?;
        Ok(file)
    });
    match written {
        Ok(file) => Ok((file, path)),
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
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

/// Open a claim without blocking (a FIFO named like one cannot hold a part) and never through a
/// symbolic link: `None` if it is gone, refused if it is not a regular file.
fn open_claim(path: &Path) -> Result<Option<File>, JobError> {
    let mut options = OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let foreign = || {
        JobError::invalid(format!(
            "{} is named like a part's claim but is not a regular file: remove it and run again",
            path.display()
        ))
    };
    let file = match options.open(path) {
        Ok(f) => f,
        #[cfg(unix)]
        Err(e) if e.raw_os_error() == Some(libc::ELOOP) => return Err(foreign()),
        Err(_) => return Ok(None),
    };
    match file.metadata() {
        Ok(m) if m.is_file() => Ok(Some(file)),
        Ok(_) => Err(foreign()),
        Err(_) => Ok(None),
    }
}

/// The claims of the live parts in `dir` but `own`; those of dead parts are removed on the way.
/// A file named like a claim that is not one (a FIFO, a link, a folder) is refused.
fn live_claims(dir: &Path, own: Option<&Path>) -> Result<Vec<Seen>, JobError> {
    let Ok(entries) = fs::read_dir(dir) else {
        return Ok(Vec::new());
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
        let mut file = match open_claim(&e.path()) {
            Ok(Some(f)) => f,
            Ok(None) => continue,
            Err(e) => return Err(e),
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
    Ok(seen)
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
    for s in live_claims(dir, Some(own))? {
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

fn remember(registry: &mut Vec<Held>, lock: &FolderLock) {
    let claim = lock
        .claim
        .as_ref()
        .and_then(|(f, p)| Some((f.try_clone().ok()?, p.clone())));
    if let Ok(file) = lock.file.try_clone() {
        registry.push(Held {
            file,
            path: lock.path.clone(),
            claim,
        });
    }
}

/// Remove the files of every lock this process holds; for a process about to exit without
/// unwinding (the locks themselves go with the process). The list stays taken until the
/// process exits, so no lock is taken after: an `acquire` under way finishes first, and one
/// that starts later waits for the exit.
pub fn release_held() {
    let mut registry = held_here();
    for h in registry.drain(..) {
        release(&h.file, &h.path, h.claim.as_ref());
    }
    std::mem::forget(registry);
}

/// The refusal, naming the holder: the parts rendering into `dir`, or the whole render's pid
/// as it wrote it into the file.
pub(super) fn held(dir: &Path, file: &mut File) -> JobError {
    let parts = match live_claims(dir, None) {
        Ok(parts) => parts,
        Err(e) => return e,
    };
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
        let first = text.lines().next().unwrap_or("").trim().to_string();
        if let Some(pid) = read.ok().and_then(|_| first.parse().ok()) {
            return Some(pid);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    None
}

/// Add this part's pid to the lock file the other parts share, on a line of its own: written
/// through a handle that appends, so parts adding theirs at once do not overwrite each other.
fn add_pid(file: &File, path: &Path) -> io::Result<()> {
    let mut options = OpenOptions::new();
    options.append(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let mut append = options.open(path)?;
    // Only into the file we hold (not one that replaced it since).
    if file_id(&append.metadata()?) != file_id(&file.metadata()?) {
        return Ok(());
    }
    append.write_all(format!("{}\n", std::process::id()).as_bytes())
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

/// Device and inode, where the platform has them: what tells whether an open file is still the
/// one at a path (and, for `paths`, whether two paths are one file).
pub(crate) fn file_id(m: &Metadata) -> Option<(u64, u64)> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Some((m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = m;
        None
    }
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
    fn parts_write_their_pids_and_a_claim_that_is_a_fifo_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        fs::write(dir.path().join(FILE_NAME), "999999\n").unwrap();
        let a = acquire(dir.path(), &part("r1", "0/2", 0, 49)).unwrap();
        let b = acquire(dir.path(), &part("r1", "1/2", 50, 99)).unwrap();
        let pid = std::process::id().to_string();
        let text = fs::read_to_string(dir.path().join(FILE_NAME)).unwrap();
        assert_eq!(
            text,
            format!("{pid}\n{pid}\n"),
            "the dead holder's pid replaced"
        );
        drop((a, b));
        let fifo = dir.path().join(format!("{PART_PREFIX}4242.0"));
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: mkfifo(3) on a path the test owns.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = acquire(dir.path(), &part("r1", "0/2", 0, 49))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(".splash.part.4242.0") && e.contains("not a regular file"),
            "{e}"
        );
        // The refused part removed its lock and claim; the FIFO is left.
        let left: Vec<_> = fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "{left:?}");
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
