//! The checks on an `[sph]` table: every value in range, the particles, grids and walls within
//! what may be allocated, the step within what the solver can take; and its warnings.

use super::layout::{GRID_REACH, block_lattice};
use super::{Look, SolverKind, Sph, SphBox};
use crate::scene::liquid::validate_liquid;
use crate::scene::validate::{Validator, count, number, short};

/// Most particles a scene may hold.
pub const MAX_PARTICLES: u64 = 5_000_000;

/// Most cells of the neighbour grid. The solver keeps two such grids (the fluid's and the
/// walls'), 4 bytes a cell each, and walks every cell of the fluid's once a substep: 2²⁴ cells
/// are 128 MiB and a few milliseconds a substep, already far more cells than particles.
pub const MAX_GRID_CELLS: u64 = 1 << 24;

/// Most wall particles `walls = "particles"` may put around the box (each is searched and
/// summed like a fluid particle near the walls).
pub const MAX_WALL_PARTICLES: u64 = MAX_PARTICLES;

/// Most blocks `sph.blocks` may list.
pub const MAX_BLOCKS: usize = 10_000;

/// Most substeps a step may be allowed (`sph.max_substeps`).
const MAX_SUBSTEPS: u32 = 10_000_000;

/// Non-fatal advice on an SPH table: settings that work but sit close to a limit.
pub(in crate::scene) fn sph_warnings(s: &Sph) -> Vec<String> {
    let mut w = Vec::new();
    if s.sound_speed > 0.0 && s.solver == SolverKind::Wcsph {
        let v = s.expected_max_speed();
        if s.sound_speed < 10.0 * v {
            w.push(format!(
                "sph.sound_speed = {} m/s is under 10× the expected top speed {v:.2} m/s: expect density errors of several per cent (0 picks 10×)",
                s.sound_speed
            ));
        }
    }
    w
}

pub(in crate::scene) fn validate_sph(v: &mut Validator, s: &Sph) {
    validate_box_and_fluid(v, s);
    validate_solver(v, s);
    validate_liquid(v, &s.liquid);
    if s.blocks.is_empty() && s.emitter.is_none() {
        v.fail(
            "sph.blocks",
            "is empty and there is no [sph.emitter]: the scene has no fluid",
        );
    }
    if s.blocks.len() > MAX_BLOCKS {
        v.fail(
            "sph.blocks",
            &format!(
                "lists {} blocks, more than {MAX_BLOCKS}; join neighbouring blocks into larger ones",
                s.blocks.len()
            ),
        );
    }
    // Counting particles divides by the spacing, and the limits below derive from values
    // checked above: only on a table whose values passed.
    if v.failed() {
        return;
    }
    let blocks = validate_blocks(v, s);
    // The emitter stops at `max_particles` in all, the blocks' included.
    let count = blocks.max(validate_emitter(v, s, blocks));
    if count > MAX_PARTICLES {
        v.fail(
            "sph.spacing",
            &format!("gives {count} particles, more than {MAX_PARTICLES}; use a larger spacing"),
        );
    }
    if count == 0 {
        v.fail(
            "sph.blocks",
            "hold no particle at this spacing: make them larger or the spacing smaller",
        );
    }
    validate_layout(v, s);
    validate_stiffness(v, s);
}

/// The neighbour grids and the wall particles the domain needs at this spacing: each is
/// allocated and walked every substep, so they count against limits as the particles do.
fn validate_layout(v: &mut Validator, s: &Sph) {
    let layout = s.layout();
    let cells: f64 = layout.grid_cells().iter().product();
    let size = size_words(&s.domain);
    if cells > MAX_GRID_CELLS as f64 {
        v.fail(
            "sph.domain",
            &format!(
                "is {size}: at sph.spacing = {} its neighbour grid (cells of h/{GRID_REACH} = {} m) would have {} cells, more than {MAX_GRID_CELLS}; use a smaller domain or a larger sph.spacing",
                s.spacing,
                short(layout.h / GRID_REACH as f64),
                count(cells)
            ),
        );
    }
    let walls = layout.wall_particles();
    if walls > MAX_WALL_PARTICLES as f64 {
        v.fail(
            "sph.walls",
            &format!(
                "= \"particles\" puts {} wall particles ({} layers at sph.spacing = {}) around a domain of {size}, more than {MAX_WALL_PARTICLES}; use a smaller sph.domain, a larger sph.spacing, or walls = \"slip\"",
                count(walls),
                layout.layers,
                s.spacing
            ),
        );
    }
}

