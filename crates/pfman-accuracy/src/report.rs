//! The sweep as a table (terminal and Markdown), CSV and JSON.

use serde_json::{Value, json};

use crate::measure::{ChannelError, ErrorFigures};
use crate::sweep::{Measured, Outcome, Sweep, VariantResult};

/// The table's columns.
pub const COLUMNS: &[&str] = &[
    "variant",
    "max err",
    "mean err",
    "PSNR dB",
    ">1 step",
    "shade cycles",
    "frame ms",
    "peak bits",
    "fits",
    "host s",
    "Pareto",
    "per channel (max/mean R, G, B)",
];

fn psnr(p: f64) -> String {
    if p.is_infinite() {
        "inf".into()
    } else {
        format!("{p:.2}")
    }
}

fn per_channel(e: &ErrorFigures) -> String {
    if !e.channels_differ() {
        return "same".into();
    }
    e.channels
        .iter()
        .map(|c: &ChannelError| format!("{}/{:.3}", c.max, c.mean))
        .collect::<Vec<_>>()
        .join(", ")
}

/// One row of cells, in [`COLUMNS`] order.
pub fn row(r: &VariantResult) -> Vec<String> {
    let name = r.variant.name.clone();
    match &r.outcome {
        Outcome::Failed(why) => {
            let first = why
                .first()
                .and_then(|w| w.lines().next())
                .unwrap_or("failed")
                .to_string();
            let mut v = vec![name];
            v.extend(std::iter::repeat_n("-".to_string(), COLUMNS.len() - 2));
            v.push(format!("not rendered: {first}"));
            v
        }
        Outcome::Measured(m) => measured_row(name, m),
    }
}

fn measured_row(name: String, m: &Measured) -> Vec<String> {
    let c = &m.cost;
    let (max, mean, p, over, ch) = match &m.error {
        Some(e) => (
            e.all.max.to_string(),
            format!("{:.3}", e.all.mean),
            psnr(e.all.psnr),
            format!("{:.2}%", 100.0 * e.share_over_one),
            per_channel(e),
        ),
        None => ("-".into(), "-".into(), "-".into(), "-".into(), "-".into()),
    };
    vec![
        name,
        max,
        mean,
        p,
        over,
        c.shade_cycles.to_string(),
        format!("{:.3}", c.frame_seconds * 1e3),
        c.peak_bits.to_string(),
        if c.fits {
            "yes".into()
        } else {
            format!("no (E0601: {} of {})", c.peak_bits, c.mem_bits)
        },
        format!("{:.2}", c.host_seconds),
        if m.pareto { "*".into() } else { String::new() },
        ch,
    ]
}

/// The table for a terminal: aligned columns, the Pareto-optimal variants
/// marked `*`.
pub fn table_text(s: &Sweep) -> String {
    let rows: Vec<Vec<String>> = s.results.iter().map(row).collect();
    let mut w: Vec<usize> = COLUMNS.iter().map(|c| c.chars().count()).collect();
    for r in &rows {
        for (i, c) in r.iter().enumerate() {
            w[i] = w[i].max(c.chars().count());
        }
    }
    let line = |cells: &[String]| {
        let mut l = String::new();
        for (i, c) in cells.iter().enumerate() {
            let pad = w[i] - c.chars().count();
            if i == 0 || i + 1 == cells.len() {
                l.push_str(c);
                l.push_str(&" ".repeat(pad));
            } else {
                l.push_str(&" ".repeat(pad));
                l.push_str(c);
            }
            l.push_str("  ");
        }
        l.trim_end().to_string() + "\n"
    };
    let mut out = line(&COLUMNS.iter().map(|c| c.to_string()).collect::<Vec<_>>());
    for r in &rows {
        out.push_str(&line(r));
    }
    out.push_str(&footer(s));
    out
}

fn footer(s: &Sweep) -> String {
    let mut f = format!(
        "{}x{} pixels on `{}` ({} MHz); errors in 1/255 steps against the f64 reference \
         (pfman-ref, {:.2} s); * = Pareto-optimal (mean error vs shading cycles)\n",
        s.width,
        s.height,
        s.preset,
        s.clock_hz / 1_000_000,
        s.reference_seconds
    );
    if let Err(e) = &s.reference {
        f.push_str(&format!(
            "the reference renderer failed, so no error figures: {e}\n"
        ));
    }
    f
}

/// The column the Markdown table leaves out: host time, the one figure that
/// is not the same from run to run (the CSV and JSON keep it).
const HOST_COLUMN: usize = 9;

