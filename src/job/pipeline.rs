//! The stages of a render job, each as a function: the volume onto the lattice (sampled
//! directly for synthetic volumes, resampled with the cubic B-spline for cubic ones, taken
//! as it is when it already is on that lattice), the smooth surface, and the frame with
//! its stats. `driver` runs them in order.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use crate::geometry::Affine;
use crate::render::raycast::{render, RenderOptions, RenderStats};
use crate::render::{Camera, CameraSpace, CameraSpec, Frame, LightSpec, Lights};
use crate::surface::{
    Estimator, EstimatorSource, MomentOperator, Reconstruction, Surface, SurfaceParams,
};
use crate::volume::bspline::BSpline;
use crate::volume::placement::Placement;
use crate::volume::reconstruction::{BoxSpline, LatticeSpline, SolveOptions};
use crate::volume::resample::{coincides_with_input, resample_with, resampling_placement};
use crate::volume::synthetic::{sample_on_lattice, SyntheticSpec};
use crate::volume::threshold::{threshold_on_lattice, ThresholdCounts};
use crate::volume::{AnalyticScalarField, Cancel, CubicVolume, LatticeVolume, ScalarField};

use super::driver::{JobOutput, Progress};
use super::input::VolumeInput;
use super::scene::{estimator_name, tracer_name, OutputKind, Scene};
use super::stats::{FrameStats, JobStats, LatticeStats, StepsPerRay, Timings};
use super::truth::ErrorTally;
use super::JobError;

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The input on the scene's lattice.
pub struct OnLattice {
    pub volume: LatticeVolume,
    /// Why resampling was skipped, if it was.
    pub skipped: Option<String>,
    /// A cubic input's interpolating spline, when resampling computed it: the surface
    /// stage reads the same spline instead of filtering the input again.
    pub spline: Option<Arc<BSpline>>,
}

/// The input on the scene's lattice (see `OnLattice`).
pub fn lattice_volume(
    input: &VolumeInput,
    scene: &Scene,
    cancel: Cancel<'_>,
) -> Result<OnLattice, JobError> {
    let (kind, density) = (scene.lattice.kind, scene.lattice.density);
    let done = |volume, skipped: &str| OnLattice {
        volume,
        skipped: Some(skipped.into()),
        spline: None,
    };
    match input {
        VolumeInput::Synthetic(spec) => Ok(done(
            sample_on_lattice(spec, kind, density)?,
            "synthetic volume: sampled directly on the lattice from its analytic field",
        )),
        VolumeInput::Cubic(v) => {
            let r = resample_with(v, kind, density, false, cancel)?;
            Ok(OnLattice {
                volume: r.volume,
                skipped: r.skipped.map(str::to_string),
                spline: r.spline.map(Arc::new),
            })
        }
        VolumeInput::Lattice(v) => {
            let same_kind = v.lattice.kind == kind;
            if same_kind && (density - 1.0).abs() < 1e-9 {
                Ok(done(
                    v.as_ref().clone(),
                    "the volume is already on this lattice",
                ))
            } else {
                Err(JobError::Unsupported(format!(
                    "the volume is sampled on {} at its own density; render it with \
                     \"lattice\": {{\"kind\": \"{}\", \"density\": 1}}",
                    v.lattice.kind, v.lattice.kind
                )))
            }
        }
    }
}

/// Whether the scene's surface reads nothing of a cubic input's lattice samples but their
/// sides of iso: the gradient estimator marches the input's own spline, and the samples
/// only say which cells hold the surface (an offset surface estimates every band cell).
pub fn needs_sides_only(scene: &Scene) -> bool {
    scene.surface.estimator == Estimator::Gradient && scene.surface.offset == 0.0
}

/// Whether the scene's lattice over `volume` is the input grid itself (CC at density 1
/// over isotropic spacing): its samples are copied, no spline is needed to resample.
pub fn lattice_is_input_grid(volume: &CubicVolume, scene: &Scene) -> bool {
    coincides_with_input(scene.lattice.kind, scene.lattice.density, volume.spacing)
}

