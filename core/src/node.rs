//! The node interface: what a node declares (descriptor, ports, params) and how it is evaluated.
//!
//! Two levels, as in pbrt-v4's split between an interface and its implementations:
//! - [`NodeType`] / [`NodeInstance`] are object-safe and are what the engine (and the plugin
//!   host) works with.
//! - [`Node`] is the typed convenience trait built-in nodes implement: the implementing struct
//!   *is* the node's param struct (`#[serde(default, deny_unknown_fields)]`), so a node file
//!   reads top to bottom: doc, params, ports, the maths, the evaluation, its tests.
//!
//! **Architecture Invariant:** nodes are pure functions of (params, inputs, the files they
//! declare, the run's wavelength grid). They never read the CLI's arguments or the environment;
//! the scheduler relies on this for its cache keys.

use std::collections::BTreeMap;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::grid::SpectralGrid;
use crate::value::*;

/// One input or output port.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct PortSpec {
    pub name: String,
    pub ty: PortType,
    /// For a list input: at least one element.
    pub required: bool,
    /// A list input: the graph connects it to a list of outputs, `"rows": ["a", "b.stats"]`,
    /// in an order that matters (and is part of the cache key). Nodes read it with
    /// [`Inputs::list`]. Absent in older descriptors, hence the default.
    #[serde(default)]
    pub many: bool,
    pub doc: String,
    /// For an output whose type is a union: the input whose kind it carries (a Step B stage
    /// given an `Image` outputs an `Image`). The loader narrows the output's type to what
    /// reaches that input in the graph, so a mis-wired consumer further down is refused when
    /// the graph is loaded, not after Step A has run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub follows: Option<String>,
}

impl PortSpec {
    /// A required input.
    pub fn input(name: &str, ty: PortType, doc: &str) -> Self {
        PortSpec {
            name: name.into(),
            ty,
            required: true,
            many: false,
            doc: doc.into(),
            follows: None,
        }
    }
    /// A list input (zero or more values of `ty`, in the graph's order).
    pub fn many(name: &str, ty: PortType, doc: &str) -> Self {
        PortSpec {
            required: false,
            many: true,
            ..PortSpec::input(name, ty, doc)
        }
    }
    /// An optional input.
    pub fn optional(name: &str, ty: PortType, doc: &str) -> Self {
        PortSpec {
            required: false,
            ..PortSpec::input(name, ty, doc)
        }
    }
    /// An output.
    pub fn output(name: &str, ty: PortType, doc: &str) -> Self {
        PortSpec::input(name, ty, doc)
    }
    /// This output carries the kind of the value on (one-value) input `input` ([`PortSpec::follows`]).
    pub fn follows(mut self, input: &str) -> Self {
        self.follows = Some(input.into());
        self
    }
}

/// Where a node type comes from. Plugin provenance is part of every cache key of its nodes.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub enum NodeOrigin {
    Builtin,
    Plugin {
        plugin: String,
        version: String,
        path: PathBuf,
    },
}

/// Everything `specgraph nodes` prints about a node type and validation checks against.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct NodeDescriptor {
    pub type_name: String,
    pub version: u32,
    /// The node's user doc (its file's top comment): a paragraph and a param table.
    pub doc: String,
    pub inputs: Vec<PortSpec>,
    /// The first output is the default port (`"node"` in a graph means `"node.<first>"`).
    pub outputs: Vec<PortSpec>,
    /// The default params as RON: the param schema a user reads.
    pub default_params: String,
    /// A sink writes files; its result is checked against the disk on every cache hit.
    pub sink: bool,
    pub origin: NodeOrigin,
}

impl NodeDescriptor {
    pub fn input(&self, name: &str) -> Option<&PortSpec> {
        self.inputs.iter().find(|p| p.name == name)
    }
    pub fn output(&self, name: &str) -> Option<&PortSpec> {
        self.outputs.iter().find(|p| p.name == name)
    }
}

