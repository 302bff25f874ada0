//! What the solver's pair arithmetic is measured against. The solver counts its pair
//! evaluations by kind (`PairEvals`); `Roofline::measure` runs each kind's per-pair arithmetic
//! over dense data — the same kernels, the same f32-packed gradients, the same f64 sums — with
//! every particle's neighbours the next ones in memory: no index lists, no grid, no distance
//! test, no per-particle work around the pairs. The solver's rate over the dense rate, in the
//! solver's own mix of kinds, says how much of the machine's pair throughput a run gets.

use std::hint::black_box;
use std::time::Instant;

use rayon::prelude::*;

use super::dim::{Dim, Vector};
use super::kernels::Kernels;
use super::neighbours::Pair;
use super::par::{CHUNK, Exec};
use super::params::{KernelPair, Wendland};
use super::pressure::Sweeps;

/// Pair evaluations by kind: one fluid–fluid pair of the lists (each pair is listed from both
/// sides) through one pass.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PairEvals {
    /// The search: distance, kernel value and gradient, the packed gradient written.
    pub search: u64,
    /// Viscosity (Morris's term with artificial viscosity).
    pub viscosity: u64,
    /// Density changes Σ (v_i − v_j)·∇W_ij.
    pub rate: u64,
    /// Symmetric pushes Σ (a_i + a_j)·∇W_ij.
    pub apply: u64,
}

impl PairEvals {
    /// One step: the search over `pairs` fluid–fluid pairs, then `sweeps` over the same.
    pub fn add_step(&mut self, pairs: u64, sweeps: Sweeps) {
        self.search += pairs;
        self.viscosity += pairs * u64::from(sweeps.viscosity);
        self.rate += pairs * u64::from(sweeps.rate);
        self.apply += pairs * u64::from(sweeps.apply);
    }

    pub fn total(&self) -> u64 {
        self.search + self.viscosity + self.rate + self.apply
    }

    /// Since `earlier`.
    pub fn since(&self, earlier: &PairEvals) -> PairEvals {
        PairEvals {
            search: self.search - earlier.search,
            viscosity: self.viscosity - earlier.viscosity,
            rate: self.rate - earlier.rate,
            apply: self.apply - earlier.apply,
        }
    }
}

/// Dense pair evaluations per second of each kind, on all of the pool's threads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Roofline {
    pub search: f64,
    pub viscosity: f64,
    pub rate: f64,
    pub apply: f64,
}

impl Roofline {
    /// Each kind timed over `particles` particles of `neighbours` neighbours each (a run's own
    /// size and mean neighbour count, so the data streams from the same level of memory), in
    /// blocks of `par::CHUNK` as the solver's passes, the best of a few timed rounds.
    pub fn measure<D: Dim>(particles: usize, neighbours: usize) -> Roofline {
        let mut d = Dense::<D>::new(particles.max(1), neighbours.max(1));
        Roofline {
            search: d.time(Dense::search),
            viscosity: d.time(Dense::viscosity),
            rate: d.time(Dense::rate),
            apply: d.time(Dense::apply),
        }
    }

    /// Each kind's faster rate of two measurements (a shared machine only ever slows a
    /// measurement down: a run's figure is set against the best the machine did around it).
    pub fn best(self, other: Roofline) -> Roofline {
        Roofline {
            search: self.search.max(other.search),
            viscosity: self.viscosity.max(other.viscosity),
            rate: self.rate.max(other.rate),
            apply: self.apply.max(other.apply),
        }
    }

    /// The seconds the dense loops take for `e`.
    pub fn seconds(&self, e: &PairEvals) -> f64 {
        e.search as f64 / self.search
            + e.viscosity as f64 / self.viscosity
            + e.rate as f64 / self.rate
            + e.apply as f64 / self.apply
    }

    /// Pair evaluations per second at the dense rates, in `e`'s mix of kinds.
    pub fn rate_for(&self, e: &PairEvals) -> f64 {
        e.total() as f64 / self.seconds(e)
    }
}

/// Particles on a line, each with the next `k` as its neighbours, all within h.
struct Dense<D: Dim> {
    k: usize,
    kernels: Kernels,
    volume: f64,
    pos: Vec<D::V>,
    vel: Vec<D::V>,
    ratio: Vec<f64>,
    dk: Vec<f64>,
    pairs: Vec<Pair<D>>,
    out: Vec<D::V>,
    exec: Exec,
}

