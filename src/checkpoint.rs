//! Checkpoints: the complete simulation state at a frame, so a long render can stop and go on.
//!
//! A file `OUT/checkpoints/ckpt_00000120.splash` holds, for frame 120: the scene it was made
//! from (as JSON, so a resume with other settings is refused naming the key), the frames written
//! so far with their simulated times, and the simulation's own state bytes. SphLayout:
//!
//! ```text
//! "SPLASHCK"  version: u32 LE  body length: u64 LE  body (postcard)  CRC-32 of the body: u32 LE
//! ```
//!
//! A checkpoint is written after every frame up to it is on disk, under a temporary name, synced
//! and renamed, so a run killed at any moment leaves only complete checkpoints. A file that is
//! short, of another version, or fails its checksum is skipped with a note, never trusted.

use std::fs;
use std::path::{Path, PathBuf};

use crate::output::atomic;

const MAGIC: &[u8; 8] = b"SPLASHCK";
/// Bumped whenever the body or any simulation's state layout changes.
/// 2: the SPH state became the solver's `Fluid` and `Progress` (DFSPH warm-start arrays, solver
/// figures); a version-1 file is refused by name rather than misread.
pub const VERSION: u32 = 2;
const HEADER: usize = 8 + 4 + 8;

/// Most bytes a checkpoint's body may have: more than the largest a valid scene saves (an
/// 8192² surface is three f32 arrays, 805 MB, and its rain at most 2,000,000 drops of 69
/// bytes; its scene's JSON is bounded by the scene file's limits, its log of 10⁷ frames by 18
/// bytes a frame). A header that declares more is refused before the body is read.
pub const MAX_BODY: u64 = 2 << 30;

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("cannot write checkpoint {path}: {cause}")]
    Write {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("cannot read checkpoint {path}: {cause}")]
    Read {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("checkpoint {path} is not valid: {problem}")]
    Invalid { path: PathBuf, problem: String },
    #[error(
        "checkpoint {path} was made with other settings ({difference}); run with the scene and flags it was made with{fix}"
    )]
    Mismatch {
        path: PathBuf,
        difference: String,
        /// More advice for the flag that named it (`--resume`: where to start over).
        fix: String,
    },
    #[error(
        "{flag} {path}: this checkpoint is of scene {saved}, but this run renders {now}; {fix}"
    )]
    OtherScene {
        /// The flag that chose the checkpoint: `--from-checkpoint` or `--resume`.
        flag: &'static str,
        path: PathBuf,
        /// Each scene's name and simulation, as `check_scene` words them.
        saved: String,
        now: String,
        fix: String,
    },
}

/// What a checkpoint holds.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Checkpoint {
    /// The frame whose state this is (the frame has been written, if it was to be).
    pub frame: u64,
    /// The scene as JSON, without `output.frames` (a longer run may continue a shorter one)
    /// and `output.fps`.
    pub scene: String,
    /// Frames written up to `frame`, with the simulated time each shows.
    pub written: Vec<(u64, f64)>,
    /// `Simulation::save_state`.
    pub state: Vec<u8>,
}

/// The scene as a checkpoint records it: everything that decides the frames, except how many,
/// the rate a video plays them at and how hard their PNGs are compressed.
pub fn fingerprint(scene: &crate::scene::Scene) -> String {
    let mut v = serde_json::to_value(scene).expect("a scene serialises to JSON");
    if let Some(o) = v.get_mut("output").and_then(|o| o.as_object_mut()) {
        o.remove("frames");
        o.remove("fps");
        // Every level writes the same pixels: a render's parts and resumes may differ in it.
        o.remove("png_compression");
    }
    // An unset `sph.look` is its dimension's default, hashed as that look: a checkpoint saved
    // before the key could be unset names it, and still resumes.
    let sph = v.get_mut("sph").and_then(|s| s.as_object_mut());
    if let (Some(cfg), Some(o)) = (scene.sph(), sph) {
        if o.get("look").is_some_and(|l| l.is_null()) {
            o.insert("look".into(), serde_json::json!(cfg.look()));
        }
        // Keys added with 3D nozzles, unset: hashed as a checkpoint saved before them was.
        if let Some(e) = o.get_mut("emitter").and_then(|e| e.as_object_mut()) {
            for key in ["direction", "radius"] {
                if e.get(key).is_some_and(|x| x.is_null()) {
                    e.remove(key);
                }
            }
        }
    }
    v.to_string()
}

