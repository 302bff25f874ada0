//! splash's SPH against its peers, in one run: salva2d (dimforge, DFSPH) on the same dam-break
//! block, and SPlisHSPlasH 2.19 (through the workplace's harness) on the peers' dam break.
//!
//!   cargo run --release -p splash-peers                  throughput on the dam-break block
//!   cargo run --release -p splash-peers -- accuracy      front error, splash and salva2d
//!   cargo run --release -p splash-peers -- dam-break [ACROSS]
//!       the peers' dam break (`../shared/peers/README.md`, default 80 across = 6,400
//!       particles): splash DFSPH and WCSPH, SPlisHSPlasH 2.19 DFSPH through the workplace's
//!       `splishsplash_front.py` (set SPLASH_PEERS_PYTHON to a venv's python with
//!       pysplishsplash; SPLASH_PEERS_HARNESS if the harness is not in ../shared/peers) and
//!       salva2d, one run each back to back: wall time, its ratio to splash DFSPH's, and the
//!       front error (rightmost particle and 99th-percentile x) against Martin & Moyce
//!   cargo run --release -p splash-peers -- dam-break-3d [ACROSS]
//!       the peers' 3D dam break (default 37 across, ~50k particles; 58 is ~200k): splash
//!       DFSPH and SPlisHSPlasH 2.19 DFSPH (`splishsplash_front3d.py`, same variables) at the
//!       same spacing, back to back: wall time of the steps, splash's over SPlisHSPlasH's, and
//!       both front errors
//!
//! Both simulate the block of `sph-dam-break` (a 0.4 m square column in a 2.4 m × 0.8 m tank) at
//! the same particle spacing, from rest, for 0.02 s after a 0.005 s warm-up, each choosing its
//! own substeps (splash: CFL-limited WCSPH; salva2d: its CFL timestep manager with DFSPH). The
//! figure is particle-steps per second: particles × substeps / wall time.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use salva2d::LiquidWorld;
use salva2d::math::Vector;
use salva2d::object::interaction_groups::InteractionGroups;
use salva2d::object::{Boundary, Fluid};
use salva2d::solver::DFSPHSolver;
use splash::scene::{Scene, SolverKind};
use splash::sim::sph::dim::{D2, D3};
use splash::sim::sph::solver::Solver;
use splash::sim::sph::validation::{
    Fronts, MARTIN_MOYCE, SCORED, dam_break_front, experiment_error, peers_dam_break,
    peers_dam_break_3d,
};

fn block(particles: usize) -> splash::scene::Sph {
    let mut c = Scene::load("sph-dam-break")
        .unwrap()
        .sph()
        .cloned()
        .unwrap();
    let a = c.blocks[0].size()[0];
    c.spacing = a / (particles as f64).sqrt();
    c
}

/// (particle-steps per second, wall seconds for the 0.02 s simulated).
fn splash_rate(c: &splash::scene::Sph) -> (f64, f64) {
    let mut s = Solver::<D2>::new(c);
    s.advance_to(0.005, u32::MAX).unwrap();
    let n0 = s.progress.substeps_particles;
    let t0 = Instant::now();
    s.advance_to(0.025, u32::MAX).unwrap();
    let wall = t0.elapsed().as_secs_f64();
    ((s.progress.substeps_particles - n0) as f64 / wall, wall)
}

fn salva_world(c: &splash::scene::Sph) -> (LiquidWorld, usize) {
    let dx = c.spacing as f32;
    let r = dx / 2.0;
    // Kernel radius 4r = 2 spacings, SPlisHSPlasH's convention, which salva follows.
    let mut world = LiquidWorld::new(
        DFSPHSolver::<salva2d::kernel::CubicSplineKernel, salva2d::kernel::CubicSplineKernel>::new(
        ),
        r,
        2.0,
        1.0,
    );
    let (lo, size) = (c.blocks[0].min(), c.blocks[0].size());
    let (nx, ny) = (
        (size[0] / c.spacing).round() as usize,
        (size[1] / c.spacing).round() as usize,
    );
    let mut fluid = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            fluid.push(Vector::new(
                lo[0] as f32 + (i as f32 + 0.5) * dx,
                lo[1] as f32 + (j as f32 + 0.5) * dx,
            ));
        }
    }
    let n = fluid.len();
    world.add_fluid(Fluid::new(
        fluid,
        r,
        c.rest_density as f32,
        InteractionGroups::default(),
    ));
    // Three layers of boundary particles around the tank, as splash's walls.
    let (d, dsize) = (c.domain.min(), c.domain.size());
    let layers = 3;
    let (w, h) = (
        (dsize[0] / c.spacing).round() as i64,
        (dsize[1] / c.spacing).round() as i64,
    );
    let mut wall = Vec::new();
    for j in -layers..h + layers {
        for i in -layers..w + layers {
            if i < 0 || j < 0 || i >= w || j >= h {
                wall.push(Vector::new(
                    d[0] as f32 + (i as f32 + 0.5) * dx,
                    d[1] as f32 + (j as f32 + 0.5) * dx,
                ));
            }
        }
    }
    world.add_boundary(Boundary::new(wall, InteractionGroups::default()));
    (world, n)
}

