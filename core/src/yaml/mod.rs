/*!
The one reader of the YAML that users hand in (`--params-file`, sphere files, `--config`): a
document parsed into [`Node`]s that each know their line and column, within [`Limits`] checked
while the parser goes, before anything grows: the nesting depth and the number of nodes, an alias
counted as every node it stands for (so an alias bomb is refused at its first alias past the
bound, not after gigabytes). Tags are refused: a tag changes what a value means, and none of these
files needs one. Plain scalars resolve by YAML 1.2's core schema (as serde_yaml and rcl read
numbers and booleans); quoted ones are strings.

An error says where and what kind of fault, never the text: a file the node was asked to read
over the network may hold anything (a password file), and a key may be megabytes long.
*/

mod events;

use std::collections::HashMap;

use events::{Event, Events};

/// Where a node starts: line and column, from 1.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Mark {
    /// Line, from 1.
    pub line: usize,
    /// Column, from 1.
    pub column: usize,
}

impl std::fmt::Display for Mark {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "line {}, column {}", self.line, self.column)
    }
}

/// How far a document may grow.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Deepest nesting of sequences and mappings.
    pub depth: usize,
    /// Most nodes, every alias counted as the nodes it stands for.
    pub nodes: usize,
}

/// A node's value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// `~`, `null`, or nothing.
    Null,
    /// `true` or `false` (any of YAML 1.2's spellings).
    Bool(bool),
    /// An integer (decimal, `0x`, `0o`).
    Int(i64),
    /// A number with a fraction or an exponent, `.inf` or `.nan`.
    Float(f64),
    /// Any other scalar: its text, and whether it was written plain (without quotes).
    Str {
        /// The text.
        text: String,
        /// Written without quotes (rcl reads `yes` and `on` of a plain scalar as true).
        plain: bool,
    },
    /// A sequence.
    Seq(Vec<Node>),
    /// A mapping, its pairs in the file's order (a key may come twice: the reader decides).
    Map(Vec<(Node, Node)>),
}

/// A value and where it starts.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    /// Where it starts.
    pub at: Mark,
    /// The value.
    pub value: Value,
}

/// Why a document was refused: where, and what kind of fault (never the document's text).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum YamlError {
    /// The text is not YAML (libyaml's own words: they name a construct, never the text).
    #[error("{at}: not YAML ({what})")]
    Syntax {
        /// Where.
        at: Mark,
        /// The parser's description of the fault.
        what: String,
    },
    /// Nested deeper than the bound.
    #[error("{at}: nested deeper than {max} levels")]
    TooDeep {
        /// Where.
        at: Mark,
        /// The bound.
        max: usize,
    },
    /// More nodes than the bound, aliases counted as what they stand for.
    #[error("{at}: more than {max} values (aliases counted as the values they repeat)")]
    TooManyNodes {
        /// Where.
        at: Mark,
        /// The bound.
        max: usize,
    },
    /// A tag (`!name`, `!!str`).
    #[error("{at}: a tag; tags are not accepted")]
    Tag {
        /// Where.
        at: Mark,
    },
    /// More than one document, or none.
    #[error("{at}: expected one YAML document")]
    Documents {
        /// Where.
        at: Mark,
    },
}

/// An open collection while its items are read: what it holds so far, its anchor, and the
/// node count before it opened (its size is the count at its close less that).
struct Open {
    at: Mark,
    items: Items,
    anchor: Option<Vec<u8>>,
    before: usize,
}

enum Items {
    Seq(Vec<Node>),
    /// The pairs, and a key waiting for its value.
    Map(Vec<(Node, Node)>, Option<Node>),
}

/// Parses `text` (one document) within `limits`.
pub fn parse(text: &str, limits: Limits) -> Result<Node, YamlError> {
    let mut reader = Reader { limits, nodes: 0, stack: Vec::new(), anchors: HashMap::new(), done: None, documents: 0 };
    let mut events = Events::new(text);
    loop {
        let (event, at) = events.next().map_err(|(at, what)| YamlError::Syntax { at, what })?;
        if matches!(event, Event::End) {
            break;
        }
        reader.take(event, at)?;
    }
    // No document at all (an empty file) is null, as YAML reads it.
    Ok(reader.done.unwrap_or(Node { at: Mark { line: 1, column: 1 }, value: Value::Null }))
}

