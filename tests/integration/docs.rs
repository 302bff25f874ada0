//! The docs are true. Every shell line of README.md and of every page under docs/ runs (made
//! small, in a temporary folder) or is listed with why it is not; every relative link of those
//! pages and of scenes/README.md resolves; and scenes/README.md's key tables match what the
//! program accepts: every documented key takes its documented default, that default is what the
//! program uses without the key, documented ranges refuse a value just outside and accept one at
//! an inclusive edge, and every key the program reads is in a table. A command that fails, or a
//! table that says what the program does not do, fails this test, so the docs cannot drift from
//! the program unnoticed.

use crate::common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde_json::Value as Json;
use splash::scene::{BUILTIN, Scene, SceneError};

// ------------------------------------------------------------------------------------------
// The shell lines of README.md and docs/
// ------------------------------------------------------------------------------------------

/// Shell lines of the pages that are not run, each with why. A line not listed here must be a
/// `splash` command (or `cargo run --release -- …`), or a check of the source tree whose comment
/// says it prints `nothing`, and is run: a new command on any page is tested by default. Entries
/// are the line as written (its comment stripped), on whichever page it stands.
const NOT_RUN: &[(&str, &str)] = &[
    (
        "contrib/slurm/submit sph-emitter /shared/emitter 4 --frames 400",
        "needs a Slurm cluster: the slurm tests run it on a private one",
    ),
    (
        "for phase in simulate render assemble; do kubectl apply -f contrib/kubernetes/render.yaml -l splash-phase=$phase && kubectl wait --for=condition=complete --timeout=24h job/splash-$phase || break; done",
        "needs a Kubernetes cluster: the kubernetes tests run its command lines",
    ),
    (
        "cargo test --release",
        "the whole test suite, this test among it",
    ),
    (
        "sudo apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri",
        "installs system packages",
    ),
    ("sudo apt-get install ffmpeg", "installs system packages"),
    (
        "SPLASH_BLESS=1 cargo test --release --test integration goldens -- --nocapture",
        "rewrites the goldens",
    ),
    (
        "cargo test --release --test integration fuzz_scene",
        "a part of the test suite, which runs it",
    ),
    (
        "cargo test --release --test integration long_runs -- --ignored --nocapture",
        "every built-in scene for 100× its length: minutes",
    ),
    ("cargo bench --bench pipeline", "a benchmark, not a check"),
    (
        "SPLASH_BENCH_FRAMES=150 SPLASH_BENCH_LIQUID_QUICK=1 cargo bench --bench pipeline",
        "a benchmark, not a check",
    ),
    (
        "bash benches/surface-floor.sh",
        "a benchmark that builds splash three times, not a check",
    ),
    ("cargo bench --bench surface", "a benchmark, not a check"),
    ("cargo bench --bench png", "a benchmark, not a check"),
    ("cargo bench --bench sprites", "a benchmark, not a check"),
    ("cargo bench --bench sph", "a benchmark, not a check"),
    (
        "cargo bench --bench sph -- peers",
        "a benchmark, not a check",
    ),
    (
        "cargo bench --bench sph -- convergence",
        "a benchmark, not a check",
    ),
    (
        "cargo bench --bench sph -- accuracy",
        "a benchmark, not a check",
    ),
    (
        "cargo bench --bench sph -- peers3d",
        "a benchmark, not a check",
    ),
    (
        "cargo bench --bench sph -- roofline",
        "a benchmark, not a check",
    ),
    (
        "cargo bench --bench sph -- slab",
        "a benchmark, not a check",
    ),
    (
        "cargo bench --bench sph -- hydrostatic3d",
        "a benchmark, not a check",
    ),
    (
        "cargo run --release -p splash-peers",
        "builds salva2d, outside the default workspace members",
    ),
    (
        "cargo run --release -p splash-peers -- accuracy",
        "builds salva2d, outside the default workspace members",
    ),
    (
        "SPLASH_PEERS_PYTHON=venv/bin/python cargo run --release -p splash-peers -- dam-break",
        "needs a Python environment with SPlisHSPlasH",
    ),
    (
        "SPLASH_PEERS_PYTHON=venv/bin/python cargo run --release -p splash-peers -- dam-break-3d 37",
        "needs a Python environment with SPlisHSPlasH",
    ),
];

/// Frames, width and height every render of the docs is shrunk to: the command's scene, flags
/// and outputs stay; only its size and length change.
const SMALL: [(&str, &str); 3] = [("--frames", "3"), ("--width", "64"), ("--height", "36")];

/// The info strings of a fenced block whose lines are shell commands.
const SHELL_BLOCKS: [&str; 4] = ["sh", "bash", "console", "shell"];

/// How a line outside a shell block that is a command starts: such a line would escape this
/// test, so it is refused.
const COMMAND_STARTS: [&str; 4] = ["splash ", "cargo ", "sudo ", "$ "];

/// One command line of a page's shell code.
#[derive(Debug)]
struct Line {
    /// The page, relative to the repository root (`docs/parts.md`).
    page: String,
    /// 1-based line in the page.
    number: usize,
    /// The block it is in, counted in its page (commands of one block run in order in one
    /// folder).
    block: usize,
    /// As written, without its comment.
    text: String,
    /// Its comment, if any (`(exit N)` there gives the exit status the page promises).
    comment: String,
}

impl Line {
    /// `docs/parts.md line 12`, how every message names the line.
    fn at(&self) -> String {
        format!("{} line {}", self.page, self.number)
    }
}

/// The pages whose shell lines run: README.md and every `*.md` under docs/, at any depth,
/// relative to the repository root, in order.
fn pages() -> Vec<String> {
    fn walk(dir: &Path, root: &Path, out: &mut Vec<String>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, root, out);
            } else if path.extension().is_some_and(|e| e == "md") {
                let rel = path.strip_prefix(root).unwrap();
                out.push(rel.to_string_lossy().into_owned());
            }
        }
    }
    let root = common::root();
    let mut pages = Vec::new();
    walk(&root.join("docs"), &root, &mut pages);
    pages.sort();
    pages.insert(0, "README.md".to_string());
    pages
}

fn read_page(page: &str) -> String {
    std::fs::read_to_string(common::root().join(page)).unwrap_or_else(|e| panic!("{page}: {e}"))
}

