//! Fuzzing the scene loader inside `cargo test`: generated documents built from the real key
//! set with hostile values, mutated built-in scenes, and random `--set` lists and flags, all
//! through `path` (fuzz_scene/path.rs, the libFuzzer target's path too): every input is refused
//! with a one-line error naming its origin and key, or gives a scene that validates again, reads
//! back the same, and builds and steps without a panic.
//!
//! Deterministic: a fixed RNG seed, so CI runs the same cases every time (`PROPTEST_RNG_SEED`
//! picks others, `PROPTEST_CASES` runs more, for a longer local hunt). A failure proptest finds
//! is shrunk and kept in `tests/integration/fuzz_scene.proptest-regressions` (beside this
//! file), replayed first on every run;
//! a crash libFuzzer finds is kept as a file in `tests/fuzz_regressions/`, replayed below.

mod path;

use path::{Flags, Outcome};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, FileFailurePersistence};
use splash::scene::BUILTIN;

/// `cases` cases from a fixed seed (see `common::proptest_config`), failures kept and shrunk.
fn config(cases: u32) -> Config {
    Config {
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        // A case is a few milliseconds; shrinking one stays well under a minute.
        max_shrink_iters: 2000,
        ..crate::common::proptest_config(cases, 0x5eed_f022)
    }
}

// The key set, from scenes/README.md: each key with the values a writer would plausibly give.

#[derive(Debug, Clone, Copy)]
enum Kind {
    Int(i64, i64),
    Float(f64, f64),
    Bool,
    Word(&'static [&'static str]),
    /// An array of this many floats in a range.
    Floats(usize, f64, f64),
    /// `sph.blocks`: boxes inside the unit square.
    Boxes,
    /// `surface.strokes[].points`: screen points below the horizon.
    Points,
    /// `sph.domain`: about the unit square.
    Domain,
    /// `rain.area`: a box around the origin.
    Area,
}

use Kind::*;

const OUTPUT: &[(&str, Kind)] = &[
    ("width", Int(1, 64)),
    ("height", Int(1, 64)),
    ("frames", Int(1, 10)),
    ("fps", Float(1.0, 100.0)),
    ("steps_per_frame", Int(1, 4)),
    ("samples", Int(1, 8)),
    ("background", Floats(3, 0.0, 1.0)),
    ("png_compression", Word(&["fast", "default", "best"])),
];

const CAMERA: &[(&str, Kind)] = &[
    ("eye", Floats(3, -3.0, 3.0)),
    ("look_at", Floats(3, -1.0, 1.0)),
    ("up", Floats(3, -1.0, 1.0)),
    ("fov_y_deg", Float(10.0, 120.0)),
    ("near", Float(0.01, 1.0)),
    ("far", Float(10.0, 1000.0)),
];

const FOUNTAIN: &[(&str, Kind)] = &[
    ("seed", Int(0, 1000)),
    ("dt", Float(0.001, 0.05)),
    ("gravity", Float(1.0, 20.0)),
    ("batch_every", Int(1, 8)),
    ("batch_size", Int(0, 200)),
    ("floor", Float(-1.0, 1.0)),
    ("point_size", Float(0.01, 0.1)),
    ("colour", Floats(4, 0.0, 1.0)),
];

const LAYER: &[(&str, Kind)] = &[
    ("share", Int(0, 3)),
    ("speed", Float(0.5, 10.0)),
    ("speed_variance", Float(0.0, 0.5)),
    ("elevation_deg", Float(10.0, 88.0)),
    ("elevation_variance_deg", Float(0.0, 2.0)),
];

const SURFACE: &[(&str, Kind)] = &[
    ("cols", Int(2, 96)),
    ("rows", Int(2, 96)),
    ("cell_size", Float(0.01, 0.05)),
    ("wave_speed", Float(0.1, 0.5)),
    ("dt", Float(0.001, 0.01)),
    ("auto_substeps", Bool),
    ("max_substeps", Int(1, 32)),
    ("damping", Float(0.0, 1.0)),
    ("damping_per_step", Float(0.9, 1.0)),
    ("colour", Floats(3, 0.0, 1.0)),
    ("shininess", Float(1.0, 200.0)),
];

