//! Code actions, offered only where the fix is certain.
//!
//! - A call of a function with one overload fails only because varying arguments
//!   go to uniform parameters: make those parameters `varying` (in the definition
//!   and every prototype), and the result too when the parameters alone make a
//!   uniform result varying (E0204); offered only when the files the change can
//!   affect, checked again with the edits applied, have fewer errors and no new
//!   one (a varying loop bound, E0203, has no such fix).
//! - A diagnostic that carries its own fix (the semantic model's `fix`: W0501's
//!   Einstein rewrite of a color product, E0101's "did you mean"): apply it, as
//!   the few tokens it inserts or replaces ([`token_edits`]), so the rest of the
//!   statement (its comments, its layout) stays as written.

use pfman_hir::env::Callee;
use pfman_hir::hir::{Expr, ExprId};
use pfman_hir::overload::{ArgInfo, ParamTy, check_candidate, rank_arg};
use pfman_hir::queries::{ast_id_map, file_env, fn_sig};
use pfman_hir::ty::Qual;

use pfman_syntax::SyntaxKind;

use crate::nav::TextEdit;
use crate::{
    Database, Db, Program, SourceFile, TextRange, TextSize, all_fns, program_files, same_function,
};

/// A code action: a title, the edits, and the diagnostic code it fixes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CodeAction {
    pub title: String,
    pub edits: Vec<TextEdit>,
    pub fixes: Option<String>,
    /// The range of the problem it fixes.
    pub range: TextRange,
}

/// The actions for the problems intersecting `range`.
pub fn code_actions(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    range: TextRange,
) -> Vec<CodeAction> {
    let mut out = fixes_of_diagnostics(db, program, file, range);
    let prelude = db.prelude();
    for f in all_fns(db, file) {
        for (i, e) in f.body.exprs.iter().enumerate() {
            let id = ExprId(i as u32);
            let Expr::Call {
                callee,
                args,
                shadowed_by: None,
            } = e
            else {
                continue;
            };
            if f.infer.calls.contains_key(&id) {
                continue;
            }
            let Some(call_range) = f.expr_range(id) else {
                continue;
            };
            if call_range.intersect(range).is_none() {
                continue;
            }
            let Some([cand]) = file_env(db, file).functions.get(callee).map(Vec::as_slice) else {
                continue;
            };
            let Callee::Fn(loc) = cand.callee else {
                continue;
            };
            if Some(loc.file) == prelude {
                continue;
            }
            let Some(sig) = fn_sig(db, loc.file, loc.index) else {
                continue;
            };
            let infos: Option<Vec<ArgInfo>> = args
                .iter()
                .map(|a| {
                    f.infer
                        .expr_type(*a)
                        .map(|(t, q)| ArgInfo::new(t.clone(), *q))
                })
                .collect();
            let Some(infos) = infos else { continue };
            // which parameters block the call only by their qualifier
            let mut fixed_sig = cand.sig.clone();
            let mut to_change = Vec::new();
            let mut certain = true;
            for (k, (p, a)) in cand.sig.params.iter().zip(&infos).enumerate() {
                let ParamTy::Concrete { ty, qual } = p else {
                    continue;
                };
                let literal = matches!(f.body.expr(f.body.unparen(args[k])), Expr::Number(_));
                match rank_arg(a, ty, *qual) {
                    Ok(_) => {}
                    Err(_)
                        if !literal
                            && a.qual == Qual::Varying
                            && *qual == Qual::Uniform
                            && rank_arg(a, ty, Qual::Varying).is_ok() =>
                    {
                        to_change.push(k);
                        if let Some(ParamTy::Concrete { qual, .. }) = fixed_sig.params.get_mut(k) {
                            *qual = Qual::Varying;
                        }
                    }
                    Err(_) => certain = false,
                }
            }
            if !certain || to_change.is_empty() || check_candidate(&fixed_sig, &infos).is_err() {
                continue;
            }
            // call-signature index → declared parameter index (px_rc_* are not passed)
            let declared: Vec<usize> = sig
                .params
                .iter()
                .enumerate()
                .filter(|(_, p)| !p.is_rc)
                .map(|(i, _)| i)
                .collect();
            let names: Vec<String> = to_change
                .iter()
                .filter_map(|k| {
                    declared
                        .get(*k)
                        .and_then(|d| sig.params.get(*d))
                        .map(|p| format!("`{}`", p.name))
                })
                .collect();
            let mut edits = Vec::new();
            for d in same_function(db, program, loc) {
                let spans = ast_id_map(db, d.file);
                let Some(item) = spans.items.get(d.index as usize) else {
                    continue;
                };
                let text = d.file.text(db);
                for k in &to_change {
                    let Some(Some(ty_range)) = declared
                        .get(*k)
                        .and_then(|i| item.params.get(*i))
                        .map(|p| p.1)
                    else {
                        continue;
                    };
                    edits.push(varying_edit(d.file, text, ty_range));
                }
            }
            if edits.is_empty() {
                continue;
            }
            // the parameters alone, or with the result (a uniform result computed
            // from a now varying parameter is E0204): whichever re-checks with no
            // new error; a varying loop bound (E0203) has no such fix
            let mut with_result = false;
            let scope = affected_files(db, program, file, loc, callee);
            match recheck(db, &scope, &edits) {
                Some(r) if r.clean() => {}
                Some(r)
                    if sig.kind.is_none()
                        && sig.ret_qual == Qual::Uniform
                        && r.new.iter().all(|(_, c)| c == "E0204") =>
                {
                    for d in same_function(db, program, loc) {
                        let Some(ty) = ast_id_map(db, d.file)
                            .items
                            .get(d.index as usize)
                            .and_then(|i| i.ty)
                        else {
                            continue;
                        };
                        edits.push(varying_edit(d.file, d.file.text(db), ty));
                    }
                    if !recheck(db, &scope, &edits).is_some_and(|r| r.clean()) {
                        continue;
                    }
                    with_result = true;
                }
                _ => continue,
            }
            out.push(CodeAction {
                title: format!(
                    "Make parameter{} {}{} of `{callee}` varying",
                    if names.len() == 1 { "" } else { "s" },
                    names.join(", "),
                    if with_result { " and the result" } else { "" }
                ),
                edits,
                fixes: Some("E0301".into()),
                range: call_range,
            });
        }
    }
    out
}

