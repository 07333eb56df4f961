//! Frame render time: the paper's case (a 100³ CT-like volume on BCC at density 2,
//! 256×256, one light, 2×2 antialiasing; the paper: 3 s on a Pentium 166) and
//! Marschner–Lobb 128³ at 256² and 512², 1 sample per pixel, on CC, BCC and FCC with both
//! tracers. "cold" includes fitting the local models the frame needs (a new surface);
//! "warm" reuses them (the same surface from another camera).
//! `cargo bench --bench render`

use criterion::{BatchSize, Criterion};
use latticeray::job::pipeline::{build_surface, lattice_volume, render_options};
use latticeray::job::{load_volume, Scene, VolumeInput};
use latticeray::render::raycast::{render, RenderStats};
use latticeray::render::{Camera, Lights};
use latticeray::surface::Surface;
use latticeray::volume::{Cancel, LatticeVolume};
use serde_json::{json, Value};

struct Case {
    name: String,
    scene: Scene,
    input: VolumeInput,
    volume: LatticeVolume,
    surface: Surface,
}

impl Case {
    /// A surface no frame has used: its local models are still to be fitted. (A clone of
    /// `surface` would carry the models its frames fitted.)
    fn fresh_surface(&self) -> Surface {
        build_surface(&self.input, &self.volume, None, &self.scene, Cancel::NEVER).unwrap()
    }
}

fn prepare(name: &str, scene: Value) -> Case {
    let scene = Scene::from_json(&scene.to_string()).unwrap();
    let input = load_volume(&scene.volume).unwrap();
    let volume = lattice_volume(&input, &scene, Cancel::NEVER)
        .unwrap()
        .volume;
    let surface = build_surface(&input, &volume, None, &scene, Cancel::NEVER).unwrap();
    Case {
        name: name.to_string(),
        scene,
        input,
        volume,
        surface,
    }
}

fn frame(case: &Case, surface: &Surface) -> RenderStats {
    let s = &case.scene;
    let camera = Camera::new(&s.views()[0], s.image.width, s.image.height).unwrap();
    let lights = Lights::new(&s.lights).unwrap();
    let opts = render_options(s, &lights, false, false);
    render(surface, &camera, &opts, &|_| true).unwrap().1
}

fn cases() -> Vec<Case> {
    let mut v = vec![prepare(
        "paper: phantom 100³ → bcc ρ2, 256², 2×2 AA, 1 light",
        json!({
            "volume": {"synthetic": {"kind": "phantom", "size": [100, 100, 100]}},
            "lattice": {"kind": "bcc", "density": 2},
            "iso": 0.1,
            "camera": {"eye": [230, -160, 120], "target": [49.5, 49.5, 49.5], "fov_deg": 30},
            "image": {"width": 256, "height": 256, "antialias": 2},
            "lights": [{"direction": [1, -1, 1]}]
        }),
    )];
    for kind in ["cc", "bcc", "fcc"] {
        for tracer in ["line", "walk"] {
            for size in [256, 512] {
                v.push(prepare(
                    &format!("ml 128³ {kind} {tracer} {size}²"),
                    json!({
                        "volume": {"synthetic": {"kind": "marschner_lobb", "size": [128, 128, 128]}},
                        "lattice": {"kind": kind, "density": 1},
                        "tracer": tracer,
                        "camera": {"eye": [300, -200, 260], "target": [63.5, 63.5, 63.5], "fov_deg": 30},
                        "image": {"width": size, "height": size}
                    }),
                ));
            }
        }
    }
    v
}

fn main() {
    let mut c = Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(300))
        .measurement_time(std::time::Duration::from_secs(2))
        .sample_size(10)
        .configure_from_args();
    for case in cases() {
        let fresh = case.fresh_surface();
        let t = std::time::Instant::now();
        let stats = frame(&case, &fresh);
        let cold = t.elapsed();
        println!(
            "{}: {} rays, {:.1} steps/ray (max {}), {} hits, cold frame {:.1} ms",
            case.name,
            stats.rays,
            stats.steps_total as f64 / stats.rays as f64,
            stats.steps_max,
            stats.hits,
            cold.as_secs_f64() * 1e3
        );
        c.bench_function(&format!("{} / warm", case.name), |b| {
            b.iter(|| frame(&case, &case.surface))
        });
        c.bench_function(&format!("{} / cold", case.name), |b| {
            b.iter_batched(
                || case.fresh_surface(),
                |s| frame(&case, &s),
                BatchSize::LargeInput,
            )
        });
    }
    c.final_summary();
}
