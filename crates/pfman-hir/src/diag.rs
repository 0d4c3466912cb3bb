//! Semantic diagnostics: their codes, and the position-free form body inference
//! produces (anchored at expressions, statements and locals; the body's source map
//! turns anchors into ranges only when diagnostics are asked for).

use pfman_diag::Severity;

use crate::hir::{ExprId, LocalId, StmtId};

/// Every code this crate can emit.
pub const DIAGNOSTIC_CODES: &[&str] = &[
    // names and types
    "E0101", "E0102", "E0103", "E0104", "E0105", "E0110", "E0111", "E0112", "E0113", "E0114",
    "E0115", "E0120", "E0121", "E0122", "E0123", "E0124", "E0125", "E0126", "E0127", "E0128",
    "E0129", "E0130", "W0101", "W0102", // uniform / varying
    "E0201", "E0202", "E0203", "E0204", "E0205", "E0206", "E0207", "E0208",
    // overloads and calls
    "E0301", "E0302", "E0303", "E0304", "E0305", "E0306", "E0307", "E0308", "E0309", "E0310",
    // statements and shading rules
    "E0401", "E0402", "E0403", "E0404", "E0405", "E0406", "E0407", "E0408", "E0409", "E0410",
    "E0411", "E0412", "E0413", "W0401", "W0402", "W0403", "W0404", "W0405",
    // linear algebra, Einstein summation, ranges
    "E0501", "E0502", "E0503", "E0504", "E0505", "E0506", "E0507", "E0508", "W0501", "W0502",
    // automatic fixed formats
    "E0510", "E0511",
];

/// Where in a body a diagnostic (or one of its labels) points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Anchor {
    Expr(ExprId),
    Stmt(StmtId),
    /// The name where a parameter or local is declared.
    LocalName(LocalId),
    /// The written type of a parameter or local.
    LocalType(LocalId),
    /// The function's name.
    FnName,
    /// The function's return type.
    FnRet,
}

/// A label that points into another item (a candidate, the prototype that
/// disagrees): the item's file and index in that file's item tree.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum LabelAt {
    Here(Anchor),
    Item(crate::item_tree::ItemLoc),
}

/// A diagnostic without positions.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct BodyDiag {
    pub code: &'static str,
    pub severity: Severity,
    pub message: String,
    pub at: Anchor,
    pub label: String,
    pub labels: Vec<(LabelAt, String)>,
    pub notes: Vec<String>,
    pub help: Option<String>,
    /// A fix a code action can apply: replace the text of the anchor with this.
    pub fix: Option<(Anchor, String)>,
}

impl BodyDiag {
    pub fn error(code: &'static str, at: Anchor, message: impl Into<String>) -> BodyDiag {
        BodyDiag {
            code,
            severity: Severity::Error,
            message: message.into(),
            at,
            label: String::new(),
            labels: Vec::new(),
            notes: Vec::new(),
            help: None,
            fix: None,
        }
    }
    pub fn warning(code: &'static str, at: Anchor, message: impl Into<String>) -> BodyDiag {
        BodyDiag {
            severity: Severity::Warning,
            ..BodyDiag::error(code, at, message)
        }
    }
    pub fn label(mut self, l: impl Into<String>) -> BodyDiag {
        self.label = l.into();
        self
    }
    pub fn with(mut self, at: Anchor, msg: impl Into<String>) -> BodyDiag {
        self.labels.push((LabelAt::Here(at), msg.into()));
        self
    }
    pub fn with_item(mut self, at: crate::item_tree::ItemLoc, msg: impl Into<String>) -> BodyDiag {
        self.labels.push((LabelAt::Item(at), msg.into()));
        self
    }
    pub fn note(mut self, n: impl Into<String>) -> BodyDiag {
        self.notes.push(n.into());
        self
    }
    pub fn fix(mut self, at: Anchor, replacement: impl Into<String>) -> BodyDiag {
        self.fix = Some((at, replacement.into()));
        self
    }
    pub fn help(mut self, h: impl Into<String>) -> BodyDiag {
        self.help = Some(h.into());
        self
    }
}