/// "2.4 m × 0.8 m", or with a third length in 3D.
fn size_words(b: &SphBox) -> String {
    let size = b.size();
    let lengths: Vec<String> = size[..b.dims()]
        .iter()
        .map(|x| format!("{} m", number(*x)))
        .collect();
    lengths.join(" × ")
}

/// The box, the particles' spacing and kernel, and the fluid's material.
fn validate_box_and_fluid(v: &mut Validator, s: &Sph) {
    let d = s.domain;
    v.finite_all("sph.domain", &d.numbers());
    if !d.is_proper() {
        v.fail(
            "sph.domain",
            &format!("must be {} with max > min", d.form()),
        );
    }
    // Until the 3D liquid renderer lands, a 3D scene is drawn as its particles.
    if d.dims() == 3 && s.look() == Look::Liquid {
        v.fail(
            "sph.look",
            "is \"liquid\", which draws 2D scenes only; a 3D scene (six numbers in sph.domain) draws with look = \"particles\" (its default)",
        );
    }
    v.positive("sph.spacing", s.spacing);
    if !(s.support >= 1.0 && s.support <= 6.0) {
        v.fail(
            "sph.support",
            &format!(
                "must be in 1..=6 spacings (got {}); 3 is the default (2 underestimates pressure gradients)",
                s.support
            ),
        );
    }
    // Measured (`splash bench stability`, particle mass × support): DFSPH at 1.07 spacings
    // blew up on the falling square (a particle then has four neighbours at the edge of its
    // kernel, and the solves have nothing to push with); 1.9 and above ran.
    if s.solver == SolverKind::Dfsph && s.support < 1.5 {
        v.fail(
            "sph.support",
            &format!(
                "is {} spacings, too few neighbours for sph.solver = \"dfsph\" (at least 1.5; 3 is the default)",
                s.support
            ),
        );
    }
    // Measured on the 3D dam break (20 particles across): at 3 spacings (~113 neighbours) the
    // density solve's relaxed Jacobi diverged within 0.04 s; at 2 (33, SPlisHSPlasH's 3D
    // support) it ran, and the resting tank held hydrostatic pressure.
    if s.dims() == 3 && s.solver == SolverKind::Dfsph && s.support > 2.0 {
        v.fail(
            "sph.support",
            &format!(
                "is {} spacings, more than sph.solver = \"dfsph\" converges with in 3D (its solves diverge with ~113 neighbours at 3); use support = 2",
                s.support
            ),
        );
    }
    v.positive("sph.rest_density", s.rest_density);
    v.non_negative("sph.sound_speed", s.sound_speed);
    if !(s.gamma >= 1.0 && s.gamma <= 10.0) {
        v.fail("sph.gamma", &format!("must be in 1..=10 (got {})", s.gamma));
    }
    v.non_negative("sph.viscosity", s.viscosity);
    v.non_negative("sph.artificial_viscosity", s.artificial_viscosity);
    if s.artificial_viscosity > 1.0 {
        v.fail(
            "sph.artificial_viscosity",
            &format!(
                "must be in 0..=1 (got {}); 0.01 to 0.1 is usual",
                s.artificial_viscosity
            ),
        );
    }
    v.non_negative("sph.wall_friction", s.wall_friction);
    if s.wall_friction > 1.0 {
        v.fail(
            "sph.wall_friction",
            &format!("must be in 0..=1 (got {})", s.wall_friction),
        );
    }
}

