//! The LLM route of the paper: the prompt (`data/llm_prompt.txt`: the paper's prompt and our
//! in-context examples), the import of an LLM's JSON answer, and, behind the cargo feature
//! `llm-http` (off by default), a client for an OpenAI-compatible `/chat/completions` endpoint
//! (plain HTTP only: the workspace builds `ureq` without TLS).

use crate::spec::{InferredGraph, SpecError};

/// The prompt template: a `### SYSTEM` part and a `### USER` part with `{{instruction}}`.
pub const PROMPT_TEMPLATE: &str = include_str!("../data/llm_prompt.txt");

/// Errors of the LLM route.
#[derive(Debug, thiserror::Error)]
pub enum LlmError {
    /// The answer holds no JSON object.
    #[error("LLM answer: no JSON object found")]
    NoJson,
    /// The JSON is not a valid inferred graph (names the first offending field).
    #[error("LLM answer: {0}")]
    Spec(#[from] SpecError),
    /// The HTTP exchange failed (connection, status, or a reply that is not a chat completion).
    #[error("LLM server {url}: {reason}")]
    Http {
        /// Endpoint.
        url: String,
        /// What went wrong.
        reason: String,
    },
}

/// The prompt for one instruction: `(system message, user message)`.
pub fn render_prompt(instruction: &str) -> (String, String) {
    let body = PROMPT_TEMPLATE
        .strip_prefix("### SYSTEM\n")
        .unwrap_or(PROMPT_TEMPLATE);
    let (system, user) = body
        .split_once("### USER\n")
        .unwrap_or((body, "Instruction: {{instruction}}\nAnswer:\n"));
    (
        system.trim_end().to_string(),
        user.replace("{{instruction}}", instruction.trim())
            .trim_end()
            .to_string(),
    )
}

/// The in-context examples of the prompt: `(instruction, answer JSON)` pairs.
pub fn prompt_examples() -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut instruction: Option<&str> = None;
    for line in PROMPT_TEMPLATE.lines() {
        if let Some(i) = line.strip_prefix("Instruction: ") {
            instruction = Some(i);
        } else if let (Some(a), Some(i)) = (line.strip_prefix("Answer: "), instruction.take()) {
            out.push((i.to_string(), a.to_string()));
        }
    }
    out
}

/// Import an LLM's answer: the content of the first ```` ```json ```` (or ```` ``` ````) fenced
/// block if there is one, else the text from its first `{` to its last `}`; then validated.
pub fn import_llm_answer(text: &str) -> Result<InferredGraph, LlmError> {
    let mut body = text;
    if let Some(start) = text.find("```") {
        let after = &text[start + 3..];
        let after = after
            .strip_prefix("json")
            .or_else(|| after.strip_prefix("JSON"))
            .unwrap_or(after);
        body = after.split_once("```").map_or(after, |(inside, _)| inside);
    }
    let start = body.find('{').ok_or(LlmError::NoJson)?;
    let end = body.rfind('}').ok_or(LlmError::NoJson)?;
    if end < start {
        return Err(LlmError::NoJson);
    }
    Ok(InferredGraph::from_json_str(&body[start..=end])?)
}

/// Settings of the OpenAI-compatible client.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LlmClientConfig {
    /// Base URL up to `/v1` (the client posts to `{base_url}/chat/completions`); plain `http://`.
    pub base_url: String,
    /// Model name sent in the request.
    pub model: String,
    /// Sampling temperature (0 = as deterministic as the server allows).
    pub temperature: f64,
    /// Whole-request timeout, seconds.
    pub timeout_s: f64,
}

impl Default for LlmClientConfig {
    fn default() -> Self {
        Self {
            base_url: "http://127.0.0.1:8000/v1".into(),
            model: "gpt-4".into(),
            temperature: 0.0,
            timeout_s: 60.0,
        }
    }
}

/// The JSON body of a chat-completions request for one instruction.
pub fn chat_request_body(config: &LlmClientConfig, instruction: &str) -> String {
    let (system, user) = render_prompt(instruction);
    serde_json::json!({
        "model": config.model,
        "temperature": config.temperature,
        "messages": [
            {"role": "system", "content": system},
            {"role": "user", "content": user},
        ],
    })
    .to_string()
}

/// The assistant's text from a chat-completions reply (`choices[0].message.content`).
pub fn chat_reply_content(reply: &str) -> Result<String, String> {
    let v: serde_json::Value =
        serde_json::from_str(reply).map_err(|e| format!("reply is not JSON: {e}"))?;
    v.pointer("/choices/0/message/content")
        .and_then(|c| c.as_str())
        .map(str::to_string)
        .ok_or_else(|| "reply has no choices[0].message.content".to_string())
}

