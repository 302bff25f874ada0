//! Measurements: what a simulation hands to the diagnostics sinks for each written frame
//! (`--metrics`, `--export-particles`). Plain numbers and slices, as [`crate::draw::DrawData`] is
//! for the renderer, so the sinks in [`crate::output`] never see a simulation.

/// One `--metrics` line: the frame's time and particle count, then the simulation's own keys in
/// the order it gives them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Metrics {
    /// Simulated seconds shown by the frame.
    pub time: f64,
    /// Particles alive.
    pub particles: u64,
    /// Scene-specific values (SPH: substeps, dt, …; surface: energy, volume).
    pub values: Vec<(&'static str, f64)>,
}

/// SPH particle state in SI units, one entry per particle in each slice.
#[derive(Debug, Clone, Copy)]
pub struct ParticleFields<'a> {
    pub pos: &'a [glam::DVec2],
    pub vel: &'a [glam::DVec2],
    pub density: &'a [f64],
    pub pressure: &'a [f64],
}
