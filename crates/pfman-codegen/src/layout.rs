//! The rendering context's place in pixel memory: where the pipeline's G-buffer
//! keeps each `px_rc_*` field, in which format.

use std::collections::BTreeMap;

use pfman_sim::{Field, FloatFmt};

/// Where each `px_rc_*` value lives: its element fields (row-major), each with its
/// format. A shader reads and writes these fields directly when its declared format
/// matches, and converts (into a temporary at entry, back at exit) when not.
/// `px_rc_l` and `px_rc_cl` are not here: the light pass binds them.
///
/// `params` binds ordinary parameters of the root shading function to pixel
/// fields: a parameter named there is read from those fields (its elements,
/// row-major) instead of from the uniform values, because the pipeline wrote a
/// per-pixel value there (a varying primitive variable interpolated into the
/// G-buffer). The parameter must be `varying` in the shader. Like the context's
/// fields, they are kept out of the allocator.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContextLayout {
    pub fields: BTreeMap<String, Vec<Field>>,
    /// Parameters read from pixel fields, by name.
    pub params: BTreeMap<String, Vec<Field>>,
    /// Other bits the pipeline keeps (surface id, depth, …): `(addr, width, what)`.
    pub reserved: Vec<(u32, u32, String)>,
}

/// The context fields of the standard layout, in order, with their element counts.
pub const STANDARD_FIELDS: &[(&str, u32)] = &[
    ("px_rc_p", 3),
    ("px_rc_n", 3),
    ("px_rc_i", 3),
    ("px_rc_s", 1),
    ("px_rc_t", 1),
    ("px_rc_cs", 3),
    ("px_rc_os", 3),
    ("px_rc_ci", 3),
    ("px_rc_oi", 3),
];

impl ContextLayout {
    /// Every standard field as IEEE single, packed from bit 0 in the order of
    /// [`STANDARD_FIELDS`] (23 floats, 736 bits).
    pub fn standard() -> ContextLayout {
        let mut l = ContextLayout::default();
        let mut at = 0u32;
        for (name, n) in STANDARD_FIELDS {
            let fs = (0..*n)
                .map(|_| {
                    let f = Field::float(at, FloatFmt::SINGLE);
                    at += f.width;
                    f
                })
                .collect();
            l.fields.insert((*name).to_string(), fs);
        }
        l
    }

    /// One past the last bit the layout uses.
    pub fn end(&self) -> u32 {
        let f = self
            .fields
            .values()
            .chain(self.params.values())
            .flatten()
            .map(|f| f.addr + f.width)
            .max()
            .unwrap_or(0);
        let r = self
            .reserved
            .iter()
            .map(|(a, w, _)| a + w)
            .max()
            .unwrap_or(0);
        f.max(r)
    }

    /// Every occupied range `(addr, width, what)`.
    pub fn ranges(&self) -> Vec<(u32, u32, String)> {
        let mut v: Vec<(u32, u32, String)> = self
            .fields
            .iter()
            .flat_map(|(n, fs)| {
                fs.iter()
                    .map(move |f| (f.addr, f.width, format!("context {n}")))
            })
            .collect();
        v.extend(self.params.iter().flat_map(|(n, fs)| {
            fs.iter()
                .map(move |f| (f.addr, f.width, format!("parameter {n}")))
        }));
        v.extend(self.reserved.iter().cloned());
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_standard_layout_packs_23_singles() {
        let l = ContextLayout::standard();
        assert_eq!(l.end(), 23 * 32);
        assert_eq!(l.fields["px_rc_n"][0].addr, 96);
        assert_eq!(l.ranges().len(), 23);
    }
}
