//! The one way splash puts a file in place: write a temporary sibling `.NAME.tmp`, fsync it,
//! rename it onto `NAME`, fsync the folder. (Frames, written many a second, take the fsyncs
//! later and together: [`write_unsynced`], then [`sync_placed`] before anything says they are
//! there.)
//!
//! A rename within a folder is atomic, so the final name only ever holds a complete file, the
//! old one or the new one, even after `kill -9`; the two fsyncs make the same true after a power
//! loss (without the folder's, the rename itself may be lost). The temporary is removed on every
//! error and whenever a [`Pending`] is dropped uncommitted (an early return, a panic). Only a
//! hard kill leaves one, under a hidden name that `remove_temporaries` recognises.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use super::OutputError;

/// The temporaries this process has open: a process that must exit at once (a signal during
/// set-up, a second Ctrl-C) removes them with [`remove_live`], since no `Drop` runs then.
static LIVE: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Remove every temporary this process has open; for a process about to exit without unwinding.
/// A writer still writing one fails, which no longer matters.
/// The list stays taken until the process exits, so no temporary is made after: one being
/// made finishes first (it is made under the list), and a later one waits for the exit.
pub fn remove_live() {
    let mut live = live();
    for tmp in live.drain(..) {
        let _ = fs::remove_file(tmp);
    }
    std::mem::forget(live);
}

/// Write buffer, as the PNG workers had before: a 720p frame goes out in a few writes.
const BUFFER: usize = 1 << 20;

/// Write the file `path` from `body`, atomically; returns its size in bytes. Creates the folder
/// if missing.
pub fn write(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> Result<(), OutputError>,
) -> Result<u64, OutputError> {
    write_with(path, body, Durable::Now)
}

/// [`write()`] without its two fsyncs: the file is in place and whole for every reader and after
/// any kill of this process (the rename is still atomic), but it survives a power loss only
/// once [`sync_placed`] has run for it. For the frames: a disk answers an fsync in ~10 ms
/// however small the file, so syncing each in turn holds an encoder idle for longer than it
/// takes to encode the frame. Whoever writes this way syncs before saying the files are there.
pub fn write_unsynced(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> Result<(), OutputError>,
) -> Result<u64, OutputError> {
    write_with(path, body, Durable::Later)
}

/// Make files put in place by [`write_unsynced`] durable: each file's data, then each of their
/// folders (for the renames). Files removed since are skipped: nothing of them is left to keep.
pub fn sync_placed(paths: &[PathBuf]) -> Result<(), OutputError> {
    let mut folders: Vec<&Path> = Vec::new();
    for path in paths {
        match File::open(path) {
            Ok(f) => f.sync_all().map_err(|e| write_error(path, e))?,
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(e) => return Err(write_error(path, e)),
        }
        let dir = folder_of(path);
        if !folders.contains(&dir) {
            folders.push(dir);
        }
    }
    for dir in folders {
        sync_folder(dir).map_err(|e| write_error(dir, e))?;
    }
    Ok(())
}

/// When a placed file is made durable.
#[derive(Clone, Copy, PartialEq)]
enum Durable {
    Now,
    Later,
}

fn write_with(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> Result<(), OutputError>,
    sync: Durable,
) -> Result<u64, OutputError> {
    let pending = Pending::create(path)?;
    let mut w = pending.writer()?;
    body(&mut w)?;
    let file = w
        .into_inner()
        .map_err(|e| write_error(path, e.into_error()))?;
    pending.place(file, sync)
}

/// [`write_bytes`] for a file several processes may put in place at once with the same bytes
/// (the parts of one render write its `render.json`): each through its own temporary,
/// `.NAME.PID.tmp`, so one never renames another's half-written file.
pub fn write_bytes_shared(path: &Path, bytes: &[u8]) -> Result<u64, OutputError> {
    let name = file_name(path)?;
    let pending = Pending::named(path, &format!(".{name}.{}.tmp", std::process::id()))?;
    let mut w = pending.writer()?;
    w.write_all(bytes).map_err(|e| write_error(path, e))?;
    let file = w
        .into_inner()
        .map_err(|e| write_error(path, e.into_error()))?;
    pending.place(file, Durable::Now)
}

/// [`write()`] of bytes already in memory.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<u64, OutputError> {
    write(path, |w| {
        w.write_all(bytes).map_err(|e| write_error(path, e))
    })
}

/// How a probe's name starts, after its dot.
const PROBE: &str = "splash-probe-";

/// Remove what a [`probe_folder`] killed mid-way left in `dir`: the probe, or the temporary it
/// was being written through. Only while `dir` is locked: another process's probe is live.
pub fn remove_probes(dir: &Path) {
    remove_temporaries(dir, PROBE);
    remove_temporaries(dir, &format!(".{PROBE}"));
}

