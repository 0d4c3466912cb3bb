//! Lowering from pfman-syntax's AST: types, constant expressions, the item tree
//! with its AST id map, and function bodies with their source maps.

use std::collections::HashMap;

use pfman_syntax::ast::{self, AstNode};
use pfman_syntax::{SyntaxKind, SyntaxNode, TextRange};

use crate::diag::{Anchor, BodyDiag};
use crate::hir::{
    Attr, BaseRef, BinOp, Body, CExpr, Expr, ExprId, IncDec, LightStmt, Local, LocalId,
    ShadingKind, Stmt, StmtId, TypeRef, UnaryOp,
};
use crate::item_tree::{DeclItem, FunctionItem, Item, ItemTree, ParamItem};
use crate::shared::Shared;
use crate::ty::Qual;

// ---------------------------------------------------------------- types

pub fn lower_type_ref(t: Option<ast::TypeRef>) -> TypeRef {
    let Some(t) = t else {
        return TypeRef::default();
    };
    let mut out = TypeRef::default();
    for (q, _) in t.qualifiers() {
        match q {
            ast::Qualifier::Uniform => out.qual = Some(Qual::Uniform),
            ast::Qualifier::Varying => out.qual = Some(Qual::Varying),
            ast::Qualifier::Signed => out.signed = Some(true),
            ast::Qualifier::Unsigned => out.signed = Some(false),
            ast::Qualifier::Unit => out.attrs.push(Attr::Unit),
            ast::Qualifier::TransformAsVector => out.attrs.push(Attr::TransformAsVector),
            ast::Qualifier::TransformAsNormal => out.attrs.push(Attr::TransformAsNormal),
            ast::Qualifier::TransformAsPoint => out.attrs.push(Attr::TransformAsPoint),
            ast::Qualifier::TransformAsPlane => out.attrs.push(Attr::TransformAsPlane),
            ast::Qualifier::TransformAsTexture => out.attrs.push(Attr::TransformAsTexture),
        }
    }
    out.base = if let Some(kw) = t.base_keyword() {
        match kw.kind() {
            SyntaxKind::VOID_KW => BaseRef::Void,
            SyntaxKind::FLOAT_KW => BaseRef::Float,
            SyntaxKind::SURFACE_KW => BaseRef::Shading(ShadingKind::Surface),
            SyntaxKind::LIGHT_KW => BaseRef::Shading(ShadingKind::Light),
            SyntaxKind::PRIMITIVE_KW => BaseRef::Shading(ShadingKind::Primitive),
            SyntaxKind::INTERPOLATOR_KW => BaseRef::Shading(ShadingKind::Interpolator),
            SyntaxKind::IMAGE_KW => BaseRef::Shading(ShadingKind::Image),
            _ => BaseRef::Missing,
        }
    } else if let Some(f) = t.fixed_type() {
        if f.has_args() {
            BaseRef::Fixed {
                size: lower_cexpr(f.size()),
                exp: lower_cexpr(f.exponent()),
            }
        } else {
            BaseRef::BareFixed
        }
    } else if let Some(n) = t.type_name() {
        BaseRef::Named(n.text())
    } else {
        BaseRef::Missing
    };
    out.dims = t.dims().map(|d| lower_cexpr(d.expr())).collect();
    out
}

