//! Text similarity for data association: a table of sentence-encoder vectors for category and
//! attribute phrases, with a documented fallback for phrases outside it.
//!
//! The paper associates inferred landmarks with detections by the cosine similarity of CLIP text
//! features. We ship the vectors of the real **all-MiniLM-L6-v2** sentence encoder (384 dims, unit
//! norm), computed offline by `tools/embed_phrases.py` for every landmark, region and attribute
//! word of the parser's lexicon, every world-vocabulary category alone and with each of its
//! attributes (`"blue chair"`), and the Matterport3D top-200 categories: `data/text_embeddings.bin`,
//! 1411 phrases, 2.2 MB, compiled in. A user's table (e.g. CLIP text features exported from Python)
//! in the same format loads with [`TextEmbeddings::from_file`].
//!
//! # Phrases outside the table ([`TextEmbeddings::embed`])
//! 1. **Exact**: the normalised phrase (lower case, single spaces) is in the table.
//! 2. **Composed**: the longest suffix of the phrase that is in the table is the head
//!    (`"chair"` in `"small blue chair"`); each remaining modifier word contributes the vector of
//!    `"<modifier> <head>"` if the table has it, else its own vector (if present) plus the head's;
//!    unknown modifiers are skipped; the result is the normalised sum. A plural last word is
//!    singularised first (`"chairs"` → `"chair"`).
//! 3. **Trigram**: otherwise a 256-dim hashed character-trigram vector (FNV-1a). It lives in a
//!    different space, so [`TextEmbeddings::similarity`] compares two phrases by trigrams
//!    whenever either of them needs this fallback (a purely lexical similarity).
//!
//! # A real encoder at run time ([`PhraseEncoder`], [`TextEmbeddings::from_encoder`])
//! A [`TextEmbeddings`] may instead be backed by a sentence encoder (the `nlslam-encoder` crate
//! runs all-MiniLM-L6-v2 or another BERT-family model in pure Rust). Then every phrase is
//! encoded by the model itself (no composition, no trigrams: [`VectorSource::Encoded`]), once
//! per table: [`TextEmbeddings::precompute`] encodes a run's phrases in batches up front, and a
//! phrase met later is encoded alone and cached. Encoders must give a phrase the same vector
//! alone or in any batch (the encoder crate tests it), so the cache's contents never depend on
//! the order in which threads asked. [`TextEmbeddings::info`] names what made the vectors.
//!
//! # File format `nlslam-embeddings/1` (integers u32 little-endian)
//! `b"NLSLAMEM"`, version = 1, dim, count, phrase_bytes, the phrases in UTF-8 joined by `\n`
//! (`phrase_bytes` bytes, lower case, unique), then `count × dim` f32 little-endian
//! (each vector is re-normalised on load).

use crate::spec::LandmarkSpec;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

/// The compiled-in table (`data/text_embeddings.bin`).
pub const DEFAULT_EMBEDDINGS: &[u8] = include_bytes!("../data/text_embeddings.bin");

/// [`EncoderInfo::name`] of the compiled-in table.
pub const BUILTIN_NAME: &str = "all-MiniLM-L6-v2 (compiled-in table of 1411 phrases, Python reference; composed/trigram fallback)";

const MAGIC: &[u8; 8] = b"NLSLAMEM";
/// Dimension of the trigram fallback space.
pub const TRIGRAM_DIM: usize = 256;

/// Errors loading an embedding table.
#[derive(Debug, thiserror::Error)]
pub enum EmbeddingError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The bytes are not a valid `nlslam-embeddings/1` table.
    #[error("{origin}: {reason}")]
    Format {
        /// File name or `<default>`.
        origin: String,
        /// What is wrong (names the field).
        reason: String,
    },
}

/// Where a phrase vector came from (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum VectorSource {
    /// The phrase is in the table.
    Exact,
    /// Normalised sum of table vectors of the head and its modifiers.
    Composed,
    /// Hashed character trigrams (a different, lexical space).
    Trigram,
    /// Computed by the table's sentence encoder ([`TextEmbeddings::from_encoder`]).
    Encoded,
}

