//! A large shader file no scene of the tests uses: blocks of a helper and a
//! surface calling it, all valid, about `lines` lines (the crowded-folder test
//! and the `reach` benchmark).

/// About `lines` lines of unrelated, valid shaders (12 lines a block).
pub fn unrelated_shaders(lines: usize) -> String {
    let mut out = String::with_capacity(lines * 40);
    for k in 0..lines.div_ceil(12) {
        out.push_str(&format!(
            "// block {k}\n\
             float unrelated_{k}(float x) {{\n    \
                 float y = x * {k}.5;\n    \
                 if (y > 1) {{\n        \
                     y = y - 1;\n    \
                 }}\n    \
                 return y + 0.25;\n\
             }}\n\
             surface unrelated_surface_{k}(float px_rc_ci[3], float Kd = 0.5) {{\n    \
                 px_rc_ci = px_rc_ci * unrelated_{k}(Kd);\n\
             }}\n\
             \n"
        ));
    }
    out
}
