//! `pfman-cli` (library part): what the `pfman` subcommands share.
//!
//! The binary `pfman` (`src/main.rs`) parses the command line and dispatches to one
//! module per subcommand (`check`, `run`, …). This library holds what more than one
//! subcommand, and the tests, need:
//!
//! - [`codes`]: the command line's own diagnostic codes (E09xx: usage, files, folders;
//!   E0820–E0823: presets, option values, output files)
//!   and [`DIAGNOSTIC_CODES`], every code this crate can emit;
//!   [`all_diagnostic_codes`]: every code `pfman` can print, from every crate it runs
//!   (the diagnostics index test checks `docs/diagnostics.md` against it).
//! - [`files`]: turning the paths a user typed into source files
//!   ([`files::collect`]) and reading them ([`files::read_source`]), with a coded
//!   diagnostic for every way that can fail.
//! - [`report`]: printing diagnostics as a user asked (`--message-format`,
//!   `--color`), counting them, the summary line and the exit status (one rule
//!   for every subcommand: [`report::exit_status_of`], [`report::fail`]), and
//!   writing to stdout/stderr without panicking on a closed pipe.
//! - [`preset_named`]: the machine preset a `--preset NAME` asks for;
//!   [`machine`]: with its `--set KEY=VALUE` overrides; [`nearest`] and
//!   [`did_you_mean`]: the suggestion for a mistyped name.
//!
//! Invariants: nothing here panics on user input (paths, file contents, arguments);
//! every failure is a [`pfman_diag::Diagnostic`] with a code from [`codes`];
//! output is deterministic (paths are sorted).

pub mod codes;
pub mod files;
pub mod report;

pub use codes::DIAGNOSTIC_CODES;

/// Every diagnostic code `pfman` can print: the syntax codes, the command line's
/// own codes, and those of every other crate the subcommands run.
///
/// When a subcommand starts running a new crate that owns codes, add its
/// `DIAGNOSTIC_CODES` here: `docs/diagnostics.md` is checked against this list.
pub fn all_diagnostic_codes() -> Vec<&'static str> {
    let mut all: Vec<&'static str> = Vec::new();
    all.extend_from_slice(pfman_syntax::DIAGNOSTIC_CODES);
    all.extend_from_slice(pfman_scene::DIAGNOSTIC_CODES);
    all.extend_from_slice(pfman_sim::DIAGNOSTIC_CODES);
    all.extend_from_slice(pfman_codegen::DIAGNOSTIC_CODES);
    all.extend_from_slice(pfman_hir::DIAGNOSTIC_CODES);
    all.extend_from_slice(pfman_render::DIAGNOSTIC_CODES);
    all.extend_from_slice(DIAGNOSTIC_CODES);
    all.sort_unstable();
    all.dedup();
    all
}

/// The nearest of `candidates` to `name`, when it is close enough to be a typo
/// ([`pfman_diag::suggest`]'s rule).
pub fn nearest<'a>(name: &str, candidates: &[&'a str]) -> Option<&'a str> {
    pfman_diag::suggest::nearest(name, candidates.iter().copied())
}

/// A help line: "did you mean `x`? " when one of `candidates` is near `name`,
/// then "`what` are: a, b, c".
pub fn did_you_mean(name: &str, candidates: &[&str], what: &str) -> String {
    let list = candidates.join(", ");
    match nearest(name, candidates) {
        Some(n) => format!("did you mean `{n}`? {what} are: {list}"),
        None => format!("{what} are: {list}"),
    }
}

/// The machine preset `--preset NAME` names, or an E0821 diagnostic listing the
/// known ones (and the nearest, for a typo).
pub fn preset_named(name: &str) -> Result<pfman_sim::Preset, Box<pfman_diag::Diagnostic>> {
    pfman_sim::Preset::by_name(name).ok_or_else(|| {
        Box::new(
            pfman_diag::Diagnostic::error(codes::PRESET, format!("unknown preset `{name}`"))
                .with_help(did_you_mean(name, pfman_sim::Preset::NAMES, "the presets")),
        )
    })
}

/// The machine `--preset NAME` and its `--set KEY=VALUE` overrides describe; an
/// unknown key or a bad value is E0821 (with the nearest key, for a typo).
pub fn machine(
    name: &str,
    overrides: &[String],
) -> Result<pfman_sim::Preset, Box<pfman_diag::Diagnostic>> {
    use pfman_diag::Diagnostic;
    let keys: Vec<&str> = pfman_sim::preset::OVERRIDE_KEYS
        .iter()
        .map(|(k, _)| *k)
        .collect();
    let mut preset = preset_named(name)?;
    for o in overrides {
        if let Some((key, _)) = o.split_once('=')
            && !keys.contains(&key.trim())
        {
            return Err(Box::new(
                Diagnostic::error(
                    codes::PRESET,
                    format!("unknown preset figure `{}` in --set {o}", key.trim()),
                )
                .with_help(did_you_mean(key.trim(), &keys, "the keys")),
            ));
        }
        preset.apply_override(o).map_err(|m| {
            Box::new(Diagnostic::error(codes::PRESET, m).with_help(format!(
                "write --set KEY=VALUE with a whole number; the keys are: {}",
                keys.join(", ")
            )))
        })?;
    }
    Ok(preset)
}

