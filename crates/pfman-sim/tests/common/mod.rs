//! Shared harness of the property and differential tests: run one instruction on a
//! small region in the reference interpreter and in the fast executor, check that
//! they agree bit for bit on the whole state, and return the destination's value.
#![allow(dead_code)]

use pfman_sim::isa::{Field, FixedFmt, FloatFmt, Instr, Stream};
use pfman_sim::reference::{RefState, run_on};
use pfman_sim::{Preset, Region, RunOptions};

/// Operand addresses: sources at 0, 64 (each may span 64 bits), a one-bit or 8-bit
/// field at 128, the destination at 192.
pub const A: u32 = 0;
pub const B: u32 = 64;
pub const C: u32 = 128;
pub const D: u32 = 192;

/// A 4 × 2 region with 320 bits per PE and a small backing store.
pub fn tiny_preset() -> Preset {
    Preset {
        name: "props-4x2".into(),
        cols: 4,
        rows: 2,
        mem_bits: 320,
        backing_bits: 64,
        alu_width: 8,
        clock_hz: 100_000_000,
    }
}

pub fn fixed_field(addr: u32, f: FixedFmt) -> Field {
    Field::fixed(addr, f)
}

pub fn float_field(addr: u32, f: FloatFmt) -> Field {
    Field::float(addr, f)
}

/// Run `stream` on both machines from `region`'s state; panic with the first
/// difference if they disagree. Returns the reference's final state.
pub fn run_both(stream: &Stream, region: &mut Region) -> RefState {
    let mut st = RefState::from_region(region);
    if let Err(e) = run_on(stream, &mut st) {
        panic!("reference rejected the stream: {e}");
    }
    check_fast(stream, region, &st);
    st
}

/// Run the fast executor on `region` and compare with the reference's state.
pub fn check_fast(stream: &Stream, region: &mut Region, st: &RefState) {
    let report = match pfman_sim::run(stream, region, &RunOptions::default()) {
        Ok(r) => r,
        Err(errs) => panic!(
            "the fast executor rejected a stream the reference ran: {}\n{:?}",
            errs.iter()
                .map(|e| e.to_string())
                .collect::<Vec<_>>()
                .join("; "),
            stream.instrs
        ),
    };
    if let Some(d) = st.diff(region) {
        panic!(
            "fast executor and reference differ: {d}\nstream: {:?}",
            stream.instrs
        );
    }
    assert_eq!(report.any, st.any, "`any` results differ");
}

/// Run one instruction with the given initial field values (every PE gets the
/// same values) and return the destination's word at PE 0.
pub fn exec(instr: Instr, init: &[(Field, u64)], d: Field) -> u64 {
    exec_region(instr, init, d, (0, 0))
        .first()
        .map(|&(_, _, v)| v)
        .unwrap_or_default()
}

/// Run one instruction at a region origin; every PE's `(pe, screen pos, d's word)`.
pub fn exec_region(
    instr: Instr,
    init: &[(Field, u64)],
    d: Field,
    origin: (i64, i64),
) -> Vec<(usize, (i64, i64), u64)> {
    let p = tiny_preset();
    let mut region = Region::new(&p, origin);
    for pe in 0..region.pes() {
        for &(f, v) in init {
            region.write(pe, f, v);
        }
    }
    let st = run_both(&Stream::new(vec![instr]), &mut region);
    (0..st.pes())
        .map(|pe| (pe, st.position(pe), st.read(pe, &d)))
        .collect()
}

/// Run a stream on the tiny region where PE `pe` starts with `init(pe)` field values
/// and enable flag `enabled(pe)`; returns the reference's final state (checked
/// against the fast executor).
pub fn exec_per_pe(
    stream: &Stream,
    init: impl Fn(usize) -> Vec<(Field, u64)>,
    enabled: impl Fn(usize) -> bool,
) -> RefState {
    let p = tiny_preset();
    let mut region = Region::new(&p, (0, 0));
    for pe in 0..region.pes() {
        for (f, v) in init(pe) {
            region.write(pe, f, v);
        }
        region.set_enabled(pe, enabled(pe));
    }
    run_both(stream, &mut region)
}
