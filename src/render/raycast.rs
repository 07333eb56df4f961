//! Ray casting a frame: per pixel the centre ray (its depth and normal go to the buffers)
//! and, with antialiasing, N×N stratified sub-pixel rays averaged into the colour, or, in
//! `adaptive` mode, a first pass of centre rays and ADAPTIVE_N² rays only where
//! neighbouring pixels differ. Rows are rendered in parallel and written in order, so the
//! output does not depend on the number of threads.

use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::lattice::Tracer;
use crate::surface::Surface;

use super::antialias::{needs_refinement, sample_positions, Antialias, CentreSample, ADAPTIVE_N};
use super::camera::{Camera, Ray};
use super::hit::{HitFinder, SurfaceHit};
use super::shading::{shade_shadowed, to_rgb8, Lights, Material};
use super::{Frame, RenderError};

/// Side of the square tiles the frame is rendered in, pixels.
const TILE: u32 = 16;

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
}

/// A progress sink: told the fraction done, answers whether to go on.
pub type Progress<'a> = &'a (dyn Fn(f64) -> bool + Sync);

/// What one tile's rays cost. Counted per tile and summed afterwards: shared atomic
/// counters bounced their cache line between the cores on every ray (a fifth of the
/// frame's time in `perf`).
#[derive(Default, Clone, Copy)]
struct Tally {
    rays: u64,
    steps: u64,
    steps_max: u64,
    missed_box: u64,
    empty_blocks: u64,
}

impl Tally {
    fn add(mut self, o: Tally) -> Tally {
        self.rays += o.rays;
        self.steps += o.steps;
        self.steps_max = self.steps_max.max(o.steps_max);
        self.missed_box += o.missed_box;
        self.empty_blocks += o.empty_blocks;
        self
    }
}

struct Caster<'a> {
    finder: HitFinder<'a>,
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
        tally.rays += 1;
        tally.steps += r.steps;
        tally.steps_max = tally.steps_max.max(r.steps);
        tally.missed_box += r.missed_box as u64;
        tally.empty_blocks += r.empty_blocks;
        Ok(r.hit)
    }

    /// The colour seen along a ray, and its hit.
    fn sample(
        &self,
        ray: &Ray,
        tally: &mut Tally,
    ) -> Result<([f32; 3], Option<SurfaceHit>), RenderError> {
        let Some(hit) = self.trace(ray.origin, ray.direction, tally)? else {
            return Ok((self.opts.background.map(|c| c as f32), None));
        };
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
                let o = [0, 1, 2].map(|a| hit.point[a] + hit.normal[a] * self.shadow_offset);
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
        let mut sum = [0.0f32; 3];
        let mut any = false;
        for [x, y] in sample_positions(i, j, n) {
            let (c, hit) = self.sample(&self.camera.ray_at(x, y), tally)?;
            any |= hit.is_some();
            for a in 0..3 {
                sum[a] += c[a];
            }
        }
        let k = (n * n) as f32;
        Ok((to_rgb8(sum.map(|s| s / k)), any))
    }
}

/// One pixel of the first pass: its colour, the centre ray's hit (when traced), and
/// whether any of its rays hit.
type CentrePixel = ([u8; 3], Option<SurfaceHit>, bool);