pub fn lower_cexpr(e: Option<ast::Expr>) -> CExpr {
    let Some(e) = e else {
        return CExpr::Missing;
    };
    match e {
        ast::Expr::Literal(l) => match l.kind() {
            Some(ast::LiteralKind::Int | ast::LiteralKind::Float) => {
                CExpr::Number(l.token().map(|t| t.text().to_string()).unwrap_or_default())
            }
            _ => CExpr::NotConst,
        },
        ast::Expr::NameRef(n) => CExpr::Name(n.text()),
        ast::Expr::ParenExpr(p) => CExpr::Paren(Box::new(lower_cexpr(p.expr()))),
        ast::Expr::PrefixExpr(p) => match p.op_kind() {
            Some(ast::PrefixOp::Neg) => {
                CExpr::Unary(UnaryOp::Neg, Box::new(lower_cexpr(p.operand())))
            }
            Some(ast::PrefixOp::Not) => {
                CExpr::Unary(UnaryOp::Not, Box::new(lower_cexpr(p.operand())))
            }
            _ => CExpr::NotConst,
        },
        ast::Expr::BinExpr(b) => match b.op_kind().and_then(plain_binop) {
            Some(op) => CExpr::Binary(
                op,
                Box::new(lower_cexpr(b.lhs())),
                Box::new(lower_cexpr(b.rhs())),
            ),
            None => CExpr::NotConst,
        },
        ast::Expr::CallExpr(c) => match c.callee_name() {
            Some(n) => CExpr::Call(n.text(), c.args().map(|a| lower_cexpr(Some(a))).collect()),
            None => CExpr::NotConst,
        },
        ast::Expr::InlineArray(a) => {
            CExpr::Array(a.elements().map(|x| lower_cexpr(Some(x))).collect())
        }
        ast::Expr::CastExpr(c) => CExpr::Cast(
            Box::new(lower_type_ref(c.ty())),
            Box::new(lower_cexpr(c.expr())),
        ),
        ast::Expr::ErrorNode(_) => CExpr::Missing,
        _ => CExpr::NotConst,
    }
}

fn plain_binop(op: ast::BinOp) -> Option<BinOp> {
    Some(match op {
        ast::BinOp::Caret => BinOp::Caret,
        ast::BinOp::Mul => BinOp::Mul,
        ast::BinOp::Div => BinOp::Div,
        ast::BinOp::Rem => BinOp::Rem,
        ast::BinOp::Add => BinOp::Add,
        ast::BinOp::Sub => BinOp::Sub,
        ast::BinOp::BitAnd => BinOp::BitAnd,
        ast::BinOp::BitOr => BinOp::BitOr,
        ast::BinOp::Shl => BinOp::Shl,
        ast::BinOp::Shr => BinOp::Shr,
        ast::BinOp::Lt => BinOp::Lt,
        ast::BinOp::Le => BinOp::Le,
        ast::BinOp::Ge => BinOp::Ge,
        ast::BinOp::Gt => BinOp::Gt,
        ast::BinOp::Eq => BinOp::Eq,
        ast::BinOp::Ne => BinOp::Ne,
        ast::BinOp::And => BinOp::And,
        ast::BinOp::Or => BinOp::Or,
        _ => return None,
    })
}

// ---------------------------------------------------------------- items

/// Where an item is in its file (positions only; the item tree has none).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct ItemSpans {
    /// The item's node (a function, or a typedef / declaration statement).
    pub node: TextRange,
    pub kind: SyntaxKind,
    /// The declared name.
    pub name: Option<TextRange>,
    /// The return type (functions) or the declared type.
    pub ty: Option<TextRange>,
    /// Per parameter: name, type, default.
    pub params: Vec<(Option<TextRange>, Option<TextRange>, Option<TextRange>)>,
    /// The initializer of a top-level variable.
    pub init: Option<TextRange>,
}

/// The AST id map: item index → where it is.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct AstIdMap {
    pub items: Shared<Vec<ItemSpans>>,
}

