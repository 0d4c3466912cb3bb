//! Random well-formed streams survive the textual form: printing a stream and
//! assembling the text gives back the same stream, so the `.pfs` printer, parser
//! and lowering lose nothing the executor or the reference would see.

use pfman_diag::FileId;
use pfman_sim::asm::{assemble, print_stream};
use pfman_sim::reference::streams::{Rng, gen_stream, small_preset};

#[test]
fn print_then_assemble_is_the_identity_on_generated_streams() {
    let preset = small_preset();
    let mut failures = Vec::new();
    for seed in 0..300u64 {
        let mut rng = Rng::new(seed);
        let stream = gen_stream(&mut rng, &preset, 40);
        let text = print_stream(&stream);
        match assemble(&text, FileId(0), &preset) {
            Err(diags) => failures.push(format!(
                "seed {seed}: the printed stream does not assemble: {}",
                diags
                    .iter()
                    .map(|d| format!("{} {}", d.code, d.message))
                    .collect::<Vec<_>>()
                    .join("; ")
            )),
            Ok(asm) => {
                for (i, (a, b)) in stream.instrs.iter().zip(&asm.stream.instrs).enumerate() {
                    if a != b {
                        failures.push(format!(
                            "seed {seed}: instruction {i} changed:\n  {a:?}\n  {b:?}\n  text: {}",
                            text.lines().nth(i).unwrap_or("")
                        ));
                        break;
                    }
                }
                if stream.instrs.len() != asm.stream.instrs.len() {
                    failures.push(format!("seed {seed}: instruction count changed"));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} seeds fail:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// Replace some numbers in the text of a generated stream with awkward ones (field
/// addresses beyond memory, widths outside 1–64, huge exponents …), so that most
/// streams become invalid in some way.
fn mutate(text: &str, rng: &mut Rng) -> String {
    const AWKWARD: [&str; 12] = [
        "0",
        "1",
        "2",
        "63",
        "64",
        "65",
        "255",
        "256",
        "257",
        "511",
        "1000",
        "4294967295",
    ];
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if c.is_ascii_digit() {
            let mut num = String::from(c);
            while let Some(&d) = chars.peek() {
                if !d.is_ascii_digit() {
                    break;
                }
                num.push(d);
                chars.next();
            }
            if rng.chance(1, 40) {
                out.push_str(rng.pick(&AWKWARD));
            } else {
                out.push_str(&num);
            }
        } else {
            out.push(c);
        }
    }
    out
}

#[test]
fn reference_never_panics_and_agrees_wherever_validation_accepts() {
    use pfman_sim::asm::{lower, parse};
    use pfman_sim::reference::{RefState, run_on};
    let preset = small_preset();
    let (mut lowered, mut valid) = (0, 0);
    for seed in 0..500u64 {
        let mut rng = Rng::new(seed);
        let stream = gen_stream(&mut rng, &preset, 20);
        let text = mutate(&print_stream(&stream), &mut rng);
        let (program, diags) = parse(&text, FileId(0));
        if !diags.is_empty() {
            continue;
        }
        let Ok(asm) = lower(&program, FileId(0)) else {
            continue;
        };
        lowered += 1;
        // whatever the stream, the reference answers (Ok or an InterpError), never panics
        let region = pfman_sim::Region::new(&preset, (0, 0));
        let mut st = RefState::from_region(&region);
        let ref_result = run_on(&asm.stream, &mut st);
        if pfman_sim::validate(&asm.stream, &preset).is_ok() {
            valid += 1;
            if let Err(e) = ref_result {
                panic!("seed {seed}: a valid stream the reference rejects: {e}\n{text}");
            }
            let mut r = region.clone();
            let report = pfman_sim::run(&asm.stream, &mut r, &pfman_sim::RunOptions::default())
                .unwrap_or_else(|e| panic!("seed {seed}: {}", e[0]));
            assert_eq!(st.diff(&r), None, "seed {seed}\n{text}");
            assert_eq!(report.any, st.any, "seed {seed}");
        }
    }
    // the mutations must leave enough streams of both kinds to mean something
    eprintln!("{lowered} mutated streams lowered, {valid} valid");
    assert!(lowered > 100, "only {lowered} mutated streams lowered");
    assert!(
        valid > 10 && valid < lowered,
        "{valid} of {lowered} mutated streams valid"
    );
}
