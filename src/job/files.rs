//! The files of a finished job, by the names CONTRACT.md gives them: each frame's
//! `image.png` and asked buffers (numbered `image_0000.png`, … in a job of several views),
//! and `animation.png` when asked. The command line writes them into its directory and
//! the server stores them as the job's blobs, so both name them alike.

use crate::render::animation::{apng_bytes, FRAME_DELAY};
use crate::render::outputs::{numbered, DEPTH_FILE, IMAGE_FILE, NORMAL_FILE};
use crate::render::RenderError;

use super::JobOutput;

/// Where `put_files` hands each file, by name; an error stops it.
pub type PutFile<'a> = &'a mut dyn FnMut(&str, &[u8]) -> Result<(), String>;

/// The animated PNG of a job's colour frames.
pub const ANIMATION_FILE: &str = "animation.png";

/// The name of `file` (`image.png`, `depth.npy`, `normal.npy`) for frame `k` of a job
/// whose frames are numbered or not.
pub fn frame_file(file: &str, k: usize, numbered_frames: bool) -> String {
    if numbered_frames {
        numbered(file, k)
    } else {
        file.to_string()
    }
}

impl JobOutput {
    /// Hands every file but `stats.json` to `put`, by name, frame by frame and then the
    /// animation, encoding each only when it is put; the first error (of an encoding or
    /// of `put`) stops it.
    pub fn put_files(&self, put: PutFile<'_>) -> Result<(), String> {
        let text = |e: RenderError| e.to_string();
        for (k, frame) in self.frames.iter().enumerate() {
            let png = frame.png_bytes().map_err(text)?;
            put(&frame_file(IMAGE_FILE, k, self.numbered), &png)?;
            if let Some(depth) = frame.depth_npy().map_err(text)? {
                put(&frame_file(DEPTH_FILE, k, self.numbered), &depth)?;
            }
            if let Some(normal) = frame.normal_npy().map_err(text)? {
                put(&frame_file(NORMAL_FILE, k, self.numbered), &normal)?;
            }
        }
        if self.animation {
            put(
                ANIMATION_FILE,
                &apng_bytes(&self.frames, FRAME_DELAY).map_err(text)?,
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_of_several_views_are_numbered_with_four_digits() {
        assert_eq!(frame_file(IMAGE_FILE, 0, false), "image.png");
        assert_eq!(frame_file(IMAGE_FILE, 0, true), "image_0000.png");
        assert_eq!(frame_file(DEPTH_FILE, 7, true), "depth_0007.npy");
        assert_eq!(frame_file(NORMAL_FILE, 359, true), "normal_0359.npy");
    }
}
