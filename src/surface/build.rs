//! Building the smooth surface of a lattice volume: classify, find the band (every cell
//! touching an object surface face), estimate each band cell's distance, quantise, and
//! apply a sub-voxel offset by changing coefficients, or by reclassifying where the offset
//! leaves the band.

use rayon::prelude::*;
use std::collections::HashMap;

use crate::geometry::{add_i, length};
use crate::lattice::{Lattice, LatticeBits, LatticeLayout};
use crate::volume::{Cancel, Cancelled, LatticeVolume};

use super::band::{pack, packable, unpack, BandKey, SurfaceBand};
use super::band_search::band_of;
use super::classify::Classification;
use super::coefficient::quantize;
use super::estimator::{Estimate, EstimatorSource};
use super::model::{LocalModel, ModelFit};
use super::moments::MomentWindow;
use super::occupancy::Occupancy;
use super::refine::Reconstruction;
use super::trace_cells::{TraceCell, TraceCells};
use super::{gradient, SurfaceError};
use std::sync::OnceLock;

/// What the surface is of: the iso value, a displacement of the surface along its normal
/// (world units, positive grows the object) and the world box [0, world_max] outside which
/// the volume is empty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceParams {
    pub iso: f64,
    pub offset: f64,
    pub world_max: [f64; 3],
}

/// The object and its smooth surface on one lattice.
#[derive(Debug, Clone)]
pub struct Surface {
    lattice: Lattice,
    /// Object bits and band slots over the volume's box widened to hold every band cell.
    cells: TraceCells,
    /// The band cells; their coefficients are set at the build, or on first use when the
    /// hits are marched on the reconstruction (which never reads them).
    band: SurfaceBand,
    /// The layout of the samples, which the local models' fit covers.
    samples: LatticeLayout,
    /// The coefficients' local-model fit and count of fallbacks, once the coefficients are set.
    estimated: OnceLock<Estimated>,
    /// Each band cell's local model, fitted the first time a ray or a normal needs it.
    models: OnceLock<Vec<OnceLock<Option<LocalModel>>>>,
    /// The band's blocks for empty-space skipping.
    occupancy: Occupancy,
    /// Whether the offset moved the surface by reclassifying cells (it left the band).
    pub reclassified: bool,
    /// The continuous field the hits are refined on, when the estimator had one.
    reconstruction: Option<Reconstruction>,
}

/// What the band's coefficients give once they are set.
#[derive(Debug, Clone)]
struct Estimated {
    model_fit: ModelFit,
    /// Band cells whose estimator gave no answer (flat field, no edge in the window): they
    /// carry a coefficient of ±half a cube side by their class.
    fallback_cells: usize,
}

/// Band cells per block of the estimator's work: the cancellation check is asked once per
/// block (a block of gradient estimates takes well under a millisecond).
const BAND_BLOCK: usize = 1024;

impl Surface {
    pub fn build(
        volume: &LatticeVolume,
        source: &EstimatorSource<'_>,
        params: &SurfaceParams,
    ) -> Result<Self, SurfaceError> {
        Self::build_with(volume, source, params, Cancel::NEVER)
    }