/// Check that `dir` exists or can be created, and that a file can be put in place in it the way
/// every output file is, so an unusable `--out` fails before any simulation work.
pub fn probe_folder(dir: &Path) -> Result<(), OutputError> {
    let folder = |cause| OutputError::Folder {
        path: dir.to_path_buf(),
        cause,
    };
    fs::create_dir_all(dir).map_err(folder)?;
    // Hidden and ending in `.tmp`, like any temporary, should a kill land between its rename
    // and its removal.
    let probe = dir.join(format!(".{PROBE}{}.tmp", std::process::id()));
    // Live from before it is written until it is gone: a signal that exits at once between its
    // rename and its removal removes it too.
    live().push(probe.clone());
    let done = |r: Result<(), OutputError>| {
        live().retain(|p| *p != probe);
        r
    };
    if let Err(e) = write_bytes(&probe, b"ok") {
        // Renamed but the folder not synced: the probe is in place and must still go.
        let _ = fs::remove_file(&probe);
        return done(Err(folder(e.into_io())));
    }
    let removed = fs::remove_file(&probe).map_err(folder);
    done(removed)
}

/// Remove the temporaries `.PREFIX….tmp` that a killed run left in `dir`: they were never
/// renamed into place, so they are never part of the output.
pub fn remove_temporaries(dir: &Path, prefix: &str) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.filter_map(|e| e.ok()) {
        if e.file_name()
            .to_str()
            .is_some_and(|n| is_temporary(n, prefix))
        {
            let _ = fs::remove_file(e.path());
        }
    }
}

/// Whether `name` is a temporary of a file whose name starts with `prefix`.
fn is_temporary(name: &str, prefix: &str) -> bool {
    name.strip_prefix('.')
        .is_some_and(|n| n.starts_with(prefix) && n.ends_with(".tmp"))
}

/// A file being made under its temporary name: written over time (an animation), or by another
/// program (ffmpeg, through [`Pending::path`]). [`Pending::commit`] puts it in place; dropping it
/// uncommitted removes it.
#[derive(Debug)]
pub struct Pending {
    target: PathBuf,
    tmp: PathBuf,
    placed: bool,
}

impl Pending {
    /// Create the empty temporary `.NAME.tmp` beside `target` (and the folder if missing): a
    /// folder that refuses it fails now, not when the file is complete.
    pub fn create(target: &Path) -> Result<Pending, OutputError> {
        let name = file_name(target)?;
        Pending::named(target, &format!(".{name}.tmp"))
    }

    /// As [`Pending::create`], with this process's id in the name, `.NAME.PID.tmp`, after
    /// removing other processes' temporaries of `target`. For a file another program writes: one
    /// orphaned by a killed run may still be writing, and now writes into an unlinked file
    /// instead of this run's.
    pub fn create_per_process(target: &Path) -> Result<Pending, OutputError> {
        let name = file_name(target)?;
        remove_temporaries(folder_of(target), &format!("{name}."));
        Pending::named(target, &format!(".{name}.{}.tmp", std::process::id()))
    }

    fn named(target: &Path, tmp_name: &str) -> Result<Pending, OutputError> {
        refuse_special(target)?;
        let dir = folder_of(target);
        fs::create_dir_all(dir).map_err(|e| write_error(dir, e))?;
        let tmp = dir.join(tmp_name);
        // On the list before it exists, and made under the list: a signal that exits at once
        // ([`remove_live`]) never misses it.
        let mut live = live();
        live.push(tmp.clone());
        if let Err(e) = File::create(&tmp) {
            live.pop();
            return Err(write_error(target, e));
        }
        drop(live);
        Ok(Pending {
            target: target.to_path_buf(),
            tmp,
            placed: false,
        })
    }

    /// The temporary's path, for a program that writes the file itself.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// A buffered writer into the temporary, from its start.
    pub fn writer(&self) -> Result<BufWriter<File>, OutputError> {
        let file = OpenOptions::new()
            .write(true)
            .open(&self.tmp)
            .map_err(|e| write_error(&self.target, e))?;
        Ok(BufWriter::with_capacity(BUFFER, file))
    }

    /// Put the finished temporary in place; returns the file's size in bytes. Whatever wrote it
    /// must have flushed and closed its writer.
    pub fn commit(self) -> Result<u64, OutputError> {
        // Opened by name: another program may have replaced the file we created.
        let file = File::open(&self.tmp).map_err(|e| write_error(&self.target, e))?;
        self.place(file, Durable::Now)
    }

