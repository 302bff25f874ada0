//! The physics an SPH table implies: the fluid's height and top speed, the speed of sound,
//! the largest viscosity and the substep limits, which both the validation and the solver use.

use super::{SolverKind, Sph};

impl Sph {
    /// Height of the highest fluid above the floor (blocks' tops, or the emitter), m.
    pub fn fluid_height(&self) -> f64 {
        let floor = self.domain.min()[1];
        let blocks = self
            .blocks
            .iter()
            .map(|b| b.max()[1] - floor)
            .fold(0.0, f64::max);
        let emitter = self
            .emitter
            .as_ref()
            .map_or(0.0, |e| e.position.get(1).map_or(0.0, |y| y - floor));
        blocks.max(emitter).max(self.spacing)
    }

    /// The largest speed expected: free fall from the highest fluid, or the emitter's speed.
    pub fn expected_max_speed(&self) -> f64 {
        let fall = (2.0 * self.gravity.abs() * self.fluid_height()).sqrt();
        let emit = self.emitter.as_ref().map_or(0.0, |e| e.speed + fall);
        fall.max(emit)
    }

    /// The speed of sound in use, m/s.
    pub fn sound_speed(&self) -> f64 {
        if self.sound_speed > 0.0 {
            self.sound_speed
        } else {
            (10.0 * self.expected_max_speed()).max(1e-3)
        }
    }

    /// The largest kinematic viscosity any pair sees: ν + ν_art, or the wall friction, m²/s.
    pub fn max_viscosity(&self) -> f64 {
        let h = self.support * self.spacing;
        let scale = h * self.sound_speed() / 8.0;
        (self.viscosity + self.artificial_viscosity * scale).max(self.wall_friction * scale)
    }

    /// The fewest substeps any step of `dt` takes, and the longest substep they can have: the
    /// fixed one, or the limits that hold at any speed of the fluid (WCSPH's CFL with the fluid
    /// at rest, `cfl·h/c0`; DFSPH's with its speed floored at the expected top speed, as the
    /// solver floors it; the viscous limit). The force limit is left out: it follows the
    /// accelerations the run meets (and a gravity ramp starts at none). So a run refused on this
    /// would have failed at its first frame, after all the work of it.
    pub fn fewest_substeps(&self) -> (f64, f64) {
        let longest = match self.fixed_dt {
            Some(fixed) => fixed,
            None => {
                let fluid_speed = match self.solver {
                    SolverKind::Wcsph => 0.0,
                    SolverKind::Dfsph => self.expected_max_speed(),
                };
                self.cfl_dt(fluid_speed).min(self.viscous_dt())
            }
        };
        // Rounding of an exact multiple is not a substep more.
        ((self.dt / longest * (1.0 - 1e-9)).ceil(), longest)
    }

    /// The substep limit at the expected maximum speed: CFL, viscous and force terms, s.
    pub fn dt_limit(&self) -> f64 {
        let h = self.support * self.spacing;
        let force = if self.gravity != 0.0 {
            0.25 * (h / self.gravity.abs()).sqrt()
        } else {
            f64::INFINITY
        };
        self.cfl_dt(self.expected_max_speed())
            .min(self.viscous_dt())
            .min(force)
    }

    /// The CFL limit with the fluid at speed `v`: WCSPH `cfl·h/(c0 + v)`, DFSPH `cfl·spacing/v`.
    fn cfl_dt(&self, v: f64) -> f64 {
        match self.solver {
            SolverKind::Wcsph => self.cfl * self.support * self.spacing / (self.sound_speed() + v),
            SolverKind::Dfsph => self.cfl * self.spacing / v.max(1e-9),
        }
    }

    /// The viscous limit `0.125·h²/ν` for the largest viscosity any pair sees (none: no limit).
    fn viscous_dt(&self) -> f64 {
        let h = self.support * self.spacing;
        let nu = self.max_viscosity();
        if nu > 0.0 {
            0.125 * h * h / nu
        } else {
            f64::INFINITY
        }
    }
}
