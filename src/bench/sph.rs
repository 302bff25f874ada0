//! SPH: the dam-break front (Z = x/a over T ∈ [1, 3]) against a converged high-resolution run
//! (DFSPH, the scene's solver), and against Martin & Moyce's experiment: DFSPH across spacing
//! and density tolerance beside WCSPH across spacing, CFL number, equation of state and kernel.

use std::time::Instant;

use super::{Sample, Study};
use crate::scene::{self, KernelSet, Scene, SolverKind, SphBox, StateEquation};
use crate::sim::sph::dim::D2;
use crate::sim::sph::validation::{MARTIN_MOYCE, dam_break_front, front_error, hydrostatic};

/// The studies' names: their tables, and their files in `bench --out`.
pub const DAM_BREAK: &str = "sph";
pub const HYDROSTATIC: &str = "sph-hydrostatic";

fn dam_break() -> scene::Sph {
    Scene::load("sph-dam-break")
        .expect("the built-in scene is valid")
        .sph()
        .cloned()
        .expect("it is an SPH scene")
}

fn with_solver(mut c: scene::Sph, solver: SolverKind) -> scene::Sph {
    c.solver = solver;
    c
}

/// Particles across the column's side a.
fn with_resolution(mut c: scene::Sph, across: u32) -> scene::Sph {
    c.spacing = c.blocks[0].size()[0] / across as f64;
    c
}

/// A run of a sweep, named by the values of what it sets: the driver labels its row from it,
/// and the conclusions find rows again by it.
trait Setting: Copy + PartialEq {
    /// The curve it is on (`Sample::method`).
    fn method(&self) -> &'static str;
    /// Its point on the curve (`Sample::setting`).
    fn setting(&self) -> String;
    /// Its point, where the run blew up.
    fn blew_up(&self) -> String {
        format!("{} (blew up)", self.setting())
    }
    /// The scene it runs: `base` with its settings.
    fn config(&self, base: &scene::Sph) -> scene::Sph;
}

/// What a finished run measured: the study's two errors, and a figure of its own (NaN if
/// none) for the conclusion.
struct Measured {
    error: f64,
    error2: f64,
    extra: f64,
}

/// One row of a sweep: its setting, the sample it lists, and `Measured::extra` if it finished.
struct Row<K> {
    key: K,
    sample: Sample,
    extra: Option<f64>,
}

/// The studies' shared driver: each setting's scene built from `base`, run (`run`, timed),
/// measured (`measure`, not timed), and listed in order; a run that fails has blown up.
fn sweep<K: Setting, R, E>(
    keys: Vec<K>,
    base: &scene::Sph,
    run: impl Fn(&scene::Sph) -> Result<R, E>,
    measure: impl Fn(R) -> Measured,
) -> Vec<Row<K>> {
    let mut rows = Vec::new();
    for key in keys {
        let cfg = key.config(base);
        let t0 = Instant::now();
        let result = run(&cfg);
        let wall = t0.elapsed().as_secs_f64();
        rows.push(match result {
            Ok(r) => {
                let m = measure(r);
                let mut sample = Sample::new(key.method(), key.setting(), wall, m.error);
                sample.error2 = m.error2;
                Row {
                    key,
                    sample,
                    extra: Some(m.extra),
                }
            }
            Err(_) => Row {
                key,
                sample: Sample::new(key.method(), key.blew_up(), wall, f64::NAN),
                extra: None,
            },
        });
    }
    rows
}

/// The run of `key`, if the sweep had it and it finished.
fn finished<K: Setting>(rows: &[Row<K>], key: K) -> Option<&Sample> {
    rows.iter()
        .find(|r| r.key == key && r.extra.is_some())
        .map(|r| &r.sample)
}

/// `samples` as a study, its Pareto front marked.
fn study_of(
    name: &'static str,
    title: String,
    error_label: String,
    error2_label: &str,
    samples: Vec<Sample>,
) -> Study {
    let mut study = Study {
        name,
        title,
        error_label,
        error2_label: Some(error2_label.into()),
        samples,
        conclusion: String::new(),
    };
    study.mark_pareto();
    study
}

/// The runs on the study's Pareto front, as `method / setting; …`.
fn pareto_front(s: &Study) -> String {
    let front: Vec<String> = s
        .samples
        .iter()
        .filter(|x| x.pareto)
        .map(|x| format!("{} / {}", x.method, x.setting))
        .collect();
    front.join("; ")
}

