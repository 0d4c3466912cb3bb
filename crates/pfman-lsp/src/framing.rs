//! The framing layer between the transport and tower-lsp-server.
//!
//! tower-lsp-server stops reading for good at the first message its decoder
//! rejects (a bad header, a body that is not a JSON-RPC message), so its input must
//! only ever hold well-formed messages. [`Deframer`] splits raw bytes into frames:
//! a header block (`Name: value` lines ending in a blank line, one
//! `Content-Length` of at most [`MAX_BODY`] bytes) and the body. Anything else
//! (a length that is not a number, negative or too large, a missing header, a line
//! with no colon, a body with no headers, the tail of a body whose length was too
//! small) is skipped up to the next `Content-Length` header, where reading
//! resynchronises; each skipped stretch is reported once. [`classify`] then says
//! what to do with a frame's body: hand it on, answer it with a JSON-RPC error
//! (not JSON: parse error −32700; JSON but not a message: invalid request
//! −32600), or drop it (a malformed response from the client, which has no one
//! to answer).

use serde_json::{Value, json};
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::sync::mpsc;
use tower_lsp_server::jsonrpc::{Request, Response};

/// The largest message body accepted; a longer `Content-Length` is a bad header.
pub const MAX_BODY: usize = 256 << 20;
/// The longest header block accepted.
pub const MAX_HEADER: usize = 8 << 10;

const KEY: &[u8] = b"content-length";

/// What the deframer found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Event {
    /// A well-framed message's body.
    Frame(Vec<u8>),
    /// `bytes` bytes skipped, the first of them for `reason`.
    Skipped { reason: String, bytes: usize },
}

#[derive(Debug, Clone, Copy)]
enum State {
    Header,
    Body(usize),
}

enum Header {
    /// Body length and header bytes.
    Complete(usize, usize),
    Incomplete,
    Bad(String),
}

/// Splits a byte stream into LSP frames, resynchronising after bad ones.
#[derive(Debug)]
pub struct Deframer {
    buf: Vec<u8>,
    start: usize,
    state: State,
    /// The stretch being skipped: why, and how many bytes so far.
    skip: Option<(String, usize)>,
}

impl Default for Deframer {
    fn default() -> Self {
        Self::new()
    }
}

impl Deframer {
    pub fn new() -> Deframer {
        Deframer {
            buf: Vec::new(),
            start: 0,
            state: State::Header,
            skip: None,
        }
    }

