//! Pixel-memory allocation, in two steps.
//!
//! While the host program runs, every value and temporary gets its own *virtual*
//! field ([`Alloc`]: a fresh slot above [`VBASE`], never reused), tagged with what it
//! holds. The stream the host emits is straight-line code (uniform control flow
//! ran on the host), so each virtual field's live range is exactly the span from
//! its first to its last access. [`pack`] then places the live ranges in physical
//! pixel memory, first fit in order of their starts, each exactly its format's
//! width, avoiding the rendering context's fields: ranges that do not overlap in
//! time share bits. The high-water mark is the memory the stream needs; what was
//! live at that moment explains it (the E0601 diagnostic).
//!
//! A masked write keeps the old value in disabled pixels, so a field stays live
//! from its first access (not its last write) to its last read: the span rule is
//! exact for this.

use std::collections::BTreeMap;

use pfman_sim::{Field, Instr, Operand, ShiftAmount};

/// Virtual fields start here; each takes a 64-bit slot.
pub const VBASE: u32 = 1 << 24;

#[derive(Clone, Debug)]
struct Block {
    temp: bool,
}

/// The virtual allocator.
#[derive(Clone, Debug, Default)]
pub struct Alloc {
    live: BTreeMap<u32, Block>,
    /// Per slot: width and owner.
    slots: Vec<(u32, String)>,
}

impl Alloc {
    pub fn new() -> Alloc {
        Alloc::default()
    }

    /// A fresh virtual field of `width` bits holding `owner`.
    pub fn alloc(&mut self, width: u32, owner: &str, temp: bool) -> u32 {
        let id = self.slots.len() as u32;
        self.slots.push((width, owner.to_string()));
        let addr = VBASE + id * 64;
        self.live.insert(addr, Block { temp });
        addr
    }

    /// Marks the temporary at `addr` consumed; returns whether it was one.
    pub fn free_temp(&mut self, addr: u32) -> bool {
        if self.live.get(&addr).is_some_and(|b| b.temp) {
            self.live.remove(&addr);
            return true;
        }
        false
    }

    /// Marks the block at `addr` dead whatever it holds.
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
        }
        if let Some(s) = self.slot_mut(addr) {
            s.1 = owner.to_string();
        }
    }

    /// Turns a block into a temporary (freed when its value is consumed).
    pub fn make_temp(&mut self, addr: u32) {
        if let Some(b) = self.live.get_mut(&addr) {
            b.temp = true;
        }
    }

    fn slot_mut(&mut self, addr: u32) -> Option<&mut (u32, String)> {
        let id = addr.checked_sub(VBASE)? / 64;
        self.slots.get_mut(id as usize)
    }

    /// Owner and width of the slot of virtual address `addr`.
    pub fn slot(&self, addr: u32) -> Option<&(u32, String)> {
        let id = addr.checked_sub(VBASE)? / 64;
        self.slots.get(id as usize)
    }

    pub fn slots(&self) -> usize {
        self.slots.len()
    }
}

/// Calls `f` on every field an instruction names.
pub fn fields_mut(i: &mut Instr, f: &mut impl FnMut(&mut Field)) {
    fn op(o: &mut Operand, f: &mut impl FnMut(&mut Field)) {
        if let Operand::Field(x) = o {
            f(x);
        }
    }
    match i {
        Instr::Mov { d, a } | Instr::Cvt { d, a, .. } | Instr::Un { d, a, .. } => {
            f(d);
            op(a, f);
        }
        Instr::Bin { d, a, b, .. } | Instr::Cmp { d, a, b, .. } => {
            f(d);
            op(a, f);
            op(b, f);
        }
        Instr::Shift { d, a, amount, .. } => {
            f(d);
            op(a, f);
            if let ShiftAmount::Field(x) = amount {
                f(x);
            }
        }
        Instr::Sel { d, c, a, b } => {
            f(d);
            op(c, f);
            op(a, f);
            op(b, f);
        }
        Instr::Lin { d, .. } | Instr::Quad { d, .. } | Instr::Load { d, .. } => f(d),
        Instr::EnAnd { f: x }
        | Instr::EnSave { f: x }
        | Instr::EnRestore { f: x }
        | Instr::EnElse { f: x } => f(x),
        Instr::Out { fields, .. } => {
            for x in fields {
                f(x);
            }
        }
        Instr::Print { text, fields } => {
            // each field's `<m[ADDR]>` placeholder in the text follows the field
            let mut at = 0;
            for x in fields {
                let old = format!("<m[{}]>", x.addr);
                f(x);
                if let Some(k) = text.get(at..).and_then(|t| t.find(&old)) {
                    let new = format!("<m[{}]>", x.addr);
                    text.replace_range(at + k..at + k + old.len(), &new);
                    at += k + new.len();
                }
            }
        }
        Instr::Store { a, .. } => f(a),
        Instr::EnAll | Instr::Any | Instr::SkipNone { .. } => {}
    }
}

