//! The salsa database, its inputs and the execution log tests use to prove what
//! re-runs.
//!
//! Durability: the prelude is created [`salsa::Durability::HIGH`] (it never
//! changes), so a query that reads only it is verified without walking its
//! dependencies; callers give files that change rarely (a language server's
//! closed workspace files) `MEDIUM` and the file being edited `LOW` (salsa's
//! default), so that an edit re-verifies only what depends on `LOW` inputs.

use std::sync::{Arc, Mutex};

pub use crate::incremental::ReparseCache;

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

    /// The last parse and item lowering of each file, for
    /// [`crate::queries::parse`] to reparse incrementally and for the item tree
    /// to lower again only the items an edit changed; `None`: every parse and
    /// lowering is a full one.
    fn reparse_cache(&self) -> Option<&ReparseCache> {
        None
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
