//! The host side of a run: segments ending at `skip.none`, chunk-major execution
//! of each segment, `any` and `print`, and the report (cycles, classes, skips).

use super::*;

/// Validates `stream` for the region's preset and runs it on the region's state
/// (memory, enable flags and outputs persist across streams of one session).
pub fn run(
    stream: &Stream,
    region: &mut Region,
    opts: &RunOptions,
) -> Result<RunReport, Vec<StreamError>> {
    run_paths(stream, region, opts, true)
}

/// [`run`] with every fused kernel turned off: each instruction runs on the staged
/// exact lanes (the slow path). Memory, enable flags, outputs and the report's
/// cycles are the same as [`run`]'s, bit for bit; only the host time and the
/// report's kernel counts differ. For differential tests and benchmarks.
pub fn run_staged(
    stream: &Stream,
    region: &mut Region,
    opts: &RunOptions,
) -> Result<RunReport, Vec<StreamError>> {
    run_paths(stream, region, opts, false)
}

fn run_paths(
    stream: &Stream,
    region: &mut Region,
    opts: &RunOptions,
    fused: bool,
) -> Result<RunReport, Vec<StreamError>> {
    validate(stream, &region.preset)?;
    let ops: Vec<Op> = stream.instrs.iter().map(compile).collect();
    let host = execute(&ops, region, opts, fused);
    let tally = account(stream, &host.executed, region);
    let count = |p: Path| {
        host.paths
            .iter()
            .zip(&host.executed)
            .filter(|&(&q, &ran)| ran && q == p)
            .count() as u64
    };
    Ok(RunReport {
        preset: region.preset.clone(),
        origin: region.origin,
        instructions: tally.instructions,
        cycles: tally.cycles,
        by_class: tally.by_class,
        bits_in_use: region.bits_in_use(),
        any: host.any,
        skipped: tally.skipped,
        skipped_cycles: tally.skipped_cycles,
        skips: host.skips,
        trace: host.trace,
        fused: count(Path::Fused),
        staged: count(Path::Staged),
    })
}

/// What the host saw while a stream ran.
struct Execution {
    /// Per instruction: whether it ran (false: inside a taken `skip.none`).
    executed: Vec<bool>,
    /// The taken skips: (first skipped instruction, how many).
    skips: Vec<(usize, usize)>,
    /// The value of each `any`, in stream order.
    any: Vec<bool>,
    /// The `print` lines of the debug PE.
    trace: Vec<String>,
    /// Per instruction: the kernel that ran it (the same on every chunk: the
    /// choice depends on the instruction's fields and formats alone).
    paths: Vec<Path>,
}

/// Runs the compiled stream on the region: chunk-major, in segments that end at
/// a `skip.none`; `any` and `print` are the host's, the rest [`exec_chunk`]'s.
fn execute(ops: &[Op], region: &mut Region, opts: &RunOptions, fused: bool) -> Execution {
    // slot of each `any` (none is ever skipped: skipped ranges hold no `any`)
    let mut any_slot = vec![usize::MAX; ops.len()];
    let mut any: Vec<bool> = Vec::new();
    for (i, o) in ops.iter().enumerate() {
        if matches!(o.instr, Instr::Any) {
            any_slot[i] = any.len();
            any.push(false);
        }
    }
    let mut trace = Vec::new();
    let mut scratch = Scratch {
        a: Box::new([0; CHUNK]),
        b: Box::new([0; CHUNK]),
        c: Box::new([0; CHUNK]),
        w: Lanes32::new(),
    };
    let mut paths = vec![Path::Other; ops.len()];
    let pes = region.pes;
    // The stream runs in segments that end at a `skip.none`: each segment runs
    // chunk-major over the whole array, then the host asks whether any PE is
    // enabled and skips or goes on. Without skips the stream is one segment.
    let mut executed = vec![false; ops.len()];
    let mut skips: Vec<(usize, usize)> = Vec::new();
    let mut pc = 0;
    while pc < ops.len() {
        let seg_end = (pc..ops.len())
            .find(|&i| matches!(ops[i].instr, Instr::SkipNone { .. }))
            .unwrap_or(ops.len());
        let mut start = 0;
        while start < pes {
            let n = CHUNK.min(pes - start);
            for (idx, op) in ops.iter().enumerate().take(seg_end).skip(pc) {
                match &op.instr {
                    Instr::Any => {
                        let e = &region.enable[start..start + n];
                        if let Some(slot) = any.get_mut(any_slot[idx]) {
                            *slot |= e.iter().any(|&x| x != 0);
                        }
                    }
                    Instr::Print { text, fields } => {
                        if let Some(pe) = opts.debug_pe
                            && (start..start + n).contains(&pe)
                            && region.enabled(pe)
                        {
                            trace.push(format_trace(region, idx, pe, text, fields));
                        }
                    }
                    Instr::Out { .. } | Instr::SkipNone { .. } => {}
                    _ => paths[idx] = exec_chunk(region, op, start, n, &mut scratch, fused),
                }
            }
            start += n;
        }
        executed[pc..seg_end].fill(true);
        pc = seg_end;
        if let Some(Instr::SkipNone { n }) = ops.get(pc).map(|o| &o.instr) {
            executed[pc] = true;
            let none = region.enable.iter().all(|&e| e == 0);
            pc += 1;
            if none && *n > 0 {
                skips.push((pc, *n as usize));
                pc += *n as usize;
            }
        }
    }
    Execution {
        executed,
        skips,
        any,
        trace,
        paths,
    }
}