/// The pressure solve, the time step and the colouring.
fn validate_solver(v: &mut Validator, s: &Sph) {
    // Measured: seeds 1 and 2 rendered byte-identical frames; nothing in the solver draws a
    // random number. A seed that changes nothing is refused rather than silently ignored.
    if s.seed != Sph::default().seed {
        v.fail(
            "sph.seed",
            &format!(
                "is {}, but the SPH simulation draws no random numbers (its blocks are lattices and its emitter a steady stream), so no seed changes its frames; remove sph.seed (and --seed) for an SPH scene",
                s.seed
            ),
        );
    }
    for (key, tol) in [
        ("sph.density_tolerance", s.density_tolerance),
        ("sph.divergence_tolerance", s.divergence_tolerance),
    ] {
        if !(tol > 0.0 && tol <= 0.1) {
            v.fail(
                key,
                &format!("must be a fraction of the rest density in (0, 0.1] (got {tol}); 0.0005 = 0.05 % is usual"),
            );
        }
    }
    v.range_u32("sph.max_iterations", s.max_iterations, 1, 10_000);
    if s.min_iterations > s.max_iterations {
        v.fail(
            "sph.min_iterations",
            &format!(
                "is {}, more than sph.max_iterations = {}; lower it or raise sph.max_iterations",
                s.min_iterations, s.max_iterations
            ),
        );
    }
    v.finite("sph.gravity", s.gravity);
    v.non_negative("sph.gravity_ramp", s.gravity_ramp);
    v.positive("sph.dt", s.dt);
    if !(s.cfl > 0.0 && s.cfl <= 1.0) {
        v.fail(
            "sph.cfl",
            &format!("must be in (0, 1] (got {}); 0.4 is usual", s.cfl),
        );
    }
    v.range_u32("sph.max_substeps", s.max_substeps, 1, MAX_SUBSTEPS);
    // Only on settings valid so far (the limits are made of them); a bad sph.fixed_dt is
    // refused on its own below.
    if !v.failed() {
        validate_substeps(v, s);
    }
    if let Some(r) = s.colour_range {
        v.finite("sph.colour_range[0]", r[0]);
        v.finite("sph.colour_range[1]", r[1]);
        if r[1] <= r[0] {
            v.fail("sph.colour_range", "must be [low, high] with high > low");
        }
    }
    if let Some(p) = s.point_size {
        v.positive("sph.point_size", p as f64);
    }
}

/// Steps that need more substeps than `sph.max_substeps` whatever the fluid does, refused with
/// the count and the limit that sets it.
fn validate_substeps(v: &mut Validator, s: &Sph) {
    let (needed, longest) = s.fewest_substeps();
    if longest > 0.0 && needed > s.max_substeps as f64 {
        let (bound, fix) = match (s.fixed_dt, s.solver) {
            (Some(_), _) => ("sph.fixed_dt".to_string(), "raise sph.fixed_dt"),
            (None, SolverKind::Wcsph) => (
                format!(
                    "the CFL limit at the speed of sound {} m/s, and the viscous limit",
                    short(s.sound_speed())
                ),
                "lower sph.sound_speed or raise sph.cfl",
            ),
            (None, SolverKind::Dfsph) => (
                format!(
                    "the CFL limit at the expected top speed {} m/s, and the viscous limit",
                    short(s.expected_max_speed())
                ),
                "raise sph.cfl, or lower the top speed (sph.gravity, the emitter's speed)",
            ),
        };
        let raise = match needed <= MAX_SUBSTEPS as f64 {
            true => format!("raise sph.max_substeps to at least {}, ", count(needed)),
            false => format!("more than sph.max_substeps may be ({MAX_SUBSTEPS}): "),
        };
        v.fail(
            "sph.max_substeps",
            &format!(
                "is {}, but each step of sph.dt = {} s needs at least {} substeps of at most {} s ({bound}, whatever the fluid does): {raise}lower sph.dt, or {fix}",
                s.max_substeps,
                number(s.dt),
                count(needed),
                short(longest),
            ),
        );
    }
}

/// Each block inside the box; returns the particles they hold.
fn validate_blocks(v: &mut Validator, s: &Sph) -> u64 {
    let d = s.domain;
    let mut count = 0u64;
    for (i, b) in s.blocks.iter().enumerate() {
        let key = format!("sph.blocks[{i}]");
        if b.dims() != d.dims() {
            v.fail(
                &key,
                &format!(
                    "has {} numbers, but sph.domain has {}: a block is a box of the domain's dimension, {}",
                    2 * b.dims(),
                    2 * d.dims(),
                    d.form()
                ),
            );
            continue;
        }
        v.finite_all(&key, &b.numbers());
        if !b.is_proper() {
            v.fail(&key, &format!("must be {} with max > min", b.form()));
        }
        if !d.holds(b) {
            v.fail(&key, "must lie inside sph.domain");
        }
        count += block_lattice(b, s.spacing).iter().product::<f64>() as u64;
    }
    count
}

