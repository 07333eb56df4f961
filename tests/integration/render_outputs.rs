//! Frames written to a directory and read back: the PNG with the image crate, the .npy
//! files with a small independent reader of the NPY 1.0 format.

use std::fs;
use std::path::PathBuf;

use latticeray::render::outputs::{DEPTH_FILE, IMAGE_FILE, NORMAL_FILE};
use latticeray::render::Frame;

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("latticeray-{tag}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// Parse an .npy file: (shape, float32 values), insisting on the exact layout we promise.
fn read_npy_f32(bytes: &[u8]) -> (Vec<usize>, Vec<f32>) {
    assert_eq!(&bytes[..6], b"\x93NUMPY", "magic");
    assert_eq!(&bytes[6..8], &[1, 0], "version 1.0");
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let start = 10 + header_len;
    assert_eq!(start % 64, 0, "data aligned to 64 bytes");
    let header = std::str::from_utf8(&bytes[10..start]).unwrap();
    assert!(header.ends_with('\n'));
    let dict = header.trim_end();
    assert!(dict.starts_with('{') && dict.ends_with('}'), "{dict}");
    assert!(dict.contains("'descr': '<f4'"), "{dict}");
    assert!(dict.contains("'fortran_order': False"), "{dict}");
    let open = dict.find("'shape': (").unwrap() + "'shape': (".len();
    let close = open + dict[open..].find(')').unwrap();
    let shape: Vec<usize> = dict[open..close]
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().unwrap())
        .collect();
    let data: Vec<f32> = bytes[start..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    assert_eq!(data.len() * 4, bytes.len() - start, "no trailing bytes");
    assert_eq!(data.len(), shape.iter().product::<usize>());
    (shape, data)
}

/// A 5×3 frame with a distinct colour, depth and normal per pixel, and misses in row 1.
fn sample_frame() -> Frame {
    let (w, h) = (5u32, 3u32);
    let mut f = Frame::new(w, h, [10, 20, 30], true, true).unwrap();
    for j in 0..h {
        for i in 0..w {
            let colour = [(i * 50) as u8, (j * 100) as u8, 255 - i as u8];
            let hit = (j != 1).then(|| {
                let d = 1.25 + i as f32 + 10.0 * j as f32;
                (d, [i as f32 / 8.0, -(j as f32) / 4.0, 0.5])
            });
            f.set(i, j, colour, hit).unwrap();
        }
    }
    f
}

#[test]
fn written_files_read_back_exactly() {
    let dir = scratch("outputs");
    let frame = sample_frame();
    let written = frame.write_to_dir(&dir).unwrap();
    assert_eq!(
        written,
        vec![
            dir.join(IMAGE_FILE),
            dir.join(DEPTH_FILE),
            dir.join(NORMAL_FILE)
        ]
    );

    let png = image::load_from_memory_with_format(
        &fs::read(dir.join(IMAGE_FILE)).unwrap(),
        image::ImageFormat::Png,
    )
    .unwrap();
    assert_eq!(png.color(), image::ColorType::Rgb8);
    let rgb = png.to_rgb8();
    assert_eq!((rgb.width(), rgb.height()), (5, 3));
    for j in 0..3 {
        for i in 0..5 {
            assert_eq!(rgb.get_pixel(i, j).0, frame.color[(j * 5 + i) as usize]);
        }
    }

    let (shape, depth) = read_npy_f32(&fs::read(dir.join(DEPTH_FILE)).unwrap());
    assert_eq!(shape, vec![3, 5], "(H, W)");
    assert_eq!(&depth, frame.depth.as_ref().unwrap());
    assert_eq!(depth[5 + 2], f32::INFINITY, "a miss is +inf");
    assert_eq!(depth[2 * 5 + 4], 25.25, "row-major, row 0 at the top");

    let (shape, normal) = read_npy_f32(&fs::read(dir.join(NORMAL_FILE)).unwrap());
    assert_eq!(shape, vec![3, 5, 3], "(H, W, 3)");
    let expected: Vec<f32> = frame
        .normal
        .as_ref()
        .unwrap()
        .iter()
        .flatten()
        .copied()
        .collect();
    assert_eq!(normal, expected);
    assert_eq!(&normal[(5 + 3) * 3..(5 + 4) * 3], &[0.0; 3], "a miss is 0");
    assert_eq!(&normal[(2 * 5 + 4) * 3..], &[0.5, -0.5, 0.5]);

    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn only_the_buffers_present_are_written() {
    let dir = scratch("outputs-colour-only");
    let mut frame = sample_frame();
    frame.depth = None;
    frame.normal = None;
    assert_eq!(
        frame.write_to_dir(&dir).unwrap(),
        vec![dir.join(IMAGE_FILE)]
    );
    let names: Vec<_> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names, vec![IMAGE_FILE.to_string()]);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_frames_and_paths_are_errors() {
    let mut frame = sample_frame();
    frame.color.pop();
    let err = frame
        .write_to_dir(&std::env::temp_dir())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("color buffer has 14 entries, expected 15"),
        "{err}"
    );

    let missing = std::env::temp_dir().join(format!("latticeray-none-{}", std::process::id()));
    let err = sample_frame()
        .write_to_dir(&missing)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("cannot write") && err.contains("image.png"),
        "{err}"
    );
}
