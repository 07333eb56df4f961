//! The staged driver every job runs, on the command line and in the server: resample (the
//! volume onto the lattice), surface, then one frame per view. Progress (0.2 after
//! resampling, 0.4 after the surface, then the frames' share up to 0.95, and 1 for the
//! caller once it has stored the results), cancellation, timings and the `cached`
//! and `skipped` stats are defined here once; where a stage's value comes from is the
//! caller's [`CacheHook`]: the server's keeps values by content key, [`NoCache`]
//! computes every one.

use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use crate::geometry::Affine;
use crate::render::Frame;
use crate::surface::Surface;
use crate::volume::bspline::BSpline;
use crate::volume::placement::Placement;
use crate::volume::synthetic::SyntheticSpec;
use crate::volume::threshold::ThresholdCounts;
use crate::volume::{Cancel, CubicVolume, LatticeVolume};

use super::input::VolumeInput;
use super::pipeline::{
    build_surface, build_surface_on_sides, lattice_is_input_grid, lattice_volume, needs_sides_only,
    render_prepared, spline_on_lattice_taking, Prepared, SKIP_SIDES_ONLY,
};
use super::scene::{estimator_name, Scene};
use super::stats::{JobStats, Timings};
use super::JobError;

/// A finished job: one frame per view (with the buffers the scene asked for), in the
/// order of the cameras, and its stats.
#[derive(Debug, Clone)]
pub struct JobOutput {
    pub frames: Vec<Frame>,
    pub stats: JobStats,
    /// The frames' files are numbered (`image_0000.png`, …): a job of `cameras` or an
    /// `orbit`.
    pub numbered: bool,
    /// The scene asked for `animation.png`.
    pub animation: bool,
}

/// Where the job reports its progress (0..1); answering false cancels it.
pub type Progress<'a> = &'a (dyn Fn(f64) -> bool + Sync);

/// A stage whose value a cache may hold; its name is the one `stats.cached` lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Load,
    Resample,
    Surface,
}

impl Stage {
    pub fn name(self) -> &'static str {
        match self {
            Stage::Load => "load",
            Stage::Resample => "resample",
            Stage::Surface => "surface",
        }
    }
}

/// The resample stage's value: the samples on the lattice, or what the surface stage
/// needs to evaluate the ones it reads, and why resampling was skipped.
pub struct LatticeStage {
    pub samples: LatticeSamples,
    pub skipped: Option<String>,
}

/// The lattice samples as the resample stage leaves them.
pub enum LatticeSamples {
    /// Every sample, with the cubic input's spline when resampling computed it (the
    /// surface reads it too).
    Resampled {
        volume: LatticeVolume,
        spline: Option<Arc<BSpline>>,
    },
    /// None yet: the lattice and the cubic input's spline, from which the surface stage
    /// thresholds the samples where the surface can be (`needs_sides_only` scenes).
    Deferred {
        placement: Placement,
        spline: Arc<BSpline>,
    },
}

impl LatticeSamples {
    /// Points of the lattice in the volume's box.
    pub fn len(&self) -> usize {
        match self {
            LatticeSamples::Resampled { volume, .. } => volume.grid.layout().len(),
            LatticeSamples::Deferred { placement, .. } => placement.layout.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The surface stage's value, with the counts of the thresholding when the lattice
/// samples were thresholded there.
pub struct SurfaceStage {
    pub surface: Surface,
    pub sides: Option<ThresholdCounts>,
}

/// A stage's value as a cache keeps it, with the bytes it holds.
pub trait StageValue: Send + Sync + 'static {
    fn bytes(&self) -> usize;
}

impl StageValue for LatticeStage {
    fn bytes(&self) -> usize {
        match &self.samples {
            LatticeSamples::Resampled { volume, spline } => {
                volume.grid.bytes() + spline.as_ref().map_or(0, |s| s.bytes())
            }
            LatticeSamples::Deferred { spline, .. } => spline.bytes(),
        }
    }
}

impl StageValue for SurfaceStage {
    fn bytes(&self) -> usize {
        let (band, classes) = self.surface.bytes();
        band + classes
    }
}

/// Where the input volume came from, which decides its `load` time and cache entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// Already at hand (synthetic, or loaded by the caller): no load time.
    Given,
    /// Read from storage.
    Read,
    /// Taken from the cache.
    Cached,
}

/// The job's input volume, as the cache hands it over.
pub struct Loaded {
    pub input: VolumeInput,
    pub origin: Origin,
}

/// Where a job's stages come from: the hook through which the server's stage cache (or
/// none, on the command line) serves the driver.
pub trait CacheHook {
    /// The caller's error; the driver's own errors (cancellation included) convert into it.
    type Error: From<JobError>;