/// The fixes the diagnostics of `file` carry, for those intersecting `range`.
fn fixes_of_diagnostics(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    range: TextRange,
) -> Vec<CodeAction> {
    pfman_hir::check(db, program)
        .into_iter()
        .filter(|(f, _)| *f == file)
        .flat_map(|(_, ds)| ds)
        .filter(|d| d.range.intersect(range).is_some())
        .filter_map(|d| {
            let (at, text) = d.fix.clone()?;
            let old = file
                .text(db)
                .get(usize::from(at.start())..usize::from(at.end()))?;
            let edits = token_edits(old, at.start(), &text)
                .into_iter()
                .map(|(range, new_text)| TextEdit {
                    file,
                    range,
                    new_text,
                })
                .collect();
            Some(CodeAction {
                title: format!("Rewrite as `{}`", one_line(&text)),
                edits,
                fixes: Some(d.code.clone()),
                range: d.range,
            })
        })
        .collect()
}

/// The errors of a program, as (file path, code), sorted (messages can name
/// lines, which an edit moves).
fn errors(db: &dyn Db, program: Program) -> Vec<(String, String)> {
    let mut out: Vec<_> = pfman_hir::check(db, program)
        .into_iter()
        .flat_map(|(f, ds)| {
            ds.into_iter()
                .filter(|d| d.severity == pfman_diag::Severity::Error)
                .map(move |d| (f.path(db).clone(), d.code))
        })
        .collect();
    out.sort();
    out
}

