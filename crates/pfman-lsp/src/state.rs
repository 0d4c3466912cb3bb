//! The server's state: open documents (edited in order, synchronously, by the
//! notification handlers) and the salsa database with the workspace's files.
//!
//! Threading: the database is only touched on
//! blocking threads; writes go through one ordered queue ([`Write`]) drained by one
//! writer task; reads clone the database under the lock and run on a blocking thread.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use pfman_diag::LineTable;
use pfman_ide::{Database, Program, SourceFile};
use salsa::Setter as _;
use tower_lsp_server::ls_types::Uri;

/// An open document, as the client sees it.
pub struct Doc {
    pub text: String,
    pub version: i32,
}

/// What a file is, for requests: its URI and line index.
#[derive(Clone)]
pub struct FileMeta {
    pub uri: Uri,
    pub index: Arc<LineTable>,
    pub text: Arc<str>,
}

/// The salsa side.
pub struct Analysis {
    pub db: Database,
    pub program: Program,
    pub files: HashMap<Uri, SourceFile>,
    /// Copy-on-write so that a request can take it along cheaply.
    pub meta: Arc<HashMap<SourceFile, FileMeta>>,
    /// Files of the workspace on disk (loaded at start or watched).
    pub on_disk: HashSet<Uri>,
    /// Open documents: their text comes from the client, not the disk.
    pub open: HashSet<Uri>,
    /// Where the prelude was written (so goto definition can open built-ins); edits
    /// of that file are ignored (the built-in library is not the user's).
    pub prelude_uri: Option<Uri>,
    /// Documents that are no file (`untitled:` buffers, any scheme but `file:`):
    /// each is checked in a program of its own, so a scratch copy of a workspace
    /// file does not clash with it (E0306).
    pub alone: HashMap<Uri, Program>,
}

/// Writes the prelude's text to a file in the temporary folder.
fn write_prelude() -> Option<std::path::PathBuf> {
    write_builtin("prelude.pf", pfman_hir::prelude::PRELUDE)
}

/// Writes a text the server embeds (the prelude, a standard shader) to
/// `name` in the server's temporary folder, so that goto definition can open
/// it; the file is replaced atomically when its text differs.
pub fn write_builtin(name: &str, text: &str) -> Option<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("pfman-lsp-{}", env!("CARGO_PKG_VERSION")));
    let path = dir.join(name);
    if std::fs::read_to_string(&path).ok().as_deref() != Some(text) {
        std::fs::create_dir_all(path.parent()?).ok()?;
        let tmp = dir.join(format!("{}.{}", name.replace('/', "_"), std::process::id()));
        std::fs::write(&tmp, text).ok()?;
        std::fs::rename(&tmp, &path).ok()?;
    }
    Some(path)
}

impl Default for Analysis {
    fn default() -> Self {
        let db = Database::default();
        let program = Program::new(&db, Vec::new());
        let mut meta = HashMap::new();
        let mut prelude_uri = None;
        if let (Some(file), Some(path)) = (pfman_hir::Db::prelude(&db), write_prelude())
            && let Some(uri) = Uri::from_file_path(&path)
        {
            let text: Arc<str> = Arc::from(file.text(&db).as_str());
            let index = Arc::new(LineTable::new(&text));
            meta.insert(
                file,
                FileMeta {
                    uri: uri.clone(),
                    index,
                    text,
                },
            );
            prelude_uri = Some(uri);
        }
        Analysis {
            db,
            program,
            files: HashMap::new(),
            meta: Arc::new(meta),
            on_disk: HashSet::new(),
            open: HashSet::new(),
            prelude_uri,
            alone: HashMap::new(),
        }
    }
}

