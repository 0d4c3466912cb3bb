//! pfman-hir: the incremental semantic model of pfman (work in progress).

pub mod consteval;
pub mod db;
pub mod diag;
pub mod env;
pub mod hir;
pub mod infer;
pub mod intrinsics;
pub mod item_tree;
pub mod literal;
pub mod overload;
pub mod prelude;
pub mod ty;
