//! Sequences of part, whole, sweep and assemble commands into one folder (issue 30): random
//! renders (scene, seed, `--set`), orders and kills (SIGKILL or SIGTERM at a random moment).
//! After each, every `assemble` that succeeds built an APNG equal byte for byte to one
//! uninterrupted render's; every other command either succeeded or was refused with one
//! `splash: error:` line; and a whole render run at the end always assembles into its own.
//!
//! The kills land at different moments from run to run, so a case is not replayed exactly; the
//! generated sequences are (a fixed seed unless `PROPTEST_RNG_SEED` is set; `PROPTEST_CASES` runs
//! more for a longer hunt).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use proptest::prelude::*;
use proptest::test_runner::Config;

/// The frames and size of every render: a few milliseconds a frame, so a kill lands mid-run.
const SIZE: [&str; 6] = ["--frames", "6", "--width", "32", "--height", "24"];
/// The setting the sweep varies, and its values.
const KEY: &str = "fountain.point_size";
const VALUES: [&str; 2] = ["0.2", "0.4"];
/// The sweep's folder, and the folder every sequence assembles: its first variant's.
const SWEEP: &str = "sw";
const FOLDER: &str = "sw/fountain.point_size=0.2";

/// What decides a render's pixels here: a scene, a seed and at most one `--set`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Render {
    rain: bool,
    seed: u64,
    /// `--set KEY=VALUES[i]` (the fountain only).
    set: Option<usize>,
}

impl Render {
    fn args(self) -> Vec<String> {
        let scene = if self.rain {
            "surface-rain"
        } else {
            "fountain"
        };
        let mut a = vec![scene.to_string(), "--seed".into(), self.seed.to_string()];
        if let Some(i) = self.set {
            a.extend(["--set".into(), format!("{KEY}={}", VALUES[i])]);
        }
        a
    }

    /// Every render a sequence makes, the sweep's variants among them.
    fn all() -> Vec<Render> {
        let mut v = Vec::new();
        for seed in [1, 2] {
            for set in [None, Some(0), Some(1)] {
                v.push(Render {
                    rain: false,
                    seed,
                    set,
                });
            }
            v.push(Render {
                rain: true,
                seed,
                set: None,
            });
        }
        v
    }
}

#[derive(Debug, Clone)]
enum Step {
    /// `render … --out FOLDER --part I/2`.
    Part(Render, u8),
    /// `render … --out FOLDER`.
    Whole(Render),
    /// `render fountain --seed S --out sw --sweep KEY=a,b [--variant K]`: its first variant
    /// renders into FOLDER.
    Sweep { seed: u64, variant: Option<u8> },
    /// `assemble FOLDER --apng FILE`.
    Assemble,
}

/// A step, and when it is killed: after this many milliseconds, with SIGKILL or SIGTERM.
type Kill = Option<(u64, bool)>;

fn render_strategy() -> impl Strategy<Value = Render> {
    let all = Render::all();
    (0..all.len()).prop_map(move |i| all[i])
}

fn step_strategy() -> impl Strategy<Value = (Step, Kill)> {
    let kill = prop_oneof![
        3 => Just(None),
        2 => (0u64..120, any::<bool>()).prop_map(Some),
    ];
    let step = prop_oneof![
        4 => (render_strategy(), 0u8..2).prop_map(|(r, i)| Step::Part(r, i)),
        2 => render_strategy().prop_map(Step::Whole),
        1 => (1u64..3, proptest::option::of(0u8..2))
            .prop_map(|(seed, variant)| Step::Sweep { seed, variant }),
        3 => Just(Step::Assemble),
    ];
    (step, kill).prop_map(|(s, k)| match s {
        // An assemble is not killed: what it leaves is checked.
        Step::Assemble => (s, None),
        s => (s, k),
    })
}

fn args(step: &Step) -> Vec<String> {
    let mut a: Vec<String> = Vec::new();
    let render = |r: Render| -> Vec<String> {
        let mut v = vec!["render".to_string()];
        v.extend(r.args());
        v.extend(SIZE.map(String::from));
        v
    };
    match step {
        Step::Part(r, i) => {
            a.extend(render(*r));
            a.extend([
                "--out".into(),
                FOLDER.into(),
                "--part".into(),
                format!("{i}/2"),
            ]);
        }
        Step::Whole(r) => {
            a.extend(render(*r));
            a.extend(["--out".into(), FOLDER.into()]);
        }
        Step::Sweep { seed, variant } => {
            a.extend(render(Render {
                rain: false,
                seed: *seed,
                set: None,
            }));
            let values = VALUES.join(",");
            a.extend([
                "--out".into(),
                SWEEP.into(),
                "--sweep".into(),
                format!("{KEY}={values}"),
            ]);
            if let Some(k) = variant {
                a.extend(["--variant".into(), k.to_string()]);
            }
        }
        Step::Assemble => {
            a.extend([
                "assemble".into(),
                FOLDER.into(),
                "--apng".into(),
                "out.png".into(),
            ]);
        }
    }
    a.push("-q".into());
    a
}

struct Ran {
    code: Option<i32>,
    stderr: String,
    killed: bool,
}

