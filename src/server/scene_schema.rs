//! JSON Schemas of the scene and of a synthetic volume, for the
//! OpenAPI document. The scene types live in `job` and `volume`, which know nothing of
//! OpenAPI; the test below checks that every field they serialise is described here.

use utoipa::openapi::schema::{
    AdditionalProperties, ArrayBuilder, ArrayItems, ObjectBuilder, OneOfBuilder, Schema, Type,
};
use utoipa::openapi::{Ref, RefOr};

use crate::job::reconstruction::ReconstructionFilter;
use crate::job::views::MAX_VIEWS;

pub const SCENE: &str = "Scene";
pub const SYNTHETIC: &str = "Synthetic";

fn of_type(t: Type, description: &str) -> ObjectBuilder {
    ObjectBuilder::new()
        .schema_type(t)
        .description(Some(description))
}

fn number(description: &str) -> Schema {
    of_type(Type::Number, description).into()
}

fn positive(description: &str) -> Schema {
    of_type(Type::Number, description)
        .exclusive_minimum(Some(0.0))
        .into()
}

fn at_least(min: f64, description: &str) -> Schema {
    of_type(Type::Number, description).minimum(Some(min)).into()
}

fn vec3(description: &str) -> Schema {
    ArrayBuilder::new()
        .items(of_type(Type::Number, "world units"))
        .min_items(Some(3))
        .max_items(Some(3))
        .description(Some(description))
        .into()
}

fn one_of_strings(values: &[&str], description: &str) -> Schema {
    of_type(Type::String, description)
        .enum_values(Some(values.iter().copied()))
        .into()
}

/// An object that refuses unknown fields.
fn object(description: &str, props: Vec<(&str, RefOr<Schema>)>, required: &[&str]) -> Schema {
    let mut b = of_type(Type::Object, description)
        .additional_properties(Some(AdditionalProperties::<Schema>::FreeForm(false)));
    for (name, schema) in props {
        b = b.property(name, schema);
    }
    for r in required {
        b = b.required(*r);
    }
    b.into()
}

fn s(schema: Schema) -> RefOr<Schema> {
    RefOr::T(schema)
}

fn items(schema: Schema) -> ArrayItems {
    ArrayItems::RefOrSchema(Box::new(RefOr::T(schema)))
}

fn reference(name: &str) -> RefOr<Schema> {
    RefOr::Ref(Ref::from_schema_name(name))
}

/// `{"kind": …, "size": [nx, ny, nz], …}`: one schema per kind, each with only its own
/// parameters (the service refuses another kind's).
pub fn synthetic() -> Schema {
    let size = || {
        s(ArrayBuilder::new()
            .items(of_type(Type::Integer, "samples").minimum(Some(2)))
            .min_items(Some(3))
            .max_items(Some(3))
            .description(Some("cubic grid size; world box [0, n − 1] per axis"))
            .into())
    };
    let center = || s(vec3("centre (default the box centre)"));
    let kind = |name: &str, description: &str, params: Vec<(&str, RefOr<Schema>)>| {
        let mut props = vec![
            ("kind", s(one_of_strings(&[name], "the field"))),
            ("size", size()),
        ];
        props.extend(params);
        object(description, props, &["kind", "size"])
    };
    OneOfBuilder::new()
        .item(kind(
            "sphere",
            "A ball: at iso 0.5 the object is exactly |x − center| ≤ radius.",
            vec![
                ("radius", s(positive("radius (default m/3, m = min n − 1)"))),
                ("center", center()),
            ],
        ))
        .item(kind(
            "torus",
            "A torus about the z axis through `center`.",
            vec![
                ("major_radius", s(positive("R (default m/4)"))),
                ("minor_radius", s(positive("r (default m/10)"))),
                ("center", center()),
            ],
        ))
        .item(kind(
            "marschner_lobb",
            "The Marschner–Lobb test signal over the box.",
            vec![
                ("alpha", s(number("α ≥ 0 (default 0.25)"))),
                ("fm", s(number("f_M in [0, 100] (default 6)"))),
            ],
        ))
        .item(kind(
            "phantom",
            "A CT-like phantom of nested ellipsoids (Shepp–Logan style).",
            vec![],
        ))
        .description(Some(
            "An analytic volume (object = value ≥ iso); parameters of other kinds are refused.",
        ))
        .into()
}

