//! The LLM path end to end (issue 14): `nlslam parse --llm` against a stub OpenAI-compatible
//! server started here on 127.0.0.1, then `nlslam eval --set parser=llm --llm-answers` with a
//! valid, an invalid and a missing answer (the last two fall back to the rule parser).

use crate::common::{bad_input, nlslam, ok};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::time::Duration;

/// Serve `replies.len()` chat-completions requests in order: `(status, assistant text)`.
/// Returns the base URL and the requests' bodies.
fn stub(replies: Vec<(u16, String)>) -> (String, std::thread::JoinHandle<Vec<String>>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}/v1", listener.local_addr().unwrap());
    let handle = std::thread::spawn(move || {
        let mut bodies = Vec::new();
        for (status, content) in replies {
            let (stream, _) = listener.accept().unwrap();
            stream
                .set_read_timeout(Some(Duration::from_secs(20)))
                .unwrap();
            let mut reader = BufReader::new(stream.try_clone().unwrap());
            let mut line = String::new();
            reader.read_line(&mut line).unwrap();
            assert!(line.starts_with("POST /v1/chat/completions "), "{line}");
            let mut len = 0usize;
            loop {
                let mut h = String::new();
                reader.read_line(&mut h).unwrap();
                let h = h.trim_end().to_ascii_lowercase();
                if h.is_empty() {
                    break;
                }
                if let Some(v) = h.strip_prefix("content-length:") {
                    len = v.trim().parse().unwrap();
                }
            }
            let mut body = vec![0u8; len];
            reader.read_exact(&mut body).unwrap();
            bodies.push(String::from_utf8(body).unwrap());
            let reply = if status == 200 {
                serde_json::json!({"choices": [{"message": {"role": "assistant", "content": content}}]})
                    .to_string()
            } else {
                content
            };
            let mut stream = stream;
            write!(
                stream,
                "HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{reply}",
                reply.len()
            )
            .unwrap();
            stream.flush().unwrap();
        }
        bodies
    });
    (url, handle)
}

#[test]
fn parse_llm_caches_answers_and_eval_falls_back_per_episode() {
    let t = tempfile::tempdir().unwrap();
    let eps = nlslam_eval::fixture::room_episodes(9.0, 7.0, 3, 11);
    nlslam_episodes::write_jsonl(t.path().join("eps.jsonl"), &eps).unwrap();
    let (_, valid) = nlslam_language::llm::prompt_examples()[0].clone();
    let (url, server) = stub(vec![
        (200, format!("Here you are:\n```json\n{valid}\n```")),
        (200, "Sorry, I cannot help with that.".into()),
        (500, "{\"error\": \"overloaded\"}".into()),
    ]);
    let out = ok(nlslam(
        t.path(),
        &[
            "parse",
            "--llm",
            "--episodes",
            "eps.jsonl",
            "--out",
            "answers.jsonl",
            "--base-url",
            &url,
            "--model",
            "stub",
        ],
    ));
    let bodies = server.join().unwrap();
    assert_eq!(bodies.len(), 3);
    let first: serde_json::Value = serde_json::from_str(&bodies[0]).unwrap();
    assert_eq!(first["model"], "stub");
    assert_eq!(
        first["messages"][1]["content"],
        format!("Instruction: {}\nAnswer:", eps[0].instruction.trim())
    );
    assert!(out.contains("2 answers cached"), "{out}");
    let answers = std::fs::read_to_string(t.path().join("answers.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = answers
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[0]["id"], eps[0].id.as_str());
    assert_eq!(lines[1]["answer"], "Sorry, I cannot help with that.");
    let prompt = std::fs::read_to_string(t.path().join("answers.jsonl.prompt.txt")).unwrap();
    assert!(
        prompt.contains("### SYSTEM") && prompt.contains("model stub"),
        "{prompt}"
    );

    let run = |extra: &[&str]| {
        nlslam(
            t.path(),
            &[
                &[
                    "eval",
                    "--episodes",
                    "eps.jsonl",
                    "--method",
                    "nlslam",
                    "--threads",
                    "1",
                ][..],
                extra,
            ]
            .concat(),
        )
    };
    let o = run(&[
        "--set",
        "parser=llm",
        "--llm-answers",
        "answers.jsonl",
        "--out",
        "r",
    ]);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let stdout = ok(o);
    assert!(
        stdout.contains("graphs: 1 episodes from the cached LLM answers, 2 from the rule parser (1 without an answer, 1 with an invalid one)"),
        "{stdout}"
    );
    assert!(
        err.contains(&format!("episode {}: no LLM answer", eps[2].id)),
        "{err}"
    );
    assert!(
        err.contains(&format!("episode {}: invalid LLM answer", eps[1].id)),
        "{err}"
    );
    let sources: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(t.path().join("r/graph_sources.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(sources["llm"], 1);
    assert_eq!(sources["rules"], 2);
    assert_eq!(sources["missing"][0], eps[2].id.as_str());

    // parser=llm without answers, and answers without parser=llm: refused, one line, exit 2
    bad_input(run(&["--set", "parser=llm", "--out", "r2"]));
    bad_input(run(&["--llm-answers", "answers.jsonl", "--out", "r3"]));
    // a malformed answers file names its line
    std::fs::write(t.path().join("bad.jsonl"), "{\"id\": 1}\n").unwrap();
    let e = bad_input(run(&[
        "--set",
        "parser=llm",
        "--llm-answers",
        "bad.jsonl",
        "--out",
        "r4",
    ]));
    assert!(e.contains("bad.jsonl: line 1"), "{e}");
}

#[test]
fn parse_llm_fails_when_no_episode_gets_an_answer() {
    let t = tempfile::tempdir().unwrap();
    let eps = nlslam_eval::fixture::room_episodes(9.0, 7.0, 1, 11);
    nlslam_episodes::write_jsonl(t.path().join("eps.jsonl"), &eps).unwrap();
    let (url, server) = stub(vec![(503, "{}".into())]);
    let o = nlslam(
        t.path(),
        &[
            "parse",
            "--llm",
            "--episodes",
            "eps.jsonl",
            "--out",
            "a.jsonl",
            "--base-url",
            &url,
        ],
    );
    server.join().unwrap();
    assert!(!o.status.success());
    assert!(!t.path().join("a.jsonl").exists());
}
