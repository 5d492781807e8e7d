//! The params of a Python node: a schema from the decorator's `params={name: default}` and a
//! RON parser for it that reports located errors exactly as a built-in node's serde params do.
//!
//! The params text of a graph entry is deserialized through serde with `ron`'s own
//! deserializer (a [`DeserializeSeed`] that knows the schema), so an unknown field, a repeated
//! field or a value of the wrong type is a `ron` error with the 1-based line and column inside
//! the params text; the loader maps that into the graph file, as for any node.

use std::fmt;

use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Serialize;
use specgraph_core::ParamError;

/// The type of one param, taken from its default's Python type.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    Bool,
    Int,
    Float,
    Str,
    List(Box<Kind>),
}

impl Kind {
    pub fn describe(&self) -> String {
        match self {
            Kind::Bool => "bool".into(),
            Kind::Int => "int".into(),
            Kind::Float => "float".into(),
            Kind::Str => "str".into(),
            Kind::List(k) => format!("list[{}]", k.describe()),
        }
    }
}

/// A param value; serialised untagged it is the RON the cache key sees.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PValue {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    List(Vec<PValue>),
}

/// Field names and kinds, in declaration order, with their defaults.
#[derive(Clone, Debug)]
pub struct Schema {
    /// `'static` because serde's "expected one of …" messages take static names; a schema is
    /// made once per node type registration, so the few leaked bytes are bounded.
    pub names: &'static [&'static str],
    pub kinds: Vec<Kind>,
    pub defaults: Vec<PValue>,
}

impl Schema {
    pub fn new(fields: Vec<(String, Kind, PValue)>) -> Schema {
        let names: Vec<&'static str> = fields
            .iter()
            .map(|(n, _, _)| &*Box::leak(n.clone().into_boxed_str()))
            .collect();
        Schema {
            names: Box::leak(names.into_boxed_slice()),
            kinds: fields.iter().map(|(_, k, _)| k.clone()).collect(),
            defaults: fields.into_iter().map(|(_, _, d)| d).collect(),
        }
    }

    /// Parse params text (`None` = every default) into one value per field.
    pub fn parse(&self, text: Option<&str>) -> Result<Vec<PValue>, ParamError> {
        let Some(text) = text else {
            return Ok(self.defaults.clone());
        };
        ron::Options::default()
            .from_str_seed(text, ParamsSeed(self))
            .map_err(|e| ParamError {
                message: e.code.to_string(),
                line: e.position.line,
                col: e.position.col,
                help: None,
            })
    }

    /// Canonical RON of parsed values: every field, in declaration order.
    pub fn canonical(&self, values: &[PValue]) -> String {
        let body: Vec<String> = self
            .names
            .iter()
            .zip(values)
            .map(|(n, v)| format!("{n}:{}", ron::ser::to_string(v).unwrap_or_default()))
            .collect();
        format!("({})", body.join(","))
    }

    /// The defaults as RON, for the node catalogue.
    pub fn default_ron(&self) -> String {
        self.canonical(&self.defaults)
    }
}

struct ParamsSeed<'s>(&'s Schema);

impl<'de> DeserializeSeed<'de> for ParamsSeed<'_> {
    type Value = Vec<PValue>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_struct("", self.0.names, self)
    }
}

impl<'de> Visitor<'de> for ParamsSeed<'_> {
    type Value = Vec<PValue>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "a params struct `({}: …)`", self.0.names.join(": …, "))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let s = self.0;
        let mut values = s.defaults.clone();
        let mut seen = vec![false; values.len()];
        while let Some(key) = map.next_key_seed(FieldName)? {
            let Some(i) = s.names.iter().position(|n| *n == key) else {
                return Err(de::Error::unknown_field(&key, s.names));
            };
            if std::mem::replace(&mut seen[i], true) {
                return Err(de::Error::duplicate_field(s.names[i]));
            }
            values[i] = map.next_value_seed(KindSeed(&s.kinds[i]))?;
        }
        Ok(values)
    }
}

/// A struct field name: RON writes it as an identifier, not a string.
struct FieldName;

impl<'de> DeserializeSeed<'de> for FieldName {
    type Value = String;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<String, D::Error> {
        d.deserialize_identifier(self)
    }
}

impl<'de> Visitor<'de> for FieldName {
    type Value = String;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a param name")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<String, E> {
        Ok(v.to_string())
    }
}

struct KindSeed<'k>(&'k Kind);

impl<'de> DeserializeSeed<'de> for KindSeed<'_> {
    type Value = PValue;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<PValue, D::Error> {
        use serde::Deserialize;
        Ok(match self.0 {
            Kind::Bool => PValue::Bool(bool::deserialize(d)?),
            Kind::Int => PValue::Int(i64::deserialize(d)?),
            Kind::Float => PValue::Float(f64::deserialize(d)?),
            Kind::Str => PValue::Str(String::deserialize(d)?),
            Kind::List(k) => PValue::List(d.deserialize_seq(ListVisitor(k))?),
        })
    }
}

struct ListVisitor<'k>(&'k Kind);

impl<'de> Visitor<'de> for ListVisitor<'_> {
    type Value = Vec<PValue>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "a list of {}", self.0.describe())
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut out = Vec::new();
        while let Some(v) = seq.next_element_seed(KindSeed(self.0))? {
            out.push(v);
        }
        Ok(out)
    }
}
