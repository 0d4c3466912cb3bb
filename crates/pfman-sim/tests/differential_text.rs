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
