//! The scene JSON of CONTRACT.md ("Scene"): one render job, as given to `latticeray
//! render` and `POST /v1/jobs`. Every object rejects unknown fields, naming them;
//! `Scene::from_json` reports the path of the offending field (e.g. `camera.fovv`).
//!
//! Defaults beyond the contract's: lattice `{"kind": "bcc", "density": 1}` (the lattice
//! this crate is about); iso the volume's own (`Scene::iso_on`: the phantom's 0.1, else
//! 0.5); surface estimator `gradient` (needs no fitting, so it is the cheap choice;
//! `moments` is opt-in) with offset 0; tracer `line` (the paper's); antialias 1; no
//! lights (a headlight); outputs `["color"]`; the default `Material`; background black;
//! no shadows.

use std::collections::HashSet;
use std::fmt;
use std::path::PathBuf;

use serde::de::{self, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use thiserror::Error;

use crate::lattice::{LatticeKind, Tracer};
use crate::render::antialias::Antialias;
use crate::render::camera::{Camera, CameraSpec};
use crate::render::shading::{Background, LightSpec, Lights, Material};
pub use crate::surface::Estimator;
pub use crate::volume::ingest::{DType, Endian};
use crate::volume::synthetic::SyntheticSpec;

use super::reconstruction::ReconstructionFilter;
use super::views::{self, OrbitSpec};

/// The iso-value of a scene without `iso` on a volume without a default of its own.
pub const DEFAULT_ISO: f64 = 0.5;
/// Largest image side, in pixels.
pub const MAX_IMAGE_SIDE: u32 = 8192;
/// Most pixels a job renders over all its views (the largest single image's).
pub const MAX_JOB_PIXELS: u64 = MAX_IMAGE_SIDE as u64 * MAX_IMAGE_SIDE as u64;
/// Prefix of volume ids handed out by `POST /v1/volumes`.
pub const VOLUME_ID_PREFIX: &str = "vol_";

/// Characters of a client's id (or path) shown in a message.
const SHOWN_CHARS: usize = 64;

/// A client's id (or path) as a message shows it: at most 64 characters, then how many
/// there were in all.
pub fn shown(text: &str) -> String {
    let total = text.chars().count();
    if total <= SHOWN_CHARS {
        return text.to_string();
    }
    let head: String = text.chars().take(SHOWN_CHARS).collect();
    format!("{head}… ({total} characters)")
}

#[derive(Debug, Error)]
pub enum SceneError {
    /// Not JSON, or a field unknown, missing or of the wrong type. `path` is where in the
    /// scene (e.g. `camera.fov_deg`; `.` for the top level).
    #[error("invalid scene at {}: {message}", describe_path(path))]
    Parse { path: String, message: String },
    /// Well-formed but a value out of range.
    #[error("scene field `{field}`: {problem}")]
    Invalid { field: String, problem: String },
}

fn describe_path(path: &str) -> String {
    if path == "." {
        "the top level".to_string()
    } else {
        format!("`{path}`")
    }
}

fn invalid(field: impl Into<String>, problem: impl fmt::Display) -> SceneError {
    SceneError::Invalid {
        field: field.into(),
        problem: problem.to_string(),
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub volume: VolumeSpec,
    #[serde(default)]
    pub lattice: LatticeSpec,
    /// None: the volume's own default (`iso_on`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iso: Option<f64>,
    #[serde(default)]
    pub surface: SurfaceSpec,
    #[serde(default)]
    pub tracer: Tracer,
    /// One view; `cameras` lists several instead, and `orbit` turns this one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cameras: Option<Vec<CameraSpec>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orbit: Option<OrbitSpec>,
    pub image: ImageSpec,
    #[serde(default)]
    pub lights: Vec<LightSpec>,
    #[serde(default = "default_outputs")]
    pub outputs: Vec<OutputKind>,
    #[serde(default)]
    pub material: Material,
    #[serde(default)]
    pub background: Background,
    /// Trace shadow rays towards each light.
    #[serde(default)]
    pub shadows: bool,
}

/// An estimator's name in a scene and in stats.json.
pub fn estimator_name(e: Estimator) -> &'static str {
    match e {
        Estimator::Moments => "moments",
        Estimator::Gradient => "gradient",
        Estimator::Analytic => "analytic",
    }
}

/// A tracer's name in a scene and in stats.json.
pub fn tracer_name(t: Tracer) -> &'static str {
    match t {
        Tracer::Line => "line",
        Tracer::Walk => "walk",
    }
}

fn default_outputs() -> Vec<OutputKind> {
    vec![OutputKind::Color]
}

/// Where the volume comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum VolumeSpec {
    /// `"vol_…"`: a volume stored by `POST /v1/volumes`.
    Id(String),
    /// `{"synthetic": {…}}`: checked by the volume module (kept as JSON here).
    Synthetic(serde_json::Value),
    /// `{"file": {…}}`: a file on the local machine (command line only).
    File(FileVolume),
}

