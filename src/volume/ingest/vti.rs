//! VTK XML image data (`.vti`): one `<ImageData>` piece whose point data holds one scalar
//! array (the one `PointData`'s `Scalars` attribute names, else its first), written as
//! `ascii`, inline `binary` (base64) or `appended` (`raw` or `base64`), uncompressed or
//! zlib-compressed (`vtkZLibDataCompressor`), with UInt32 or UInt64 headers.
//!
//! Sample (i, j, k) of the extent sits at `Origin + Direction · (i·sx, j·sy, k·sz)`. A
//! VTK file names no anatomical space, so those coordinates are taken as the scanner's
//! RAS millimetres (`to_scanner`).

use std::io::{self, Read};

use super::gzip::Inflate;
use super::sample::{self, DType, Endian, Scale};
use super::scanner::{self, NrrdSpace};
use crate::volume::{CubicVolume, VolumeError};

const TYPES: &str = "Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64";

fn bad(message: impl Into<String>) -> VolumeError {
    VolumeError::Vti(message.into())
}

/// Whether `prefix` (the first bytes of some data) is a VTK XML file.
pub(crate) fn has_magic(prefix: &[u8]) -> bool {
    let text = String::from_utf8_lossy(&prefix[..prefix.len().min(4096)]);
    let start = text.trim_start_matches('\u{feff}').trim_start();
    (start.starts_with("<?xml") || start.starts_with("<VTKFile")) && text.contains("<VTKFile")
}

/// Bytes a file of `max_samples` samples may take: 8-byte samples in base64, or ASCII
/// numbers of up to 32 characters, and the XML around them.
fn max_file_bytes(max_samples: u64) -> u64 {
    max_samples.saturating_mul(32).saturating_add(1 << 20)
}

/// A `.vti` volume from a stream named `name` in messages, read whole (capped by what a
/// volume of `max_samples` samples may take) and refused past `max_samples` from its
/// extent, before any sample is decoded.
pub(crate) fn read_vti_from<R: Read>(
    reader: R,
    name: &str,
    max_samples: u64,
) -> Result<CubicVolume, VolumeError> {
    let cap = max_file_bytes(max_samples);
    let bytes = sample::read_at_most(reader, cap, name)?.ok_or_else(|| {
        bad(format!(
            "{name} holds more than {cap} bytes, more than a volume of {max_samples} samples takes"
        ))
    })?;
    parse(&bytes, max_samples)
}

/// One start tag: its attributes and where it ends (the byte after its `>`).
struct Tag {
    attrs: Vec<(String, String)>,
    end: usize,
}

