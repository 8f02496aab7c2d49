//! The BERT transformer encoder (Devlin et al. 2019) on candle-nn's layers: token, position
//! and segment embeddings, then `num_hidden_layers` blocks of multi-head self-attention and a
//! GELU feed-forward, each with a residual connection and a post-LayerNorm. Inference only (no
//! dropout), CPU, f32, absolute positions: the architecture of all-MiniLM-L6-v2 and of the
//! BERT-family sentence encoders a user may point `text.model` at.
//!
//! Written here rather than taken from `candle-transformers`: that crate compiles every model it
//! ships (about four minutes of a cold two-core build, on the critical path of the test suite)
//! for the one this crate runs. The operations and their order are those of the reference BERT
//! (Hugging Face `modeling_bert.py`, the model's own definition), and the vectors are
//! bit-identical to what `candle-transformers`' `BertModel` gave for the same weights (checked
//! when this module replaced it: every vector of `tests/reference.rs` and the committed runs'
//! results unchanged).
//!
//! Weight names follow the safetensors of a Hugging Face `BertModel` (`embeddings.*`,
//! `encoder.layer.{i}.*`), with or without a `bert.` prefix.

use candle_core::{D, DType, Result, Tensor};
use candle_nn::{Embedding, LayerNorm, Linear, Module, VarBuilder};

/// `config.json` of a BERT-family model: the fields the encoder reads (others are ignored).
#[derive(Debug, Clone, serde::Deserialize)]
pub struct BertConfig {
    /// Word-piece vocabulary size.
    pub vocab_size: usize,
    /// Width of the hidden states (the sentence vector's dimension).
    pub hidden_size: usize,
    /// Transformer blocks.
    pub num_hidden_layers: usize,
    /// Attention heads per block (`hidden_size` must be a multiple).
    pub num_attention_heads: usize,
    /// Width of the feed-forward layer.
    pub intermediate_size: usize,
    /// Feed-forward activation: `gelu` (exact, erf) or `gelu_new` / `gelu_pytorch_tanh`
    /// (tanh approximation) or `relu`.
    pub hidden_act: String,
    /// Longest input, in tokens (rows of the position embedding).
    pub max_position_embeddings: usize,
    /// Segment ids (rows of the token-type embedding).
    pub type_vocab_size: usize,
    /// LayerNorm's ε.
    pub layer_norm_eps: f64,
    /// Id of `[PAD]`.
    pub pad_token_id: usize,
    /// Only `absolute` is supported.
    #[serde(default = "absolute")]
    pub position_embedding_type: String,
}

fn absolute() -> String {
    "absolute".into()
}

/// The feed-forward activation.
#[derive(Debug, Clone, Copy)]
enum Activation {
    GeluErf,
    GeluTanh,
    Relu,
}

impl BertConfig {
    /// Why this configuration cannot be run, if it cannot (the message names the field).
    pub fn check(&self) -> std::result::Result<(), String> {
        if self.position_embedding_type != "absolute" {
            return Err(format!(
                "position_embedding_type \"{}\" is not supported (only \"absolute\")",
                self.position_embedding_type
            ));
        }
        if self.num_attention_heads == 0
            || !self.hidden_size.is_multiple_of(self.num_attention_heads)
        {
            return Err(format!(
                "hidden_size {} is not a multiple of num_attention_heads {}",
                self.hidden_size, self.num_attention_heads
            ));
        }
        self.activation().map(|_| ())
    }

    fn activation(&self) -> std::result::Result<Activation, String> {
        match self.hidden_act.as_str() {
            "gelu" => Ok(Activation::GeluErf),
            "gelu_new" | "gelu_pytorch_tanh" | "gelu_approximate" => Ok(Activation::GeluTanh),
            "relu" => Ok(Activation::Relu),
            other => Err(format!(
                "hidden_act \"{other}\" is not supported (gelu, gelu_new, gelu_pytorch_tanh, relu)"
            )),
        }
    }
}

/// Embeddings → LayerNorm.
struct Embeddings {
    word: Embedding,
    position: Embedding,
    token_type: Embedding,
    norm: LayerNorm,
}

impl Embeddings {
    fn load(vb: VarBuilder, c: &BertConfig) -> Result<Self> {
        Ok(Embeddings {
            word: candle_nn::embedding(c.vocab_size, c.hidden_size, vb.pp("word_embeddings"))?,
            position: candle_nn::embedding(
                c.max_position_embeddings,
                c.hidden_size,
                vb.pp("position_embeddings"),
            )?,
            token_type: candle_nn::embedding(
                c.type_vocab_size,
                c.hidden_size,
                vb.pp("token_type_embeddings"),
            )?,
            norm: candle_nn::layer_norm(c.hidden_size, c.layer_norm_eps, vb.pp("LayerNorm"))?,
        })
    }

    /// `(batch, len)` token ids and segment ids → `(batch, len, hidden)`.
    fn forward(&self, ids: &Tensor, types: &Tensor) -> Result<Tensor> {
        let (_, len) = ids.dims2()?;
        let sum = (self.word.forward(ids)? + self.token_type.forward(types)?)?;
        let positions = Tensor::arange(0u32, len as u32, ids.device())?;
        let sum = sum.broadcast_add(&self.position.forward(&positions)?)?;
        self.norm.forward(&sum)
    }
}

