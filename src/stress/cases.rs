//! A stress case: a scene (through the same JSON a user writes), optionally a cubic volume
//! built in code, and what must come of it.

use std::sync::Arc;

use serde_json::{json, Value};

use crate::job::scene::{OutputKind, VolumeSpec};
use crate::job::truth::FrameErrors;
use crate::job::{load_volume, run, Scene, VolumeInput};
use crate::lattice::LatticeKind;
use crate::volume::CubicVolume;

use super::check::{check_output, Tolerance};

/// What a case must give.
#[derive(Debug, Clone, PartialEq)]
pub enum Expect {
    /// A frame that passes the checks within this tolerance.
    Render(Tolerance),
    /// An error, on one line, whose message holds each of these words (any case).
    Error(&'static [&'static str]),
}

/// One case of the suite.
#[derive(Debug, Clone)]
pub struct StressCase {
    pub group: &'static str,
    pub name: String,
    scene: Value,
    volume: Option<Arc<CubicVolume>>,
    expect: Expect,
}

/// The id a cubic case's scene names (the volume itself is handed to `job::run`).
const CUBIC_ID: &str = "vol_stress";

impl StressCase {
    /// A scene with its own (synthetic) volume.
    pub fn scene(group: &'static str, name: String, scene: Value, expect: Expect) -> Self {
        StressCase {
            group,
            name,
            scene,
            volume: None,
            expect,
        }
    }

    /// A scene over a cubic volume built in code (its `volume` field is replaced).
    pub fn cubic(
        group: &'static str,
        name: String,
        volume: CubicVolume,
        mut scene: Value,
        expect: Expect,
    ) -> Self {
        scene["volume"] = json!(CUBIC_ID);
        StressCase {
            group,
            name,
            scene,
            volume: Some(Arc::new(volume)),
            expect,
        }
    }

    /// What the case must give.
    pub fn expect(&self) -> &Expect {
        &self.expect
    }

    /// Ok when the case gave what it expects, with the frame's errors against the analytic
    /// truth where it has one; else what went wrong.
    pub fn run(&self) -> Result<Option<FrameErrors>, String> {
        match (self.render(), &self.expect) {
            (Ok((problems, errors)), Expect::Render(_)) if problems.is_empty() => Ok(errors),
            (Ok((problems, _)), Expect::Render(_)) => Err(problems.join("; ")),
            (Ok(_), Expect::Error(words)) => {
                Err(format!("rendered, expected an error mentioning {words:?}"))
            }
            (Err(msg), Expect::Error(words)) => {
                let lower = msg.to_lowercase();
                let clear = !msg.contains('\n') && !msg.is_empty();
                let names_it = words.iter().all(|w| lower.contains(&w.to_lowercase()));
                if clear && names_it {
                    Ok(None)
                } else {
                    Err(format!("error {msg:?} does not clearly mention {words:?}"))
                }
            }
            (Err(msg), Expect::Render(_)) => Err(format!("failed: {msg}")),
        }
    }

    /// The job's problems against the tolerance and its errors against the truth, or its
    /// error message.
    fn render(&self) -> Result<(Vec<String>, Option<FrameErrors>), String> {
        let mut scene = Scene::from_json(&self.scene.to_string()).map_err(|e| e.to_string())?;
        // A synthetic case is checked against its analytic truth too.
        let synthetic = self.volume.is_none() && matches!(scene.volume, VolumeSpec::Synthetic(_));
        if synthetic && !scene.outputs.contains(&OutputKind::Errors) {
            scene.outputs.push(OutputKind::Errors);
        }
        let input = match &self.volume {
            Some(v) => VolumeInput::Cubic(Arc::clone(v)),
            None => load_volume(&scene.volume).map_err(|e| e.to_string())?,
        };
        let output = run(&scene, &input, &|_| true).map_err(|e| e.to_string())?;
        let tol = match &self.expect {
            Expect::Render(t) => *t,
            Expect::Error(_) => Tolerance::LOOSE,
        };
        Ok((check_output(&output, &input, &tol), output.stats.errors))
    }
}

pub const LATTICES: [LatticeKind; 3] = [LatticeKind::Cc, LatticeKind::Bcc, LatticeKind::Fcc];

/// A scene of a synthetic sphere of `size`³ (radius (n − 1)/3 at the box centre).
pub fn sphere_scene(
    lattice: LatticeKind,
    estimator: &str,
    size: usize,
    camera: Value,
    image: [u32; 2],
) -> Value {
    json!({
        "volume": {"synthetic": {"kind": "sphere", "size": [size, size, size]}},
        "lattice": {"kind": lattice.to_string(), "density": 1},
        "surface": {"estimator": estimator},
        "camera": camera,
        "image": {"width": image[0], "height": image[1]},
        "outputs": ["color", "depth", "normal"]
    })
}

/// An up vector not parallel to `d`: the axis along which d is smallest.
pub fn up_for(d: [f64; 3]) -> [f64; 3] {
    let axis = (0..3)
        .min_by(|&a, &b| d[a].abs().total_cmp(&d[b].abs()))
        .unwrap_or(2);
    let mut up = [0.0; 3];
    up[axis] = 1.0;
    up
}

pub const ESTIMATORS: [&str; 2] = ["moments", "gradient"];
