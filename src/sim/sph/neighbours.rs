//! Neighbour lists, built once per step: for each fluid particle, its fluid neighbours within h
//! and the kernel gradient towards each, and its wall neighbours with theirs; the density falls
//! out of the same search, and so do the gradient sums DFSPH's factor α is made of. Every later
//! pass of the step (the solves' density changes and pressure accelerations, viscosity) walks
//! these lists instead of the grid, with no distance test and no kernel evaluation.
//!
//! The lists are kept in blocks of `par::CHUNK` particles, one block per parallel task, each
//! with its own reused arrays: a block is filled by one task in particle order, so the lists
//! are the same for any thread count.

use glam::DVec2;
use rayon::prelude::*;

use super::boundary::{Boundary, near_wall};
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
/// stay antisymmetric and momentum is still kept; the sums are made in f64.
#[derive(Debug, Clone, Copy, Default)]
pub struct Pair {
    pub j: u32,
    g: [f32; 2],
}

impl Pair {
    #[inline]
    fn new(j: usize, grad: DVec2) -> Pair {
        Pair {
            j: j as u32,
            g: [grad.x as f32, grad.y as f32],
        }
    }

    #[inline(always)]
    pub fn index(&self) -> usize {
        self.j as usize
    }

    /// ∇W(x_i − x_j).
    #[inline(always)]
    pub fn grad(&self) -> DVec2 {
        DVec2::new(self.g[0] as f64, self.g[1] as f64)
    }
}

/// Σ f(pair) over `pairs`, in two interleaved partial sums (even and odd pairs) added at the
/// end. One running sum makes every pair wait for the previous addition (4 cycles), which
/// bounded the solver passes; two halve that chain. The order is fixed by the list, so the
/// result is the same on every run and thread count.
#[inline(always)]
pub fn sum_pairs(pairs: &[Pair], mut f: impl FnMut(&Pair) -> DVec2) -> DVec2 {
    let (mut even, mut odd) = (DVec2::ZERO, DVec2::ZERO);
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
#[derive(Debug, Clone, Default)]
pub struct Block {
    pub start: Vec<u32>,
    pub pairs: Vec<Pair>,
    pub wall_start: Vec<u32>,
    pub wall_pairs: Vec<Pair>,
    /// The search's scratch: one particle's candidates within h, in stencil order.
    hits: Vec<u32>,
}

impl Block {
    #[inline]
    pub fn fluid(&self, k: usize) -> &[Pair] {
        &self.pairs[self.start[k] as usize..self.start[k + 1] as usize]
    }

    #[inline]
    pub fn walls(&self, k: usize) -> &[Pair] {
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
#[derive(Debug, Clone, Copy, Default)]
pub struct GradSums {
    pub sum: DVec2,
    pub sq: f64,
    pub wall: DVec2,
}

#[derive(Debug, Clone, Default)]
pub struct Neighbours {
    pub blocks: Vec<Block>,
    /// Fluid–fluid pairs in the lists (each pair twice), for the work counters.
    pub pairs: u64,
}

impl Neighbours {
    /// The block holding particle `first` (a multiple of `CHUNK`).
    #[inline]
    pub fn block(&self, first: usize) -> &Block {
        &self.blocks[first / CHUNK]
    }

    /// Search `pos` (sorted into `grid`) and the walls; writes each particle's density ratio
    /// ρ/ρ0 = Σ_j V·W_ij (itself included) + Σ_b Ψ_b·W_ib into `ratio` and its gradient sums
    /// into `grads`.
    #[allow(clippy::too_many_arguments)]
    pub fn build<P: KernelPair>(
        &mut self,
        p: &Params,
        grid: &Grid,
        pos: &[DVec2],
        walls: &Boundary,
        ratio: &mut [f64],
        grads: &mut [GradSums],
        exec: Exec,
    ) {
        let n = pos.len();
        self.blocks.resize_with(n.div_ceil(CHUNK), Block::default);
        type Out<'a> = (&'a mut Block, (&'a mut [f64], &'a mut [GradSums]));
        let fill = |(b, (block, (ratio, grads))): (usize, Out)| {
            fill_block::<P>(block, b * CHUNK, p, grid, pos, walls, ratio, grads)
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
fn fill_block<P: KernelPair>(
    block: &mut Block,
    first: usize,
    p: &Params,
    grid: &Grid,
    pos: &[DVec2],
    walls: &Boundary,
    ratio: &mut [f64],
    grads: &mut [GradSums],
) -> u64 {
    let (k, volume, domain) = (&p.kernels, p.volume, p.domain);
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
        let (mut gsum, mut gsq) = (DVec2::ZERO, 0.0);
        // Two passes: the distance test over each stencil run first, writing every candidate
        // and advancing past it only if it is within h (no branch: about half the candidates
        // are, so a branch there was mispredicted on every other one), then the kernels over
        // the hits alone. Hits keep the stencil order, so the sums are those of one pass.
        let hits = &mut block.hits;
        let mut n = 0;
        grid.for_each_run(xi, |run| {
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
            let pair = Pair::new(j, P::grad(k, d, r));
            let g = pair.grad() * volume;
            gsum += g;
            gsq += g.length_squared();
            pair
        }));
        let mut wall_sum = 0.0;
        let wall_first = block.wall_pairs.len();
        if !walls.is_empty() && near_wall(xi, domain, k.h) {
            walls.grid.for_each_candidate(xi, |b| {
                let d = xi - walls.pos[b];
                let r2 = d.length_squared();
                if r2 < k.h2 {
                    let r = r2.sqrt();
                    wall_sum += walls.volume[b] * P::density(k, r2, r);
                    let pair = Pair::new(b, P::grad(k, d, r));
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
