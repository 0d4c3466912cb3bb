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
fn generated_skips_both_skip_and_run() {
    // the generator's skip.none ranges must be exercised both ways: some skipped
    // (no PE enabled), some run
    let preset = small_preset();
    let (mut skips, mut skipped) = (0usize, 0usize);
    for seed in 0..CASES {
        let mut rng = Rng::new(seed);
        let stream = gen_stream(&mut rng, &preset, LEN);
        skips += stream
            .instrs
            .iter()
            .filter(|i| matches!(i, pfman_sim::Instr::SkipNone { n } if *n > 0))
            .count();
        let mut region = Region::new(&preset, (0, 0));
        random_memory(&mut rng, &mut region);
        let mut st = RefState::from_region(&region);
        run_on(&stream, &mut st).expect("reference runs");
        skipped += st.skipped.len();
    }
    assert!(skipped > 20, "only {skipped} ranges skipped");
    assert!(skips > skipped + 20, "{skips} skips, {skipped} skipped");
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

#[test]
fn generated_streams_pass_validation() {
    let preset = small_preset();
    for seed in 0..CASES {
        let mut rng = Rng::new(seed);
        let stream = gen_stream(&mut rng, &preset, LEN);
        if let Err(errs) = pfman_sim::validate(&stream, &preset) {
            let e = &errs[0];
            panic!("seed {seed}: {e}\n{:?}", stream.instrs.get(e.index));
        }
    }
}

/// Runs one seed on both machines; on a difference, finds the first instruction
/// after which the states differ and reports it.
fn differential(seed: u64, preset: &pfman_sim::Preset, len: usize) -> Result<(), String> {
    let mut rng = Rng::new(seed);
    let stream = gen_stream(&mut rng, preset, len);
    let origin = (rng.below(300) as i64 - 100, rng.below(200) as i64);
    let mut region = Region::new(preset, origin);
    random_memory(&mut rng, &mut region);
    let start = region.clone();
    let mut st = RefState::from_region(&region);
    run_on(&stream, &mut st).map_err(|e| format!("seed {seed}: reference: {e}"))?;
    let report = pfman_sim::run(&stream, &mut region, &pfman_sim::RunOptions::default())
        .map_err(|e| format!("seed {seed}: fast path rejected: {}", e[0]))?;
    let first = st.diff(&region);
    if report.skips != st.skipped {
        return Err(format!(
            "seed {seed}: skipped ranges differ: fast {:?}, reference {:?}",
            report.skips, st.skipped
        ));
    }
    // what ran and what was skipped add up to the stream's static cost
    let total: u64 = stream
        .instrs
        .iter()
        .map(|i| pfman_sim::cost(i, preset))
        .sum();
    if report.cycles + report.skipped_cycles != total
        || report.instructions + report.skipped != stream.instrs.len() as u64
    {
        return Err(format!(
            "seed {seed}: ran {} + skipped {} cycles, but the stream costs {total}",
            report.cycles, report.skipped_cycles
        ));
    }
    if first.is_none() && report.any == st.any {
        return Ok(());
    }
    // bisect by prefixes (each closed with restores of its open scopes, so that it
    // validates): the first instruction whose effect differs, with its inputs
    let mut open: Vec<pfman_sim::Field> = Vec::new();
    for k in 1..=stream.instrs.len() {
        match &stream.instrs[k - 1] {
            pfman_sim::Instr::EnSave { f } => open.push(*f),
            pfman_sim::Instr::EnRestore { .. } => {
                open.pop();
            }
            _ => {}
        }
        let mut instrs = stream.instrs[..k].to_vec();
        instrs.extend(
            open.iter()
                .rev()
                .map(|&f| pfman_sim::Instr::EnRestore { f }),
        );
        let prefix = pfman_sim::Stream::new(instrs);
        let mut r = start.clone();
        let mut s = RefState::from_region(&r);
        let _ = run_on(&prefix, &mut s);
        if pfman_sim::run(&prefix, &mut r, &pfman_sim::RunOptions::default()).is_ok()
            && let Some(d) = s.diff(&r)
        {
            // the failing PE's inputs just before the instruction (reference state)
            let pe = s.first_diff_pe(&r).unwrap_or(0);
            let mut s0 = RefState::from_region(&start);
            let _ = run_on(
                &pfman_sim::Stream::new(stream.instrs[..k - 1].to_vec()),
                &mut s0,
            );
            let inputs: Vec<String> = stream.instrs[k - 1]
                .reads()
                .iter()
                .map(|f| format!("m[{}:{}]={:#x}", f.addr, f.width, s0.read(pe, f)))
                .collect();
            return Err(format!(
                "seed {seed}: states differ after instruction {} {:?}: {d}\n(inputs at PE {pe} before it: {}; enabled: {})",
                k - 1,
                stream.instrs[k - 1],
                inputs.join(", "),
                s0.enable.get(pe).copied().unwrap_or(false)
            ));
        }
    }
    Err(format!(
        "seed {seed}: final states differ: {:?}; any fast={:?} ref={:?}",
        first, report.any, st.any
    ))
}

/// Runs seeds and fails listing every disagreement (not just the first).
fn all_agree(seeds: std::ops::Range<u64>, preset: &pfman_sim::Preset) {
    let failures: Vec<String> = seeds
        .filter_map(|seed| differential(seed, preset, LEN).err())
        .collect();
    assert!(
        failures.is_empty(),
        "{} seeds disagree:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn fast_path_matches_reference_bit_for_bit() {
    let preset = small_preset();
    all_agree(0..CASES, &preset);
}

#[test]
fn fast_path_matches_reference_on_an_odd_sized_region() {
    // more PEs than one executor chunk is not needed for bit-exactness, but an odd
    // PE count and memory size that is not a multiple of 64 are
    let mut preset = small_preset();
    preset.cols = 7;
    preset.rows = 3;
    preset.mem_bits = 333;
    preset.backing_bits = 100;
    all_agree(1000..1000 + CASES / 3, &preset);
}

#[test]
fn fast_path_matches_reference_across_executor_chunks() {
    // 20 × 15 = 300 PEs: more than one 256-PE chunk of the fast executor
    let mut preset = small_preset();
    preset.cols = 20;
    preset.rows = 15;
    all_agree(5000..5000 + CASES / 15, &preset);
}

#[test]
fn sessions_of_several_streams_agree() {
    // one region, three streams in a row (rasterize, shade, image): state persists
    let preset = small_preset();
    for seed in 0..CASES / 10 {
        let mut rng = Rng::new(seed ^ 0x5e55);
        let mut region = Region::new(&preset, (64, 32));
        let mut st = RefState::from_region(&region);
        for k in 0..3 {
            let stream = gen_stream(&mut rng, &preset, 25);
            run_on(&stream, &mut st).unwrap_or_else(|e| panic!("seed {seed}/{k}: {e}"));
            let report = pfman_sim::run(&stream, &mut region, &pfman_sim::RunOptions::default())
                .unwrap_or_else(|e| panic!("seed {seed}/{k}: {}", e[0]));
            assert_eq!(st.diff(&region), None, "seed {seed}, stream {k}");
            assert_eq!(report.any, st.any, "seed {seed}, stream {k}");
            assert_eq!(report.skips, st.skipped, "seed {seed}, stream {k}");
            st.any.clear();
            st.skipped.clear();
        }
    }
}

#[test]
fn fast_path_matches_reference_on_a_pxpl5_shaped_region() {
    // pxpl5's 208-bit pixel memory (not a multiple of 64) and a larger backing store
    let mut preset = pfman_sim::Preset::pxpl5();
    preset.cols = 8;
    preset.rows = 4;
    preset.backing_bits = 512;
    all_agree(9000..9000 + CASES / 3, &preset);
}

#[test]
fn fast_path_matches_reference_on_the_full_pixelflow_array() {
    // one stream over all 8,192 PEs of the real preset (2,048 bits each)
    let preset = pfman_sim::Preset::pixelflow();
    all_agree(77..78, &preset);
}

#[test]
fn cost_table_agrees_with_an_independent_reading() {
    use pfman_sim::reference::cost::cycles;
    let mut presets = vec![small_preset(), pfman_sim::Preset::pxpl5()];
    let mut wide = small_preset();
    wide.alu_width = 32;
    presets.push(wide);
    let mut failures = BTreeSet::new();
    for preset in &presets {
        for seed in 0..CASES {
            let mut rng = Rng::new(seed);
            let mut p = preset.clone();
            p.mem_bits = 512;
            p.backing_bits = 256;
            for i in &gen_stream(&mut rng, &p, LEN).instrs {
                let (fast, want) = (pfman_sim::cost(i, &p), cycles(i, &p));
                if fast != want {
                    failures.insert(format!(
                        "w={} {}: cost.rs {fast}, table {want}: {}",
                        p.alu_width,
                        variant_key(i),
                        pfman_sim::asm::instr_text(i)
                    ));
                }
            }
        }
    }
    let list: Vec<_> = failures.iter().take(30).cloned().collect();
    assert!(
        failures.is_empty(),
        "{} disagreements:\n{}",
        failures.len(),
        list.join("\n")
    );
}