/// The lines of a page's shell code, with `\` continuations joined and comment-only lines left
/// out, and an error for each command that would escape them. Shell code is a fenced block
/// marked `sh`, `bash`, `console` or `shell`, or an indented block (four spaces after a blank
/// line), which markdown shows as code too. A line of another fenced block (unmarked, `text`)
/// that starts like a command is an error: mark its block `sh` so that it runs.
fn code_lines(page: &str, text: &str) -> (Vec<Line>, Vec<String>) {
    let mut lines = Vec::new();
    let mut errors = Vec::new();
    let mut fence: Option<bool> = None; // Some(whether the block is shell)
    let mut indented = false; // inside an indented block
    let mut block = 0;
    let mut pending: Option<(usize, String)> = None;
    let mut previous_blank = true;
    for (i, raw) in text.lines().enumerate() {
        let trimmed = raw.trim();
        let blank = trimmed.is_empty();
        let was_blank = std::mem::replace(&mut previous_blank, blank);
        if fence.is_none()
            && !raw.starts_with("    ")
            && !raw.starts_with('\t')
            && let Some(info) = trimmed.strip_prefix("```")
        {
            block += 1;
            fence = Some(SHELL_BLOCKS.contains(&info.trim()));
            indented = false;
            continue;
        }
        let shell = match fence {
            Some(_) if trimmed.starts_with("```") => {
                fence = None;
                continue;
            }
            Some(shell) => shell,
            None => {
                let code = raw.starts_with("    ") || raw.starts_with('\t');
                if code && !blank && (indented || was_blank) {
                    if !indented {
                        block += 1;
                    }
                    indented = true;
                } else if !blank {
                    indented = false;
                }
                indented
            }
        };
        if !shell {
            if fence.is_some() && COMMAND_STARTS.iter().any(|c| trimmed.starts_with(c)) {
                errors.push(format!(
                    "{page} line {}: a command in a block not marked sh; mark it ```sh so tests/docs.rs runs it: {trimmed}",
                    i + 1
                ));
            }
            continue;
        }
        if blank {
            continue;
        }
        let text = trimmed.strip_prefix("$ ").unwrap_or(trimmed);
        let (start, joined) = match pending.take() {
            Some((start, before)) => (start, format!("{before} {text}")),
            None => (i + 1, text.to_string()),
        };
        if let Some(rest) = joined.strip_suffix('\\') {
            pending = Some((start, rest.trim_end().to_string()));
            continue;
        }
        let (code, comment) = split_comment(&joined);
        if code.is_empty() {
            continue;
        }
        lines.push(Line {
            page: page.to_string(),
            number: start,
            block,
            text: code,
            comment,
        });
    }
    if fence.is_some() {
        errors.push(format!("{page}: an unclosed ``` block"));
    }
    (lines, errors)
}

/// `code # comment` → (code, comment); a `#` inside quotes or a word is not a comment.
fn split_comment(line: &str) -> (String, String) {
    let mut quote = None;
    let mut prev = ' ';
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '\'' | '"') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '#') if prev.is_whitespace() => {
                return (
                    line[..i].trim().to_string(),
                    line[i + 1..].trim().to_string(),
                );
            }
            _ => {}
        }
        prev = c;
    }
    (line.trim().to_string(), String::new())
}

/// The usage notation of the synopsis lines made concrete: `[--fps 25]` is included,
/// `[fountain|surface|sph]` takes its first choice. A `[` inside a word (`camera.eye=[0,2,5]`)
/// or in quotes is a value, left alone.
fn expand_optional(line: &str) -> String {
    let chars: Vec<char> = line.chars().collect();
    let mut out = String::new();
    let mut quote = None;
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let at_word_start = i == 0 || chars[i - 1].is_whitespace();
        match (quote, c) {
            (None, '\'' | '"') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '[') if at_word_start => {
                let mut depth = 0;
                let mut end = i;
                for (j, &d) in chars.iter().enumerate().skip(i) {
                    depth += match d {
                        '[' => 1,
                        ']' => -1,
                        _ => 0,
                    };
                    if depth == 0 {
                        end = j;
                        break;
                    }
                }
                assert!(end > i, "an unclosed [ in `{line}`");
                let inner: String = chars[i + 1..end].iter().collect();
                let inner = expand_optional(&inner);
                out += inner.split('|').next().unwrap_or("");
                i = end + 1;
                continue;
            }
            _ => {}
        }
        out.push(c);
        i += 1;
    }
    out
}

/// Shell words: whitespace-separated, with '…' and "…" quoting (no expansions: the docs'
/// splash commands use none).
fn shell_words(line: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut word = String::new();
    let mut in_word = false;
    let mut quote = None;
    for c in line.chars() {
        match (quote, c) {
            (None, '\'' | '"') => {
                quote = Some(c);
                in_word = true;
            }
            (Some(q), c) if c == q => quote = None,
            (Some(_), c) => word.push(c),
            (None, c) if c.is_whitespace() => {
                if in_word {
                    words.push(std::mem::take(&mut word));
                    in_word = false;
                }
            }
            (None, c) => {
                word.push(c);
                in_word = true;
            }
        }
    }
    assert!(quote.is_none(), "an unclosed quote in `{line}`");
    if in_word {
        words.push(word);
    }
    words
}

/// A command's environment assignments and its arguments.
type Invocation = (Vec<(String, String)>, Vec<String>);

/// A shell line as a `splash` invocation: its environment assignments and arguments; `None`
/// if it runs something else.
fn as_splash(words: &[String]) -> Option<Invocation> {
    let mut env = Vec::new();
    let mut rest = words;
    while let Some((w, tail)) = rest.split_first() {
        match w.split_once('=') {
            Some((k, v))
                if !k.is_empty() && k.chars().all(|c| c.is_ascii_uppercase() || c == '_') =>
            {
                env.push((k.to_string(), v.to_string()));
                rest = tail;
            }
            _ => break,
        }
    }
    let args = match rest {
        [p, args @ ..] if p == "splash" => args,
        [c, r, rel, dd, args @ ..]
            if c == "cargo" && r == "run" && rel == "--release" && dd == "--" =>
        {
            args
        }
        _ => return None,
    };
    Some((env, args.to_vec()))
}

/// `flag value` replaced (or added): how a render is made small.
fn set_flag(args: &mut Vec<String>, flag: &str, value: &str) {
    match args.iter().position(|a| a == flag) {
        Some(i) if i + 1 < args.len() => args[i + 1] = value.to_string(),
        _ => {
            args.retain(|a| !a.starts_with(&format!("{flag}=")));
            args.extend([flag.to_string(), value.to_string()]);
        }
    }
}

/// The exit status a line promises in its comment, `(exit N)`; 0 otherwise.
fn promised_status(comment: &str) -> i32 {
    comment
        .split("(exit ")
        .nth(1)
        .and_then(|r| r.split(')').next())
        .map_or(0, |n| n.trim().parse().expect("(exit N) with a number"))
}

/// Whether CI installed `tool`, so that a line needing it must run, not be skipped:
/// `SPLASH_REQUIRE` names the tools, comma-separated (`ffmpeg,slurm,unshare`).
fn required(tool: &str) -> bool {
    std::env::var("SPLASH_REQUIRE").is_ok_and(|v| v.split(',').any(|t| t.trim() == tool))
}

