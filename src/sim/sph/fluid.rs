//! The fluid's particles: every per-particle quantity that lives from one step to the next, in
//! one serialisable struct, so a checkpoint is this struct and the solver's progress, whole.

use serde::{Deserialize, Serialize};

use super::dim::{Aabb, Dim, Vector};
use super::grid::Grid;
use crate::sim::StateError;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Fluid<D: Dim> {
    pub pos: Vec<D::V>,
    pub vel: Vec<D::V>,
    /// Density at the start of the last step, kg/m³.
    pub density: Vec<f64>,
    /// Pressure of the last step, Pa.
    pub pressure: Vec<f64>,
    /// DFSPH: the density solve's pressure as `k = ρ0·p/ρ²`, m²/s²; the next step starts from
    /// it (warm start).
    pub kappa: Vec<f64>,
    /// DFSPH: the divergence solve's velocity potential, m²/s (warm start).
    pub kappa_v: Vec<f64>,
}

impl<D: Dim> Default for Fluid<D> {
    fn default() -> Self {
        Fluid {
            pos: Vec::new(),
            vel: Vec::new(),
            density: Vec::new(),
            pressure: Vec::new(),
            kappa: Vec::new(),
            kappa_v: Vec::new(),
        }
    }
}

impl<D: Dim> Fluid<D> {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    pub fn push(&mut self, p: D::V, v: D::V, rest_density: f64) {
        self.pos.push(p);
        self.vel.push(v);
        self.density.push(rest_density);
        self.pressure.push(0.0);
        self.kappa.push(0.0);
        self.kappa_v.push(0.0);
    }

    /// Every array has one entry per particle (a restored state is checked with this).
    pub fn check_lengths(&self) -> Result<(), StateError> {
        let n = self.pos.len();
        let lens = [
            self.vel.len(),
            self.density.len(),
            self.pressure.len(),
            self.kappa.len(),
            self.kappa_v.len(),
        ];
        if lens != [n; 5] {
            return Err(StateError(
                "the saved SPH particle arrays have different lengths".into(),
            ));
        }
        Ok(())
    }

    /// Every value finite, every particle inside the box `d` (where the wall rules keep it), and
    /// every density positive (the solvers divide by it): a restored state is checked with this.
    pub fn check_values(&self, d: &Aabb<D::V>) -> Result<(), StateError> {
        let numbers: Vec<f64> = (D::xyz(d.min)[..D::N].iter())
            .chain(&D::xyz(d.max)[..D::N])
            .copied()
            .collect();
        let bad = |what: &str, i: usize| {
            Err(StateError(format!(
                "the saved SPH particle {i} has {what}; a run keeps every particle finite and inside sph.domain {numbers:?}"
            )))
        };
        let list = |v: D::V| D::xyz(v)[..D::N].to_vec();
        for (i, (x, v)) in self.pos.iter().zip(&self.vel).enumerate() {
            if !d.contains::<D>(*x) {
                return bad(&format!("the position {:?}, outside the box", list(*x)), i);
            }
            if !v.is_finite() {
                return bad(&format!("the velocity {:?}", list(*v)), i);
            }
        }
        if let Some(i) = self
            .density
            .iter()
            .position(|r| !(r.is_finite() && *r > 0.0))
        {
            return bad(&format!("the density {:?}", self.density[i]), i);
        }
        for a in [&self.pressure, &self.kappa, &self.kappa_v] {
            if let Some(i) = a.iter().position(|x| !x.is_finite()) {
                return bad(&format!("a pressure term {:?}", a[i]), i);
            }
        }
        Ok(())
    }

    /// Reorder every array into the grid's cell order (`scratch` is reused memory).
    pub fn reorder(&mut self, grid: &Grid, scratch: &mut Scratch<D>) {
        permute(&mut self.pos, grid, &mut scratch.vec);
        permute(&mut self.vel, grid, &mut scratch.vec);
        permute(&mut self.density, grid, &mut scratch.num);
        permute(&mut self.pressure, grid, &mut scratch.num);
        permute(&mut self.kappa, grid, &mut scratch.num);
        permute(&mut self.kappa_v, grid, &mut scratch.num);
    }
}

/// Spare arrays for `Fluid::reorder`.
#[derive(Debug, Clone)]
pub struct Scratch<D: Dim> {
    vec: Vec<D::V>,
    num: Vec<f64>,
}

impl<D: Dim> Default for Scratch<D> {
    fn default() -> Self {
        Scratch {
            vec: Vec::new(),
            num: Vec::new(),
        }
    }
}

fn permute<T: Copy + Default>(v: &mut Vec<T>, grid: &Grid, scratch: &mut Vec<T>) {
    scratch.clear();
    scratch.extend((0..v.len()).map(|k| v[grid.original(k)]));
    std::mem::swap(v, scratch);
}
