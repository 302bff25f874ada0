//! SPH throughput on the run a user makes: the peers' dam break (`validation::peers_dam_break`
//! and its 3D form), walls included, the whole collapse to T = 3.2, in 2D and 3D. Each run's
//! wall time against its front error (99th-percentile x against Martin & Moyce; the rightmost
//! particle as the second error), and in the conclusion its particle-steps per second, pair
//! evaluations per second against the dense roofline measured at its size, and simulated seconds
//! per wall second.

use super::{Sample, Study};
use crate::scene::{self, SolverKind};
use crate::sim::SimError;
use crate::sim::sph::dim::{D2, D3, Dim};
use crate::sim::sph::roofline::Roofline;
use crate::sim::sph::solver::Solver;
use crate::sim::sph::validation::{
    DamBreakRun, Fronts, MARTIN_MOYCE, dam_break_run, experiment_error, peers_dam_break,
    peers_dam_break_3d,
};

pub const NAME: &str = "sph-throughput";

/// What one run measured.
struct Run {
    dims: usize,
    particles: usize,
    wall: f64,
    fronts: Fronts,
    particle_steps: f64,
    pairs: f64,
    roofline: f64,
    simulated: f64,
}

/// The dam break of `c` to T = 3.2 with the front taken at Martin & Moyce's times (outside
/// the timing), and the dense roofline at its size and mean neighbour count, measured before
/// and after it (the best of the two).
fn run<D: Dim>(c: &scene::Sph) -> Result<Run, SimError> {
    // The lattice's neighbour count stands in for the run's before it has run.
    let before = Roofline::measure::<D>(Solver::<D>::new(c).len(), if D::N == 3 { 32 } else { 28 });
    let DamBreakRun {
        fronts,
        solver: s,
        wall,
    } = dam_break_run::<D>(c)?;
    let t_end = MARTIN_MOYCE[MARTIN_MOYCE.len() - 1].0 * (c.blocks[0].size()[0] / c.gravity).sqrt();
    let e = s.pair_evals;
    let steps = s.progress.substeps_particles as f64;
    let neighbours = (e.search as f64 / steps.max(1.0)).round() as usize;
    let roofline = Roofline::measure::<D>(s.len(), neighbours)
        .best(before)
        .rate_for(&e);
    Ok(Run {
        dims: D::N,
        particles: s.len(),
        wall,
        fronts,
        particle_steps: steps / wall,
        pairs: e.total() as f64 / wall,
        roofline,
        simulated: t_end / wall,
    })
}

pub fn study(quick: bool) -> Study {
    // Particles across the column: 2D 100 and 200 (10k, 40k), 3D 37 and 58 (~50k, ~200k).
    let (two, three): (&[u32], &[u32]) = if quick {
        (&[40], &[20])
    } else {
        (&[100, 200], &[37, 58])
    };
    let runs = two
        .iter()
        .map(|&n| run::<D2>(&peers_dam_break(n, SolverKind::Dfsph)))
        .chain(three.iter().map(|&n| run::<D3>(&peers_dam_break_3d(n))));
    let mut samples = Vec::new();
    let mut figures = Vec::new();
    for (r, across) in runs.zip(two.iter().chain(three)) {
        match r {
            Ok(r) => {
                let e = experiment_error(&r.fronts);
                let mut sample = Sample::new(
                    if r.dims == 2 { "2D DFSPH" } else { "3D DFSPH" },
                    format!("{} particles", r.particles),
                    r.wall,
                    e.mean_p99,
                );
                sample.error2 = e.mean;
                samples.push(sample);
                figures.push(format!(
                    "{}D {} particles: {:.3e} particle-steps/s, {:.3e} pair evaluations/s \
                     ({:.0} % of the dense roofline's {:.3e}), {:.3} simulated s per wall s",
                    r.dims,
                    r.particles,
                    r.particle_steps,
                    r.pairs,
                    100.0 * r.pairs / r.roofline,
                    r.roofline,
                    r.simulated
                ));
            }
            Err(_) => samples.push(Sample::new(
                "DFSPH",
                format!("{across} across (blew up)"),
                f64::NAN,
                f64::NAN,
            )),
        }
    }
    let mut study = Study {
        name: NAME,
        title: "SPH throughput: the peers' dam break to T = 3.2, walls included, whole runs".into(),
        error_label: "mean front error (99th-percentile x) vs Martin & Moyce over T in [1, 3]"
            .into(),
        error2_label: Some("mean front error (rightmost particle) vs Martin & Moyce".into()),
        samples,
        conclusion: String::new(),
    };
    study.conclusion = format!(
        "the SPH scenes use DFSPH; {} threads. {}",
        rayon::current_num_threads(),
        figures.join("; ")
    );
    study
}