/// The files the pages' commands take as inputs, made in the folder they run in: a scene file
/// (the fountain's) and two equal images to compare.
fn make_fixtures(dir: &Path) {
    std::fs::copy(
        common::root().join("scenes/fountain.toml"),
        dir.join("my-scene.toml"),
    )
    .unwrap();
    let img = image::RgbaImage::from_pixel(8, 8, image::Rgba([10, 20, 30, 255]));
    for name in ["expected.png", "actual.png"] {
        img.save(dir.join(name)).unwrap();
    }
}

/// What became of one line.
enum Outcome {
    Ran,
    Skipped(String),
    Failed(String),
}

/// A check of the source tree (`grep … # nothing`), run by `sh` in the repository root: it must
/// print nothing at all, on stdout or stderr (a grep of a path that is gone complains there).
fn run_check(line: &Line) -> Outcome {
    let output = std::process::Command::new("sh")
        .args(["-c", &line.text])
        .current_dir(common::root())
        .output()
        .unwrap();
    if output.stdout.is_empty() && output.stderr.is_empty() {
        return Outcome::Ran;
    }
    Outcome::Failed(format!(
        "{}: `{}` should print nothing, and printed:\n{}{}",
        line.at(),
        line.text,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    ))
}

/// Runs one `splash` line, made small, in `dir`.
fn run_splash(line: &Line, env: &[(String, String)], mut args: Vec<String>, dir: &Path) -> Outcome {
    if args.iter().any(|a| a.starts_with('/')) {
        return Outcome::Failed(format!(
            "{}: an absolute path would escape the test's folder: {}",
            line.at(),
            line.text
        ));
    }
    match args.first().map(String::as_str) {
        // `simulate` gets the same size as the render it prepares: both decide the frames.
        Some("render") | Some("simulate") => {
            for (flag, value) in SMALL {
                set_flag(&mut args, flag, value);
            }
            if args.iter().any(|a| a == "--video") && !common::ffmpeg_present() {
                if required("ffmpeg") {
                    return Outcome::Failed(format!(
                        "{}: {} needs ffmpeg, which SPLASH_REQUIRE says is installed, and it is not there",
                        line.at(),
                        line.text
                    ));
                }
                return Outcome::Skipped(format!("{}: {} (no ffmpeg)", line.at(), line.text));
            }
        }
        // The full sweeps take minutes: a bench on a page is run only as --quick of one study.
        Some("bench") if !args.iter().any(|a| a == "--quick") => {
            return Outcome::Failed(format!(
                "{}: a bench without --quick takes minutes; add it to NOT_RUN: {}",
                line.at(),
                line.text
            ));
        }
        _ => {}
    }
    let output = common::splash()
        .args(&args)
        .envs(env.iter().map(|(k, v)| (k, v)))
        .current_dir(dir)
        .timeout(Duration::from_secs(120))
        .output()
        .unwrap();
    let want = promised_status(&line.comment);
    let stderr = String::from_utf8_lossy(&output.stderr);
    if output.status.code() == Some(want) && !stderr.contains("panicked") {
        return Outcome::Ran;
    }
    Outcome::Failed(format!(
        "{}: `{}`, run as `splash {}`, exited {:?} (the page promises {want}): {}",
        line.at(),
        line.text,
        args.join(" "),
        output.status.code(),
        stderr.trim()
    ))
}

