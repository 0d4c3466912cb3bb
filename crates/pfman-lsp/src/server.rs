//! The LSP protocol layer: capabilities, the ordered write queue, reads on
//! snapshots, diagnostics (pull or push, never both) and every request, each one a
//! thin conversion around a `pfman_ide` function.

use std::collections::{HashMap, HashSet};
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use pfman_diag::Severity;
use pfman_ide::{Database, Program, SourceFile, TextRange, TextSize};
use salsa::Database as _;
use tokio::sync::{mpsc, watch};
use tower_lsp_server::jsonrpc::{Error, ErrorCode, Result};
use tower_lsp_server::ls_types::*;
use tower_lsp_server::{Client, LanguageServer};

use crate::convert::{Encoding, Lines, apply_change, code_link};
use crate::state::{Analysis, Doc, FileMeta, Write};

mod workspace;

const CONTENT_MODIFIED: i64 = -32801;
/// Quiet time before pushed diagnostics are computed: adaptive, about what
/// computing them took lately (a burst of keystrokes faster than that is
/// coalesced; a single edit waits little), between these bounds.
const DEBOUNCE_MIN: Duration = Duration::from_millis(2);
const DEBOUNCE_MAX: Duration = Duration::from_millis(40);

/// The debounce: a running mean of what pushing diagnostics took.
struct Debounce {
    mean: Duration,
}

impl Debounce {
    fn new() -> Debounce {
        Debounce {
            mean: Duration::from_millis(10),
        }
    }

    fn quiet(&self) -> Duration {
        self.mean.clamp(DEBOUNCE_MIN, DEBOUNCE_MAX)
    }

    /// Takes in what one round of diagnostics took.
    fn took(&mut self, d: Duration) {
        self.mean = (self.mean * 3 + d.min(DEBOUNCE_MAX * 4)) / 4;
    }
}

/// Cancels a snapshot's queries when the request's future is dropped
/// (`$/cancelRequest`, or a client gone).
struct CancelOnDrop(Arc<OnceLock<salsa::CancellationToken>>);
impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        if let Some(t) = self.0.get() {
            t.cancel();
        }
    }
}

/// What a request's closure sees.
pub struct Ctx<'a> {
    pub db: &'a Database,
    pub program: Program,
    pub file: SourceFile,
    pub meta: &'a HashMap<SourceFile, FileMeta>,
    pub enc: Encoding,
    /// Whether diagnostic messages start with their code (see `Shared`).
    pub code_in_message: bool,
    /// How files are checked: the machine shaders must fit (E0601).
    pub config: &'a pfman_ide::Config,
    /// Where the docs folder is published (`docsUrl`): diagnostic codes link
    /// into its diagnostics.md; without it they link nowhere.
    pub docs_url: Option<&'a str>,
}

impl Ctx<'_> {
    pub fn lines(&self, f: SourceFile) -> Option<Lines<'_>> {
        let m = self.meta.get(&f)?;
        Some(Lines {
            text: &m.text,
            index: &m.index,
            enc: self.enc,
        })
    }
    pub fn uri(&self, f: SourceFile) -> Option<Uri> {
        self.meta.get(&f).map(|m| m.uri.clone())
    }
    pub fn location(&self, f: SourceFile, r: TextRange) -> Option<Location> {
        Some(Location::new(self.uri(f)?, self.lines(f)?.range(r)))
    }
}

pub struct Shared {
    pub client: Client,
    pub docs: Mutex<HashMap<Uri, Doc>>,
    pub analysis: Arc<Mutex<Analysis>>,
    pub enc: Mutex<Encoding>,
    pub pull: AtomicBool,
    /// Sequence number of the last write queued / applied.
    pub queued: AtomicU64,
    pub applied: watch::Sender<u64>,
    pub writes: mpsc::UnboundedSender<(u64, Write)>,
    /// After each applied batch: whether it changed files other than the open
    /// documents' own text (disk files, a close).
    pub dirty: mpsc::UnboundedSender<bool>,
    /// The client pulls and accepts `workspace/diagnostic/refresh`.
    pub refresh: AtomicBool,
    pub roots: Mutex<Vec<std::path::PathBuf>>,
    pub watch_dynamic: AtomicBool,
    /// The client does not advertise `codeDescriptionSupport` for diagnostics, so
    /// it likely shows only the message (Neovim's float, eglot): the code then
    /// leads the message. Clients that link codes (VS Code) show the code
    /// themselves and get the bare message.
    pub code_in_message: AtomicBool,
    /// How files are checked (the machine preset for the pixel-memory check):
    /// `initializationOptions`' `"preset"` (`pixelflow` unless the client names
    /// another) and `"set"` (the preset's figures, as `--set` does).
    pub config: Mutex<pfman_ide::Config>,
    /// `initializationOptions`' `"docsUrl"`: the URL of the docs folder.
    pub docs_url: Mutex<Option<String>>,
    /// `"maxError"` of `initializationOptions` or `didChangeConfiguration`: the
    /// error bound of automatic `fixed` formats (absolute); `None`: the default.
    pub max_error: Mutex<Option<f64>>,
    /// The client inserts snippets (`completionItem.snippetSupport`); otherwise
    /// completion inserts plain text.
    pub snippets: AtomicBool,
    /// The client resolves completion items' documentation
    /// (`completionItem.resolveSupport` lists it): the list leaves it out and
    /// `completionItem/resolve` gives it.
    pub resolve_docs: AtomicBool,
    /// The client takes server-started `$/progress` (`window.workDoneProgress`).
    pub progress: AtomicBool,
}

pub struct Backend {
    pub s: Arc<Shared>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

fn content_modified() -> Error {
    Error {
        code: ErrorCode::ServerError(CONTENT_MODIFIED),
        message: "content modified".into(),
        data: None,
    }
}

impl Backend {
    pub fn new(client: Client) -> Backend {
        let (applied, _) = watch::channel(0u64);
        let (wtx, wrx) = mpsc::unbounded_channel();
        let (dtx, drx) = mpsc::unbounded_channel();
        let s = Arc::new(Shared {
            client,
            docs: Mutex::new(HashMap::new()),
            analysis: Arc::new(Mutex::new(Analysis::default())),
            enc: Mutex::new(Encoding::Utf16),
            pull: AtomicBool::new(false),
            queued: AtomicU64::new(0),
            applied,
            writes: wtx,
            dirty: dtx,
            roots: Mutex::new(Vec::new()),
            watch_dynamic: AtomicBool::new(false),
            code_in_message: AtomicBool::new(true),
            refresh: AtomicBool::new(false),
            config: Mutex::new(pfman_ide::Config::default()),
            docs_url: Mutex::new(None),
            max_error: Mutex::new(None),
            snippets: AtomicBool::new(false),
            resolve_docs: AtomicBool::new(false),
            progress: AtomicBool::new(false),
        });
        tokio::spawn(writer(s.clone(), wrx));
        tokio::spawn(pusher(s.clone(), drx));
        Backend { s }
    }
}

impl Shared {
    /// Queues a write; returns synchronously (call it before any `.await`).
    /// Returns the write's sequence number.
    fn queue(&self, w: Write) -> u64 {
        let seq = self.queued.fetch_add(1, Ordering::SeqCst) + 1;
        if self.writes.send((seq, w)).is_err() {
            eprintln!("pfman-lsp: the writer has stopped; change dropped");
        }
        seq
    }

