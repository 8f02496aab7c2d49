//! Typed configuration overrides.
//!
//! A config is any `Serialize + DeserializeOwned` struct whose fields have defaults. Overrides are
//! applied through its JSON form: the struct is serialised, the dotted key is looked up (it must
//! already exist, so typos are caught), the value is replaced, and the result is deserialised back
//! (so ill-typed values are caught by serde with the key named in the error).
//!
//! ```
//! use nlslam_config::{apply, Override};
//! #[derive(serde::Serialize, serde::Deserialize)]
//! struct Sensor { fov_deg: f64 }
//! #[derive(serde::Serialize, serde::Deserialize)]
//! struct Config { alpha: f64, sensor: Sensor }
//! let c = Config { alpha: 1.0, sensor: Sensor { fov_deg: 90.0 } };
//! let sets = [Override::parse("sensor.fov_deg=120").unwrap(), Override::parse("a=0.5").unwrap()];
//! let c: Config = apply(&c, &sets, &[("a", "alpha")]).unwrap();
//! assert_eq!((c.alpha, c.sensor.fov_deg), (0.5, 120.0));
//! ```
#![warn(missing_docs)]

use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::Value;
use std::path::Path;

/// Errors from parsing or applying configuration.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// `--set` argument without `=`.
    #[error("--set `{0}`: expected KEY=VALUE")]
    Syntax(String),
    /// The key does not exist in the config.
    #[error("unknown config key `{key}` (valid keys include: {hint})")]
    UnknownKey {
        /// The key as given.
        key: String,
        /// A few valid keys near the failing path.
        hint: String,
    },
    /// The value does not have the right type or range for the key.
    #[error("config key `{key}`: {message}")]
    BadValue {
        /// The key as given.
        key: String,
        /// What serde said.
        message: String,
    },
    /// A value has the right type but lies outside the key's range.
    #[error("config key `{key}` = {value}: {problem}")]
    OutOfRange {
        /// The full dotted key (`agent.alpha`).
        key: String,
        /// The value, formatted.
        value: String,
        /// What is wrong.
        problem: String,
    },
    /// A config file could not be read or parsed.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// One `KEY=VALUE` override.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// Dotted key (`sim.detector.fov_deg`) or alias (`alpha`).
    pub key: String,
    /// The raw value text. Parsed as JSON when it is valid JSON (numbers, booleans, arrays,
    /// quoted strings), otherwise taken as a bare string (`uncertainty=covariance`).
    pub value: String,
}

impl Override {
    /// Parse `KEY=VALUE`.
    pub fn parse(s: &str) -> Result<Self, ConfigError> {
        let (k, v) = s
            .split_once('=')
            .ok_or_else(|| ConfigError::Syntax(s.to_string()))?;
        let key = k.trim();
        if key.is_empty() {
            return Err(ConfigError::Syntax(s.to_string()));
        }
        Ok(Override {
            key: key.to_string(),
            value: v.trim().to_string(),
        })
    }

    fn json_value(&self) -> Value {
        serde_json::from_str(&self.value).unwrap_or_else(|_| Value::String(self.value.clone()))
    }
}

/// Apply `overrides` in order to `config`; `aliases` maps short names to dotted paths
/// (`("alpha", "agent.alpha")`).
pub fn apply<T: Serialize + DeserializeOwned>(
    config: &T,
    overrides: &[Override],
    aliases: &[(&str, &str)],
) -> Result<T, ConfigError> {
    let mut tree = to_value(config);
    for o in overrides {
        let path = aliases
            .iter()
            .find(|(a, _)| *a == o.key)
            .map(|(_, p)| *p)
            .unwrap_or(&o.key);
        set_path(&mut tree, path, o.json_value()).map_err(|hint| ConfigError::UnknownKey {
            key: o.key.clone(),
            hint,
        })?;
        // Deserialise after each override so that the error names the key that broke it.
        serde_json::from_value::<T>(tree.clone()).map_err(|e| ConfigError::BadValue {
            key: o.key.clone(),
            message: e.to_string(),
        })?;
    }
    serde_json::from_value(tree).map_err(|e| ConfigError::BadValue {
        key: "<config>".into(),
        message: e.to_string(),
    })
}

