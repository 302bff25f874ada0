//! Stability maps: two parameters swept at a time; each cell records whether the program accepts
//! the setting (scene validation) and whether the numerics, run anyway, stay bounded. The
//! program must never accept a setting that blows up; refused-but-stable cells are its margin.

use std::io::Write;

use plotters::prelude::*;

use crate::scene::{self, Initial, Scene, SimConfig, SphBox};
use crate::sim::sph::dim::D2;
use crate::sim::sph::solver::Solver;
use crate::sim::surface::HeightField;

/// The maps' names: their tables, and their files in `bench --out`.
pub const SURFACE: &str = "stability-surface";
pub const SPH_STIFFNESS: &str = "stability-sph-stiffness";
pub const SPH_MASS: &str = "stability-sph-mass";

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Cell {
    pub accepted: bool,
    pub stable: bool,
}

impl Cell {
    const fn new(accepted: bool, stable: bool) -> Cell {
        Cell { accepted, stable }
    }

    fn symbol(self) -> char {
        match (self.accepted, self.stable) {
            (true, true) => 'o',
            (false, true) => '.',
            (false, false) => 'x',
            (true, false) => '!',
        }
    }

    /// Its colour on the plotted map.
    fn colour(self) -> RGBColor {
        match (self.accepted, self.stable) {
            (true, true) => RGBColor(80, 170, 90),
            (false, true) => RGBColor(235, 200, 80),
            (false, false) => RGBColor(200, 70, 60),
            (true, false) => RGBColor(0, 0, 0),
        }
    }
}

/// The plotted map's legend: each kind of cell and what it means.
const LEGEND: [(&str, Cell); 4] = [
    ("accepted, stable", Cell::new(true, true)),
    ("refused, stable (margin)", Cell::new(false, true)),
    ("refused, blew up", Cell::new(false, false)),
    ("accepted, blew up (a bug)", Cell::new(true, false)),
];

#[derive(Debug, Clone)]
pub struct Map {
    pub name: &'static str,
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    /// `cells[iy][ix]`.
    pub cells: Vec<Vec<Cell>>,
}

impl Map {
    fn sweep(
        name: &'static str,
        title: String,
        (x_label, xs): (&str, Vec<f64>),
        (y_label, ys): (&str, Vec<f64>),
        cell: impl Fn(f64, f64) -> Cell + Sync,
    ) -> Map {
        use rayon::prelude::*;
        let cells = ys
            .iter()
            .map(|&y| xs.par_iter().map(|&x| cell(x, y)).collect())
            .collect();
        Map {
            name,
            title,
            x_label: x_label.into(),
            y_label: y_label.into(),
            xs,
            ys,
            cells,
        }
    }

    /// Cells the program accepts but which blew up (must be none).
    pub fn accepted_unstable(&self) -> Vec<(f64, f64)> {
        let mut bad = Vec::new();
        for (iy, row) in self.cells.iter().enumerate() {
            for (ix, c) in row.iter().enumerate() {
                if c.accepted && !c.stable {
                    bad.push((self.xs[ix], self.ys[iy]));
                }
            }
        }
        bad
    }

    pub fn table(&self) -> String {
        let mut t = format!(
            "{}\nrows: {}, columns: {}\no accepted, stable   . refused, stable   x refused, blew up   ! accepted, blew up\n",
            self.title, self.y_label, self.x_label
        );
        t += &format!("{:>10} ", "");
        for x in &self.xs {
            t += &format!("{:>9}", format!("{x:.3e}"));
        }
        t += "\n";
        for (iy, row) in self.cells.iter().enumerate().rev() {
            t += &format!("{:>10.3e} ", self.ys[iy]);
            for c in row {
                t += &format!("{:>9}", c.symbol());
            }
            t += "\n";
        }
        let bad = self.accepted_unstable().len();
        t + &format!(
            "accepted but blew up: {bad} of {} cells\n",
            self.xs.len() * self.ys.len()
        )
    }

    pub fn write_csv(&self, w: &mut dyn Write) -> std::io::Result<()> {
        writeln!(
            w,
            "{},{},accepted,stable",
            csv_name(&self.x_label),
            csv_name(&self.y_label)
        )?;
        for (iy, row) in self.cells.iter().enumerate() {
            for (ix, c) in row.iter().enumerate() {
                writeln!(
                    w,
                    "{},{},{},{}",
                    self.xs[ix], self.ys[iy], c.accepted, c.stable
                )?;
            }
        }
        Ok(())
    }

