//! Ray casting a frame in square tiles: per pixel the centre ray, or with antialiasing
//! N×N stratified sub-pixel rays averaged into the colour (and the centre ray as well
//! where the depth and normal buffers need it), or, in `adaptive` mode, a first pass of
//! centre rays and ADAPTIVE_N² rays only where neighbouring pixels differ. Each ray's hit
//! is the surface's query (`surface::HitFinder`), traced only over the span the blocks'
//! footprint leaves it. Batches of tiles are rendered in parallel and written into the
//! frame in order, so the output does not depend on the number of threads.

use rayon::prelude::*;

use crate::geometry::{add, scale};
use crate::lattice::Tracer;
use crate::surface::{HitFinder, Surface, SurfaceHit, TraceResult};

use super::antialias::{needs_refinement, sample_positions, Antialias, ADAPTIVE_N};
use super::camera::{Camera, Ray};
use super::footprint::BlockFootprint;
use super::shading::{shade_shadowed, to_rgb8, Lights, Material};
use super::{Frame, RenderError};

/// Side of the square tiles the frame is rendered in, pixels.
const TILE: u32 = 16;

/// Tiles rendered in parallel between two writes into the frame, at least.
const BATCH_TILES: u32 = 256;

/// How to render one frame.
pub struct RenderOptions<'a> {
    pub tracer: Tracer,
    pub antialias: Antialias,
    pub lights: &'a Lights,
    pub material: &'a Material,
    pub background: [f64; 3],
    pub shadows: bool,
    pub depth: bool,
    pub normal: bool,
}

/// What the frame cost.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RenderStats {
    /// Rays traced: centre, sub-pixel and shadow rays.
    pub rays: u64,
    pub steps_total: u64,
    pub steps_max: u64,
    /// Pixels with a ray that hit the surface (the centre ray, or any sample where the
    /// centre ray was not needed).
    pub hits: u64,
    /// Pixels that got more than one sample.
    pub supersampled: u64,
    /// Rays that missed the object's bounding box (nothing traced, nothing shaded).
    pub missed_box: u64,
    /// Empty occupancy blocks crossed without tracing, over all rays.
    pub empty_blocks: u64,
    /// Camera rays through pixels that no occupied block covers on screen (the blocks'
    /// footprint): background, nothing traced.
    pub outside_footprint: u64,
}

impl RenderStats {
    /// The cost of this frame and `other` together (several views of one job).
    pub fn absorb(&mut self, other: &RenderStats) {
        self.rays += other.rays;
        self.steps_total += other.steps_total;
        self.steps_max = self.steps_max.max(other.steps_max);
        self.hits += other.hits;
        self.supersampled += other.supersampled;
        self.missed_box += other.missed_box;
        self.empty_blocks += other.empty_blocks;
        self.outside_footprint += other.outside_footprint;
    }
}

/// A progress sink: told the fraction done, answers whether to go on.
pub type Progress<'a> = &'a (dyn Fn(f64) -> bool + Sync);

/// What one tile's rays cost. Counted per tile and summed afterwards: shared atomic
/// counters would bounce their cache line between the cores on every ray.
#[derive(Default, Clone, Copy)]
struct Tally {
    rays: u64,
    steps: u64,
    steps_max: u64,
    missed_box: u64,
    empty_blocks: u64,
    outside_footprint: u64,
}

impl Tally {
    /// Camera rays decided as background by the footprint, without tracing.
    fn outside(&mut self, rays: u64) {
        self.rays += rays;
        self.outside_footprint += rays;
    }

    fn add(mut self, o: Tally) -> Tally {
        self.rays += o.rays;
        self.steps += o.steps;
        self.steps_max = self.steps_max.max(o.steps_max);
        self.missed_box += o.missed_box;
        self.empty_blocks += o.empty_blocks;
        self.outside_footprint += o.outside_footprint;
        self
    }
}

struct Caster<'a> {
    finder: HitFinder<'a>,
    /// None when the camera is too close to the blocks for one.
    footprint: Option<BlockFootprint>,
    camera: &'a Camera,
    opts: &'a RenderOptions<'a>,
    /// How far a shadow ray starts off the surface: one cube side, past the hit's own cell.
    shadow_offset: f64,
}

