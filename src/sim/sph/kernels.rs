//! SPH smoothing kernels (Müller et al. 2003; Wendland C2), support radius h, with the
//! normalisations of the core's dimension (`dim::Dim::kernel_constants`).
//!
//! The thesis printed the 3D constants (315/(64πh⁹), 45/(πh⁶)) for its 2D simulation; in 2D they
//! are 4/(πh⁸) for poly6, 10/(πh⁵) for spiky (gradient 30/(πh⁵)) and, for the viscosity
//! Laplacian, the 2D-code convention 40/(πh⁵)·(h − r) (see `../shared/reference/sph.md`). The
//! tests integrate each kernel over the plane and over space and compare each gradient with a
//! finite difference.

use super::dim::{Dim, Vector};

/// The three kernels of one support radius, with their constants precomputed.
#[derive(Debug, Clone, Copy)]
pub struct Kernels {
    pub h: f64,
    inv_h: f64,
    pub h2: f64,
    poly6: f64,
    spiky: f64,
    spiky_grad: f64,
    wendland: f64,
    wendland_grad: f64,
    visc_lap: f64,
}

impl Kernels {
    /// The kernels of support `h` in `D`'s dimension.
    pub fn new<D: Dim>(h: f64) -> Kernels {
        let c = D::kernel_constants(h);
        Kernels {
            h,
            inv_h: 1.0 / h,
            h2: h * h,
            poly6: c.poly6,
            spiky: c.spiky,
            wendland: c.wendland,
            wendland_grad: c.wendland_grad,
            spiky_grad: c.spiky_grad,
            visc_lap: c.visc_lap,
        }
    }

    /// Poly6 `4/(πh⁸)·(h² − r²)³` (2D), from r²: the density kernel.
    #[inline]
    pub fn poly6(&self, r2: f64) -> f64 {
        if r2 >= self.h2 {
            return 0.0;
        }
        let d = self.h2 - r2;
        self.poly6 * d * d * d
    }

    /// Spiky `10/(πh⁵)·(h − r)³` (2D): its gradient drives pressure, and by default it also sums
    /// density, so both use one kernel.
    #[inline]
    pub fn spiky(&self, r: f64) -> f64 {
        if r >= self.h {
            return 0.0;
        }
        let x = self.h - r;
        self.spiky * x * x * x
    }

    /// ∇ spiky at `d = x_i − x_j` with `r = |d|`: `−30/(πh⁵)·(h − r)²·d/r`. Points from i towards
    /// j, so `−∇W` pushes i away from j; zero at r = 0 (no direction).
    #[inline]
    pub fn spiky_grad<V: Vector>(&self, d: V, r: f64) -> V {
        if r >= self.h || r <= 1e-12 * self.h {
            return V::ZERO;
        }
        let x = self.h - r;
        d * (self.spiky_grad * x * x / r)
    }

    /// Wendland quintic C2 `7/(πh²)·(1 − q)⁴·(1 + 4q)` (2D; 21/(2πh³) in 3D), q = r/h: smooth at the origin, which
    /// makes its gradient sums far closer to the continuum's on disordered particles than the
    /// cusped spiky kernel's.
    #[inline]
    pub fn wendland(&self, r: f64) -> f64 {
        if r >= self.h {
            return 0.0;
        }
        let q = r * self.inv_h;
        let a = 1.0 - q;
        self.wendland * a * a * a * a * (1.0 + 4.0 * q)
    }

    /// ∇ Wendland at `d = x_i − x_j`: `−140/(πh⁴)·(1 − q)³·d` (the r in q cancels the 1/r).
    #[inline]
    pub fn wendland_grad<V: Vector>(&self, d: V, r: f64) -> V {
        if r >= self.h {
            return V::ZERO;
        }
        let a = 1.0 - r * self.inv_h;
        d * (self.wendland_grad * a * a * a)
    }