/// The emitter inside the box, not too dense, and with room to emit above the `blocks`
/// particles the blocks hold; returns the particles the scene may hold with it.
fn validate_emitter(v: &mut Validator, s: &Sph, blocks: u64) -> u64 {
    let d = s.domain;
    let Some(e) = &s.emitter else {
        return 0;
    };
    if e.position.len() != d.dims() {
        let form = if d.dims() == 3 { "[x, y, z]" } else { "[x, y]" };
        v.fail(
            "sph.emitter.position",
            &format!(
                "has {} numbers; the nozzle of a {}D scene is {form}",
                e.position.len(),
                d.dims()
            ),
        );
        return 0;
    }
    v.finite_all("sph.emitter.position", &e.position);
    if !d.holds_point_inside(&e.position) {
        v.fail("sph.emitter.position", "must lie inside sph.domain");
    }
    v.finite("sph.emitter.direction_deg", e.direction_deg);
    if d.dims() == 2 {
        for (key, set) in [
            ("direction", e.direction.is_some()),
            ("radius", e.radius.is_some()),
        ] {
            if set {
                v.fail(
                    &format!("sph.emitter.{key}"),
                    "is for a 3D scene's nozzle; a 2D emitter is a point aimed by direction_deg",
                );
            }
        }
    } else {
        validate_nozzle(v, s, e);
    }
    v.positive("sph.emitter.speed", e.speed);
    v.positive("sph.emitter.rate", e.rate);
    v.non_negative("sph.emitter.start", e.start);
    // Particles born closer than about a spacing apart overlap and explode.
    let max_rate = e.speed / (0.8 * s.spacing);
    if e.rate > max_rate {
        let what = if d.dims() == 3 { "discs" } else { "particles" };
        v.fail(
            "sph.emitter.rate",
            &format!(
                "is {} {what}/s, but at speed {} m/s {what} would be born closer than 0.8 spacings apart; use rate ≤ {max_rate:.1} or a higher speed",
                e.rate, e.speed
            ),
        );
    }
    // It emits while the scene holds fewer than `max_particles`: at or under what the blocks
    // hold it would never emit, silently.
    if e.max_particles as u64 <= blocks {
        v.fail(
            "sph.emitter.max_particles",
            &format!(
                "is {}, but sph.blocks already hold {blocks} particles at sph.spacing = {}: the emitter stops at this many particles in the scene, blocks included, so it would emit none; raise it above {blocks} (to emit N particles, {blocks} + N) or remove [sph.emitter]",
                e.max_particles, s.spacing
            ),
        );
    }
    e.max_particles as u64
}

/// Most spacings a 3D nozzle's radius may span: a disc of up to ~31,000 particles a time.
pub const MAX_NOZZLE_SPACINGS: f64 = 100.0;

/// A 3D nozzle: a direction to aim along, a radius whose disc lies inside the box.
fn validate_nozzle(v: &mut Validator, s: &Sph, e: &super::Emitter) {
    if let Some(dir) = e.direction {
        v.finite_all("sph.emitter.direction", &dir);
        if dir.iter().all(|x| *x == 0.0) {
            v.fail("sph.emitter.direction", "must not be [0, 0, 0]");
        }
    }
    let r = e.nozzle_radius(s.spacing);
    if !(r.is_finite() && r >= 0.0 && r <= MAX_NOZZLE_SPACINGS * s.spacing) {
        v.fail(
            "sph.emitter.radius",
            &format!(
                "must be in 0..={MAX_NOZZLE_SPACINGS} spacings ({} m at sph.spacing = {}; got {r})",
                MAX_NOZZLE_SPACINGS * s.spacing,
                s.spacing
            ),
        );
        return;
    }
    let (lo, hi) = (s.domain.min(), s.domain.max());
    let inside = (0..3).all(|a| e.position[a] - r > lo[a] && e.position[a] + r < hi[a]);
    if !inside {
        v.fail(
            "sph.emitter.radius",
            &format!(
                "is {r} m: the nozzle's disc around sph.emitter.position must lie inside sph.domain"
            ),
        );
    }
}