    /// Appends input.
    pub fn push(&mut self, data: &[u8]) {
        if self.start > 0 && self.start >= self.buf.len() / 2 {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        self.buf.extend_from_slice(data);
    }

    /// Bytes received and not yet given out in an event.
    pub fn pending(&self) -> usize {
        self.buf.len() - self.start
    }

    /// How many more bytes the message being read needs before its body is
    /// complete (0 when between messages).
    pub fn body_needs(&self) -> usize {
        match self.state {
            State::Body(n) => n.saturating_sub(self.pending()),
            State::Header => 0,
        }
    }

    /// The next event, or `None` until more input arrives.
    pub fn next_event(&mut self) -> Option<Event> {
        loop {
            match self.state {
                State::Body(n) => {
                    if self.pending() < n {
                        return None;
                    }
                    let body = self.buf[self.start..self.start + n].to_vec();
                    self.start += n;
                    self.state = State::Header;
                    return Some(Event::Frame(body));
                }
                State::Header => {
                    let data = &self.buf[self.start..];
                    match parse_header(data) {
                        Header::Complete(n, used) => {
                            self.start += used;
                            self.state = State::Body(n);
                            if let Some((reason, bytes)) = self.skip.take() {
                                return Some(Event::Skipped { reason, bytes });
                            }
                        }
                        Header::Incomplete => return None,
                        Header::Bad(reason) => {
                            // resynchronise on the next `Content-Length`
                            let found = find_key(&data[1..]).map(|i| i + 1);
                            // keep a tail that may be the start of the key
                            let n = found
                                .unwrap_or_else(|| (data.len() - key_prefix_suffix(data)).max(1));
                            self.start += n;
                            let s = self.skip.get_or_insert((reason, 0));
                            s.1 += n;
                            // wait for more input unless the key was found
                            found?;
                        }
                    }
                }
            }
        }
    }

    /// At the end of the input: what is left, as skipped stretches.
    pub fn finish(&mut self) -> Vec<Event> {
        let mut out = Vec::new();
        let left = self.pending();
        let mut skip = self.skip.take();
        if left > 0 {
            let reason = match self.state {
                State::Body(n) => format!(
                    "the input ended {left} bytes into a message of {n} bytes (its Content-Length)"
                ),
                State::Header => format!(
                    "the input ended inside a header: {}",
                    preview(&self.buf[self.start..])
                ),
            };
            let blank = matches!(self.state, State::Header)
                && self.buf[self.start..].iter().all(u8::is_ascii_whitespace);
            if !blank || skip.is_some() {
                let s = skip.get_or_insert((reason, 0));
                s.1 += left;
            }
        }
        if let Some((reason, bytes)) = skip {
            out.push(Event::Skipped { reason, bytes });
        }
        self.start = self.buf.len();
        self.state = State::Header;
        out
    }
}

/// The offset of the next `Content-Length` (any case) in `data`.
fn find_key(data: &[u8]) -> Option<usize> {
    data.windows(KEY.len())
        .position(|w| w.eq_ignore_ascii_case(KEY))
}

/// The length of the longest end of `data` that begins `Content-Length`.
fn key_prefix_suffix(data: &[u8]) -> usize {
    (1..KEY.len().min(data.len() + 1))
        .rev()
        .find(|&k| data[data.len() - k..].eq_ignore_ascii_case(&KEY[..k]))
        .unwrap_or(0)
}

/// An HTTP token character (a header name's).
fn tchar(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b"!#$%&'*+-.^_`|~".contains(&b)
}

/// The first bytes of `data`, printable, for a log line.
pub fn preview(data: &[u8]) -> String {
    let cut = &data[..data.len().min(60)];
    let mut s: String = String::from_utf8_lossy(cut).escape_debug().collect();
    if data.len() > cut.len() {
        s.push('…');
    }
    format!("`{s}`")
}

fn parse_header(data: &[u8]) -> Header {
    let mut pos = 0;
    let mut lines = 0;
    let mut len: Option<usize> = None;
    loop {
        let rest = &data[pos..];
        let Some(nl) = rest.iter().position(|&b| b == b'\n') else {
            if data.len() > MAX_HEADER {
                return Header::Bad(format!("headers longer than {MAX_HEADER} bytes"));
            }
            // a partial line whose name is already wrong is judged now, as it
            // will be when complete
            if let Some(c) = rest.iter().position(|&b| b == b':')
                && (c == 0 || !rest[..c].iter().all(|&b| tchar(b)))
            {
                return Header::Bad(format!("not a header line: {}", preview(rest)));
            }
            return Header::Incomplete;
        };
        let line = &rest[..nl];
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        pos += nl + 1;
        if pos > MAX_HEADER {
            return Header::Bad(format!("headers longer than {MAX_HEADER} bytes"));
        }
        if line.is_empty() {
            if lines == 0 {
                // blank lines between messages
                continue;
            }
            return match len {
                Some(n) => Header::Complete(n, pos),
                None => Header::Bad("headers without a Content-Length".into()),
            };
        }
        lines += 1;
        let Some(colon) = line.iter().position(|&b| b == b':') else {
            return Header::Bad(format!("a header line without a colon: {}", preview(line)));
        };
        let (name, value) = (&line[..colon], &line[colon + 1..]);
        if name.is_empty() || !name.iter().all(|&b| tchar(b)) {
            return Header::Bad(format!("not a header line: {}", preview(line)));
        }
        if name.eq_ignore_ascii_case(KEY) {
            let v = value.trim_ascii();
            let n = std::str::from_utf8(v)
                .ok()
                .filter(|s| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()))
                .map(|s| s.parse::<usize>().ok().filter(|&n| n <= MAX_BODY));
            match n {
                Some(Some(n)) => {
                    if len.is_some_and(|m| m != n) {
                        return Header::Bad("two Content-Length headers that disagree".into());
                    }
                    len = Some(n);
                }
                Some(None) => {
                    return Header::Bad(format!(
                        "Content-Length {} is more than the largest message accepted ({MAX_BODY} bytes)",
                        preview(v)
                    ));
                }
                None => {
                    return Header::Bad(format!(
                        "Content-Length {} is not a number of bytes",
                        preview(v)
                    ));
                }
            }
        }
    }
}

