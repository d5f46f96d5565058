//! ROS 2 `.msg` definitions in MCAP's `ros2msg` schema form: a parser, a structural
//! fingerprint, and a schema-driven (dynamic) CDR decoder.
//!
//! An MCAP `ros2msg` schema is the root type's `.msg` text followed by the text of every type
//! it uses, each introduced by a line of 80 `=` and a `MSG: package/Type` line:
//!
//! ```text
//! std_msgs/Header header
//! float64 speed
//! ================================================================================
//! MSG: std_msgs/Header
//! builtin_interfaces/Time stamp
//! string frame_id
//! ================================================================================
//! MSG: builtin_interfaces/Time
//! int32 sec
//! uint32 nanosec
//! ```
//!
//! The log reader uses [`Schema::layout`] to check that a file's schema has exactly the field
//! layout it decodes (comments, constants and default values are ignored), so a log written
//! with a different version of a message type is rejected instead of decoded into nonsense.
//!
//! ```
//! use infraloc_io::log::msgdef::{Schema, Value};
//! use infraloc_io::log::cdr::CdrWriter;
//!
//! let text = "uint8 a\nfloat64 b # comment\nstring[] c\n";
//! let schema = Schema::parse("demo_msgs/msg/Demo", text).unwrap();
//! assert_eq!(schema.layout().unwrap(), "{a:uint8,b:float64,c:string[]}");
//!
//! let mut w = CdrWriter::new();
//! w.u8(1);
//! w.f64(2.0);
//! w.seq_len(1).unwrap();
//! w.string("x").unwrap();
//! let v = schema.decode(&w.into_bytes()).unwrap();
//! assert_eq!(v.get("b"), Some(&Value::Float(2.0)));
//! ```

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::cdr::{CdrError, CdrReader};

/// The separator line between concatenated definitions (80 `=`).
pub const SEPARATOR: &str =
    "================================================================================";

/// How a field repeats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArrayKind {
    /// A single value.
    Single,
    /// `T[N]`: exactly N values, no length prefix in CDR.
    Fixed(usize),
    /// `T[<=N]`: a sequence of at most N values.
    Bounded(usize),
    /// `T[]`: a sequence.
    Unbounded,
}

/// One field of a message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    /// Field name.
    pub name: String,
    /// A primitive type name (`float64`, `string`, ...) or a message type `package/Type`.
    pub type_name: String,
    /// Whether and how it repeats.
    pub array: ArrayKind,
}

/// One message type's definition (fields only; constants are parsed and dropped).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MessageDef {
    /// `package/Type`.
    pub name: String,
    /// Fields in declaration order.
    pub fields: Vec<Field>,
}

/// A parsed, self-contained `ros2msg` schema: the root type and every type it uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schema {
    /// The root type, `package/Type`.
    pub root: String,
    /// All definitions by `package/Type`, root included.
    pub defs: BTreeMap<String, MessageDef>,
}

/// A decoded value, as [`Schema::decode`] returns it.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `bool`.
    Bool(bool),
    /// Signed integers (`int8` ... `int64`).
    Int(i64),
    /// Unsigned integers (`uint8`/`byte`/`char` ... `uint64`).
    UInt(u64),
    /// `float32` (widened) and `float64`.
    Float(f64),
    /// `string`.
    String(String),
    /// Arrays and sequences.
    Array(Vec<Value>),
    /// A nested message: fields in order.
    Struct(Vec<(String, Value)>),
}

impl Value {
    /// The field `name` of a struct value.
    pub fn get(&self, name: &str) -> Option<&Value> {
        match self {
            Value::Struct(fields) => fields.iter().find(|(n, _)| n == name).map(|(_, v)| v),
            _ => None,
        }
    }