struct Reader {
    limits: Limits,
    nodes: usize,
    stack: Vec<Open>,
    /// Each anchor's node and its size in nodes.
    anchors: HashMap<Vec<u8>, (Node, usize)>,
    done: Option<Node>,
    documents: usize,
}

impl Reader {
    /// One parser event: opens a collection, closes one, or places a scalar or an alias.
    fn take(&mut self, event: Event, at: Mark) -> Result<(), YamlError> {
        match event {
            Event::Frame | Event::End => Ok(()),
            Event::DocumentStart => {
                self.documents += 1;
                if self.documents > 1 {
                    return Err(YamlError::Documents { at });
                }
                Ok(())
            }
            Event::Scalar { tagged: true, .. } | Event::Open { tagged: true, .. } => Err(YamlError::Tag { at }),
            Event::Scalar { text, plain, anchor, .. } => {
                self.count(1, at)?;
                // A key keeps its text (a link named `1` or `true` is a name, not a number).
                let key = matches!(self.stack.last(), Some(Open { items: Items::Map(_, None), .. }));
                let value = if key { Value::Str { text, plain } } else { scalar(text, plain) };
                self.place(Node { at, value }, anchor, 1, at)
            }
            Event::Alias(id) => {
                let no_anchor = || YamlError::Syntax { at, what: "an alias of no anchor before it".into() };
                let (node, size) = self.anchors.get(&id).cloned().ok_or_else(no_anchor)?;
                self.count(size, at)?;
                self.place(Node { at, ..node }, None, size, at)
            }
            Event::Open { mapping, anchor, .. } => {
                let items = if mapping { Items::Map(Vec::new(), None) } else { Items::Seq(Vec::new()) };
                self.open(items, anchor, at)
            }
            Event::Close => self.close(at),
        }
    }

    fn count(&mut self, n: usize, at: Mark) -> Result<(), YamlError> {
        self.nodes = self.nodes.saturating_add(n);
        if self.nodes > self.limits.nodes {
            return Err(YamlError::TooManyNodes { at, max: self.limits.nodes });
        }
        Ok(())
    }

    fn open(&mut self, items: Items, anchor: Option<Vec<u8>>, at: Mark) -> Result<(), YamlError> {
        if self.stack.len() >= self.limits.depth {
            return Err(YamlError::TooDeep { at, max: self.limits.depth });
        }
        let before = self.nodes;
        self.count(1, at)?;
        self.stack.push(Open { at, items, anchor, before });
        Ok(())
    }

    fn close(&mut self, at: Mark) -> Result<(), YamlError> {
        let open = self.stack.pop().ok_or(YamlError::Syntax { at, what: "a collection closed that was not open".into() })?;
        let value = match open.items {
            Items::Seq(items) => Value::Seq(items),
            Items::Map(pairs, None) => Value::Map(pairs),
            Items::Map(_, Some(_)) => return Err(YamlError::Syntax { at, what: "a key without a value".into() }),
        };
        self.place(Node { at: open.at, value }, open.anchor, self.nodes - open.before, at)
    }

    /// Puts a finished node into the collection that is open (or makes it the document), and
    /// keeps it under its anchor.
    fn place(&mut self, node: Node, anchor: Option<Vec<u8>>, size: usize, at: Mark) -> Result<(), YamlError> {
        if let Some(a) = anchor {
            self.anchors.insert(a, (node.clone(), size));
        }
        match self.stack.last_mut().map(|o| &mut o.items) {
            None if self.done.is_some() => Err(YamlError::Documents { at }),
            None => {
                self.done = Some(node);
                Ok(())
            }
            Some(Items::Seq(items)) => {
                items.push(node);
                Ok(())
            }
            Some(Items::Map(pairs, key)) => {
                match key.take() {
                    None => *key = Some(node),
                    Some(k) => pairs.push((k, node)),
                }
                Ok(())
            }
        }
    }
}