impl<D: Dim> Dense<D> {
    fn new(n: usize, k: usize) -> Dense<D> {
        let h = 1.0;
        // The farthest neighbour at 0.8 h: |(1, 0.5, 0.25)| ≈ 1.146 per step along the line.
        let step = 0.8 * h / (k as f64 * 1.146);
        let len = n + k;
        let pos = (0..len)
            .map(|i| {
                let s = i as f64 * step;
                D::from_xyz([s, 0.5 * s, 0.25 * s])
            })
            .collect();
        let vel = (0..len)
            .map(|i| {
                let a = i as f64 * 0.37;
                D::from_xyz([a.sin(), a.cos(), (0.5 * a).sin()])
            })
            .collect();
        let wave = |i: usize| 1.0 + 0.01 * (i as f64 * 0.11).sin();
        let mut d = Dense {
            k,
            kernels: Kernels::new::<D>(h),
            volume: step.powi(D::N as i32),
            pos,
            vel,
            ratio: (0..len).map(wave).collect(),
            dk: (0..len).map(|i| wave(i) - 0.99).collect(),
            pairs: vec![Pair::default(); n * k],
            out: vec![D::V::ZERO; n],
            exec: Exec {
                parallel: rayon::current_num_threads() > 1,
            },
        };
        d.search();
        d
    }

    /// Dense pair evaluations per second of `pass`: rounds of passes of at least 0.2 s, the
    /// best of three.
    fn time(&mut self, pass: fn(&mut Self) -> f64) -> f64 {
        black_box(pass(self));
        let pairs = self.pairs.len() as f64;
        let mut best = 0.0f64;
        for _ in 0..3 {
            let (t0, mut passes) = (Instant::now(), 0u32);
            while passes == 0 || t0.elapsed().as_secs_f64() < 0.2 {
                black_box(pass(self));
                passes += 1;
            }
            best = best.max(pairs * f64::from(passes) / t0.elapsed().as_secs_f64());
        }
        best
    }

    /// Distances, Wendland C2 values and gradients, the gradients packed into the pair list,
    /// the density and gradient sums made (the search's arithmetic, `neighbours::fill_block`).
    fn search(&mut self) -> f64 {
        let (k, kernels, volume, pos) = (self.k, &self.kernels, self.volume, &self.pos);
        let self_w = Wendland::density(kernels, 0.0, 0.0);
        // Blocks of `CHUNK` particles, as the solver's search fills its lists.
        let fill = |(b, pairs): (usize, &mut [Pair<D>])| -> f64 {
            let mut checksum = 0.0;
            for (m, out) in pairs.chunks_exact_mut(k).enumerate() {
                let i = b * CHUNK + m;
                let xi = pos[i];
                let (mut sum, mut gsum, mut gsq) = (0.0, D::V::ZERO, 0.0);
                for (q, (o, &xj)) in out.iter_mut().zip(&pos[i + 1..=i + k]).enumerate() {
                    let d = xi - xj;
                    let r2 = d.length_squared();
                    let r = r2.sqrt();
                    sum += Wendland::density(kernels, r2, r);
                    let pair = Pair::<D>::new(i + 1 + q, Wendland::grad(kernels, d, r));
                    let g = pair.grad() * volume;
                    gsum += g;
                    gsq += g.length_squared();
                    *o = pair;
                }
                checksum += volume * (sum + self_w) + gsum.component_sum() + gsq;
            }
            checksum
        };
        if self.exec.parallel {
            self.pairs
                .par_chunks_mut(CHUNK * k)
                .enumerate()
                .map(fill)
                .sum()
        } else {
            self.pairs.chunks_mut(CHUNK * k).enumerate().map(fill).sum()
        }
    }

    /// Morris's viscosity with artificial viscosity (`forces::NonPressure::at`).
    fn viscosity(&mut self) -> f64 {
        let (k, v, pairs) = (self.k, self.volume, &self.pairs);
        let (pos, vel, ratio) = (&self.pos, &self.vel, &self.ratio);
        let (nu, nu_art, eps) = (1e-3, 1e-2, 0.01 * self.kernels.h2);
        self.exec.chunks(&mut self.out, |first, out| {
            for (m, a) in out.iter_mut().enumerate() {
                let i = first + m;
                let (xi, vi, ri) = (pos[i], vel[i], ratio[i]);
                let window = (
                    &pos[i + 1..=i + k],
                    &vel[i + 1..=i + k],
                    &ratio[i + 1..=i + k],
                );
                *a = dense_sum(&pairs[i * k..(i + 1) * k], |q, n| {
                    let (xij, vij) = (xi - window.0[n], vi - window.1[n]);
                    let vx = vij.dot(xij);
                    let nu_ij = if vx < 0.0 { nu + nu_art } else { nu };
                    let s = D::MORRIS * v * nu_ij * 2.0 / (ri + window.2[n]) * vx
                        / (xij.length_squared() + eps);
                    q.grad() * s
                });
            }
        });
        self.out[0].component_sum()
    }

    /// A density change Σ V (v_i − v_j)·∇W_ij (`dfsph::density_rate`).
    fn rate(&mut self) -> f64 {
        let (k, v, pairs, vel) = (self.k, self.volume, &self.pairs, &self.vel);
        let n = self.out.len();
        let sums = self.exec.chunks(&mut self.out, |first, out| {
            let mut err = 0.0;
            for (m, _) in out.iter_mut().enumerate() {
                let i = first + m;
                let vi = vel[i];
                let window = &vel[i + 1..=i + k];
                let s = dense_sum(&pairs[i * k..(i + 1) * k], |q, n| {
                    (vi - window[n]) * q.grad()
                });
                err += (v * s.component_sum()).max(0.0);
            }
            err
        });
        sums.iter().sum::<f64>() / n as f64
    }

