//! `--part I/N`: the I-th of N contiguous pieces of a render's written frames, so a job array
//! (Slurm, a Kubernetes Indexed Job, a render farm's chunks) can share one render. Part I is
//! taken from the command line or, with `auto`, from the engine's task index.
//!
//! The written frames are split, not the simulated ones: with `--every K` each part gets as
//! many written frames as the others (±1), so no part idles while another encodes.

use std::fmt;
use std::str::FromStr;

use super::selection::Selection;

/// Most parts a render may be split into: far above any array a scheduler runs for one render
/// (Slurm's default `MaxArraySize` is 1001), and each part holds a claim file in the folder.
pub const MAX_PARTS: u64 = 100_000;

/// `--part` as written: a fixed index, or `auto` with or without the count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PartSpec {
    Fixed {
        index: u64,
        count: u64,
    },
    /// From `SLURM_ARRAY_TASK_ID` or `JOB_COMPLETION_INDEX`; the count, when not given, from
    /// `SLURM_ARRAY_TASK_COUNT`.
    Auto {
        count: Option<u64>,
    },
}

/// One part of a render: `index` of `count`, 0-based.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Part {
    pub index: u64,
    pub count: u64,
}

impl fmt::Display for Part {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for PartSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<PartSpec, String> {
        let usage = "write I/N (0-based: 0/4 … 3/4), auto/N or auto";
        let count = |n: &str| -> Result<u64, String> {
            let n: u64 = n
                .trim()
                .parse()
                .map_err(|_| format!("`{s}`: the count `{n}` is not a whole number; {usage}"))?;
            if n == 0 || n > MAX_PARTS {
                return Err(format!(
                    "`{s}`: the count must be 1 to {MAX_PARTS} parts; {usage}"
                ));
            }
            Ok(n)
        };
        let s = s.trim();
        if s.eq_ignore_ascii_case("auto") {
            return Ok(PartSpec::Auto { count: None });
        }
        let Some((i, n)) = s.split_once('/') else {
            return Err(format!("`{s}` is not a part; {usage}"));
        };
        let count = count(n)?;
        if i.trim().eq_ignore_ascii_case("auto") {
            return Ok(PartSpec::Auto { count: Some(count) });
        }
        let index: u64 = i
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: the index `{i}` is not a whole number; {usage}"))?;
        if index >= count {
            return Err(format!(
                "`{s}`: parts are numbered from 0, so the last of {count} is {}/{count}",
                count - 1
            ));
        }
        Ok(PartSpec::Fixed { index, count })
    }
}

impl PartSpec {
    /// The part this process renders, reading the engine's task index from `env` for `auto`.
    pub fn resolve(self, env: impl Fn(&str) -> Option<String>) -> Result<Part, String> {
        match self {
            PartSpec::Fixed { index, count } => Ok(Part { index, count }),
            PartSpec::Auto { count } => from_engine("--part", count, env),
        }
    }
}

/// `--variant auto`: the index of this task among `count` variants, from the engine as
/// `--part auto/N` reads it, its messages naming `--variant`.
pub fn variant_from_engine(
    count: u64,
    env: impl Fn(&str) -> Option<String>,
) -> Result<u64, String> {
    from_engine("--variant", Some(count), env).map(|p| p.index)
}

fn number(
    flag: &str,
    env: &impl Fn(&str) -> Option<String>,
    key: &str,
) -> Result<Option<u64>, String> {
    match env(key) {
        None => Ok(None),
        Some(v) => v.trim().parse().map(Some).map_err(|_| {
            format!(
                "{flag} auto: ${key} is `{}`, not a whole number",
                v.escape_debug()
            )
        }),
    }
}

/// Slurm first (an array task also inherits nothing from Kubernetes), then Kubernetes.
fn from_engine(
    flag: &str,
    count: Option<u64>,
    env: impl Fn(&str) -> Option<String>,
) -> Result<Part, String> {
    let number = |key: &str| number(flag, &env, key);
    let fixed = match flag {
        "--part" => "--part I/N",
        _ => "--variant I",
    };
    let (index, count, source) = if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
        // Relative to the array's first index and its step: `--array=1-8` and `--array=0-14:2`
        // are both parts 0..8.
        let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        // Slurm never sets a step of 0: one there was not set by Slurm, and no index fits it.
        let step = number("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
        if step == 0 {
            return Err(format!(
                "{flag} auto: $SLURM_ARRAY_TASK_STEP is 0, which no Slurm array has (its step is 1 or more): unset it or give {fixed}"
            ));
        }
        let slurm_count = number("SLURM_ARRAY_TASK_COUNT")?;
        let Some(count) = count.or(slurm_count) else {
            return Err(
                "--part auto: $SLURM_ARRAY_TASK_COUNT is not set; give the count as --part auto/N"
                    .into(),
            );
        };
        if id < min || !(id - min).is_multiple_of(step) {
            return Err(format!(
                "{flag} auto: $SLURM_ARRAY_TASK_ID {id} is not in the array starting at {min} with step {step}"
            ));
        }
        (
            (id - min) / step,
            count,
            format!("$SLURM_ARRAY_TASK_ID {id} (array from {min}, step {step})"),
        )
    } else if let Some(i) = number("JOB_COMPLETION_INDEX")? {
        let Some(count) = count else {
            return Err(
                "--part auto: a Kubernetes Indexed Job does not say how many parts there are; give them as --part auto/N (N = the Job's completions)"
                    .into(),
            );
        };
        (i, count, format!("$JOB_COMPLETION_INDEX {i}"))
    } else {
        return Err(format!(
            "{flag} auto needs $SLURM_ARRAY_TASK_ID (a Slurm job array) or $JOB_COMPLETION_INDEX (a Kubernetes Indexed Job); neither is set: give {fixed}"
        ));
    };
    if flag == "--part" && (count == 0 || count > MAX_PARTS) {
        return Err(format!(
            "--part auto: {count} parts; a render is split into 1 to {MAX_PARTS}"
        ));
    }
    if index >= count {
        let what = if flag == "--part" {
            "parts"
        } else {
            "variants"
        };
        return Err(format!(
            "{flag} auto: {source} is {} {index}, but there are {count} {what} (0 to {})",
            &what[..what.len() - 1],
            count.saturating_sub(1)
        ));
    }
    Ok(Part { index, count })
}

