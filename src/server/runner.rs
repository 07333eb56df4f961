//! One job's pipeline with the stage cache: the input volume, its lattice volume and its
//! surface are looked up by content key before they are computed, so a job on a volume
//! already seen goes straight to rendering. Stages run through `job::pipeline`; nothing
//! here re-implements them.
//!
//! This runs on a dispatcher thread; only the stages' work goes into the rayon pool. A job
//! waiting for another to finish computing a shared stage waits here, never on a pool
//! thread: a pool thread blocked on that lock could be the one the other job's work was
//! stolen onto (rayon runs queued jobs while it waits), and both would wait forever.

use std::cell::Cell;
use std::collections::BTreeMap;
use std::sync::OnceLock;
use std::time::Instant;

use sha2::{Digest, Sha256};
use thiserror::Error;

use crate::job::pipeline::{build_surface, lattice_volume, render_prepared, Prepared, Progress};
use crate::job::scene::VolumeSpec;
use crate::job::{JobError, JobOutput, Scene, VolumeInput};
use crate::surface::{Estimator, Surface};
use crate::volume::ingest::{read_raw, DType, Endian, RawSpec};
use crate::volume::synthetic::SyntheticSpec;
use crate::volume::{CubicVolume, LatticeVolume};

use super::error::StoreError;
use super::ids;
use super::state::AppState;
use super::store::{VolumeRecord, VolumeSource};

#[derive(Debug, Error)]
pub enum RunError {
    #[error(transparent)]
    Job(#[from] JobError),
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("volume '{0}' is gone (deleted after the job was submitted)")]
    VolumeGone(String),
    #[error("the job's scene cannot be used: {0}")]
    Scene(String),
}

/// A lattice volume and why resampling was skipped, if it was.
struct LatticeEntry {
    volume: LatticeVolume,
    skipped: Option<String>,
}

/// A surface and what building it skipped.
struct SurfaceEntry {
    surface: Surface,
    skipped: BTreeMap<String, String>,
}

/// Where a job's volume comes from, and the key its stages are cached under.
enum Source {
    Synthetic(SyntheticSpec),
    Samples(VolumeRecord),
}

/// The cache key of a synthetic volume given inline: the hash of its full description.
pub fn synthetic_key(spec: &SyntheticSpec) -> Result<String, serde_json::Error> {
    let mut h = Sha256::new();
    h.update(b"synthetic\n");
    h.update(serde_json::to_string(spec)?.as_bytes());
    Ok(ids::from_digest(ids::VOLUME_ID_PREFIX, h))
}

fn resolve(state: &AppState, scene: &Scene) -> Result<(String, Source), RunError> {
    match &scene.volume {
        VolumeSpec::Id(id) => {
            let record = state
                .store
                .volume(id)?
                .ok_or_else(|| RunError::VolumeGone(id.clone()))?;
            let source = match &record.source {
                VolumeSource::Synthetic(spec) => Source::Synthetic(*spec),
                VolumeSource::Samples => Source::Samples(record.clone()),
            };
            Ok((id.clone(), source))
        }
        VolumeSpec::Synthetic(v) => {
            let spec = SyntheticSpec::from_json(&v.to_string()).map_err(JobError::from)?;
            let key = synthetic_key(&spec).map_err(|e| RunError::Scene(e.to_string()))?;
            Ok((key, Source::Synthetic(spec)))
        }
        VolumeSpec::File(_) => Err(RunError::Scene(
            "file volumes are for the command line only".into(),
        )),
    }
}