#[test]
fn every_shell_line_of_the_docs_runs() {
    let pages = pages();
    assert!(
        pages.iter().any(|p| p == "docs/architecture.md"),
        "docs/ not walked: {pages:?}"
    );
    let _gl = common::gl_lock();
    let (mut run, mut skipped, mut failures) = (0, Vec::new(), Vec::new());
    let mut listed = BTreeSet::new();
    for page in &pages {
        let (lines, errors) = code_lines(page, &read_page(page));
        failures.extend(errors);
        // One folder per code block: a block's commands build on each other (--resume).
        let mut dir: Option<(usize, tempfile::TempDir)> = None;
        for line in &lines {
            if let Some((text, why)) = NOT_RUN.iter().find(|(t, _)| *t == line.text) {
                listed.insert(*text);
                skipped.push(format!("{}: {text} ({why})", line.at()));
                continue;
            }
            let words = shell_words(&expand_optional(&line.text));
            let outcome = match as_splash(&words) {
                Some((env, args)) => {
                    if dir.as_ref().is_none_or(|(b, _)| *b != line.block) {
                        let d = tempfile::tempdir().unwrap();
                        make_fixtures(d.path());
                        dir = Some((line.block, d));
                    }
                    run_splash(line, &env, args, dir.as_ref().unwrap().1.path())
                }
                None if line.comment.starts_with("nothing") => run_check(line),
                None => Outcome::Failed(format!(
                    "{}: `{}` is neither a splash command, a check that prints `# nothing`, nor in tests/docs.rs's NOT_RUN list",
                    line.at(),
                    line.text
                )),
            };
            match outcome {
                Outcome::Ran => run += 1,
                Outcome::Skipped(s) => skipped.push(s),
                Outcome::Failed(f) => failures.push(f),
            }
        }
    }
    for (text, _) in NOT_RUN {
        if !listed.contains(text) {
            failures.push(format!(
                "NOT_RUN lists `{text}`, which no page has any more: remove it"
            ));
        }
    }
    eprintln!(
        "shell lines of {} pages: {run} run, {} not run:\n  {}",
        pages.len(),
        skipped.len(),
        skipped.join("\n  ")
    );
    assert!(run >= 20, "only {run} commands run: is the parser broken?");
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn the_docs_parser_reads_usage_notation_and_quotes() {
    assert_eq!(
        expand_optional("splash bench [fountain|surface|sph] [--out DIR] [--quick]"),
        "splash bench fountain --out DIR --quick"
    );
    assert_eq!(
        expand_optional("splash render x --set camera.eye=[0,2,5] [--fps 25]"),
        "splash render x --set camera.eye=[0,2,5] --fps 25"
    );
    assert_eq!(
        shell_words("splash render x --set 'surface.initial={shape=\"flat\"}'"),
        [
            "splash",
            "render",
            "x",
            "--set",
            "surface.initial={shape=\"flat\"}"
        ]
    );
    assert_eq!(
        split_comment("splash render x --out e   # killed (exit 130)"),
        ("splash render x --out e".into(), "killed (exit 130)".into())
    );
    assert_eq!(promised_status("refused (exit 1): why"), 1);
    let mut args: Vec<String> = ["render", "f", "--frames", "100"]
        .map(String::from)
        .to_vec();
    set_flag(&mut args, "--frames", "3");
    set_flag(&mut args, "--width", "64");
    assert_eq!(args, ["render", "f", "--frames", "3", "--width", "64"]);
}

/// Which lines are shell code: fenced `sh` blocks and indented blocks are, other fenced blocks
/// are not but may not hold a command, and a list's continuation lines are prose.
#[test]
fn the_docs_parser_finds_every_shell_line() {
    let page = r#"text

```sh
splash scenes   # one
splash render x \
  --out y
```

```text
a ─▶ b
```
- a list item
  continued

a paragraph

    grep -rn x src   # nothing
    grep -rn y src

```
splash render z
```
"#;
    let (lines, errors) = code_lines("p.md", page);
    let found: Vec<(usize, usize, &str, &str)> = lines
        .iter()
        .map(|l| (l.number, l.block, l.text.as_str(), l.comment.as_str()))
        .collect();
    assert_eq!(
        found,
        [
            (4, 1, "splash scenes", "one"),
            (5, 1, "splash render x --out y", ""),
            (17, 3, "grep -rn x src", "nothing"),
            (18, 3, "grep -rn y src", ""),
        ]
    );
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert!(errors[0].starts_with("p.md line 21: a command in a block not marked sh"));
    let (_, errors) = code_lines("q.md", "```sh\nsplash scenes\n");
    assert_eq!(errors, ["q.md: an unclosed ``` block"]);
}

// ------------------------------------------------------------------------------------------
// Links
// ------------------------------------------------------------------------------------------

/// A heading's anchor as GitHub makes it: lower case, spaces to `-`, punctuation dropped.
fn anchor(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

/// The anchors of a page's headings (outside code blocks).
fn anchors(text: &str) -> BTreeSet<String> {
    let mut fence = false;
    let mut out = BTreeSet::new();
    for l in text.lines() {
        if l.trim_start().starts_with("```") {
            fence = !fence;
        } else if !fence && l.starts_with('#') {
            out.insert(anchor(l.trim_start_matches('#')));
        }
    }
    out
}

/// The targets of a page's inline links and images, `](target)`, with their lines; code spans
/// and code blocks are left out.
fn link_targets(text: &str) -> Vec<(usize, String)> {
    let mut fence = false;
    let mut out = Vec::new();
    for (i, l) in text.lines().enumerate() {
        if l.trim_start().starts_with("```") {
            fence = !fence;
            continue;
        }
        if fence {
            continue;
        }
        // Every other piece between backticks is a code span.
        let prose: String = l.split('`').step_by(2).collect::<Vec<_>>().join(" ");
        for piece in prose.split("](").skip(1) {
            let target = piece.split([')', ' ']).next().unwrap_or("");
            out.push((i + 1, target.to_string()));
        }
    }
    out
}

#[test]
fn every_link_of_the_docs_resolves() {
    let root = common::root();
    let mut pages = pages();
    pages.push("scenes/README.md".to_string());
    let mut failures = Vec::new();
    let mut checked = 0;
    for page in &pages {
        let text = read_page(page);
        for (line, target) in link_targets(&text) {
            if target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            checked += 1;
            let (file, fragment) = target.split_once('#').unwrap_or((&target, ""));
            let path: PathBuf = if file.is_empty() {
                root.join(page)
            } else {
                root.join(page).parent().unwrap().join(file)
            };
            if !path.exists() {
                failures.push(format!("{page} line {line}: `{target}`: no such file"));
                continue;
            }
            let is_page = path.extension().is_some_and(|e| e == "md");
            if !fragment.is_empty() && is_page {
                let there = std::fs::read_to_string(&path).unwrap();
                if !anchors(&there).contains(fragment) {
                    failures.push(format!(
                        "{page} line {line}: `{target}`: no heading makes `#{fragment}`"
                    ));
                }
            }
        }
    }
    assert!(
        checked >= 10,
        "only {checked} links found: is the parser broken?"
    );
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn the_link_parser_finds_links_outside_code() {
    let text = "see [a](docs/a.md) and ![b](b.png \"title\")\n`[c](not-a-link)` [d](#x-y)\n```\n[e](f)\n```\n";
    assert_eq!(
        link_targets(text),
        [
            (1, "docs/a.md".to_string()),
            (1, "b.png".to_string()),
            (2, "#x-y".to_string())
        ]
    );
    assert_eq!(
        anchor(" `splash render` in detail"),
        "splash-render-in-detail"
    );
    assert_eq!(
        anchor("Kills, signals and full disks"),
        "kills-signals-and-full-disks"
    );
}

// ------------------------------------------------------------------------------------------
// scenes/README.md's key tables
// ------------------------------------------------------------------------------------------

/// A row of a key table: `| key | type | unit | default | meaning |`.
#[derive(Debug, Clone)]
struct Row {
    line: usize,
    /// Where it is in a scene, `fountain.layers[0].share` (element keys of an array of tables
    /// on its first element).
    path: String,
    /// The table it is in, `fountain.layers[0]` ("" at the top level).
    table: String,
    key: String,
    ty: String,
    default: String,
}

/// A table in markdown: its header cells and rows (cells split at unescaped `|`).
struct MdTable {
    heading: String,
    header: Vec<String>,
    rows: Vec<(usize, Vec<String>)>,
}

fn cells(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
    let mut out = vec![String::new()];
    let mut escaped = false;
    for c in inner.chars() {
        match (escaped, c) {
            (false, '\\') => escaped = true,
            (false, '|') => out.push(String::new()),
            (true, c) => {
                if c != '|' {
                    out.last_mut().unwrap().push('\\');
                }
                out.last_mut().unwrap().push(c);
                escaped = false;
            }
            (false, c) => out.last_mut().unwrap().push(c),
        }
    }
    out.into_iter().map(|c| c.trim().to_string()).collect()
}

/// Every table of the document, under its nearest heading. A `|` line that is not part of a
/// table (a row cut off from its header by a paragraph) is an error: markdown shows it as text.
fn md_tables(text: &str) -> Vec<MdTable> {
    let lines: Vec<&str> = text.lines().collect();
    let mut tables = Vec::new();
    let mut heading = String::new();
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i].trim();
        if l.starts_with('#') {
            heading = l.trim_start_matches('#').trim().to_string();
        }
        if l.starts_with('|') {
            let sep = lines.get(i + 1).map_or("", |s| s.trim());
            assert!(
                sep.starts_with("|---") || sep.starts_with("| ---"),
                "scenes/README.md line {}: a table row with no header above it (a paragraph cuts the table?): {l}",
                i + 1
            );
            let mut t = MdTable {
                heading: heading.clone(),
                header: cells(l),
                rows: Vec::new(),
            };
            i += 2;
            while i < lines.len() && lines[i].trim().starts_with('|') {
                let row = cells(lines[i]);
                assert_eq!(
                    row.len(),
                    t.header.len(),
                    "scenes/README.md line {}: {} cells under a header of {} (an unescaped | in a cell?)",
                    i + 1,
                    row.len(),
                    t.header.len()
                );
                t.rows.push((i + 1, row));
                i += 1;
            }
            tables.push(t);
            continue;
        }
        i += 1;
    }
    tables
}

fn unquote(s: &str) -> String {
    s.trim().trim_matches('`').to_string()
}

/// The table a heading names: "`[output]`" → output, "`[[fountain.layers]]`" →
/// fountain.layers[0], "Top level" → "".
fn table_of(heading: &str) -> String {
    if heading == "Top level" {
        return String::new();
    }
    let h = unquote(heading);
    match h.strip_prefix("[[").and_then(|h| h.strip_suffix("]]")) {
        Some(array) => format!("{array}[0]"),
        None => h
            .strip_prefix('[')
            .and_then(|h| h.strip_suffix(']'))
            .unwrap_or_else(|| panic!("a key table under `{heading}`, not a [table] heading"))
            .to_string(),
    }
}

const KEY_HEADER: [&str; 5] = ["key", "type", "unit", "default", "meaning"];

fn scenes_readme() -> String {
    std::fs::read_to_string(common::root().join("scenes/README.md")).unwrap()
}

fn key_rows(text: &str) -> Vec<Row> {
    let mut rows = Vec::new();
    for t in md_tables(text) {
        if t.header != KEY_HEADER {
            continue;
        }
        let table = table_of(&t.heading);
        for (line, c) in t.rows {
            let key = unquote(&c[0]);
            let path = if table.is_empty() {
                key.clone()
            } else {
                format!("{table}.{key}")
            };
            rows.push(Row {
                line,
                path,
                table: table.clone(),
                key,
                ty: c[1].clone(),
                default: c[3].clone(),
            });
        }
    }
    rows
}

/// The smallest scene document in which a table's keys are read, all of them absent: what the
/// defaults are the defaults of. SPH needs fluid, so it has an emitter (with its defaults); a
/// stroke needs a point.
/// Keys a 3D scene alone takes (a 2D one refuses them), checked on a 3D base.
const THREE_D_KEYS: [&str; 2] = ["sph.emitter.direction", "sph.emitter.radius"];

fn base_doc(table: &str, key: &str) -> &'static str {
    if THREE_D_KEYS.contains(&key) {
        return THREE_D;
    }
    match table.split(['.', '[']).next().unwrap() {
        "" | "output" | "camera" => "[fountain]\n",
        "fountain" if table.starts_with("fountain.layers") => "[fountain]\n[[fountain.layers]]\n",
        "fountain" => "[fountain]\n",
        "surface" if table.starts_with("surface.strokes") => {
            "[surface]\n[[surface.strokes]]\npoints = [[0.5, 0.9]]\n"
        }
        "surface" => "[surface]\n",
        "rain" => "[surface]\n[rain]\n",
        "sph" => "[sph]\n[sph.emitter]\n",
        // The fountain, whose basin takes every pool key (a surface scene refuses pool.size).
        "sky" | "pool" => "[fountain]\n",
        other => panic!("no base scene for table `{other}`"),
    }
}

