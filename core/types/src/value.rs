//! The typed values that flow on the edges of a graph (design.md §3.3).
//!
//! Every vector-valued thing — a sample of a spectral set, a pixel of an image, a row of a
//! linear map — says what its numbers mean through a [`ChannelLayout`]: camera RGB, N virtual
//! bands (with their sensitivities), spectral samples on a grid, XYZ, display RGB. Core knows
//! these *names* and shapes, not the colour science that produces them: no CIE table lives here.
//!
//! **Architecture Invariant:** an [`Image`] may carry a *pending* per-pixel linear map. A linear
//! stage composes its matrix into the pending one instead of materialising a new image; a
//! non-linear consumer calls [`Image::materialize`] (or applies the pending map itself, fused
//! with its own work). This is how `band_project(wiener_estimate(x))` never allocates an
//! L-band image.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::grid::SpectralGrid;

/// What the channels of a vector mean.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ChannelLayout {
    /// Linear camera RGB of a named (measured or simulated) camera.
    CameraRgb { camera: String },
    /// N bands of a virtual camera (Uchiyama et al. 2004): the band set carries its sensitivity.
    Bands(Arc<BandSet>),
    /// Spectral samples on a wavelength grid.
    Spectral(SpectralGrid),
    /// CIE XYZ of a named observer, with the white it is relative to (Y_white = 100 scale, or 1).
    Xyz { observer: String, white: [f64; 3] },
    /// Display RGB in a named space; `encoded` says whether the transfer curve was applied.
    DisplayRgb { space: String, encoded: bool },
    /// A single-channel mask or weight (1 = object).
    Mask,
    /// Anything else: channel names only.
    Named(Vec<String>),
}

impl ChannelLayout {
    /// Number of channels this layout describes.
    pub fn channels(&self) -> usize {
        match self {
            ChannelLayout::CameraRgb { .. } => 3,
            ChannelLayout::Bands(b) => b.len(),
            ChannelLayout::Spectral(g) => g.len(),
            ChannelLayout::Xyz { .. } => 3,
            ChannelLayout::DisplayRgb { .. } => 3,
            ChannelLayout::Mask => 1,
            ChannelLayout::Named(n) => n.len(),
        }
    }

    /// Channel names, for file writers (EXR channel names, CSV headers).
    pub fn channel_names(&self) -> Vec<String> {
        match self {
            ChannelLayout::CameraRgb { .. } | ChannelLayout::DisplayRgb { .. } => {
                vec!["R".into(), "G".into(), "B".into()]
            }
            ChannelLayout::Bands(b) => b.names.clone(),
            ChannelLayout::Spectral(g) => g
                .wavelengths()
                .iter()
                .map(|w| format!("{w:.1}nm"))
                .collect(),
            ChannelLayout::Xyz { .. } => vec!["X".into(), "Y".into(), "Z".into()],
            ChannelLayout::Mask => vec!["A".into()],
            ChannelLayout::Named(n) => n.clone(),
        }
    }

    /// A short human name: "camera RGB (nikon_d5100)", "6 bands", "81 spectral samples".
    pub fn describe(&self) -> String {
        match self {
            ChannelLayout::CameraRgb { camera } => format!("camera RGB ({camera})"),
            ChannelLayout::Bands(b) => format!("{} virtual bands ({})", b.len(), b.name),
            ChannelLayout::Spectral(g) => format!("{} spectral samples ({g})", g.len()),
            ChannelLayout::Xyz { observer, .. } => format!("XYZ ({observer})"),
            ChannelLayout::DisplayRgb { space, encoded } => {
                format!(
                    "{} RGB ({space})",
                    if *encoded { "encoded" } else { "linear" }
                )
            }
            ChannelLayout::Mask => "mask".into(),
            ChannelLayout::Named(n) => format!("{} channels", n.len()),
        }
    }
}

/// The bands of a virtual camera: names, centre wavelengths and the N×L sensitivity `S_v` on a
/// grid, so that any consumer can project a spectrum (b = S_v r) or rebuild the Wiener matrix.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BandSet {
    /// The virtual camera's spec, e.g. `gaussian:6:420-680:60`.
    pub name: String,
    pub names: Vec<String>,
    pub centres_nm: Vec<f64>,
    pub grid: SpectralGrid,
    /// Row-major N×L sensitivity.
    pub sensitivity: Vec<f64>,
}

impl BandSet {
    pub fn len(&self) -> usize {
        self.names.len()
    }
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

/// Named vectors sharing one layout: a set of reflectance spectra, their N-band values, their
/// XYZ. `data` is row-major `names.len() × layout.channels()`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleSet {
    pub layout: ChannelLayout,
    pub names: Vec<String>,
    pub data: Vec<f64>,
    /// Free-form provenance and metadata (source file, illuminant name, …).
    pub attrs: BTreeMap<String, String>,
}

