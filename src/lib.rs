//! splash: particle-based fluid simulations rendered off-screen into PNG sequences.
//!
//! Data flows one way: scene file → [`scene::Scene`] → [`sim`] → [`draw::DrawData`] →
//! [`render`] (headless GL) → [`output`] frame sinks.

pub mod bench;
pub mod camera;
pub mod checkpoint;
pub mod compare;
pub mod draw;
pub mod font;
pub mod output;
pub mod render;
pub mod run;
pub mod scene;
pub mod sim;