/// The table in Markdown: every column but host time, so the same build gives
/// the same text (docs/accuracy.md is checked against it).
pub fn table_markdown(s: &Sweep) -> String {
    let esc = |c: &str| c.replace('|', "\\|");
    let keep = |i: &usize| *i != HOST_COLUMN;
    let head: Vec<&str> = (0..COLUMNS.len())
        .filter(keep)
        .map(|i| COLUMNS[i])
        .collect();
    let align: String = (0..COLUMNS.len())
        .filter(keep)
        .map(|i| {
            if i == 0 || i + 1 == COLUMNS.len() {
                "---|"
            } else {
                "---:|"
            }
        })
        .collect();
    let mut out = format!("| {} |\n|{align}\n", head.join(" | "));
    for r in &s.results {
        let cells: Vec<String> = row(r)
            .iter()
            .enumerate()
            .filter(|(i, _)| keep(i))
            .map(|(_, c)| esc(c))
            .collect();
        out.push_str(&format!("| {} |\n", cells.join(" | ")));
    }
    out.push('\n');
    out.push_str(&format!(
        "{}x{} pixels on `{}` ({} MHz); errors in 1/255 steps against the f64 reference \
         (pfman-ref); * = Pareto-optimal (mean error vs shading cycles).\n",
        s.width,
        s.height,
        s.preset,
        s.clock_hz / 1_000_000
    ));
    if let Err(e) = &s.reference {
        out.push_str(&format!(
            "The reference renderer failed, so no error figures: {e}\n"
        ));
    }
    out
}

/// The table as CSV (one header line; numbers unformatted).
pub fn table_csv(s: &Sweep) -> String {
    let mut out = String::from(
        "variant,float_format,fixed_shift,rendered,max_err,mean_err,psnr_db,share_over_one_step,\
         max_r,mean_r,max_g,mean_g,max_b,mean_b,shade_cycles,light_cycles,raster_cycles,\
         select_cycles,imager_cycles,frame_seconds,peak_bits,mem_bits,fits,host_seconds,pareto\n",
    );
    for r in &s.results {
        let f = r.variant.float_fmt();
        let fmt = crate::variant::float_name(f);
        match r.measured() {
            None => out.push_str(&format!(
                "{},{fmt},{},false{}\n",
                r.variant.name,
                r.variant.fixed_shift,
                ",".repeat(21)
            )),
            Some(m) => {
                let e = m.error.clone().unwrap_or_default();
                let c = &m.cost;
                let ch: Vec<String> = e
                    .channels
                    .iter()
                    .flat_map(|c| [c.max.to_string(), c.mean.to_string()])
                    .collect();
                out.push_str(&format!(
                    "{},{fmt},{},true,{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                    r.variant.name,
                    r.variant.fixed_shift,
                    e.all.max,
                    e.all.mean,
                    e.all.psnr,
                    e.share_over_one,
                    ch.join(","),
                    c.shade_cycles,
                    c.light_cycles,
                    c.raster_cycles,
                    c.select_cycles,
                    c.imager_cycles,
                    c.frame_seconds,
                    c.peak_bits,
                    c.mem_bits,
                    c.fits,
                    c.host_seconds,
                    m.pareto
                ));
            }
        }
    }
    out
}

fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

fn channel_json(c: &ChannelError) -> Value {
    json!({ "max": c.max, "mean": num(c.mean), "psnr_db": num(c.psnr) })
}

/// One variant as JSON (what `--stats-format json` adds too).
pub fn variant_json(r: &VariantResult) -> Value {
    let f = r.variant.float_fmt();
    let mut v = json!({
        "variant": r.variant.name,
        "float_format": crate::variant::float_name(f),
        "fixed_shift": r.variant.fixed_shift,
    });
    match &r.outcome {
        Outcome::Failed(why) => {
            v["rendered"] = json!(false);
            v["diagnostics"] = json!(why);
        }
        Outcome::Measured(m) => {
            v["rendered"] = json!(true);
            v["error"] = m.error.as_ref().map_or(Value::Null, error_json);
            let c = &m.cost;
            v["cost"] = json!({
                "cycles": {
                    "shade": c.shade_cycles, "light": c.light_cycles, "raster": c.raster_cycles,
                    "select": c.select_cycles, "imager": c.imager_cycles,
                },
                "frame_seconds": num(c.frame_seconds),
                "peak_bits": c.peak_bits,
                "mem_bits": c.mem_bits,
                "fits": c.fits,
                "memory_error": c.memory_error,
                "host_seconds": num(c.host_seconds),
            });
            v["pareto"] = json!(m.pareto);
        }
    }
    v
}

/// Error figures as JSON (PSNR `null` when the images are equal).
pub fn error_json(e: &ErrorFigures) -> Value {
    json!({
        "max_steps": e.all.max,
        "mean_steps": num(e.all.mean),
        "psnr_db": num(e.all.psnr),
        "share_over_one_step": num(e.share_over_one),
        "pixels": e.pixels,
        "channels": { "r": channel_json(&e.channels[0]), "g": channel_json(&e.channels[1]), "b": channel_json(&e.channels[2]) },
    })
}

/// The whole sweep as JSON.
pub fn sweep_json(s: &Sweep) -> Value {
    json!({
        "width": s.width,
        "height": s.height,
        "preset": s.preset,
        "clock_hz": s.clock_hz,
        "reference": match &s.reference {
            Ok(_) => json!({ "renderer": "pfman-ref (f64)", "host_seconds": num(s.reference_seconds) }),
            Err(e) => json!({ "renderer": "pfman-ref (f64)", "failed": e }),
        },
        "host_seconds": num(s.host_seconds),
        "variants": s.results.iter().map(variant_json).collect::<Vec<_>>(),
    })
}