/// The `//` / `/* */` comments just before `node` (doc comments: `///` lines are
/// stripped of their slashes).
fn doc_comment(node: &SyntaxNode) -> String {
    let mut lines = Vec::new();
    let mut el = node.prev_sibling_or_token();
    // a doc comment may also sit inside the node, before its first token
    let mut inner: Vec<String> = Vec::new();
    for c in node.children_with_tokens() {
        match c.kind() {
            SyntaxKind::COMMENT => {
                if let Some(t) = c.as_token() {
                    inner.push(t.text().to_string());
                }
            }
            SyntaxKind::WHITESPACE => {}
            _ => break,
        }
    }
    while let Some(e) = el {
        match e.kind() {
            SyntaxKind::COMMENT => {
                if let Some(t) = e.as_token() {
                    lines.push(t.text().to_string());
                }
            }
            SyntaxKind::WHITESPACE => {
                let newlines = e.as_token().map_or(0, |t| t.text().matches('\n').count());
                if newlines > 1 {
                    break;
                }
            }
            _ => break,
        }
        el = e.prev_sibling_or_token();
    }
    lines.reverse();
    lines.extend(inner);
    lines
        .iter()
        .map(|l| {
            l.trim_start_matches('/')
                .trim_start_matches('*')
                .trim_end_matches("*/")
                .trim()
                .to_string()
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn range_of<N: AstNode>(n: &Option<N>) -> Option<TextRange> {
    n.as_ref().map(|x| x.syntax().text_range())
}

/// The item tree and AST id map of a parsed file.
pub fn lower_items(root: &ast::SourceFile) -> (ItemTree, AstIdMap) {
    let mut tree = ItemTree::default();
    let mut map = AstIdMap::default();
    for item in root.items() {
        match item {
            ast::Item::Function(f) => {
                let name = f.name();
                let ret = f.ret_type();
                let params: Vec<ast::Param> = f.params().collect();
                tree.items.push(Item::Function(FunctionItem {
                    name: name.as_ref().map(|n| n.text()).unwrap_or_default(),
                    ret: lower_type_ref(ret.clone()),
                    params: params
                        .iter()
                        .map(|p| ParamItem {
                            name: p.name().map(|n| n.text()).unwrap_or_default(),
                            ty: lower_type_ref(p.ty()),
                            name_dims: p.dims().map(|d| lower_cexpr(d.expr())).collect(),
                            default: p.default_value().map(|d| lower_cexpr(Some(d))),
                        })
                        .collect(),
                    extern_abi: f.extern_spec().and_then(|e| e.linkage()).map(|l| match l {
                        ast::Linkage::C => "C".to_string(),
                        ast::Linkage::Cpp => "C++".to_string(),
                    }),
                    has_body: f.body().is_some(),
                    doc: doc_comment(f.syntax()),
                }));
                map.items.push(ItemSpans {
                    node: f.syntax().text_range(),
                    kind: SyntaxKind::FUNCTION,
                    name: range_of(&name),
                    ty: range_of(&ret),
                    params: params
                        .iter()
                        .map(|p| {
                            (
                                range_of(&p.name()),
                                range_of(&p.ty()),
                                range_of(&p.default_value()),
                            )
                        })
                        .collect(),
                    init: None,
                });
            }
            ast::Item::Typedef(t) => {
                let ty = t.ty();
                let doc = doc_comment(t.syntax());
                for d in t.declarators() {
                    tree.items
                        .push(Item::Typedef(decl_item(&ty, &d, doc.clone())));
                    map.items
                        .push(decl_spans(t.syntax(), SyntaxKind::TYPEDEF, &ty, &d));
                }
            }
            ast::Item::VarDecl(v) => {
                let ty = v.ty();
                let doc = doc_comment(v.syntax());
                for d in v.declarators() {
                    tree.items.push(Item::Var(decl_item(&ty, &d, doc.clone())));
                    map.items
                        .push(decl_spans(v.syntax(), SyntaxKind::VAR_DECL, &ty, &d));
                }
            }
            ast::Item::ErrorNode(_) => {}
        }
    }
    (tree, map)
}

fn decl_item(ty: &Option<ast::TypeRef>, d: &ast::Declarator, doc: String) -> DeclItem {
    DeclItem {
        name: d.name().map(|n| n.text()).unwrap_or_default(),
        ty: lower_type_ref(ty.clone()),
        name_dims: d.dims().map(|x| lower_cexpr(x.expr())).collect(),
        init: d.initializer().map(|e| lower_cexpr(Some(e))),
        doc,
    }
}

fn decl_spans(
    node: &SyntaxNode,
    kind: SyntaxKind,
    ty: &Option<ast::TypeRef>,
    d: &ast::Declarator,
) -> ItemSpans {
    ItemSpans {
        node: node.text_range(),
        kind,
        name: range_of(&d.name()),
        ty: range_of(ty),
        params: Vec::new(),
        init: range_of(&d.initializer()),
    }
}

// ---------------------------------------------------------------- bodies

/// Ranges of a body's parts, relative to the start of the function's node
/// (its arrays [`Shared`], as the body's).
#[derive(Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct BodySourceMap {
    pub exprs: Shared<Vec<TextRange>>,
    pub stmts: Shared<Vec<TextRange>>,
    pub local_names: Shared<Vec<TextRange>>,
    pub local_types: Shared<Vec<TextRange>>,
    /// The scope each local is visible in (its block, or the function for
    /// parameters).
    pub local_scopes: Shared<Vec<TextRange>>,
    pub fn_name: Option<TextRange>,
    pub ret_type: Option<TextRange>,
    pub fn_range: TextRange,
}

impl BodySourceMap {
    pub fn anchor(&self, a: Anchor) -> TextRange {
        let r = match a {
            Anchor::Expr(e) => self.exprs.get(e.index()).copied(),
            Anchor::Stmt(s) => self.stmts.get(s.index()).copied(),
            Anchor::LocalName(l) => self.local_names.get(l.index()).copied(),
            Anchor::LocalType(l) => self.local_types.get(l.index()).copied(),
            Anchor::FnName => self.fn_name,
            Anchor::FnRet => self.ret_type.or(self.fn_name),
        };
        r.unwrap_or(self.fn_range)
    }

    /// The innermost expression covering `offset` (relative), for the IDE.
    pub fn expr_at(&self, offset: pfman_syntax::TextSize) -> Option<ExprId> {
        self.exprs
            .iter()
            .enumerate()
            .filter(|(_, r)| r.contains_inclusive(offset))
            .min_by_key(|(_, r)| r.len())
            .map(|(i, _)| ExprId(i as u32))
    }
}

struct BodyLower {
    body: Body,
    map: BodySourceMap,
    scopes: Vec<HashMap<String, LocalId>>,
    scope_ranges: Vec<TextRange>,
}

/// Lowers a function whose node is the root of its own tree (so every range is
/// relative to the function's start).
pub fn lower_body(f: &ast::Function) -> (Body, BodySourceMap) {
    let mut l = BodyLower {
        body: Body::default(),
        map: BodySourceMap {
            fn_range: f.syntax().text_range(),
            fn_name: range_of(&f.name()),
            ret_type: range_of(&f.ret_type()),
            ..BodySourceMap::default()
        },
        scopes: vec![HashMap::new()],
        scope_ranges: vec![f.syntax().text_range()],
    };
    for p in f.params() {
        let name = p.name();
        let text = name.as_ref().map(|n| n.text()).unwrap_or_default();
        let param_index = l.body.params.len();
        let id = l.declare(
            Local {
                name: text,
                ty: lower_type_ref(p.ty()),
                name_dims: p.dims().map(|d| lower_cexpr(d.expr())).collect(),
                param: Some(param_index),
            },
            range_of(&name).unwrap_or(p.syntax().text_range()),
            range_of(&p.ty()).unwrap_or(p.syntax().text_range()),
        );
        l.body.params.push(id);
    }
    if let Some(b) = f.body() {
        let root = l.block(&b);
        l.body.root = Some(root);
    }
    (l.body, l.map)
}

impl BodyLower {
    fn declare(&mut self, local: Local, name_range: TextRange, ty_range: TextRange) -> LocalId {
        let id = LocalId(self.body.locals.len() as u32);
        let name = local.name.clone();
        self.body.locals.push(local);
        self.map.local_names.push(name_range);
        self.map.local_types.push(ty_range);
        let scope = self
            .scope_ranges
            .last()
            .copied()
            .unwrap_or(self.map.fn_range);
        self.map.local_scopes.push(scope);
        if let Some(scope) = self.scopes.last_mut()
            && !name.is_empty()
            && let Some(prev) = scope.insert(name.clone(), id)
        {
            {
                let what = if self
                    .body
                    .locals
                    .get(prev.index())
                    .is_some_and(|l| l.param.is_some())
                {
                    "parameter"
                } else {
                    "variable"
                };
                self.body.lower_diags.push(
                    BodyDiag::error(
                        "E0102",
                        Anchor::LocalName(id),
                        format!("`{name}` is declared twice in the same scope"),
                    )
                    .label("declared again here")
                    .with(
                        Anchor::LocalName(prev),
                        format!("the first `{name}` ({what})"),
                    )
                    .help("rename one of them, or declare the second in an inner block"),
                );
            }
        }
        id
    }

    fn lookup(&self, name: &str) -> Option<LocalId> {
        self.scopes.iter().rev().find_map(|s| s.get(name).copied())
    }

    fn alloc_expr(&mut self, e: Expr, r: TextRange) -> ExprId {
        let id = ExprId(self.body.exprs.len() as u32);
        self.body.exprs.push(e);
        self.map.exprs.push(r);
        id
    }

    fn alloc_stmt(&mut self, s: Stmt, r: TextRange) -> StmtId {
        let id = StmtId(self.body.stmts.len() as u32);
        self.body.stmts.push(s);
        self.map.stmts.push(r);
        id
    }

    fn missing(&mut self, r: TextRange) -> ExprId {
        self.alloc_expr(Expr::Missing, r)
    }

    fn opt_expr(&mut self, e: Option<ast::Expr>, fallback: TextRange) -> ExprId {
        match e {
            Some(e) => self.expr(&e),
            None => self.missing(fallback),
        }
    }

    fn block(&mut self, b: &ast::Block) -> StmtId {
        self.scopes.push(HashMap::new());
        self.scope_ranges.push(b.syntax().text_range());
        let stmts: Vec<StmtId> = b.stmts().map(|s| self.stmt(&s)).collect();
        self.scopes.pop();
        self.scope_ranges.pop();
        self.alloc_stmt(Stmt::Block(stmts), b.syntax().text_range())
    }

    fn opt_stmt(&mut self, s: Option<ast::Stmt>, fallback: TextRange) -> StmtId {
        match s {
            Some(s) => self.stmt(&s),
            None => self.alloc_stmt(Stmt::Empty, fallback),
        }
    }

    /// A statement in a position that is not a block of its own (a loop or `if`
    /// body) still gets its own scope for declarations.
    fn scoped_stmt(&mut self, s: Option<ast::Stmt>, fallback: TextRange) -> StmtId {
        self.scopes.push(HashMap::new());
        self.scope_ranges
            .push(s.as_ref().map_or(fallback, |x| x.syntax().text_range()));
        let id = self.opt_stmt(s, fallback);
        self.scopes.pop();
        self.scope_ranges.pop();
        id
    }

    fn stmt(&mut self, s: &ast::Stmt) -> StmtId {
        let r = s.syntax().text_range();
        match s {
            ast::Stmt::Block(b) => self.block(b),
            ast::Stmt::ExprStmt(e) => {
                let x = self.opt_expr(e.expr(), r);
                self.alloc_stmt(Stmt::Expr(x), r)
            }
            ast::Stmt::EmptyStmt(_) | ast::Stmt::ErrorNode(_) => self.alloc_stmt(Stmt::Empty, r),
            ast::Stmt::VarDecl(v) => {
                let ty = lower_type_ref(v.ty());
                let ty_range = range_of(&v.ty()).unwrap_or(r);
                let mut decls = Vec::new();
                for d in v.declarators() {
                    let init = d.initializer().map(|e| self.expr(&e));
                    let name = d.name();
                    let id = self.declare(
                        Local {
                            name: name.as_ref().map(|n| n.text()).unwrap_or_default(),
                            ty: ty.clone(),
                            name_dims: d.dims().map(|x| lower_cexpr(x.expr())).collect(),
                            param: None,
                        },
                        range_of(&name).unwrap_or(d.syntax().text_range()),
                        ty_range,
                    );
                    decls.push((id, init));
                }
                self.alloc_stmt(Stmt::Decl(decls), r)
            }
            ast::Stmt::Typedef(_) => self.alloc_stmt(Stmt::Typedef, r),
            ast::Stmt::IfStmt(i) => {
                let cond = self.opt_expr(i.condition(), r);
                let then = self.scoped_stmt(i.then_branch(), r);
                let els = i.else_branch().map(|e| self.scoped_stmt(Some(e), r));
                self.alloc_stmt(Stmt::If { cond, then, els }, r)
            }
            ast::Stmt::WhileStmt(w) => {
                let cond = self.opt_expr(w.condition(), r);
                let body = self.scoped_stmt(w.body(), r);
                self.alloc_stmt(Stmt::While { cond, body }, r)
            }
            ast::Stmt::DoStmt(d) => {
                let body = self.scoped_stmt(d.body(), r);
                let cond = self.opt_expr(d.condition(), r);
                self.alloc_stmt(Stmt::DoUntil { body, cond }, r)
            }
            ast::Stmt::ForStmt(f) => {
                // a declaration as the initialization is a syntax error (E0005),
                // but its names are scoped to the loop so that no second error
                // follows from them
                self.scopes.push(HashMap::new());
                self.scope_ranges.push(r);
                let init = match (f.init(), f.init_decl()) {
                    (Some(e), _) => {
                        let er = e.syntax().text_range();
                        let x = self.expr(&e);
                        Some(self.alloc_stmt(Stmt::Expr(x), er))
                    }
                    (None, Some(d)) => Some(self.stmt(&ast::Stmt::VarDecl(d))),
                    (None, None) => None,
                };
                let cond = f.condition().map(|e| self.expr(&e));
                let step = f.step().map(|e| self.expr(&e));
                let body = self.scoped_stmt(f.body(), r);
                self.scopes.pop();
                self.scope_ranges.pop();
                self.alloc_stmt(
                    Stmt::For {
                        init,
                        cond,
                        step,
                        body,
                    },
                    r,
                )
            }
            ast::Stmt::BreakStmt(_) => self.alloc_stmt(Stmt::Break, r),
            ast::Stmt::ContinueStmt(_) => self.alloc_stmt(Stmt::Continue, r),
            ast::Stmt::ReturnStmt(ret) => {
                let v = ret.expr().map(|e| self.expr(&e));
                self.alloc_stmt(Stmt::Return(v), r)
            }
            ast::Stmt::IlluminanceStmt(x) => {
                let args: Vec<ExprId> = x.args().map(|a| self.expr(&a)).collect();
                let body = self.scoped_stmt(x.body(), r);
                self.alloc_stmt(
                    Stmt::Light {
                        kind: LightStmt::Illuminance,
                        args,
                        body,
                    },
                    r,
                )
            }
            ast::Stmt::IlluminateStmt(x) => {
                let args: Vec<ExprId> = x.args().map(|a| self.expr(&a)).collect();
                let body = self.scoped_stmt(x.body(), r);
                self.alloc_stmt(
                    Stmt::Light {
                        kind: LightStmt::Illuminate,
                        args,
                        body,
                    },
                    r,
                )
            }
            ast::Stmt::SolarStmt(x) => {
                let args: Vec<ExprId> = x.args().map(|a| self.expr(&a)).collect();
                let body = self.scoped_stmt(x.body(), r);
                self.alloc_stmt(
                    Stmt::Light {
                        kind: LightStmt::Solar,
                        args,
                        body,
                    },
                    r,
                )
            }
        }
    }

    fn expr(&mut self, e: &ast::Expr) -> ExprId {
        let r = e.syntax().text_range();
        let x = match e {
            ast::Expr::Literal(l) => match l.kind() {
                Some(ast::LiteralKind::String) => {
                    Expr::String(l.string_value().unwrap_or_default())
                }
                Some(_) => {
                    Expr::Number(l.token().map(|t| t.text().to_string()).unwrap_or_default())
                }
                None => Expr::Missing,
            },
            ast::Expr::NameRef(n) => {
                let text = n.text();
                match self.lookup(&text) {
                    Some(l) => Expr::Local(l),
                    None if text.is_empty() => Expr::Missing,
                    None => Expr::Global(text),
                }
            }
            ast::Expr::EinsteinIndex(i) => match i.index() {
                Some(n) => Expr::Einstein(n),
                None => Expr::Missing,
            },
            ast::Expr::ParenExpr(p) => {
                let inner = self.opt_expr(p.expr(), r);
                Expr::Paren(inner)
            }
            ast::Expr::PrefixExpr(p) => {
                let operand = self.opt_expr(p.operand(), r);
                match p.op_kind() {
                    Some(ast::PrefixOp::Inc) => Expr::IncDec {
                        op: IncDec::Inc,
                        prefix: true,
                        expr: operand,
                    },
                    Some(ast::PrefixOp::Dec) => Expr::IncDec {
                        op: IncDec::Dec,
                        prefix: true,
                        expr: operand,
                    },
                    Some(ast::PrefixOp::Neg) => Expr::Unary {
                        op: UnaryOp::Neg,
                        expr: operand,
                    },
                    Some(ast::PrefixOp::Not) => Expr::Unary {
                        op: UnaryOp::Not,
                        expr: operand,
                    },
                    None => Expr::Paren(operand),
                }
            }
            ast::Expr::PostfixExpr(p) => {
                let operand = self.opt_expr(p.operand(), r);
                match p.op_kind() {
                    Some(ast::PostfixOp::Dec) => Expr::IncDec {
                        op: IncDec::Dec,
                        prefix: false,
                        expr: operand,
                    },
                    _ => Expr::IncDec {
                        op: IncDec::Inc,
                        prefix: false,
                        expr: operand,
                    },
                }
            }
            ast::Expr::BinExpr(b) => {
                let lhs = self.opt_expr(b.lhs(), r);
                let rhs = self.opt_expr(b.rhs(), r);
                match b.op_kind() {
                    Some(ast::BinOp::Assign) => Expr::Assign { op: None, lhs, rhs },
                    Some(ast::BinOp::Comma) => Expr::Comma { lhs, rhs },
                    Some(op) if op.is_assignment() => Expr::Assign {
                        op: op.compound_op().and_then(plain_binop),
                        lhs,
                        rhs,
                    },
                    Some(op) => match plain_binop(op) {
                        Some(op) => Expr::Binary { op, lhs, rhs },
                        None => Expr::Missing,
                    },
                    None => Expr::Missing,
                }
            }
            ast::Expr::ConditionalExpr(c) => {
                let cond = self.opt_expr(c.condition(), r);
                let then = self.opt_expr(c.then_expr(), r);
                let els = self.opt_expr(c.else_expr(), r);
                Expr::Ternary { cond, then, els }
            }
            ast::Expr::CastExpr(c) => {
                let inner = self.opt_expr(c.expr(), r);
                Expr::Cast {
                    ty: Box::new(lower_type_ref(c.ty())),
                    expr: inner,
                }
            }
            ast::Expr::CallExpr(c) => {
                let args: Vec<ExprId> = c.args().map(|a| self.expr(&a)).collect();
                match c.callee_name() {
                    Some(n) => {
                        let name = n.text();
                        Expr::Call {
                            shadowed_by: self.lookup(&name),
                            callee: name,
                            args,
                        }
                    }
                    None => {
                        let callee = self.opt_expr(c.callee(), r);
                        Expr::BadCall { callee, args }
                    }
                }
            }
            ast::Expr::IndexExpr(i) => {
                let base = self.opt_expr(i.base(), r);
                let index = self.opt_expr(i.index(), r);
                Expr::Index { base, index }
            }
            ast::Expr::InlineArray(a) => {
                let items: Vec<ExprId> = a.elements().map(|x| self.expr(&x)).collect();
                Expr::InlineArray(items)
            }
            ast::Expr::ErrorNode(_) => Expr::Missing,
        };
        self.alloc_expr(x, r)
    }
}
