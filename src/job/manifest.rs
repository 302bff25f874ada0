//! `OUT/render.json`: what made the frames in a folder, so the folder explains itself and
//! `splash assemble` knows which frames a finished render holds without the scene. Written by
//! every run at its start, atomically (parts of one render write the same bytes at once, each
//! through its own temporary).

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::files;
use super::part::MAX_PARTS;
use super::selection::Selection;
use crate::output::{OutputError, atomic};
use crate::scene::{Initial, PngCompression, Scene, SimConfig};

/// [`PartRecord::part`] of a whole render.
pub const WHOLE: &str = "whole";

impl PartRecord {
    /// Who wrote the frames, in words: `part 1/2 of render ID` or `a whole render ID`.
    pub fn writer(&self) -> String {
        match self.part.as_str() {
            WHOLE => format!("a whole render {}", self.render),
            part => format!("part {part} of render {}", self.render),
        }
    }
}

/// Named in the list of a run's files ([`files::MANIFEST`]).
pub const FILE_NAME: &str = files::MANIFEST;

/// Far above any manifest (a few hundred bytes plus the `--set`s, each bounded by the shell),
/// read with this cap so a foreign file named like one is not read whole.
const MAX_BYTES: u64 = 1 << 20;

/// One render's frames: the whole render's, not a part's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The splash version that wrote it.
    pub splash: String,
    pub scene: String,
    /// The hash of the checkpoint fingerprint: parts of one render share it.
    pub render: String,
    /// The scene's `output.frames`.
    pub frames: u64,
    /// The frames the render writes: `first..=last`, the multiples of `every`.
    pub first: u64,
    pub last: u64,
    pub every: u64,
    /// The parts it was rendered in (`--part I/N`: N; 1 for one run).
    pub parts: u64,
    pub width: u32,
    pub height: u32,
    pub fps: f64,
    /// Frame `i` shows `t = (i · steps_per_frame) · dt`, as the simulations count time.
    pub steps_per_frame: u32,
    pub dt: f64,
    /// The `--set` overrides, as given (a sweep's variant among them).
    pub sets: Vec<String>,
    /// The frames' PNG level, which `splash assemble` gives the files it builds from them
    /// (absent from an older render.json: the default).
    #[serde(default)]
    pub png_compression: PngCompression,
    /// The seed of the scene's random generators (`--seed`, or the scene's own); `None` for a
    /// scene that draws no random numbers (absent from an older render.json: `None`).
    #[serde(default)]
    pub seed: Option<u64>,
    /// MSAA samples per pixel (absent from an older render.json: 0, unknown).
    #[serde(default)]
    pub samples: u32,
    /// The scene file's bytes as `crc32:HEX:LEN` (a built-in's embedded text), before the
    /// `--set`s; empty where unknown (an older render.json, a scene that is not a regular file).
    #[serde(default)]
    pub scene_digest: String,
}

impl Manifest {
    /// The manifest of `scene`'s render of `selection`.
    pub fn new(
        scene: &Scene,
        selection: Selection,
        parts: u64,
        render: String,
        sets: &[String],
    ) -> Self {
        let o = &scene.output;
        Manifest {
            splash: env!("CARGO_PKG_VERSION").into(),
            scene: scene.name.clone(),
            render,
            frames: o.frames as u64,
            first: selection.nth(0),
            last: selection.last(),
            every: selection.every(),
            parts,
            width: o.width,
            height: o.height,
            fps: o.fps,
            steps_per_frame: o.steps_per_frame,
            dt: step_dt(scene),
            sets: sets.to_vec(),
            png_compression: o.png_compression,
            seed: seed(scene),
            samples: o.samples,
            scene_digest: String::new(),
        }
    }

    /// Whether `other` is of the same render: the same pixels (`render`, the fingerprint's
    /// hash, covers the scene, its `--set`s, seed, size and samples) of the same frames at the
    /// same rate. The number of parts and the PNG level may differ: they change no frame.
    pub fn same_render(&self, other: &Manifest) -> bool {
        self.render == other.render
            && (self.frames, self.first, self.last, self.every)
                == (other.frames, other.first, other.last, other.every)
            && self.fps == other.fps
    }

    /// This render in a few words, for a message: `scene `x`, seed 3, 64×48, …`.
    pub fn describe(&self) -> String {
        let mut s = format!("scene `{}`", printable(&self.scene));
        if let Some(seed) = self.seed {
            s += &format!(", seed {seed}");
        }
        if !self.sets.is_empty() {
            s += &format!(", --set {}", printable(&self.sets.join(" --set ")));
        }
        s + &format!(
            ", {}×{}, frames {}..={} every {} of {}, render {}",
            self.width, self.height, self.first, self.last, self.every, self.frames, self.render
        )
    }

