//! pfman-hir: the incremental semantic model of pfman (work in progress).

pub mod consteval;
pub mod hir;
pub mod intrinsics;
pub mod literal;
pub mod overload;
pub mod ty;
