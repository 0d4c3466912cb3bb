//! `skip.none`: the validator's rule (E0818), what a skip saves in the report, and
//! the no-op property: skipping a range with no PE enabled leaves the machine as
//! running it would, except for the flags saved inside the range.

use pfman_diag::FileId;
use pfman_sim::asm::assemble;
use pfman_sim::reference::streams::{Rng, gen_stream, random_memory, small_preset};
use pfman_sim::{Instr, Preset, Region, RunOptions, Stream};

fn codes(text: &str) -> Vec<String> {
    match assemble(text, FileId(0), &Preset::pixelflow()) {
        Ok(_) => vec![],
        Err(d) => d.into_iter().map(|d| d.code).collect(),
    }
}

const F0: &str = "m[0:1] u.fixed<1,0>";
const F1: &str = "m[1:1] u.fixed<1,0>";
const X: &str = "m[8:8] u.fixed<8,0>";

#[test]
fn a_balanced_range_is_accepted() {
    let text = format!(
        "en.save {F0}\nskip.none #5\nen.save {F1}\nen.and {F1}\nadd {X}, {X}, #1\nen.else {F1}\nen.restore {F1}\nen.restore {F0}"
    );
    assert_eq!(codes(&text), Vec::<String>::new());
}

#[test]
fn the_rule_rejects_each_unsafe_range() {
    let cases = [
        // past the end
        format!("skip.none #2\nadd {X}, {X}, #1"),
        // restores a scope opened before it
        format!("en.save {F0}\nskip.none #1\nen.restore {F0}"),
        // inverts a scope opened before it
        format!("en.save {F0}\nskip.none #1\nen.else {F0}\nen.restore {F0}"),
        // leaves a scope open
        format!("skip.none #1\nen.save {F0}\nen.restore {F0}"),
        // acts whatever the enable
        "skip.none #1\nen.all".to_string(),
        "skip.none #1\nany".to_string(),
        format!("skip.none #1\nout color, {X}"),
        // a nested skip that ends past this range
        format!("skip.none #2\nskip.none #2\nadd {X}, {X}, #1\nadd {X}, {X}, #1"),
        // reads a flag saved inside before writing it
        format!("skip.none #2\nen.save {F1}\nen.restore {F1}\nen.and {F1}"),
    ];
    for c in &cases {
        let got = codes(c);
        assert!(got.contains(&"E0818".to_string()), "{c:?}: {got:?}");
    }
    // a write first makes the flag dead, so the same read is fine
    let ok = format!("skip.none #2\nen.save {F1}\nen.restore {F1}\nmov {F1}, #1\nen.and {F1}");
    assert_eq!(codes(&ok), Vec::<String>::new());
}

/// A loop-shaped stream: ten iterations of `x += 1` where every pixel leaves in
/// the second; iterations 2..10 start with a skip to the end of the loop.
fn loop_stream(skips: bool) -> String {
    const BRK: &str = "m[2:1] u.fixed<1,0>";
    let mut lines: Vec<String> = vec![format!("en.save {F0}"), format!("mov {BRK}, #1")];
    let mut at = Vec::new();
    for k in 0..10 {
        if k > 0 {
            at.push(lines.len());
            lines.push(String::new());
        }
        lines.push(format!("add {X}, {X}, #1"));
        lines.push(format!("en.save {F1}"));
        lines.push(format!("en.restore {F1}"));
        if k == 1 {
            // every pixel breaks
            lines.push(format!("mov {BRK}, #0"));
            lines.push(format!("en.and {BRK}"));
        }
    }
    let end = lines.len();
    for a in at {
        lines[a] = format!("skip.none #{}", if skips { end - a - 1 } else { 0 });
    }
    lines.push(format!("en.restore {F0}"));
    lines.push(format!("out color, {X}"));
    lines.join("\n")
}

#[test]
fn a_skip_saves_the_rest_of_the_loop_and_the_report_says_so() {
    let p = Preset::pixelflow();
    let run = |t: &str| pfman_sim::asm::run_text(t, &p, (0, 0), &RunOptions::default());
    let (_, with, rw) = run(&loop_stream(true)).expect("runs");
    let (_, without, ro) = run(&loop_stream(false)).expect("runs");
    // iterations 3..10 skipped: 8 × 3 instructions and the 7 skips between them
    assert_eq!(rw.skips.len(), 1);
    assert_eq!(rw.skipped, 8 * 3 + 7);
    assert_eq!(rw.skipped_cycles, 8 * (2 + 1 + 1) + 7 * 4);
    assert_eq!(ro.skipped, 0);
    assert_eq!(rw.cycles + rw.skipped_cycles, ro.cycles);
    assert!(rw.cycles < ro.cycles);
    assert!(
        rw.to_string()
            .contains("skipped (no pixel enabled): 31 instructions")
    );
    // the result is the same: x = 2 everywhere
    let x = pfman_sim::asm::parse_field(X).expect("field");
    for pe in [0, 100, 8191] {
        assert_eq!(with.read(pe, x), 2);
        assert_eq!(without.read(pe, x), 2);
    }
    assert!(rw.ran(0) && !rw.ran(rw.skips[0].0) && rw.ran(rw.skips[0].0 + rw.skips[0].1));
}

/// The no-op property over random streams: running each stream with its skips
/// and with every skip count set to 0 (never skipping) gives the same memory,
/// enable flags, backing store and outputs, except the flags saved inside the
/// ranges that were skipped.
#[test]
fn skipping_changes_nothing_but_the_flags_saved_inside() {
    let preset = small_preset();
    let mut checked = 0;
    for seed in 0..300u64 {
        let mut rng = Rng::new(seed);
        let stream = gen_stream(&mut rng, &preset, 40);
        let mut start = Region::new(&preset, (3, 5));
        random_memory(&mut rng, &mut start);
        let never = Stream::new(
            stream
                .instrs
                .iter()
                .map(|i| match i {
                    Instr::SkipNone { .. } => Instr::SkipNone { n: 0 },
                    i => i.clone(),
                })
                .collect(),
        );
        let mut a = start.clone();
        let ra = pfman_sim::run(&stream, &mut a, &RunOptions::default()).expect("valid");
        let mut b = start.clone();
        pfman_sim::run(&never, &mut b, &RunOptions::default()).expect("valid");
        if ra.skips.is_empty() {
            assert_eq!(a.memory_image(0), b.memory_image(0));
            continue;
        }
        checked += 1;
        let mut exempt = Vec::new();
        for &(s, n) in &ra.skips {
            for i in &stream.instrs[s..s + n] {
                if let Instr::EnSave { f } = i {
                    exempt.push(f.addr);
                }
            }
        }
        for pe in 0..a.pes() {
            assert_eq!(a.enabled(pe), b.enabled(pe), "seed {seed} pe {pe}");
            for bit in 0..preset.mem_bits {
                if exempt.contains(&bit) {
                    continue;
                }
                let f = pfman_sim::Field::flag(bit);
                assert_eq!(
                    a.read(pe, f),
                    b.read(pe, f),
                    "seed {seed} pe {pe} bit {bit}"
                );
            }
            for bit in 0..preset.backing_bits {
                let f = pfman_sim::BackingField {
                    addr: bit,
                    width: 1,
                };
                assert_eq!(a.read_backing(pe, f), b.read_backing(pe, f), "seed {seed}");
            }
        }
        assert_eq!(a.outputs(), b.outputs(), "seed {seed}");
    }
    assert!(checked > 10, "only {checked} streams skipped anything");
}
