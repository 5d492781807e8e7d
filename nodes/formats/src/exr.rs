//! OpenEXR files for specgraph images: float channels, ZIP/PIZ (outputs) or uncompressed (cache
//! entries), and the spectral layout of Fichet, Pacanowski & Wilkie 2021, "An OpenEXR Layout
//! for Spectral Images", JCGT 10(3).
//!
//! **Channel names.** A spectral image (layout `Spectral(grid)`) is written with one channel per
//! wavelength, named as in Fichet et al. §3 and their reference implementation: `T.` for a
//! reflective (reflectance/transmittance) spectrum, `S0.` for an emissive one (the first Stokes
//! component), then the wavelength with a *comma* as decimal separator and its unit:
//! `T.550,000000nm`, `S0.550,000000nm`. The header carries `spectralLayoutVersion = "1.0"` and,
//! for emissive images, `emissiveUnits`. The reader accepts the other spellings the layout allows
//! (`T.550nm`, `S0.550,5nm`, SI prefixes, `m` or `Hz`) and ignores the polarisation components
//! S1–S3 and any RGB preview channels when spectral channels are present.
//!
//! **N-band images** (layout `Bands`) use the band names as channel names (zero-padded by the
//! `sensitivity` node, `B01_420nm`, so EXR's alphabetical channel order is band order).
//!
//! **specgraph attributes.** Every file carries `specgraph.layout`: the image's channel layout as
//! JSON (for bands: the virtual camera's spec, band names, centres, grid and N×L sensitivity),
//! and every entry `k` of the image's `attrs` as a text attribute `specgraph.<k>` (e.g.
//! `specgraph.reconstruction`, the Wiener matrix that turns the bands back into spectra, a
//! JSON `LinearMap`). Reading a file restores layout, attrs and the f32 pixels bit-exactly.
//!
//! **Determinism.** The `exr` crate keeps custom attributes in a `HashMap`, so their order in the
//! header would change from run to run; [`encode`] rewrites the header's attribute list in name
//! order after encoding (same bytes, same length, so the chunk offsets stay valid). Scan-line
//! blocks are written in increasing order. The same image therefore always gives the same bytes.
//!
//! **Layers.** [`encode_with_layers`] stores images of the same size beside the main one as
//! channels `<layer>.<channel>` (`albedo.B01_420nm`, `normal.X`): the denoiser's features of a
//! relightable render. The reader of the main image ignores them; [`decode_layer`] reads one.
//!
//! **Bad files.** Sizes are checked from the header before any pixel is allocated
//! ([`MAX_SIDE`], [`MAX_DECODED_BYTES`]); truncated or garbage files are errors naming the file.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use exr::prelude as x;
use exr::prelude::{ReadChannels, ReadLayers, WritableImage};
use serde::{Deserialize, Serialize};
use specgraph_types::{ChannelLayout, Image, SpectralGrid};

/// Largest width or height accepted from a file header.
pub const MAX_SIDE: usize = 1 << 17;
/// Largest decoded pixel payload (f32, all channels) accepted from a file header.
pub const MAX_DECODED_BYTES: u64 = 6 << 30;

/// Largest EXR file read: its decoded pixels are at most [`MAX_DECODED_BYTES`], and no
/// compression makes a file larger than its pixels by more than a little.
pub const MAX_FILE_BYTES: u64 = 8 << 30;

/// How the pixel blocks are compressed. All three are lossless for f32.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum ExrCompression {
    /// Uncompressed: fastest to write and read (cache entries).
    None,
    /// zlib over 16 scan lines: the usual choice for outputs.
    #[default]
    Zip,
    /// Wavelet + Huffman: often smaller for noisy renders.
    Piz,
}

/// Whether a spectral image holds reflective (`T.`) or emissive (`S0.`) spectra.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SpectralKind {
    #[default]
    Reflective,
    Emissive,
}

impl SpectralKind {
    /// The image attr that records the kind (`"reflective"` / `"emissive"`).
    pub const ATTR: &'static str = "spectral_kind";