/// A param struct that did not deserialize; `line`/`col` are 1-based within the params text
/// (0 when unknown), so the loader can point into the graph file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct ParamError {
    pub message: String,
    pub line: usize,
    pub col: usize,
    /// A hint, e.g. "did you mean `spp`?" for a misspelt param.
    pub help: Option<String>,
}

impl ParamError {
    pub fn unlocated(message: impl Into<String>) -> Self {
        ParamError {
            message: message.into(),
            line: 0,
            col: 0,
            help: None,
        }
    }
}

/// An error raised while evaluating a node. The scheduler attaches the node id.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error("input `{port}` is missing")]
    MissingInput { port: String },
    #[error("input `{port}`: expected {expected}, got {found}")]
    InputType {
        port: String,
        expected: String,
        found: String,
    },
    /// A problem with a file the node read or wrote; the message names what is wrong.
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },
    #[error("{0}")]
    Invalid(String),
    #[error("cancelled")]
    Cancelled,
}

impl NodeError {
    pub fn file(path: impl Into<PathBuf>, message: impl std::fmt::Display) -> Self {
        NodeError::File {
            path: path.into(),
            message: message.to_string(),
        }
    }
    pub fn invalid(message: impl std::fmt::Display) -> Self {
        NodeError::Invalid(message.to_string())
    }
}

/// What a node may know about the run it is part of.
pub struct EvalContext {
    pub node_id: String,
    pub grid: SpectralGrid,
    /// The graph file's folder, absolute ([`crate::files::graph_dir`]): relative paths in
    /// params resolve against it, once, through [`EvalContext::resolve`].
    pub base_dir: PathBuf,
    cancel: Arc<AtomicBool>,
    warnings: Mutex<Vec<String>>,
    notes: Mutex<Vec<String>>,
}

impl EvalContext {
    pub fn new(
        node_id: &str,
        grid: SpectralGrid,
        base_dir: &Path,
        cancel: Arc<AtomicBool>,
    ) -> Self {
        EvalContext {
            node_id: node_id.to_string(),
            grid,
            base_dir: base_dir.to_path_buf(),
            cancel,
            warnings: Mutex::new(Vec::new()),
            notes: Mutex::new(Vec::new()),
        }
    }

    /// A context for calling a node directly (tests, benchmarks, the `relight` command).
    pub fn standalone(grid: SpectralGrid, base_dir: &Path) -> Self {
        EvalContext::new(
            "standalone",
            grid,
            base_dir,
            Arc::new(AtomicBool::new(false)),
        )
    }

    /// Resolve a path from the params against the graph's folder.
    pub fn resolve(&self, p: impl AsRef<Path>) -> PathBuf {
        crate::files::resolve(&self.base_dir, p.as_ref())
    }

    /// A warning the CLI prints after the run (e.g. "12 pixels saturated in every exposure").
    pub fn warn(&self, msg: impl Into<String>) {
        if let Ok(mut w) = self.warnings.lock() {
            w.push(msg.into());
        }
    }

    /// An informational message (e.g. a plugin's info log), kept in the run report.
    pub fn note(&self, msg: impl Into<String>) {
        if let Ok(mut n) = self.notes.lock() {
            n.push(msg.into());
        }
    }

    pub fn take_notes(&self) -> Vec<String> {
        self.notes
            .lock()
            .map(|mut n| std::mem::take(&mut *n))
            .unwrap_or_default()
    }

    pub fn take_warnings(&self) -> Vec<String> {
        self.warnings
            .lock()
            .map(|mut w| std::mem::take(&mut *w))
            .unwrap_or_default()
    }

    /// Long loops poll this and return [`NodeError::Cancelled`].
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    pub fn check_cancel(&self) -> Result<(), NodeError> {
        if self.cancelled() {
            Err(NodeError::Cancelled)
        } else {
            Ok(())
        }
    }
}

/// The values on a node's input ports: one value per port, and the list of values of each
/// list port ([`PortSpec::many`]).
#[derive(Default, Clone)]
pub struct Inputs {
    map: BTreeMap<String, Arc<Value>>,
    lists: BTreeMap<String, Vec<Arc<Value>>>,
}