const AMPLITUDE: (&str, Kind) = ("amplitude", Float(-0.1, 0.1));
const WIDTH: (&str, Kind) = ("width", Float(0.01, 0.2));

/// Each shape of `[surface.initial]` with its keys.
const SHAPES: &[(&str, &[(&str, Kind)])] = &[
    ("flat", &[]),
    (
        "bump",
        &[AMPLITUDE, WIDTH, ("centre", Floats(2, -0.5, 0.5))],
    ),
    (
        "drops",
        &[
            AMPLITUDE,
            WIDTH,
            ("count", Int(1, 20)),
            ("seed", Int(0, 100)),
        ],
    ),
    ("standing", &[AMPLITUDE, ("m", Int(0, 8)), ("n", Int(0, 8))]),
    (
        "plane",
        &[
            AMPLITUDE,
            ("wavelength", Float(0.02, 1.0)),
            ("direction_deg", Float(-180.0, 180.0)),
        ],
    ),
];

/// Every key any shape takes: a wild document mixes them, as a writer switching shapes would.
const INITIAL: &[(&str, Kind)] = &[
    AMPLITUDE,
    WIDTH,
    ("centre", Floats(2, -0.5, 0.5)),
    ("count", Int(1, 20)),
    ("seed", Int(0, 100)),
    ("m", Int(0, 8)),
    ("n", Int(0, 8)),
    ("wavelength", Float(0.02, 1.0)),
    ("direction_deg", Float(-180.0, 180.0)),
];

const STROKE: &[(&str, Kind)] = &[
    ("points", Points),
    ("start", Float(0.0, 0.05)),
    ("duration", Float(0.01, 2.0)),
    ("strength", Float(-0.2, 0.2)),
    ("radius", Float(0.01, 0.1)),
];

const RAIN: &[(&str, Kind)] = &[
    ("seed", Int(0, 100)),
    ("rate", Float(0.0, 200.0)),
    ("area", Area),
    ("height", Float(0.0, 2.0)),
    ("velocity", Floats(3, -3.0, 1.0)),
    ("speed_variance", Float(0.0, 0.5)),
    ("gravity", Float(1.0, 20.0)),
    ("size", Float(0.005, 0.05)),
    ("impact", Float(0.0, 2.0)),
    ("radius", Float(0.01, 0.05)),
    ("colour", Floats(4, 0.0, 1.0)),
];

const SPH: &[(&str, Kind)] = &[
    ("seed", Int(0, 100)),
    ("domain", Domain),
    ("blocks", Boxes),
    ("spacing", Float(0.03, 0.1)),
    ("support", Float(1.5, 4.0)),
    ("solver", Word(&["wcsph", "dfsph"])),
    ("density_tolerance", Float(0.0001, 0.01)),
    ("divergence_tolerance", Float(0.0001, 0.01)),
    ("min_iterations", Int(0, 5)),
    ("max_iterations", Int(1, 50)),
    ("rest_density", Float(100.0, 2000.0)),
    ("state", Word(&["tait", "linear"])),
    ("kernel", Word(&["wendland", "spiky", "muller"])),
    ("sound_speed", Float(0.0, 50.0)),
    ("gamma", Float(1.0, 10.0)),
    ("viscosity", Float(0.0, 0.01)),
    ("artificial_viscosity", Float(0.0, 1.0)),
    ("wall_friction", Float(0.0, 1.0)),
    ("gravity", Float(-20.0, 20.0)),
    ("gravity_ramp", Float(0.0, 1.0)),
    ("walls", Word(&["particles", "reflect", "no-slip", "slip"])),
    ("dt", Float(0.001, 0.02)),
    ("cfl", Float(0.05, 1.0)),
    ("fixed_dt", Float(0.00001, 0.001)),
    ("max_substeps", Int(1, 200)),
    ("colour_by", Word(&["speed", "density", "pressure"])),
    ("colour_range", Floats(2, 0.0, 10.0)),
    ("point_size", Float(0.01, 0.1)),
    ("look", Word(&["liquid", "particles"])),
];

const EMITTER: &[(&str, Kind)] = &[
    ("position", Floats(2, 0.1, 0.9)),
    ("direction_deg", Float(-90.0, 90.0)),
    ("speed", Float(0.1, 3.0)),
    ("rate", Float(1.0, 100.0)),
    ("max_particles", Int(0, 300)),
    ("start", Float(0.0, 0.1)),
];

