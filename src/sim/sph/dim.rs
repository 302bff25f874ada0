//! The dimension the SPH core runs in, as a type: `D2` (the thesis's x–y plane) or `D3`. Every
//! module of the core is generic over it, so one source serves both in one binary (the
//! scene's `domain` picks one at run time); what differs between them is here: the vector
//! type, the kernels' normalisations, Morris's 2(d + 2), the cells' diagonal, and how lattices
//! and grid cells are walked.
//!
//! Indices and coordinates cross this seam as three numbers with the third fixed (0, or one
//! cell) in 2D, so a 2D run computes exactly what it did before the core was generic: the same
//! expressions in the same order, and the grid's cell `(cz·ny + cy)·nx + cx` is `cy·nx + cx`.

use std::f64::consts::PI;
use std::fmt::Debug;
use std::iter::Sum;
use std::ops::{Add, AddAssign, Index, IndexMut, Mul, Neg, Sub, SubAssign};

use glam::{DVec2, DVec3};
use serde::Serialize;

use crate::measure::Vectors;
use serde::de::DeserializeOwned;

/// glam's 2D and 3D vectors, as far as the core uses them.
pub trait Vector:
    Copy
    + Default
    + PartialEq
    + Debug
    + Send
    + Sync
    + Serialize
    + DeserializeOwned
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<f64, Output = Self>
    + Mul<Self, Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + Index<usize, Output = f64>
    + IndexMut<usize>
    + Sum
    + 'static
{
    const ZERO: Self;
    fn dot(self, other: Self) -> f64;
    fn length_squared(self) -> f64;
    fn length(self) -> f64;
    fn is_finite(self) -> bool;
    /// x + y (+ z): a dot product whose halves were summed apart.
    fn component_sum(self) -> f64;
}

impl Vector for DVec2 {
    const ZERO: Self = DVec2::ZERO;
    #[inline(always)]
    fn dot(self, other: Self) -> f64 {
        DVec2::dot(self, other)
    }
    #[inline(always)]
    fn length_squared(self) -> f64 {
        DVec2::length_squared(self)
    }
    #[inline(always)]
    fn length(self) -> f64 {
        DVec2::length(self)
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        DVec2::is_finite(self)
    }
    #[inline(always)]
    fn component_sum(self) -> f64 {
        self.x + self.y
    }
}

impl Vector for DVec3 {
    const ZERO: Self = DVec3::ZERO;
    #[inline(always)]
    fn dot(self, other: Self) -> f64 {
        DVec3::dot(self, other)
    }
    #[inline(always)]
    fn length_squared(self) -> f64 {
        DVec3::length_squared(self)
    }
    #[inline(always)]
    fn length(self) -> f64 {
        DVec3::length(self)
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        DVec3::is_finite(self)
    }
    #[inline(always)]
    fn component_sum(self) -> f64 {
        self.x + self.y + self.z
    }
}

/// The kernels' normalisations for one support radius h (see `kernels`).
#[derive(Debug, Clone, Copy)]
pub struct KernelConstants {
    pub poly6: f64,
    pub spiky: f64,
    pub spiky_grad: f64,
    pub wendland: f64,
    pub wendland_grad: f64,
    pub visc_lap: f64,
}

pub trait Dim: Copy + Clone + Debug + Default + PartialEq + Send + Sync + 'static {
    /// 2 or 3.
    const N: usize;
    type V: Vector;
    /// A kernel gradient as the neighbour lists store it (f32 components).
    type Packed: Copy + Default + Debug + Send + Sync;
    /// 2(d + 2), Morris's viscosity constant.
    const MORRIS: f64;
    /// The diagonal of a unit cell, √d.
    const CELL_DIAGONAL: f64;

    fn pack(v: Self::V) -> Self::Packed;
    fn unpack(p: Self::Packed) -> Self::V;
    fn kernel_constants(h: f64) -> KernelConstants;
    /// The vector of the first `N` of three coordinates.
    fn from_xyz(c: [f64; 3]) -> Self::V;
    /// Three coordinates, z = 0 in 2D.
    fn xyz(v: Self::V) -> [f64; 3];
    /// The same in f32, for drawing.
    fn xyz32(v: Self::V) -> [f32; 3] {
        Self::xyz(v).map(|x| x as f32)
    }
    /// Vectors for the diagnostics sinks, which know no dimension type.
    fn vectors(v: &[Self::V]) -> Vectors<'_>;
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct D2;

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct D3;

impl Dim for D2 {
    const N: usize = 2;
    type V = DVec2;
    type Packed = [f32; 2];
    const MORRIS: f64 = 8.0;
    const CELL_DIAGONAL: f64 = std::f64::consts::SQRT_2;

