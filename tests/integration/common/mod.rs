//! Helpers shared by the end-to-end tests' modules: the binary, its limits, the files it writes,
//! and which outside tools a test may skip without (`require`).

use std::ffi::OsStr;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use assert_cmd::Command;

pub mod surface_line;

/// The `splash` binary with no device or ffmpeg chosen from the environment.
pub fn splash() -> Command {
    let mut c = Command::cargo_bin("splash").unwrap();
    c.env_remove("SPLASH_DEVICE").env_remove("SPLASH_FFMPEG");
    c
}

/// `splash render SCENE --frames F --width W --height H`: the small render most tests make; add
/// flags and `--out` to it.
pub fn render_small(scene: &str, frames: &str, width: &str, height: &str) -> Command {
    let mut c = splash();
    c.args([
        "render", scene, "--frames", frames, "--width", width, "--height", height,
    ]);
    c
}

/// The one line of a failed command's stderr, checked: no panic, one line, `splash: error: `.
pub fn one_line_error(output: &std::process::Output) -> String {
    let err = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one error line: {err}");
    assert!(err.starts_with("splash: error: "), "{err}");
    err
}

/// Address space for a run that must be refused: far below what the unbounded inputs would take.
pub const MEM_MIB: u64 = 4096;
/// Seconds a refused run may take: it must fail before any real work.
pub const SECS: u64 = 30;

static GL: Mutex<()> = Mutex::new(());

/// One GL context at a time in a test binary: the tests compete for two cores with llvmpipe's
/// own threads. A test that panicked while holding it does not poison the others.
pub fn gl_lock() -> MutexGuard<'static, ()> {
    GL.lock().unwrap_or_else(|e| e.into_inner())
}

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The files of a folder (not subfolders), sorted by name.
pub fn files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| {
            d.map(|e| e.unwrap().path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// The names of a folder's files, sorted.
pub fn file_names(dir: &Path) -> Vec<String> {
    files(dir)
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect()
}

/// The frame files (`frame_NNNNN.png`) of `dir`, sorted: its files but the render's
/// `render.json` and the like.
pub fn frames(dir: &Path) -> Vec<PathBuf> {
    files(dir)
        .into_iter()
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("frame_") && n.ends_with(".png"))
        })
        .collect()
}

/// Whether `tool -version` runs.
pub fn have(tool: &str) -> bool {
    std::process::Command::new(tool)
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Whether `program` is on `PATH` (or in /usr/sbin, /sbin: daemons live there, and a shell
/// that is not root may not have them on its path).
fn on_path(program: &str) -> bool {
    let dirs = std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).collect::<Vec<_>>())
        .unwrap_or_default();
    dirs.iter()
        .map(PathBuf::as_path)
        .chain([Path::new("/usr/sbin"), Path::new("/sbin")])
        .any(|d| d.join(program).is_file())
}

/// The outside tools a test may need, each with what it takes to count as there.
const TOOLS: [&str; 3] = ["ffmpeg", "slurm", "unshare"];

/// Why `tool` (one of `TOOLS`) cannot be used on this machine, or `None` if it can.
fn missing(tool: &str) -> Option<String> {
    match tool {
        // The video tests encode with ffmpeg and read the result back with ffprobe.
        "ffmpeg" => ["ffmpeg", "ffprobe"]
            .into_iter()
            .find(|t| !have(t))
            .map(|t| format!("{t} not found (apt-get install ffmpeg)")),
        // A private cluster: the daemons, the clients the test calls, and root, because slurmd
        // runs the jobs as root here. (SAFETY of geteuid(2): no preconditions, cannot fail.)
        "slurm" => {
            let tools = [
                "sbatch",
                "slurmctld",
                "slurmd",
                "munged",
                "squeue",
                "scontrol",
            ];
            let absent: Vec<_> = tools.into_iter().filter(|t| !on_path(t)).collect();
            if !absent.is_empty() {
                Some(format!(
                    "{absent:?} not found (apt-get install slurm-wlm munge)"
                ))
            } else if unsafe { libc::geteuid() } != 0 {
                Some("not root, and slurmd runs the jobs as root here".into())
            } else {
                None
            }
        }
        // A tmpfs of a set size needs a private mount namespace.
        "unshare" => match std::process::Command::new("unshare")
            .args(["-rm", "true"])
            .stderr(Stdio::null())
            .status()
        {
            Ok(s) if s.success() => None,
            Ok(_) => Some("no mount namespaces here (`unshare -rm true` fails)".into()),
            Err(e) => Some(format!("unshare cannot be run ({e}; it is in util-linux)")),
        },
        other => panic!("require: no tool `{other}` (known: {TOOLS:?})"),
    }
}

