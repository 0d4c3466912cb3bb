//! Cranelift-style filetests: every `fixtures/sim/*.pfs` carries its expected
//! results in comments, checked here after running it on a fresh region.
//!
//! Directives (in comments):
//! - `; run: preset=NAME region=X,Y` (defaults: pixelflow, region 0,0)
//! - `; expect pe(COL,ROW) FIELD = BITS` raw bits (`0x…` or decimal) of a label or
//!   an inline field `m[a:w] FORMAT` at a PE
//! - `; expect pe(COL,ROW) FIELD ~ VALUE within TOL` its value within a tolerance
//! - `; expect enabled pe(COL,ROW) = 0|1`, `; expect cycles = N`, `; expect any = 1 0 …`,
//!   `; expect skipped = N` (instructions skipped by `skip.none`)
//! - `; expect error CODE`: the stream must be rejected with that code
//!
//! Expectations are checked on the final state of the region.
//! Every fixture must also print back to itself (print ∘ parse is the identity).

use std::path::PathBuf;

use pfman_diag::FileId;
use pfman_sim::asm::{assemble, parse, parse_field, print_asm_file};
use pfman_sim::*;

fn fixtures() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/sim");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("fixtures/sim exists")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "pfs"))
        .collect();
    v.sort();
    v
}

fn pe_of(s: &str) -> Option<(u32, u32, &str)> {
    let s = s.strip_prefix("pe(")?;
    let (xy, rest) = s.split_once(')')?;
    let (x, y) = xy.split_once(',')?;
    Some((x.trim().parse().ok()?, y.trim().parse().ok()?, rest.trim()))
}

fn parse_u64(s: &str) -> u64 {
    let s = s.trim();
    match s.strip_prefix("0x") {
        Some(h) => u64::from_str_radix(h, 16).expect("hex"),
        None => s.parse().expect("number"),
    }
}

fn run_file(path: &PathBuf) -> usize {
    let text = std::fs::read_to_string(path).expect("readable");
    let name = path.display().to_string();
    let (program, diags) = parse(&text, FileId(0));
    assert_eq!(
        print_asm_file(&program),
        text,
        "{name}: print(parse(text)) != text"
    );
    let _ = diags;
    let directives: Vec<&str> = text
        .lines()
        .filter_map(|l| l.trim().strip_prefix(';'))
        .map(str::trim)
        .collect();
    let mut preset = Preset::pixelflow();
    let mut region = (0i64, 0i64);
    for d in &directives {
        if let Some(r) = d.strip_prefix("run:") {
            for kv in r.split_whitespace() {
                match kv.split_once('=') {
                    Some(("preset", p)) => preset = Preset::by_name(p).expect("known preset"),
                    Some(("region", xy)) => {
                        let (x, y) = xy.split_once(',').expect("region X,Y");
                        region = (x.parse().expect("x"), y.parse().expect("y"));
                    }
                    _ => panic!("{name}: bad run directive `{d}`"),
                }
            }
        }
    }
    let expects: Vec<&str> = directives
        .iter()
        .filter_map(|d| d.strip_prefix("expect "))
        .collect();
    assert!(
        !expects.is_empty(),
        "{name}: a fixture must expect something"
    );
    let result = assemble(&text, FileId(0), &preset);
    let errors: Vec<&str> = expects
        .iter()
        .filter_map(|e| e.strip_prefix("error "))
        .collect();
    if !errors.is_empty() {
        let diags = result
            .err()
            .unwrap_or_else(|| panic!("{name}: expected errors {errors:?}"));
        let codes: Vec<&str> = diags.iter().map(|d| d.code.as_str()).collect();
        for e in &errors {
            assert!(
                codes.contains(&e.trim()),
                "{name}: expected {e}, got {codes:?}"
            );
        }
        return errors.len();
    }
    let asm = result.unwrap_or_else(|d| panic!("{name}: {d:#?}"));
    let origin = (region.0 * preset.cols as i64, region.1 * preset.rows as i64);
    let (state, report) =
        run_fresh(&asm.stream, &preset, origin, &RunOptions::default()).expect("validated");
    let field_of = |s: &str| -> Field {
        let s = s.trim();
        asm.labels
            .get(s)
            .copied()
            .or_else(|| parse_field(s))
            .unwrap_or_else(|| panic!("{name}: unknown field `{s}`"))
    };
    for e in &expects {
        if let Some(v) = e.strip_prefix("cycles =") {
            assert_eq!(report.cycles, parse_u64(v), "{name}: cycles");
        } else if let Some(v) = e.strip_prefix("skipped =") {
            assert_eq!(report.skipped, parse_u64(v), "{name}: skipped");
        } else if let Some(v) = e.strip_prefix("any =") {
            let want: Vec<bool> = v.split_whitespace().map(|b| b == "1").collect();
            assert_eq!(report.any, want, "{name}: any");
        } else if let Some(rest) = e.strip_prefix("enabled ") {
            let (c, r, rest) = pe_of(rest).expect("pe(c,r)");
            let pe = state.pe_index(c, r).expect("pe in array");
            let want = rest.trim_start_matches('=').trim() == "1";
            assert_eq!(state.enabled(pe), want, "{name}: {e}");
        } else if let Some((c, r, rest)) = pe_of(e) {
            let pe = state.pe_index(c, r).expect("pe in array");
            if let Some((f, v)) = rest.split_once(" = ") {
                let f = field_of(f);
                assert_eq!(state.read(pe, f), parse_u64(v), "{name}: {e}");
            } else if let Some((f, v)) = rest.split_once(" ~ ") {
                let f = field_of(f);
                let (v, tol) = v.split_once(" within ").expect("VALUE within TOL");
                let (v, tol): (f64, f64) = (v.trim().parse().unwrap(), tol.trim().parse().unwrap());
                let got = num::to_f64(state.read(pe, f), f.fmt);
                assert!((got - v).abs() <= tol, "{name}: {e}: got {got}");
            } else {
                panic!("{name}: bad expectation `{e}`");
            }
        } else if !e.starts_with("error") {
            panic!("{name}: bad expectation `{e}`");
        }
    }
    expects.len()
}

#[test]
fn filetests() {
    let files = fixtures();
    assert!(files.len() >= 2, "fixtures found: {files:?}");
    let mut checked = 0;
    for f in &files {
        checked += run_file(f);
    }
    assert!(checked > 20);
}