/// The errors of `files` with `edits` applied, checked as one program in a
/// database of their own; `None` when an edit does not fit its file.
fn errors_with(
    db: &dyn Db,
    files: &[SourceFile],
    edits: &[TextEdit],
) -> Option<Vec<(String, String)>> {
    let scratch = Database::default();
    let mut copies = Vec::new();
    for f in files {
        let mut text = f.text(db).clone();
        let mut mine: Vec<&TextEdit> = edits.iter().filter(|e| e.file == *f).collect();
        // from the end, so earlier offsets stay valid
        mine.sort_by_key(|e| std::cmp::Reverse(e.range.start()));
        for e in mine {
            let (a, b) = (usize::from(e.range.start()), usize::from(e.range.end()));
            if b > text.len() || !text.is_char_boundary(a) || !text.is_char_boundary(b) {
                return None;
            }
            text.replace_range(a..b, &e.new_text);
        }
        copies.push(SourceFile::new(&scratch, f.path(db).clone(), text));
    }
    Some(errors(&scratch, Program::new(&scratch, copies)))
}

/// What applying some edits does to the program's errors.
struct Recheck {
    /// The errors it adds (file path, code).
    new: Vec<(String, String)>,
    /// Whether fewer errors are left.
    fewer: bool,
}

impl Recheck {
    fn clean(&self) -> bool {
        self.new.is_empty() && self.fewer
    }
}

/// The files a change of function `loc`'s signature can change the checking
/// of: those declaring it, those calling something named `name` (resolved or
/// not; `file` among them), and, so that their bodies check as in the whole
/// program, the files declaring what those call.
fn affected_files(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    loc: pfman_hir::item_tree::ItemLoc,
    name: &str,
) -> Vec<SourceFile> {
    let all = program_files(db, program, file);
    let prelude = db.prelude();
    let mut keep: Vec<SourceFile> = same_function(db, program, loc)
        .into_iter()
        .map(|l| l.file)
        .chain([file])
        .collect();
    for &f in &all {
        let calls_it = all_fns(db, f).iter().any(|ctx| {
            ctx.body
                .exprs
                .iter()
                .any(|e| matches!(e, Expr::Call { callee, .. } if callee == name))
        });
        if calls_it {
            keep.push(f);
        }
    }
    let callers = keep.clone();
    for f in callers {
        for ctx in all_fns(db, f) {
            for c in ctx.infer.calls.values() {
                if let Callee::Fn(l) = c.callee
                    && Some(l.file) != prelude
                {
                    keep.push(l.file);
                }
            }
        }
    }
    // in the program's order, once each
    all.into_iter().filter(|f| keep.contains(f)).collect()
}

/// Checks `files` (as one program, in a database of their own) without and
/// with `edits`; `None` when an edit does not fit its file. Checking the files
/// a change can affect, not the whole program, keeps a fix's cost that of the
/// files it touches.
fn recheck(db: &dyn Db, files: &[SourceFile], edits: &[TextEdit]) -> Option<Recheck> {
    let before = errors_with(db, files, &[])?;
    let after = errors_with(db, files, edits)?;
    let fewer = after.len() < before.len();
    // what `after` holds beyond `before` (as multisets)
    let mut rest = before;
    let mut new = Vec::new();
    for e in after {
        match rest.iter().position(|b| *b == e) {
            Some(i) => {
                rest.remove(i);
            }
            None => new.push(e),
        }
    }
    Some(Recheck { new, fewer })
}

/// The edit that makes a written type (`ty` of `file`) varying: `uniform`
/// becomes `varying`, else `varying` goes before it.
fn varying_edit(file: SourceFile, text: &str, ty: TextRange) -> TextEdit {
    let written = text
        .get(usize::from(ty.start())..usize::from(ty.end()))
        .unwrap_or("");
    if written.starts_with("uniform") && written[7..].starts_with(|c: char| c.is_whitespace()) {
        TextEdit {
            file,
            range: TextRange::at(ty.start(), TextSize::from(7)),
            new_text: "varying".into(),
        }
    } else {
        TextEdit {
            file,
            range: TextRange::empty(ty.start()),
            new_text: "varying ".into(),
        }
    }
}