    fn place(mut self, file: File, sync: Durable) -> Result<u64, OutputError> {
        let err = |e| write_error(&self.target, e);
        if sync == Durable::Now {
            file.sync_all().map_err(err)?;
        }
        let bytes = file.metadata().map_err(err)?.len();
        drop(file);
        fs::rename(&self.tmp, &self.target).map_err(err)?;
        self.placed = true;
        if sync == Durable::Now {
            let dir = folder_of(&self.target);
            sync_folder(dir).map_err(|e| write_error(dir, e))?;
        }
        Ok(bytes)
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        if !self.placed {
            let _ = fs::remove_file(&self.tmp);
        }
        let mut live = live();
        if let Some(i) = live.iter().position(|t| *t == self.tmp) {
            live.swap_remove(i);
        }
    }
}

/// Make a rename in `dir` durable. Some file systems cannot sync a folder and say so (EINVAL,
/// ENOTSUP); there the rename is as durable as they make it, and that is not an error.
#[cfg(unix)]
fn sync_folder(dir: &Path) -> io::Result<()> {
    match File::open(dir).and_then(|d| d.sync_all()) {
        Err(e)
            if matches!(
                e.kind(),
                io::ErrorKind::InvalidInput | io::ErrorKind::Unsupported
            ) =>
        {
            Ok(())
        }
        r => r,
    }
}

/// Elsewhere a folder cannot be opened as a file to sync it.
#[cfg(not(unix))]
fn sync_folder(_dir: &Path) -> io::Result<()> {
    Ok(())
}

/// What kind of file `meta` is, in words, when it is neither a regular file nor a symbolic link:
/// a rename onto a device, a FIFO, a socket or a folder would replace it (`/dev/null` becomes a
/// file) or fail after the work is done.
pub fn special_kind(meta: &fs::Metadata) -> Option<&'static str> {
    let t = meta.file_type();
    if t.is_file() || t.is_symlink() {
        return None;
    }
    if t.is_dir() {
        return Some("a folder");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() || t.is_block_device() {
            return Some("a device");
        }
        if t.is_fifo() {
            return Some("a FIFO");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

/// Refuse to put a file in place over something that is not a file (see [`special_kind`]).
fn refuse_special(target: &Path) -> Result<(), OutputError> {
    match fs::symlink_metadata(target)
        .ok()
        .as_ref()
        .and_then(special_kind)
    {
        None => Ok(()),
        Some(kind) => Err(write_error(
            target,
            io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "it is {kind}, not a regular file; splash writes whole files and renames them into place, so name a file"
                ),
            ),
        )),
    }
}

/// The folder `target` goes in (`.` for a bare name).
fn folder_of(target: &Path) -> &Path {
    target
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

fn file_name(target: &Path) -> Result<String, OutputError> {
    target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| {
            let cause = io::Error::new(io::ErrorKind::InvalidInput, "the path names no file");
            write_error(target, cause)
        })
}

