//! Roles from a vision-language model, as the paper has Qwen2.5-VL give them (§4.3):
//! the first frame, the label names and the instruction go to an OpenAI-compatible
//! chat-completions endpoint with image input (vLLM, Ollama, llama.cpp's server), which
//! answers JSON per label (role, risk, a short reason). The answer is validated and
//! written into the annotation as label overrides marked with their source, so plans
//! stay reproducible from the files and a person can correct them; whatever the model
//! gets wrong or leaves out falls back to the rules ([`super::roles`]).
//!
//! The HTTP client is a few lines over `std::net` (plain `http://`, HTTP/1.1, one
//! request per connection): a crate would re-unify features Bevy shares and rebuild it,
//! and the servers this talks to run on localhost or a lab network. `https://` is refused
//! with a message (put the server behind a local proxy).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

use crate::scene::{Annotation, LabelOverride, Role, Scene};

/// The paper's model.
pub const DEFAULT_MODEL: &str = "Qwen/Qwen2.5-VL-7B-Instruct";

/// Where and how to ask.
#[derive(Clone, Debug, PartialEq)]
pub struct VlmConfig {
    /// Base URL (`http://host:port/v1`) or the full `…/chat/completions` URL.
    pub url: String,
    pub model: String,
    pub timeout: Duration,
}

/// What the model said about one label, after validation.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelAnswer {
    pub id: u16,
    pub role: Role,
    pub risk: f32,
    pub reason: String,
}

/// The usable part of an answer and what was dropped from it (with why).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VlmAnswer {
    pub labels: Vec<LabelAnswer>,
    pub dropped: Vec<String>,
}

/// Why nothing usable came back (the rules stay in force).
#[derive(Debug, thiserror::Error)]
pub enum VlmError {
    #[error("{url}: {reason}")]
    Connect { url: String, reason: String },
    #[error("{url}: no answer within {seconds:.0} s")]
    Timeout { url: String, seconds: f32 },
    #[error("{url}: HTTP {status}: {message}")]
    Http {
        url: String,
        status: u16,
        message: String,
    },
    #[error("{url}: the answer is not the JSON asked for: {reason}")]
    Malformed { url: String, reason: String },
}

/// The source mark written into overrides that came from a model.
pub fn source_mark(model: &str) -> String {
    format!("vlm:{model}")
}

/// Asks the model for the roles of `scene`'s labels under `annotation`.
pub fn ask(scene: &Scene, annotation: &Annotation, cfg: &VlmConfig) -> Result<VlmAnswer, VlmError> {
    let body = request_body(scene, annotation, &cfg.model)?;
    let url = endpoint(&cfg.url);
    let (status, text) = post_json(&url, &body, cfg.timeout)?;
    if status >= 400 {
        // The API's error shape: {"error": {"message": …}} (or a plain string).
        let message = serde_json::from_str::<serde_json::Value>(&text)
            .ok()
            .and_then(|v| {
                v["error"]["message"]
                    .as_str()
                    .or_else(|| v["error"].as_str())
                    .map(str::to_string)
            })
            .unwrap_or_else(|| text.chars().take(200).collect());
        return Err(VlmError::Http {
            url,
            status,
            message,
        });
    }
    parse_answer(scene, annotation, &text).map_err(|reason| VlmError::Malformed { url, reason })
}

/// Writes `answer` into `annotation` as label overrides marked with `source`, replacing
/// earlier overrides from a model and keeping those a person set.
pub fn apply(annotation: &mut Annotation, answer: &VlmAnswer, source: &str) {
    annotation
        .label_overrides
        .retain(|_, o| !o.source.as_deref().is_some_and(|s| s.starts_with("vlm:")));
    for a in &answer.labels {
        annotation
            .label_overrides
            .entry(a.id)
            .or_insert_with(|| LabelOverride {
                role: Some(a.role),
                risk: Some(a.risk),
                source: Some(source.to_string()),
                reason: Some(a.reason.clone()),
            });
    }
}

fn endpoint(url: &str) -> String {
    let u = url.trim_end_matches('/');
    if u.ends_with("/chat/completions") {
        u.to_string()
    } else {
        format!("{u}/chat/completions")
    }
}