macro_rules! typed_input {
    ($fn:ident, $opt:ident, $variant:ident, $ty:ty) => {
        pub fn $fn(&self, port: &str) -> Result<&$ty, NodeError> {
            match self.get(port) {
                Some(Value::$variant(v)) => Ok(v),
                Some(other) => Err(NodeError::InputType {
                    port: port.into(),
                    expected: stringify!($variant).into(),
                    found: other.port_type().name().into(),
                }),
                None => Err(NodeError::MissingInput { port: port.into() }),
            }
        }
        pub fn $opt(&self, port: &str) -> Result<Option<&$ty>, NodeError> {
            match self.get(port) {
                None => Ok(None),
                Some(_) => self.$fn(port).map(Some),
            }
        }
    };
}

impl Inputs {
    pub fn new() -> Self {
        Inputs::default()
    }
    pub fn insert(&mut self, port: impl Into<String>, v: Arc<Value>) {
        self.map.insert(port.into(), v);
    }
    pub fn with(mut self, port: &str, v: Value) -> Self {
        self.insert(port, Arc::new(v));
        self
    }
    pub fn get(&self, port: &str) -> Option<&Value> {
        self.map.get(port).map(|v| v.as_ref())
    }
    pub fn iter(&self) -> impl Iterator<Item = (&String, &Arc<Value>)> {
        self.map.iter()
    }
    /// Append a value to list port `port`.
    pub fn push(&mut self, port: impl Into<String>, v: Arc<Value>) {
        self.lists.entry(port.into()).or_default().push(v);
    }
    /// Builder form of [`Inputs::push`].
    pub fn with_item(mut self, port: &str, v: Value) -> Self {
        self.push(port, Arc::new(v));
        self
    }
    /// The values of list port `port`, in the graph's order (empty when nothing is connected).
    pub fn list(&self, port: &str) -> &[Arc<Value>] {
        self.lists.get(port).map_or(&[], Vec::as_slice)
    }
    /// The list port's values as tables; an element of another type is an error naming its
    /// place, `rows[3]`.
    pub fn tables(&self, port: &str) -> Result<Vec<&Table>, NodeError> {
        self.list(port)
            .iter()
            .enumerate()
            .map(|(i, v)| match v.as_ref() {
                Value::Table(t) => Ok(t),
                other => Err(NodeError::InputType {
                    port: format!("{port}[{i}]"),
                    expected: "Table".into(),
                    found: other.port_type().name().into(),
                }),
            })
            .collect()
    }
    typed_input!(samples, samples_opt, Samples, SampleSet);
    typed_input!(illuminant, illuminant_opt, Illuminant, Illuminant);
    typed_input!(sensitivity, sensitivity_opt, Sensitivity, Sensitivity);
    typed_input!(linear_map, linear_map_opt, LinearMap, LinearMap);
    typed_input!(image, image_opt, Image, Image);
    typed_input!(exposures, exposures_opt, Exposures, ExposureStack);
    typed_input!(table, table_opt, Table, Table);
}

/// The values a node produced, by output port.
#[derive(Default, Debug)]
pub struct Outputs {
    pub map: BTreeMap<String, Value>,
}

impl Outputs {
    pub fn one(port: &str, v: Value) -> Self {
        let mut o = Outputs::default();
        o.map.insert(port.into(), v);
        o
    }
    pub fn with(mut self, port: &str, v: Value) -> Self {
        self.map.insert(port.into(), v);
        self
    }
    pub fn take(&mut self, port: &str) -> Option<Value> {
        self.map.remove(port)
    }
}

/// A node type as the engine sees it: object-safe, implemented by [`Builtin`] for typed nodes
/// and by the plugin host for plugin nodes.
pub trait NodeType: Send + Sync {
    fn descriptor(&self) -> &NodeDescriptor;
    /// Parse params (RON text; `None` = all defaults) into a configured instance.
    fn configure(&self, params: Option<&str>) -> Result<Arc<dyn NodeInstance>, ParamError>;
}

