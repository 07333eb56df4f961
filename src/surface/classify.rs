use crate::lattice::{LatticeBits, LatticeGrid, LatticeLayout};

/// Object membership of every lattice sample: object = value ≥ iso. Points outside the
/// lattice box are non-object (CONTRACT.md: an object touching the border is closed by it).
/// One bit per sample, in rows with a clear margin (see `LatticeBits`).
#[derive(Debug, Clone)]
pub struct Classification {
    bits: LatticeBits,
}

impl Classification {
    pub fn from_values(values: &LatticeGrid<f32>, iso: f64) -> Self {
        let data = values.data();
        Classification {
            bits: LatticeBits::from_index_fn(values.layout().clone(), |i| {
                f64::from(data[i]) >= iso
            }),
        }
    }

    /// A classification from each sample's object bit.
    pub fn from_bits(bits: LatticeBits) -> Self {
        Classification { bits }
    }

    /// A classification from object flags.
    pub fn from_grid(grid: LatticeGrid<bool>) -> Self {
        let data = grid.data();
        Classification {
            bits: LatticeBits::from_index_fn(grid.layout().clone(), |i| data[i]),
        }
    }

    /// No object sample.
    pub fn empty(layout: &LatticeLayout) -> Self {
        Classification {
            bits: LatticeBits::zeros(layout.clone()),
        }
    }

    pub fn layout(&self) -> &LatticeLayout {
        self.bits.layout()
    }

    /// The object bits.
    pub fn bits(&self) -> &LatticeBits {
        &self.bits
    }

    /// Whether lattice point p is an object sample (false outside the box).
    #[inline]
    pub fn is_object(&self, p: [i64; 3]) -> bool {
        self.bits.get(p)
    }
}