/// A stored volume's samples (f32 little-endian, x fastest).
fn load_samples(state: &AppState, record: &VolumeRecord) -> Result<CubicVolume, RunError> {
    let key = VolumeRecord::samples_key(&record.id);
    let reader = state
        .blobs
        .open(&key)?
        .ok_or_else(|| RunError::VolumeGone(record.id.clone()))?;
    let spec = RawSpec {
        dims: record.dims,
        dtype: DType::F32,
        endian: Endian::Little,
        spacing: record.spacing,
    };
    Ok(read_raw(reader, &spec).map_err(JobError::from)?)
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Runs a scene, taking what it can from the cache; `stats.cached` names those stages.
pub fn run_job(
    state: &AppState,
    pool: &rayon::ThreadPool,
    scene: &Scene,
    progress: Progress<'_>,
) -> Result<JobOutput, RunError> {
    let start = Instant::now();
    let check = |f: f64| {
        if progress(f) {
            Ok(())
        } else {
            Err(RunError::Job(JobError::Cancelled))
        }
    };
    let (volume_key, source) = resolve(state, scene)?;
    let mut cached = Vec::new();
    let mut timings = crate::job::stats::Timings::default();

    // The input is loaded only when a stage below has to be computed; its time is
    // taken out of that stage's.
    let input_cell: OnceLock<VolumeInput> = OnceLock::new();
    let load_ms = Cell::new(0.0);
    let load_hit = Cell::new(None::<bool>);
    let input = || -> Result<VolumeInput, RunError> {
        if let Some(i) = input_cell.get() {
            return Ok(i.clone());
        }
        let loaded = match &source {
            Source::Synthetic(spec) => VolumeInput::Synthetic(*spec),
            Source::Samples(record) => {
                let t = Instant::now();
                let (volume, hit) = state.cache.get_or_compute(
                    &format!("input:{}", record.id),
                    |v: &CubicVolume| v.len() * 4,
                    || pool.install(|| load_samples(state, record)),
                )?;
                load_ms.set(ms(t));
                load_hit.set(Some(hit));
                VolumeInput::Cubic(volume)
            }
        };
        Ok(input_cell.get_or_init(|| loaded).clone())
    };

    let lattice_key = format!(
        "{volume_key}:{}:{:?}",
        scene.lattice.kind, scene.lattice.density
    );
    let t = Instant::now();
    let (lattice, hit) = state.cache.get_or_compute(
        &format!("lattice:{lattice_key}"),
        |e: &LatticeEntry| e.volume.grid.layout().len() * 4,
        || -> Result<LatticeEntry, RunError> {
            let input = input()?;
            let (volume, skipped) = pool.install(|| lattice_volume(&input, scene))?;
            Ok(LatticeEntry { volume, skipped })
        },
    )?;
    if hit {
        cached.push("resample".to_string());
    } else {
        timings.resample = (ms(t) - load_ms.get()).max(0.0);
    }
    check(0.2)?;

    let estimator = match scene.surface.estimator {
        Estimator::Moments => "moments",
        Estimator::Gradient => "gradient",
    };
    let surface_key = format!(
        "surface:{lattice_key}:{:?}:{estimator}:{:?}",
        scene.iso, scene.surface.offset
    );
    let loaded_before = load_ms.get();
    let t = Instant::now();
    let (surface, hit) = state.cache.get_or_compute(
        &surface_key,
        |e: &SurfaceEntry| {
            let (band, classes) = e.surface.bytes();
            band + classes
        },
        || -> Result<SurfaceEntry, RunError> {
            let input = input()?;
            let mut skipped = BTreeMap::new();
            let surface =
                pool.install(|| build_surface(&input, &lattice.volume, scene, &mut skipped))?;
            Ok(SurfaceEntry { surface, skipped })
        },
    )?;
    if hit {
        cached.push("surface".to_string());
    } else {
        timings.surface = (ms(t) - (load_ms.get() - loaded_before)).max(0.0);
    }
    check(0.4)?;

    timings.load = load_ms.get();
    if load_hit.get() == Some(true) {
        cached.insert(0, "load".to_string());
    }
    let mut skipped = surface.skipped.clone();
    if let Some(reason) = &lattice.skipped {
        skipped.insert("resample".into(), reason.clone());
    }
    for stage in &cached {
        skipped.insert(stage.clone(), "taken from the cache".into());
    }
    let synthetic = match &source {
        Source::Synthetic(spec) => Some(spec),
        Source::Samples(_) => None,
    };
    let prepared = Prepared {
        synthetic,
        samples: lattice.volume.grid.layout().len(),
        surface: &surface.surface,
        timings,
        skipped,
        cached,
    };
    Ok(pool.install(|| render_prepared(scene, prepared, start, progress))?)
}