/// The chat-completions request: a system prompt with the role definitions, the labels,
/// the object and the instruction, and the first frame as a JPEG data URL.
fn request_body(scene: &Scene, annotation: &Annotation, model: &str) -> Result<String, VlmError> {
    let object = annotation
        .object
        .and_then(|id| scene.label(id))
        .map_or("(none chosen)", |l| l.name.as_str());
    let labels: Vec<serde_json::Value> = scene
        .labels
        .iter()
        .filter(|l| Some(l.id) != annotation.object)
        .map(|l| serde_json::json!({"id": l.id, "name": l.name}))
        .collect();
    let roles = "support_surface (things rest on it), obstacle (geometry to avoid touching), \
        safety_buffer (keep a distance: people, animals, robot parts), safety_hazard (contact \
        or proximity causes harm: electronics near liquid, hot, sharp, fragile), target (where \
        the object should go), background (walls, far things)";
    let system = format!(
        "You assign task roles to the labelled regions of a robot manipulation scene. Roles: \
         {roles}. Risk is in [0, 1] (0 for non-hazards). Answer only JSON: \
         {{\"labels\": [{{\"id\": <int>, \"role\": <role>, \"risk\": <number>, \"reason\": <short text>}}]}}."
    );
    let user = format!(
        "Instruction: {}\nObject to move: {object}\nLabels: {}",
        annotation.instruction,
        serde_json::Value::Array(labels)
    );
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 85)
        .encode_image(&scene.image)
        .map_err(|e| VlmError::Malformed {
            url: String::new(),
            reason: format!("cannot encode the first frame: {e}"),
        })?;
    let image_url = format!("data:image/jpeg;base64,{}", base64(&jpeg));
    Ok(serde_json::json!({
        "model": model,
        "temperature": 0,
        "response_format": {"type": "json_object"},
        "messages": [
            {"role": "system", "content": system},
            {"role": "user", "content": [
                {"type": "text", "text": user},
                {"type": "image_url", "image_url": {"url": image_url}}
            ]}
        ]
    })
    .to_string())
}

/// Reads `choices[0].message.content` (JSON, possibly in a ``` fence) and validates
/// each entry: a known label other than the object, a known role, a risk in [0, 1].
fn parse_answer(scene: &Scene, annotation: &Annotation, text: &str) -> Result<VlmAnswer, String> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| format!("response is not JSON: {e}"))?;
    let content = v["choices"][0]["message"]["content"]
        .as_str()
        .ok_or("no choices[0].message.content")?;
    let inner = content
        .trim()
        .trim_start_matches("```json")
        .trim_start_matches("```")
        .trim_end_matches("```")
        .trim();
    let c: serde_json::Value =
        serde_json::from_str(inner).map_err(|e| format!("content is not JSON: {e}"))?;
    let entries = c["labels"]
        .as_array()
        .or_else(|| c.as_array())
        .ok_or("content has no \"labels\" list")?;
    let mut answer = VlmAnswer::default();
    for e in entries {
        let id = e["id"].as_u64().and_then(|i| u16::try_from(i).ok());
        let Some(id) = id.filter(|i| scene.label(*i).is_some()) else {
            answer.dropped.push(format!("unknown label {}", e["id"]));
            continue;
        };
        if Some(id) == annotation.object {
            answer
                .dropped
                .push(format!("label {id} is the object to move"));
            continue;
        }
        let Some(role) = e["role"].as_str().and_then(Role::parse) else {
            answer
                .dropped
                .push(format!("label {id}: unknown role {}", e["role"]));
            continue;
        };
        let risk = e["risk"].as_f64().unwrap_or(0.0) as f32;
        if !(0.0..=1.0).contains(&risk) {
            answer
                .dropped
                .push(format!("label {id}: risk {risk} outside [0, 1]"));
            continue;
        }
        let reason: String = e["reason"]
            .as_str()
            .unwrap_or("")
            .chars()
            .take(200)
            .collect();
        answer.labels.push(LabelAnswer {
            id,
            role,
            risk: if role.is_hazard() { risk } else { 0.0 },
            reason,
        });
    }
    if answer.labels.is_empty() {
        return Err(format!(
            "no usable label in the answer ({})",
            answer.dropped.join("; ")
        ));
    }
    Ok(answer)
}