impl Tag {
    fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// The first start tag `<name …>` in `xml` from byte `from`.
fn find_tag(xml: &str, from: usize, name: &str) -> Result<Option<Tag>, VolumeError> {
    let open = format!("<{name}");
    let mut at = from;
    while let Some(found) = xml[at..].find(&open) {
        let start = at + found + open.len();
        match xml[start..].chars().next() {
            Some(c) if c.is_whitespace() || c == '>' || c == '/' => {
                return parse_attributes(xml, start, name).map(Some)
            }
            _ => at = start,
        }
    }
    Ok(None)
}

/// The attributes `key="value"` (or `'value'`) from `start` up to the tag's `>`.
fn parse_attributes(xml: &str, start: usize, name: &str) -> Result<Tag, VolumeError> {
    let unclosed = || bad(format!("the <{name}> tag is not closed"));
    let mut attrs = Vec::new();
    let mut rest = &xml[start..];
    loop {
        rest = rest.trim_start();
        if let Some(after) = rest.strip_prefix("/>").or_else(|| rest.strip_prefix('>')) {
            let end = xml.len() - after.len();
            return Ok(Tag { attrs, end });
        }
        let eq = rest.find('=').ok_or_else(unclosed)?;
        let key = rest[..eq].trim().to_string();
        let value = rest[eq + 1..].trim_start();
        let quote = value.chars().next().filter(|q| *q == '"' || *q == '\'');
        let quote = quote
            .ok_or_else(|| bad(format!("the <{name}> attribute {key} has no quoted value")))?;
        let close = value[1..].find(quote).ok_or_else(unclosed)?;
        attrs.push((key, value[1..1 + close].to_string()));
        rest = &value[close + 2..];
    }
}

/// Whitespace-separated numbers of an attribute, exactly `n` of them.
fn numbers<const N: usize>(
    tag: &Tag,
    key: &str,
    what: &str,
) -> Result<Option<[f64; N]>, VolumeError> {
    let Some(text) = tag.attr(key) else {
        return Ok(None);
    };
    let values: Vec<f64> = text
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()
        .map_err(|_| bad(format!("{what} {key}=\"{text}\" is not {N} numbers")))?;
    let values: [f64; N] = values
        .try_into()
        .map_err(|_| bad(format!("{what} {key}=\"{text}\" is not {N} numbers")))?;
    if values.iter().any(|v| !v.is_finite()) {
        return Err(bad(format!("{what} {key}=\"{text}\" must be finite")));
    }
    Ok(Some(values))
}

/// How the arrays' binary blocks are framed (the `<VTKFile>` attributes).
#[derive(Debug, Clone, Copy)]
struct Framing {
    endian: Endian,
    /// Bytes of each header word: 4 (UInt32) or 8 (UInt64).
    word: usize,
    compressed: bool,
}

fn framing(file: &Tag) -> Result<Framing, VolumeError> {
    match file.attr("type") {
        Some("ImageData") => {}
        other => {
            return Err(bad(format!(
                "the file holds VTK {}, expected ImageData",
                other.unwrap_or("data of no type")
            )))
        }
    }
    let endian = match file.attr("byte_order").unwrap_or("LittleEndian") {
        "LittleEndian" => Endian::Little,
        "BigEndian" => Endian::Big,
        other => {
            return Err(bad(format!(
                "byte_order \"{other}\": expected LittleEndian or BigEndian"
            )))
        }
    };
    let word = match file.attr("header_type").unwrap_or("UInt32") {
        "UInt32" => 4,
        "UInt64" => 8,
        other => {
            return Err(bad(format!(
                "header_type \"{other}\": expected UInt32 or UInt64"
            )))
        }
    };
    let compressed = match file.attr("compressor") {
        None | Some("") => false,
        Some("vtkZLibDataCompressor") => true,
        Some(other) => {
            return Err(bad(format!(
                "compressor \"{other}\" is not read: expected none or vtkZLibDataCompressor"
            )))
        }
    };
    Ok(Framing {
        endian,
        word,
        compressed,
    })
}

fn dtype(array: &Tag) -> Result<DType, VolumeError> {
    Ok(match array.attr("type").unwrap_or("") {
        "Int8" | "Char" => DType::I8,
        "UInt8" | "UnsignedChar" => DType::U8,
        "Int16" => DType::I16,
        "UInt16" => DType::U16,
        "Int32" => DType::I32,
        "UInt32" => DType::U32,
        "Float32" => DType::F32,
        "Float64" => DType::F64,
        other => {
            return Err(bad(format!(
                "the DataArray's type \"{other}\" is not read: expected one of {TYPES}"
            )))
        }
    })
}

fn parse(bytes: &[u8], max_samples: u64) -> Result<CubicVolume, VolumeError> {
    let appended = find_bytes(bytes, b"<AppendedData");
    let xml = std::str::from_utf8(&bytes[..appended.unwrap_or(bytes.len())])
        .map_err(|_| bad("the XML is not UTF-8 text"))?;
    let file = find_tag(xml, 0, "VTKFile")?.ok_or_else(|| bad("no <VTKFile> element"))?;
    let framing = framing(&file)?;
    let image =
        find_tag(xml, file.end, "ImageData")?.ok_or_else(|| bad("no <ImageData> element"))?;
    let extent = numbers::<6>(&image, "WholeExtent", "ImageData")?
        .ok_or_else(|| bad("ImageData has no WholeExtent"))?;
    let origin = numbers::<3>(&image, "Origin", "ImageData")?.unwrap_or([0.0; 3]);
    let spacing = numbers::<3>(&image, "Spacing", "ImageData")?.unwrap_or([1.0; 3]);
    let direction = numbers::<9>(&image, "Direction", "ImageData")?
        .unwrap_or([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    sample::check_spacing(spacing)?;
    let dims = dims_of(extent)?;
    let piece = find_tag(xml, image.end, "Piece")?.ok_or_else(|| bad("no <Piece> element"))?;
    if let Some(piece_extent) = numbers::<6>(&piece, "Extent", "Piece")? {
        if piece_extent != extent {
            return Err(bad(format!(
                "the piece's extent {piece_extent:?} is not the whole extent {extent:?}: \
                 only single-piece files are read"
            )));
        }
    }
    let (array, content) = scalar_array(xml, piece.end)?;
    let dtype = dtype(&array)?;
    let components = array.attr("NumberOfComponents").unwrap_or("1");
    if components != "1" {
        return Err(bad(format!(
            "the scalar array has {components} components: expected 1"
        )));
    }
    let count = sample::sample_count(dims, 1)?;
    sample::check_decoded(count, dtype, max_samples)?;
    let expected = count as u64 * dtype.size() as u64;
    let data = match array.attr("format").unwrap_or("ascii") {
        "ascii" => ascii_samples(content, count)?,
        "binary" => {
            let bytes = framed(Base64::new(content.as_bytes()), framing, expected)?;
            decoded(&bytes, count, dtype, framing.endian)?
        }
        "appended" => {
            let at = appended.ok_or_else(|| bad("an appended array, but no <AppendedData>"))?;
            let bytes = appended_bytes(bytes, at, &array, framing, expected)?;
            decoded(&bytes, count, dtype, framing.endian)?
        }
        other => {
            return Err(bad(format!(
                "DataArray format \"{other}\": expected ascii, binary or appended"
            )))
        }
    };
    let axis = |a: usize| [0, 1, 2].map(|r| direction[3 * r + a] * spacing[a]);
    let steps = [axis(0), axis(1), axis(2)];
    let first =
        [0, 1, 2].map(|r| origin[r] + (0..3).map(|a| steps[a][r] * extent[2 * a]).sum::<f64>());
    let to_scanner = scanner::index_steps_to_scanner(NrrdSpace::Ras, &steps, first)?;
    let volume = sample::finite_volume(dims, spacing, data)?;
    Ok(CubicVolume {
        to_scanner,
        ..volume
    })
}

fn find_bytes(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

fn dims_of(extent: [f64; 6]) -> Result<[usize; 3], VolumeError> {
    let mut dims = [0; 3];
    for a in 0..3 {
        let (lo, hi) = (extent[2 * a], extent[2 * a + 1]);
        if lo.fract() != 0.0 || hi.fract() != 0.0 || hi < lo || hi - lo >= u32::MAX as f64 {
            return Err(bad(format!(
                "WholeExtent {extent:?}: expected integer pairs lo ≤ hi on every axis"
            )));
        }
        dims[a] = (hi - lo) as usize + 1;
    }
    Ok(dims)
}

/// The point data's scalar array and its element content (up to `</DataArray>`).
fn scalar_array(xml: &str, from: usize) -> Result<(Tag, &str), VolumeError> {
    let point_data = find_tag(xml, from, "PointData")?
        .ok_or_else(|| bad("the piece has no <PointData>: cell data is not read"))?;
    let end = xml[point_data.end..]
        .find("</PointData>")
        .map_or(point_data.end, |e| point_data.end + e);
    let wanted = point_data.attr("Scalars").map(str::to_string);
    let mut at = point_data.end;
    let mut first = None;
    while let Some(array) = find_tag(xml, at, "DataArray")?.filter(|t| t.end <= end) {
        let close = xml[array.end..]
            .find("</DataArray>")
            .map_or(array.end, |e| array.end + e);
        at = close.max(array.end);
        let content = &xml[array.end..close];
        let matches = wanted
            .as_deref()
            .is_some_and(|w| array.attr("Name") == Some(w));
        if matches {
            return Ok((array, content));
        }
        first.get_or_insert((array, content));
    }
    first.ok_or_else(|| bad("the point data holds no DataArray"))
}

fn ascii_samples(content: &str, count: usize) -> Result<Vec<f32>, VolumeError> {
    let mut data = Vec::with_capacity(count.min(1 << 20));
    for word in content.split_whitespace() {
        if data.len() == count {
            return Err(bad(format!(
                "the ascii array holds more than {count} values"
            )));
        }
        let v: f64 = word.parse().map_err(|_| {
            bad(format!(
                "the ascii array's value \"{word}\" is not a number"
            ))
        })?;
        data.push(v as f32);
    }
    if data.len() != count {
        return Err(bad(format!(
            "the ascii array holds {} values, expected {count} (the extent's samples)",
            data.len()
        )));
    }
    Ok(data)
}

fn decoded(
    bytes: &[u8],
    count: usize,
    dtype: DType,
    endian: Endian,
) -> Result<Vec<f32>, VolumeError> {
    sample::read_samples(bytes, count, dtype, endian, Scale::IDENTITY)
        .map(|d| d.data)
        .map_err(|f| sample::failure("the VTK array", f))
}

/// The bytes of an appended array: `offset` counts from the byte after the `_` that opens
/// the appended data (bytes when `raw`, base64 characters when `base64`).
fn appended_bytes(
    bytes: &[u8],
    at: usize,
    array: &Tag,
    framing: Framing,
    expected: u64,
) -> Result<Vec<u8>, VolumeError> {
    let head = std::str::from_utf8(&bytes[at..bytes.len().min(at + 4096)])
        .or_else(|e| std::str::from_utf8(&bytes[at..at + e.valid_up_to()]))
        .unwrap_or("");
    let tag = find_tag(head, 0, "AppendedData")?
        .ok_or_else(|| bad("the <AppendedData> tag is not closed"))?;
    let after = &bytes[at + tag.end..];
    let skip = after.iter().take_while(|b| b.is_ascii_whitespace()).count();
    let data = after[skip..]
        .strip_prefix(b"_")
        .ok_or_else(|| bad("the appended data does not start with '_'"))?;
    let offset: usize = array
        .attr("offset")
        .unwrap_or("0")
        .trim()
        .parse()
        .map_err(|_| bad("the appended DataArray's offset is not a byte count"))?;
    let from = data.get(offset..).ok_or_else(|| {
        bad(format!(
            "the appended array's offset {offset} is past the data"
        ))
    })?;
    match tag.attr("encoding").unwrap_or("raw") {
        "raw" => framed(from, framing, expected),
        "base64" => framed(Base64::new(from), framing, expected),
        other => Err(bad(format!(
            "appended data encoding \"{other}\": expected raw or base64"
        ))),
    }
}

/// Reads one header word.
fn word<R: Read>(reader: &mut R, framing: Framing) -> Result<u64, VolumeError> {
    let mut b = [0u8; 8];
    let got = sample::fill(reader, &mut b[..framing.word]).map_err(short)?;
    if got < framing.word {
        return Err(bad("the array's block header is cut short"));
    }
    // A 4-byte word is widened in place: its high bytes stay 0 on the side the order
    // reads last.
    if framing.word == 4 && framing.endian == Endian::Big {
        b.copy_within(0..4, 4);
        b[..4].fill(0);
    }
    Ok(match framing.endian {
        Endian::Little => u64::from_le_bytes(b),
        Endian::Big => u64::from_be_bytes(b),
    })
}

fn short(e: io::Error) -> VolumeError {
    bad(format!("the array's data cannot be read: {e}"))
}

/// Exactly `n` bytes from `reader`.
fn take_exactly<R: Read>(reader: &mut R, n: u64, what: &str) -> Result<Vec<u8>, VolumeError> {
    let mut out = Vec::new();
    reader.take(n).read_to_end(&mut out).map_err(short)?;
    if (out.len() as u64) < n {
        return Err(bad(format!(
            "{what} holds {} bytes, its header says {n}",
            out.len()
        )));
    }
    Ok(out)
}

/// The `expected` bytes of one array after its header: `[bytes][data]` uncompressed,
/// `[blocks][block size][last block size][compressed sizes…][zlib blocks]` compressed.
fn framed<R: Read>(mut reader: R, framing: Framing, expected: u64) -> Result<Vec<u8>, VolumeError> {
    if !framing.compressed {
        let n = word(&mut reader, framing)?;
        if n != expected {
            return Err(bad(format!(
                "the array's header says {n} bytes, the extent and type need {expected}"
            )));
        }
        return take_exactly(&mut reader, n, "the array");
    }
    let blocks = word(&mut reader, framing)?;
    let block = word(&mut reader, framing)?;
    let last = word(&mut reader, framing)?;
    let last = if last == 0 { block } else { last };
    let total = match blocks {
        0 => Some(0),
        n => (n - 1).checked_mul(block).and_then(|t| t.checked_add(last)),
    }
    .filter(|t| *t == expected && (blocks == 0 || last <= block))
    .ok_or_else(|| {
        bad(format!(
            "the compressed array's header ({blocks} blocks of {block} bytes, the last {last}) \
             does not make the {expected} bytes the extent and type need"
        ))
    })?;
    let sizes = (0..blocks)
        .map(|_| word(&mut reader, framing))
        .collect::<Result<Vec<_>, _>>()?;
    let mut out = Vec::with_capacity(total.min(1 << 26) as usize);
    for (k, size) in sizes.iter().enumerate() {
        let want = if k as u64 + 1 == blocks { last } else { block };
        let compressed = take_exactly(&mut reader, *size, "a compressed block")?;
        let before = out.len();
        Inflate::new(compressed.as_slice())
            .take(want + 1)
            .read_to_end(&mut out)
            .map_err(|e| bad(format!("compressed block {k} cannot be inflated: {e}")))?;
        if (out.len() - before) as u64 != want {
            return Err(bad(format!(
                "compressed block {k} inflates to {} bytes, expected {want}",
                out.len() - before
            )));
        }
    }
    Ok(out)
}

/// Base64 characters as bytes, whitespace skipped. Padding ends one encoded chunk and the
/// next may follow, as VTK encodes a header and its data apart.
struct Base64<'a> {
    chars: &'a [u8],
    at: usize,
    pending: [u8; 3],
    pending_len: usize,
    pending_at: usize,
}

impl<'a> Base64<'a> {
    fn new(chars: &'a [u8]) -> Self {
        Base64 {
            chars,
            at: 0,
            pending: [0; 3],
            pending_len: 0,
            pending_at: 0,
        }
    }

    fn sextet(c: u8) -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    }

    /// Decodes the next group of four characters into `pending`; false at the end.
    fn next_group(&mut self) -> io::Result<bool> {
        let mut group = [0u8; 4];
        let mut n = 0;
        while n < 4 {
            let Some(&c) = self.chars.get(self.at) else {
                break;
            };
            self.at += 1;
            if !c.is_ascii_whitespace() {
                group[n] = c;
                n += 1;
            }
        }
        if n == 0 {
            return Ok(false);
        }
        let invalid = || io::Error::new(io::ErrorKind::InvalidData, "not base64");
        if n < 4 {
            return Err(invalid());
        }
        let pad = group.iter().rev().take_while(|c| **c == b'=').count();
        if pad > 2 {
            return Err(invalid());
        }
        let mut bits = 0u32;
        for &c in &group[..4 - pad] {
            bits = bits << 6 | Base64::sextet(c).ok_or_else(invalid)?;
        }
        bits <<= 6 * pad as u32;
        self.pending = [(bits >> 16) as u8, (bits >> 8) as u8, bits as u8];
        self.pending_len = 3 - pad;
        self.pending_at = 0;
        Ok(true)
    }
}

impl Read for Base64<'_> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let mut written = 0;
        while written < buf.len() {
            if self.pending_at == self.pending_len && !self.next_group()? {
                break;
            }
            let n = (self.pending_len - self.pending_at).min(buf.len() - written);
            buf[written..written + n]
                .copy_from_slice(&self.pending[self.pending_at..self.pending_at + n]);
            self.pending_at += n;
            written += n;
        }
        Ok(written)
    }
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use flate2::write::ZlibEncoder;

