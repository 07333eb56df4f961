//! The command line from outside: `trace` and `render` as CONTRACT.md has them, and errors
//! as one line on stderr with a non-zero exit.

use std::process::Command;

fn latticeray(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_latticeray"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn trace_prints_one_json_line_per_point() {
    let out = latticeray(&[
        "trace",
        "--lattice",
        "bcc",
        "--from",
        "0.2,0.1,-0.3",
        "--to",
        "6,-2.5,3",
        "--spacing",
        "2",
    ]);
    assert!(out.status.success());
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(lines.len() > 3);
    assert_eq!(lines[0]["x"], serde_json::json!([0.0, 0.0, 0.0]));
    // The last point's cell holds `to`: within the BCC circumradius √5/4·a (a = 2).
    let last: Vec<f64> = lines.last().unwrap()["x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let d = ((last[0] - 6.0).powi(2) + (last[1] + 2.5).powi(2) + (last[2] - 3.0).powi(2)).sqrt();
    assert!(d <= 5f64.sqrt() / 4.0 * 2.0 + 1e-9, "{last:?}");
    let walk = latticeray(&[
        "trace",
        "--lattice",
        "fcc",
        "--from",
        "0,0,0",
        "--to",
        "3,1,0",
        "--walk",
    ]);
    assert!(walk.status.success());
}

#[test]
fn errors_are_one_line_without_a_panic() {
    for args in [
        vec![
            "trace",
            "--lattice",
            "bcc",
            "--from",
            "0,0,0",
            "--to",
            "0,0,0",
        ],
        vec![
            "trace",
            "--lattice",
            "bcc",
            "--from",
            "nan,0,0",
            "--to",
            "1,0,0",
        ],
        vec!["render", "/nonexistent/scene.json", "--out", "/tmp/x"],
    ] {
        let out = latticeray(&args);
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn render_writes_the_asked_outputs() {
    let dir = std::env::temp_dir().join(format!("latticeray-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.json");
    std::fs::write(
        &scene,
        serde_json::json!({
            "volume": {"synthetic": {"kind": "sphere", "size": [32, 32, 32], "radius": 10}},
            "camera": {"eye": [60, -40, 35], "target": [15.5, 15.5, 15.5], "fov_deg": 35},
            "image": {"width": 40, "height": 30},
            "outputs": ["color", "depth", "normal", "errors"]
        })
        .to_string(),
    )
    .unwrap();
    let out_dir = dir.join("out");
    let out = latticeray(&[
        "render",
        scene.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in ["image.png", "depth.npy", "normal.npy", "stats.json"] {
        assert!(out_dir.join(f).exists(), "{f}");
    }
    let depth = std::fs::read(out_dir.join("depth.npy")).unwrap();
    let header = String::from_utf8_lossy(&depth[..128]);
    assert!(
        header.contains("'descr': '<f4'") && header.contains("'shape': (30, 40)"),
        "{header}"
    );
    let normal = std::fs::read(out_dir.join("normal.npy")).unwrap();
    assert!(String::from_utf8_lossy(&normal[..128]).contains("'shape': (30, 40, 3)"));
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("stats.json")).unwrap()).unwrap();
    let silhouette = stats["errors"]["silhouette_mismatch"].as_f64().unwrap();
    let compared = stats["errors"]["compared_pixels"].as_f64().unwrap();
    let mismatched = (silhouette * compared / (1.0 - silhouette)).round();
    println!(
        "cli render of a sphere r=10 in 32³, 40×30: {mismatched} of {compared} pixels mismatched"
    );
    assert!(compared > 100.0 && mismatched <= 2.0, "{}", stats["errors"]);
    // A bad scene: one line naming the field.
    std::fs::write(&scene, r#"{"volume": "vol_x", "camera": {"eye": [1,2,3], "target": [0,0,0], "fovv": 3}, "image": {"width": 4, "height": 4}}"#).unwrap();
    let bad = latticeray(&[
        "render",
        scene.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("fovv"));
    // A box spline of BCC on a CC lattice: one line naming the valid filter.
    std::fs::write(
        &scene,
        serde_json::json!({
            "volume": {"synthetic": {"kind": "sphere", "size": [16, 16, 16], "radius": 5}},
            "lattice": {"kind": "cc"},
            "surface": {"reconstruction": "box_bcc_linear"},
            "camera": {"eye": [40, -30, 25], "target": [7.5, 7.5, 7.5]},
            "image": {"width": 8, "height": 8}
        })
        .to_string(),
    )
    .unwrap();
    let bad = latticeray(&[
        "render",
        scene.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("surface.reconstruction") && err.contains("\"coset_bspline\""),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
