//! The LLM route of the paper: the prompt template and the import of an LLM's answer.

use crate::spec::{InferredGraph, SpecError};

/// Errors importing an LLM answer.
#[derive(Debug, thiserror::Error)]
pub enum LlmError {
    /// The answer holds no JSON object.
    #[error("LLM answer: no JSON object found")]
    NoJson,
    /// The JSON is not a valid inferred graph.
    #[error("LLM answer: {0}")]
    Spec(#[from] SpecError),
}

/// Import an LLM's answer: the first JSON object in the text (inside a ```json fence if any).
pub fn import_llm_answer(text: &str) -> Result<InferredGraph, LlmError> {
    let body = text.trim();
    let start = body.find('{').ok_or(LlmError::NoJson)?;
    let end = body.rfind('}').ok_or(LlmError::NoJson)?;
    if end < start {
        return Err(LlmError::NoJson);
    }
    Ok(InferredGraph::from_json_str(&body[start..=end])?)
}