/// Particles across the column's side where the dam-break sweep varies tolerance and CFL.
const COMPARE_AT: u32 = 30;

/// A dam-break run: the curve it is on and its point there.
#[derive(Debug, Clone, Copy, PartialEq)]
enum DamBreak {
    /// DFSPH at the scene's density tolerance, this many particles across the column.
    Dfsph(u32),
    /// WCSPH with this equation of state and kernel, this many particles across.
    Wcsph(Wcsph, u32),
    /// DFSPH, [`COMPARE_AT`] across, at this density tolerance.
    Tolerance(f64),
    /// WCSPH Tait, Wendland, [`COMPARE_AT`] across, at this CFL number.
    Cfl(f64),
}

/// The WCSPH variants of the dam-break sweep: equation of state and kernel.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Wcsph {
    TaitWendland,
    LinearWendland,
    TaitSpiky,
    TaitMuller,
}

impl Wcsph {
    fn set(self, c: &mut scene::Sph) {
        match self {
            Wcsph::TaitWendland => {}
            Wcsph::LinearWendland => c.state = StateEquation::Linear,
            Wcsph::TaitSpiky => c.kernel = KernelSet::Spiky,
            Wcsph::TaitMuller => c.kernel = KernelSet::Muller,
        }
    }
}

impl Setting for DamBreak {
    fn method(&self) -> &'static str {
        match self {
            DamBreak::Dfsph(_) => "DFSPH, tolerance 0.05 %",
            DamBreak::Wcsph(Wcsph::TaitWendland, _) => "WCSPH Tait, Wendland, cfl 0.4",
            DamBreak::Wcsph(Wcsph::LinearWendland, _) => "WCSPH linear EOS, Wendland",
            DamBreak::Wcsph(Wcsph::TaitSpiky, _) => "WCSPH Tait, spiky",
            DamBreak::Wcsph(Wcsph::TaitMuller, _) => "WCSPH Tait, Müller (poly6 + spiky)",
            DamBreak::Tolerance(_) => "DFSPH, 900 p.: tolerance",
            DamBreak::Cfl(_) => "WCSPH Tait, Wendland, 900 p.: cfl",
        }
    }

    fn setting(&self) -> String {
        match *self {
            DamBreak::Dfsph(n) | DamBreak::Wcsph(_, n) => format!("{} particles", n * n),
            DamBreak::Tolerance(t) => format!("tolerance {} %", 100.0 * t),
            DamBreak::Cfl(cfl) => format!("cfl {cfl}"),
        }
    }

    fn config(&self, base: &scene::Sph) -> scene::Sph {
        let dfsph = |n| with_resolution(with_solver(base.clone(), SolverKind::Dfsph), n);
        let wcsph = |n| with_resolution(with_solver(base.clone(), SolverKind::Wcsph), n);
        match *self {
            DamBreak::Dfsph(n) => dfsph(n),
            DamBreak::Wcsph(v, n) => {
                let mut c = wcsph(n);
                v.set(&mut c);
                c
            }
            DamBreak::Tolerance(t) => {
                let mut c = dfsph(COMPARE_AT);
                c.density_tolerance = t;
                c
            }
            DamBreak::Cfl(cfl) => {
                let mut c = wcsph(COMPARE_AT);
                c.cfl = cfl;
                c
            }
        }
    }
}

