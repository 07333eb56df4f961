//! Lattice files: cosets one after another, each an x-fastest n_x × n_y × n_z grid.

use crate::support::ingest::*;
use latticeray::lattice::LatticeKind;
use latticeray::volume::ingest::{layout_for, read_lattice_raw, DType, Endian};
use latticeray::volume::VolumeError;

#[test]
fn every_coset_of_the_layout_has_the_file_dims() {
    for kind in LatticeKind::ALL {
        for n in [[1, 1, 1], [1, 2, 3], [4, 3, 2], [7, 1, 5]] {
            let layout = layout_for(kind, n).unwrap();
            assert_eq!(layout.cosets().len(), kind.cosets().len());
            for (c, coset) in layout.cosets().iter().enumerate() {
                assert_eq!(coset.dims, n, "{kind:?} n {n:?} coset {c}");
                assert_eq!(
                    coset.first,
                    kind.cosets()[c],
                    "{kind:?} coset {c} starts at its offset"
                );
                assert_eq!(coset.base, c * n.iter().product::<usize>());
            }
        }
    }
}

/// The value written for lattice point p, distinct per point.
fn value_at(p: [i64; 3]) -> f64 {
    (p[0] + 10 * p[1] + 100 * p[2]) as f64
}

/// The file for `kind` with cosets of dims `n`: coset-major, x fastest, value_at(point).
fn lattice_file(kind: LatticeKind, n: [usize; 3], dtype: DType, endian: Endian) -> Vec<u8> {
    let s = kind.coset_stride();
    let mut values = Vec::new();
    for off in kind.cosets() {
        for k in 0..n[2] as i64 {
            for j in 0..n[1] as i64 {
                for i in 0..n[0] as i64 {
                    values.push(value_at([s * i + off[0], s * j + off[1], s * k + off[2]]));
                }
            }
        }
    }
    encode(&values, dtype, endian)
}

#[test]
fn bcc_and_fcc_files_put_every_sample_at_its_lattice_point() {
    let n = [3, 4, 2];
    for kind in [LatticeKind::Bcc, LatticeKind::Fcc, LatticeKind::Cc] {
        for (dtype, endian) in [
            (DType::I16, Endian::Big),
            (DType::F32, Endian::Little),
            (DType::U16, Endian::Little),
        ] {
            let bytes = lattice_file(kind, n, dtype, endian);
            let vol = read_lattice_raw(bytes.as_slice(), kind, n, dtype, endian, 2.0).unwrap();
            assert_eq!(vol.lattice.kind, kind);
            assert_eq!(vol.lattice.spacing(), 2.0);
            assert_eq!(vol.lattice.origin(), [0.0; 3]);
            assert_eq!(vol.grid.data().len(), kind.cosets().len() * 24);
            let s = kind.coset_stride();
            for (c, off) in kind.cosets().iter().enumerate() {
                for (i, j, k) in [(0, 0, 0), (2, 3, 1), (1, 2, 0)] {
                    let p = [s * i + off[0], s * j + off[1], s * k + off[2]];
                    assert_eq!(
                        vol.grid.get(p),
                        Some(&(value_at(p) as f32)),
                        "{kind:?} coset {c} {p:?}"
                    );
                    // World (2·(i,j,k) + offset)·a/2 for BCC/FCC, (i,j,k)·a for CC.
                    let unit = 2.0 / s as f64;
                    let want = [p[0] as f64 * unit, p[1] as f64 * unit, p[2] as f64 * unit];
                    assert_eq!(vol.lattice.point_to_world(p), want);
                }
            }
        }
    }
}

#[test]
fn wrong_byte_count_says_expected_and_received() {
    // (lattice, sample type, bytes kept): 2×2×2 per coset.
    let cases = [
        (LatticeKind::Fcc, DType::U8, 31),
        (LatticeKind::Bcc, DType::U16, 16),
    ];
    for (kind, dtype, kept) in cases {
        let bytes = lattice_file(kind, [2, 2, 2], dtype, Endian::Little);
        let part = &bytes[..kept];
        let err = read_lattice_raw(part, kind, [2, 2, 2], dtype, Endian::Little, 1.0).unwrap_err();
        let (expected, kept) = (bytes.len() as u64, kept as u64);
        assert!(
            matches!(err, VolumeError::ByteCount { expected: e, got } if e == expected && got == kept),
            "{kind:?} {dtype:?}: {err:?}"
        );
    }
}

#[test]
fn nan_samples_name_their_coset_and_index() {
    let mut values = vec![0.0; 4 * 8];
    values[2 * 8 + linear([2, 2, 2], [1, 0, 1])] = f64::NAN; // coset 2
    let bytes = encode(&values, DType::F32, Endian::Little);
    let err = read_lattice_raw(
        bytes.as_slice(),
        LatticeKind::Fcc,
        [2, 2, 2],
        DType::F32,
        Endian::Little,
        1.0,
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::LatticeNotFinite {
                coset: 2,
                index: [1, 0, 1],
                ..
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("coset 2"), "{err}");
}

#[test]
fn bad_dims_and_spacing_are_refused() {
    let err = read_lattice_raw(
        &[][..],
        LatticeKind::Bcc,
        [0, 2, 2],
        DType::U8,
        Endian::Little,
        1.0,
    )
    .unwrap_err();
    assert!(matches!(err, VolumeError::ZeroDims { .. }), "{err:?}");
    let err = read_lattice_raw(
        &[0u8; 16][..],
        LatticeKind::Bcc,
        [2, 2, 2],
        DType::U8,
        Endian::Little,
        0.0,
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("cube side must be finite and > 0"),
        "{err}"
    );
    let err = read_lattice_raw(
        &[][..],
        LatticeKind::Fcc,
        [1024, 1024, 512],
        DType::U8,
        Endian::Little,
        1.0,
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::TooLarge {
                samples: 2_147_483_648,
                ..
            }
        ),
        "{err:?}"
    );
}
