//! SPH: the dam-break front (Z = x/a over T ∈ [1, 3]) against a converged high-resolution run
//! (DFSPH, the scene's solver), and against Martin & Moyce's experiment: DFSPH across spacing
//! and density tolerance beside WCSPH across spacing, CFL number, equation of state and kernel.

use std::time::Instant;

use super::{Sample, Study};
use crate::scene::{self, KernelSet, Scene, SolverKind, StateEquation};
use crate::sim::sph::validation::{MARTIN_MOYCE, dam_break_front, front_error, hydrostatic};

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
    c.spacing = (c.blocks[0][2] - c.blocks[0][0]) / across as f64;
    c
}

struct Variant {
    method: &'static str,
    setting: String,
    cfg: scene::Sph,
}

pub fn study(quick: bool) -> Study {
    let base = dam_break();
    let reference_across = if quick { 60 } else { 100 };
    let sizes: &[u32] = if quick {
        &[20, 30, 40]
    } else {
        &[20, 30, 40, 60]
    };
    let compare_at = 30;

    let t0 = Instant::now();
    let r = dam_break_front(&with_resolution(
        with_solver(base.clone(), SolverKind::Dfsph),
        reference_across,
    ))
    .expect("the built-in dam break is stable at high resolution");
    let (ref_particles, reference) = (r.particles, r.max);
    let ref_wall = t0.elapsed().as_secs_f64();

    let dfsph = with_solver(base.clone(), SolverKind::Dfsph);
    let wcsph = with_solver(base.clone(), SolverKind::Wcsph);
    let mut variants = Vec::new();
    for &n in sizes {
        variants.push(Variant {
            method: "DFSPH, tolerance 0.05 %",
            setting: format!("{} particles", n * n),
            cfg: with_resolution(dfsph.clone(), n),
        });
        variants.push(Variant {
            method: "WCSPH Tait, Wendland, cfl 0.4",
            setting: format!("{} particles", n * n),
            cfg: with_resolution(wcsph.clone(), n),
        });
    }
    for tolerance in [0.005, 0.001, 0.0001] {
        let mut c = with_resolution(dfsph.clone(), compare_at);
        c.density_tolerance = tolerance;
        variants.push(Variant {
            method: "DFSPH, 900 p.: tolerance",
            setting: format!("tolerance {} %", 100.0 * tolerance),
            cfg: c,
        });
    }
    for cfl in [0.2, 0.4, 0.8] {
        let mut c = with_resolution(wcsph.clone(), compare_at);
        c.cfl = cfl;
        variants.push(Variant {
            method: "WCSPH Tait, Wendland, 900 p.: cfl",
            setting: format!("cfl {cfl}"),
            cfg: c,
        });
    }
    type Change = fn(&mut scene::Sph);
    let others: [(&str, Change); 3] = [
        ("WCSPH linear EOS, Wendland", |c| {
            c.state = StateEquation::Linear
        }),
        ("WCSPH Tait, spiky", |c| c.kernel = KernelSet::Spiky),
        ("WCSPH Tait, Müller (poly6 + spiky)", |c| {
            c.kernel = KernelSet::Muller
        }),
    ];
    for &n in &sizes[..sizes.len().min(3)] {
        for (method, change) in others {
            let mut c = with_resolution(wcsph.clone(), n);
            change(&mut c);
            variants.push(Variant {
                method,
                setting: format!("{} particles", n * n),
                cfg: c,
            });
        }
    }

    let mut samples = Vec::new();
    for v in variants {
        let t0 = Instant::now();
        let run = dam_break_front(&v.cfg);
        let wall = t0.elapsed().as_secs_f64();
        samples.push(match run {
            Ok(f) => {
                let front = f.max;
                let mut s = Sample::new(
                    v.method,
                    v.setting,
                    wall,
                    front_error(&front, |k| reference[k].1).0,
                );
                s.error2 = front_error(&front, |k| MARTIN_MOYCE[k].1).0;
                s
            }
            Err(_) => Sample::new(v.method, format!("{} (blew up)", v.setting), wall, f64::NAN),
        });
    }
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

    let mut study = Study {
        name: "sph",
        title: format!(
            "SPH dam break: front over T in [1, 3] vs a {ref_particles}-particle DFSPH run"
        ),
        error_label: format!("worst front error vs the {ref_particles}-particle DFSPH run"),
        error2_label: Some("worst front error vs Martin & Moyce (1952)".into()),
        samples,
        conclusion: String::new(),
    };
    study.mark_pareto();
    study.conclusion = conclusion(&study);
    study
}

/// Which setting the scene uses and how it fares, from the sweep's numbers.
fn conclusion(s: &Study) -> String {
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
    if let Some(d) = s.find("DFSPH, tolerance 0.05 %", "1600 particles") {
        text += &format!(" ({})", describe(d));
    }
    if let Some(w) = s.find("WCSPH Tait, Wendland, cfl 0.4", "1600 particles") {
        text += &format!("; WCSPH at the same spacing: {}", describe(w));
    }
    text += ". The front is the rightmost particle; finer spacing moves it towards the converged \
             run, which runs ahead of the experiment (see scenes/README.md for the convergence \
             to 25,600 particles). Pareto front: ";
    let front: Vec<String> = s
        .samples
        .iter()
        .filter(|x| x.pareto)
        .map(|x| format!("{} / {}", x.method, x.setting))
        .collect();
    text + &front.join("; ")
}

