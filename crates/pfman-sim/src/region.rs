//! The state of one region: every PE's pixel memory, backing store, enable flag and
//! screen position, plus the region's output marks.
//!
//! Layout (for speed): memory is stored as 32-bit **word columns**. Word `k` of every
//! PE (bits `32k .. 32k+32`) is contiguous: `mem[k * pes + pe]`. A field
//! `m[addr:width]` lies in word `addr / 32` (and the next one or two words when it
//! crosses a 32-bit boundary), so one instruction is a loop over contiguous `u32`s,
//! one lane per PE, that the compiler vectorizes four lanes to an SSE2 register:
//! shift, mask, sign-extend, compute, merge back under the enable mask. A field that
//! lies within one 32-bit word (an IEEE single at `addr % 32 == 0`, a 16-bit fixed
//! at `addr % 16 == 0`) never touches a second column. Enable flags are a `u32` mask
//! per PE (0 or all ones) so masked writes are branch-free. The backing store uses
//! the same layout.

use crate::isa::{BackingField, Field};
use crate::preset::Preset;

/// One region's machine state (one session of several streams).
#[derive(Clone, Debug)]
pub struct Region {
    pub(crate) preset: Preset,
    pub(crate) origin: (i64, i64),
    pub(crate) pes: usize,
    /// 64-bit words per PE (the memory holds twice as many 32-bit columns).
    pub(crate) mem_words: usize,
    pub(crate) mem: Vec<u32>,
    pub(crate) backing: Vec<u32>,
    /// 0 or `u32::MAX` per PE.
    pub(crate) enable: Vec<u32>,
    pub(crate) outputs: Vec<(String, Vec<Field>)>,
    /// One bit per pixel-memory bit: touched by some instruction this session.
    pub(crate) used: Vec<u64>,
}

/// The mask of the low `width` bits (`width` in 0..=64).
#[inline(always)]
pub fn low_mask(width: u32) -> u64 {
    if width >= 64 {
        u64::MAX
    } else {
        (1u64 << width) - 1
    }
}

/// Regions started ([`Region::new`]) in this process, for [`regions_started`].
static STARTED: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// How many fresh regions ([`Region::new`]; a clone does not count) this
/// process has started: the simulator's own count of region runs, so that a
/// caller can check how many regions a pipeline really simulated (the
/// difference between two readings). Process-wide: concurrent callers in one
/// process add to the same count.
pub fn regions_started() -> u64 {
    STARTED.load(std::sync::atomic::Ordering::Relaxed)
}

impl Region {
    /// A fresh region: memory and backing store zeroed, every PE enabled, no outputs.
    /// `origin` is the screen position of PE (0, 0); each coordinate is clamped to
    /// ±2^31 so that the expression evaluators' products stay exact. Counted
    /// by [`regions_started`].
    pub fn new(preset: &Preset, origin: (i64, i64)) -> Region {
        STARTED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        const LIM: i64 = 1 << 31;
        let origin = (origin.0.clamp(-LIM, LIM), origin.1.clamp(-LIM, LIM));
        let pes = preset.pes();
        let mem_words = (preset.mem_bits as usize).div_ceil(64);
        let backing_words = (preset.backing_bits as usize).div_ceil(64);
        Region {
            preset: preset.clone(),
            origin,
            pes,
            mem_words,
            mem: vec![0; 2 * mem_words * pes],
            backing: vec![0; 2 * backing_words * pes],
            enable: vec![u32::MAX; pes],
            outputs: Vec::new(),
            used: vec![0; mem_words],
        }
    }

    pub fn preset(&self) -> &Preset {
        &self.preset
    }
    pub fn origin(&self) -> (i64, i64) {
        self.origin
    }
    /// Number of PEs.
    pub fn pes(&self) -> usize {
        self.pes
    }
    /// The PE at column `col`, row `row` (`None` outside the array).
    pub fn pe_index(&self, col: u32, row: u32) -> Option<usize> {
        (col < self.preset.cols && row < self.preset.rows)
            .then(|| row as usize * self.preset.cols as usize + col as usize)
    }
    /// Column and row of a PE.
    pub fn pe_col_row(&self, pe: usize) -> (u32, u32) {
        let cols = self.preset.cols as usize;
        ((pe % cols) as u32, (pe / cols) as u32)
    }
    /// Screen position of a PE: region origin + (column, row).
    pub fn screen_pos(&self, pe: usize) -> (i64, i64) {
        let (c, r) = self.pe_col_row(pe);
        (self.origin.0 + c as i64, self.origin.1 + r as i64)
    }