/// `{"file": …}`: raw files need `dims` and `dtype` (and take `endian`, `spacing`);
/// NIfTI, NRRD and MetaImage files carry their own header and need only `path`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileVolume {
    pub path: PathBuf,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dims: Option<[usize; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dtype: Option<DType>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub endian: Option<Endian>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing: Option<[f64; 3]>,
    /// A raw file already sampled on this lattice, in the interleaved layout of
    /// `volume::ingest::lattice_raw` (`dims` per coset, `spacing` the cube side, equal on
    /// all axes). An extension of the contract's file volume.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lattice: Option<LatticeKind>,
}

const VOLUME_KEYS: &[&str] = &["synthetic", "file"];

impl<'de> Deserialize<'de> for VolumeSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(VolumeVisitor)
    }
}

struct VolumeVisitor;

impl<'de> Visitor<'de> for VolumeVisitor {
    type Value = VolumeSpec;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a volume id \"vol_…\", {\"synthetic\": {…}} or {\"file\": {\"path\": …}}")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<VolumeSpec, E> {
        Ok(VolumeSpec::Id(v.to_string()))
    }

    /// Exactly one key, `synthetic` or `file`.
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<VolumeSpec, A::Error> {
        let Some(key) = map.next_key::<String>()? else {
            return Err(de::Error::custom(
                "expected {\"synthetic\": {…}} or {\"file\": {…}}, got an empty object",
            ));
        };
        let spec = match key.as_str() {
            "synthetic" => VolumeSpec::Synthetic(map.next_value()?),
            "file" => VolumeSpec::File(map.next_value()?),
            other => return Err(de::Error::unknown_field(other, VOLUME_KEYS)),
        };
        if let Some(extra) = map.next_key::<String>()? {
            return Err(de::Error::custom(format!(
                "expected a single key, `synthetic` or `file`; got `{key}` and also `{extra}`"
            )));
        }
        Ok(spec)
    }
}

impl Serialize for VolumeSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            VolumeSpec::Id(id) => s.serialize_str(id),
            VolumeSpec::Synthetic(v) => {
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("synthetic", v)?;
                m.end()
            }
            VolumeSpec::File(f) => {
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("file", f)?;
                m.end()
            }
        }
    }
}

/// `{"kind": "cc" | "bcc" | "fcc", "density": ρ}` (ρ × input sample count samples).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatticeSpec {
    pub kind: LatticeKind,
    #[serde(default = "default_density")]
    pub density: f64,
}

fn default_density() -> f64 {
    1.0
}

impl Default for LatticeSpec {
    fn default() -> Self {
        LatticeSpec {
            kind: LatticeKind::Bcc,
            density: default_density(),
        }
    }
}

/// `{"estimator": …, "offset": d, "reconstruction": …}`: `offset` shifts the surface
/// along its normal (world units); `reconstruction` is the continuous reconstruction of
/// the samples the gradient estimator reads (None: the lattice's default).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceSpec {
    #[serde(default)]
    pub estimator: Estimator,
    #[serde(default)]
    pub offset: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reconstruction: Option<ReconstructionFilter>,
}

impl SurfaceSpec {
    /// The reconstruction filter in effect on `kind`.
    pub fn reconstruction_on(&self, kind: LatticeKind) -> ReconstructionFilter {
        self.reconstruction
            .unwrap_or_else(|| ReconstructionFilter::default_for(kind))
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImageSpec {
    pub width: u32,
    pub height: u32,
    #[serde(default)]
    pub antialias: Antialias,
}

/// One of the scene's `"outputs"` (the files `depth.npy`, `normal.npy`; `color` is
/// `image.png`; `errors` is the comparison with a synthetic volume's analytic surface in
/// `stats.json`; `animation` is `animation.png`, the colour frames as an animated PNG).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OutputKind {
    Color,
    Depth,
    Normal,
    Errors,
    Animation,
}

impl Scene {
    /// Parse and validate a scene.
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        // serde would also read a struct from a positional array; a scene is an object.
        if !text.trim_start().starts_with('{') {
            return Err(SceneError::Parse {
                path: ".".to_string(),
                message: "expected a JSON object {\"volume\": …, \"camera\": …, \"image\": …}"
                    .to_string(),
            });
        }
        let de = &mut serde_json::Deserializer::from_str(text);
        let scene: Scene = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            SceneError::Parse {
                path,
                message: e.into_inner().to_string(),
            }
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// The iso-value on the scene's volume: `iso` when given, else the synthetic volume's
    /// own default (each field's usual iso, e.g. `PHANTOM_ISO` for the phantom), else
    /// `DEFAULT_ISO`.
    pub fn iso_on(&self, synthetic: Option<&SyntheticSpec>) -> f64 {
        self.iso
            .unwrap_or_else(|| synthetic.map_or(DEFAULT_ISO, SyntheticSpec::iso))
    }

