//! The service's side of a job: where its volume comes from (a stored record, its samples
//! from the blob store, or a synthetic description), and the stage cache behind
//! `job::driver`'s hook, so the input volume, its lattice volume and its surface are
//! looked up by content key before they are computed and a job on a volume already seen
//! goes straight to rendering. The stage sequence is the driver's; nothing here repeats it.
//!
//! This runs on a dispatcher thread; only the stages' work goes into the rayon pool
//! (`install`). A job waiting for another to finish computing a shared stage waits in
//! `stage` or `load`, on the dispatcher thread, never on a pool thread: a pool thread
//! blocked on that lock could be the one the other job's work was stolen onto (rayon runs
//! queued jobs while it waits), and both would wait forever.

use std::sync::Arc;

use sha2::{Digest, Sha256};
use thiserror::Error;

use crate::geometry::Affine;
use crate::job::driver::{run_stages, CacheHook, Loaded, Origin, Stage, StageValue};
use crate::job::scene::VolumeSpec;
use crate::job::{JobError, JobOutput, Progress, Scene, VolumeInput};
use crate::volume::ingest::{read_raw, DType, Endian, RawSpec};
use crate::volume::synthetic::SyntheticSpec;
use crate::volume::CubicVolume;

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

/// Where a job's volume comes from.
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
    let volume = read_raw(reader, &spec).map_err(JobError::from)?;
    Ok(CubicVolume {
        to_scanner: record.to_scanner,
        ..volume
    })
}

/// A job's stages against the service's stage cache: values are kept under the content
/// key of the job's volume and what else the stage depends on.
struct CachedStages<'a> {
    state: &'a AppState,
    pool: &'a rayon::ThreadPool,
    volume_key: String,
    source: Source,
}

impl CacheHook for CachedStages<'_> {
    type Error = RunError;

    fn synthetic(&self) -> Option<&SyntheticSpec> {
        match &self.source {
            Source::Synthetic(spec) => Some(spec),
            Source::Samples(_) => None,
        }
    }

    fn to_scanner(&self) -> Affine {
        match &self.source {
            Source::Synthetic(_) => Affine::IDENTITY,
            Source::Samples(record) => record.to_scanner,
        }
    }

    fn load(&self) -> Result<Loaded, RunError> {
        let record = match &self.source {
            Source::Synthetic(spec) => {
                return Ok(Loaded {
                    input: VolumeInput::Synthetic(*spec),
                    origin: Origin::Given,
                })
            }
            Source::Samples(record) => record,
        };
        let (volume, hit) = self.state.cache.get_or_compute(
            &format!("{}:{}", Stage::Load.name(), record.id),
            |v: &CubicVolume| v.len() * std::mem::size_of::<f32>(),
            || self.pool.install(|| load_samples(self.state, record)),
        )?;
        Ok(Loaded {
            input: VolumeInput::Cubic(volume),
            origin: if hit { Origin::Cached } else { Origin::Read },
        })
    }

    fn stage<T: StageValue>(
        &self,
        stage: Stage,
        key: &str,
        compute: impl FnOnce() -> Result<T, RunError>,
    ) -> Result<(Arc<T>, bool), RunError> {
        let key = format!("{}:{}:{key}", stage.name(), self.volume_key);
        self.state.cache.get_or_compute(&key, T::bytes, compute)
    }

    fn install<R: Send>(&self, work: impl FnOnce() -> R + Send) -> R {
        self.pool.install(work)
    }
}

/// Runs a scene, taking what it can from the cache; `stats.cached` names those stages.
pub fn run_job(
    state: &AppState,
    pool: &rayon::ThreadPool,
    scene: &Scene,
    progress: Progress<'_>,
) -> Result<JobOutput, RunError> {
    let (volume_key, source) = resolve(state, scene)?;
    let stages = CachedStages {
        state,
        pool,
        volume_key,
        source,
    };
    run_stages(scene, &stages, progress)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::server::{open, Config};

    const PHANTOM: &str = r#"{"kind": "phantom", "size": [20, 20, 20]}"#;

    fn scene(volume: &str, iso: &str) -> Scene {
        Scene::from_json(&format!(
            r#"{{"volume": {volume}, {iso}
                "camera": {{"eye": [60, -40, 45], "target": [9.5, 9.5, 9.5]}},
                "image": {{"width": 16, "height": 16}}}}"#
        ))
        .unwrap()
    }

    /// A stored phantom without `iso` renders at the phantom's own iso: the same frame as
    /// an explicit 0.1, and the same surface in the cache; an explicit 0.5 is a surface of
    /// its own.
    #[test]
    fn a_stored_phantom_without_iso_takes_the_phantoms_iso() {
        let dir = std::env::temp_dir().join(format!("latticeray-runner-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let config = Config::new("127.0.0.1:0".parse().unwrap(), dir.clone());
        let (state, pool) = open(config).unwrap();
        let spec = SyntheticSpec::from_json(PHANTOM).unwrap();
        let id = synthetic_key(&spec).unwrap();
        let record = VolumeRecord::synthetic(id.clone(), spec, 0);
        state.store.put_volume(&record).unwrap();
        let run = |s: &Scene| run_job(&state, &pool, s, &|_| true).unwrap();

        let inline = run(&scene(
            &format!(r#"{{"synthetic": {PHANTOM}}}"#),
            r#""iso": 0.1,"#,
        ));
        assert!(inline.stats.cached.is_empty(), "{:?}", inline.stats.cached);
        let stored = run(&scene(&format!("\"{id}\""), ""));
        assert_eq!(stored.stats.cached, ["resample", "surface"]);
        assert_eq!(stored.frames, inline.frames);
        assert_eq!(stored.stats.errors, inline.stats.errors);
        let at_05 = run(&scene(&format!("\"{id}\""), r#""iso": 0.5,"#));
        assert_eq!(at_05.stats.cached, ["resample"]);
        assert_ne!(at_05.stats.surface_cells, inline.stats.surface_cells);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
