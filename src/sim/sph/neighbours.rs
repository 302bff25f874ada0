//! Neighbour lists, built once per step: for each fluid particle, its fluid neighbours within h
//! and the kernel gradient towards each, and its wall neighbours with theirs; the density falls
//! out of the same search. Every later pass of the step (α, the solves' density changes and
//! pressure accelerations, viscosity) walks these lists instead of the grid, with no distance
//! test and no kernel evaluation.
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

/// One block's lists: particle `first + k` has fluid neighbours `start[k]..start[k + 1]` and
/// wall neighbours `wall_start[k]..wall_start[k + 1]`.
#[derive(Debug, Clone, Default)]
pub struct Block {
    pub start: Vec<u32>,
    pub j: Vec<u32>,
    /// ∇W(x_i − x_j).
    pub grad: Vec<DVec2>,
    pub wall_start: Vec<u32>,
    pub wall: Vec<u32>,
    pub wall_grad: Vec<DVec2>,
}

impl Block {
    #[inline]
    pub fn fluid(&self, k: usize) -> std::ops::Range<usize> {
        self.start[k] as usize..self.start[k + 1] as usize
    }

    #[inline]
    pub fn walls(&self, k: usize) -> std::ops::Range<usize> {
        self.wall_start[k] as usize..self.wall_start[k + 1] as usize
    }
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
    /// ρ/ρ0 = Σ_j V·W_ij (itself included) + Σ_b Ψ_b·W_ib into `ratio`.
    pub fn build<P: KernelPair>(
        &mut self,
        p: &Params,
        grid: &Grid,
        pos: &[DVec2],
        walls: &Boundary,
        ratio: &mut [f64],
        exec: Exec,
    ) {
        let n = pos.len();
        self.blocks.resize_with(n.div_ceil(CHUNK), Block::default);
        let fill = |(b, (block, ratio)): (usize, (&mut Block, &mut [f64]))| {
            fill_block::<P>(block, b * CHUNK, p, grid, pos, walls, ratio)
        };
        let pairs: u64 = if exec.parallel {
            self.blocks
                .par_iter_mut()
                .zip(ratio.par_chunks_mut(CHUNK))
                .enumerate()
                .map(fill)
                .sum()
        } else {
            self.blocks
                .iter_mut()
                .zip(ratio.chunks_mut(CHUNK))
                .enumerate()
                .map(fill)
                .sum()
        };
        self.pairs = pairs;
    }
}

fn fill_block<P: KernelPair>(
    block: &mut Block,
    first: usize,
    p: &Params,
    grid: &Grid,
    pos: &[DVec2],
    walls: &Boundary,
    ratio: &mut [f64],
) -> u64 {
    let (k, volume, domain) = (&p.kernels, p.volume, p.domain);
    let self_w = P::density(k, 0.0, 0.0);
    block.start.clear();
    block.j.clear();
    block.grad.clear();
    block.wall_start.clear();
    block.wall.clear();
    block.wall_grad.clear();
    block.start.push(0);
    block.wall_start.push(0);
    for (i, rho) in (first..).zip(ratio.iter_mut()) {
        let xi = pos[i];
        let mut sum = 0.0;
        grid.for_each_candidate(xi, |j| {
            let d = xi - pos[j];
            let r2 = d.length_squared();
            if r2 < k.h2 && j != i {
                let r = r2.sqrt();
                sum += P::density(k, r2, r);
                block.j.push(j as u32);
                block.grad.push(P::grad(k, d, r));
            }
        });
        let mut wall_sum = 0.0;
        if !walls.is_empty() && near_wall(xi, domain, k.h) {
            walls.grid.for_each_candidate(xi, |b| {
                let d = xi - walls.pos[b];
                let r2 = d.length_squared();
                if r2 < k.h2 {
                    let r = r2.sqrt();
                    wall_sum += walls.volume[b] * P::density(k, r2, r);
                    block.wall.push(b as u32);
                    block.wall_grad.push(P::grad(k, d, r));
                }
            });
        }
        *rho = volume * (sum + self_w) + wall_sum;
        block.start.push(block.j.len() as u32);
        block.wall_start.push(block.wall.len() as u32);
    }
    block.j.len() as u64
}