const SKY: &[(&str, Kind)] = &[
    ("show", Bool),
    ("zenith", Floats(3, 0.0, 1.0)),
    ("horizon", Floats(3, 0.0, 1.0)),
    ("ground", Floats(3, 0.0, 1.0)),
    ("sun", Floats(3, -1.0, 1.0)),
];

const POOL: &[(&str, Kind)] = &[
    ("show", Bool),
    ("depth", Float(0.01, 2.0)),
    ("rim", Float(0.0, 0.5)),
    ("deck", Float(0.0, 3.0)),
    ("tile", Float(0.01, 1.0)),
    ("size", Floats(2, 0.1, 10.0)),
    ("colour", Floats(3, 0.0, 1.0)),
    ("grout", Floats(3, 0.0, 1.0)),
    ("deck_colour", Floats(3, 0.0, 1.0)),
    ("clarity", Float(0.01, 5.0)),
];

/// Every table, by its path, for `--set` paths.
const TABLES: &[(&str, &[(&str, Kind)])] = &[
    ("output", OUTPUT),
    ("camera", CAMERA),
    ("fountain", FOUNTAIN),
    ("fountain.layers[0]", LAYER),
    ("surface", SURFACE),
    ("surface.initial", INITIAL),
    ("surface.strokes[0]", STROKE),
    ("rain", RAIN),
    ("sph", SPH),
    ("sph.emitter", EMITTER),
    ("sky", SKY),
    ("pool", POOL),
];

// Values, as TOML text.

fn float(x: f64) -> String {
    // `{:?}` keeps the point (`5.0`) and writes exponents TOML reads (`1e-7`).
    format!("{x:?}")
}

fn array(items: Vec<String>) -> String {
    format!("[{}]", items.join(", "))
}

/// Numbers at the edges of every type a key has: zero, signs, the ends of u32/i64/f64,
/// subnormals, NaN and infinities, and the spellings TOML has for them.
fn edge_number() -> BoxedStrategy<String> {
    prop_oneof![
        3 => prop::sample::select(vec![
            "0", "-0", "-0.0", "1", "-1", "2", "0.5", "1e-9", "-1e-9", "1e-300", "-1e-300",
            "5e-324", "1e9", "1e15", "1e300", "-1e300", "1.7976931348623157e308",
            "-1.7976931348623157e308", "3.4e38", "3.5e38", "nan", "+nan", "-nan", "inf",
            "+inf", "-inf", "255", "256", "65535", "16384", "16385", "8192", "8193",
            "2147483647", "2147483648", "4294967295", "4294967296", "9223372036854775807",
            "-9223372036854775808", "-2147483648", "0x10", "0o17", "0b101", "1_000",
        ])
        .prop_map(String::from),
        1 => any::<f64>().prop_map(|x| if x.is_finite() { float(x) } else { "nan".into() }),
        1 => any::<i64>().prop_map(|x| x.to_string()),
    ]
    .boxed()
}

/// Anything of the wrong type or shape: strings, booleans, dates, tables, arrays too long,
/// too short or nested, and text that is not TOML at all.
fn hostile() -> BoxedStrategy<String> {
    prop_oneof![
        4 => edge_number(),
        2 => prop::collection::vec(edge_number(), 0..6).prop_map(array),
        1 => prop::sample::select(vec![
            "true", "false", "\"\"", "\"nan\"", "\"1.0\"", "\"a\\u001b[31mred\"",
            "\"\\n\"", "1979-05-27T07:32:00Z", "07:32:00", "{ a = 1 }", "{}", "[]", "[[]]",
            "[[0.0, 0.0, 1.0, 1.0], [1]]", "[1, [2, [3]]]", "[{ x = 1 }]", "'literal'",
            "\"\"\"multi\nline\"\"\"", "\"a\\rb\"", "\"a\\u0000b\"", "wcsph", "= 1", "", "[1, 2", "1.", ".5", "1e", "--1",
            "\"\u{202e}rtl\"",
        ])
        .prop_map(String::from),
        1 => "[a-z_\\-]{0,12}".prop_map(|s| format!("\"{s}\"")),
    ]
    .boxed()
}

