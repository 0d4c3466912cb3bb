//! Run reports: cycles (total and by instruction class), memory in use, simulated
//! time at the preset's clock, `any` results and `print` traces.

use std::collections::BTreeMap;
use std::fmt;

use crate::preset::Preset;

/// What one run of a stream cost and returned to the host.
#[derive(Clone, Debug, PartialEq)]
pub struct RunReport {
    pub preset: Preset,
    pub origin: (i64, i64),
    /// Instructions that ran (the stream's length less the skipped ones).
    pub instructions: u64,
    /// Total cycles of the instructions that ran, whatever the enable flags.
    pub cycles: u64,
    /// Instructions skipped by `skip.none` (no PE was enabled).
    pub skipped: u64,
    /// The cycles those instructions would have cost.
    pub skipped_cycles: u64,
    /// The skipped ranges as (first instruction index, count), in order.
    pub skips: Vec<(usize, usize)>,
    /// Class → (instructions, cycles) of the instructions that ran.
    pub by_class: BTreeMap<&'static str, (u64, u64)>,
    /// Pixel-memory bits touched in this region's session so far (its peak use: the
    /// machine never frees a bit within a session).
    pub bits_in_use: u64,
    /// The values of the stream's `any` instructions, in order.
    pub any: Vec<bool>,
    /// `print` lines at the debug PE.
    pub trace: Vec<String>,
    /// Of the instructions that ran: those the executor ran on its fused `u32`
    /// lane kernels, and those it ran on the staged exact lanes (its slow path).
    /// The rest (linear and quadratic evaluators, enable-flag operations,
    /// `load`/`store`, `any`, `skip.none`, `print`, `out`) have kernels of their
    /// own. Host-side figures only: the simulated machine's cycles do not depend
    /// on them.
    pub fused: u64,
    pub staged: u64,
}

impl RunReport {
    /// Whether instruction `index` of the stream ran (was not skipped).
    pub fn ran(&self, index: usize) -> bool {
        let k = self.skips.partition_point(|&(s, _)| s <= index);
        k == 0 || {
            let (s, n) = self.skips[k - 1];
            index >= s + n
        }
    }

    /// Simulated time at the preset clock, in seconds.
    pub fn simulated_seconds(&self) -> f64 {
        self.cycles as f64 / self.preset.clock_hz as f64
    }
}

impl fmt::Display for RunReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.preset)?;
        writeln!(f, "region origin ({}, {})", self.origin.0, self.origin.1)?;
        writeln!(
            f,
            "{} instructions, {} cycles, {:.3} us at {} MHz",
            self.instructions,
            self.cycles,
            self.simulated_seconds() * 1e6,
            self.preset.clock_hz as f64 / 1e6
        )?;
        if self.skipped > 0 {
            writeln!(
                f,
                "skipped (no pixel enabled): {} instructions in {} range(s), {} cycles saved",
                self.skipped,
                self.skips.len(),
                self.skipped_cycles
            )?;
        }
        writeln!(
            f,
            "executor kernels: {} fused, {} staged (slow path), {} other",
            self.fused,
            self.staged,
            self.instructions.saturating_sub(self.fused + self.staged)
        )?;
        writeln!(
            f,
            "pixel memory in use: {} of {} bits per PE",
            self.bits_in_use, self.preset.mem_bits
        )?;
        let mut classes: Vec<_> = self.by_class.iter().collect();
        classes.sort_by(|a, b| b.1.1.cmp(&a.1.1).then(a.0.cmp(b.0)));
        writeln!(f, "cycles by class:")?;
        for (name, (n, c)) in classes {
            writeln!(f, "  {name:<22} {n:>6} instr {c:>10} cycles")?;
        }
        if !self.any.is_empty() {
            let v: Vec<_> = self
                .any
                .iter()
                .map(|b| if *b { "1" } else { "0" })
                .collect();
            writeln!(f, "any: {}", v.join(" "))?;
        }
        for t in &self.trace {
            writeln!(f, "print: {t}")?;
        }
        Ok(())
    }
}