    use super::*;

    const DIMS: [usize; 3] = [3, 2, 2];

    fn values() -> Vec<f32> {
        (0..12).map(|v| v as f32 * 0.5 - 1.0).collect()
    }

    fn base64(bytes: &[u8]) -> String {
        const ABC: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut out = String::new();
        for chunk in bytes.chunks(3) {
            let b = [0, 1, 2].map(|k| *chunk.get(k).unwrap_or(&0) as u32);
            let bits = b[0] << 16 | b[1] << 8 | b[2];
            for k in 0..4 {
                if k <= chunk.len() {
                    out.push(ABC[(bits >> (18 - 6 * k) & 63) as usize] as char);
                } else {
                    out.push('=');
                }
            }
        }
        out
    }

    /// How a test file stores its array.
    #[derive(Clone, Copy)]
    enum Store {
        Ascii,
        Binary,
        AppendedRaw,
        AppendedBase64,
    }

    fn words(values: &[u64], word: usize) -> Vec<u8> {
        values
            .iter()
            .flat_map(|v| v.to_le_bytes()[..word].to_vec())
            .collect()
    }

    /// The header and data of the array, each as VTK frames it (compressed in blocks of
    /// 20 bytes when asked).
    fn frames(data: &[u8], word: usize, compressed: bool) -> (Vec<u8>, Vec<u8>) {
        if !compressed {
            return (words(&[data.len() as u64], word), data.to_vec());
        }
        let blocks: Vec<Vec<u8>> = data
            .chunks(20)
            .map(|c| {
                let mut z = ZlibEncoder::new(Vec::new(), flate2::Compression::default());
                z.write_all(c).unwrap();
                z.finish().unwrap()
            })
            .collect();
        let mut header = vec![blocks.len() as u64, 20, (data.len() % 20) as u64];
        header.extend(blocks.iter().map(|b| b.len() as u64));
        (words(&header, word), blocks.concat())
    }

