//! Scanner space: the same object in the patient's RAS frame, written with different
//! placements (NIfTI sform and qform, NRRD LPS), renders the same image from the same
//! scanner-space camera; the world camera shows the placements' difference.

use std::path::{Path, PathBuf};

use crate::support::ingest::{encode, scratch_path};
use crate::support::nifti::Nii;
use crate::support::server::*;
use latticeray::geometry::Affine;
use latticeray::job::{load_volume, run, Scene};
use latticeray::render::Frame;
use latticeray::volume::ingest::{load_path, DType, Endian};
use serde_json::{json, Value};

const N: usize = 32;
/// Where every placement puts the grid's centre sample in RAS (mm).
const CENTRE: [f64; 3] = [-20.0, 35.0, 12.0];

/// A ball and, off to +x +y +z, a smaller one: no mirror or turn maps it onto itself.
fn object(p: [f64; 3]) -> f64 {
    let ball = |c: [f64; 3], r: f64| {
        let d = (0..3).map(|k| (p[k] - c[k]).powi(2)).sum::<f64>().sqrt();
        0.5 - 0.5 * ((d - r) / 1.2).tanh()
    };
    let c = CENTRE;
    ball(c, 6.5).max(ball([c[0] + 6.0, c[1] + 4.0, c[2] + 3.0], 3.5))
}