fn plausible(kind: Kind) -> BoxedStrategy<String> {
    match kind {
        Int(lo, hi) => (lo..=hi).prop_map(|x| x.to_string()).boxed(),
        Float(lo, hi) => (lo..=hi).prop_map(float).boxed(),
        Bool => any::<bool>().prop_map(|b| b.to_string()).boxed(),
        Word(words) => prop::sample::select(words.to_vec())
            .prop_map(|w| format!("\"{w}\""))
            .boxed(),
        Floats(n, lo, hi) => prop::collection::vec(lo..=hi, n)
            .prop_map(|xs| array(xs.into_iter().map(float).collect()))
            .boxed(),
        Boxes => {
            prop::collection::vec((0.0..0.7f64, 0.0..0.7f64, 0.05..0.3f64, 0.05..0.3f64), 0..3)
                .prop_map(|bs| {
                    array(
                        bs.into_iter()
                            .map(|(x, y, w, h)| {
                                array(vec![float(x), float(y), float(x + w), float(y + h)])
                            })
                            .collect(),
                    )
                })
                .boxed()
        }
        Area => (-0.5..0.0f64, -0.5..0.0f64, 0.1..0.5f64, 0.1..0.5f64)
            .prop_map(|(x, z, w, d)| array(vec![float(x), float(z), float(x + w), float(z + d)]))
            .boxed(),
        Domain => (-0.1..0.05f64, -0.1..0.05f64, 0.9..1.2f64, 0.9..1.2f64)
            .prop_map(|(a, b, c, d)| array(vec![float(a), float(b), float(c), float(d)]))
            .boxed(),
        Points => prop::collection::vec((0.1..0.9f64, 0.55..0.95f64), 1..5)
            .prop_map(|ps| {
                array(
                    ps.into_iter()
                        .map(|(x, y)| array(vec![float(x), float(y)]))
                        .collect(),
                )
            })
            .boxed(),
    }
}

/// A key's value: in a tame document one a writer would give, so that many documents are
/// valid and run; in a wild one, now and then anything.
fn value(kind: Kind, wild: bool) -> BoxedStrategy<String> {
    match wild {
        true => prop_oneof![3 => plausible(kind), 1 => hostile()].boxed(),
        false => plausible(kind),
    }
}

/// A line no table takes: an unknown key, a nested table, a quoted key with a line break,
/// a line that is not TOML.
fn junk() -> BoxedStrategy<String> {
    prop_oneof![
        hostile().prop_map(|v| format!("sped = {v}\n")),
        prop::sample::select(vec![
            "[nested]\nx = 1\n",
            "a.b.c = 1\n",
            "\"quoted key\" = 1\n",
            "\"a\\rb\" = 1\n",
            "\"a\\nb\" = 1\n",
            "\"\\u001b[2J\" = 1\n",
            "= 1\n",
            "x =\n",
            "[[]]\n",
            "[a.\n",
            "# comment only\n",
            "\u{0}\n",
            "x = 1 # trailing\n",
            "\r\n",
            "\r",
        ])
        .prop_map(String::from),
    ]
    .boxed()
}

/// `key = value` lines for up to `most` distinct keys of `keys` (a key twice is a parse error
/// that would hide the rest), in a wild document now and then with a junk line.
fn body(keys: &'static [(&'static str, Kind)], most: usize, wild: bool) -> BoxedStrategy<String> {
    // `damping_per_step` is refused beside `damping`: a tame document leaves it out.
    let all: Vec<usize> = (0..keys.len())
        .filter(|&i| wild || keys[i].0 != "damping_per_step")
        .collect();
    let junk = match wild {
        true => prop::option::weighted(0.3, junk()).boxed(),
        false => Just(None).boxed(),
    };
    (
        prop::sample::subsequence(all, 0..=most.min(keys.len())),
        junk,
    )
        .prop_flat_map(move |(picked, junk)| {
            let lines: Vec<_> = picked
                .into_iter()
                .map(|i| value(keys[i].1, wild).prop_map(move |v| format!("{} = {v}\n", keys[i].0)))
                .collect();
            lines.prop_map(move |ls| ls.concat() + junk.as_deref().unwrap_or(""))
        })
        .boxed()
}

