//! Every file a render writes, in one list ([`Kind::ALL`]): its frames, `render.json`, the lock
//! and the parts' claims, the checkpoints, and the files the flags name ([`Files`]).
//!
//! The clobber check (`paths`), the lock, the manifest, `assemble` and the `--part` checks take
//! names, flags and paths from here, so a new output added to the list is checked everywhere at
//! once; a test renders with every output on and finds nothing written that the list does not
//! name. The temporaries `output::atomic` writes through (`.NAME.tmp`) are not listed: a run
//! leaves none, and `--resume` removes those of a killed one.

use std::path::{Path, PathBuf};

use super::part::Part;
use super::selection::Selection;
use crate::checkpoint;
use crate::output::diagnostics::ExportFormat;
use crate::output::png;

/// `OUT/.splash.lock`. Hidden, so frame globs and `ls` pass over it, and named like no frame,
/// checkpoint or temporary, so no cleaning step removes it and no listing counts it.
pub const LOCK: &str = ".splash.lock";

/// The claims of parts: `OUT/.splash.part.PID.N`.
pub const PART_PREFIX: &str = ".splash.part.";

/// The records of finished runs (parts and whole renders): `OUT/.splash.done.FIRST-LAST.json`,
/// each saying which render wrote those frames (`manifest::PartRecord`); written with the
/// manifest's kind, removed when another render starts writing those frames.
pub const PART_RECORD_PREFIX: &str = ".splash.done.";

/// `OUT/render.json`: what made the frames.
pub const MANIFEST: &str = "render.json";

/// One kind of file a render writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `OUT/frame_NNNNN.png`, one per frame the run writes (`png::frame_name`).
    Frame,
    /// `OUT/render.json` ([`MANIFEST`]), written by every run at its start, and a finished
    /// part's record ([`PART_RECORD_PREFIX`]).
    Manifest,
    /// `OUT/.splash.lock` ([`LOCK`]), held for the whole render.
    Lock,
    /// `OUT/.splash.part.PID.N` ([`PART_PREFIX`]), a part's claim of its frames.
    PartClaim,
    /// `OUT/checkpoints/` (`checkpoint::folder`) and the checkpoints in it.
    Checkpoints,
    /// `--video FILE`.
    Video,
    /// `--apng FILE`.
    Apng,
    /// `--contact-sheet FILE`.
    ContactSheet,
    /// `--metrics FILE`; a part writes `FILE-part-I-of-N` ([`Files::for_part`]).
    Metrics,
    /// `--export-particles DIR`: `DIR/frame_NNNNN.csv` and (or) `.vtk`, one per frame.
    Particles,
}

impl Kind {
    /// Every kind, the files the flags name in the order their checks name them.
    pub const ALL: [Kind; 10] = [
        Kind::Frame,
        Kind::Manifest,
        Kind::Lock,
        Kind::PartClaim,
        Kind::Checkpoints,
        Kind::Video,
        Kind::Apng,
        Kind::ContactSheet,
        Kind::Metrics,
        Kind::Particles,
    ];

    /// The flag that names the file, or moves it (`--out` for the folder's own).
    pub fn flag(self) -> &'static str {
        match self {
            Kind::Frame | Kind::Manifest | Kind::Lock | Kind::PartClaim | Kind::Checkpoints => {
                "--out"
            }
            Kind::Video => "--video",
            Kind::Apng => "--apng",
            Kind::ContactSheet => "--contact-sheet",
            Kind::Metrics => "--metrics",
            Kind::Particles => "--export-particles",
        }
    }

    /// Made of every frame of the render: refused with `--part`, built by `splash assemble`.
    pub fn whole(self) -> bool {
        matches!(self, Kind::Video | Kind::Apng | Kind::ContactSheet)
    }
}

/// The files beside the frames, as the request names them (with several scenes each gets its
/// own name: [`Files::for_scene`]).
#[derive(Debug, Clone, Default)]
pub struct Files {
    pub video: Option<PathBuf>,
    pub apng: Option<PathBuf>,
    pub contact_sheet: Option<PathBuf>,
    pub metrics: Option<PathBuf>,
    pub export_particles: Option<PathBuf>,
}