/// What to do with a frame's body.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// A JSON-RPC message tower-lsp-server decodes: hand it on.
    Pass,
    /// Not one: answer with this error response (and log why).
    Reply(Value, String),
    /// A malformed response from the client: nothing to answer; log why.
    Drop(String),
}

/// A JSON-RPC error response.
pub fn error_response(id: Value, code: i64, message: &str) -> Value {
    json!({"jsonrpc": "2.0", "id": id, "error": {"code": code, "message": message}})
}

/// Decides on a frame's body with tower-lsp-server's own message types.
pub fn classify(body: &[u8]) -> Verdict {
    let text = match std::str::from_utf8(body) {
        Ok(t) => t,
        Err(e) => {
            let why = format!("a message that is not UTF-8 ({e})");
            return Verdict::Reply(
                error_response(Value::Null, -32700, &format!("Parse error: {why}")),
                why,
            );
        }
    };
    let value: Value = match serde_json::from_str(text) {
        Ok(v) => v,
        Err(e) => {
            let why = format!("a message that is not JSON ({e}): {}", preview(body));
            return Verdict::Reply(
                error_response(Value::Null, -32700, &format!("Parse error: {e}")),
                why,
            );
        }
    };
    if serde_json::from_str::<Response>(text).is_ok()
        || serde_json::from_str::<Request>(text).is_ok()
    {
        return Verdict::Pass;
    }
    let obj = value.as_object();
    let is_response = obj.is_some_and(|m| {
        !m.contains_key("method") && (m.contains_key("result") || m.contains_key("error"))
    });
    if is_response {
        return Verdict::Drop(format!("a malformed response: {}", preview(body)));
    }
    let id = obj
        .and_then(|m| m.get("id"))
        .filter(|id| id.is_string() || id.is_i64())
        .cloned()
        .unwrap_or(Value::Null);
    let why = format!("not a JSON-RPC 2.0 request: {}", preview(body));
    Verdict::Reply(
        error_response(
            id,
            -32600,
            "Invalid request: not a JSON-RPC 2.0 request (`jsonrpc` \"2.0\", a string `method`, an integer or string `id`, object or array `params`)",
        ),
        why,
    )
}

/// `body` with its header, as the service and the client read it.
pub fn frame(body: &[u8]) -> Vec<u8> {
    let mut out = format!("Content-Length: {}\r\n\r\n", body.len()).into_bytes();
    out.extend_from_slice(body);
    out
}

/// A `window/logMessage` notification (a warning) saying `message`.
fn log_message(message: &str) -> Vec<u8> {
    let v = json!({"jsonrpc": "2.0", "method": "window/logMessage",
                   "params": {"type": 2, "message": message}});
    frame(v.to_string().as_bytes())
}

/// Reads the client's bytes from `input` and writes only well-formed messages
/// to `service` (tower-lsp-server's input). Skipped stretches are logged on
/// stderr and to the client (`window/logMessage` through `client`, the
/// out-of-band queue [`write_output`] drains); bodies that are not messages are
/// answered there too. Returns at the end of `input`, closing `service`.
pub async fn read_input(
    mut input: impl AsyncRead + Unpin,
    mut service: impl AsyncWrite + Unpin,
    client: mpsc::UnboundedSender<Vec<u8>>,
) {
    let log = |msg: String| {
        let msg = format!("pfman-lsp: {msg}");
        eprintln!("{msg}");
        let _ = client.send(log_message(&msg));
    };
    let mut d = Deframer::new();
    let mut chunk = vec![0u8; 64 << 10];
    loop {
        let (n, events) = match input.read(&mut chunk).await {
            Ok(0) | Err(_) => (0, d.finish()),
            Ok(n) => {
                d.push(&chunk[..n]);
                (n, std::iter::from_fn(|| d.next_event()).collect())
            }
        };
        for e in events {
            match e {
                Event::Skipped { reason, bytes } => log(format!(
                    "skipped {bytes} bytes of input that are not a message ({reason}); reading resumed at the next Content-Length header"
                )),
                // invalid UTF-8 is repaired, not answered as a parse error: the
                // message may be an edit, and dropping it would lose the document
                Event::Frame(raw) => {
                    let body = crate::repair::valid_utf8(raw);
                    match classify(&body) {
                        Verdict::Pass => {
                            if service.write_all(&frame(&body)).await.is_err()
                                || service.flush().await.is_err()
                            {
                                return;
                            }
                        }
                        Verdict::Reply(answer, why) => {
                            log(format!("answered an error to {why}"));
                            let _ = client.send(frame(answer.to_string().as_bytes()));
                        }
                        Verdict::Drop(why) => log(format!("dropped {why}")),
                    }
                }
            }
        }
        if n == 0 {
            let _ = service.shutdown().await;
            return;
        }
    }
}