fn salva_rate(c: &splash::scene::Sph) -> (f64, f64) {
    let (mut world, n) = salva_world(c);
    let g = Vector::new(0.0, -c.gravity as f32);
    world.step(0.005, &g);
    // The counters restart with every step: add them up.
    let mut substeps = 0;
    let t0 = Instant::now();
    for _ in 0..20 {
        world.step(0.001, &g);
        substeps += world.counters.nsubsteps;
    }
    let wall = t0.elapsed().as_secs_f64();
    ((n * substeps) as f64 / wall, wall)
}

/// salva2d's dam-break front at Martin & Moyce's times (rightmost particle and 99th-percentile
/// x, over a), and the wall time of its steps.
fn salva_fronts(c: &splash::scene::Sph) -> (Fronts, f64) {
    let (mut world, n) = salva_world(c);
    let g = Vector::new(0.0, -c.gravity as f32);
    let a = c.blocks[0].size()[0];
    let (mut t, mut wall) = (0.0f64, 0.0f64);
    let (mut max, mut p99) = (Vec::new(), Vec::new());
    for (t_star, _) in MARTIN_MOYCE {
        let target = t_star * (a / c.gravity).sqrt();
        let t0 = Instant::now();
        while t < target - 1e-9 {
            let dt = (target - t).min(0.001);
            world.step(dt as f32, &g);
            t += dt;
        }
        wall += t0.elapsed().as_secs_f64();
        let mut xs: Vec<f64> = world.fluids().as_slice()[0]
            .positions
            .iter()
            .map(|p| p.x as f64 - c.domain.min()[0])
            .collect();
        xs.sort_by(f64::total_cmp);
        let last = xs.len() - 1;
        max.push((t_star, xs[last] / a));
        p99.push((t_star, xs[(0.99 * last as f64).round() as usize] / a));
    }
    let fronts = Fronts {
        particles: n,
        max,
        p99,
    };
    (fronts, wall)
}

/// The workplace's SPlisHSPlasH harnesses: the 2D dam break and the 3D one.
const HARNESS_2D: &str = "splishsplash_front.py";
const HARNESS_3D: &str = "splishsplash_front3d.py";

/// Where SPlisHSPlasH is run from: `SPLASH_PEERS_PYTHON`, the Python of a venv with
/// pysplishsplash 2.19.0 (`../shared/peers/README.md`), and the harness folder
/// (`SPLASH_PEERS_HARNESS`, default the workplace's `shared/peers`).
struct SplishSplash {
    python: PathBuf,
    harness: PathBuf,
}

impl SplishSplash {
    fn find() -> Result<SplishSplash, String> {
        let python = std::env::var_os("SPLASH_PEERS_PYTHON").map(PathBuf::from).ok_or(
            "set SPLASH_PEERS_PYTHON to the python of a venv with pysplishsplash 2.19.0 (../shared/peers/README.md)",
        )?;
        let harness = std::env::var_os("SPLASH_PEERS_HARNESS")
            .map(PathBuf::from)
            .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/peers"));
        if !python.is_file() {
            return Err(format!("SPLASH_PEERS_PYTHON: no file {}", python.display()));
        }
        for script in [HARNESS_2D, HARNESS_3D] {
            if !harness.join(script).is_file() {
                return Err(format!(
                    "no {}; set SPLASH_PEERS_HARNESS to the folder holding {script}",
                    harness.join(script).display()
                ));
            }
        }
        Ok(SplishSplash { python, harness })
    }

