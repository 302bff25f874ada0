//! Neighbour lists, built once per step: for each fluid particle, its fluid neighbours within h
//! and the kernel gradient towards each, and its wall neighbours with theirs; the density falls
//! out of the same search, and so do the gradient sums DFSPH's factor α is made of. Every later
//! pass of the step (the solves' density changes and pressure accelerations, viscosity) walks
//! these lists instead of the grid, with no distance test and no kernel evaluation.
//!
//! The lists are kept in blocks of `par::CHUNK` particles, one block per parallel task, each
//! with its own reused arrays: a block is filled by one task in particle order, so the lists
//! are the same for any thread count.

use rayon::prelude::*;

use super::boundary::{Boundary, near_wall};
use super::dim::{Dim, Vector};
use super::grid::Grid;
use super::par::{CHUNK, Exec};
use super::params::{KernelPair, Params};

/// One neighbour: its index and the kernel gradient ∇W(x_i − x_j) towards it.
///
/// The gradient is stored in f32 and the record kept to 12 bytes: the solves walk these lists
/// ~15 times a step, and at 6,400 particles with 28 neighbours each the f64 lists (20 bytes a
/// pair, 3.6 MB) no longer fitted the cores' L2 caches, so every pass streamed from L3. The
/// rounding (a relative 6e-8) is far below any tolerance the solvers reach, it is the same on
/// every run, and ∇W_ji = −∇W_ij still holds exactly (negation rounds exactly), so pair terms
/// stay antisymmetric and momentum is still kept; the sums are made in f64. (16 bytes in 3D.)
#[derive(Debug, Clone, Copy)]
pub struct Pair<D: Dim> {
    pub j: u32,
    g: D::Packed,
}

impl<D: Dim> Default for Pair<D> {
    fn default() -> Self {
        Pair {
            j: 0,
            g: D::Packed::default(),
        }
    }
}

impl<D: Dim> Pair<D> {
    #[inline]
    pub(crate) fn new(j: usize, grad: D::V) -> Pair<D> {
        Pair {
            j: j as u32,
            g: D::pack(grad),
        }
    }

    #[inline(always)]
    pub fn index(&self) -> usize {
        self.j as usize
    }

    /// ∇W(x_i − x_j).
    #[inline(always)]
    pub fn grad(&self) -> D::V {
        D::unpack(self.g)
    }
}

/// Σ f(pair) over `pairs`, in two interleaved partial sums (even and odd pairs) added at the
/// end. One running sum makes every pair wait for the previous addition (4 cycles), which
/// bounded the solver passes; two halve that chain. The order is fixed by the list, so the
/// result is the same on every run and thread count.
#[inline(always)]
pub fn sum_pairs<D: Dim>(pairs: &[Pair<D>], mut f: impl FnMut(&Pair<D>) -> D::V) -> D::V {
    let (mut even, mut odd) = (D::V::ZERO, D::V::ZERO);
    let mut twos = pairs.chunks_exact(2);
    for two in &mut twos {
        even += f(&two[0]);
        odd += f(&two[1]);
    }
    for q in twos.remainder() {
        even += f(q);
    }
    even + odd
}

/// One block's lists: particle `first + k` has fluid neighbours `start[k]..start[k + 1]` of
/// `pairs` and wall neighbours `wall_start[k]..wall_start[k + 1]` of `wall_pairs` (there `j`
/// is the wall particle).
#[derive(Debug, Clone)]
pub struct Block<D: Dim> {
    pub start: Vec<u32>,
    pub pairs: Vec<Pair<D>>,
    pub wall_start: Vec<u32>,
    pub wall_pairs: Vec<Pair<D>>,
    /// The search's scratch: one particle's candidates within h, in stencil order.
    hits: Vec<u32>,
}

impl<D: Dim> Default for Block<D> {
    fn default() -> Self {
        Block {
            start: Vec::new(),
            pairs: Vec::new(),
            wall_start: Vec::new(),
            wall_pairs: Vec::new(),
            hits: Vec::new(),
        }
    }
}

impl<D: Dim> Block<D> {
    #[inline]
    pub fn fluid(&self, k: usize) -> &[Pair<D>] {
        &self.pairs[self.start[k] as usize..self.start[k + 1] as usize]
    }

    #[inline]
    pub fn walls(&self, k: usize) -> &[Pair<D>] {
        &self.wall_pairs[self.wall_start[k] as usize..self.wall_start[k + 1] as usize]
    }
}

/// Σ_j V∇W_ij + Σ_b Ψ_b∇W_ib and Σ_j |V∇W_ij|² of one particle, summed during the search
/// (DFSPH's factor α is made of them; the f32-rounded gradients of the lists, so they are the
/// sums a later pass over the lists would make, without that pass). WCSPH does not use them:
/// they cost three multiply-adds per pair on values already in registers, less than a second
/// compiled copy of the search would cost in code and tests.
///
/// `wall` is Σ_b Ψ_b∇W_ib alone: the walls do not move, so the solves' wall terms (the density
/// change v_i·Σ Ψ∇W and the push k_i·Σ Ψ∇W) need only this sum, not a walk of the wall pairs.
/// It is summed by `sum_pairs` over the same pairs, as the solves used to: the same bits.
#[derive(Debug, Clone, Copy)]
pub struct GradSums<D: Dim> {
    pub sum: D::V,
    pub sq: f64,
    pub wall: D::V,
}

impl<D: Dim> Default for GradSums<D> {
    fn default() -> Self {
        GradSums {
            sum: D::V::ZERO,
            sq: 0.0,
            wall: D::V::ZERO,
        }
    }
}

