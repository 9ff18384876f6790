//! The configurations' fuzz, shared by `tests/fuzz_configs.rs` (a fixed count, for `cargo test`)
//! and `examples/fuzz.rs` (bounded by seconds, JSON counts for a fuzz runner).
//!
//! Seeded and repeatable. The documents mutated are the default configuration, the paper's
//! `config/paper-antenna.toml`, and the default with one object of each kind. Categories:
//! - `toml_text`: the TOML text with bytes flipped, lines dropped, doubled or cut, a section
//!   header made an array of tables, junk inserted;
//! - `toml_values`: one to three values of the TOML document replaced by hostile ones (zero,
//!   negated, 1e+-300, huge and negative integers, strings, booleans, arrays too long or short,
//!   tables where numbers go, numbers where tables go, unknown keys, a section as an array);
//! - `json_values`: the same on the JSON document (the shape Python's `to_dict` gives), read
//!   from its text as `antenna check --config x.json` would.
//!
//! Each input runs in the harness of `fuzzing/mod.rs` (a panic is a crash, an input past its
//! bound a hang). The oracle, per input:
//! - refused: the error names a key of the document (or, for text that does not parse, its
//!   line); anything else is an unclear error;
//! - accepted: everything a run builds builds (the engine, which `check` built, and the twin),
//!   the twin steps or stops with a typed error, and the configuration reads back from its own
//!   TOML and JSON as itself; anything else is an unclear error (`check` said valid for
//!   something a run refuses).
#![allow(dead_code)]

use std::collections::BTreeSet;

use antenna_core::config::{Config, ConfigError};
use antenna_core::engine::Engine;
use antenna_twin::Plant;
use rand::Rng;
use rand::rngs::StdRng;
use serde_json::{Value, json};

use crate::fuzzing::{self, Budget, Category, Check, Tally};

/// Ticks the twin steps an accepted configuration for.
const TICKS: usize = 20;

pub const CATEGORIES: [Category<Corpus>; 3] = [
    ("toml_text", toml_text),
    ("toml_values", toml_values),
    ("json_values", json_values),
];

/// The documents mutated, and the keys a clear error may name.
pub struct Corpus {
    documents: Vec<Value>,
    texts: Vec<String>,
    /// Every dotted key of the documents, objects' as `objects[].key`, arrays' without index.
    keys: BTreeSet<String>,
}

impl Corpus {
    pub fn new() -> Self {
        let paper_text = include_str!("../../../../config/paper-antenna.toml");
        let paper = Config::from_toml_str(paper_text).expect("the paper's configuration is valid");
        let mut with_objects = Config::default();
        let objects = json!([
            {"kind": "plane", "point_m": [0.0, 0.05, 0.0], "normal": [0.0, -1.0, 0.0]},
            {"kind": "cylinder", "base_m": [0.3, 0.2, -0.5], "axis": [0.0, 0.0, 1.0],
             "radius_m": 0.02, "length_m": 1.0},
            {"kind": "box", "center_m": [0.3, -0.2, 0.0], "half_extents_m": [0.05, 0.05, 0.05],
             "yaw_rad": 0.1, "pitch_rad": 0.0},
            {"kind": "sphere", "center_m": [0.6, 0.3, 0.0], "radius_m": 0.05},
        ]);
        let mut value: Value = serde_json::to_value(&with_objects).expect("a config serialises");
        value["objects"] = objects;
        with_objects = Config::from_value(value).expect("the objects are valid");
        let configs = [Config::default(), paper, with_objects];
        let documents: Vec<Value> = configs
            .iter()
            .map(|c| serde_json::to_value(c).expect("a config serialises"))
            .collect();
        let mut texts: Vec<String> = configs.iter().map(Config::to_toml_string).collect();
        texts.push(paper_text.to_owned());
        let mut keys = BTreeSet::new();
        for d in &documents {
            collect_keys(d, "", &mut keys);
        }
        Self {
            documents,
            texts,
            keys,
        }
    }

    /// Whether a refusal names what was wrong: a key of the documents or an ancestor of one
    /// (an unknown key is named with its table, or as itself inside a known table), or, for
    /// text that does not parse, where it stops.
    fn clear(&self, e: &ConfigError) -> Result<(), String> {
        let key = normalise(&e.key);
        let parent = key.rsplit_once('.').map_or("", |(p, _)| p);
        let known = self.keys.contains(&key)
            || (e.message.contains("unknown") && (parent.is_empty() || self.keys.contains(parent)));
        let located =
            key.is_empty() && (e.message.contains("line") || e.message.contains("column"));
        if known || located {
            Ok(())
        } else {
            Err(format!("refused naming no key of the document: {e:?}"))
        }
    }
}

impl Default for Corpus {
    fn default() -> Self {
        Self::new()
    }
}