    fn file(store: Store, word: usize, compressed: bool, image: &str) -> Vec<u8> {
        let data: Vec<u8> = values().iter().flat_map(|v| v.to_le_bytes()).collect();
        let (header, body) = frames(&data, word, compressed);
        let header_type = if word == 4 { "UInt32" } else { "UInt64" };
        let compressor = if compressed {
            r#" compressor="vtkZLibDataCompressor""#
        } else {
            ""
        };
        let (format, content, appended) = match store {
            Store::Ascii => {
                let text: Vec<String> = values().iter().map(|v| v.to_string()).collect();
                ("ascii", text.join(" "), None)
            }
            Store::Binary => (
                "binary",
                format!("\n{}{}\n", base64(&header), base64(&body)),
                None,
            ),
            Store::AppendedRaw => (
                "appended",
                String::new(),
                Some(("raw", [header, body].concat())),
            ),
            Store::AppendedBase64 => (
                "appended",
                String::new(),
                Some((
                    "base64",
                    format!("{}{}", base64(&header), base64(&body)).into_bytes(),
                )),
            ),
        };
        let offset = if appended.is_some() {
            r#" offset="0""#
        } else {
            ""
        };
        let mut out = format!(
            r#"<?xml version="1.0"?>
<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="{header_type}"{compressor}>
  <ImageData WholeExtent="0 2 0 1 0 1" {image}>
    <Piece Extent="0 2 0 1 0 1">
      <PointData Scalars="density">
        <DataArray type="Float32" Name="other" format="ascii">9 9 9</DataArray>
        <DataArray type="Float32" Name="density" format="{format}"{offset}>{content}</DataArray>
      </PointData>
    </Piece>
  </ImageData>
"#
        )
        .into_bytes();
        if let Some((encoding, bytes)) = appended {
            out.extend(format!("  <AppendedData encoding=\"{encoding}\">\n   _").bytes());
            out.extend(bytes);
            out.extend(b"\n  </AppendedData>\n");
        }
        out.extend(b"</VTKFile>\n");
        out
    }

