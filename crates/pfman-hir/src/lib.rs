//! pfman-hir: the incremental semantic model of pfman (work in progress).

pub mod checks;
pub mod consteval;
pub mod db;
pub mod diag;
pub mod env;
pub mod hir;
pub mod infer;
pub mod intrinsics;
pub mod item_tree;
pub mod literal;
pub mod lower;
pub mod overload;
pub mod prelude;
pub mod queries;
pub mod ty;

pub use checks::{FileDiagnostic, check};
pub use db::{Database, Db, Program, SourceFile};
pub use diag::DIAGNOSTIC_CODES;
