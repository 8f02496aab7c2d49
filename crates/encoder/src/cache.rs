//! The on-disk vector cache (`text.cache_dir`): phrase vectors a model computed in earlier
//! runs, so that a study re-running the same phrases does not run the model on them again.
//!
//! # What is stored, and when it is trusted
//! One file per model and implementation, `<cache_dir>/<key>.nlsv` (format below: the vectors'
//! exact bits, unlike a `nlslam-embeddings/1` table, whose loader renormalises); `<key>` is the first 16
//! hex digits of SHA-256 over the model's checksum ([`crate::checksum::ModelFiles::checksum`],
//! all its files) and this crate's version. A phrase's vector depends only on the phrase and
//! the model (bit-identical alone or in any batch, on any thread count:
//! `tests/determinism.rs`), so a vector read back is the one the model would compute now,
//! provided the code computing it is the same. That is checked, not assumed: every file holds
//! the vectors of [`PROBES`], and a file is used only when the loaded model reproduces them
//! bit for bit (a new candle, a changed pooling or another CPU path fails the check, and the
//! file is then ignored and rewritten).
//!
//! # Writing
//! [`CachedEncoder::flush`] merges the file as it is now with the vectors computed since it
//! was read, writes the union to a temporary file beside it and renames it over the old one:
//! a reader sees the old file or the new one, never a torn one, and two runs flushing at once
//! lose at most the other's new phrases (encoded again next time), never a vector. A file that
//! cannot be read is ignored with a warning; one that cannot be written is a warning. The cache
//! never changes a result and never fails a run.
//!
//! # Format
//! `NLSLAMVC`, then little-endian `u32` version (1), dimension and entry count, then per entry
//! a `u32` byte length, the phrase (UTF-8, normalised) and `dimension` `f32`s.

use crate::bert::BertEncoder;
use crate::checksum::sha256_hex;
use nlslam_language::{EncoderInfo, PhraseEncoder};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Phrases every cache file holds, re-encoded at load to check the file against the model.
pub const PROBES: [&str; 3] = ["chair", "the blue wooden table", "tv monitor"];

/// File name extension of cache files.
pub const EXTENSION: &str = "nlsv";

/// A [`BertEncoder`] in front of which the vectors of the cache file are looked up first.
pub struct CachedEncoder {
    model: BertEncoder,
    file: PathBuf,
    /// Vectors read from the file (trusted: the probes matched).
    stored: BTreeMap<String, Vec<f32>>,
    /// The model's vectors of [`PROBES`], computed once at load.
    probes: BTreeMap<String, Vec<f32>>,
    /// Vectors the model computed in this process, not in the file yet.
    fresh: Mutex<BTreeMap<String, Vec<f32>>>,
    /// Phrases answered from `stored`.
    hits: Mutex<u64>,
    /// Why the file was not used, if it was not (reported by [`CachedEncoder::flush`]).
    note: Option<String>,
}

/// The cache file of `model` in `dir`.
pub fn cache_file(dir: &Path, model: &EncoderInfo) -> PathBuf {
    let key = sha256_hex(
        format!(
            "{}\nnlslam-encoder {}\n",
            model.checksum,
            env!("CARGO_PKG_VERSION")
        )
        .as_bytes(),
    );
    dir.join(format!("{}.{EXTENSION}", &key[..16]))
}

const MAGIC: &[u8; 8] = b"NLSLAMVC";

/// The bytes of a cache file holding `vectors` (all of dimension `dim`).
fn encode_file(dim: usize, vectors: &BTreeMap<String, Vec<f32>>) -> Vec<u8> {
    let mut b = Vec::with_capacity(20 + vectors.len() * (16 + 4 * dim));
    b.extend_from_slice(MAGIC);
    for w in [1u32, dim as u32, vectors.len() as u32] {
        b.extend_from_slice(&w.to_le_bytes());
    }
    for (p, v) in vectors {
        b.extend_from_slice(&(p.len() as u32).to_le_bytes());
        b.extend_from_slice(p.as_bytes());
        v.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
    }
    b
}

/// A cursor over a cache file's bytes.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).ok_or("length overflow")?;
        let s = self
            .bytes
            .get(self.at..end)
            .ok_or_else(|| format!("truncated at byte {}", self.at))?;
        self.at = end;
        Ok(s)
    }

    fn word(&mut self) -> Result<usize, String> {
        let w = self.take(4)?;
        Ok(u32::from_le_bytes([w[0], w[1], w[2], w[3]]) as usize)
    }
}

