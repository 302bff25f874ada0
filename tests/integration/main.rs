//! The end-to-end tests, as one crate with a module per feature (one binary to link, not one a
//! file): each module holds a feature's tests, the hostile and careless input that attacks it
//! included. Run one feature with `cargo test --release --test integration MODULE`.
//!
//! A test that needs an outside tool (ffmpeg, a Slurm cluster, mount namespaces) asks
//! `common::require`, which skips it with a line where the tool is missing, and fails it where
//! `SPLASH_REQUIRE` names the tool (`.ci/run` names the ones it installs).

mod common;

mod assemble;
mod checkpoints;
mod cli;
mod compare;
mod docs;
mod fuzz_scene;
mod goldens;
mod kubernetes;
mod liquid;
mod long_runs;
mod outputs;
mod parts;
mod render;
mod resume;
mod scene_errors;
mod sequences;
mod slurm;
mod sprites;
mod stability;
mod stop;
mod sweep;
mod video;
mod work;