/// One part of a sharded evaluation (`specgraph run --shard I/N`): part `index` of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A node with its params fixed: ready to evaluate.
pub trait NodeInstance: Send + Sync {
    /// The params re-serialized with every default filled in: the cache key's view of them.
    fn canonical_params(&self) -> String;
    /// Files whose *content* the result depends on, resolved ([`crate::files::resolve`]) against
    /// `base_dir` (the graph's absolute folder) or the folder of the file that names them: the
    /// scheduler hashes their content into the cache key and `validate` checks they exist, and
    /// neither joins them to a folder again. A node may read small files here to find the
    /// files they name (a scene file's meshes, a glob's matches).
    fn file_dependencies(&self, _base_dir: &Path) -> Vec<PathBuf> {
        Vec::new()
    }
    /// What `validate` checks of those files once they are found to exist: a node whose file
    /// must parse (a spectral CSV) says here why it does not, before anything runs.
    fn check_files(&self, _base_dir: &Path) -> Result<(), String> {
        Ok(())
    }
    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError>;
    /// A shardable node (Step A) splits its evaluation into at most this many parts, each
    /// evaluated alone ([`NodeInstance::evaluate_shard`]) and joined by
    /// [`NodeInstance::assemble`] into exactly the bytes of [`NodeInstance::evaluate`].
    /// `None`: not shardable.
    fn max_shards(&self) -> Option<usize> {
        None
    }
    /// Whether a sink writes files with these params (a sink such as `synthetic_capture` writes
    /// only when asked to). The key of one that does holds the graph's folder: where its files
    /// land is part of its result. Only asked of sinks.
    fn writes_files(&self) -> bool {
        true
    }
    fn evaluate_shard(
        &self,
        _ctx: &EvalContext,
        _inputs: &Inputs,
        _shard: Shard,
    ) -> Result<Outputs, NodeError> {
        Err(NodeError::invalid("this node cannot be sharded"))
    }
    /// Join the parts of shards 0..count, in order.
    fn assemble(&self, _parts: Vec<Outputs>) -> Result<Outputs, NodeError> {
        Err(NodeError::invalid("this node cannot be sharded"))
    }
}

/// The typed node trait built-in nodes implement. See the module doc.
pub trait Node: Serialize + DeserializeOwned + Default + Send + Sync + 'static {
    const TYPE: &'static str;
    /// Bump when the node's output for the same params and inputs changes (invalidates caches).
    const VERSION: u32;
    const DOC: &'static str;
    const SINK: bool = false;
    fn inputs() -> Vec<PortSpec>;
    fn outputs() -> Vec<PortSpec>;
    /// Checks that need no inputs (spec grammar, ranges). They run when the graph is loaded, so a
    /// bad param is reported before any node runs.
    fn check(&self) -> Result<(), String> {
        Ok(())
    }
    /// See [`NodeInstance::file_dependencies`].
    fn files(&self, _base_dir: &Path) -> Vec<PathBuf> {
        Vec::new()
    }
    /// See [`NodeInstance::check_files`].
    fn check_files(&self, _base_dir: &Path) -> Result<(), String> {
        Ok(())
    }
    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError>;
    /// See [`NodeInstance::max_shards`].
    fn max_shards(&self) -> Option<usize> {
        None
    }
    /// See [`NodeInstance::writes_files`].
    fn writes_files(&self) -> bool {
        Self::SINK
    }
    /// See [`NodeInstance::evaluate_shard`].
    fn evaluate_shard(
        &self,
        _ctx: &EvalContext,
        _inputs: &Inputs,
        _shard: Shard,
    ) -> Result<Outputs, NodeError> {
        Err(NodeError::invalid("this node cannot be sharded"))
    }
    /// See [`NodeInstance::assemble`].
    fn assemble(&self, _parts: Vec<Outputs>) -> Result<Outputs, NodeError> {
        Err(NodeError::invalid("this node cannot be sharded"))
    }
}

/// Adapts a typed [`Node`] to [`NodeType`].
pub struct Builtin<N: Node> {
    descriptor: NodeDescriptor,
    _n: PhantomData<fn() -> N>,
}