/// What made a table's vectors: recorded in every run's `run.json` and `metrics.json` and
/// printed in report headers, so that no figure hides its encoder.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct EncoderInfo {
    /// `builtin-table` (the compiled-in table), `table-file` (a user's `nlslam-embeddings/1`
    /// file) or `model` (a sentence encoder run by the binary).
    pub kind: String,
    /// Human-readable name: `all-MiniLM-L6-v2 (compiled-in table, Python reference)`, the
    /// table's path, or the model's name and folder.
    pub name: String,
    /// Checksum of what the vectors came from (`sha256:` + hex): the table bytes, or the
    /// model's files (see the encoder crate's README for what is hashed).
    pub checksum: String,
}

impl EncoderInfo {
    /// One line for report headers: `model all-MiniLM-L6-v2 (…) sha256:1234abcd…`.
    pub fn summary(&self) -> String {
        let short: String = self.checksum.chars().take(23).collect();
        format!("{} {} {short}", self.kind, self.name)
    }
}

/// A sentence encoder: phrases → unit vectors of a fixed dimension. Implementations must be
/// deterministic and give a phrase the same vector whether it is encoded alone or in a batch.
pub trait PhraseEncoder: Send + Sync {
    /// Vector dimension.
    fn dim(&self) -> usize;
    /// What the vectors come from (kind `model`).
    fn info(&self) -> EncoderInfo;
    /// Unit vectors of `phrases` (normalised lower-case text), one per phrase, in order.
    fn encode(&self, phrases: &[String]) -> Result<Vec<Vec<f32>>, String>;
    /// Persist what it computed (an on-disk cache) and say so in one line for the run's log;
    /// `None` when there is nothing to persist. Never fails a run: problems are in the line.
    fn flush(&self) -> Option<String> {
        None
    }
}

/// Counters of an encoder-backed table (what the stage profile reports).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EncoderStats {
    /// Phrases encoded in batches by [`TextEmbeddings::precompute`].
    pub precomputed: u64,
    /// Phrases met later and encoded alone.
    pub lazily_encoded: u64,
    /// Lookups answered from the cache.
    pub cache_hits: u64,
    /// Encoder failures (the phrase then falls back to the trigram vector).
    pub errors: u64,
    /// Wall time spent inside the encoder, nanoseconds.
    pub encode_ns: u64,
}

struct EncoderCache {
    encoder: Box<dyn PhraseEncoder>,
    vectors: Mutex<BTreeMap<String, Arc<[f32]>>>,
    stats: Mutex<EncoderStats>,
}

/// Checksum of a table's bytes: 64-bit FNV-1a (`fnv1a:` + 16 hex digits); this crate stays free
/// of hashing dependencies (the encoder crate hashes model files with SHA-256).
fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("fnv1a:{h:016x}")
}

/// A unit vector for a phrase, and how it was obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct PhraseVector {
    /// Unit-norm vector (table dimension, or [`TRIGRAM_DIM`] for trigram vectors).
    pub vector: Vec<f32>,
    /// How it was obtained.
    pub source: VectorSource,
}

/// A table of phrase → unit vector, optionally backed by a sentence encoder (then the table
/// is a cache of what the encoder computed). Cloning shares the encoder and its cache.
#[derive(Clone)]
pub struct TextEmbeddings {
    dim: usize,
    phrases: Vec<String>,
    index: BTreeMap<String, usize>,
    data: Vec<f32>,
    info: EncoderInfo,
    encoder: Option<Arc<EncoderCache>>,
}

impl std::fmt::Debug for TextEmbeddings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TextEmbeddings")
            .field("dim", &self.dim)
            .field("phrases", &self.phrases.len())
            .field("info", &self.info)
            .field("encoder", &self.encoder.is_some())
            .finish()
    }
}

