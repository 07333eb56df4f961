//! The rendered frame and its files: `image.png` (RGB8), `depth.npy` (float32 (H, W),
//! +inf where nothing was hit) and `normal.npy` (float32 (H, W, 3), 0 where nothing was
//! hit). Every file is written atomically.

use std::path::{Path, PathBuf};

use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder};

use super::atomic::write_atomic;
use super::npy;
use super::RenderError;

pub const IMAGE_FILE: &str = "image.png";
pub const DEPTH_FILE: &str = "depth.npy";
pub const NORMAL_FILE: &str = "normal.npy";

/// `file` (`image.png`, …) numbered as frame `k` of several views: `image_0003.png`.
pub fn numbered(file: &str, k: usize) -> String {
    match file.rsplit_once('.') {
        Some((stem, ext)) => format!("{stem}_{k:04}.{ext}"),
        None => format!("{file}_{k:04}"),
    }
}

/// One rendered image and, when asked, the depth and normal of the centre ray of every
/// pixel. Buffers are row-major, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub color: Vec<[u8; 3]>,
    pub depth: Option<Vec<f32>>,
    pub normal: Option<Vec<[f32; 3]>>,
}

impl Frame {
    /// A frame of `background` with every depth +inf and every normal 0 (all misses).
    pub fn new(
        width: u32,
        height: u32,
        background: [u8; 3],
        with_depth: bool,
        with_normal: bool,
    ) -> Result<Self, RenderError> {
        if width == 0 || height == 0 {
            return Err(RenderError::EmptyImage { width, height });
        }
        let n = width as usize * height as usize;
        Ok(Frame {
            width,
            height,
            color: vec![background; n],
            depth: with_depth.then(|| vec![f32::INFINITY; n]),
            normal: with_normal.then(|| vec![[0.0; 3]; n]),
        })
    }

    /// Store pixel (i, j): its colour, and the depth and normal of its centre ray's hit
    /// (`None` for a miss: depth +inf and normal 0).
    pub fn set(
        &mut self,
        i: u32,
        j: u32,
        color: [u8; 3],
        hit: Option<(f32, [f32; 3])>,
    ) -> Result<(), RenderError> {
        if i >= self.width || j >= self.height {
            return Err(RenderError::PixelOutside {
                i,
                j,
                width: self.width,
                height: self.height,
            });
        }
        let k = j as usize * self.width as usize + i as usize;
        self.color[k] = color;
        if let Some(depth) = &mut self.depth {
            depth[k] = hit.map_or(f32::INFINITY, |(d, _)| d);
        }
        if let Some(normal) = &mut self.normal {
            normal[k] = hit.map_or([0.0; 3], |(_, n)| n);
        }
        Ok(())
    }

    /// Every buffer has W·H entries (the fields are public, so this is checked on write).
    pub fn check(&self) -> Result<(), RenderError> {
        if self.width == 0 || self.height == 0 {
            return Err(RenderError::EmptyImage {
                width: self.width,
                height: self.height,
            });
        }
        let expected = self.width as usize * self.height as usize;
        let sizes = [
            ("color", Some(self.color.len())),
            ("depth", self.depth.as_ref().map(Vec::len)),
            ("normal", self.normal.as_ref().map(Vec::len)),
        ];
        for (buffer, got) in sizes {
            if let Some(got) = got.filter(|&g| g != expected) {
                return Err(RenderError::BufferSize {
                    buffer,
                    got,
                    expected,
                    width: self.width,
                    height: self.height,
                });
            }
        }
        Ok(())
    }

    /// The PNG (RGB8) bytes of the colour buffer.
    pub fn png_bytes(&self) -> Result<Vec<u8>, RenderError> {
        self.check()?;
        let flat: Vec<u8> = self.color.iter().flatten().copied().collect();
        let mut out = Vec::new();
        PngEncoder::new(&mut out)
            .write_image(&flat, self.width, self.height, ExtendedColorType::Rgb8)
            .map_err(|e| RenderError::Png(e.to_string()))?;
        Ok(out)
    }

    /// The `depth.npy` bytes, if the frame has depth.
    pub fn depth_npy(&self) -> Result<Option<Vec<u8>>, RenderError> {
        self.check()?;
        let shape = [self.height as usize, self.width as usize];
        Ok(self.depth.as_ref().map(|d| npy::encode_f32(&shape, d)))
    }

    /// The `normal.npy` bytes, if the frame has normals.
    pub fn normal_npy(&self) -> Result<Option<Vec<u8>>, RenderError> {
        self.check()?;
        let shape = [self.height as usize, self.width as usize, 3];
        Ok(self.normal.as_ref().map(|n| {
            let flat: Vec<f32> = n.iter().flatten().copied().collect();
            npy::encode_f32(&shape, &flat)
        }))
    }

    /// Write `image.png`, and `depth.npy` / `normal.npy` when the frame has them, into
    /// `dir` (which must exist). Returns the paths written.
    pub fn write_to_dir(&self, dir: &Path) -> Result<Vec<PathBuf>, RenderError> {
        self.check()?;
        let mut written = Vec::new();
        let png_path = dir.join(IMAGE_FILE);
        write_atomic(&png_path, &self.png_bytes()?)?;
        written.push(png_path);
        for (name, bytes) in [
            (DEPTH_FILE, self.depth_npy()?),
            (NORMAL_FILE, self.normal_npy()?),
        ] {
            if let Some(bytes) = bytes {
                let path = dir.join(name);
                write_atomic(&path, &bytes)?;
                written.push(path);
            }
        }
        Ok(written)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn new_frame_is_all_misses_and_set_stores_hits() {
        let mut f = Frame::new(3, 2, [1, 2, 3], true, true).unwrap();
        assert!(f
            .depth
            .as_ref()
            .unwrap()
            .iter()
            .all(|d| *d == f32::INFINITY));
        f.set(2, 1, [9, 9, 9], Some((4.5, [0.0, 1.0, 0.0])))
            .unwrap();
        assert_eq!(f.color[5], [9, 9, 9]);
        assert_eq!(f.depth.as_ref().unwrap()[5], 4.5);
        assert_eq!(f.normal.as_ref().unwrap()[5], [0.0, 1.0, 0.0]);
        f.set(2, 1, [0, 0, 0], None).unwrap();
        assert_eq!(f.depth.as_ref().unwrap()[5], f32::INFINITY);
        assert_eq!(f.normal.as_ref().unwrap()[5], [0.0; 3]);
        assert!(f
            .set(3, 0, [0; 3], None)
            .unwrap_err()
            .to_string()
            .contains("outside"));
        assert!(Frame::new(0, 2, [0; 3], false, false).is_err());
    }

    #[test]
    fn mismatched_buffers_are_rejected() {
        let mut f = Frame::new(2, 2, [0; 3], true, false).unwrap();
        f.depth.as_mut().unwrap().pop();
        let err = f.depth_npy().unwrap_err().to_string();
        assert!(
            err.contains("depth buffer has 3 entries, expected 4"),
            "{err}"
        );
    }
}