/// The speed of sound against the flow, and a fixed step against the stability limit.
fn validate_stiffness(v: &mut Validator, s: &Sph) {
    // Measured (`splash bench stability`, SPH stiffness × time step): on the falling square a
    // fixed step 1.8× the limit blew up, and so did every speed of sound under the top speed.
    let top = s.expected_max_speed();
    if s.solver == SolverKind::Wcsph && s.sound_speed > 0.0 && s.sound_speed < 2.0 * top {
        v.fail(
            "sph.sound_speed",
            &format!(
                "is {} m/s, under twice the expected top speed {top:.2} m/s (√(2·g·H) of the fluid's height): the fluid would be supersonic and blow up; use at least {:.1} m/s, 10× for density errors under 1 %, or 0 for 10× automatically",
                s.sound_speed,
                2.0 * top
            ),
        );
    }
    if let Some(fixed) = s.fixed_dt {
        v.positive("sph.fixed_dt", fixed);
        let limit = s.dt_limit();
        if fixed > limit {
            v.fail(
                "sph.fixed_dt",
                &format!(
                    "is {fixed} s, above the stability limit {limit:.3e} s ({} CFL {} with c0 = {:.2} m/s, h = {} m and top speed {top:.2} m/s, viscous and force limits); lower it, or remove it to let the step adapt",
                    match s.solver {
                        SolverKind::Wcsph => "WCSPH",
                        SolverKind::Dfsph => "DFSPH",
                    },
                    s.cfl,
                    s.sound_speed(),
                    s.support * s.spacing
                ),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SceneError;
    use crate::scene::validate::testing::{assert_refused, parse};

    /// A 3D table is bounded as a 2D one is, and what 3D cannot do yet is refused by its key.
    #[test]
    fn bad_3d_values_are_refused_naming_the_key() {
        let scene = |domain: &str, blocks: &str, extra: &str| {
            format!("[sph]\ndomain = {domain}\nblocks = [{blocks}]\nsupport = 2.0\n{extra}")
        };
        let d = "[0, 0, 0, 1, 1, 0.5]";
        let b = "[0, 0, 0, 0.2, 0.2, 0.2]";
        parse(&scene(d, b, "")).unwrap();
        parse(&scene(d, b, "[sph.emitter]\nposition = [0.5, 0.5, 0.25]\ndirection = [1, -1, 0]\nradius = 0.05\nmax_particles = 3000")).unwrap();
        let cases = [
            (scene(d, "[0, 0, 0.2, 0.2]", ""), "sph.blocks[0]"),
            (scene(d, "[0, 0, 0, 0.2, 0.2, 0.6]", ""), "sph.blocks[0]"),
            (scene("[0, 0, 0.5, 1, 1, 0.2]", b, ""), "sph.domain"),
            (scene(d, b, "look = \"liquid\""), "sph.look"),
            (scene(d, b, "[sph.emitter]\nposition = [0.5, 0.5]"), "sph.emitter.position"),
            (scene(d, b, "[sph.emitter]\nposition = [0.5, 0.5, 0.6]"), "sph.emitter.position"),
            (scene(d, b, "[sph.emitter]\nposition = [0.5, 0.5, 0.25]\nradius = 0.3"), "sph.emitter.radius"),
            (scene(d, b, "[sph.emitter]\nposition = [0.5, 0.5, 0.25]\nradius = 1e9"), "sph.emitter.radius"),
            (scene(d, b, "[sph.emitter]\nposition = [0.5, 0.5, 0.25]\ndirection = [0, 0, 0]"), "sph.emitter.direction"),
            (
                "[sph]\nblocks = [[0, 0, 0.2, 0.2]]\n[sph.emitter]\nposition = [0.5, 0.5]\nradius = 0.02\n".into(),
                "sph.emitter.radius",
            ),
            (
                scene(d, b, "support = 3.0\nsolver = \"dfsph\"").replace("support = 2.0\n", ""),
                "sph.support",
            ),
            (scene(d, b, "spacing = 0.001"), "sph.spacing"),
            (scene("[0, 0, 0, 400, 400, 400]", b, ""), "sph.domain"),
        ];
        let cases: Vec<(&str, &str)> = cases.iter().map(|(t, k)| (t.as_str(), *k)).collect();
        assert_refused(&cases);
        // A box of five numbers is neither.
        let e = parse(&scene("[0, 0, 0, 1, 1]", b, ""))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`domain = [0, 0, 0, 1, 1]`") && e.contains("it takes 4"),
            "{e}"
        );
    }

    #[test]
    fn grids_and_walls_too_large_for_the_domain_are_refused() {
        let scene = |domain: &str, extra: &str| {
            format!("[sph]\ndomain = {domain}\nblocks = [[0, 0, 0.1, 0.1]]\n{extra}")
        };
        assert_refused(&[
            (
                &scene("[0, 0, 1e300, 1e300]", "walls = \"reflect\"\n"),
                "sph.domain",
            ),
            (
                &scene("[0, 0, 1e20, 1]", "walls = \"slip\"\n"),
                "sph.domain",
            ),
            (&scene("[0, 0, 1e6, 1e6]", ""), "sph.domain"),
            (
                &scene("[0, 0, 1000, 1000]", "spacing = 0.001\n"),
                "sph.domain",
            ),
            // A long thin tank: a grid within its limit, but walls of 10⁷ particles.
            (&scene("[0, 0, 25000, 0.2]", ""), "sph.walls"),
        ]);
        let blocks = "[0, 0, 0.1, 0.1], ".repeat(MAX_BLOCKS + 1);
        assert_refused(&[(&format!("[sph]\nblocks = [{blocks}]\n"), "sph.blocks")]);
        // The messages name the limit and the way out.
        let e = parse(&scene("[0, 0, 1e6, 1e6]", ""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("1.11e15 cells, more than 16777216"), "{e}");
        assert!(e.contains("larger sph.spacing"), "{e}");
        // A derived size is written short, the user's own value as given.
        let third = "[sph]\ndomain = [0, 0, 0, 4.0, 0.75, 0.5]\nblocks = [[0, 0, 0, 0.5, 0.5, 0.5]]\nspacing = 0.0045454545454545\nsupport = 2.0\n";
        let e = parse(third).unwrap_err().to_string();
        assert!(e.contains("sph.spacing = 0.0045454545454545 its"), "{e}");
        assert!(e.contains("(cells of h/2 = 0.004545 m)"), "{e}");
        let e = parse(&scene("[0, 0, 1e300, 1e300]", ""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("1e300 m × 1e300 m"), "{e}");
    }

    #[test]
    fn a_seed_and_an_emitter_that_could_change_nothing_are_refused() {
        let base = "[sph]\ndomain = [0, 0, 1, 1]\nblocks = [[0, 0, 0.4, 0.4]]\n";
        // SPH draws no random number: only the default seed, which old files write, passes.
        parse(&format!("{base}seed = 1\n")).unwrap();
        let e = parse(&format!("{base}seed = 2\n")).unwrap_err().to_string();
        assert!(
            e.contains("`sph.seed` is 2") && e.contains("no random"),
            "{e}"
        );
        // The blocks hold 400 particles: an emitter stopping at 400 in all would add none.
        let emitter = |max: u32| format!("{base}[sph.emitter]\nmax_particles = {max}\n");
        let e = parse(&emitter(400)).unwrap_err().to_string();
        assert!(
            e.contains("`sph.emitter.max_particles` is 400")
                && e.contains("sph.blocks already hold 400 particles"),
            "{e}"
        );
        parse(&emitter(401)).unwrap();
        assert_refused(&[(
            "[sph]\n[sph.emitter]\nmax_particles = 0\n",
            "sph.emitter.max_particles",
        )]);
        let e = parse(&format!("{base}support = 0.5\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("3 is the default") && !e.contains("2 is usual"),
            "{e}"
        );
    }

    /// Steps that need more substeps than allowed whatever the fluid does are refused before
    /// any work, with the count; the bound is the solver's own, so the count itself passes.
    #[test]
    fn steps_that_cannot_fit_in_max_substeps_are_refused_up_front() {
        let base = "[sph]\ndomain = [0, 0, 1, 1]\nblocks = [[0, 0, 0.2, 0.2]]\nspacing = 0.02\n";
        let with = |extra: &str| parse(&format!("{base}{extra}"));
        // A fixed substep: exactly dt / fixed_dt of them.
        let e = with("fixed_dt = 1e-4\nmax_substeps = 99\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`sph.max_substeps` is 99")
                && e.contains("at least 100 substeps")
                && e.contains("raise sph.max_substeps to at least 100"),
            "{e}"
        );
        with("fixed_dt = 1e-4\nmax_substeps = 100\n").unwrap();
        // Adaptive: the CFL limit at the expected top speed (DFSPH), at the speed of sound
        // (WCSPH).
        for solver in ["dfsph", "wcsph"] {
            let s = with(&format!("solver = \"{solver}\"\n")).unwrap();
            let (needed, longest) = s.sph().unwrap().fewest_substeps();
            // Never more than the substeps at the full limit (which adds the force term and,
            // for WCSPH, the fluid's speed to the sound's).
            assert!(
                needed >= 2.0 && longest >= s.sph().unwrap().dt_limit(),
                "{needed} {longest}"
            );
            let e = with(&format!(
                "solver = \"{solver}\"\nmax_substeps = {}\n",
                needed - 1.0
            ))
            .unwrap_err()
            .to_string();
            assert!(e.contains("sph.max_substeps") && e.contains("CFL"), "{e}");
            with(&format!("solver = \"{solver}\"\nmax_substeps = {needed}\n")).unwrap();
        }
        // Beyond what sph.max_substeps may be: the message does not ask for it.
        let e = with("gravity = 1e30\n").unwrap_err().to_string();
        assert!(
            e.contains("more than sph.max_substeps may be (10000000)")
                && !e.contains("raise sph.max_substeps"),
            "{e}"
        );
    }

    #[test]
    fn sph_tables_are_checked() {
        let base = "[sph]\ndomain = [0, 0, 1, 1]\nblocks = [[0, 0, 0.5, 0.5]]\n";
        let cases = [
            ("fixed_dt = 0.01\n", "sph.fixed_dt"),
            ("support = 0.5\n", "sph.support"),
            ("cfl = 1.5\n", "sph.cfl"),
            ("spacing = 0.0001\n", "sph.spacing"),
            (
                "[sph.emitter]\nspeed = 1.0\nrate = 1000.0\n",
                "sph.emitter.rate",
            ),
            (
                "[sph.emitter]\nposition = [2, 0.5]\n",
                "sph.emitter.position",
            ),
            ("density_tolerance = -0.001\n", "sph.density_tolerance"),
            ("density_tolerance = 0.0\n", "sph.density_tolerance"),
            ("divergence_tolerance = 0.5\n", "sph.divergence_tolerance"),
            ("max_iterations = 0\n", "sph.max_iterations"),
            (
                "min_iterations = 20\nmax_iterations = 10\n",
                "sph.min_iterations",
            ),
            ("artificial_viscosity = -0.1\n", "sph.artificial_viscosity"),
            ("artificial_viscosity = 2.0\n", "sph.artificial_viscosity"),
            ("wall_friction = -1.0\n", "sph.wall_friction"),
            ("solver = \"dfsph\"\nsupport = 1.2\n", "sph.support"),
        ];
        for (extra, key) in cases {
            let text = format!("{base}{extra}");
            match parse(&text) {
                Err(SceneError::Invalid {
                    key: k, problem, ..
                }) => {
                    assert_eq!(k, key, "{text}: {problem}")
                }
                other => panic!("{text}: expected invalid {key}, got {other:?}"),
            }
        }
        let e = parse("[sph]\ndomain = [0, 0, 1, 1]\nblocks = [[0, 0, 2, 0.5]]\n").unwrap_err();
        assert!(e.to_string().contains("sph.blocks[0]"), "{e}");
        let e = parse(&format!("{base}solver = \"iisph\"\n")).unwrap_err();
        assert!(
            e.to_string().contains("solver") && e.to_string().contains("dfsph"),
            "{e}"
        );
        // Over the limit is refused, naming it; at the limit it runs.
        let limit = parse(base).unwrap().sph().unwrap().dt_limit();
        let e = parse(&format!("{base}fixed_dt = {}\n", 1.2 * limit)).unwrap_err();
        assert!(e.to_string().contains("stability limit"), "{e}");
        assert!(parse(&format!("{base}fixed_dt = {}\n", 0.99 * limit)).is_ok());
        // A slow speed of sound: under 2× the top speed refused, under 10× a warning.
        let top = parse(base).unwrap().sph().unwrap().expected_max_speed();
        let e = parse(&format!("{base}sound_speed = {}\n", 1.5 * top)).unwrap_err();
        assert!(e.to_string().contains("sph.sound_speed"), "{e}");
        let s = parse(&format!("{base}sound_speed = {}\n", 5.0 * top)).unwrap();
        assert_eq!(s.warnings().len(), 1, "{:?}", s.warnings());
        assert!(parse(base).unwrap().warnings().is_empty());
    }
}