#[derive(Debug, Clone)]
pub struct Neighbours<D: Dim> {
    pub blocks: Vec<Block<D>>,
    /// Fluid–fluid pairs in the lists (each pair twice), for the work counters.
    pub pairs: u64,
}

impl<D: Dim> Default for Neighbours<D> {
    fn default() -> Self {
        Neighbours {
            blocks: Vec::new(),
            pairs: 0,
        }
    }
}

impl<D: Dim> Neighbours<D> {
    /// The block holding particle `first` (a multiple of `CHUNK`).
    #[inline]
    pub fn block(&self, first: usize) -> &Block<D> {
        &self.blocks[first / CHUNK]
    }

    /// Search `pos` (sorted into `grid`) and the walls; writes each particle's density ratio
    /// ρ/ρ0 = Σ_j V·W_ij (itself included) + Σ_b Ψ_b·W_ib into `ratio` and its gradient sums
    /// into `grads`.
    #[allow(clippy::too_many_arguments)]
    pub fn build<P: KernelPair>(
        &mut self,
        p: &Params<D>,
        grid: &Grid,
        pos: &[D::V],
        walls: &Boundary<D>,
        ratio: &mut [f64],
        grads: &mut [GradSums<D>],
        exec: Exec,
    ) {
        let n = pos.len();
        self.blocks.resize_with(n.div_ceil(CHUNK), Block::default);
        type Out<'a, D> = (&'a mut Block<D>, (&'a mut [f64], &'a mut [GradSums<D>]));
        let fill = |(b, (block, (ratio, grads))): (usize, Out<D>)| {
            fill_block::<D, P>(block, b * CHUNK, p, grid, pos, walls, ratio, grads)
        };
        let pairs: u64 = if exec.parallel {
            self.blocks
                .par_iter_mut()
                .zip(ratio.par_chunks_mut(CHUNK).zip(grads.par_chunks_mut(CHUNK)))
                .enumerate()
                .map(fill)
                .sum()
        } else {
            self.blocks
                .iter_mut()
                .zip(ratio.chunks_mut(CHUNK).zip(grads.chunks_mut(CHUNK)))
                .enumerate()
                .map(fill)
                .sum()
        };
        self.pairs = pairs;
    }
}

#[allow(clippy::too_many_arguments)]
fn fill_block<D: Dim, P: KernelPair>(
    block: &mut Block<D>,
    first: usize,
    p: &Params<D>,
    grid: &Grid,
    pos: &[D::V],
    walls: &Boundary<D>,
    ratio: &mut [f64],
    grads: &mut [GradSums<D>],
) -> u64 {
    let (k, volume, domain) = (&p.kernels, p.volume, &p.domain);
    let self_w = P::density(k, 0.0, 0.0);
    block.start.clear();
    block.pairs.clear();
    block.wall_start.clear();
    block.wall_pairs.clear();
    block.start.push(0);
    block.wall_start.push(0);
    for (i, (rho, gs)) in (first..).zip(ratio.iter_mut().zip(grads.iter_mut())) {
        let xi = pos[i];
        let mut sum = 0.0;
        let (mut gsum, mut gsq) = (D::V::ZERO, 0.0);
        // Two passes: the distance test over each stencil run first, writing every candidate
        // and advancing past it only if it is within h (no branch: about half the candidates
        // are, so a branch there was mispredicted on every other one), then the kernels over
        // the hits alone. Hits keep the stencil order, so the sums are those of one pass.
        let hits = &mut block.hits;
        let mut n = 0;
        grid.for_each_run::<D>(xi, |run| {
            if hits.len() < n + run.len() {
                hits.resize(n + run.len(), 0);
            }
            for slot in run {
                let r2 = (xi - pos[slot]).length_squared();
                hits[n] = slot as u32;
                n += usize::from(r2 < k.h2 && slot != i);
            }
        });
        // `extend` over a slice: one capacity check, not one per push.
        block.pairs.extend(hits[..n].iter().map(|&j| {
            let j = j as usize;
            let d = xi - pos[j];
            let r2 = d.length_squared();
            let r = r2.sqrt();
            sum += P::density(k, r2, r);
            let pair = Pair::<D>::new(j, P::grad(k, d, r));
            let g = pair.grad() * volume;
            gsum += g;
            gsq += g.length_squared();
            pair
        }));
        let mut wall_sum = 0.0;
        let wall_first = block.wall_pairs.len();
        if !walls.is_empty() && near_wall(xi, domain, D::N, k.h) {
            walls.grid.for_each_candidate::<D>(xi, |b| {
                let d = xi - walls.pos[b];
                let r2 = d.length_squared();
                if r2 < k.h2 {
                    let r = r2.sqrt();
                    wall_sum += walls.volume[b] * P::density(k, r2, r);
                    let pair = Pair::<D>::new(b, P::grad(k, d, r));
                    gsum += pair.grad() * walls.volume[b];
                    block.wall_pairs.push(pair);
                }
            });
        }
        *rho = volume * (sum + self_w) + wall_sum;
        let wall = sum_pairs(&block.wall_pairs[wall_first..], |q| {
            q.grad() * walls.volume[q.index()]
        });
        *gs = GradSums {
            sum: gsum,
            sq: gsq,
            wall,
        };
        block.start.push(block.pairs.len() as u32);
        block.wall_start.push(block.wall_pairs.len() as u32);
    }
    block.pairs.len() as u64
}