/// Ask an OpenAI-compatible server for the graph of an instruction (feature `llm-http`).
/// `api_key`, if given, is sent as a bearer token.
#[cfg(feature = "llm-http")]
pub fn ask_llm(
    config: &LlmClientConfig,
    api_key: Option<&str>,
    instruction: &str,
) -> Result<InferredGraph, LlmError> {
    import_llm_answer(&ask_llm_content(config, api_key, instruction)?)
}

/// The assistant's raw answer text for an instruction (feature `llm-http`): what
/// `nlslam parse --llm` caches, valid or not, for [`LlmAnswers`].
#[cfg(feature = "llm-http")]
pub fn ask_llm_content(
    config: &LlmClientConfig,
    api_key: Option<&str>,
    instruction: &str,
) -> Result<String, LlmError> {
    let url = format!("{}/chat/completions", config.base_url.trim_end_matches('/'));
    let http = |reason: String| LlmError::Http {
        url: url.clone(),
        reason,
    };
    if !(config.timeout_s.is_finite() && config.timeout_s > 0.0) {
        return Err(http(format!(
            "timeout_s must be > 0, got {}",
            config.timeout_s
        )));
    }
    let agent: ureq::Agent = ureq::Agent::config_builder()
        .timeout_global(Some(std::time::Duration::from_secs_f64(config.timeout_s)))
        .http_status_as_error(false)
        .build()
        .into();
    let mut req = agent.post(&url).header("Content-Type", "application/json");
    if let Some(k) = api_key {
        req = req.header("Authorization", &format!("Bearer {k}"));
    }
    let mut resp = req
        .send(chat_request_body(config, instruction))
        .map_err(|e| http(e.to_string()))?;
    let status = resp.status().as_u16();
    let text = resp
        .body_mut()
        .read_to_string()
        .map_err(|e| http(e.to_string()))?;
    if status != 200 {
        let first: String = text.chars().take(200).collect();
        return Err(http(format!("HTTP {status}: {first}")));
    }
    chat_reply_content(&text).map_err(http)
}

/// Cached LLM answers, one per episode: a JSON Lines file of `{"id": EPISODE, "answer": TEXT}`
/// (the assistant's text as it came, written by `nlslam parse --llm`). Each answer is imported
/// once ([`import_llm_answer`]); an answer that is not a valid graph is kept as invalid, so the
/// run falls back to the rule parser for that episode only.
#[derive(Debug, Clone, Default)]
pub struct LlmAnswers {
    answers: std::collections::BTreeMap<String, Result<InferredGraph, String>>,
}