pub fn render(
    surface: &Surface,
    camera: &Camera,
    opts: &RenderOptions<'_>,
    progress: Progress<'_>,
) -> Result<(Frame, RenderStats), RenderError> {
    let (w, h) = (camera.width(), camera.height());
    let caster = Caster {
        finder: HitFinder::new(surface, opts.tracer),
        camera,
        opts,
        shadow_offset: surface.lattice().spacing(),
    };
    let grid = match opts.antialias {
        Antialias::Grid(n) => n.max(1),
        Antialias::Adaptive => 1,
    };
    let centre_needed = opts.depth || opts.normal;
    let done = AtomicUsize::new(0);
    let tile_count = (w.div_ceil(TILE) * h.div_ceil(TILE)) as f64;
    let passes = if opts.antialias == Antialias::Adaptive {
        2.0
    } else {
        1.0
    };
    let report = |tiles: usize| -> Result<(), RenderError> {
        if progress(tiles as f64 / (tile_count * passes)) {
            Ok(())
        } else {
            Err(RenderError::Cancelled)
        }
    };
    // Square tiles rather than rows: neighbouring rays touch the same band cells and
    // models, so a tile's rays find them in cache.
    let tiles_x = w.div_ceil(TILE);
    let tiles_y = h.div_ceil(TILE);
    let tiles = (tiles_x * tiles_y) as usize;
    let tile_pixels: Vec<(Vec<CentrePixel>, Tally)> = (0..tiles)
        .into_par_iter()
        .map(|t| {
            let (tx, ty) = (t as u32 % tiles_x, t as u32 / tiles_x);
            let mut tally = Tally::default();
            let mut out = Vec::with_capacity((TILE * TILE) as usize);
            for j in ty * TILE..((ty + 1) * TILE).min(h) {
                for i in tx * TILE..((tx + 1) * TILE).min(w) {
                    // With supersampling the centre ray only feeds the buffers (and the
                    // adaptive pass): skip it when nothing needs it.
                    let pixel = if grid > 1 && !centre_needed {
                        let (color, any) = caster.supersample(i, j, grid, &mut tally)?;
                        (color, None, any)
                    } else {
                        let (c, hit) = caster.sample(&camera.pixel_ray(i, j), &mut tally)?;
                        let (color, any) = if grid > 1 {
                            caster.supersample(i, j, grid, &mut tally)?
                        } else {
                            (to_rgb8(c), false)
                        };
                        (color, hit, any || hit.is_some())
                    };
                    out.push(pixel);
                }
            }
            report(done.fetch_add(1, Ordering::Relaxed) + 1)?;
            Ok((out, tally))
        })
        .collect::<Result<_, RenderError>>()?;
    let mut pixels: Vec<CentrePixel> = vec![([0; 3], None, false); (w * h) as usize];
    let mut tally = Tally::default();
    for (t, (tile, tile_tally)) in tile_pixels.into_iter().enumerate() {
        tally = tally.add(tile_tally);
        let (tx, ty) = (t as u32 % tiles_x, t as u32 / tiles_x);
        let mut it = tile.into_iter();
        for j in ty * TILE..((ty + 1) * TILE).min(h) {
            for i in tx * TILE..((tx + 1) * TILE).min(w) {
                if let Some(p) = it.next() {
                    pixels[(j * w + i) as usize] = p;
                }
            }
        }
    }
    let mut supersampled = if grid > 1 { pixels.len() as u64 } else { 0 };
    if opts.antialias == Antialias::Adaptive {
        let first: Vec<CentreSample> = pixels
            .iter()
            .map(|(_, hit, _)| CentreSample {
                depth: hit.map(|h| h.t),
                normal: hit.map_or([0.0; 3], |h| h.normal),
            })
            .collect();
        let flags = needs_refinement(w, h, &first, &Default::default())?;
        let refined: Vec<(usize, [u8; 3], Tally)> = flags
            .par_iter()
            .enumerate()
            .filter(|(_, &f)| f)
            .map(|(k, _)| {
                let (i, j) = ((k % w as usize) as u32, (k / w as usize) as u32);
                let mut t = Tally::default();
                let (color, _) = caster.supersample(i, j, ADAPTIVE_N, &mut t)?;
                Ok((k, color, t))
            })
            .collect::<Result<_, RenderError>>()?;
        supersampled = refined.len() as u64;
        for (k, c, t) in refined {
            pixels[k].0 = c;
            tally = tally.add(t);
        }
        report(2 * tile_count as usize)?;
    }
    let mut frame = Frame::new(
        w,
        h,
        to_rgb8(opts.background.map(|c| c as f32)),
        opts.depth,
        opts.normal,
    )?;
    let mut hits = 0;
    for (k, (color, hit, any)) in pixels.iter().enumerate() {
        let (i, j) = ((k % w as usize) as u32, (k / w as usize) as u32);
        hits += *any as u64;
        let buf = hit.map(|h| (h.t as f32, h.normal.map(|c| c as f32)));
        frame.set(i, j, *color, buf)?;
    }
    let stats = RenderStats {
        rays: tally.rays,
        steps_total: tally.steps,
        steps_max: tally.steps_max,
        hits,
        supersampled,
        missed_box: tally.missed_box,
        empty_blocks: tally.empty_blocks,
    };
    Ok((frame, stats))
}