    /// `build`, asking `cancel` once per block of band cells the estimator works on: a
    /// cancelled build ends with `SurfaceError::Cancelled`.
    pub fn build_with(
        volume: &LatticeVolume,
        source: &EstimatorSource<'_>,
        params: &SurfaceParams,
        cancel: Cancel<'_>,
    ) -> Result<Self, SurfaceError> {
        check_params(volume.grid.layout(), params)?;
        let lattice = volume.lattice;
        let classification = classify(volume, params);
        let estimator = CellEstimator {
            volume,
            moments: match source {
                EstimatorSource::Moments(op) => Some(op.window(&volume.grid)),
                EstimatorSource::Gradient(_) => None,
            },
            source,
            params,
        };
        cancel.check()?;
        let (band, objects) = band_of(&classification);
        let distances = estimator.distances(band.keys(), cancel)?;
        let offset = params.offset;
        let inradius = inradius(&lattice);
        // Paper, section 4: a displacement below the voxel size changes only the
        // coefficients. Below the cell's inradius the moved zero crossing stays inside the
        // band's cells, so the hit search, which solves around class changes from the band
        // coefficients, still finds it; a larger offset reclassifies.
        let keeps_classes = offset.abs() < inradius;
        let surface = if offset == 0.0 || keeps_classes {
            Self::from_distances(
                lattice,
                &classification,
                (band, objects),
                &distances,
                offset,
            )
        } else {
            let moved = reclassify(
                &estimator,
                &classification,
                band.keys(),
                offset,
                inradius,
                cancel,
            )?;
            let (band, objects) = band_of(&moved);
            let distances = estimator.distances(band.keys(), cancel)?;
            let mut s = Self::from_distances(lattice, &moved, (band, objects), &distances, offset);
            s.reclassified = true;
            s
        };
        Ok(surface)
    }

    /// The surface of `band` (with its bricks' object bits, as `band_of` gives them) with
    /// the distances of its cells (in slot order).
    fn from_distances(
        lattice: Lattice,
        classification: &Classification,
        band: (SurfaceBand, Vec<u64>),
        distances: &[Option<f64>],
        offset: f64,
    ) -> Self {
        let surface = Self::without_coefficients(lattice, classification, band);
        surface.set_coefficients(distances, offset);
        surface
    }

    /// The surface's cells, classes and band (with its bricks' object bits), its
    /// coefficients still to be set.
    fn without_coefficients(
        lattice: Lattice,
        classification: &Classification,
        (band, objects): (SurfaceBand, Vec<u64>),
    ) -> Self {
        Surface {
            lattice,
            cells: TraceCells::from_objects(&band, &objects),
            samples: classification.layout().clone(),
            estimated: OnceLock::new(),
            models: OnceLock::new(),
            occupancy: Occupancy::new(&band, lattice.kind.coset_stride()),
            band,
            reclassified: false,
            reconstruction: None,
        }
    }

    /// Quantises the distances of the band cells (in slot order; None: ±½ cube side by
    /// the cell's class) into the band's coefficients, and prepares their local models' fit.
    fn set_coefficients(&self, distances: &[Option<f64>], offset: f64) -> &Estimated {
        self.estimated.get_or_init(|| {
            let a = self.lattice.spacing();
            let coeffs = distances
                .iter()
                .zip(self.band.points())
                .map(|(d, p)| {
                    let d = match d {
                        Some(d) => d + offset,
                        None if self.cells.get(&self.band, p).is_object() => 0.5 * a,
                        None => -0.5 * a,
                    };
                    quantize(d / a)
                })
                .collect();
            self.band.set_coefficients(coeffs);
            Estimated {
                model_fit: ModelFit::new(&self.lattice, &self.samples, &self.band),
                fallback_cells: distances.iter().filter(|d| d.is_none()).count(),
            }
        })
    }

    /// The surface of the `gradient` estimator on `reconstruction`'s field (offset 0), its
    /// hits marched on that field: the band's coefficients, which the march never reads,
    /// are estimated from the same field the first time something asks for them.
    pub fn build_on_reconstruction(
        volume: &LatticeVolume,
        reconstruction: Reconstruction,
        params: &SurfaceParams,
        cancel: Cancel<'_>,
    ) -> Result<Self, SurfaceError> {
        let params = SurfaceParams {
            offset: 0.0,
            ..*params
        };
        check_params(volume.grid.layout(), &params)?;
        let classification = classify(volume, &params);
        cancel.check()?;
        Ok(Self::on_classification(
            volume.lattice,
            classification,
            reconstruction,
        ))
    }

