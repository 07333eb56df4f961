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

/// Whether no value is NaN or infinite: the largest magnitude's bits lie below
/// infinity's, a max reduction the compiler vectorises (a fold of `is_finite` does not).
#[inline]
pub(crate) fn all_finite(values: &[f32]) -> bool {
    const MAGNITUDE: u32 = 0x7fff_ffff;
    let largest = values
        .iter()
        .fold(0, |m: u32, v| m.max(v.to_bits() & MAGNITUDE));
    largest < f32::INFINITY.to_bits()
}

#[cfg(test)]
mod tests {
    use super::all_finite;

    #[test]
    fn every_nan_and_infinity_is_found_and_nothing_else() {
        let finite = [
            0.0,
            -0.0,
            1e-45,
            -1e-45,
            f32::MIN_POSITIVE,
            f32::MAX,
            f32::MIN,
        ];
        assert!(all_finite(&finite));
        assert!(all_finite(&[]));
        for bad in [f32::NAN, -f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            for at in [0, 3, 6] {
                let mut v = finite;
                v[at] = bad;
                assert!(!all_finite(&v), "{bad} at {at}");
            }
        }
    }
}
