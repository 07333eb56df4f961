//! Parsing and validation of the synthetic volume description.

use latticeray::volume::synthetic::{Shape, SyntheticSpec};

fn parse(json: &str) -> Result<SyntheticSpec, String> {
    SyntheticSpec::from_json(json).map_err(|e| e.to_string())
}

#[test]
fn defaults_are_filled_in() {
    let s = parse(r#"{"kind": "sphere", "size": [64, 64, 31]}"#).unwrap();
    assert_eq!(s.size(), [64, 64, 31]);
    assert_eq!(s.world_max(), [63.0, 63.0, 30.0]);
    assert_eq!(
        *s.shape(),
        Shape::Sphere {
            radius: 10.0,
            center: [31.5, 31.5, 15.0]
        }
    );

    let t = parse(r#"{"kind": "torus", "size": [41, 41, 41], "minor_radius": 3}"#).unwrap();
    assert_eq!(
        *t.shape(),
        Shape::Torus {
            major_radius: 10.0,
            minor_radius: 3.0,
            center: [20.0; 3]
        }
    );

    let m = parse(r#"{"kind": "marschner_lobb", "size": [41, 41, 41]}"#).unwrap();
    assert_eq!(
        *m.shape(),
        Shape::MarschnerLobb {
            alpha: 0.25,
            fm: 6.0
        }
    );
    assert_eq!(m.iso(), 0.5);

    let p = parse(r#"{"size": [32, 32, 32], "kind": "phantom"}"#).unwrap();
    assert_eq!(*p.shape(), Shape::Phantom);
    assert_eq!(p.iso(), 0.1);
}

#[test]
fn explicit_parameters_are_kept() {
    let s = parse(r#"{"kind": "sphere", "size": [8, 8, 8], "radius": 2.5, "center": [1, 2, 3]}"#)
        .unwrap();
    assert_eq!(
        *s.shape(),
        Shape::Sphere {
            radius: 2.5,
            center: [1.0, 2.0, 3.0]
        }
    );
}

#[test]
fn unknown_fields_are_named() {
    for (json, field) in [
        (
            r#"{"kind": "sphere", "size": [8, 8, 8], "radius": 2, "colour": 1}"#,
            "colour",
        ),
        (
            r#"{"kind": "phantom", "size": [8, 8, 8], "radius": 2}"#,
            "radius",
        ),
        (
            r#"{"kind": "marschner_lobb", "size": [8, 8, 8], "fM": 6}"#,
            "fM",
        ),
        (
            r#"{"kind": "torus", "size": [8, 8, 8], "major": 3}"#,
            "major",
        ),
    ] {
        let e = parse(json).unwrap_err();
        assert!(
            e.contains(&format!("unknown field `{field}`")),
            "{json}: {e}"
        );
    }
}

#[test]
fn unknown_kind_and_missing_fields_are_errors() {
    let e = parse(r#"{"kind": "cube", "size": [8, 8, 8]}"#).unwrap_err();
    assert!(e.contains("unknown variant `cube`"), "{e}");
    let e = parse(r#"{"size": [8, 8, 8]}"#).unwrap_err();
    assert!(e.contains("missing field `kind`"), "{e}");
    let e = parse(r#"{"kind": "sphere"}"#).unwrap_err();
    assert!(e.contains("missing field `size`"), "{e}");
}

#[test]
fn bad_values_say_what_was_expected() {
    for (json, needle) in [
        (
            r#"{"kind": "sphere", "size": [1, 8, 8]}"#,
            "`size` must be three integers ≥ 2",
        ),
        (
            r#"{"kind": "sphere", "size": [8, 8]}"#,
            "expected an array of length 3",
        ),
        (
            r#"{"kind": "sphere", "size": [8, 8, -8]}"#,
            "invalid value: integer `-8`",
        ),
        (
            r#"{"kind": "sphere", "size": [8, 8, 8.5]}"#,
            "invalid type: floating point",
        ),
        (
            r#"{"kind": "sphere", "size": [100000, 100000, 100000]}"#,
            "`size` must be",
        ),
        (
            r#"{"kind": "sphere", "size": [8, 8, 8], "radius": -1}"#,
            "`radius` must be a finite number > 0, got -1",
        ),
        (
            r#"{"kind": "sphere", "size": [8, 8, 8], "radius": "big"}"#,
            "invalid type: string",
        ),
        (
            r#"{"kind": "torus", "size": [8, 8, 8], "minor_radius": 0}"#,
            "`minor_radius` must be",
        ),
        (
            r#"{"kind": "marschner_lobb", "size": [8, 8, 8], "alpha": -0.5}"#,
            "`alpha` must be",
        ),
        (
            r#"{"kind": "marschner_lobb", "size": [8, 8, 8], "fm": 1000}"#,
            "`fm` must be a number in [0, 100]",
        ),
    ] {
        let e = parse(json).unwrap_err();
        assert!(e.contains(needle), "{json}: {e}");
    }
    let e = SyntheticSpec::new(
        [8; 3],
        Shape::Sphere {
            radius: 2.0,
            center: [f64::NAN, 0.0, 0.0],
        },
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("`center` must be three finite numbers"),
        "{e}"
    );
}

#[test]
fn serialising_round_trips_with_defaults_resolved() {
    let s = parse(r#"{"kind": "torus", "size": [21, 21, 11]}"#).unwrap();
    let text = serde_json::to_string(&s).unwrap();
    assert!(
        text.contains(r#""kind":"torus""#) && text.contains(r#""major_radius":2.5"#),
        "{text}"
    );
    assert_eq!(parse(&text).unwrap(), s);
}