    /// `build_on_reconstruction` from the samples' sides of iso (set where the value is
    /// ≥ iso) rather than their values: a cubic input thresholded block by block.
    pub fn build_on_sides(
        lattice: Lattice,
        sides: LatticeBits,
        reconstruction: Reconstruction,
        params: &SurfaceParams,
    ) -> Result<Self, SurfaceError> {
        check_params(sides.layout(), params)?;
        let classification = if params.world_max.iter().any(|&w| w <= 0.0) {
            Classification::empty(sides.layout())
        } else {
            Classification::from_bits(sides)
        };
        Ok(Self::on_classification(
            lattice,
            classification,
            reconstruction,
        ))
    }

    fn on_classification(
        lattice: Lattice,
        classification: Classification,
        reconstruction: Reconstruction,
    ) -> Self {
        let band = band_of(&classification);
        Self::without_coefficients(lattice, &classification, band)
            .with_reconstruction(reconstruction)
    }

    /// The coefficients' fit, the coefficients estimated now when they were left for
    /// first use (`build_on_reconstruction`).
    fn estimated(&self) -> &Estimated {
        if let Some(e) = self.estimated.get() {
            return e;
        }
        let r = self
            .reconstruction
            .as_ref()
            .expect("a surface without coefficients has the reconstruction to estimate them");
        let field = r.field();
        let reach = 2.0 * self.lattice.spacing();
        let world_max = r.world_max();
        let distances: Vec<Option<f64>> = self
            .band
            .keys()
            .par_iter()
            .with_min_len(BAND_BLOCK)
            .map(|&k| {
                let p = unpack(k);
                let x = self.lattice.point_to_world(p);
                let e = gradient::estimate(field, x, r.iso(), reach).map(|e| e.distance);
                clipped_distance(e, x, world_max, self.cells.get(&self.band, p).is_object())
            })
            .collect();
        self.set_coefficients(&distances, 0.0)
    }

    /// Band cells whose estimator gave no answer, once the coefficients are estimated.
    pub fn fallback_cells(&self) -> Option<usize> {
        self.estimated.get().map(|e| e.fallback_cells)
    }

    /// Whether the band's coefficients are estimated (always, except for a surface built
    /// on its reconstruction whose coefficients nothing has read yet).
    pub fn has_coefficients(&self) -> bool {
        self.estimated.get().is_some()
    }

    /// Cells of the band, without estimating their coefficients.
    pub fn band_cells(&self) -> usize {
        self.band.len()
    }

    pub fn lattice(&self) -> &Lattice {
        &self.lattice
    }

    /// The surface whose hits and normals are refined on `reconstruction`, the field its
    /// coefficients were estimated from.
    pub fn with_reconstruction(mut self, reconstruction: Reconstruction) -> Self {
        self.reconstruction = Some(reconstruction);
        self
    }

    pub fn reconstruction(&self) -> Option<&Reconstruction> {
        self.reconstruction.as_ref()
    }

    /// The band with its coefficients (estimated now if they were left for first use).
    pub fn band(&self) -> &SurfaceBand {
        self.estimated();
        &self.band
    }

    /// Whether lattice point p is an object sample.
    #[inline]
    pub fn is_object(&self, p: [i64; 3]) -> bool {
        self.cells.get(&self.band, p).is_object()
    }

    /// Whether lattice point p is an object sample, and whether it is a band cell.
    pub fn object_and_band(&self, p: [i64; 3]) -> (bool, bool) {
        let c = self.cells.get(&self.band, p);
        (c.is_object(), c.is_band())
    }

    /// Lattice point p's object bit and band slot, from the band's bricks (see
    /// `TraceCells`). Inlined into the tracer's step loop.
    #[inline(always)]
    pub fn trace_cell(&self, p: [i64; 3]) -> TraceCell {
        self.cells.get(&self.band, p)
    }

    /// Band cell p's signed distance to the boundary in world units (positive inside).
    pub fn distance(&self, p: [i64; 3]) -> Option<f64> {
        self.band().distance(p).map(|d| d * self.lattice.spacing())
    }

