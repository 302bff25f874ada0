//! Jobs, from a request to the files on disk; this file names the parts and re-exports what the
//! command line, tests and benches use. A `render` command's options are plain data
//! ([`request`], no command-line types), checked and planned before any work ([`plan`], with
//! [`paths`] refusing files that clobber one another, [`files`] listing every file a run writes
//! and [`lock`] keeping one render per folder); its sinks are built in one place ([`sinks`]),
//! it resumes from a checkpoint ([`resume`]), runs frame by frame ([`run`]) and is reported
//! ([`report`]); [`execute`] is the whole call, [`error`] how it fails.
//!
//! The command line only fills a [`Request`] and maps the [`Outcome`] or [`JobError`] to an exit
//! code; tests and benches call [`render`] (one scene into any sink) directly.
//!
//! The files here import one another without a circle, which a test below checks by reading
//! them: errors sit in [`error`], the list of files in [`files`], a helper lives with the type
//! it serves, and a checker takes the plain data it checks, not the planner's output.

pub mod assemble;
pub mod error;
pub mod execute;
pub mod files;
pub mod lock;
pub mod manifest;
pub mod part;
pub mod paths;
pub mod plan;
pub mod read_lock;
pub mod report;
pub mod request;
pub mod resume;
pub mod run;
pub mod selection;
pub mod simulate;
pub mod sinks;
pub mod stop;
pub mod sweep;

pub use error::{JobError, RunError};
pub use execute::execute;
pub use files::Files;
pub use part::{Part, PartSpec};
pub use report::RunReport;
pub use request::{Overrides, Request, Show, VariantSpec};
pub use run::{CheckpointPlan, RunOptions, render};
pub use selection::Selection;
pub use stop::{OnSignal, Stop};