/// A cubic input's interpolating spline and the scene's lattice over it, its samples left
/// for the surface stage to threshold where the surface can be; None when the lattice is
/// the input grid itself (the samples are copied, nothing to save).
pub fn spline_on_lattice(
    volume: &CubicVolume,
    scene: &Scene,
    cancel: Cancel<'_>,
) -> Result<Option<(Placement, BSpline)>, JobError> {
    if lattice_is_input_grid(volume, scene) {
        return Ok(None);
    }
    let placement = resampling_placement(volume, scene.lattice.kind, scene.lattice.density)?;
    let spline = BSpline::interpolate_with(volume, cancel)?;
    Ok(Some((placement, spline)))
}

/// `spline_on_lattice` of an input the job reads no further (the lattice not its grid):
/// the coefficients take the samples' buffer when nothing else holds the volume
/// (`BSpline::interpolate_shared`), so a one-shot job never holds both.
pub fn spline_on_lattice_taking(
    volume: Arc<CubicVolume>,
    scene: &Scene,
    cancel: Cancel<'_>,
) -> Result<(Placement, BSpline), JobError> {
    let placement = resampling_placement(&volume, scene.lattice.kind, scene.lattice.density)?;
    let spline = BSpline::interpolate_shared(volume, cancel)?;
    Ok((placement, spline))
}

/// Why the resample stage of `spline_on_lattice` evaluated nothing.
pub const SKIP_SIDES_ONLY: &str = "the surface reads only the samples' sides of iso: they are \
    evaluated at the surface stage, in the blocks of the spline whose range straddles iso";

/// The surface of a cubic input on `placement` from its `spline`, the lattice samples
/// thresholded block by block (`needs_sides_only` scenes), with the thresholding's counts.
/// The input itself is not read: its box is the spline's.
pub fn build_surface_on_sides(
    placement: &Placement,
    spline: &Arc<BSpline>,
    scene: &Scene,
    cancel: Cancel<'_>,
) -> Result<(Surface, ThresholdCounts), JobError> {
    // A cubic input is samples: no analytic volume gives its iso.
    let iso = scene.iso_on(None);
    let sides = threshold_on_lattice(spline, placement, iso, cancel)?;
    let params = SurfaceParams {
        iso,
        offset: 0.0,
        world_max: spline.world_max(),
    };
    let a = placement.lattice.spacing();
    let r = Reconstruction::new(spline.clone(), iso, params.world_max, a);
    let surface = Surface::build_on_sides(placement.lattice, sides.sides, r, &params)?;
    Ok((surface, sides.counts))
}

/// How far the lattice spline's coefficients are solved for a render: the solve's slow
/// modes are patterns alternating between cosets, which smooth data hardly excites, so a
/// relative residual of 1e-3 renders the same figures as 1e-6 for a small part of the work.
const RENDER_SOLVE: SolveOptions = SolveOptions {
    tolerance: 1e-3,
    max_iterations: 4000,
};

/// How far a box spline's coefficients are solved: its shifts are a stable basis, so the
/// solve reaches 1e-6 in a few tens of iterations.
const BOX_SOLVE: SolveOptions = SolveOptions {
    tolerance: 1e-6,
    max_iterations: 1000,
};

/// The continuous reconstruction of a lattice volume's own samples that the scene asks
/// for (or its lattice's default).
fn lattice_field(
    volume: &LatticeVolume,
    scene: &Scene,
    cancel: Cancel<'_>,
) -> Result<Arc<dyn ScalarField>, JobError> {
    let filter = scene.surface.reconstruction_on(volume.lattice.kind);
    if !filter.fits(volume.lattice.kind) {
        return Err(JobError::Unsupported(format!(
            "reconstruction \"{}\" does not exist on {}",
            filter.name(),
            volume.lattice.kind
        )));
    }
    Ok(match (volume.as_cubic(), filter.box_filter()) {
        // CC samples with the same B-spline as a cubic file of them, so both render alike.
        (Some(cubic), _) => Arc::new(BSpline::interpolate_with(&cubic, cancel)?),
        (None, Some(b)) => Arc::new(BoxSpline::interpolate_with(volume, b, BOX_SOLVE, cancel)?),
        (None, None) => Arc::new(LatticeSpline::interpolate_with(
            volume,
            RENDER_SOLVE,
            cancel,
        )?),
    })
}