/// A 3D SPH scene with an emitter.
const THREE_D: &str = "[sph]\ndomain = [0, 0, 0, 1, 1, 1]\nblocks = [[0, 0, 0, 0.1, 0.1, 0.1]]\nsupport = 2.0\n[sph.emitter]\nposition = [0.5, 0.5, 0.5]\n";

/// Every base document, so that every key the program reads is walked.
const BASES: [&str; 7] = [
    "[fountain]\n",
    "[fountain]\n[[fountain.layers]]\n",
    "[surface]\n",
    "[surface]\n[[surface.strokes]]\npoints = [[0.5, 0.9]]\n",
    "[surface]\n[rain]\n",
    "[sph]\n[sph.emitter]\n",
    THREE_D,
];

/// The base documents as files (`--set` edits a named scene), loaded once each.
struct Bases {
    dir: tempfile::TempDir,
}

impl Bases {
    fn new() -> Bases {
        let dir = tempfile::tempdir().unwrap();
        for (i, doc) in BASES.iter().enumerate() {
            std::fs::write(dir.path().join(format!("base{i}.toml")), doc).unwrap();
        }
        Bases { dir }
    }

    fn path(&self, table: &str, key: &str) -> String {
        let doc = base_doc(table, key);
        let i = BASES.iter().position(|b| *b == doc).unwrap();
        self.dir
            .path()
            .join(format!("base{i}.toml"))
            .to_string_lossy()
            .into_owned()
    }

    fn load(&self, table: &str, key: &str, sets: &[String]) -> Result<Scene, SceneError> {
        Scene::load_with(&self.path(table, key), sets)
    }
}

/// A scene as the JSON it serialises to (the file's shape).
fn json(scene: &Scene) -> Json {
    serde_json::to_value(scene).unwrap()
}

/// The value at `a.b[0].c` in a scene's JSON; `None` where the path leads nowhere.
fn at<'a>(v: &'a Json, path: &str) -> Option<&'a Json> {
    let mut here = v;
    for part in path.split('.') {
        let (key, indices) = part.split_once('[').map_or((part, ""), |(k, i)| (k, i));
        here = here.get(key)?;
        for i in indices.split('[').filter(|s| !s.is_empty()) {
            here = here.get(i.trim_end_matches(']').parse::<usize>().ok()?)?;
        }
    }
    Some(here)
}

/// A documented default as TOML: the cell without backticks, ASCII minus. A bare word is a
/// string when the type lists it as one of the choices (`` `wcsph` or `dfsph` ``).
fn literal_default(row: &Row) -> Option<toml::Value> {
    let text = unquote(&row.default);
    if let Ok(mut t) = format!("v = {text}").parse::<toml::Table>() {
        return t.remove("v");
    }
    let is_choice = row.ty.contains(&format!("`{text}`"));
    is_choice.then_some(toml::Value::String(text))
}

/// Equal as documented: numbers to f32 precision (f32 fields read back as f64), arrays element
/// by element.
fn same(doc: &Json, program: &Json) -> bool {
    match (doc, program) {
        (Json::Number(a), Json::Number(b)) => {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1e-30)
        }
        (Json::Array(a), Json::Array(b)) => {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same(x, y))
        }
        (a, b) => a == b,
    }
}

/// Keys whose documented default is not a value to write (it names what the program derives
/// or chooses), each checked its own way in `defaults_are_the_programs`. Any other default
/// that is not a TOML value must mean "absent": the program holds null or an empty list.
const DESCRIBED_DEFAULTS: &[&str] = &[
    // "file stem": the name of a scene loaded from x.toml is x.
    "name",
    // "the two below": the paragraph under the table spells out the thesis's two layers.
    "fountain.layers",
    // "flat": the table `{ shape = "flat" }`, the calm water of the shape table.
    "surface.initial",
    // "— (≥ 1 point)": no default; a stroke without points is refused.
    "surface.strokes[0].points",
];