/// The result of [`pack`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Packing {
    /// One past the highest bit used (context included).
    pub peak: u32,
    /// What was live (owner, bits) when the peak was reached, largest first.
    pub at_peak: Vec<(String, u32)>,
}

/// Places the virtual fields of `instrs` in physical memory (see the module
/// documentation) and rewrites the instructions. `reserved`: the context's
/// `(addr, width, what)` ranges, live throughout.
pub fn pack(instrs: &mut [Instr], alloc: &Alloc, reserved: &[(u32, u32, String)]) -> Packing {
    // live ranges of the virtual slots
    let mut span: BTreeMap<u32, (usize, usize)> = BTreeMap::new();
    for (i, ins) in instrs.iter_mut().enumerate() {
        fields_mut(ins, &mut |f: &mut Field| {
            if f.addr >= VBASE {
                let base = VBASE + (f.addr - VBASE) / 64 * 64;
                let e = span.entry(base).or_insert((i, i));
                e.1 = i;
            }
        });
    }
    let mut order: Vec<(u32, usize, usize)> = span.iter().map(|(a, s)| (*a, s.0, s.1)).collect();
    order.sort_by_key(|x| (x.1, x.0));
    let mut placed: BTreeMap<u32, u32> = BTreeMap::new();
    // active: phys addr -> (width, last, owner)
    let mut active: BTreeMap<u32, (u32, usize, String)> = BTreeMap::new();
    for (a, w, what) in reserved {
        active.insert(*a, (*w, usize::MAX, what.clone()));
    }
    let mut out = Packing::default();
    let note = |active: &BTreeMap<u32, (u32, usize, String)>, out: &mut Packing| {
        let hw = active.iter().map(|(a, b)| a + b.0).max().unwrap_or(0);
        if hw > out.peak || out.at_peak.is_empty() {
            out.peak = out.peak.max(hw);
            let mut by: BTreeMap<&str, u32> = BTreeMap::new();
            for b in active.values() {
                *by.entry(b.2.as_str()).or_default() += b.0;
            }
            let mut v: Vec<(String, u32)> =
                by.into_iter().map(|(k, w)| (k.to_string(), w)).collect();
            v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
            out.at_peak = v;
        }
    };
    note(&active, &mut out);
    for (vaddr, start, last) in order {
        active.retain(|_, b| b.1 >= start);
        let (width, owner) = alloc
            .slot(vaddr)
            .cloned()
            .unwrap_or((64, "temporaries".into()));
        let mut at = 0u32;
        for (&addr, b) in &active {
            let end = addr + b.0;
            if end <= at {
                continue;
            }
            if addr >= at + width {
                break;
            }
            at = at.max(end);
        }
        active.insert(at, (width, last, owner));
        placed.insert(vaddr, at);
        note(&active, &mut out);
    }
    for ins in instrs.iter_mut() {
        fields_mut(ins, &mut |f: &mut Field| {
            if f.addr >= VBASE {
                let base = VBASE + (f.addr - VBASE) / 64 * 64;
                if let Some(p) = placed.get(&base) {
                    f.addr = p + (f.addr - base);
                }
            }
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use pfman_sim::{FloatFmt, Imm};

    fn mov(d: Field, a: Field) -> Instr {
        Instr::Mov {
            d,
            a: Operand::Field(a),
        }
    }

    #[test]
    fn ranges_that_do_not_overlap_share_bits_and_the_context_is_avoided() {
        let mut al = Alloc::new();
        let f = |a: u32| Field::float(a, FloatFmt::SINGLE);
        let x = f(al.alloc(32, "x", false));
        let y = f(al.alloc(32, "y", false));
        let z = f(al.alloc(32, "z", false));
        let ctx = f(0);
        let mut s = vec![
            Instr::Mov {
                d: x,
                a: Operand::Imm(Imm::real(1.0)),
            },
            mov(y, x), // x dies here
            mov(z, y), // y dies here
            mov(ctx, z),
        ];
        let p = pack(&mut s, &al, &[(0, 32, "context".into())]);
        // x at 32; y overlaps x at instruction 1 -> 64; z starts at 2, x is dead -> 32
        assert_eq!(s[1].dest().map(|d| d.addr), Some(64));
        assert_eq!(s[2].dest().map(|d| d.addr), Some(32));
        assert_eq!(p.peak, 96);
        assert!(p.at_peak.iter().any(|o| o.0 == "context"));
    }

    #[test]
    fn temporaries_are_marked_and_adopted() {
        let mut al = Alloc::new();
        let a = al.alloc(8, "t", true);
        assert!(al.is_temp(a));
        al.adopt(a, "v");
        assert!(!al.free_temp(a));
        assert_eq!(al.slot(a).map(|s| s.1.as_str()), Some("v"));
        al.make_temp(a);
        assert!(al.free_temp(a));
    }
}
