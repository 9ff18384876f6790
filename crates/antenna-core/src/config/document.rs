//! A configuration document before it is a [`Config`]: TOML or Python's dicts, as one JSON
//! value, checked for its shape with the dotted key of whatever is out of place.
//!
//! serde alone would read a section given as an array field by field in order, and the TOML
//! deserializer reads the first N values of a longer array into `[f64; N]`; both hide a
//! mistake. The document is therefore turned into a `serde_json::Value` (whose deserializer
//! refuses an array of the wrong length), checked against the shape of the defaults, then
//! deserialized by `serde_path_to_error`, which names the key of a wrong type.

use serde_json::Value;

use super::{Config, ConfigError, ObjectConfig};

/// `value` as a configuration: its shape checked, deserialized with the key of any wrong
/// type named, then checked as a run would build it ([`Config::check`]).
pub(super) fn config_of(value: Value) -> Result<Config, ConfigError> {
    let shape = serde_json::to_value(Config::default()).expect("a Config always serialises");
    check_shape(&value, &shape, "")?;
    let config: Config = serde_path_to_error::deserialize(value).map_err(|e| {
        ConfigError::at(join("", &e.path().to_string()), e.into_inner().to_string())
    })?;
    config.check()?;
    Ok(config)
}

impl ObjectConfig {
    /// One object from a document's value (a Python dict, say), `key` naming it in errors:
    /// a table with its kind, deserialized with the key of a wrong type named, validated.
    pub fn from_value(value: Value, key: &str) -> Result<Self, ConfigError> {
        if !value.is_object() {
            return Err(ConfigError::at(
                key,
                format!(
                    "an object must be a table with its kind, got {}",
                    kind(&value)
                ),
            ));
        }
        let object: ObjectConfig = serde_path_to_error::deserialize(value).map_err(|e| {
            ConfigError::at(join(key, &e.path().to_string()), e.into_inner().to_string())
        })?;
        object.validate(key)?;
        Ok(object)
    }
}

/// `key` followed by a path of serde_path_to_error ("." for none).
fn join(key: &str, path: &str) -> String {
    match (key.is_empty(), path) {
        (_, ".") => key.to_owned(),
        (true, p) => p.to_owned(),
        (false, p) if p.starts_with('[') => format!("{key}{p}"),
        (false, p) => format!("{key}.{p}"),
    }
}

/// A TOML value as JSON: a non-finite number or a date, which no key holds, is refused here
/// with its key (JSON has no NaN to carry it on).
pub(super) fn from_toml(value: toml::Value, key: &str) -> Result<Value, ConfigError> {
    Ok(match value {
        toml::Value::String(s) => Value::String(s),
        toml::Value::Integer(i) => Value::from(i),
        toml::Value::Float(f) => serde_json::Number::from_f64(f)
            .map(Value::Number)
            .ok_or_else(|| ConfigError::at(key, format!("must be a finite number, got {f}")))?,
        toml::Value::Boolean(b) => Value::Bool(b),
        toml::Value::Datetime(d) => {
            return Err(ConfigError::at(
                key,
                format!("no key holds a date, got {d}"),
            ));
        }
        toml::Value::Array(items) => Value::Array(
            items
                .into_iter()
                .enumerate()
                .map(|(i, v)| from_toml(v, &format!("{key}[{i}]")))
                .collect::<Result<_, _>>()?,
        ),
        toml::Value::Table(table) => Value::Object(
            table
                .into_iter()
                .map(|(k, v)| {
                    let child = if key.is_empty() {
                        k.clone()
                    } else {
                        format!("{key}.{k}")
                    };
                    from_toml(v, &child).map(|v| (k, v))
                })
                .collect::<Result<_, _>>()?,
        ),
    })
}

/// Where the defaults hold a section (a table), the document must hold a table too; each of
/// `objects` is a table with its `kind`.
fn check_shape(value: &Value, shape: &Value, key: &str) -> Result<(), ConfigError> {
    let Value::Object(expected) = shape else {
        return Ok(());
    };
    let Value::Object(given) = value else {
        let what = if key.is_empty() {
            "the document"
        } else {
            "a section"
        };
        return Err(ConfigError::at(
            key,
            format!("{what} must be a table, got {}", kind(value)),
        ));
    };
    for (k, v) in given {
        let child = if key.is_empty() {
            k.clone()
        } else {
            format!("{key}.{k}")
        };
        if key.is_empty() && k == "objects" {
            if let Value::Array(objects) = v {
                for (i, o) in objects.iter().enumerate() {
                    if !o.is_object() {
                        return Err(ConfigError::at(
                            format!("objects[{i}]"),
                            format!("an object must be a table with its kind, got {}", kind(o)),
                        ));
                    }
                }
            }
        } else if let Some(s) = expected.get(k) {
            check_shape(v, s, &child)?;
        }
    }
    Ok(())
}

fn kind(value: &Value) -> &'static str {
    match value {
        Value::Null => "nothing",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "a table",
    }
}
