//! Roles from a vision-language model, as the paper has Qwen2.5-VL give them (§4.3):
//! the first frame, the label names and the instruction go to an OpenAI-compatible
//! chat-completions endpoint with image input (vLLM, Ollama, llama.cpp's server), which
//! answers JSON per label (role, risk, a short reason). The answer is validated and
//! written into the annotation as label overrides marked with their source, so plans
//! stay reproducible from the files and a person can correct them; whatever the model
//! gets wrong or leaves out falls back to the rules ([`super::roles`]).
//!
//! The request goes through [`crate::http`]'s small client (plain `http://`, one
//! deadline for the whole exchange).

use std::time::Duration;

use crate::http::{HttpError, post_json};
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
    /// The server could not be reached, or did not answer in time.
    #[error(transparent)]
    Transport(#[from] HttpError),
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