    /// The raw bits of `field` in PE `pe`, zero-extended (bit `field.addr` is bit 0).
    /// The field's format is ignored. Bits beyond pixel memory, a width above 64
    /// (taken as 64) or a PE outside the array read as 0.
    pub fn read(&self, pe: usize, field: Field) -> u64 {
        read_bits(
            &self.mem,
            self.pes,
            self.preset.mem_bits,
            pe,
            field.addr,
            field.width,
        )
    }

    /// Sets the raw bits of `field` in PE `pe` (test and host set-up: ignores the
    /// enable flag). Bits beyond pixel memory or a PE outside the array are ignored.
    pub fn write(&mut self, pe: usize, field: Field, bits: u64) {
        let (pes, mb) = (self.pes, self.preset.mem_bits);
        write_bits(&mut self.mem, pes, mb, pe, field.addr, field.width, bits)
    }

    /// Pixel-memory bit `addr` of PE `pe` (false beyond memory).
    pub fn bit(&self, pe: usize, addr: u32) -> bool {
        read_bits(&self.mem, self.pes, self.preset.mem_bits, pe, addr, 1) == 1
    }

    /// The whole pixel memory of one PE as `mem_bits.div_ceil(64)` words, bit `i` of
    /// memory being bit `i % 64` of word `i / 64` (for bit-for-bit comparisons).
    pub fn memory_image(&self, pe: usize) -> Vec<u64> {
        if pe >= self.pes {
            return Vec::new();
        }
        (0..self.mem_words)
            .map(|k| {
                let lo = self.mem[2 * k * self.pes + pe] as u64;
                let hi = self.mem[(2 * k + 1) * self.pes + pe] as u64;
                lo | hi << 32
            })
            .collect()
    }

    /// The raw bits of a backing-store field (0 outside it).
    pub fn read_backing(&self, pe: usize, f: BackingField) -> u64 {
        read_bits(
            &self.backing,
            self.pes,
            self.preset.backing_bits,
            pe,
            f.addr,
            f.width,
        )
    }

    /// Sets a backing-store field (host set-up; ignores enable).
    pub fn write_backing(&mut self, pe: usize, f: BackingField, bits: u64) {
        let (pes, bb) = (self.pes, self.preset.backing_bits);
        write_bits(&mut self.backing, pes, bb, pe, f.addr, f.width, bits)
    }

    /// The enable flag of a PE (false outside the array).
    pub fn enabled(&self, pe: usize) -> bool {
        self.enable.get(pe).is_some_and(|&e| e != 0)
    }
    pub fn set_enabled(&mut self, pe: usize, on: bool) {
        if let Some(e) = self.enable.get_mut(pe) {
            *e = if on { u32::MAX } else { 0 };
        }
    }
    /// Number of enabled PEs.
    pub fn enabled_count(&self) -> usize {
        self.enable.iter().filter(|&&e| e != 0).count()
    }

    /// The output marks (`out NAME, …`), latest mark per name, in first-mark order.
    pub fn outputs(&self) -> &[(String, Vec<Field>)] {
        &self.outputs
    }
    /// The fields of output channel `name`.
    pub fn output(&self, name: &str) -> Option<&[Field]> {
        self.outputs
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, f)| f.as_slice())
    }

    /// Pixel-memory bits touched (read or written) by the streams run so far.
    pub fn bits_in_use(&self) -> u64 {
        self.used.iter().map(|w| w.count_ones() as u64).sum()
    }

    /// Records `addr .. addr+width` as in use (counted by [`Region::bits_in_use`]).
    pub fn mark_used(&mut self, addr: u32, width: u32) {
        let end = (addr as u64 + width as u64).min(self.preset.mem_bits as u64);
        for b in addr as u64..end {
            self.used[(b / 64) as usize] |= 1 << (b % 64);
        }
    }
}