/// The first setting that differs between two fingerprints, as `key: saved → now`.
pub fn difference(saved: &str, now: &str) -> Option<String> {
    fn walk(path: &str, a: &serde_json::Value, b: &serde_json::Value) -> Option<String> {
        use serde_json::Value::Object;
        match (a, b) {
            (Object(x), Object(y)) => {
                let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
                keys.sort();
                keys.dedup();
                keys.into_iter().find_map(|k| {
                    let null = serde_json::Value::Null;
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    walk(&p, x.get(k).unwrap_or(&null), y.get(k).unwrap_or(&null))
                })
            }
            _ if a == b => None,
            _ => Some(format!("{path}: {a} in the checkpoint, {b} now")),
        }
    }
    let a: serde_json::Value = serde_json::from_str(saved).ok()?;
    let b: serde_json::Value = serde_json::from_str(now).ok()?;
    walk("", &a, &b)
}

/// `OUT/checkpoints`.
pub fn folder(out: &Path) -> PathBuf {
    out.join("checkpoints")
}

pub fn file_name(frame: u64) -> String {
    format!("ckpt_{frame:08}.splash")
}

fn frame_of(name: &str) -> Option<u64> {
    name.strip_prefix("ckpt_")?
        .strip_suffix(".splash")?
        .parse()
        .ok()
}

pub fn encode(c: &Checkpoint) -> Vec<u8> {
    let body = postcard::to_stdvec(c).expect("serialising a checkpoint into memory");
    let mut bytes = Vec::with_capacity(HEADER + body.len() + 4);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&VERSION.to_le_bytes());
    bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&body);
    bytes.extend_from_slice(&crc32fast::hash(&body).to_le_bytes());
    bytes
}

/// The body length the header declares, once the magic, the version and the length pass.
fn header(bytes: &[u8]) -> Result<u64, String> {
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err("not a splash checkpoint (no header)".into());
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != VERSION {
        return Err(format!(
            "format version {version}; this splash reads version {VERSION}"
        ));
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    if len > MAX_BODY {
        return Err(format!(
            "the header declares a body of {len} bytes, more than the {} GiB a checkpoint of any valid scene holds: the file is damaged; delete it",
            MAX_BODY >> 30
        ));
    }
    Ok(len)
}

/// The whole file's length for a body of `len` (at most `MAX_BODY`, so it cannot overflow).
fn file_length(len: u64) -> u64 {
    HEADER as u64 + len + 4
}

fn truncated(actual: u64, len: u64) -> String {
    format!(
        "{actual} bytes long, the header says {}: truncated or padded",
        file_length(len)
    )
}

pub fn decode(path: &Path, bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
    let invalid = |problem: String| CheckpointError::Invalid {
        path: path.to_path_buf(),
        problem,
    };
    let len = header(bytes).map_err(invalid)?;
    if bytes.len() as u64 != file_length(len) {
        return Err(invalid(truncated(bytes.len() as u64, len)));
    }
    let (body, crc) = bytes[HEADER..].split_at(len as usize);
    if crc32fast::hash(body).to_le_bytes() != crc {
        return Err(invalid("checksum mismatch: the file is damaged".into()));
    }
    postcard::from_bytes(body).map_err(|e| invalid(format!("the body does not decode: {e}")))
}

/// [`read`] for a checkpoint found in a folder (`OUT/checkpoints`, `--checkpoints DIR`): a name
/// that is not a regular file (a FIFO would block the read until a signal) is refused without
/// being opened for a blocking read. A file named on the command line (`--from-checkpoint`)
/// goes through [`read`], so it may come from a pipe.
pub fn read_found(path: &Path) -> Result<Checkpoint, CheckpointError> {
    let meta = fs::symlink_metadata(path).map_err(|cause| CheckpointError::Read {
        path: path.to_path_buf(),
        cause,
    })?;
    if !meta.is_file() {
        let kind = crate::output::atomic::special_kind(&meta).unwrap_or("not a regular file");
        return Err(CheckpointError::Invalid {
            path: path.to_path_buf(),
            problem: format!("it is {kind}, not a checkpoint file"),
        });
    }
    read_with(path, true)
}

/// Read and decode a checkpoint: the header first, so a file that is not one, or declares more
/// than `MAX_BODY`, or is not as long as it declares, is refused before its body is read.
pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
    read_with(path, false)
}