    /// Run the harness `script`'s DFSPH (`--method 4`) at `across`; the fronts at Martin &
    /// Moyce's times (interpolated between its steps), the time steps' wall time and the
    /// set-up time.
    fn run(&self, script: &str, across: u32, threads: usize) -> Result<(Fronts, f64, f64), String> {
        let build = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/peers");
        std::fs::create_dir_all(&build).map_err(|e| format!("{}: {e}", build.display()))?;
        let stem = script.trim_end_matches(".py");
        let csv = build.join(format!("{stem}_{across}.csv"));
        let mut cmd = Command::new(&self.python);
        cmd.arg(self.harness.join(script))
            .args(["--across", &across.to_string(), "--method", "4", "--csv"])
            .arg(&csv)
            .env("PEERS_BUILD", &build)
            .env("OMP_NUM_THREADS", threads.to_string());
        // The wheel segfaults on import without the system's libGLdispatch preloaded.
        if let Some(lib) = gl_dispatch() {
            cmd.env("LD_PRELOAD", lib);
        }
        let out = cmd
            .output()
            .map_err(|e| format!("{}: {e}", self.python.display()))?;
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        // The harness stops early (non-finite positions, particles out of the tank) with a
        // line on stderr but exit status 0; `front_rows` also refuses a run cut short.
        let last = |t: &str| {
            t.lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .map(str::to_string)
        };
        if !out.status.success() || last(&stderr).is_some_and(|l| l.contains("stopping")) {
            return Err(format!(
                "{script} failed ({}): {}",
                out.status,
                last(&stderr)
                    .or(last(&stdout))
                    .unwrap_or("no output".into())
            ));
        }
        let field = |key: &str| -> Result<f64, String> {
            stdout
                .split_whitespace()
                .find_map(|w| w.strip_prefix(key)?.strip_prefix('=')?.parse().ok())
                .ok_or(format!("{script} printed no {key}"))
        };
        let (wall, setup) = (field("wall_s")?, field("setup_s")?);
        let fluid = field("fluid")? as usize;
        let text = std::fs::read_to_string(&csv).map_err(|e| format!("{}: {e}", csv.display()))?;
        let rows = front_rows(&text).map_err(|e| format!("{}: {e}", csv.display()))?;
        let at = |t: f64, pick: fn(&(f64, f64, f64)) -> f64| -> f64 {
            let k = rows.partition_point(|r| r.0 < t).clamp(1, rows.len() - 1);
            let (a, b) = (&rows[k - 1], &rows[k]);
            let f = if b.0 > a.0 {
                (t - a.0) / (b.0 - a.0)
            } else {
                0.0
            };
            pick(a) + f.clamp(0.0, 1.0) * (pick(b) - pick(a))
        };
        let fronts = Fronts {
            particles: fluid,
            max: MARTIN_MOYCE
                .iter()
                .map(|&(t, _)| (t, at(t, |r| r.1)))
                .collect(),
            p99: MARTIN_MOYCE
                .iter()
                .map(|&(t, _)| (t, at(t, |r| r.2)))
                .collect(),
        };
        Ok((fronts, wall, setup))
    }
}

/// (T, xmax/a, x99/a) of each row of the harness's CSV, checked: every field finite, T
/// never decreasing, and the run reaching the last Martin & Moyce time in the scored window
/// (a run cut short would otherwise be scored on its last front held constant).
fn front_rows(text: &str) -> Result<Vec<(f64, f64, f64)>, String> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("empty file")?.split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or(format!("no column {name}"))
    };
    let (ct, cmax, c99) = (col("T")?, col("xmax_over_a")?, col("x99_over_a")?);
    let mut rows: Vec<(f64, f64, f64)> = Vec::new();
    for (n, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let v: Vec<&str> = line.split(',').collect();
        let field = |c: usize| -> Result<f64, String> {
            v.get(c)
                .and_then(|x| x.parse::<f64>().ok())
                .filter(|x| x.is_finite())
                .ok_or(format!(
                    "line {}: field {} missing or not a finite number",
                    n + 2,
                    c + 1
                ))
        };
        let row = (field(ct)?, field(cmax)?, field(c99)?);
        if rows.last().is_some_and(|r| row.0 < r.0) {
            return Err(format!("line {}: T decreases", n + 2));
        }
        rows.push(row);
    }
    // The last time the score reads: the harness stops at T = 3.2, sometimes a step short of
    // Martin & Moyce's 3.21, which lies outside the scored window anyway.
    let last_t = MARTIN_MOYCE
        .iter()
        .map(|r| r.0)
        .filter(|t| SCORED.contains(t))
        .fold(f64::MIN, f64::max);
    match rows.last() {
        Some(r) if rows.len() >= 2 && r.0 >= last_t => Ok(rows),
        Some(r) => Err(format!(
            "the run ends at T = {:.3}, before Martin & Moyce's last scored time {last_t}",
            r.0
        )),
        None => Err("no rows".into()),
    }
}

/// The system's libGLdispatch.so.0, from `ldconfig -p`.
fn gl_dispatch() -> Option<String> {
    let out = Command::new("ldconfig").arg("-p").output().ok()?;
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .find(|l| l.trim_start().starts_with("libGLdispatch.so.0 "))
        .and_then(|l| l.rsplit(' ').next())
        .map(str::to_string)
}