/// A change to apply to the database, in the order the client sent them.
#[derive(Debug)]
pub enum Write {
    /// An open document's text changed (or it was opened): take it from the store.
    Sync(Uri),
    /// A document was closed.
    Close(Uri),
    /// Files on disk changed (`true`: deleted); they are read when applied.
    Disk(Vec<(Uri, bool)>),
    /// Load every `.pf` shader and `.rib` scene under these folders.
    LoadRoots(Vec<PathBuf>),
    /// Read these folders again: files added or changed are read, files gone are
    /// dropped (open documents keep the client's text).
    Rescan(Vec<PathBuf>),
}

impl Analysis {
    fn refresh_program(&mut self) {
        // scenes are checked on their own, against the shaders they name
        let mut files: Vec<SourceFile> = self
            .files
            .iter()
            .filter(|(u, _)| !is_scene(u) && is_file(u))
            .map(|(_, f)| *f)
            .collect();
        files.sort_by_key(|f| f.path(&self.db).clone());
        if *self.program.files(&self.db) != files {
            self.program.set_files(&mut self.db).to(files);
        }
    }

    /// Sets (or creates) the text of `uri`.
    ///
    /// Durability: an open document's text is `LOW` (it changes with every
    /// keystroke), a closed file's `MEDIUM` (it changes when the disk does), so
    /// that after an edit salsa verifies what reads only closed files and the
    /// prelude without walking their dependencies.
    pub fn set_text(&mut self, uri: &Uri, text: String) {
        let arc: Arc<str> = Arc::from(text.as_str());
        let durability = if self.open.contains(uri) {
            salsa::Durability::LOW
        } else {
            salsa::Durability::MEDIUM
        };
        let file = match self.files.get(uri) {
            Some(&f) => {
                if f.text(&self.db) == &text && self.meta.contains_key(&f) {
                    // unchanged (a workspace read again): nothing to redo
                    return;
                }
                f.set_text(&mut self.db)
                    .with_durability(durability)
                    .to(text);
                f
            }
            None => {
                // a scene is named by its path, whose folder its shader search
                // paths start from
                let name = match uri.to_file_path() {
                    Some(p) if is_scene(uri) => p.display().to_string(),
                    _ => uri.as_str().to_string(),
                };
                let f = SourceFile::builder(name, text)
                    .durability(durability)
                    .new(&self.db);
                self.files.insert(uri.clone(), f);
                if !is_file(uri) {
                    self.alone
                        .insert(uri.clone(), Program::new(&self.db, vec![f]));
                }
                f
            }
        };
        let index = Arc::new(LineTable::new(&arc));
        Arc::make_mut(&mut self.meta).insert(
            file,
            FileMeta {
                uri: uri.clone(),
                index,
                text: arc,
            },
        );
    }

    /// The program `uri` is checked in: its own for a document that is no
    /// file, else the workspace's.
    pub fn program_of(&self, uri: &Uri) -> Program {
        self.alone.get(uri).copied().unwrap_or(self.program)
    }

    pub fn remove(&mut self, uri: &Uri) {
        self.alone.remove(uri);
        if let Some(f) = self.files.remove(uri) {
            Arc::make_mut(&mut self.meta).remove(&f);
            if let Some(cache) = pfman_hir::Db::reparse_cache(&self.db) {
                cache.forget(f);
            }
        }
    }