    /// The map as coloured cells (log axes: the cell edges are geometric midpoints).
    pub fn render(&self) -> Result<Vec<u8>, String> {
        crate::font::register();
        let (w, h) = (super::plot::WIDTH, super::plot::HEIGHT);
        let (ex, ey) = (cell_edges(&self.xs), cell_edges(&self.ys));
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            let e = |e: DrawingAreaErrorKind<_>| e.to_string();
            root.fill(&WHITE).map_err(e)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(&self.title, ("sans-serif", 17))
                .margin(14)
                .x_label_area_size(44)
                .y_label_area_size(76)
                .build_cartesian_2d(
                    (ex[0]..ex[ex.len() - 1]).log_scale(),
                    (ey[0]..ey[ey.len() - 1]).log_scale(),
                )
                .map_err(e)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(self.x_label.as_str())
                .y_desc(self.y_label.as_str())
                .x_label_formatter(&|x| format!("{x:.2e}"))
                .y_label_formatter(&|y| format!("{y:.2e}"))
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(e)?;
            for (iy, row) in self.cells.iter().enumerate() {
                for (ix, &c) in row.iter().enumerate() {
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(ex[ix], ey[iy]), (ex[ix + 1], ey[iy + 1])],
                            c.colour().filled(),
                        )))
                        .map_err(e)?;
                }
            }
            for (label, c) in LEGEND {
                let col = c.colour();
                chart
                    .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                    .map_err(e)?
                    .label(label)
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 14, y + 5)], col.filled())
                    });
            }
            chart
                .configure_series_labels()
                .label_font(("sans-serif", 13))
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperLeft)
                .draw()
                .map_err(e)?;
            root.present().map_err(e)?;
        }
        super::plot::encode(w, h, rgb)
    }
}

/// The edges of cells centred on the log-spaced values `v`: the geometric midpoints between
/// them, and as far again beyond the first and the last.
fn cell_edges(v: &[f64]) -> Vec<f64> {
    let n = v.len();
    let mut e = vec![v[0] * (v[0] / v[1.min(n - 1)]).sqrt()];
    for k in 1..n {
        e.push((v[k - 1] * v[k]).sqrt());
    }
    e.push(v[n - 1] * (v[n - 1] / v[n.saturating_sub(2)]).sqrt());
    e
}

fn csv_name(label: &str) -> String {
    label
        .split(',')
        .next()
        .unwrap_or(label)
        .trim()
        .replace(' ', "_")
}

fn geometric(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64))
        .collect()
}

/// Height field: Courant number × damping. Accepted: the scene validates with auto substeps
/// off. Stable: a 32×32 grid of random bumps, 2000 steps, energy finite and not above twice
/// its start.
pub fn surface_map(quick: bool) -> Map {
    let n = if quick { 8 } else { 16 };
    let courants = geometric(0.1, 1.0, n);
    let dampings = geometric(0.01, 20.0, if quick { 4 } else { 8 });
    Map::sweep(
        SURFACE,
        "Height field: accepted and stable by Courant number and damping".into(),
        ("Courant number c·dt/h", courants),
        ("damping, 1/s", dampings),
        |r, d| {
            let mut s = Scene::load("surface-drop").expect("built-in scene");
            let w = s.surface_mut().expect("a wave scene");
            (w.cols, w.rows, w.cell_size, w.wave_speed) = (32, 32, 0.01, 0.5);
            w.dt = r * w.cell_size / w.wave_speed;
            w.auto_substeps = false;
            w.damping = d;
            w.initial = Initial::Drops {
                count: 6,
                amplitude: 0.01,
                width: 0.02,
                seed: 3,
            };
            let mut f = HeightField::new(w);
            let accepted = s.validate("stability map").is_ok();
            let e0 = f.energy();
            let mut stable = true;
            for step in 0..2000 {
                f.step();
                if step % 50 == 49 {
                    let e = f.energy();
                    if !e.is_finite() || e > 2.0 * e0 {
                        stable = false;
                        break;
                    }
                }
            }
            Cell { accepted, stable }
        },
    )
}