/// Parses a command-line coordinate pair `X,Y` (whole numbers within ±2²⁰) for
/// the option `what` (`--debug-pixel`, `--region`).
pub fn xy_pair(s: &str, what: &str) -> Result<(i64, i64), Box<pfman_diag::Diagnostic>> {
    use codes::ARG as E_ARG;
    use pfman_diag::Diagnostic;
    let bad = || {
        Box::new(
            Diagnostic::error(E_ARG, format!("{what} `{s}` is not two whole numbers X,Y"))
                .with_help(format!("write {what} as X,Y, e.g. 0,0")),
        )
    };
    let (x, y) = s.split_once(',').ok_or_else(bad)?;
    let x: i64 = x.trim().parse().map_err(|_| bad())?;
    let y: i64 = y.trim().parse().map_err(|_| bad())?;
    if x.abs() > 1 << 20 || y.abs() > 1 << 20 {
        return Err(Box::new(
            Diagnostic::error(E_ARG, format!("{what} `{s}` is too far from the origin"))
                .with_help("coordinates are limited to ±1048576"),
        ));
    }
    Ok((x, y))
}

/// The float format `--float-format eEmM` names: `E` exponent and `M` fraction
/// bits, as the machine has them (E 2–8, M 1–23; `e8m23` is IEEE single), or
/// E0822 saying what is wrong.
pub fn float_format(s: &str) -> Result<pfman_sim::FloatFmt, Box<pfman_diag::Diagnostic>> {
    use codes::ARG as E_ARG;
    use pfman_diag::Diagnostic;
    let bad = |why: &str| {
        Box::new(
            Diagnostic::error(E_ARG, format!("--float-format `{s}` {why}")).with_help(
                "write eEmM with E exponent bits (2-8) and M fraction bits (1-23): \
                 e8m23 (IEEE single, the default), e8m16, e8m10, e5m10, …",
            ),
        )
    };
    let t = s.trim().to_ascii_lowercase();
    let Some((e, m)) = t.strip_prefix('e').and_then(|r| r.split_once('m')) else {
        return Err(bad("is not of the form eEmM"));
    };
    let (Ok(e), Ok(m)) = (e.parse::<u32>(), m.parse::<u32>()) else {
        return Err(bad("is not of the form eEmM"));
    };
    let f = pfman_sim::FloatFmt::new(e, m);
    if !f.is_valid() {
        return Err(bad("is not a float format the machine has"));
    }
    Ok(f)
}

/// `--max-error E`: the bound automatic `fixed` formats must meet at a surface's
/// outputs (absolute, in the outputs' units): a positive finite number, else
/// E0822.
pub fn max_error(s: Option<&str>) -> Result<Option<f64>, Box<pfman_diag::Diagnostic>> {
    let Some(s) = s else { return Ok(None) };
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(Some(v)),
        _ => Err(Box::new(
            pfman_diag::Diagnostic::error(
                codes::ARG,
                format!("--max-error `{s}` is not a positive number"),
            )
            .with_help("give the largest error allowed at px_rc_ci and px_rc_oi, e.g. --max-error 0.002 (half a step of an 8-bit image is 0.00196)"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float_formats_parse_and_bad_ones_are_e0822() {
        assert_eq!(
            float_format("e8m16").ok(),
            Some(pfman_sim::FloatFmt::new(8, 16))
        );
        assert_eq!(
            float_format("E5M10").ok(),
            Some(pfman_sim::FloatFmt::new(5, 10))
        );
        for bad in ["e9m10", "e8m24", "e8m0", "float", "e8", "em"] {
            let d = float_format(bad).err().map(|d| d.code.clone());
            assert_eq!(d.as_deref(), Some(codes::ARG), "{bad}");
        }
    }

    #[test]
    fn max_error_takes_positive_numbers_only() {
        assert_eq!(max_error(None).ok(), Some(None));
        assert_eq!(max_error(Some("0.002")).ok(), Some(Some(0.002)));
        for bad in ["0", "-1", "nan", "inf", "x"] {
            let d = max_error(Some(bad)).expect_err(bad);
            assert_eq!(d.code, codes::ARG, "{bad}");
        }
    }

    #[test]
    fn typos_of_presets_and_keys_get_a_suggestion() {
        let d = preset_named("pixelflw").unwrap_err();
        assert_eq!(d.code, "E0821");
        let help = d.help.unwrap_or_default();
        assert!(help.starts_with("did you mean `pixelflow`?"), "{help}");
        assert!(help.contains("pxpl5"), "{help}");
        // nothing near: the list alone
        let help = preset_named("cray").unwrap_err().help.unwrap_or_default();
        assert!(!help.contains("did you mean"), "{help}");
        assert!(help.contains("pixelflow, pxpl5"), "{help}");
        let d = machine("pixelflow", &["mem_bit=4096".into()]).unwrap_err();
        assert!(d.message.contains("`mem_bit`"), "{d:?}");
        let help = d.help.unwrap_or_default();
        assert!(help.starts_with("did you mean `mem_bits`?"), "{help}");
        assert!(help.contains("clock_hz"), "{help}");
        // a known key with a bad value keeps the value's message
        let d = machine("pixelflow", &["mem_bits=abc".into()]).unwrap_err();
        assert!(d.message.contains("not a whole number"), "{d:?}");
        assert!(machine("pixelflow", &["mem_bits=4096".into()]).is_ok());
    }

    #[test]
    fn nearest_ignores_case_and_far_names() {
        assert_eq!(nearest("MATE", &["matte", "plastic"]), Some("matte"));
        assert_eq!(nearest("zzzzzz", &["matte", "plastic"]), None);
        assert_eq!(nearest("a", &[]), None);
    }

    #[test]
    fn all_codes_include_every_crates_list_once() {
        let all = all_diagnostic_codes();
        for code in pfman_syntax::DIAGNOSTIC_CODES
            .iter()
            .chain(DIAGNOSTIC_CODES)
        {
            assert!(all.contains(code), "{code}");
        }
        let mut sorted = all.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(all, sorted);
    }
}
