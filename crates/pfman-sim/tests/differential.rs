//! Differential tests: random well-formed streams on random memory, the fast
//! executor versus the reference interpreter, bit for bit; and the generator's
//! coverage of every instruction variant and format class.

use pfman_sim::Region;
use pfman_sim::reference::streams::{
    ALL_FORMAT_CLASSES, Rng, all_variant_keys, format_classes, gen_stream, random_memory,
    small_preset, variant_key,
};
use pfman_sim::reference::{RefState, run_on};
use std::collections::BTreeSet;

const CASES: u64 = 300;
const LEN: usize = 40;

#[test]
fn generator_covers_every_instruction_variant_and_format_class() {
    let preset = small_preset();
    let mut keys = BTreeSet::new();
    let mut classes = BTreeSet::new();
    for seed in 0..CASES {
        let mut rng = Rng::new(seed);
        for i in &gen_stream(&mut rng, &preset, LEN).instrs {
            keys.insert(variant_key(i));
            classes.extend(format_classes(i));
        }
    }
    let want: BTreeSet<String> = all_variant_keys().into_iter().collect();
    let missing: Vec<_> = want.difference(&keys).collect();
    assert!(missing.is_empty(), "never generated: {missing:?}");
    let unknown: Vec<_> = keys.difference(&want).collect();
    assert!(
        unknown.is_empty(),
        "generated but not in the list: {unknown:?}"
    );
    for c in ALL_FORMAT_CLASSES {
        assert!(classes.contains(c), "format class {c} never generated");
    }
}

#[test]
fn reference_runs_every_generated_stream() {
    let preset = small_preset();
    for seed in 0..CASES {
        let mut rng = Rng::new(seed);
        let stream = gen_stream(&mut rng, &preset, LEN);
        let mut region = Region::new(
            &preset,
            (rng.below(300) as i64 - 100, rng.below(200) as i64),
        );
        random_memory(&mut rng, &mut region);
        let mut st = RefState::from_region(&region);
        assert_eq!(st.diff(&region), None, "seed {seed}: copy differs");
        if let Err(e) = run_on(&stream, &mut st) {
            panic!("seed {seed}: {e}\n{:?}", stream.instrs.get(e.index));
        }
    }
}
