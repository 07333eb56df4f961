//! Where a file places its samples in the scanner's RAS space (mm): the map from the
//! contract's world (index × spacing) to RAS, from NIfTI-1's sform or qform and from
//! NRRD's `space`, `space directions` and `space origin`.

use ::nifti::NiftiHeader;

use crate::geometry::{length, Affine};
use crate::volume::VolumeError;

/// The NIfTI-1 rules: the sform when sform_code > 0, else the qform when qform_code > 0,
/// else the plain pixdim scaling (world itself).
pub(crate) fn nifti_to_scanner(
    header: &NiftiHeader,
    spacing: [f64; 3],
) -> Result<Affine, VolumeError> {
    let index_to_ras = if header.sform_code > 0 {
        let rows = [header.srow_x, header.srow_y, header.srow_z].map(|r| r.map(f64::from));
        Affine {
            linear: rows.map(|r| [r[0], r[1], r[2]]),
            translation: rows.map(|r| r[3]),
        }
    } else if header.qform_code > 0 {
        qform(header)?
    } else {
        return Ok(Affine::IDENTITY);
    };
    placed(index_to_ras, spacing, "the NIfTI sform/qform")
}

/// The qform: a rotation from the quaternion (b, c, d), the pixdims, qfac = pixdim[0]
/// (−1 flips k) and the offset.
fn qform(header: &NiftiHeader) -> Result<Affine, VolumeError> {
    let [b, c, d] = [header.quatern_b, header.quatern_c, header.quatern_d].map(f64::from);
    let (b, c, d, a) = match 1.0 - (b * b + c * c + d * d) {
        // Rounding may push |(b, c, d)| past 1: then a = 0 and (b, c, d) is renormalised.
        w if w < 0.0 => {
            let n = (b * b + c * c + d * d).sqrt();
            (b / n, c / n, d / n, 0.0)
        }
        w => (b, c, d, w.sqrt()),
    };
    let rotation = [
        [
            a * a + b * b - c * c - d * d,
            2.0 * (b * c - a * d),
            2.0 * (b * d + a * c),
        ],
        [
            2.0 * (b * c + a * d),
            a * a + c * c - b * b - d * d,
            2.0 * (c * d - a * b),
        ],
        [
            2.0 * (b * d - a * c),
            2.0 * (c * d + a * b),
            a * a + d * d - c * c - b * b,
        ],
    ];
    let qfac = if header.pixdim[0] < 0.0 { -1.0 } else { 1.0 };
    let step = [
        f64::from(header.pixdim[1]),
        f64::from(header.pixdim[2]),
        qfac * f64::from(header.pixdim[3]),
    ];
    Ok(Affine {
        linear: rotation.map(|row| [0, 1, 2].map(|k| row[k] * step[k])),
        translation: [header.quatern_x, header.quatern_y, header.quatern_z].map(f64::from),
    })
}

/// The coordinate system a NRRD `space` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum NrrdSpace {
    /// Right-anterior-superior, or a scanner frame taken as such.
    Ras,
    Las,
    Lps,
}

pub(crate) const NRRD_SPACES: &str = "right-anterior-superior (RAS), left-anterior-superior \
    (LAS), left-posterior-superior (LPS), scanner-xyz, 3D-right-handed";

impl NrrdSpace {
    pub(crate) fn parse(value: &str) -> Option<NrrdSpace> {
        Some(match value.to_ascii_lowercase().as_str() {
            "right-anterior-superior" | "ras" | "scanner-xyz" | "3d-right-handed" => NrrdSpace::Ras,
            "left-anterior-superior" | "las" => NrrdSpace::Las,
            "left-posterior-superior" | "lps" => NrrdSpace::Lps,
            _ => return None,
        })
    }

    /// The signs that turn this space's coordinates into RAS.
    fn to_ras(self) -> [f64; 3] {
        match self {
            NrrdSpace::Ras => [1.0, 1.0, 1.0],
            NrrdSpace::Las => [-1.0, 1.0, 1.0],
            NrrdSpace::Lps => [-1.0, -1.0, 1.0],
        }
    }
}