/// A 0.5 m column at rest in a 0.5 m wide tank, gravity eased in over 0.5 s, settled for 4 s:
/// pressure averaged over the last second against the weight above, ρ0·g·d with d the depth
/// the fluid above fills at rest density (error 1), and the interior density error (error 2),
/// across spacing, equation of state and kernel; the conclusion adds the instantaneous
/// snapshots' spread.
pub fn hydrostatic_study(quick: bool) -> Study {
    let mut base = dam_break();
    base.domain = [0.0, 0.0, 0.5, 0.7];
    base.blocks = vec![[0.0, 0.0, 0.5, 0.5]];
    base.gravity_ramp = 0.5;
    base.sound_speed = 0.0;
    let seconds = if quick { 3.0 } else { 4.0 };
    let spacings: &[f64] = if quick {
        &[0.025, 0.0167]
    } else {
        &[0.025, 0.0167, 0.0125, 0.01]
    };
    let mut samples = Vec::new();
    // (method, worst instantaneous snapshot) of each run that finished.
    let mut snapshots: Vec<(&str, f64)> = Vec::new();
    for (method, solver, state, kernel) in [
        (
            "DFSPH, Wendland",
            SolverKind::Dfsph,
            StateEquation::Tait,
            KernelSet::Wendland,
        ),
        (
            "DFSPH tolerance 0.01 %, Wendland",
            SolverKind::Dfsph,
            StateEquation::Tait,
            KernelSet::Wendland,
        ),
        (
            "WCSPH Tait, Wendland",
            SolverKind::Wcsph,
            StateEquation::Tait,
            KernelSet::Wendland,
        ),
        (
            "WCSPH linear EOS, Wendland",
            SolverKind::Wcsph,
            StateEquation::Linear,
            KernelSet::Wendland,
        ),
        (
            "WCSPH Tait, spiky",
            SolverKind::Wcsph,
            StateEquation::Tait,
            KernelSet::Spiky,
        ),
    ] {
        for &dx in spacings {
            let mut c = base.clone();
            (c.spacing, c.solver, c.state, c.kernel) = (dx, solver, state, kernel);
            if method.starts_with("DFSPH tolerance 0.01 %") {
                c.density_tolerance = 1e-4;
            }
            let n = (0.5 / dx).round() as usize;
            let t0 = Instant::now();
            let run = hydrostatic(&c, seconds);
            let wall = t0.elapsed().as_secs_f64();
            samples.push(match run {
                Ok(r) => {
                    snapshots.push((method, r.pressure_error_snapshot));
                    let mut s = Sample::new(
                        method,
                        format!("{} particles", n * n),
                        wall,
                        r.pressure_error,
                    );
                    s.error2 = r.density_error;
                    s
                }
                Err(_) => Sample::new(method, format!("{} (blew up)", n * n), wall, f64::NAN),
            });
        }
    }
    let mut study = Study {
        name: "sph-hydrostatic",
        title: format!("SPH resting tank 0.5 m: pressure vs the weight above after {seconds} s"),
        error_label:
            "worst depth-band error of pressure (averaged over the last second) vs the weight above (ρ0·g·d)"
                .into(),
        error2_label: Some("largest interior |ρ/ρ0 − 1|".into()),
        samples,
        conclusion: String::new(),
    };
    study.mark_pareto();
    let front: Vec<String> = study
        .samples
        .iter()
        .filter(|x| x.pareto)
        .map(|x| format!("{} / {}", x.method, x.setting))
        .collect();
    let range = |method: &str, f: fn(&Sample) -> f64| {
        let v = study
            .samples
            .iter()
            .filter(|x| x.method == method && x.error.is_finite())
            .map(f);
        (
            v.clone().fold(f64::INFINITY, f64::min),
            v.fold(0.0f64, f64::max),
        )
    };
    let (dp0, dp1) = range("DFSPH, Wendland", |x| x.error);
    let (dd0, dd1) = range("DFSPH, Wendland", |x| x.error2);
    let (tp0, tp1) = range("DFSPH tolerance 0.01 %, Wendland", |x| x.error);
    let (wp0, wp1) = range("WCSPH Tait, Wendland", |x| x.error);
    let spread = |method: &str| {
        let v = snapshots.iter().filter(|s| s.0 == method).map(|s| s.1);
        (
            v.clone().fold(f64::INFINITY, f64::min),
            v.fold(0.0f64, f64::max),
        )
    };
    let (ds0, ds1) = spread("DFSPH, Wendland");
    let (ws0, ws1) = spread("WCSPH Tait, Wendland");
    study.conclusion = format!(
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
        front.join("; ")
    );
    study
}
