//! The checks on a `[surface]` table: the grid, the step's stability, the initial surface's
//! set-up and the strokes.

use super::{
    COURANT_LIMIT, COURANT_TARGET, Initial, MAX_BRUSH_CELLS, MAX_SETUP_CELLS, MAX_STROKE_POINTS,
    MAX_STROKES, Stroke, Surface, brush_cells, brush_reach, bump_reach,
};
use crate::scene::flight::MAX_REACH;
use crate::scene::validate::{Validator, count, number};

pub(in crate::scene) fn validate_surface(v: &mut Validator, s: &Surface) {
    v.range_u32("surface.cols", s.cols, 2, 8192);
    v.range_u32("surface.rows", s.rows, 2, 8192);
    v.positive("surface.cell_size", s.cell_size);
    v.positive("surface.wave_speed", s.wave_speed);
    v.positive("surface.dt", s.dt);
    v.range_u32("surface.max_substeps", s.max_substeps, 1, 1000);
    v.non_negative("surface.damping", s.damping);
    if let Some(d) = s.damping_per_step {
        if !(d > 0.0 && d <= 1.0) {
            v.fail(
                "surface.damping_per_step",
                &format!("must be in (0, 1] (got {d}); 1 = undamped"),
            );
        }
        if s.damping != 0.0 {
            v.fail(
                "surface.damping_per_step",
                "cannot be combined with surface.damping: give one of them",
            );
        }
    }
    // The Courant number divides by the cell size and needs a positive speed and step.
    if !v.failed() {
        validate_courant(v, s);
        validate_extent(v, s);
    }
    validate_initial(v, &s.initial, s);
    if !v.failed() {
        validate_setup(v, s);
    }
    validate_strokes(v, &s.strokes);
    if !v.failed() {
        validate_stroke_brushes(v, s);
    }
    v.colour("surface.colour", &s.colour);
    v.positive("surface.shininess", s.shininess as f64);
}

/// The leapfrog update is stable up to r = 1/√2: a larger step is refused, or split into
/// substeps where `auto_substeps` allows it.
fn validate_courant(v: &mut Validator, s: &Surface) {
    let r = s.courant();
    let dt_max = COURANT_LIMIT * s.cell_size / s.wave_speed;
    if r > COURANT_LIMIT && !s.auto_substeps {
        v.fail(
            "surface.dt",
            &format!(
                "gives Courant number c·dt/h = {r:.4}, above the 2D stability limit 1/√2 ≈ 0.7071 \
                 (wave_speed {} m/s, cell_size {} m): use dt ≤ {dt_max:.6} s, a smaller \
                 wave_speed or larger cells, or set surface.auto_substeps = true",
                s.wave_speed, s.cell_size
            ),
        );
    } else if s.auto_substeps && s.substeps() > s.max_substeps {
        v.fail(
            "surface.max_substeps",
            &format!(
                "is {} but Courant number {r:.3} needs {} substeps to reach r ≤ {COURANT_TARGET}",
                s.max_substeps,
                s.substeps()
            ),
        );
    }
}

/// The grid is drawn in f32 around the origin: its edges stay where f32 can place them.
fn validate_extent(v: &mut Validator, s: &Surface) {
    let [ex, ez] = s.extent();
    if 0.5 * ex.max(ez) > MAX_REACH {
        v.fail(
            "surface.cell_size",
            &format!(
                "is {} m: the {}×{} grid would be {} m × {} m, its edges more than {MAX_REACH} m from the origin; use smaller cells",
                number(s.cell_size),
                s.cols,
                s.rows,
                number(ex),
                number(ez)
            ),
        );
    }
}

/// The initial bumps are summed into every cell within their reach: bound that work before it
/// starts.
fn validate_setup(v: &mut Validator, s: &Surface) {
    let cells = s.setup_cells();
    if let Initial::Drops {
        count: n,
        amplitude,
        width,
        ..
    } = s.initial
        && cells > MAX_SETUP_CELLS
    {
        v.fail(
            "surface.initial.count",
            &format!(
                "is {n} drops of width {} m: summed into the cells within {:.3} m of each, their set-up would visit {} cells of the {}×{} grid, more than {MAX_SETUP_CELLS}; use fewer or narrower drops, or a smaller grid",
                number(width),
                bump_reach(amplitude, width),
                count(cells),
                s.cols,
                s.rows
            ),
        );
    }
}

