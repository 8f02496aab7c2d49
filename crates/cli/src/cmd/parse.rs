//! `nlslam parse`: instructions → language-inferred graphs (JSON), with the offline parser or
//! from an LLM's answer.
//!
//! * `nlslam parse "TEXT"`: one graph, pretty JSON (keys waypoints, landmarks, transitions,
//!   relations) on stdout; warnings on stderr.
//! * `nlslam parse --file F [--out O]`: one instruction per line → JSON Lines in the same order
//!   (a blank line gives an empty graph and a warning naming the line).
//! * `nlslam parse --llm-answer FILE`: validate and import an LLM's JSON answer (a ```json fence
//!   and prose around it are tolerated).
//! * `nlslam parse --llm --episodes F --out ANSWERS.jsonl [--base-url URL --model M]`: ask an
//!   OpenAI-compatible chat-completions endpoint for every episode's graph and cache the
//!   answers as JSON Lines `{id, answer}` (the assistant's text as it came), with the prompt and
//!   client settings beside them in `ANSWERS.jsonl.prompt.txt`; `nlslam eval --set parser=llm
//!   --llm-answers ANSWERS.jsonl` reads them. The API key, if any, comes from the environment
//!   variable `--api-key-env` names (default `OPENAI_API_KEY`), never from the command line.
//! * `--set KEY=VALUE` overrides a [`ParserConfig`] field (`--set max_input_bytes=10000`).

use anyhow::{Context, bail};
use nlslam_language::{InferredGraph, ParseError, ParserConfig, import_llm_answer, parse_with};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `nlslam parse`.
#[derive(clap::Args)]
pub struct Args {
    /// The instruction text (quote it).
    #[arg(conflicts_with_all = ["file", "llm_answer", "llm"])]
    pub text: Option<String>,
    /// A file with one instruction per line (UTF-8); writes JSON Lines.
    #[arg(long, conflicts_with = "llm_answer")]
    pub file: Option<PathBuf>,
    /// An LLM's answer to import and validate instead of parsing.
    #[arg(long, value_name = "FILE", conflicts_with = "llm")]
    pub llm_answer: Option<PathBuf>,
    /// Ask an LLM (OpenAI-compatible `/chat/completions`) for every episode of `--episodes`
    /// and cache its answers in `--out` (JSON Lines `{id, answer}`).
    #[arg(long, requires_all = ["episodes", "out"], conflicts_with = "file")]
    pub llm: bool,
    /// Episode file whose instructions `--llm` sends.
    #[arg(long, requires = "llm")]
    pub episodes: Option<PathBuf>,
    /// Base URL of the endpoint, up to `/v1` (plain http).
    #[arg(long, default_value = "http://127.0.0.1:8000/v1", requires = "llm")]
    pub base_url: String,
    /// Model name sent with each request.
    #[arg(long, default_value = "gpt-4", requires = "llm")]
    pub model: String,
    /// Sampling temperature.
    #[arg(long, default_value_t = 0.0, requires = "llm")]
    pub temperature: f64,
    /// Per-request timeout, seconds.
    #[arg(long, default_value_t = 60.0, requires = "llm")]
    pub timeout_s: f64,
    /// Environment variable holding the API key (sent as a bearer token when set).
    #[arg(long, default_value = "OPENAI_API_KEY", requires = "llm")]
    pub api_key_env: String,
    /// Write the output to this file (atomically: temp file + rename) instead of stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the parser's warnings as a `warnings` list in the JSON too (not only on stderr).
    #[arg(long)]
    pub with_warnings: bool,
    /// Override a parser setting: max_input_bytes, regions_as_landmarks, guess_unknown_nouns,
    /// correct_typos.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let overrides = args
        .set
        .iter()
        .map(|s| nlslam_config::Override::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    let config: ParserConfig = nlslam_config::apply(&ParserConfig::default(), &overrides, &[])?;
    if args.llm {
        return ask_llm_for_episodes(&args);
    }
    let output = if let Some(path) = &args.llm_answer {
        let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
        let graph = import_llm_answer(&text).with_context(|| format!("{}", path.display()))?;
        graph_json(&graph, None, true)?
    } else if let Some(path) = &args.file {
        parse_file(path, &config, args.with_warnings)?
    } else if let Some(text) = &args.text {
        let out = parse_with(text, &config).map_err(describe)?;
        warn_all("", &out.warnings);
        graph_json(
            &out.graph,
            args.with_warnings.then_some(&out.warnings),
            true,
        )?
    } else {
        bail!("give an instruction TEXT, --file FILE or --llm-answer FILE");
    };
    match &args.out {
        Some(out) => write_atomically(out, &output),
        None => {
            let mut stdout = std::io::stdout().lock();
            stdout.write_all(output.as_bytes())?;
            stdout.flush()?;
            Ok(())
        }
    }
}

fn describe(e: ParseError) -> anyhow::Error {
    anyhow::anyhow!(e)
}

fn warn_all(prefix: &str, warnings: &[String]) {
    for w in warnings {
        eprintln!("nlslam: warning: {prefix}{w}");
    }
}

fn graph_json(
    graph: &InferredGraph,
    warnings: Option<&Vec<String>>,
    pretty: bool,
) -> anyhow::Result<String> {
    /// The graph's keys in spec order, then `warnings`.
    #[derive(serde::Serialize)]
    struct WithWarnings<'a> {
        #[serde(flatten)]
        graph: &'a InferredGraph,
        warnings: &'a [String],
    }
    let mut s = match (warnings, pretty) {
        (Some(w), true) => serde_json::to_string_pretty(&WithWarnings { graph, warnings: w })?,
        (Some(w), false) => serde_json::to_string(&WithWarnings { graph, warnings: w })?,
        (None, true) => serde_json::to_string_pretty(graph)?,
        (None, false) => serde_json::to_string(graph)?,
    };
    s.push('\n');
    Ok(s)
}

