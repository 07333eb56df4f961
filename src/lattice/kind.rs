//! The three lattices, in integer "lattice units".
//!
//! CC points are all of Z³ (one unit = one cube side a). BCC and FCC use doubled
//! coordinates (one unit = a/2) so that every point is an integer triple:
//! BCC points have p_x ≡ p_y ≡ p_z (mod 2), FCC points have p_x + p_y + p_z even.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

use super::LatticeError;

/// Which lattice a volume is sampled on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LatticeKind {
    /// Simple cubic: Voronoi cell a cube, 6 face neighbours.
    Cc,
    /// Body-centred cubic: Voronoi cell a truncated octahedron, 14 face neighbours.
    Bcc,
    /// Face-centred cubic: Voronoi cell a rhombic dodecahedron, 12 face neighbours.
    Fcc,
}

const CC_FACES: [[i64; 3]; 6] = [
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
];

const BCC_FACES: [[i64; 3]; 14] = [
    [2, 0, 0],
    [-2, 0, 0],
    [0, 2, 0],
    [0, -2, 0],
    [0, 0, 2],
    [0, 0, -2],
    [1, 1, 1],
    [-1, -1, -1],
    [1, 1, -1],
    [-1, -1, 1],
    [1, -1, 1],
    [-1, 1, -1],
    [-1, 1, 1],
    [1, -1, -1],
];

const FCC_FACES: [[i64; 3]; 12] = [
    [1, 1, 0],
    [-1, -1, 0],
    [1, -1, 0],
    [-1, 1, 0],
    [1, 0, 1],
    [-1, 0, -1],
    [1, 0, -1],
    [-1, 0, 1],
    [0, 1, 1],
    [0, -1, -1],
    [0, 1, -1],
    [0, -1, 1],
];

/// Coset offsets of the lattice relative to the cubic sub-lattice it is stored as:
/// CC is Z³ itself, BCC is (2Z)³ plus two offsets, FCC (2Z)³ plus four.
const CC_COSETS: [[i64; 3]; 1] = [[0, 0, 0]];
const BCC_COSETS: [[i64; 3]; 2] = [[0, 0, 0], [1, 1, 1]];
const FCC_COSETS: [[i64; 3]; 4] = [[0, 0, 0], [1, 1, 0], [1, 0, 1], [0, 1, 1]];

impl LatticeKind {
    /// All kinds, in a fixed order.
    pub const ALL: [LatticeKind; 3] = [LatticeKind::Cc, LatticeKind::Bcc, LatticeKind::Fcc];

    /// The face neighbour offsets, which are also the (unnormalised) Voronoi face normals:
    /// the face between p and p + n lies in the plane x·n = p·n + |n|²/2.
    /// Opposite faces are adjacent in the list (index i and i ^ 1).
    pub fn faces(self) -> &'static [[i64; 3]] {
        match self {
            LatticeKind::Cc => &CC_FACES,
            LatticeKind::Bcc => &BCC_FACES,
            LatticeKind::Fcc => &FCC_FACES,
        }
    }

    /// Offsets of the cubic sub-grids the lattice is stored as (see `LatticeLayout`).
    pub fn cosets(self) -> &'static [[i64; 3]] {
        match self {
            LatticeKind::Cc => &CC_COSETS,
            LatticeKind::Bcc => &BCC_COSETS,
            LatticeKind::Fcc => &FCC_COSETS,
        }
    }

    /// Stride of the cubic sub-grids in lattice units (1 for CC, 2 for BCC and FCC).
    pub fn coset_stride(self) -> i64 {
        match self {
            LatticeKind::Cc => 1,
            LatticeKind::Bcc | LatticeKind::Fcc => 2,
        }
    }

    /// Samples per cube of side a: 1, 2 or 4.
    pub fn samples_per_cube(self) -> usize {
        self.cosets().len()
    }

    /// One lattice unit as a fraction of the cube side a.
    pub fn unit(self) -> f64 {
        1.0 / self.coset_stride() as f64
    }

    /// Whether an integer triple is a point of this lattice.
    pub fn contains(self, p: [i64; 3]) -> bool {
        match self {
            LatticeKind::Cc => true,
            // Parities by masks: `% 2` on signed integers costs more and this runs per
            // tracer step.
            LatticeKind::Bcc => (p[0] ^ p[1]) & 1 == 0 && (p[1] ^ p[2]) & 1 == 0,
            LatticeKind::Fcc => (p[0] ^ p[1] ^ p[2]) & 1 == 0,
        }
    }

    /// Index of the coset (sub-grid) holding lattice point `p`.
    pub fn coset_of(self, p: [i64; 3]) -> usize {
        match self {
            LatticeKind::Cc => 0,
            LatticeKind::Bcc => (p[0] & 1) as usize,
            // Cosets by the parities of x and y: (0,0) → 0, (1,1) → 1, (1,0) → 2, (0,1) → 3.
            LatticeKind::Fcc => [0, 3, 2, 1][(((p[0] & 1) << 1) | (p[1] & 1)) as usize],
        }
    }

    /// Spacing, in units of x·n, of the parallel planes that hold the faces with normal n.
    /// A segment Δ crosses at most |Δ·n| / spacing + 1 of them: the walk's step bound.
    pub fn face_plane_spacing(self, n: [i64; 3]) -> f64 {
        match self {
            LatticeKind::Bcc if n.iter().filter(|&&c| c != 0).count() == 1 => 2.0,
            _ => 1.0,
        }
    }

    /// Number of direction cones (8, 24, 20).
    pub fn cone_count(self) -> usize {
        match self {
            LatticeKind::Cc => 8,
            LatticeKind::Bcc => 24,
            LatticeKind::Fcc => 20,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            LatticeKind::Cc => "cc",
            LatticeKind::Bcc => "bcc",
            LatticeKind::Fcc => "fcc",
        }
    }
}

impl fmt::Display for LatticeKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for LatticeKind {
    type Err = LatticeError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "cc" => Ok(LatticeKind::Cc),
            "bcc" => Ok(LatticeKind::Bcc),
            "fcc" => Ok(LatticeKind::Fcc),
            _ => Err(LatticeError::UnknownKind(s.to_string())),
        }
    }
}