/// The body of `POST /v1/jobs`.
pub fn scene() -> Schema {
    let volume_id = of_type(Type::String, "a volume id from POST /v1/volumes")
        .pattern(Some("^vol_[a-z0-9_]+$"));
    let volume = OneOfBuilder::new()
        .item(volume_id)
        .item(object(
            "an analytic volume, sampled directly on the lattice",
            vec![("synthetic", reference(SYNTHETIC))],
            &["synthetic"],
        ))
        .description(Some(
            "the input; {\"file\": …} is for the command line only (400 over HTTP)",
        ));
    let antialias = OneOfBuilder::new()
        .item(
            of_type(Type::Integer, "N×N samples per pixel")
                .minimum(Some(1))
                .maximum(Some(8)),
        )
        .item(one_of_strings(
            &["adaptive"],
            "more samples where an edge shows",
        ))
        .description(Some("default 1"));
    let side = |d: &str| -> RefOr<Schema> {
        s(of_type(Type::Integer, d)
            .minimum(Some(1))
            .maximum(Some(crate::job::scene::MAX_IMAGE_SIDE))
            .into())
    };
    let light = object(
        "a directional light",
        vec![
            ("direction", s(vec3("from the surface towards the light"))),
            ("intensity", s(number("default 1"))),
        ],
        &["direction"],
    );
    let outputs = ArrayBuilder::new()
        .items(items(one_of_strings(
            &["color", "depth", "normal", "errors", "animation"],
            "image.png, depth.npy, normal.npy (per frame); errors: stats.errors against the \
             analytic surface (synthetic volumes only); animation.png (the colour frames as \
             an animated PNG)",
        )))
        .unique_items(true)
        .description(Some("default [\"color\"]"));
    object(
        "One render job. Unknown fields are errors naming the field.",
        vec![
            ("volume", s(volume.into())),
            (
                "lattice",
                s(object(
                    "the lattice the volume is sampled on (default bcc, density 1)",
                    vec![
                        ("kind", s(one_of_strings(&["cc", "bcc", "fcc"], "lattice"))),
                        (
                            "density",
                            s(positive("samples per input sample (default 1)")),
                        ),
                    ],
                    &["kind"],
                )),
            ),
            (
                "iso",
                s(number(
                    "iso-value; object = value ≥ iso (default: the synthetic volume's own, \
                     0.1 for phantom; else 0.5)",
                )),
            ),
            (
                "surface",
                s(object(
                    "the smooth surface",
                    vec![
                        (
                            "estimator",
                            s(one_of_strings(
                                &["moments", "gradient", "analytic"],
                                "default gradient; analytic: synthetic volumes only, a diagnostic",
                            )),
                        ),
                        (
                            "offset",
                            s(number("along the normal, world units (default 0)")),
                        ),
                        (
                            "reconstruction",
                            s(one_of_strings(
                                &ReconstructionFilter::ALL.map(ReconstructionFilter::name),
                                "the reconstruction of lattice samples the gradient estimator \
                                 reads; box_bcc_* on bcc only, box_fcc_six on fcc only, \
                                 coset_bspline on every lattice (the default); a filter of \
                                 another lattice is a 400",
                            )),
                        ),
                    ],
                    &[],
                )),
            ),
            (
                "tracer",
                s(one_of_strings(
                    &["line", "walk"],
                    "default line (the paper's)",
                )),
            ),
            ("camera", s(camera())),
            (
                "cameras",
                s(ArrayBuilder::new()
                    .items(items(camera()))
                    .min_items(Some(1))
                    .max_items(Some(MAX_VIEWS))
                    .description(Some(
                        "several views instead of `camera`, rendered from one surface: \
                         frame k is cameras[k] (image_KKKK.png, …)",
                    ))
                    .into()),
            ),
            (
                "orbit",
                s(object(
                    "with `camera`: frame k of N turns the eye about `target` around `up` \
                     by k·degrees/N (right-handed; frame 0 is the camera; a full turn does \
                     not repeat its first frame)",
                    vec![
                        (
                            "frames",
                            s(of_type(Type::Integer, "views, 1 to 360")
                                .minimum(Some(1))
                                .maximum(Some(MAX_VIEWS as f64))
                                .into()),
                        ),
                        ("degrees", s(number("the whole turn, finite (default 360)"))),
                    ],
                    &["frames"],
                )),
            ),
            (
                "image",
                s(object(
                    "the frame",
                    vec![
                        ("width", side("pixels")),
                        ("height", side("pixels")),
                        ("antialias", s(antialias.into())),
                    ],
                    &["width", "height"],
                )),
            ),
            (
                "lights",
                s(ArrayBuilder::new()
                    .items(items(light))
                    .description(Some("none = one headlight"))
                    .into()),
            ),
            ("outputs", s(outputs.into())),
            (
                "material",
                s(object(
                    "Blinn–Phong material",
                    vec![
                        ("color", s(vec3("RGB in 0..1"))),
                        ("ambient", s(at_least(0.0, "weight ≥ 0"))),
                        ("diffuse", s(at_least(0.0, "weight ≥ 0"))),
                        ("specular", s(at_least(0.0, "weight ≥ 0"))),
                        ("shininess", s(at_least(1.0, "exponent ≥ 1"))),
                    ],
                    &[],
                )),
            ),
            ("background", s(vec3("RGB in 0..1 (default black)"))),
            (
                "shadows",
                s(of_type(Type::Boolean, "shadow rays towards each light").into()),
            ),
        ],
        &["volume", "image"],
    )
}

