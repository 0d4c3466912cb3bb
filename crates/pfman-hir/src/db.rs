//! The salsa database, its inputs and the execution log tests use to prove what
//! re-runs.
//!
//! Durability: the prelude is created [`salsa::Durability::HIGH`] (it never
//! changes), so a query that reads only it is verified without walking its
//! dependencies; callers give files that change rarely (a language server's
//! closed workspace files) `MEDIUM` and the file being edited `LOW` (salsa's
//! default), so that an edit re-verifies only what depends on `LOW` inputs.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use pfman_syntax::reparse::{IncrementalParse, Reparsed};

/// A source file: its path (as the user named it) and its text.
#[salsa::input(debug)]
pub struct SourceFile {
    #[returns(ref)]
    pub path: String,
    #[returns(ref)]
    pub text: String,
}

/// The files checked together (prototypes and `extern` declarations connect them).
#[salsa::input(debug)]
pub struct Program {
    #[returns(ref)]
    pub files: Vec<SourceFile>,
}

/// The database trait the queries of this crate run on.
#[salsa::db]
pub trait Db: salsa::Database {
    /// The prelude: the built-in library, parsed like any other file.
    fn prelude(&self) -> Option<SourceFile>;

    /// The last parse of each file, for [`crate::queries::parse`] to reparse
    /// incrementally; `None`: every parse is a full one.
    fn reparse_cache(&self) -> Option<&ReparseCache> {
        None
    }
}

/// The text and parse each file had when it was last parsed, so that the next
/// parse after an edit redoes only what the edit changed
/// ([`pfman_syntax::reparse`]; the result always equals a full parse, so the
/// `parse` query stays a function of the text). Shared by a database's
/// snapshots.
#[derive(Clone, Default)]
pub struct ReparseCache {
    files: Arc<Mutex<HashMap<SourceFile, IncrementalParse>>>,
    /// How each parse was done, counted (for tests and benchmarks).
    counts: Arc<Mutex<HashMap<Reparsed, usize>>>,
}

impl ReparseCache {
    /// The parse of `text` as `file`'s new text.
    pub fn parse(&self, file: SourceFile, text: &str) -> pfman_syntax::Parse {
        // taken out while it is worked on, so that other files parse in parallel
        let last = self.files.lock().ok().and_then(|mut m| m.remove(&file));
        let (inc, how) = match last {
            Some(mut inc) => {
                let how = inc.update(text);
                (inc, how)
            }
            None => (IncrementalParse::new(text), Reparsed::Full),
        };
        let parse = inc.parse().clone();
        if let Ok(mut m) = self.files.lock() {
            m.insert(file, inc);
        }
        if let Ok(mut c) = self.counts.lock() {
            *c.entry(how).or_default() += 1;
        }
        parse
    }

    /// How many parses were done each way since the database was made.
    pub fn counts(&self) -> HashMap<Reparsed, usize> {
        self.counts.lock().map(|c| c.clone()).unwrap_or_default()
    }

    /// Forgets `file` (removed from the workspace).
    pub fn forget(&self, file: SourceFile) {
        if let Ok(mut m) = self.files.lock() {
            m.remove(&file);
        }
    }
}

/// Names of the queries that executed, in order (for tests and benchmarks).
pub type ExecutionLog = Arc<Mutex<Vec<String>>>;

/// The database: cheap to clone (a clone is a snapshot for another thread).
#[salsa::db]
#[derive(Clone)]
pub struct Database {
    storage: salsa::Storage<Self>,
    prelude: Option<SourceFile>,
    reparse: ReparseCache,
}

impl Default for Database {
    fn default() -> Self {
        Database::with_storage(salsa::Storage::default())
    }
}

impl Database {
    pub fn new() -> Database {
        Database::default()
    }

    /// A database that records every query execution in `log` (as
    /// `query_name(Id(..))`).
    pub fn with_log(log: ExecutionLog) -> Database {
        let storage = salsa::Storage::new(Some(Box::new(move |e: salsa::Event| {
            if let salsa::EventKind::WillExecute { database_key } = e.kind
                && let Ok(mut l) = log.lock()
            {
                l.push(format!("{database_key:?}"));
            }
        })));
        Database::with_storage(storage)
    }

    fn with_storage(storage: salsa::Storage<Self>) -> Database {
        let mut db = Database {
            storage,
            prelude: None,
            reparse: ReparseCache::default(),
        };
        let prelude = SourceFile::builder(
            crate::prelude::PRELUDE_PATH.to_string(),
            crate::prelude::PRELUDE.to_string(),
        )
        .durability(salsa::Durability::HIGH)
        .new(&db);
        db.prelude = Some(prelude);
        db
    }
}

#[salsa::db]
impl salsa::Database for Database {}

#[salsa::db]
impl Db for Database {
    fn prelude(&self) -> Option<SourceFile> {
        self.prelude
    }

    fn reparse_cache(&self) -> Option<&ReparseCache> {
        Some(&self.reparse)
    }
}