fn validate_strokes(v: &mut Validator, strokes: &[Stroke]) {
    if strokes.len() > MAX_STROKES {
        v.fail(
            "surface.strokes",
            &format!("lists {} strokes, more than {MAX_STROKES}", strokes.len()),
        );
        return;
    }
    let points: usize = strokes.iter().map(|s| s.points.len()).sum();
    if points > MAX_STROKE_POINTS {
        v.fail(
            "surface.strokes",
            &format!(
                "list {points} points in all, more than {MAX_STROKE_POINTS}; fewer points along each drag trace the same path"
            ),
        );
        return;
    }
    for (i, st) in strokes.iter().enumerate() {
        let k = |x: &str| format!("surface.strokes[{i}].{x}");
        if st.points.is_empty() {
            v.fail(&k("points"), "must list at least one [x, y] screen point");
        }
        // Screen points: off the screen a pointer cannot be, and far off it the ray meets the
        // water kilometres away or not at all.
        for (j, p) in st.points.iter().enumerate() {
            if !p.iter().all(|x| (0.0..=1.0).contains(x)) {
                v.fail(
                    &format!("surface.strokes[{i}].points[{j}]"),
                    &format!(
                        "is [{}, {}]: screen points are in 0..=1 on both axes ([0, 0] top left, [1, 1] bottom right); move it onto the screen",
                        number(p[0]),
                        number(p[1])
                    ),
                );
            }
        }
        v.non_negative(&k("start"), st.start);
        v.positive(&k("duration"), st.duration);
        v.finite(&k("strength"), st.strength);
        v.positive(&k("radius"), st.radius);
    }
}

/// Each brush alone within `MAX_BRUSH_CELLS`; how many cells a pointer crosses in a step
/// depends on the camera, and is bounded where the strokes are aimed
/// (`sim::surface::Surface::new`).
fn validate_stroke_brushes(v: &mut Validator, s: &Surface) {
    for (i, st) in s.strokes.iter().enumerate() {
        let cells = brush_cells(st.radius, s);
        if cells > MAX_BRUSH_CELLS {
            v.fail(
                &format!("surface.strokes[{i}].radius"),
                &format!(
                    "is {} m: its brush reaches {} cells each way on cells of {} m and touches {} cells at every cell the pointer passes, more than {MAX_BRUSH_CELLS} a step; use a radius of at most {} m",
                    number(st.radius),
                    count(brush_reach(st.radius, s.cell_size)),
                    number(s.cell_size),
                    count(cells),
                    number(largest_radius(s))
                ),
            );
        }
    }
}

/// The largest brush radius whose window (unclipped) is within `MAX_BRUSH_CELLS`: a side of
/// 2·reach + 1 cells, reach = 2·radius/h.
pub(super) fn largest_radius(s: &Surface) -> f64 {
    let reach = ((MAX_BRUSH_CELLS.sqrt() - 1.0) / 2.0).floor();
    reach / 2.0 * s.cell_size
}

