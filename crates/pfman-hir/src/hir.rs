//! The lowered, position-free form of declarations and function bodies.
//!
//! Nothing here holds a text range: positions live in the separate source maps
//! (`crate::body::BodySourceMap`, the item tree's AST ids), so an edit that moves
//! text without changing it leaves these values equal and salsa reuses everything
//! computed from them.

use crate::shared::Shared;
use crate::ty::Qual;

/// A written type, before typedefs and constants are resolved.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct TypeRef {
    /// `uniform` / `varying`, if written.
    pub qual: Option<Qual>,
    /// `signed` (true) / `unsigned` (false), if written.
    pub signed: Option<bool>,
    pub attrs: Vec<Attr>,
    pub base: BaseRef,
    /// Dimensions written after the base type (`float[3]`), outermost first.
    pub dims: Vec<CExpr>,
}

/// A parameter attribute (`unit`, `transform_as_*`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Attr {
    Unit,
    TransformAsVector,
    TransformAsNormal,
    TransformAsPoint,
    TransformAsPlane,
    TransformAsTexture,
}

/// The kind of a shading function: the syntax's, one type for the whole toolkit.
pub use pfman_syntax::ast::ShadingKind;

#[derive(Clone, Debug, PartialEq, Eq, Hash, Default)]
pub enum BaseRef {
    Void,
    Float,
    /// `fixed<size, exponent>`.
    Fixed {
        size: CExpr,
        exp: CExpr,
    },
    /// A bare `fixed` (automatic formats are not supported yet).
    BareFixed,
    /// A typedef'd name.
    Named(String),
    /// `surface`, `light`, … as a return type.
    Shading(ShadingKind),
    /// Not written or not parsable (already reported by the parser).
    #[default]
    Missing,
}

/// A constant expression in a declaration (array sizes, fixed parameters,
/// top-level constants, parameter defaults), evaluated by `crate::consteval`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum CExpr {
    Number(String),
    Name(String),
    Unary(UnaryOp, Box<CExpr>),
    Binary(BinOp, Box<CExpr>, Box<CExpr>),
    Call(String, Vec<CExpr>),
    Array(Vec<CExpr>),
    Paren(Box<CExpr>),
    Cast(Box<TypeRef>, Box<CExpr>),
    /// An expression form that is never constant (an assignment, `x++`, …).
    NotConst,
    Missing,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UnaryOp {
    Neg,
    Plus,
    Not,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Rem,
    /// `^`: xor between identical fixed formats, the cross product of 3-vectors.
    Caret,
    BitAnd,
    BitOr,
    Shl,
    Shr,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

impl BinOp {
    pub fn as_str(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Rem => "%",
            BinOp::Caret => "^",
            BinOp::BitAnd => "&",
            BinOp::BitOr => "|",
            BinOp::Shl => "<<",
            BinOp::Shr => ">>",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Eq => "==",
            BinOp::Ne => "!=",
            BinOp::And => "&&",
            BinOp::Or => "||",
        }
    }
    pub fn is_comparison(self) -> bool {
        matches!(
            self,
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne
        )
    }
}