    /// What differs between `self` and `other`, as `what: self's vs other's`, in the order a
    /// reader looks for it; "other settings" when only the render's hash tells them apart.
    pub fn differences(&self, other: &Manifest) -> Vec<String> {
        let mut d = Vec::new();
        let mut diff = |what: &str, a: String, b: String| {
            if a != b {
                d.push(format!("{what} {} vs {}", printable(&a), printable(&b)));
            }
        };
        diff("scene", self.scene.clone(), other.scene.clone());
        if !self.scene_digest.is_empty() && !other.scene_digest.is_empty() {
            diff(
                "scene file",
                self.scene_digest.clone(),
                other.scene_digest.clone(),
            );
        }
        let none = || "none".to_string();
        let sets = |m: &Manifest| {
            if m.sets.is_empty() {
                none()
            } else {
                m.sets.join(" ")
            }
        };
        diff("--set", sets(self), sets(other));
        let seed = |m: &Manifest| m.seed.map_or_else(none, |s| s.to_string());
        diff("seed", seed(self), seed(other));
        let size = |m: &Manifest| format!("{}×{}", m.width, m.height);
        diff("size", size(self), size(other));
        if self.samples != 0 && other.samples != 0 {
            diff(
                "samples",
                self.samples.to_string(),
                other.samples.to_string(),
            );
        }
        let frames =
            |m: &Manifest| format!("{}..={} every {} of {}", m.first, m.last, m.every, m.frames);
        diff("frames", frames(self), frames(other));
        diff("fps", self.fps.to_string(), other.fps.to_string());
        diff("splash", self.splash.clone(), other.splash.clone());
        if d.is_empty() && self.render != other.render {
            d.push(format!(
                "other settings (render {} vs {})",
                self.render, other.render
            ));
        }
        d
    }

    pub fn selection(&self) -> Selection {
        Selection::new(Some((self.first, self.last)), self.every, self.frames)
    }

    /// The simulated time frame `index` shows, computed as the simulations compute it.
    pub fn time(&self, index: u64) -> f64 {
        (index * self.steps_per_frame as u64) as f64 * self.dt
    }
}

/// A control character echoed as `\u{..}`, so a message stays one line.
fn printable(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_unicode().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// The seed of the scene's random generators, as `Scene::set_seed` gives it: `None` where the
/// scene draws no random numbers (its seed changes nothing).
fn seed(scene: &Scene) -> Option<u64> {
    if !scene.is_random() {
        return None;
    }
    match &scene.sim {
        SimConfig::Fountain(f) => Some(f.seed),
        SimConfig::Surface { surface, rain } => {
            rain.as_ref().map(|r| r.seed).or(match &surface.initial {
                Initial::Drops { seed, .. } => Some(*seed),
                _ => None,
            })
        }
        SimConfig::Sph(_) => None,
    }
}

/// The digest of the scene `spec` names, for [`Manifest::scene_digest`]: a built-in's embedded
/// text, or the file's bytes, read without blocking and only from a regular file within the
/// scene files' size (a FIFO the scene was read from once is not read again); empty otherwise.
pub fn scene_digest(spec: &str) -> String {
    use crate::scene::{BUILTIN, MAX_SCENE_BYTES, RENAMED};
    let builtin = RENAMED
        .iter()
        .find(|(old, _)| *old == spec)
        .map_or(spec, |(_, new)| new);
    if let Some((_, _, text)) = BUILTIN.iter().find(|(n, _, _)| *n == builtin) {
        return digest(text.as_bytes());
    }
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let Ok(file) = options.open(spec) else {
        return String::new();
    };
    if !file.metadata().is_ok_and(|m| m.is_file()) {
        return String::new();
    }
    let mut bytes = Vec::new();
    match file.take(MAX_SCENE_BYTES + 1).read_to_end(&mut bytes) {
        Ok(n) if (n as u64) <= MAX_SCENE_BYTES => digest(&bytes),
        _ => String::new(),
    }
}

fn digest(bytes: &[u8]) -> String {
    format!("crc32:{:08x}:{}", crc32fast::hash(bytes), bytes.len())
}

/// The time step of one physics step of `scene` (a match, so a new simulation must say its own).
fn step_dt(scene: &Scene) -> f64 {
    match &scene.sim {
        SimConfig::Fountain(f) => f.dt,
        SimConfig::Surface { surface, .. } => surface.dt,
        SimConfig::Sph(s) => s.dt,
    }
}

/// Which render wrote frames `first..=last` (every `every`-th) of a folder: written by a part,
/// or by a whole render, when it has written them all, so `splash assemble` can tell a
/// folder's frames of its render.json's render from those another render left, or a run that
/// was interrupted ([`foreign_frames`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartRecord {
    /// [`Manifest::render`] of the render that wrote them.
    pub render: String,
    /// `I/N`, or [`WHOLE`] for a render that is not split.
    pub part: String,
    pub first: u64,
    pub last: u64,
    pub every: u64,
}

