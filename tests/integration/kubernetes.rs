//! `contrib/kubernetes/render.yaml` (issue 14): its three Jobs parsed as Kubernetes reads them,
//! their shape checked (an Indexed Job whose completions match `--part auto/N`), and their
//! command lines run here in order, the render's once per index with `JOB_COMPLETION_INDEX`
//! set, with `/data` moved into a temporary folder and the frames made small. The frames must
//! be byte-identical to one `splash render` of the same scene.

use std::path::Path;

use yaml_rust2::{Yaml, YamlLoader};

use crate::common::{self, frames, require, splash};

/// The Jobs of the manifest, by name.
fn jobs() -> Vec<(String, Yaml)> {
    let text =
        std::fs::read_to_string(common::root().join("contrib/kubernetes/render.yaml")).unwrap();
    YamlLoader::load_from_str(&text)
        .unwrap()
        .into_iter()
        .map(|doc| {
            assert_eq!(doc["apiVersion"].as_str(), Some("batch/v1"));
            assert_eq!(doc["kind"].as_str(), Some("Job"));
            let name = doc["metadata"]["name"].as_str().unwrap().to_string();
            // README applies the phases one at a time by this label.
            let phase = doc["metadata"]["labels"]["splash-phase"].as_str().unwrap();
            assert_eq!(name, format!("splash-{phase}"));
            (name, doc)
        })
        .collect()
}

/// The container's command line, `/data` moved to `data`, sizes made small.
fn command_line(job: &Yaml, data: &Path) -> Vec<String> {
    let c = &job["spec"]["template"]["spec"]["containers"][0];
    assert_eq!(c["command"][0].as_str(), Some("splash"), "{c:?}");
    let mut args: Vec<String> = c["args"]
        .as_vec()
        .unwrap()
        .iter()
        .map(|a| {
            a.as_str()
                .unwrap()
                .replace("/data", &data.display().to_string())
        })
        .collect();
    for (flag, small) in [("--frames", "12"), ("--width", "64"), ("--height", "48")] {
        if let Some(i) = args.iter().position(|a| a == flag) {
            args[i + 1] = small.into();
        }
    }
    args
}

#[test]
fn the_indexed_job_manifest_renders_the_same_frames_as_one_run() {
    let jobs = jobs();
    let names: Vec<&str> = jobs.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        ["splash-simulate", "splash-render", "splash-assemble"]
    );
    let render = &jobs[1].1;
    let spec = &render["spec"];
    assert_eq!(spec["completionMode"].as_str(), Some("Indexed"));
    let n = spec["completions"].as_i64().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let args = command_line(render, &data);
    assert!(
        args.windows(2)
            .any(|w| w == ["--part", &format!("auto/{n}")]),
        "the render's --part must be auto/{n}, as completions says: {args:?}"
    );
    let simulate = command_line(&jobs[0].1, &data);
    assert!(
        simulate
            .windows(2)
            .any(|w| w == ["--checkpoints-for", &n.to_string()]),
        "{simulate:?}"
    );
    let ok = |args: &[String], index: Option<i64>| {
        let mut c = splash();
        c.args(args);
        if let Some(i) = index {
            c.env("JOB_COMPLETION_INDEX", i.to_string());
        }
        let o = c.output().unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    ok(&simulate, None);
    for i in 0..n {
        ok(&args, Some(i));
    }
    let mut assemble = command_line(&jobs[2].1, &data);
    if !require("ffmpeg") {
        eprintln!("the assemble Job is run without its --video");
        let i = assemble.iter().position(|a| a == "--video").unwrap();
        assemble.drain(i..i + 2);
    }
    ok(&assemble, None);
    // One run of the same scene and flags: the render's, without the part and its start.
    let mut one: Vec<String> = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--part" | "--checkpoints" => {
                it.next();
            }
            "--out" => {
                it.next();
                one.extend(["--out".into(), dir.path().join("one").display().to_string()]);
            }
            _ => one.push(a.clone()),
        }
    }
    ok(&one, None);
    let (a, b) = (
        frames(&dir.path().join("one")),
        frames(&data.join("frames")),
    );
    assert_eq!(a.len(), 12);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert!(
            std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
            "{}",
            y.display()
        );
    }
}