    /// Tells the user when the text of `uri` came with bytes that are not UTF-8
    /// (replaced, see `crate::repair`), instead of dropping the change.
    async fn warn_if_repaired(&self, uri: &Uri) {
        if crate::repair::take_repaired() == 0 {
            return;
        }
        let msg = format!(
            "pfman-lsp: the editor sent text for {} that is not valid UTF-8: each invalid byte sequence became U+FFFD (\u{FFFD}) instead of the change being dropped; if the file shows other characters there, save it as UTF-8 and reopen it so that the server has the same text",
            uri.as_str()
        );
        eprintln!("{msg}");
        self.client.show_message(MessageType::WARNING, msg).await;
    }

    fn enc(&self) -> Encoding {
        *lock(&self.enc)
    }

    /// Runs `f` on a snapshot that includes every write queued before the call.
    /// A scene (`.rib`) gets no answer: diagnostics, goto definition, hover and
    /// completion answer it themselves ([`Shared::read_any`]), nothing else does.
    async fn read<T, F>(&self, uri: Option<&Uri>, f: F) -> Result<Option<T>>
    where
        T: Send + 'static,
        F: FnOnce(&Ctx<'_>) -> Option<T> + Send + 'static,
    {
        if uri.is_some_and(crate::state::is_scene) {
            return Ok(None);
        }
        self.read_any(uri, f).await
    }

    /// [`Shared::read`] for shaders and scenes alike.
    async fn read_any<T, F>(&self, uri: Option<&Uri>, f: F) -> Result<Option<T>>
    where
        T: Send + 'static,
        F: FnOnce(&Ctx<'_>) -> Option<T> + Send + 'static,
    {
        let target = self.queued.load(Ordering::SeqCst);
        let mut rx = self.applied.subscribe();
        if rx.wait_for(|v| *v >= target).await.is_err() {
            return Err(Error::internal_error());
        }
        let analysis = self.analysis.clone();
        let enc = self.enc();
        let code_in_message = self.code_in_message.load(Ordering::SeqCst);
        let config = lock(&self.config).clone();
        let docs_url = lock(&self.docs_url).clone();
        let uri = uri.cloned();
        let slot = Arc::new(OnceLock::new());
        let _guard = CancelOnDrop(slot.clone());
        let joined = tokio::task::spawn_blocking(move || {
            let (db, program, file, meta) = {
                let a = lock(&analysis);
                let file = match &uri {
                    Some(u) => match a.files.get(u) {
                        Some(f) => Some(*f),
                        None => return Ok(None),
                    },
                    None => None,
                };
                // a document that is no file of the workspace (`untitled:`) is
                // checked alone
                let program = uri.as_ref().map_or(a.program, |u| a.program_of(u));
                (a.db.clone(), program, file, a.meta.clone())
            };
            let _ = slot.set(db.cancellation_token());
            let file = match file {
                Some(f) => f,
                None => match program.files(&db).first().copied() {
                    Some(f) => f,
                    None => return Ok(None),
                },
            };
            salsa::Cancelled::catch(AssertUnwindSafe(|| {
                let ctx = Ctx {
                    db: &db,
                    program,
                    file,
                    meta: &meta,
                    enc,
                    code_in_message,
                    config: &config,
                    docs_url: docs_url.as_deref(),
                };
                f(&ctx)
            }))
        })
        .await;
        match joined {
            Ok(Ok(v)) => Ok(v),
            Ok(Err(_cancelled)) => Err(content_modified()),
            Err(e) => {
                eprintln!("pfman-lsp: a request failed: {e}");
                Err(Error::internal_error())
            }
        }
    }
}

impl Shared {
    /// Document (`range: None`) or range formatting: `pfman_ide::format::format`'s
    /// edits in the negotiated encoding. A file with syntax errors is not formatted:
    /// the answer is a RequestFailed error naming the first one (rustfmt's way).
    async fn format(&self, uri: &Uri, range: Option<Range>) -> Result<Option<Vec<TextEdit>>> {
        let r = self
            .read(Some(uri), move |ctx| {
                let lines = ctx.lines(ctx.file)?;
                let range = range.map(|r| lines.text_range(r));
                Some(
                    pfman_ide::format::format(ctx.db, ctx.file, range).map(|edits| {
                        edits
                            .into_iter()
                            .map(|e| TextEdit {
                                range: lines.range(e.range),
                                new_text: e.new_text,
                            })
                            .collect::<Vec<_>>()
                    }),
                )
            })
            .await?;
        match r {
            Some(Ok(edits)) => Ok(Some(edits)),
            Some(Err(errors)) => Err(Error {
                code: ErrorCode::ServerError(REQUEST_FAILED),
                message: pfman_ide::format::not_formatted_message(&errors).into(),
                data: None,
            }),
            None => Ok(None),
        }
    }
}

/// LSP's RequestFailed: a valid request the server could not carry out.
const REQUEST_FAILED: i64 = -32803;

/// The one writer: applies writes in order, on a blocking thread.
async fn writer(s: Arc<Shared>, mut rx: mpsc::UnboundedReceiver<(u64, Write)>) {
    while let Some(first) = rx.recv().await {
        let mut batch = vec![first];
        while let Ok(more) = rx.try_recv() {
            batch.push(more);
        }
        let last = batch.last().map_or(0, |(seq, _)| *seq);
        let beyond_open = batch.iter().any(|(_, w)| !matches!(w, Write::Sync(_)));
        let s2 = s.clone();
        let done = tokio::task::spawn_blocking(move || {
            let mut a = lock(&s2.analysis);
            for (_, w) in batch {
                let texts = |u: &Uri| lock(&s2.docs).get(u).map(|d| d.text.clone());
                a.apply(w, &texts);
            }
        })
        .await;
        if let Err(e) = done {
            eprintln!("pfman-lsp: applying a change failed: {e}");
        }
        s.applied.send_replace(last);
        let _ = s.dirty.send(beyond_open);
    }
}

/// Push diagnostics (when the client does not pull): debounced, for the latest
/// version of every open document.
async fn pusher(s: Arc<Shared>, mut rx: mpsc::UnboundedReceiver<bool>) {
    // what was last published per document: its version and diagnostics
    let mut last_sent: HashMap<Uri, (i32, Vec<Diagnostic>)> = HashMap::new();
    // what was last published for closed workspace files with errors
    let mut closed_sent: HashMap<Uri, Vec<Diagnostic>> = HashMap::new();
    let mut debounce = Debounce::new();
    while let Some(first) = rx.recv().await {
        let mut beyond_open = first;
        // wait for a quiet moment
        loop {
            match tokio::time::timeout(debounce.quiet(), rx.recv()).await {
                Ok(Some(b)) => beyond_open |= b,
                Ok(None) => return,
                Err(_) => break,
            }
        }
        if s.pull.load(Ordering::SeqCst) {
            // the client pulls for the document it edits; other open documents
            // (prototypes, definitions elsewhere) may have changed too
            let open = lock(&s.docs).len();
            if s.refresh.load(Ordering::SeqCst)
                && (beyond_open || open > 1)
                && let Err(e) = s.client.workspace_diagnostic_refresh().await
            {
                eprintln!("pfman-lsp: workspace/diagnostic/refresh failed: {e}");
            }
            continue;
        }
        let open: Vec<(Uri, i32)> = lock(&s.docs)
            .iter()
            .map(|(u, d)| (u.clone(), d.version))
            .collect();
        // closed documents: clear once
        let open_set: HashSet<&Uri> = open.iter().map(|(u, _)| u).collect();
        let closed: Vec<Uri> = last_sent
            .keys()
            .filter(|u| !open_set.contains(u))
            .cloned()
            .collect();
        for u in closed {
            last_sent.remove(&u);
            s.client.publish_diagnostics(u, Vec::new(), None).await;
        }
        for (uri, version) in open {
            let u2 = uri.clone();
            let started = std::time::Instant::now();
            let res = s
                .read_any(Some(&uri), move |ctx| diagnostics(ctx, &u2))
                .await;
            debounce.took(started.elapsed());
            let Ok(Some(diags)) = res else { continue };
            // only for the latest version
            let current = lock(&s.docs).get(&uri).map(|d| d.version);
            if current != Some(version) {
                continue;
            }
            // a new version is always answered (clients wait for diagnostics of
            // the version they sent); the same version only when they changed
            // (another file's edit can change them)
            if last_sent
                .get(&uri)
                .is_some_and(|(v, d)| *v == version && *d == diags)
            {
                continue;
            }
            last_sent.insert(uri.clone(), (version, diags.clone()));
            s.client
                .publish_diagnostics(uri, diags, Some(version))
                .await;
        }
        // closed files: when files other than the open documents' texts changed
        // (the workspace loaded, a file on disk, a close, new settings), not on
        // every keystroke, so that an edit costs the same in a large workspace
        if beyond_open {
            workspace::push_closed(&s, &mut closed_sent).await;
        }
    }
}

fn diagnostics(ctx: &Ctx<'_>, _uri: &Uri) -> Option<Vec<Diagnostic>> {
    let mut reg = pfman_ide::FileRegistry::new();
    let found = pfman_ide::diagnostics(ctx.db, ctx.program, ctx.file, ctx.config, &mut reg);
    let own = reg.id(ctx.file);
    let lines = ctx.lines(ctx.file)?;
    // a scene's diagnostics can point into the shaders it binds (read from disk):
    // their lines and URIs come from the registry's texts and names
    let mut other: HashMap<pfman_diag::FileId, Option<(Uri, pfman_diag::LineTable)>> =
        HashMap::new();
    let mut location = |span: &pfman_diag::Span| -> Option<Location> {
        let range = TextRange::new(
            TextSize::try_from(span.range.start).ok()?,
            TextSize::try_from(span.range.end).ok()?,
        );
        if let Some(f) = reg.source(span.file) {
            return ctx.location(f, range);
        }
        let (uri, index) = other
            .entry(span.file)
            .or_insert_with(|| {
                let name = reg.files().name(span.file)?;
                let text = reg.files().text(span.file)?;
                // a file on disk (the standard shaders, `<builtin>/…`, are none)
                let path = std::path::absolute(name).ok().filter(|p| p.is_file())?;
                Some((Uri::from_file_path(path)?, pfman_diag::LineTable::new(text)))
            })
            .as_ref()?;
        let l = Lines {
            text: reg.files().text(span.file)?,
            index,
            enc: ctx.enc,
        };
        Some(Location::new(uri.clone(), l.range(range)))
    };
    let mut out = Vec::new();
    for d in &found {
        // this document's own diagnostics at their place; those about no place,
        // and a scene's about another file (an error in a shader it binds), at
        // its start, the first related location saying where they are
        let mut related: Vec<DiagnosticRelatedInformation> = Vec::new();
        let range = match &d.primary {
            Some(s) if Some(s.file) == own => TextRange::new(
                TextSize::try_from(s.range.start).ok()?,
                TextSize::try_from(s.range.end).ok()?,
            ),
            Some(s) => {
                if let Some(at) = location(s) {
                    related.push(DiagnosticRelatedInformation {
                        location: at,
                        message: if d.primary_label.is_empty() {
                            "here".into()
                        } else {
                            d.primary_label.clone()
                        },
                    });
                }
                TextRange::default()
            }
            None => TextRange::default(),
        };
        related.extend(d.labels.iter().filter_map(|l| {
            Some(DiagnosticRelatedInformation {
                location: location(&l.span)?,
                message: l.message.clone(),
            })
        }));
        let message = message_text(d);
        out.push(Diagnostic {
            range: lines.range(range),
            severity: Some(match d.severity {
                Severity::Error => DiagnosticSeverity::ERROR,
                Severity::Warning => DiagnosticSeverity::WARNING,
                Severity::Note => DiagnosticSeverity::INFORMATION,
            }),
            code: Some(NumberOrString::String(d.code.clone())),
            code_description: ctx
                .docs_url
                .and_then(|docs| code_link(docs, &d.code).parse().ok())
                .map(|href| CodeDescription { href }),
            source: Some("pfman".into()),
            message: if ctx.code_in_message {
                format!("{}: {message}", d.code)
            } else {
                message
            },
            related_information: if related.is_empty() {
                None
            } else {
                Some(related)
            },
            tags: None,
            data: None,
        });
    }
    Some(out)
}

/// A diagnostic's message as the editor shows it: the message, the primary
/// label when it says more, then each note and the help on lines of their own.
pub fn message_text(d: &pfman_diag::Diagnostic) -> String {
    let mut message = d.message.clone();
    if !d.primary_label.is_empty() && d.primary_label != d.message {
        message.push_str(&format!(" ({})", d.primary_label));
    }
    for n in &d.notes {
        message.push_str(&format!("\nnote: {n}"));
    }
    if let Some(h) = &d.help {
        message.push_str(&format!("\nhelp: {h}"));
    }
    message
}

/// The locations of navigation targets, or `None` when there are none.
fn goto_response(
    ctx: &Ctx<'_>,
    targets: Vec<pfman_ide::NavTarget>,
) -> Option<GotoDefinitionResponse> {
    let locs: Vec<Location> = targets
        .into_iter()
        .filter_map(|t| ctx.location(t.file, t.focus_range))
        .collect();
    (!locs.is_empty()).then_some(GotoDefinitionResponse::Array(locs))
}

/// Where a shader a scene names is: its file, or for a standard shader a copy
/// written to the server's temporary folder.
fn shader_location(enc: Encoding, place: &pfman_ide::scene::ShaderPlace) -> Option<Location> {
    let path = if place.is_builtin() {
        let name = place
            .path
            .strip_prefix(pfman_hir::sources::BUILTIN_PREFIX)
            .unwrap_or(&place.path);
        crate::state::write_builtin(&format!("standard/{name}"), &place.text)?
    } else {
        std::path::absolute(&place.path).ok()?
    };
    let index = pfman_diag::LineTable::new(&place.text);
    let lines = Lines {
        text: &place.text,
        index: &index,
        enc,
    };
    Some(Location::new(
        Uri::from_file_path(path)?,
        lines.range(place.focus_range),
    ))
}

/// A shader's rename in the scenes of the workspace that bind it.
fn scene_renames(ctx: &Ctx<'_>, offset: TextSize, new_name: &str) -> Vec<pfman_ide::nav::TextEdit> {
    let Some((old, files)) = pfman_ide::nav::shader_at(ctx.db, ctx.program, ctx.file, offset)
    else {
        return Vec::new();
    };
    if old == new_name {
        return Vec::new();
    }
    let scenes: Vec<SourceFile> = ctx
        .meta
        .iter()
        .filter(|(_, m)| is_scene_uri(&m.uri))
        .map(|(f, _)| *f)
        .collect();
    let uris: Vec<Uri> = files.iter().filter_map(|f| ctx.uri(*f)).collect();
    let is_renamed = |path: &str| {
        std::path::absolute(path)
            .ok()
            .and_then(Uri::from_file_path)
            .is_some_and(|u| uris.contains(&u))
    };
    pfman_ide::scene::rename_in_scenes(ctx.db, &scenes, &old, new_name, &is_renamed)
}

fn call_item(ctx: &Ctx<'_>, it: pfman_ide::calls::CallItem) -> Option<CallHierarchyItem> {
    let lines = ctx.lines(it.file)?;
    Some(CallHierarchyItem {
        name: it.name,
        kind: if it.is_shader {
            SymbolKind::METHOD
        } else {
            SymbolKind::FUNCTION
        },
        tags: None,
        detail: Some(it.detail),
        uri: ctx.uri(it.file)?,
        range: lines.range(it.full_range),
        selection_range: lines.range(it.focus_range),
        data: None,
    })
}

/// The overload a client's call hierarchy item stands for (it is found again
/// from its place: the function named at its selection range).
fn item_back(ctx: &Ctx<'_>, it: &CallHierarchyItem) -> Option<pfman_ide::calls::CallItem> {
    let lines = ctx.lines(ctx.file)?;
    let o = lines.offset(it.selection_range.start);
    pfman_ide::calls::prepare(ctx.db, ctx.program, ctx.file, o)
}

/// The completions at `offset` of a shader or a scene.
fn completions_at(
    ctx: &Ctx<'_>,
    scene: bool,
    offset: TextSize,
) -> Vec<pfman_ide::completion::CompletionItem> {
    if scene {
        pfman_ide::scene::completions(ctx.db, ctx.file, offset)
    } else {
        pfman_ide::completion::completions(ctx.db, ctx.program, ctx.file, offset)
    }
}

fn is_scene_uri(uri: &Uri) -> bool {
    crate::state::is_scene(uri)
}

fn text_pos(p: &TextDocumentPositionParams) -> (Uri, Position) {
    (p.text_document.uri.clone(), p.position)
}

fn markdown(value: String) -> HoverContents {
    HoverContents::Markup(MarkupContent {
        kind: MarkupKind::Markdown,
        value,
    })
}

fn semantic_legend() -> SemanticTokensLegend {
    SemanticTokensLegend {
        token_types: pfman_ide::tokens::TOKEN_TYPES
            .iter()
            .map(|t| SemanticTokenType::new(t))
            .collect(),
        token_modifiers: pfman_ide::tokens::TOKEN_MODIFIERS
            .iter()
            .map(|t| SemanticTokenModifier::new(t))
            .collect(),
    }
}

fn symbol_kind(k: pfman_ide::symbols::SymbolKind) -> SymbolKind {
    use pfman_ide::symbols::SymbolKind as K;
    match k {
        K::Function => SymbolKind::FUNCTION,
        K::Shader => SymbolKind::METHOD,
        K::Typedef => SymbolKind::TYPE_PARAMETER,
        K::Constant => SymbolKind::CONSTANT,
        K::Parameter | K::Local => SymbolKind::VARIABLE,
    }
}

#[allow(deprecated)]
fn doc_symbol(lines: &Lines<'_>, s: pfman_ide::symbols::Symbol) -> DocumentSymbol {
    DocumentSymbol {
        name: s.name,
        detail: Some(s.detail).filter(|d| !d.is_empty()),
        kind: symbol_kind(s.kind),
        tags: None,
        deprecated: None,
        range: lines.range(s.full_range),
        selection_range: lines.range(s.focus_range),
        children: Some(
            s.children
                .into_iter()
                .map(|c| doc_symbol(lines, c))
                .collect(),
        ),
    }
}

fn edits_to_workspace(
    ctx: &Ctx<'_>,
    edits: Vec<pfman_ide::nav::TextEdit>,
) -> Option<WorkspaceEdit> {
    let mut changes: HashMap<Uri, Vec<TextEdit>> = HashMap::new();
    for e in edits {
        let uri = ctx.uri(e.file)?;
        let range = ctx.lines(e.file)?.range(e.range);
        changes.entry(uri).or_default().push(TextEdit {
            range,
            new_text: e.new_text,
        });
    }
    Some(WorkspaceEdit {
        changes: Some(changes),
        document_changes: None,
        change_annotations: None,
    })
}

/// The environment variable that enables `pfman/debugPanic` (for the tests).
pub const DEBUG_PANIC_ENV: &str = "PFMAN_LSP_DEBUG_PANIC";

impl Backend {
    /// `pfman/debugPanic`: a request whose analysis panics, to test that a panic in
    /// one request is caught, logged and answered with an internal error. Only
    /// answered when `PFMAN_LSP_DEBUG_PANIC=1`; otherwise it is an unknown method.
    pub async fn debug_panic(&self, _: serde_json::Value) -> Result<Option<()>> {
        if std::env::var(DEBUG_PANIC_ENV).as_deref() != Ok("1") {
            return Err(Error::method_not_found());
        }
        self.s
            .read(None, |_| -> Option<()> {
                panic!("pfman/debugPanic was asked to panic")
            })
            .await
    }
}

impl LanguageServer for Backend {
    async fn initialize(&self, p: InitializeParams) -> Result<InitializeResult> {
        let caps = &p.capabilities;
        let offered = caps
            .general
            .as_ref()
            .and_then(|g| g.position_encodings.clone())
            .unwrap_or_default();
        let enc = if offered.contains(&PositionEncodingKind::UTF8) {
            Encoding::Utf8
        } else {
            Encoding::Utf16
        };
        *lock(&self.s.enc) = enc;
        let pull = caps
            .text_document
            .as_ref()
            .is_some_and(|t| t.diagnostic.is_some());
        self.s.pull.store(pull, Ordering::SeqCst);
        let refresh = caps
            .workspace
            .as_ref()
            .and_then(|w| w.diagnostics.as_ref())
            .and_then(|d| d.refresh_support)
            .unwrap_or(false);
        self.s.refresh.store(pull && refresh, Ordering::SeqCst);
        let dynamic = caps
            .workspace
            .as_ref()
            .and_then(|w| w.did_change_watched_files.as_ref())
            .and_then(|d| d.dynamic_registration)
            .unwrap_or(false);
        self.s.watch_dynamic.store(dynamic, Ordering::SeqCst);
        let links_codes = caps
            .text_document
            .as_ref()
            .and_then(|t| t.publish_diagnostics.as_ref())
            .and_then(|d| d.code_description_support)
            .unwrap_or(false);
        self.s.code_in_message.store(!links_codes, Ordering::SeqCst);
        let progress = caps
            .window
            .as_ref()
            .and_then(|w| w.work_done_progress)
            .unwrap_or(false);
        self.s.progress.store(progress, Ordering::SeqCst);
        // `initializationOptions: { "preset": "pxpl5", "set": ["mem_bits=4096", …] }`
        // picks the machine and overrides its figures, as `--preset` and `--set` do
        let config = workspace::config_from(p.initialization_options.as_ref());
        for problem in config.machine().1 {
            let msg = format!("pfman-lsp: initializationOptions: {problem}");
            eprintln!("{msg}");
            self.s.client.show_message(MessageType::WARNING, msg).await;
        }
        *lock(&self.s.config) = config;
        // `"maxError": 0.001`: the error bound of automatic formats
        let opts = p.initialization_options.as_ref();
        workspace::set_max_error(&self.s, opts, "initializationOptions").await;
        // `"docsUrl": "https://…/docs"`: where docs/diagnostics.md is published
        *lock(&self.s.docs_url) = p
            .initialization_options
            .as_ref()
            .and_then(|o| o.get("docsUrl"))
            .and_then(|v| v.as_str())
            .filter(|u| u.parse::<Uri>().is_ok())
            .map(str::to_string);
        let snippets = caps
            .text_document
            .as_ref()
            .and_then(|t| t.completion.as_ref())
            .and_then(|c| c.completion_item.as_ref())
            .and_then(|i| i.snippet_support)
            .unwrap_or(false);
        self.s.snippets.store(snippets, Ordering::SeqCst);
        let resolve_docs = caps
            .text_document
            .as_ref()
            .and_then(|t| t.completion.as_ref())
            .and_then(|c| c.completion_item.as_ref())
            .and_then(|i| i.resolve_support.as_ref())
            .is_some_and(|r| r.properties.iter().any(|p| p == "documentation"));
        self.s.resolve_docs.store(resolve_docs, Ordering::SeqCst);
        let mut roots = Vec::new();
        for f in p.workspace_folders.iter().flatten() {
            if let Some(path) = f.uri.to_file_path() {
                roots.push(path.into_owned());
            }
        }
        #[allow(deprecated)]
        if roots.is_empty()
            && let Some(path) = p.root_uri.as_ref().and_then(|u| u.to_file_path())
        {
            roots.push(path.into_owned());
        }
        *lock(&self.s.roots) = roots;
        eprintln!(
            "pfman-lsp: initialize (encoding {enc:?}, {} diagnostics)",
            if pull { "pull" } else { "push" }
        );
        Ok(InitializeResult {
            server_info: Some(ServerInfo {
                name: "pfman-lsp".into(),
                version: Some(env!("CARGO_PKG_VERSION").into()),
            }),
            capabilities: ServerCapabilities {
                position_encoding: Some(match enc {
                    Encoding::Utf8 => PositionEncodingKind::UTF8,
                    Encoding::Utf16 => PositionEncodingKind::UTF16,
                }),
                text_document_sync: Some(TextDocumentSyncCapability::Options(
                    TextDocumentSyncOptions {
                        open_close: Some(true),
                        change: Some(TextDocumentSyncKind::INCREMENTAL),
                        save: Some(TextDocumentSyncSaveOptions::Supported(true)),
                        ..Default::default()
                    },
                )),
                hover_provider: Some(HoverProviderCapability::Simple(true)),
                definition_provider: Some(OneOf::Left(true)),
                type_definition_provider: Some(TypeDefinitionProviderCapability::Simple(true)),
                declaration_provider: Some(DeclarationCapability::Simple(true)),
                references_provider: Some(OneOf::Left(true)),
                document_highlight_provider: Some(OneOf::Left(true)),
                rename_provider: Some(OneOf::Right(RenameOptions {
                    prepare_provider: Some(true),
                    work_done_progress_options: Default::default(),
                })),
                completion_provider: Some(CompletionOptions {
                    trigger_characters: Some(vec!["_".into(), "\"".into()]),
                    resolve_provider: Some(resolve_docs),
                    ..Default::default()
                }),
                signature_help_provider: Some(SignatureHelpOptions {
                    trigger_characters: Some(vec!["(".into(), ",".into()]),
                    retrigger_characters: None,
                    work_done_progress_options: Default::default(),
                }),
                document_symbol_provider: Some(OneOf::Left(true)),
                workspace_symbol_provider: Some(OneOf::Left(true)),
                folding_range_provider: Some(FoldingRangeProviderCapability::Simple(true)),
                selection_range_provider: Some(SelectionRangeProviderCapability::Simple(true)),
                semantic_tokens_provider: Some(
                    SemanticTokensServerCapabilities::SemanticTokensOptions(
                        SemanticTokensOptions {
                            legend: semantic_legend(),
                            full: Some(SemanticTokensFullOptions::Bool(true)),
                            range: None,
                            work_done_progress_options: Default::default(),
                        },
                    ),
                ),
                inlay_hint_provider: Some(OneOf::Left(true)),
                code_action_provider: Some(CodeActionProviderCapability::Simple(true)),
                call_hierarchy_provider: Some(CallHierarchyServerCapability::Simple(true)),
                document_formatting_provider: Some(OneOf::Left(true)),
                document_range_formatting_provider: Some(OneOf::Left(true)),
                diagnostic_provider: if pull {
                    Some(DiagnosticServerCapabilities::Options(DiagnosticOptions {
                        identifier: Some("pfman".into()),
                        inter_file_dependencies: true,
                        workspace_diagnostics: true,
                        work_done_progress_options: Default::default(),
                    }))
                } else {
                    None
                },
                ..Default::default()
            },
            offset_encoding: None,
        })
    }

    async fn initialized(&self, _: InitializedParams) {
        let roots = lock(&self.s.roots).clone();
        if !roots.is_empty() {
            let folders = roots.len();
            let target = self.s.queue(Write::LoadRoots(roots));
            if self.s.progress.load(Ordering::SeqCst) {
                let s = self.s.clone();
                tokio::spawn(async move { workspace::report_loading(&s, target, folders).await });
            }
        }
        if self.s.watch_dynamic.load(Ordering::SeqCst) {
            let opts = DidChangeWatchedFilesRegistrationOptions {
                watchers: ["**/*.pf", "**/*.rib"]
                    .into_iter()
                    .map(|g| FileSystemWatcher {
                        glob_pattern: GlobPattern::String(g.into()),
                        kind: None,
                    })
                    .collect(),
            };
            let reg = Registration {
                id: "pfman-watch".into(),
                method: "workspace/didChangeWatchedFiles".into(),
                register_options: serde_json::to_value(opts).ok(),
            };
            if let Err(e) = self.s.client.register_capability(vec![reg]).await {
                eprintln!("pfman-lsp: could not register file watching: {e}");
            }
        }
    }

    async fn shutdown(&self) -> Result<()> {
        eprintln!("pfman-lsp: shutdown");
        Ok(())
    }

    async fn did_open(&self, p: DidOpenTextDocumentParams) {
        let d = p.text_document;
        lock(&self.s.docs).insert(
            d.uri.clone(),
            Doc {
                text: d.text,
                version: d.version,
            },
        );
        self.s.queue(Write::Sync(d.uri.clone()));
        self.s.warn_if_repaired(&d.uri).await;
        workspace::rescan_unwatched(&self.s);
    }

    async fn did_save(&self, _: DidSaveTextDocumentParams) {
        workspace::rescan_unwatched(&self.s);
    }

    async fn did_change_configuration(&self, p: DidChangeConfigurationParams) {
        let config = workspace::config_from(Some(&p.settings));
        let from = "workspace/didChangeConfiguration";
        workspace::set_max_error(&self.s, Some(&p.settings), from).await;
        workspace::set_config(&self.s, config, from).await;
    }

    async fn workspace_diagnostic(
        &self,
        _: WorkspaceDiagnosticParams,
    ) -> Result<WorkspaceDiagnosticReportResult> {
        workspace::workspace_report(&self.s).await
    }

    async fn did_change(&self, p: DidChangeTextDocumentParams) {
        // applied here, before any await: notifications are handled concurrently
        let uri = p.text_document.uri;
        let version = p.text_document.version;
        let enc = self.s.enc();
        {
            let mut docs = lock(&self.s.docs);
            let Some(doc) = docs.get_mut(&uri) else {
                eprintln!(
                    "pfman-lsp: didChange for a document that is not open: {}",
                    uri.as_str()
                );
                return;
            };
            if version <= doc.version {
                eprintln!(
                    "pfman-lsp: stale didChange (version {version} ≤ {}) ignored",
                    doc.version
                );
                return;
            }
            for c in p.content_changes {
                apply_change(&mut doc.text, enc, c.range, &c.text);
            }
            doc.version = version;
        }
        self.s.queue(Write::Sync(uri.clone()));
        self.s.warn_if_repaired(&uri).await;
    }

    async fn did_close(&self, p: DidCloseTextDocumentParams) {
        lock(&self.s.docs).remove(&p.text_document.uri);
        self.s.queue(Write::Close(p.text_document.uri));
    }

    async fn did_change_watched_files(&self, p: DidChangeWatchedFilesParams) {
        let changes: Vec<(Uri, bool)> = p
            .changes
            .into_iter()
            .filter(|c| crate::state::is_workspace_file(&c.uri))
            .map(|c| (c.uri, c.typ == FileChangeType::DELETED))
            .collect();
        self.s.queue(Write::Disk(changes));
    }

    async fn diagnostic(
        &self,
        p: DocumentDiagnosticParams,
    ) -> Result<DocumentDiagnosticReportResult> {
        let uri = p.text_document.uri;
        let u2 = uri.clone();
        let items = self
            .s
            .read_any(Some(&uri), move |ctx| diagnostics(ctx, &u2))
            .await?
            .unwrap_or_default();
        Ok(DocumentDiagnosticReportResult::Report(
            DocumentDiagnosticReport::Full(RelatedFullDocumentDiagnosticReport {
                related_documents: None,
                full_document_diagnostic_report: FullDocumentDiagnosticReport {
                    result_id: None,
                    items,
                },
            }),
        ))
    }

    async fn hover(&self, p: HoverParams) -> Result<Option<Hover>> {
        let (uri, pos) = text_pos(&p.text_document_position_params);
        let scene = is_scene_uri(&uri);
        self.s
            .read_any(Some(&uri), move |ctx| {
                let lines = ctx.lines(ctx.file)?;
                let o = lines.offset(pos);
                let h = if scene {
                    pfman_ide::scene::hover(ctx.db, ctx.file, o)?
                } else {
                    pfman_ide::hover::hover(ctx.db, ctx.program, ctx.file, o)?
                };
                Some(Hover {
                    contents: markdown(h.markdown),
                    range: Some(lines.range(h.range)),
                })
            })
            .await
    }

    async fn goto_definition(
        &self,
        p: GotoDefinitionParams,
    ) -> Result<Option<GotoDefinitionResponse>> {
        let (uri, pos) = text_pos(&p.text_document_position_params);
        let scene = is_scene_uri(&uri);
        self.s
            .read_any(Some(&uri), move |ctx| {
                let o = ctx.lines(ctx.file)?.offset(pos);
                if scene {
                    let place = pfman_ide::scene::goto_shader(ctx.db, ctx.file, o)?;
                    return Some(GotoDefinitionResponse::Array(vec![shader_location(
                        ctx.enc, &place,
                    )?]));
                }
                goto_response(
                    ctx,
                    pfman_ide::nav::goto_definition(ctx.db, ctx.program, ctx.file, o),
                )
            })
            .await
    }

    async fn goto_type_definition(
        &self,
        p: request::GotoTypeDefinitionParams,
    ) -> Result<Option<request::GotoTypeDefinitionResponse>> {
        let (uri, pos) = text_pos(&p.text_document_position_params);
        self.s
            .read(Some(&uri), move |ctx| {
                let o = ctx.lines(ctx.file)?.offset(pos);
                goto_response(
                    ctx,
                    pfman_ide::nav::goto_type_definition(ctx.db, ctx.file, o),
                )
            })
            .await
    }

    async fn goto_declaration(
        &self,
        p: GotoDefinitionParams,
    ) -> Result<Option<GotoDefinitionResponse>> {
        let (uri, pos) = text_pos(&p.text_document_position_params);
        self.s
            .read(Some(&uri), move |ctx| {
                let o = ctx.lines(ctx.file)?.offset(pos);
                goto_response(
                    ctx,
                    pfman_ide::nav::goto_declaration(ctx.db, ctx.program, ctx.file, o),
                )
            })
            .await
    }

    async fn references(&self, p: ReferenceParams) -> Result<Option<Vec<Location>>> {
        let (uri, pos) = text_pos(&p.text_document_position);
        let decl = p.context.include_declaration;
        self.s
            .read(Some(&uri), move |ctx| {
                let o = ctx.lines(ctx.file)?.offset(pos);
                Some(
                    pfman_ide::nav::references(ctx.db, ctx.program, ctx.file, o, decl)
                        .into_iter()
                        .filter_map(|r| ctx.location(r.file, r.range))
                        .collect(),
                )
            })
            .await
    }

    async fn document_highlight(
        &self,
        p: DocumentHighlightParams,
    ) -> Result<Option<Vec<DocumentHighlight>>> {
        let (uri, pos) = text_pos(&p.text_document_position_params);
        self.s
            .read(Some(&uri), move |ctx| {
                let lines = ctx.lines(ctx.file)?;
                let o = lines.offset(pos);
                Some(
                    pfman_ide::nav::highlight(ctx.db, ctx.program, ctx.file, o)
                        .into_iter()
                        .map(|r| DocumentHighlight {
                            range: lines.range(r.range),
                            kind: Some(if r.is_declaration {
                                DocumentHighlightKind::WRITE
                            } else {
                                DocumentHighlightKind::READ
                            }),
                        })
                        .collect(),
                )
            })
            .await
    }

    async fn prepare_rename(
        &self,
        p: TextDocumentPositionParams,
    ) -> Result<Option<PrepareRenameResponse>> {
        let (uri, pos) = text_pos(&p);
        let r = self
            .s
            .read(Some(&uri), move |ctx| {
                let lines = ctx.lines(ctx.file)?;
                Some(
                    pfman_ide::nav::prepare_rename(ctx.db, ctx.file, lines.offset(pos))
                        .map(|r| lines.range(r)),
                )
            })
            .await?;
        match r {
            Some(Ok(range)) => Ok(Some(PrepareRenameResponse::Range(range))),
            Some(Err(e)) => Err(Error::invalid_params(e.0)),
            None => Ok(None),
        }
    }

    async fn rename(&self, p: RenameParams) -> Result<Option<WorkspaceEdit>> {
        let (uri, pos) = text_pos(&p.text_document_position);
        let new_name = p.new_name;
        let r = self
            .s
            .read(Some(&uri), move |ctx| {
                let o = ctx.lines(ctx.file)?.offset(pos);
                Some(
                    pfman_ide::nav::rename(ctx.db, ctx.program, ctx.file, o, &new_name).map(
                        |mut edits| {
                            edits.extend(scene_renames(ctx, o, &new_name));
                            edits_to_workspace(ctx, edits)
                        },
                    ),
                )
            })
            .await?;
        match r {
            Some(Ok(edit)) => Ok(edit),
            Some(Err(e)) => Err(Error::invalid_params(e.0)),
            None => Ok(None),
        }
    }

    async fn completion(&self, p: CompletionParams) -> Result<Option<CompletionResponse>> {
        let (uri, pos) = text_pos(&p.text_document_position);
        let snippets = self.s.snippets.load(Ordering::SeqCst);
        let resolve = self.s.resolve_docs.load(Ordering::SeqCst);
        let scene = is_scene_uri(&uri);
        let uri_text = uri.as_str().to_string();
        self.s
            .read_any(Some(&uri), move |ctx| {
                use pfman_ide::completion::CompletionKind as K;
                let lines = ctx.lines(ctx.file)?;
                let o = lines.offset(pos);
                let items = completions_at(ctx, scene, o)
                    .into_iter()
                    .map(|mut c| {
                        // where to find the item again when it is resolved
                        let data = (resolve && c.documentation.take().is_some())
                            .then(|| serde_json::json!({"uri": uri_text, "position": pos}));
                        let (text, is_snippet) = c.insert(snippets);
                        // the typed name is replaced, so clients neither filter
                        // the item out nor insert it after what was typed
                        let text_edit = (scene || text != c.label).then(|| {
                            CompletionTextEdit::Edit(TextEdit {
                                range: lines.range(c.range),
                                new_text: text,
                            })
                        });
                        CompletionItem {
                            label: c.label,
                            kind: Some(match c.kind {
                                K::Local => CompletionItemKind::VARIABLE,
                                K::Parameter => CompletionItemKind::VARIABLE,
                                K::Constant => CompletionItemKind::CONSTANT,
                                K::Function => CompletionItemKind::FUNCTION,
                                K::Typedef => CompletionItemKind::TYPE_PARAMETER,
                                K::Keyword => CompletionItemKind::KEYWORD,
                                K::Snippet => CompletionItemKind::SNIPPET,
                            }),
                            detail: Some(c.detail),
                            documentation: c.documentation.map(|d| {
                                Documentation::MarkupContent(MarkupContent {
                                    kind: MarkupKind::Markdown,
                                    value: d,
                                })
                            }),
                            insert_text_format: Some(if is_snippet {
                                InsertTextFormat::SNIPPET
                            } else {
                                InsertTextFormat::PLAIN_TEXT
                            }),
                            text_edit,
                            data,
                            ..Default::default()
                        }
                    })
                    .collect();
                Some(CompletionResponse::Array(items))
            })
            .await
    }

    async fn completion_resolve(&self, mut item: CompletionItem) -> Result<CompletionItem> {
        let place = item.data.as_ref().and_then(|d| {
            let uri: Uri = d.get("uri")?.as_str()?.parse().ok()?;
            let pos: Position = serde_json::from_value(d.get("position")?.clone()).ok()?;
            Some((uri, pos))
        });
        let Some((uri, pos)) = place else {
            return Ok(item);
        };
        let scene = is_scene_uri(&uri);
        let label = item.label.clone();
        let doc = self
            .s
            .read_any(Some(&uri), move |ctx| {
                let o = ctx.lines(ctx.file)?.offset(pos);
                completions_at(ctx, scene, o)
                    .into_iter()
                    .find(|c| c.label == label)?
                    .documentation
            })
            .await?;
        item.documentation = doc.map(|d| {
            Documentation::MarkupContent(MarkupContent {
                kind: MarkupKind::Markdown,
                value: d,
            })
        });
        Ok(item)
    }

    async fn prepare_call_hierarchy(
        &self,
        p: CallHierarchyPrepareParams,
    ) -> Result<Option<Vec<CallHierarchyItem>>> {
        let (uri, pos) = text_pos(&p.text_document_position_params);
        self.s
            .read(Some(&uri), move |ctx| {
                let o = ctx.lines(ctx.file)?.offset(pos);
                let it = pfman_ide::calls::prepare(ctx.db, ctx.program, ctx.file, o)?;
                Some(vec![call_item(ctx, it)?])
            })
            .await
    }

    async fn incoming_calls(
        &self,
        p: CallHierarchyIncomingCallsParams,
    ) -> Result<Option<Vec<CallHierarchyIncomingCall>>> {
        let item = p.item;
        self.s
            .read(Some(&item.uri.clone()), move |ctx| {
                let it = item_back(ctx, &item)?;
                let calls = pfman_ide::calls::incoming(ctx.db, ctx.program, &it);
                Some(
                    calls
                        .into_iter()
                        .filter_map(|c| {
                            let lines = ctx.lines(c.file)?;
                            Some(CallHierarchyIncomingCall {
                                from_ranges: c.ranges.iter().map(|r| lines.range(*r)).collect(),
                                from: call_item(ctx, c.item)?,
                            })
                        })
                        .collect(),
                )
            })
            .await
    }

    async fn outgoing_calls(
        &self,
        p: CallHierarchyOutgoingCallsParams,
    ) -> Result<Option<Vec<CallHierarchyOutgoingCall>>> {
        let item = p.item;
        self.s
            .read(Some(&item.uri.clone()), move |ctx| {
                let it = item_back(ctx, &item)?;
                let calls = pfman_ide::calls::outgoing(ctx.db, ctx.program, &it);
                Some(
                    calls
                        .into_iter()
                        .filter_map(|c| {
                            let lines = ctx.lines(c.file)?;
                            Some(CallHierarchyOutgoingCall {
                                from_ranges: c.ranges.iter().map(|r| lines.range(*r)).collect(),
                                to: call_item(ctx, c.item)?,
                            })
                        })
                        .collect(),
                )
            })
            .await
    }

    async fn signature_help(&self, p: SignatureHelpParams) -> Result<Option<SignatureHelp>> {
        let (uri, pos) = text_pos(&p.text_document_position_params);
        self.s
            .read(Some(&uri), move |ctx| {
                let o = ctx.lines(ctx.file)?.offset(pos);
                let h = pfman_ide::signature::signature_help(ctx.db, ctx.program, ctx.file, o)?;
                Some(SignatureHelp {
                    signatures: h
                        .signatures
                        .into_iter()
                        .map(|s| {
                            // parameter offsets in UTF-16 code units of the label
                            let utf16 = |b: u32| {
                                s.label
                                    .get(..b as usize)
                                    .map_or(b, |p| p.encode_utf16().count() as u32)
                            };
                            SignatureInformation {
                                parameters: Some(
                                    s.parameters
                                        .iter()
                                        .map(|(a, b)| ParameterInformation {
                                            label: ParameterLabel::LabelOffsets([
                                                utf16(*a),
                                                utf16(*b),
                                            ]),
                                            documentation: None,
                                        })
                                        .collect(),
                                ),
                                documentation: s.documentation.clone().map(|d| {
                                    Documentation::MarkupContent(MarkupContent {
                                        kind: MarkupKind::Markdown,
                                        value: d,
                                    })
                                }),
                                label: s.label.clone(),
                                active_parameter: None,
                            }
                        })
                        .collect(),
                    active_signature: Some(h.active_signature),
                    active_parameter: Some(h.active_parameter),
                })
            })
            .await
    }

    async fn document_symbol(
        &self,
        p: DocumentSymbolParams,
    ) -> Result<Option<DocumentSymbolResponse>> {
        self.s
            .read(Some(&p.text_document.uri), move |ctx| {
                let lines = ctx.lines(ctx.file)?;
                let syms = pfman_ide::symbols::document_symbols(ctx.db, ctx.file);
                Some(DocumentSymbolResponse::Nested(
                    syms.into_iter().map(|s| doc_symbol(&lines, s)).collect(),
                ))
            })
            .await
    }

    async fn symbol(&self, p: WorkspaceSymbolParams) -> Result<Option<WorkspaceSymbolResponse>> {
        let q = p.query;
        self.s
            .read(None, move |ctx| {
                #[allow(deprecated)]
                let syms = pfman_ide::symbols::workspace_symbols(ctx.db, ctx.program, &q)
                    .into_iter()
                    .filter_map(|s| {
                        Some(SymbolInformation {
                            location: ctx.location(s.file, s.focus_range)?,
                            name: s.name,
                            kind: symbol_kind(s.kind),
                            tags: None,
                            deprecated: None,
                            container_name: None,
                        })
                    })
                    .collect();
                Some(WorkspaceSymbolResponse::Flat(syms))
            })
            .await
    }

    async fn folding_range(&self, p: FoldingRangeParams) -> Result<Option<Vec<FoldingRange>>> {
        self.s
            .read(Some(&p.text_document.uri), move |ctx| {
                let lines = ctx.lines(ctx.file)?;
                Some(
                    pfman_ide::symbols::folding_ranges(ctx.db, ctx.file)
                        .into_iter()
                        .map(|(r, k)| {
                            let r = lines.range(r);
                            FoldingRange {
                                start_line: r.start.line,
                                start_character: None,
                                end_line: r.end.line,
                                end_character: None,
                                kind: Some(match k {
                                    pfman_ide::symbols::FoldKind::Region => {
                                        FoldingRangeKind::Region
                                    }
                                    pfman_ide::symbols::FoldKind::Comment => {
                                        FoldingRangeKind::Comment
                                    }
                                }),
                                collapsed_text: None,
                            }
                        })
                        .filter(|f| f.end_line > f.start_line)
                        .collect(),
                )
            })
            .await
    }

    async fn selection_range(
        &self,
        p: SelectionRangeParams,
    ) -> Result<Option<Vec<SelectionRange>>> {
        let positions = p.positions;
        self.s
            .read(Some(&p.text_document.uri), move |ctx| {
                let lines = ctx.lines(ctx.file)?;
                let offsets: Vec<_> = positions.iter().map(|p| lines.offset(*p)).collect();
                let chains = pfman_ide::symbols::selection_ranges(ctx.db, ctx.file, &offsets);
                Some(
                    chains
                        .into_iter()
                        .zip(&positions)
                        .map(|(chain, p)| {
                            let mut sel: Option<SelectionRange> = None;
                            for r in chain.into_iter().rev() {
                                sel = Some(SelectionRange {
                                    range: lines.range(r),
                                    parent: sel.map(Box::new),
                                });
                            }
                            sel.unwrap_or(SelectionRange {
                                range: Range::new(*p, *p),
                                parent: None,
                            })
                        })
                        .collect(),
                )
            })
            .await
    }

    async fn semantic_tokens_full(
        &self,
        p: SemanticTokensParams,
    ) -> Result<Option<SemanticTokensResult>> {
        self.s
            .read(Some(&p.text_document.uri), move |ctx| {
                let lines = ctx.lines(ctx.file)?;
                let mut data = Vec::new();
                let (mut pl, mut pc) = (0u32, 0u32);
                for t in pfman_ide::tokens::semantic_tokens(ctx.db, ctx.file) {
                    // multi-line tokens (block comments) are split per line
                    for piece in lines.pieces(t.range) {
                        let r = lines.range(piece);
                        let len = if r.end.line == r.start.line {
                            r.end.character - r.start.character
                        } else {
                            let text = ctx
                                .meta
                                .get(&ctx.file)
                                .map(|m| m.text.clone())
                                .unwrap_or_default();
                            let s = text
                                .get(usize::from(piece.start())..usize::from(piece.end()))
                                .unwrap_or("")
                                .trim_end_matches(['\n', '\r']);
                            match lines.enc {
                                crate::convert::Encoding::Utf8 => s.len() as u32,
                                crate::convert::Encoding::Utf16 => s.encode_utf16().count() as u32,
                            }
                        };
                        if len == 0 {
                            continue;
                        }
                        let dl = r.start.line - pl;
                        let dc = if dl == 0 {
                            r.start.character - pc
                        } else {
                            r.start.character
                        };
                        data.push(SemanticToken {
                            delta_line: dl,
                            delta_start: dc,
                            length: len,
                            token_type: t.ty as u32,
                            token_modifiers_bitset: t.modifiers,
                        });
                        pl = r.start.line;
                        pc = r.start.character;
                    }
                }
                Some(SemanticTokensResult::Tokens(SemanticTokens {
                    result_id: None,
                    data,
                }))
            })
            .await
    }

    async fn inlay_hint(&self, p: InlayHintParams) -> Result<Option<Vec<InlayHint>>> {
        let range = p.range;
        self.s
            .read(Some(&p.text_document.uri), move |ctx| {
                let lines = ctx.lines(ctx.file)?;
                let r = lines.text_range(range);
                Some(
                    pfman_ide::tokens::inlay_hints(ctx.db, ctx.file, r)
                        .into_iter()
                        .chain(pfman_ide::autofix::inlay_hints(
                            ctx.db,
                            ctx.program,
                            ctx.file,
                            r,
                        ))
                        .map(|h| InlayHint {
                            position: lines.position(h.offset),
                            label: InlayHintLabel::String(h.label),
                            kind: Some(match h.kind {
                                pfman_ide::tokens::HintKind::Type => InlayHintKind::TYPE,
                                pfman_ide::tokens::HintKind::Parameter => InlayHintKind::PARAMETER,
                            }),
                            text_edits: None,
                            tooltip: None,
                            padding_left: None,
                            padding_right: Some(matches!(
                                h.kind,
                                pfman_ide::tokens::HintKind::Parameter
                            )),
                            data: None,
                        })
                        .collect(),
                )
            })
            .await
    }

    async fn code_action(&self, p: CodeActionParams) -> Result<Option<CodeActionResponse>> {
        let range = p.range;
        let diags = p.context.diagnostics;
        self.s
            .read(Some(&p.text_document.uri), move |ctx| {
                let lines = ctx.lines(ctx.file)?;
                let r = lines.text_range(range);
                let actions = pfman_ide::actions::code_actions(ctx.db, ctx.program, ctx.file, r)
                    .into_iter()
                    .filter_map(|a| {
                        let arange = lines.range(a.range);
                        let fixes: Vec<Diagnostic> = diags
                            .iter()
                            .filter(|d| {
                                a.fixes.as_deref().is_some_and(|c| {
                                    d.code == Some(NumberOrString::String(c.to_string()))
                                }) && d.range == arange
                            })
                            .cloned()
                            .collect();
                        Some(CodeActionOrCommand::CodeAction(CodeAction {
                            title: a.title,
                            kind: Some(CodeActionKind::QUICKFIX),
                            diagnostics: if fixes.is_empty() { None } else { Some(fixes) },
                            edit: Some(edits_to_workspace(ctx, a.edits)?),
                            command: None,
                            is_preferred: Some(true),
                            disabled: None,
                            data: None,
                        }))
                    })
                    .collect();
                Some(actions)
            })
            .await
    }

    async fn formatting(&self, p: DocumentFormattingParams) -> Result<Option<Vec<TextEdit>>> {
        self.s.format(&p.text_document.uri, None).await
    }

    async fn range_formatting(
        &self,
        p: DocumentRangeFormattingParams,
    ) -> Result<Option<Vec<TextEdit>>> {
        self.s.format(&p.text_document.uri, Some(p.range)).await
    }
}