/// How a request ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Every scene rendered.
    Done,
    /// A stop request (a signal) ended it early; what is written is complete.
    Interrupted,
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;
    use std::path::{Path, PathBuf};
    use std::sync::Arc;

    use super::files::{Folders, Kind, Owned};
    use super::*;
    use crate::output::diagnostics::ExportFormat;

    /// A file's code as it is built: its test module cut (tests may import what they like),
    /// and its `//` comments, whose doc links (`[`super::plan`]`) import nothing.
    fn code(text: &str) -> String {
        let text = text
            .find("#[cfg(test)]\nmod tests")
            .map_or(text, |i| &text[..i]);
        text.lines()
            .map(|line| {
                let mut quoted = false;
                let mut prev = ' ';
                for (i, c) in line.char_indices() {
                    if c == '"' && prev != '\\' {
                        quoted = !quoted;
                    }
                    if !quoted && line[i..].starts_with("//") {
                        return &line[..i];
                    }
                    prev = c;
                }
                line
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// The first segment of every path that follows `prefix` in `code`, in every form used:
    /// `use super::x;`, `use super::{a, b::C};`, `super::x::f()` in code, `crate::job::x`.
    fn heads_after(code: &str, prefix: &str) -> Vec<String> {
        let mut heads = Vec::new();
        let mut at = 0;
        while let Some(i) = code[at..].find(prefix) {
            let start = at + i;
            at = start + prefix.len();
            // Not the middle of a longer path or name (`super::super::`, `my_super::`).
            let before = code[..start].chars().next_back();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                continue;
            }
            heads.extend(path_heads(&code[at..]));
        }
        heads
    }

    /// The first identifier of a path's tail, or of each item of a `{…}` group.
    fn path_heads(tail: &str) -> Vec<String> {
        let tail = tail.trim_start();
        let Some(group) = tail.strip_prefix('{') else {
            let id: String = tail
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == '*')
                .collect();
            return vec![id];
        };
        let (mut depth, mut items, mut item) = (0, Vec::new(), String::new());
        for c in group.chars() {
            match c {
                '{' => depth += 1,
                '}' if depth == 0 => break,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    items.push(std::mem::take(&mut item));
                    continue;
                }
                _ => {}
            }
            item.push(c);
        }
        items.push(item);
        items
            .iter()
            .filter(|i| !i.trim().is_empty())
            .flat_map(|i| path_heads(i))
            .collect()
    }

    /// `name` of `mod.rs`'s `pub use file::{name, …}` lines → `file`: a child that imports
    /// `super::Selection` depends on `selection.rs`, not on `mod.rs`.
    fn re_exports(code: &str) -> BTreeMap<String, String> {
        let mut names = BTreeMap::new();
        for line in code.lines() {
            let Some(path) = line.trim().strip_prefix("pub use ") else {
                continue;
            };
            let path = path.trim_end_matches(';');
            let Some((file, items)) = path.split_once("::") else {
                continue;
            };
            let items = items.trim_start_matches('{').trim_end_matches('}');
            for item in items.split(',') {
                let item = item.rsplit(" as ").next().unwrap_or(item);
                let name = item.rsplit("::").next().unwrap_or(item).trim();
                names.insert(name.to_string(), file.to_string());
            }
        }
        names
    }

    /// src/job's import graph: file → the files it imports (`mod` for items of mod.rs itself).
    fn import_graph() -> BTreeMap<String, Vec<String>> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/job");
        let mut sources = BTreeMap::new();
        for e in std::fs::read_dir(&dir).unwrap() {
            let path = e.unwrap().path();
            if path.extension().is_some_and(|x| x == "rs") {
                let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
                sources.insert(stem, code(&std::fs::read_to_string(&path).unwrap()));
            }
        }
        let root = sources.remove("mod").expect("src/job/mod.rs");
        let exported = re_exports(&root);
        let mut graph: BTreeMap<String, Vec<String>> = BTreeMap::new();
        for (file, code) in &sources {
            let mut to: Vec<String> = ["super::", "crate::job::"]
                .iter()
                .flat_map(|p| heads_after(code, p))
                .filter(|h| !h.is_empty() && h != "super")
                .map(|h| match () {
                    _ if sources.contains_key(&h) => h,
                    _ if exported.contains_key(&h) => exported[&h].clone(),
                    // `Outcome`, `self`, `*`: mod.rs itself.
                    _ => "mod".to_string(),
                })
                .filter(|to| to != file)
                .collect();
            to.sort();
            to.dedup();
            graph.insert(file.clone(), to);
        }
        // mod.rs names its children bare (`plan::plan`); its `pub mod` and `pub use` lines
        // only name them, its other code would use them.
        let body: String = root
            .lines()
            .filter(|l| !(l.starts_with("pub mod ") || l.starts_with("pub use ")))
            .collect::<Vec<_>>()
            .join("\n");
        let mut to: Vec<String> = sources
            .keys()
            .filter(|s| !heads_after(&body, &format!("{s}::")).is_empty())
            .cloned()
            .collect();
        to.extend(heads_after(&body, "crate::job::"));
        to.sort();
        to.dedup();
        graph.insert("mod".into(), to);
        graph
    }

    /// A cycle of `graph` as `a -> b -> … -> a`, if it has one.
    fn cycle(graph: &BTreeMap<String, Vec<String>>) -> Option<String> {
        fn visit<'a>(
            node: &'a str,
            graph: &'a BTreeMap<String, Vec<String>>,
            done: &mut Vec<&'a str>,
            path: &mut Vec<&'a str>,
        ) -> Option<String> {
            if let Some(i) = path.iter().position(|n| *n == node) {
                let mut c = path[i..].to_vec();
                c.push(node);
                return Some(c.join(" -> "));
            }
            if done.contains(&node) {
                return None;
            }
            path.push(node);
            for next in graph.get(node).into_iter().flatten() {
                if let Some(c) = visit(next, graph, done, path) {
                    return Some(c);
                }
            }
            path.pop();
            done.push(node);
            None
        }
        let mut done = Vec::new();
        graph
            .keys()
            .find_map(|n| visit(n, graph, &mut done, &mut Vec::new()))
    }

    #[test]
    fn the_import_parser_sees_every_form_and_the_cycle_finder_finds_one() {
        let text = "use super::{a, b::{C, D}};\nuse super::c::{self, E};\n\
                    fn f() { super::d::g(); crate::job::e::H; x_super::no; }\n\
                    /// [`super::doc`] is a link\nlet s = \"// not a comment\"; super::f::i(); // super::tail\n\
                    #[cfg(test)]\nmod tests { use super::*; super::test_only::x(); }";
        let code = code(text);
        let mut heads = heads_after(&code, "super::");
        heads.extend(heads_after(&code, "crate::job::"));
        assert_eq!(heads, ["a", "b", "c", "d", "f", "e"]);
        let graph = |edges: &[(&str, &str)]| {
            let mut g: BTreeMap<String, Vec<String>> = BTreeMap::new();
            for (a, b) in edges {
                g.entry(a.to_string()).or_default().push(b.to_string());
            }
            g
        };
        assert_eq!(
            cycle(&graph(&[("a", "b"), ("b", "c"), ("c", "a")])).as_deref(),
            Some("a -> b -> c -> a")
        );
        assert_eq!(cycle(&graph(&[("a", "b"), ("a", "c"), ("b", "c")])), None);
    }

    #[test]
    fn the_files_of_job_import_one_another_without_a_circle() {
        let graph = import_graph();
        for (file, to) in &graph {
            eprintln!("{file} -> {}", to.join(", "));
        }
        // The parser found the imports it must (a grouped use, a path in code, a re-export).
        assert!(graph["plan"].contains(&"lock".to_string()), "{graph:?}");
        assert!(graph["assemble"].contains(&"run".to_string()), "{graph:?}");
        assert!(graph["simulate"].contains(&"mod".to_string()), "{graph:?}");
        if let Some(c) = cycle(&graph) {
            panic!("src/job imports in a circle: {c}");
        }
    }

    /// Every path under `dir`, folders included.
    fn walk(dir: &Path, found: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let path = e.unwrap().path();
            let folder = std::fs::symlink_metadata(&path).unwrap().is_dir();
            found.push(path.clone());
            if folder {
                walk(&path, found);
            }
        }
    }

    /// The entry of the list `path` is for the render of `job` (out, frames, files), if any.
    fn listed(
        job: &(PathBuf, Selection, Files),
        format: ExportFormat,
        path: &Path,
    ) -> Option<Kind> {
        let (out, selection, files) = job;
        if let Some((kind, _)) = files
            .named()
            .find(|(k, p)| *p == path && *k != Kind::Particles)
        {
            return Some(kind);
        }
        let checkpoints = crate::checkpoint::folder(out);
        Folders {
            out,
            checkpoints: &checkpoints,
            selection: *selection,
            particles: files.export_particles.as_deref().map(|d| (d, format)),
        }
        .owns(path)
        .map(Owned::kind)
    }

    /// A tiny render with every output on, and a part with its own: every path found in the
    /// folders while they are locked and once they are rendered is one the list names, and
    /// every entry of the list is met.
    #[test]
    fn every_file_a_run_writes_is_on_the_list() {
        let dir = tempfile::tempdir().unwrap();
        let root = paths::resolve(dir.path());
        let video =
            crate::output::video::check_ffmpeg(&crate::output::video::ffmpeg_program().unwrap());
        if let Err(e) = &video {
            let require = std::env::var("SPLASH_REQUIRE").unwrap_or_default();
            assert!(
                !require.split(',').any(|t| t.trim() == "ffmpeg"),
                "SPLASH_REQUIRE names ffmpeg: {e}"
            );
            eprintln!("note: {e}; --video is left out of this test");
        }
        let format = ExportFormat::Both;
        let whole = Request {
            scenes: vec!["sph-falling-square".into()],
            out: root.join("whole"),
            overrides: Overrides {
                frames: Some(3),
                width: Some(32),
                height: Some(32),
                ..Default::default()
            },
            files: Files {
                video: video.is_ok().then(|| root.join("v.mp4")),
                apng: Some(root.join("a.png")),
                contact_sheet: Some(root.join("sheet.png")),
                metrics: Some(root.join("m.jsonl")),
                export_particles: Some(root.join("particles")),
            },
            export_format: format,
            sheet_frames: 4,
            every: 1,
            checkpoint_every: Some(1),
            show: Show {
                quiet: true,
                ..Default::default()
            },
            ..Default::default()
        };
        let part = Request {
            out: root.join("parts"),
            files: Files {
                metrics: Some(root.join("pm.jsonl")),
                export_particles: Some(root.join("part-particles")),
                ..Default::default()
            },
            part: Some(PartSpec::Fixed { index: 0, count: 2 }),
            ..whole.clone()
        };
        let stop = Arc::new(Stop::default());
        let mut jobs = Vec::new();
        let mut met = Vec::new();
        let mut check = |jobs: &[(PathBuf, Selection, Files)], when: &str| {
            let mut found = Vec::new();
            walk(&root, &mut found);
            for path in found {
                let kind = jobs.iter().find_map(|j| listed(j, format, &path));
                let Some(kind) = kind else {
                    panic!(
                        "{when}: the run wrote {}, which job::files does not list",
                        path.display()
                    );
                };
                met.push(kind);
            }
        };
        for request in [&whole, &part] {
            let planned = plan::plan(request).unwrap();
            jobs.extend(
                planned
                    .jobs
                    .iter()
                    .map(|j| (j.out.clone(), j.selection, j.files.clone())),
            );
            check(&jobs, "planned, its folder locked");
            drop(planned);
            assert_eq!(execute(request, &stop).unwrap(), Outcome::Done);
            check(&jobs, "rendered");
        }
        let missed: Vec<Kind> = Kind::ALL
            .into_iter()
            .filter(|k| !met.contains(k) && (video.is_ok() || *k != Kind::Video))
            .collect();
        assert!(missed.is_empty(), "no file of {missed:?} was written");
    }
}
