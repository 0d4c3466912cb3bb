//! The printable host program: each function of a unit with its parameters and
//! locals (formats and uniform/varying as the semantic model decided) and its
//! statements, each marked `host` (runs on the host) or `emit` (emits varying
//! work).

use std::fmt::Write;

use pfman_hir::hir::{Body, Expr, ExprId, Stmt, StmtId};
use pfman_hir::infer::InferenceResult;
use pfman_hir::ty::Qual;

use crate::CompiledUnit;

fn q(inf: &InferenceResult, e: ExprId) -> &'static str {
    match inf.expr_type(e) {
        Some((_, Qual::Varying)) => "emit",
        _ => "host",
    }
}

fn expr(body: &Body, inf: &InferenceResult, e: ExprId) -> String {
    let ty = inf
        .expr_type(e)
        .map(|(t, _)| t.to_string())
        .unwrap_or_default();
    let s = match body.expr(e) {
        Expr::Missing => "?".into(),
        Expr::Number(n) => n.clone(),
        Expr::String(s) => s.clone(),
        Expr::Local(l) => body.local(*l).map(|x| x.name.clone()).unwrap_or_default(),
        Expr::Global(n) => n.clone(),
        Expr::Einstein(n) => format!("${n}"),
        Expr::Unary { op, expr: x } => format!("({op:?} {})", expr(body, inf, *x)),
        Expr::IncDec {
            op,
            prefix,
            expr: x,
        } => {
            format!(
                "({op:?}{} {})",
                if *prefix { " pre" } else { " post" },
                expr(body, inf, *x)
            )
        }
        Expr::Binary { op, lhs, rhs } => format!(
            "({} {} {})",
            expr(body, inf, *lhs),
            op.as_str(),
            expr(body, inf, *rhs)
        ),
        Expr::Assign { op, lhs, rhs } => format!(
            "({} {}= {})",
            expr(body, inf, *lhs),
            op.map_or("", |o| o.as_str()),
            expr(body, inf, *rhs)
        ),
        Expr::Comma { lhs, rhs } => {
            format!("({}, {})", expr(body, inf, *lhs), expr(body, inf, *rhs))
        }
        Expr::Ternary { cond, then, els } => format!(
            "({} ? {} : {})",
            expr(body, inf, *cond),
            expr(body, inf, *then),
            expr(body, inf, *els)
        ),
        Expr::Cast { expr: x, .. } => format!("(cast {})", expr(body, inf, *x)),
        Expr::Call { callee, args, .. } => {
            let a: Vec<String> = args.iter().map(|x| expr(body, inf, *x)).collect();
            format!("{callee}({})", a.join(", "))
        }
        Expr::BadCall { .. } => "?call".into(),
        Expr::Index { base, index } => {
            format!("{}[{}]", expr(body, inf, *base), expr(body, inf, *index))
        }
        Expr::InlineArray(items) => {
            let a: Vec<String> = items.iter().map(|x| expr(body, inf, *x)).collect();
            format!("{{{}}}", a.join(", "))
        }
        Expr::Paren(x) => return expr(body, inf, *x),
    };
    if matches!(body.expr(e), Expr::Number(_) | Expr::Local(_)) || ty.is_empty() {
        s
    } else {
        format!("{s}:{ty}")
    }
}

fn stmt(body: &Body, inf: &InferenceResult, s: StmtId, depth: usize, out: &mut String) {
    let pad = "  ".repeat(depth);
    match body.stmt(s) {
        Stmt::Expr(e) => {
            let _ = writeln!(out, "{pad}{} {}", q(inf, *e), expr(body, inf, *e));
        }
        Stmt::Decl(ds) => {
            for (l, init) in ds {
                let (ty, qual) = inf
                    .local_type(*l)
                    .cloned()
                    .unwrap_or((pfman_hir::ty::Ty::ERROR, Qual::Uniform));
                let name = body.local(*l).map(|x| x.name.clone()).unwrap_or_default();
                let init = init
                    .map(|e| format!(" = {}", expr(body, inf, e)))
                    .unwrap_or_default();
                let _ = writeln!(
                    out,
                    "{pad}{} let {name}: {} {ty}{init}",
                    if qual == Qual::Varying {
                        "emit"
                    } else {
                        "host"
                    },
                    qual.as_str()
                );
            }
        }
        Stmt::Block(items) => {
            for i in items {
                stmt(body, inf, *i, depth, out);
            }
        }
        Stmt::If { cond, then, els } => {
            let how = if q(inf, *cond) == "emit" {
                "emit if (enable mask)"
            } else {
                "host if"
            };
            let _ = writeln!(out, "{pad}{how} {}", expr(body, inf, *cond));
            stmt(body, inf, *then, depth + 1, out);
            if let Some(e) = els {
                let _ = writeln!(out, "{pad}else");
                stmt(body, inf, *e, depth + 1, out);
            }
        }
        Stmt::While { cond, body: b } => {
            let _ = writeln!(out, "{pad}host while {}", expr(body, inf, *cond));
            stmt(body, inf, *b, depth + 1, out);
        }
        Stmt::DoUntil { body: b, cond } => {
            let _ = writeln!(out, "{pad}host do");
            stmt(body, inf, *b, depth + 1, out);
            let _ = writeln!(out, "{pad}until {}", expr(body, inf, *cond));
        }
        Stmt::For {
            init,
            cond,
            step,
            body: b,
        } => {
            let _ = writeln!(out, "{pad}host for");
            if let Some(i) = init {
                stmt(body, inf, *i, depth + 1, out);
            }
            if let Some(c) = cond {
                let _ = writeln!(out, "{pad}  while {}", expr(body, inf, *c));
            }
            if let Some(st) = step {
                let _ = writeln!(out, "{pad}  step {}", expr(body, inf, *st));
            }
            stmt(body, inf, *b, depth + 1, out);
        }
        Stmt::Break => {
            let _ = writeln!(out, "{pad}break");
        }
        Stmt::Continue => {
            let _ = writeln!(out, "{pad}continue");
        }
        Stmt::Return(e) => {
            let v = e.map(|e| expr(body, inf, e)).unwrap_or_default();
            let _ = writeln!(out, "{pad}return {v}");
        }
        Stmt::Light {
            kind,
            args,
            body: b,
        } => {
            let a: Vec<String> = args.iter().map(|x| expr(body, inf, *x)).collect();
            let _ = writeln!(
                out,
                "{pad}{} ({})  [per light, enable mask]",
                kind.as_str(),
                a.join(", ")
            );
            stmt(body, inf, *b, depth + 1, out);
        }
        Stmt::Typedef | Stmt::Empty => {}
    }
}

impl CompiledUnit {
    /// The host program as text.
    pub fn ir_text(&self) -> String {
        let mut out = String::new();
        let mut keys: Vec<_> = self.funcs.keys().copied().collect();
        keys.sort_by_key(|k| (*k != self.root, *k));
        for k in keys {
            let Some(f) = self.funcs.get(&k) else {
                continue;
            };
            let _ = writeln!(out, "fn {} ({})", f.name, self.file_path(f.file));
            for p in &f.sig.params {
                let _ = writeln!(
                    out,
                    "  param {}: {} {}{}",
                    p.name,
                    p.qual.as_str(),
                    p.ty,
                    if p.is_rc { " (rendering context)" } else { "" }
                );
            }
            if let Some(r) = f.body.root {
                stmt(&f.body, &f.inf, r, 1, &mut out);
            }
        }
        out
    }
}