fn collect_keys(value: &Value, key: &str, out: &mut BTreeSet<String>) {
    match value {
        Value::Object(m) => {
            for (k, v) in m {
                let child = if key.is_empty() {
                    k.clone()
                } else {
                    format!("{key}.{k}")
                };
                out.insert(normalise(&child));
                collect_keys(v, &child, out);
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                let item = format!("{key}[{i}]");
                out.insert(normalise(&item));
                collect_keys(v, &item, out);
            }
        }
        _ => {}
    }
}

/// `objects[3].radius_m` as `objects[].radius_m`; `beam.x[2]` as `beam.x`.
fn normalise(key: &str) -> String {
    let mut out = String::with_capacity(key.len());
    let mut rest = key;
    while let Some(open) = rest.find('[') {
        out.push_str(&rest[..open]);
        let Some(close) = rest[open..].find(']') else {
            out.push_str(&rest[open..]);
            return out;
        };
        // Only the objects' index stays (as []): an object's keys are known by kind.
        if out.ends_with("objects") {
            out.push_str("[]");
        }
        rest = &rest[open + close + 1..];
    }
    out.push_str(rest);
    out
}

/// Run every category with `seed` (see [`fuzzing::run`]).
pub fn run(seed: u64, budget: Budget) -> Vec<(&'static str, Tally)> {
    fuzzing::run("configs", &CATEGORIES, &Corpus::new(), seed, budget)
}

/// The oracle on what reading a document gave (see the module's doc).
fn judge(corpus: &Corpus, read: Result<Config, ConfigError>, input: &str) -> Check {
    let config = match read {
        Err(e) => {
            return corpus
                .clear(&e)
                .map(|()| "refused")
                .map_err(|w| format!("{w} in {input}"));
        }
        Ok(c) => c,
    };
    let unclear = |what: String| Err(format!("{what}; the input: {input}"));
    if let Err(e) = Engine::new(&config) {
        return unclear(format!("checked, yet the engine refuses it: {e}"));
    }
    let mut plant = match Plant::new(config.clone()) {
        Ok(p) => p,
        Err(e) => return unclear(format!("checked, yet the twin refuses it: {e}")),
    };
    // A twin may stop (a beam pushed past its model, say): a typed error is a clean stop.
    for _ in 0..TICKS {
        if plant.step_voltage([0.5, -0.5]).is_err() {
            break;
        }
    }
    match Config::from_toml_str(&config.to_toml_string()) {
        Ok(back) if back == config => {}
        Ok(_) => return unclear("its TOML reads back as another configuration".into()),
        Err(e) => return unclear(format!("its own TOML is refused: {e:?}")),
    }
    match Config::from_json_str(&config.to_json_string()) {
        Ok(back) if back == config => {}
        Ok(_) => return unclear("its JSON reads back as another configuration".into()),
        Err(e) => return unclear(format!("its own JSON is refused: {e:?}")),
    }
    Ok("accepted")
}

// ---------------------------------------------------------------------------------------------
// The inputs.

fn toml_text(corpus: &Corpus, rng: &mut StdRng) -> Check {
    let base = &corpus.texts[rng.random_range(0..corpus.texts.len())];
    let mut lines: Vec<String> = base.lines().map(str::to_owned).collect();
    for _ in 0..rng.random_range(1..=3) {
        let at = rng.random_range(0..lines.len());
        match rng.random_range(0..7) {
            0 => {
                lines.remove(at);
            }
            1 => {
                let line = lines[at].clone();
                lines.insert(at, line);
            }
            2 => {
                // Cut a line (a value, a header) at a random character.
                let line = &mut lines[at];
                let cut = line
                    .char_indices()
                    .map(|(i, _)| i)
                    .nth(rng.random_range(0..=line.chars().count().max(1) - 1))
                    .unwrap_or(0);
                line.truncate(cut);
            }
            3 => {
                if let Some(l) = lines
                    .iter_mut()
                    .find(|l| l.starts_with('[') && !l.starts_with("[["))
                {
                    *l = format!("[{l}]");
                }
            }
            4 => {
                const JUNK: [&str; 8] = ["=", "[", "]]", "\"", "x = ", "= 1", "\u{0}", "[a.b"];
                let j = JUNK[rng.random_range(0..JUNK.len())];
                lines.insert(at, j.to_owned());
            }
            5 => {
                // Flip bits in one line.
                let mut bytes = lines[at].clone().into_bytes();
                if !bytes.is_empty() {
                    let i = rng.random_range(0..bytes.len());
                    bytes[i] ^= 1 << rng.random_range(0..8);
                }
                lines[at] = String::from_utf8_lossy(&bytes).into_owned();
            }
            _ => {
                // Move a line elsewhere: a key into another section.
                let line = lines.remove(at);
                let to = rng.random_range(0..=lines.len());
                lines.insert(to, line);
            }
        }
        if lines.is_empty() {
            break;
        }
    }
    let text = lines.join("\n");
    let shown = format!("TOML text ({} bytes)", text.len());
    judge(corpus, Config::from_toml_str(&text), &shown)
}

