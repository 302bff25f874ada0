//! `splash bench`: run time against error. For each simulation a sweep over the settings that
//! trade speed for accuracy, each run timed and compared with a reference that does not come
//! from the thing measured (an analytic solution, an experiment, or a converged run). The result
//! is a table, a CSV file and a plot (error against wall time, log–log, one curve per method,
//! the Pareto front ringed).

pub mod fountain;
mod run;
pub use run::run;
mod plot;
pub mod sph;
pub mod stability;
pub mod surface;
pub mod throughput;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::output::{OutputError, atomic};

/// One timed, measured run.
#[derive(Debug, Clone)]
pub struct Sample {
    /// The curve it belongs to (the method, or the setting held fixed along the curve).
    pub method: String,
    /// What was varied along the curve, for this point.
    pub setting: String,
    /// Wall time of the simulation work, s (best of a few repeats for short runs).
    pub wall: f64,
    /// Relative error against the study's reference; NaN when the run blew up or was refused.
    pub error: f64,
    /// Error against a second reference where the study has one (else NaN).
    pub error2: f64,
    /// On the Pareto front: no other run is both faster and more accurate.
    pub pareto: bool,
}

impl Sample {
    pub fn new(method: &str, setting: String, wall: f64, error: f64) -> Sample {
        Sample {
            method: method.into(),
            setting,
            wall,
            error,
            error2: f64::NAN,
            pareto: false,
        }
    }
}

/// The sweep of one simulation.
#[derive(Debug, Clone)]
pub struct Study {
    pub name: &'static str,
    pub title: String,
    /// What `error` measures, against what.
    pub error_label: String,
    /// What `error2` measures, if the study has a second reference.
    pub error2_label: Option<String>,
    pub samples: Vec<Sample>,
    /// Which setting the built-in scenes use, and why, from these numbers.
    pub conclusion: String,
}

impl Study {
    /// Mark the runs no other run beats on both wall time and error.
    pub fn mark_pareto(&mut self) {
        let valid: Vec<(f64, f64)> = self
            .samples
            .iter()
            .filter(|s| s.error.is_finite())
            .map(|s| (s.wall, s.error))
            .collect();
        for s in &mut self.samples {
            s.pareto = s.error.is_finite()
                && !valid
                    .iter()
                    .any(|&(w, e)| w <= s.wall && e <= s.error && (w < s.wall || e < s.error));
        }
    }

    /// The runs as an aligned text table.
    pub fn table(&self) -> String {
        let mut t = format!("{}\nerror: {}\n", self.title, self.error_label);
        if let Some(l) = &self.error2_label {
            t += &format!("error 2: {l}\n");
        }
        t += &format!(
            "{:<36} {:<24} {:>10} {:>11} {:>11}  pareto\n",
            "method", "setting", "wall s", "error", "error 2"
        );
        for s in &self.samples {
            t += &format!(
                "{:<36} {:<24} {:>10.3e} {:>11} {:>11}  {}\n",
                s.method,
                s.setting,
                s.wall,
                fmt_error(s.error),
                fmt_error(s.error2),
                if s.pareto { "*" } else { "" }
            );
        }
        t + &format!("default: {}\n", self.conclusion)
    }

    /// `method,setting,wall_s,error,error2,pareto`, one row per run.
    pub fn write_csv(&self, w: &mut dyn Write) -> std::io::Result<()> {
        writeln!(w, "method,setting,wall_s,error,error2,pareto")?;
        for s in &self.samples {
            writeln!(
                w,
                "{},{},{},{},{},{}",
                csv_field(&s.method),
                csv_field(&s.setting),
                s.wall,
                s.error,
                s.error2,
                s.pareto
            )?;
        }
        Ok(())
    }
}

fn fmt_error(e: f64) -> String {
    if e.is_nan() {
        "-".into()
    } else {
        format!("{e:.3e}")
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.into()
    }
}

/// What `splash bench` can study: a simulation's run time against error, or the stability maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Which {
    Fountain,
    Surface,
    Sph,
    /// Stability maps (height field: Courant × damping; SPH: stiffness × dt, mass × h).
    Stability,
}