#[test]
fn every_documented_key_takes_its_documented_default() {
    let rows = key_rows(&scenes_readme());
    let bases = Bases::new();
    let mut failures = Vec::new();
    let mut checked = 0;
    for row in &rows {
        let base = bases.load(&row.table, &row.path, &[]).unwrap();
        let program = json(&base);
        let Some(value) = at(&program, &row.path) else {
            failures.push(format!(
                "line {}: `{}` is not a key of the scene (the program has no such key)",
                row.line, row.path
            ));
            continue;
        };
        let Some(doc) = literal_default(row) else {
            let absent = value.is_null() || value.as_array().is_some_and(|a| a.is_empty());
            if !(absent || DESCRIBED_DEFAULTS.contains(&row.path.as_str())) {
                failures.push(format!(
                    "line {}: `{}` is documented with default `{}`, which is not a value; the program has {value}",
                    row.line, row.path, row.default
                ));
            }
            continue;
        };
        checked += 1;
        // (b) the program's value without the key is the documented one.
        let doc_json = serde_json::to_value(&doc).unwrap();
        if !same(&doc_json, value) {
            failures.push(format!(
                "line {}: `{}` is documented with default {}, the program's is {value}",
                row.line, row.path, row.default
            ));
        }
        // (a) writing the documented default is accepted and changes nothing.
        let set = format!("{}={}", row.path, unquote(&row.default));
        match bases.load(&row.table, &row.path, std::slice::from_ref(&set)) {
            Ok(s) if s == base => {}
            Ok(s) => failures.push(format!(
                "line {}: --set {set} changed the scene: {} instead of {value}",
                row.line,
                at(&json(&s), &row.path).unwrap()
            )),
            Err(e) => failures.push(format!("line {}: --set {set} is refused: {e}", row.line)),
        }
    }
    eprintln!("{} key rows, {checked} with a value as default", rows.len());
    assert!(
        rows.len() > 80,
        "only {} key rows: is the parser broken?",
        rows.len()
    );
    assert!(
        failures.is_empty(),
        "scenes/README.md:\n{}",
        failures.join("\n")
    );
}

#[test]
fn defaults_described_in_words_are_the_programs() {
    let text = scenes_readme();
    let rows = key_rows(&text);
    for key in DESCRIBED_DEFAULTS {
        assert!(
            rows.iter().any(|r| r.path == *key),
            "DESCRIBED_DEFAULTS lists `{key}`, which scenes/README.md no longer documents"
        );
    }
    // name: "file stem".
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("stem-check.toml");
    std::fs::write(&file, "[fountain]\n").unwrap();
    assert_eq!(
        Scene::load(file.to_str().unwrap()).unwrap().name,
        "stem-check"
    );
    // fountain.layers: the paragraph names each default layer's share, speed and angle, and
    // the variances they share.
    let fountain = Scene::from_toml("[fountain]\n", "docs", "docs").unwrap();
    let layers = &fountain.fountain().unwrap().layers;
    assert_eq!(layers.len(), 2, "README: the default is the thesis's pair");
    for l in layers {
        let said = format!(
            "share = {}, speed = {}, elevation_deg = {}",
            l.share, l.speed, l.elevation_deg
        );
        assert!(
            text.contains(&said),
            "scenes/README.md does not say `{said}`"
        );
        let shared = format!(
            "speed_variance = {}` and `elevation_variance_deg = {}",
            l.speed_variance, l.elevation_variance_deg
        );
        assert!(
            text.contains(&shared),
            "scenes/README.md does not say `{shared}`"
        );
    }
    // surface.initial: "flat".
    let surface = Scene::from_toml("[surface]\n", "docs", "docs").unwrap();
    assert_eq!(
        at(&json(&surface), "surface.initial").unwrap(),
        &serde_json::json!({"shape": "flat"})
    );
    // surface.strokes[].points: required.
    match Scene::from_toml("[surface]\n[[surface.strokes]]\n", "docs", "docs") {
        Err(SceneError::Invalid { key, .. }) => assert_eq!(key, "surface.strokes[0].points"),
        other => panic!("a stroke without points: {other:?}"),
    }
}

/// A bound of a documented range: a number, or another key of the same table (its default).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bound {
    at: f64,
    inclusive: bool,
}

#[derive(Debug, Default)]
struct Range {
    lo: Option<Bound>,
    hi: Option<Bound>,
    integer: bool,
}

/// Ranges whose bound is an expression of another key, not a number or a key: not checked
/// here (each has its own unit test in src/scene), listed so that any other range the parser
/// does not understand fails the test.
const RANGES_NOT_PARSED: &[&str] = &[
    // near < far ≤ 1e6 × near.
    "camera.far",
];

/// The range a type cell documents, `None` if it has none. Bounds that name another key of the
/// table (`speed`, `` `max_iterations` ``) take that key's documented default.
fn parse_range(row: &Row, rows: &[Row]) -> Result<Option<Range>, String> {
    let ty = unquote(&row.ty).replace('`', "").replace('−', "-");
    let integer = ty.starts_with("integer");
    let num = |s: &str| -> Result<f64, String> {
        let s = s.trim();
        if let Ok(x) = s.parse::<f64>() {
            return Ok(x);
        }
        let other = rows
            .iter()
            .find(|r| r.table == row.table && r.key == s)
            .ok_or_else(|| format!("bound `{s}` is neither a number nor a key"))?;
        unquote(&other.default)
            .parse()
            .map_err(|_| format!("bound `{s}` has no numeric default"))
    };
    let b = |at, inclusive| Some(Bound { at, inclusive });
    // Counts of an array's elements are not value ranges.
    if ty.starts_with("array") {
        return Ok(None);
    }
    let mut r = Range {
        integer,
        ..Range::default()
    };
    // The range is the cell's last words: after "integer", "number in", "[r, g, b] in", …
    let words: &str = ty
        .trim_start_matches("integer")
        .trim_start_matches("number")
        .trim();
    let words = words.rsplit_once(']').map_or(words, |(vec, rest)| {
        if vec.trim_start().starts_with('[') {
            rest
        } else {
            words
        }
    });
    let words = words.trim().trim_start_matches("in ").trim();
    if words.is_empty() {
        return Ok(None);
    }
    if let Some((a, z)) = words.split_once("..=") {
        (r.lo, r.hi) = (b(num(a)?, true), b(num(z)?, true));
    } else if let Some((a, z)) = words.split_once("..") {
        (r.lo, r.hi) = (b(num(a)?, true), b(num(z)?, true));
    } else if let Some(x) = words.strip_prefix("within ±") {
        let x = num(x)?;
        (r.lo, r.hi) = (b(-x, true), b(x, true));
    } else if let Some(x) = words.strip_prefix('≥') {
        r.lo = b(num(x)?, true);
    } else if let Some(x) = words.strip_prefix('>') {
        r.lo = b(num(x)?, false);
    } else if let Some(x) = words.strip_prefix('≤') {
        r.hi = b(num(x)?, true);
    } else if let Some(x) = words.strip_prefix('<') {
        r.hi = b(num(x)?, false);
    } else if words.starts_with(['(', '[']) && words.ends_with([')', ']']) {
        let (a, z) = words[1..words.len() - 1]
            .split_once(',')
            .ok_or_else(|| format!("`{words}` is not an interval"))?;
        r.lo = b(num(a)?, words.starts_with('['));
        r.hi = b(num(z)?, words.ends_with(']'));
    } else if words.contains(['≥', '≤', '<', '>', '±']) || words.contains("..") {
        return Err(format!("range `{words}` not understood"));
    } else {
        return Ok(None);
    }
    Ok(Some(r))
}