    /// The local model of the band cell in `slot` (see `model`), fitted on first use.
    pub fn model(&self, slot: usize) -> Option<&LocalModel> {
        let fit = &self.estimated().model_fit;
        let models = self
            .models
            .get_or_init(|| (0..self.band.len()).map(|_| OnceLock::new()).collect());
        models[slot]
            .get_or_init(|| fit.fit(&self.band, self.band.point(slot)))
            .as_ref()
    }

    /// The coarse occupancy of the band (see `Occupancy`).
    pub fn occupancy(&self) -> &Occupancy {
        &self.occupancy
    }

    /// The outward unit normal at band cell p, from its local model at its centre.
    pub fn normal(&self, p: [i64; 3]) -> Option<[f64; 3]> {
        self.model(self.band.slot(p)?)?.normal([0.0; 3])
    }

    /// Bytes of the band (coefficients, look-up, the model cache and the reconstruction
    /// the hits are refined on) and of the trace cells (object bits and band slots).
    pub fn bytes(&self) -> (usize, usize) {
        let models = self.models.get().map_or(0, |m| {
            m.capacity() * std::mem::size_of::<OnceLock<Option<LocalModel>>>()
        });
        let fit = self.estimated.get().map_or(0, |e| e.model_fit.bytes());
        let reconstruction = self
            .reconstruction
            .as_ref()
            .map_or(0, Reconstruction::bytes);
        (
            self.band.bytes() + models + fit + reconstruction,
            self.cells.bytes(),
        )
    }
}

/// Refuses a non-finite iso or offset, and a volume whose band cells cannot be packed.
fn check_params(layout: &LatticeLayout, params: &SurfaceParams) -> Result<(), SurfaceError> {
    if !params.iso.is_finite() {
        return Err(SurfaceError::BadIso(params.iso));
    }
    if !params.offset.is_finite() {
        return Err(SurfaceError::BadOffset(params.offset));
    }
    for corner in [layout.lo(), layout.hi()] {
        if !packable(corner.map(|c| c + 2)) || !packable(corner.map(|c| c - 2)) {
            return Err(SurfaceError::TooLarge(corner));
        }
    }
    Ok(())
}

/// The samples' classes at the iso-value.
fn classify(volume: &LatticeVolume, params: &SurfaceParams) -> Classification {
    if params.world_max.iter().any(|&w| w <= 0.0) {
        // A box of zero extent along an axis (a 1×n×m volume) holds no object: the
        // object is closed by the box (CONTRACT.md), so it has no volume to show.
        return Classification::empty(volume.grid.layout());
    }
    Classification::from_values(&volume.grid, params.iso)
}

/// Signed distance (world, positive inside) of the object clipped to the world box at x:
/// min(estimate, box), the box's own being the distance to its nearest face; None without
/// an estimate. The sign follows the class (value ≥ iso is inside, `object`): an estimate
/// that puts an object sample outside its own surface (a sample on the box border of an
/// all-object volume, seen by a window that is half outside) would leave its cell without
/// a zero crossing. Such a sample lies on the surface.
fn clipped_distance(
    estimate: Option<f64>,
    x: [f64; 3],
    world_max: [f64; 3],
    object: bool,
) -> Option<f64> {
    let to_box = (0..3)
        .map(|a| x[a].min(world_max[a] - x[a]))
        .fold(f64::INFINITY, f64::min);
    let d = estimate?.min(to_box);
    Some(if object { d.max(0.0) } else { d.min(0.0) })
}

/// The distance of the inscribed sphere of a cell: the closest its boundary comes to its
/// centre (cube sides: CC ½, BCC √3/4, FCC √2/4).
fn inradius(lattice: &Lattice) -> f64 {
    let n = lattice
        .kind
        .faces()
        .iter()
        .map(|n| length(n.map(|c| c as f64)));
    n.fold(f64::INFINITY, f64::min) / 2.0 * lattice.unit_length()
}