/// The smooth surface with the scene's estimator. The gradient estimator reads the
/// continuous reconstruction of the samples (the cubic B-spline of a cubic input, the
/// lattice's own spline of every other volume) and refines the hits on it; `spline` is
/// the cubic input's spline when resampling already computed it.
pub fn build_surface(
    input: &VolumeInput,
    volume: &LatticeVolume,
    spline: Option<&Arc<BSpline>>,
    scene: &Scene,
    cancel: Cancel<'_>,
) -> Result<Surface, JobError> {
    let params = SurfaceParams {
        iso: scene.iso_on(input.synthetic()),
        offset: scene.surface.offset,
        world_max: input.world_max(),
    };
    let moments = || MomentOperator::for_lattice(&volume.lattice);
    let surface = match (scene.surface.estimator, input) {
        (Estimator::Moments, _) => Surface::build_with(
            volume,
            &EstimatorSource::Moments(&moments()),
            &params,
            cancel,
        )?,
        (Estimator::Analytic, VolumeInput::Synthetic(spec)) => {
            let field = spec.field();
            let f = AnalyticScalarField(field.as_ref());
            Surface::build_with(volume, &EstimatorSource::Gradient(&f), &params, cancel)?
        }
        (Estimator::Analytic, _) => {
            return Err(JobError::Unsupported(
                "estimator \"analytic\" needs a synthetic volume; for samples use \"gradient\" \
                 or \"moments\""
                    .into(),
            ))
        }
        (Estimator::Gradient, _) => {
            // A cubic input keeps its own reconstruction; every other volume is its lattice
            // samples, reconstructed on that lattice.
            let field: Arc<dyn ScalarField> = match (input, spline) {
                (VolumeInput::Cubic(_), Some(s)) => s.clone(),
                (VolumeInput::Cubic(v), None) => Arc::new(BSpline::interpolate_with(v, cancel)?),
                (_, _) => lattice_field(volume, scene, cancel)?,
            };
            // An offset surface is no longer the field's iso-surface: its hits stay the
            // band's own. Otherwise the hits are marched on the field, and the band's
            // coefficients are estimated only if something reads them.
            if params.offset == 0.0 {
                let a = volume.lattice.spacing();
                let r = Reconstruction::new(field, params.iso, params.world_max, a);
                Surface::build_on_reconstruction(volume, r, &params, cancel)?
            } else {
                let gradient = EstimatorSource::Gradient(&*field);
                Surface::build_with(volume, &gradient, &params, cancel)?
            }
        }
    };
    Ok(surface)
}

/// What the stages before rendering produced, computed now or taken from a cache, for
/// `render_prepared`.
pub(super) struct Prepared<'a> {
    /// The analytic volume, when the input is synthetic (for the errors against it).
    pub synthetic: Option<&'a SyntheticSpec>,
    /// World → scanner RAS of the volume, for a camera given in scanner space.
    pub to_scanner: Affine,
    /// The iso-value the surface was built at.
    pub iso: f64,
    /// Samples of the lattice volume the surface was built on.
    pub samples: usize,
    pub surface: &'a Surface,
    /// Timings of the stages so far (0 for cached ones).
    pub timings: Timings,
    pub skipped: BTreeMap<String, String>,
    /// Stages taken from a cache.
    pub cached: Vec<String>,
}

/// Largest deviation of LLᵀ from the identity for which a scanner placement counts as
/// rigid: float32 header fields carry about 1e-7 of rounding.
const RIGID_TOLERANCE: f64 = 1e-4;