/// Edge values the program refuses for another reason than the range, each naming the key the
/// refusal names: a value at the edge of one key's range combined with the other defaults
/// breaks another rule. The refusal is still checked, naming that key.
const EDGE_REFUSED_ELSEWHERE: &[(&str, f64, &str)] = &[
    // Batches of a million at the default flight put 31 million particles in the air, over
    // MAX_LIVE_PARTICLES: the paragraph "Particles alive at once" says so.
    ("fountain.batch_size", 1e6, "fountain.batch_size"),
    // A floor 100 km down lets particles fall more than MAX_REACH from the nozzle (key
    // `layers`, as the same paragraph says).
    ("fountain.floor", -1e5, "fountain.layers"),
    // The base fountain has one layer: a share of 0 leaves no share at all, which the row's
    // meaning says is refused.
    ("fountain.layers[0].share", 0.0, "fountain.layers"),
    // Drops born at the edge of ±100 km fly beyond it (key `velocity`, as "Drops in the air at
    // once" says).
    ("rain.area", -1e5, "rain.velocity"),
    ("rain.area", 1e5, "rain.velocity"),
    ("rain.height", -1e5, "rain.velocity"),
    ("rain.height", 1e5, "rain.velocity"),
    // One iteration is under the default min_iterations (2), which the min_iterations row
    // bounds by max_iterations.
    ("sph.max_iterations", 1.0, "sph.min_iterations"),
    // One substep cannot cover a step of the default dt at the base's CFL limit, which the row
    // says is refused before any work.
    ("sph.max_substeps", 1.0, "sph.max_substeps"),
];

/// Values for vector keys whose default is not a value (it is derived), so that one element
/// can be set to a range's edge.
const VECTOR_SAMPLES: &[(&str, &str)] = &[
    ("rain.area", "[-0.5, -0.5, 0.5, 0.5]"),
    ("pool.size", "[4.0, 4.0]"),
];

/// `--set` text for `row` at `x`: the number, or for a vector type the default with its first
/// (lower bound) or last (upper bound) element replaced.
fn set_at(row: &Row, x: f64, upper: bool, integer: bool) -> String {
    let number = if integer {
        format!("{}", x as i64)
    } else {
        format!("{x:?}")
    };
    let sample = VECTOR_SAMPLES
        .iter()
        .find(|(k, _)| *k == row.path)
        .map(|(_, v)| format!("v = {v}").parse::<toml::Table>().unwrap()["v"].clone());
    match literal_default(row).or(sample) {
        Some(toml::Value::Array(a)) => {
            let mut items: Vec<String> = a.iter().map(|v| v.to_string()).collect();
            let i = if upper { items.len() - 1 } else { 0 };
            items[i] = number;
            format!("{}=[{}]", row.path, items.join(", "))
        }
        _ => format!("{}={number}", row.path),
    }
}

/// Whether an error is about `row`'s key: a validation error naming it (or an element of it),
/// or a parse error naming it (serde writes array elements' keys without their index).
fn names_key(e: &SceneError, path: &str) -> bool {
    match e {
        SceneError::Invalid { key, .. } => key.starts_with(path),
        SceneError::Parse { message, .. } => {
            let plain: String = path
                .split('[')
                .enumerate()
                .map(|(i, s)| {
                    if i == 0 {
                        s
                    } else {
                        s.split_once(']').map_or("", |x| x.1)
                    }
                })
                .collect();
            message.contains(&format!("`{plain}`"))
        }
        _ => false,
    }
}

#[test]
fn documented_ranges_are_the_programs() {
    let rows = key_rows(&scenes_readme());
    let bases = Bases::new();
    let mut failures = Vec::new();
    let mut ranges = 0;
    for row in &rows {
        let range = match parse_range(row, &rows) {
            Ok(Some(r)) => r,
            Ok(None) => continue,
            Err(_) if RANGES_NOT_PARSED.contains(&row.path.as_str()) => continue,
            Err(e) => {
                failures.push(format!("line {}: `{}`: {e}", row.line, row.path));
                continue;
            }
        };
        ranges += 1;
        let step = |x: f64| {
            if range.integer {
                1.0
            } else {
                (x.abs() * 1e-3).max(1e-3)
            }
        };
        for (bound, upper) in [(range.lo, false), (range.hi, true)] {
            let Some(Bound { at: x, inclusive }) = bound else {
                continue;
            };
            let outside = if upper { x + step(x) } else { x - step(x) };
            // Just outside: refused. At the bound: accepted if inclusive, refused if not.
            for (value, accepted) in [(outside, false), (x, inclusive)] {
                // A u32 key cannot be written negative: serde refuses it, naming the key.
                let set = set_at(row, value, upper, range.integer);
                let result = bases.load(&row.table, &row.path, std::slice::from_ref(&set));
                let elsewhere = EDGE_REFUSED_ELSEWHERE
                    .iter()
                    .find(|(k, v, _)| *k == row.path && *v == value);
                match (result, accepted, elsewhere) {
                    (Err(SceneError::Invalid { key, .. }), true, Some((_, _, other)))
                        if key == *other => {}
                    (Ok(_), true, None) => {}
                    (Err(e), false, _) if names_key(&e, &row.path) => {}
                    (Ok(_), false, _) => failures.push(format!(
                        "line {}: --set {set} is accepted, outside the documented `{}`",
                        row.line, row.ty
                    )),
                    (Err(e), false, _) => failures.push(format!(
                        "line {}: --set {set} is refused, but not naming `{}`: {e}",
                        row.line, row.path
                    )),
                    (Err(e), true, _) => failures.push(format!(
                        "line {}: --set {set} is refused, at the edge of the documented `{}`: {e}",
                        row.line, row.ty
                    )),
                    (Ok(_), true, Some((_, _, other))) => failures.push(format!(
                        "line {}: --set {set} is accepted; EDGE_REFUSED_ELSEWHERE expects a refusal naming `{other}`: remove the entry",
                        row.line
                    )),
                }
            }
        }
    }
    eprintln!("{ranges} documented ranges checked at their edges");
    assert!(
        ranges > 30,
        "only {ranges} ranges parsed: is the parser broken?"
    );
    assert!(
        failures.is_empty(),
        "scenes/README.md:\n{}",
        failures.join("\n")
    );
}

/// Every key path of a scene's JSON, as `documented` would name it: into tables, and into the
/// first element of an array of tables. A table documented by a row of its own (`initial`) is
/// one key.
fn key_paths(v: &Json, path: &str, documented: &BTreeSet<String>, out: &mut BTreeSet<String>) {
    match v {
        Json::Object(m) if !documented.contains(path) => {
            for (k, v) in m {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                // The simulations a scene does not run serialise as null.
                if !(path.is_empty() && v.is_null()) {
                    key_paths(v, &p, documented, out);
                }
            }
        }
        Json::Array(a) if a.first().is_some_and(Json::is_object) => {
            out.insert(path.to_string());
            key_paths(&a[0], &format!("{path}[0]"), documented, out);
        }
        _ => {
            out.insert(path.to_string());
        }
    }
}

