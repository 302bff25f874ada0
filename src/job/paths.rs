//! Which file of a call would destroy another: every path is resolved as the file system will
//! see it when written (symlinks followed, `..` applied, a path not there yet through its
//! nearest existing folder), then an output is refused when it is an input (a scene file,
//! `--from-checkpoint`), another output, or a file a render writes itself (its frames, its
//! checkpoint folder, its particle files, its lock); and an input is refused when a render would
//! write over it. All scenes of a call are checked together, before any work.

use std::fs::Metadata;
use std::path::{Component, Path, PathBuf};

use super::JobError;
use super::lock;
use super::manifest;
use super::plan::Job;
use super::request::{Files, Request};
use super::selection::Selection;
use crate::checkpoint;
use crate::output::diagnostics::ExportFormat;
use crate::output::png;
use crate::scene;

/// Symlinks followed in a row before a path is taken as it stands (a loop, or a chain longer
/// than the kernel would follow).
const MAX_LINKS: usize = 40;

/// Refuse a request whose files clobber one another; see the module documentation.
pub fn check(request: &Request, jobs: &[Job]) -> Result<(), JobError> {
    let outputs: Vec<Named> = jobs.iter().flat_map(|j| outputs(&j.files)).collect();
    let inputs = inputs(request);
    let areas: Vec<Area> = jobs.iter().map(|j| Area::of(j, request)).collect();
    for (i, o) in outputs.iter().enumerate() {
        if let Some(other) = outputs[..i].iter().find(|p| p.is(o)) {
            return Err(JobError::invalid(format!(
                "{} {} and {} {} are the same file: one would replace the other; give each its own file",
                other.what,
                other.given.display(),
                o.what,
                o.given.display()
            )));
        }
        if let Some(input) = inputs.iter().find(|p| p.is(o)) {
            return Err(over_input(o, input));
        }
        if let Some(claim) = areas.iter().find_map(|a| a.claims(&o.real)) {
            return Err(JobError::invalid(format!(
                "{} {} is {claim}, which the render writes: choose another {} file",
                o.what,
                o.given.display(),
                o.what
            )));
        }
    }
    let ours: Vec<&Path> = areas.iter().map(|a| a.out.as_path()).collect();
    for o in &outputs {
        refuse_unwritable_kind(o)?;
        refuse_in_another_render(&o.what, &o.given, &o.real, &ours)?;
    }
    for a in &areas {
        refuse_in_another_render("--out", &a.given, &a.out, &ours)?;
        // Found now, not when the first checkpoint is due after frames are written.
        let taken = std::fs::symlink_metadata(&a.checkpoints).is_ok_and(|m| !m.is_dir());
        if request.checkpoint_every.is_some() && taken {
            return Err(JobError::invalid(format!(
                "--checkpoint-every writes its checkpoints into {}, which is a file, not a folder: move it or choose another --out",
                checkpoint::folder(&a.given).display()
            )));
        }
    }
    for input in &inputs {
        for area in &areas {
            check_input(input, area, request)?;
        }
    }
    Ok(())
}

/// An output is put in place by a rename (`atomic`), which replaces whatever is at its name: a
/// device or a FIFO would become a plain file, and a symbolic link would be replaced, not
/// written through. Refused before any work, naming the fix.
fn refuse_unwritable_kind(o: &Named) -> Result<(), JobError> {
    let Ok(meta) = std::fs::symlink_metadata(&o.given) else {
        return Ok(());
    };
    if meta.file_type().is_symlink() {
        return Err(JobError::invalid(format!(
            "{} {} is a symbolic link (to {}): splash renames its finished files into place, which would replace the link; name the file itself",
            o.what,
            o.given.display(),
            o.real.display()
        )));
    }
    match crate::output::atomic::special_kind(&meta) {
        None => Ok(()),
        Some(kind) => Err(JobError::invalid(format!(
            "{} {} is {kind}, not a regular file: splash writes whole files and renames them into place; name a file",
            o.what,
            o.given.display()
        ))),
    }
}