/// A view's camera and the scene's lights in the world. With `"space": "scanner"` both
/// are given in scanner RAS and carried into the world by the inverse of the volume's
/// placement, which must be rigid so that the image keeps its angles and the depth its
/// millimetres.
fn camera_and_lights(
    scene: &Scene,
    spec: &CameraSpec,
    to_scanner: &Affine,
) -> Result<(Camera, Lights), JobError> {
    let camera = Camera::new(spec, scene.image.width, scene.image.height)?;
    if spec.space == CameraSpace::World {
        return Ok((camera, Lights::new(&scene.lights)?));
    }
    let to_world = to_scanner
        .inverse()
        .filter(|m| m.is_rigid(RIGID_TOLERANCE))
        .ok_or_else(|| {
            JobError::Unsupported(format!(
                "a camera in scanner space needs a rigid placement of the volume (rotation, \
                 reflection, translation), but its to_scanner is {:?}: use a world camera",
                to_scanner.rows4()
            ))
        })?;
    let lights: Vec<LightSpec> = scene
        .lights
        .iter()
        .map(|l| LightSpec {
            direction: to_world.apply_vector(l.direction),
            ..*l
        })
        .collect();
    Ok((camera.placed(&to_world), Lights::new(&lights)?))
}

/// How a scene renders, with the depth and normal buffers or without.
pub fn render_options<'a>(
    scene: &'a Scene,
    lights: &'a Lights,
    depth: bool,
    normal: bool,
) -> RenderOptions<'a> {
    RenderOptions {
        tracer: scene.tracer,
        antialias: scene.image.antialias,
        lights,
        material: &scene.material,
        background: scene.background.0,
        shadows: scene.shadows,
        depth,
        normal,
    }
}

/// Share of the progress the render takes, after 0.4 for the volume and the surface; the
/// rest is the errors and storing the results, and 1 is reached only by success.
const RENDER_SHARE: f64 = 0.55;

/// One view rendered: its frame, its camera in the world and what it cost.
struct View {
    frame: Frame,
    camera: Camera,
    stats: RenderStats,
    render_ms: f64,
}

/// Renders one view of the surface, with the depth and normal buffers or without;
/// `progress` runs from 0 to 1 over the frame and answering false cancels it.
fn render_view(
    scene: &Scene,
    spec: &CameraSpec,
    surface: &Surface,
    to_scanner: &Affine,
    (depth, normal): (bool, bool),
    progress: Progress<'_>,
) -> Result<View, JobError> {
    let t = Instant::now();
    let (camera, lights) = camera_and_lights(scene, spec, to_scanner)?;
    let opts = render_options(scene, &lights, depth, normal);
    let (frame, stats) = match render(surface, &camera, &opts, progress) {
        Err(crate::render::RenderError::Cancelled) => return Err(JobError::Cancelled),
        r => r?,
    };
    Ok(View {
        frame,
        camera,
        stats,
        render_ms: ms(t),
    })
}

