//! Dotted-key overrides on any TOML-shaped configuration: the one engine behind the command
//! line's `--set KEY=VALUE` and the Python package's `params={...}`.
//!
//! A key is a dotted path into the configuration's TOML form (`pid.kp`, `carriage.speed`); the
//! value is a TOML literal (`0.3`, `true`, `"positional"`, `[1, 2]`). A bare word that is not a
//! literal is taken as a string where the field is a string (`pid.form=incremental`). The value
//! must have the field's type, except that an integer may stand for a float and a whole float
//! for an integer. The result is deserialised again, so the configuration's own checks
//! (`deny_unknown_fields`, enum names) run on it; validating ranges stays the caller's.
//!
//! [`get`], [`number`] and [`set`] are the dotted-key walk itself, on a TOML value, for callers
//! that edit a document directly (the simulator's calibration knobs and bounds).

use serde::{de::DeserializeOwned, Serialize};

/// Why an override could not be applied. Every variant names the key it is about.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OverrideError {
    /// An override given as text has no `=`.
    #[error("override {0:?} is not KEY=VALUE")]
    NotKeyValue(String),
    /// The key is empty or has an empty segment (`a..b`).
    #[error("override key {0:?} is empty or has an empty part")]
    EmptyKey(String),
    /// No field of that name.
    #[error("unknown key {key:?} (keys are the dotted names of the configuration's fields)")]
    UnknownKey {
        /// The dotted key.
        key: String,
    },
    /// A part of the key before the last names a value, not a table.
    #[error("{key}: `{part}` is not a table")]
    NotATable {
        /// The dotted key.
        key: String,
        /// The segment that is not a table (empty when the root itself is not one).
        part: String,
    },
    /// The value is neither a TOML literal nor a bare word for a string field.
    #[error("value of {key} is not a TOML literal ({literal}): {reason}")]
    NotALiteral {
        /// The dotted key.
        key: String,
        /// The value as given.
        literal: String,
        /// The TOML parser's message.
        reason: String,
    },
    /// The value's type differs from the field's.
    #[error("{key} is a {expected}, got a {got} ({literal})")]
    WrongType {
        /// The dotted key.
        key: String,
        /// The field's TOML type.
        expected: &'static str,
        /// The value's TOML type.
        got: &'static str,
        /// The value as given.
        literal: String,
    },
    /// The configuration refused the result (e.g. an unknown enum name).
    #[error("invalid override: {0}")]
    Invalid(String),
    /// The configuration has no TOML form (a map with non-string keys, say).
    #[error("cannot write the configuration as TOML: {0}")]
    Serialise(String),
}

/// One override: a dotted key and the value's text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Override {
    /// Dotted key, e.g. `pid.kp`.
    pub key: String,
    /// The value as written: a TOML literal, or a bare word for a string field.
    pub value: String,
}

impl Override {
    /// An override of `key` by `value`.
    pub fn new(key: impl Into<String>, value: impl Into<String>) -> Self {
        Override { key: key.into(), value: value.into() }
    }

    /// Parses `KEY=VALUE` (whitespace around the key is ignored).
    pub fn parse(text: &str) -> Result<Self, OverrideError> {
        let (key, value) = text.split_once('=').ok_or_else(|| OverrideError::NotKeyValue(text.to_string()))?;
        Ok(Override::new(key.trim(), value))
    }
}

/// Parses each `KEY=VALUE` of `texts`.
pub fn parse_all<S: AsRef<str>>(texts: &[S]) -> Result<Vec<Override>, OverrideError> {
    texts.iter().map(|t| Override::parse(t.as_ref())).collect()
}

/// `value` with every override applied in order.
pub fn apply<T: Serialize + DeserializeOwned>(value: &T, overrides: &[Override]) -> Result<T, OverrideError> {
    let table = toml::Table::try_from(value).map_err(|e| OverrideError::Serialise(e.to_string()))?;
    let mut root = toml::Value::Table(table);
    // Keys that name an absent optional field are inserted; whether the type knows them is
    // checked on the result.
    let mut inserted = Vec::new();
    for o in overrides {
        if apply_one(&mut root, o)? {
            inserted.push(o);
        }
    }
    let result: T = root.try_into().map_err(|e: toml::de::Error| {
        let message = e.message();
        // A type with `deny_unknown_fields` names the inserted key it does not know.
        let last = |o: &&Override| o.key.rsplit('.').next().map(str::to_string).unwrap_or_default();
        match inserted.iter().find(|o| message.contains(&format!("unknown field `{}`", last(o)))) {
            Some(o) => OverrideError::UnknownKey { key: o.key.clone() },
            None => OverrideError::Invalid(message.to_string()),
        }
    })?;
    if !inserted.is_empty() {
        // A type without `deny_unknown_fields` ignores a key it does not know: catch it by
        // looking for the key in the result's own TOML form.
        let back = toml::Table::try_from(&result).map_err(|e| OverrideError::Serialise(e.to_string()))?;
        let back = toml::Value::Table(back);
        for o in inserted {
            if get(&back, &o.key).is_none() {
                return Err(OverrideError::UnknownKey { key: o.key.clone() });
            }
        }
    }
    Ok(result)
}

