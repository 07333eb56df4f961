//! Antialiasing: where to put the samples inside a pixel, and which pixels need more
//! than the centre sample.
//!
//! `"antialias": N` (1 ≤ N ≤ 8) shoots N×N rays per pixel, one in each cell of an N×N
//! grid over the pixel, jittered inside its cell by a hash of (i, j, sample): stratified,
//! so edges do not alias into regular patterns, and deterministic, so a scene always
//! renders to the same bytes. N = 1 is the pixel centre exactly.
//! `"antialias": "adaptive"` shoots the centre ray everywhere, then `ADAPTIVE_N`×`ADAPTIVE_N`
//! rays in the pixels that `needs_refinement` picks (silhouettes, creases, depth jumps).

use std::fmt;

use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::RenderError;

/// Largest N for N×N supersampling.
pub const MAX_N: u32 = 8;
/// Grid size used for the pixels adaptive antialiasing refines.
pub const ADAPTIVE_N: u32 = 4;

/// The image's `"antialias"` setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Antialias {
    /// N×N samples in every pixel (1 ≤ N ≤ `MAX_N`).
    Grid(u32),
    /// The centre sample everywhere, `ADAPTIVE_N`² samples where the first pass shows an edge.
    Adaptive,
}

impl Default for Antialias {
    fn default() -> Self {
        Antialias::Grid(1)
    }
}

impl fmt::Display for Antialias {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Antialias::Grid(n) => write!(f, "{n}"),
            Antialias::Adaptive => f.write_str("adaptive"),
        }
    }
}

impl Serialize for Antialias {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Antialias::Grid(n) => s.serialize_u32(*n),
            Antialias::Adaptive => s.serialize_str("adaptive"),
        }
    }
}

impl<'de> Deserialize<'de> for Antialias {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(AntialiasVisitor)
    }
}

struct AntialiasVisitor;

const EXPECTED: &str = "an integer from 1 to 8 (N×N samples per pixel) or \"adaptive\"";