/// Writes to `output` whole frames from tower-lsp-server's output (`service`)
/// and from the framing layer's queue (`own`), never interleaving two frames.
/// Returns when both have ended.
pub async fn write_output(
    mut service: impl AsyncRead + Unpin,
    mut own: mpsc::UnboundedReceiver<Vec<u8>>,
    mut output: impl AsyncWrite + Unpin,
) {
    let mut d = Deframer::new();
    let mut chunk = vec![0u8; 64 << 10];
    let (mut service_open, mut own_open) = (true, true);
    while service_open || own_open {
        let mut out: Vec<Vec<u8>> = Vec::new();
        tokio::select! {
            r = service.read(&mut chunk), if service_open => match r {
                Ok(0) | Err(_) => service_open = false,
                Ok(n) => {
                    d.push(&chunk[..n]);
                    while let Some(e) = d.next_event() {
                        if let Event::Frame(body) = e {
                            out.push(frame(&body));
                        }
                    }
                }
            },
            m = own.recv(), if own_open => match m {
                Some(f) => out.push(f),
                None => own_open = false,
            },
        }
        for f in out {
            if output.write_all(&f).await.is_err() {
                return;
            }
        }
        if output.flush().await.is_err() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn events(input: &[u8]) -> Vec<Event> {
        let mut d = Deframer::new();
        d.push(input);
        let mut out = Vec::new();
        while let Some(e) = d.next_event() {
            out.push(e);
        }
        out.extend(d.finish());
        out
    }

    /// The same, fed one byte at a time.
    fn events_bytewise(input: &[u8]) -> Vec<Event> {
        let mut d = Deframer::new();
        let mut out = Vec::new();
        for b in input {
            d.push(std::slice::from_ref(b));
            while let Some(e) = d.next_event() {
                out.push(e);
            }
        }
        out.extend(d.finish());
        out
    }

    const GOOD: &str = r#"{"jsonrpc":"2.0","id":1,"method":"shutdown"}"#;

    fn good() -> Vec<u8> {
        frame(GOOD.as_bytes())
    }

    fn frames(ev: &[Event]) -> Vec<&[u8]> {
        ev.iter()
            .filter_map(|e| match e {
                Event::Frame(b) => Some(b.as_slice()),
                _ => None,
            })
            .collect()
    }

    /// Each kind of bad frame, then a good one: the good one comes through
    /// whole and the bad one is one skipped stretch with its reason.
    #[test]
    fn resynchronises_after_each_kind_of_bad_frame() {
        let body = GOOD.as_bytes();
        let cases: Vec<(&str, Vec<u8>, &str)> = vec![
            (
                "not a number",
                [b"Content-Length: abc\r\n\r\n", body].concat(),
                "not a number",
            ),
            (
                "negative",
                [b"Content-Length: -5\r\n\r\n", body].concat(),
                "not a number",
            ),
            (
                "overflowing",
                [b"Content-Length: 99999999999999999999999\r\n\r\n", body].concat(),
                "more than the largest",
            ),
            (
                "too large",
                [b"Content-Length: 4294967296\r\n\r\n", body].concat(),
                "more than the largest",
            ),
            (
                "no length",
                [
                    b"Content-Type: application/vscode-jsonrpc; charset=utf-8\r\n\r\n",
                    body,
                ]
                .concat(),
                "without a Content-Length",
            ),
            (
                "no colon",
                [b"Content-Length 44\r\n\r\n", body].concat(),
                "without a colon",
            ),
            ("no headers", body.to_vec(), "not a header line"),
            ("junk", b"\x00\xff garbage\r\n".to_vec(), "without a colon"),
        ];
        for (what, bad, reason) in cases {
            let input = [bad.as_slice(), &good()].concat();
            for ev in [events(&input), events_bytewise(&input)] {
                assert_eq!(frames(&ev), [body], "{what}: {ev:?}");
                match &ev[0] {
                    Event::Skipped { reason: r, bytes } => {
                        assert!(r.contains(reason), "{what}: {r}");
                        assert_eq!(*bytes, bad.len(), "{what}");
                    }
                    e => panic!("{what}: {e:?}"),
                }
                assert_eq!(ev.len(), 2, "{what}: {ev:?}");
            }
        }
    }

    /// A length too small: the short body is a frame (answered with a parse
    /// error), its tail is skipped, and the next message comes through.
    #[test]
    fn a_length_too_small_loses_one_message() {
        let input = [b"Content-Length: 10\r\n\r\n", GOOD.as_bytes(), &good()].concat();
        let ev = events(&input);
        assert_eq!(frames(&ev), [&GOOD.as_bytes()[..10], GOOD.as_bytes()]);
        assert!(
            matches!(classify(frames(&ev)[0]), Verdict::Reply(ref v, _) if v["error"]["code"] == -32700)
        );
        assert!(matches!(&ev[1], Event::Skipped { bytes, .. } if *bytes == GOOD.len() - 10));
    }

    #[test]
    fn well_formed_input_passes_unchanged() {
        let two = [good(), frame(b"{\"jsonrpc\":\"2.0\",\"method\":\"exit\"}")].concat();
        let with_type = [
            b"Content-Length: 44\r\nContent-Type: application/vscode-jsonrpc; charset=utf-8\r\n\r\n",
            GOOD.as_bytes(),
        ]
        .concat();
        for input in [
            two.clone(),
            with_type,
            [b"\r\n\r\n".as_slice(), &two].concat(),
        ] {
            let ev = events(&input);
            assert!(ev.iter().all(|e| matches!(e, Event::Frame(_))), "{ev:?}");
            assert_eq!(ev, events_bytewise(&input));
        }
    }

    #[test]
    fn the_end_of_input_reports_what_is_left() {
        let ev = events(b"Content-Length: 100\r\n\r\n{\"jsonrpc\"");
        assert!(
            matches!(&ev[..], [Event::Skipped { reason, bytes: 10 }] if reason.contains("ended 10 bytes into a message of 100")),
            "{ev:?}"
        );
        assert_eq!(events(b"\r\n\r\n"), []);
        // a header that never ends is bounded
        let long = vec![b'a'; MAX_HEADER * 3];
        let ev = events(&long);
        assert!(
            matches!(&ev[..], [Event::Skipped { bytes, .. }] if *bytes == long.len()),
            "{ev:?}"
        );
    }

    #[test]
    fn verdicts() {
        assert_eq!(classify(GOOD.as_bytes()), Verdict::Pass);
        assert_eq!(
            classify(br#"{"jsonrpc":"2.0","method":"exit"}"#),
            Verdict::Pass
        );
        assert_eq!(
            classify(br#"{"jsonrpc":"2.0","id":"a","result":null}"#),
            Verdict::Pass
        );
        let code = |b: &[u8]| match classify(b) {
            Verdict::Reply(v, _) => (v["error"]["code"].as_i64().unwrap(), v["id"].clone()),
            v => panic!("{v:?}"),
        };
        assert_eq!(code(b"{not json"), (-32700, Value::Null));
        assert_eq!(code(b"\xff\xfe"), (-32700, Value::Null));
        assert_eq!(code(br#"{"id":7,"method":"x"}"#), (-32600, json!(7)));
        assert_eq!(
            code(br#"{"jsonrpc":"2.0","id":"q","method":3}"#),
            (-32600, json!("q"))
        );
        assert_eq!(
            code(br#"{"jsonrpc":"2.0","id":1.5,"method":"x"}"#),
            (-32600, Value::Null)
        );
        assert_eq!(code(br#"[1,2]"#), (-32600, Value::Null));
        // no `method`: a request for tower-lsp-server (method not found)
        assert_eq!(
            classify(br#"{"jsonrpc":"2.0","id":1,"error":5}"#),
            Verdict::Pass
        );
        assert!(matches!(
            classify(br#"{"jsonrpc":"2.0","id":1.5,"result":5}"#),
            Verdict::Drop(_)
        ));
    }
}
