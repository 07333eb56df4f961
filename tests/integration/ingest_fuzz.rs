//! Random bytes fed to every entry point give an error or a volume, never a panic.

use latticeray::volume::ingest::{parse_bytes, parse_nrrd_header, DType, Endian, RawSpec};
use proptest::prelude::*;

fn spec() -> RawSpec {
    RawSpec {
        dims: [2, 2, 2],
        dtype: DType::U8,
        endian: Endian::Little,
        spacing: [1.0; 3],
    }
}

/// Random bytes, sometimes behind a format's magic so the format's parser gets them.
fn inputs() -> impl Strategy<Value = Vec<u8>> {
    let body = prop::collection::vec(any::<u8>(), 0..600);
    (prop::sample::select(vec![0u8, 1, 2, 3, 4, 5, 6]), body).prop_map(|(kind, mut body)| {
        match kind {
            1 => body
                .splice(0..0, b"NRRD0004\n".iter().copied())
                .for_each(drop),
            2 => body.splice(0..0, [0x1f, 0x8b, 8, 0]).for_each(drop),
            3 => {
                body.resize(body.len().max(348), 0);
                body[344..348].copy_from_slice(b"n+1\0");
            }
            4 => body
                .splice(0..0, b"ObjectType = Image\nNDims = 3\n".iter().copied())
                .for_each(drop),
            // A whole MetaImage header, so that the zlib decoder gets the random bytes.
            5 => body
                .splice(
                    0..0,
                    b"NDims = 3\nDimSize = 2 2 2\nElementType = MET_SHORT\n\
                      CompressedData = True\nElementDataFile = LOCAL\n"
                        .iter()
                        .copied(),
                )
                .for_each(drop),
            // A VTK image data file whose compressed array is the random bytes.
            6 => body
                .splice(
                    0..0,
                    b"<VTKFile type=\"ImageData\" compressor=\"vtkZLibDataCompressor\">\
                      <ImageData WholeExtent=\"0 1 0 1 0 1\"><Piece><PointData>\
                      <DataArray type=\"Int16\" format=\"appended\" offset=\"0\"/>\
                      </PointData></Piece></ImageData><AppendedData encoding=\"raw\">_"
                        .iter()
                        .copied(),
                )
                .for_each(drop),
            _ => {}
        }
        body
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1024))]

    #[test]
    fn parse_bytes_never_panics(bytes in inputs()) {
        let _ = parse_bytes(&bytes, None);
        let _ = parse_bytes(&bytes, Some(&spec()));
    }

    #[test]
    fn nrrd_header_parser_never_panics(bytes in inputs()) {
        let _ = parse_nrrd_header(&bytes);
    }
}
