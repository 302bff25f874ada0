//! `splash compare` on hostile inputs (issue 30): a file that declares more than the largest
//! frame splash renders is refused from its header, before anything is allocated, and a FIFO is
//! refused, not waited on; exit 2 and one `splash: error:` line naming the file.

use std::path::Path;

use crate::common::{bomb, mkfifo, run_limited};

/// `compare a b` run with memory and time capped: exit 2, one line naming `names`.
fn refused(d: &Path, a: &str, b: &str, mem_mib: u64, names: &str) {
    let r = run_limited(d, &["compare", a, b], mem_mib, 10);
    assert!(r.status.is_some(), "hung: {}", r.stderr);
    assert_eq!(r.status.unwrap().code(), Some(2), "{}", r.stderr);
    let lines: Vec<&str> = r.stderr.trim_end().lines().collect();
    assert_eq!(lines.len(), 1, "{}", r.stderr);
    assert!(lines[0].starts_with("splash: error: "), "{}", r.stderr);
    assert!(lines[0].contains(names), "{}", r.stderr);
}

#[test]
fn an_image_declaring_more_than_the_largest_frame_is_refused_from_its_header() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let big = bomb(20000, 300);
    std::fs::write(d.join("big.png"), &big).unwrap();
    image::RgbaImage::new(8, 8)
        .save(d.join("small.png"))
        .unwrap();
    for (a, b) in [("big.png", "small.png"), ("small.png", "big.png")] {
        refused(
            d,
            a,
            b,
            256,
            "big.png: it declares 20000×300 pixels, above the limit of 16384×16384",
        );
    }
    assert_eq!(std::fs::read(d.join("big.png")).unwrap(), big);
}

#[test]
fn a_small_file_declaring_the_largest_frame_is_refused_without_decoding_it_whole() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Within the bound, so decoded: its stream ends long before its rows do.
    std::fs::write(d.join("bomb.png"), bomb(16384, 16384)).unwrap();
    image::RgbaImage::new(8, 8)
        .save(d.join("small.png"))
        .unwrap();
    // Against the bomb itself: the first is decoded (1 GiB of RGBA) and refused when its
    // stream ends, before the second is read.
    refused(d, "bomb.png", "bomb.png", 2048, "bomb.png");
    // Against an image of another size: both headers are judged first, so neither is decoded
    // (256 MiB would not hold the bomb's pixels).
    refused(
        d,
        "bomb.png",
        "small.png",
        256,
        "images differ in size: 16384×16384 vs 8×8",
    );
}

#[cfg(unix)]
#[test]
fn a_fifo_as_an_input_is_refused_not_waited_on() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    mkfifo(&d.join("pipe.png"));
    image::RgbaImage::new(8, 8)
        .save(d.join("small.png"))
        .unwrap();
    refused(d, "pipe.png", "small.png", 1024, "pipe.png: it is a FIFO");
    refused(d, "small.png", "pipe.png", 1024, "pipe.png: it is a FIFO");
}