/// Multi-head self-attention, its output projection, residual and LayerNorm.
struct Attention {
    query: Linear,
    key: Linear,
    value: Linear,
    output: Linear,
    norm: LayerNorm,
    heads: usize,
    head_dim: usize,
}

impl Attention {
    fn load(vb: VarBuilder, c: &BertConfig) -> Result<Self> {
        let h = c.hidden_size;
        let own = vb.pp("self");
        let out = vb.pp("output");
        Ok(Attention {
            query: candle_nn::linear(h, h, own.pp("query"))?,
            key: candle_nn::linear(h, h, own.pp("key"))?,
            value: candle_nn::linear(h, h, own.pp("value"))?,
            output: candle_nn::linear(h, h, out.pp("dense"))?,
            norm: candle_nn::layer_norm(h, c.layer_norm_eps, out.pp("LayerNorm"))?,
            heads: c.num_attention_heads,
            head_dim: h / c.num_attention_heads,
        })
    }

    /// `(batch, len, hidden)` → `(batch, heads, len, head_dim)`, contiguous.
    fn split_heads(&self, x: &Tensor) -> Result<Tensor> {
        let (b, len, _) = x.dims3()?;
        x.reshape((b, len, self.heads, self.head_dim))?
            .transpose(1, 2)?
            .contiguous()
    }

    /// `x`: `(batch, len, hidden)`; `bias`: `(batch, 1, 1, len)`, 0 on tokens and the most
    /// negative f32 on padding, added to the attention scores before the softmax.
    fn forward(&self, x: &Tensor, bias: &Tensor) -> Result<Tensor> {
        let q = self.split_heads(&self.query.forward(x)?)?;
        let k = self.split_heads(&self.key.forward(x)?)?;
        let v = self.split_heads(&self.value.forward(x)?)?;
        let scores = (q.matmul(&k.t()?)? / (self.head_dim as f64).sqrt())?;
        let probs = candle_nn::ops::softmax(&scores.broadcast_add(bias)?, D::Minus1)?;
        let context = probs
            .matmul(&v)?
            .transpose(1, 2)?
            .contiguous()?
            .flatten_from(D::Minus2)?;
        self.norm.forward(&(self.output.forward(&context)? + x)?)
    }
}

/// One transformer block: attention, then the feed-forward with its residual and LayerNorm.
struct Block {
    attention: Attention,
    up: Linear,
    down: Linear,
    norm: LayerNorm,
    activation: Activation,
}

impl Block {
    fn load(vb: VarBuilder, c: &BertConfig, activation: Activation) -> Result<Self> {
        Ok(Block {
            attention: Attention::load(vb.pp("attention"), c)?,
            up: candle_nn::linear(
                c.hidden_size,
                c.intermediate_size,
                vb.pp("intermediate").pp("dense"),
            )?,
            down: candle_nn::linear(
                c.intermediate_size,
                c.hidden_size,
                vb.pp("output").pp("dense"),
            )?,
            norm: candle_nn::layer_norm(
                c.hidden_size,
                c.layer_norm_eps,
                vb.pp("output").pp("LayerNorm"),
            )?,
            activation,
        })
    }

    fn forward(&self, x: &Tensor, bias: &Tensor) -> Result<Tensor> {
        let a = self.attention.forward(x, bias)?;
        let up = self.up.forward(&a)?;
        let up = match self.activation {
            Activation::GeluErf => up.gelu_erf()?,
            Activation::GeluTanh => up.gelu()?,
            Activation::Relu => up.relu()?,
        };
        self.norm.forward(&(self.down.forward(&up)? + a)?)
    }
}

/// A loaded BERT encoder: token ids in, last hidden states out.
pub struct Bert {
    embeddings: Embeddings,
    blocks: Vec<Block>,
}

impl Bert {
    /// The weights under `vb` (optionally prefixed `bert.`) for configuration `c`
    /// (checked with [`BertConfig::check`]).
    pub fn load(vb: VarBuilder, c: &BertConfig) -> Result<Self> {
        let activation = c
            .check()
            .and_then(|()| c.activation())
            .map_err(candle_core::Error::msg)?;
        let vb = if vb.contains_tensor("bert.embeddings.word_embeddings.weight") {
            vb.pp("bert")
        } else {
            vb
        };
        let embeddings = Embeddings::load(vb.pp("embeddings"), c)?;
        let blocks = (0..c.num_hidden_layers)
            .map(|i| Block::load(vb.pp("encoder").pp("layer").pp(i), c, activation))
            .collect::<Result<_>>()?;
        Ok(Bert { embeddings, blocks })
    }

    /// `ids`, `types`: `(batch, len)` u32; `mask`: `(batch, len)` u32, 1 on tokens and 0 on
    /// padding. Returns the last hidden states, `(batch, len, hidden)` f32.
    pub fn forward(&self, ids: &Tensor, types: &Tensor, mask: &Tensor) -> Result<Tensor> {
        let mut x = self.embeddings.forward(ids, types)?;
        // (1 − mask)·f32::MIN: padding gets the most negative score (its softmax weight is an
        // exact 0), tokens get 0.
        let mask = mask.unsqueeze(1)?.unsqueeze(1)?.to_dtype(DType::F32)?;
        let bias =
            (mask.ones_like()? - &mask)?.broadcast_mul(&Tensor::new(f32::MIN, mask.device())?)?;
        for block in &self.blocks {
            x = block.forward(&x, &bias)?;
        }
        Ok(x)
    }
}
