//! `animation.png`: a job's colour frames as one animated PNG (APNG), looping forever,
//! every frame shown for `FRAME_DELAY` seconds (10 frames a second: a turntable of 36
//! views turns once in 3.6 s). A viewer without APNG shows frame 0.

use super::{Frame, RenderError};

/// Seconds each frame is shown, as numerator and denominator.
pub const FRAME_DELAY: (u16, u16) = (1, 10);

fn png_error(e: png::EncodingError) -> RenderError {
    RenderError::Png(e.to_string())
}

/// The APNG of `frames` (all of one size, at least one), RGB8.
pub fn apng_bytes(frames: &[Frame], delay: (u16, u16)) -> Result<Vec<u8>, RenderError> {
    let first = frames
        .first()
        .ok_or_else(|| RenderError::Png("an animation needs at least one frame".into()))?;
    let (width, height) = (first.width, first.height);
    let count = u32::try_from(frames.len())
        .map_err(|_| RenderError::Png(format!("{} frames are too many", frames.len())))?;
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_animated(count, 0).map_err(png_error)?;
    encoder
        .set_frame_delay(delay.0, delay.1)
        .map_err(png_error)?;
    let mut writer = encoder.write_header().map_err(png_error)?;
    for frame in frames {
        frame.check()?;
        if (frame.width, frame.height) != (width, height) {
            return Err(RenderError::Png(format!(
                "the frames of an animation share one size: {width}×{height}, got {}×{}",
                frame.width, frame.height
            )));
        }
        let flat: Vec<u8> = frame.color.iter().flatten().copied().collect();
        writer.write_image_data(&flat).map_err(png_error)?;
    }
    writer.finish().map_err(png_error)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(shade: u8) -> Frame {
        Frame::new(5, 3, [shade, 0, 255 - shade], false, false).unwrap()
    }

    #[test]
    fn every_frame_decodes_in_order_with_its_delay() {
        let frames: Vec<Frame> = (0..3).map(|k| frame(k * 100)).collect();
        let bytes = apng_bytes(&frames, FRAME_DELAY).unwrap();
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let control = reader.info().animation_control.unwrap();
        assert_eq!((control.num_frames, control.num_plays), (3, 0));
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        for k in 0..3u8 {
            let info = reader.next_frame(&mut buf).unwrap();
            assert_eq!((info.width, info.height), (5, 3));
            assert_eq!(buf[..3], [k * 100, 0, 255 - k * 100]);
            let fc = reader.info().frame_control.unwrap();
            assert_eq!((fc.delay_num, fc.delay_den), FRAME_DELAY);
        }
    }

    #[test]
    fn frames_of_different_sizes_or_none_are_refused() {
        assert!(apng_bytes(&[], FRAME_DELAY).is_err());
        let other = Frame::new(4, 3, [0; 3], false, false).unwrap();
        let err = apng_bytes(&[frame(0), other], FRAME_DELAY).unwrap_err();
        assert!(err.to_string().contains("5×3"), "{err}");
    }
}