impl SampleSet {
    pub fn new(layout: ChannelLayout, names: Vec<String>, data: Vec<f64>) -> Self {
        debug_assert_eq!(data.len(), names.len() * layout.channels());
        SampleSet {
            layout,
            names,
            data,
            attrs: BTreeMap::new(),
        }
    }
    pub fn len(&self) -> usize {
        self.names.len()
    }
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    pub fn channels(&self) -> usize {
        self.layout.channels()
    }
    pub fn row(&self, i: usize) -> &[f64] {
        let c = self.channels();
        &self.data[i * c..(i + 1) * c]
    }
    pub fn find(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.row(i))
    }
}

/// One spectral power distribution on the run's grid: the E(λ) of the paper.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Illuminant {
    /// The spec it came from, e.g. `D65`, `daylight:4000`, `csv:lamp.csv#B`.
    pub name: String,
    pub grid: SpectralGrid,
    pub values: Vec<f64>,
}

/// A C×L sensitivity matrix: a measured camera (C = 3) or a virtual camera (C = N bands).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sensitivity {
    /// The layout the camera *produces* (CameraRgb or Bands).
    pub output: ChannelLayout,
    pub grid: SpectralGrid,
    /// Row-major C×L.
    pub data: Vec<f64>,
}

impl Sensitivity {
    pub fn channels(&self) -> usize {
        self.output.channels()
    }
    pub fn row(&self, c: usize) -> &[f64] {
        let l = self.grid.len();
        &self.data[c * l..(c + 1) * l]
    }
}

/// A per-vector linear map `y = M x` from one layout to another (a Wiener matrix, a CMF
/// projection, a composed Step B matrix). Row-major `output.channels() × input.channels()`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearMap {
    pub input: ChannelLayout,
    pub output: ChannelLayout,
    pub data: Vec<f64>,
}

impl LinearMap {
    pub fn rows(&self) -> usize {
        self.output.channels()
    }
    pub fn cols(&self) -> usize {
        self.input.channels()
    }
    pub fn at(&self, r: usize, c: usize) -> f64 {
        self.data[r * self.cols() + c]
    }
    /// `self ∘ inner`: first `inner`, then `self`. Panics only on a programming error
    /// (mismatched inner dimensions); callers check layouts first.
    pub fn compose(&self, inner: &LinearMap) -> LinearMap {
        let (n, k, m) = (self.rows(), self.cols(), inner.cols());
        assert_eq!(
            k,
            inner.rows(),
            "LinearMap::compose: inner dimension mismatch"
        );
        let mut out = vec![0.0; n * m];
        for i in 0..n {
            for p in 0..k {
                let a = self.data[i * k + p];
                if a == 0.0 {
                    continue;
                }
                for j in 0..m {
                    out[i * m + j] += a * inner.data[p * m + j];
                }
            }
        }
        LinearMap {
            input: inner.input.clone(),
            output: self.output.clone(),
            data: out,
        }
    }
    /// y = M x for one vector.
    pub fn apply(&self, x: &[f64], y: &mut [f64]) {
        let c = self.cols();
        for (r, yr) in y.iter_mut().enumerate() {
            let row = &self.data[r * c..(r + 1) * c];
            *yr = row.iter().zip(x).map(|(a, b)| a * b).sum();
        }
    }
}

/// Pixel storage: interleaved `height × width × channels` f32, shared so that a composed image
/// and its source do not copy the pixels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    /// Layout of the *stored* channels in `data`.
    pub layout: ChannelLayout,
    #[serde(with = "crate::raw::arc_f32")]
    pub data: Arc<Vec<f32>>,
    /// A per-pixel linear map still to apply: the image's logical channels are
    /// `pending.output`. See the module's invariant.
    pub pending: Option<Arc<LinearMap>>,
    /// Metadata that travels with the image into files (virtual camera, reconstruction
    /// matrix, provenance).
    pub attrs: BTreeMap<String, String>,
}

impl Image {
    pub fn new(width: usize, height: usize, layout: ChannelLayout, data: Vec<f32>) -> Self {
        debug_assert_eq!(data.len(), width * height * layout.channels());
        Image {
            width,
            height,
            layout,
            data: Arc::new(data),
            pending: None,
            attrs: BTreeMap::new(),
        }
    }

    /// The layout a consumer sees: the pending map's output, or the stored layout.
    pub fn logical_layout(&self) -> &ChannelLayout {
        match &self.pending {
            Some(m) => &m.output,
            None => &self.layout,
        }
    }

    pub fn stored_channels(&self) -> usize {
        self.layout.channels()
    }

    pub fn channels(&self) -> usize {
        self.logical_layout().channels()
    }

    pub fn pixels(&self) -> usize {
        self.width * self.height
    }

