//! An SPH run's checkpoint: what it saves, and the checks a restored state passes before it
//! replaces the running one.

use super::dim::Dim;
use super::{SphSim, solver};
use crate::sim::{StateError, decode, encode};

/// What changes as an SPH scene runs (saved by reference, restored owned: the same bytes).
#[derive(serde::Serialize)]
#[serde(bound = "")]
struct SphStateRef<'a, D: Dim> {
    solver: solver::StateRef<'a, D>,
    steps: u64,
    emitted: u64,
    carry: f64,
    last_substeps: u32,
}

#[derive(serde::Deserialize, serde::Serialize)]
#[serde(bound = "")]
struct SphState<D: Dim> {
    solver: solver::State<D>,
    steps: u64,
    emitted: u64,
    carry: f64,
    last_substeps: u32,
}

impl<D: Dim> SphSim<D> {
    /// The state `Simulation::save_state` writes.
    pub(super) fn state_bytes(&self) -> Vec<u8> {
        encode(&SphStateRef {
            solver: self.solver.state(),
            steps: self.steps,
            emitted: self.emitted,
            carry: self.carry,
            last_substeps: self.last_substeps,
        })
    }

    /// A saved state in place of this run's, once it passes the checks below and the
    /// solver's.
    pub(super) fn restore(&mut self, bytes: &[u8]) -> Result<(), StateError> {
        let s: SphState<D> = decode(bytes)?;
        // Emission carries a fraction of a particle from step to step, and each step ends at
        // its own time: a state past either would emit or step without bound.
        if !(0.0..1.0).contains(&s.carry) {
            return Err(StateError(format!(
                "the saved emitter carries {:?} particles; a run carries less than one",
                s.carry
            )));
        }
        let dt = self.cfg.dt;
        if (s.solver.time() - s.steps as f64 * dt).abs() > 0.5 * dt {
            return Err(StateError(format!(
                "the saved SPH time {:?} s is not that of its {} steps of sph.dt = {dt} s",
                s.solver.time(),
                s.steps
            )));
        }
        let blocks = self.cfg.block_particles() as usize;
        let emitted = self
            .cfg
            .emitter
            .as_ref()
            .map_or(0, |e| e.max_particles as usize);
        self.solver
            .restore(s.solver, blocks..=blocks.max(emitted))?;
        self.steps = s.steps;
        self.emitted = s.emitted;
        self.carry = s.carry;
        self.last_substeps = s.last_substeps;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec2;

    use super::*;
    use crate::scene::{self, Scene, SolverKind};
    use crate::sim::Simulation;
    use crate::sim::sph::dim::D2;

    #[test]
    fn a_restored_dfsph_state_continues_bit_for_bit() {
        let mut c = Scene::load("sph-dam-break")
            .unwrap()
            .sph()
            .cloned()
            .unwrap();
        c.spacing = 0.02;
        c.solver = SolverKind::Dfsph;
        let mut a = SphSim::<D2>::new(&c);
        for _ in 0..10 {
            a.step().unwrap();
        }
        let saved = a.save_state();
        let mut b = SphSim::<D2>::new(&c);
        b.load_state(&saved).unwrap();
        for _ in 0..10 {
            a.step().unwrap();
            b.step().unwrap();
        }
        assert!(a.solver.fluid == b.solver.fluid);
        assert_eq!(a.solver.progress, b.solver.progress);
        assert_eq!(a.metrics(), b.metrics());
    }

    /// A state edited after it was saved is refused naming what is wrong, never run.
    #[test]
    fn a_restored_state_is_checked_against_the_scene() {
        let mut c = Scene::load("sph-falling-square")
            .unwrap()
            .sph()
            .cloned()
            .unwrap();
        c.spacing = 0.02;
        let mut sim = SphSim::<D2>::new(&c);
        (0..5).for_each(|_| sim.step().unwrap());
        let saved = sim.save_state();
        let load = |c: &scene::Sph, edit: fn(&mut SphState<D2>)| {
            let mut s: SphState<D2> = postcard::from_bytes(&saved).unwrap();
            edit(&mut s);
            let mut fresh = SphSim::<D2>::new(c);
            fresh.load_state(&encode(&s)).map_err(|e| e.to_string())
        };
        load(&c, |_| {}).unwrap();
        type Edit = fn(&mut SphState<D2>);
        let cases: [(Edit, &str); 7] = [
            (
                |s| s.solver.fluid.pos[3] = DVec2::splat(1e300),
                "position [1e300, 1e300], outside the box",
            ),
            (
                |s| s.solver.fluid.pos[0] = DVec2::splat(-1e300),
                "outside the box",
            ),
            (|s| s.solver.fluid.vel[1].x = f64::NAN, "velocity"),
            (|s| s.solver.fluid.density[2] = 0.0, "density"),
            (
                |s| {
                    let p = s.solver.fluid.pos[0];
                    (0..200_000).for_each(|_| s.solver.fluid.push(p, DVec2::ZERO, 1000.0));
                },
                "200225 SPH particles; this scene holds 225 to 225",
            ),
            (|s| s.carry = 1e300, "carries"),
            (|s| s.steps = 1 << 40, "not that of its"),
        ];
        for (i, (edit, says)) in cases.into_iter().enumerate() {
            let e = load(&c, edit).unwrap_err();
            assert!(e.contains(says), "case {i}: {e}");
        }
        // A scene that may hold them all still refuses them piled at one point: the search
        // would be quadratic in them.
        let mut big = c.clone();
        big.emitter = Some(scene::Emitter {
            max_particles: 300_000,
            ..Default::default()
        });
        let e = load(&big, |s| {
            let p = s.solver.fluid.pos[0];
            (0..200_000).for_each(|_| s.solver.fluid.push(p, DVec2::ZERO, 1000.0));
        })
        .unwrap_err();
        assert!(e.contains("in one neighbour cell"), "{e}");
    }
}