    /// A value by dotted path, with array indices as numbers: `"results.0.hypothesis.score"`.
    pub fn path(&self, path: &str) -> Option<&Value> {
        let mut v = self;
        for part in path.split('.') {
            v = match v {
                Value::Array(items) => items.get(part.parse::<usize>().ok()?)?,
                _ => v.get(part)?,
            };
        }
        Some(v)
    }
}

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// `pkg/msg/Type` or `pkg/Type` -> `pkg/Type`.
pub fn normalize_type_name(name: &str) -> String {
    let parts: Vec<&str> = name.trim().split('/').collect();
    match parts.as_slice() {
        [pkg, "msg", ty] => format!("{pkg}/{ty}"),
        _ => name.trim().to_string(),
    }
}

/// Whether `type_name` is a primitive (`float64`, `string`, ...) rather than a message type.
pub fn is_primitive(type_name: &str) -> bool {
    PRIMITIVES.contains(&type_name)
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

impl Schema {
    /// Parses a concatenated `ros2msg` schema whose root type is `root` (`pkg/msg/Type` or
    /// `pkg/Type`). Checks field syntax, duplicate names and that every referenced type is
    /// defined; the error names the type and line.
    pub fn parse(root: &str, text: &str) -> Result<Schema, String> {
        let root = normalize_type_name(root);
        let mut defs = BTreeMap::new();
        let mut current_name = root.clone();
        let mut current_lines: Vec<(usize, &str)> = Vec::new();
        let mut expect_msg_line = false;
        let mut sections: Vec<(String, Vec<(usize, &str)>)> = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let lineno = i + 1;
            let t = line.trim();
            if t.len() >= 3 && t.chars().all(|c| c == '=') {
                sections
                    .push((std::mem::take(&mut current_name), std::mem::take(&mut current_lines)));
                expect_msg_line = true;
                continue;
            }
            if expect_msg_line {
                if t.is_empty() {
                    continue;
                }
                let Some(name) = t.strip_prefix("MSG:") else {
                    return Err(format!(
                        "line {lineno}: expected `MSG: package/Type` after a separator, found {t:?}"
                    ));
                };
                current_name = normalize_type_name(name);
                expect_msg_line = false;
                continue;
            }
            current_lines.push((lineno, line));
        }
        if expect_msg_line {
            return Err("schema ends with a separator but no `MSG:` line".into());
        }
        sections.push((current_name, current_lines));

        for (name, lines) in sections {
            let def = parse_definition(&name, &lines)?;
            if defs.insert(name.clone(), def).is_some() {
                return Err(format!("type {name} is defined twice"));
            }
        }
        let schema = Schema { root, defs };
        for def in schema.defs.values() {
            for f in &def.fields {
                if !PRIMITIVES.contains(&f.type_name.as_str())
                    && !schema.defs.contains_key(&f.type_name)
                {
                    return Err(format!(
                        "type {} field `{}` uses {}, which the schema does not define",
                        def.name, f.name, f.type_name
                    ));
                }
            }
        }
        if !schema.defs.contains_key(&schema.root) {
            return Err(format!("root type {} is not defined", schema.root));
        }
        Ok(schema)
    }

    /// A canonical, comment- and constant-free fingerprint of the root type's layout with every
    /// nested type expanded, e.g. `{header:{stamp:{sec:int32,nanosec:uint32},frame_id:string},speed:float64}`.
    /// Two schemas with the same layout encode identically in CDR.
    pub fn layout(&self) -> Result<String, String> {
        let mut out = String::new();
        self.layout_of(&self.root, &mut out, 0)?;
        Ok(out)
    }

    fn layout_of(&self, ty: &str, out: &mut String, depth: usize) -> Result<(), String> {
        if depth > 32 {
            return Err(format!("type {ty} nests more than 32 levels (recursive?)"));
        }
        if PRIMITIVES.contains(&ty) {
            out.push_str(ty);
            return Ok(());
        }
        let def = self.defs.get(ty).ok_or_else(|| format!("type {ty} is not defined"))?;
        out.push('{');
        for (i, f) in def.fields.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            out.push_str(&f.name);
            out.push(':');
            self.layout_of(&f.type_name, out, depth + 1)?;
            match f.array {
                ArrayKind::Single => {}
                ArrayKind::Fixed(n) => {
                    let _ = write!(out, "[{n}]");
                }
                ArrayKind::Bounded(n) => {
                    let _ = write!(out, "[<={n}]");
                }
                ArrayKind::Unbounded => out.push_str("[]"),
            }
        }
        out.push('}');
        Ok(())
    }

    /// Decodes a CDR payload (encapsulation header included) of the root type into a
    /// [`Value`] tree, driven by this schema alone.
    pub fn decode(&self, payload: &[u8]) -> Result<Value, CdrError> {
        let mut r = CdrReader::new(payload)?;
        let v = self.decode_type(&self.root, &mut r, 0)?;
        r.finish()?;
        Ok(v)
    }

    fn decode_type(
        &self,
        ty: &str,
        r: &mut CdrReader<'_>,
        depth: usize,
    ) -> Result<Value, CdrError> {
        let def = match self.defs.get(ty) {
            Some(d) if depth <= 32 => d,
            _ => {
                return Err(CdrError {
                    offset: r.position(),
                    message: format!("type {ty} is not decodable"),
                    non_finite: false,
                });
            }
        };
        let mut fields = Vec::with_capacity(def.fields.len());
        for f in &def.fields {
            let v = match f.array {
                ArrayKind::Single => self.decode_one(&f.type_name, &f.name, r, depth)?,
                ArrayKind::Fixed(n) => {
                    let mut items = Vec::with_capacity(n.min(r.remaining()));
                    for _ in 0..n {
                        items.push(self.decode_one(&f.type_name, &f.name, r, depth)?);
                    }
                    Value::Array(items)
                }
                ArrayKind::Bounded(_) | ArrayKind::Unbounded => {
                    let n = r.seq_len(&f.name, 1)?;
                    let mut items = Vec::with_capacity(n);
                    for _ in 0..n {
                        items.push(self.decode_one(&f.type_name, &f.name, r, depth)?);
                    }
                    Value::Array(items)
                }
            };
            fields.push((f.name.clone(), v));
        }
        Ok(Value::Struct(fields))
    }

    fn decode_one(
        &self,
        ty: &str,
        name: &str,
        r: &mut CdrReader<'_>,
        depth: usize,
    ) -> Result<Value, CdrError> {
        Ok(match ty {
            "bool" => Value::Bool(r.bool(name)?),
            "byte" | "char" | "uint8" => Value::UInt(r.u8(name)?.into()),
            "int8" => Value::Int(r.i8(name)?.into()),
            "uint16" => Value::UInt(r.u16(name)?.into()),
            "int16" => Value::Int(r.i16(name)?.into()),
            "uint32" => Value::UInt(r.u32(name)?.into()),
            "int32" => Value::Int(r.i32(name)?.into()),
            "uint64" => Value::UInt(r.u64(name)?),
            "int64" => Value::Int(r.i64(name)?),
            "float32" => Value::Float(r.f32(name)?.into()),
            "float64" => Value::Float(r.f64(name)?),
            "string" => Value::String(r.string(name)?),
            "wstring" => {
                return Err(CdrError {
                    offset: r.position(),
                    message: format!("field `{name}`: wstring is not supported"),
                    non_finite: false,
                });
            }
            _ => self.decode_type(ty, r, depth + 1)?,
        })
    }
}