    /// Compose a per-pixel linear map after this image's logical channels, without touching the
    /// pixels (design.md §3.3).
    pub fn then_linear(&self, map: &LinearMap) -> Image {
        let composed = match &self.pending {
            Some(p) => map.compose(p),
            None => map.clone(),
        };
        Image {
            width: self.width,
            height: self.height,
            layout: self.layout.clone(),
            data: self.data.clone(),
            pending: Some(Arc::new(composed)),
            attrs: self.attrs.clone(),
        }
    }

    /// Apply the pending map, if any, and return an image whose stored channels are its logical
    /// ones. Deterministic for any thread count: each pixel is computed independently.
    pub fn materialize(&self) -> Image {
        let Some(map) = &self.pending else {
            return self.clone();
        };
        use rayon::prelude::*;
        let (ci, co) = (map.cols(), map.rows());
        let m: Vec<f32> = map.data.iter().map(|&v| v as f32).collect();
        let mut out = vec![0.0f32; self.pixels() * co];
        out.par_chunks_mut(co * 4096)
            .zip(self.data.par_chunks(ci * 4096))
            .for_each(|(o, s)| {
                for (op, sp) in o.chunks_exact_mut(co).zip(s.chunks_exact(ci)) {
                    for (r, v) in op.iter_mut().enumerate() {
                        let row = &m[r * ci..(r + 1) * ci];
                        let mut acc = 0.0f32;
                        for (a, b) in row.iter().zip(sp) {
                            acc += a * b;
                        }
                        *v = acc;
                    }
                }
            });
        Image {
            width: self.width,
            height: self.height,
            layout: map.output.clone(),
            data: Arc::new(out),
            pending: None,
            attrs: self.attrs.clone(),
        }
    }

    /// Bytes of pixel storage (what the stats report).
    pub fn byte_size(&self) -> u64 {
        (self.data.len() * 4) as u64
    }
}

/// One bracketed exposure: integer code values as read from the file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Exposure {
    pub path: PathBuf,
    /// Exposure time Δt in seconds.
    pub time: f64,
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    /// 8 or 16.
    pub bit_depth: u32,
    /// Interleaved code values, `height × width × channels`.
    pub data: Vec<u16>,
}

/// A bracketed exposure stack, sorted by exposure time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExposureStack {
    pub exposures: Vec<Exposure>,
    pub camera: String,
}

/// A cell of a [`Table`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Cell {
    Num(f64),
    Text(String),
    Bool(bool),
}

/// A generic table: reports, response curves, statistics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Table {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<Cell>>,
}

/// What a sink node produced: a file on disk and the hash of its bytes, so the scheduler can
/// tell when the file was deleted or changed behind its back.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileRecord {
    pub path: PathBuf,
    pub hash: [u8; 32],
    pub bytes: u64,
}

/// A value on an edge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Value {
    Samples(SampleSet),
    Illuminant(Illuminant),
    Sensitivity(Sensitivity),
    LinearMap(LinearMap),
    Image(Image),
    Exposures(ExposureStack),
    Table(Table),
    Files(Vec<FileRecord>),
}

/// The type of a port. Validation checks that each edge's source can feed its destination
/// ([`PortType::accepts`]); the node then matches on the value it actually gets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PortType {
    Samples,
    Illuminant,
    Sensitivity,
    LinearMap,
    Image,
    Exposures,
    Table,
    Files,
    /// An `Image` or a `Samples` set. Every per-channel linear stage of Step B (Wiener
    /// reconstruction, × E(λ), the CMFs, the display matrix) applies the same map to one
    /// colour per pixel or one per sample, and outputs the kind it was given.
    ImageOrSamples,
    /// A `Samples` set or a `Table`: what a CSV writer turns into rows.
    SamplesOrTable,
    /// Accepts any value. Kept for host-defined nodes (Python) that declare it; no built-in
    /// port uses it, since each takes a known set of kinds.
    Any,
}

impl PortType {
    /// The concrete kinds a value on a port of this type can have (`Any`: all of them).
    pub fn kinds(self) -> &'static [PortType] {
        use PortType::*;
        match self {
            Samples => &[Samples],
            Illuminant => &[Illuminant],
            Sensitivity => &[Sensitivity],
            LinearMap => &[LinearMap],
            Image => &[Image],
            Exposures => &[Exposures],
            Table => &[Table],
            Files => &[Files],
            ImageOrSamples => &[Image, Samples],
            SamplesOrTable => &[Samples, Table],
            Any => &[
                Samples,
                Illuminant,
                Sensitivity,
                LinearMap,
                Image,
                Exposures,
                Table,
                Files,
            ],
        }
    }

    /// Whether an output (or a value) of type `other` can feed an input of this type: some
    /// kind `other` may carry is one this port takes. A union source into a narrower port
    /// (`ImageOrSamples` into `Image`) passes, since which kind it carries depends on what
    /// reaches its node; the node checks the value it gets. A value's own type is always a
    /// single kind, so for values this is plain membership.
    pub fn accepts(self, other: PortType) -> bool {
        let mine = self.kinds();
        other.kinds().iter().any(|k| mine.contains(k))
    }

    pub fn name(self) -> &'static str {
        match self {
            PortType::Samples => "Samples",
            PortType::Illuminant => "Illuminant",
            PortType::Sensitivity => "Sensitivity",
            PortType::LinearMap => "LinearMap",
            PortType::Image => "Image",
            PortType::Exposures => "Exposures",
            PortType::Table => "Table",
            PortType::Files => "Files",
            PortType::ImageOrSamples => "ImageOrSamples",
            PortType::SamplesOrTable => "SamplesOrTable",
            PortType::Any => "Any",
        }
    }
}

