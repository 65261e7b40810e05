//! The VLM role client against a local server that answers the way the OpenAI-compatible
//! chat-completions API does (no network): a good answer becomes label overrides marked
//! with their source; unknown labels and roles are dropped and left to the rules; HTTP
//! errors, malformed content and silence come back as errors, and the CLI plans on with
//! the rules.

mod common;

use std::io::Write;
use std::net::TcpListener;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use optiworld::http::HttpError;
use optiworld::scene::{Role, Scene};
use optiworld::world::roles::{RoleSource, resolve_label_roles};
use optiworld::world::vlm::{self, VlmConfig, VlmError};

/// Serves one request with `response` (raw HTTP) and sends the request body back.
fn serve_once(response: String, delay: Duration) -> (String, mpsc::Receiver<String>) {
    common::serve_http(move |stream| {
        std::thread::sleep(delay);
        let _ = stream.write_all(response.as_bytes());
    })
}

fn ok_response(content: &str) -> String {
    let body = serde_json::json!({
        "id": "chatcmpl-1", "object": "chat.completion", "model": "test",
        "choices": [{"index": 0, "finish_reason": "stop",
                     "message": {"role": "assistant", "content": content}}]
    })
    .to_string();
    format!(
        "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
}

fn teaser() -> Scene {
    Scene::load(&common::scenes().join("teaser")).expect("teaser")
}

fn cfg(url: &str, timeout_s: u64) -> VlmConfig {
    VlmConfig {
        url: url.to_string(),
        model: "test-vl".into(),
        timeout: Duration::from_secs(timeout_s),
    }
}

#[test]
fn a_good_answer_becomes_marked_overrides_and_the_rest_falls_back() {
    let scene = teaser();
    let content = r#"```json
{"labels": [
  {"id": 3, "role": "target", "risk": 0, "reason": "the destination"},
  {"id": 4, "role": "safety_hazard", "risk": 0.95, "reason": "electronics beside water"},
  {"id": 99, "role": "obstacle", "risk": 0},
  {"id": 2, "role": "banana", "risk": 0},
  {"id": 5, "role": "obstacle", "risk": 0}
]}
```"#;
    let (url, request) = serve_once(ok_response(content), Duration::ZERO);
    let answer = vlm::ask(&scene, &scene.annotation, &cfg(&url, 10)).expect("answer");
    let body = request
        .recv_timeout(Duration::from_secs(5))
        .expect("request");
    let req: serde_json::Value = serde_json::from_str(&body).expect("request JSON");
    assert_eq!(req["model"], "test-vl");
    let parts = &req["messages"][1]["content"];
    assert!(parts[0]["text"].as_str().expect("text").contains("laptop"));
    assert!(
        parts[1]["image_url"]["url"]
            .as_str()
            .expect("image")
            .starts_with("data:image/jpeg;base64,/9j/")
    );
    assert_eq!(answer.labels.len(), 2, "{answer:?}");
    assert_eq!(answer.dropped.len(), 3, "{:?}", answer.dropped);

    let mut ann = scene.annotation.clone();
    vlm::apply(&mut ann, &answer, &vlm::source_mark("test-vl"));
    let roles = resolve_label_roles(&scene, &ann);
    let by_id = |id: u16| roles[scene.labels.iter().position(|l| l.id == id).expect("label")];
    assert_eq!(
        (by_id(3).role, by_id(3).source),
        (Role::Target, RoleSource::Vlm)
    );
    assert_eq!(by_id(4).risk, 0.95);
    // Labels the model left out or got wrong keep the rules.
    assert_eq!(
        (by_id(2).role, by_id(2).source),
        (Role::Background, RoleSource::Rule)
    );
    assert_eq!(
        ann.label_overrides[&4].source.as_deref(),
        Some("vlm:test-vl")
    );
    // A second answer replaces the model's overrides, never a person's.
    ann.label_overrides.get_mut(&3).expect("3").source = None;
    vlm::apply(&mut ann, &answer, "vlm:other");
    assert_eq!(ann.label_overrides[&3].source, None);
    assert_eq!(ann.label_overrides[&4].source.as_deref(), Some("vlm:other"));
}

#[test]
fn errors_come_back_as_errors() {
    let scene = teaser();
    let body = r#"{"error": {"message": "model not loaded", "type": "invalid_request_error"}}"#;
    let (url, _r) = serve_once(
        format!(
            "HTTP/1.1 404 Not Found\r\nContent-Length: {}\r\n\r\n{body}",
            body.len()
        ),
        Duration::ZERO,
    );
    let err = vlm::ask(&scene, &scene.annotation, &cfg(&url, 10)).expect_err("404");
    assert!(
        matches!(&err, VlmError::Http { status: 404, message, .. } if message == "model not loaded"),
        "{err}"
    );

    let (url, _r) = serve_once(ok_response("The laptop looks dangerous."), Duration::ZERO);
    let err = vlm::ask(&scene, &scene.annotation, &cfg(&url, 10)).expect_err("prose");
    assert!(matches!(err, VlmError::Malformed { .. }), "{err}");

    // Chunked transfer encoding is read like any other answer.
    let content = serde_json::json!({"choices": [{"message": {"content":
        r#"{"labels": [{"id": 4, "role": "safety_hazard", "risk": 1.0, "reason": "x"}]}"#}}]})
    .to_string();
    let (url, _r) = serve_once(
        format!(
            "HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\n{:x}\r\n{content}\r\n0\r\n\r\n",
            content.len()
        ),
        Duration::ZERO,
    );
    let answer = vlm::ask(&scene, &scene.annotation, &cfg(&url, 10)).expect("chunked");
    assert_eq!(answer.labels[0].risk, 1.0);

    // A server that never answers: a timeout, on time.
    let (url, _r) = serve_once(ok_response("{}"), Duration::from_secs(30));
    let t = Instant::now();
    let err = vlm::ask(&scene, &scene.annotation, &cfg(&url, 1)).expect_err("silence");
    assert!(
        matches!(err, VlmError::Transport(HttpError::Timeout { .. })),
        "{err}"
    );
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());

    let err =
        vlm::ask(&scene, &scene.annotation, &cfg("https://example.org/v1", 1)).expect_err("https");
    assert!(err.to_string().contains("https"), "{err}");
}

#[test]
fn the_cli_plans_with_the_rules_when_the_model_is_unreachable() {
    // A port nobody listens on.
    let port = TcpListener::bind("127.0.0.1:0")
        .expect("bind")
        .local_addr()
        .expect("addr")
        .port();
    let url = format!("http://127.0.0.1:{port}/v1");
    let scene = common::scenes().join("teaser");
    let (ok, out, err) = common::run(&[
        "plan",
        scene.to_str().expect("utf8"),
        "--roles",
        "vlm",
        "--vlm-url",
        &url,
    ]);
    assert!(ok, "{out}{err}");
    assert!(
        err.contains("VLM roles unavailable, using the rules"),
        "{err}"
    );
}