/// The spacing a NRRD direction vector gives: its length.
pub(crate) fn direction_spacing(directions: &[[f64; 3]; 3]) -> [f64; 3] {
    directions.map(length)
}

/// Sample (i, j, k) at origin + i·d₁ + j·d₂ + k·d₃ in `space` (NRRD's space directions,
/// MetaImage's axes scaled by their spacing).
pub(crate) fn index_steps_to_scanner(
    space: NrrdSpace,
    directions: &[[f64; 3]; 3],
    origin: [f64; 3],
) -> Result<Affine, VolumeError> {
    let signs = space.to_ras();
    let flip = |v: [f64; 3]| [0, 1, 2].map(|k| v[k] * signs[k]);
    let index_to_ras = Affine::from_columns(directions.map(flip), flip(origin));
    placed(
        index_to_ras,
        direction_spacing(directions),
        "the axis directions",
    )
}

/// index → RAS composed with world → index (the division by the spacing), checked to be
/// an invertible finite map.
fn placed(index_to_ras: Affine, spacing: [f64; 3], what: &str) -> Result<Affine, VolumeError> {
    let world_to_index = Affine {
        linear: [
            [1.0 / spacing[0], 0.0, 0.0],
            [0.0, 1.0 / spacing[1], 0.0],
            [0.0, 0.0, 1.0 / spacing[2]],
        ],
        translation: [0.0; 3],
    };
    let m = index_to_ras.then_after(&world_to_index);
    if m.is_finite() && m.inverse().is_some() {
        Ok(m)
    } else {
        Err(VolumeError::BadPlacement(format!(
            "{what} map the samples to {:?}, which is not an invertible finite map into \
             scanner space",
            m.rows4()
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-5)
    }

    #[test]
    fn an_lps_nrrd_lands_in_ras_with_x_and_y_negated() {
        let dirs = [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 2.0]];
        let m = index_steps_to_scanner(NrrdSpace::Lps, &dirs, [10.0, 20.0, 30.0]).unwrap();
        // Sample (2, 4, 1) is at world (1, 2, 2) and at LPS (11, 22, 32).
        assert!(close(m.apply_point([1.0, 2.0, 2.0]), [-11.0, -22.0, 32.0]));
        assert_eq!(direction_spacing(&dirs), [0.5, 0.5, 2.0]);
    }

    #[test]
    fn a_qform_rotates_by_its_quaternion_and_flips_with_qfac() {
        let mut h = NiftiHeader {
            qform_code: 1,
            sform_code: 0,
            // 90° about z: (a, b, c, d) = (cos 45°, 0, 0, sin 45°).
            quatern_d: std::f32::consts::FRAC_1_SQRT_2,
            quatern_x: 5.0,
            pixdim: [-1.0, 2.0, 2.0, 3.0, 0.0, 0.0, 0.0, 0.0],
            ..NiftiHeader::default()
        };
        let m = nifti_to_scanner(&h, [2.0, 2.0, 3.0]).unwrap();
        // World (2, 0, 0) is index (1, 0, 0): rotated onto +y, 2 mm.
        assert!(close(m.apply_point([2.0, 0.0, 0.0]), [5.0, 2.0, 0.0]));
        // qfac −1: index k runs along −z.
        assert!(close(m.apply_point([0.0, 0.0, 3.0]), [5.0, 0.0, -3.0]));
        assert!(m.determinant() < 0.0);
        h.qform_code = 0;
        assert_eq!(
            nifti_to_scanner(&h, [2.0, 2.0, 3.0]).unwrap(),
            Affine::IDENTITY
        );
    }

    #[test]
    fn a_singular_sform_is_refused() {
        let h = NiftiHeader {
            sform_code: 2,
            srow_x: [1.0, 0.0, 0.0, 0.0],
            srow_y: [1.0, 0.0, 0.0, 0.0],
            srow_z: [0.0, 0.0, 1.0, 0.0],
            ..NiftiHeader::default()
        };
        let e = nifti_to_scanner(&h, [1.0; 3]).unwrap_err();
        assert!(e.to_string().contains("invertible"), "{e}");
    }
}
