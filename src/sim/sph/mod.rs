//! 2D SPH scenes (thesis ch. 6): the falling square, the dam break and the emitter.

pub mod grid;
pub mod kernels;
pub mod solver;

use std::io::Write;

use glam::DVec2;

use super::{Counters, SimError, Simulation};
use crate::draw::{DrawData, PointSprite};
use crate::scene::{self, ColourBy};
use solver::Solver;

pub struct SphSim {
    pub solver: Solver,
    cfg: scene::Sph,
    steps: u64,
    emitted: u64,
    /// Emissions owed from fractional rates.
    carry: f64,
    colour_range: [f64; 2],
    point_size: f32,
    last_substeps: u32,
}

impl SphSim {
    pub fn new(cfg: &scene::Sph) -> SphSim {
        let solver = Solver::new(cfg);
        let h = cfg.fluid_height();
        let colour_range = cfg.colour_range.unwrap_or(match cfg.colour_by {
            ColourBy::Speed => [0.0, cfg.expected_max_speed()],
            ColourBy::Density => [0.98 * cfg.rest_density, 1.02 * cfg.rest_density],
            ColourBy::Pressure => [0.0, cfg.rest_density * cfg.gravity.abs() * h],
        });
        SphSim {
            point_size: cfg.point_size.unwrap_or(1.5 * cfg.spacing as f32),
            solver,
            cfg: cfg.clone(),
            steps: 0,
            emitted: 0,
            carry: 0.0,
            colour_range,
            last_substeps: 0,
        }
    }

    fn emit(&mut self, t0: f64, t1: f64) {
        let Some(e) = &self.cfg.emitter else {
            return;
        };
        if t1 <= e.start {
            return;
        }
        self.carry += e.rate * (t1 - t0.max(e.start));
        let (s, c) = e.direction_deg.to_radians().sin_cos();
        let dir = DVec2::new(c, s);
        while self.carry >= 1.0 && (self.solver.len() as u64) < e.max_particles as u64 {
            self.carry -= 1.0;
            // Born where it would be by now had it left the nozzle on time, so a stream of
            // particles keeps its spacing whatever the step.
            let late = self.carry / e.rate;
            let p = DVec2::from(e.position) + dir * (e.speed * late);
            self.solver.add_particle(p, dir * e.speed);
            self.emitted += 1;
        }
        if self.solver.len() as u64 >= e.max_particles as u64 {
            self.carry = 0.0;
        }
    }

    /// Per particle `x,y,vx,vy,density,pressure` in SI units, with a header line.
    pub fn write_csv(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let s = &self.solver;
        writeln!(w, "x,y,vx,vy,density,pressure")?;
        for i in 0..s.len() {
            let (x, v) = (s.pos[i], s.vel[i]);
            writeln!(
                w,
                "{},{},{},{},{},{}",
                x.x, x.y, v.x, v.y, s.density[i], s.pressure[i]
            )?;
        }
        Ok(())
    }
}

impl Simulation for SphSim {
    fn step(&mut self) -> Result<(), SimError> {
        let t0 = self.solver.time;
        let t1 = (self.steps + 1) as f64 * self.cfg.dt;
        self.emit(t0, t1);
        self.last_substeps = self.solver.advance_to(t1, self.cfg.max_substeps)?;
        self.steps += 1;
        Ok(())
    }

    fn end_frame(&mut self) -> Result<(), SimError> {
        self.solver.check()
    }

    fn time(&self) -> f64 {
        self.solver.time
    }

    fn draw(&self, out: &mut DrawData) {
        let s = &self.solver;
        let [lo, hi] = self.colour_range;
        out.points.extend((0..s.len()).map(|i| {
            let value = match self.cfg.colour_by {
                ColourBy::Speed => s.vel[i].length(),
                ColourBy::Density => s.density[i],
                ColourBy::Pressure => s.pressure[i],
            };
            let c = colour_map(((value - lo) / (hi - lo)) as f32);
            PointSprite {
                pos: [s.pos[i].x as f32, s.pos[i].y as f32, 0.0],
                size: self.point_size,
                colour: [c[0], c[1], c[2], 1.0],
            }
        }));
    }

    fn counters(&self) -> Counters {
        Counters {
            steps: self.steps,
            particles: self.solver.len() as u64,
            particle_steps: self.solver.substeps_particles,
            born: self.emitted,
            substeps: self.solver.substeps,
            neighbour_searches: self.solver.grid_builds,
            ..Default::default()
        }
    }

    fn metrics(&self) -> Vec<(&'static str, f64)> {
        let (mean, max) = self.solver.density_error();
        vec![
            ("substeps", self.last_substeps as f64),
            ("dt", self.solver.last_dt),
            ("max_speed", self.solver.max_speed()),
            ("kinetic_energy", self.solver.kinetic_energy()),
            ("density_error_mean", mean),
            ("density_error_max", max),
        ]
    }

    fn export_csv(&self, w: &mut dyn Write) -> Option<std::io::Result<()>> {
        Some(self.write_csv(w))
    }
}

/// A perceptually ordered blue → cyan → yellow → white map on [0, 1] (clamped), close to the
/// "ice-fire" maps used for fluid speeds; dark ends stay visible on a dark background.
pub fn colour_map(t: f32) -> [f32; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.10, 0.25, 0.75],
        [0.15, 0.55, 0.95],
        [0.35, 0.85, 0.90],
        [0.95, 0.90, 0.35],
        [1.00, 1.00, 0.95],
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) } * (STOPS.len() - 1) as f32;
    let k = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - k as f32;
    std::array::from_fn(|c| STOPS[k][c] + f * (STOPS[k + 1][c] - STOPS[k][c]))
}
