//! The workspace as a whole: diagnostics of files no editor has open (pulled with
//! `workspace/diagnostic`, or pushed for those with errors), `$/progress` while the
//! workspace loads, settings changed without a restart, and files changed on disk
//! re-read when the client cannot watch them.

use std::collections::{HashMap, HashSet};

use serde_json::Value;
use tower_lsp_server::jsonrpc::Result;
use tower_lsp_server::ls_types::*;

use pfman_ide::SourceFile;

use super::{Ctx, Shared, diagnostics, lock};
use crate::state::Write;

/// The settings of `initializationOptions` and of `workspace/didChangeConfiguration`
/// (there under `"pfman"`, or at the top): `"preset"` and `"set"`, as `--preset` and
/// `--set` take them. Missing keys take the defaults.
pub(super) fn config_from(opts: Option<&Value>) -> pfman_ide::Config {
    let opts = opts.map(|o| o.get("pfman").unwrap_or(o));
    let mut config = pfman_ide::Config::default();
    if let Some(name) = opts.and_then(|o| o.get("preset")).and_then(Value::as_str) {
        config.preset = name.to_string();
    }
    config.overrides = opts
        .and_then(|o| o.get("set"))
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    config
}

/// The error bound of automatic `fixed` formats the settings give (`"maxError"`,
/// there under `"pfman"` or at the top, as `--max-error` takes it: absolute, in
/// the output's units): `Ok(None)` when it is not given (or `null`), so the
/// default applies (half a step of the image's bit depth); a message for a value
/// that is not a positive finite number.
pub(super) fn max_error_from(opts: Option<&Value>) -> std::result::Result<Option<f64>, String> {
    let opts = opts.map(|o| o.get("pfman").unwrap_or(o));
    match opts.and_then(|o| o.get("maxError")) {
        None | Some(Value::Null) => Ok(None),
        Some(v) => match v.as_f64() {
            Some(e) if e.is_finite() && e > 0.0 => Ok(Some(e)),
            _ => Err(format!(
                "maxError is {v}, but the error bound of automatic fixed formats must be a \
                 positive number (absolute, in the output's units, e.g. 0.001); the default \
                 (half a step of the image's bit depth) applies"
            )),
        },
    }
}

/// Takes a new error bound for automatic formats ([`max_error_from`]), or warns
/// (stderr and `window/showMessage`) and keeps the default.
pub(super) async fn set_max_error(s: &Shared, opts: Option<&Value>, from: &str) {
    let bound = match max_error_from(opts) {
        Ok(bound) => bound,
        Err(problem) => {
            let msg = format!("pfman-lsp: {from}: {problem}");
            eprintln!("{msg}");
            s.client.show_message(MessageType::WARNING, msg).await;
            None
        }
    };
    *lock(&s.max_error) = bound;
}

/// Takes new settings: warns about the ones that name no machine, then has every
/// diagnostic computed again (pushed, or a refresh asked of a client that pulls).
pub(super) async fn set_config(s: &Shared, config: pfman_ide::Config, from: &str) {
    for problem in config.machine().1 {
        let msg = format!("pfman-lsp: {from}: {problem}");
        eprintln!("{msg}");
        s.client.show_message(MessageType::WARNING, msg).await;
    }
    *lock(&s.config) = config;
    let _ = s.dirty.send(true);
}

/// Which workspace files [`workspace_diagnostics`] reports on.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Scope {
    /// Every file: a shader the program check finds nothing in gets an empty
    /// report without its pixel-memory check (its editor pulls that when it opens
    /// it); every scene is checked.
    All,
    /// The shaders the program check finds an error in (scenes, whose check binds
    /// and compiles shaders, are left to their editors).
    WithErrors,
}

/// The diagnostics of workspace files other than the built-in prelude, each with
/// its URI; `skip` leaves some out (the open documents, when pushing). The
/// program is checked once (`pfman_hir::check`) to find the files with problems,
/// and only those get their full diagnostics, so a workspace of many clean files
/// costs one program check, not one per file.
async fn workspace_diagnostics(
    s: &Shared,
    skip: HashSet<Uri>,
    scope: Scope,
) -> Result<Vec<(Uri, Vec<Diagnostic>)>> {
    let found = s
        .read_any(None, move |ctx| {
            let prelude = pfman_hir::Db::prelude(ctx.db);
            let shaders: HashMap<SourceFile, bool> = pfman_hir::check(ctx.db, ctx.program)
                .into_iter()
                .map(|(f, ds)| {
                    let problem = match scope {
                        Scope::All => !ds.is_empty(),
                        Scope::WithErrors => {
                            ds.iter().any(|d| d.severity == pfman_diag::Severity::Error)
                        }
                    };
                    (f, problem)
                })
                .collect();
            let mut out: Vec<(Uri, Vec<Diagnostic>)> = Vec::new();
            for (&file, m) in ctx.meta.iter() {
                if Some(file) == prelude || skip.contains(&m.uri) {
                    continue;
                }
                let wanted = match shaders.get(&file) {
                    Some(&problem) => problem,
                    None => scope == Scope::All,
                };
                if wanted {
                    let one = Ctx { file, ..*ctx };
                    out.push((m.uri.clone(), diagnostics(&one, &m.uri)?));
                } else if scope == Scope::All {
                    out.push((m.uri.clone(), Vec::new()));
                }
            }
            out.sort_by(|a, b| a.0.as_str().cmp(b.0.as_str()));
            Some(out)
        })
        .await?;
    Ok(found.unwrap_or_default())
}