/// One render owns its folder: refuse `real` (resolved; `given` for messages) inside a folder
/// another render holds (its lock file is there: rendering, or killed), and a file that would
/// replace a finished render's own (its `render.json`, a frame, a checkpoint). Folders of this
/// call (`ours`) are the [`Area`]s' business.
fn refuse_in_another_render(
    what: &str,
    given: &Path,
    real: &Path,
    ours: &[&Path],
) -> Result<(), JobError> {
    for dir in real.ancestors().skip(1) {
        if ours.contains(&dir) {
            return Ok(());
        }
        if std::fs::symlink_metadata(dir.join(lock::FILE_NAME)).is_ok() {
            return Err(JobError::invalid(format!(
                "{what} {} is inside {}, the output folder of another render (it holds {}): one render owns its folder; choose a path outside it",
                given.display(),
                dir.display(),
                lock::FILE_NAME
            )));
        }
    }
    let Some(parent) = real.parent() else {
        return Ok(());
    };
    let name = real.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let own = |dir: &Path| dir.join(manifest::FILE_NAME).is_file();
    let replaces =
        if own(parent) && (name == manifest::FILE_NAME || frame_index(name, "png").is_some()) {
            Some(parent)
        } else {
            // Anything in (or being) a render's checkpoint folder, which resuming reads whole.
            real.ancestors()
                .filter_map(|d| Some((d, d.parent()?)))
                .find(|(d, p)| own(p) && checkpoint::folder(p) == *d)
                .map(|(_, p)| p)
        };
    match replaces {
        Some(dir) => Err(JobError::invalid(format!(
            "{what} {} would replace a file of the render in {} (its {}, frames and checkpoints are its own): choose another file",
            given.display(),
            dir.display(),
            manifest::FILE_NAME
        ))),
        None => Ok(()),
    }
}

/// Refuse writing `output` (a flag and its path) over one of `inputs` (each named in words),
/// as `compare --diff` must not replace the images it compares.
pub fn refuse_over_inputs(output: (&str, &Path), inputs: &[(&str, &Path)]) -> Result<(), JobError> {
    let o = Named::new(output.0, output.1);
    match inputs
        .iter()
        .map(|(w, p)| Named::new(w, p))
        .find(|i| i.is(&o))
    {
        Some(input) => Err(over_input(&o, &input)),
        None => Ok(()),
    }
}

fn over_input(o: &Named, input: &Named) -> JobError {
    JobError::invalid(format!(
        "{} {} is {} {}: writing it would replace that file; choose another {} file",
        o.what,
        o.given.display(),
        input.what,
        input.given.display(),
        o.what
    ))
}

/// An input in a render's way. `--from-checkpoint` may sit in the render's own checkpoint
/// folder (a resumed job array part) unless this run prunes it away.
fn check_input(input: &Named, area: &Area, request: &Request) -> Result<(), JobError> {
    let Some(claim) = area.claims(&input.real) else {
        return Ok(());
    };
    if input.what == FROM_CHECKPOINT && matches!(claim, Claim::Checkpoints(_)) {
        if !area.prunes {
            return Ok(());
        }
        return Err(JobError::invalid(format!(
            "{FROM_CHECKPOINT} {} is {claim}, where --keep-checkpoints {} prunes it once newer ones are written: copy it elsewhere first or add --keep-checkpoints 0",
            input.given.display(),
            request.keep_checkpoints
        )));
    }
    Err(JobError::invalid(format!(
        "{} {} is {claim}, which the render writes: move it or choose another {}",
        input.what,
        input.given.display(),
        claim.flag()
    )))
}

const FROM_CHECKPOINT: &str = "--from-checkpoint";

/// A file named on the command line: how messages name it, as given, and as resolved.
struct Named {
    what: String,
    given: PathBuf,
    real: PathBuf,
    /// Device and inode of a file that exists, so hard links and bind mounts compare equal.
    id: Option<(u64, u64)>,
}

impl Named {
    fn new(what: &str, given: &Path) -> Named {
        let real = resolve(given);
        let id = std::fs::metadata(&real).ok().and_then(|m| file_id(&m));
        Named {
            what: what.into(),
            given: given.to_path_buf(),
            real,
            id,
        }
    }

