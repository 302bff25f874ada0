//! How long and how far a thrown particle flies before a floor kills it: the fountain's and the
//! rain's particles live that long, so their number alive at once is their birth rate times it,
//! and what the renderer draws lies within that reach. Validation bounds both before a run, and
//! a restored state is checked against the same figures.

/// Most particles the fountain or the rain may have alive at once: 2,000,000 particles are
/// 160 MB to move and 64 MB of sprites to draw each frame.
pub const MAX_LIVE_PARTICLES: f64 = 2_000_000.0;

/// Farthest a fountain or rain particle may get from the origin, m: far beyond any scene, and
/// where f32 (what the renderer draws with) still resolves a centimetre.
pub const MAX_REACH: f64 = 100_000.0;

/// Where particles start and how they are thrown.
#[derive(Debug, Clone, Copy)]
pub struct Launch {
    /// Birth height, m.
    pub y0: f64,
    /// Largest horizontal distance of a birth place from the y axis, m.
    pub spread: f64,
    /// Lowest and highest upward velocity at birth, m/s.
    pub vy: [f64; 2],
    /// Largest horizontal speed at birth, m/s.
    pub vh: f64,
    /// Acceleration along −y, m/s².
    pub gravity: f64,
    /// Particles die in the first step that ends below this height, m.
    pub floor: f64,
    /// The step, s.
    pub dt: f64,
}

/// The longest a particle lives and the farthest it gets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flight {
    /// s.
    pub lifetime: f64,
    /// The largest |x|, |y| or |z| any particle reaches, m.
    pub reach: f64,
}

impl Launch {
    /// The flight of the particle thrown highest (the longest: the time to fall back below the
    /// floor grows with the upward speed); `None` when some particle never falls below the
    /// floor (gravity ≤ 0 with particles above it: they would accumulate without end).
    pub fn flight(&self) -> Option<Flight> {
        let lifetime = self.last_above_floor(self.vy[1])? + self.dt;
        let (t, g) = (lifetime, self.gravity);
        let apex = match self.vy[1] > 0.0 && g > 0.0 {
            true => self.y0 + self.vy[1] * self.vy[1] / (2.0 * g),
            false => self.y0 + self.vy[1].max(0.0) * t,
        };
        // A particle dies in the first step that ends below the floor: it is never lower than
        // the floor (or its birth height) less one step at the fastest it can fall.
        let (pull, drop) = (g.max(0.0), (self.y0 - self.floor).max(0.0));
        let fastest = self.vy[0].abs().max(self.vy[1].abs());
        let falling = (fastest * fastest + 2.0 * pull * drop).sqrt();
        let step = falling * self.dt + 0.5 * pull * self.dt * self.dt;
        let lowest = self.y0.min(self.floor) - step;
        let across = self.spread + self.vh * t;
        let reach = apex.abs().max(lowest.abs()).max(across);
        Some(Flight { lifetime, reach })
    }

    /// The last time a particle thrown up at `vy` is at or above the floor (the larger root of
    /// y0 + vy·t − g·t²/2 = floor), 0 if it never is after birth.
    fn last_above_floor(&self, vy: f64) -> Option<f64> {
        let (g, drop) = (self.gravity, self.y0 - self.floor);
        if g > 0.0 {
            let disc = vy * vy + 2.0 * g * drop;
            return Some(if disc < 0.0 {
                0.0
            } else {
                ((vy + disc.sqrt()) / g).max(0.0)
            });
        }
        match (g == 0.0, vy) {
            (true, vy) if vy < 0.0 => Some((drop / -vy).max(0.0)),
            (true, _) if drop < 0.0 => Some(0.0),
            // No pull down (or a push up): whatever is above the floor stays above it.
            _ => None,
        }
    }

    /// Most particles alive at once when `per_step` are born every `every` steps: each batch
    /// lives `lifetime`, so that many batches overlap, and one more at its birth step.
    pub fn most_alive(&self, per_step: f64, every: f64) -> Option<f64> {
        let flight = self.flight()?;
        Some(per_step * ((flight.lifetime / (every * self.dt)).ceil() + 1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn launch(vy: f64, gravity: f64, floor: f64) -> Launch {
        Launch {
            y0: 0.0,
            spread: 0.0,
            vy: [vy, vy],
            vh: 1.0,
            gravity,
            floor,
            dt: 0.01,
        }
    }

    #[test]
    fn a_throw_lives_until_it_falls_back_below_the_floor() {
        // Up at 4.905 m/s under 9.81: back at the launch height after 1 s, plus the step.
        let f = launch(4.905, 9.81, 0.0).flight().unwrap();
        assert!((f.lifetime - 1.01).abs() < 1e-12, "{f:?}");
        assert!(
            (f.reach - 4.905f64.powi(2) / 19.62).abs() < 1e-12,
            "the apex: {f:?}"
        );
        // A floor 3.679 m below: it falls for 1.5 s.
        let f = launch(4.905, 9.81, -3.67875).flight().unwrap();
        assert!((f.lifetime - 1.51).abs() < 1e-9, "{f:?}");
        // A floor above the apex kills it in its first step.
        assert_eq!(launch(1.0, 9.81, 5.0).flight().unwrap().lifetime, 0.01);
    }

    #[test]
    fn without_a_pull_down_a_throw_never_comes_back() {
        assert_eq!(launch(1.0, -9.81, 0.0).flight(), None);
        assert_eq!(launch(1.0, 0.0, 0.0).flight(), None);
        assert_eq!(launch(-1.0, -9.81, 0.0).flight(), None);
        // Falling at a constant speed it does.
        let f = launch(-2.0, 0.0, -1.0).flight().unwrap();
        assert!((f.lifetime - 0.51).abs() < 1e-12, "{f:?}");
    }

    #[test]
    fn batches_alive_at_once_overlap_for_a_lifetime() {
        // Lifetime 1.01 s, a batch every 4 steps of 0.01 s: 26 batches overlap, and one more.
        let n = launch(4.905, 9.81, 0.0).most_alive(80.0, 4.0).unwrap();
        assert_eq!(n, 80.0 * 27.0);
    }
}
