//! The run directory: `run.json` (identity), `episodes.jsonl` (deterministic records),
//! `timings.jsonl` (wall-clock), `metrics.json` (aggregates).
//!
//! Safety rules: record lines are appended and flushed one whole line at a time as episodes
//! finish; a torn last line (a kill mid-write) is dropped and cut off before appending again;
//! final files are written to a temporary file in the same directory and renamed.

use crate::config::RunConfig;
use crate::error::EvalError;
use crate::record::{EpisodeRecord, TimingRecord};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Run-identity file name.
pub const RUN_FILE: &str = "run.json";
/// Per-episode records file name.
pub const EPISODES_FILE: &str = "episodes.jsonl";
/// Per-episode timings file name.
pub const TIMINGS_FILE: &str = "timings.jsonl";
/// Aggregates file name.
pub const METRICS_FILE: &str = "metrics.json";
/// Format tag of `run.json`.
pub const RUN_FORMAT: &str = "nlslam-run/1";

/// A deterministic slice of an episode file: episodes whose index `i` has `i % count == index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 0-based shard number `K`.
    pub index: usize,
    /// Number of shards `N`.
    pub count: usize,
}

impl Shard {
    /// Parse `K/N` (0-based `K`, `0 ≤ K < N`).
    pub fn parse(s: &str) -> Result<Shard, EvalError> {
        let bad = || EvalError::BadShard(s.to_string());
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// Whether episode number `i` belongs to this shard.
    pub fn contains(&self, i: usize) -> bool {
        i % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// `run.json`: what a run directory holds. Two invocations may share a directory only when
/// every field but `episodes_file` (informational) is equal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunIdentity {
    /// Always [`RUN_FORMAT`].
    pub format: String,
    /// Method name.
    pub method: String,
    /// Run seed.
    pub seed: u64,
    /// The episode file as given (informational: shards may see it at different paths).
    pub episodes_file: String,
    /// FNV-1a 64 of the episode file's bytes, hex.
    pub episodes_hash: String,
    /// Number of episodes in the file.
    pub episodes_total: usize,
    /// The shard, or `null` for a whole run (and a merged one).
    pub shard: Option<Shard>,
    /// [`RunConfig::fingerprint`].
    pub config_fingerprint: String,
    /// The full configuration.
    pub config: RunConfig,
}

impl RunIdentity {
    /// The first identity field that differs from `other`, as `(field, self, other)`.
    pub fn mismatch(&self, other: &RunIdentity) -> Option<(String, String, String)> {
        let f = |name: &str, a: String, b: String| {
            if a == b {
                None
            } else {
                Some((name.to_string(), a, b))
            }
        };
        let shard = |s: &Option<Shard>| s.map_or("none".to_string(), |s| s.to_string());
        f("format", self.format.clone(), other.format.clone())
            .or_else(|| f("method", self.method.clone(), other.method.clone()))
            .or_else(|| f("seed", self.seed.to_string(), other.seed.to_string()))
            .or_else(|| {
                f(
                    "episode file contents",
                    self.episodes_hash.clone(),
                    other.episodes_hash.clone(),
                )
            })
            .or_else(|| f("shard", shard(&self.shard), shard(&other.shard)))
            .or_else(|| {
                f(
                    "config fingerprint",
                    self.config_fingerprint.clone(),
                    other.config_fingerprint.clone(),
                )
            })
    }
}

/// FNV-1a 64-bit hash of bytes, as 16 hex digits.
pub fn fnv1a_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Write `bytes` to `path` atomically (temporary file in the same directory, synced, then
/// renamed: [`nlslam_world::model::write_file_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), EvalError> {
    nlslam_world::model::write_file_atomic(path, |w| w.write_all(bytes))
        .map_err(|e| EvalError::io(path, e))
}

/// Read `run.json` from `dir` (`None` when absent).
pub fn read_identity(dir: &Path) -> Result<Option<RunIdentity>, EvalError> {
    let path = dir.join(RUN_FILE);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| EvalError::Malformed {
                path,
                line: 0,
                message: e.to_string(),
            }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(EvalError::io(path, e)),
    }
}

/// Write `run.json` into `dir` atomically.
pub fn write_identity(dir: &Path, id: &RunIdentity) -> Result<(), EvalError> {
    let mut text = serde_json::to_string_pretty(id).expect("plain data serialises");
    text.push('\n');
    write_atomic(&dir.join(RUN_FILE), text.as_bytes())
}

/// One valid line of a JSON Lines results file: its raw text (without the newline) and the
/// parsed value.
#[derive(Debug, Clone)]
pub struct Line<T> {
    /// Exactly the bytes of the line, so that it is rewritten byte for byte.
    pub raw: String,
    /// The parsed record.
    pub value: T,
}

/// Read a JSON Lines file of `T`. A missing file is empty. The last line may be torn (no
/// final newline): it is dropped, and `valid_len` (the byte length of the valid
/// prefix) tells the caller where to cut the file before appending. Any other bad line is an
/// error naming the file and line.
pub fn read_lines<T: serde::de::DeserializeOwned>(
    path: &Path,
) -> Result<(Vec<Line<T>>, u64), EvalError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), 0)),
        Err(e) => return Err(EvalError::io(path, e)),
    };
    let mut out = Vec::new();
    let mut offset = 0usize;
    let mut line_no = 0usize;
    while offset < bytes.len() {
        line_no += 1;
        let rest = &bytes[offset..];
        let (raw, complete) = match rest.iter().position(|&b| b == b'\n') {
            Some(n) => (&rest[..n], true),
            None => (rest, false),
        };
        if !complete {
            // Torn last line: a record cut mid-write, or whole but without its newline (the
            // newline is what commits a line).
            break;
        }
        let n = raw.len();
        let parsed = std::str::from_utf8(raw)
            .map_err(|e| e.to_string())
            .and_then(|s| {
                serde_json::from_str::<T>(s)
                    .map(|v| (s.to_string(), v))
                    .map_err(|e| e.to_string())
            });
        match parsed {
            Ok((raw, value)) => out.push(Line { raw, value }),
            Err(message) => {
                return Err(EvalError::Malformed {
                    path: path.to_path_buf(),
                    line: line_no,
                    message,
                });
            }
        }
        offset += n + 1;
    }
    Ok((out, offset as u64))
}