/// A line for every key of `keys`, each with a plausible value.
fn every_key(keys: &'static [(&'static str, Kind)]) -> BoxedStrategy<String> {
    let lines: Vec<_> = keys
        .iter()
        .map(|&(k, kind)| plausible(kind).prop_map(move |v| format!("{k} = {v}\n")))
        .collect();
    lines.prop_map(|ls| ls.concat()).boxed()
}

fn table(
    header: &'static str,
    keys: &'static [(&'static str, Kind)],
    wild: bool,
) -> BoxedStrategy<String> {
    body(keys, 8, wild)
        .prop_map(move |b| format!("{header}\n{b}"))
        .boxed()
}

fn fountain(wild: bool) -> BoxedStrategy<String> {
    (
        table("[fountain]", FOUNTAIN, wild),
        prop::collection::vec(table("[[fountain.layers]]", LAYER, wild), 0..3),
    )
        .prop_map(|(f, layers)| f + &layers.concat())
        .boxed()
}

fn surface(wild: bool) -> BoxedStrategy<String> {
    // Tame: a shape with all its keys; wild: any keys of any shape.
    let initial = (0..SHAPES.len()).prop_flat_map(move |i| {
        let (shape, keys) = SHAPES[i];
        let b = match wild {
            true => body(INITIAL, 4, true),
            false => every_key(keys),
        };
        b.prop_map(move |b| format!("[surface.initial]\nshape = \"{shape}\"\n{b}"))
    });
    // A tame stroke has its points (a stroke without any is refused).
    let stroke = (
        table("[[surface.strokes]]", STROKE, wild),
        plausible(Points),
    )
        .prop_map(move |(t, points)| match wild || t.contains("\npoints = ") {
            true => t,
            false => t + &format!("points = {points}\n"),
        });
    (
        table("[surface]", SURFACE, wild),
        prop::option::weighted(0.6, initial),
        prop::collection::vec(stroke, 0..3),
        prop::option::weighted(0.3, table("[rain]", RAIN, wild)),
    )
        .prop_map(|(s, i, strokes, rain)| {
            s + &i.unwrap_or_default() + &strokes.concat() + &rain.unwrap_or_default()
        })
        .boxed()
}

fn sph(wild: bool) -> BoxedStrategy<String> {
    // Blocks are given often: without fluid an SPH table is refused before anything runs.
    let blocks = plausible(Boxes).prop_map(|b| format!("blocks = {b}\n"));
    (
        table("[sph]", SPH, wild),
        prop::option::weighted(0.8, blocks),
        prop::option::weighted(0.3, table("[sph.emitter]", EMITTER, wild)),
    )
        .prop_map(|(s, b, e)| {
            // Its own `blocks` line, unless the table has one (a key twice does not parse).
            let b = if s.contains("\nblocks = ") { None } else { b };
            s + &b.unwrap_or_default() + &e.unwrap_or_default()
        })
        .boxed()
}

/// A scene document: a name, the view tables, and one simulation in either order. A wild one
/// has hostile values and junk lines, and now and then no simulation, two, or rain alone.
fn document() -> impl Strategy<Value = String> {
    any::<bool>().prop_flat_map(|wild| {
        let name = prop_oneof![
            4 => Just(String::new()),
            2 => "[a-z\\-]{1,12}".prop_map(|n| format!("name = \"{n}\"\n")),
            1 => hostile().prop_map(|v| format!("name = {v}\n")),
        ];
        let sim = match wild {
            false => prop_oneof![fountain(false), surface(false), sph(false)].boxed(),
            true => prop_oneof![
                3 => fountain(true),
                4 => surface(true),
                4 => sph(true),
                1 => Just(String::new()),
                1 => (fountain(true), sph(true)).prop_map(|(a, b)| a + &b),
                1 => table("[rain]", RAIN, true),
            ]
            .boxed(),
        };
        let name = if wild {
            name.boxed()
        } else {
            Just(String::new()).boxed()
        };
        (
            name,
            prop::option::of(table("[output]", OUTPUT, wild)),
            prop::option::of(table("[camera]", CAMERA, wild)),
            prop::option::weighted(0.2, table("[sky]", SKY, wild)),
            prop::option::weighted(0.2, table("[pool]", POOL, wild)),
            sim,
            any::<bool>(),
        )
            .prop_map(|(name, output, camera, sky, pool, sim, sim_first)| {
                // SPH refuses `[sky]` and `[pool]`, so an SPH document leaves them out (or too
                // few would reach the solver); the refusal is fuzzed by the `--set`s and by the
                // documents that hold two simulations.
                let sph_only = sim.contains("[sph") && !sim.contains("[fountain");
                let surroundings = match sph_only {
                    true => String::new(),
                    false => sky.unwrap_or_default() + &pool.unwrap_or_default(),
                };
                let view = output.unwrap_or_default() + &camera.unwrap_or_default() + &surroundings;
                match sim_first {
                    true => name + &sim + &view,
                    false => name + &view + &sim,
                }
            })
    })
}

