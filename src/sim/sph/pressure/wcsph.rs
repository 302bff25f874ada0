//! Weakly compressible SPH (Müller et al. 2003, Becker & Teschner 2007): pressure from an
//! equation of state, the symmetric pressure force (every pair pushes equally and oppositely),
//! substeps limited by the speed of sound, symplectic Euler.
//!
//! Walls: the wall particles' pressures follow Adami et al. (2012, eq. 27): the fluid's pressure
//! around each wall particle plus the hydrostatic increment across the gap, with the wall
//! particle's density from the inverse equation of state. Only wall particles with fluid within
//! reach are computed.

use super::super::boundary::Boundary;
use super::super::dim::{Dim, Vector};
use super::super::fluid::Fluid;
use super::super::forces;
use super::super::neighbours::sum_pairs;
use super::super::par::max_of;
use super::super::params::Params;
use super::{StepReport, Sweeps, Work, advect, fit, kick, max_speed};

/// What a user changes when a WCSPH run blows up.
pub const BLOW_UP_FIX: &str = "lower sph.cfl or sph.fixed_dt, raise sph.sound_speed (stiffness k = c0²), \
     or use a larger sph.support (h) relative to sph.spacing (particle mass)";

#[derive(Debug, Clone)]
pub struct Wcsph<D: Dim> {
    /// p/ρ² of each particle.
    p_term: Vec<f64>,
    wall_pressure: Vec<f64>,
    wall_density: Vec<f64>,
    /// Wall particles some fluid particle has within reach this step.
    active: Vec<bool>,
    dim: std::marker::PhantomData<D>,
}

impl<D: Dim> Default for Wcsph<D> {
    fn default() -> Self {
        Wcsph {
            p_term: Vec::new(),
            wall_pressure: Vec::new(),
            wall_density: Vec::new(),
            active: Vec::new(),
            dim: std::marker::PhantomData,
        }
    }
}

impl<D: Dim> Wcsph<D> {
    pub fn step(
        &mut self,
        p: &Params<D>,
        fluid: &mut Fluid<D>,
        walls: &Boundary<D>,
        work: &mut Work<D>,
        t: f64,
        remaining: f64,
    ) -> StepReport {
        let exec = work.exec;
        let n = fluid.len();
        let (rho0, eos) = (p.rest_density, p.eos);
        self.p_term.resize(n, 0.0);
        let ratio = &work.ratio;
        exec.chunks3(
            &mut fluid.density,
            &mut fluid.pressure,
            &mut self.p_term,
            |first, rho, pr, pt| {
                for k in 0..rho.len() {
                    let r = rho0 * ratio[first + k];
                    rho[k] = r;
                    pr[k] = eos.pressure(r);
                    pt[k] = pr[k] / (r * r);
                }
            },
        );
        self.wall_pressures(p, fluid, walls, work, t);

        // The non-pressure part's largest |a| is not needed: the limit takes the total's.
        forces::non_pressure(
            p,
            t,
            &work.neighbours,
            walls,
            &fluid.pos,
            &fluid.vel,
            &work.ratio,
            &mut work.acc,
            exec,
        );
        let (nb, pt, m) = (&work.neighbours, &self.p_term, p.mass);
        let (wp, wr, wv) = (&self.wall_pressure, &self.wall_density, &walls.volume);
        let parts = exec.chunks(&mut work.acc, |first, acc| {
            let block = nb.block(first);
            let mut a_max = 0.0f64;
            for (k, a) in acc.iter_mut().enumerate() {
                let pi = pt[first + k];
                let sum = -sum_pairs(block.fluid(k), |q| q.grad() * (pi + pt[q.index()]));
                let mut wall = D::V::ZERO;
                for q in block.walls(k) {
                    let b = q.index();
                    let pb = wp[b] / (wr[b] * wr[b]);
                    wall -= q.grad() * (rho0 * wv[b] * (pi + pb));
                }
                *a += sum * m + wall;
                a_max = a_max.max(a.length());
            }
            a_max
        });
        let a_max = max_of(&parts);
        let v_max = max_speed(&fluid.vel, exec);
        let limit = p.fixed_dt.unwrap_or_else(|| stable_dt(p, a_max, v_max));
        let dt = fit(limit, remaining);
        kick(&mut fluid.vel, &work.acc, dt, exec);
        let clamps = advect(fluid, dt, p, walls, exec);
        StepReport {
            dt,
            clamps,
            sweeps: Sweeps {
                viscosity: forces::viscous(p).into(),
                rate: 0,
                apply: 1,
            },
            ..Default::default()
        }
    }

    fn wall_pressures(
        &mut self,
        p: &Params<D>,
        fluid: &Fluid<D>,
        walls: &Boundary<D>,
        work: &Work<D>,
        t: f64,
    ) {
        let w = walls.len();
        if w == 0 {
            return;
        }
        self.wall_pressure.resize(w, 0.0);
        self.wall_density.resize(w, p.rest_density);
        self.active.clear();
        self.active.resize(w, false);
        for block in &work.neighbours.blocks {
            for q in &block.wall_pairs {
                self.active[q.index()] = true;
            }
        }
        let (k, grid, pos, pr, rho, g, eos) = (
            &p.kernels,
            &work.grid,
            &fluid.pos,
            &fluid.pressure,
            &fluid.density,
            p.gravity_at(t),
            p.eos,
        );
        let active = &self.active;
        work.exec.chunks2(
            &mut self.wall_pressure,
            &mut self.wall_density,
            |first, pw, rw| {
                for m in 0..pw.len() {
                    let b = first + m;
                    if !active[b] {
                        pw[m] = 0.0;
                        rw[m] = p.rest_density;
                        continue;
                    }
                    let xb = walls.pos[b];
                    let (mut wsum, mut psum, mut hsum) = (0.0, 0.0, 0.0);
                    grid.for_each_candidate::<D>(xb, |f| {
                        let r = xb - pos[f];
                        let w = k.poly6(r.length_squared());
                        wsum += w;
                        psum += pr[f] * w;
                        hsum += rho[f] * r.dot(g) * w;
                    });
                    pw[m] = if wsum > 0.0 {
                        ((psum + hsum) / wsum).max(0.0)
                    } else {
                        0.0
                    };
                    rw[m] = eos.density(pw[m]);
                }
            },
        );
    }
}

/// The substep the limits allow now: CFL `λ·h/(c0 + v_max)`, viscous `0.125·h²/ν`, force
/// `0.25·√(h/a_max)` (Monaghan; PySPH).
pub fn stable_dt<D: Dim>(p: &Params<D>, a_max: f64, v_max: f64) -> f64 {
    let h = p.h();
    let mut dt = p.cfl * h / (p.sound_speed + v_max);
    dt = dt.min(p.viscous_dt());
    if a_max > 0.0 {
        dt = dt.min(0.25 * (h / a_max).sqrt());
    }
    dt
}

/// A WCSPH run has blown up past `mach` times its speed of sound.
pub fn speed_bound<D: Dim>(p: &Params<D>, mach: f64) -> (f64, String) {
    let c0 = p.sound_speed;
    (mach * c0, format!("{mach}× the speed of sound {c0:.3} m/s"))
}