/// The tools `SPLASH_REQUIRE` names (comma-separated), each checked to be one of `TOOLS`, so a
/// misspelt name cannot make CI skip what it meant to require.
fn required() -> Vec<String> {
    let names: Vec<String> = std::env::var("SPLASH_REQUIRE")
        .unwrap_or_default()
        .split(',')
        .map(|n| n.trim().to_string())
        .filter(|n| !n.is_empty())
        .collect();
    for n in &names {
        assert!(
            TOOLS.contains(&n.as_str()),
            "SPLASH_REQUIRE names `{n}`, which is none of {TOOLS:?}"
        );
    }
    names
}

/// Whether the test may use `tool`. Where it is missing the test says so and skips (returns
/// false), except that a tool `SPLASH_REQUIRE` names must be there (`.ci/run` names the tools
/// it installs), so there a missing one fails the test instead of letting it pass untested.
pub fn require(tool: &str) -> bool {
    // Read first, so a misspelt name fails wherever the tools are, too.
    let required = required();
    let Some(why) = missing(tool) else {
        return true;
    };
    if required.iter().any(|n| n == tool) {
        panic!("SPLASH_REQUIRE names {tool}, but it cannot be used here: {why}");
    }
    eprintln!("skipped: {why} (SPLASH_REQUIRE={tool} makes this a failure)");
    false
}

/// Whether ffmpeg and ffprobe are installed: `require("ffmpeg")`.
pub fn ffmpeg_present() -> bool {
    require("ffmpeg")
}

/// A hostile run's result: `status` is `None` when it was killed at the time limit.
#[derive(Debug)]
pub struct Limited {
    pub status: Option<ExitStatus>,
    pub stdout: String,
    pub stderr: String,
    pub elapsed: Duration,
}