/// The peers' dam break, one run each, back to back: time to solution and front error.
fn dam_break(across: u32) {
    let threads = rayon::current_num_threads();
    println!(
        "peers' dam break: a = 0.5 m, tank 8a, {} particles, to T = 3.2 (t = 0.722 s), {threads} threads, one run each, back to back",
        across * across
    );
    println!(
        "wall: the time steps only (SPlisHSPlasH's volume-map set-up apart); front error vs Martin & Moyce over T in [1, 3], mean (worst)"
    );
    println!(
        "{:<24} {:>9} {:>8} {:>9} {:>18} {:>18}",
        "run", "particles", "wall s", "/ splash", "max x", "x99"
    );
    let row = |name: &str, f: &Fronts, wall: f64, ours: f64, extra: &str| {
        let e = experiment_error(f);
        println!(
            "{name:<24} {:>9} {wall:>8.2} {:>8.2}x {:>7.2} % ({:>5.2} %) {:>7.2} % ({:>5.2} %){extra}",
            f.particles,
            wall / ours,
            100.0 * e.mean,
            100.0 * e.worst,
            100.0 * e.mean_p99,
            100.0 * e.worst_p99
        );
    };
    let mut ours = f64::NAN;
    for (solver, name) in [
        (SolverKind::Dfsph, "splash DFSPH"),
        (SolverKind::Wcsph, "splash WCSPH"),
    ] {
        let c = peers_dam_break(across, solver);
        let t0 = Instant::now();
        let f = dam_break_front::<D2>(&c).unwrap();
        let wall = t0.elapsed().as_secs_f64();
        if solver == SolverKind::Dfsph {
            ours = wall;
        }
        row(name, &f, wall, ours, "");
    }
    match SplishSplash::find().and_then(|s| s.run(HARNESS_2D, across, threads)) {
        Ok((f, wall, setup)) => row(
            "SPlisHSPlasH 2.19 DFSPH",
            &f,
            wall,
            ours,
            &format!("  (+{setup:.1} s set-up)"),
        ),
        Err(e) => println!("{:<24} skipped: {e}", "SPlisHSPlasH 2.19 DFSPH"),
    }
    let (f, wall) = salva_fronts(&peers_dam_break(across, SolverKind::Dfsph));
    row("salva2d 0.11 DFSPH", &f, wall, ours, "");
}

/// The peers' 3D dam break, splash then SPlisHSPlasH, back to back at the same spacing.
fn dam_break_3d(across: u32) {
    let threads = rayon::current_num_threads();
    println!(
        "peers' 3D dam break: a = 0.5 m column across the whole width of a tank 8a x 1.5a x a, {across} particles across a, to T = 3.2 (t = 0.722 s), DFSPH at support 2 (4r), {threads} threads, one run each, back to back"
    );
    println!(
        "wall: splash the whole run (its wall particles' set-up included), SPlisHSPlasH its time steps (its volume map apart); front error vs Martin & Moyce over T in [1, 3], mean (worst)"
    );
    println!(
        "{:<24} {:>9} {:>8} {:>9} {:>18} {:>18}",
        "run", "particles", "wall s", "/ theirs", "max x", "x99"
    );
    let c = peers_dam_break_3d(across);
    let t0 = Instant::now();
    let ours = dam_break_front::<D3>(&c);
    let our_wall = t0.elapsed().as_secs_f64();
    let theirs = SplishSplash::find().and_then(|s| s.run(HARNESS_3D, across, threads));
    let their_wall = theirs.as_ref().map_or(f64::NAN, |t| t.1);
    let row = |name: &str, f: &Fronts, wall: f64, extra: &str| {
        let e = experiment_error(f);
        println!(
            "{name:<24} {:>9} {wall:>8.2} {:>8.2}x {:>7.2} % ({:>5.2} %) {:>7.2} % ({:>5.2} %){extra}",
            f.particles,
            wall / their_wall,
            100.0 * e.mean,
            100.0 * e.worst,
            100.0 * e.mean_p99,
            100.0 * e.worst_p99
        );
    };
    match ours {
        Ok(f) => row("splash DFSPH", &f, our_wall, ""),
        Err(e) => println!("{:<24} failed: {e}", "splash DFSPH"),
    }
    match theirs {
        Ok((f, wall, setup)) => row(
            "SPlisHSPlasH 2.19 DFSPH",
            &f,
            wall,
            &format!("  (+{setup:.1} s set-up)"),
        ),
        Err(e) => println!("{:<24} skipped: {e}", "SPlisHSPlasH 2.19 DFSPH"),
    }
}