/// `nonblocking`: opened with `O_NONBLOCK`, so a file swapped for a FIFO after it was judged
/// a regular one cannot hold the open either.
fn read_with(path: &Path, nonblocking: bool) -> Result<Checkpoint, CheckpointError> {
    use std::io::Read;
    let failed = |cause| CheckpointError::Read {
        path: path.to_path_buf(),
        cause,
    };
    let invalid = |problem: String| CheckpointError::Invalid {
        path: path.to_path_buf(),
        problem,
    };
    let mut options = fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    if nonblocking {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let mut file = options.open(path).map_err(failed)?;
    if nonblocking && !file.metadata().map_err(failed)?.is_file() {
        return Err(invalid("it is not a regular file".into()));
    }
    let mut bytes = Vec::with_capacity(HEADER);
    (&mut file)
        .take(HEADER as u64)
        .read_to_end(&mut bytes)
        .map_err(failed)?;
    let len = header(&bytes).map_err(invalid)?;
    let meta = file.metadata().map_err(failed)?;
    if meta.is_file() {
        if meta.len() != file_length(len) {
            return Err(invalid(truncated(meta.len(), len)));
        }
        bytes.reserve_exact(len as usize + 4);
    }
    // One byte more than declared, so that a padded stream is still told from a whole file.
    file.take(len + 5).read_to_end(&mut bytes).map_err(failed)?;
    decode(path, &bytes)
}

/// Write `c` into `dir` atomically (`output::atomic`: fsync, rename, fsync of the folder) and
/// delete all but the newest `keep` checkpoints up to its frame (0 keeps all). Later ones are
/// left alone: they are of the same scene (see `remove_foreign`), so still true of the frames
/// on disk, and a longer run may resume from them.
pub fn write(dir: &Path, c: &Checkpoint, keep: usize) -> Result<PathBuf, CheckpointError> {
    let path = dir.join(file_name(c.frame));
    atomic::write_bytes(&path, &encode(c)).map_err(|e| CheckpointError::Write {
        path: path.clone(),
        cause: e.into_io(),
    })?;
    if keep > 0 {
        let upto = list(dir).into_iter().filter(|(f, _)| *f <= c.frame);
        for (_, old) in upto.skip(keep) {
            let _ = fs::remove_file(old);
        }
    }
    Ok(path)
}

/// The checkpoints in `dir`, newest (highest frame) first; temporaries are not listed.
pub fn list(dir: &Path) -> Vec<(u64, PathBuf)> {
    let Ok(entries) = fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut found: Vec<(u64, PathBuf)> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| Some((frame_of(e.file_name().to_str()?)?, e.path())))
        .collect();
    found.sort_by_key(|c| std::cmp::Reverse(c.0));
    found
}