/// Run an SPH configuration as the render loop would for `seconds` (frames of 0.02 s, the guard
/// after each), without the scene's validation.
fn sph_stays_bounded(c: &scene::Sph, seconds: f64) -> bool {
    let mut s = Solver::<D2>::new(c);
    let frames = (seconds / 0.02).round() as usize;
    for k in 1..=frames {
        if s.advance_to(k as f64 * 0.02, 20_000).is_err() || s.check().is_err() {
            return false;
        }
    }
    true
}

/// Whether the falling-square scene with `c` validates, and whether `c` runs bounded anyway.
fn sph_cell(c: scene::Sph, seconds: f64) -> Cell {
    let stable = sph_stays_bounded(&c, seconds);
    let mut s = Scene::load("sph-falling-square").expect("built-in scene");
    s.sim = SimConfig::Sph(c);
    Cell {
        accepted: s.validate("stability map").is_ok(),
        stable,
    }
}

fn falling_square(quick: bool) -> scene::Sph {
    let mut c = Scene::load("sph-falling-square")
        .expect("built-in scene")
        .sph()
        .cloned()
        .expect("an SPH scene");
    if quick {
        // A smaller block: 0.15 m square.
        let [x, y, _] = c.blocks[0].min();
        c.blocks[0] = SphBox::d2([x, y, x + 0.15, y + 0.15]);
    }
    c
}

/// SPH: speed of sound (stiffness k = c0²) × fixed time step, on the falling square under
/// WCSPH (whose stiffness c0 is; DFSPH has none).
pub fn sph_stiffness_map(quick: bool) -> Map {
    let mut base = falling_square(quick);
    base.solver = crate::scene::SolverKind::Wcsph;
    let seconds = 0.8;
    let c0s = geometric(2.0, 60.0, if quick { 4 } else { 7 });
    let dts = geometric(2e-5, 2e-2, if quick { 6 } else { 10 });
    Map::sweep(
        SPH_STIFFNESS,
        format!("SPH falling square: stiffness × time step ({seconds} s simulated)"),
        ("fixed time step, s", dts),
        ("speed of sound c0, m/s (k = c0²)", c0s),
        |dt, c0| {
            let mut c = base.clone();
            c.sound_speed = c0;
            c.fixed_dt = Some(dt);
            sph_cell(c, seconds)
        },
    )
}

/// SPH: particle spacing (mass m = ρ0·dx² per metre of depth) × support h/dx, adaptive steps.
pub fn sph_mass_map(quick: bool) -> Map {
    let base = falling_square(quick);
    let seconds = 0.8;
    let spacings = geometric(0.01, 0.04, if quick { 3 } else { 5 });
    let supports = geometric(0.6, 6.0, if quick { 5 } else { 9 });
    Map::sweep(
        SPH_MASS,
        format!("SPH falling square: particle mass × smoothing length ({seconds} s simulated)"),
        (
            "particle mass ρ0·dx², kg/m",
            spacings.iter().map(|dx| 1000.0 * dx * dx).collect(),
        ),
        ("support h / dx", supports),
        |mass, support| {
            let mut c = base.clone();
            c.spacing = (mass / 1000.0).sqrt();
            c.support = support;
            sph_cell(c, seconds)
        },
    )
}

pub fn maps(quick: bool) -> Vec<Map> {
    vec![
        surface_map(quick),
        sph_stiffness_map(quick),
        sph_mass_map(quick),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_program_never_accepts_a_wave_setting_that_blows_up() {
        let m = surface_map(true);
        eprintln!("{}", m.table());
        assert_eq!(m.accepted_unstable(), []);
        // And the map is not trivial: both sides of the limit are in it.
        let all: Vec<Cell> = m.cells.iter().flatten().copied().collect();
        assert!(all.iter().any(|c| c.accepted) && all.iter().any(|c| !c.stable));
    }

    #[test]
    fn the_program_never_accepts_an_sph_setting_that_blows_up() {
        for m in [sph_stiffness_map(true), sph_mass_map(true)] {
            eprintln!("{}", m.table());
            assert_eq!(m.accepted_unstable(), [], "{}", m.name);
            let all: Vec<Cell> = m.cells.iter().flatten().copied().collect();
            assert!(all.iter().any(|c| c.accepted), "{}", m.name);
        }
    }
}
