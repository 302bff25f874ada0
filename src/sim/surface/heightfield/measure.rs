//! What the field is measured by: its volume, its conserved energy (summed in a fixed order,
//! with an AVX2 build of the sums) and the radius of an outgoing ring.

use rayon::prelude::*;

use super::{HeightField, PARALLEL_MIN_CELLS, ROWS_PER_TASK};

impl HeightField {
    /// The radius of an outgoing ring's crest from the grid centre, along the centre row to the
    /// right, sub-cell by a parabola through the top three samples (the ring tests and
    /// `splash bench surface` measure its speed with it).
    pub fn ring_radius(&self) -> f64 {
        let n = self.cols;
        let row = &self.u[(self.rows / 2) * n..(self.rows / 2 + 1) * n];
        let (j, _) = row[n / 2..n - 2]
            .iter()
            .enumerate()
            .skip(3)
            .fold((0, f32::MIN), |b, (j, &u)| if u > b.1 { (j, u) } else { b });
        let j = j + n / 2;
        let (a, b, c) = (row[j - 1] as f64, row[j] as f64, row[j + 1] as f64);
        let x = j as f64 + 0.5 * (a - c) / (a - 2.0 * b + c);
        (x + 0.5 - n as f64 / 2.0) * self.h
    }

    /// Total water volume above the rest level, m³ (Σ u·h²).
    pub fn volume(&self) -> f64 {
        let sums: Vec<f64> = self
            .u
            .par_chunks(self.cols)
            .with_min_len(ROWS_PER_TASK)
            .map(|r| r.iter().map(|&x| x as f64).sum::<f64>())
            .collect();
        sums.iter().sum::<f64>() * self.h * self.h
    }

    /// The leapfrog's conserved energy (per unit density), m⁴/s²:
    /// `h²·(½Σv² + ½(c/h)²·Σ_edges (u_a − u_b)(u'_a − u'_b))`, with u' the previous step's
    /// heights. Without damping and input it is constant to round-off; it is the discrete form
    /// of ∫ ½v² + ½c²|∇u|² dA.
    pub fn energy(&self) -> f64 {
        let (cols, rows) = (self.cols, self.rows);
        let kappa = self.c * self.c / (self.h * self.h);
        let (u, p, v) = (&self.u, &self.u_prev, &self.v);
        fn row(x: &[f32], i: usize, cols: usize) -> &[f32] {
            &x[i * cols..(i + 1) * cols]
        }
        let row_energy = |i: usize| {
            let row = |x, i| row(x, i, cols);
            let (ui, pi) = (row(u, i), row(p, i));
            let kinetic = sum_of_products(row(v, i), &[], row(v, i), &[]);
            let mut potential =
                sum_of_products(&ui[..cols - 1], &ui[1..], &pi[..cols - 1], &pi[1..]);
            if i + 1 < rows {
                potential += sum_of_products(ui, row(u, i + 1), pi, row(p, i + 1));
            }
            0.5 * kinetic + 0.5 * kappa * potential
        };
        // Per-row sums added in row order: the same total for any thread count.
        let sums: Vec<f64> = if cols * rows >= PARALLEL_MIN_CELLS {
            (0..rows)
                .into_par_iter()
                .with_min_len(ROWS_PER_TASK)
                .map(row_energy)
                .collect()
        } else {
            (0..rows).map(row_energy).collect()
        };
        sums.iter().sum::<f64>() * self.h * self.h
    }
}

/// `Σ (a − b)·(c − d)` in f64, with `b` or `d` empty meaning zero. Eight independent partial
/// sums in a fixed order: vectorisable, and the same result on every run and thread count.
///
/// Compiled a second time for AVX2, used where the CPU has it: four f64 lanes instead of SSE2's
/// two, for the energy check that runs on the render thread every frame (0.1–0.17 ms on a 256²
/// grid). The same operations lane by lane and no fused multiply-add, so the same bits.
fn sum_of_products(a: &[f32], b: &[f32], c: &[f32], d: &[f32]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::has_avx2() {
        // SAFETY: the CPU has AVX2, the only requirement of the function.
        return unsafe { sum_of_products_avx2(a, b, c, d) };
    }
    sum_of_products_any(a, b, c, d)
}

/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sum_of_products_avx2(a: &[f32], b: &[f32], c: &[f32], d: &[f32]) -> f64 {
    sum_of_products_any(a, b, c, d)
}

#[inline(always)]
fn sum_of_products_any(a: &[f32], b: &[f32], c: &[f32], d: &[f32]) -> f64 {
    let at = |x: &[f32], k: usize| x.get(k).copied().unwrap_or(0.0) as f64;
    let n = a.len();
    let mut acc = [0.0f64; 8];
    let full = n / 8 * 8;
    if b.is_empty() && d.is_empty() {
        for (x, y) in a[..full].chunks_exact(8).zip(c[..full].chunks_exact(8)) {
            for k in 0..8 {
                acc[k] += x[k] as f64 * y[k] as f64;
            }
        }
    } else {
        for (((x, y), z), w) in a[..full]
            .chunks_exact(8)
            .zip(b[..full].chunks_exact(8))
            .zip(c[..full].chunks_exact(8))
            .zip(d[..full].chunks_exact(8))
        {
            for k in 0..8 {
                acc[k] += (x[k] as f64 - y[k] as f64) * (z[k] as f64 - w[k] as f64);
            }
        }
    }
    let mut total = acc.iter().sum::<f64>();
    for k in full..n {
        total += (at(a, k) - at(b, k)) * (at(c, k) - at(d, k));
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 build of the energy's sums gives the plain build's bits, with and without the
    /// differences, at lengths round the 8-wide blocks.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn energy_sums_are_the_same_bits_with_avx2() {
        if !crate::cpu::has_avx2() {
            eprintln!("no AVX2 on this CPU: only the plain build runs");
            return;
        }
        let noise = |seed: u32, n: usize| -> Vec<f32> {
            (0..n as u32)
                .map(|i| ((i ^ seed).wrapping_mul(2_654_435_761) >> 8) as f32 * 1e-7 - 0.8)
                .collect()
        };
        for n in [0, 1, 7, 8, 9, 255, 256, 1000] {
            let (a, b, c, d) = (noise(1, n), noise(2, n), noise(3, n), noise(4, n));
            for (b, d) in [(&b[..], &d[..]), (&[][..], &[][..])] {
                // SAFETY: AVX2 is present (checked above).
                let fast = unsafe { sum_of_products_avx2(&a, b, &c, d) };
                assert_eq!(
                    fast.to_bits(),
                    sum_of_products_any(&a, b, &c, d).to_bits(),
                    "n {n}"
                );
            }
        }
    }
}