/// Read a config file (`.json` or `.toml`) whose keys override `defaults` (missing keys keep
/// their defaults; unknown keys are an error).
pub fn load_file<T: Serialize + DeserializeOwned>(
    path: &Path,
    defaults: &T,
) -> Result<T, ConfigError> {
    load_file_with_patch(path, defaults).map(|(c, _)| c)
}

/// [`load_file`], also returning the file's own tree (its explicit keys).
fn load_file_with_patch<T: Serialize + DeserializeOwned>(
    path: &Path,
    defaults: &T,
) -> Result<(T, Value), ConfigError> {
    let file_err = |message: String| ConfigError::File {
        path: path.display().to_string(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| file_err(e.to_string()))?;
    parse_file_with_patch(path, &text, defaults)
}

/// Parse the text of a config file as [`load_file`] does: TOML when `path` ends in `.toml`,
/// JSON otherwise; `path` names the file in errors.
pub fn parse_file<T: Serialize + DeserializeOwned>(
    path: &Path,
    text: &str,
    defaults: &T,
) -> Result<T, ConfigError> {
    parse_file_with_patch(path, text, defaults).map(|(c, _)| c)
}

/// [`parse_file`], also returning the file's own tree (its explicit keys).
fn parse_file_with_patch<T: Serialize + DeserializeOwned>(
    path: &Path,
    text: &str,
    defaults: &T,
) -> Result<(T, Value), ConfigError> {
    let file_err = |message: String| ConfigError::File {
        path: path.display().to_string(),
        message,
    };
    let patch: Value = match path.extension().and_then(|e| e.to_str()) {
        Some("toml") => {
            let t: toml::Value = toml::from_str(text).map_err(|e| file_err(e.to_string()))?;
            serde_json::to_value(t).map_err(|e| file_err(e.to_string()))?
        }
        _ => serde_json::from_str(text).map_err(|e| file_err(e.to_string()))?,
    };
    let mut tree = to_value(defaults);
    merge(&mut tree, &patch, "").map_err(|key| file_err(format!("unknown config key `{key}`")))?;
    let config = serde_json::from_value(tree).map_err(|e| file_err(e.to_string()))?;
    Ok((config, patch))
}

/// A config with the dotted keys the user set explicitly (in the file or with `--set`), so
/// that settings derived from others never overwrite an explicit choice.
#[derive(Debug, Clone, PartialEq)]
pub struct Loaded<T> {
    /// The config: defaults, then the file, then the overrides in order.
    pub config: T,
    /// Dotted paths given explicitly: every leaf of the file, and every override's path after
    /// alias resolution (an override of a whole section names the section).
    pub explicit: std::collections::BTreeSet<String>,
}

impl<T> Loaded<T> {
    /// Whether `key` (a dotted leaf path) was set explicitly, itself or through a section
    /// that contains it.
    pub fn is_explicit(&self, key: &str) -> bool {
        self.explicit.iter().any(|k| {
            k == key || (key.starts_with(k.as_str()) && key.as_bytes().get(k.len()) == Some(&b'.'))
        })
    }
}

/// Defaults, then the config file (if any), then the overrides in order, with the explicit
/// keys recorded (see [`Loaded`]).
pub fn load<T: Serialize + DeserializeOwned>(
    file: Option<&Path>,
    defaults: &T,
    overrides: &[Override],
    aliases: &[(&str, &str)],
) -> Result<Loaded<T>, ConfigError> {
    match file {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| ConfigError::File {
                path: p.display().to_string(),
                message: e.to_string(),
            })?;
            load_text(Some((p, &text)), defaults, overrides, aliases)
        }
        None => load_text(None, defaults, overrides, aliases),
    }
}