/// Named in the list of a run's files ([`files::PART_RECORD_PREFIX`]).
pub const RECORD_PREFIX: &str = files::PART_RECORD_PREFIX;

fn record_path(out: &Path, first: u64, last: u64) -> PathBuf {
    out.join(format!("{RECORD_PREFIX}{first}-{last}.json"))
}

/// The frames `first..=last` a record's file name says, or `None` for another file.
fn record_range(name: &str) -> Option<(u64, u64)> {
    let range = name.strip_prefix(RECORD_PREFIX)?.strip_suffix(".json")?;
    let (a, b) = range.split_once('-')?;
    Some((a.parse().ok()?, b.parse().ok()?))
}

/// Record that `record`'s frames are all written, in place atomically; then the records of
/// the same render that this one covers (a shorter run before a resumed one) go.
pub fn write_record(out: &Path, record: &PartRecord) -> Result<(), OutputError> {
    let mut text = serde_json::to_string_pretty(record).expect("a record serialises");
    text.push('\n');
    let path = record_path(out, record.first, record.last);
    atomic::write_bytes(&path, text.as_bytes())?;
    let Ok(entries) = std::fs::read_dir(out) else {
        return Ok(());
    };
    for e in entries.filter_map(|e| e.ok()) {
        let covered = record_range(&e.file_name().to_string_lossy())
            .is_some_and(|(a, b)| record.first <= a && b <= record.last);
        let same = || {
            read_record(&e.path())
                .is_some_and(|r| r.render == record.render && r.every == record.every)
        };
        if covered && e.path() != path && same() {
            let _ = std::fs::remove_file(e.path());
        }
    }
    Ok(())
}

/// Remove the records that stop being true when a run of render `render` (every `every`-th
/// frame) starts writing frames `first..=last` (`None`: all of them, a whole render): those of
/// other renders that share a frame with them, and files named like records that are none.
/// This render's own stay: whichever of its runs writes a frame writes the same bytes.
pub fn forget_records(out: &Path, render: &str, every: u64, frames: Option<(u64, u64)>) {
    let Ok(entries) = std::fs::read_dir(out) else {
        return;
    };
    for e in entries.filter_map(|e| e.ok()) {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some((a, b)) = record_range(&name) else {
            continue;
        };
        let ours = read_record(&e.path()).is_some_and(|r| r.render == render && r.every == every);
        if !ours && frames.is_none_or(|(first, last)| a <= last && first <= b) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

fn read_record(path: &Path) -> Option<PartRecord> {
    let mut text = String::new();
    open_regular(path)
        .and_then(|f| f.take(MAX_BYTES).read_to_string(&mut text))
        .ok()?;
    serde_json::from_str(&text).ok()
}

/// The parts' records in `dir`, in frame order; a file named like one that is not one is
/// skipped (read without blocking, only regular files).
pub fn records(dir: &Path) -> Vec<PartRecord> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut all: Vec<PartRecord> = entries
        .filter_map(|e| e.ok())
        .filter(|e| record_range(&e.file_name().to_string_lossy()).is_some())
        .filter_map(|e| read_record(&e.path()))
        .collect();
    all.sort_by_key(|r| (r.first, r.last));
    all
}

/// The frames of `m`'s selection that no finished run of `m`'s render vouches for: written by
/// another render, or by a run of it that did not finish (or by a splash that kept no records).
pub fn foreign_frames(dir: &Path, m: &Manifest) -> Vec<u64> {
    let mine: Vec<PartRecord> = records(dir)
        .into_iter()
        .filter(|r| r.render == m.render && r.every == m.every)
        .collect();
    m.selection()
        .frames()
        .into_iter()
        .filter(|&f| !mine.iter().any(|r| (r.first..=r.last).contains(&f)))
        .collect()
}

pub fn path(out: &Path) -> PathBuf {
    out.join(FILE_NAME)
}

/// Remove the temporaries of `render.json` in `out`: only while no other run writes there.
pub fn remove_temporaries(out: &Path) {
    atomic::remove_temporaries(out, &format!("{FILE_NAME}."));
}

pub fn write(out: &Path, m: &Manifest) -> Result<(), OutputError> {
    let mut text = serde_json::to_string_pretty(m).expect("a manifest serialises");
    text.push('\n');
    atomic::write_bytes_shared(&path(out), text.as_bytes()).map(|_| ())
}

/// Open `path` for reading without blocking (a FIFO named like the manifest holds no open)
/// and only if it is a regular file.
fn open_regular(path: &Path) -> std::io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path)?;
    if !file.metadata()?.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        ));
    }
    Ok(file)
}