    fn is(&self, other: &Named) -> bool {
        self.real == other.real || (self.id.is_some() && self.id == other.id)
    }
}

/// A scene's named output files (the particle folder is an [`Area`]).
fn outputs(files: &Files) -> Vec<Named> {
    [
        ("--video", &files.video),
        ("--apng", &files.apng),
        ("--contact-sheet", &files.contact_sheet),
        ("--metrics", &files.metrics),
    ]
    .into_iter()
    .filter_map(|(what, p)| p.as_deref().map(|p| Named::new(what, p)))
    .collect()
}

/// The scene files (not built-in names) and `--from-checkpoint`.
fn inputs(request: &Request) -> Vec<Named> {
    let builtin = |s: &str| {
        scene::BUILTIN.iter().any(|b| b.0 == s) || scene::RENAMED.iter().any(|r| r.0 == s)
    };
    let scenes = request
        .scenes
        .iter()
        .filter(|s| !builtin(s))
        .map(|s| Named::new("the scene file", Path::new(s)));
    let from = request
        .from_checkpoint
        .as_deref()
        .map(|p| Named::new(FROM_CHECKPOINT, p));
    scenes.chain(from).collect()
}

/// What one scene's render writes besides its named outputs, resolved.
struct Area {
    out: PathBuf,
    /// `--out` as given, for messages.
    given: PathBuf,
    checkpoints: PathBuf,
    /// Whether this run deletes older checkpoints (`--checkpoint-every` with a nonzero
    /// `--keep-checkpoints`).
    prunes: bool,
    selection: Selection,
    particles: Option<(PathBuf, PathBuf)>,
    format: ExportFormat,
}

/// Which of a render's own files a path is.
#[derive(Debug)]
enum Claim {
    Folder(&'static str, PathBuf),
    Frame(u64, PathBuf),
    Particles(String, PathBuf),
    Lock(PathBuf),
    Manifest(PathBuf),
    Checkpoints(PathBuf),
}

impl Claim {
    /// The flag that moves the render's file elsewhere.
    fn flag(&self) -> &'static str {
        match self {
            Claim::Folder(flag, _) => flag,
            Claim::Particles(..) => "--export-particles",
            _ => "--out",
        }
    }
}

impl std::fmt::Display for Claim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Claim::Folder(flag, dir) => write!(f, "the {flag} folder {}", dir.display()),
            Claim::Frame(i, out) => write!(f, "frame {i} of --out {}", out.display()),
            Claim::Particles(name, dir) => {
                write!(
                    f,
                    "particle file {name} of --export-particles {}",
                    dir.display()
                )
            }
            Claim::Lock(out) => write!(f, "the lock file of --out {}", out.display()),
            Claim::Manifest(out) => {
                write!(f, "the {} of --out {}", manifest::FILE_NAME, out.display())
            }
            Claim::Checkpoints(out) => {
                write!(f, "in the checkpoint folder of --out {}", out.display())
            }
        }
    }
}

impl Area {
    fn of(job: &Job, request: &Request) -> Area {
        Area {
            out: resolve(&job.out),
            given: job.out.clone(),
            checkpoints: resolve(&checkpoint::folder(&job.out)),
            prunes: request.checkpoint_every.is_some() && request.keep_checkpoints > 0,
            selection: job.selection,
            particles: job
                .files
                .export_particles
                .as_ref()
                .map(|d| (resolve(d), d.clone())),
            format: request.export_format,
        }
    }