pub fn study(quick: bool) -> Study {
    let base = dam_break();
    let reference_across = if quick { 60 } else { 100 };
    let sizes: &[u32] = if quick {
        &[20, 30, 40]
    } else {
        &[20, 30, 40, 60]
    };

    let t0 = Instant::now();
    let r = dam_break_front::<D2>(&with_resolution(
        with_solver(base.clone(), SolverKind::Dfsph),
        reference_across,
    ))
    .expect("the built-in dam break is stable at high resolution");
    let (ref_particles, reference) = (r.particles, r.max);
    let ref_wall = t0.elapsed().as_secs_f64();

    let mut keys = Vec::new();
    for &n in sizes {
        keys.extend([DamBreak::Dfsph(n), DamBreak::Wcsph(Wcsph::TaitWendland, n)]);
    }
    keys.extend([0.005, 0.001, 0.0001].map(DamBreak::Tolerance));
    keys.extend([0.2, 0.4, 0.8].map(DamBreak::Cfl));
    for &n in &sizes[..sizes.len().min(3)] {
        for v in [Wcsph::LinearWendland, Wcsph::TaitSpiky, Wcsph::TaitMuller] {
            keys.push(DamBreak::Wcsph(v, n));
        }
    }
    let rows = sweep(keys, &base, dam_break_front::<D2>, |f| Measured {
        error: front_error(&f.max, |k| reference[k].1).0,
        error2: front_error(&f.max, |k| MARTIN_MOYCE[k].1).0,
        extra: f64::NAN,
    });

    let mut samples: Vec<Sample> = rows.iter().map(|r| r.sample.clone()).collect();
    // The reference is the yardstick, not a contender: listed (with its own distance from the
    // experiment) but neither plotted nor on the front.
    let mut reference_row = Sample::new(
        "reference",
        format!("{ref_particles} particles"),
        ref_wall,
        f64::NAN,
    );
    reference_row.error2 = front_error(&reference, |k| MARTIN_MOYCE[k].1).0;
    samples.push(reference_row);

    let mut study = study_of(
        DAM_BREAK,
        format!("SPH dam break: front over T in [1, 3] vs a {ref_particles}-particle DFSPH run"),
        format!("worst front error vs the {ref_particles}-particle DFSPH run"),
        "worst front error vs Martin & Moyce (1952)",
        samples,
    );
    study.conclusion = conclusion(&study, &rows);
    study
}

/// Which setting the scene uses and how it fares, from the sweep's numbers.
fn conclusion(s: &Study, rows: &[Row<DamBreak>]) -> String {
    let mut text = String::from(
        "sph-dam-break uses DFSPH (density tolerance 0.05 %), Wendland C2, support 3 spacings, \
         cfl 0.4 and 1600 particles",
    );
    let describe = |x: &Sample| {
        format!(
            "{:.2} s, {:.1} % from the converged run, {:.1} % from the experiment",
            x.wall,
            100.0 * x.error,
            100.0 * x.error2
        )
    };
    // The scene's own setting: 40 particles across its column.
    if let Some(d) = finished(rows, DamBreak::Dfsph(40)) {
        text += &format!(" ({})", describe(d));
    }
    if let Some(w) = finished(rows, DamBreak::Wcsph(Wcsph::TaitWendland, 40)) {
        text += &format!("; WCSPH at the same spacing: {}", describe(w));
    }
    text += ". The front is the rightmost particle; finer spacing moves it towards the converged \
             run, which runs ahead of the experiment (see scenes/README.md for the convergence \
             to 25,600 particles). Pareto front: ";
    text + &pareto_front(s)
}

/// The resting-tank runs' methods: solver, equation of state, kernel, density tolerance.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Resting {
    Dfsph,
    /// DFSPH at a 0.01 % density tolerance.
    DfsphTight,
    WcsphTait,
    WcsphLinear,
    WcsphSpiky,
}

/// A resting-tank run: its method at a particle spacing (m).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tank {
    method: Resting,
    spacing: f64,
}

impl Tank {
    /// Particles along the 0.5 m column's side.
    fn across(&self) -> usize {
        (0.5 / self.spacing).round() as usize
    }
}

impl Setting for Tank {
    fn method(&self) -> &'static str {
        match self.method {
            Resting::Dfsph => "DFSPH, Wendland",
            Resting::DfsphTight => "DFSPH tolerance 0.01 %, Wendland",
            Resting::WcsphTait => "WCSPH Tait, Wendland",
            Resting::WcsphLinear => "WCSPH linear EOS, Wendland",
            Resting::WcsphSpiky => "WCSPH Tait, spiky",
        }
    }

    fn setting(&self) -> String {
        format!("{} particles", self.across().pow(2))
    }

    fn blew_up(&self) -> String {
        format!("{} (blew up)", self.across().pow(2))
    }

    fn config(&self, base: &scene::Sph) -> scene::Sph {
        let (dfsph, wcsph) = (SolverKind::Dfsph, SolverKind::Wcsph);
        let (tait, wendland) = (StateEquation::Tait, KernelSet::Wendland);
        let (solver, state, kernel) = match self.method {
            Resting::Dfsph | Resting::DfsphTight => (dfsph, tait, wendland),
            Resting::WcsphTait => (wcsph, tait, wendland),
            Resting::WcsphLinear => (wcsph, StateEquation::Linear, wendland),
            Resting::WcsphSpiky => (wcsph, tait, KernelSet::Spiky),
        };
        let mut c = base.clone();
        (c.spacing, c.solver, c.state, c.kernel) = (self.spacing, solver, state, kernel);
        if self.method == Resting::DfsphTight {
            c.density_tolerance = 1e-4;
        }
        c
    }
}