    /// The kind recorded in a value's attrs (an Image's or a Samples set's). Anything but
    /// `"emissive"` is reflective: a value no Step B node has marked is a reflectance.
    pub fn of(attrs: &BTreeMap<String, String>) -> SpectralKind {
        match attrs.get(Self::ATTR).map(String::as_str) {
            Some("emissive") => SpectralKind::Emissive,
            _ => SpectralKind::Reflective,
        }
    }
    /// Record this kind in `attrs`, as [`SpectralKind::of`] reads it back.
    pub fn mark(self, attrs: &mut BTreeMap<String, String>) {
        attrs.insert(Self::ATTR.into(), self.attr_value().into());
    }
    fn prefix(self) -> &'static str {
        match self {
            SpectralKind::Reflective => "T",
            SpectralKind::Emissive => "S0",
        }
    }
    fn attr_value(self) -> &'static str {
        match self {
            SpectralKind::Reflective => "reflective",
            SpectralKind::Emissive => "emissive",
        }
    }
}

/// What went wrong reading or writing an EXR; the adapters turn it into `NodeError::File` naming the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExrError {
    #[error("not a readable OpenEXR file: {0}")]
    Decode(String),
    #[error("cannot encode OpenEXR: {0}")]
    Encode(String),
    #[error("{0}")]
    Unsupported(String),
    #[error("the header claims {width}×{height} pixels × {channels} channels ({bytes} bytes decoded); the limit is {limit} bytes and {side} pixels a side")]
    TooLarge {
        width: usize,
        height: usize,
        channels: usize,
        bytes: u64,
        limit: u64,
        side: usize,
    },
}

/// The Fichet et al. 2021 channel name of one wavelength: `T.550,000000nm` / `S0.550,000000nm`.
pub fn spectral_channel_name(kind: SpectralKind, nm: f64) -> String {
    format!(
        "{}.{}nm",
        kind.prefix(),
        format!("{nm:.6}").replace('.', ",")
    )
}

/// Parse a Fichet et al. 2021 spectral channel name into (component, wavelength in nm).
/// Component is `"T"` or `"S0"`…`"S3"`. Accepts SI prefixes and `m`/`Hz` units as the layout
/// does; returns `None` for any other channel (R, G, B, A, bands…).
pub fn parse_spectral_channel(name: &str) -> Option<(&str, f64)> {
    let (component, rest) = name.split_once('.')?;
    if !matches!(component, "T" | "S0" | "S1" | "S2" | "S3") {
        return None;
    }
    let (number_and_prefix, hz) = if let Some(r) = rest.strip_suffix("Hz") {
        (r, true)
    } else {
        (rest.strip_suffix('m')?, false)
    };
    const PREFIXES: &[(&str, f64)] = &[
        ("da", 1e1),
        ("Y", 1e24),
        ("Z", 1e21),
        ("E", 1e18),
        ("P", 1e15),
        ("T", 1e12),
        ("G", 1e9),
        ("M", 1e6),
        ("k", 1e3),
        ("h", 1e2),
        ("d", 1e-1),
        ("c", 1e-2),
        ("m", 1e-3),
        ("u", 1e-6),
        ("n", 1e-9),
        ("p", 1e-12),
        ("f", 1e-15),
        ("a", 1e-18),
        ("z", 1e-21),
        ("y", 1e-24),
    ];
    let parse_num = |s: &str| -> Option<f64> {
        if s.is_empty() || !s.starts_with(|c: char| c.is_ascii_digit() || c == ',') {
            return None;
        }
        s.replace(',', ".").parse::<f64>().ok()
    };
    let (value, scale) = PREFIXES
        .iter()
        .find_map(|(p, k)| {
            number_and_prefix
                .strip_suffix(p)
                .and_then(parse_num)
                .map(|v| (v, *k))
        })
        .or_else(|| parse_num(number_and_prefix).map(|v| (v, 1.0)))?;
    let si = value * scale;
    let nm = if hz {
        // Frequency → wavelength: λ = c / ν (the layout allows either).
        if si <= 0.0 {
            return None;
        }
        299_792_458.0 / si * 1e9
    } else {
        si * 1e9
    };
    nm.is_finite().then_some((component, nm))
}

