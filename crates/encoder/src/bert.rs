//! A BERT-family sentence encoder in pure Rust: the WordPiece tokenizer of the model's
//! `tokenizer.json` (`tokenizers`, no C), the transformer of `model.safetensors`
//! ([`crate::transformer`] on candle, CPU, f32), mean pooling over the attention mask, L2 normalisation: what sentence-transformers
//! computes for all-MiniLM-L6-v2 (`1_Pooling/config.json`: `pooling_mode_mean_tokens`).
//!
//! # Batches and determinism
//! [`BertEncoder::encode`] tokenises each phrase alone (no padding from `tokenizer.json`: the
//! file pads to 128 tokens, which would make every forward 128 tokens long), sorts the phrases
//! by token count, and runs batches of at most `batch` phrases, each padded with `[PAD]` (id
//! `pad_token_id`, attention mask 0) to its longest member. Padded positions contribute exact
//! zeros to the attention softmax and to the pooled sum, and the matrix products accumulate
//! along the inner dimension in order, so a phrase's vector is bit-identical alone, in any
//! batch, and for any number of threads (`tests/determinism.rs` checks all three).

use crate::checksum::ModelFiles;
use crate::error::EncoderError;
use crate::transformer::{Bert, BertConfig};
use candle_core::{DType, Device, Tensor};
use candle_nn::VarBuilder;
use nlslam_language::{EncoderInfo, PhraseEncoder};
use std::path::Path;
use tokenizers::Tokenizer;

/// Phrases per forward pass by default (a padded batch of 64 short phrases takes about a
/// quarter of a second on two cores; see the bench).
pub const DEFAULT_BATCH: usize = 64;

/// `1_Pooling/config.json` as sentence-transformers writes it (only mean pooling is run).
#[derive(Debug, serde::Deserialize)]
struct PoolingConfig {
    word_embedding_dimension: usize,
    #[serde(default)]
    pooling_mode_mean_tokens: bool,
    #[serde(default)]
    pooling_mode_cls_token: bool,
    #[serde(default)]
    pooling_mode_max_tokens: bool,
    #[serde(default)]
    pooling_mode_mean_sqrt_len_tokens: bool,
}

/// A loaded BERT-family sentence encoder.
pub struct BertEncoder {
    model: Bert,
    tokenizer: Tokenizer,
    device: Device,
    pad_id: u32,
    dim: usize,
    batch: usize,
    info: EncoderInfo,
}

impl BertEncoder {
    /// Load the model folder `dir` (`model.safetensors`, `tokenizer.json`, `config.json`,
    /// `1_Pooling/config.json`), after checking its files' SHA-256 digests
    /// ([`ModelFiles::verify`]); `batch` phrases per forward pass (at least 1).
    pub fn load(dir: &Path, batch: usize) -> Result<Self, EncoderError> {
        let files = ModelFiles::read(dir)?;
        files.verify()?;
        Self::from_files(&files, dir, batch)
    }