impl Files {
    /// Where `kind`'s path is kept; `None` for the files of the folder, which no flag names.
    fn slot(&mut self, kind: Kind) -> Option<&mut Option<PathBuf>> {
        match kind {
            Kind::Video => Some(&mut self.video),
            Kind::Apng => Some(&mut self.apng),
            Kind::ContactSheet => Some(&mut self.contact_sheet),
            Kind::Metrics => Some(&mut self.metrics),
            Kind::Particles => Some(&mut self.export_particles),
            Kind::Frame | Kind::Manifest | Kind::Lock | Kind::PartClaim | Kind::Checkpoints => None,
        }
    }

    /// The path the request gives `kind` (the particles' is a folder).
    pub fn get(&self, kind: Kind) -> Option<&Path> {
        match kind {
            Kind::Video => self.video.as_deref(),
            Kind::Apng => self.apng.as_deref(),
            Kind::ContactSheet => self.contact_sheet.as_deref(),
            Kind::Metrics => self.metrics.as_deref(),
            Kind::Particles => self.export_particles.as_deref(),
            Kind::Frame | Kind::Manifest | Kind::Lock | Kind::PartClaim | Kind::Checkpoints => None,
        }
    }

    /// Every path the request names, with its kind, in the list's order.
    pub fn named(&self) -> impl Iterator<Item = (Kind, &Path)> {
        Kind::ALL
            .into_iter()
            .filter_map(|k| self.get(k).map(|p| (k, p)))
    }

    /// Only the files made of every frame (video, animation, contact sheet), as `assemble`
    /// builds them.
    pub fn whole(&self) -> impl Iterator<Item = (Kind, &Path)> {
        self.named().filter(|(k, _)| k.whole())
    }

    /// The files of scene `name` of a several-scene call: `v.mp4` → `v-name.mp4`, the particle
    /// folder `DIR` → `DIR/name`.
    pub fn for_scene(&self, name: &str) -> Files {
        let mut files = self.clone();
        for kind in Kind::ALL {
            if let Some(Some(p)) = files.slot(kind) {
                *p = match kind {
                    Kind::Particles => p.join(name),
                    _ => suffixed(p, name),
                };
            }
        }
        files
    }

    /// The files a part writes: its own metrics, `FILE-part-I-of-N` (the whole files are
    /// refused with `--part`, and the particle files are one per frame already).
    pub fn for_part(mut self, part: Part) -> Files {
        let name = format!("part-{}-of-{}", part.index, part.count);
        self.metrics = self.metrics.map(|m| suffixed(&m, &name));
        self
    }
}

/// `report/video.mp4` → `report/video-<name>.mp4`.
fn suffixed(path: &Path, name: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or("out".into(), |s| s.to_string_lossy());
    let file = match path.extension() {
        Some(ext) => format!("{stem}-{name}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{name}"),
    };
    path.with_file_name(file)
}

/// A path that is one of a render's files in its folders.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Owned {
    /// The folder of `kind` itself: `--out`'s ([`Kind::Frame`]) or the particles'.
    Folder(Kind),
    /// A file of `kind`, with its frame where it is one of a frame.
    File(Kind, Option<u64>),
}

impl Owned {
    pub fn kind(self) -> Kind {
        match self {
            Owned::Folder(k) | Owned::File(k, _) => k,
        }
    }
}

/// The folders of one render and the frames it writes: what tells its own files from others.
/// The caller compares paths as it has them (resolved, for the clobber check).
pub struct Folders<'a> {
    pub out: &'a Path,
    /// `checkpoint::folder(out)`, compared as `out` is.
    pub checkpoints: &'a Path,
    pub selection: Selection,
    /// `--export-particles`' folder and what it writes there.
    pub particles: Option<(&'a Path, ExportFormat)>,
}