/// The manifest in `dir`, or one line saying why there is none.
pub fn read(dir: &Path) -> Result<Manifest, String> {
    let p = path(dir);
    let mut text = String::new();
    open_regular(&p)
        .and_then(|f| f.take(MAX_BYTES).read_to_string(&mut text))
        .map_err(|e| {
            format!(
                "{} cannot be read ({e}): {} is not a folder splash rendered into",
                p.display(),
                dir.display()
            )
        })?;
    let m: Manifest = serde_json::from_str(&text)
        .map_err(|e| format!("{} is not a render manifest ({e})", p.display()))?;
    let limits = m.every >= 1
        && (1..=MAX_PARTS).contains(&m.parts)
        && m.first <= m.last
        && m.last < m.frames
        && m.frames <= 10_000_000 // output.frames' limit
        && (1..=crate::scene::MAX_EDGE).contains(&m.width)
        && (1..=crate::scene::MAX_EDGE).contains(&m.height)
        && m.fps.is_finite()
        && m.fps > 0.0;
    if !limits {
        return Err(format!(
            "{} holds values no render writes (frames {}..={} of {}, {}×{}, fps {}): it was edited or is not splash's",
            p.display(),
            m.first,
            m.last,
            m.frames,
            m.width,
            m.height,
            m.fps
        ));
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_say_which_frames_a_render_wrote() {
        let dir = tempfile::tempdir().unwrap();
        let scene = Scene::load("fountain").unwrap();
        let m = Manifest::new(&scene, Selection::new(None, 1, 10), 2, "aaaa".into(), &[]);
        assert_eq!(
            foreign_frames(dir.path(), &m),
            (0..10).collect::<Vec<_>>(),
            "no record: no frame is vouched for"
        );
        let rec = |render: &str, part: &str, first, last| PartRecord {
            render: render.into(),
            part: part.into(),
            first,
            last,
            every: 1,
        };
        write_record(dir.path(), &rec("aaaa", "0/2", 0, 4)).unwrap();
        assert_eq!(foreign_frames(dir.path(), &m), vec![5, 6, 7, 8, 9]);
        write_record(dir.path(), &rec("bbbb", "1/2", 5, 9)).unwrap();
        assert_eq!(foreign_frames(dir.path(), &m), vec![5, 6, 7, 8, 9]);
        // A run of aaaa about to write 5..=9 forgets what another render wrote there, not
        // its own render's; then its own record vouches.
        forget_records(dir.path(), "aaaa", 1, Some((5, 9)));
        assert_eq!(records(dir.path()).len(), 1);
        write_record(dir.path(), &rec("aaaa", "1/2", 5, 9)).unwrap();
        assert_eq!(foreign_frames(dir.path(), &m), Vec::<u64>::new());
        forget_records(dir.path(), "aaaa", 1, None);
        assert_eq!(records(dir.path()).len(), 2);
        // A whole render of another starts: nothing of aaaa's is vouched for any more.
        forget_records(dir.path(), "cccc", 1, None);
        assert!(records(dir.path()).is_empty());
        assert_eq!(rec("cccc", WHOLE, 0, 9).writer(), "a whole render cccc");
    }

    #[test]
    fn a_manifest_round_trips_and_a_foreign_one_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let scene = Scene::load("fountain").unwrap();
        let sel = Selection::new(Some((3, 40)), 2, 100);
        let m = Manifest::new(&scene, sel, 1, "abcd".into(), &["output.fps=25".into()]);
        write(dir.path(), &m).unwrap();
        let back = read(dir.path()).unwrap();
        assert_eq!(back, m);
        assert_eq!(back.selection().frames(), sel.frames());
        assert_eq!(back.time(10), (10 * m.steps_per_frame as u64) as f64 * m.dt);
        std::fs::write(path(dir.path()), "{\"scene\": 1}").unwrap();
        assert!(
            read(dir.path())
                .unwrap_err()
                .contains("not a render manifest")
        );
        let e = read(&dir.path().join("nothing")).unwrap_err();
        assert!(e.contains("not a folder splash rendered into"), "{e}");
    }
}
