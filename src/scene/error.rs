//! What a scene error says: its kinds, and toml's and serde's messages put in one line and
//! in a scene writer's words.

use super::MAX_SCENE_BYTES;

/// serde names what it expected by Rust type (`expected u32`, `expected struct Layer`, `a
/// sequence`): a scene's writer reads TOML, so each is said in TOML's words, with the range of
/// a whole number written out. TOML's integers are 64-bit signed, so a 64-bit unsigned field
/// takes what TOML can write: up to 2⁶³ − 1 (a larger number is not an integer to TOML, and
/// `--set` reads it as a string).
pub(super) fn plain_words(message: &str) -> String {
    const WORDS: &[(&str, &str)] = &[
        ("u8", "a whole number from 0 to 255"),
        ("u16", "a whole number from 0 to 65535"),
        ("u32", "a whole number from 0 to 4294967295"),
        ("u64", "a whole number from 0 to 9223372036854775807"),
        ("usize", "a whole number from 0 to 9223372036854775807"),
        ("i32", "a whole number from -2147483648 to 2147483647"),
        (
            "i64",
            "a whole number from -9223372036854775808 to 9223372036854775807",
        ),
        ("f32", "a number"),
        ("f64", "a number"),
        ("a sequence", "an array"),
        ("a map", "a table"),
        ("a borrowed string", "a string"),
    ];
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(at) = rest.find("expected ") {
        let (head, tail) = rest.split_at(at + "expected ".len());
        out += head;
        // The whole word only: `u32` but not `u32s`.
        let ends = |w: &str| {
            tail.strip_prefix(w)
                .is_some_and(|r| !r.starts_with(|c: char| c.is_alphanumeric() || c == '_'))
        };
        rest = if let Some((w, plain)) = WORDS.iter().find(|(w, _)| ends(w)) {
            out += plain;
            &tail[w.len()..]
        } else if let Some(r) = tail.strip_prefix("struct ") {
            out += "a table";
            r.trim_start_matches(|c: char| c.is_alphanumeric() || c == '_')
        } else {
            tail
        };
    }
    (out + rest)
        .replace("invalid type: sequence", "invalid type: array")
        .replace("invalid type: map", "invalid type: table")
        .replace(
            "invalid type: floating point",
            "invalid type: decimal number",
        )
}

/// Text echoed from a document or the command line, for a one-line message: control characters
/// (a carriage return in a quoted key, a line break in a `--set`, an ANSI escape) escaped, so
/// the terminal prints them as written instead of acting on them.
pub(super) fn printable(text: &str) -> String {
    text.chars()
        .map(|c| match c.is_control() {
            true => c.escape_debug().to_string(),
            false => c.to_string(),
        })
        .collect()
}

/// toml's error as one line: where (line and column of its span in `text`) and what. Its own
/// message draws the line and a caret over several lines, and an error is one line here.
pub(super) fn one_line(e: &toml::de::Error, text: &str) -> String {
    let what = printable(&plain_words(
        &e.message()
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect::<Vec<_>>()
            .join("; "),
    ));
    let Some(at) = e.span().map(|s| s.start.min(text.len())) else {
        return what;
    };
    let before = &text[..text.floor_char_boundary(at)];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    // The line itself names the key; long lines are cut, control characters escaped.
    let source = printable(
        &text
            .lines()
            .nth(line - 1)
            .unwrap_or("")
            .trim()
            .chars()
            .take(80)
            .collect::<String>(),
    );
    format!("line {line}, column {column} (`{source}`): {what}")
}

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("{origin}: `{key}` {problem}")]
    Invalid {
        origin: String,
        key: String,
        problem: String,
    },
    #[error("cannot read scene file {path}: {cause}")]
    Io { path: String, cause: std::io::Error },
    #[error(
        "scene file {path} is larger than {} MiB, the most a scene file may be; a scene is a few kilobytes of TOML (is this the right file?)",
        MAX_SCENE_BYTES >> 20
    )]
    TooLarge { path: String },
    #[error(
        "unknown scene `{0}`: not a built-in scene (run `splash scenes` to list them) and no such .toml file"
    )]
    Unknown(String),
}

#[cfg(test)]
mod tests {
    use super::super::Scene;
    use super::plain_words;
    use crate::scene::validate::testing::parse;

    #[test]
    fn rust_types_in_parse_errors_are_said_in_words() {
        let e = parse("[output]\nframes = -3\n[fountain]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("expected a whole number from 0 to 4294967295") && !e.contains("u32"),
            "{e}"
        );
        let sets = |set: &str| {
            Scene::load_with("fountain", &[set.to_string()])
                .unwrap_err()
                .to_string()
        };
        let e = sets("fountain.seed=-5");
        assert!(
            e.contains("from 0 to 9223372036854775807") && !e.contains("u64"),
            "{e}"
        );
        assert!(e.contains("`fountain.seed`"), "{e}");
        // Beyond TOML's integers: the message gives the limit it can take.
        let e = sets("fountain.seed=18446744073709551615");
        assert!(e.contains("from 0 to 9223372036854775807"), "{e}");
        let e = sets("fountain.layers=[1]");
        assert!(
            e.contains("expected a table") && !e.contains("struct"),
            "{e}"
        );
        let e = sets("fountain.layers=1");
        assert!(
            e.contains("expected an array") && !e.contains("sequence"),
            "{e}"
        );
        let e = sets("output.samples=1.5");
        assert!(e.contains("decimal number `1.5`, expected a whole"), "{e}");
        // Only whole words are rewritten.
        assert_eq!(plain_words("expected u32s"), "expected u32s");
    }
}