fn read_bits(mem: &[u32], pes: usize, total_bits: u32, pe: usize, addr: u32, width: u32) -> u64 {
    let width = width.min(64);
    if pe >= pes || width == 0 {
        return 0;
    }
    let mut out = 0u64;
    for i in 0..width {
        let b = addr as u64 + i as u64;
        if b >= total_bits as u64 {
            break;
        }
        let w = mem[(b / 32) as usize * pes + pe];
        out |= (((w >> (b % 32)) & 1) as u64) << i;
    }
    out
}

fn write_bits(
    mem: &mut [u32],
    pes: usize,
    total_bits: u32,
    pe: usize,
    addr: u32,
    width: u32,
    bits: u64,
) {
    let width = width.min(64);
    if pe >= pes {
        return;
    }
    for i in 0..width {
        let b = addr as u64 + i as u64;
        if b >= total_bits as u64 {
            break;
        }
        let w = &mut mem[(b / 32) as usize * pes + pe];
        let bit = 1u32 << (b % 32);
        if (bits >> i) & 1 == 1 {
            *w |= bit;
        } else {
            *w &= !bit;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::isa::{Field, FixedFmt};

    #[test]
    fn read_write_across_words() {
        let mut r = Region::new(&Preset::pixelflow(), (0, 0));
        let f = Field::fixed(60, FixedFmt::u(16, 0));
        r.write(5, f, 0xbeef);
        assert_eq!(r.read(5, f), 0xbeef);
        assert_eq!(r.read(4, f), 0);
        assert_eq!(r.memory_image(5)[0] >> 60, 0xf);
        assert_eq!(r.memory_image(5)[1], 0xbee);
        // beyond memory reads as zero and writes are dropped
        let g = Field::fixed(2040, FixedFmt::u(16, 0));
        r.write(0, g, 0xffff);
        assert_eq!(r.read(0, g), 0xff);
        assert_eq!(r.read(9999, f), 0);
    }

    #[test]
    fn positions() {
        let r = Region::new(&Preset::pixelflow(), (256, 64));
        let pe = r.pe_index(3, 2).unwrap();
        assert_eq!(pe, 2 * 128 + 3);
        assert_eq!(r.screen_pos(pe), (259, 66));
        assert_eq!(r.pe_index(128, 0), None);
    }
}

/// An 8-bit image of a region's `color` channel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ColorImage {
    pub width: u32,
    pub height: u32,
    /// 1 (gray), 3 (RGB) or 4 (RGBA).
    pub channels: u32,
    /// Row-major, row 0 at the top (PE row 0), `channels` bytes per pixel.
    pub data: Vec<u8>,
}

impl Region {
    /// The `color` output channel as 8-bit pixels: each field's value `v` (fixed or
    /// float) becomes `clamp(⌊v·256⌋, 0, 255)` (so `u.fixed<8,8>` maps bit for bit
    /// and 1.0 maps to 255); NaN becomes 0. Errors say why there is no image.
    pub fn color_image(&self) -> Result<ColorImage, String> {
        let Some(fields) = self.output("color") else {
            return Err("the stream marks no `color` channel (out color, r, g, b)".into());
        };
        let channels = fields.len() as u32;
        if !matches!(channels, 1 | 3 | 4) {
            return Err(format!(
                "the `color` channel has {channels} fields; an image needs 1 (gray), 3 (RGB) or 4 (RGBA)"
            ));
        }
        let mut data = Vec::with_capacity(self.pes * channels as usize);
        for pe in 0..self.pes {
            for f in fields {
                let v = crate::num::to_f64(self.read(pe, *f), f.fmt);
                let b = if v.is_nan() {
                    0.0
                } else {
                    (v * 256.0).floor().clamp(0.0, 255.0)
                };
                data.push(b as u8);
            }
        }
        Ok(ColorImage {
            width: self.preset.cols,
            height: self.preset.rows,
            channels,
            data,
        })
    }
}
