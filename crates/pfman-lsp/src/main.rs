//! `pfman-lsp`: the pfman language server, LSP over stdio (tower-lsp-server on
//! tokio). Owns the protocol layer only: documents and their versions, positions in
//! the negotiated encoding, diagnostics (pull or push), and the conversion of every
//! request to a `pfman_ide` function. Logs go to stderr; stdout carries only LSP.
//!
//! Usage: `pfman-lsp [--stdio]`, `pfman-lsp --version`, `pfman-lsp --help`.

mod convert;
mod framing;
mod repair;
mod server;
mod state;

use tower_lsp_server::{LspService, Server};

const USAGE: &str = "usage: pfman-lsp [--stdio]   run the language server over stdin/stdout
       pfman-lsp --version   print the version
       pfman-lsp --help      print this help";

fn main() -> std::process::ExitCode {
    for arg in std::env::args().skip(1) {
        match arg.as_str() {
            "--stdio" => {}
            "--version" | "-V" => {
                println!("pfman-lsp {}", env!("CARGO_PKG_VERSION"));
                return std::process::ExitCode::SUCCESS;
            }
            "--help" | "-h" => {
                println!("{USAGE}");
                return std::process::ExitCode::SUCCESS;
            }
            other => {
                eprintln!("error[E0901]: pfman-lsp does not know the argument `{other}`\n{USAGE}");
                return std::process::ExitCode::from(2);
            }
        }
    }
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("pfman-lsp: cannot start the async runtime: {e}");
            return std::process::ExitCode::FAILURE;
        }
    };
    rt.block_on(async {
        let (filtered, sink) = tokio::io::duplex(1 << 16);
        tokio::spawn(framing::filter(tokio::io::stdin(), sink));
        let (service, socket) = LspService::build(server::Backend::new)
            .custom_method("pfman/debugPanic", server::Backend::debug_panic)
            .finish();
        Server::new(filtered, tokio::io::stdout(), socket)
            .serve(service)
            .await;
    });
    eprintln!("pfman-lsp: stopped");
    // stdin may still be open in a blocking read: leave without waiting for it
    rt.shutdown_timeout(std::time::Duration::from_millis(100));
    std::process::ExitCode::SUCCESS
}