/// [`load`] with the config file given as `(path, text)`: the path picks the format and names
/// the file in errors (for callers that already hold the text, and for the fuzzer).
pub fn load_text<T: Serialize + DeserializeOwned>(
    file: Option<(&Path, &str)>,
    defaults: &T,
    overrides: &[Override],
    aliases: &[(&str, &str)],
) -> Result<Loaded<T>, ConfigError> {
    let mut explicit = std::collections::BTreeSet::new();
    let base = match file {
        Some((p, text)) => {
            let (config, patch) = parse_file_with_patch(p, text, defaults)?;
            walk_leaves(&patch, "", &mut |k, _| {
                if !k.is_empty() {
                    explicit.insert(k.to_string());
                }
            });
            config
        }
        None => serde_json::from_value(to_value(defaults)).map_err(|e| ConfigError::BadValue {
            key: "<defaults>".into(),
            message: e.to_string(),
        })?,
    };
    for o in overrides {
        let path = aliases
            .iter()
            .find(|(a, _)| *a == o.key)
            .map(|(_, p)| *p)
            .unwrap_or(&o.key);
        explicit.insert(path.to_string());
    }
    let config = apply(&base, overrides, aliases)?;
    Ok(Loaded { config, explicit })
}

/// Calls `f(dotted_path, value)` for every leaf under `v` (an empty object is a leaf), in
/// the tree's key order.
fn walk_leaves(v: &Value, prefix: &str, f: &mut impl FnMut(&str, &Value)) {
    match v {
        Value::Object(m) if !m.is_empty() => {
            for (k, child) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                walk_leaves(child, &p, f);
            }
        }
        _ => f(prefix, v),
    }
}

/// Every leaf key of a config with its value, in a stable order: for documentation and for
/// recording a run's config.
pub fn leaves<T: Serialize>(config: &T) -> Vec<(String, Value)> {
    let mut out = Vec::new();
    walk_leaves(&to_value(config), "", &mut |k, v| {
        out.push((k.to_string(), v.clone()))
    });
    out
}

/// A stable 64-bit fingerprint of a config (FNV-1a of its canonical JSON; serde_json's maps
/// are ordered, so the text is canonical), as a 16-digit hex string.
pub fn fingerprint<T: Serialize>(config: &T) -> String {
    let text = serde_json::to_string(&to_value(config)).unwrap_or_default();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.as_bytes() {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

fn to_value<T: Serialize>(config: &T) -> Value {
    // Config structs are plain data (no maps with non-string keys), so this cannot fail.
    serde_json::to_value(config).unwrap_or(Value::Null)
}

fn set_path(tree: &mut Value, path: &str, value: Value) -> Result<(), String> {
    let mut node = tree;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let obj = match node {
            Value::Object(m) => m,
            _ => return Err(format!("`{}` is not a section", parts[..i].join("."))),
        };
        if !obj.contains_key(*part) {
            let prefix = parts[..i].join(".");
            let keys: Vec<String> = obj
                .keys()
                .take(12)
                .map(|k| {
                    if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    }
                })
                .collect();
            return Err(keys.join(", "));
        }
        if i + 1 == parts.len() {
            obj.insert((*part).to_string(), value);
            return Ok(());
        }
        node = obj.get_mut(*part).expect("checked above");
    }
    Ok(())
}