/// JSON with every non-ASCII character escaped: EXR text attributes are Latin-1 byte strings,
/// and escaped JSON survives them unchanged.
fn ascii_json<T: Serialize>(v: &T) -> Result<String, ExrError> {
    let s = serde_json::to_string(v).map_err(|e| ExrError::Encode(e.to_string()))?;
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_ascii() {
            out.push(c);
        } else {
            let mut buf = [0u16; 2];
            for u in c.encode_utf16(&mut buf) {
                out.push_str(&format!("\\u{u:04x}"));
            }
        }
    }
    Ok(out)
}

fn text(s: &str) -> Result<x::Text, ExrError> {
    x::Text::new_or_none(s).ok_or_else(|| ExrError::Encode(format!("`{s}` is not Latin-1 text")))
}

/// Channel names the writer uses for `layout`, in layout order.
pub fn exr_channel_names(layout: &ChannelLayout, kind: SpectralKind) -> Vec<String> {
    match layout {
        ChannelLayout::Spectral(g) => (0..g.len())
            .map(|i| spectral_channel_name(kind, g.wavelength(i)))
            .collect(),
        other => other.channel_names(),
    }
}

/// Encode an image as a single-part scan-line OpenEXR file (f32 channels). A pending linear map
/// is applied first. Spectral images use the Fichet et al. 2021 layout (see the module doc).
pub fn encode(image: &Image, compression: ExrCompression) -> Result<Vec<u8>, ExrError> {
    encode_with_layers(image, &[], compression)
}

/// An image of the same size stored beside the main one as the channels `<name>.<channel>`
/// (OpenEXR's layer naming): `nband_trace`'s denoiser features, `albedo.B01_420nm`, …,
/// `normal.X`/`Y`/`Z`. Readers that know only the main image skip them (its channels are
/// found by name); [`decode_layer`] reads one back.
#[derive(Clone, Copy, Debug)]
pub struct AuxLayer<'a> {
    pub name: &'a str,
    pub image: &'a Image,
}