impl TextEmbeddings {
    /// The compiled-in all-MiniLM-L6-v2 table, parsed once.
    pub fn builtin() -> &'static TextEmbeddings {
        static TABLE: OnceLock<TextEmbeddings> = OnceLock::new();
        TABLE.get_or_init(|| {
            Self::from_bytes(DEFAULT_EMBEDDINGS, "<default>")
                .expect("the compiled-in embedding table is valid (unit-tested)")
        })
    }

    /// [`TextEmbeddings::builtin`] behind a shared pointer (one copy per process).
    pub fn builtin_shared() -> Arc<TextEmbeddings> {
        static TABLE: OnceLock<Arc<TextEmbeddings>> = OnceLock::new();
        TABLE
            .get_or_init(|| Arc::new(Self::builtin().clone()))
            .clone()
    }

    /// Load a table file in the `nlslam-embeddings/1` format ([`EncoderInfo`] kind
    /// `table-file`).
    pub fn from_file(path: &Path) -> Result<Self, EmbeddingError> {
        let bytes = std::fs::read(path).map_err(|source| EmbeddingError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let mut t = Self::from_bytes(&bytes, &path.display().to_string())?;
        t.info = EncoderInfo {
            kind: "table-file".into(),
            name: path.display().to_string(),
            checksum: fnv1a(&bytes),
        };
        Ok(t)
    }

    /// An empty table backed by `encoder`: every phrase is encoded by it, once
    /// ([`TextEmbeddings::precompute`] in batches, otherwise alone on first use).
    pub fn from_encoder(encoder: Box<dyn PhraseEncoder>) -> Self {
        TextEmbeddings {
            dim: encoder.dim(),
            phrases: Vec::new(),
            index: BTreeMap::new(),
            data: Vec::new(),
            info: encoder.info(),
            encoder: Some(Arc::new(EncoderCache {
                encoder,
                vectors: Mutex::new(BTreeMap::new()),
                stats: Mutex::new(EncoderStats::default()),
            })),
        }
    }

    /// What made this table's vectors.
    pub fn info(&self) -> &EncoderInfo {
        &self.info
    }

    /// Whether the vectors come from a sentence encoder run by this process.
    pub fn has_encoder(&self) -> bool {
        self.encoder.is_some()
    }

    /// [`PhraseEncoder::flush`] of the encoder behind this table (`None` for a plain table).
    pub fn flush_encoder(&self) -> Option<String> {
        self.encoder.as_ref().and_then(|c| c.encoder.flush())
    }

    /// The encoder's counters (all zero for a plain table).
    pub fn encoder_stats(&self) -> EncoderStats {
        self.encoder
            .as_ref()
            .map_or_else(EncoderStats::default, |c| {
                *c.stats.lock().unwrap_or_else(|p| p.into_inner())
            })
    }

    /// Encode every phrase of `phrases` that is not cached yet, `batch` phrases per encoder
    /// call (in sorted order, so the batches do not depend on the caller's order). A no-op for
    /// a plain table. Returns the number of phrases newly encoded.
    pub fn precompute<I, S>(&self, phrases: I, batch: usize) -> Result<usize, String>
    where
        I: IntoIterator<Item = S>,
        S: AsRef<str>,
    {
        let Some(cache) = &self.encoder else {
            return Ok(0);
        };
        let wanted: std::collections::BTreeSet<String> = phrases
            .into_iter()
            .map(|p| normalise(p.as_ref()))
            .filter(|p| !p.is_empty())
            .collect();
        let missing: Vec<String> = {
            let v = cache.vectors.lock().unwrap_or_else(|p| p.into_inner());
            wanted.into_iter().filter(|p| !v.contains_key(p)).collect()
        };
        let t0 = std::time::Instant::now();
        for chunk in missing.chunks(batch.max(1)) {
            let vectors = cache.encoder.encode(chunk)?;
            if vectors.len() != chunk.len() || vectors.iter().any(|v| v.len() != self.dim) {
                return Err(format!(
                    "encoder returned {} vectors for {} phrases (dimension {} expected)",
                    vectors.len(),
                    chunk.len(),
                    self.dim
                ));
            }
            let mut v = cache.vectors.lock().unwrap_or_else(|p| p.into_inner());
            for (p, x) in chunk.iter().zip(vectors) {
                v.insert(p.clone(), x.into());
            }
        }
        let mut s = cache.stats.lock().unwrap_or_else(|p| p.into_inner());
        s.precomputed += missing.len() as u64;
        s.encode_ns += t0.elapsed().as_nanos() as u64;
        Ok(missing.len())
    }

    /// The encoder's vector of the normalised phrase `p` (cached), `None` on encoder failure.
    fn encoded(&self, cache: &EncoderCache, p: &str) -> Option<Arc<[f32]>> {
        if let Some(v) = cache
            .vectors
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(p)
        {
            let v = v.clone();
            cache
                .stats
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .cache_hits += 1;
            return Some(v);
        }
        // Encoded outside the lock: two threads may encode the same phrase at once; both get
        // the same vector (the encoder is deterministic), so the cache holds it either way.
        let t0 = std::time::Instant::now();
        let out = cache.encoder.encode(&[p.to_string()]);
        let ns = t0.elapsed().as_nanos() as u64;
        let mut s = cache.stats.lock().unwrap_or_else(|p| p.into_inner());
        s.encode_ns += ns;
        match out {
            Ok(mut v) if v.len() == 1 && v[0].len() == self.dim => {
                s.lazily_encoded += 1;
                drop(s);
                let v: Arc<[f32]> = v.pop().expect("one vector").into();
                cache
                    .vectors
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .insert(p.to_string(), v.clone());
                Some(v)
            }
            _ => {
                s.errors += 1;
                None
            }
        }
    }

    /// Parse a table from bytes; `origin` names it in errors.
    pub fn from_bytes(bytes: &[u8], origin: &str) -> Result<Self, EmbeddingError> {
        let err = |reason: String| EmbeddingError::Format {
            origin: origin.to_string(),
            reason,
        };
        if bytes.len() < 24 || &bytes[..8] != MAGIC {
            return Err(err("missing NLSLAMEM magic header".into()));
        }
        let word =
            |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let (version, dim, count, phrase_bytes) = (
            word(8),
            word(12) as usize,
            word(16) as usize,
            word(20) as usize,
        );
        if version != 1 {
            return Err(err(format!("version: expected 1, got {version}")));
        }
        if dim == 0 || dim > 65_536 {
            return Err(err(format!("dim: {dim} out of range 1..=65536")));
        }
        let body = &bytes[24..];
        let expected = phrase_bytes.saturating_add(
            count
                .checked_mul(dim)
                .and_then(|n| n.checked_mul(4))
                .unwrap_or(usize::MAX),
        );
        if body.len() != expected {
            return Err(err(format!(
                "size: {} bytes after the header, expected {expected} (phrase_bytes {phrase_bytes} + {count} x {dim} f32)",
                body.len()
            )));
        }
        let names = std::str::from_utf8(&body[..phrase_bytes])
            .map_err(|e| err(format!("phrases: invalid UTF-8 ({e})")))?;
        let phrases: Vec<String> = if count == 0 {
            Vec::new()
        } else {
            names.split('\n').map(str::to_string).collect()
        };
        if phrases.len() != count {
            return Err(err(format!(
                "phrases: {} names for count {count}",
                phrases.len()
            )));
        }
        let mut index = BTreeMap::new();
        for (i, p) in phrases.iter().enumerate() {
            if p.is_empty() || normalise(p) != *p {
                return Err(err(format!(
                    "phrases[{i}]: \"{p}\" is not a normalised lower-case phrase"
                )));
            }
            if index.insert(p.clone(), i).is_some() {
                return Err(err(format!("phrases[{i}]: duplicate \"{p}\"")));
            }
        }
        let mut data: Vec<f32> = body[phrase_bytes..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        for (i, v) in data.chunks_exact_mut(dim).enumerate() {
            let n = v
                .iter()
                .map(|x| f64::from(*x) * f64::from(*x))
                .sum::<f64>()
                .sqrt();
            if !n.is_finite() || n == 0.0 {
                return Err(err(format!(
                    "vectors[{i}] (\"{}\"): zero or non-finite",
                    phrases[i]
                )));
            }
            v.iter_mut().for_each(|x| *x = (f64::from(*x) / n) as f32);
        }
        Ok(Self {
            dim,
            phrases,
            index,
            data,
            info: EncoderInfo {
                kind: "builtin-table".into(),
                name: BUILTIN_NAME.into(),
                checksum: fnv1a(bytes),
            },
            encoder: None,
        })
    }

    /// Build a table from phrases and vectors (each normalised); for tests and exporters.
    pub fn from_vectors(entries: &[(&str, Vec<f32>)]) -> Result<Self, EmbeddingError> {
        let dim = entries.first().map_or(1, |e| e.1.len());
        let mut bytes = Vec::new();
        bytes.extend_from_slice(MAGIC);
        let names = entries.iter().map(|e| e.0).collect::<Vec<_>>().join("\n");
        for w in [1u32, dim as u32, entries.len() as u32, names.len() as u32] {
            bytes.extend_from_slice(&w.to_le_bytes());
        }
        bytes.extend_from_slice(names.as_bytes());
        for (p, v) in entries {
            if v.len() != dim {
                return Err(EmbeddingError::Format {
                    origin: "<vectors>".into(),
                    reason: format!("\"{p}\": {} dims, expected {dim}", v.len()),
                });
            }
            v.iter()
                .for_each(|x| bytes.extend_from_slice(&x.to_le_bytes()));
        }
        let mut t = Self::from_bytes(&bytes, "<vectors>")?;
        t.info = EncoderInfo {
            kind: "table-file".into(),
            name: "<vectors>".into(),
            checksum: fnv1a(&bytes),
        };
        Ok(t)
    }

    /// Serialise in the `nlslam-embeddings/1` format.
    pub fn to_bytes(&self) -> Vec<u8> {
        let names = self.phrases.join("\n");
        let mut bytes = Vec::with_capacity(24 + names.len() + self.data.len() * 4);
        bytes.extend_from_slice(MAGIC);
        for w in [
            1u32,
            self.dim as u32,
            self.phrases.len() as u32,
            names.len() as u32,
        ] {
            bytes.extend_from_slice(&w.to_le_bytes());
        }
        bytes.extend_from_slice(names.as_bytes());
        self.data
            .iter()
            .for_each(|x| bytes.extend_from_slice(&x.to_le_bytes()));
        bytes
    }

    /// Vector dimension of the table.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of phrases.
    pub fn len(&self) -> usize {
        self.phrases.len()
    }

    /// Whether the table is empty.
    pub fn is_empty(&self) -> bool {
        self.phrases.is_empty()
    }

    /// The phrases, in table order.
    pub fn phrases(&self) -> &[String] {
        &self.phrases
    }

    /// The stored unit vector of a phrase (normalised first), if it is in the table.
    pub fn get(&self, phrase: &str) -> Option<&[f32]> {
        let i = *self.index.get(normalise(phrase).as_str())?;
        Some(&self.data[i * self.dim..(i + 1) * self.dim])
    }

    /// The vector of any phrase: encoded (a table backed by an encoder), else exact, composed,
    /// or trigram (see the module docs).
    pub fn embed(&self, phrase: &str) -> PhraseVector {
        let p = normalise(phrase);
        if let Some(cache) = &self.encoder
            && !p.is_empty()
            && let Some(v) = self.encoded(cache, &p)
        {
            return PhraseVector {
                vector: v.to_vec(),
                source: VectorSource::Encoded,
            };
        }
        if let Some(v) = self.get(&p) {
            return PhraseVector {
                vector: v.to_vec(),
                source: VectorSource::Exact,
            };
        }
        let mut words: Vec<String> = p
            .split(' ')
            .filter(|w| !w.is_empty())
            .map(str::to_string)
            .collect();
        if let Some(last) = words.last_mut()
            && self.get(last).is_none()
            && let Some(s) = crate::lexicon::singular_candidates(last)
                .into_iter()
                .find(|s| self.get(s).is_some())
        {
            *last = s;
        }
        // Longest suffix in the table is the head.
        for start in 0..words.len() {
            let head = words[start..].join(" ");
            let Some(head_vec) = self.get(&head) else {
                continue;
            };
            let mut sum: Vec<f64> = vec![0.0; self.dim];
            let add = |v: &[f32], sum: &mut Vec<f64>| {
                sum.iter_mut().zip(v).for_each(|(s, x)| *s += f64::from(*x))
            };
            let mut head_needed = start == 0;
            for m in &words[..start] {
                if let Some(v) = self.get(&format!("{m} {head}")) {
                    add(v, &mut sum);
                } else if let Some(v) = self.get(m) {
                    add(v, &mut sum);
                    head_needed = true;
                }
            }
            if head_needed || sum.iter().all(|x| *x == 0.0) {
                add(head_vec, &mut sum);
            }
            return PhraseVector {
                vector: unit_f32(&sum),
                source: if start == 0 {
                    VectorSource::Exact
                } else {
                    VectorSource::Composed
                },
            };
        }
        PhraseVector {
            vector: trigram_vector(&p),
            source: VectorSource::Trigram,
        }
    }

    /// Cosine similarity of two phrases in [-1, 1] (trigram space if either needs the trigram
    /// fallback).
    pub fn similarity(&self, a: &str, b: &str) -> f64 {
        let (va, vb) = (self.embed(a), self.embed(b));
        if va.source == VectorSource::Trigram || vb.source == VectorSource::Trigram {
            return cosine(
                &trigram_vector(&normalise(a)),
                &trigram_vector(&normalise(b)),
            );
        }
        cosine(&va.vector, &vb.vector)
    }

    /// The vector of an inferred landmark: its attributes then its category
    /// ([`LandmarkSpec::similarity_phrase`]).
    pub fn landmark_vector(&self, landmark: &LandmarkSpec) -> PhraseVector {
        self.embed(&landmark.similarity_phrase())
    }

    /// The phrase of a detection: its attributes then its label (`"blue chair"`).
    pub fn detection_phrase(label: &str, attributes: &[String]) -> String {
        let mut s = String::new();
        for a in attributes {
            s.push_str(a);
            s.push(' ');
        }
        s.push_str(label);
        s
    }

    /// The vector of a detection (label + attributes).
    pub fn detection_vector(&self, label: &str, attributes: &[String]) -> PhraseVector {
        self.embed(&Self::detection_phrase(label, attributes))
    }

    /// Cosine similarity between an inferred landmark and a detection (label + attributes).
    pub fn landmark_detection_similarity(
        &self,
        landmark: &LandmarkSpec,
        label: &str,
        attributes: &[String],
    ) -> f64 {
        self.similarity(
            &landmark.similarity_phrase(),
            &Self::detection_phrase(label, attributes),
        )
    }
}

impl Default for TextEmbeddings {
    /// A copy of [`TextEmbeddings::builtin`].
    fn default() -> Self {
        Self::builtin().clone()
    }
}

/// Lower case, ASCII-punctuation to spaces (except `-` and `'`), single spaces, trimmed.
pub fn normalise(phrase: &str) -> String {
    let mut out = String::with_capacity(phrase.len());
    let mut space = true;
    for c in phrase.chars().flat_map(char::to_lowercase) {
        let c = if c.is_alphanumeric() || c == '-' || c == '\'' {
            c
        } else {
            ' '
        };
        if c == ' ' {
            if !space {
                out.push(' ');
            }
            space = true;
        } else {
            out.push(c);
            space = false;
        }
    }
    if out.ends_with(' ') {
        out.pop();
    }
    out
}

/// Cosine of two vectors of equal length (0 if either is zero or lengths differ).
pub fn cosine(a: &[f32], b: &[f32]) -> f64 {
    if a.len() != b.len() {
        return 0.0;
    }
    let (mut ab, mut aa, mut bb) = (0.0f64, 0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(b) {
        let (x, y) = (f64::from(*x), f64::from(*y));
        ab += x * y;
        aa += x * x;
        bb += y * y;
    }
    if aa == 0.0 || bb == 0.0 {
        return 0.0;
    }
    (ab / (aa.sqrt() * bb.sqrt())).clamp(-1.0, 1.0)
}

/// Hashed character-trigram unit vector of a phrase ([`TRIGRAM_DIM`] dims; each word padded
/// with `#` on both sides; FNV-1a 64-bit hash modulo the dimension). All zeros for an empty phrase.
pub fn trigram_vector(phrase: &str) -> Vec<f32> {
    let mut v = vec![0.0f64; TRIGRAM_DIM];
    for w in phrase.split_whitespace() {
        let chars: Vec<char> = std::iter::once('#')
            .chain(w.chars())
            .chain(std::iter::once('#'))
            .collect();
        for t in chars.windows(3) {
            let mut h: u64 = 0xcbf2_9ce4_8422_2325;
            for c in t {
                for b in (*c as u32).to_le_bytes() {
                    h ^= u64::from(b);
                    h = h.wrapping_mul(0x0100_0000_01b3);
                }
            }
            v[(h % TRIGRAM_DIM as u64) as usize] += 1.0;
        }
    }
    unit_f32(&v)
}

fn unit_f32(v: &[f64]) -> Vec<f32> {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if n == 0.0 {
        return vec![0.0; v.len()];
    }
    v.iter().map(|x| (x / n) as f32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_table_is_minilm_sized_and_unit() {
        let t = TextEmbeddings::builtin();
        assert_eq!(t.dim(), 384);
        assert!(t.len() > 1000);
        for p in [
            "chair",
            "coffee table",
            "blue chair",
            "wooden",
            "television",
        ] {
            let v = t.get(p).unwrap_or_else(|| panic!("{p} missing"));
            let n: f64 = v.iter().map(|x| f64::from(*x).powi(2)).sum();
            assert!((n - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn sanity_similarities() {
        let t = TextEmbeddings::builtin();
        let s = |a, b| t.similarity(a, b);
        assert!(s("chair", "armchair") > s("chair", "bathtub") + 0.2);
        assert!(s("sofa", "couch") > 0.7);
        assert!(s("tv", "television") > 0.8);
        assert!(s("television", "fireplace") < s("television", "monitor"));
        assert!((s("chair", "chair") - 1.0).abs() < 1e-6);
        // attribute matters, but less than category
        assert!(s("blue chair", "blue chair") > s("blue chair", "red chair"));
        assert!(s("blue chair", "red chair") > s("blue chair", "blue bathtub"));
    }

    #[test]
    fn fallback_chain() {
        let t = TextEmbeddings::builtin();
        assert_eq!(t.embed("Blue  Chair").source, VectorSource::Exact);
        let c = t.embed("small blue chair");
        assert_eq!(c.source, VectorSource::Composed);
        let to_blue = cosine(&c.vector, t.get("blue chair").unwrap());
        let to_red = cosine(&c.vector, t.get("red chair").unwrap());
        assert!(to_blue > 0.7 && to_blue > to_red, "{to_blue} {to_red}");
        assert_eq!(t.embed("chairs").source, VectorSource::Exact);
        assert_eq!(t.embed("frobnicator").source, VectorSource::Trigram);
        // trigram space: lexical
        assert!(t.similarity("frobnicator", "frobnicators") > 0.7);
        assert!(t.similarity("frobnicator", "chair") < 0.3);
        assert_eq!(t.embed("").source, VectorSource::Trigram);
        assert_eq!(t.similarity("", "chair"), 0.0);
    }

    #[test]
    fn user_table_round_trip_and_errors() {
        let t = TextEmbeddings::from_vectors(&[("a", vec![1.0, 0.0]), ("b c", vec![3.0, 4.0])])
            .unwrap();
        assert!((t.similarity("a", "b c") - 0.6).abs() < 1e-6);
        let back = TextEmbeddings::from_bytes(&t.to_bytes(), "x").unwrap();
        assert_eq!(back.phrases(), t.phrases());
        let mut bad = t.to_bytes();
        bad.truncate(bad.len() - 1);
        assert!(
            TextEmbeddings::from_bytes(&bad, "u.bin")
                .unwrap_err()
                .to_string()
                .contains("u.bin: size")
        );
        assert!(TextEmbeddings::from_bytes(b"nonsense", "u.bin").is_err());
        let dup = TextEmbeddings::from_vectors(&[("a", vec![1.0]), ("a", vec![1.0])]);
        assert!(dup.unwrap_err().to_string().contains("duplicate"));
        let zero = TextEmbeddings::from_vectors(&[("a", vec![0.0])]);
        assert!(zero.unwrap_err().to_string().contains("vectors[0]"));
    }

    #[test]
    fn landmark_and_detection_vectors() {
        let t = TextEmbeddings::builtin();
        let l = LandmarkSpec {
            id: "l0".into(),
            phrase: "blue chair".into(),
            category: "chair".into(),
            attributes: vec!["blue".into()],
            ordinal: None,
        };
        let good = t.landmark_detection_similarity(&l, "chair", &["blue".into()]);
        let look_alike = t.landmark_detection_similarity(&l, "armchair", &["blue".into()]);
        let wrong = t.landmark_detection_similarity(&l, "bathtub", &[]);
        assert!((good - 1.0).abs() < 1e-6);
        assert!(good > look_alike && look_alike > wrong);
        assert_eq!(t.landmark_vector(&l).source, VectorSource::Exact);
        assert_eq!(t.detection_vector("chair", &[]).vector.len(), 384);
    }

    /// A deterministic stand-in encoder (the trigram vector), counting its calls.
    struct Trigrams(std::sync::atomic::AtomicUsize);

    impl PhraseEncoder for Trigrams {
        fn dim(&self) -> usize {
            TRIGRAM_DIM
        }
        fn info(&self) -> EncoderInfo {
            EncoderInfo {
                kind: "model".into(),
                name: "trigrams".into(),
                checksum: "sha256:00".into(),
            }
        }
        fn encode(&self, phrases: &[String]) -> Result<Vec<Vec<f32>>, String> {
            self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            if phrases.iter().any(|p| p == "fail") {
                return Err("refused".into());
            }
            Ok(phrases.iter().map(|p| trigram_vector(p)).collect())
        }
    }

    #[test]
    fn encoder_backed_table_encodes_each_phrase_once() {
        let t = TextEmbeddings::from_encoder(Box::new(Trigrams(Default::default())));
        assert!(t.has_encoder());
        assert_eq!(t.info().kind, "model");
        assert_eq!(
            t.precompute(["Blue Chair", "chair", "blue chair"], 1)
                .unwrap(),
            2
        );
        assert_eq!(t.precompute(["chair"], 8).unwrap(), 0);
        let v = t.embed("blue  chair");
        assert_eq!(v.source, VectorSource::Encoded);
        assert_eq!(v.vector, trigram_vector("blue chair"));
        // Not precomputed: encoded alone, then cached.
        assert_eq!(t.embed("sofa").source, VectorSource::Encoded);
        assert_eq!(t.embed("sofa").source, VectorSource::Encoded);
        let s = t.encoder_stats();
        assert_eq!((s.precomputed, s.lazily_encoded, s.cache_hits), (2, 1, 2));
        // A failure falls back (to trigrams: the table itself is empty) and is counted.
        assert_eq!(t.embed("fail").source, VectorSource::Trigram);
        assert_eq!(t.encoder_stats().errors, 1);
        assert!(t.precompute(["fail"], 4).is_err());
        // Clones share the cache.
        let c = t.clone();
        assert_eq!(c.embed("chair").source, VectorSource::Encoded);
        assert_eq!(t.encoder_stats().cache_hits, 3);
        assert!((t.similarity("chair", "chair") - 1.0).abs() < 1e-6);
    }

    #[test]
    fn tables_say_what_made_them() {
        let b = TextEmbeddings::builtin().info();
        assert_eq!(b.kind, "builtin-table");
        assert!(b.checksum.starts_with("fnv1a:"));
        assert!(b.summary().contains("all-MiniLM-L6-v2"));
        assert_eq!(
            TextEmbeddings::builtin().encoder_stats(),
            EncoderStats::default()
        );
    }
}