/// POSTs `body` to an `http://` URL; returns the status and the body.
fn post_json(url: &str, body: &str, timeout: Duration) -> Result<(u16, String), VlmError> {
    let fail = |reason: String| VlmError::Connect {
        url: url.to_string(),
        reason,
    };
    let rest = url.strip_prefix("http://").ok_or_else(|| {
        fail(if url.starts_with("https://") {
            "https is not supported by this build's client; serve the model over http on \
             localhost or put a local proxy in front"
                .into()
        } else {
            "the URL must start with http://".into()
        })
    })?;
    let (hostport, path) = rest.split_once('/').unwrap_or((rest, ""));
    let path = format!("/{path}");
    let addr = if hostport.contains(':') {
        hostport.to_string()
    } else {
        format!("{hostport}:80")
    };
    let deadline = Instant::now() + timeout;
    let timed_out = || VlmError::Timeout {
        url: url.to_string(),
        seconds: timeout.as_secs_f32(),
    };
    let sock = addr
        .to_socket_addrs()
        .map_err(|e| fail(format!("cannot resolve {addr}: {e}")))?
        .next()
        .ok_or_else(|| fail(format!("cannot resolve {addr}")))?;
    let stream = TcpStream::connect_timeout(&sock, timeout).map_err(|e| {
        if e.kind() == std::io::ErrorKind::TimedOut {
            timed_out()
        } else {
            fail(format!("cannot connect: {e}"))
        }
    })?;
    let io = |e: std::io::Error| {
        if matches!(
            e.kind(),
            std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock
        ) {
            timed_out()
        } else {
            fail(e.to_string())
        }
    };
    let mut request = format!(
        "POST {path} HTTP/1.1\r\nHost: {hostport}\r\nContent-Type: application/json\r\n\
         Accept: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    )
    .into_bytes();
    request.extend_from_slice(body.as_bytes());
    let mut stream = DeadlineStream { stream, deadline };
    stream.write_all(&request).map_err(io)?;
    let reader = BufReader::new(stream);
    let response = read_response(reader).map_err(|e| match e {
        ResponseError::Io(e) => io(e),
        ResponseError::Malformed(why) => fail(why),
    })?;
    Ok((
        response.status,
        String::from_utf8_lossy(&response.body).into_owned(),
    ))
}

/// A socket whose reads all end by one deadline: each read may wait only for what is
/// left of it, so a server that sends a byte a second cannot stretch the exchange.
struct DeadlineStream {
    stream: TcpStream,
    deadline: Instant,
}

impl DeadlineStream {
    /// What is left of the deadline, or a timeout error once it has passed.
    fn left(&self) -> std::io::Result<Duration> {
        let left = self.deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::TimedOut,
                "deadline passed",
            ));
        }
        Ok(left)
    }
}

impl Read for DeadlineStream {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let left = self.left()?;
        self.stream.set_read_timeout(Some(left))?;
        self.stream.read(buf)
    }
}

impl Write for DeadlineStream {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let left = self.left()?;
        self.stream.set_write_timeout(Some(left))?;
        self.stream.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.stream.flush()
    }
}

/// The caps on what a server may send: the status line, each header line, the number of
/// headers and the body. Answers are a few kilobytes; these bound a hostile or broken
/// server.
pub const MAX_STATUS_LINE: usize = 8 << 10;
pub const MAX_HEADER_LINE: usize = 8 << 10;
pub const MAX_HEADERS: usize = 100;
pub const MAX_BODY: usize = 16 << 20;

/// A parsed HTTP/1.1 response.
#[derive(Clone, Debug, PartialEq)]
pub struct Response {
    pub status: u16,
    pub body: Vec<u8>,
}

/// Why a response could not be read.
#[derive(Debug)]
pub enum ResponseError {
    /// The connection failed or timed out.
    Io(std::io::Error),
    /// The bytes are not an HTTP response within the caps (the message says which).
    Malformed(String),
}

impl std::fmt::Display for ResponseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ResponseError::Io(e) => write!(f, "{e}"),
            ResponseError::Malformed(why) => f.write_str(why),
        }
    }
}