impl Visitor<'_> for AntialiasVisitor {
    type Value = Antialias;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(EXPECTED)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Antialias, E> {
        if (1..=u64::from(MAX_N)).contains(&v) {
            Ok(Antialias::Grid(v as u32))
        } else {
            Err(E::custom(format!("antialias must be {EXPECTED}, got {v}")))
        }
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Antialias, E> {
        match u64::try_from(v) {
            Ok(u) => self.visit_u64(u),
            Err(_) => Err(E::custom(format!("antialias must be {EXPECTED}, got {v}"))),
        }
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Antialias, E> {
        Err(E::custom(format!("antialias must be {EXPECTED}, got {v}")))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Antialias, E> {
        if v == "adaptive" {
            Ok(Antialias::Adaptive)
        } else {
            Err(E::custom(format!(
                "antialias must be {EXPECTED}, got \"{v}\""
            )))
        }
    }
}

/// The image positions (x, y) of the N×N samples of pixel (i, j), row by row: sample
/// s = a + N·b lies in cell (a, b) of the pixel's N×N grid. N = 1 gives the centre.
pub fn sample_positions(i: u32, j: u32, n: u32) -> impl Iterator<Item = [f64; 2]> {
    let n = n.max(1);
    let cell = 1.0 / f64::from(n);
    (0..n * n).map(move |s| {
        let (a, b) = (s % n, s / n);
        let (jx, jy) = if n == 1 { (0.5, 0.5) } else { jitter(i, j, s) };
        [
            f64::from(i) + (f64::from(a) + jx) * cell,
            f64::from(j) + (f64::from(b) + jy) * cell,
        ]
    })
}

/// Two numbers in [0, 1) from (i, j, s): the splitmix64 finaliser of the packed triple.
fn jitter(i: u32, j: u32, s: u32) -> (f64, f64) {
    let mut z =
        ((u64::from(i) << 32) | u64::from(j)) ^ u64::from(s).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    // Two 26-bit halves: exactly representable, strictly below 1.
    let scale = 1.0 / f64::from(1u32 << 26);
    let x = (z >> 38) as f64 * scale;
    let y = ((z >> 6) & ((1 << 26) - 1)) as f64 * scale;
    (x, y)
}

/// When two neighbouring centre samples are too different to share one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeThresholds {
    /// A depth jump larger than this fraction of the nearer depth is an edge.
    pub relative_depth: f64,
    /// Normals further apart than this angle (degrees) are a crease.
    pub normal_deg: f64,
}

impl Default for EdgeThresholds {
    fn default() -> Self {
        EdgeThresholds {
            relative_depth: 0.02,
            normal_deg: 20.0,
        }
    }
}

/// Which pixels of a W×H first pass (row-major, j from the top) need supersampling: those
/// where one of the 8 neighbours differs in hit/miss, depth (relative jump) or normal.
/// The first pass is the frame's own buffers: the centre ray's depth (+inf for a miss) and
/// unit normal per pixel.
pub fn needs_refinement(
    width: u32,
    height: u32,
    depth: &[f32],
    normal: &[[f32; 3]],
    thresholds: &EdgeThresholds,
) -> Result<Vec<bool>, RenderError> {
    let (w, h) = (width as usize, height as usize);
    for (buffer, got) in [
        ("first-pass depth", depth.len()),
        ("first-pass normal", normal.len()),
    ] {
        if got != w * h {
            return Err(RenderError::BufferSize {
                buffer,
                got,
                expected: w * h,
                width,
                height,
            });
        }
    }
    let cos_max = thresholds.normal_deg.to_radians().cos();
    let differ = |a: usize, b: usize| {
        let (da, db) = (depth[a] as f64, depth[b] as f64);
        match (da.is_finite(), db.is_finite()) {
            (false, false) => false,
            (true, false) | (false, true) => true,
            (true, true) => {
                let (na, nb) = (normal[a], normal[b]);
                let cos = na[0] as f64 * nb[0] as f64
                    + na[1] as f64 * nb[1] as f64
                    + na[2] as f64 * nb[2] as f64;
                (da - db).abs() > thresholds.relative_depth * da.min(db) || cos < cos_max
            }
        }
    };
    let mut flags = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let here = y * w + x;
            // Each unordered pair is compared once, from the pixel that comes first, and
            // marks both pixels: the edge runs between them.
            for (dx, dy) in [(1isize, 0isize), (-1, 1), (0, 1), (1, 1)] {
                let (nx, ny) = (x as isize + dx, y as isize + dy);
                if nx < 0 || nx >= w as isize || ny >= h as isize {
                    continue;
                }
                let k = ny as usize * w + nx as usize;
                if differ(here, k) {
                    flags[y * w + x] = true;
                    flags[k] = true;
                }
            }
        }
    }
    Ok(flags)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(json: &str) -> Result<Antialias, String> {
        serde_json::from_str(json).map_err(|e| e.to_string())
    }

    #[test]
    fn serde_accepts_1_to_8_and_adaptive() {
        for n in 1..=8 {
            assert_eq!(parse(&n.to_string()), Ok(Antialias::Grid(n)));
        }
        assert_eq!(parse("\"adaptive\""), Ok(Antialias::Adaptive));
        for bad in ["0", "9", "-1", "2.5", "\"fast\"", "null", "[2]"] {
            let err = parse(bad).unwrap_err();
            assert!(
                err.contains("1 to 8") && err.contains("adaptive"),
                "{bad}: {err}"
            );
        }
        assert_eq!(serde_json::to_string(&Antialias::Grid(3)).unwrap(), "3");
        assert_eq!(
            serde_json::to_string(&Antialias::Adaptive).unwrap(),
            "\"adaptive\""
        );
    }

    #[test]
    fn samples_are_stratified_and_deterministic() {
        for n in 1..=MAX_N {
            let p: Vec<_> = sample_positions(5, 7, n).collect();
            assert_eq!(p.len(), (n * n) as usize);
            for (s, [x, y]) in p.iter().enumerate() {
                let (a, b) = (s as u32 % n, s as u32 / n);
                let cell = 1.0 / f64::from(n);
                let (cx, cy) = (x - 5.0, y - 7.0);
                assert!(
                    cx >= f64::from(a) * cell && cx < f64::from(a + 1) * cell,
                    "{n} {s}"
                );
                assert!(
                    cy >= f64::from(b) * cell && cy < f64::from(b + 1) * cell,
                    "{n} {s}"
                );
            }
            assert_eq!(p, sample_positions(5, 7, n).collect::<Vec<_>>());
        }
        assert_eq!(
            sample_positions(3, 4, 1).collect::<Vec<_>>(),
            vec![[3.5, 4.5]]
        );
        // Jitter differs between pixels (it is not one fixed pattern).
        let a: Vec<_> = sample_positions(0, 0, 2).collect();
        let b: Vec<_> = sample_positions(1, 0, 2)
            .map(|[x, y]| [x - 1.0, y])
            .collect();
        assert_ne!(a, b);
    }

    /// A first-pass pixel: depth (+inf for a miss) and normal.
    type Centre = (f32, [f32; 3]);

    fn miss() -> Centre {
        (f32::INFINITY, [0.0; 3])
    }

    fn hit(depth: f32, normal: [f32; 3]) -> Centre {
        (depth, normal)
    }

    fn flagged(w: u32, h: u32, first: &[Centre]) -> Vec<usize> {
        let depth: Vec<f32> = first.iter().map(|c| c.0).collect();
        let normal: Vec<[f32; 3]> = first.iter().map(|c| c.1).collect();
        let f = needs_refinement(w, h, &depth, &normal, &EdgeThresholds::default()).unwrap();
        f.iter()
            .enumerate()
            .filter(|(_, &b)| b)
            .map(|(k, _)| k)
            .collect()
    }

    #[test]
    fn uniform_images_need_nothing() {
        assert!(flagged(4, 3, &[miss(); 12]).is_empty());
        assert!(flagged(4, 3, &[hit(10.0, [0.0, 0.0, 1.0]); 12]).is_empty());
    }

    #[test]
    fn silhouette_depth_jump_and_crease_are_found() {
        let z = [0.0, 0.0, 1.0];
        // A single hit in the middle of a 3×3 miss image flags all nine pixels.
        let mut first = vec![miss(); 9];
        first[4] = hit(10.0, z);
        assert_eq!(flagged(3, 3, &first), (0..9).collect::<Vec<_>>());
        // A hit in a corner flags its 2×2 block (diagonal neighbours included).
        let mut first = vec![miss(); 9];
        first[0] = hit(10.0, z);
        assert_eq!(flagged(3, 3, &first), vec![0, 1, 3, 4]);
        // Depth: 1 % is smooth, 5 % is an edge (threshold 2 %).
        let row = |d: f32| vec![hit(10.0, z), hit(d, z)];
        assert!(flagged(2, 1, &row(10.1)).is_empty());
        assert_eq!(flagged(2, 1, &row(10.5)), vec![0, 1]);
        // Normals: 10° is smooth, 30° is a crease (threshold 20°).
        let tilt = |deg: f32| {
            let a = deg.to_radians();
            vec![hit(10.0, z), hit(10.0, [a.sin(), 0.0, a.cos()])]
        };
        assert!(flagged(2, 1, &tilt(10.0)).is_empty());
        assert_eq!(flagged(2, 1, &tilt(30.0)), vec![0, 1]);
    }

    #[test]
    fn wrong_buffer_size_is_an_error() {
        let normal = [[0.0f32; 3]; 9];
        let err = needs_refinement(
            3,
            3,
            &[f32::INFINITY; 8],
            &normal,
            &EdgeThresholds::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("8 entries") && err.contains("expected 9"),
            "{err}"
        );
    }
}