fn run(dir: &Path, args: &[String], kill: Kill) -> Ran {
    let mut child = Command::new(assert_cmd::cargo::cargo_bin("splash"))
        .current_dir(dir)
        .args(args)
        .env_remove("SPLASH_DEVICE")
        .env_remove("SPLASH_FFMPEG")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut killed = false;
    if let Some((ms, hard)) = kill {
        std::thread::sleep(Duration::from_millis(ms));
        if child.try_wait().unwrap().is_none() {
            let signal = if hard { libc::SIGKILL } else { libc::SIGTERM };
            // SAFETY: kill(2) on the child this test started and has not reaped.
            unsafe { libc::kill(child.id() as i32, signal) };
            killed = true;
        }
    }
    let out = child.wait_with_output().unwrap();
    Ran {
        code: out.status.code(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        killed,
    }
}

/// Each render's APNG from one uninterrupted run, in `Render::all`'s order.
fn references(dir: &Path) -> Vec<Vec<u8>> {
    Render::all()
        .into_iter()
        .enumerate()
        .map(|(k, r)| {
            let mut a = vec!["render".to_string(), "-q".into()];
            a.extend(r.args());
            a.extend(SIZE.map(String::from));
            let (out, apng) = (format!("ref{k}"), format!("ref{k}.png"));
            a.extend(["--out".into(), out, "--apng".into(), apng.clone()]);
            let ran = run(dir, &a, None);
            assert_eq!(ran.code, Some(0), "{r:?}: {}", ran.stderr);
            std::fs::read(dir.join(apng)).unwrap()
        })
        .collect()
}

fn config() -> Config {
    Config {
        // The kills make a failure unrepeatable: shrinking would chase another run's timing.
        max_shrink_iters: 0,
        failure_persistence: None,
        ..crate::common::proptest_config(24, 0x5eed_0030)
    }
}

/// Whether an assembled APNG is one of the references; the check a sequence makes.
fn check_assembled(dir: &Path, refs: &[Vec<u8>], history: &[String]) -> Option<usize> {
    let made = std::fs::read(dir.join("out.png")).unwrap();
    let found = refs.iter().position(|r| *r == made);
    assert!(
        found.is_some(),
        "assemble exited 0 with an APNG that is no uninterrupted render's, after:\n{}",
        history.join("\n")
    );
    found
}

#[test]
fn no_sequence_of_parts_sweeps_and_kills_assembles_a_mixed_render() {
    let _gl = crate::common::gl_lock();
    let dir = tempfile::tempdir().unwrap();
    let refs = references(dir.path());
    let all = Render::all();
    for (i, a) in refs.iter().enumerate() {
        for (j, b) in refs[..i].iter().enumerate() {
            assert!(
                a != b,
                "{:?} and {:?} draw the same frames: a mix of them would pass unseen",
                all[i],
                all[j]
            );
        }
    }
    let assembled = std::cell::Cell::new(0);
    let mut runner = proptest::test_runner::TestRunner::new(config());
    let steps = proptest::collection::vec(step_strategy(), 3..9);
    let last = render_strategy();
    runner
        .run(&(steps, last), |(steps, last)| {
            let case = tempfile::tempdir().unwrap();
            let d = case.path();
            let mut history = Vec::new();
            for (step, kill) in &steps {
                let a = args(step);
                let _ = std::fs::remove_file(d.join("out.png"));
                let ran = run(d, &a, *kill);
                history.push(format!(
                    "{} {:?} -> {:?}{}: {}",
                    a.join(" "),
                    kill,
                    ran.code,
                    if ran.killed { " (killed)" } else { "" },
                    ran.stderr.trim_end()
                ));
                prop_assert!(!ran.stderr.contains("panicked"), "{}", history.join("\n"));
                if ran.killed {
                    continue;
                }
                match ran.code {
                    Some(0) => {
                        if matches!(step, Step::Assemble) {
                            check_assembled(d, &refs, &history);
                            assembled.set(assembled.get() + 1);
                        }
                    }
                    Some(1) => {
                        let lines: Vec<&str> = ran.stderr.trim_end().lines().collect();
                        prop_assert!(
                            lines.len() == 1 && lines[0].starts_with("splash: error: "),
                            "one error line:\n{}",
                            history.join("\n")
                        );
                    }
                    _ => prop_assert!(false, "exit code:\n{}", history.join("\n")),
                }
            }
            // Whatever came before, one whole render makes the folder its own again.
            let whole = run(d, &args(&Step::Whole(last)), None);
            prop_assert_eq!(
                whole.code,
                Some(0),
                "{}\n{}",
                history.join("\n"),
                whole.stderr
            );
            let _ = std::fs::remove_file(d.join("out.png"));
            let ran = run(d, &args(&Step::Assemble), None);
            prop_assert_eq!(ran.code, Some(0), "{}\n{}", history.join("\n"), ran.stderr);
            let k = Render::all().iter().position(|r| *r == last).unwrap();
            let found = check_assembled(d, &refs, &history);
            prop_assert_eq!(
                found,
                Some(k),
                "the last whole render's frames:\n{}",
                history.join("\n")
            );
            Ok(())
        })
        .unwrap();
    // Not only refusals: the sequences assembled something between their steps.
    let assembled = assembled.get();
    assert!(assembled > 0, "no assemble in any sequence succeeded");
    eprintln!("{assembled} assemble(s) succeeded between the steps");
}