impl Caster<'_> {
    fn trace(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        tally: &mut Tally,
    ) -> Result<Option<SurfaceHit>, RenderError> {
        let r = self.finder.first_hit(origin, dir, 0.0, f64::INFINITY)?;
        Ok(Self::count(r, tally))
    }

    fn count(r: TraceResult, tally: &mut Tally) -> Option<SurfaceHit> {
        tally.rays += 1;
        tally.steps += r.steps;
        tally.steps_max = tally.steps_max.max(r.steps);
        tally.missed_box += r.missed_box as u64;
        tally.empty_blocks += r.empty_blocks;
        r.hit
    }

    /// The colour seen along the camera ray through image point (x, y), and its hit.
    fn sample(
        &self,
        x: f64,
        y: f64,
        tally: &mut Tally,
    ) -> Result<([f32; 3], Option<SurfaceHit>), RenderError> {
        let Some(span) = self.span_at(x, y) else {
            tally.outside(1);
            return Ok((self.background(), None));
        };
        self.sample_in(x, y, span, tally)
    }

    /// The footprint's span for image point (x, y): None when the point is outside it
    /// (background), Some(None) when the frame has no footprint (trace the whole box).
    fn span_at(&self, x: f64, y: f64) -> Option<Option<(f64, f64)>> {
        match &self.footprint {
            None => Some(None),
            Some(f) => f.span(x, y).map(Some),
        }
    }

    /// `sample` for a point whose footprint span the caller has looked up: traced only
    /// over `span`, or over the whole box when the frame has no footprint (None).
    fn sample_in(
        &self,
        x: f64,
        y: f64,
        span: Option<(f64, f64)>,
        tally: &mut Tally,
    ) -> Result<([f32; 3], Option<SurfaceHit>), RenderError> {
        let ray = self.camera.ray_at(x, y);
        let hit = match span {
            None => self.trace(ray.origin, ray.direction, tally)?,
            Some(span) => Self::count(
                self.finder
                    .first_hit_in_span(ray.origin, ray.direction, span)?,
                tally,
            ),
        };
        let Some(hit) = hit else {
            return Ok((self.background(), None));
        };
        self.shade(&ray, hit, tally)
    }

    fn background(&self) -> [f32; 3] {
        self.opts.background.map(|c| c as f32)
    }

    /// The colour of a hit seen along `ray`, with its shadow rays.
    fn shade(
        &self,
        ray: &Ray,
        hit: SurfaceHit,
        tally: &mut Tally,
    ) -> Result<([f32; 3], Option<SurfaceHit>), RenderError> {
        let view = ray.direction.map(|c| -c);
        let mut failure = None;
        let color = shade_shadowed(
            hit.normal,
            view,
            self.opts.lights,
            self.opts.material,
            |light| {
                if !self.opts.shadows {
                    return 1.0;
                }
                let o = add(hit.point, scale(hit.normal, self.shadow_offset));
                match self.trace(o, light.direction, tally) {
                    Ok(Some(_)) => 0.0,
                    Ok(None) => 1.0,
                    Err(e) => {
                        failure = Some(e);
                        1.0
                    }
                }
            },
        );
        match failure {
            Some(e) => Err(e),
            None => Ok((color, Some(hit))),
        }
    }

    /// The averaged colour of pixel (i, j) over n×n samples, and whether any sample hit.
    fn supersample(
        &self,
        i: u32,
        j: u32,
        n: u32,
        tally: &mut Tally,
    ) -> Result<([u8; 3], bool), RenderError> {
        // A pixel's samples all lie in its footprint bin: one look-up decides for them all
        // and gives them their span.
        let (cx, cy) = (f64::from(i) + 0.5, f64::from(j) + 0.5);
        let Some(span) = self.span_at(cx, cy) else {
            tally.outside(u64::from(n * n));
            return Ok((to_rgb8(self.background()), false));
        };
        let mut sum = [0.0f32; 3];
        let mut any = false;
        for [x, y] in sample_positions(i, j, n) {
            let (c, hit) = self.sample_in(x, y, span, tally)?;
            any |= hit.is_some();
            for a in 0..3 {
                sum[a] += c[a];
            }
        }
        let k = (n * n) as f32;
        Ok((to_rgb8(sum.map(|s| s / k)), any))
    }
}

/// One tile's pixels in row-major order within the tile: colours, the centre ray's
/// (depth, normal) where the frame keeps them, and what its rays cost.
struct TileOut {
    colors: Vec<[u8; 3]>,
    centre: Vec<Option<(f32, [f32; 3])>>,
    /// Pixels with a ray that hit.
    hits: u64,
    tally: Tally,
}

impl Caster<'_> {
    /// The pixels (i, j) of tile (tx, ty), row by row.
    fn tile(&self, tx: u32, ty: u32, grid: u32, keep_centre: bool) -> Result<TileOut, RenderError> {
        let (w, h) = (self.camera.width(), self.camera.height());
        let mut out = TileOut {
            colors: Vec::with_capacity((TILE * TILE) as usize),
            centre: Vec::with_capacity(if keep_centre {
                (TILE * TILE) as usize
            } else {
                0
            }),
            hits: 0,
            tally: Tally::default(),
        };
        for j in ty * TILE..((ty + 1) * TILE).min(h) {
            for i in tx * TILE..((tx + 1) * TILE).min(w) {
                // With supersampling the centre ray only feeds the buffers (and the
                // adaptive pass): skip it when nothing needs it.
                let (color, any) = if grid > 1 && !keep_centre {
                    self.supersample(i, j, grid, &mut out.tally)?
                } else {
                    let (x, y) = (f64::from(i) + 0.5, f64::from(j) + 0.5);
                    let (c, hit) = self.sample(x, y, &mut out.tally)?;
                    // Kept only for the buffers and the adaptive pass: unasked, the 20
                    // bytes a pixel would only be written, read back and dropped.
                    if keep_centre {
                        out.centre
                            .push(hit.map(|h| (h.t as f32, h.normal.map(|c| c as f32))));
                    }
                    if grid > 1 {
                        let (color, any) = self.supersample(i, j, grid, &mut out.tally)?;
                        (color, any || hit.is_some())
                    } else {
                        (to_rgb8(c), hit.is_some())
                    }
                };
                out.colors.push(color);
                out.hits += any as u64;
            }
        }
        Ok(out)
    }
}

