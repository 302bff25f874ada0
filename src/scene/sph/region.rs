//! A box as an `[sph]` table writes it (`domain`, each of `blocks`): four numbers for a 2D
//! scene, six for a 3D one. The number of the domain's numbers is the scene's dimension.

use serde::{Deserialize, Serialize};

/// `[x_min, y_min, x_max, y_max]` (2D) or `[x_min, y_min, z_min, x_max, y_max, z_max]` (3D), m.
/// In 2D the third coordinate of `min` and `max` is 0.
#[derive(Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<f64>", into = "Vec<f64>")]
pub struct SphBox {
    dims: usize,
    min: [f64; 3],
    max: [f64; 3],
}

impl SphBox {
    pub const fn d2(b: [f64; 4]) -> SphBox {
        SphBox {
            dims: 2,
            min: [b[0], b[1], 0.0],
            max: [b[2], b[3], 0.0],
        }
    }

    pub const fn d3(b: [f64; 6]) -> SphBox {
        SphBox {
            dims: 3,
            min: [b[0], b[1], b[2]],
            max: [b[3], b[4], b[5]],
        }
    }

    /// 2 or 3.
    pub fn dims(&self) -> usize {
        self.dims
    }

    pub fn min(&self) -> [f64; 3] {
        self.min
    }

    pub fn max(&self) -> [f64; 3] {
        self.max
    }

    /// Extent along each axis (0 along z in 2D).
    pub fn size(&self) -> [f64; 3] {
        std::array::from_fn(|a| self.max[a] - self.min[a])
    }

    /// The numbers as written.
    pub fn numbers(&self) -> Vec<f64> {
        let d = self.dims;
        self.min[..d]
            .iter()
            .chain(&self.max[..d])
            .copied()
            .collect()
    }

    /// The same box grown by `margin` on every side of its own axes.
    pub fn grown(&self, margin: f64) -> SphBox {
        let mut b = *self;
        for a in 0..self.dims {
            b.min[a] -= margin;
            b.max[a] += margin;
        }
        b
    }

    /// Every axis has max > min.
    pub fn is_proper(&self) -> bool {
        (0..self.dims).all(|a| self.max[a] > self.min[a])
    }

    /// `other` lies inside this box (faces may touch).
    pub fn holds(&self, other: &SphBox) -> bool {
        (0..self.dims).all(|a| other.min[a] >= self.min[a] && other.max[a] <= self.max[a])
    }

    /// `p` (its first `dims` coordinates) lies strictly inside.
    pub fn holds_point_inside(&self, p: &[f64]) -> bool {
        (0..self.dims).all(|a| {
            p.get(a)
                .is_some_and(|&x| x > self.min[a] && x < self.max[a])
        })
    }

    /// How the box is written, for messages: "[x_min, y_min, x_max, y_max]" or its 3D form.
    pub fn form(&self) -> &'static str {
        match self.dims {
            3 => "[x_min, y_min, z_min, x_max, y_max, z_max]",
            _ => "[x_min, y_min, x_max, y_max]",
        }
    }
}

impl std::fmt::Debug for SphBox {
    /// As the numbers' list, the way the file writes it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.numbers().fmt(f)
    }
}

impl TryFrom<Vec<f64>> for SphBox {
    type Error = String;

    fn try_from(v: Vec<f64>) -> Result<SphBox, String> {
        match v.len() {
            4 => Ok(SphBox::d2([v[0], v[1], v[2], v[3]])),
            6 => Ok(SphBox::d3([v[0], v[1], v[2], v[3], v[4], v[5]])),
            n => Err(format!(
                "a box has {n} numbers; it takes 4, [x_min, y_min, x_max, y_max] (a 2D scene), or 6, [x_min, y_min, z_min, x_max, y_max, z_max] (a 3D one)"
            )),
        }
    }
}

impl From<SphBox> for Vec<f64> {
    fn from(b: SphBox) -> Vec<f64> {
        b.numbers()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_reads_back_as_written_in_either_dimension() {
        for numbers in [
            vec![0.0, 0.1, 2.4, 0.8],
            vec![0.0, 0.1, -0.2, 2.4, 0.8, 0.3],
        ] {
            let b = SphBox::try_from(numbers.clone()).unwrap();
            assert_eq!(b.dims(), numbers.len() / 2);
            assert_eq!(Vec::from(b), numbers);
            assert_eq!(format!("{b:?}"), format!("{numbers:?}"));
        }
        let e = SphBox::try_from(vec![1.0; 5]).unwrap_err();
        assert!(e.contains("has 5 numbers; it takes 4"), "{e}");
        let b = SphBox::d3([0.0, 0.0, 0.0, 1.0, 1.0, 0.5]);
        assert!(b.holds(&SphBox::d3([0.1, 0.0, 0.0, 0.5, 0.5, 0.5])));
        assert!(!b.holds(&SphBox::d3([0.1, 0.0, 0.0, 0.5, 0.5, 0.6])));
        assert!(b.holds_point_inside(&[0.5, 0.5, 0.25]));
        assert!(!b.holds_point_inside(&[0.5, 0.5]));
        assert_eq!(b.grown(0.1).numbers(), [-0.1, -0.1, -0.1, 1.1, 1.1, 0.6]);
    }
}