/// `workspace/diagnostic`: a full report for every file of the workspace, open or
/// not (an open one with the version the client sent; see [`Scope::All`]).
pub(super) async fn workspace_report(s: &Shared) -> Result<WorkspaceDiagnosticReportResult> {
    let versions: HashMap<Uri, i32> = lock(&s.docs)
        .iter()
        .map(|(u, d)| (u.clone(), d.version))
        .collect();
    let items = workspace_diagnostics(s, HashSet::new(), Scope::All)
        .await?
        .into_iter()
        .map(|(uri, items)| {
            WorkspaceDocumentDiagnosticReport::Full(WorkspaceFullDocumentDiagnosticReport {
                version: versions.get(&uri).map(|v| i64::from(*v)),
                uri,
                full_document_diagnostic_report: FullDocumentDiagnosticReport {
                    result_id: None,
                    items,
                },
            })
        })
        .collect();
    Ok(WorkspaceDiagnosticReportResult::Report(
        WorkspaceDiagnosticReport { items },
    ))
}

/// Pushes the diagnostics of closed workspace files that have an error (all of
/// that file's diagnostics), and clears those that no longer have one. `sent` is
/// what was last pushed for closed files.
pub(super) async fn push_closed(s: &Shared, sent: &mut HashMap<Uri, Vec<Diagnostic>>) {
    let open: HashSet<Uri> = lock(&s.docs).keys().cloned().collect();
    let Ok(found) = workspace_diagnostics(s, open.clone(), Scope::WithErrors).await else {
        return;
    };
    let mut now: HashMap<Uri, Vec<Diagnostic>> = found
        .into_iter()
        .filter(|(_, d)| {
            d.iter()
                .any(|d| d.severity == Some(DiagnosticSeverity::ERROR))
        })
        .collect();
    // opened since: the open document's own diagnostics replace these
    sent.retain(|u, _| !open.contains(u));
    let gone: Vec<Uri> = sent
        .keys()
        .filter(|u| !now.contains_key(*u))
        .cloned()
        .collect();
    for uri in gone {
        sent.remove(&uri);
        s.client.publish_diagnostics(uri, Vec::new(), None).await;
    }
    for (uri, diags) in now.drain() {
        if sent.get(&uri) == Some(&diags) {
            continue;
        }
        sent.insert(uri.clone(), diags.clone());
        s.client.publish_diagnostics(uri, diags, None).await;
    }
}

/// `$/progress` "Loading the workspace" until the write `target` (the loading of
/// `folders` workspace folders, queued already) is applied, for a client that takes
/// server-started progress (`window.workDoneProgress`).
pub(super) async fn report_loading(s: &Shared, target: u64, folders: usize) {
    let token = ProgressToken::String("pfman-load".into());
    let created = s
        .client
        .send_request::<request::WorkDoneProgressCreate>(WorkDoneProgressCreateParams {
            token: token.clone(),
        })
        .await;
    if let Err(e) = created {
        eprintln!("pfman-lsp: no progress token: {e}");
        return;
    }
    let ongoing = s
        .client
        .progress(token, "Loading the workspace")
        .with_message(format!(
            "reading the .pf and .rib files of {folders} folder(s)"
        ))
        .begin()
        .await;
    let mut rx = s.applied.subscribe();
    let _ = rx.wait_for(|v| *v >= target).await;
    let n = lock(&s.analysis).on_disk.len();
    ongoing
        .finish_with_message(format!("{n} file(s) loaded"))
        .await;
}

/// For clients that cannot watch files (no dynamic registration of
/// `workspace/didChangeWatchedFiles`): on `didSave` and `didOpen` the workspace
/// folders are read again, so files changed, added or deleted outside the editor
/// are seen.
pub(super) fn rescan_unwatched(s: &Shared) {
    if s.watch_dynamic.load(std::sync::atomic::Ordering::SeqCst) {
        return;
    }
    let roots = lock(&s.roots).clone();
    if !roots.is_empty() {
        s.queue(Write::Rescan(roots));
    }
}

#[cfg(test)]
mod tests {
    use super::max_error_from;
    use serde_json::json;

    #[test]
    fn max_error_is_a_positive_bound_under_pfman_or_at_the_top() {
        assert_eq!(max_error_from(None), Ok(None));
        assert_eq!(max_error_from(Some(&json!({"preset": "pxpl5"}))), Ok(None));
        assert_eq!(max_error_from(Some(&json!({"maxError": null}))), Ok(None));
        assert_eq!(
            max_error_from(Some(&json!({"maxError": 0.001}))),
            Ok(Some(0.001))
        );
        assert_eq!(
            max_error_from(Some(&json!({"pfman": {"maxError": 2}}))),
            Ok(Some(2.0))
        );
        for bad in [
            json!(0),
            json!(-1e-3),
            json!("0.01"),
            json!([0.1]),
            json!(true),
        ] {
            let e = max_error_from(Some(&json!({"maxError": bad}))).unwrap_err();
            assert!(e.contains(&bad.to_string()), "{e}");
            assert!(e.contains("positive number"), "{e}");
        }
    }
}