/// Index → RAS placements with 1 mm samples, each putting the grid centre at CENTRE.
fn placements() -> Vec<(&'static str, [[f64; 3]; 3])> {
    let (c, s) = (0.5f64.sqrt(), 0.5f64.sqrt());
    // 35° about the axis (1, 2, 2)/3 (Rodrigues).
    let (ax, th) = ([1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0], 35f64.to_radians());
    let oblique = [0, 1, 2].map(|col| {
        [0, 1, 2].map(|row| {
            let kron = if row == col { 1.0 } else { 0.0 };
            let cross = match (row, col) {
                (0, 1) => -ax[2],
                (0, 2) => ax[1],
                (1, 0) => ax[2],
                (1, 2) => -ax[0],
                (2, 0) => -ax[1],
                (2, 1) => ax[0],
                _ => 0.0,
            };
            th.cos() * kron + th.sin() * cross + (1.0 - th.cos()) * ax[row] * ax[col]
        })
    });
    vec![
        (
            "identity",
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        ),
        (
            "flip x",
            [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        ),
        (
            "90° about z",
            [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        ),
        ("45° about x", [[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]]),
        ("oblique", oblique),
    ]
}

/// The index → RAS map with `columns` as the index axes, the centre sample at CENTRE.
fn index_to_ras(columns: [[f64; 3]; 3]) -> Affine {
    let m = Affine::from_columns(columns, [0.0; 3]);
    let half = (N - 1) as f64 / 2.0;
    let centre = m.apply_point([half; 3]);
    Affine {
        translation: [0, 1, 2].map(|k| CENTRE[k] - centre[k]),
        ..m
    }
}

/// The object sampled through `placement`, as f32 samples x fastest.
fn samples(placement: &Affine) -> Vec<f64> {
    let mut v = Vec::with_capacity(N * N * N);
    for k in 0..N {
        for j in 0..N {
            for i in 0..N {
                v.push(object(
                    placement.apply_point([i as f64, j as f64, k as f64]),
                ));
            }
        }
    }
    v
}

/// A NIfTI-1 file of the object with `placement` as its sform.
fn nifti_with_sform(name: &str, placement: &Affine) -> PathBuf {
    let mut nii = Nii::new([N; 3], DType::F32, Endian::Little);
    nii.pixdim = [1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0];
    nii.sform_code = 1;
    nii.srow = [0, 1, 2].map(|r| {
        let l = placement.linear[r];
        [l[0], l[1], l[2], placement.translation[r]].map(|v| v as f32)
    });
    let path = scratch_path(&format!("{name}.nii"));
    let bytes = nii.file(&encode(&samples(placement), DType::F32, Endian::Little));
    std::fs::write(&path, bytes).expect("write the NIfTI file");
    path
}

fn scene(path: &Path, eye: [f64; 3], target: [f64; 3], space: &str) -> Scene {
    let s = json!({
        "volume": {"file": {"path": path}},
        "lattice": {"kind": "cc"},
        "camera": {"eye": eye, "target": target, "up": [0, 0, 1], "fov_deg": 28, "space": space},
        "image": {"width": 64, "height": 64},
        "lights": [{"direction": [1, -2, 3]}],
        "outputs": ["color", "depth"]
    });
    Scene::from_json(&s.to_string()).expect("scene")
}

fn render(scene: &Scene) -> Frame {
    let input = load_volume(&scene.volume).expect("volume");
    run(scene, &input, &|_| true)
        .expect("render")
        .frames
        .remove(0)
}

/// The scanner-space camera every placement is seen from.
fn scanner_view(path: &Path) -> Frame {
    let eye = [CENTRE[0] + 45.0, CENTRE[1] - 30.0, CENTRE[2] + 25.0];
    render(&scene(path, eye, CENTRE, "scanner"))
}

/// (pixels where exactly one frame shows the object, mean |colour difference| over the
/// pixels both show) between two frames.
fn difference(a: &Frame, b: &Frame) -> (usize, f64) {
    let (da, db) = (a.depth.as_ref().unwrap(), b.depth.as_ref().unwrap());
    let (mut one, mut both, mut diff) = (0, 0, 0.0);
    for p in 0..da.len() {
        match (da[p].is_finite(), db[p].is_finite()) {
            (true, true) => {
                both += 1;
                diff += (0..3)
                    .map(|c| (f64::from(a.color[p][c]) - f64::from(b.color[p][c])).abs())
                    .sum::<f64>()
                    / 3.0;
            }
            (false, false) => {}
            _ => one += 1,
        }
    }
    assert!(both > 400, "the object covers {both} pixels");
    (one, diff / both as f64)
}

#[test]
fn every_sform_placement_renders_the_same_image_in_scanner_space() {
    let placed: Vec<_> = placements()
        .into_iter()
        .map(|(name, columns)| {
            let m = index_to_ras(columns);
            let path = nifti_with_sform(&format!("scanner_{}", name.replace([' ', '°'], "_")), &m);
            let volume = load_path(&path, None).expect("load");
            // The file's world is index × 1 mm, so to_scanner is the sform itself.
            for (r, row) in volume.to_scanner.rows4().iter().take(3).enumerate() {
                let want = m.rows4()[r];
                assert!(
                    (0..4).all(|c| (row[c] - want[c]).abs() < 1e-4),
                    "{name}: {:?} against {:?}",
                    volume.to_scanner.rows4(),
                    m.rows4()
                );
            }
            (name, path)
        })
        .collect();
    let reference = scanner_view(&placed[0].1);
    for (name, path) in &placed[1..] {
        let (one, colour) = difference(&reference, &scanner_view(path));
        println!("{name}: {one} pixels differ in coverage, mean colour difference {colour:.2}");
        // Flips and quarter turns sample the same points; the others resample the object.
        let exact = matches!(*name, "flip x" | "90° about z");
        let (max_one, max_colour) = if exact { (2, 0.5) } else { (15, 5.0) };
        assert!(
            one <= max_one && colour <= max_colour,
            "{name}: {one} pixels, colour {colour}"
        );
    }
    // The world camera at the same numbers sees the flipped file mirrored, and far off.
    let world_eye = [15.5 + 45.0, 15.5 - 30.0, 15.5 + 25.0];
    let world = |path: &Path| render(&scene(path, world_eye, [15.5; 3], "world"));
    let (one, colour) = difference(&world(&placed[0].1), &world(&placed[1].1));
    println!("world cameras, identity against flip x: {one} pixels, colour {colour:.2}");
    assert!(one > 60, "a mirror shows: {one} pixels");
}

#[test]
fn a_qform_an_lps_nrrd_and_a_metaimage_place_the_samples_like_the_sform() {
    // 90° about z as a qform: quaternion (cos 45°, 0, 0, sin 45°), qfac 1.
    let turn = index_to_ras(placements()[2].1);
    let mut nii = Nii::new([N; 3], DType::F32, Endian::Little);
    nii.pixdim = [1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0];
    nii.qform_code = 1;
    let t = turn.translation.map(|v| v as f32);
    nii.quatern = [0.0, 0.0, std::f32::consts::FRAC_1_SQRT_2, t[0], t[1], t[2]];
    let qform_path = scratch_path("scanner_qform.nii");
    let data = encode(&samples(&turn), DType::F32, Endian::Little);
    std::fs::write(&qform_path, nii.file(&data)).unwrap();

    // The identity placement written in LPS: x and y negated in the header.
    let ident = index_to_ras(placements()[0].1);
    let o = ident.translation;
    let header = format!(
        "NRRD0004\ntype: float\ndimension: 3\nsizes: {N} {N} {N}\nspace: left-posterior-superior\n\
         space directions: (-1,0,0) (0,-1,0) (0,0,1)\nspace origin: ({},{},{})\n\
         endian: little\nencoding: raw\n\n",
        -o[0], -o[1], o[2]
    );
    let mut nrrd = header.into_bytes();
    nrrd.extend(encode(&samples(&ident), DType::F32, Endian::Little));
    let nrrd_path = scratch_path("scanner_lps.nrrd");
    std::fs::write(&nrrd_path, nrrd).unwrap();

    // The same as a MetaImage: ITK's LPS, the axes' directions one after the other.
    let mut mha = format!(
        "ObjectType = Image\nNDims = 3\nDimSize = {N} {N} {N}\nElementType = MET_FLOAT\n\
         TransformMatrix = -1 0 0 0 -1 0 0 0 1\nOffset = {} {} {}\nElementDataFile = LOCAL\n",
        -o[0], -o[1], o[2]
    )
    .into_bytes();
    mha.extend(encode(&samples(&ident), DType::F32, Endian::Little));
    let mha_path = scratch_path("scanner_lps.mha");
    std::fs::write(&mha_path, mha).unwrap();

    let sform = scanner_view(&nifti_with_sform("scanner_sform_identity", &ident));
    for (name, path) in [
        ("qform", &qform_path),
        ("LPS NRRD", &nrrd_path),
        ("MetaImage", &mha_path),
    ] {
        let (one, colour) = difference(&sform, &scanner_view(path));
        println!("{name}: {one} pixels, colour {colour:.2}");
        assert!(
            one <= 2 && colour <= 0.5,
            "{name}: {one} pixels, colour {colour}"
        );
    }
}

#[test]
fn the_service_reports_to_scanner_and_renders_scanner_cameras() {
    let server = TestServer::start("scanner", |_| {});
    let addr = server.addr;
    let m = index_to_ras(placements()[1].1);
    let bytes = std::fs::read(nifti_with_sform("scanner_upload", &m)).unwrap();
    let r = request(addr, "POST", "/v1/volumes", &[], &bytes);
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let id = r.json()["id"].as_str().expect("id").to_string();
    let view = get(addr, &format!("/v1/volumes/{id}")).json();
    let rows: Vec<Vec<f64>> = serde_json::from_value(view["to_scanner"].clone()).expect("4×4");
    assert_eq!(rows[3], vec![0.0, 0.0, 0.0, 1.0]);
    assert_eq!(rows[0][0], -1.0, "{rows:?}");
    assert_eq!(rows[0][3], m.translation[0], "{rows:?}");

    let eye = [CENTRE[0] + 45.0, CENTRE[1] - 30.0, CENTRE[2] + 25.0];
    let job: Value = json!({
        "volume": id,
        "lattice": {"kind": "cc"},
        "camera": {"eye": eye, "target": CENTRE, "space": "scanner"},
        "image": {"width": 32, "height": 32},
        "outputs": ["color", "depth"]
    });
    let done = wait_finished(addr, &submit(addr, &job));
    assert_eq!(done["status"], "succeeded", "{done}");
    let png = get(
        addr,
        &format!("/v1/jobs/{}/image.png", done["id"].as_str().unwrap()),
    );
    let img = image::load_from_memory(&png.body).expect("PNG").to_rgb8();
    let lit = img.pixels().filter(|p| p.0 != [0, 0, 0]).count();
    assert!(lit > 60, "{lit} pixels show the object");

    let bad = json!({"volume": id, "camera": {"eye": eye, "target": CENTRE, "space": "patient"},
                     "image": {"width": 8, "height": 8}});
    let r = post_json(addr, "/v1/jobs", &bad);
    assert_eq!(r.status, 400);
    assert!(r.message().contains("space"), "{}", r.message());
}