/// The vectors of a cache file's bytes, each of dimension `dim`, or what is wrong.
fn decode_file(bytes: &[u8], dim: usize) -> Result<BTreeMap<String, Vec<f32>>, String> {
    let mut r = Reader { bytes, at: 0 };
    if r.take(8)? != MAGIC {
        return Err("no NLSLAMVC header".into());
    }
    let (version, file_dim, count) = (r.word()?, r.word()?, r.word()?);
    if version != 1 {
        return Err(format!("version {version}, expected 1"));
    }
    if file_dim != dim {
        return Err(format!(
            "{file_dim}-dimensional vectors, the model makes {dim}"
        ));
    }
    let mut out = BTreeMap::new();
    for i in 0..count {
        let n = r.word()?;
        let p = std::str::from_utf8(r.take(n)?)
            .map_err(|e| format!("entry {i}: phrase not UTF-8 ({e})"))?
            .to_string();
        let v: Vec<f32> = r
            .take(4 * dim)?
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        if v.iter().any(|x| !x.is_finite()) {
            return Err(format!("entry {i} (\"{p}\"): non-finite vector"));
        }
        out.insert(p, v);
    }
    if r.at != bytes.len() {
        return Err(format!("{} bytes after the last entry", bytes.len() - r.at));
    }
    Ok(out)
}

/// Whether two vectors are equal bit for bit.
fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Read a cache file: its vectors, or why they cannot be used (`Ok(None)` when there is none).
/// Only a file holding every probe's vector bit for bit is used.
fn read(
    file: &Path,
    dim: usize,
    probes: &BTreeMap<String, Vec<f32>>,
) -> Result<Option<BTreeMap<String, Vec<f32>>>, String> {
    let bytes = match std::fs::read(file) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("cannot read {}: {e}", file.display())),
    };
    let vectors = decode_file(&bytes, dim)
        .map_err(|e| format!("{} is not a usable vector cache ({e})", file.display()))?;
    for (p, v) in probes {
        if !vectors.get(p).is_some_and(|c| same_bits(c, v)) {
            return Err(format!(
                "{} was made by other code (the probe \"{p}\" differs)",
                file.display()
            ));
        }
    }
    Ok(Some(vectors))
}

impl CachedEncoder {
    /// `model` behind the cache file for it in `dir` (read now, if there is a usable one).
    pub fn new(model: BertEncoder, dir: &Path) -> Self {
        let file = cache_file(dir, model.info());
        let names: Vec<String> = PROBES.iter().map(|p| p.to_string()).collect();
        let (probes, stored, note) = match model.encode(&names) {
            Ok(v) => {
                let probes: BTreeMap<String, Vec<f32>> = names.into_iter().zip(v).collect();
                match read(&file, model.dim(), &probes) {
                    Ok(Some(v)) => (probes, v, None),
                    Ok(None) => (probes, BTreeMap::new(), None),
                    Err(why) => (probes, BTreeMap::new(), Some(format!("{why}; ignored"))),
                }
            }
            // without probe vectors no file can be checked: the cache is not used
            Err(e) => (
                BTreeMap::new(),
                BTreeMap::new(),
                Some(format!("the probes do not encode ({e}); cache off")),
            ),
        };
        CachedEncoder {
            model,
            file,
            probes,
            stored,
            fresh: Mutex::new(BTreeMap::new()),
            hits: Mutex::new(0),
            note,
        }
    }

    /// The cache file.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// Phrases the file held when it was read.
    pub fn stored(&self) -> usize {
        self.stored.len()
    }

    /// Write the vectors computed since the file was read (merged with the file as it is now;
    /// see the module docs). Returns one line for the run's log.
    pub fn flush(&self) -> String {
        let fresh = self.fresh.lock().unwrap_or_else(|p| p.into_inner()).clone();
        let hits = *self.hits.lock().unwrap_or_else(|p| p.into_inner());
        let mut line = format!(
            "vector cache {}: {hits} phrases read, {} new",
            self.file.display(),
            fresh.len()
        );
        if let Some(n) = &self.note {
            line.push_str(&format!(" (warning: {n})"));
        }
        if fresh.is_empty() && self.note.is_none() && self.file.exists() {
            return line;
        }
        match self.write(fresh) {
            Ok(n) => line.push_str(&format!(", {n} in the file")),
            Err(e) => line.push_str(&format!(" (warning: not written: {e})")),
        }
        line
    }

