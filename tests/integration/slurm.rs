//! A split render on a live Slurm (issue 14): a private single-node cluster (munged with its own
//! key and socket, slurmctld and slurmd on their own ports, all state in a temporary folder,
//! stopped by pid at the end even when the test fails), `contrib/slurm/submit` running the three
//! phases for sph-emitter in 4 parts with one task requeued mid-run, and a 3-value sweep as an
//! array. Every frame must be byte-identical to one `splash render`, and the MP4 hold them all.
//! Skipped with a line where Slurm or munge is not installed or the test is not root (slurmd
//! runs jobs as root here), and failed there under `SPLASH_REQUIRE=slurm`: `.ci/run` installs
//! them and names them. A cluster that starts but cannot run the jobs fails the test anywhere.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{self, frames, require, splash};

/// How long the whole array may take before the test gives up (it takes seconds).
const WAIT: Duration = Duration::from_secs(300);

/// The daemons of a private cluster, killed by pid on drop.
struct Cluster {
    dir: tempfile::TempDir,
    conf: PathBuf,
}

impl Cluster {
    fn start() -> Cluster {
        let dir = tempfile::tempdir().unwrap();
        let s = dir.path();
        for d in ["state", "spool", "log", "run", "munge"] {
            std::fs::create_dir_all(s.join(d)).unwrap();
        }
        let key: Vec<u8> = (0..1024u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
            .collect();
        let key_path = s.join("munge/munge.key");
        std::fs::write(&key_path, key).unwrap();
        std::fs::set_permissions(
            &key_path,
            std::os::unix::fs::PermissionsExt::from_mode(0o400),
        )
        .unwrap();
        let m = |f: &str| s.join("munge").join(f);
        run(Command::new("munged")
            .arg(format!("--key-file={}", key_path.display()))
            .arg(format!("--socket={}", m("munge.socket").display()))
            .arg(format!("--pid-file={}", m("munged.pid").display()))
            .arg(format!("--log-file={}", m("munged.log").display()))
            .arg(format!("--seed-file={}", m("munged.seed").display()))
            .arg("--force"));
        let host = String::from_utf8(Command::new("hostname").output().unwrap().stdout)
            .unwrap()
            .trim()
            .to_string();
        let cpus = std::thread::available_parallelism().map_or(2, |n| n.get());
        let p = |f: &str| s.join(f).display().to_string();
        let conf = format!(
            "ClusterName=splashtest\nSlurmctldHost={host}(127.0.0.1)\nSlurmctldPort=16817\n\
             SlurmdPort=16818\nAuthType=auth/munge\nAuthInfo=socket={}\nCredType=cred/munge\n\
             SlurmUser=root\nSlurmdUser=root\nStateSaveLocation={}\nSlurmdSpoolDir={}\n\
             SlurmctldPidFile={}\nSlurmdPidFile={}\nSlurmctldLogFile={}\nSlurmdLogFile={}\n\
             ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n\
             JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n\
             SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nReturnToService=2\n\
             MpiDefault=none\nSwitchType=switch/none\n\
             NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory=2048 State=UNKNOWN\n\
             PartitionName=main Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
            m("munge.socket").display(),
            p("state"),
            p("spool"),
            p("run/slurmctld.pid"),
            p("run/slurmd.pid"),
            p("log/slurmctld.log"),
            p("log/slurmd.log"),
        );
        let conf_path = s.join("slurm.conf");
        std::fs::write(&conf_path, conf).unwrap();
        let cluster = Cluster {
            dir,
            conf: conf_path,
        };
        run(cluster.cmd("slurmctld").arg("-f").arg(&cluster.conf));
        run(cluster.cmd("slurmd").arg("-f").arg(&cluster.conf));
        let t0 = Instant::now();
        while !cluster.out("sinfo", &["-h", "-o", "%T"]).contains("idle") {
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "the node never came up: {}",
                std::fs::read_to_string(cluster.dir.path().join("log/slurmctld.log"))
                    .unwrap_or_default()
            );
            std::thread::sleep(Duration::from_millis(200));
        }
        eprintln!("slurm: cluster up in {:.1} s", t0.elapsed().as_secs_f64());
        cluster
    }

    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    fn out(&self, program: &str, args: &[&str]) -> String {
        let o = self.cmd(program).args(args).output().unwrap();
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    /// Wait for every job to leave the queue, or fail naming what is left.
    fn drain(&self) {
        let t0 = Instant::now();
        loop {
            let q = self.out("squeue", &["-h", "-o", "%i %T %r"]);
            if q.trim().is_empty() {
                return;
            }
            assert!(
                q.contains("Dependency") || !q.contains("DependencyNeverSatisfied"),
                "{q}"
            );
            assert!(t0.elapsed() < WAIT, "jobs still queued after {WAIT:?}: {q}");
            std::thread::sleep(Duration::from_millis(250));
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for pid in ["run/slurmd.pid", "run/slurmctld.pid", "munge/munged.pid"] {
            if let Ok(p) = std::fs::read_to_string(self.dir.path().join(pid)) {
                let _ = Command::new("kill").arg(p.trim()).status();
            }
        }
        // The daemons hold files in the folder until they are gone.
        std::thread::sleep(Duration::from_millis(500));
    }
}

fn run(c: &mut Command) {
    let o = c
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{c:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

const FLAGS: &[&str] = &["--frames", "40", "--width", "64", "--height", "48"];

#[test]
fn a_render_split_over_a_live_slurm_array_is_byte_identical_to_one_run() {
    if !require("slurm") {
        return;
    }
    // Whether the MP4 of all frames is made and checked too.
    let video = require("ffmpeg");
    let t0 = Instant::now();
    let work = tempfile::tempdir().unwrap();
    let w = work.path();
    let reference = splash()
        .current_dir(w)
        .args(["render", "sph-emitter", "-q", "--out", "one"])
        .args(FLAGS)
        .output()
        .unwrap();
    assert!(reference.status.success(), "{reference:?}");
    let cluster = Cluster::start();
    let bin = assert_cmd::cargo::cargo_bin("splash");
    let submit = cluster
        .cmd(
            &common::root()
                .join("contrib/slurm/submit")
                .display()
                .to_string(),
        )
        .current_dir(w)
        .env("SPLASH", &bin)
        .env("SBATCH_OPTS", "--cpus-per-task=1")
        .env("SPLASH_VIDEO", if video { "split/video.mp4" } else { "" })
        .arg("sph-emitter")
        .arg(w.join("split"))
        .arg("4")
        .args(FLAGS)
        .output()
        .unwrap();
    assert!(submit.status.success(), "{submit:?}");
    let ids: Vec<String> = String::from_utf8_lossy(&submit.stdout)
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(ids.len(), 3, "{ids:?}");
    // Requeue part 2 while it runs (a node lost mid-task), or, should it be done before the
    // poll sees it running, once it has finished: either way it runs again and rewrites only
    // its own frames. The assemble job is held meanwhile, so it waits for the rerun.
    run(cluster.cmd("scontrol").args(["hold", &ids[2]]));
    let part2 = format!("{}_2", ids[1]);
    let frames_dir = w.join("split/frames");
    let t1 = Instant::now();
    let mut mid_run = false;
    loop {
        let state = cluster.out("squeue", &["-h", "-j", &part2, "-o", "%T"]);
        if state.trim() == "RUNNING" {
            mid_run = true;
            break;
        }
        // Gone from the queue: finished (the simulate phase ran before it, so not yet begun
        // is told apart by the queue listing it as pending).
        if state.trim().is_empty() && frames(&frames_dir).len() >= 10 {
            break;
        }
        assert!(t1.elapsed() < WAIT, "part 2 never ran: {state}");
        std::thread::sleep(Duration::from_millis(10));
    }
    run(cluster.cmd("scontrol").args(["requeue", &part2]));
    // A requeued job waits two minutes before it may start again: once it is pending for that
    // reason (it passes through completing first), its start is moved to now.
    let t2 = Instant::now();
    loop {
        let q = cluster.out("squeue", &["-h", "-j", &part2, "-o", "%T %r"]);
        if q.trim().is_empty() {
            break;
        }
        if q.contains("BeginTime") {
            run(cluster.cmd("scontrol").args([
                "update",
                &format!("jobid={part2}"),
                "StartTime=now",
            ]));
        }
        assert!(
            t2.elapsed() < WAIT,
            "the requeued part 2 never finished: {q}"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    eprintln!("slurm: part 2 rerun in {:.1} s", t2.elapsed().as_secs_f64());
    run(cluster.cmd("scontrol").args(["release", &ids[2]]));
    // A sweep of three values as an array of its own, one variant per task.
    let sweep = cluster
        .cmd("sbatch")
        .current_dir(w)
        .args(["--parsable", "--cpus-per-task=1", "--array=0-2", "--wrap"])
        .arg(format!(
            "{} render sph-emitter -q --out {} {} --sweep sph.emitter.speed=1,1.5,2 --variant auto",
            bin.display(),
            w.join("sweep").display(),
            FLAGS.join(" ")
        ))
        .output()
        .unwrap();
    assert!(sweep.status.success(), "{sweep:?}");
    let t3 = Instant::now();
    cluster.drain();
    eprintln!(
        "slurm: assemble and the sweep done in {:.1} s",
        t3.elapsed().as_secs_f64()
    );
    let log = |name: &str| {
        std::fs::read_dir(w.join("split/logs"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.to_string_lossy().contains(name))
            .map(|p| std::fs::read_to_string(p).unwrap())
            .collect::<String>()
    };
    let assembled = log("assemble");
    assert!(
        assembled.contains("all 40 frames"),
        "assemble: {assembled}; render logs: {}",
        log("render")
    );
    let (one, split) = (frames(&w.join("one")), frames(&frames_dir));
    assert_eq!(one.len(), split.len());
    for (a, b) in one.iter().zip(&split) {
        assert!(
            std::fs::read(a).unwrap() == std::fs::read(b).unwrap(),
            "{} differs from one run's",
            b.display()
        );
    }
    if video {
        let probe = Command::new("ffprobe")
            .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
            .args(["-show_entries", "stream=nb_read_frames", "-of", "csv=p=0"])
            .arg(w.join("split/video.mp4"))
            .output()
            .unwrap();
        assert_eq!(String::from_utf8_lossy(&probe.stdout).trim(), "40");
    }
    for v in ["1", "1.5", "2"] {
        let f = w.join(format!("sweep/sph.emitter.speed={v}"));
        assert_eq!(frames(&f).len(), 40, "{}", f.display());
        let m = splash::job::manifest::read(&f).unwrap();
        assert_eq!(m.sets, [format!("sph.emitter.speed={v}")]);
    }
    let reruns = std::fs::read_to_string(w.join(format!("split/logs/render-{}_2.out", ids[1])))
        .unwrap_or_default();
    eprintln!(
        "slurm: whole test {:.1} s; part 2 requeued {}",
        t0.elapsed().as_secs_f64(),
        if mid_run {
            "while running"
        } else {
            "after it had finished"
        }
    );
    // Slurm writes a requeued task's output anew: the file is the rerun's, and it succeeded.
    assert!(!reruns.contains("error"), "{reruns}");
}