/// The frames part `part` writes of `selection`: its contiguous share of the written frames,
/// as a range `first..=last`. The first `n mod N` parts get one frame more than the others.
pub fn range(selection: Selection, part: Part) -> Result<(u64, u64), String> {
    let written = selection.count();
    if part.count > written {
        return Err(format!(
            "--part {part}: the render writes {written} frame{}, so it splits into at most {written} part{}",
            if written == 1 { "" } else { "s" },
            if written == 1 { "" } else { "s" },
        ));
    }
    let (base, extra) = (written / part.count, written % part.count);
    let begin = part.index * base + part.index.min(extra);
    let len = base + u64::from(part.index < extra);
    Ok((selection.nth(begin), selection.nth(begin + len - 1)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn parts_parse_and_bad_ones_say_how_to_write_them() {
        assert_eq!("2/4".parse(), Ok(PartSpec::Fixed { index: 2, count: 4 }));
        assert_eq!("auto".parse(), Ok(PartSpec::Auto { count: None }));
        assert_eq!("auto/8".parse(), Ok(PartSpec::Auto { count: Some(8) }));
        for (bad, says) in [
            ("4/4", "the last of 4 is 3/4"),
            ("0/0", "1 to 100000"),
            ("1", "I/N"),
            ("a/4", "index `a`"),
            ("1/-2", "count `-2`"),
            ("0/100001", "1 to 100000"),
        ] {
            let e = bad.parse::<PartSpec>().unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn parts_cover_the_written_frames_once_in_order_and_as_equal_as_possible() {
        for (frames, every, n) in [(10, 1, 3), (400, 1, 4), (100, 7, 6), (5, 1, 5), (9, 2, 1)] {
            let s = Selection::new(None, every, frames);
            let mut all = Vec::new();
            let mut sizes = Vec::new();
            for index in 0..n {
                let (a, b) = range(s, Part { index, count: n }).unwrap();
                let mine = Selection::new(Some((a, b)), every, frames).frames();
                sizes.push(mine.len());
                all.extend(mine);
            }
            assert_eq!(all, s.frames(), "{frames} {every} {n}");
            let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
            assert!(hi - lo <= 1, "{sizes:?}");
        }
        // Inside --start/--end: 10..=19 in 4 parts is 10-12, 13-15, 16-17, 18-19.
        let s = Selection::new(Some((10, 19)), 1, 100);
        let r: Vec<_> = (0..4)
            .map(|index| range(s, Part { index, count: 4 }).unwrap())
            .collect();
        assert_eq!(r, [(10, 12), (13, 15), (16, 17), (18, 19)]);
        let e = range(Selection::new(None, 1, 3), Part { index: 0, count: 4 }).unwrap_err();
        assert!(e.contains("at most 3 parts"), "{e}");
    }

    #[test]
    fn auto_reads_slurm_relative_to_the_array_then_kubernetes() {
        let auto = PartSpec::Auto { count: None };
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
        ];
        assert_eq!(auto.resolve(env(&slurm)), Ok(Part { index: 4, count: 8 }));
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "6"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(auto.resolve(env(&stepped)), Ok(Part { index: 3, count: 4 }));
        let k8s = [("JOB_COMPLETION_INDEX", "2")];
        let four = PartSpec::Auto { count: Some(4) };
        assert_eq!(four.resolve(env(&k8s)), Ok(Part { index: 2, count: 4 }));
        for (spec, vars, says) in [
            (auto, &k8s[..], "auto/N"),
            (four, &[][..], "neither is set"),
            (
                four,
                &[("JOB_COMPLETION_INDEX", "4")][..],
                "there are 4 parts",
            ),
            (
                four,
                &[("JOB_COMPLETION_INDEX", "x")][..],
                "not a whole number",
            ),
            (
                auto,
                &[("SLURM_ARRAY_TASK_ID", "3")][..],
                "SLURM_ARRAY_TASK_COUNT",
            ),
        ] {
            let e = spec.resolve(env(vars)).unwrap_err();
            assert!(e.contains(says), "{vars:?}: {e}");
        }
        let zero = [
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_STEP", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        let e = auto.resolve(env(&zero)).unwrap_err();
        assert!(e.contains("$SLURM_ARRAY_TASK_STEP is 0"), "{e}");
        let e = variant_from_engine(3, env(&[])).unwrap_err();
        assert!(
            e.contains("give --variant I") && !e.contains("--part"),
            "{e}"
        );
        let e = variant_from_engine(3, env(&[("JOB_COMPLETION_INDEX", "3")])).unwrap_err();
        assert!(
            e.starts_with("--variant auto") && e.contains("3 variants"),
            "{e}"
        );
    }
}