    /// The analytic volume when the job's volume is synthetic, known before anything is
    /// loaded: it gives the scene's default iso and the truth the frame is compared with.
    fn synthetic(&self) -> Option<&SyntheticSpec>;

    /// Where the job's volume sits in scanner space (world → RAS), known before anything
    /// is loaded: a camera given in scanner space is carried into the world by its inverse.
    fn to_scanner(&self) -> Affine;

    /// The job's input volume. Called at most once per job, only when a stage that reads
    /// the input has to be computed, and (like `stage`) on the driver's thread, never
    /// inside `install`. A stage may consume the value (the thresholded path's spline takes
    /// a cubic input's samples when nothing else holds them): no later stage reads it.
    fn load(&self) -> Result<Loaded, Self::Error>;

    /// The value of `stage` for the job's volume and `key` (everything else the value
    /// depends on), and true when it came from the cache; otherwise `compute`'s, and false.
    /// Called on the driver's thread, never inside `install`, so a job waiting here for
    /// another job's stage never blocks a thread of the pool.
    fn stage<T: StageValue>(
        &self,
        stage: Stage,
        key: &str,
        compute: impl FnOnce() -> Result<T, Self::Error>,
    ) -> Result<(Arc<T>, bool), Self::Error>;

    /// Runs a stage's work where the caller wants it (the server's rayon pool).
    fn install<R: Send>(&self, work: impl FnOnce() -> R + Send) -> R;
}

/// The command line's hook: the input at hand, every stage computed, its work run on the
/// calling thread (and rayon's global pool).
pub struct NoCache<'a> {
    /// The caller's input when the caller keeps it: the job loads a shared handle, and its
    /// samples stay as they are.
    borrowed: Option<&'a VolumeInput>,
    /// The input handed over, until it is loaded (taken out), so a stage that reads it no
    /// further may reuse its buffers.
    owned: RefCell<Option<VolumeInput>>,
    synthetic: Option<SyntheticSpec>,
    to_scanner: Affine,
}

impl<'a> NoCache<'a> {
    pub fn new(input: &'a VolumeInput) -> NoCache<'a> {
        NoCache {
            borrowed: Some(input),
            owned: RefCell::new(None),
            synthetic: input.synthetic().copied(),
            to_scanner: input.to_scanner(),
        }
    }

    /// The hook of an input the caller no longer needs.
    pub fn owning(input: VolumeInput) -> NoCache<'static> {
        NoCache {
            borrowed: None,
            synthetic: input.synthetic().copied(),
            to_scanner: input.to_scanner(),
            owned: RefCell::new(Some(input)),
        }
    }
}