impl<N: Node> Default for Builtin<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<N: Node> Builtin<N> {
    pub fn new() -> Self {
        Builtin {
            descriptor: NodeDescriptor {
                type_name: N::TYPE.into(),
                version: N::VERSION,
                doc: N::DOC.trim().into(),
                inputs: N::inputs(),
                outputs: N::outputs(),
                default_params: to_ron(&N::default()),
                sink: N::SINK,
                origin: NodeOrigin::Builtin,
            },
            _n: PhantomData,
        }
    }
}

/// Canonical RON of a param struct: fixed formatting, every field present.
pub fn to_ron<T: Serialize>(v: &T) -> String {
    ron::ser::to_string(v).unwrap_or_else(|e| format!("<unserializable params: {e}>"))
}

/// Deserialize typed params from RON text, mapping ron's error position.
pub fn params_from_ron<T: DeserializeOwned>(text: &str) -> Result<T, ParamError> {
    ron::Options::default().from_str::<T>(text).map_err(|e| {
        let (message, mut help) = describe_ron_error(&e.code);
        // What ron says when a field name is expected and a value comes: "Expected
        // identifier" for a string, "invalid std identifier `1`" for a number.
        let positional = matches!(
            e.code,
            ron::Error::ExpectedIdentifier
                | ron::Error::SuggestRawIdentifier(_)
                | ron::Error::InvalidIdentifier(_)
        );
        if help.is_none() && positional {
            help = expected_form::<T>(text, e.position.line, e.position.col);
        }
        ParamError {
            message,
            line: e.position.line,
            col: e.position.col,
            help,
        }
    })
}

/// `ron`'s message for a deserialization error, with its spacing fixed (`ron` 0.8 glues a word
/// to a name: "named `x`in `P`", "variant named `X`in enum `E`"), and a did-you-mean when a
/// field or variant name is misspelt (`sp` → `spp`), as node ids and ports have.
pub fn describe_ron_error(code: &ron::Error) -> (String, Option<String>) {
    let message = code.to_string().replace("`in ", "` in ");
    let help = match code {
        ron::Error::NoSuchStructField {
            expected, found, ..
        }
        | ron::Error::NoSuchEnumVariant {
            expected, found, ..
        } => crate::suggest::nearest(found, expected.iter().copied())
            .map(|n| format!("did you mean `{n}`?")),
        _ => None,
    };
    (message, help)
}

/// Which form a struct variant is written in, when it was given positionally: `Obj("x.obj")`
/// where `Obj(path: "x.obj")` is meant makes ron say only "Expected identifier". The first
/// field's name comes from the type itself: the same text with the variant's contents emptied,
/// `Obj()`, fails with ron's "missing field `path`". `None` when the error is not of that shape.
fn expected_form<T: DeserializeOwned>(text: &str, line: usize, col: usize) -> Option<String> {
    // Byte offset of the (1-based, in chars) error position.
    let line_start = match line {
        0 => return None,
        1 => 0,
        n => text.match_indices('\n').nth(n - 2)?.0 + 1,
    };
    let at = line_start
        + text[line_start..]
            .char_indices()
            .nth(col.saturating_sub(1))
            .map_or(text.len() - line_start, |(i, _)| i);
    // The error must sit just inside `Name(`, on or just after the first token there (ron
    // reports some errors after the token it read).
    let open = text[..at].rfind('(')?;
    if text[open + 1..at].contains([',', ':', '(', ')']) {
        return None;
    }
    let before = &text[..=open];
    let name_end = before[..open].trim_end().len();
    let name_start = before[..name_end]
        .rfind(|c: char| !(c.is_alphanumeric() || c == '_'))
        .map_or(0, |i| i + 1);
    let name = &before[name_start..name_end];
    if name.is_empty() || !name.starts_with(|c: char| c.is_ascii_uppercase()) {
        return None;
    }
    // Its matching `)`, skipping strings.
    let (mut depth, mut in_str, mut escaped) = (0usize, false, false);
    let mut close = None;
    for (i, c) in text[open..].char_indices() {
        match (in_str, escaped, c) {
            (true, true, _) => escaped = false,
            (true, false, '\\') => escaped = true,
            (true, false, '"') => in_str = false,
            (true, false, _) => {}
            (false, _, '"') => in_str = true,
            (false, _, '(') => depth += 1,
            (false, _, ')') => {
                depth -= 1;
                if depth == 0 {
                    close = Some(open + i);
                    break;
                }
            }
            _ => {}
        }
    }
    let probe = format!("{}{}", &text[..=open], &text[close?..]);
    match ron::Options::default().from_str::<T>(&probe) {
        Err(ron::error::SpannedError {
            code: ron::Error::MissingStructField { field, .. },
            ..
        }) => Some(format!(
            "`{name}` is written with named fields: `{name}({field}: …)`"
        )),
        _ => None,
    }
}