/// An integer of the core schema: decimal (signed), `0o` octal or `0x` hexadecimal.
fn integer(t: &str) -> Option<i64> {
    if let Some(h) = t.strip_prefix("0x") {
        return (!h.is_empty() && h.bytes().all(|b| b.is_ascii_hexdigit())).then(|| i64::from_str_radix(h, 16).ok()).flatten();
    }
    if let Some(o) = t.strip_prefix("0o") {
        return (!o.is_empty() && o.bytes().all(|b| (b'0'..=b'7').contains(&b))).then(|| i64::from_str_radix(o, 8).ok()).flatten();
    }
    let digits = t.strip_prefix(['-', '+']).unwrap_or(t);
    (!digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())).then(|| t.parse().ok()).flatten()
}

/// A float of the core schema: `[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?`.
fn is_float(t: &str) -> bool {
    let t = t.strip_prefix(['-', '+']).unwrap_or(t);
    let (mantissa, exponent) = match t.find(['e', 'E']) {
        Some(k) => (&t[..k], Some(&t[k + 1..])),
        None => (t, None),
    };
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    let mantissa_ok = match mantissa.split_once('.') {
        Some(("", frac)) => digits(frac),
        Some((int, frac)) => digits(int) && (frac.is_empty() || digits(frac)),
        None => digits(mantissa),
    };
    let exponent_ok = exponent.is_none_or(|e| digits(e.strip_prefix(['-', '+']).unwrap_or(e)));
    mantissa_ok && exponent_ok
}

/// A plain scalar by YAML 1.2's core schema; a quoted one is text.
fn scalar(text: String, plain: bool) -> Value {
    if !plain {
        return Value::Str { text, plain };
    }
    match text.as_str() {
        "" | "~" | "null" | "Null" | "NULL" => return Value::Null,
        "true" | "True" | "TRUE" => return Value::Bool(true),
        "false" | "False" | "FALSE" => return Value::Bool(false),
        ".inf" | ".Inf" | ".INF" | "+.inf" | "+.Inf" | "+.INF" => return Value::Float(f64::INFINITY),
        "-.inf" | "-.Inf" | "-.INF" => return Value::Float(f64::NEG_INFINITY),
        ".nan" | ".NaN" | ".NAN" => return Value::Float(f64::NAN),
        _ => {}
    }
    if let Some(i) = integer(&text) {
        return Value::Int(i);
    }
    if is_float(&text) {
        if let Ok(x) = text.parse::<f64>() {
            return Value::Float(x);
        }
    }
    Value::Str { text, plain }
}