impl Folders<'_> {
    /// Which of this render's own files `path` is, if any; the files the flags name are the
    /// caller's to compare ([`Files::named`]).
    pub fn owns(&self, path: &Path) -> Option<Owned> {
        if path == self.out {
            return Some(Owned::Folder(Kind::Frame));
        }
        if path.starts_with(self.checkpoints) {
            return Some(Owned::File(Kind::Checkpoints, None));
        }
        let (dir, name) = (path.parent()?, path.file_name()?.to_str()?);
        if dir == self.out {
            if name == LOCK {
                return Some(Owned::File(Kind::Lock, None));
            }
            if name.starts_with(PART_PREFIX) {
                return Some(Owned::File(Kind::PartClaim, None));
            }
            if name == MANIFEST || name.starts_with(PART_RECORD_PREFIX) {
                return Some(Owned::File(Kind::Manifest, None));
            }
            if let Some(i) = frame_index(name, "png").filter(|&i| self.selection.contains(i)) {
                return Some(Owned::File(Kind::Frame, Some(i)));
            }
        }
        let (particles, format) = self.particles?;
        if path == particles {
            return Some(Owned::Folder(Kind::Particles));
        }
        let exts: &[&str] = match format {
            ExportFormat::Csv => &["csv"],
            ExportFormat::Vtk => &["vtk"],
            ExportFormat::Both => &["csv", "vtk"],
        };
        exts.iter()
            .filter_map(|ext| frame_index(name, ext))
            .find(|&i| dir == particles && self.selection.contains(i))
            .map(|i| Owned::File(Kind::Particles, Some(i)))
    }
}

/// A name in a render's folder that is the render's own whatever its frames, as `assemble`
/// (which builds files beside a finished render) refuses them: any `frame_*.png`, the
/// manifest and the parts' records, and anything of splash's hidden `.splash*` (the lock,
/// the claims).
pub fn reserved(name: &str) -> Option<Kind> {
    if name.starts_with("frame_") && name.ends_with(".png") {
        Some(Kind::Frame)
    } else if name == MANIFEST || name.starts_with(PART_RECORD_PREFIX) {
        Some(Kind::Manifest)
    } else if name.starts_with(PART_PREFIX) {
        Some(Kind::PartClaim)
    } else if name.starts_with(".splash") {
        Some(Kind::Lock)
    } else {
        None
    }
}

/// Whether `path` is in (or is) the checkpoint folder of the render in `out`.
pub fn in_checkpoints(out: &Path, path: &Path) -> bool {
    path.starts_with(checkpoint::folder(out))
}

/// `N` of a file named exactly as frame `N`'s with this extension (`frame_00001.png`), the
/// names `png::frame_name` and the particle export give.
pub fn frame_index(name: &str, ext: &str) -> Option<u64> {
    let digits = name
        .strip_prefix("frame_")?
        .strip_suffix(ext)?
        .strip_suffix('.')?;
    let i: u64 = digits.parse().ok()?;
    let canonical = png::frame_name(i).replace(".png", &format!(".{ext}"));
    (canonical == name).then_some(i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_exact_frame_names_are_frames() {
        assert_eq!(frame_index("frame_00001.png", "png"), Some(1));
        assert_eq!(frame_index("frame_123456.csv", "csv"), Some(123456));
        assert_eq!(frame_index("frame_1.png", "png"), None);
        assert_eq!(frame_index("frame_00001.png", "csv"), None);
        assert_eq!(frame_index("frame_00001png", "png"), None);
        assert_eq!(png::frame_name(7), "frame_00007.png");
    }

    #[test]
    fn several_scenes_and_parts_get_file_names_each() {
        let files = Files {
            video: Some(PathBuf::from("report/v.mp4")),
            metrics: Some(PathBuf::from("m")),
            export_particles: Some(PathBuf::from("parts")),
            ..Default::default()
        };
        let scene = files.for_scene("surface-drop");
        assert_eq!(
            scene.video,
            Some(PathBuf::from("report/v-surface-drop.mp4"))
        );
        assert_eq!(scene.metrics, Some(PathBuf::from("m-surface-drop")));
        assert_eq!(
            scene.export_particles,
            Some(PathBuf::from("parts/surface-drop"))
        );
        let part = files.for_part(Part { index: 1, count: 4 });
        assert_eq!(part.metrics, Some(PathBuf::from("m-part-1-of-4")));
        assert_eq!(part.video, Some(PathBuf::from("report/v.mp4")));
    }

    #[test]
    fn every_kind_a_flag_names_has_a_path_in_files() {
        let mut files = Files::default();
        for kind in Kind::ALL {
            if let Some(slot) = files.slot(kind) {
                *slot = Some(PathBuf::from(kind.flag()));
            }
        }
        for kind in Kind::ALL {
            let named = kind.flag() != "--out";
            assert_eq!(files.get(kind).is_some(), named, "{kind:?}");
        }
    }
}
