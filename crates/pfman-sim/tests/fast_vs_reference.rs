//! A guard on the fast executor's side: random well-formed streams (simref's
//! generator) on random memory agree bit for bit with the reference interpreter.
//! (simref's `differential.rs` is the full differential suite.)

use pfman_sim::reference::streams::{Rng, gen_stream, random_memory, small_preset};
use pfman_sim::reference::{RefState, run_on};
use pfman_sim::*;

#[test]
fn fast_executor_matches_reference_on_random_streams() {
    let preset = small_preset();
    let mut bad = Vec::new();
    for seed in 0..1500u64 {
        let mut rng = Rng::new(seed);
        let stream = gen_stream(&mut rng, &preset, 40);
        let origin = (rng.below(300) as i64 - 100, rng.below(200) as i64);
        let mut region = Region::new(&preset, origin);
        random_memory(&mut rng, &mut region);
        let mut st = RefState::from_region(&region);
        run_on(&stream, &mut st).expect("reference runs generated streams");
        run(&stream, &mut region, &RunOptions::default()).expect("fast runs generated streams");
        if let Some(d) = st.diff(&region) {
            bad.push(format!("seed {seed}: {d}"));
        }
    }
    assert!(
        bad.is_empty(),
        "{} disagreements, first: {:?}",
        bad.len(),
        bad.first()
    );
}