/// `ACROSS` after the word `mode` in `args`: `default` when absent, else in `range`.
fn across_arg(
    args: &[String],
    k: usize,
    default: u32,
    range: std::ops::RangeInclusive<u32>,
    what: &str,
) -> u32 {
    match args.get(k + 1).map(|v| v.parse::<u32>()) {
        None => default,
        Some(Ok(n)) if range.contains(&n) => n,
        Some(_) => {
            eprintln!(
                "{} ACROSS: particles across the column, {}..={} ({what})",
                args[k],
                range.start(),
                range.end()
            );
            std::process::exit(2);
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "accuracy") {
        println!("dam break front vs Martin & Moyce, worst error over T in [1, 3]");
        for particles in [400usize, 1600] {
            let c = block(particles);
            let ours = splash::sim::sph::validation::dam_break_error(c.spacing).worst;
            let theirs = experiment_error(&salva_fronts(&c).0).worst;
            println!(
                "{particles:>6} particles: splash {:.1} %, salva2d {:.1} %",
                100.0 * ours,
                100.0 * theirs
            );
        }
        return;
    }
    if let Some(k) = args.iter().position(|a| a == "dam-break") {
        dam_break(across_arg(&args, k, 80, 10..=400, "80 is the peers' 6,400"));
        return;
    }
    if let Some(k) = args.iter().position(|a| a == "dam-break-3d") {
        dam_break_3d(across_arg(
            &args,
            k,
            37,
            8..=80,
            "37 is the peers' ~50k particles, 58 their ~200k",
        ));
        return;
    }
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    println!(
        "dam-break block from rest, 0.02 s; particle-steps/s (particles × substeps / s), \
         best of 3 interleaved runs (1 at 160k)"
    );
    println!("(DFSPH is incompressible and takes longer substeps, so the wall time for the same");
    println!(" simulated 0.02 s is shown too)");
    println!(
        "{:>9} {:>7} {:>14} {:>20} {:>7} {:>11} {:>11}",
        "particles",
        "threads",
        "splash WCSPH",
        "salva2d 0.11 DFSPH",
        "ratio",
        "splash s",
        "salva2d s"
    );
    for particles in [10_000usize, 40_000, 160_000] {
        // Shared machines only ever slow a run down: the best of a few interleaved repeats is
        // the fairest figure for both (one at 160k, where a salva2d run takes a minute).
        let repeats = if particles > 40_000 { 1 } else { 3 };
        for threads in [1, cores] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let c = block(particles);
            let (mut ours, mut our_wall) = (0.0f64, f64::INFINITY);
            let (mut theirs, mut their_wall) = (0.0f64, f64::INFINITY);
            for _ in 0..repeats {
                let (rate, wall) = pool.install(|| splash_rate(&c));
                (ours, our_wall) = (ours.max(rate), our_wall.min(wall));
                let (rate, wall) = pool.install(|| salva_rate(&c));
                (theirs, their_wall) = (theirs.max(rate), their_wall.min(wall));
            }
            println!(
                "{particles:>9} {threads:>7} {ours:>14.3e} {theirs:>20.3e} {:>6.2}x {our_wall:>11.2} {their_wall:>11.2}",
                ours / theirs
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::front_rows;

    const HEADER: &str = "T,xmax_over_a,x99_over_a\n";

    #[test]
    fn a_run_to_the_harness_end_is_scored_and_one_cut_short_is_not() {
        // The harness stops at T = 3.2: one step past 3.2 is enough, 3.21 is not scored.
        let full = format!("{HEADER}0.0,1.0,0.98\n1.5,2.1,2.0\n3.201,4.6,4.4\n");
        assert_eq!(front_rows(&full).unwrap().len(), 3);
        let short = format!("{HEADER}0.0,1.0,0.98\n2.5,3.6,3.5\n");
        let e = front_rows(&short).unwrap_err();
        assert!(e.contains("T = 2.500") && e.contains("2.87"), "{e}");
    }

    #[test]
    fn bad_rows_are_refused_with_their_line() {
        let nan = format!("{HEADER}0.0,1.0,0.98\n1.0,NaN,1.2\n3.3,4.6,4.4\n");
        assert!(front_rows(&nan).unwrap_err().starts_with("line 3:"));
        let back = format!("{HEADER}0.0,1.0,0.98\n2.0,3.0,2.9\n1.0,2.0,1.9\n3.3,4.6,4.4\n");
        assert!(front_rows(&back).unwrap_err().contains("T decreases"));
        assert!(front_rows("T,x\n").unwrap_err().contains("no column"));
    }
}
