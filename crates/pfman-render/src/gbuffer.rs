//! The G-buffer's layout: the surface id at bit 0, then a union keyed by
//! surface id in which each surface instance places the context groups its
//! stream touches and its varying parameters (`docs/pipeline.md`).

use pfman_codegen::ContextLayout;
use pfman_codegen::value::Base;
use pfman_diag::{Diagnostic, Span};
use pfman_sim::{Field, FixedFmt, Preset, Stream};

use crate::bind::VaryingParam;
use crate::raster;

/// Bits of the G-buffer's surface-id field (`u.fixed<32,0>` at bit 0: 0 = no
/// primitive, primitive index + 1 otherwise; a scene cannot hold 2³²
/// primitives in memory).
const SURFACE_ID_BITS: u32 = 32;
/// Where every surface instance's part of the G-buffer (the union keyed by
/// surface id) starts: after the surface id.
pub const GBUFFER_BASE: u32 = SURFACE_ID_BITS;

/// A layout with only the G-buffer's fixed part: the surface id, reserved.
fn header_layout() -> ContextLayout {
    let mut l = ContextLayout::default();
    l.reserved
        .push((0, SURFACE_ID_BITS, "surface id".to_string()));
    l
}

/// Places groups of fields `(is parameter, name, element format, elements)`
/// from [`GBUFFER_BASE`] the way the simulator runs fastest (`docs/performance.md`):
/// fields of 32 bits or more at multiples of 32, in order, then the narrower
/// ones first-fit into 32-bit words, so none straddles a word.
#[allow(clippy::type_complexity)]
fn place_fields(groups: &[(bool, String, Base, usize)]) -> Vec<(bool, String, Base, Vec<Field>)> {
    let mut at = GBUFFER_BASE.div_ceil(32) * 32;
    let mut out: Vec<(bool, String, Base, Vec<Field>)> = groups
        .iter()
        .map(|(p, n, b, _)| (*p, n.clone(), *b, Vec::new()))
        .collect();
    for (g, (_, _, base, n)) in groups.iter().enumerate() {
        let w = base.width();
        if w >= 32 {
            for _ in 0..*n {
                out[g].3.push(Field::new(at, base.format()));
                at += w.div_ceil(32) * 32;
            }
        }
    }
    // open words: (start, bits used)
    let mut words: Vec<(u32, u32)> = Vec::new();
    for (g, (_, _, base, n)) in groups.iter().enumerate() {
        let w = base.width();
        if w >= 32 {
            continue;
        }
        for _ in 0..*n {
            let slot = match words.iter_mut().find(|(_, used)| used + w <= 32) {
                Some(word) => word,
                None => {
                    words.push((at, 0));
                    at += 32;
                    let last = words.len() - 1;
                    &mut words[last]
                }
            };
            out[g].3.push(Field::new(slot.0 + slot.1, base.format()));
            slot.1 += w;
        }
    }
    out
}

/// The surface-id field.
pub(crate) fn id_field() -> Field {
    Field::fixed(0, FixedFmt::u(SURFACE_ID_BITS, 0))
}

/// Whether any instruction of `stream` reads a field overlapping `fs`
/// (`writes`: or writes one).
pub(crate) fn touches(stream: &Stream, fs: &[Field], writes: bool) -> bool {
    stream.instrs.iter().any(|i| {
        i.reads().iter().any(|r| fs.iter().any(|g| r.overlaps(g)))
            || (writes && i.dest().is_some_and(|d| fs.iter().any(|g| d.overlaps(g))))
    })
}

/// The G-buffer layout of one surface instance, from [`GBUFFER_BASE`]: each
/// context group `keep` accepts, in the element format the shader declares for
/// it (single when it does not declare it), then the varying parameters in
/// their declared formats (those `keep_param` accepts); the surface id and
/// match flag reserved.
pub(crate) fn instance_layout(
    sig: Option<&pfman_hir::env::FnSig>,
    varying: &[VaryingParam],
    keep: &dyn Fn(&str) -> bool,
    keep_param: &dyn Fn(&str) -> bool,
) -> ContextLayout {
    let mut l = header_layout();
    let mut groups: Vec<(bool, String, Base, usize)> = Vec::new();
    for (name, n) in pfman_codegen::layout::STANDARD_FIELDS {
        if !keep(name) {
            continue;
        }
        let declared = sig
            .and_then(|s| s.params.iter().find(|p| p.is_rc && p.name == *name))
            .and_then(|p| pfman_codegen::value::base_of(p.ty.base))
            .unwrap_or(Base::Float);
        groups.push((false, (*name).to_string(), declared, *n as usize));
    }
    for v in varying.iter().filter(|v| keep_param(&v.spec.name)) {
        groups.push((true, v.spec.name.clone(), v.base, v.spec.count));
    }
    for (is_param, name, _, fs) in place_fields(&groups) {
        if is_param {
            l.params.insert(name, fs);
        } else {
            l.fields.insert(name, fs);
        }
    }
    l
}

/// Out of pixel memory (E0601, the code generator's code for the same
/// condition) when the G-buffer and the rasterizer's scratch do not fit.
pub(crate) fn raster_memory(f: &raster::Fields, preset: &Preset, at: &Span) -> Option<Diagnostic> {
    (f.end > preset.mem_bits).then(|| {
        Diagnostic::error(
            pfman_codegen::E_MEMORY,
            format!(
                "rasterizing needs {} bits of pixel memory (the G-buffer and the rasterizer's z-buffer and temporaries); the `{}` preset has {}",
                f.end, preset.name, preset.mem_bits
            ),
        )
        .at_with(at.clone(), "the primitives of this world")
        .with_help("render on a machine with more pixel memory (`--set mem_bits=N`)")
    })
}