/// A non-trivia token of a text: its kind, text and range (shifted by `base`).
fn significant_tokens(text: &str, base: TextSize) -> Vec<(SyntaxKind, &str, TextRange)> {
    let (tokens, _) = pfman_syntax::lexer::tokenize(text);
    let mut at = TextSize::from(0);
    let mut out = Vec::new();
    for t in tokens {
        let r = TextRange::at(at, t.len);
        at += t.len;
        if !t.kind.is_trivia()
            && let Some(s) = text.get(usize::from(r.start())..usize::from(r.end()))
        {
            out.push((t.kind, s, r + base));
        }
    }
    out
}

/// Past this many token pairs the diff is not computed: one replacement.
const MAX_DIFF_CELLS: usize = 1 << 20;

/// The edits that turn `old` (the text at `base` of a file) into `new`, token by
/// token: the tokens both share (a longest common subsequence) stay where they
/// are with the spaces and comments around them; only the tokens `new` adds or
/// drops are edited. Falls back to replacing all of `old` when they share none.
pub fn token_edits(old: &str, base: TextSize, new: &str) -> Vec<(TextRange, String)> {
    let whole = vec![(TextRange::at(base, TextSize::of(old)), new.to_string())];
    let a = significant_tokens(old, base);
    let b = significant_tokens(new, TextSize::from(0));
    let (n, m) = (a.len(), b.len());
    if n == 0 || m == 0 || n.saturating_mul(m) > MAX_DIFF_CELLS {
        return whole;
    }
    let same = |i: usize, j: usize| a[i].0 == b[j].0 && a[i].1 == b[j].1;
    // lcs[i][j]: the longest common subsequence of a[i..] and b[j..]
    let mut lcs = vec![vec![0u32; m + 1]; n + 1];
    for i in (0..n).rev() {
        for j in (0..m).rev() {
            lcs[i][j] = if same(i, j) {
                lcs[i + 1][j + 1] + 1
            } else {
                lcs[i + 1][j].max(lcs[i][j + 1])
            };
        }
    }
    if lcs[0][0] == 0 {
        return whole;
    }
    let mut edits = Vec::new();
    let (mut i, mut j) = (0, 0);
    // the end of the last kept old token: where an insertion goes
    let mut after_kept: Option<TextSize> = None;
    while i < n || j < m {
        if i < n && j < m && same(i, j) {
            after_kept = Some(a[i].2.end());
            i += 1;
            j += 1;
            continue;
        }
        // a run of dropped and added tokens up to the next kept pair
        let (i0, j0) = (i, j);
        while i < n || j < m {
            if i < n && j < m && same(i, j) {
                break;
            }
            if j < m && (i == n || lcs[i][j + 1] >= lcs[i + 1][j]) {
                j += 1;
            } else {
                i += 1;
            }
        }
        let range = if i > i0 {
            a[i0].2.cover(a[i - 1].2)
        } else {
            let at = after_kept.unwrap_or_else(|| a.get(i).map_or(base, |t| t.2.start()));
            TextRange::empty(at)
        };
        let mut text = if j > j0 {
            new.get(usize::from(b[j0].2.start())..usize::from(b[j - 1].2.end()))
                .unwrap_or("")
                .to_string()
        } else {
            String::new()
        };
        // keep words apart: `return` then an inserted name
        let word = |c: char| c.is_ascii_alphanumeric() || c == '_';
        let file_before = old[..usize::from(range.start() - base)].chars().next_back();
        let file_after = old[usize::from(range.end() - base)..].chars().next();
        if file_before.is_some_and(word) && text.starts_with(word) {
            text.insert(0, ' ');
        }
        if file_after.is_some_and(word) && text.ends_with(word) {
            text.push(' ');
        }
        edits.push((range, text));
    }
    edits
}

/// A replacement as a title shows it: one line, at most 60 characters.
fn one_line(text: &str) -> String {
    let flat: String = text.split_whitespace().collect::<Vec<_>>().join(" ");
    if flat.chars().count() > 60 {
        let cut: String = flat.chars().take(57).collect();
        format!("{cut}...")
    } else {
        flat
    }
}