/// Before a run that does not resume: delete the checkpoints in `dir` that are of another scene
/// or damaged, since this run overwrites the frames they vouch for (a later `--resume` would
/// trust them). Checkpoints of this very scene stay: the frames are deterministic, so they hold
/// for this run's files too. `except` (the `--from-checkpoint` file) is never deleted. Returns
/// one note per deleted file.
pub fn remove_foreign(dir: &Path, fingerprint: &str, except: Option<&Path>) -> Vec<String> {
    let mut notes = Vec::new();
    for (_, path) in list(dir) {
        if except.is_some_and(|e| same_file(e, &path)) {
            continue;
        }
        let why = match read_found(&path) {
            Ok(c) if c.scene == fingerprint => continue,
            Ok(c) => difference(&c.scene, fingerprint).unwrap_or_else(|| "another scene".into()),
            Err(e) => e.to_string(),
        };
        if fs::remove_file(&path).is_ok() {
            notes.push(format!(
                "deleted {} of an earlier run ({why}): this run overwrites its frames",
                path.display()
            ));
        }
    }
    notes
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (fs::canonicalize(a), fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// A fingerprint's scene name and simulation, for a message: `` `fountain` (a fountain) ``.
/// The name comes from a file that may be crafted: control characters are escaped and it is
/// cut as a scene's name is bounded. `None`: not a scene's fingerprint.
fn scene_of(fingerprint: &str) -> Option<(String, &'static str)> {
    let v: serde_json::Value = serde_json::from_str(fingerprint).ok()?;
    let name: String = v
        .get("name")?
        .as_str()?
        .chars()
        .take(200)
        .flat_map(|c| match c.is_control() {
            true => c.escape_debug().collect::<Vec<_>>(),
            false => vec![c],
        })
        .collect();
    let present = |key: &str| v.get(key).is_some_and(|t| !t.is_null());
    let kind = match (present("fountain"), present("surface"), present("sph")) {
        (true, false, false) => "a fountain",
        (false, true, false) => "a surface simulation",
        (false, false, true) => "an SPH simulation",
        _ => "no one simulation",
    };
    Some((name, kind))
}

/// Check that `c` (read from `path`, chosen by `flag`) was made from the scene with this
/// `fingerprint`. A checkpoint of another scene (another name or simulation) says so first:
/// naming the first differing setting (`camera.eye`) would hide that it is not this scene's.
pub fn check_scene(
    path: &Path,
    c: &Checkpoint,
    fingerprint: &str,
    flag: &'static str,
) -> Result<(), CheckpointError> {
    if c.scene == fingerprint {
        return Ok(());
    }
    if let (Some(saved), Some(now)) = (scene_of(&c.scene), scene_of(fingerprint))
        && saved != now
    {
        let fix = match flag {
            "--resume" => format!(
                "this --out holds another scene's run: render into another --out, or delete {} to start over",
                folder_of(path).display()
            ),
            _ => format!(
                "give {flag} a checkpoint of `{}`, or render `{}` from it",
                now.0, saved.0
            ),
        };
        return Err(CheckpointError::OtherScene {
            flag,
            path: path.to_path_buf(),
            saved: format!("`{}` ({})", saved.0, saved.1),
            now: format!("`{}` ({})", now.0, now.1),
            fix,
        });
    }
    Err(CheckpointError::Mismatch {
        path: path.to_path_buf(),
        difference: difference(&c.scene, fingerprint).unwrap_or_else(|| "the scene differs".into()),
        // Only a --resume's checkpoints are the run's own to delete; --from-checkpoint and
        // --checkpoints name files the user keeps.
        fix: match flag {
            "--resume" => format!(", or delete {} to start over", folder_of(path).display()),
            _ => String::new(),
        },
    })
}

/// The folder a checkpoint is in, `.` for a bare file name.
fn folder_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// The checkpoint chosen (with its path), and why newer ones were passed over.
pub type Choice = (Option<(PathBuf, Checkpoint)>, Vec<String>);

/// The checkpoint `--resume` continues from: the newest in `dir` that is valid, at or before
/// `last`, and whose frames are all done — every frame `needed` up to it is in its log and
/// `complete` on disk. Others are passed over with a note saying why (a damaged file, a frame
/// deleted since); a valid checkpoint of another scene is an error. `None`: start from frame 0.
pub fn newest_usable(
    dir: &Path,
    fingerprint: &str,
    needed: impl Fn(u64) -> bool,
    complete: impl Fn(u64) -> bool,
    last: u64,
) -> Result<Choice, CheckpointError> {
    let mut notes = Vec::new();
    for (frame, path) in list(dir) {
        if frame > last {
            notes.push(format!(
                "{} is past this run's last frame {last}; not used",
                path.display()
            ));
            continue;
        }
        let c = match read_found(&path) {
            Ok(c) => c,
            Err(e) => {
                notes.push(format!("{e}; not used"));
                continue;
            }
        };
        check_scene(&path, &c, fingerprint, "--resume")?;
        let logged: std::collections::HashSet<u64> = c.written.iter().map(|w| w.0).collect();
        let missing = (0..=c.frame).find(|&i| needed(i) && (!logged.contains(&i) || !complete(i)));
        if let Some(i) = missing {
            notes.push(format!(
                "{}: frame {i} is not complete on disk (its PNG, or its --metrics line); not used",
                path.display()
            ));
            continue;
        }
        return Ok((Some((path, c)), notes));
    }
    Ok((None, notes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(frame: u64) -> Checkpoint {
        Checkpoint {
            frame,
            scene: r#"{"a":1}"#.into(),
            written: vec![(0, 0.0), (frame, 0.1 + frame as f64)],
            state: (0..1000u32).map(|i| (i * 31 % 251) as u8).collect(),
        }
    }

    #[test]
    fn round_trip_and_every_damage_is_detected() {
        let c = sample(7);
        let bytes = encode(&c);
        let p = Path::new("x");
        assert_eq!(decode(p, &bytes).unwrap(), c);
        // Any single flipped byte, anywhere, is caught.
        for i in (0..bytes.len()).step_by(37) {
            let mut b = bytes.clone();
            b[i] ^= 0x10;
            assert!(decode(p, &b).is_err(), "byte {i}");
        }
        // Every truncation is caught.
        for n in 0..bytes.len() {
            assert!(decode(p, &bytes[..n]).is_err(), "length {n}");
        }
        let mut other = bytes.clone();
        other[8] = 99;
        let e = decode(p, &other).unwrap_err().to_string();
        assert!(e.contains("version 99"), "{e}");
    }

    #[test]
    fn a_declared_length_past_the_limit_is_refused_from_the_header() {
        let p = Path::new("x");
        for len in [u64::MAX, MAX_BODY + 1, 3 << 30] {
            let mut bytes = encode(&sample(1));
            bytes[12..20].copy_from_slice(&len.to_le_bytes());
            let e = decode(p, &bytes).unwrap_err().to_string();
            assert!(
                e.contains(&format!("declares a body of {len} bytes")),
                "{e}"
            );
            assert!(e.contains("2 GiB"), "{e}");
        }
        // Within the limit, a wrong length says both lengths right.
        let mut bytes = encode(&sample(1));
        let real = bytes.len();
        bytes[12..20].copy_from_slice(&(MAX_BODY - 1).to_le_bytes());
        let e = decode(p, &bytes).unwrap_err().to_string();
        let said = HEADER as u64 + MAX_BODY - 1 + 4;
        assert!(
            e.contains(&format!("{real} bytes long, the header says {said}")),
            "{e}"
        );
    }

    /// A file far larger than any checkpoint (sparse, so it takes no disk) is refused from its
    /// header and its size, without reading it.
    #[test]
    fn a_huge_file_is_refused_before_it_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(file_name(1));
        let huge = 3u64 << 30;
        let mut bytes = encode(&sample(1));
        bytes.truncate(HEADER);
        bytes[12..20].copy_from_slice(&(huge - HEADER as u64 - 4).to_le_bytes());
        fs::write(&path, &bytes).unwrap();
        fs::OpenOptions::new()
            .write(true)
            .open(&path)
            .unwrap()
            .set_len(huge)
            .unwrap();
        let e = read(&path).unwrap_err().to_string();
        assert!(e.contains("more than the 2 GiB"), "{e}");
        // Declared within the limit, but the file is longer: its size is told at once.
        bytes[12..20].copy_from_slice(&1000u64.to_le_bytes());
        fs::write(&path, &bytes).unwrap();
        fs::OpenOptions::new()
            .write(true)
            .open(&path)
            .unwrap()
            .set_len(huge)
            .unwrap();
        let e = read(&path).unwrap_err().to_string();
        assert!(
            e.contains(&format!("{huge} bytes long, the header says 1024")),
            "{e}"
        );
        // And a whole checkpoint still reads.
        write(dir.path(), &sample(2), 0).unwrap();
        assert_eq!(read(&dir.path().join(file_name(2))).unwrap(), sample(2));
    }

    #[test]
    fn written_atomically_listed_newest_first_and_pruned() {
        let dir = tempfile::tempdir().unwrap();
        for f in [5, 10, 15, 20] {
            write(dir.path(), &sample(f), 2).unwrap();
        }
        let frames: Vec<u64> = list(dir.path()).iter().map(|c| c.0).collect();
        assert_eq!(frames, [20, 15]);
        assert_eq!(read(&list(dir.path())[0].1).unwrap(), sample(20));
        // Nothing but the two checkpoints is left.
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 2);
        fs::write(dir.path().join(".ckpt_00000025.splash.tmp"), b"half").unwrap();
        assert_eq!(list(dir.path()).len(), 2);
        atomic::remove_temporaries(dir.path(), "ckpt_");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn a_checkpoint_of_another_scene_says_so_before_any_setting() {
        let scene = |name: &str| fingerprint(&crate::scene::Scene::load(name).unwrap());
        let c = Checkpoint {
            scene: scene("fountain"),
            ..sample(3)
        };
        let p = Path::new("o/checkpoints/ckpt_00000003.splash");
        let e = check_scene(p, &c, &scene("sph-emitter"), "--from-checkpoint")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("--from-checkpoint o/checkpoints/ckpt_00000003.splash: this checkpoint is of scene `fountain` (a fountain), but this run renders `sph-emitter` (an SPH simulation)"),
            "{e}"
        );
        assert!(!e.contains("camera.eye"), "{e}");
        // Same simulation, another scene: named too; the fix for --resume is another --out.
        let c = Checkpoint {
            scene: scene("surface-drop"),
            ..sample(3)
        };
        let e = check_scene(p, &c, &scene("surface-rain"), "--resume")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`surface-drop` (a surface simulation), but this run renders `surface-rain` (a surface simulation)"), "{e}");
        assert!(e.contains("another --out"), "{e}");
        // The same scene with another setting names the setting, as before.
        let mut finer = crate::scene::Scene::load("surface-rain").unwrap();
        finer.surface_mut().unwrap().damping = 0.5;
        let c = Checkpoint {
            scene: scene("surface-rain"),
            ..sample(3)
        };
        let e = check_scene(p, &c, &fingerprint(&finer), "--resume")
            .unwrap_err()
            .to_string();
        assert!(e.contains("surface.damping: 0.3 in the checkpoint"), "{e}");
        assert!(
            e.contains(&format!(
                "or delete {} to start over",
                p.parent().unwrap().display()
            )),
            "{e}"
        );
        // A file the user keeps is not one to delete; a bare name's folder is `.`, not empty.
        let bare = |flag| {
            check_scene(Path::new("good.splash"), &c, &fingerprint(&finer), flag)
                .unwrap_err()
                .to_string()
        };
        let e = bare("--from-checkpoint");
        assert!(!e.contains("delete"), "{e}");
        let e = bare("--resume");
        assert!(e.contains("or delete . to start over"), "{e}");
        // A crafted name cannot put escapes on the terminal.
        let crafted = c.scene.replace("\"surface-rain\"", "\"\\u001b[2J\"");
        let c = Checkpoint {
            scene: crafted,
            ..sample(3)
        };
        let e = check_scene(p, &c, &scene("surface-rain"), "--resume")
            .unwrap_err()
            .to_string();
        assert!(!e.contains('\u{1b}') && e.contains("\\u{1b}"), "{e}");
    }

    #[test]
    fn the_first_differing_setting_is_named() {
        let a = r#"{"sph":{"spacing":0.01,"gamma":7},"seed":1}"#;
        let b = r#"{"sph":{"spacing":0.02,"gamma":7},"seed":1}"#;
        assert_eq!(
            difference(a, b).unwrap(),
            "sph.spacing: 0.01 in the checkpoint, 0.02 now"
        );
        assert_eq!(difference(a, a), None);
    }
}