/// Everything one band cell's distance needs.
struct CellEstimator<'a> {
    volume: &'a LatticeVolume,
    /// The moment operator over the volume, for the `moments` estimator.
    moments: Option<MomentWindow<'a>>,
    source: &'a EstimatorSource<'a>,
    params: &'a SurfaceParams,
}

impl CellEstimator<'_> {
    fn estimate(&self, p: [i64; 3]) -> Option<Estimate> {
        let iso = self.params.iso;
        match self.source {
            EstimatorSource::Gradient(field) => {
                // The surface is within two cube sides of a band cell, plus the offset.
                let reach = 2.0 * self.volume.lattice.spacing() + self.params.offset.abs();
                gradient::estimate(*field, self.volume.lattice.point_to_world(p), iso, reach)
            }
            EstimatorSource::Moments(_) => self.moments.as_ref()?.estimate(p, iso),
        }
    }

    /// The distance of every cell of `keys`, in parallel blocks of `BAND_BLOCK` cells,
    /// asking `cancel` once per block.
    fn distances(
        &self,
        keys: &[BandKey],
        cancel: Cancel<'_>,
    ) -> Result<Vec<Option<f64>>, Cancelled> {
        let mut distances = vec![None; keys.len()];
        distances
            .par_chunks_mut(BAND_BLOCK)
            .zip(keys.par_chunks(BAND_BLOCK))
            .try_for_each(|(out, block)| {
                cancel.check()?;
                for (d, &k) in out.iter_mut().zip(block) {
                    *d = self.distance(unpack(k));
                }
                Ok(())
            })?;
        Ok(distances)
    }

    /// Signed distance (world, positive inside) of the object clipped to the world box.
    fn distance(&self, p: [i64; 3]) -> Option<f64> {
        let x = self.volume.lattice.point_to_world(p);
        let object = self
            .volume
            .grid
            .get(p)
            .is_some_and(|&v| v as f64 >= self.params.iso);
        let estimate = self.estimate(p).map(|e| e.distance);
        clipped_distance(estimate, x, self.params.world_max, object)
    }
}

