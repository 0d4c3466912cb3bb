//! `pfman-hir` owns the incremental semantic model of pfman, on salsa: the
//! database and its inputs, the item tree with stable item ids, name resolution and
//! scopes, typedefs, types and fixed-point formats, constant evaluation, the
//! prelude, uniform/varying inference, overload resolution, the statement and
//! shading rules, and the semantic diagnostics (codes E01xx–E05xx, W01xx–W05xx), with the linear algebra
//! of arrays: matrix inverse, cross and wedge products, Einstein summation, the
//! color-product lint and fixed-point range analysis, and the range and error
//! analysis of automatic (bare) `fixed` values ([`autofix`]: E0510, E0511).
//! The language server and the command line ask the same queries; the editor
//! features over them (hover, navigation, completion, and the one diagnostics
//! entry point both use) live in `pfman-ide`.
//!
//! # Example
//!
//! Check a program of one file: a name that is not defined anywhere is E0101.
//!
//! ```
//! use pfman_hir::{Database, Program, SourceFile, check};
//! use salsa::Setter as _; // `set_text(…).to(…)`
//!
//! let mut db = Database::new();
//! let text = "surface dim(float px_rc_ci[3], float Kd = 0.5) { px_rc_ci = px_rc_ci * Kd * gain; }";
//! let file = SourceFile::new(&db, "dim.pf".into(), text.into());
//! let program = Program::new(&db, vec![file]);
//! let results = check(&db, program);
//! assert_eq!(results[0].0, file);
//! let codes: Vec<&str> = results[0].1.iter().map(|d| d.code.as_str()).collect();
//! assert_eq!(codes, ["E0101"]);
//!
//! // an edit changes the input; the next check re-runs only what depends on it
//! let fixed = "surface dim(float px_rc_ci[3], float Kd = 0.5) { px_rc_ci = px_rc_ci * Kd; }";
//! file.set_text(&mut db).to(fixed.into());
//! assert!(check(&db, program)[0].1.is_empty());
//! ```
//!
//! # Entry points
//! - [`Database`] (implements [`Db`]): `Database::new()`, or
//!   [`Database::with_log`] to record query executions. It creates the prelude's
//!   [`SourceFile`] itself ([`Db::prelude`], with `Durability::HIGH`) and keeps
//!   each file's last parse ([`ReparseCache`]) so that `parse` after an edit
//!   reparses incrementally ([`pfman_syntax::reparse`]).
//! - Inputs: [`SourceFile`] (`path`, `text`; change with `set_text`) and [`Program`]
//!   (`files`: the files checked together; prototypes and `extern` declarations
//!   connect them).
//! - [`check`]`(db, program) -> Vec<(SourceFile, Vec<FileDiagnostic>)>`: syntax and
//!   semantic diagnostics of every file, sorted by position, files in the program's
//!   order. [`FileDiagnostic`] holds byte ranges; its `to_diagnostic(db, &file_id)`
//!   makes a [`pfman_diag::Diagnostic`], given how the caller numbered the files in
//!   its `pfman_diag::Files` (labels in unregistered files, such as the prelude,
//!   become notes). `pfman_ide::diagnostics` (what `pfman check` and the language
//!   server call) builds on it; [`diagnose_files`]`(files, ids)` does it all in
//!   one call over a `pfman_diag::Files` store. [`check_file`]`(db, program, file)`
//!   is one file's part of it, memoized per file (what the language server asks
//!   after an edit, so that the cost does not grow with the other files).
//! - Queries for the IDE ([`queries`]): `parse`, `item_tree`, `ast_id_map`,
//!   `file_env` (typedefs, constants, overload sets), `body`, `body_source_map`,
//!   `infer` (types and qualifiers per expression and local, which locals were
//!   inferred, the chosen overload of each call, what each linear-algebra operator
//!   computes — `InferenceResult::op_info`, with constant inverses folded — and
//!   the Einstein analysis of each statement — `InferenceResult::einstein_at`),
//!   all keyed by
//!   `(SourceFile, item index)` for bodies; `param_defaults` (folded defaults),
//!   `uniform_reason` (why a parameter must be uniform) and
//!   `shading_functions` (what a scene can bind); [`checks::file_diagnostics`] for
//!   one file alone.
//! - [`sources`]: [`sources::ShaderSources`], the shader files a scene is rendered
//!   with (its folders, then the embedded [`sources::STANDARD_SHADERS`]), shared by
//!   the pipeline and the reference renderer, and which of them define a shading
//!   function of a given name.
//! - [`index`]: [`index::file_index`], the functions a file declares from its
//!   text, scanned byte by byte (no parse), so a binder parses only the files that may define
//!   a name; [`checks::reached_errors`] and [`checks::unreached_errors`] split a
//!   program's errors into those inside what a unit reaches (and the typedefs
//!   and constants it names) and the rest.
//! - [`DIAGNOSTIC_CODES`]: every code this crate can emit (each documented in
//!   `docs/diagnostics.md`, checked by `tests/diagnostics_doc.rs`).
//!
//! # Layers
//! [`ty`] (types, fixed-format arithmetic), [`literal`] (exact literals),
//! [`consteval`], [`overload`] (ranking), [`intrinsics`] and [`prelude`] (the
//! built-in library), [`cmath`] (the C math functions' steps, shared with the
//! code generator), [`hir`] and [`item_tree`] (position-free lowered forms),
//! [`lower`] (from `pfman_syntax::ast`, with the AST id map and body source maps),
//! [`env`](mod@crate::env) (a file's resolved environment), [`infer`] (body inference and rules),
//! [`einstein`] (Einstein summation analysis, the expression printer), [`range`]
//! (interval range analysis), [`autofix`] (automatic `fixed`: per-instance
//! range and error bounds by abstract interpretation), [`checks`] (diagnostics
//! with positions, item-level and whole-program rules), [`shared`] (the
//! copy-on-write arrays of bodies, source maps, item trees and file environments,
//! so that queries and the code generator that hold them share one copy).
//!
//! # Invariants
//! Nothing here panics on user input. Lowered bodies and the item tree carry no
//! positions, so an edit inside one function re-runs only that function's body
//! queries, an edit that only moves text re-runs no inference, and the
//! whole-program checks read cached inference results (`tests/incremental.rs`
//! proves all three by counting salsa executions).

pub mod autofix;
pub mod checks;
pub mod cmath;
pub mod consteval;
pub mod db;
pub mod diag;
pub mod einstein;
pub mod env;
pub mod hir;
pub mod incremental;
pub mod index;
pub mod infer;
pub mod intrinsics;
pub mod item_tree;
pub mod literal;
pub mod lower;
pub mod overload;
pub mod prelude;
pub mod queries;
pub mod range;
pub mod shared;
pub mod sources;
pub mod trig;
pub mod ty;

pub use checks::{FileDiagnostic, check, check_file, diagnose_files, diagnose_files_with};
pub use db::{Database, Db, Program, ReparseCache, SourceFile};
pub use diag::DIAGNOSTIC_CODES;