    /// A symmetric push v_i −= dt·Σ V (dk_i + dk_j) ∇W_ij (`dfsph::apply`).
    fn apply(&mut self) -> f64 {
        let (k, v, pairs, dk) = (self.k, self.volume, &self.pairs, &self.dk);
        let dt = 1e-12;
        self.exec
            .chunks(&mut self.vel[..self.out.len()], |first, vel| {
                for (m, vel) in vel.iter_mut().enumerate() {
                    let i = first + m;
                    let di = dk[i];
                    let window = &dk[i + 1..=i + k];
                    let s = dense_sum(&pairs[i * k..(i + 1) * k], |q, n| {
                        q.grad() * (di + window[n])
                    });
                    *vel -= s * v * dt;
                }
            });
        self.vel[0].component_sum()
    }
}

/// Σ f(pair, its place in the window), in the two interleaved partial sums of
/// `neighbours::sum_pairs`.
#[inline(always)]
fn dense_sum<D: Dim>(pairs: &[Pair<D>], f: impl Fn(&Pair<D>, usize) -> D::V) -> D::V {
    let (mut even, mut odd) = (D::V::ZERO, D::V::ZERO);
    let mut twos = pairs.chunks_exact(2);
    let mut n = 0;
    for two in &mut twos {
        even += f(&two[0], n);
        odd += f(&two[1], n + 1);
        n += 2;
    }
    if let [last] = twos.remainder() {
        even += f(last, n);
    }
    even + odd
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::sph::dim::{D2, D3};

    #[test]
    fn counts_add_by_kind_and_difference() {
        let mut e = PairEvals::default();
        let sweeps = Sweeps {
            viscosity: 1,
            rate: 3,
            apply: 2,
        };
        e.add_step(100, sweeps);
        let first = e;
        e.add_step(50, sweeps);
        assert_eq!(e.total(), 150 * 7);
        let d = e.since(&first);
        assert_eq!((d.search, d.viscosity, d.rate, d.apply), (50, 50, 150, 100));
    }

    #[test]
    fn a_step_counts_each_pass_over_the_pairs() {
        use crate::scene::SolverKind;
        use crate::sim::sph::solver::Solver;
        use crate::sim::sph::validation::peers_dam_break;
        // DFSPH: each solve sweeps the density change once more than it iterates (the last
        // sweep finds the error under the tolerance), the first divergence sweep carries the
        // viscosity, and each iteration's push is one more pass; WCSPH sweeps the viscosity
        // and the pressure push once a step.
        for solver in [SolverKind::Dfsph, SolverKind::Wcsph] {
            let mut s = Solver::<D2>::new(&peers_dam_break(20, solver));
            s.advance_to(0.05, u32::MAX).unwrap();
            let before = s.pair_evals;
            let r = s.step(1.0);
            let e = s.pair_evals.since(&before);
            assert!(e.search > 0, "{solver:?}");
            assert_eq!(e.viscosity, e.search, "{solver:?}");
            match solver {
                SolverKind::Dfsph => {
                    let (d, v) = (r.density_iterations, r.divergence_iterations);
                    assert_eq!(e.rate, e.search * u64::from(d + v + 2));
                    // Each iteration pushes once; the warm starts and the tension release
                    // push once each at most.
                    let pushes = e.apply / e.search;
                    assert!((u64::from(d + v)..=u64::from(d + v) + 3).contains(&pushes));
                    assert_eq!(e.apply % e.search, 0);
                }
                SolverKind::Wcsph => assert_eq!((e.rate, e.apply), (0, e.search)),
            }
        }
    }

    #[test]
    fn dense_neighbours_are_all_within_the_support() {
        // Every window pair must evaluate the kernel inside h, or the dense loops would time
        // zeros: each particle's density sum is then positive and gradients are non-zero.
        for k in [8, 28, 33] {
            let d = Dense::<D3>::new(300, k);
            assert!(d.pairs.iter().all(|p| p.grad().length() > 0.0), "k = {k}");
            let d = Dense::<D2>::new(300, k);
            assert!(d.pairs.iter().all(|p| p.grad().length() > 0.0), "k = {k}");
        }
    }

    #[test]
    fn the_mix_is_timed_at_each_kinds_rate() {
        let r = Roofline {
            search: 1e8,
            viscosity: 2e8,
            rate: 4e8,
            apply: 4e8,
        };
        let e = PairEvals {
            search: 1e8 as u64,
            viscosity: 2e8 as u64,
            rate: 4e8 as u64,
            apply: 0,
        };
        assert!((r.seconds(&e) - 3.0).abs() < 1e-12);
        assert!((r.rate_for(&e) - 7e8 / 3.0).abs() < 1e-3);
    }
}