pub fn render(
    surface: &Surface,
    camera: &Camera,
    opts: &RenderOptions<'_>,
    progress: Progress<'_>,
) -> Result<(Frame, RenderStats), RenderError> {
    let (w, h) = (camera.width(), camera.height());
    let grid = match opts.antialias {
        Antialias::Grid(n) => n.max(1),
        Antialias::Adaptive => 1,
    };
    let caster = Caster {
        finder: HitFinder::new(surface, opts.tracer),
        footprint: BlockFootprint::new(surface, camera, (grid * grid) as usize),
        camera,
        opts,
        shadow_offset: surface.lattice().spacing(),
    };
    let adaptive = opts.antialias == Antialias::Adaptive;
    // The adaptive pass reads the centre rays' depth and normal from the frame's buffers;
    // they are dropped again at the end when the scene did not ask for them.
    let keep_centre = opts.depth || opts.normal || adaptive;
    let background = to_rgb8(opts.background.map(|c| c as f32));
    let mut frame = Frame::new(
        w,
        h,
        background,
        opts.depth || adaptive,
        opts.normal || adaptive,
    )?;
    let tiles_x = w.div_ceil(TILE);
    let tiles_y = h.div_ceil(TILE);
    let passes = if adaptive { 2 } else { 1 };
    let report = |done: u32| -> Result<(), RenderError> {
        if progress(done as f64 / (tiles_y * passes) as f64) {
            Ok(())
        } else {
            Err(RenderError::Cancelled)
        }
    };
    let mut tally = Tally::default();
    let mut hits = 0;
    // Square tiles rather than rows: neighbouring rays touch the same band cells and
    // models, so a tile's rays find them in cache. A batch of whole strips of tiles at a
    // time is rendered in parallel and written into the frame, so nothing but the frame
    // grows with the image. A batch holds at least BATCH_TILES tiles, so that the threads
    // seldom wait for each other at the end of a batch.
    let strips_per_batch = BATCH_TILES.div_ceil(tiles_x).max(1);
    for ty0 in (0..tiles_y).step_by(strips_per_batch as usize) {
        let ty1 = (ty0 + strips_per_batch).min(tiles_y);
        let batch: Vec<TileOut> = (ty0 * tiles_x..ty1 * tiles_x)
            .into_par_iter()
            .map(|t| {
                // Per tile, so a cancelled job stops within one tile's time.
                report(ty0)?;
                caster.tile(t % tiles_x, t / tiles_x, grid, keep_centre)
            })
            .collect::<Result<_, RenderError>>()?;
        for (t, tile) in (ty0 * tiles_x..).zip(batch) {
            let (tx, ty) = (t % tiles_x, t / tiles_x);
            tally = tally.add(tile.tally);
            hits += tile.hits;
            let mut k = 0;
            for j in ty * TILE..((ty + 1) * TILE).min(h) {
                for i in tx * TILE..((tx + 1) * TILE).min(w) {
                    let centre = tile.centre.get(k).copied().flatten();
                    frame.set(i, j, tile.colors[k], centre)?;
                    k += 1;
                }
            }
        }
        report(ty1)?;
    }
    let mut supersampled = if grid > 1 { w as u64 * h as u64 } else { 0 };
    if adaptive {
        let (Some(depth), Some(normal)) = (&frame.depth, &frame.normal) else {
            unreachable!("the adaptive pass keeps both buffers");
        };
        let flags = needs_refinement(w, h, depth, normal, &Default::default())?;
        let refined: Vec<(usize, [u8; 3], Tally)> = flags
            .par_iter()
            .enumerate()
            .filter(|(_, &f)| f)
            .map(|(k, _)| {
                report(tiles_y)?;
                let (i, j) = ((k % w as usize) as u32, (k / w as usize) as u32);
                let mut t = Tally::default();
                let (color, _) = caster.supersample(i, j, ADAPTIVE_N, &mut t)?;
                Ok((k, color, t))
            })
            .collect::<Result<_, RenderError>>()?;
        supersampled = refined.len() as u64;
        for (k, c, t) in refined {
            frame.color[k] = c;
            tally = tally.add(t);
        }
        report(2 * tiles_y)?;
        if !opts.depth {
            frame.depth = None;
        }
        if !opts.normal {
            frame.normal = None;
        }
    }
    let stats = RenderStats {
        rays: tally.rays,
        steps_total: tally.steps,
        steps_max: tally.steps_max,
        hits,
        supersampled,
        missed_box: tally.missed_box,
        empty_blocks: tally.empty_blocks,
        outside_footprint: tally.outside_footprint,
    };
    Ok((frame, stats))
}
