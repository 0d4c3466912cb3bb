//! The `.pfs` assembler and validator: any text assembled (parse, lower,
//! validate against the preset) and, when it assembles, run on one small region.
//! No panic; what assembles prints back to text that assembles and prints the
//! same; refused text has coded diagnostics inside the text.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pfman_diag::FileId;
use pfman_sim::{Preset, RunOptions, asm};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // a small region keeps each run quick; the validator still checks every field
    let mut preset = Preset::pixelflow();
    preset.cols = 4;
    preset.rows = 4;
    match asm::assemble(text, FileId(0), &preset) {
        Ok(a) => {
            let printed = asm::print_stream(&a.stream);
            match asm::assemble(&printed, FileId(0), &preset) {
                Ok(b) => assert_eq!(
                    printed,
                    asm::print_stream(&b.stream),
                    "print, assemble, print"
                ),
                Err(ds) => panic!("the printed stream does not assemble: {ds:?}\n{printed}"),
            }
            let opts = RunOptions { debug_pe: Some(0) };
            if let Err(errs) = pfman_sim::run_fresh(&a.stream, &preset, (0, 0), &opts) {
                panic!("a validated stream failed to run: {errs:?}");
            }
        }
        Err(ds) => {
            assert!(!ds.is_empty());
            for d in &ds {
                assert!(!d.code.is_empty(), "{d:?}");
                if let Some(s) = &d.primary {
                    assert!(
                        s.range.start <= s.range.end && s.range.end <= text.len(),
                        "{d:?}"
                    );
                }
            }
        }
    }
});
