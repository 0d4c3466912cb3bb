//! The item tree: a file's top-level declarations (functions, prototypes,
//! typedefs, top-level variables) with names and signatures but no bodies and no
//! positions. An edit inside a function body, or one that only moves text, leaves
//! it equal, so everything computed from it is reused.
//!
//! Items are identified by their index in the file ([`ItemLoc`]), in the style of
//! rust-analyzer's AST id map: the index stays the same across every edit that does
//! not add or remove a top-level item before it.

use crate::db::SourceFile;
use crate::hir::{CExpr, TypeRef};
use crate::shared::Shared;

/// An item: its file and its index among the file's items.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ItemLoc {
    pub file: SourceFile,
    pub index: u32,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct ItemTree {
    /// [`Shared`]: `item_tree` and `items_with_map` keep one copy.
    pub items: Shared<Vec<Item>>,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Item {
    Function(FunctionItem),
    Typedef(DeclItem),
    /// A top-level variable (only `uniform` constants are allowed).
    Var(DeclItem),
    /// Something the parser could not make an item of (already reported).
    Error,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct FunctionItem {
    pub name: String,
    pub ret: TypeRef,
    pub params: Vec<ParamItem>,
    /// `extern "C"` / `extern "C++"`: the language named.
    pub extern_abi: Option<String>,
    pub has_body: bool,
    /// The `//` comment lines just before the function.
    pub doc: String,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct ParamItem {
    pub name: String,
    pub ty: TypeRef,
    pub name_dims: Vec<CExpr>,
    pub default: Option<CExpr>,
}

/// One declarator of a typedef or a top-level variable declaration.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct DeclItem {
    pub name: String,
    pub ty: TypeRef,
    pub name_dims: Vec<CExpr>,
    pub init: Option<CExpr>,
    pub doc: String,
}

impl Item {
    pub fn name(&self) -> Option<&str> {
        match self {
            Item::Function(f) => Some(&f.name),
            Item::Typedef(d) | Item::Var(d) => Some(&d.name),
            Item::Error => None,
        }
    }
}