/// [`encode`] with `layers` stored beside the image; with no layers, the same bytes.
pub fn encode_with_layers(
    image: &Image,
    layers: &[AuxLayer<'_>],
    compression: ExrCompression,
) -> Result<Vec<u8>, ExrError> {
    let img = image.materialize();
    let kind = SpectralKind::of(&img.attrs);
    if img.width == 0 || img.height == 0 {
        return Err(ExrError::Encode("the image is empty".into()));
    }
    let mut channels = named_planes(&img, "")?;
    for layer in layers {
        let l = layer.image.materialize();
        if (l.width, l.height) != (img.width, img.height) {
            return Err(ExrError::Encode(format!(
                "layer `{}` is {}×{}, the image {}×{}",
                layer.name, l.width, l.height, img.width, img.height
            )));
        }
        channels.extend(named_planes(&l, &format!("{}.", layer.name))?);
    }
    let mut seen = std::collections::BTreeSet::new();
    for (n, _) in &channels {
        if !seen.insert(n.as_str()) {
            return Err(ExrError::Encode(format!(
                "channel name `{n}` appears twice"
            )));
        }
    }
    let channels = channels
        .into_iter()
        .map(|(name, plane)| Ok(x::AnyChannel::new(text(&name)?, x::FlatSamples::F32(plane))))
        .collect::<Result<Vec<_>, ExrError>>()?;
    let mut attrs = x::LayerAttributes::default();
    let mut put = |k: &str, v: &str| -> Result<(), ExrError> {
        attrs
            .other
            .insert(text(k)?, x::AttributeValue::Text(text(v)?));
        Ok(())
    };
    if matches!(img.layout, ChannelLayout::Spectral(_)) {
        put("spectralLayoutVersion", "1.0")?;
        if kind == SpectralKind::Emissive {
            put("emissiveUnits", "W.m^-2.sr^-1")?;
        }
    }
    put("specgraph.layout", &ascii_json(&img.layout)?)?;
    for (k, v) in &img.attrs {
        // Stored as a JSON string literal, so any text survives the Latin-1 attribute.
        put(&format!("specgraph.{k}"), &ascii_json(v)?)?;
    }
    let encoding = x::Encoding {
        compression: match compression {
            ExrCompression::None => x::Compression::Uncompressed,
            ExrCompression::Zip => x::Compression::ZIP16,
            ExrCompression::Piz => x::Compression::PIZ,
        },
        blocks: x::Blocks::ScanLines,
        line_order: x::LineOrder::Increasing,
    };
    let layer = x::Layer::new(
        (img.width, img.height),
        attrs,
        encoding,
        x::AnyChannels::sort(channels.into()),
    );
    let mut buf = Cursor::new(Vec::new());
    x::Image::from_layer(layer)
        .write()
        .to_buffered(&mut buf)
        .map_err(|e| ExrError::Encode(e.to_string()))?;
    let mut bytes = buf.into_inner();
    canonical_attribute_order(&mut bytes)?;
    Ok(bytes)
}

/// The channels of a materialised image as (`prefix` + channel name, plane).
fn named_planes(img: &Image, prefix: &str) -> Result<Vec<(String, Vec<f32>)>, ExrError> {
    let names = exr_channel_names(&img.layout, SpectralKind::of(&img.attrs));
    let c = img.stored_channels();
    if names.len() != c {
        return Err(ExrError::Encode(format!(
            "layout names {} channels, the image stores {c}",
            names.len()
        )));
    }
    let planes = channel_planes(&img.data, c, img.pixels());
    Ok(names
        .into_iter()
        .map(|n| format!("{prefix}{n}"))
        .zip(planes)
        .collect())
}

/// Layer `name` of an EXR written by [`encode_with_layers`] (`None` if the file has no
/// channel `name.*`): the main image's layout when its channels are the main image's, as
/// `nband_trace`'s `albedo` is, else the channels by their names in the file's (alphabetical)
/// order; no attributes.
pub fn decode_layer(bytes: &[u8], name: &str) -> Result<Option<Image>, ExrError> {
    let main = decode(bytes)?;
    let image = x::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| ExrError::Decode(e.to_string()))?;
    let prefix = format!("{name}.");
    let found: Vec<(String, &x::FlatSamples)> = image
        .layer_data
        .channel_data
        .list
        .iter()
        .filter_map(|c| {
            let n = c.name.to_string();
            n.strip_prefix(&prefix)
                .map(|rest| (rest.to_string(), &c.sample_data))
        })
        .collect();
    if found.is_empty() {
        return Ok(None);
    }
    let main_names = exr_channel_names(&main.layout, SpectralKind::of(&main.attrs));
    let same = main_names.len() == found.len()
        && main_names.iter().all(|n| found.iter().any(|f| &f.0 == n));
    let (layout, names) = if same {
        (main.layout.clone(), main_names)
    } else {
        let names: Vec<String> = found.iter().map(|f| f.0.clone()).collect();
        (ChannelLayout::Named(names.clone()), names)
    };
    let (w, h) = (main.width, main.height);
    let c = names.len();
    let mut data = vec![0f32; w * h * c];
    for (k, n) in names.iter().enumerate() {
        let Some((_, samples)) = found.iter().find(|f| &f.0 == n) else {
            continue;
        };
        let values: Vec<f32> = match samples {
            x::FlatSamples::F32(v) => v.clone(),
            x::FlatSamples::F16(v) => v.iter().map(|s| s.to_f32()).collect(),
            x::FlatSamples::U32(v) => v.iter().map(|&s| s as f32).collect(),
        };
        if values.len() != w * h {
            return Err(ExrError::Decode(format!(
                "channel `{prefix}{n}` has {} samples for {w}×{h} pixels",
                values.len()
            )));
        }
        for (p, v) in values.into_iter().enumerate() {
            data[p * c + k] = v;
        }
    }
    Ok(Some(Image {
        width: w,
        height: h,
        layout,
        data: Arc::new(data),
        pending: None,
        attrs: BTreeMap::new(),
    }))
}