impl CacheHook for NoCache<'_> {
    type Error = JobError;

    fn synthetic(&self) -> Option<&SyntheticSpec> {
        self.synthetic.as_ref()
    }

    fn to_scanner(&self) -> Affine {
        self.to_scanner
    }

    fn load(&self) -> Result<Loaded, JobError> {
        let input = match self.borrowed {
            Some(input) => input.clone(),
            None => self.owned.borrow_mut().take().ok_or_else(|| {
                JobError::Unsupported(
                    "the job's input was handed over once and read again after a stage \
                     took it"
                        .into(),
                )
            })?,
        };
        Ok(Loaded {
            input,
            origin: Origin::Given,
        })
    }

    fn stage<T: StageValue>(
        &self,
        _stage: Stage,
        _key: &str,
        compute: impl FnOnce() -> Result<T, JobError>,
    ) -> Result<(Arc<T>, bool), JobError> {
        Ok((Arc::new(compute()?), false))
    }

    fn install<R: Send>(&self, work: impl FnOnce() -> R + Send) -> R {
        work()
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The input, loaded on first use, with the time loading took (kept out of the stage
/// that asked for it).
struct LazyInput<'c, C: CacheHook> {
    hook: &'c C,
    input: RefCell<Option<VolumeInput>>,
    load_ms: Cell<f64>,
    origin: Cell<Option<Origin>>,
}

impl<'c, C: CacheHook> LazyInput<'c, C> {
    fn new(hook: &'c C) -> Self {
        LazyInput {
            hook,
            input: RefCell::new(None),
            load_ms: Cell::new(0.0),
            origin: Cell::new(None),
        }
    }

    /// The input (a shared handle), loaded if it is not yet.
    fn get(&self) -> Result<VolumeInput, C::Error> {
        if let Some(input) = self.input.borrow().as_ref() {
            return Ok(input.clone());
        }
        let input = self.load()?;
        *self.input.borrow_mut() = Some(input.clone());
        Ok(input)
    }

    fn load(&self) -> Result<VolumeInput, C::Error> {
        let t = Instant::now();
        let loaded = self.hook.load()?;
        if loaded.origin != Origin::Given {
            self.load_ms.set(self.load_ms.get() + ms(t));
        }
        self.origin.set(Some(loaded.origin));
        Ok(loaded.input)
    }

    /// The cubic input taken out, for a stage after which the job reads it no further,
    /// when it is cubic and `wanted` says so; None (and the input kept) otherwise.
    fn take_cubic(
        &self,
        wanted: impl FnOnce(&CubicVolume) -> bool,
    ) -> Result<Option<Arc<CubicVolume>>, C::Error> {
        let input = match self.input.borrow_mut().take() {
            Some(input) => input,
            None => self.load()?,
        };
        match input {
            VolumeInput::Cubic(v) if wanted(&v) => Ok(Some(v)),
            other => {
                *self.input.borrow_mut() = Some(other);
                Ok(None)
            }
        }
    }

    /// Runs `stage` through the cache: its value, and its own time (0 when cached, the
    /// load time inside it left out), noting it in `cached` when it came from the cache.
    fn stage<T: StageValue>(
        &self,
        stage: Stage,
        key: &str,
        cached: &mut Vec<String>,
        compute: impl FnOnce(&Self) -> Result<T, C::Error>,
    ) -> Result<(Arc<T>, f64), C::Error> {
        let loaded_before = self.load_ms.get();
        let t = Instant::now();
        let (value, hit) = self.hook.stage(stage, key, || compute(self))?;
        if hit {
            cached.push(stage.name().to_string());
            return Ok((value, 0.0));
        }
        let loading = self.load_ms.get() - loaded_before;
        Ok((value, (ms(t) - loading).max(0.0)))
    }
}

/// Runs a scene: each stage from `hook` or computed, then the frames and their stats.
/// `stats.cached` names the stages the cache gave (`skipped` says so too).
pub fn run_stages<C: CacheHook>(
    scene: &Scene,
    hook: &C,
    progress: Progress<'_>,
) -> Result<JobOutput, C::Error> {
    let start = Instant::now();
    let check = |f: f64| -> Result<(), C::Error> {
        if progress(f) {
            Ok(())
        } else {
            Err(JobError::Cancelled.into())
        }
    };
    let synthetic = hook.synthetic();
    let iso = scene.iso_on(synthetic);
    let input = LazyInput::new(hook);
    let mut timings = Timings::default();
    let mut cached = Vec::new();

    let lattice_key = format!("{}:{:?}", scene.lattice.kind, scene.lattice.density);
    let sides_only = needs_sides_only(scene);
    // A stage value without samples is another value than one with them.
    let resample_key = format!("{lattice_key}:{}", if sides_only { "sides" } else { "all" });
    let (lattice, resample_ms) =
        input.stage(Stage::Resample, &resample_key, &mut cached, |lazy| {
            let keep_going = || progress(0.0);
            let cancel = Cancel::new(&keep_going);
            // The surface stage then reads the spline alone: the input is handed to it.
            let taken = match sides_only {
                true => lazy.take_cubic(|v| !lattice_is_input_grid(v, scene))?,
                false => None,
            };
            if let Some(v) = taken {
                let (placement, spline) =
                    hook.install(|| spline_on_lattice_taking(v, scene, cancel))?;
                return Ok(LatticeStage {
                    samples: LatticeSamples::Deferred {
                        placement,
                        spline: Arc::new(spline),
                    },
                    skipped: Some(SKIP_SIDES_ONLY.into()),
                });
            }
            let input = lazy.get()?;
            let on = hook.install(|| lattice_volume(&input, scene, cancel))?;
            Ok(LatticeStage {
                samples: LatticeSamples::Resampled {
                    volume: on.volume,
                    spline: on.spline,
                },
                skipped: on.skipped,
            })
        })?;
    timings.resample = resample_ms;
    check(0.2)?;

    let surface_key = format!(
        "{lattice_key}:{iso:?}:{}:{:?}:{}",
        estimator_name(scene.surface.estimator),
        scene.surface.offset,
        scene.surface.reconstruction_on(scene.lattice.kind).name()
    );
    let (surface, surface_ms) = input.stage(Stage::Surface, &surface_key, &mut cached, |lazy| {
        let keep_going = || progress(0.2);
        let cancel = Cancel::new(&keep_going);
        let (surface, sides) = match &lattice.samples {
            LatticeSamples::Resampled { volume, spline } => {
                let input = lazy.get()?;
                hook.install(|| build_surface(&input, volume, spline.as_ref(), scene, cancel))
                    .map(|s| (s, None))
            }
            LatticeSamples::Deferred { placement, spline } => hook
                .install(|| build_surface_on_sides(placement, spline, scene, cancel))
                .map(|(s, counts)| (s, Some(counts))),
        }?;
        Ok(SurfaceStage { surface, sides })
    })?;
    timings.surface = surface_ms;
    check(0.4)?;

    timings.load = input.load_ms.get();
    if input.origin.get() == Some(Origin::Cached) {
        cached.insert(0, Stage::Load.name().to_string());
    }
    let mut skipped = BTreeMap::new();
    if let Some(reason) = &lattice.skipped {
        skipped.insert(Stage::Resample.name().into(), reason.clone());
    }
    if let Some(c) = &surface.sides {
        skipped.insert(
            "samples".into(),
            format!(
                "{} of {} lattice samples evaluated: those in the {} of {} blocks of the \
                 spline whose range straddles iso; the others lie wholly on one side",
                c.evaluated,
                lattice.samples.len(),
                c.straddling,
                c.blocks
            ),
        );
    }
    for stage in &cached {
        skipped.insert(stage.clone(), "taken from the cache".into());
    }
    let prepared = Prepared {
        synthetic,
        to_scanner: hook.to_scanner(),
        iso,
        samples: lattice.samples.len(),
        surface: &surface.surface,
        timings,
        skipped,
        cached,
    };
    Ok(hook.install(|| render_prepared(scene, prepared, start, progress))?)
}

/// `run` on an input the caller loaded in `load_ms`: the time is the job's `load` and
/// counts in its `total` (the command line reads the file before the stages run).
/// The input is handed over: a stage after which nothing reads it may reuse its buffers.
pub fn run_loaded(
    scene: &Scene,
    input: VolumeInput,
    load_ms: f64,
    progress: Progress<'_>,
) -> Result<JobOutput, JobError> {
    let mut output = run_stages(scene, &NoCache::owning(input), progress)?;
    output.stats.timings_ms.load = load_ms;
    output.stats.timings_ms.total += load_ms;
    Ok(output)
}

/// Runs a scene on an input at hand, computing every stage (the command line's job).
pub fn run(
    scene: &Scene,
    input: &VolumeInput,
    progress: Progress<'_>,
) -> Result<JobOutput, JobError> {
    run_stages(scene, &NoCache::new(input), progress)
}

#[cfg(test)]
mod tests {
    use std::sync::Mutex;

    use super::*;
    use crate::job::load_volume;

    /// A scene on a synthetic volume of side 64, seen whole, 32² pixels.
    fn scene(synthetic: &str, iso: &str) -> Scene {
        Scene::from_json(&format!(
            r#"{{"volume": {{"synthetic": {synthetic}}}, {iso}
                "camera": {{"eye": [190, -120, 150], "target": [31.5, 31.5, 31.5]}},
                "image": {{"width": 32, "height": 32}}, "outputs": ["color", "errors"]}}"#
        ))
        .unwrap()
    }

    fn render(scene: &Scene) -> JobOutput {
        let input = load_volume(&scene.volume).unwrap();
        run(scene, &input, &|_| true).unwrap()
    }

    const PHANTOM: &str = r#"{"kind": "phantom", "size": [64, 64, 64]}"#;
    const SPHERE: &str = r#"{"kind": "sphere", "size": [64, 64, 64]}"#;

    #[test]
    fn a_phantom_without_iso_renders_at_the_phantoms_own_iso() {
        let default = render(&scene(PHANTOM, ""));
        let at_01 = render(&scene(PHANTOM, r#""iso": 0.1,"#));
        let at_05 = render(&scene(PHANTOM, r#""iso": 0.5,"#));
        assert_eq!(default.frames, at_01.frames);
        assert_eq!(default.stats.surface_cells, at_01.stats.surface_cells);
        assert_eq!(default.stats.errors, at_01.stats.errors);
        assert_ne!(at_05.stats.surface_cells, at_01.stats.surface_cells);
        assert_ne!(at_05.frames, at_01.frames);
        // At iso 0.5 the phantom's skull shell is thinner than its samples resolve and its
        // silhouette misses the truth at that iso (3.8 % of 32²); at the phantom's own iso
        // it does not.
        let silhouette = |o: &JobOutput| o.stats.errors.as_ref().unwrap().silhouette_mismatch;
        assert!(silhouette(&default) <= 0.02, "{}", silhouette(&default));
        assert!(silhouette(&at_05) > 0.025, "{}", silhouette(&at_05));
    }

    #[test]
    fn a_sphere_without_iso_renders_at_one_half() {
        let default = render(&scene(SPHERE, ""));
        let at_05 = render(&scene(SPHERE, r#""iso": 0.5,"#));
        assert_eq!(default.frames, at_05.frames);
        assert_eq!(default.stats.surface_cells, at_05.stats.surface_cells);
    }

    #[test]
    fn progress_marks_each_stage_and_false_cancels() {
        let s = scene(SPHERE, "");
        let input = load_volume(&s.volume).unwrap();
        let seen = Mutex::new(Vec::new());
        run(&s, &input, &|f| {
            seen.lock().unwrap().push(f);
            true
        })
        .unwrap();
        let mut seen = seen.into_inner().unwrap();
        assert!(seen.windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
        // The stages' own checks repeat the mark they started from.
        seen.dedup();
        assert_eq!(seen[..2], [0.2, 0.4], "{seen:?}");
        assert!(seen.windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
        // 1 is the service's to set, once the results are stored.
        let last = seen.last().copied().unwrap_or_default();
        assert!((last - 0.95).abs() < 1e-9, "{seen:?}");
        for stop in [0.2, 0.4, 0.7] {
            let err = run(&s, &input, &|f| f < stop).unwrap_err();
            assert!(matches!(err, JobError::Cancelled), "{stop}: {err}");
        }
    }
}