impl Node {
    /// What kind of value this is, in words (errors name the kind, never the value).
    pub fn kind(&self) -> &'static str {
        match self.value {
            Value::Null => "null",
            Value::Bool(_) => "a bool",
            Value::Int(_) | Value::Float(_) => "a number",
            Value::Str { .. } => "a string",
            Value::Seq(_) => "a sequence",
            Value::Map(_) => "a mapping",
        }
    }

    /// The text of a string.
    pub fn as_str(&self) -> Option<&str> {
        match &self.value {
            Value::Str { text, .. } => Some(text),
            _ => None,
        }
    }

    /// A number (an integer or a float).
    pub fn as_f64(&self) -> Option<f64> {
        match self.value {
            Value::Int(i) => Some(i as f64),
            Value::Float(x) => Some(x),
            _ => None,
        }
    }

    /// The items of a sequence.
    pub fn as_seq(&self) -> Option<&[Node]> {
        match &self.value {
            Value::Seq(items) => Some(items),
            _ => None,
        }
    }

    /// The pairs of a mapping, in the file's order.
    pub fn as_map(&self) -> Option<&[(Node, Node)]> {
        match &self.value {
            Value::Map(pairs) => Some(pairs),
            _ => None,
        }
    }

    /// The value of the last pair whose key is `key`: a later key wins, as PyYAML (and so
    /// cuRobo) and rcl read a mapping.
    pub fn get(&self, key: &str) -> Option<&Node> {
        self.as_map()?.iter().rev().find(|(k, _)| k.as_str() == Some(key)).map(|(_, v)| v)
    }

    /// The keys of a mapping that come again after their first time, with where each repeat is.
    pub fn repeated_keys(&self) -> Vec<(&str, Mark)> {
        let mut seen = std::collections::HashSet::new();
        let pairs = self.as_map().unwrap_or(&[]);
        pairs.iter().filter_map(|(k, _)| k.as_str().filter(|s| !seen.insert(*s)).map(|s| (s, k.at))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: Limits = Limits { depth: 16, nodes: 10_000 };

    fn doc(t: &str) -> Node {
        parse(t, LIMITS).unwrap_or_else(|e| panic!("{t:?}: {e}"))
    }

    #[test]
    fn scalars_resolve_by_the_core_schema_and_keys_keep_their_text() {
        let d = doc("a: 1\nb: -2.5e3\nc: .inf\nd: True\ne: ~\nf: '1'\ng: 0x1f\nh: 0.\ni: yes\n1: x\nj: 1_000\n");
        assert_eq!(d.get("a").unwrap().value, Value::Int(1));
        assert_eq!(d.get("b").unwrap().value, Value::Float(-2500.0));
        assert_eq!(d.get("c").unwrap().as_f64(), Some(f64::INFINITY));
        assert_eq!(d.get("d").unwrap().value, Value::Bool(true));
        assert_eq!(d.get("e").unwrap().value, Value::Null);
        assert_eq!(d.get("f").unwrap().value, Value::Str { text: "1".into(), plain: false });
        assert_eq!(d.get("g").unwrap().value, Value::Int(31));
        assert_eq!(d.get("h").unwrap().value, Value::Float(0.0));
        assert_eq!(d.get("i").unwrap().value, Value::Str { text: "yes".into(), plain: true });
        assert_eq!(d.get("1").unwrap().as_str(), Some("x"), "a key is its text");
        assert_eq!(d.get("j").unwrap().as_str(), Some("1_000"));
    }

    #[test]
    fn every_node_knows_its_place_and_a_later_key_wins() {
        let d = doc("top:\n  - {x: [1, 2], y: 3,}\n  - z\ntop: again\n");
        assert_eq!(d.get("top").unwrap().as_str(), Some("again"));
        assert_eq!(d.repeated_keys(), vec![("top", Mark { line: 4, column: 1 })]);
        let first = &d.as_map().unwrap()[0].1;
        let item = &first.as_seq().unwrap()[0];
        assert_eq!(item.at.line, 2);
        assert_eq!(item.get("x").unwrap().as_seq().unwrap()[1].at, Mark { line: 2, column: 13 });
        assert_eq!(item.get("y").unwrap().as_f64(), Some(3.0), "a trailing comma in a flow mapping, as cuRobo's files have");
    }

    #[test]
    fn aliases_expand_within_the_node_bound() {
        let d = doc("a: &x [1, 2, 3]\nb: *x\n");
        assert_eq!(d.get("b").unwrap().as_seq().unwrap().len(), 3);
        // An anchored list of 1,000 aliased 1,000 times: refused at the alias that passes the bound.
        let list = (0..1000).map(|i| i.to_string()).collect::<Vec<_>>().join(", ");
        let bomb = format!("a: &x [{list}]\nb: [{}]\n", vec!["*x"; 1000].join(", "));
        let t0 = std::time::Instant::now();
        let e = parse(&bomb, Limits { depth: 16, nodes: 100_000 }).unwrap_err();
        assert!(matches!(e, YamlError::TooManyNodes { max: 100_000, at: Mark { line: 2, .. } }), "{e}");
        assert!(t0.elapsed().as_secs_f64() < 1.0);
    }

    #[test]
    fn depth_tags_documents_and_syntax_are_refused_by_place_and_kind() {
        let deep = format!("{}1{}", "[".repeat(100_000), "]".repeat(100_000));
        let e = parse(&deep, LIMITS).unwrap_err();
        assert!(matches!(e, YamlError::TooDeep { max: 16, .. }), "{e}");
        assert!(matches!(parse("a: !secret x", LIMITS), Err(YamlError::Tag { at: Mark { line: 1, column: 4 } })));
        assert!(matches!(parse("a: 1\n---\nb: 2\n", LIMITS), Err(YamlError::Documents { .. })));
        let secret = "root:$6$saltsalt$hashhashhash:19000:0:99999:7:::\n  bad: [";
        let e = parse(secret, LIMITS).unwrap_err();
        assert!(matches!(e, YamlError::Syntax { .. }), "{e}");
        assert!(!e.to_string().contains("root") && !e.to_string().contains("hash"), "{e}");
        assert_eq!(parse("", LIMITS).unwrap().value, Value::Null);
    }
}
