use crate::geometry::Affine;

/// A scalar volume on a cubic grid: sample (i, j, k) at world (i·sx, j·sy, k·sz), stored
/// x fastest, then y, then z. Values are f32 whatever the file's type.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicVolume {
    pub dims: [usize; 3],
    pub spacing: [f64; 3],
    pub data: Vec<f32>,
    /// From the world to the scanner's RAS space (mm), as the file placed its samples: the
    /// identity for data that names no scanner space.
    pub to_scanner: Affine,
}

impl CubicVolume {
    /// Samples with no scanner placement: their world is their scanner space.
    pub fn new(dims: [usize; 3], spacing: [f64; 3], data: Vec<f32>) -> Self {
        CubicVolume {
            dims,
            spacing,
            data,
            to_scanner: Affine::IDENTITY,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.dims[1] + j) * self.dims[0] + i
    }

    #[inline]
    pub fn at(&self, i: usize, j: usize, k: usize) -> f32 {
        self.data[self.index(i, j, k)]
    }

    /// The world box [0, (n−1)·s] per axis.
    pub fn world_max(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| (self.dims[a].saturating_sub(1)) as f64 * self.spacing[a])
    }
}