/// What the cache holds for an episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LlmLookup<'a> {
    /// A valid graph.
    Answer(&'a InferredGraph),
    /// An answer that does not import (why).
    Invalid(&'a str),
    /// No answer for the episode.
    Missing,
}

/// A malformed answers file (not a bad answer: those are [`LlmLookup::Invalid`]).
#[derive(Debug, thiserror::Error)]
pub enum LlmAnswersError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// A line that is not an `{id, answer}` record, or a repeated id.
    #[error("{origin}: line {line}: {reason}")]
    Line {
        /// File.
        origin: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

impl LlmAnswers {
    /// Read a JSON Lines file of `{id, answer}` records (blank lines skipped).
    pub fn from_file(path: &std::path::Path) -> Result<Self, LlmAnswersError> {
        let text = std::fs::read_to_string(path).map_err(|source| LlmAnswersError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_jsonl_str(&text, &path.display().to_string())
    }

    /// Parse JSON Lines text; `origin` names it in errors.
    pub fn from_jsonl_str(text: &str, origin: &str) -> Result<Self, LlmAnswersError> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Record {
            id: String,
            answer: String,
        }
        let mut answers = std::collections::BTreeMap::new();
        for (i, line) in text.lines().enumerate() {
            let err = |reason: String| LlmAnswersError::Line {
                origin: origin.to_string(),
                line: i + 1,
                reason,
            };
            if line.trim().is_empty() {
                continue;
            }
            let r: Record = serde_json::from_str(line)
                .map_err(|e| err(format!("not an {{\"id\", \"answer\"}} record: {e}")))?;
            if answers.contains_key(&r.id) {
                return Err(err(format!("duplicate id \"{}\"", r.id)));
            }
            let graph = import_llm_answer(&r.answer).map_err(|e| e.to_string());
            answers.insert(r.id, graph);
        }
        Ok(LlmAnswers { answers })
    }

    /// The cached answer of episode `id`.
    pub fn lookup(&self, id: &str) -> LlmLookup<'_> {
        match self.answers.get(id) {
            Some(Ok(g)) => LlmLookup::Answer(g),
            Some(Err(e)) => LlmLookup::Invalid(e),
            None => LlmLookup::Missing,
        }
    }

    /// Number of records (valid or not).
    pub fn len(&self) -> usize {
        self.answers.len()
    }

    /// Whether there is no record.
    pub fn is_empty(&self) -> bool {
        self.answers.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prompt_has_the_papers_text_and_the_instruction() {
        let (system, user) = render_prompt("  Go to the sofa. ");
        assert!(system.starts_with("You are an expert in guiding a home navigation robot."));
        assert!(system.contains("'waypoint-to-landmark spatial relationship'"));
        assert_eq!(user, "Instruction: Go to the sofa.\nAnswer:");
    }

    #[test]
    fn in_context_examples_are_valid_and_match_the_parser_on_structure() {
        let ex = prompt_examples();
        assert_eq!(ex.len(), 4);
        for (instruction, answer) in ex {
            let g = InferredGraph::from_json_str(&answer)
                .unwrap_or_else(|e| panic!("{instruction}: {e}"));
            let p = crate::parse(&instruction).unwrap().graph;
            let cats = |g: &InferredGraph| {
                g.landmarks
                    .iter()
                    .map(|l| l.category.clone())
                    .collect::<Vec<_>>()
            };
            let acts =
                |g: &InferredGraph| g.transitions.iter().map(|t| t.action).collect::<Vec<_>>();
            assert_eq!(cats(&p), cats(&g), "{instruction}");
            assert_eq!(acts(&p), acts(&g), "{instruction}");
            assert_eq!(p.relations, g.relations, "{instruction}");
        }
    }

    #[test]
    fn answers_in_fences_or_prose_import() {
        let (_, json) = &prompt_examples()[0];
        let fenced = format!("Sure! Here it is:\n```json\n{json}\n```\nHope this helps {{:)}}");
        assert_eq!(import_llm_answer(&fenced).unwrap().waypoints.len(), 4);
        let bare = format!("The graph is {json}.");
        assert_eq!(import_llm_answer(&bare).unwrap().landmarks.len(), 2);
        assert!(matches!(
            import_llm_answer("I cannot do that."),
            Err(LlmError::NoJson)
        ));
        let bad = json.replace("\"to\":\"w3\"", "\"to\":\"w9\"");
        let e = import_llm_answer(&bad).unwrap_err().to_string();
        assert_eq!(e, "LLM answer: transitions[2].to: unknown waypoint \"w9\"");
        let e = import_llm_answer("```json\n{\"waypoints\": [\"w0\"], \"landmarks\": 3}\n```")
            .unwrap_err();
        assert!(e.to_string().contains("landmarks"), "{e}");
    }

    #[test]
    fn cached_answers_valid_invalid_missing_and_bad_files() {
        let (_, json) = &prompt_examples()[0];
        let text = format!(
            "{}\n\n{}\n",
            serde_json::json!({"id": "a", "answer": format!("```json\n{json}\n```")}),
            serde_json::json!({"id": "b", "answer": "I cannot."})
        );
        let a = LlmAnswers::from_jsonl_str(&text, "answers.jsonl").unwrap();
        assert_eq!(a.len(), 2);
        assert!(matches!(a.lookup("a"), LlmLookup::Answer(g) if g.waypoints.len() == 4));
        assert_eq!(
            a.lookup("b"),
            LlmLookup::Invalid("LLM answer: no JSON object found")
        );
        assert_eq!(a.lookup("c"), LlmLookup::Missing);
        let e = LlmAnswers::from_jsonl_str("{\"id\": \"a\"}\n", "f.jsonl").unwrap_err();
        assert!(e.to_string().starts_with("f.jsonl: line 1: not an"), "{e}");
        let dup = format!("{0}\n{0}\n", serde_json::json!({"id": "a", "answer": "x"}));
        let e = LlmAnswers::from_jsonl_str(&dup, "f.jsonl").unwrap_err();
        assert_eq!(e.to_string(), "f.jsonl: line 2: duplicate id \"a\"");
    }

    #[test]
    fn chat_body_and_reply() {
        let body: serde_json::Value =
            serde_json::from_str(&chat_request_body(&LlmClientConfig::default(), "go")).unwrap();
        assert_eq!(body["messages"][0]["role"], "system");
        assert_eq!(body["messages"][1]["content"], "Instruction: go\nAnswer:");
        assert_eq!(
            chat_reply_content(r#"{"choices":[{"message":{"content":"hi"}}]}"#).unwrap(),
            "hi"
        );
        assert!(chat_reply_content("{}").is_err());
    }
}