    /// Müller's viscosity kernel Laplacian: `40/(πh⁵)·(h − r)` (2D-code convention), 45/(πh⁶) in 3D.
    #[inline]
    pub fn visc_laplacian(&self, r: f64) -> f64 {
        if r >= self.h {
            return 0.0;
        }
        self.visc_lap * (self.h - r)
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use glam::{DVec2, DVec3};

    use super::*;
    use crate::sim::sph::dim::{D2, D3};

    /// ∫ f(r) over the disc (2D: 2πr dr) or the ball (3D: 4πr² dr) of radius h, by the
    /// midpoint rule in r.
    fn integrate_in(dims: usize, h: f64, f: impl Fn(f64) -> f64) -> f64 {
        let n = 200_000;
        let dr = h / n as f64;
        let shell = |r: f64| match dims {
            3 => 4.0 * PI * r * r,
            _ => 2.0 * PI * r,
        };
        (0..n)
            .map(|k| {
                let r = (k as f64 + 0.5) * dr;
                f(r) * shell(r) * dr
            })
            .sum()
    }

    fn integrate(h: f64, f: impl Fn(f64) -> f64) -> f64 {
        integrate_in(2, h, f)
    }

    #[test]
    fn kernels_integrate_to_one_over_the_plane() {
        for h in [0.01, 0.1, 1.0] {
            let k = Kernels::new::<D2>(h);
            let poly6 = integrate(h, |r| k.poly6(r * r));
            let spiky = integrate(h, |r| k.spiky(r));
            let wendland = integrate(h, |r| k.wendland(r));
            assert!((poly6 - 1.0).abs() < 1e-8, "poly6 {poly6}");
            assert!((spiky - 1.0).abs() < 1e-8, "spiky {spiky}");
            assert!((wendland - 1.0).abs() < 1e-8, "wendland {wendland}");
            // The 3D constant the thesis printed is far off in 2D.
            let thesis = integrate(h, |r| {
                315.0 / (64.0 * PI * h.powi(9)) * (h * h - r * r).powi(3)
            });
            assert!((thesis - 1.0).abs() > 0.5 || h == 1.0, "{thesis}");
        }
    }

    #[test]
    fn gradients_match_a_finite_difference() {
        let k = Kernels::new::<D2>(0.1);
        for (x, y) in [(0.03, 0.01), (-0.05, 0.07), (0.0, -0.02), (0.09, 0.001)] {
            let p = DVec2::new(x, y);
            let e = 1e-7;
            let w = |q: DVec2| k.spiky(q.length());
            let fd = DVec2::new(
                (w(p + DVec2::X * e) - w(p - DVec2::X * e)) / (2.0 * e),
                (w(p + DVec2::Y * e) - w(p - DVec2::Y * e)) / (2.0 * e),
            );
            let g = k.spiky_grad(p, p.length());
            assert!(
                (g - fd).length() < 1e-6 * fd.length().max(1.0),
                "{g} vs {fd}"
            );
        }
    }

    #[test]
    fn poly6_derivative_matches_a_finite_difference() {
        let k = Kernels::new::<D2>(0.1);
        for r in [0.01, 0.05, 0.09] {
            let e = 1e-7;
            let fd = (k.poly6((r + e) * (r + e)) - k.poly6((r - e) * (r - e))) / (2.0 * e);
            let exact = -24.0 * r * (0.01 - r * r).powi(2) / (PI * 0.1f64.powi(8));
            assert!((fd - exact).abs() < 1e-6 * exact.abs(), "{fd} vs {exact}");
        }
    }

    #[test]
    fn viscosity_laplacian_has_the_2d_convention_constant() {
        let k = Kernels::new::<D2>(0.1);
        assert!((k.visc_laplacian(0.0) - 40.0 / (PI * 0.1f64.powi(4))).abs() < 1e-6);
        assert_eq!(k.visc_laplacian(0.1), 0.0);
        // Positive inside the support, so (v_j − v_i)·∇²W pulls velocities together.
        assert!(k.visc_laplacian(0.05) > 0.0);
    }

    #[test]
    fn kernels_integrate_to_one_over_space() {
        for h in [0.01, 0.1, 1.0] {
            let k = Kernels::new::<D3>(h);
            for (name, w) in [
                ("poly6", integrate_in(3, h, |r| k.poly6(r * r))),
                ("spiky", integrate_in(3, h, |r| k.spiky(r))),
                ("wendland", integrate_in(3, h, |r| k.wendland(r))),
            ] {
                assert!((w - 1.0).abs() < 1e-8, "{name} at h = {h}: {w}");
            }
        }
    }

    /// Each gradient is the finite difference of its kernel, and ∇W(−d) = −∇W(d) exactly (the
    /// pair terms' antisymmetry, on which momentum rests).
    #[test]
    fn gradients_match_a_finite_difference_and_are_odd() {
        let k = Kernels::new::<D3>(0.1);
        type Kernel<'a> = (&'a str, &'a dyn Fn(f64) -> f64, &'a dyn Fn(DVec3) -> DVec3);
        let kernels: [Kernel; 2] = [
            ("spiky", &|r| k.spiky(r), &|d| k.spiky_grad(d, d.length())),
            ("wendland", &|r| k.wendland(r), &|d| {
                k.wendland_grad(d, d.length())
            }),
        ];
        for (name, w, grad) in kernels {
            for p in [
                DVec3::new(0.03, 0.01, -0.02),
                DVec3::new(-0.05, 0.04, 0.03),
                DVec3::new(0.0, -0.02, 0.0),
                DVec3::new(0.05, 0.001, 0.08),
            ] {
                let e = 1e-7;
                let fd = DVec3::from_array(std::array::from_fn(|a| {
                    let mut step = DVec3::ZERO;
                    step[a] = e;
                    (w((p + step).length()) - w((p - step).length())) / (2.0 * e)
                }));
                let g = grad(p);
                assert!(
                    (g - fd).length() < 1e-6 * fd.length().max(1.0),
                    "{name} at {p}: {g} vs {fd}"
                );
                assert_eq!(grad(-p), -g, "{name} at {p}");
            }
        }
    }

    #[test]
    fn the_viscosity_laplacian_has_the_3d_constant() {
        let k = Kernels::new::<D3>(0.1);
        assert!((k.visc_laplacian(0.0) - 45.0 / (PI * 0.1f64.powi(5))).abs() < 1e-3);
    }
}