/// Pixels per task of [`channel_planes`]: 64 pixels × 81 bands of f32 are 20 KiB, an L1's worth.
const PLANE_BLOCK: usize = 64;

/// De-interleave `data` (`n_px` pixels × `c` channels) into one plane per channel, in parallel
/// over pixel ranges and in cache-sized blocks: each block of interleaved pixels is read once
/// and scattered into the `c` planes. (Gathering each plane with a stride of `c` floats read
/// every cache line of the image `c` times: for an 81-band image that, not the compression,
/// was most of the write time.) A pure copy: the bytes do not depend on the thread count.
fn channel_planes(data: &[f32], c: usize, n_px: usize) -> Vec<Vec<f32>> {
    use rayon::prelude::*;
    let mut planes: Vec<Vec<f32>> = (0..c).map(|_| vec![0.0f32; n_px]).collect();
    // Rows of work: ~16 tasks per thread, whole blocks each.
    let per_task = (n_px / (16 * rayon::current_num_threads()).max(1))
        .div_ceil(PLANE_BLOCK)
        .max(1)
        * PLANE_BLOCK;
    let mut tasks: Vec<Vec<&mut [f32]>> =
        (0..n_px.div_ceil(per_task)).map(|_| Vec::new()).collect();
    for plane in planes.iter_mut() {
        for (t, chunk) in plane.chunks_mut(per_task).enumerate() {
            tasks[t].push(chunk);
        }
    }
    tasks.into_par_iter().enumerate().for_each(|(t, mut outs)| {
        let p0 = t * per_task;
        let len = outs.first().map_or(0, |o| o.len());
        let src = &data[p0 * c..(p0 + len) * c];
        for b0 in (0..len).step_by(PLANE_BLOCK) {
            let b1 = (b0 + PLANE_BLOCK).min(len);
            for (k, out) in outs.iter_mut().enumerate() {
                for (i, o) in out[b0..b1].iter_mut().enumerate() {
                    *o = src[(b0 + i) * c + k];
                }
            }
        }
    });
    planes
}

/// Rewrite the attribute list of a single-part EXR header in name order (module doc:
/// determinism). OpenEXR file layout: magic (4 bytes), version (4), then attributes
/// `name\0 type\0 size:i32 value[size]` up to a null byte.
fn canonical_attribute_order(bytes: &mut [u8]) -> Result<(), ExrError> {
    let bad = || ExrError::Encode("unexpected header structure".into());
    let mut pos = 8usize;
    let mut attrs: Vec<(Vec<u8>, std::ops::Range<usize>)> = Vec::new();
    loop {
        let b = *bytes.get(pos).ok_or_else(bad)?;
        if b == 0 {
            break;
        }
        let start = pos;
        let name_end = bytes[pos..].iter().position(|&b| b == 0).ok_or_else(bad)? + pos;
        let name = bytes[pos..name_end].to_vec();
        pos = name_end + 1;
        let type_end = bytes[pos..].iter().position(|&b| b == 0).ok_or_else(bad)? + pos;
        pos = type_end + 1;
        let size_bytes: [u8; 4] = bytes
            .get(pos..pos + 4)
            .ok_or_else(bad)?
            .try_into()
            .map_err(|_| bad())?;
        let size = usize::try_from(i32::from_le_bytes(size_bytes)).map_err(|_| bad())?;
        pos += 4 + size;
        if pos > bytes.len() {
            return Err(bad());
        }
        attrs.push((name, start..pos));
    }
    let header_start = 8;
    let header_end = pos;
    let mut sorted = attrs.clone();
    sorted.sort_by(|a, b| a.0.cmp(&b.0));
    let mut out = Vec::with_capacity(header_end - header_start);
    for (_, r) in &sorted {
        out.extend_from_slice(&bytes[r.clone()]);
    }
    bytes[header_start..header_end].copy_from_slice(&out);
    Ok(())
}

