//! The OpenAI-compatible client against a stub chat-completions server on 127.0.0.1
//! (feature `llm-http`; run with `cargo test -p nlslam-language --features llm-http`).
#![cfg(feature = "llm-http")]

use nlslam_language::llm::{LlmClientConfig, LlmError, ask_llm, prompt_examples};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::time::Duration;

/// Serve exactly one request with `status` and `body`; return what the client sent
/// (request line, headers, body).
fn stub_once(
    status: u16,
    body: String,
) -> (
    String,
    std::thread::JoinHandle<(String, Vec<String>, String)>,
) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}/v1", listener.local_addr().unwrap());
    let handle = std::thread::spawn(move || {
        let (stream, _) = listener.accept().unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(10)))
            .unwrap();
        let mut reader = BufReader::new(stream.try_clone().unwrap());
        let mut request_line = String::new();
        reader.read_line(&mut request_line).unwrap();
        let mut headers = Vec::new();
        let mut len = 0usize;
        loop {
            let mut h = String::new();
            reader.read_line(&mut h).unwrap();
            let h = h.trim_end().to_string();
            if h.is_empty() {
                break;
            }
            if let Some(v) = h.to_ascii_lowercase().strip_prefix("content-length:") {
                len = v.trim().parse().unwrap();
            }
            headers.push(h);
        }
        let mut req_body = vec![0u8; len];
        reader.read_exact(&mut req_body).unwrap();
        let mut stream = stream;
        write!(
            stream,
            "HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
            body.len()
        )
        .unwrap();
        stream.flush().unwrap();
        (request_line, headers, String::from_utf8(req_body).unwrap())
    });
    (url, handle)
}

fn config(url: String) -> LlmClientConfig {
    LlmClientConfig {
        base_url: url,
        model: "stub-model".into(),
        timeout_s: 10.0,
        ..Default::default()
    }
}

#[test]
fn client_posts_the_prompt_and_imports_the_fenced_answer() {
    let (_, answer) = prompt_examples()[0].clone();
    let content = format!("```json\n{answer}\n```");
    let reply =
        serde_json::json!({"choices": [{"message": {"role": "assistant", "content": content}}]})
            .to_string();
    let (url, server) = stub_once(200, reply);
    let g = ask_llm(
        &config(url),
        Some("sk-test"),
        "Go forward to the piano. Turn right. Stop at the table.",
    )
    .unwrap();
    assert_eq!(g.waypoints.len(), 4);
    assert_eq!(g.landmarks[0].category, "piano");
    let (line, headers, body) = server.join().unwrap();
    assert!(line.starts_with("POST /v1/chat/completions "), "{line}");
    assert!(
        headers
            .iter()
            .any(|h| h == "authorization: Bearer sk-test" || h == "Authorization: Bearer sk-test"),
        "{headers:?}"
    );
    let body: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_eq!(body["model"], "stub-model");
    assert!(
        body["messages"][0]["content"]
            .as_str()
            .unwrap()
            .starts_with("You are an expert in guiding a home navigation robot.")
    );
    assert!(
        body["messages"][1]["content"]
            .as_str()
            .unwrap()
            .contains("Go forward to the piano.")
    );
}

#[test]
fn server_errors_and_bad_answers_are_typed_errors() {
    let (url, server) = stub_once(500, "{\"error\":\"overloaded\"}".into());
    let e = ask_llm(&config(url), None, "go").unwrap_err();
    assert!(
        matches!(e, LlmError::Http { .. }) && e.to_string().contains("HTTP 500"),
        "{e}"
    );
    server.join().unwrap();

    let reply = serde_json::json!({"choices": [{"message": {"content": "{\"waypoints\": [\"w0\"], \"landmarks\": [], \"transitions\": [{\"from\": \"w0\", \"to\": \"w1\", \"action\": \"forward\"}], \"relations\": []}"}}]}).to_string();
    let (url, server) = stub_once(200, reply);
    let e = ask_llm(&config(url), None, "go").unwrap_err();
    assert_eq!(
        e.to_string(),
        "LLM answer: transitions[0].to: unknown waypoint \"w1\""
    );
    server.join().unwrap();

    let (url, server) = stub_once(200, "not json".into());
    let e = ask_llm(&config(url), None, "go").unwrap_err();
    assert!(e.to_string().contains("reply is not JSON"), "{e}");
    server.join().unwrap();
}

#[test]
fn unreachable_server_is_an_error() {
    // bind then drop: nothing listens on this port any more
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let e = ask_llm(&config(format!("http://127.0.0.1:{port}/v1")), None, "go").unwrap_err();
    assert!(matches!(e, LlmError::Http { .. }), "{e}");
}