impl From<std::io::Error> for ResponseError {
    fn from(e: std::io::Error) -> Self {
        ResponseError::Io(e)
    }
}

/// Reads an HTTP/1.1 response: the status line, headers, and the body (chunked,
/// `Content-Length` bytes, or up to the end), each within its cap. Pure over any reader,
/// so the fuzz target runs exactly the client's parser.
pub fn read_response(mut reader: impl BufRead) -> Result<Response, ResponseError> {
    let bad = ResponseError::Malformed;
    let line = read_line_capped(&mut reader, MAX_STATUS_LINE, "the status line")?;
    let status: u16 = line
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .filter(|s| (100..=999).contains(s))
        .ok_or_else(|| bad(format!("not an HTTP response: {:?}", clip(&line))))?;
    let (mut length, mut chunked) = (None, false);
    let mut headers = 0usize;
    loop {
        let line = read_line_capped(&mut reader, MAX_HEADER_LINE, "a header line")?;
        if line.is_empty() {
            break;
        }
        headers += 1;
        if headers > MAX_HEADERS {
            return Err(bad(format!("more than {MAX_HEADERS} header lines")));
        }
        if let Some((k, v)) = line.split_once(':') {
            let (k, v) = (k.trim().to_ascii_lowercase(), v.trim());
            if k == "content-length" {
                length = Some(
                    v.parse::<u64>()
                        .map_err(|_| bad(format!("bad Content-Length {:?}", clip(v))))?,
                );
            } else if k == "transfer-encoding" && v.to_ascii_lowercase().contains("chunked") {
                chunked = true;
            }
        }
    }
    let too_big = || {
        bad(format!(
            "the answer was cut at the cap of {} MiB: it is larger than any chat answer",
            MAX_BODY >> 20
        ))
    };
    let mut body = Vec::new();
    if chunked {
        loop {
            let line = read_line_capped(&mut reader, MAX_HEADER_LINE, "a chunk size line")?;
            let digits = line.split(';').next().unwrap_or("").trim();
            let size = u64::from_str_radix(digits, 16)
                .map_err(|_| bad(format!("bad chunk size {:?}", clip(&line))))?;
            if size == 0 {
                break;
            }
            if size > (MAX_BODY - body.len()) as u64 {
                return Err(too_big());
            }
            let got = (&mut reader).take(size).read_to_end(&mut body)?;
            if (got as u64) < size {
                return Err(bad(format!(
                    "the connection closed inside a chunk ({got} of {size} bytes)"
                )));
            }
            // The CRLF after the chunk.
            read_line_capped(&mut reader, MAX_HEADER_LINE, "the end of a chunk")?;
        }
    } else if let Some(n) = length {
        if n > MAX_BODY as u64 {
            return Err(too_big());
        }
        let got = (&mut reader).take(n).read_to_end(&mut body)?;
        if (got as u64) < n {
            return Err(bad(format!(
                "the connection closed after {got} of {n} body bytes"
            )));
        }
    } else {
        (&mut reader)
            .take(MAX_BODY as u64 + 1)
            .read_to_end(&mut body)?;
        if body.len() > MAX_BODY {
            return Err(too_big());
        }
    }
    Ok(Response { status, body })
}

/// One line without its CRLF, at most `cap` bytes (a longer one is refused before it is
/// held); the end of the stream ends the line.
fn read_line_capped(
    reader: &mut impl BufRead,
    cap: usize,
    what: &str,
) -> Result<String, ResponseError> {
    let mut line = Vec::new();
    (&mut *reader)
        .take(cap as u64 + 1)
        .read_until(b'\n', &mut line)?;
    if line.len() > cap && !line.ends_with(b"\n") {
        return Err(ResponseError::Malformed(format!(
            "{what} is longer than {cap} bytes"
        )));
    }
    while matches!(line.last(), Some(b'\n' | b'\r')) {
        line.pop();
    }
    Ok(String::from_utf8_lossy(&line).into_owned())
}

/// The start of a long string, for messages.
fn clip(s: &str) -> String {
    s.chars().take(80).collect()
}

/// Standard base64 (RFC 4648, padded).
fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for (k, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            if k <= c.len() {
                out.push(A[(n >> shift) as usize & 63] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }
}