/// One view's camera (`camera`, and each of `cameras`).
fn camera() -> Schema {
    object(
        "the camera: rays from `eye` through the image towards `target`",
        vec![
            ("eye", s(vec3("ray origin"))),
            ("target", s(vec3("looked at"))),
            ("up", s(vec3("default [0, 0, 1]"))),
            (
                "projection",
                s(one_of_strings(
                    &["perspective", "orthographic"],
                    "default perspective",
                )),
            ),
            (
                "fov_deg",
                s(positive("perspective: vertical angle (default 30)")),
            ),
            (
                "height",
                s(positive("orthographic: view height, world units")),
            ),
            (
                "space",
                s(one_of_strings(
                    &["world", "scanner"],
                    "default world; scanner: eye, target, up and the lights in \
                     the volume's scanner RAS space (mm)",
                )),
            ),
        ],
        &["eye", "target"],
    )
}

/// The `$ref` of a component schema.
pub fn schema_ref(name: &str) -> RefOr<Schema> {
    reference(name)
}

#[cfg(test)]
mod tests {
    use crate::job::Scene;
    use serde_json::Value;

    fn properties(schema: &Value) -> Vec<String> {
        schema["properties"]
            .as_object()
            .map(|m| m.keys().cloned().collect())
            .unwrap_or_default()
    }

    /// Every field the scene types serialise is described (nested objects included).
    #[test]
    fn schema_describes_every_scene_field() {
        let text = r#"{"volume": {"synthetic": {"kind": "torus", "size": [8, 8, 8]}},
            "camera": {"eye": [9, 9, 9], "target": [3, 3, 3], "projection": "orthographic",
                       "height": 4},
            "orbit": {"frames": 2, "degrees": 90},
            "image": {"width": 4, "height": 4},
            "lights": [{"direction": [0, 0, 1]}]}"#;
        let scene = serde_json::to_value(Scene::from_json(text).unwrap()).unwrap();
        let schema = serde_json::to_value(super::scene()).unwrap();
        let top = properties(&schema);
        for (key, value) in scene.as_object().unwrap() {
            assert!(top.contains(key), "scene field `{key}` not in the schema");
            if value.is_object() && key != "volume" {
                let nested = properties(&schema["properties"][key]);
                for inner in value.as_object().unwrap().keys() {
                    assert!(nested.contains(inner), "`{key}.{inner}` not in the schema");
                }
            }
        }
        let kinds = serde_json::to_value(super::synthetic()).unwrap();
        let kinds = kinds["oneOf"].as_array().unwrap().clone();
        assert_eq!(kinds.len(), 4);
        for (n, kind) in ["sphere", "torus", "marschner_lobb", "phantom"]
            .iter()
            .enumerate()
        {
            assert_eq!(kinds[n]["properties"]["kind"]["enum"][0], *kind);
            let synthetic = properties(&kinds[n]);
            let text = format!(r#"{{"kind": "{kind}", "size": [8, 8, 8]}}"#);
            let spec = crate::volume::synthetic::SyntheticSpec::from_json(&text).unwrap();
            for key in serde_json::to_value(spec)
                .unwrap()
                .as_object()
                .unwrap()
                .keys()
            {
                assert!(
                    synthetic.contains(key),
                    "synthetic `{key}` not in the schema"
                );
            }
        }
    }
}
