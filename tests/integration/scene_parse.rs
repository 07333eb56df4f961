//! The scene JSON: the shared scenes parse, unknown fields are named, defaults apply, and
//! every out-of-range value is rejected with a message naming the field.

use latticeray::job::scene::{
    DType, Endian, Estimator, FileVolume, LatticeSpec, OutputKind, Scene, SceneError, SurfaceSpec,
    VolumeSpec,
};
use latticeray::lattice::{LatticeKind, Tracer};
use latticeray::render::{Antialias, Background, Material, Projection};
use serde_json::{json, Value};

fn base() -> Value {
    json!({
        "volume": {"synthetic": {"kind": "sphere", "size": [32, 32, 32], "radius": 10.0}},
        "camera": {"eye": [60, -40, 35], "target": [15.5, 15.5, 15.5], "up": [0, 0, 1], "fov_deg": 35},
        "image": {"width": 40, "height": 30}
    })
}

/// `base()` with `path` (dot-separated object keys) set to `value`.
fn with(path: &str, value: Value) -> Value {
    let mut v = base();
    let mut node = &mut v;
    let keys: Vec<&str> = path.split('.').collect();
    for k in &keys[..keys.len() - 1] {
        node = node.as_object_mut().unwrap().entry(*k).or_insert(json!({}));
    }
    node[keys[keys.len() - 1]] = value;
    v
}

