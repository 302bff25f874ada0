//! `--sweep key=v1,v2`: one render per value, each into its own folder that says what made it,
//! `--variant` for one task of an array, and every variant checked before any folder is made.

use crate::common::{assert_same_frames, assert_unchanged, frames, one_line_error, splash};
// The same emitter scene and size as the parts' cases, rendered the same way.
use crate::parts::{BASE, render};

#[test]
fn a_sweep_renders_each_variant_into_a_folder_that_says_what_made_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = ["--sweep", "sph.emitter.speed=1,1.5,2"];
    assert!(render(d, "sweep", &sweep).status.success());
    for v in ["1", "1.5", "2"] {
        let folder = d.join(format!("sweep/sph.emitter.speed={v}"));
        let m = splash::job::manifest::read(&folder).unwrap();
        assert_eq!(m.sets, [format!("sph.emitter.speed={v}")]);
        assert_eq!(frames(&folder).len(), 18);
    }
    // A variant is the render its --set makes.
    let one = "sph.emitter.speed=2";
    assert!(render(d, "one", &["--set", one]).status.success());
    assert_same_frames(&d.join("one"), &d.join("sweep/sph.emitter.speed=2"));
    // One task of an array renders one variant, its index from Slurm.
    let o = splash()
        .current_dir(d)
        .env("SLURM_ARRAY_TASK_ID", "1")
        .arg("render")
        .args(BASE)
        .args(["-q", "--out", "task"])
        .args(sweep)
        .args(["--variant", "auto"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    let made: Vec<_> = std::fs::read_dir(d.join("task"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(made, ["sph.emitter.speed=1.5"]);
    for (extra, says) in [
        (&["--sweep", "sph.nope=1,2"][..], "`nope`"),
        (&["--sweep", "sph.spacing"][..], "no `=`"),
        (
            &["--sweep", "sph.emitter.speed=1,2", "--variant", "2"][..],
            "2 variants",
        ),
        (&["--variant", "0"][..], "give the --sweep too"),
        (
            &["--sweep", "sph.emitter.speed=1,2", "--part", "0/2"][..],
            "whole variants",
        ),
    ] {
        let o = render(d, "bad", extra);
        assert!(one_line_error(&o).contains(says), "{extra:?}");
    }
}

#[test]
fn a_sweep_whose_last_value_is_refused_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A new --out: not made at all.
    let o = render(d, "new", &["--sweep", "output.samples=1,2,99"]);
    assert_eq!(o.status.code(), Some(1));
    let e = one_line_error(&o);
    assert!(e.contains("output.samples") && e.contains("99"), "{e}");
    assert!(!d.join("new").exists(), "the sweep made its folder");
    // An existing --out: left as it was, no variant's folder in it.
    std::fs::create_dir(d.join("old")).unwrap();
    std::fs::write(d.join("old/notes.txt"), b"mine").unwrap();
    let o = render(d, "old", &["--sweep", "output.samples=1,2,99"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(one_line_error(&o).contains("output.samples"));
    assert_unchanged(&d.join("old/notes.txt"), b"mine");
    let left: Vec<_> = std::fs::read_dir(d.join("old")).unwrap().collect();
    assert_eq!(left.len(), 1, "only notes.txt: {left:?}");
    // A variant whose folder another render holds: the folders made before it are removed.
    std::fs::create_dir_all(d.join("held/output.samples=2")).unwrap();
    let lock = d.join("held/output.samples=2/.splash.lock");
    std::fs::create_dir(&lock).unwrap();
    let o = render(d, "held", &["--sweep", "output.samples=1,2"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(one_line_error(&o).contains("held/output.samples=2"));
    assert!(!d.join("held/output.samples=1").exists());
}

/// A value the scene takes but the driver refuses (64 samples: llvmpipe's maximum is 4, a
/// GPU's 8 to 32) is found before any variant renders, from one context's limits, naming the
/// variant; and a single render the driver refuses leaves no empty folder either.
#[test]
fn a_value_only_the_driver_refuses_is_found_before_any_variant_renders() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = render(d, "sw", &["--sweep", "output.samples=1,64"]);
    assert_eq!(o.status.code(), Some(1));
    let e = one_line_error(&o);
    assert!(
        e.contains("sw/output.samples=64") && e.contains("above this driver's maximum"),
        "{e}"
    );
    assert!(
        !d.join("sw").exists(),
        "a folder was made or a variant rendered"
    );
    let o = render(d, "one/deeper", &["--samples", "64"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(one_line_error(&o).contains("above this driver's maximum"));
    assert!(
        !d.join("one").exists(),
        "the refused render left its folder"
    );
}

/// A sweep over a key a flag sets (`output.width` with `--width`) would render the same frames
/// under every variant's name: refused, naming both, before any folder is made.
#[test]
fn a_sweep_over_a_key_a_flag_sets_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let o = render(dir.path(), "sw", &["--sweep", "output.width=32,64"]);
    assert_eq!(o.status.code(), Some(1));
    let e = one_line_error(&o);
    assert!(
        e.contains("--sweep output.width") && e.contains("--width"),
        "{e}"
    );
    assert!(!dir.path().join("sw").exists());
}

/// `--variant auto` outside a job array says to give `--variant I`, not `--part`.
#[test]
fn variant_auto_outside_an_array_names_variant() {
    let dir = tempfile::tempdir().unwrap();
    let o = splash()
        .current_dir(dir.path())
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .arg("render")
        .args(BASE)
        .args(["-q", "--out", "out", "--sweep", "sph.emitter.speed=1,2"])
        .args(["--variant", "auto"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = one_line_error(&o);
    assert!(
        e.contains("--variant auto needs")
            && e.contains("give --variant I")
            && !e.contains("--part"),
        "{e}"
    );
    assert!(!dir.path().join("out").exists());
}