/// The value at the dotted `key` of `root`, if every part before the last names a table and
/// the last is in it.
pub fn get<'a>(root: &'a toml::Value, key: &str) -> Option<&'a toml::Value> {
    key.split('.').try_fold(root, |at, part| at.as_table()?.get(part))
}

/// The number at the dotted `key` of `root`, an integer read as a float; `None` when there is
/// no value there or it is not a number.
pub fn number(root: &toml::Value, key: &str) -> Option<f64> {
    let v = get(root, key)?;
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// Sets the dotted `key` of `root` to `value`, replacing what is there or adding it to the
/// table of the part before the last. Every table on the way must exist.
pub fn set(root: &mut toml::Value, key: &str, value: toml::Value) -> Result<(), OverrideError> {
    let (table, last) = parent_mut(root, key)?;
    table.insert(last.to_string(), value);
    Ok(())
}

/// The table that holds the dotted `key` of `root`, and the key's last part.
fn parent_mut<'a, 'k>(
    root: &'a mut toml::Value,
    key: &'k str,
) -> Result<(&'a mut toml::Table, &'k str), OverrideError> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(OverrideError::EmptyKey(key.to_string()));
    }
    let Some((last, path)) = parts.split_last() else { return Err(OverrideError::EmptyKey(key.to_string())) };
    let not_a_table = |part: &str| OverrideError::NotATable { key: key.to_string(), part: part.to_string() };
    let mut table = root.as_table_mut().ok_or_else(|| not_a_table(""))?;
    for part in path {
        table = match table.get_mut(*part) {
            Some(toml::Value::Table(t)) => t,
            Some(_) => return Err(not_a_table(part)),
            None => return Err(OverrideError::UnknownKey { key: key.to_string() }),
        };
    }
    Ok((table, last))
}

/// Applies one override to `root`; true when the field was absent and has been inserted.
fn apply_one(root: &mut toml::Value, o: &Override) -> Result<bool, OverrideError> {
    let key = o.key.as_str();
    let (table, last) = parent_mut(root, key)?;
    match table.get_mut(last) {
        Some(slot) => {
            let value = parse_value(key, &o.value, Some(slot))?;
            let value = coerce(slot, value).map_err(|got| OverrideError::WrongType {
                key: key.to_string(),
                expected: slot.type_str(),
                got,
                literal: o.value.clone(),
            })?;
            *slot = value;
            Ok(false)
        }
        None => {
            let value = parse_value(key, &o.value, None)?;
            table.insert(last.to_string(), value);
            Ok(true)
        }
    }
}

fn parse_value(key: &str, text: &str, slot: Option<&toml::Value>) -> Result<toml::Value, OverrideError> {
    match toml::from_str::<toml::Table>(&format!("v = {text}")) {
        Ok(mut doc) => Ok(doc.remove("v").expect("the document has the key it was given")),
        Err(_) if matches!(slot, Some(toml::Value::String(_))) => Ok(toml::Value::String(text.to_string())),
        Err(e) => Err(OverrideError::NotALiteral {
            key: key.to_string(),
            literal: text.to_string(),
            reason: e.message().to_string(),
        }),
    }
}

