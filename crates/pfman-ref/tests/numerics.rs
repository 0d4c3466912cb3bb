//! Properties of the reference's number handling.

use pfman_hir::ty::FixedFmt;
use pfman_ref::value::{length, normalize, round_to_fixed};
use proptest::prelude::*;

proptest! {
    #[test]
    fn quantize_is_within_half_a_step_in_range_and_idempotent(
        signed in any::<bool>(),
        size in 1u32..40,
        exp in -8i32..40,
        x in -1.0e6f64..1.0e6,
    ) {
        let fmt = FixedFmt { signed, size, exp };
        let q = round_to_fixed(x, fmt);
        let step = 2f64.powi(-exp);
        let hi = (2f64.powi(size as i32) - 1.0) * step;
        let lo = if signed { -(2f64.powi(size as i32)) * step } else { 0.0 };
        prop_assert!(q >= lo && q <= hi);
        if x >= lo && x <= hi {
            prop_assert!((q - x).abs() <= step / 2.0 + step * 1e-9);
        }
        prop_assert_eq!(round_to_fixed(q, fmt), q);
        prop_assert!(((q / step) - (q / step).round()).abs() < 1e-6);
    }

    #[test]
    fn normalize_is_unit_length_at_any_scale(
        v in prop::array::uniform3(-1.0f64..1.0),
        e in -300i32..300,
    ) {
        prop_assume!(v.iter().any(|c| c.abs() > 1e-3));
        let s = 10f64.powi(e);
        let w = [v[0] * s, v[1] * s, v[2] * s];
        prop_assert!((length(normalize(w)) - 1.0).abs() < 1e-12);
    }
}