/// A file that could not be read or decoded: its path, and what is wrong (the node adapters
/// turn it into `NodeError::File` with the same path and message).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct FileError {
    pub path: PathBuf,
    pub message: String,
}

impl FileError {
    pub fn new(path: &Path, message: impl std::fmt::Display) -> FileError {
        FileError {
            path: path.to_path_buf(),
            message: message.to_string(),
        }
    }
}

/// Read an OpenEXR file written by specgraph or by another tool (see the module doc for how the
/// channel layout is recovered). Writing is the caller's (the sinks write atomically).
pub fn read(path: &Path) -> Result<Image, FileError> {
    // A regular file only, at most MAX_FILE_BYTES read whatever its metadata says.
    let bytes = specgraph_types::files::read_limited(path, MAX_FILE_BYTES)
        .map_err(|e| FileError::new(path, format!("cannot read: {}", e.reason())))?;
    decode(&bytes).map_err(|e| FileError::new(path, e))
}

/// Decode EXR bytes. The header is read and checked before any pixel buffer is allocated.
pub fn decode(bytes: &[u8]) -> Result<Image, ExrError> {
    let meta = x::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| ExrError::Decode(e.to_string()))?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| ExrError::Decode("no image part in the file".into()))?;
    if header.deep {
        return Err(ExrError::Unsupported(
            "deep EXR images are not supported".into(),
        ));
    }
    let (w, h) = (header.layer_size.x(), header.layer_size.y());
    let nch = header.channels.list.len();
    let decoded = (w as u64) * (h as u64) * (nch as u64) * 4;
    if w > MAX_SIDE || h > MAX_SIDE || decoded > MAX_DECODED_BYTES {
        return Err(ExrError::TooLarge {
            width: w,
            height: h,
            channels: nch,
            bytes: decoded,
            limit: MAX_DECODED_BYTES,
            side: MAX_SIDE,
        });
    }
    if let Some(ch) = header
        .channels
        .list
        .iter()
        .find(|c| c.sampling != x::Vec2(1, 1))
    {
        return Err(ExrError::Unsupported(format!(
            "channel `{}` is subsampled; only full-resolution channels are supported",
            ch.name
        )));
    }
    let image = x::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| ExrError::Decode(e.to_string()))?;
    let layer = image.layer_data;
    let (w, h) = (layer.size.x(), layer.size.y());
    let chans: Vec<(String, &x::FlatSamples)> = layer
        .channel_data
        .list
        .iter()
        .map(|c| (c.name.to_string(), &c.sample_data))
        .collect();

    let mut texts: BTreeMap<String, String> = BTreeMap::new();
    for (k, v) in layer
        .attributes
        .other
        .iter()
        .chain(image.attributes.other.iter())
    {
        if let x::AttributeValue::Text(t) = v {
            texts.insert(k.to_string(), t.to_string());
        }
    }
    let mut attrs = BTreeMap::new();
    for (k, v) in &texts {
        if let Some(key) = k.strip_prefix("specgraph.") {
            if key == "layout" {
                continue;
            }
            let value: String = serde_json::from_str(v).map_err(|e| {
                ExrError::Decode(format!("attribute `{k}` is not a JSON string: {e}"))
            })?;
            attrs.insert(key.to_string(), value);
        }
    }
    let stored_layout: Option<ChannelLayout> = match texts.get("specgraph.layout") {
        Some(j) => Some(
            serde_json::from_str(j)
                .map_err(|e| ExrError::Decode(format!("attribute `specgraph.layout`: {e}")))?,
        ),
        None => None,
    };

    // Which file channel feeds each layout channel, in layout order.
    let find = |name: &str| chans.iter().position(|(n, _)| n == name);
    let spectral: Vec<(&str, f64, usize)> = chans
        .iter()
        .enumerate()
        .filter_map(|(i, (n, _))| parse_spectral_channel(n).map(|(c, nm)| (c, nm, i)))
        .collect();
    let (layout, order): (ChannelLayout, Vec<usize>) = if !spectral.is_empty() {
        let component = if spectral.iter().any(|s| s.0 == "T") {
            "T"
        } else if spectral.iter().any(|s| s.0 == "S0") {
            "S0"
        } else {
            return Err(ExrError::Unsupported(
                "spectral channels without a T or S0 component".into(),
            ));
        };
        let mut picked: Vec<(f64, usize)> = spectral
            .iter()
            .filter(|s| s.0 == component)
            .map(|s| (s.1, s.2))
            .collect();
        picked.sort_by(|a, b| a.0.total_cmp(&b.0));
        let grid = uniform_grid(&picked.iter().map(|p| p.0).collect::<Vec<_>>())?;
        attrs.insert(
            SpectralKind::ATTR.into(),
            if component == "T" {
                SpectralKind::Reflective.attr_value().into()
            } else {
                SpectralKind::Emissive.attr_value().into()
            },
        );
        (
            ChannelLayout::Spectral(grid),
            picked.into_iter().map(|p| p.1).collect(),
        )
    } else if let Some(layout) = stored_layout {
        let order = layout
            .channel_names()
            .iter()
            .map(|n| {
                find(n).ok_or_else(|| {
                    ExrError::Decode(format!(
                        "`specgraph.layout` names channel `{n}`, which the file does not have"
                    ))
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        (layout, order)
    } else if let (Some(r), Some(g), Some(b)) = (find("R"), find("G"), find("B")) {
        (
            ChannelLayout::CameraRgb {
                camera: "unknown".into(),
            },
            vec![r, g, b],
        )
    } else if let Some(y) = find("Y").filter(|_| chans.len() == 1) {
        (ChannelLayout::Named(vec!["Y".into()]), vec![y])
    } else {
        (
            ChannelLayout::Named(chans.iter().map(|c| c.0.clone()).collect()),
            (0..chans.len()).collect(),
        )
    };

    let c = order.len();
    let mut data = vec![0f32; w * h * c];
    for (k, &src) in order.iter().enumerate() {
        let samples = chans[src].1;
        if samples.len() != w * h {
            return Err(ExrError::Decode(format!(
                "channel `{}` has {} samples for {w}×{h} pixels",
                chans[src].0,
                samples.len()
            )));
        }
        match samples {
            x::FlatSamples::F32(v) => {
                for (p, &s) in v.iter().enumerate() {
                    data[p * c + k] = s;
                }
            }
            x::FlatSamples::F16(v) => {
                for (p, s) in v.iter().enumerate() {
                    data[p * c + k] = s.to_f32();
                }
            }
            x::FlatSamples::U32(v) => {
                for (p, &s) in v.iter().enumerate() {
                    data[p * c + k] = s as f32;
                }
            }
        }
    }
    Ok(Image {
        width: w,
        height: h,
        layout,
        data: Arc::new(data),
        pending: None,
        attrs,
    })
}

/// The uniform grid through sorted wavelengths (Fichet files list any wavelengths; specgraph
/// images live on a uniform grid).
fn uniform_grid(nm: &[f64]) -> Result<SpectralGrid, ExrError> {
    if nm.len() < 2 {
        return Err(ExrError::Unsupported(format!(
            "{} spectral channel(s); at least 2 are needed",
            nm.len()
        )));
    }
    let step = (nm[nm.len() - 1] - nm[0]) / (nm.len() - 1) as f64;
    for (i, &w) in nm.iter().enumerate() {
        if (w - (nm[0] + step * i as f64)).abs() > 1e-3 * step.max(1e-9) {
            return Err(ExrError::Unsupported(format!(
                "spectral channels are not uniformly spaced ({w} nm breaks the {step} nm step)"
            )));
        }
    }
    // Round to micrometre precision so that `550,000000nm`-style names give exact grids.
    let r = |v: f64| (v * 1e6).round() / 1e6;
    SpectralGrid::new(r(nm[0]), r(nm[nm.len() - 1]), r(step))
        .map_err(|e| ExrError::Unsupported(e.to_string()))
}

#[cfg(test)]
mod tests;