    /// Applies one write. `docs` gives open documents' current text.
    pub fn apply(&mut self, w: Write, doc_text: &dyn Fn(&Uri) -> Option<String>) {
        let prelude = self.prelude_uri.clone();
        let is_prelude = |u: &Uri| prelude.as_ref() == Some(u);
        match w {
            Write::Sync(uri) | Write::Close(uri) if is_prelude(&uri) => {}
            Write::Sync(uri) => {
                if let Some(t) = doc_text(&uri) {
                    self.open.insert(uri.clone());
                    self.set_text(&uri, t);
                }
            }
            Write::Close(uri) => {
                self.open.remove(&uri);
                let disk = if self.on_disk.contains(&uri) {
                    read_uri(&uri)
                } else {
                    None
                };
                match disk {
                    Some(t) => self.set_text(&uri, t),
                    None => self.remove(&uri),
                }
            }
            Write::LoadRoots(roots) => {
                let mut n = 0;
                for r in roots {
                    for p in find_pf_files(&r, MAX_WORKSPACE_FILES) {
                        if let (Some(uri), Ok(text)) =
                            (Uri::from_file_path(&p), std::fs::read_to_string(&p))
                        {
                            self.on_disk.insert(uri.clone());
                            if !self.open.contains(&uri) {
                                self.set_text(&uri, text);
                            }
                            n += 1;
                        }
                    }
                }
                eprintln!("pfman-lsp: {n} workspace file(s) loaded");
            }
            Write::Rescan(roots) => {
                let found: HashSet<Uri> = roots
                    .iter()
                    .flat_map(|r| find_pf_files(r, MAX_WORKSPACE_FILES))
                    .filter_map(|p| Uri::from_file_path(&p))
                    .collect();
                let mut changes: Vec<(Uri, bool)> =
                    found.iter().map(|u| (u.clone(), false)).collect();
                changes.extend(
                    self.on_disk
                        .iter()
                        .filter(|u| !found.contains(*u))
                        .map(|u| (u.clone(), true)),
                );
                return self.apply(Write::Disk(changes), doc_text);
            }
            Write::Disk(changes) => {
                for (uri, deleted) in changes.into_iter().filter(|(u, _)| !is_prelude(u)) {
                    let text = if deleted { None } else { read_uri(&uri) };
                    match text {
                        Some(t) => {
                            self.on_disk.insert(uri.clone());
                            if !self.open.contains(&uri) {
                                self.set_text(&uri, t);
                            }
                        }
                        None => {
                            self.on_disk.remove(&uri);
                            if !self.open.contains(&uri) {
                                self.remove(&uri);
                            }
                        }
                    }
                }
            }
        }
        self.refresh_program();
    }
}

/// Whether `uri` names a scene (`.rib`, in any case) rather than a shader.
pub fn is_scene(uri: &Uri) -> bool {
    uri.as_str().to_ascii_lowercase().ends_with(".rib")
}

/// Whether `uri` names a file (`file:`), rather than an editor's buffer
/// (`untitled:`) or anything else.
pub fn is_file(uri: &Uri) -> bool {
    uri.as_str()
        .get(..5)
        .is_some_and(|s| s.eq_ignore_ascii_case("file:"))
}

/// Whether the server reads `uri`: a shader (`.pf`) or a scene (`.rib`).
pub fn is_workspace_file(uri: &Uri) -> bool {
    uri.as_str().ends_with(".pf") || is_scene(uri)
}

/// The text of a `file:` URI on disk.
pub fn read_uri(uri: &Uri) -> Option<String> {
    let path = uri.to_file_path()?;
    std::fs::read_to_string(path.as_ref()).ok()
}

/// At most this many workspace files are loaded from disk.
pub const MAX_WORKSPACE_FILES: usize = 5000;

/// Every `.pf` shader and `.rib` scene under `root` (hidden folders, `target`
/// and `node_modules` skipped; at most `limit` files).
pub fn find_pf_files(root: &Path, limit: usize) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        let mut entries: Vec<_> = entries.filter_map(Result::ok).collect();
        entries.sort_by_key(|e| e.file_name());
        for e in entries {
            let name = e.file_name();
            let name = name.to_string_lossy();
            let Ok(ft) = e.file_type() else { continue };
            if ft.is_dir() {
                if !name.starts_with('.') && name != "target" && name != "node_modules" {
                    stack.push(e.path());
                }
            } else if ft.is_file()
                && (name.ends_with(".pf") || name.to_ascii_lowercase().ends_with(".rib"))
            {
                out.push(e.path());
                if out.len() >= limit {
                    return out;
                }
            }
        }
    }
    out
}