    fn read(bytes: &[u8]) -> Result<CubicVolume, VolumeError> {
        assert!(has_magic(bytes));
        read_vti_from(bytes, "the test file", 1 << 20)
    }

    #[test]
    fn every_encoding_reads_the_same_samples() {
        let image = r#"Origin="0 0 0" Spacing="1 1 1""#;
        for store in [
            Store::Ascii,
            Store::Binary,
            Store::AppendedRaw,
            Store::AppendedBase64,
        ] {
            for word in [4, 8] {
                for compressed in [false, true] {
                    let v = read(&file(store, word, compressed, image)).unwrap();
                    assert_eq!(v.dims, DIMS);
                    assert_eq!(v.data, values(), "word {word} compressed {compressed}");
                }
            }
        }
    }

    #[test]
    fn origin_spacing_and_direction_place_the_samples() {
        // Axes x → −y, y → +x; spacing 2, 3, 4; origin (10, 20, 30).
        let image = r#"Origin="10 20 30" Spacing="2 3 4" Direction="0 1 0 -1 0 0 0 0 1""#;
        let v = read(&file(Store::Binary, 4, false, image)).unwrap();
        assert_eq!(v.spacing, [2.0, 3.0, 4.0]);
        // Sample (1, 1, 1) is at world (2, 3, 4).
        let p = v.to_scanner.apply_point([2.0, 3.0, 4.0]);
        let want = [10.0 + 3.0, 20.0 - 2.0, 30.0 + 4.0];
        assert!((0..3).all(|k| (p[k] - want[k]).abs() < 1e-9), "{p:?}");
    }