    #[inline(always)]
    fn pack(v: DVec2) -> [f32; 2] {
        [v.x as f32, v.y as f32]
    }
    #[inline(always)]
    fn unpack(p: [f32; 2]) -> DVec2 {
        DVec2::new(p[0] as f64, p[1] as f64)
    }
    /// Müller et al.'s 2D constants and Wendland's 7/(πh²) (`../shared/reference/sph.md`).
    fn kernel_constants(h: f64) -> KernelConstants {
        KernelConstants {
            poly6: 4.0 / (PI * h.powi(8)),
            spiky: 10.0 / (PI * h.powi(5)),
            wendland: 7.0 / (PI * h * h),
            wendland_grad: -140.0 / (PI * h.powi(4)),
            spiky_grad: -30.0 / (PI * h.powi(5)),
            visc_lap: 40.0 / (PI * h.powi(5)),
        }
    }
    #[inline(always)]
    fn from_xyz(c: [f64; 3]) -> DVec2 {
        DVec2::new(c[0], c[1])
    }
    #[inline(always)]
    fn xyz(v: DVec2) -> [f64; 3] {
        [v.x, v.y, 0.0]
    }
    fn vectors(v: &[DVec2]) -> Vectors<'_> {
        Vectors::D2(v)
    }
}

impl Dim for D3 {
    const N: usize = 3;
    type V = DVec3;
    type Packed = [f32; 3];
    const MORRIS: f64 = 10.0;
    const CELL_DIAGONAL: f64 = 1.732_050_807_568_877_2;

    #[inline(always)]
    fn pack(v: DVec3) -> [f32; 3] {
        [v.x as f32, v.y as f32, v.z as f32]
    }
    #[inline(always)]
    fn unpack(p: [f32; 3]) -> DVec3 {
        DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
    }
    /// Müller et al.'s 3D constants (poly6 315/(64πh⁹), spiky 15/(πh⁶), its gradient
    /// 45/(πh⁶), the viscosity Laplacian 45/(πh⁶)) and Wendland's 21/(2πh³); the gradient is
    /// σ·(−20/h²)·(1 − q)³·d as in 2D.
    fn kernel_constants(h: f64) -> KernelConstants {
        KernelConstants {
            poly6: 315.0 / (64.0 * PI * h.powi(9)),
            spiky: 15.0 / (PI * h.powi(6)),
            wendland: 21.0 / (2.0 * PI * h.powi(3)),
            wendland_grad: -210.0 / (PI * h.powi(5)),
            spiky_grad: -45.0 / (PI * h.powi(6)),
            visc_lap: 45.0 / (PI * h.powi(6)),
        }
    }
    #[inline(always)]
    fn from_xyz(c: [f64; 3]) -> DVec3 {
        DVec3::from_array(c)
    }
    #[inline(always)]
    fn xyz(v: DVec3) -> [f64; 3] {
        v.to_array()
    }
    fn vectors(v: &[DVec3]) -> Vectors<'_> {
        Vectors::D3(v)
    }
}

/// An axis-aligned box of the core's dimension.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb<V> {
    pub min: V,
    pub max: V,
}

impl<V: Vector> Aabb<V> {
    /// Whether `p` lies inside or on the box.
    #[inline]
    pub fn contains<D: Dim<V = V>>(&self, p: V) -> bool {
        (0..D::N).all(|a| p[a] >= self.min[a] && p[a] <= self.max[a])
    }
}

/// Every point of an `n[0] × n[1] × n[2]` lattice, x fastest, then y, then z (`n[2]` is 1 in
/// 2D): `f(i, j, k)`.
#[inline]
pub fn for_each_lattice_point(n: [usize; 3], mut f: impl FnMut(usize, usize, usize)) {
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                f(i, j, k);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cell_diagonals_are_the_square_roots() {
        assert_eq!(D2::CELL_DIAGONAL, 2f64.sqrt());
        assert_eq!(D3::CELL_DIAGONAL, 3f64.sqrt());
    }

    #[test]
    fn packing_keeps_f32_components() {
        let v = DVec3::new(0.1, -2.5, 1e-3);
        let back = D3::unpack(D3::pack(v));
        assert_eq!(back, DVec3::new(0.1f32 as f64, -2.5, 1e-3f32 as f64));
        assert_eq!(D2::xyz(DVec2::new(1.0, 2.0)), [1.0, 2.0, 0.0]);
        assert_eq!(D3::from_xyz([1.0, 2.0, 3.0]), DVec3::new(1.0, 2.0, 3.0));
    }
}
