//! `OUT/render.json`: what made the frames in a folder, so the folder explains itself and
//! `splash assemble` knows which frames a finished render holds without the scene. Written by
//! every run at its start, atomically (parts of one render write the same bytes at once, each
//! through its own temporary).

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::selection::Selection;
use crate::output::{OutputError, atomic};
use crate::scene::{PngCompression, Scene};

pub const FILE_NAME: &str = "render.json";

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
        }
    }

    pub fn selection(&self) -> Selection {
        Selection::new(Some((self.first, self.last)), self.every, self.frames)
    }

    /// The simulated time frame `index` shows, computed as the simulations compute it.
    pub fn time(&self, index: u64) -> f64 {
        (index * self.steps_per_frame as u64) as f64 * self.dt
    }
}

/// The time step of one physics step of `scene`.
fn step_dt(scene: &Scene) -> f64 {
    if let Some(f) = scene.fountain() {
        f.dt
    } else if let Some(s) = scene.surface() {
        s.dt
    } else if let Some(s) = scene.sph() {
        s.dt
    } else {
        0.0
    }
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

/// The manifest in `dir`, or one line saying why there is none.
pub fn read(dir: &Path) -> Result<Manifest, String> {
    let p = path(dir);
    let mut text = String::new();
    File::open(&p)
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
        && (1..=super::part::MAX_PARTS).contains(&m.parts)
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
