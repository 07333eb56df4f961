use crate::lattice::{LatticeGrid, LatticeLayout};

/// Object membership of every lattice sample: object = value ≥ iso. Points outside the
/// lattice box are non-object (CONTRACT.md: an object touching the border is closed by it).
/// One byte per sample, so the tracer's test is one load.
#[derive(Debug, Clone)]
pub struct Classification {
    grid: LatticeGrid<bool>,
}

impl Classification {
    pub fn from_values(values: &LatticeGrid<f32>, iso: f64) -> Self {
        use rayon::prelude::*;
        let flags = values
            .data()
            .par_iter()
            .with_min_len(1 << 14)
            .map(|&v| v as f64 >= iso)
            .collect();
        let grid = LatticeGrid::from_vec(values.layout().clone(), flags)
            .expect("one flag per sample by construction");
        Classification { grid }
    }

    pub fn from_grid(grid: LatticeGrid<bool>) -> Self {
        Classification { grid }
    }

    pub fn layout(&self) -> &LatticeLayout {
        self.grid.layout()
    }

    pub fn grid(&self) -> &LatticeGrid<bool> {
        &self.grid
    }

    /// Whether lattice point p is an object sample (false outside the box).
    #[inline]
    pub fn is_object(&self, p: [i64; 3]) -> bool {
        self.grid.get(p).copied().unwrap_or(false)
    }

    pub fn object_count(&self) -> usize {
        self.grid.data().iter().filter(|&&b| b).count()
    }
}
