//! The language server's message loop, in process: any bytes, after an
//! `initialize`, through the framing layer and tower-lsp-server's JSON-RPC
//! dispatch into the real handlers (`pfman_lsp::serve` on in-memory pipes).
//!
//! Checks: (1) the framing layer resynchronises: after any input, a line end,
//! padding for a body left open and one good frame always yield that frame;
//! (2) so the server, given the same bytes, answers that final request (unless
//! an `exit` among the fuzzed messages ended the session); (3) everything the
//! server writes is a well-framed JSON message. No panic anywhere (libFuzzer
//! turns a panic, caught or not, into a crash).
#![no_main]

use libfuzzer_sys::fuzz_target;
use pfman_lsp::framing::{Deframer, Event, Verdict, classify, frame};
use serde_json::{Value, json};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

const SENTINEL: &str = "fuzz-sentinel";

fn drain(d: &mut Deframer, out: &mut Vec<Vec<u8>>) {
    while let Some(e) = d.next_event() {
        if let Event::Frame(b) = e {
            out.push(b);
        }
    }
}

/// The whole input: initialize, the fuzzed bytes, then what brings the framing
/// back to a message boundary, then the sentinel request. Also whether an
/// `exit` notification passes the framing (the session may end before the
/// sentinel).
fn input(data: &[u8]) -> (Vec<u8>, bool) {
    let init = json!({"jsonrpc": "2.0", "id": "fuzz-init", "method": "initialize",
                      "params": {"capabilities": {}}});
    let inited = json!({"jsonrpc": "2.0", "method": "initialized", "params": {}});
    let mut bytes = frame(init.to_string().as_bytes());
    bytes.extend(frame(inited.to_string().as_bytes()));
    bytes.extend_from_slice(data);
    let mut d = Deframer::new();
    let mut frames = Vec::new();
    d.push(&bytes);
    drain(&mut d, &mut frames);
    for _ in 0..4 {
        let pad = vec![b' '; d.body_needs()];
        d.push(&pad);
        bytes.extend(pad);
        d.push(b"\r\n");
        bytes.extend_from_slice(b"\r\n");
        drain(&mut d, &mut frames);
    }
    assert_eq!(d.body_needs(), 0, "the padding closes every open body");
    let sentinel = json!({"jsonrpc": "2.0", "id": SENTINEL, "method": "workspace/symbol",
                          "params": {"query": ""}})
    .to_string();
    let last = frame(sentinel.as_bytes());
    let before = frames.len();
    d.push(&last);
    bytes.extend(last);
    drain(&mut d, &mut frames);
    assert_eq!(
        frames[before..],
        [sentinel.into_bytes()],
        "the framing resynchronises on the next good frame"
    );
    let exits = frames.iter().any(|b| {
        classify(b) == Verdict::Pass
            && serde_json::from_slice::<Value>(b).is_ok_and(|v| v["method"] == "exit")
    });
    (bytes, exits)
}

fuzz_target!(|data: &[u8]| {
    let (bytes, exits) = input(data);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("a runtime");
    let answered = rt.block_on(async move {
        let (mut client_out, server_in) = tokio::io::duplex(1 << 16);
        let (server_out, mut client_in) = tokio::io::duplex(1 << 16);
        let server = tokio::spawn(pfman_lsp::serve(server_in, server_out));
        let feed = tokio::spawn(async move {
            let _ = client_out.write_all(&bytes).await;
            // keep the input open until the answer is read: closing it ends the session
            client_out
        });
        let mut d = Deframer::new();
        let mut chunk = vec![0; 1 << 16];
        let mut answered = false;
        let read = async {
            loop {
                let n = client_in.read(&mut chunk).await.unwrap_or(0);
                if n == 0 {
                    break;
                }
                d.push(&chunk[..n]);
                while let Some(e) = d.next_event() {
                    let Event::Frame(body) = e else {
                        panic!("the server wrote a bad frame: {e:?}");
                    };
                    let v: Value = serde_json::from_slice(&body).expect("the server writes JSON");
                    if v["id"] == SENTINEL && v.get("method").is_none() {
                        answered = true;
                        return;
                    }
                }
            }
        };
        let timed_out = tokio::time::timeout(std::time::Duration::from_secs(20), read)
            .await
            .is_err();
        assert!(!timed_out, "the server hung");
        drop(feed.await);
        let _ = server.await;
        answered
    });
    rt.shutdown_timeout(std::time::Duration::from_secs(1));
    assert!(answered || exits, "the server stopped answering");
});
