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
/// The lock file that says which process owns the directory (`pid P on host H`).
pub const LOCK_FILE: &str = ".lock";
/// The fallback lock, created with `O_EXCL`, on file systems that do not honour locks.
pub const EXCL_LOCK_FILE: &str = ".lock.excl";

/// Ownership of a run directory by this process, for as long as the value lives.
///
/// The first choice is an OS advisory lock on [`LOCK_FILE`] (`flock`; released by the OS when
/// the process dies, so a `SIGKILL` leaves nothing that blocks). Where the file system does not
/// support locks (some NFS mounts), an [`EXCL_LOCK_FILE`] created with `O_EXCL` holds
/// `pid P on host H`; such a file left by a dead process of this host is taken over. A second
/// process is refused at once with [`EvalError::Busy`] naming the holder.
#[derive(Debug)]
pub struct RunLock {
    _file: std::fs::File,
    excl: Option<PathBuf>,
}

impl RunLock {
    /// Take ownership of `dir` (which must exist).
    pub fn acquire(dir: &Path) -> Result<RunLock, EvalError> {
        let path = dir.join(LOCK_FILE);
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| EvalError::io(&path, e))?;
        // A lock that names this very process is, but for a second run of it on one
        // directory, the copy of our descriptor that a child being spawned by another thread
        // (the runner's `git`) holds between its fork and its exec: wait that out (≤ 1 s).
        let mut attempt = 0;
        let locked = loop {
            match file.try_lock() {
                Err(std::fs::TryLockError::WouldBlock)
                    if attempt < 50 && read_holder(&path) == holder_line().trim() =>
                {
                    attempt += 1;
                    std::thread::sleep(std::time::Duration::from_millis(20));
                }
                other => break other,
            }
        };
        match locked {
            Ok(()) => {
                // Say who holds it, for the error of a second process.
                use std::io::Seek;
                let me = holder_line();
                file.set_len(0)
                    .and_then(|_| file.seek(std::io::SeekFrom::Start(0)))
                    .and_then(|_| file.write_all(me.as_bytes()))
                    .and_then(|_| file.flush())
                    .map_err(|e| EvalError::io(&path, e))?;
                Ok(RunLock {
                    _file: file,
                    excl: None,
                })
            }
            Err(std::fs::TryLockError::WouldBlock) => Err(EvalError::Busy {
                dir: dir.to_path_buf(),
                holder: read_holder(&path),
            }),
            Err(std::fs::TryLockError::Error(e)) if lock_unsupported(&e) => {
                Self::acquire_excl(dir, file)
            }
            Err(std::fs::TryLockError::Error(e)) => Err(EvalError::io(&path, e)),
        }
    }

    fn acquire_excl(dir: &Path, file: std::fs::File) -> Result<RunLock, EvalError> {
        let path = dir.join(EXCL_LOCK_FILE);
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    f.write_all(holder_line().as_bytes())
                        .and_then(|_| f.sync_all())
                        .map_err(|e| EvalError::io(&path, e))?;
                    return Ok(RunLock {
                        _file: file,
                        excl: Some(path),
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = read_holder(&path);
                    if holder_is_dead(&holder) {
                        // Left by a killed process of this host: take it over.
                        let _ = std::fs::remove_file(&path);
                        continue;
                    }
                    return Err(EvalError::Busy {
                        dir: dir.to_path_buf(),
                        holder,
                    });
                }
                Err(e) => return Err(EvalError::io(&path, e)),
            }
        }
        Err(EvalError::Busy {
            dir: dir.to_path_buf(),
            holder: read_holder(&path),
        })
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        if let Some(p) = &self.excl {
            let _ = std::fs::remove_file(p);
        }
    }
}

fn lock_unsupported(e: &std::io::Error) -> bool {
    // ENOLCK (37 on Linux) is what NFS without a lock manager answers.
    e.kind() == std::io::ErrorKind::Unsupported || e.raw_os_error() == Some(37)
}

fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

fn holder_line() -> String {
    format!("pid {} on host {}\n", std::process::id(), host_name())
}

fn read_holder(path: &Path) -> String {
    std::fs::read_to_string(path)
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "another process".into())
}