/// Cut `path` to its first `len` bytes (dropping a torn last line), if it is longer.
pub fn truncate_to(path: &Path, len: u64) -> Result<(), EvalError> {
    match std::fs::OpenOptions::new().write(true).open(path) {
        Ok(f) => {
            let cur = f.metadata().map_err(|e| EvalError::io(path, e))?.len();
            if cur > len {
                f.set_len(len).map_err(|e| EvalError::io(path, e))?;
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(EvalError::io(path, e)),
    }
}

/// Appends whole lines to `episodes.jsonl` and `timings.jsonl`, each written with one call and
/// flushed, so a kill loses at most the line being written (which [`read_lines`] then drops).
pub struct Appender {
    episodes: std::fs::File,
    timings: std::fs::File,
    dir: PathBuf,
}

impl Appender {
    /// Open both files of `dir` for appending.
    pub fn open(dir: &Path) -> Result<Appender, EvalError> {
        let open = |name: &str| {
            let p = dir.join(name);
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&p)
                .map_err(|e| EvalError::io(p, e))
        };
        Ok(Appender {
            episodes: open(EPISODES_FILE)?,
            timings: open(TIMINGS_FILE)?,
            dir: dir.to_path_buf(),
        })
    }

    /// Append one episode's record, then its timing.
    pub fn append(
        &mut self,
        record: &EpisodeRecord,
        timing: &TimingRecord,
    ) -> Result<(), EvalError> {
        let mut line = serde_json::to_string(record).expect("plain data serialises");
        line.push('\n');
        self.episodes
            .write_all(line.as_bytes())
            .and_then(|_| self.episodes.flush())
            .map_err(|e| EvalError::io(self.dir.join(EPISODES_FILE), e))?;
        let mut line = serde_json::to_string(timing).expect("plain data serialises");
        line.push('\n');
        self.timings
            .write_all(line.as_bytes())
            .and_then(|_| self.timings.flush())
            .map_err(|e| EvalError::io(self.dir.join(TIMINGS_FILE), e))
    }
}

/// Sort record lines by episode index and check that no index repeats.
pub fn sort_unique<T>(
    mut lines: Vec<Line<T>>,
    index: impl Fn(&T) -> usize,
    what: &Path,
) -> Result<Vec<Line<T>>, EvalError> {
    lines.sort_by_key(|l| index(&l.value));
    for w in lines.windows(2) {
        if index(&w[0].value) == index(&w[1].value) {
            return Err(EvalError::Malformed {
                path: what.to_path_buf(),
                line: 0,
                message: format!("episode index {} appears twice", index(&w[0].value)),
            });
        }
    }
    Ok(lines)
}

/// Rewrite a JSON Lines file from raw lines, atomically.
pub fn write_lines<T>(path: &Path, lines: &[Line<T>]) -> Result<(), EvalError> {
    let mut text = String::with_capacity(lines.iter().map(|l| l.raw.len() + 1).sum());
    for l in lines {
        text.push_str(&l.raw);
        text.push('\n');
    }
    write_atomic(path, text.as_bytes())
}

/// Read the records of a run directory (torn last lines dropped).
pub fn read_records(dir: &Path) -> Result<Vec<Line<EpisodeRecord>>, EvalError> {
    Ok(read_lines(&dir.join(EPISODES_FILE))?.0)
}

/// Read the timings of a run directory (torn last lines dropped).
pub fn read_timings(dir: &Path) -> Result<Vec<Line<TimingRecord>>, EvalError> {
    Ok(read_lines(&dir.join(TIMINGS_FILE))?.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards() {
        assert_eq!(Shard::parse("1/4").unwrap(), Shard { index: 1, count: 4 });
        for bad in ["4/4", "1", "a/2", "0/0", "-1/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let s = Shard::parse("2/3").unwrap();
        assert_eq!(
            (0..9).filter(|i| s.contains(*i)).collect::<Vec<_>>(),
            [2, 5, 8]
        );
    }

    #[derive(Debug, Serialize, Deserialize, PartialEq)]
    struct R {
        i: usize,
    }

    #[test]
    fn torn_lines_are_dropped_and_cut() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.jsonl");
        // Complete lines, then a record cut mid-way.
        std::fs::write(&p, "{\"i\":0}\n{\"i\":1}\n{\"i\":").unwrap();
        let (lines, len) = read_lines::<R>(&p).unwrap();
        assert_eq!(lines.len(), 2);
        assert_eq!(len, 16);
        truncate_to(&p, len).unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "{\"i\":0}\n{\"i\":1}\n"
        );
        // A complete record without its newline is torn too (the newline is the commit).
        std::fs::write(&p, "{\"i\":0}\n{\"i\":1}").unwrap();
        let (lines, len) = read_lines::<R>(&p).unwrap();
        assert_eq!((lines.len(), len), (1, 8));
        // Corruption in the middle is an error naming the line.
        std::fs::write(&p, "{\"i\":0}\ngarbage\n{\"i\":2}\n").unwrap();
        let e = read_lines::<R>(&p).unwrap_err().to_string();
        assert!(e.contains("line 2"), "{e}");
        // Missing file: empty.
        assert!(
            read_lines::<R>(&dir.path().join("none"))
                .unwrap()
                .0
                .is_empty()
        );
    }

    #[test]
    fn atomic_write_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.json");
        write_atomic(&p, b"{}").unwrap();
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1);
    }
}
