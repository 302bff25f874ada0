//! The helper every table's checks report through, and the checks they share.

use super::SceneError;

/// Collects the first validation failure with its key, so the checks can run straight through
/// without an early return after each, and the user still sees the first problem in file order.
pub(super) struct Validator<'a> {
    origin: &'a str,
    error: Option<SceneError>,
}

/// Rust prints 1e308 as 309 digits and 1e-300 as 300 zeros; in a one-line message a number
/// that long is written in scientific notation instead, whichever check formatted it.
fn short_numbers(text: &str) -> String {
    const LONGEST: usize = 20;
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        let end = rest[start..]
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .map_or(rest.len(), |e| start + e);
        let run = &rest[start..end];
        out += &rest[..start];
        match run.parse::<f64>() {
            Ok(x) if run.len() > LONGEST => out += &format!("{x:e}"),
            _ => out += run,
        }
        rest = &rest[end..];
    }
    out + rest
}

impl<'a> Validator<'a> {
    pub(super) fn new(origin: &'a str) -> Self {
        Validator {
            origin,
            error: None,
        }
    }

    /// Whether a check has failed: later checks that would divide by, or loop over, a refused
    /// value stop here.
    pub(super) fn failed(&self) -> bool {
        self.error.is_some()
    }

    pub(super) fn finish(self) -> Result<(), SceneError> {
        self.error.map_or(Ok(()), Err)
    }

    pub(super) fn fail(&mut self, key: &str, problem: &str) {
        if self.error.is_none() {
            self.error = Some(SceneError::Invalid {
                origin: self.origin.to_string(),
                key: key.to_string(),
                problem: short_numbers(problem),
            });
        }
    }

    pub(super) fn finite(&mut self, key: &str, x: f64) {
        if !x.is_finite() {
            self.fail(key, &format!("must be a finite number (got {x})"));
        }
    }

    pub(super) fn positive(&mut self, key: &str, x: f64) {
        if !(x.is_finite() && x > 0.0) {
            self.fail(key, &format!("must be a finite number > 0 (got {x})"));
        }
    }

    pub(super) fn non_negative(&mut self, key: &str, x: f64) {
        if !(x.is_finite() && x >= 0.0) {
            self.fail(key, &format!("must be a finite number ≥ 0 (got {x})"));
        }
    }

    pub(super) fn unit(&mut self, key: &str, x: f64) {
        if !(0.0..=1.0).contains(&x) {
            self.fail(key, &format!("must be in 0..1 (got {x})"));
        }
    }

    pub(super) fn range_u32(&mut self, key: &str, x: u32, lo: u32, hi: u32) {
        if x < lo || x > hi {
            self.fail(key, &format!("must be in {lo}..={hi} (got {x})"));
        }
    }

    /// Each component of a colour in 0..1, keyed `key[i]`.
    pub(super) fn colour(&mut self, key: &str, c: &[f32]) {
        for (i, x) in c.iter().enumerate() {
            self.unit(&format!("{key}[{i}]"), *x as f64);
        }
    }

    /// Each component finite, keyed `key[i]`.
    pub(super) fn finite_all(&mut self, key: &str, xs: &[f64]) {
        for (i, x) in xs.iter().enumerate() {
            self.finite(&format!("{key}[{i}]"), *x);
        }
    }
}

/// A count for a message: whole below 10¹⁵, then in powers of ten.
pub(super) fn count(x: f64) -> String {
    match x {
        x if !x.is_finite() => "over 1e308".into(),
        x if x < 1e15 => format!("{x:.0}"),
        x => format!("{x:.2e}"),
    }
}

/// A value for a message: as written for everyday sizes, in powers of ten for the others (so
/// 1e300 is not three hundred digits).
pub(super) fn number(x: f64) -> String {
    if x == 0.0 || (1e-4..1e15).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Four significant digits, in powers of ten outside everyday sizes.
pub(super) fn short(x: f64) -> String {
    match (1e-3..1e4).contains(&x.abs()) {
        true => {
            let decimals = (3 - x.abs().log10().floor() as i32).max(0) as usize;
            let s = format!("{x:.decimals$}");
            match s.contains('.') {
                true => s.trim_end_matches('0').trim_end_matches('.').to_string(),
                false => s,
            }
        }
        false => format!("{x:.3e}"),
    }
}

#[cfg(test)]
pub(super) mod testing {
    use crate::scene::{Scene, SceneError};

    pub fn parse(text: &str) -> Result<Scene, SceneError> {
        Scene::from_toml(text, "test.toml", "test")
    }

    /// Each document is refused naming its key.
    pub fn assert_refused(cases: &[(&str, &str)]) {
        for (text, key) in cases {
            match parse(text) {
                Err(SceneError::Invalid { key: k, .. }) => assert_eq!(&k, key, "{text}"),
                other => panic!("{text}: expected invalid {key}, got {other:?}"),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn numbers_of_hundreds_of_digits_are_written_short() {
        let huge = format!("got {}", 1e308);
        assert_eq!(super::short_numbers(&huge), "got 1e308");
        let tiny = format!("(got -{}) in 0.01..=1000", 1e-300);
        assert_eq!(super::short_numbers(&tiny), "(got -1e-300) in 0.01..=1000");
        let plain = "at most 93.75 (got 1.5e300), sph.blocks[0][2]";
        assert_eq!(super::short_numbers(plain), plain);
    }
}
