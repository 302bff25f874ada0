//! How the per-particle passes run: over fixed blocks of `CHUNK` particles, in parallel when the
//! fluid is large enough for threads to pay, else on the calling thread.
//!
//! The blocks are the same whether the passes run on one thread or many, and every reduction
//! (a mean error, a largest speed) is made of one partial per block folded in block order, so a
//! run is bit-identical for any thread count. Below `PARALLEL_MIN` particles the passes skip
//! rayon entirely: handing a pass to the pool and waiting for it costs tens of microseconds,
//! which at a few hundred particles is more than the work itself.

use rayon::prelude::*;

/// Particles per block (one parallel task, one block of neighbour lists).
pub const CHUNK: usize = 256;

/// Fewest particles for which the passes run in parallel. `cargo bench --bench sph --
/// threshold` (DFSPH falling square, 2 threads, passes forced serial against forced parallel,
/// best of 3) measured 0.66× and 1.02× at 400 particles in two runs, 1.24× at 625, 1.19× at
/// 784, 1.07–1.15× at 900, 1.19–1.36× at 1,600 and 1.4–1.7× from 2,500 up. With 600 instead
/// of the earlier 2,500, `splash render --stats` at 1280×720 went from 24.6 to 27.0 frames/s
/// (falling square, 900 particles) and 16.3 to 20.9 (dam break, 1,600); the emitter (up to
/// 957) 36.3 to 34.8, within the machine's noise.
pub const PARALLEL_MIN: usize = 600;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Exec {
    pub parallel: bool,
}

impl Exec {
    /// Parallel when there are `n ≥ PARALLEL_MIN` particles and more than one thread.
    pub fn for_len(n: usize) -> Exec {
        Exec {
            parallel: n >= PARALLEL_MIN && rayon::current_num_threads() > 1,
        }
    }

    /// `f(first, chunk)` for each block of `out`; the results in block order.
    pub fn chunks<T, R, F>(self, out: &mut [T], f: F) -> Vec<R>
    where
        T: Send,
        R: Send,
        F: Fn(usize, &mut [T]) -> R + Sync + Send,
    {
        if self.parallel {
            out.par_chunks_mut(CHUNK)
                .enumerate()
                .map(|(b, c)| f(b * CHUNK, c))
                .collect()
        } else {
            out.chunks_mut(CHUNK)
                .enumerate()
                .map(|(b, c)| f(b * CHUNK, c))
                .collect()
        }
    }

    /// The same over two arrays of equal length.
    pub fn chunks2<A, B, R, F>(self, a: &mut [A], b: &mut [B], f: F) -> Vec<R>
    where
        A: Send,
        B: Send,
        R: Send,
        F: Fn(usize, &mut [A], &mut [B]) -> R + Sync + Send,
    {
        debug_assert_eq!(a.len(), b.len());
        if self.parallel {
            a.par_chunks_mut(CHUNK)
                .zip(b.par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(k, (x, y))| f(k * CHUNK, x, y))
                .collect()
        } else {
            a.chunks_mut(CHUNK)
                .zip(b.chunks_mut(CHUNK))
                .enumerate()
                .map(|(k, (x, y))| f(k * CHUNK, x, y))
                .collect()
        }
    }

    /// The same over three arrays of equal length.
    pub fn chunks3<A, B, C, R, F>(self, a: &mut [A], b: &mut [B], c: &mut [C], f: F) -> Vec<R>
    where
        A: Send,
        B: Send,
        C: Send,
        R: Send,
        F: Fn(usize, &mut [A], &mut [B], &mut [C]) -> R + Sync + Send,
    {
        debug_assert!(a.len() == b.len() && b.len() == c.len());
        if self.parallel {
            a.par_chunks_mut(CHUNK)
                .zip(b.par_chunks_mut(CHUNK))
                .zip(c.par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(k, ((x, y), z))| f(k * CHUNK, x, y, z))
                .collect()
        } else {
            a.chunks_mut(CHUNK)
                .zip(b.chunks_mut(CHUNK))
                .zip(c.chunks_mut(CHUNK))
                .enumerate()
                .map(|(k, ((x, y), z))| f(k * CHUNK, x, y, z))
                .collect()
        }
    }

    /// `f(first, chunk)` over read-only blocks of `data`, results in block order.
    pub fn map_chunks<T, R, F>(self, data: &[T], f: F) -> Vec<R>
    where
        T: Sync,
        R: Send,
        F: Fn(usize, &[T]) -> R + Sync + Send,
    {
        if self.parallel {
            data.par_chunks(CHUNK)
                .enumerate()
                .map(|(b, c)| f(b * CHUNK, c))
                .collect()
        } else {
            data.chunks(CHUNK)
                .enumerate()
                .map(|(b, c)| f(b * CHUNK, c))
                .collect()
        }
    }
}

/// The largest of per-block maxima (exact in any order).
pub fn max_of(parts: &[f64]) -> f64 {
    parts.iter().copied().fold(0.0, f64::max)
}

/// The sum of per-block partial sums, in block order.
pub fn sum_of(parts: &[f64]) -> f64 {
    parts.iter().sum()
}