#[test]
fn every_key_the_program_reads_is_documented() {
    let rows = key_rows(&scenes_readme());
    let documented: BTreeSet<String> = rows.iter().map(|r| r.path.clone()).collect();
    let mut read = BTreeSet::new();
    for doc in BASES {
        let scene = Scene::from_toml(doc, "docs", "docs").unwrap();
        key_paths(&json(&scene), "", &documented, &mut read);
    }
    let missing: Vec<_> = read.difference(&documented).collect();
    assert!(
        missing.is_empty(),
        "keys the program reads that no table of scenes/README.md documents: {missing:?}"
    );
}

/// The shape table of `[surface.initial]`: each shape loads with the keys it lists (the ones
/// with a default left out), holds exactly those keys, and takes the defaults it gives.
#[test]
fn every_initial_shape_takes_the_keys_it_lists() {
    // Values for the keys a shape needs, chosen valid on the default 256² grid.
    let sample = |key: &str| match key {
        "amplitude" => "0.01",
        "width" => "0.05",
        "count" => "3",
        "m" | "n" => "2",
        "wavelength" => "0.5",
        other => panic!("no sample value for surface.initial.{other}: add one"),
    };
    let text = scenes_readme();
    let table = md_tables(&text)
        .into_iter()
        .find(|t| t.header.first().is_some_and(|h| h == "shape"))
        .expect("the [surface.initial] shape table");
    assert!(
        table.heading.contains("[surface.initial]"),
        "{}",
        table.heading
    );
    let mut shapes = 0;
    for (line, c) in &table.rows {
        let shape = unquote(&c[0]);
        // `key` (unit, …, default X): backticked words at the start of each comma-free part.
        let keys_cell = &c[1];
        let keys: Vec<String> = keys_cell
            .split('`')
            .skip(1)
            .step_by(2)
            .filter(|k| k.chars().all(|c| c.is_ascii_lowercase() || c == '_'))
            .map(String::from)
            .collect();
        let mut given = vec![format!("shape = \"{shape}\"")];
        let mut defaults = Vec::new();
        for (i, k) in keys.iter().enumerate() {
            // What the cell says of `k`: up to the next key.
            let after = keys_cell.split(&format!("`{k}`")).nth(1).unwrap_or("");
            let note = keys.get(i + 1).map_or(after, |next| {
                after.split(&format!("`{next}`")).next().unwrap()
            });
            match note.split("default ").nth(1) {
                Some(d) => {
                    let d = d.split([';', ')']).next().unwrap().trim().to_string();
                    defaults.push((k.clone(), d));
                }
                None => given.push(format!("{k} = {}", sample(k))),
            }
        }
        let set = format!("surface.initial={{{}}}", given.join(", "));
        let scene = Scene::load_with("surface-drop", std::slice::from_ref(&set))
            .unwrap_or_else(|e| panic!("scenes/README.md line {line}: --set {set}: {e}"));
        let initial = at(&json(&scene), "surface.initial").unwrap().clone();
        let held: BTreeSet<&str> = initial
            .as_object()
            .unwrap()
            .keys()
            .map(|s| s.as_str())
            .collect();
        let listed: BTreeSet<&str> = keys.iter().map(String::as_str).chain(["shape"]).collect();
        assert_eq!(
            held, listed,
            "scenes/README.md line {line}: the keys of `{shape}`"
        );
        for (k, d) in defaults {
            let d: toml::Table = format!("v = {d}").parse().unwrap_or_else(|e| {
                panic!("scenes/README.md line {line}: default `{d}` of `{k}`: {e}")
            });
            let d = serde_json::to_value(&d["v"]).unwrap();
            assert!(
                same(&d, &initial[&k]),
                "scenes/README.md line {line}: `{k}` of `{shape}` defaults to {}, documented {d}",
                initial[&k]
            );
        }
        shapes += 1;
    }
    assert_eq!(shapes, 5, "flat, bump, drops, standing, plane");
}

#[test]
fn the_builtin_scene_table_lists_the_builtins() {
    let text = scenes_readme();
    let table = md_tables(&text)
        .into_iter()
        .find(|t| t.header == ["name", "file", "what"])
        .expect("the built-in scene table");
    let listed: Vec<(String, String)> = table
        .rows
        .iter()
        .map(|(_, c)| (unquote(&c[0]), unquote(&c[1])))
        .collect();
    let builtin: Vec<(String, String)> = BUILTIN
        .iter()
        .map(|(n, _, _)| (n.to_string(), format!("{n}.toml")))
        .collect();
    assert_eq!(listed, builtin);
}

/// The parsers find what they must: a table with a row cut off by a paragraph is refused, a
/// row with an unescaped `|` is refused.
#[test]
fn the_table_parser_refuses_broken_tables() {
    let cut = "## `[x]`\n\n| key | type |\n|---|---|\n| `a` | b |\n\ntext\n| `c` | d |\n";
    assert!(std::panic::catch_unwind(|| md_tables(cut)).is_err());
    let pipe = "| key | type |\n|---|---|\n| `a` | `|v|` |\n";
    assert!(std::panic::catch_unwind(|| md_tables(pipe)).is_err());
    let escaped = "| key | type |\n|---|---|\n| `a` | `\\|v\\|` |\n";
    assert_eq!(md_tables(escaped)[0].rows[0].1, ["`a`", "`|v|`"]);
    let rows = vec![Row {
        line: 1,
        path: "t.speed".into(),
        table: "t".into(),
        key: "speed".into(),
        ty: "number > 0".into(),
        default: "5.0".into(),
    }];
    let r = |ty: &str| {
        let row = Row {
            ty: ty.into(),
            ..rows[0].clone()
        };
        parse_range(&row, &rows)
    };
    let lo = |r: Result<Option<Range>, String>| r.unwrap().unwrap().lo.unwrap();
    let hi = |r: Result<Option<Range>, String>| r.unwrap().unwrap().hi.unwrap();
    assert_eq!(hi(r("integer 1..=16384")).at, 16384.0);
    assert!(!lo(r("number > 0")).inclusive);
    assert_eq!(hi(r("number in [0, speed)")).at, 5.0);
    assert_eq!(lo(r("[r, g, b] in 0..1")).at, 0.0);
    assert_eq!(lo(r("number within ±100000")).at, -100000.0);
    assert!(r("number").unwrap().is_none());
    assert!(r("[x, y, z]").unwrap().is_none());
    assert!(r("number ≈ 3").unwrap().is_none());
    assert!(r("near < far ≤ 1e6 × near").is_err());
}