    fn write(&self, fresh: BTreeMap<String, Vec<f32>>) -> Result<usize, String> {
        if self.probes.is_empty() {
            return Err("no probe vectors".into());
        }
        let mut all = match read(&self.file, self.model.dim(), &self.probes) {
            Ok(Some(v)) => v,
            _ => BTreeMap::new(),
        };
        all.extend(self.stored.iter().map(|(k, v)| (k.clone(), v.clone())));
        all.extend(fresh);
        all.extend(self.probes.iter().map(|(k, v)| (k.clone(), v.clone())));
        let bytes = encode_file(self.model.dim(), &all);
        let dir = self.file.parent().unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        // unique per process and per flush, so that no two writers share a temporary file
        static FLUSHES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let tmp = dir.join(format!(
            ".{}.{}-{}.tmp",
            self.file
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
            std::process::id(),
            FLUSHES.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
        ));
        std::fs::write(&tmp, &bytes).map_err(|e| format!("{}: {e}", tmp.display()))?;
        std::fs::rename(&tmp, &self.file).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            format!("{}: {e}", self.file.display())
        })?;
        Ok(all.len())
    }
}

impl PhraseEncoder for CachedEncoder {
    fn dim(&self) -> usize {
        self.model.dim()
    }
    fn info(&self) -> EncoderInfo {
        self.model.info().clone()
    }
    fn encode(&self, phrases: &[String]) -> Result<Vec<Vec<f32>>, String> {
        let mut out: Vec<Option<Vec<f32>>> = phrases
            .iter()
            .map(|p| self.stored.get(p).cloned())
            .collect();
        let hits = out.iter().filter(|v| v.is_some()).count() as u64;
        *self.hits.lock().unwrap_or_else(|p| p.into_inner()) += hits;
        let missing: Vec<String> = phrases
            .iter()
            .zip(&out)
            .filter(|(_, v)| v.is_none())
            .map(|(p, _)| p.clone())
            .collect();
        if !missing.is_empty() {
            let computed = self.model.encode(&missing).map_err(|e| e.to_string())?;
            let mut fresh = self.fresh.lock().unwrap_or_else(|p| p.into_inner());
            let mut it = missing.iter().zip(computed);
            for slot in out.iter_mut().filter(|v| v.is_none()) {
                let (p, v) = it.next().expect("one vector per missing phrase");
                fresh.insert(p.clone(), v.clone());
                *slot = Some(v);
            }
        }
        Ok(out.into_iter().map(|v| v.expect("filled")).collect())
    }
    fn flush(&self) -> Option<String> {
        Some(CachedEncoder::flush(self))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vectors() -> BTreeMap<String, Vec<f32>> {
        BTreeMap::from([
            ("chair".to_string(), vec![0.6, -0.0, 0.8]),
            ("blue sofa".to_string(), vec![1.0, 0.0, f32::MIN_POSITIVE]),
        ])
    }

    #[test]
    fn a_file_reads_back_bit_for_bit() {
        let v = vectors();
        let back = decode_file(&encode_file(3, &v), 3).unwrap();
        assert_eq!(back.len(), 2);
        for (p, x) in &v {
            assert!(same_bits(x, &back[p]), "{p}");
        }
        // -0.0 and 0.0 are equal as numbers, not as bits
        assert!(!same_bits(&[0.0], &[-0.0]));
        assert!(
            decode_file(&encode_file(3, &BTreeMap::new()), 3)
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn damaged_files_are_refused_with_the_reason() {
        let good = encode_file(3, &vectors());
        let err = |b: &[u8], dim: usize| decode_file(b, dim).unwrap_err();
        assert!(err(b"NLSLAMEM\x01\0\0\0", 3).contains("header"));
        assert!(err(&good[..good.len() - 1], 3).contains("truncated"));
        assert!(err(&[good.as_slice(), b"x"].concat(), 3).contains("after the last entry"));
        assert!(err(&good, 4).contains("3-dimensional"));
        let mut v2 = good.clone();
        v2[8] = 2;
        assert!(err(&v2, 3).contains("version 2"));
        let mut nan = vectors();
        nan.insert("lamp".into(), vec![f32::NAN, 0.0, 0.0]);
        assert!(err(&encode_file(3, &nan), 3).contains("non-finite"));
        // a count far beyond the bytes is a truncation, not an allocation
        let mut huge = good;
        huge[16..20].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(err(&huge, 3).contains("truncated"));
    }

    #[test]
    fn the_file_name_follows_the_model_checksum() {
        let info = |c: &str| EncoderInfo {
            kind: "model".into(),
            name: "m".into(),
            checksum: c.into(),
        };
        let d = Path::new("/c");
        assert_eq!(
            cache_file(d, &info("sha256:a")),
            cache_file(d, &info("sha256:a"))
        );
        assert_ne!(
            cache_file(d, &info("sha256:a")),
            cache_file(d, &info("sha256:b"))
        );
        assert!(
            cache_file(d, &info("x"))
                .to_string_lossy()
                .ends_with(".nlsv")
        );
    }
}