/// The instructions that ran and that were skipped, counted and costed.
struct Tally {
    instructions: u64,
    cycles: u64,
    by_class: BTreeMap<&'static str, (u64, u64)>,
    skipped: u64,
    skipped_cycles: u64,
}

/// The stream's region-level effects, in stream order (the outputs it declares,
/// the memory it touches, skipped or not), and its [`Tally`].
fn account(stream: &Stream, executed: &[bool], region: &mut Region) -> Tally {
    let mut by_class: BTreeMap<&'static str, (u64, u64)> = BTreeMap::new();
    let mut cycles = 0u64;
    let mut instructions = 0u64;
    let mut skipped = 0u64;
    let mut skipped_cycles = 0u64;
    for (instr, &ran) in stream.instrs.iter().zip(executed) {
        if let Instr::Out { name, fields } = instr {
            match region.outputs.iter_mut().find(|(n, _)| n == name) {
                Some(slot) => slot.1 = fields.clone(),
                None => region.outputs.push((name.clone(), fields.clone())),
            }
        }
        // the stream's footprint, skipped or not
        if let Some(d) = instr.dest() {
            region.mark_used(d.addr, d.width);
        }
        for f in instr.reads() {
            region.mark_used(f.addr, f.width);
        }
        let c = cost(instr, &region.preset);
        if !ran {
            skipped += 1;
            skipped_cycles += c;
            continue;
        }
        instructions += 1;
        cycles += c;
        let e = by_class.entry(class_of(instr)).or_default();
        e.0 += 1;
        e.1 += c;
    }
    Tally {
        instructions,
        cycles,
        by_class,
        skipped,
        skipped_cycles,
    }
}

/// Runs a stream on a fresh region (zeroed memory, all PEs enabled) at `origin`
/// and returns the final state with the report.
pub fn run_fresh(
    stream: &Stream,
    preset: &Preset,
    origin: (i64, i64),
    opts: &RunOptions,
) -> Result<(Region, RunReport), Vec<StreamError>> {
    let mut region = Region::new(preset, origin);
    let report = run(stream, &mut region, opts)?;
    Ok((region, report))
}

fn format_trace(region: &Region, idx: usize, pe: usize, text: &str, fields: &[Field]) -> String {
    let (x, y) = region.screen_pos(pe);
    // each field fills the first `<m[ADDR]>` placeholder for its address after
    // the previous one; fields without a placeholder are listed after the text
    let mut out = String::new();
    let mut rest = text;
    let mut extra = String::new();
    for f in fields {
        let bits = region.read(pe, *f);
        let v = num::to_f64(bits, f.fmt);
        let shown = match f.fmt {
            // floats are at most single: the shortest spelling that reads back
            Format::Float(_) => format!("{}", v as f32),
            _ => format!("{v}"),
        };
        let mark = format!("<m[{}]>", f.addr);
        match rest.find(&mark) {
            Some(at) => {
                out.push_str(&rest[..at]);
                out.push_str(&shown);
                rest = &rest[at + mark.len()..];
            }
            None => extra.push_str(&format!(" m[{}:{}]={shown} ({bits:#x})", f.addr, f.width)),
        }
    }
    out.push_str(rest);
    format!("[{idx}] pe({x},{y}) {out}{extra}")
}