    /// Check every value's range (`from_json` does this; call it for scenes built in code).
    pub fn validate(&self) -> Result<(), SceneError> {
        self.validate_volume()?;
        let ImageSpec { width, height, .. } = self.image;
        for (field, side) in [("image.width", width), ("image.height", height)] {
            if !(1..=MAX_IMAGE_SIDE).contains(&side) {
                return Err(invalid(
                    field,
                    format!("must be from 1 to {MAX_IMAGE_SIDE} pixels, got {side}"),
                ));
            }
        }
        if let Some(iso) = self.iso.filter(|v| !v.is_finite()) {
            return Err(invalid("iso", format!("must be finite, got {iso}")));
        }
        let density = self.lattice.density;
        if !(density.is_finite() && density > 0.0) {
            return Err(invalid(
                "lattice.density",
                format!("must be finite and > 0, got {density}"),
            ));
        }
        if let Some(filter) = self.surface.reconstruction {
            let kind = self.lattice.kind;
            if !filter.fits(kind) {
                let valid: Vec<String> = ReconstructionFilter::valid_for(kind)
                    .iter()
                    .map(|f| format!("\"{}\"", f.name()))
                    .collect();
                return Err(invalid(
                    "surface.reconstruction",
                    format!(
                        "\"{}\" is a {} filter and does not exist on {kind}; on {kind} use {}",
                        filter.name(),
                        filter.box_filter().map_or(kind, |b| b.lattice()),
                        valid.join(" or ")
                    ),
                ));
            }
        }
        if !self.surface.offset.is_finite() {
            return Err(invalid(
                "surface.offset",
                format!("must be finite, got {}", self.surface.offset),
            ));
        }
        self.validate_views()?;
        Lights::new(&self.lights).map_err(|e| invalid("lights", e))?;
        self.material
            .validate()
            .map_err(|e| invalid("material", e))?;
        self.background
            .validate()
            .map_err(|e| invalid("background", e))?;
        let mut seen = HashSet::new();
        for kind in &self.outputs {
            if !seen.insert(kind) {
                return Err(invalid(
                    "outputs",
                    format!(
                        "{} is listed twice: expected each of color, depth, normal, errors, \
                         animation at most once",
                        serde_json::to_string(kind).unwrap_or_default()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The cameras of the job's views, in frame order (one for a scene with `camera`
    /// alone; none for a scene that `validate` refuses).
    pub fn views(&self) -> Vec<CameraSpec> {
        match (&self.camera, &self.cameras, &self.orbit) {
            (Some(camera), _, Some(orbit)) => views::orbit(camera, orbit),
            (Some(camera), _, None) => vec![camera.clone()],
            (None, Some(cameras), _) => cameras.clone(),
            (None, None, _) => Vec::new(),
        }
    }

    /// Whether the frames' files are numbered (`image_0000.png`, …): a job of `cameras`
    /// or an `orbit`, however many views it has. A job with `camera` alone writes the
    /// plain names.
    pub fn numbered_frames(&self) -> bool {
        self.cameras.is_some() || self.orbit.is_some()
    }

    fn validate_views(&self) -> Result<(), SceneError> {
        views::check(
            self.camera.as_ref(),
            self.cameras.as_deref(),
            self.orbit.as_ref(),
        )?;
        let ImageSpec { width, height, .. } = self.image;
        let views = self.views();
        let pixels = views.len() as u64 * width as u64 * height as u64;
        if pixels > MAX_JOB_PIXELS {
            let field = if self.orbit.is_some() {
                "orbit.frames"
            } else {
                "cameras"
            };
            return Err(invalid(
                field,
                format!(
                    "{} views of {width}×{height} are {pixels} pixels; a job renders at most \
                     {MAX_JOB_PIXELS} pixels over all its views",
                    views.len()
                ),
            ));
        }
        // An orbit keeps the eye's distance and angle to `up`, so its frames make views
        // when its camera does.
        for (k, view) in views.iter().enumerate() {
            if let Err(e) = Camera::new(view, width, height) {
                let field = match self.cameras {
                    Some(_) => format!("cameras[{k}]"),
                    None => "camera".to_string(),
                };
                return Err(invalid(field, e));
            }
        }
        Ok(())
    }

    fn validate_volume(&self) -> Result<(), SceneError> {
        match &self.volume {
            VolumeSpec::Id(id) => {
                if id.len() <= VOLUME_ID_PREFIX.len() || !id.starts_with(VOLUME_ID_PREFIX) {
                    return Err(invalid(
                        "volume",
                        format!(
                            "expected a volume id \"{VOLUME_ID_PREFIX}…\", got \"{}\"",
                            shown(id)
                        ),
                    ));
                }
            }
            VolumeSpec::Synthetic(v) => {
                if !v.is_object() {
                    return Err(invalid(
                        "volume.synthetic",
                        format!("expected an object {{\"kind\": …, \"size\": […]}}, got {v}"),
                    ));
                }
            }
            VolumeSpec::File(f) => {
                if f.path.as_os_str().is_empty() {
                    return Err(invalid("volume.file.path", "must not be empty"));
                }
                if let Some(dims) = f.dims {
                    if dims.contains(&0) {
                        return Err(invalid(
                            "volume.file.dims",
                            format!("must all be ≥ 1, got {dims:?}"),
                        ));
                    }
                }
                if let Some(s) = f.spacing {
                    if !s.iter().all(|c| c.is_finite() && *c > 0.0) {
                        return Err(invalid(
                            "volume.file.spacing",
                            format!("must all be finite and > 0, got {s:?}"),
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}