/// A hostile value for `old`.
fn hostile(rng: &mut StdRng, old: &Value) -> Value {
    let x = old.as_f64().unwrap_or(1.0);
    match rng.random_range(0..20) {
        0 => json!(0.0),
        1 => json!(-x),
        2 => json!(x * 10f64.powf(rng.random_range(-300.0..300.0))),
        3 => json!(x * 10f64.powf(rng.random_range(-6.0..6.0))),
        4 => json!(1e300),
        5 => json!(-1e-300),
        6 => json!(rng.random_range(-10.0..10.0)),
        7 => json!(x * rng.random_range(0.5..2.0)),
        8 => json!(u64::MAX),
        9 => json!(i64::MIN),
        10 => json!("1.0"),
        11 => json!(true),
        12 => json!([]),
        13 => json!([x, x, x, x]),
        14 => json!({"value": x}),
        15 => Value::Null,
        16 => json!(rng.random_range(-3i64..1_000_000)),
        17 => match old {
            Value::Array(a) if !a.is_empty() => json!(a[..a.len() - 1]),
            _ => json!([x]),
        },
        18 => match old {
            Value::Array(a) => {
                let mut a = a.clone();
                a.push(json!(x));
                Value::Array(a)
            }
            _ => json!([[x]]),
        },
        _ => json!(x * 1.0000001),
    }
}

/// Every path to a value of a document: (path of keys and indices, whether it is a table).
fn paths(value: &Value, at: &mut Vec<Step>, out: &mut Vec<(Vec<Step>, bool)>) {
    match value {
        Value::Object(m) => {
            for (k, v) in m {
                at.push(Step::Key(k.clone()));
                out.push((at.clone(), v.is_object()));
                paths(v, at, out);
                at.pop();
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                at.push(Step::Index(i));
                out.push((at.clone(), v.is_object()));
                paths(v, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

fn at_path<'a>(value: &'a mut Value, path: &[Step]) -> Option<&'a mut Value> {
    path.iter().try_fold(value, |v, s| match s {
        Step::Key(k) => v.get_mut(k.as_str()),
        Step::Index(i) => v.get_mut(*i),
    })
}

/// The default, the paper's or the objects' document with one to three values replaced.
fn mutated_document(corpus: &Corpus, rng: &mut StdRng) -> Value {
    let mut doc = corpus.documents[rng.random_range(0..corpus.documents.len())].clone();
    let mut all = Vec::new();
    paths(&doc, &mut Vec::new(), &mut all);
    for _ in 0..rng.random_range(1..=3) {
        let (path, table) = &all[rng.random_range(0..all.len())];
        let Some(slot) = at_path(&mut doc, path) else {
            continue; // an earlier mutation replaced its parent
        };
        match (table, rng.random_range(0..4)) {
            (true, 0) => {
                // A section (or an object) given as an array of its values.
                let values: Vec<Value> = slot
                    .as_object()
                    .map(|m| m.values().cloned().collect())
                    .unwrap_or_default();
                *slot = Value::Array(values);
            }
            (true, 1) => {
                if let Some(m) = slot.as_object_mut() {
                    m.insert("not_a_key".into(), json!(1.0));
                }
            }
            (true, 2) => {
                if let Some(m) = slot.as_object_mut()
                    && !m.is_empty()
                {
                    let k = m.keys().nth(rng.random_range(0..m.len())).cloned();
                    k.map(|k| m.remove(&k));
                }
            }
            (true, _) => *slot = json!(1.0),
            (false, _) => *slot = hostile(rng, slot),
        }
    }
    doc
}

/// JSON as TOML: TOML has no null (a null key is left out, as a user would omit it).
fn to_toml(value: &Value) -> Option<toml::Value> {
    Some(match value {
        Value::Null => return None,
        Value::Bool(b) => toml::Value::Boolean(*b),
        Value::Number(n) => match n.as_i64() {
            Some(i) => toml::Value::Integer(i),
            // Above i64::MAX TOML has no integer: a float stands for it.
            None => toml::Value::Float(n.as_f64().unwrap_or(f64::MAX)),
        },
        Value::String(s) => toml::Value::String(s.clone()),
        Value::Array(a) => toml::Value::Array(a.iter().filter_map(to_toml).collect()),
        Value::Object(m) => toml::Value::Table(
            m.iter()
                .filter_map(|(k, v)| to_toml(v).map(|v| (k.clone(), v)))
                .collect(),
        ),
    })
}

fn toml_values(corpus: &Corpus, rng: &mut StdRng) -> Check {
    // A document TOML cannot write (an array mixing tables and values) is no input: another.
    let text = loop {
        if let Some(toml::Value::Table(table)) = to_toml(&mutated_document(corpus, rng))
            && let Ok(text) = toml::to_string(&table)
        {
            break text;
        }
    };
    judge(
        corpus,
        Config::from_toml_str(&text),
        &format!("TOML {text:.400}"),
    )
}

fn json_values(corpus: &Corpus, rng: &mut StdRng) -> Check {
    let text = mutated_document(corpus, rng).to_string();
    judge(
        corpus,
        Config::from_json_str(&text),
        &format!("JSON {text:.400}"),
    )
}
