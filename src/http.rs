//! A small HTTP/1.1 client over `std::net`: one `POST` of JSON to a plain `http://`
//! URL, one request per connection, every read and write inside one deadline, every part
//! of the answer capped. Written here rather than taken from a crate because an HTTP
//! crate would re-unify features Bevy shares and rebuild it, and the servers this talks
//! to (a VLM on localhost or a lab network) need nothing more. `https://` is refused
//! with a message (put the server behind a local proxy).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

/// Why an exchange failed.
#[derive(Debug, thiserror::Error)]
pub enum HttpError {
    /// The URL, the name, the connection or the answer's framing is wrong.
    #[error("{url}: {reason}")]
    Connect { url: String, reason: String },
    /// The deadline passed before the answer was complete.
    #[error("{url}: no answer within {seconds:.0} s")]
    Timeout { url: String, seconds: f32 },
}

/// POSTs `body` to an `http://` URL; returns the status and the body.
pub fn post_json(url: &str, body: &str, timeout: Duration) -> Result<(u16, String), HttpError> {
    let fail = |reason: String| HttpError::Connect {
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
    let timed_out = || HttpError::Timeout {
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