/// `--set`s: real key paths with any value, now and then a path or assignment that is wrong.
fn sets() -> impl Strategy<Value = Vec<String>> {
    let real = (0..TABLES.len()).prop_flat_map(|t| {
        let (path, keys) = TABLES[t];
        (0..keys.len()).prop_flat_map(move |k| {
            value(keys[k].1, true).prop_map(move |v| format!("{path}.{}={v}", keys[k].0))
        })
    });
    let odd = prop::sample::select(vec![
        "sph.blocks[0][2]=0.5",
        "sph.blocks[99]=1",
        "sph.blocks[0][0][0]=1",
        "camera[0]=1",
        "output=1",
        "output.width",
        "=1",
        "sph..x=1",
        "rain.rate=50",
        "fountain.layers[1].speed=1",
        "a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q=1",
        "sph.blocks[18446744073709551616]=1",
        "name=x",
        "name=\"a\\u001b[0m\"",
        "sph.spacing=",
        "sph.state=linear",
        "surface.initial.shape=drops",
        "surface.initial=flat",
        "fountain={}",
        "x y=1",
        "sph.spacing=0.01\nsph.support=2",
        "sph.state=lin\u{1b}[31mear",
        "camera.eye[5]=1",
    ])
    .prop_map(String::from);
    prop::collection::vec(prop_oneof![5 => real, 1 => odd], 0..5)
}

fn flags() -> impl Strategy<Value = Flags> {
    let count = || {
        prop::option::weighted(
            0.3,
            prop::sample::select(vec![0u32, 1, 2, 16, 16384, 16385, u32::MAX]),
        )
    };
    let fps = prop::option::weighted(
        0.2,
        prop::sample::select(vec![0.0, -1.0, 25.0, f64::NAN, f64::INFINITY, 1e300]),
    );
    let seed = prop::option::weighted(0.2, any::<u64>());
    (count(), count(), count(), count(), fps, seed).prop_map(
        |(frames, width, height, samples, fps, seed)| Flags {
            frames,
            width,
            height,
            samples,
            fps,
            seed,
        },
    )
}

#[derive(Debug, Clone)]
enum Mutation {
    /// Replace a byte with one that matters to TOML (or any byte).
    Replace(Index, u8),
    Delete(Index, usize),
    Insert(Index, String),
    /// Cut the document here.
    Truncate(Index),
    /// Repeat the line here.
    DuplicateLine(Index),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let byte = prop_oneof![
        3 => prop::sample::select(b"[]{}=\".,#-+e0123456789\n \t\\'_x".to_vec()),
        1 => any::<u8>(),
    ];
    let snippet = prop_oneof![
        hostile(),
        prop::sample::select(vec![
            "\n[sph]\n",
            "\n[fountain]\n",
            "\n[[surface.strokes]]\npoints = [[0.5, 0.7]]\n",
            "\n[rain]\n",
            "\n[surface.initial]\nshape = \"drops\"\n",
            "9999999",
            "e300",
            ", 1",
            "[",
            "]",
            "\"",
            "nan",
            "-",
            "\nspacing = 1e-9\n",
            "\ncols = 8192\nrows = 8192\n",
            "\nsupport = 6\n",
            "\nbatch_size = 1000000\nbatch_every = 1\n",
        ])
        .prop_map(String::from),
    ];
    prop_oneof![
        4 => (any::<Index>(), byte).prop_map(|(i, b)| Mutation::Replace(i, b)),
        2 => (any::<Index>(), 1..24usize).prop_map(|(i, n)| Mutation::Delete(i, n)),
        3 => (any::<Index>(), snippet).prop_map(|(i, s)| Mutation::Insert(i, s)),
        1 => any::<Index>().prop_map(Mutation::Truncate),
        1 => any::<Index>().prop_map(Mutation::DuplicateLine),
    ]
}

