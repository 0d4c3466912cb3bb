//! Pixel-memory allocation: first fit over the free gaps, every field exactly its
//! format's width, freed at the end of its live range (a temporary when its value
//! is consumed, a variable when its scope ends). The high-water mark is the
//! memory the stream needs; what was live at that moment explains it.

use std::collections::BTreeMap;

#[derive(Clone, Debug)]
struct Block {
    width: u32,
    owner: String,
    temp: bool,
}

/// The allocator. Addresses below `base` belong to the rendering context.
#[derive(Clone, Debug, Default)]
pub struct Alloc {
    live: BTreeMap<u32, Block>,
    base: u32,
    peak: u32,
    /// What was live (owner, bits) when the peak was reached.
    at_peak: Vec<(String, u32)>,
}

impl Alloc {
    /// An allocator whose free memory starts at bit `base` (the context's fields
    /// sit below it) and that also avoids the given `(addr, width)` ranges.
    pub fn new(base: u32, reserved: &[(u32, u32, String)]) -> Alloc {
        let mut a = Alloc {
            base,
            peak: base,
            ..Alloc::default()
        };
        for (addr, width, name) in reserved {
            a.live.insert(
                *addr,
                Block {
                    width: *width,
                    owner: name.clone(),
                    temp: false,
                },
            );
        }
        a.note_peak();
        a
    }

    /// Allocates `width` bits (first fit at or above `base`).
    pub fn alloc(&mut self, width: u32, owner: &str, temp: bool) -> u32 {
        let mut at = self.base;
        for (&addr, b) in &self.live {
            let end = addr + b.width;
            if end <= at {
                continue;
            }
            if addr >= at + width {
                break;
            }
            at = at.max(end);
        }
        self.live.insert(
            at,
            Block {
                width,
                owner: owner.to_string(),
                temp,
            },
        );
        self.note_peak();
        at
    }

    fn high_water(&self) -> u32 {
        self.live
            .iter()
            .map(|(a, b)| a + b.width)
            .max()
            .unwrap_or(0)
            .max(self.base)
    }

    fn note_peak(&mut self) {
        let hw = self.high_water();
        if hw > self.peak || self.at_peak.is_empty() {
            self.peak = self.peak.max(hw);
            let mut by: BTreeMap<&str, u32> = BTreeMap::new();
            for b in self.live.values() {
                *by.entry(b.owner.as_str()).or_default() += b.width;
            }
            let mut v: Vec<(String, u32)> =
                by.into_iter().map(|(k, w)| (k.to_string(), w)).collect();
            v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
            self.at_peak = v;
        }
    }

    /// Frees the block at `addr` if it is a temporary; returns whether it did.
    pub fn free_temp(&mut self, addr: u32) -> bool {
        if self.live.get(&addr).is_some_and(|b| b.temp) {
            self.live.remove(&addr);
            return true;
        }
        false
    }

    /// Frees the block at `addr` whatever it holds.
    pub fn free(&mut self, addr: u32) {
        self.live.remove(&addr);
    }

    pub fn is_temp(&self, addr: u32) -> bool {
        self.live.get(&addr).is_some_and(|b| b.temp)
    }

    /// Turns a temporary into a variable's storage.
    pub fn adopt(&mut self, addr: u32, owner: &str) {
        if let Some(b) = self.live.get_mut(&addr) {
            b.temp = false;
            b.owner = owner.to_string();
        }
    }

    /// Turns a block into a temporary (freed when its value is consumed).
    pub fn make_temp(&mut self, addr: u32) {
        if let Some(b) = self.live.get_mut(&addr) {
            b.temp = true;
        }
    }

    /// The most bits ever in use (context fields included).
    pub fn peak(&self) -> u32 {
        self.peak
    }

    /// Owners and their bits at the peak, largest first.
    pub fn at_peak(&self) -> &[(String, u32)] {
        &self.at_peak
    }

    /// Bits live now.
    pub fn live_bits(&self) -> u32 {
        self.live.values().map(|b| b.width).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_fit_reuses_freed_gaps_and_keeps_the_peak() {
        let mut a = Alloc::new(10, &[]);
        let x = a.alloc(32, "x", true);
        let y = a.alloc(8, "y", true);
        assert_eq!((x, y), (10, 42));
        assert!(a.free_temp(x));
        let z = a.alloc(16, "z", false);
        assert_eq!(z, 10);
        let w = a.alloc(17, "w", true);
        assert_eq!(w, 50, "17 bits do not fit the 16-bit gap left at 26");
        assert_eq!(a.peak(), 67);
        assert!(!a.free_temp(z), "a variable is not freed as a temporary");
        assert_eq!(a.at_peak().first().map(|p| p.0.as_str()), Some("w"));
    }

    #[test]
    fn reserved_ranges_are_avoided() {
        let mut a = Alloc::new(0, &[(4, 4, "ctx".into())]);
        assert_eq!(a.alloc(4, "a", true), 0);
        assert_eq!(a.alloc(4, "b", true), 8);
        assert_eq!(a.live_bits(), 12);
    }
}
