//! splash: particle-based fluid simulations rendered off-screen into PNG sequences.
//!
//! Data flows one way: scene file → [`scene::Scene`] → [`sim`] → [`draw::DrawData`] →
//! [`render`] (headless GL) → [`output`] frame sinks, with [`measure`] beside the draw data for
//! the diagnostics sinks. [`job`] plans and runs a render request; the binary only parses flags.

pub mod bench;
pub mod camera;
pub mod checkpoint;
pub mod compare;
pub mod cpu;
pub mod draw;
pub mod font;
pub mod job;
pub mod measure;
pub mod output;
pub mod render;
pub mod scene;
pub mod scenery;
pub mod sim;
