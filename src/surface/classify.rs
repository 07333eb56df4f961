use crate::lattice::{LatticeGrid, LatticeLayout};

/// The object bit of a sample's flags: value ≥ iso.
pub const OBJECT: u8 = 1;

/// Object membership of every lattice sample: object = value ≥ iso. Points outside the
/// lattice box are non-object (CONTRACT.md: an object touching the border is closed by it).
/// One byte per sample holding the object bit.
#[derive(Debug, Clone)]
pub struct Classification {
    grid: LatticeGrid<u8>,
}

impl Classification {
    pub fn from_values(values: &LatticeGrid<f32>, iso: f64) -> Self {
        use rayon::prelude::*;
        let flags = values
            .data()
            .par_iter()
            .with_min_len(1 << 14)
            .map(|&v| (v as f64 >= iso) as u8)
            .collect();
        let grid = LatticeGrid::from_vec(values.layout().clone(), flags)
            .expect("one flag per sample by construction");
        Classification { grid }
    }

    /// A classification from each sample's flags (`OBJECT` where the value is ≥ iso).
    pub fn from_flags(grid: LatticeGrid<u8>) -> Self {
        Classification { grid }
    }

    /// A classification from object flags.
    pub fn from_grid(grid: LatticeGrid<bool>) -> Self {
        let layout = grid.layout().clone();
        let flags = grid.data().iter().map(|&b| b as u8).collect();
        Classification {
            grid: LatticeGrid::from_vec(layout, flags).expect("one flag per sample"),
        }
    }

    pub fn layout(&self) -> &LatticeLayout {
        self.grid.layout()
    }

    /// Each sample's flags (`OBJECT`), in storage order.
    pub fn flags(&self) -> &[u8] {
        self.grid.data()
    }

    /// Whether lattice point p is an object sample (false outside the box).
    #[inline]
    pub fn is_object(&self, p: [i64; 3]) -> bool {
        self.grid.get(p).is_some_and(|&f| f & OBJECT != 0)
    }
}
