//! Which file of a call would destroy another: every path is resolved as the file system will
//! see it when written (symlinks followed, `..` applied, a path not there yet through its
//! nearest existing folder), then an output is refused when it is an input (a scene file,
//! `--from-checkpoint`), another output, or a file a render writes itself (its frames, its
//! checkpoint folder, its particle files, its lock); and an input is refused when a render would
//! write over it. All scenes of a call are checked together, before any work. `splash
//! assemble`'s files ([`check_assemble`]), `compare --diff` and `bench --out`'s files
//! ([`check_files`]) go through the same refusals: each ends in one decision, `refuse_write`.

use std::path::{Component, Path, PathBuf};

use super::error::JobError;
use super::files::{self, Files, Folders, Kind, Owned};
use super::lock::file_id;
use super::request::Request;
use super::selection::Selection;
use crate::checkpoint;
use crate::output::diagnostics::ExportFormat;
use crate::scene;

/// Symlinks followed in a row before a path is taken as it stands (a loop, or a chain longer
/// than the kernel would follow).
const MAX_LINKS: usize = 40;

/// What one scene of a call writes: its folder, the frames it writes there, and its files (as
/// the plan names them for the scene).
#[derive(Debug, Clone, Copy)]
pub struct Target<'a> {
    pub out: &'a Path,
    pub selection: Selection,
    pub files: &'a Files,
}

/// Two outputs of one call that are one file.
fn same_file(first: &Named, second: &Named) -> JobError {
    JobError::invalid(format!(
        "{} {} and {} {} are the same file: one would replace the other; give each its own file",
        first.what,
        first.given.display(),
        second.what,
        second.given.display()
    ))
}