    /// [`BertEncoder::load`] from files already read and checked (`dir` names them).
    pub fn from_files(files: &ModelFiles, dir: &Path, batch: usize) -> Result<Self, EncoderError> {
        let config: BertConfig = serde_json::from_slice(files.bytes("config.json"))
            .map_err(|e| EncoderError::format(dir.join("config.json"), e.to_string()))?;
        config
            .check()
            .map_err(|e| EncoderError::format(dir.join("config.json"), e))?;
        let pooling: PoolingConfig = serde_json::from_slice(files.bytes("1_Pooling/config.json"))
            .map_err(|e| {
            EncoderError::format(dir.join("1_Pooling/config.json"), e.to_string())
        })?;
        if !pooling.pooling_mode_mean_tokens
            || pooling.pooling_mode_cls_token
            || pooling.pooling_mode_max_tokens
            || pooling.pooling_mode_mean_sqrt_len_tokens
        {
            return Err(EncoderError::format(
                dir.join("1_Pooling/config.json"),
                "only mean pooling (pooling_mode_mean_tokens alone) is supported".into(),
            ));
        }
        if pooling.word_embedding_dimension != config.hidden_size {
            return Err(EncoderError::format(
                dir.join("1_Pooling/config.json"),
                format!(
                    "word_embedding_dimension {} differs from config.json hidden_size {}",
                    pooling.word_embedding_dimension, config.hidden_size
                ),
            ));
        }
        let mut tokenizer = Tokenizer::from_bytes(files.bytes("tokenizer.json"))
            .map_err(|e| EncoderError::format(dir.join("tokenizer.json"), e.to_string()))?;
        tokenizer.with_padding(None);
        let device = Device::Cpu;
        let vb = VarBuilder::from_slice_safetensors(
            files.bytes("model.safetensors"),
            DType::F32,
            &device,
        )
        .map_err(|e| EncoderError::format(dir.join("model.safetensors"), e.to_string()))?;
        let model = Bert::load(vb, &config)
            .map_err(|e| EncoderError::format(dir.join("model.safetensors"), e.to_string()))?;
        let name = dir
            .file_name()
            .map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into());
        Ok(BertEncoder {
            model,
            tokenizer,
            device,
            pad_id: config.pad_token_id as u32,
            dim: config.hidden_size,
            batch: batch.max(1),
            info: EncoderInfo {
                kind: "model".into(),
                name: format!(
                    "{name} (BERT, mean pooling, candle CPU f32) at {}",
                    dir.display()
                ),
                checksum: files.checksum(),
            },
        })
    }

    /// Token ids of one phrase (special tokens added, truncated as `tokenizer.json` says).
    fn tokens(&self, phrase: &str) -> Result<Vec<u32>, EncoderError> {
        let enc = self
            .tokenizer
            .encode(phrase, true)
            .map_err(|e| EncoderError::Encode(format!("tokenising \"{phrase}\": {e}")))?;
        Ok(enc.get_ids().to_vec())
    }

    /// Unit vectors of `phrases`, in order (see the module docs for the batching).
    pub fn encode(&self, phrases: &[String]) -> Result<Vec<Vec<f32>>, EncoderError> {
        let tokens: Vec<Vec<u32>> = phrases
            .iter()
            .map(|p| self.tokens(p))
            .collect::<Result<_, _>>()?;
        let mut order: Vec<usize> = (0..phrases.len()).collect();
        order.sort_by_key(|&i| (tokens[i].len(), i));
        let mut out: Vec<Vec<f32>> = vec![Vec::new(); phrases.len()];
        for chunk in order.chunks(self.batch) {
            let rows: Vec<&[u32]> = chunk.iter().map(|&i| tokens[i].as_slice()).collect();
            for (&i, v) in chunk.iter().zip(self.forward(&rows)?) {
                out[i] = v;
            }
        }
        Ok(out)
    }

    /// One padded batch through the model, mean-pooled and normalised.
    fn forward(&self, rows: &[&[u32]]) -> Result<Vec<Vec<f32>>, EncoderError> {
        let len = rows.iter().map(|r| r.len()).max().unwrap_or(0).max(1);
        let n = rows.len();
        let mut ids = Vec::with_capacity(n * len);
        let mut mask = Vec::with_capacity(n * len);
        for r in rows {
            ids.extend_from_slice(r);
            ids.extend(std::iter::repeat_n(self.pad_id, len - r.len()));
            mask.extend(std::iter::repeat_n(1u32, r.len()));
            mask.extend(std::iter::repeat_n(0u32, len - r.len()));
        }
        let c = |e: candle_core::Error| EncoderError::Encode(e.to_string());
        let ids = Tensor::from_vec(ids, (n, len), &self.device).map_err(c)?;
        let mask = Tensor::from_vec(mask, (n, len), &self.device).map_err(c)?;
        let types = ids.zeros_like().map_err(c)?;
        let hidden = self.model.forward(&ids, &types, &mask).map_err(c)?; // (n, len, dim)
        let hidden: Vec<Vec<Vec<f32>>> = hidden.to_vec3().map_err(c)?;
        let mask: Vec<Vec<u32>> = mask.to_vec2().map_err(c)?;
        // Mean pooling over the attention mask, summed in f32 in token order (as
        // sentence-transformers does), then L2 normalisation.
        let mut out = Vec::with_capacity(n);
        for (h, m) in hidden.iter().zip(&mask) {
            let mut sum = vec![0.0f32; self.dim];
            let mut count = 0.0f32;
            for (t, &keep) in h.iter().zip(m) {
                if keep == 1 {
                    sum.iter_mut().zip(t).for_each(|(s, x)| *s += x);
                    count += 1.0;
                }
            }
            let count = count.max(1e-9);
            sum.iter_mut().for_each(|s| *s /= count);
            let norm = sum.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
            sum.iter_mut().for_each(|s| *s /= norm);
            out.push(sum);
        }
        Ok(out)
    }

    /// What the vectors come from (kind `model`, the folder, the files' checksum).
    pub fn info(&self) -> &EncoderInfo {
        &self.info
    }

    /// Vector dimension (`hidden_size`).
    pub fn dim(&self) -> usize {
        self.dim
    }
}

impl PhraseEncoder for BertEncoder {
    fn dim(&self) -> usize {
        self.dim
    }
    fn info(&self) -> EncoderInfo {
        self.info.clone()
    }
    fn encode(&self, phrases: &[String]) -> Result<Vec<Vec<f32>>, String> {
        BertEncoder::encode(self, phrases).map_err(|e| e.to_string())
    }
}