fn write_error(path: &Path, cause: io::Error) -> OutputError {
    OutputError::Write {
        path: path.to_path_buf(),
        cause,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_open_temporary_is_listed_for_an_exit_at_once_until_dropped() {
        // `remove_live` itself is not called here: it would remove the temporaries of the tests
        // running beside this one. tests/integration/stop.rs stops a process
        // during set-up instead.
        let dir = tempfile::tempdir().unwrap();
        let pending = Pending::create(&dir.path().join("anim.png")).unwrap();
        let tmp = pending.path().to_path_buf();
        assert!(live().contains(&tmp));
        drop(pending);
        assert!(!live().contains(&tmp) && !tmp.exists());
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_fifo_or_a_folder_is_not_replaced_by_a_file() {
        use std::os::unix::fs::FileTypeExt;
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
        let e = write_bytes(&fifo, b"x").unwrap_err().to_string();
        assert!(e.contains("a FIFO, not a regular file"), "{e}");
        assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
        let sub = dir.path().join("sub");
        fs::create_dir(&sub).unwrap();
        let e = write_bytes(&sub, b"x").unwrap_err().to_string();
        assert!(e.contains("a folder"), "{e}");
        assert_eq!(names(dir.path()), ["fifo", "sub"]);
    }

    #[test]
    fn a_write_lands_whole_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/a.bin");
        let bytes: Vec<u8> = (0..3 << 20).map(|i| (i % 251) as u8).collect();
        assert_eq!(write_bytes(&path, &bytes).unwrap(), bytes.len() as u64);
        assert_eq!(fs::read(&path).unwrap(), bytes);
        assert_eq!(names(&dir.path().join("sub")), ["a.bin"]);
    }

    fn put_unsynced(path: &Path, bytes: &[u8]) -> u64 {
        write_unsynced(path, |w| {
            w.write_all(bytes).map_err(|e| write_error(path, e))
        })
        .unwrap()
    }

    #[test]
    fn an_unsynced_write_is_in_place_whole_and_syncs_later() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.png"), dir.path().join("sub/b.png"));
        assert_eq!(put_unsynced(&a, b"aa"), 2);
        assert_eq!(put_unsynced(&b, b"bbb"), 3);
        assert_eq!(fs::read(&a).unwrap(), b"aa");
        assert_eq!(names(dir.path()), ["a.png", "sub"]);
        // A file removed before its sync (a stale frame cleared) is no failure.
        let gone = dir.path().join("gone.png");
        sync_placed(&[a, b, gone]).unwrap();
        // A folder that is no longer there is.
        let lost = dir.path().join("lost/c.png");
        put_unsynced(&lost, b"c");
        fs::remove_dir_all(dir.path().join("lost")).unwrap();
        assert!(sync_placed(&[lost]).is_err());
    }

    #[test]
    fn an_error_in_the_body_changes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        fs::write(&path, b"old").unwrap();
        let e = write(&path, |w| {
            w.write_all(b"half of the new")
                .map_err(|e| write_error(&path, e))?;
            Err(write_error(&path, io::Error::other("disk full")))
        })
        .unwrap_err();
        assert!(e.to_string().contains("disk full"), "{e}");
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(names(dir.path()), ["a.txt"]);
    }

    #[test]
    fn a_panic_in_the_body_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        let r = std::panic::catch_unwind(|| write(&path, |_| panic!("in the body")));
        assert!(r.is_err());
        assert!(names(dir.path()).is_empty());
    }

    #[test]
    fn a_failed_rename_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.png");
        fs::create_dir(&path).unwrap();
        let e = write_bytes(&path, b"x").unwrap_err();
        assert!(matches!(e, OutputError::Write { .. }), "{e}");
        assert_eq!(names(dir.path()), ["a.png"]);
    }

    #[test]
    fn overwriting_replaces_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write_bytes(&path, b"a much longer first version").unwrap();
        write_bytes(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
        assert_eq!(names(dir.path()), ["a.txt"]);
    }

    #[test]
    fn a_dropped_pending_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.mp4");
        let p = Pending::create(&path).unwrap();
        p.writer().unwrap().write_all(b"frames").unwrap();
        assert!(p.path().is_file());
        drop(p);
        assert!(names(dir.path()).is_empty());
    }

    #[test]
    fn a_pending_written_by_name_is_committed_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.mp4");
        let p = Pending::create_per_process(&path).unwrap();
        let tmp = p.path().file_name().unwrap().to_str().unwrap().to_owned();
        assert_eq!(tmp, format!(".a.mp4.{}.tmp", std::process::id()));
        // Another program replaces the file rather than writing into the one created.
        fs::remove_file(p.path()).unwrap();
        fs::write(p.path(), b"encoded").unwrap();
        assert_eq!(p.commit().unwrap(), 7);
        assert_eq!(fs::read(&path).unwrap(), b"encoded");
        assert_eq!(names(dir.path()), ["a.mp4"]);
    }

    #[test]
    fn a_per_process_temporary_replaces_a_killed_runs() {
        let dir = tempfile::tempdir().unwrap();
        let orphan = dir.path().join(".a.mp4.1.tmp");
        fs::write(&orphan, b"half").unwrap();
        fs::write(dir.path().join(".b.mp4.1.tmp"), b"another file's").unwrap();
        let p = Pending::create_per_process(&dir.path().join("a.mp4")).unwrap();
        assert!(!orphan.exists());
        drop(p);
        assert_eq!(names(dir.path()), [".b.mp4.1.tmp"]);
    }

    #[test]
    fn temporaries_are_recognised_by_prefix() {
        assert!(is_temporary(".frame_00001.png.tmp", "frame_"));
        assert!(is_temporary(".ckpt_00000025.splash.tmp", "ckpt_"));
        assert!(!is_temporary("frame_00001.png", "frame_"));
        assert!(!is_temporary(".frame_00001.png", "frame_"));
        assert!(!is_temporary(".ckpt_00000025.splash.tmp", "frame_"));
    }

    #[test]
    fn a_killed_probe_is_removed_in_either_state() {
        let dir = tempfile::tempdir().unwrap();
        for name in [
            ".splash-probe-7.tmp",
            "..splash-probe-8.tmp.tmp",
            "keep.png",
        ] {
            fs::write(dir.path().join(name), b"ok").unwrap();
        }
        remove_probes(dir.path());
        assert_eq!(names(dir.path()), ["keep.png"]);
    }

    #[test]
    fn an_unusable_folder_is_refused_by_the_probe() {
        let dir = tempfile::tempdir().unwrap();
        probe_folder(&dir.path().join("new")).unwrap();
        assert!(names(&dir.path().join("new")).is_empty());
        let file = dir.path().join("a-file");
        fs::write(&file, b"x").unwrap();
        let e = probe_folder(&file).unwrap_err();
        assert!(matches!(e, OutputError::Folder { .. }), "{e}");
    }
}
