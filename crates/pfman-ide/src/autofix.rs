//! Automatic `fixed` in the editor: hover on a bare-`fixed` value shows the
//! format chosen for it (spelled out like an explicit one), its range, its share
//! of the output error, what set the range and what was assumed; an inlay hint
//! after the bare `fixed` shows `<size,exponent>`. The choice is
//! `pfman_codegen::autofix::chosen_formats` (no scene: the defaults and the
//! scene-less assumptions stand for the instance).

use pfman_hir::hir::{BaseRef, LocalId};
use pfman_hir::ty::Base;

use crate::fixed::describe;
use crate::tokens::{HintKind, InlayHint};
use crate::{Db, Program, SourceFile, TextRange};

/// The hover paragraph of automatic local `local` of function `item`, or `None`
/// when it is not automatic.
pub fn hover_text(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    item: u32,
    local: LocalId,
) -> Option<String> {
    let inf = pfman_hir::queries::infer(db, file, item);
    let Base::Fixed(f) = inf.local_type(local)?.0.base else {
        return None;
    };
    if !f.is_auto() {
        return None;
    }
    let sig = pfman_hir::queries::fn_sig(db, file, item)?;
    if sig.kind.is_none() {
        return Some(
            "automatic format: chosen where a shading function calls this function (per argument format; **not implemented yet**: such calls are E0606 when emitted)".into(),
        );
    }
    let chosen = match pfman_codegen::autofix::chosen_formats(db, program, file, item) {
        Ok(c) => c,
        Err(d) => {
            return Some(format!(
                "automatic format: none chosen: {} ({})",
                d.message, d.code
            ));
        }
    };
    let row = chosen.rows.iter().find(|r| {
        pfman_hir::queries::body(db, file, item)
            .local(local)
            .is_some_and(|l| l.name == r.name)
    })?;
    let mut s = format!(
        "automatic format: chosen **{}** for this instance\n\n{}\n\nrange [{}, {}] · {:.0}% of the output error bound {:.3e} (the analysis' bound {:.3e})",
        row.format,
        describe(row.format),
        row.lo,
        row.hi,
        row.share * 100.0,
        chosen.bound,
        chosen.error
    );
    if !row.sources.is_empty() {
        s.push_str(&format!("\n\nrange set by: {}", row.sources.join(", ")));
    }
    s.push_str("\n\nassumed (no scene): ");
    s.push_str(&chosen.assumptions.join("; "));
    Some(s)
}

/// Inlay hints `<size,exponent>` after every bare `fixed` of `file`'s shading
/// functions within `range`, with the formats chosen without a scene.
pub fn inlay_hints(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    range: TextRange,
) -> Vec<InlayHint> {
    let mut out = Vec::new();
    for item in pfman_hir::queries::defined_functions(db, file) {
        let Some(sig) = pfman_hir::queries::fn_sig(db, file, item) else {
            continue;
        };
        let body = pfman_hir::queries::body(db, file, item);
        if sig.kind.is_none() || !body.locals.iter().any(|l| l.ty.base == BaseRef::BareFixed) {
            continue;
        }
        let Ok(chosen) = pfman_codegen::autofix::chosen_formats(db, program, file, item) else {
            continue;
        };
        let Some(f) = crate::fn_ctx(db, file, item) else {
            continue;
        };
        for (i, l) in body.locals.iter().enumerate() {
            if l.ty.base != BaseRef::BareFixed {
                continue;
            }
            let Some(fmt) = chosen.formats.get(&LocalId(i as u32)) else {
                continue;
            };
            let Some(r) = f.map.local_types.get(i).map(|r| f.abs(*r)) else {
                continue;
            };
            out.push(InlayHint {
                offset: r.end(),
                label: format!("<{},{}>", fmt.size, fmt.exp),
                kind: HintKind::Type,
            });
        }
    }
    out.retain(|h| range.contains_inclusive(h.offset));
    out
}

#[cfg(test)]
mod tests {
    use crate::fixture::fixture;
    use crate::{TextRange, TextSize, hover};

    const AUTO: &str = "surface a(unsigned fixed px_rc_cs[3], float px_rc_ci[3], float Kd = 0.5) {\n    unsigned fixed c[3] = px_rc_cs * Kd;\n    px_rc_ci = c;\n}\n";

    #[test]
    fn hover_shows_the_chosen_format_its_range_and_why() {
        let at = AUTO.find("c[3] =").expect("needle");
        let text = format!("{}$0{}", &AUTO[..at], &AUTO[at..]);
        let f = fixture(&text);
        let h = hover::hover(&f.db, f.program, f.file, f.offset).expect("a hover");
        let m = h.markdown;
        assert!(m.contains("unsigned fixed[3] c"), "{m}");
        assert!(
            m.contains("automatic format: chosen **unsigned fixed<"),
            "{m}"
        );
        assert!(m.contains("range [0, 0.5]"), "{m}");
        assert!(m.contains("range set by: `px_rc_cs * Kd`"), "{m}");
        assert!(m.contains("assumed (no scene)"), "{m}");
        assert!(m.contains("size "), "the format spelled out: {m}");
    }

    #[test]
    fn inlay_hints_follow_each_bare_fixed() {
        let f = fixture(&format!("$0{AUTO}"));
        let all = TextRange::new(TextSize::from(0), TextSize::of(AUTO));
        let hints = super::inlay_hints(&f.db, f.program, f.file, all);
        assert_eq!(hints.len(), 2, "{hints:?}");
        for h in &hints {
            let before = &AUTO[..usize::from(h.offset)];
            assert!(before.ends_with("fixed"), "{before:?}");
            assert!(
                h.label.starts_with('<') && h.label.ends_with('>') && h.label.contains(','),
                "{}",
                h.label
            );
        }
    }
}