impl Which {
    pub fn name(self) -> &'static str {
        match self {
            Which::Fountain => "fountain",
            Which::Surface => "surface",
            Which::Sph => "sph",
            Which::Stability => "stability",
        }
    }

    /// The names of the studies or maps this writes, each as `<name>.csv` and `<name>.png`.
    pub fn files(self) -> &'static [&'static str] {
        match self {
            Which::Fountain => &[fountain::NAME],
            Which::Surface => &[surface::NAME, surface::RING],
            Which::Sph => &[sph::DAM_BREAK, sph::HYDROSTATIC, throughput::NAME],
            Which::Stability => &[
                stability::SURFACE,
                stability::SPH_STIFFNESS,
                stability::SPH_MASS,
            ],
        }
    }

    /// The run time against error studies (none for the stability maps).
    pub fn studies(self, quick: bool) -> Vec<Study> {
        let mut v = match self {
            Which::Fountain => vec![fountain::study(quick)],
            Which::Surface => vec![surface::study(quick), surface::ring_study(quick)],
            Which::Sph => vec![
                sph::study(quick),
                sph::hydrostatic_study(quick),
                throughput::study(quick),
            ],
            Which::Stability => Vec::new(),
        };
        v.iter_mut().for_each(Study::mark_pareto);
        v
    }
}

/// Where a study's files went.
pub struct Written {
    pub csv: PathBuf,
    pub plot: PathBuf,
}

/// `DIR/<name>.csv` and `DIR/<name>.png`, each put in place by `output::atomic`.
pub fn write(study: &Study, dir: &Path) -> std::io::Result<Written> {
    let mut csv = Vec::new();
    study.write_csv(&mut csv)?;
    write_pair(dir, study.name, &csv, plot::render(study))
}

/// `DIR/<map>.csv` and `DIR/<map>.png`.
pub fn write_map(map: &stability::Map, dir: &Path) -> std::io::Result<Written> {
    let mut csv = Vec::new();
    map.write_csv(&mut csv)?;
    write_pair(dir, map.name, &csv, map.render())
}

/// The files a study or map named `name` writes into `dir`.
pub fn files_of(dir: &Path, name: &str) -> Written {
    Written {
        csv: dir.join(format!("{name}.csv")),
        plot: dir.join(format!("{name}.png")),
    }
}

fn write_pair(
    dir: &Path,
    name: &str,
    csv: &[u8],
    png: Result<Vec<u8>, String>,
) -> std::io::Result<Written> {
    let written = files_of(dir, name);
    write_atomic(&written.csv, csv)?;
    write_atomic(&written.plot, &png.map_err(std::io::Error::other)?)?;
    Ok(written)
}

fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    atomic::write_bytes(path, bytes).map_err(OutputError::into_io)?;
    Ok(())
}

/// The best wall time of `f` (and its last result): runs under 0.1 s are repeated, up to 0.3 s
/// in all, since a shared machine only ever makes a run slower.
pub fn timed<T>(mut f: impl FnMut() -> T) -> (f64, T) {
    let (mut best, mut total) = (f64::INFINITY, 0.0);
    loop {
        let t0 = Instant::now();
        let out = f();
        let t = t0.elapsed().as_secs_f64();
        best = best.min(t);
        total += t;
        if t >= 0.1 || total >= 0.3 {
            return (best, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study(points: &[(f64, f64)]) -> Study {
        Study {
            name: "t",
            title: "t".into(),
            error_label: "e".into(),
            error2_label: None,
            samples: points
                .iter()
                .map(|&(w, e)| Sample::new("m", format!("{w}"), w, e))
                .collect(),
            conclusion: String::new(),
        }
    }

    #[test]
    fn the_pareto_front_is_the_runs_nothing_beats_on_both_counts() {
        let mut s = study(&[
            (1.0, 0.1),
            (2.0, 0.01),
            (2.0, 0.05), // slower than (1, 0.1)? no: same time as (2, 0.01), worse error
            (3.0, 0.01), // as accurate as (2, 0.01), slower
            (0.5, f64::NAN),
            (4.0, 0.001),
        ]);
        s.mark_pareto();
        let front: Vec<bool> = s.samples.iter().map(|s| s.pareto).collect();
        assert_eq!(front, [true, true, false, false, false, true]);
    }

    #[test]
    fn csv_quotes_fields_with_commas() {
        let mut s = study(&[(1.0, 0.5)]);
        s.samples[0].setting = "a, b".into();
        let mut out = Vec::new();
        s.write_csv(&mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert_eq!(text.lines().nth(1), Some("m,\"a, b\",1,0.5,NaN,false"));
    }

    #[test]
    fn the_plot_is_a_png_of_the_chosen_size() {
        let mut s = study(&[(0.01, 0.1), (0.1, 0.01), (1.0, 1e-17), (2.0, f64::NAN)]);
        s.mark_pareto();
        let png = plot::render(&s).unwrap();
        let img = image::load_from_memory(&png).unwrap();
        assert_eq!((img.width(), img.height()), (plot::WIDTH, plot::HEIGHT));
    }
}
