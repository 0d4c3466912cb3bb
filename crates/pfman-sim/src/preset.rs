//! Machine presets: array size, pixel memory, backing store, ALU width, clock.
//!
//! Every figure the simulator uses comes from a [`Preset`]; the two named presets
//! follow `docs/igstream.md` (its machine table), and any figure can be overridden
//! (`Preset::apply_override("mem_bits=4096")`).

use std::fmt;

/// One node's SIMD array and its timing.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Preset {
    /// `pixelflow`, `pxpl5`, or a name with `+overrides`.
    pub name: String,
    /// PE columns (screen x) in one region.
    pub cols: u32,
    /// PE rows (screen y) in one region.
    pub rows: u32,
    /// Pixel memory bits per PE.
    pub mem_bits: u32,
    /// Backing-store bits per PE (0: no backing store).
    pub backing_bits: u32,
    /// ALU width in bits (`w` in the cost table).
    pub alu_width: u32,
    /// Clock in Hz.
    pub clock_hz: u64,
}

/// The figures a preset override may name, with what they mean.
pub const OVERRIDE_KEYS: &[(&str, &str)] = &[
    ("cols", "PE columns per region"),
    ("rows", "PE rows per region"),
    ("mem_bits", "pixel memory bits per PE"),
    ("backing_bits", "backing-store bits per PE"),
    ("alu_width", "ALU width in bits"),
    ("clock_hz", "clock in Hz"),
];

/// Largest figures accepted by overrides (keeps region buffers allocatable).
const MAX_PES: u64 = 1 << 20;
const MAX_MEM_BITS: u32 = 1 << 16;
/// Largest simulated memory of a region (pixel + backing), in bits: 512 MiB.
const MAX_TOTAL_BITS: u64 = 1 << 32;

impl Preset {
    /// `pixelflow`: 128 × 64 PEs, 2,048 bits each, byte-serial ALU, 100 MHz.
    pub fn pixelflow() -> Preset {
        Preset {
            name: "pixelflow".into(),
            cols: 128,
            rows: 64,
            mem_bits: 2048,
            backing_bits: 0,
            alu_width: 8,
            clock_hz: 100_000_000,
        }
    }

    /// `pxpl5`: Pixel-Planes 5, 128 × 128 PEs, 208 bits each plus a 4,096-bit
    /// backing store, bit-serial ALU, 40 MHz.
    pub fn pxpl5() -> Preset {
        Preset {
            name: "pxpl5".into(),
            cols: 128,
            rows: 128,
            mem_bits: 208,
            backing_bits: 4096,
            alu_width: 1,
            clock_hz: 40_000_000,
        }
    }

    /// The preset names [`Preset::by_name`] knows.
    pub const NAMES: &'static [&'static str] = &["pixelflow", "pxpl5"];

    pub fn by_name(name: &str) -> Option<Preset> {
        match name {
            "pixelflow" => Some(Preset::pixelflow()),
            "pxpl5" => Some(Preset::pxpl5()),
            _ => None,
        }
    }

    /// Number of PEs in a region.
    pub fn pes(&self) -> usize {
        self.cols as usize * self.rows as usize
    }

    /// Applies one `key=value` override (keys in [`OVERRIDE_KEYS`]). The name gets
    /// `+key=value` appended so reports show what was changed.
    /// On an error the preset is unchanged.
    pub fn apply_override(&mut self, spec: &str) -> Result<(), String> {
        let mut next = self.clone();
        next.apply_inner(spec)?;
        *self = next;
        Ok(())
    }

    fn apply_inner(&mut self, spec: &str) -> Result<(), String> {
        let Some((key, value)) = spec.split_once('=') else {
            return Err(format!(
                "override `{spec}` is not `key=value`; keys: {}",
                key_list()
            ));
        };
        let key = key.trim();
        let value = value.trim().replace('_', "");
        let v: u64 = value
            .parse()
            .map_err(|_| format!("override `{spec}`: `{value}` is not a whole number"))?;
        let small = |v: u64, lo: u64, hi: u64| -> Result<u32, String> {
            if (lo..=hi).contains(&v) {
                Ok(v as u32)
            } else {
                Err(format!(
                    "override `{spec}`: {key} must be between {lo} and {hi}"
                ))
            }
        };
        match key {
            "cols" => self.cols = small(v, 1, 4096)?,
            "rows" => self.rows = small(v, 1, 4096)?,
            "mem_bits" => self.mem_bits = small(v, 1, MAX_MEM_BITS as u64)?,
            "backing_bits" => self.backing_bits = small(v, 0, MAX_MEM_BITS as u64)?,
            "alu_width" => self.alu_width = small(v, 1, 64)?,
            "clock_hz" => {
                if v == 0 {
                    return Err(format!("override `{spec}`: clock_hz must be positive"));
                }
                self.clock_hz = v
            }
            _ => {
                return Err(format!(
                    "unknown preset figure `{key}`; known: {}",
                    key_list()
                ));
            }
        }
        if self.cols as u64 * self.rows as u64 > MAX_PES {
            return Err(format!(
                "override `{spec}`: cols × rows must be at most {MAX_PES}"
            ));
        }
        let total =
            self.cols as u64 * self.rows as u64 * (self.mem_bits as u64 + self.backing_bits as u64);
        if total > MAX_TOTAL_BITS {
            return Err(format!(
                "override `{spec}`: a region of {} PEs with {} bits each needs {} MiB; the limit is {} MiB",
                self.cols as u64 * self.rows as u64,
                self.mem_bits as u64 + self.backing_bits as u64,
                total / 8 / 1024 / 1024,
                MAX_TOTAL_BITS / 8 / 1024 / 1024
            ));
        }
        self.name.push_str(&format!("+{key}={v}"));
        Ok(())
    }
}

fn key_list() -> String {
    OVERRIDE_KEYS
        .iter()
        .map(|(k, _)| *k)
        .collect::<Vec<_>>()
        .join(", ")
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "preset {}: {}x{} PEs, {} bits/PE",
            self.name, self.cols, self.rows, self.mem_bits
        )?;
        if self.backing_bits > 0 {
            write!(f, " + {} backing", self.backing_bits)?;
        }
        write!(
            f,
            ", {}-bit ALU, {} MHz",
            self.alu_width,
            self.clock_hz as f64 / 1e6
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_follow_hardware_md() {
        let p = Preset::pixelflow();
        assert_eq!((p.pes(), p.mem_bits, p.alu_width), (8192, 2048, 8));
        let q = Preset::pxpl5();
        assert_eq!(
            (q.pes(), q.mem_bits, q.backing_bits, q.alu_width),
            (16384, 208, 4096, 1)
        );
        assert_eq!(q.clock_hz, 40_000_000);
    }

    #[test]
    fn overrides() {
        let mut p = Preset::pixelflow();
        p.apply_override("mem_bits=4096").unwrap();
        assert_eq!(p.mem_bits, 4096);
        assert_eq!(p.name, "pixelflow+mem_bits=4096");
        assert!(p.apply_override("mem_bits").is_err());
        assert!(p.apply_override("speed=3").is_err());
        assert!(p.apply_override("cols=0").is_err());
        assert!(p.apply_override("clock_hz=x").is_err());
        // a region that would need gigabytes is refused, and nothing changes
        let mut big = Preset::pixelflow();
        big.apply_override("cols=4096").unwrap();
        assert!(big.apply_override("rows=4096").is_err());
        assert_eq!(big.rows, 64);
        assert_eq!(p.mem_bits, 4096);
    }
}