    /// Which of this render's files `real` (resolved) is, if any.
    fn claims(&self, real: &Path) -> Option<Claim> {
        let out = || self.given.clone();
        if real == self.out {
            return Some(Claim::Folder("--out", out()));
        }
        if real.starts_with(&self.checkpoints) {
            return Some(Claim::Checkpoints(out()));
        }
        let (dir, name) = (real.parent()?, real.file_name()?.to_str()?);
        if dir == self.out && (name == lock::FILE_NAME || name.starts_with(lock::PART_PREFIX)) {
            return Some(Claim::Lock(out()));
        }
        if dir == self.out && name == manifest::FILE_NAME {
            return Some(Claim::Manifest(out()));
        }
        if let Some(i) = frame_index(name, "png").filter(|_| dir == self.out)
            && self.selection.contains(i)
        {
            return Some(Claim::Frame(i, out()));
        }
        let (real_dir, given_dir) = self.particles.as_ref()?;
        if real == real_dir {
            return Some(Claim::Folder("--export-particles", given_dir.clone()));
        }
        let exts: &[&str] = match self.format {
            ExportFormat::Csv => &["csv"],
            ExportFormat::Vtk => &["vtk"],
            ExportFormat::Both => &["csv", "vtk"],
        };
        exts.iter()
            .filter_map(|ext| frame_index(name, ext))
            .find(|&i| dir == real_dir && self.selection.contains(i))
            .map(|_| Claim::Particles(name.into(), given_dir.clone()))
    }
}

/// `N` of a file named exactly as frame `N`'s with this extension (`frame_00001.png`), the
/// names `png::frame_name` and the particle export give.
fn frame_index(name: &str, ext: &str) -> Option<u64> {
    let digits = name
        .strip_prefix("frame_")?
        .strip_suffix(ext)?
        .strip_suffix('.')?;
    let i: u64 = digits.parse().ok()?;
    let canonical = png::frame_name(i).replace(".png", &format!(".{ext}"));
    (canonical == name).then_some(i)
}

/// `path` as the file system will take it when a file is written there: absolute, every
/// symlink followed (a dangling one too: it is where the file would go), `..` applied to the
/// folder it then names, and the parts that do not exist yet kept as written.
pub fn resolve(path: &Path) -> PathBuf {
    resolve_from(path, 0)
}

fn resolve_from(path: &Path, links: usize) -> PathBuf {
    // The working folder, as the OS reports it, has no symlinks left in it.
    let mut real = match path.is_absolute() {
        true => PathBuf::new(),
        false => std::env::current_dir().unwrap_or_default(),
    };
    for part in path.components() {
        match part {
            Component::Prefix(_) | Component::RootDir => real.push(part),
            Component::CurDir => {}
            Component::ParentDir => {
                real.pop();
            }
            Component::Normal(name) => {
                real.push(name);
                let link =
                    std::fs::symlink_metadata(&real).is_ok_and(|m| m.file_type().is_symlink());
                if let (true, Ok(target)) = (link && links < MAX_LINKS, std::fs::read_link(&real)) {
                    real.pop();
                    real = resolve_from(&real.join(target), links + 1);
                }
            }
        }
    }
    real
}

/// Device and inode, where the platform has them.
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

    #[cfg(unix)]
    #[test]
    fn links_dots_and_missing_parts_resolve_to_where_the_file_lands() {
        let dir = tempfile::tempdir().unwrap();
        let root = resolve(dir.path());
        std::fs::create_dir(root.join("real")).unwrap();
        std::os::unix::fs::symlink(root.join("real"), root.join("link")).unwrap();
        std::os::unix::fs::symlink(root.join("real/target"), root.join("dangling")).unwrap();
        assert_eq!(resolve(&root.join("link/a.png")), root.join("real/a.png"));
        assert_eq!(
            resolve(&root.join("new/deeper/../../link/./b")),
            root.join("real/b")
        );
        assert_eq!(resolve(&root.join("link/../x")), root.join("x"));
        assert_eq!(resolve(&root.join("dangling")), root.join("real/target"));
        std::os::unix::fs::symlink(root.join("loop"), root.join("loop")).unwrap();
        // A loop ends instead of recursing for ever.
        let _ = resolve(&root.join("loop/x"));
    }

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
    fn an_output_over_an_input_names_both() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.png");
        std::fs::write(&a, b"x").unwrap();
        let via_dots = dir.path().join("sub/../a.png");
        let e = refuse_over_inputs(("--diff", &via_dots), &[("the expected image", &a)])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--diff") && e.contains("the expected image"),
            "{e}"
        );
        let other = dir.path().join("d.png");
        assert!(refuse_over_inputs(("--diff", &other), &[("the expected image", &a)]).is_ok());
    }
}
