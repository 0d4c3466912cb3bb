//! The `pfman-lsp` binary: the command line, then [`pfman_lsp::serve`] on stdin
//! and stdout.
//!
//! Usage: `pfman-lsp [--stdio]`, `pfman-lsp --version`, `pfman-lsp --help`.

use std::io::Write;

const USAGE: &str = "usage: pfman-lsp [--stdio]   run the language server over stdin/stdout
       pfman-lsp --version   print the version
       pfman-lsp --help      print this help";

/// Writes `text` to stdout; a reader that went away (`pfman-lsp --help | head -1`)
/// is no error, and must not panic as `println!` would.
fn say(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes()).and_then(|()| out.flush());
}

fn main() -> std::process::ExitCode {
    for arg in std::env::args().skip(1) {
        match arg.as_str() {
            "--stdio" => {}
            "--version" | "-V" => {
                say(&format!("pfman-lsp {}\n", env!("CARGO_PKG_VERSION")));
                return std::process::ExitCode::SUCCESS;
            }
            "--help" | "-h" => {
                say(&format!("{USAGE}\n"));
                return std::process::ExitCode::SUCCESS;
            }
            other => {
                let _ = writeln!(
                    std::io::stderr(),
                    "error[E0901]: pfman-lsp does not know the argument `{other}`\n{USAGE}"
                );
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
    rt.block_on(pfman_lsp::serve(tokio::io::stdin(), tokio::io::stdout()));
    eprintln!("pfman-lsp: stopped");
    // stdin may still be open in a blocking read: leave without waiting for it
    rt.shutdown_timeout(std::time::Duration::from_millis(100));
    std::process::ExitCode::SUCCESS
}