impl std::fmt::Display for PortType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Value {
    pub fn port_type(&self) -> PortType {
        match self {
            Value::Samples(_) => PortType::Samples,
            Value::Illuminant(_) => PortType::Illuminant,
            Value::Sensitivity(_) => PortType::Sensitivity,
            Value::LinearMap(_) => PortType::LinearMap,
            Value::Image(_) => PortType::Image,
            Value::Exposures(_) => PortType::Exposures,
            Value::Table(_) => PortType::Table,
            Value::Files(_) => PortType::Files,
        }
    }

    /// Approximate payload size in bytes, for the run statistics.
    pub fn byte_size(&self) -> u64 {
        match self {
            Value::Samples(s) => (s.data.len() * 8) as u64,
            Value::Illuminant(i) => (i.values.len() * 8) as u64,
            Value::Sensitivity(s) => (s.data.len() * 8) as u64,
            Value::LinearMap(m) => (m.data.len() * 8) as u64,
            Value::Image(i) => i.byte_size(),
            Value::Exposures(e) => e.exposures.iter().map(|x| x.data.len() as u64 * 2).sum(),
            Value::Table(t) => t
                .rows
                .iter()
                .flatten()
                .map(|c| match c {
                    Cell::Text(s) => s.len() as u64,
                    _ => 8,
                })
                .sum(),
            Value::Files(f) => f.iter().map(|r| r.bytes).sum(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn named(n: usize) -> ChannelLayout {
        ChannelLayout::Named((0..n).map(|i| format!("c{i}")).collect())
    }

    #[test]
    fn a_port_accepts_a_source_that_can_carry_one_of_its_kinds() {
        use PortType::*;
        // (destination, source, accepted): the Step B union takes either of its kinds and
        // nothing else; a union source may feed a port of one of its kinds (the value is
        // checked when it arrives), never one of neither.
        let cases = [
            (ImageOrSamples, Image, true),
            (ImageOrSamples, Samples, true),
            (ImageOrSamples, ImageOrSamples, true),
            (ImageOrSamples, Table, false),
            (ImageOrSamples, Illuminant, false),
            (ImageOrSamples, LinearMap, false),
            (Image, ImageOrSamples, true),
            (Table, ImageOrSamples, false),
            (SamplesOrTable, Table, true),
            (SamplesOrTable, Samples, true),
            (SamplesOrTable, Image, false),
            (SamplesOrTable, ImageOrSamples, true),
            (Any, Table, true),
            (Image, Any, true),
            (Image, Image, true),
            (Image, Samples, false),
        ];
        for (to, from, ok) in cases {
            assert_eq!(to.accepts(from), ok, "{to} <- {from}");
        }
    }

    #[test]
    fn pending_maps_compose_to_the_same_pixels_as_applying_them_in_turn() {
        // Round trip: (B∘A) applied once equals A then B applied pixel by pixel.
        let img = Image::new(
            3,
            2,
            named(2),
            vec![
                1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0,
            ],
        );
        let a = LinearMap {
            input: named(2),
            output: named(3),
            data: vec![1.0, 0.0, 0.0, 1.0, 0.5, 0.25],
        };
        let b = LinearMap {
            input: named(3),
            output: named(1),
            data: vec![2.0, -1.0, 4.0],
        };
        let fused = img.then_linear(&a).then_linear(&b).materialize();
        let stepwise = img
            .then_linear(&a)
            .materialize()
            .then_linear(&b)
            .materialize();
        assert_eq!(fused.channels(), 1);
        assert_eq!(fused.layout, named(1));
        for (x, y) in fused.data.iter().zip(stepwise.data.iter()) {
            assert!((x - y).abs() < 1e-5, "{x} vs {y}");
        }
        // Pixel 0: a·[1,2] = [1, 2, 1.0]; b·that = 2 − 2 + 4 = 4.
        assert!((fused.data[0] - 4.0).abs() < 1e-6);
    }
}
