//! `pfman-lsp`: the pfman language server, LSP over stdio (tower-lsp-server on
//! tokio). Owns the protocol layer only: the framing of messages (resynchronising
//! after bad ones), documents and their versions, positions in the negotiated
//! encoding, diagnostics (pull or push), and the conversion of every request to a
//! `pfman_ide` function. Logs go to stderr; stdout carries only LSP.
//!
//! The binary (`main.rs`) runs [`serve`] on stdin and stdout; the fuzz target of
//! the message loop runs it on in-memory pipes.

mod convert;
pub mod framing;
mod repair;
mod server;
mod state;

use tokio::io::{AsyncRead, AsyncWrite};
use tower_lsp_server::{LspService, Server};

/// Serves one client: reads LSP messages from `input` through the framing layer
/// ([`framing::read_input`]) and writes answers and notifications to `output`
/// ([`framing::write_output`]). Returns after `exit`, or when `input` ends, once
/// everything has been written.
pub async fn serve<I, O>(input: I, output: O)
where
    I: AsyncRead + Unpin + Send + 'static,
    O: AsyncWrite + Unpin + Send + 'static,
{
    let (to_service, service_in) = tokio::io::duplex(1 << 16);
    let (service_out, from_service) = tokio::io::duplex(1 << 16);
    let (own_tx, own_rx) = tokio::sync::mpsc::unbounded_channel();
    let reader = tokio::spawn(framing::read_input(input, to_service, own_tx));
    let writer = tokio::spawn(framing::write_output(from_service, own_rx, output));
    let (service, socket) = LspService::build(server::Backend::new)
        .custom_method("pfman/debugPanic", server::Backend::debug_panic)
        .finish();
    Server::new(service_in, service_out, socket)
        .serve(service)
        .await;
    // after `exit` the input may still be open: stop reading it
    reader.abort();
    let _ = reader.await;
    let _ = writer.await;
}
