//! The bench matrix: which scenes are run. Every signal is a synthetic volume of one cubic
//! size n; the lattice density ρ sets the sample count (ρ·n³ on every lattice), so the
//! same ρ gives the same count on CC, BCC and FCC and the world, camera and analytic
//! truth stay the same across the whole matrix.

use serde::Serialize;
use serde_json::json;

use crate::job::scene::{estimator_name, tracer_name, SceneError};
use crate::job::Scene;
use crate::lattice::{LatticeKind, Tracer};
use crate::render::Antialias;
use crate::surface::Estimator;

/// A test signal: a synthetic volume with an analytic truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Signal {
    Sphere,
    Torus,
    MarschnerLobb,
    Phantom,
}

impl Signal {
    pub const ALL: [Signal; 4] = [
        Signal::Sphere,
        Signal::Torus,
        Signal::MarschnerLobb,
        Signal::Phantom,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Signal::Sphere => "sphere",
            Signal::Torus => "torus",
            Signal::MarschnerLobb => "marschner_lobb",
            Signal::Phantom => "phantom",
        }
    }
}

/// What the matrix spans and how big each scene is.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchConfig {
    /// Side n of the synthetic volumes' cubic grid (world [0, n − 1]³).
    pub size: usize,
    /// Lattice densities ρ: ρ·n³ samples.
    pub densities: Vec<f64>,
    /// Image side, pixels.
    pub image: u32,
    pub signals: Vec<Signal>,
    pub lattices: Vec<LatticeKind>,
    pub estimators: Vec<Estimator>,
    pub tracers: Vec<Tracer>,
    pub antialias: Vec<Antialias>,
}

/// Five densities, a factor 2 apart: 1/4 to 4 times the cubic grid's sample count.
const DENSITIES: [f64; 5] = [0.25, 0.5, 1.0, 2.0, 4.0];

impl BenchConfig {
    /// The whole matrix at n = 64 (16k to 1M samples) and 128² pixels.
    pub fn full() -> Self {
        BenchConfig {
            size: 64,
            image: 128,
            ..Self::quick()
        }
    }

    /// The whole matrix at n = 32 (8k to 131k samples) and 64² pixels.
    pub fn quick() -> Self {
        BenchConfig {
            size: 32,
            densities: DENSITIES.to_vec(),
            image: 64,
            signals: Signal::ALL.to_vec(),
            lattices: vec![LatticeKind::Cc, LatticeKind::Bcc, LatticeKind::Fcc],
            estimators: vec![Estimator::Moments, Estimator::Gradient],
            tracers: vec![Tracer::Line, Tracer::Walk],
            antialias: vec![Antialias::Grid(1), Antialias::Grid(2), Antialias::Adaptive],
        }
    }

    /// Every cell, signals outermost (so one signal's cells run together).
    pub fn cells(&self) -> Vec<Cell> {
        let mut cells = Vec::new();
        for &signal in &self.signals {
            for &lattice in &self.lattices {
                for &density in &self.densities {
                    for &estimator in &self.estimators {
                        for &tracer in &self.tracers {
                            for &antialias in &self.antialias {
                                cells.push(Cell {
                                    signal,
                                    lattice,
                                    density,
                                    estimator,
                                    tracer,
                                    antialias,
                                });
                            }
                        }
                    }
                }
            }
        }
        cells
    }
}

/// One scene of the matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub signal: Signal,
    pub lattice: LatticeKind,
    pub density: f64,
    pub estimator: Estimator,
    pub tracer: Tracer,
    pub antialias: Antialias,
}

impl Cell {
    /// The scene, through the same JSON a user would write (at the signal's own default
    /// iso). The camera looks at the box centre from about three box sides away, so the
    /// whole box is in view.
    pub fn scene(&self, config: &BenchConfig) -> Result<Scene, SceneError> {
        let n = config.size;
        let side = (n - 1) as f64;
        let c = side / 2.0;
        let eye = [c + 2.0 * side, c - 1.5 * side, c + 1.5 * side];
        let antialias = match self.antialias {
            Antialias::Grid(k) => json!(k),
            Antialias::Adaptive => json!("adaptive"),
        };
        let scene = json!({
            "volume": {"synthetic": {"kind": self.signal.name(), "size": [n, n, n]}},
            "lattice": {"kind": self.lattice.to_string(), "density": self.density},
            "surface": {"estimator": estimator_name(self.estimator)},
            "tracer": tracer_name(self.tracer),
            "camera": {"eye": eye, "target": [c, c, c], "up": [0, 0, 1], "fov_deg": 30},
            "image": {"width": config.image, "height": config.image, "antialias": antialias},
            "lights": [{"direction": [1, -1, 1]}],
            "outputs": ["color", "depth", "normal", "errors"]
        });
        Scene::from_json(&scene.to_string())
    }
}