/// The classification after moving the surface by `offset`: cells within reach of the band
/// are object where their distance + offset ≥ 0; cells further away keep their class.
fn reclassify(
    estimator: &CellEstimator<'_>,
    classification: &Classification,
    band: &[BandKey],
    offset: f64,
    inradius: f64,
    cancel: Cancel<'_>,
) -> Result<Classification, Cancelled> {
    let layout = classification.layout().clone();
    let faces = layout.kind().faces();
    // Breadth-first dilation of the band by enough face steps to cover the offset.
    let rings = (offset.abs() / (2.0 * inradius)).ceil() as usize + 1;
    let mut reach: HashMap<BandKey, ()> = band.iter().map(|&k| (k, ())).collect();
    let mut frontier: Vec<BandKey> = band.to_vec();
    for _ in 0..rings {
        let mut next = Vec::new();
        for &k in &frontier {
            let p = unpack(k);
            for n in faces {
                let q = add_i(p, *n);
                if layout.contains(q) && reach.insert(pack(q), ()).is_none() {
                    next.push(pack(q));
                }
            }
        }
        frontier = next;
    }
    let cells: Vec<BandKey> = reach
        .into_keys()
        .filter(|&k| layout.contains(unpack(k)))
        .collect();
    let distances = estimator.distances(&cells, cancel)?;
    let mut bits = classification.bits().clone();
    for (&k, d) in cells.iter().zip(distances) {
        if let Some(d) = d {
            // Every cell kept lies in the box (filtered above).
            bits.set(unpack(k), d + offset >= 0.0);
        }
    }
    Ok(Classification::from_bits(bits))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::LatticeKind;
    use crate::surface::MomentOperator;
    use crate::volume::synthetic::{sample_on_lattice, SyntheticSpec};
    use crate::volume::test_support::CancelAfter;

    #[test]
    fn a_cancelled_check_stops_the_build_and_a_silent_one_changes_nothing() {
        let spec = SyntheticSpec::from_json(r#"{"kind": "sphere", "size": [40, 40, 40]}"#).unwrap();
        let volume = sample_on_lattice(&spec, LatticeKind::Bcc, 1.0).unwrap();
        let op = MomentOperator::for_lattice(&volume.lattice);
        let source = EstimatorSource::Moments(&op);
        for offset in [0.0, 1.7] {
            let params = SurfaceParams {
                iso: 0.5,
                offset,
                world_max: spec.world_max(),
            };
            let plain = Surface::build(&volume, &source, &params).unwrap();
            let blocks = plain.band().len().div_ceil(BAND_BLOCK);
            assert!(blocks >= 4, "{blocks} blocks");

            let after = CancelAfter::new(3);
            let keep_going = || after.keep_going();
            let err = Surface::build_with(&volume, &source, &params, Cancel::new(&keep_going))
                .unwrap_err();
            assert!(matches!(err, SurfaceError::Cancelled(_)), "{err}");
            // Blocks already started on other threads may ask once more each.
            let calls = after.calls();
            assert!(
                (4..=4 + rayon::current_num_threads()).contains(&calls),
                "{calls}"
            );

            let never = CancelAfter::new(usize::MAX);
            let keep_going = || never.keep_going();
            let checked =
                Surface::build_with(&volume, &source, &params, Cancel::new(&keep_going)).unwrap();
            assert_eq!(checked.band().keys(), plain.band().keys());
            assert_eq!(checked.band().coefficients(), plain.band().coefficients());
            assert_eq!(checked.fallback_cells(), plain.fallback_cells());
            assert_eq!(checked.reclassified, offset != 0.0);
            // Once before the band, then once per block of every pass over band cells.
            assert!(never.calls() > blocks, "{} calls", never.calls());
        }
    }

    #[test]
    fn coefficients_left_for_first_use_are_the_ones_estimated_at_the_build() {
        use crate::volume::bspline::BSpline;
        use crate::volume::resample::resample;
        use crate::volume::CubicVolume;
        use std::sync::Arc;

        let n = 32;
        let data = (0..n * n * n)
            .map(|i| {
                let p = [i % n, (i / n) % n, i / (n * n)].map(|c| c as f64 - 15.5);
                (1.0 - (p[0] * p[0] + p[1] * p[1] + 0.7 * p[2] * p[2]).sqrt() / 22.0) as f32
            })
            .collect();
        let cubic = CubicVolume::new([n; 3], [1.0; 3], data);
        let volume = resample(&cubic, LatticeKind::Bcc, 1.0, false)
            .unwrap()
            .volume;
        let spline = BSpline::interpolate(&cubic).unwrap();
        let params = SurfaceParams {
            iso: 0.5,
            offset: 0.0,
            world_max: cubic.world_max(),
        };
        let eager = Surface::build(&volume, &EstimatorSource::Gradient(&spline), &params).unwrap();
        let r = Reconstruction::new(Arc::new(spline), 0.5, params.world_max, 1.0);
        let lazy = Surface::build_on_reconstruction(&volume, r, &params, Cancel::NEVER).unwrap();
        assert!(!lazy.has_coefficients());
        assert!(lazy.fallback_cells().is_none());
        assert_eq!(lazy.band_cells(), eager.band_cells());
        assert!(lazy.band_cells() > 1000, "{}", lazy.band_cells());
        assert_eq!(lazy.band().keys(), eager.band().keys());
        assert!(lazy.has_coefficients());
        assert_eq!(lazy.band().coefficients(), eager.band().coefficients());
        assert_eq!(lazy.fallback_cells(), eager.fallback_cells());
        let slot = lazy.band_cells() / 2;
        assert_eq!(lazy.model(slot), eager.model(slot));
    }
}