fn merge(tree: &mut Value, patch: &Value, prefix: &str) -> Result<(), String> {
    match (tree, patch) {
        (Value::Object(t), Value::Object(p)) => {
            for (k, pv) in p {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                match t.get_mut(k) {
                    Some(tv) if tv.is_object() && pv.is_object() => merge(tv, pv, &key)?,
                    Some(tv) => *tv = pv.clone(),
                    None => return Err(key),
                }
            }
            Ok(())
        }
        (t, p) => {
            *t = p.clone();
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Serialize, Deserialize, PartialEq, Clone)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        fov_deg: f64,
        mode: Mode,
    }
    #[derive(Debug, Serialize, Deserialize, PartialEq, Clone, Copy)]
    #[serde(rename_all = "snake_case")]
    enum Mode {
        Noisy,
        Oracle,
    }
    #[derive(Debug, Serialize, Deserialize, PartialEq, Clone)]
    #[serde(deny_unknown_fields)]
    struct Cfg {
        alpha: f64,
        inner: Inner,
    }
    fn cfg() -> Cfg {
        Cfg {
            alpha: 1.0,
            inner: Inner {
                fov_deg: 90.0,
                mode: Mode::Noisy,
            },
        }
    }

    #[test]
    fn sets_nested_and_alias_and_enum() {
        let o =
            ["inner.fov_deg=120", "a=2", "inner.mode=oracle"].map(|s| Override::parse(s).unwrap());
        let c = apply(&cfg(), &o, &[("a", "alpha")]).unwrap();
        assert_eq!(
            c,
            Cfg {
                alpha: 2.0,
                inner: Inner {
                    fov_deg: 120.0,
                    mode: Mode::Oracle
                }
            }
        );
    }

    #[test]
    fn unknown_key_and_bad_value_are_named() {
        let e = apply(&cfg(), &[Override::parse("inner.fovdeg=1").unwrap()], &[]).unwrap_err();
        assert!(
            e.to_string().contains("inner.fovdeg") && e.to_string().contains("inner.fov_deg"),
            "{e}"
        );
        let e = apply(&cfg(), &[Override::parse("alpha=abc").unwrap()], &[]).unwrap_err();
        assert!(e.to_string().contains("`alpha`"), "{e}");
        let e = apply(
            &cfg(),
            &[Override::parse("inner.mode=perfect").unwrap()],
            &[],
        )
        .unwrap_err();
        assert!(e.to_string().contains("inner.mode"), "{e}");
        assert!(Override::parse("novalue").is_err());
    }

    #[test]
    fn files_merge_over_defaults() {
        let dir = std::env::temp_dir().join(format!("nlslam-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("c.toml");
        std::fs::write(&p, "alpha = 0.25\n[inner]\nfov_deg = 60.0\n").unwrap();
        let c = load_file(&p, &cfg()).unwrap();
        assert_eq!(
            (c.alpha, c.inner.fov_deg, c.inner.mode),
            (0.25, 60.0, Mode::Noisy)
        );
        let p = dir.join("c.json");
        std::fs::write(&p, r#"{"inner": {"zoom": 1}}"#).unwrap();
        assert!(
            load_file(&p, &cfg())
                .unwrap_err()
                .to_string()
                .contains("inner.zoom")
        );
    }

    #[test]
    fn fingerprint_is_stable_and_sensitive() {
        assert_eq!(fingerprint(&cfg()), fingerprint(&cfg()));
        let mut c = cfg();
        c.alpha = 1.5;
        assert_ne!(fingerprint(&cfg()), fingerprint(&c));
        let keys: Vec<String> = leaves(&cfg()).into_iter().map(|(k, _)| k).collect();
        assert_eq!(keys, ["alpha", "inner.fov_deg", "inner.mode"]);
    }

    #[test]
    fn explicit_keys_come_from_the_file_and_the_overrides() {
        #[derive(Debug, Serialize, Deserialize, PartialEq, Clone)]
        struct Inner {
            a: f64,
            b: f64,
        }
        #[derive(Debug, Serialize, Deserialize, PartialEq, Clone)]
        struct Cfg {
            x: Inner,
            y: f64,
        }
        let d = Cfg {
            x: Inner { a: 1.0, b: 2.0 },
            y: 3.0,
        };
        let dir =
            std::env::temp_dir().join(format!("nlslam-config-explicit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("explicit.toml");
        std::fs::write(&f, "[x]\na = 5.0\n").unwrap();
        let l = load(
            Some(&f),
            &d,
            &[Override::parse("why=4").unwrap()],
            &[("why", "y")],
        )
        .unwrap();
        assert_eq!(l.config.x.a, 5.0);
        assert_eq!(l.config.y, 4.0);
        assert!(l.is_explicit("x.a") && l.is_explicit("y"));
        assert!(!l.is_explicit("x.b") && !l.is_explicit("x"));
        // A section override makes every key inside it explicit, and nothing beside it.
        let l = load(
            None,
            &d,
            &[Override::parse("x={\"a\":0,\"b\":0}").unwrap()],
            &[],
        )
        .unwrap();
        assert!(l.is_explicit("x.a") && l.is_explicit("x.b") && !l.is_explicit("y"));
        assert!(!l.is_explicit("xa"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