fn error(scene: &Value) -> String {
    match Scene::from_json(&scene.to_string()) {
        Ok(s) => panic!("expected an error for {scene}, parsed {s:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn shared_scenes_parse() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/camera_vectors.json"
    );
    let data: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let scenes: Vec<Scene> = data["scenes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| Scene::from_json(&e["scene"].to_string()).unwrap())
        .collect();
    assert_eq!(scenes[0].views()[0].projection, Projection::Perspective);
    assert_eq!(scenes[0].views()[0].fov_deg, Some(35.0));
    assert_eq!(scenes[1].views()[0].projection, Projection::Orthographic);
    assert_eq!(scenes[1].views()[0].height, Some(30.0));
    assert_eq!((scenes[1].image.width, scenes[1].image.height), (30, 40));
}

#[test]
fn defaults() {
    let s = Scene::from_json(&base().to_string()).unwrap();
    assert_eq!(
        s.lattice,
        LatticeSpec {
            kind: LatticeKind::Bcc,
            density: 1.0
        }
    );
    assert_eq!(s.iso, None);
    assert_eq!(s.iso_on(None), 0.5);
    assert_eq!(
        s.surface,
        SurfaceSpec {
            estimator: Estimator::Gradient,
            offset: 0.0,
            reconstruction: None
        }
    );
    assert_eq!(s.tracer, Tracer::Line);
    assert_eq!(s.image.antialias, Antialias::Grid(1));
    assert!(s.lights.is_empty());
    assert_eq!(s.outputs, vec![OutputKind::Color]);
    assert_eq!(s.material, Material::default());
    assert_eq!(s.background, Background([0.0; 3]));
    assert!(!s.shadows);
    let s = Scene::from_json(&with("lattice", json!({"kind": "fcc"})).to_string()).unwrap();
    assert_eq!(s.lattice.density, 1.0);
    let s =
        Scene::from_json(&with("lights", json!([{"direction": [1, 0, 0]}])).to_string()).unwrap();
    assert_eq!(s.lights[0].intensity, 1.0);
    let s = Scene::from_json(&with("material", json!({"shininess": 8})).to_string()).unwrap();
    assert_eq!(s.material.diffuse, Material::default().diffuse);
    let no_up = with("camera", json!({"eye": [0, -5, 0], "target": [0, 0, 0]}));
    let s = Scene::from_json(&no_up.to_string()).unwrap();
    assert_eq!(s.views()[0].up, [0.0, 0.0, 1.0]);
}

#[test]
fn every_field_parses() {
    let full = json!({
        "volume": {"file": {"path": "/data/head.raw", "dims": [64, 64, 32], "dtype": "u16",
                             "endian": "big", "spacing": [1, 1, 2.5]}},
        "lattice": {"kind": "cc", "density": 2.0},
        "iso": 90.0,
        "surface": {"estimator": "moments", "offset": -0.25},
        "tracer": "walk",
        "camera": {"projection": "orthographic", "height": 80, "eye": [0, -100, 0],
                   "target": [0, 0, 0], "up": [0, 0, 1]},
        "image": {"width": 8192, "height": 1, "antialias": "adaptive"},
        "lights": [{"direction": [1, 1, 1], "intensity": 0.7}, {"direction": [0, 0, -1]}],
        "outputs": ["normal", "depth", "color"],
        "material": {"color": [1, 0.5, 0], "ambient": 0.2, "diffuse": 0.6, "specular": 0.0,
                     "shininess": 4},
        "background": [0.1, 0.2, 0.3],
        "shadows": true
    });
    let s = Scene::from_json(&full.to_string()).unwrap();
    assert_eq!(
        s.volume,
        VolumeSpec::File(FileVolume {
            path: "/data/head.raw".into(),
            dims: Some([64, 64, 32]),
            dtype: Some(DType::U16),
            endian: Some(Endian::Big),
            spacing: Some([1.0, 1.0, 2.5]),
            lattice: None,
        })
    );
    assert_eq!(s.surface.estimator, Estimator::Moments);
    assert_eq!(s.tracer, Tracer::Walk);
    assert_eq!(s.image.antialias, Antialias::Adaptive);
    assert_eq!(s.lights.len(), 2);
    assert!(s.shadows);
    // Serialising and parsing again gives the same scene.
    let again = Scene::from_json(&serde_json::to_string(&s).unwrap()).unwrap();
    assert_eq!(again, s);

    let id = Scene::from_json(&with("volume", json!("vol_3f2a")).to_string()).unwrap();
    assert_eq!(id.volume, VolumeSpec::Id("vol_3f2a".into()));
    let nifti = with("volume", json!({"file": {"path": "brain.nii.gz"}}));
    assert!(Scene::from_json(&nifti.to_string()).is_ok());
}

#[test]
fn unknown_fields_are_named_with_their_path() {
    // The path points at the unknown key itself.
    let cases = [
        (with("colour", json!(1)), "`colour`", "`colour`"),
        (with("camera.fovv", json!(30)), "`camera.fovv`", "`fovv`"),
        (with("image.aa", json!(2)), "`image.aa`", "`aa`"),
        (
            with("lattice.kind", json!("bcc")).pipe(|v| set(v, "lattice.rho", json!(2))),
            "`lattice.rho`",
            "`rho`",
        ),
        (
            with("surface.estimate", json!("moments")),
            "`surface.estimate`",
            "`estimate`",
        ),
        (
            with("material.gloss", json!(1)),
            "`material.gloss`",
            "`gloss`",
        ),
        (
            with(
                "lights",
                json!([{"direction": [1, 0, 0], "colour": [1, 1, 1]}]),
            ),
            "`lights[0].colour`",
            "`colour`",
        ),
        (
            with(
                "volume",
                json!({"file": {"path": "a.raw", "format": "raw"}}),
            ),
            "`volume.file.format`",
            "`format`",
        ),
        (
            with("volume", json!({"url": "http://x"})),
            "at `volume`",
            "`url`",
        ),
    ];
    for (scene, at, field) in cases {
        let err = error(&scene);
        assert!(err.contains(at) && err.contains(field), "{scene}: {err}");
        assert!(err.contains("expected"), "says what was expected: {err}");
    }
}

trait Pipe: Sized {
    fn pipe(self, f: impl FnOnce(Self) -> Self) -> Self {
        f(self)
    }
}
impl Pipe for Value {}

fn set(mut v: Value, path: &str, value: Value) -> Value {
    let keys: Vec<&str> = path.split('.').collect();
    v[keys[0]][keys[1]] = value;
    v
}

#[test]
fn missing_and_mistyped_fields_are_named() {
    let mut no_camera = base();
    no_camera.as_object_mut().unwrap().remove("camera");
    let err = error(&no_camera);
    assert!(
        err.contains("`camera`") && err.contains("missing") && err.contains("`cameras`"),
        "{err}"
    );
    let err = error(&with("image", json!({"width": 4})));
    assert!(
        err.contains("`image`") && err.contains("missing field `height`"),
        "{err}"
    );
    let err = error(&with("lattice", json!({"density": 2})));
    assert!(err.contains("missing field `kind`"), "{err}");
    let err = error(&with("lattice.kind", json!("hcp")));
    assert!(
        err.contains("lattice.kind") && err.contains("`bcc`"),
        "{err}"
    );
    let err = error(&with("tracer", json!("bresenham")));
    assert!(err.contains("`tracer`") && err.contains("`walk`"), "{err}");
    let err = error(&with("outputs", json!(["color", "alpha"])));
    assert!(
        err.contains("outputs[1]") && err.contains("`depth`"),
        "{err}"
    );
    let err = error(&with("image.width", json!("wide")));
    assert!(err.contains("image.width") && err.contains("u32"), "{err}");
    let err = error(&with("image.antialias", json!(9)));
    assert!(
        err.contains("image.antialias") && err.contains("1 to 8"),
        "{err}"
    );
    let both = with(
        "volume",
        json!({"synthetic": {}, "file": {"path": "a.nrrd"}}),
    );
    let err = error(&both);
    assert!(
        err.contains("single key") && err.contains("`file`"),
        "{err}"
    );
    let err = error(&with("volume", json!({})));
    assert!(err.contains("empty object"), "{err}");
    let err = error(&with("volume", json!(12)));
    assert!(
        err.contains("`volume`") && err.contains("\"vol_…\""),
        "{err}"
    );
    let err = error(&with("camera.projection", json!("fisheye")));
    assert!(
        err.contains("camera.projection") && err.contains("`orthographic`"),
        "{err}"
    );
    let err = Scene::from_json("{\"volume\": ").unwrap_err();
    assert!(matches!(err, SceneError::Parse { .. }), "{err}");
    let err = Scene::from_json("[1, 2]").unwrap_err().to_string();
    assert!(
        err.contains("the top level") && err.contains("expected a JSON object"),
        "{err}"
    );
}

#[test]
fn every_bad_value_is_rejected() {
    let cases = [
        (
            with("image.width", json!(0)),
            "image.width",
            "from 1 to 8192",
        ),
        (
            with("image.height", json!(8193)),
            "image.height",
            "from 1 to 8192",
        ),
        (
            with("lattice", json!({"kind": "bcc", "density": 0})),
            "lattice.density",
            "> 0",
        ),
        (
            with("lattice", json!({"kind": "bcc", "density": -1})),
            "lattice.density",
            "> 0",
        ),
        (
            with("lights", json!(vec![json!({"direction": [0, 0, 1]}); 9])),
            "lights",
            "at most 8",
        ),
        (
            with("lights", json!([{"direction": [0, 0, 0]}])),
            "lights",
            "non-zero",
        ),
        (
            with("lights", json!([{"direction": [0, 0, 1], "intensity": -1}])),
            "lights",
            "intensity",
        ),
        (
            with("outputs", json!(["depth", "color", "depth"])),
            "outputs",
            "\"depth\" is listed twice",
        ),
        (
            with("camera.up", json!([-44.5, 55.5, -19.5])),
            "camera",
            "parallel",
        ),
        (
            with("camera.target", json!([60, -40, 35])),
            "camera",
            "same point",
        ),
        (with("camera.fov_deg", json!(180)), "camera", "(0, 180)"),
        (with("camera.fov_deg", json!(0)), "camera", "(0, 180)"),
        (with("camera.height", json!(10)), "camera", "only allowed"),
        (
            with("camera.projection", json!("orthographic")),
            "camera",
            "only allowed",
        ),
        (
            with("material.color", json!([2, 0, 0])),
            "material",
            "color",
        ),
        (
            with("material.shininess", json!(0)),
            "material",
            "shininess",
        ),
        (
            with("background", json!([0, 0, -0.5])),
            "background",
            "[0, 1]",
        ),
        (with("volume", json!("vol_")), "volume", "volume id"),
        (with("volume", json!("scan7")), "volume", "volume id"),
        (
            with("volume", json!({"synthetic": 3})),
            "volume.synthetic",
            "object",
        ),
        (
            with("volume", json!({"file": {"path": ""}})),
            "volume.file.path",
            "empty",
        ),
        (
            with(
                "volume",
                json!({"file": {"path": "a.raw", "dims": [4, 0, 4]}}),
            ),
            "volume.file.dims",
            "≥ 1",
        ),
        (
            with(
                "volume",
                json!({"file": {"path": "a.raw", "spacing": [1, 0, 1]}}),
            ),
            "volume.file.spacing",
            "> 0",
        ),
    ];
    for (scene, field, needle) in cases {
        let err = Scene::from_json(&scene.to_string()).unwrap_err();
        let SceneError::Invalid { field: got, .. } = &err else {
            panic!("{scene}: expected a range error, got {err}");
        };
        let text = err.to_string();
        assert_eq!(got, field, "{text}");
        assert!(text.contains(needle), "{scene}: '{text}' lacks '{needle}'");
    }
    // JSON has no infinities or NaN: non-finite values reach only scenes built in code.
    let parsed = Scene::from_json(&base().to_string()).unwrap();
    let mut s = parsed.clone();
    s.iso = Some(f64::NAN);
    assert!(s
        .validate()
        .unwrap_err()
        .to_string()
        .contains("`iso`: must be finite"));
    let mut s = parsed.clone();
    s.surface.offset = f64::INFINITY;
    assert!(s
        .validate()
        .unwrap_err()
        .to_string()
        .contains("`surface.offset`: must be finite"));
    let mut s = parsed;
    s.lattice.density = f64::NAN;
    assert!(s
        .validate()
        .unwrap_err()
        .to_string()
        .contains("`lattice.density`"));
    // Orthographic without a height.
    let ortho = with(
        "camera",
        json!({"projection": "orthographic", "eye": [0, -5, 0], "target": [0, 0, 0]}),
    );
    assert!(error(&ortho).contains("needs \"height\""));
}
