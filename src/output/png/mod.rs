//! PNG frame files: the sequence `DIR/frame_00000.png, …` a render writes, encoded on a pool
//! of worker threads, at one of three compression levels.
//!
//! # Compression levels
//!
//! `output.png_compression` in a scene file, or `--png-compression` on the command line, says
//! how hard the encoder works ([`Compression`]); `--apng` and `--contact-sheet` follow it too.
//! Every level writes the same pixels: a frame whose every alpha is 255 (what splash renders)
//! is stored as RGB, a frame with any alpha below 255 as RGBA, and either decodes to the
//! frame's RGBA exactly. Only the time spent and the files' size differ.
//!
//! - **`fast`** (the default): each row Up-filtered (each byte minus the one above it) and
//!   packed to RGB in one pass, then coded by [`super::deflate`]: literals and runs of zeros
//!   under one Huffman code made for the frame from a sample of its own rows. A frame the code
//!   would not shrink (noise) is stored as it is instead.
//! - **`default`**: zlib level 6 with adaptive filters, through the png crate.
//! - **`best`**: zlib level 9 with adaptive filters, through the png crate.
//!
//! Pick `fast` to render: the encoders share the cores with the simulation and the drawing,
//! and at `fast` they keep up with them. Pick `default` for frames that are kept or sent on,
//! where smaller files are worth many times the encoding time (the render then waits for the
//! encoders). Pick `best` only where every byte counts: it takes a few times `default`'s time
//! again for files a few per cent smaller.
//!
//! # Parts
//!
//! - `files`: the frame files' names, checks and reading back;
//! - `encode`: one frame to one file, the zlib levels;
//! - `fast`: the `fast` level's coder;
//! - `rows`: RGBA rows as filtered, packed scanlines;
//! - `pool`: the sink, [`PngSequence`], and its encoder threads;
//! - `sync`: the thread that makes placed files durable.

mod encode;
mod fast;
mod files;
mod pool;
mod rows;
mod sync;

pub use encode::{EncodeError, encode, write_png};
pub use files::{
    Header, decode_rgba, frame_name, is_complete, open_image, open_regular, prepare_folder,
    read_frame, read_header, stale_frames,
};
pub use pool::{PngSequence, thread_cpu_time};

/// How hard the frame encoder works: `output.png_compression` (the levels are described in
/// this module's docs). Every level writes the same pixels (an opaque frame as RGB, 25 % fewer
/// bytes to compress; one with any alpha below 255 as RGBA); only time and size differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    /// Up-filtered rows packed to RGB in one pass, then literals and runs of zeros under a
    /// Huffman code made for the frame (`fast.rs` and [`super::deflate`]).
    #[default]
    Fast,
    /// zlib level 6 with adaptive filters (the png crate's `Balanced`, its own default).
    Default,
    /// zlib level 9 with adaptive filters (the png crate's `High`).
    Best,
}
