//! A filter in front of the server's stdin: passes well-formed LSP messages on,
//! drops malformed ones (logging them). tower-lsp-server stops reading at the first
//! message it cannot decode, so without this one bad message would end the session.

use serde_json::Value;
use tokio::io::{AsyncBufReadExt, AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt, BufReader};

/// Largest message accepted (anything bigger is skipped).
const MAX_MESSAGE: usize = 256 << 20;

/// Whether `body` is a JSON-RPC message tower-lsp-server can decode.
pub fn well_formed(body: &[u8]) -> bool {
    let Ok(Value::Object(m)) = serde_json::from_slice::<Value>(body) else {
        return false;
    };
    if m.get("jsonrpc").and_then(Value::as_str) != Some("2.0") {
        return false;
    }
    let id_ok = m
        .get("id")
        .is_none_or(|id| id.is_string() || id.is_i64() || id.is_u64() || id.is_null());
    let params_ok = m
        .get("params")
        .is_none_or(|p| p.is_object() || p.is_array() || p.is_null());
    match m.get("method") {
        Some(Value::String(_)) => id_ok && params_ok,
        Some(_) => false,
        None => {
            m.contains_key("id") && id_ok && (m.contains_key("result") ^ m.contains_key("error"))
        }
    }
}

/// Copies messages from `input` to `output` until `input` ends.
pub async fn filter(input: impl AsyncRead + Unpin, mut output: impl AsyncWrite + Unpin) {
    let mut r = BufReader::new(input);
    loop {
        let mut len: Option<usize> = None;
        let mut bad_header = false;
        // headers, up to an empty line
        loop {
            let mut line = String::new();
            match r.read_line(&mut line).await {
                Ok(0) | Err(_) => return,
                Ok(_) => {}
            }
            let l = line.trim_end_matches(['\r', '\n']);
            if l.is_empty() {
                if len.is_some() || bad_header {
                    break;
                }
                continue;
            }
            match l.split_once(':') {
                Some((k, v)) if k.eq_ignore_ascii_case("content-length") => {
                    match v.trim().parse::<usize>() {
                        Ok(n) => len = Some(n),
                        Err(_) => bad_header = true,
                    }
                }
                Some(_) => {}
                None => bad_header = true,
            }
        }
        let Some(n) = len.filter(|_| !bad_header) else {
            eprintln!("pfman-lsp: a message without a valid Content-Length header was skipped");
            continue;
        };
        if n > MAX_MESSAGE {
            eprintln!("pfman-lsp: a message of {n} bytes is too large; skipped");
            let mut sink = tokio::io::sink();
            if tokio::io::copy(&mut (&mut r).take(n as u64), &mut sink)
                .await
                .is_err()
            {
                return;
            }
            continue;
        }
        let mut body = vec![0; n];
        if r.read_exact(&mut body).await.is_err() {
            return;
        }
        let body = crate::repair::valid_utf8(body);
        let n = body.len();
        if !well_formed(&body) {
            eprintln!(
                "pfman-lsp: a malformed message ({n} bytes) was skipped: {}",
                String::from_utf8_lossy(&body[..n.min(200)])
            );
            continue;
        }
        let header = format!("Content-Length: {n}\r\n\r\n");
        if output.write_all(header.as_bytes()).await.is_err()
            || output.write_all(&body).await.is_err()
        {
            return;
        }
        if output.flush().await.is_err() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes() {
        assert!(well_formed(
            br#"{"jsonrpc":"2.0","id":1,"method":"initialize","params":{}}"#
        ));
        assert!(well_formed(br#"{"jsonrpc":"2.0","method":"exit"}"#));
        assert!(well_formed(br#"{"jsonrpc":"2.0","id":"a","result":null}"#));
        assert!(!well_formed(b"{not json"));
        assert!(!well_formed(br#"{"id":1,"method":"x"}"#));
        assert!(!well_formed(br#"{"jsonrpc":"2.0","method":3}"#));
        assert!(!well_formed(br#"{"jsonrpc":"2.0","id":1.5,"method":"x"}"#));
        assert!(!well_formed(br#"[1,2]"#));
    }

    #[tokio::test]
    async fn drops_bad_messages_keeps_good_ones() {
        let good = r#"{"jsonrpc":"2.0","method":"exit"}"#;
        let input = format!(
            "Content-Length: 9\r\n\r\n{{not jsonContent-Length: zz\r\n\r\nContent-Length: {}\r\n\r\n{good}",
            good.len()
        );
        let mut out = Vec::new();
        filter(input.as_bytes(), &mut out).await;
        assert_eq!(
            String::from_utf8(out).unwrap(),
            format!("Content-Length: {}\r\n\r\n{good}", good.len())
        );
    }
}