/// Whether a `pid P on host H` holder is a process of this host that no longer exists.
fn holder_is_dead(holder: &str) -> bool {
    let mut words = holder.split_whitespace();
    let (Some("pid"), Some(pid), Some("on"), Some("host"), Some(host)) = (
        words.next(),
        words.next(),
        words.next(),
        words.next(),
        words.next(),
    ) else {
        return false;
    };
    host == host_name()
        && pid.parse::<u32>().is_ok()
        && Path::new("/proc/self").exists()
        && !Path::new("/proc").join(pid).exists()
}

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
    /// What made the phrase vectors the method compared text with (the compiled-in table, a
    /// table file, or a model run by the binary, with its checksum); `None` for a method that
    /// reads no text and for runs that predate this field.
    #[serde(default)]
    pub text_encoder: Option<nlslam_language::EncoderInfo>,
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
            .or_else(|| {
                let enc = |e: &Option<nlslam_language::EncoderInfo>| {
                    e.as_ref().map_or("none".to_string(), |e| e.summary())
                };
                f(
                    "text encoder",
                    enc(&self.text_encoder),
                    enc(&other.text_encoder),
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
    /// 1-based line number in the file it was read from.
    pub line: usize,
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
            Ok((raw, value)) => out.push(Line {
                raw,
                line: line_no,
                value,
            }),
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

/// Sort record lines by episode index. An exact duplicate (the same bytes: the same episode
/// recorded twice, as a requeued job does) is dropped; two different records of one index are
/// an error naming both lines.
pub fn sort_unique<T>(
    mut lines: Vec<Line<T>>,
    index: impl Fn(&T) -> usize,
    what: &Path,
) -> Result<Vec<Line<T>>, EvalError> {
    lines.sort_by_key(|l| (index(&l.value), l.line));
    let mut out: Vec<Line<T>> = Vec::with_capacity(lines.len());
    for l in lines {
        if let Some(prev) = out.last()
            && index(&prev.value) == index(&l.value)
        {
            if prev.raw == l.raw {
                continue;
            }
            return Err(EvalError::Malformed {
                path: what.to_path_buf(),
                line: l.line,
                message: format!(
                    "episode index {} is recorded differently on line {} (run `nlslam eval --repair`)",
                    index(&l.value),
                    prev.line
                ),
            });
        }
        out.push(l);
    }
    Ok(out)
}

/// Sort timing lines by episode index, keeping the first of each index (timings are
/// wall-clock, so two runs of one episode never agree byte for byte).
pub fn sort_timings(mut lines: Vec<Line<TimingRecord>>) -> Vec<Line<TimingRecord>> {
    lines.sort_by_key(|l| (l.value.index, l.line));
    lines.dedup_by_key(|l| l.value.index);
    lines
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

/// What [`repair`] did to a run directory.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RepairReport {
    /// Episode records kept.
    pub kept: usize,
    /// Line numbers of `episodes.jsonl` dropped because they did not parse (a torn last line
    /// included).
    pub malformed: Vec<usize>,
    /// Line numbers dropped because an earlier line already recorded that episode index.
    pub duplicates: Vec<usize>,
    /// Line numbers dropped because their (index, id) is not an episode of the episode file.
    pub foreign: Vec<usize>,
    /// Timing lines dropped (unparseable, duplicated, or of a dropped record).
    pub timings_dropped: usize,
}

impl RepairReport {
    /// Whether anything was dropped.
    pub fn changed(&self) -> bool {
        !(self.malformed.is_empty() && self.duplicates.is_empty() && self.foreign.is_empty())
            || self.timings_dropped > 0
    }
}

/// Every line of a JSON Lines file that parses as `T` (with its line number), and the line
/// numbers of those that do not (a last line without its newline counts as not parsing).
fn read_lines_lenient<T: serde::de::DeserializeOwned>(
    path: &Path,
) -> Result<(Vec<Line<T>>, Vec<usize>), EvalError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), Vec::new())),
        Err(e) => return Err(EvalError::io(path, e)),
    };
    let mut good = Vec::new();
    let mut bad = Vec::new();
    let mut rest: &[u8] = &bytes;
    let mut line_no = 0;
    while !rest.is_empty() {
        line_no += 1;
        let (raw, complete, next) = match rest.iter().position(|&b| b == b'\n') {
            Some(n) => (&rest[..n], true, &rest[n + 1..]),
            None => (rest, false, &rest[rest.len()..]),
        };
        rest = next;
        let parsed = complete
            .then(|| std::str::from_utf8(raw).ok())
            .flatten()
            .and_then(|t| {
                serde_json::from_str::<T>(t)
                    .ok()
                    .map(|v| (t.to_string(), v))
            });
        match parsed {
            Some((raw, value)) => good.push(Line {
                raw,
                line: line_no,
                value,
            }),
            None => bad.push(line_no),
        }
    }
    Ok((good, bad))
}

/// Rewrite a damaged run directory to its valid records: every `episodes.jsonl` line that
/// parses, names the episode at its index of `episode_ids` (the episode file, in order) and is
/// the first record of that index; the timings of the records kept. Files are rewritten
/// atomically; `run.json` is left as it is. Dropped episodes are simply missing afterwards, so
/// a resumed run runs them again.
pub fn repair(dir: &Path, episode_ids: &[String]) -> Result<RepairReport, EvalError> {
    let ep_path = dir.join(EPISODES_FILE);
    let tm_path = dir.join(TIMINGS_FILE);
    let (records, malformed) = read_lines_lenient::<EpisodeRecord>(&ep_path)?;
    let mut report = RepairReport {
        malformed,
        ..RepairReport::default()
    };
    let mut kept: Vec<Line<EpisodeRecord>> = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for l in records {
        if episode_ids.get(l.value.index) != Some(&l.value.id) {
            report.foreign.push(l.line);
        } else if !seen.insert(l.value.index) {
            report.duplicates.push(l.line);
        } else {
            kept.push(l);
        }
    }
    kept.sort_by_key(|l| l.value.index);
    report.kept = kept.len();
    let (timings, bad_timings) = read_lines_lenient::<TimingRecord>(&tm_path)?;
    let n_timings = timings.len() + bad_timings.len();
    let timings: Vec<_> = sort_timings(timings)
        .into_iter()
        .filter(|t| {
            seen.contains(&t.value.index) && episode_ids.get(t.value.index) == Some(&t.value.id)
        })
        .collect();
    report.timings_dropped = n_timings - timings.len();
    if report.changed() {
        write_lines(&ep_path, &kept)?;
        write_lines(&tm_path, &timings)?;
    }
    Ok(report)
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