/// A 0.5 m column at rest in a 0.5 m wide tank, gravity eased in over 0.5 s, settled for 4 s:
/// pressure averaged over the last second against the weight above, ρ0·g·d with d the depth
/// the fluid above fills at rest density (error 1), and the interior density error (error 2),
/// across spacing, equation of state and kernel; the conclusion adds the instantaneous
/// snapshots' spread.
pub fn hydrostatic_study(quick: bool) -> Study {
    let mut base = dam_break();
    base.domain = SphBox::d2([0.0, 0.0, 0.5, 0.7]);
    base.blocks = vec![SphBox::d2([0.0, 0.0, 0.5, 0.5])];
    base.gravity_ramp = 0.5;
    base.sound_speed = 0.0;
    let seconds = if quick { 3.0 } else { 4.0 };
    let spacings: &[f64] = if quick {
        &[0.025, 0.0167]
    } else {
        &[0.025, 0.0167, 0.0125, 0.01]
    };
    let mut keys = Vec::new();
    for method in [
        Resting::Dfsph,
        Resting::DfsphTight,
        Resting::WcsphTait,
        Resting::WcsphLinear,
        Resting::WcsphSpiky,
    ] {
        keys.extend(spacings.iter().map(|&spacing| Tank { method, spacing }));
    }
    let run = |c: &scene::Sph| hydrostatic::<D2>(c, seconds);
    let rows = sweep(keys, &base, run, |r| Measured {
        error: r.pressure_error,
        error2: r.density_error,
        // The worst instantaneous snapshot.
        extra: r.pressure_error_snapshot,
    });
    let mut study = study_of(
        HYDROSTATIC,
        format!("SPH resting tank 0.5 m: pressure vs the weight above after {seconds} s"),
        "worst depth-band error of pressure (averaged over the last second) vs the weight above (ρ0·g·d)"
            .into(),
        "largest interior |ρ/ρ0 − 1|",
        rows.iter().map(|r| r.sample.clone()).collect(),
    );
    study.conclusion = hydrostatic_conclusion(&study, &rows);
    study
}

/// The least and the most of `values` (∞ and 0 when there are none).
fn span(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    (
        values.clone().fold(f64::INFINITY, f64::min),
        values.fold(0.0f64, f64::max),
    )
}

/// How the scenes' solver fares at rest, from the sweep's numbers.
fn hydrostatic_conclusion(study: &Study, rows: &[Row<Tank>]) -> String {
    // A method's finished runs' errors, and its snapshots' spread.
    let of = |method| rows.iter().filter(move |r| r.key.method == method);
    let range = |method, f: fn(&Sample) -> f64| {
        span(
            of(method)
                .filter(|r| r.sample.error.is_finite())
                .map(move |r| f(&r.sample)),
        )
    };
    let spread = |method| span(of(method).filter_map(|r| r.extra));
    let (dp0, dp1) = range(Resting::Dfsph, |x| x.error);
    let (dd0, dd1) = range(Resting::Dfsph, |x| x.error2);
    let (tp0, tp1) = range(Resting::DfsphTight, |x| x.error);
    let (wp0, wp1) = range(Resting::WcsphTait, |x| x.error);
    let (ds0, ds1) = spread(Resting::Dfsph);
    let (ws0, ws1) = spread(Resting::WcsphTait);
    format!(
        "the SPH scenes use DFSPH with Wendland C2 (support 3 spacings): pressure averaged over \
         the last second within {:.1}–{:.1} % of the weight above and interior density within \
         {:.2}–{:.2} % of rest across the spacings tried; at a 0.01 % density tolerance \
         pressure within {:.1}–{:.1} % (WCSPH Tait, c0 = 10·v_max: {:.1}–{:.1} %). One step's \
         pressure scatters more: the worst of three instantaneous snapshots is {:.1}–{:.1} % off \
         for DFSPH (each step's pressure is what its solve needed for that step's compression), \
         {:.1}–{:.1} % for WCSPH; Pareto front: {}",
        100.0 * dp0,
        100.0 * dp1,
        100.0 * dd0,
        100.0 * dd1,
        100.0 * tp0,
        100.0 * tp1,
        100.0 * wp0,
        100.0 * wp1,
        100.0 * ds0,
        100.0 * ds1,
        100.0 * ws0,
        100.0 * ws1,
        pareto_front(study)
    )
}
