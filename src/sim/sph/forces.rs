//! Non-pressure accelerations: gravity, viscosity between fluid particles and friction against
//! the walls.
//!
//! Viscosity is the Morris et al. (1997) / Monaghan (2005) form that SPlisHSPlasH calls
//! "standard": `a_i += 2(d+2)·Σ_j (m_j/ρ̄_ij)·ν_ij·(v_ij·x_ij)/(r² + 0.01h²)·∇W_ij`, d = 2 or 3. It
//! is an honest discretisation of ν∇²v (unlike Müller's Laplacian kernel), so the physical ν
//! means what it says; with ρ̄_ij = (ρ_i + ρ_j)/2 the pair terms are equal and opposite. For
//! approaching pairs ν_ij adds Monaghan's artificial viscosity α·h·c0/8, the stabiliser that
//! vanishes with h. Against the resting walls the same form with `wall_friction` as ν and the
//! wall particles' Akinci volumes is a drag on the fluid sliding along them.

use super::boundary::Boundary;
use super::dim::{Dim, Vector};
use super::neighbours::{Block, Neighbours, sum_pairs};
use super::par::{Exec, max_of};
use super::params::Params;

/// The non-pressure acceleration of one particle at one time: the constants of the sums, so a
/// solver can evaluate it inside another pass over the same neighbour lists (DFSPH does, in its
/// divergence solve's first sweep).
#[derive(Debug, Clone, Copy)]
pub struct NonPressure<D: Dim> {
    g: D::V,
    nu: f64,
    nu_art: f64,
    nu_wall: f64,
    eps: f64,
    volume: f64,
    viscous: bool,
}

impl<D: Dim> NonPressure<D> {
    pub fn new(p: &Params<D>, t: f64) -> NonPressure<D> {
        let (nu, nu_art) = (p.viscosity, p.artificial_viscosity);
        NonPressure {
            g: p.gravity_at(t),
            nu,
            nu_art,
            nu_wall: p.wall_friction,
            eps: 0.01 * p.kernels.h2,
            volume: p.volume,
            viscous: viscous(p),
        }
    }

    /// The acceleration of particle `i`, the `k`-th of `block`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn at(
        &self,
        block: &Block<D>,
        k: usize,
        i: usize,
        walls: &Boundary<D>,
        pos: &[D::V],
        vel: &[D::V],
        ratio: &[f64],
    ) -> D::V {
        let (xi, vi, ri) = (pos[i], vel[i], ratio[i]);
        let (nu, nu_art, eps, v) = (self.nu, self.nu_art, self.eps, self.volume);
        let mut sum = D::V::ZERO;
        if self.viscous {
            sum += sum_pairs(block.fluid(k), |q| {
                let j = q.index();
                let (xij, vij) = (xi - pos[j], vi - vel[j]);
                let vx = vij.dot(xij);
                let nu_ij = if vx < 0.0 { nu + nu_art } else { nu };
                let s = D::MORRIS * v * nu_ij * 2.0 / (ri + ratio[j]) * vx
                    / (xij.length_squared() + eps);
                q.grad() * s
            });
        }
        if self.nu_wall > 0.0 {
            for q in block.walls(k) {
                let b = q.index();
                let xib = xi - walls.pos[b];
                let s = D::MORRIS * walls.volume[b] * self.nu_wall * vi.dot(xib)
                    / (xib.length_squared() + eps);
                sum += q.grad() * s;
            }
        }
        self.g + sum
    }
}

/// Whether the non-pressure forces walk the fluid pairs (some viscosity is on).
pub fn viscous<D: Dim>(p: &Params<D>) -> bool {
    p.viscosity > 0.0 || p.artificial_viscosity > 0.0
}

/// Writes every particle's non-pressure acceleration at time t into `acc`; returns the largest
/// |a| (for the force limit on the step).
#[allow(clippy::too_many_arguments)]
pub fn non_pressure<D: Dim>(
    p: &Params<D>,
    t: f64,
    nb: &Neighbours<D>,
    walls: &Boundary<D>,
    pos: &[D::V],
    vel: &[D::V],
    ratio: &[f64],
    acc: &mut [D::V],
    exec: Exec,
) -> f64 {
    let f = NonPressure::new(p, t);
    let parts = exec.chunks(acc, |first, acc| {
        let block = nb.block(first);
        let mut a_max = 0.0f64;
        for (k, a) in acc.iter_mut().enumerate() {
            *a = f.at(block, k, first + k, walls, pos, vel, ratio);
            a_max = a_max.max(a.length());
        }
        a_max
    });
    max_of(&parts)
}