struct TypedInstance<N: Node>(N);

impl<N: Node> NodeInstance for TypedInstance<N> {
    fn canonical_params(&self) -> String {
        to_ron(&self.0)
    }
    fn file_dependencies(&self, base_dir: &Path) -> Vec<PathBuf> {
        self.0.files(base_dir)
    }
    fn check_files(&self, base_dir: &Path) -> Result<(), String> {
        self.0.check_files(base_dir)
    }
    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let mut out = self.0.evaluate(ctx, inputs)?;
        stamp_provenance(N::TYPE, &N::inputs(), inputs, &mut out);
        Ok(out)
    }
    fn max_shards(&self) -> Option<usize> {
        self.0.max_shards()
    }
    fn writes_files(&self) -> bool {
        self.0.writes_files()
    }
    fn evaluate_shard(
        &self,
        ctx: &EvalContext,
        inputs: &Inputs,
        shard: Shard,
    ) -> Result<Outputs, NodeError> {
        // Stamped as a whole evaluation is: the assembled image keeps the first part's attrs.
        let mut out = self.0.evaluate_shard(ctx, inputs, shard)?;
        stamp_provenance(N::TYPE, &N::inputs(), inputs, &mut out);
        Ok(out)
    }
    fn assemble(&self, parts: Vec<Outputs>) -> Result<Outputs, NodeError> {
        self.0.assemble(parts)
    }
}

/// Image attr naming the node type that produced the image (`specgraph.source` in its EXR).
pub const SOURCE_ATTR: &str = "source";
/// Image attr: the node types the image went through, oldest first, `a > b > c` (following each
/// node's first image input in port order; it starts at the first node that made an image).
pub const SOURCE_CHAIN_ATTR: &str = "source_chain";

/// Provenance of every image a node outputs: [`SOURCE_ATTR`] = `node_type` and
/// [`SOURCE_CHAIN_ATTR`] = the chain of its first image input (in `ports` order) followed by
/// `node_type`. Without it an image kept the `source` of whichever node first set one (a render
/// said `hdr_merge`).
pub fn stamp_provenance(node_type: &str, ports: &[PortSpec], inputs: &Inputs, out: &mut Outputs) {
    let upstream = ports.iter().find_map(|p| match inputs.get(&p.name) {
        Some(Value::Image(i)) => Some(
            i.attrs
                .get(SOURCE_CHAIN_ATTR)
                .or_else(|| i.attrs.get(SOURCE_ATTR))
                .cloned(),
        ),
        _ => None,
    });
    let chain = match upstream.flatten() {
        Some(c) => format!("{c} > {node_type}"),
        None => node_type.to_string(),
    };
    for v in out.map.values_mut() {
        if let Value::Image(img) = v {
            img.attrs.insert(SOURCE_ATTR.into(), node_type.into());
            img.attrs.insert(SOURCE_CHAIN_ATTR.into(), chain.clone());
        }
    }
}

impl<N: Node> NodeType for Builtin<N> {
    fn descriptor(&self) -> &NodeDescriptor {
        &self.descriptor
    }
    fn configure(&self, params: Option<&str>) -> Result<Arc<dyn NodeInstance>, ParamError> {
        let n: N = match params {
            None => N::default(),
            Some(text) => params_from_ron(text)?,
        };
        n.check().map_err(ParamError::unlocated)?;
        Ok(Arc::new(TypedInstance(n)))
    }
}
