//! Affine maps of 3-space: where a volume's world sits in a scanner's patient space, and
//! back. A 3×3 linear part (rows) and a translation, applied as x ↦ L·x + t.

use serde::{Deserialize, Serialize};

use super::{add, dot};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Affine {
    /// Rows of the linear part.
    pub linear: [[f64; 3]; 3],
    pub translation: [f64; 3],
}

impl Default for Affine {
    fn default() -> Self {
        Affine::IDENTITY
    }
}

impl Affine {
    pub const IDENTITY: Affine = Affine {
        linear: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0; 3],
    };

    /// The map whose linear part has `columns` as its columns (the images of the axes).
    pub fn from_columns(columns: [[f64; 3]; 3], translation: [f64; 3]) -> Affine {
        let linear = [0, 1, 2].map(|r| [0, 1, 2].map(|c| columns[c][r]));
        Affine {
            linear,
            translation,
        }
    }

    /// The map of a row-major 4×4 matrix whose last row is (0, 0, 0, 1).
    pub fn from_rows4(m: [[f64; 4]; 4]) -> Option<Affine> {
        (m[3] == [0.0, 0.0, 0.0, 1.0]).then(|| Affine {
            linear: [0, 1, 2].map(|r| [m[r][0], m[r][1], m[r][2]]),
            translation: [m[0][3], m[1][3], m[2][3]],
        })
    }

    /// The row-major 4×4 matrix of the map.
    pub fn rows4(&self) -> [[f64; 4]; 4] {
        let l = &self.linear;
        let t = self.translation;
        [
            [l[0][0], l[0][1], l[0][2], t[0]],
            [l[1][0], l[1][1], l[1][2], t[1]],
            [l[2][0], l[2][1], l[2][2], t[2]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    }

    pub fn apply_point(&self, x: [f64; 3]) -> [f64; 3] {
        add(self.apply_vector(x), self.translation)
    }

    /// The linear part alone: directions and offsets.
    pub fn apply_vector(&self, v: [f64; 3]) -> [f64; 3] {
        self.linear.map(|row| dot(row, v))
    }

    /// self ∘ other: `other` first.
    pub fn then_after(&self, other: &Affine) -> Affine {
        let linear = [0, 1, 2].map(|r| {
            [0, 1, 2].map(|c| (0..3).map(|k| self.linear[r][k] * other.linear[k][c]).sum())
        });
        Affine {
            linear,
            translation: self.apply_point(other.translation),
        }
    }

    pub fn determinant(&self) -> f64 {
        let m = &self.linear;
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    }

    /// The inverse map, or None when the linear part is singular or not finite.
    pub fn inverse(&self) -> Option<Affine> {
        let det = self.determinant();
        let m = &self.linear;
        let scale = m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
        if !(det.is_finite() && scale > 0.0 && det.abs() > 1e-12 * scale * scale * scale) {
            return None;
        }
        // The adjugate over the determinant.
        let cof = |r0: usize, r1: usize, c0: usize, c1: usize| {
            m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
        };
        let linear = [
            [cof(1, 2, 1, 2), -cof(0, 2, 1, 2), cof(0, 1, 1, 2)],
            [-cof(1, 2, 0, 2), cof(0, 2, 0, 2), -cof(0, 1, 0, 2)],
            [cof(1, 2, 0, 1), -cof(0, 2, 0, 1), cof(0, 1, 0, 1)],
        ]
        .map(|row| row.map(|v| v / det));
        let inverse_linear = Affine {
            linear,
            translation: [0.0; 3],
        };
        let t = inverse_linear.apply_vector(self.translation);
        Some(Affine {
            linear,
            translation: t.map(|v| -v),
        })
    }

    /// Whether the linear part is orthogonal within `tolerance` (L·Lᵀ = I): a rotation,
    /// possibly with a reflection, that keeps lengths and angles.
    pub fn is_rigid(&self, tolerance: f64) -> bool {
        let l = &self.linear;
        (0..3).all(|r| {
            (0..3).all(|c| {
                let want = if r == c { 1.0 } else { 0.0 };
                (dot(l[r], l[c]) - want).abs() <= tolerance
            })
        })
    }

    pub fn is_finite(&self) -> bool {
        self.linear.iter().flatten().all(|v| v.is_finite())
            && self.translation.iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12)
    }

    #[test]
    fn an_oblique_map_and_its_inverse_undo_each_other() {
        let (c, s) = (0.6f64, 0.8f64);
        let m = Affine::from_columns(
            [[c * 2.0, s * 2.0, 0.0], [-s, c, 0.0], [0.0, 0.0, -3.0]],
            [10.0, -4.0, 7.5],
        );
        let inv = m.inverse().expect("invertible");
        for x in [[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [-5.0, 0.25, 9.0]] {
            assert!(close(inv.apply_point(m.apply_point(x)), x));
            assert!(close(m.then_after(&inv).apply_point(x), x));
        }
        assert!((m.determinant() - (-6.0)).abs() < 1e-12);
        assert_eq!(m.apply_vector([1.0, 0.0, 0.0]), [1.2, 1.6, 0.0]);
        assert_eq!(Affine::from_rows4(m.rows4()), Some(m));
        assert!(!m.is_rigid(1e-9));
        let turn = Affine::from_columns(
            [[0.6, 0.8, 0.0], [-0.8, 0.6, 0.0], [0.0, 0.0, -1.0]],
            [1.0; 3],
        );
        assert!(turn.is_rigid(1e-12) && turn.determinant() < 0.0);
    }

    #[test]
    fn a_singular_map_has_no_inverse() {
        let flat = Affine::from_columns(
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]],
            [0.0; 3],
        );
        assert_eq!(flat.inverse(), None);
        let mut bad = Affine::IDENTITY;
        bad.linear[0][0] = f64::NAN;
        assert_eq!(bad.inverse(), None);
        assert_eq!(Affine::from_rows4([[0.0; 4]; 4]), None);
    }
}