fn mutate(text: &str, mutations: &[Mutation]) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    for m in mutations {
        let at = |i: &Index| i.index(b.len() + 1);
        match m {
            Mutation::Replace(i, byte) if !b.is_empty() => {
                let at = i.index(b.len());
                b[at] = *byte;
            }
            Mutation::Replace(..) => {}
            Mutation::Delete(i, n) => {
                let start = at(i).min(b.len());
                let end = (start + n).min(b.len());
                b.drain(start..end);
            }
            Mutation::Insert(i, s) => {
                let at = at(i);
                b.splice(at..at, s.bytes());
            }
            Mutation::Truncate(i) => b.truncate(at(i)),
            Mutation::DuplicateLine(i) => {
                let at = at(i).min(b.len());
                let start = b[..at]
                    .iter()
                    .rposition(|&c| c == b'\n')
                    .map_or(0, |p| p + 1);
                let end = b[at..]
                    .iter()
                    .position(|&c| c == b'\n')
                    .map_or(b.len(), |p| at + p + 1);
                let line = b[start..end].to_vec();
                b.splice(end..end, line);
            }
        }
    }
    b
}

/// The files libFuzzer crashes were kept in, replayed through the target's own input format.
const REGRESSIONS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fuzz_regressions");

#[test]
fn every_kept_fuzz_crash_replays_without_a_panic() {
    let scratch = tempfile::tempdir().unwrap();
    let mut files: Vec<_> = std::fs::read_dir(REGRESSIONS)
        .expect("tests/fuzz_regressions exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && p.extension().is_none_or(|e| e != "md"))
        .collect();
    files.sort();
    // An empty or misnamed folder would make this test pass on nothing.
    assert!(!files.is_empty(), "no regression inputs in {REGRESSIONS}");
    for path in files {
        let bytes = std::fs::read(&path).unwrap();
        let outcome =
            std::panic::catch_unwind(|| path::input(&bytes, &scratch.path().join("scene.toml")));
        assert!(outcome.is_ok(), "{} panics", path.display());
    }
}

/// The generators reach every stage: without this, a generator that only ever wrote refused
/// documents would make the properties below pass on nothing.
#[test]
fn generated_documents_reach_every_stage() {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::new(config(300));
    let mut counts = std::collections::BTreeMap::new();
    for _ in 0..300 {
        let text = document().new_tree(&mut runner).unwrap().current();
        *counts.entry(path::document(&text)).or_insert(0u32) += 1;
    }
    eprintln!("stages reached: {counts:?}");
    for stage in [
        Outcome::Refused,
        Outcome::Stepped("fountain"),
        Outcome::Stepped("surface"),
        Outcome::Stepped("sph"),
    ] {
        assert!(
            counts.get(&stage).copied().unwrap_or(0) >= 15,
            "{stage:?} reached by under 5 % of 300 documents: {counts:?}"
        );
    }
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn generated_documents_keep_the_promise(text in document()) {
        path::document(&text);
    }

    #[test]
    fn mutated_builtin_scenes_keep_the_promise(
        scene in 0..BUILTIN.len(),
        mutations in prop::collection::vec(mutation(), 1..6),
    ) {
        let bytes = mutate(BUILTIN[scene].2, &mutations);
        path::document(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn sets_and_flags_on_builtin_scenes_keep_the_promise(
        scene in 0..BUILTIN.len(),
        sets in sets(),
        flags in flags(),
    ) {
        path::loaded(BUILTIN[scene].0, &sets, &flags);
    }
}

proptest! {
    #![proptest_config(config(400))]

    /// A document from a file, with `--set`s and flags: `Scene::read`'s edited path.
    #[test]
    fn sets_on_generated_files_keep_the_promise(
        text in document(),
        sets in sets(),
        flags in flags(),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("scene.toml");
        std::fs::write(&path, &text).unwrap();
        path::loaded(path.to_str().unwrap(), &sets, &flags);
    }
}
