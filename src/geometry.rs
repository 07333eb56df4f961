//! Vector maths for every layer: points, directions and normals as plain `[f64; 3]`, and
//! lattice points and offsets as `[i64; 3]`. Plain arrays keep every layer's data types
//! free of a wrapper; each function is a few operations, inlined into its hot callers, and
//! evaluated in the order written (x, then y, then z) so results never depend on who calls.

mod affine;

pub use affine::Affine;

/// a + b.
#[inline]
pub fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// a − b.
#[inline]
pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// s·a.
#[inline]
pub fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// origin + t·dir: the point at parameter t of a ray.
#[inline]
pub fn at(origin: [f64; 3], dir: [f64; 3], t: f64) -> [f64; 3] {
    [
        origin[0] + t * dir[0],
        origin[1] + t * dir[1],
        origin[2] + t * dir[2],
    ]
}

#[inline]
pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// a × b (right-handed).
#[inline]
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// |a|.
#[inline]
pub fn length(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// `a / |a|`, or `None` for a zero or non-finite vector (which has no direction).
#[inline]
pub fn normalize(a: [f64; 3]) -> Option<[f64; 3]> {
    let len = length(a);
    if len > 0.0 && len.is_finite() {
        // Dividing (not multiplying by 1/len) keeps each component correctly rounded.
        Some([a[0] / len, a[1] / len, a[2] / len])
    } else {
        None
    }
}

#[inline]
pub fn is_finite(a: [f64; 3]) -> bool {
    a.iter().all(|c| c.is_finite())
}

/// The dot product of two equally long slices (rows of a matrix, say), summed in order.
#[inline(always)]
pub fn dot_n(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// a + b on lattice points and offsets.
#[inline]
pub fn add_i(a: [i64; 3], b: [i64; 3]) -> [i64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// a − b on lattice points and offsets.
#[inline]
pub fn sub_i(a: [i64; 3], b: [i64; 3]) -> [i64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// a · b on lattice offsets, exact.
#[inline]
pub fn dot_i(a: [i64; 3], b: [i64; 3]) -> i64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// a · b of a lattice offset and a real vector.
#[inline]
pub fn dot_if(a: [i64; 3], b: [f64; 3]) -> f64 {
    a[0] as f64 * b[0] + a[1] as f64 * b[1] + a[2] as f64 * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_is_right_handed() {
        assert_eq!(cross([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
        assert_eq!(cross([0.0, 1.0, 0.0], [1.0, 0.0, 0.0]), [0.0, 0.0, -1.0]);
    }

    #[test]
    fn normalize_rejects_zero_and_non_finite() {
        assert_eq!(normalize([0.0, 0.0, 0.0]), None);
        assert_eq!(normalize([f64::NAN, 0.0, 0.0]), None);
        assert_eq!(normalize([f64::INFINITY, 0.0, 0.0]), None);
        assert_eq!(normalize([0.0, 3.0, 4.0]), Some([0.0, 0.6, 0.8]));
    }

    #[test]
    fn a_ray_point_is_the_origin_plus_the_scaled_direction() {
        let (o, d) = ([1.0, -2.0, 0.5], [0.25, 4.0, -1.0]);
        assert_eq!(at(o, d, 2.0), add(o, scale(d, 2.0)));
        assert_eq!(sub(at(o, d, 2.0), o), [0.5, 8.0, -2.0]);
        assert_eq!(length([2.0, 3.0, 6.0]), 7.0);
        assert_eq!(dot_n(&[1.0, 2.0, 3.0, 4.0], &[4.0, 3.0, 2.0, 1.0]), 20.0);
    }

    #[test]
    fn integer_operations_are_exact() {
        assert_eq!(add_i([1, -2, 3], [4, 5, -6]), [5, 3, -3]);
        assert_eq!(sub_i([1, -2, 3], [4, 5, -6]), [-3, -7, 9]);
        assert_eq!(dot_i([2, 0, -1], [1, 1, 1]), 1);
        assert_eq!(dot_if([2, 0, -1], [0.5, 9.0, 1.0]), 0.0);
    }
}