/// The render stage and the stats of a job whose surface is ready: one frame per view
/// from the one surface; `start` is when the job started (for `timings_ms.total`).
/// Progress runs from 0.4 to 0.95, frame k of N taking the share from k/N to (k+1)/N;
/// cancellation is checked before every frame and inside each.
pub(super) fn render_prepared(
    scene: &Scene,
    prepared: Prepared<'_>,
    start: Instant,
    progress: Progress<'_>,
) -> Result<JobOutput, JobError> {
    let Prepared {
        synthetic: synthetic_spec,
        to_scanner,
        iso,
        samples,
        surface,
        mut timings,
        mut skipped,
        cached,
    } = prepared;
    let wants = |k: OutputKind| scene.outputs.contains(&k);
    let errors_wanted = wants(OutputKind::Errors);
    if errors_wanted && synthetic_spec.is_none() {
        return Err(JobError::Unsupported(
            "`outputs`: \"errors\" compares with a synthetic volume's analytic surface, and \
             this volume is samples; ask for color, depth or normal"
                .into(),
        ));
    }
    // The errors against the truth need both buffers; they are dropped again below when
    // the scene did not ask for them.
    let compare = errors_wanted && scene.surface.offset == 0.0;
    let buffers = (
        wants(OutputKind::Depth) || compare,
        wants(OutputKind::Normal) || compare,
    );
    let truth = match synthetic_spec {
        Some(spec) if compare => Some(spec.field()),
        Some(_) if errors_wanted => {
            skipped.insert(
                "errors".into(),
                "the surface is offset: no analytic truth".into(),
            );
            None
        }
        _ => None,
    };
    let views = scene.views();
    let count = views.len() as f64;
    let mut tally = ErrorTally::default();
    let mut rstats = RenderStats::default();
    let mut frames = Vec::with_capacity(views.len());
    let mut frame_stats = Vec::with_capacity(views.len());
    for (k, spec) in views.iter().enumerate() {
        let frame_progress = |f: f64| progress(0.4 + RENDER_SHARE * (k as f64 + f) / count);
        if !frame_progress(0.0) {
            return Err(JobError::Cancelled);
        }
        let mut view = render_view(scene, spec, surface, &to_scanner, buffers, &frame_progress)?;
        if let Some(field) = &truth {
            let t = Instant::now();
            tally.add(&view.frame, &view.camera, field.as_ref(), iso);
            timings.errors += ms(t);
        }
        if !wants(OutputKind::Depth) {
            view.frame.depth = None;
        }
        if !wants(OutputKind::Normal) {
            view.frame.normal = None;
        }
        rstats.absorb(&view.stats);
        frame_stats.push(FrameStats {
            render_ms: view.render_ms,
            rays: view.stats.rays,
            hits: view.stats.hits,
        });
        frames.push(view.frame);
    }
    timings.render = frame_stats.iter().map(|f| f.render_ms).sum();
    timings.total = ms(start) - timings.errors;

    if !progress(0.4 + RENDER_SHARE) {
        return Err(JobError::Cancelled);
    }
    let errors = tally.finish();
    skipped.insert(
        "tracing".into(),
        format!(
            "{} camera rays saw no occupied block on screen (the blocks' footprint) and {} \
             rays missed the object's bounding box: neither traced nor shaded; \
             {} empty blocks in front of the surface were crossed one step each",
            rstats.outside_footprint, rstats.missed_box, rstats.empty_blocks
        ),
    );
    let unasked: Vec<&str> = [(OutputKind::Depth, "depth"), (OutputKind::Normal, "normal")]
        .into_iter()
        .filter(|(k, _)| !wants(*k))
        .map(|(_, n)| n)
        .collect();
    if !unasked.is_empty() {
        let why = if compare {
            "not asked for: kept only to compare with the analytic truth, not written"
        } else {
            "not asked for: not kept"
        };
        skipped.insert(format!("buffers ({})", unasked.join(", ")), why.into());
    }
    if synthetic_spec.is_some() && !errors_wanted {
        skipped.insert(
            "errors".into(),
            "not asked for (add \"errors\" to outputs): not compared with the analytic truth"
                .into(),
        );
    }
    if surface.band_cells() == 0 {
        skipped.insert(
            "surface".into(),
            format!(
                "every sample is on one side of iso {iso}: no surface to show, the image is \
                 background"
            ),
        );
    } else if !surface.has_coefficients() {
        skipped.insert(
            "coefficients".into(),
            "the hits and normals are marched on the reconstruction, which does not read \
             the band's coefficients: neither estimated nor fitted"
                .into(),
        );
    }
    let (band_bytes, class_bytes) = surface.bytes();
    let stats = JobStats {
        timings_ms: timings,
        cached,
        skipped,
        samples,
        surface_cells: surface.band_cells(),
        rays: rstats.rays,
        steps_per_ray: StepsPerRay {
            mean: if rstats.rays == 0 {
                0.0
            } else {
                rstats.steps_total as f64 / rstats.rays as f64
            },
            max: rstats.steps_max,
        },
        hits: rstats.hits,
        lattice: LatticeStats {
            kind: scene.lattice.kind.to_string(),
            density: scene.lattice.density,
            spacing: surface.lattice().spacing(),
        },
        estimator: estimator_name(scene.surface.estimator).into(),
        reconstruction: (scene.surface.estimator == Estimator::Gradient).then(|| {
            scene
                .surface
                .reconstruction_on(scene.lattice.kind)
                .name()
                .into()
        }),
        tracer: tracer_name(scene.tracer).into(),
        fallback_cells: surface.fallback_cells(),
        surface_bytes: band_bytes + class_bytes,
        frames: frame_stats,
        errors,
    };
    Ok(JobOutput {
        frames,
        stats,
        numbered: scene.numbered_frames(),
        animation: wants(OutputKind::Animation),
    })
}