macro_rules! id {
    ($name:ident) => {
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(pub u32);
        impl $name {
            pub fn index(self) -> usize {
                self.0 as usize
            }
        }
    };
}
id!(ExprId);
id!(StmtId);
id!(LocalId);

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum IncDec {
    Inc,
    Dec,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Expr {
    Missing,
    Number(String),
    String(String),
    /// A parameter or local, resolved through the body's scopes.
    Local(LocalId),
    /// A name not bound by any enclosing scope: a top-level constant (or an error).
    Global(String),
    /// An Einstein summation index `$n`.
    Einstein(u32),
    Unary {
        op: UnaryOp,
        expr: ExprId,
    },
    /// `++x`, `--x`, `x++`, `x--`.
    IncDec {
        op: IncDec,
        prefix: bool,
        expr: ExprId,
    },
    Binary {
        op: BinOp,
        lhs: ExprId,
        rhs: ExprId,
    },
    /// `=` (op `None`) and the compound assignments.
    Assign {
        op: Option<BinOp>,
        lhs: ExprId,
        rhs: ExprId,
    },
    /// `a, b`.
    Comma {
        lhs: ExprId,
        rhs: ExprId,
    },
    Ternary {
        cond: ExprId,
        then: ExprId,
        els: ExprId,
    },
    /// The written type is boxed: it is large, and casts are few, so every
    /// other expression stays small.
    Cast {
        ty: Box<TypeRef>,
        expr: ExprId,
    },
    /// A call of a named function.
    Call {
        callee: String,
        args: Vec<ExprId>,
        /// A parameter or local of that name hides the function here.
        shadowed_by: Option<LocalId>,
    },
    /// A call whose callee is not a plain name.
    BadCall {
        callee: ExprId,
        args: Vec<ExprId>,
    },
    Index {
        base: ExprId,
        index: ExprId,
    },
    InlineArray(Vec<ExprId>),
    Paren(ExprId),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LightStmt {
    Illuminance,
    Illuminate,
    Solar,
}

impl LightStmt {
    pub fn as_str(self) -> &'static str {
        match self {
            LightStmt::Illuminance => "illuminance",
            LightStmt::Illuminate => "illuminate",
            LightStmt::Solar => "solar",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Stmt {
    Expr(ExprId),
    /// `type a = …, b[3];`: the declared locals with their initializers.
    Decl(Vec<(LocalId, Option<ExprId>)>),
    Block(Vec<StmtId>),
    If {
        cond: ExprId,
        then: StmtId,
        els: Option<StmtId>,
    },
    While {
        cond: ExprId,
        body: StmtId,
    },
    /// `do body until (cond);`
    DoUntil {
        body: StmtId,
        cond: ExprId,
    },
    For {
        init: Option<StmtId>,
        cond: Option<ExprId>,
        step: Option<ExprId>,
        body: StmtId,
    },
    Break,
    Continue,
    Return(Option<ExprId>),
    Light {
        kind: LightStmt,
        args: Vec<ExprId>,
        body: StmtId,
    },
    /// A `typedef` inside a function (an error).
    Typedef,
    Empty,
}

/// A parameter or local variable.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Local {
    pub name: String,
    pub ty: TypeRef,
    /// Dimensions written after the name, outermost first.
    pub name_dims: Vec<CExpr>,
    /// `Some(i)` for the i-th parameter.
    pub param: Option<usize>,
}

/// A function body: parameters first among the locals, then the statements.
/// Its arrays are [`Shared`], so the `body` query and the code generator keep
/// the lowered body once, not a copy each.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct Body {
    pub exprs: Shared<Vec<Expr>>,
    pub stmts: Shared<Vec<Stmt>>,
    pub locals: Shared<Vec<Local>>,
    pub params: Vec<LocalId>,
    /// The body block; `None` for a prototype.
    pub root: Option<StmtId>,
    /// Problems found while lowering (a name declared twice in one scope).
    pub lower_diags: Shared<Vec<crate::diag::BodyDiag>>,
}

impl Body {
    pub fn expr(&self, id: ExprId) -> &Expr {
        self.exprs.get(id.index()).unwrap_or(&Expr::Missing)
    }
    pub fn stmt(&self, id: StmtId) -> &Stmt {
        self.stmts.get(id.index()).unwrap_or(&Stmt::Empty)
    }
    pub fn local(&self, id: LocalId) -> Option<&Local> {
        self.locals.get(id.index())
    }
    /// Strips parentheses.
    pub fn unparen(&self, mut id: ExprId) -> ExprId {
        while let Expr::Paren(inner) = self.expr(id) {
            id = *inner;
        }
        id
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lowered_nodes_stay_small() {
        // a body holds one `Expr` per expression and one `Stmt` per statement:
        // large variants are boxed (docs/performance.md, the check's memory)
        assert!(
            std::mem::size_of::<Expr>() <= 64,
            "{}",
            std::mem::size_of::<Expr>()
        );
        assert!(
            std::mem::size_of::<Stmt>() <= 48,
            "{}",
            std::mem::size_of::<Stmt>()
        );
    }
}