    fn error_of(bytes: &[u8]) -> String {
        read(bytes).unwrap_err().to_string()
    }

    #[test]
    fn malformed_files_say_what_is_wrong() {
        let ok = String::from_utf8(file(Store::Ascii, 4, false, "")).unwrap();
        let cases = [
            (
                ok.replace("ImageData\" version", "PolyData\" version"),
                "expected ImageData",
            ),
            (
                ok.replace(
                    "type=\"Float32\" Name=\"density\"",
                    "type=\"Int64\" Name=\"density\"",
                ),
                "Int64",
            ),
            (
                ok.replace(
                    "Name=\"density\"",
                    "Name=\"density\" NumberOfComponents=\"3\"",
                ),
                "3 components",
            ),
            (
                ok.replace("WholeExtent=\"0 2", "WholeExtent=\"0 1.5"),
                "integer pairs",
            ),
            (
                ok.replace(" 4.5</DataArray>", "</DataArray>"),
                "holds 11 values, expected 12",
            ),
            (
                ok.replace("<PointData Scalars=\"density\">", "<CellData>")
                    .replace("</PointData>", "</CellData>"),
                "cell data is not read",
            ),
            (
                ok.replace("Extent=\"0 2 0 1 0 1\">", "Extent=\"0 1 0 1 0 1\">"),
                "single-piece",
            ),
            (
                ok.replace(
                    "header_type=\"UInt32\"",
                    "header_type=\"UInt32\" compressor=\"vtkLZ4DataCompressor\"",
                ),
                "vtkLZ4DataCompressor",
            ),
        ];
        for (text, want) in cases {
            let e = error_of(text.as_bytes());
            assert!(e.contains(want), "{want}: {e}");
        }
        let raw = file(Store::AppendedRaw, 4, false, "");
        // Raw appended data has no end tag of its own: a file cut inside it is short.
        let start = raw.iter().rposition(|b| *b == b'_').unwrap() + 1;
        let cut = &raw[..start + 4 + 20];
        assert!(
            error_of(cut).contains("holds 20 bytes, its header says 48"),
            "{}",
            error_of(cut)
        );
    }

    #[test]
    fn a_compressed_bomb_is_refused_from_its_extent() {
        let text = String::from_utf8(file(Store::Binary, 4, true, "")).unwrap();
        let bomb = text.replace("\"0 2 0 1 0 1\"", "\"0 999 0 999 0 999\"");
        let e = read_vti_from(bomb.as_bytes(), "the bomb", 1 << 20).unwrap_err();
        assert!(matches!(e, VolumeError::DecodedTooLarge { .. }), "{e}");
        // Within the limit, the block header must still account for every byte.
        let e = read_vti_from(bomb.as_bytes(), "the bomb", 1 << 31).unwrap_err();
        assert!(e.to_string().contains("does not make"), "{e}");
    }

    #[test]
    fn base64_reads_chunks_padded_apart_or_together() {
        let mut out = Vec::new();
        Base64::new(b"AQI= AwQF\nBg==")
            .read_to_end(&mut out)
            .unwrap();
        assert_eq!(out, [1, 2, 3, 4, 5, 6]);
        assert!(Base64::new(b"AQ").read_to_end(&mut Vec::new()).is_err());
        assert!(Base64::new(b"A*==").read_to_end(&mut Vec::new()).is_err());
    }
}
