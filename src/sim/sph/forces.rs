//! Non-pressure accelerations: gravity, viscosity between fluid particles and friction against
//! the walls.
//!
//! Viscosity is the Morris et al. (1997) / Monaghan (2005) form that SPlisHSPlasH calls
//! "standard": `a_i += 2(d+2)·Σ_j (m_j/ρ̄_ij)·ν_ij·(v_ij·x_ij)/(r² + 0.01h²)·∇W_ij`, d = 2. It
//! is an honest discretisation of ν∇²v (unlike Müller's Laplacian kernel), so the physical ν
//! means what it says; with ρ̄_ij = (ρ_i + ρ_j)/2 the pair terms are equal and opposite. For
//! approaching pairs ν_ij adds Monaghan's artificial viscosity α·h·c0/8, the stabiliser that
//! vanishes with h. Against the resting walls the same form with `wall_friction` as ν and the
//! wall particles' Akinci volumes is a drag on the fluid sliding along them.

use glam::DVec2;

use super::boundary::Boundary;
use super::neighbours::{Neighbours, sum_pairs};
use super::par::{Exec, max_of};
use super::params::Params;

/// 2(d + 2) in d = 2 dimensions.
const MORRIS: f64 = 8.0;

/// Writes every particle's non-pressure acceleration at time t into `acc`; returns the largest
/// |a| (for the force limit on the step).
#[allow(clippy::too_many_arguments)]
pub fn non_pressure(
    p: &Params,
    t: f64,
    nb: &Neighbours,
    walls: &Boundary,
    pos: &[DVec2],
    vel: &[DVec2],
    ratio: &[f64],
    acc: &mut [DVec2],
    exec: Exec,
) -> f64 {
    let g = p.gravity_at(t);
    let (nu, nu_art, nu_wall) = (p.viscosity, p.artificial_viscosity, p.wall_friction);
    let eps = 0.01 * p.kernels.h2;
    let v = p.volume;
    let viscous = nu > 0.0 || nu_art > 0.0;
    let parts = exec.chunks(acc, |first, acc| {
        let block = nb.block(first);
        let mut a_max = 0.0f64;
        for (k, a) in acc.iter_mut().enumerate() {
            let i = first + k;
            let (xi, vi, ri) = (pos[i], vel[i], ratio[i]);
            let mut sum = DVec2::ZERO;
            if viscous {
                sum += sum_pairs(block.fluid(k), |q| {
                    let j = q.index();
                    let (xij, vij) = (xi - pos[j], vi - vel[j]);
                    let vx = vij.dot(xij);
                    let nu_ij = if vx < 0.0 { nu + nu_art } else { nu };
                    let s = MORRIS * v * nu_ij * 2.0 / (ri + ratio[j]) * vx
                        / (xij.length_squared() + eps);
                    q.grad() * s
                });
            }
            if nu_wall > 0.0 {
                for q in block.walls(k) {
                    let b = q.index();
                    let xib = xi - walls.pos[b];
                    let s = MORRIS * walls.volume[b] * nu_wall * vi.dot(xib)
                        / (xib.length_squared() + eps);
                    sum += q.grad() * s;
                }
            }
            *a = g + sum;
            a_max = a_max.max(a.length());
        }
        a_max
    });
    max_of(&parts)
}