fn validate_initial(v: &mut Validator, init: &Initial, s: &Surface) {
    match init {
        Initial::Flat {} => {}
        Initial::Bump {
            amplitude,
            centre,
            width,
        } => {
            v.finite("surface.initial.amplitude", *amplitude);
            v.finite("surface.initial.centre[0]", centre[0]);
            v.finite("surface.initial.centre[1]", centre[1]);
            v.positive("surface.initial.width", *width);
        }
        Initial::Drops {
            count,
            amplitude,
            width,
            seed: _,
        } => {
            v.range_u32("surface.initial.count", *count, 1, 10_000);
            v.finite("surface.initial.amplitude", *amplitude);
            v.positive("surface.initial.width", *width);
        }
        Initial::Standing { amplitude, m, n } => {
            v.finite("surface.initial.amplitude", *amplitude);
            v.range_u32("surface.initial.m", *m, 0, s.cols.saturating_sub(1));
            v.range_u32("surface.initial.n", *n, 0, s.rows.saturating_sub(1));
        }
        Initial::Plane {
            amplitude,
            wavelength,
            direction_deg,
        } => {
            v.finite("surface.initial.amplitude", *amplitude);
            v.finite("surface.initial.direction_deg", *direction_deg);
            if !(wavelength.is_finite() && *wavelength >= 2.0 * s.cell_size) {
                v.fail(
                    "surface.initial.wavelength",
                    &format!(
                        "must be at least two cells ({} m) so the grid can carry it (got {wavelength})",
                        2.0 * s.cell_size
                    ),
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::validate::testing::{assert_refused, parse};

    #[test]
    fn sizes_derived_from_surface_values_are_bounded() {
        let drops = |count: u32, width: f64| {
            format!(
                "[surface]\ncols = 8192\nrows = 8192\n[surface.initial]\nshape = \"drops\"\ncount = {count}\namplitude = 0.01\nwidth = {width}\n"
            )
        };
        let stroke = "[[surface.strokes]]\npoints = [[0.5, 0.5]]\n";
        assert_refused(&[
            (&drops(10_000, 1.0), "surface.initial.count"),
            ("[surface]\ncell_size = 1e300\n", "surface.cell_size"),
            (
                &format!("[surface]\n{}", stroke.repeat(MAX_STROKES + 1)),
                "surface.strokes",
            ),
        ]);
        // A million points, given in code rather than as 12 MB of TOML.
        let mut s = parse(&format!("[surface]\n{stroke}")).unwrap();
        s.surface_mut().unwrap().strokes[0].points = vec![[0.5, 0.5]; MAX_STROKE_POINTS + 1];
        match s.validate("test") {
            Err(crate::scene::SceneError::Invalid { key, problem, .. }) => {
                assert_eq!(key, "surface.strokes", "{problem}");
                assert!(problem.contains("1000001 points"), "{problem}");
            }
            other => panic!("{other:?}"),
        }
        // Narrow drops visit the cells near them only: 10,000 on the largest grid are fine.
        let s = parse(&drops(10_000, 0.02)).unwrap();
        assert!(s.surface().unwrap().setup_cells() < 1e8);
    }

    #[test]
    fn brushes_over_too_many_cells_a_step_are_refused() {
        let big = "[surface]\ncols = 8192\nrows = 8192\n";
        assert_refused(&[
            (
                &format!("{big}[[surface.strokes]]\npoints = [[0.5, 0.5]]\nradius = 100\n"),
                "surface.strokes[0].radius",
            ),
            (&format!("{big}[rain]\nradius = 100\n"), "rain.radius"),
            // 3001 drops a step, each splashing 41² cells.
            (
                "[surface]\n[rain]\nrate = 300000\nradius = 0.1\n",
                "rain.rate",
            ),
        ]);
        // On the default grid any brush is clipped to its 65,536 cells, and passes.
        parse("[surface]\n[[surface.strokes]]\npoints = [[0.5, 0.5]]\nradius = 1e300\n").unwrap();
        let e = parse(&format!("{big}[rain]\nradius = 100\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("more than 4194304") && e.contains("at most 5.115 m"),
            "{e}"
        );
    }

    #[test]
    fn unstable_courant_number_is_refused_with_the_largest_stable_dt() {
        // c·dt/h = 0.5·0.0142/0.01 = 0.71 > 1/√2.
        let e = parse("[surface]\ncell_size = 0.01\nwave_speed = 0.5\ndt = 0.0142\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("surface.dt") && e.contains("0.7100"), "{e}");
        assert!(e.contains("dt ≤ 0.014142"), "{e}");
        // Just under the limit is accepted.
        parse("[surface]\ncell_size = 0.01\nwave_speed = 0.5\ndt = 0.01414\n").unwrap();
    }

    #[test]
    fn auto_substeps_split_an_unstable_step() {
        let s = parse(
            "[surface]\ncell_size = 0.01\nwave_speed = 2.0\ndt = 0.01\nauto_substeps = true\n",
        )
        .unwrap();
        let surf = s.surface().unwrap();
        assert_eq!(surf.substeps(), 4, "r = 2 needs 4 substeps to reach 0.5");
        let e = parse(
            "[surface]\ncell_size = 0.01\nwave_speed = 20.0\ndt = 0.01\nauto_substeps = true\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("surface.max_substeps"), "{e}");
    }

    #[test]
    fn surface_tables_are_checked() {
        assert_refused(&[
            (
                "[surface]\ndamping = 0.1\ndamping_per_step = 0.99\n",
                "surface.damping_per_step",
            ),
            (
                "[surface]\ndamping_per_step = 1.5\n",
                "surface.damping_per_step",
            ),
            ("[surface]\ncols = 1\n", "surface.cols"),
            (
                "[surface]\n[surface.initial]\nshape = \"bump\"\namplitude = 0.1\nwidth = 0\n",
                "surface.initial.width",
            ),
            (
                "[surface]\n[surface.initial]\nshape = \"standing\"\namplitude = 0.1\nm = 300\nn = 1\n",
                "surface.initial.m",
            ),
            (
                "[surface]\n[surface.initial]\nshape = \"plane\"\namplitude = 0.1\nwavelength = 0.001\n",
                "surface.initial.wavelength",
            ),
            (
                "[surface]\n[[surface.strokes]]\npoints = []\n",
                "surface.strokes[0].points",
            ),
            (
                "[surface]\n[[surface.strokes]]\npoints = [[0.5, 0.5]]\nduration = 0\n",
                "surface.strokes[0].duration",
            ),
            ("[surface]\n[rain]\narea = [1, 1, 0, 2]\n", "rain.area"),
            (
                "[surface]\n[[surface.strokes]]\npoints = [[0.5, 0.5], [1.5, 0.5]]\n",
                "surface.strokes[0].points[1]",
            ),
            (
                "[surface]\n[[surface.strokes]]\npoints = [[0.5, nan]]\n",
                "surface.strokes[0].points[0]",
            ),
        ]);
        let e = parse("[surface]\n[surface.initial]\nshape = \"wobbly\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("wobbly") && e.contains("bump"), "{e}");
        let e = parse("[surface]\n[surface.initial]\nshape = \"flat\"\namplitude = 1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("amplitude"), "{e}");
    }
}
