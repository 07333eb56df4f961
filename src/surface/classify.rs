use crate::lattice::{LatticeGrid, LatticeLayout};

/// The object bit of a sample's flags: value ≥ iso.
pub const OBJECT: u8 = 1;
/// The band bit: the sample's cell touches an object surface face (set by the surface).
pub const BAND: u8 = 2;

/// Object membership of every lattice sample: object = value ≥ iso. Points outside the
/// lattice box are non-object (CONTRACT.md: an object touching the border is closed by it).
/// One byte per sample holding the object bit and the band bit, so the tracer learns both
/// with one load.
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

    /// Each sample's flags (`OBJECT`, `BAND`), in storage order.
    pub fn flags(&self) -> &[u8] {
        self.grid.data()
    }

    /// Bytes held: one per sample.
    pub fn bytes(&self) -> usize {
        self.grid.bytes()
    }

    /// Whether lattice point p is an object sample (false outside the box).
    #[inline]
    pub fn is_object(&self, p: [i64; 3]) -> bool {
        self.grid.get(p).is_some_and(|&f| f & OBJECT != 0)
    }

    /// The flags of lattice point p, None outside the box.
    #[inline]
    pub fn flags_at(&self, p: [i64; 3]) -> Option<u8> {
        self.grid.get(p).copied()
    }

    /// This classification over its box widened by one coset stride (the reach of a face
    /// neighbour), with the band bit of every given point set. The band's cells just
    /// outside the box then have flags too (non-object), so a tracer step learns both
    /// bits with one load wherever it is. The points must be samples or face neighbours
    /// of samples, as band cells are.
    pub fn widened_with_band(&self, points: impl Iterator<Item = [i64; 3]>) -> Classification {
        let old = self.grid.layout();
        let kind = old.kind();
        let s = kind.coset_stride();
        let layout = LatticeLayout::new(kind, old.lo().map(|c| c - s), old.hi().map(|c| c + s))
            .expect("a widened valid box is valid");
        let mut flags = vec![0u8; layout.len()];
        // Both layouts keep a coset's rows along x contiguous: copy row by row.
        let data = self.grid.data();
        for coset in old.cosets() {
            let [nx, ny, nz] = coset.dims;
            for k in 0..nz {
                for j in 0..ny {
                    let from = coset.base + (k * ny + j) * nx;
                    let first = [
                        coset.first[0],
                        coset.first[1] + s * j as i64,
                        coset.first[2] + s * k as i64,
                    ];
                    let to = layout
                        .index(first)
                        .expect("a sample lies in the widened box");
                    flags[to..to + nx].copy_from_slice(&data[from..from + nx]);
                }
            }
        }
        let mut outside = 0;
        for p in points {
            match layout.index(p) {
                Some(i) => flags[i] |= BAND,
                None => outside += 1,
            }
        }
        debug_assert_eq!(outside, 0, "band cells beyond a face neighbour of the box");
        Classification {
            grid: LatticeGrid::from_vec(layout, flags).expect("one flag per sample"),
        }
    }

    pub fn object_count(&self) -> usize {
        self.flags().iter().filter(|&&f| f & OBJECT != 0).count()
    }
}