/// Refuse a request whose files clobber one another; see the module documentation.
pub fn check(request: &Request, targets: &[Target]) -> Result<(), JobError> {
    let outputs: Vec<Named> = targets.iter().flat_map(|t| outputs(t.files)).collect();
    let inputs = inputs(request);
    let areas: Vec<Area> = targets.iter().map(|t| Area::of(t, request)).collect();
    let ours: Vec<&Path> = areas.iter().map(|a| a.out.as_path()).collect();
    for (i, o) in outputs.iter().enumerate() {
        if let Some(other) = outputs[..i].iter().find(|p| p.is(o)) {
            return Err(same_file(other, o));
        }
        if let Some((area, owned)) = areas.iter().find_map(|a| Some((a, a.claims(&o.real)?))) {
            return Err(JobError::invalid(format!(
                "{} {} is {}, which the render writes: choose another {} file",
                o.what,
                o.given.display(),
                area.describe(owned, &o.real),
                o.what
            )));
        }
        refuse_write(o, &inputs, &ours)?;
    }
    for a in &areas {
        refuse_in_another_render("--out", &a.given, &a.out, &ours)?;
        refuse_linked_checkpoints(a, &ours)?;
        refuse_special_frames(&a.out, &a.given, a.selection, &["png"], "--out")?;
        if let Some((real, given)) = &a.particles {
            // The folder itself may be another render's (a file inside it is what is written).
            refuse_in_another_render("--export-particles", given, &real.join("frame.csv"), &ours)?;
            refuse_special_frames(
                real,
                given,
                a.selection,
                &["csv", "vtk"],
                "--export-particles",
            )?;
        }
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

/// Refuse the files `splash assemble DIR` would write (`--video`, `--apng`,
/// `--contact-sheet`) where `render` would refuse them: one over another, over a file of
/// `dir`'s render (any frame name, its `render.json`, its lock or claims, its checkpoints: the
/// inputs it reads, a hard link to a frame included), a symbolic link or a special file, and a
/// file inside a folder another render holds or of another finished render.
pub fn check_assemble(dir: &Path, selection: Selection, files: &Files) -> Result<(), JobError> {
    let outputs: Vec<Named> = files
        .whole()
        .map(|(kind, p)| Named::new(kind.flag(), p))
        .collect();
    let out = resolve(dir);
    let checkpoints = resolve(&checkpoint::folder(dir));
    let folders = Folders {
        out: &out,
        checkpoints: &checkpoints,
        selection,
        particles: None,
    };
    for (i, o) in outputs.iter().enumerate() {
        if let Some(other) = outputs[..i].iter().find(|p| p.is(o)) {
            return Err(same_file(other, o));
        }
        let name = o.real.file_name().and_then(|n| n.to_str()).unwrap_or("");
        // Any frame name in the folder, not only the selection's: a frame left there is no
        // file to write over either.
        let reserved = (o.real.parent() == Some(out.as_path()))
            .then(|| files::reserved(name))
            .flatten();
        let owned = folders.owns(&o.real).map(|owned| owned.kind()).or(reserved);
        if let Some(kind) = owned {
            let what = match kind {
                Kind::Frame => "frame".to_string(),
                Kind::Checkpoints if o.real == checkpoints => "checkpoint folder".to_string(),
                Kind::Checkpoints => "checkpoint".to_string(),
                Kind::Manifest if name.starts_with(files::PART_RECORD_PREFIX) => {
                    "record of a finished run".to_string()
                }
                Kind::Manifest => files::MANIFEST.to_string(),
                _ if o.real == out => "folder".to_string(),
                _ => "file".to_string(),
            };
            return Err(JobError::invalid(format!(
                "{} {} would replace the render's own {what} in {}: write it elsewhere",
                o.what,
                o.given.display(),
                dir.display()
            )));
        }
        if let Some(index) = o.id.and_then(|id| frame_with_id(dir, selection, id)) {
            return Err(JobError::invalid(format!(
                "{} {} is frame {index} of {} (a hard link to it), which assemble reads: writing it would replace that frame; choose another {} file",
                o.what,
                o.given.display(),
                dir.display(),
                o.what
            )));
        }
        refuse_write(o, &[], &[out.as_path()])?;
    }
    Ok(())
}

/// Refuse the files a command other than `render` and `assemble` writes where it was told to
/// (`compare --diff`, `bench --out`'s tables and plots), as `render` refuses its own: one over
/// another, over one of `inputs` (each a flag or words, and a path), a symbolic link or a
/// special file, and a file inside a folder another render holds or of a finished render.
/// `own`: a folder the command locks for itself (`bench --out`), whose lock is no other's.
pub fn check_files(
    outputs: &[(&str, &Path)],
    inputs: &[(&str, &Path)],
    own: Option<&Path>,
) -> Result<(), JobError> {
    let outputs: Vec<Named> = outputs.iter().map(|(w, p)| Named::new(w, p)).collect();
    let inputs: Vec<Named> = inputs.iter().map(|(w, p)| Named::new(w, p)).collect();
    let own = own.map(resolve);
    let ours: Vec<&Path> = own.iter().map(PathBuf::as_path).collect();
    for (i, o) in outputs.iter().enumerate() {
        if let Some(other) = outputs[..i].iter().find(|p| p.is(o)) {
            return Err(same_file(other, o));
        }
        refuse_write(o, &inputs, &ours)?;
    }
    Ok(())
}

/// The one decision every command makes for a file it writes where it was told to, after its
/// own folders' rules: not one of `inputs`, not a link or a special file, and not inside a
/// render's folder other than `ours`.
fn refuse_write(o: &Named, inputs: &[Named], ours: &[&Path]) -> Result<(), JobError> {
    if let Some(input) = inputs.iter().find(|p| p.is(o)) {
        return Err(over_input(o, input));
    }
    refuse_unwritable_kind(o)?;
    refuse_in_another_render(&o.what, &o.given, &o.real, ours)
}

/// The frame of `selection` in `dir` that is the file `id` (device and inode), if one is.
fn frame_with_id(dir: &Path, selection: Selection, id: (u64, u64)) -> Option<u64> {
    (0..selection.count()).map(|k| selection.nth(k)).find(|&i| {
        std::fs::symlink_metadata(dir.join(crate::output::png::frame_name(i)))
            .ok()
            .and_then(|m| file_id(&m))
            == Some(id)
    })
}

/// A folder, FIFO, socket or device at the name of a frame this run writes into `dir` (its
/// PNG, or its particle file with one of `exts`): the frame's rename would fail on it after
/// the frames before it were written. Found in one listing of `dir`, before any work. (A
/// symbolic link there is replaced, not written through: no harm.)
fn refuse_special_frames(
    dir: &Path,
    given: &Path,
    selection: Selection,
    exts: &[&str],
    flag: &str,
) -> Result<(), JobError> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries.filter_map(|e| e.ok()) {
        let name = e.file_name().to_string_lossy().into_owned();
        let ours = exts
            .iter()
            .find_map(|ext| files::frame_index(&name, ext))
            .is_some_and(|i| selection.contains(i));
        let Ok(meta) = std::fs::symlink_metadata(e.path()) else {
            continue;
        };
        if !ours || meta.is_file() || meta.file_type().is_symlink() {
            continue;
        }
        let kind = crate::output::atomic::special_kind(&meta).unwrap_or("not a regular file");
        return Err(JobError::invalid(format!(
            "{} is {kind}, where this run writes a frame of {flag} {}: remove it or choose another {flag}",
            given.join(&name).display(),
            given.display()
        )));
    }
    Ok(())
}

/// `OUT/checkpoints` as a symbolic link (checkpoints kept on another disk) must lead to a
/// folder of this render's alone: splash deletes the checkpoints there that are not of this
/// render and writes its own, so a link to another render's checkpoint folder, or into a folder
/// another render holds, would have it delete and replace that render's. Refused before any
/// work, whether or not this run writes checkpoints; so is a link to nothing.
fn refuse_linked_checkpoints(a: &Area, ours: &[&Path]) -> Result<(), JobError> {
    let folder = checkpoint::folder(&a.given);
    if !std::fs::symlink_metadata(&folder).is_ok_and(|m| m.file_type().is_symlink()) {
        return Ok(());
    }
    let target = &a.checkpoints;
    let linked = |why: String| {
        JobError::invalid(format!(
            "{} is a symbolic link to {}, {why}: splash deletes and writes checkpoints there; remove the link or choose another --out",
            folder.display(),
            target.display()
        ))
    };
    if !target.is_dir() {
        return Err(linked("which is not a folder".into()));
    }
    // Another output's checkpoint folder (a render's or a `simulate`'s, finished or not), or a
    // render's folder itself.
    if let Some(other) = target
        .parent()
        .filter(|p| *p != a.out && checkpoint::folder(p) == *target)
    {
        return Err(linked(format!(
            "the checkpoint folder of the output in {}",
            other.display()
        )));
    }
    if target.join(files::MANIFEST).exists() || target.join(files::LOCK).exists() {
        return Err(linked("the output folder of a render".into()));
    }
    refuse_in_another_render("--out", &folder, &target.join("checkpoint"), ours)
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
        if std::fs::symlink_metadata(dir.join(files::LOCK)).is_ok() {
            return Err(JobError::invalid(format!(
                "{what} {} is inside {}, the output folder of another render (it holds {}): one render owns its folder; choose a path outside it",
                given.display(),
                dir.display(),
                files::LOCK
            )));
        }
    }
    let Some(parent) = real.parent() else {
        return Ok(());
    };
    let name = real.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let own = |dir: &Path| dir.join(files::MANIFEST).is_file();
    // Any name the render keeps there: a frame, render.json, the records of its finished
    // runs, a lock or a claim (planting one would make the folder look locked).
    let replaces = if own(parent) && files::reserved(name).is_some() {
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
            "{what} {} would replace a file of the render in {} (its {}, frames, records and checkpoints are its own): choose another file",
            given.display(),
            dir.display(),
            files::MANIFEST
        ))),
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
    let Some(owned) = area.claims(&input.real) else {
        return Ok(());
    };
    let claim = area.describe(owned, &input.real);
    if input.what == FROM_CHECKPOINT && owned.kind() == Kind::Checkpoints {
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
        owned.kind().flag()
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

/// A scene's named output files, in the list's order (the particle folder is an [`Area`]).
fn outputs(files: &Files) -> Vec<Named> {
    files
        .named()
        .filter(|(kind, _)| *kind != Kind::Particles)
        .map(|(kind, p)| Named::new(kind.flag(), p))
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

impl Area {
    fn of(target: &Target, request: &Request) -> Area {
        Area {
            out: resolve(target.out),
            given: target.out.to_path_buf(),
            checkpoints: resolve(&checkpoint::folder(target.out)),
            prunes: request.checkpoint_every.is_some() && request.keep_checkpoints > 0,
            selection: target.selection,
            particles: target
                .files
                .export_particles
                .as_ref()
                .map(|d| (resolve(d), d.clone())),
            format: request.export_format,
        }
    }

    /// Which of this render's own files `real` (resolved) is, if any.
    fn claims(&self, real: &Path) -> Option<Owned> {
        Folders {
            out: &self.out,
            checkpoints: &self.checkpoints,
            selection: self.selection,
            particles: self
                .particles
                .as_ref()
                .map(|(d, _)| (d.as_path(), self.format)),
        }
        .owns(real)
    }

    /// `owned`, the file `real` is, in words, with the paths as given.
    fn describe(&self, owned: Owned, real: &Path) -> String {
        let out = self.given.display();
        let particles = || {
            self.particles
                .as_ref()
                .map_or(PathBuf::new(), |p| p.1.clone())
        };
        match owned {
            Owned::Folder(Kind::Particles) => {
                format!("the --export-particles folder {}", particles().display())
            }
            Owned::Folder(_) => format!("the --out folder {out}"),
            Owned::File(Kind::Frame, Some(i)) => format!("frame {i} of --out {out}"),
            Owned::File(Kind::Particles, _) => format!(
                "particle file {} of --export-particles {}",
                real.file_name().unwrap_or_default().to_string_lossy(),
                particles().display()
            ),
            Owned::File(Kind::Lock | Kind::PartClaim, _) => {
                format!("the lock file of --out {out}")
            }
            Owned::File(Kind::Manifest, _)
                if real.file_name().is_some_and(|n| {
                    n.to_string_lossy().starts_with(files::PART_RECORD_PREFIX)
                }) =>
            {
                format!("a record of a finished run of --out {out}")
            }
            Owned::File(Kind::Manifest, _) => format!("the {} of --out {out}", files::MANIFEST),
            // The checkpoint folder and everything in it: `owns` names no other file.
            Owned::File(..) => format!("in the checkpoint folder of --out {out}"),
        }
    }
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
    fn an_output_over_an_input_names_both() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.png");
        std::fs::write(&a, b"x").unwrap();
        let via_dots = dir.path().join("sub/../a.png");
        let e = check_files(
            &[("--diff", &via_dots)],
            &[("the expected image", &a)],
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("--diff") && e.contains("the expected image"),
            "{e}"
        );
        let other = dir.path().join("d.png");
        assert!(check_files(&[("--diff", &other)], &[("the expected image", &a)], None).is_ok());
    }
}