pub(crate) fn parse_definition(name: &str, lines: &[(usize, &str)]) -> Result<MessageDef, String> {
    let package = name.split('/').next().unwrap_or_default();
    let mut fields: Vec<Field> = Vec::new();
    for &(lineno, raw) in lines {
        let err = |what: &str| format!("type {name}, line {lineno}: {what}: {raw:?}");
        // Split off comments. A string constant's value may contain '#', so only strip a
        // comment before the first '=' on such lines.
        let code = match (raw.find('='), raw.find('#')) {
            (Some(eq), Some(hash)) if eq < hash && raw.trim_start().starts_with("string") => raw,
            (_, Some(hash)) => &raw[..hash],
            _ => raw,
        };
        let code = code.trim();
        if code.is_empty() {
            continue;
        }
        let (type_tok, rest) =
            code.split_once(char::is_whitespace).ok_or_else(|| err("expected `TYPE NAME`"))?;
        let rest = rest.trim();
        // Constants: `TYPE NAME=VALUE` (spaces around '=' allowed).
        if let Some((cname, _value)) = rest.split_once('=') {
            let cname = cname.trim();
            if !is_identifier(cname) {
                return Err(err("bad constant name"));
            }
            continue;
        }
        let field_name = rest.split_whitespace().next().unwrap_or_default();
        if !is_identifier(field_name) {
            return Err(err("bad field name"));
        }
        // (A default value may follow the name; it does not change the layout.)
        let (base, array) = match type_tok.find('[') {
            None => (type_tok, ArrayKind::Single),
            Some(open) => {
                let inner =
                    type_tok[open + 1..].strip_suffix(']').ok_or_else(|| err("unclosed `[`"))?;
                let array = if inner.is_empty() {
                    ArrayKind::Unbounded
                } else if let Some(n) = inner.strip_prefix("<=") {
                    ArrayKind::Bounded(n.parse().map_err(|_| err("bad array bound"))?)
                } else {
                    ArrayKind::Fixed(inner.parse().map_err(|_| err("bad array size"))?)
                };
                (&type_tok[..open], array)
            }
        };
        // Bounded strings (`string<=N`) encode like strings.
        let base = match base.split_once("<=") {
            Some((b @ ("string" | "wstring"), n)) => {
                n.parse::<usize>().map_err(|_| err("bad string bound"))?;
                b
            }
            Some(_) => return Err(err("only strings may be bounded with `<=`")),
            None => base,
        };
        let type_name = if PRIMITIVES.contains(&base) {
            base.to_string()
        } else if base.contains('/') {
            normalize_type_name(base)
        } else if base == "Header" {
            "std_msgs/Header".to_string()
        } else if is_identifier(base) {
            format!("{package}/{base}")
        } else {
            return Err(err("bad type name"));
        };
        if fields.iter().any(|f| f.name == field_name) {
            return Err(err("duplicate field name"));
        }
        fields.push(Field { name: field_name.to_string(), type_name, array });
    }
    Ok(MessageDef { name: name.to_string(), fields })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_concatenated_schema_with_relative_types() {
        let text = format!(
            "Header header\nPoint2D[<=4] pts\nuint8 A=1\nstring<=8 s \"x\"\n{SEPARATOR}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n{SEPARATOR}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n{SEPARATOR}\nMSG: demo/Point2D\nfloat64 x\nfloat64 y\n"
        );
        let s = Schema::parse("demo/msg/Foo", &text).unwrap();
        assert_eq!(
            s.layout().unwrap(),
            "{header:{stamp:{sec:int32,nanosec:uint32},frame_id:string},pts:{x:float64,y:float64}[<=4],s:string}"
        );
    }

    #[test]
    fn rejects_missing_dependency_and_bad_lines() {
        assert!(Schema::parse("a/B", "c/D d\n").unwrap_err().contains("c/D"));
        assert!(Schema::parse("a/B", "float64\n").is_err());
        assert!(Schema::parse("a/B", "float64 x\nfloat64 x\n").is_err());
        assert!(Schema::parse("a/B", &format!("float64 x\n{SEPARATOR}\nfloat64 y\n")).is_err());
        assert!(Schema::parse("a/B", "float64[3 x\n").is_err());
    }
}
