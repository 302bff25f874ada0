//! Rain on the water: drops launched over the pool as particles, and the splashes of those
//! that reach the surface.

use glam::DVec3;

use super::HeightField;
use crate::scene;
use crate::sim::particles::{Particle, ParticleSystem};
use crate::sim::rng::SimRng;

pub(super) struct Splash {
    pub(super) row: f64,
    pub(super) col: f64,
    pub(super) strength: f64,
}

pub(super) struct Rain {
    pub(super) system: ParticleSystem,
    pub(super) rng: SimRng,
    rate: f64,
    /// Most drops in the air at once and the farthest they get (`scene::Rain::launch`): what a
    /// restored state is checked against.
    pub(super) most_alive: f64,
    pub(super) reach: f64,
    /// Drops owed from fractional rates of earlier steps.
    pub(super) carry: f64,
    area: [f64; 4],
    height: f64,
    velocity: DVec3,
    variance: f64,
    size: f32,
    pub(super) colour: [f32; 4],
    /// Peak brush impulse per (m/s of impact speed).
    impulse_per_speed: f64,
    pub(super) radius: f64,
}

impl Rain {
    pub(super) fn new(r: &scene::Rain, surface: &scene::Surface, field: &HeightField) -> Rain {
        let volume = std::f64::consts::PI / 6.0 * (r.size as f64).powi(3);
        Rain {
            // The floor and area the validation bounded the drops' flight with.
            system: ParticleSystem::new(DVec3::new(0.0, -r.gravity, 0.0), r.floor()),
            rng: SimRng::new(r.seed),
            rate: r.rate,
            most_alive: r.most_alive(surface).unwrap_or(0.0),
            reach: r.launch(surface).flight().map_or(0.0, |f| f.reach),
            carry: 0.0,
            area: r.area_over(surface),
            height: r.height,
            velocity: DVec3::from(r.velocity),
            variance: r.speed_variance,
            size: r.size,
            colour: r.colour,
            impulse_per_speed: r.impact * volume / (field.h * field.h * r.radius),
            radius: r.radius,
        }
    }

    pub(super) fn step(&mut self, dt: f64, field: &HeightField) -> Vec<Splash> {
        self.carry += self.rate * dt;
        let n = self.carry.floor();
        self.carry -= n;
        for _ in 0..n as u64 {
            let x = self.area[0] + (self.area[2] - self.area[0]) * self.rng.unit();
            let z = self.area[1] + (self.area[3] - self.area[1]) * self.rng.unit();
            let v = self.velocity
                + self.variance
                    * DVec3::new(self.rng.signed(), self.rng.signed(), self.rng.signed());
            self.system
                .spawn(Particle::new(DVec3::new(x, self.height, z), v, self.size));
        }
        self.system.step(dt);
        let mut splashes = Vec::new();
        let k = self.impulse_per_speed;
        self.system.retain(|p| {
            let Some((row, col)) = field.cell_at(p.pos.x, p.pos.z) else {
                return true;
            };
            if p.pos.y > field.height(row, col) as f64 {
                return true;
            }
            let (r, c) = field.to_cells(p.pos.x, p.pos.z);
            splashes.push(Splash {
                row: r,
                col: c,
                strength: k * p.vel.y.abs(),
            });
            false
        });
        splashes
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{BASE, scene, waves};
    use crate::sim::Simulation;

    #[test]
    fn rain_drops_die_at_the_water_and_splash() {
        let text =
            format!("{BASE}[rain]\nrate = 500.0\nheight = 0.2\nvelocity = [0.0, -1.0, 0.0]\n");
        let mut w = waves(&scene(&text)).unwrap();
        for _ in 0..60 {
            w.step().unwrap();
            let f = w.field();
            for p in w.rain_particles().unwrap().particles() {
                if let Some((r, c)) = f.cell_at(p.pos.x, p.pos.z) {
                    assert!(
                        p.pos.y > f.height(r, c) as f64,
                        "a drop below the water lives on"
                    );
                }
            }
        }
        let c = w.counters();
        assert_eq!(c.born, c.died + c.particles);
        assert!(c.drops_hit > 100 && c.drops_hit <= c.died, "{c:?}");
    }
}