/// `value` in the slot's type, or the value's type name when it does not fit.
fn coerce(slot: &toml::Value, value: toml::Value) -> Result<toml::Value, &'static str> {
    use toml::Value::{Float, Integer};
    match (slot, value) {
        (Float(_), Integer(i)) => Ok(Float(i as f64)),
        (Integer(_), Float(f)) if f.fract() == 0.0 && f.abs() < 9.0e15 => Ok(Integer(f as i64)),
        (s, v) if s.type_str() == v.type_str() => Ok(v),
        (_, v) => Err(v.type_str()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Pid {
        kp: f64,
        form: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        limit: Option<f64>,
    }

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Cfg {
        epochs: u32,
        noise: bool,
        pid: Pid,
    }

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct Lenient {
        epochs: u32,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        limit: Option<f64>,
    }

    fn cfg() -> Cfg {
        Cfg { epochs: 10, noise: true, pid: Pid { kp: 0.1, form: "positional".into(), limit: None } }
    }

    fn ov(texts: &[&str]) -> Vec<Override> {
        parse_all(texts).unwrap()
    }

    #[test]
    fn nested_keys_literals_and_bare_words_are_applied() {
        let d = apply(&cfg(), &ov(&["epochs=4", "pid.kp=0.5", "pid.form=incremental", "noise=false"])).unwrap();
        assert_eq!(d, Cfg { epochs: 4, noise: false, pid: Pid { kp: 0.5, form: "incremental".into(), limit: None } });
        // A quoted string is the same string; integers stand for floats and whole floats for integers.
        let d = apply(&cfg(), &ov(&["pid.form=\"incremental\"", "pid.kp=1", "epochs=3.0"])).unwrap();
        assert_eq!((d.pid.form.as_str(), d.pid.kp, d.epochs), ("incremental", 1.0, 3));
        // An absent optional field can be set.
        assert_eq!(apply(&cfg(), &ov(&["pid.limit=2.5"])).unwrap().pid.limit, Some(2.5));
        assert_eq!(apply(&cfg(), &[]).unwrap(), cfg());
    }

    #[test]
    fn wrong_keys_and_types_are_refused_by_name() {
        let c = cfg();
        assert_eq!(Override::parse("pid.kp"), Err(OverrideError::NotKeyValue("pid.kp".into())));
        let e = apply(&c, &ov(&["epoch=4"])).unwrap_err();
        assert_eq!(e, OverrideError::UnknownKey { key: "epoch".into() });
        assert_eq!(apply(&c, &ov(&["pid.kq=1"])).unwrap_err(), OverrideError::UnknownKey { key: "pid.kq".into() });
        assert!(matches!(apply(&c, &ov(&["pid.form=[1]"])).unwrap_err(), OverrideError::WrongType { .. }));
        let e = apply(&c, &ov(&["epochs=many"])).unwrap_err();
        assert!(matches!(&e, OverrideError::NotALiteral { key, .. } if key == "epochs"), "{e}");
        assert!(e.to_string().contains("TOML literal"), "{e}");
        let e = apply(&c, &ov(&["noise=0.2"])).unwrap_err();
        assert_eq!(
            e,
            OverrideError::WrongType { key: "noise".into(), expected: "boolean", got: "float", literal: "0.2".into() }
        );
        assert!(matches!(apply(&c, &ov(&["epochs=2.5"])).unwrap_err(), OverrideError::WrongType { .. }));
        assert!(matches!(apply(&c, &ov(&["epochs.x=1"])).unwrap_err(), OverrideError::NotATable { .. }));
        assert!(matches!(apply(&c, &ov(&["pid..kp=1"])).unwrap_err(), OverrideError::EmptyKey(_)));
        // A type that ignores unknown fields still has a typo refused.
        let l = Lenient { epochs: 1, limit: None };
        assert!(matches!(apply(&l, &ov(&["limt=1.0"])).unwrap_err(), OverrideError::UnknownKey { .. }));
        assert_eq!(apply(&l, &ov(&["limit=1.0"])).unwrap().limit, Some(1.0));
    }

    #[test]
    fn dotted_keys_get_and_set_values_in_nested_tables() {
        let mut doc: toml::Value =
            toml::from_str("top = 1\n[a]\nx = 2.5\nname = \"n\"\n[a.b]\nn = 3\n[a.b.c]\ndeep = true\n").unwrap();
        assert_eq!(get(&doc, "top").and_then(|v| v.as_integer()), Some(1));
        assert_eq!(get(&doc, "a.b.c.deep").and_then(|v| v.as_bool()), Some(true));
        assert!(get(&doc, "a.b").is_some_and(|v| v.is_table()));
        assert_eq!(number(&doc, "a.x"), Some(2.5));
        assert_eq!(number(&doc, "a.b.n"), Some(3.0), "an integer reads as a float");
        assert_eq!(number(&doc, "a.name"), None, "a string is not a number");
        // Missing keys, and keys that run through a value that is not a table.
        assert_eq!(get(&doc, "a.y"), None);
        assert_eq!(get(&doc, "nope.x"), None);
        assert_eq!(get(&doc, "top.x"), None);
        assert_eq!(get(&doc, "a.x.y"), None);
        assert_eq!(get(&doc, "a..x"), None);

        set(&mut doc, "a.b.n", toml::Value::Float(4.5)).unwrap();
        assert_eq!(number(&doc, "a.b.n"), Some(4.5));
        set(&mut doc, "a.b.c.new", toml::Value::Integer(7)).unwrap();
        assert_eq!(number(&doc, "a.b.c.new"), Some(7.0), "a key absent from an existing table is added");
        set(&mut doc, "fresh", toml::Value::Boolean(false)).unwrap();
        assert_eq!(get(&doc, "fresh").and_then(|v| v.as_bool()), Some(false));
        // The rest of the document is untouched.
        assert_eq!(number(&doc, "a.x"), Some(2.5));
        assert_eq!(get(&doc, "a.name").and_then(|v| v.as_str()), Some("n"));

        let one = toml::Value::Integer(1);
        assert_eq!(set(&mut doc, "nope.x", one.clone()), Err(OverrideError::UnknownKey { key: "nope.x".into() }));
        assert_eq!(
            set(&mut doc, "a.x.y", one.clone()),
            Err(OverrideError::NotATable { key: "a.x.y".into(), part: "x".into() })
        );
        assert_eq!(set(&mut doc, "a..x", one.clone()), Err(OverrideError::EmptyKey("a..x".into())));
        assert_eq!(set(&mut doc, "", one.clone()), Err(OverrideError::EmptyKey(String::new())));
        let mut scalar = toml::Value::Integer(0);
        assert_eq!(set(&mut scalar, "x", one), Err(OverrideError::NotATable { key: "x".into(), part: String::new() }));
        assert_eq!(get(&scalar, "x"), None);
    }
}
