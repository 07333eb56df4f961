//! The box splines of BCC and FCC, by their directions in lattice units (doubled
//! coordinates: BCC cube side 2, FCC cube side 2).

use std::sync::OnceLock;

use crate::lattice::LatticeKind;

use super::table::BoxSplineTable;

/// A box-spline reconstruction filter and the lattice it belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BoxFilter {
    /// BCC, the four principal directions (±1, ±1, 1): C0 piecewise linear (Entezari, Van
    /// De Ville, Möller 2008).
    BccLinear,
    /// BCC, each principal direction twice: C2 quintic (the same paper).
    BccQuintic,
    /// FCC, the six nearest-neighbour directions (1, ±1, 0) and permutations: C1 cubic
    /// (Kim, Entezari, Peters 2008).
    FccSix,
}

const BCC_PRINCIPAL: [[i64; 3]; 4] = [[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]];
const BCC_GENERATORS: [[i64; 3]; 4] = [[2, 0, 0], [0, 2, 0], [0, 0, 2], [1, 1, 1]];
const FCC_NEIGHBOURS: [[i64; 3]; 6] = [
    [1, 1, 0],
    [1, -1, 0],
    [1, 0, 1],
    [1, 0, -1],
    [0, 1, 1],
    [0, 1, -1],
];
const FCC_GENERATORS: [[i64; 3]; 3] = [[1, 1, 0], [1, 0, 1], [0, 1, 1]];

impl BoxFilter {
    pub const ALL: [BoxFilter; 3] = [
        BoxFilter::BccLinear,
        BoxFilter::BccQuintic,
        BoxFilter::FccSix,
    ];

    pub fn lattice(self) -> LatticeKind {
        match self {
            BoxFilter::BccLinear | BoxFilter::BccQuintic => LatticeKind::Bcc,
            BoxFilter::FccSix => LatticeKind::Fcc,
        }
    }

    /// Polynomial degree of the pieces: directions − 3.
    pub fn degree(self) -> usize {
        self.directions().len() - 3
    }

    pub(super) fn directions(self) -> Vec<[i64; 3]> {
        match self {
            BoxFilter::BccLinear => BCC_PRINCIPAL.to_vec(),
            BoxFilter::BccQuintic => [BCC_PRINCIPAL, BCC_PRINCIPAL].concat(),
            BoxFilter::FccSix => FCC_NEIGHBOURS.to_vec(),
        }
    }

    pub(super) fn generators(self) -> &'static [[i64; 3]] {
        match self {
            BoxFilter::BccLinear | BoxFilter::BccQuintic => &BCC_GENERATORS,
            BoxFilter::FccSix => &FCC_GENERATORS,
        }
    }

    /// Volume per lattice point in lattice units³ (a Voronoi cell): a box spline of this
    /// integral has shifts summing to 1.
    fn cell_volume(self) -> f64 {
        match self.lattice() {
            LatticeKind::Bcc => 4.0,
            _ => 2.0,
        }
    }

    /// The filter's piecewise-polynomial table, built once per process.
    pub(super) fn table(self) -> &'static Result<BoxSplineTable, String> {
        static TABLES: [OnceLock<Result<BoxSplineTable, String>>; 3] =
            [OnceLock::new(), OnceLock::new(), OnceLock::new()];
        TABLES[self as usize].get_or_init(|| {
            BoxSplineTable::build(&self.directions(), self.generators(), self.cell_volume())
        })
    }
}