fn parse_file(path: &Path, config: &ParserConfig, with_warnings: bool) -> anyhow::Result<String> {
    let bytes = std::fs::read(path).with_context(|| format!("{}", path.display()))?;
    let mut out = String::new();
    let mut all_warnings = Vec::new();
    for (i, line) in bytes.split(|b| *b == b'\n').enumerate() {
        let n = i + 1;
        if i > 0 && line.is_empty() && n == bytes.split(|b| *b == b'\n').count() {
            break; // the final newline
        }
        let line = std::str::from_utf8(line).map_err(|e| {
            anyhow::anyhow!(
                "{}: line {n}: invalid UTF-8 at byte {}",
                path.display(),
                e.valid_up_to()
            )
        })?;
        let line = line.strip_suffix('\r').unwrap_or(line);
        let prefix = format!("{}: line {n}: ", path.display());
        let (graph, warnings) = match parse_with(line, config) {
            Ok(o) => (o.graph, o.warnings),
            Err(ParseError::Empty) => (
                InferredGraph::default(),
                vec!["empty instruction, empty graph written".to_string()],
            ),
            Err(e) => bail!("{prefix}{e}"),
        };
        all_warnings.extend(warnings.iter().map(|w| format!("{prefix}{w}")));
        out.push_str(&graph_json(
            &graph,
            with_warnings.then_some(&warnings),
            false,
        )?);
    }
    // only once every line parsed, so that an error stays the one line on stderr
    warn_all("", &all_warnings);
    Ok(out)
}

fn write_atomically(path: &Path, text: &str) -> anyhow::Result<()> {
    Ok(nlslam_world::model::write_atomic(path, text.as_bytes())?)
}

/// `nlslam parse --llm`: one request per episode, answers cached as `{id, answer}` lines; an
/// episode whose request fails is left out (the evaluation then falls back to the rule parser
/// for it) with a warning. Fails when no request succeeded.
fn ask_llm_for_episodes(args: &Args) -> anyhow::Result<()> {
    let (Some(episodes), Some(out)) = (&args.episodes, &args.out) else {
        bail!("--llm needs --episodes FILE and --out FILE");
    };
    let config = nlslam_language::LlmClientConfig {
        base_url: args.base_url.clone(),
        model: args.model.clone(),
        temperature: args.temperature,
        timeout_s: args.timeout_s,
    };
    let key = std::env::var(&args.api_key_env)
        .ok()
        .filter(|k| !k.is_empty());
    let eps = nlslam_episodes::read_jsonl(episodes)?;
    let mut lines = String::new();
    let (mut ok, mut failed) = (0usize, 0usize);
    for e in &eps {
        match nlslam_language::llm::ask_llm_content(&config, key.as_deref(), &e.instruction) {
            Ok(answer) => {
                ok += 1;
                lines.push_str(&serde_json::json!({"id": e.id, "answer": answer}).to_string());
                lines.push('\n');
            }
            Err(err) => {
                failed += 1;
                if failed <= 10 {
                    eprintln!("nlslam: warning: episode {}: {err}; no answer cached", e.id);
                }
            }
        }
    }
    if ok == 0 && !eps.is_empty() {
        bail!(
            "{}: no episode got an answer from {}",
            episodes.display(),
            config.base_url
        );
    }
    write_atomically(out, &lines)?;
    let (system, user) = nlslam_language::render_prompt("{{instruction}}");
    let prompt = format!(
        "# Prompt of `nlslam parse --llm` for {answers}\n# endpoint {url}/chat/completions, model {model}, temperature {t}\n# episodes {eps}\n\n### SYSTEM\n{system}\n\n### USER\n{user}\n",
        answers = out.display(),
        url = config.base_url.trim_end_matches('/'),
        model = config.model,
        t = config.temperature,
        eps = episodes.display(),
    );
    let mut prompt_path = out.clone().into_os_string();
    prompt_path.push(".prompt.txt");
    write_atomically(Path::new(&prompt_path), &prompt)?;
    println!(
        "{ok} answers cached in {} ({failed} episodes without one); prompt in {}",
        out.display(),
        Path::new(&prompt_path).display()
    );
    Ok(())
}