/// `splash args…` in `dir` with its address space capped at `mem_mib` MiB and killed after `secs`
/// seconds, so a case that would allocate without bound or hang fails the test instead of the
/// machine.
pub fn run_limited<S: AsRef<OsStr>>(dir: &Path, args: &[S], mem_mib: u64, secs: u64) -> Limited {
    let bytes = mem_mib << 20;
    let mut cmd = std::process::Command::new(assert_cmd::cargo::cargo_bin("splash"));
    cmd.current_dir(dir)
        .args(args)
        .env_remove("SPLASH_DEVICE")
        .env_remove("SPLASH_FFMPEG")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    // SAFETY: setrlimit is async-signal-safe and touches only the child before exec.
    unsafe {
        cmd.pre_exec(move || {
            let lim = libc::rlimit {
                rlim_cur: bytes,
                rlim_max: bytes,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let start = Instant::now();
    let mut child = cmd.spawn().unwrap();
    // Read both pipes as the child writes, so a chatty child never blocks on a full pipe.
    let drain = |pipe: Option<Box<dyn std::io::Read + Send>>| {
        std::thread::spawn(move || {
            let mut text = Vec::new();
            if let Some(mut p) = pipe {
                let _ = p.read_to_end(&mut text);
            }
            String::from_utf8_lossy(&text).into_owned()
        })
    };
    let stdout = drain(child.stdout.take().map(|p| Box::new(p) as _));
    let stderr = drain(child.stderr.take().map(|p| Box::new(p) as _));
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Limited {
        status,
        stdout: stdout.join().unwrap(),
        stderr: stderr.join().unwrap(),
        elapsed: start.elapsed(),
    }
}

/// A refused hostile input: exit 1 within the limits, one `splash: error:` line that names
/// `names`, and none of the words a crash prints.
pub fn assert_refused(r: &Limited, names: &str) {
    let err = &r.stderr;
    assert!(r.status.is_some(), "hung past the time limit: {err}");
    assert_eq!(r.status.unwrap().code(), Some(1), "exit code: {err}");
    for crash in [
        "panicked",
        "overflow",
        "memory allocation",
        "RUST_BACKTRACE",
    ] {
        assert!(!err.contains(crash), "{crash}: {err}");
    }
    let lines: Vec<&str> = err.trim_end().lines().collect();
    assert_eq!(lines.len(), 1, "one error line: {err}");
    assert!(lines[0].starts_with("splash: error: "), "{err}");
    assert!(lines[0].contains(names), "the error names `{names}`: {err}");
}

/// Make a FIFO at `path` (a scene that blocks its reader, an output that is not a file).
pub fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo(3) on a path the test owns.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

/// `path` still holds `bytes`: a refused run left it alone.
pub fn assert_unchanged(path: &Path, bytes: &[u8]) {
    assert!(
        std::fs::read(path).unwrap() == bytes,
        "{} was changed",
        path.display()
    );
}

/// Every file of `a` has a byte-identical twin in `b` and the other way round, and there is one
/// at least: a resumed run wrote what one run writes, its manifest included.
pub fn assert_same_files(a: &Path, b: &Path) {
    assert_same(files, a, b);
}

/// Every frame file of `a` has a byte-identical twin in `b` and the other way round (their
/// manifests may differ: each says which run wrote it), and there is one at least.
pub fn assert_same_frames(a: &Path, b: &Path) {
    assert_same(frames, a, b);
}

fn assert_same(list: fn(&Path) -> Vec<PathBuf>, a: &Path, b: &Path) {
    let (fa, fb) = (list(a), list(b));
    assert!(!fa.is_empty(), "{} holds no file", a.display());
    let names = |v: &[PathBuf]| -> Vec<String> {
        v.iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect()
    };
    assert_eq!(names(&fa), names(&fb), "{} vs {}", a.display(), b.display());
    for (x, y) in fa.iter().zip(&fb) {
        assert!(
            std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
            "{} differs from {}",
            y.display(),
            x.display()
        );
    }
}

/// A PNG file that declares `width`×`height` 8-bit RGB and holds almost nothing: what a header
/// check must refuse before a buffer of its declared size is allocated.
pub fn bomb(width: u32, height: u32) -> Vec<u8> {
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut crc = flate2::Crc::new();
        crc.update(kind);
        crc.update(data);
        let mut c = (data.len() as u32).to_be_bytes().to_vec();
        c.extend_from_slice(kind);
        c.extend_from_slice(data);
        c.extend_from_slice(&crc.sum().to_be_bytes());
        c
    };
    let mut ihdr = width.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    // The first rows of zeros, compressed: a valid start of a stream that declares far more.
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    std::io::Write::write_all(&mut z, &vec![0u8; 1 << 20]).unwrap();
    let idat = z.finish().unwrap();
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &ihdr));
    png.extend(chunk(b"IDAT", &idat));
    png.extend(chunk(b"IEND", b""));
    png
}

/// A proptest configuration of `cases` cases from a fixed `seed`, unless `PROPTEST_CASES` or
/// `PROPTEST_RNG_SEED` says otherwise (`Config::default` reads both, but a literal `cases`
/// would override it): CI runs the same cases every time, a longer local hunt sets them.
pub fn proptest_config(cases: u32, seed: u64) -> proptest::test_runner::Config {
    let default = proptest::test_runner::Config::default();
    let from_env = |var: &str| std::env::var(var).is_ok();
    proptest::test_runner::Config {
        cases: if from_env("PROPTEST_CASES") {
            default.cases
        } else {
            cases
        },
        rng_seed: if from_env("PROPTEST_RNG_SEED") {
            default.rng_seed
        } else {
            proptest::test_runner::RngSeed::Fixed(seed)
        },
        ..default
    }
}
