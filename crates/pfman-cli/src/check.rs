//! `pfman check PATH…`: reads shaders (`.pf` files, or folders searched recursively)
//! and reports their diagnostics.
//!
//! Files are read in sorted path order and diagnostics are printed sorted by file
//! and position (problems with the paths themselves first), then a summary line
//! (human output only). Exit status: 0 when no errors were found (warnings allowed),
//! 1 when the shaders have errors, 2 when the command could not do its job (bad
//! usage, a missing, unreadable or non-UTF-8 file, a folder with no `.pf` files).
//!
//! The diagnostics come from `pfman_ide::diagnostics`, the entry point the
//! language server calls too, so both report the same: for each shader, the
//! parser's (E00xx) and the semantic model's (E01xx–E04xx and their warnings),
//! the shaders checked together as one program, then whether its shading
//! functions fit the preset's pixel memory (E0601); for a path ending in `.rib`,
//! the scene's (E07xx, E0700 when it cannot be read) and its binding to the
//! shaders it names. A shader's problem that a scene binding it reports too (the
//! scene compiles the shaders it names) is printed once.

use std::collections::{HashMap, HashSet};
use std::ops::Range;
use std::path::PathBuf;
use std::process::ExitCode;

use pfman_cli::files::{self, SHADERS};
use pfman_cli::report::{ColorChoice, MaxDiagnostics, MessageFormat, Reporter};
use pfman_diag::{Diagnostic, FileId, Files};

#[derive(clap::Args)]
pub struct CheckArgs {
    /// `.pf` shaders and `.rib` scenes, or folders of them (searched recursively;
    /// a folder's shaders are checked together, each scene with the shaders it
    /// can name).
    #[arg(required = true, value_name = "PATH")]
    pub paths: Vec<PathBuf>,
    /// How to print diagnostics: `human` (on stderr) or `json` (one object per line
    /// on stdout).
    #[arg(long, value_enum, default_value_t, value_name = "FORMAT")]
    pub message_format: MessageFormat,
    /// When to color human output.
    #[arg(long, value_enum, default_value_t, value_name = "WHEN")]
    pub color: ColorChoice,
    /// The machine whose pixel memory the shading functions must fit
    /// (pixelflow or pxpl5).
    #[arg(long, default_value = "pixelflow", value_name = "NAME")]
    pub preset: String,
    /// Override a preset figure, e.g. `--set mem_bits=4096` (repeatable; keys:
    /// cols, rows, mem_bits, backing_bits, alu_width, clock_hz).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    #[command(flatten)]
    pub limit: MaxDiagnostics,
}

pub fn main(args: CheckArgs) -> ExitCode {
    let mut reporter =
        Reporter::new(args.message_format, args.color).with_max(args.limit.max_diagnostics);
    // a machine that does not exist is a usage error, before anything is read
    if let Err(d) = pfman_cli::machine(&args.preset, &args.overrides) {
        reporter.emit(&Files::new(), &d);
        return ExitCode::from(2);
    }
    let config = pfman_ide::Config {
        preset: args.preset,
        overrides: args.overrides,
    };
    let db = pfman_ide::Database::new();
    let outcome = check_paths_in(&db, &args.paths, &config);
    for d in &outcome.diagnostics {
        reporter.emit(&outcome.files, d);
    }
    reporter.print_summary(outcome.checked);
    let status = ExitCode::from(reporter.exit_status());
    // The process ends here, and the operating system takes its memory back at
    // once: freeing the database's memos one by one would cost about a quarter
    // of the check's time on a large program (docs/performance.md).
    std::mem::forget(outcome);
    std::mem::forget(db);
    status
}

/// What checking a set of paths found.
pub struct Outcome {
    /// The texts the diagnostics point into.
    pub files: Files,
    /// Every diagnostic, sorted: those about no place first, then by file (in path
    /// order) and position.
    pub diagnostics: Vec<Diagnostic>,
    /// How many files were read and checked.
    pub checked: usize,
}

/// Collects the `.pf` files under `paths`, reads and checks them together; reads
/// and checks each `.rib` scene named in `paths` or found in its folders.
#[cfg(test)]
pub fn check_paths(paths: &[PathBuf], config: &pfman_ide::Config) -> Outcome {
    check_paths_in(&pfman_ide::Database::new(), paths, config)
}

/// [`check_paths`] in a database the caller owns (a fresh one: the files are
/// added to it).
pub fn check_paths_in(
    db: &pfman_ide::Database,
    paths: &[PathBuf],
    config: &pfman_ide::Config,
) -> Outcome {
    let (mut scenes, named): (Vec<PathBuf>, Vec<PathBuf>) = paths
        .iter()
        .cloned()
        .partition(|p| p.extension().is_some_and(|e| e == "rib"));
    // a folder's scenes are checked too; a folder of scenes alone holds no
    // shaders to complain about
    let mut shaders = Vec::new();
    for p in named {
        if p.is_dir() {
            let found = files::find(&p, files::SCENES);
            if found.is_empty() || !files::find(&p, SHADERS).is_empty() {
                shaders.push(p);
            }
            scenes.extend(found);
        } else {
            shaders.push(p);
        }
    }
    scenes.sort();
    scenes.dedup();
    let collected = if shaders.is_empty() {
        files::Collected::default()
    } else {
        files::collect(&shaders, SHADERS)
    };
    let mut registry = pfman_ide::FileRegistry::new();
    let mut diagnostics = collected.diagnostics;
    let paths_reported = diagnostics.len();
    // the scenes first (their files take the first ids), each on its own; what
    // they report is kept apart until the shaders' own diagnostics are known
    let mut from_scenes = Vec::new();
    let no_shaders = pfman_ide::Program::new(db, Vec::new());
    let mut scenes_read = 0;
    for path in &scenes {
        match pfman_scene::read_scene_file(path, registry.files_mut()) {
            Ok(id) => {
                let file = source_file(db, &mut registry, id);
                scenes_read += 1;
                from_scenes.extend(pfman_ide::diagnostics(
                    db,
                    no_shaders,
                    file,
                    config,
                    &mut registry,
                ));
            }
            Err(d) => from_scenes.push(*d),
        }
    }
    // then the shaders, checked together as one program
    let mut read = Vec::new();
    for path in &collected.files {
        match files::read_source(registry.files_mut(), path) {
            Ok(id) => read.push(source_file(db, &mut registry, id)),
            Err(d) => diagnostics.push(*d),
        }
    }
    let program = pfman_ide::Program::new(db, read.clone());
    for &file in &read {
        diagnostics.extend(pfman_ide::diagnostics(
            db,
            program,
            file,
            config,
            &mut registry,
        ));
    }
    let store = registry.into_files();
    // A scene binds and compiles the shaders it names, so it reports their errors
    // too: a shader checked here (or named by an earlier scene) would show each
    // error twice. A scene's diagnostic that the shaders (or an earlier scene)
    // reported already is dropped.
    let mut canonical = HashMap::new();
    let mut seen: HashSet<PlaceKey> = diagnostics[paths_reported..]
        .iter()
        .map(|d| same_place_key(d, &store, &mut canonical))
        .collect();
    from_scenes.retain(|d| seen.insert(same_place_key(d, &store, &mut canonical)));
    diagnostics.splice(paths_reported..paths_reported, from_scenes);
    // File ids follow the sorted path order, so this sorts by file, then position;
    // the sort is stable, so diagnostics at one place keep the order they were
    // found in (a lexer error before the parser error it causes).
    diagnostics.sort_by_key(|d| d.primary.as_ref().map(|s| (s.file, s.range.start)));
    Outcome {
        files: store,
        diagnostics,
        checked: read.len() + scenes_read,
    }
}

/// A diagnostic with each file it points into named by its canonical path, so
/// that one file read twice under two spellings (`mine.pf` from the folder,
/// `./mine.pf` from a scene's shader path) gives one key for one problem.
type PlaceKey = (
    String,
    pfman_diag::Severity,
    String,
    Option<(String, Range<usize>)>,
    String,
    Vec<(String, Range<usize>, String)>,
    Vec<String>,
    Option<String>,
);

fn same_place_key(
    d: &Diagnostic,
    files: &Files,
    canonical: &mut HashMap<FileId, String>,
) -> PlaceKey {
    let mut path = |id: FileId| {
        canonical
            .entry(id)
            .or_insert_with(|| {
                let name = files.name(id).unwrap_or_default();
                std::fs::canonicalize(name)
                    .map_or_else(|_| name.to_string(), |p| p.display().to_string())
            })
            .clone()
    };
    (
        d.code.clone(),
        d.severity,
        d.message.clone(),
        d.primary.as_ref().map(|s| (path(s.file), s.range.clone())),
        d.primary_label.clone(),
        d.labels
            .iter()
            .map(|l| (path(l.span.file), l.span.range.clone(), l.message.clone()))
            .collect(),
        d.notes.clone(),
        d.help.clone(),
    )
}

/// The database file for the text `id` of the registry's store.
fn source_file(
    db: &pfman_ide::Database,
    registry: &mut pfman_ide::FileRegistry,
    id: FileId,
) -> pfman_ide::SourceFile {
    let name = registry.files().name(id).unwrap_or_default().to_string();
    let text = registry.files().text(id).unwrap_or_default().to_string();
    let file = pfman_ide::SourceFile::new(db, name, text);
    registry.bind(file, id);
    file
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;
    use std::sync::atomic::{AtomicUsize, Ordering};

    fn scratch() -> PathBuf {
        static N: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "pfman-check-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn shaders() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/shaders")
    }

    #[test]
    fn the_standard_shaders_check_clean() {
        let out = check_paths(&[shaders()], &pfman_ide::Config::default());
        assert_eq!(out.checked, 8);
        assert!(out.diagnostics.is_empty(), "{:#?}", out.diagnostics);
    }

    #[test]
    fn diagnostics_are_sorted_by_file_then_position() {
        let dir = scratch();
        fs::write(
            dir.join("b.pf"),
            "float f() { x = 1 }\nfloat g() { y = 2 }\n",
        )
        .unwrap();
        fs::write(dir.join("a.pf"), "float f() { z = 3 }\n").unwrap();
        let out = check_paths(
            &[dir.join("b.pf"), dir.clone(), dir.join("missing.pf")],
            &pfman_ide::Config::default(),
        );
        assert_eq!(out.checked, 2);
        let places: Vec<(Option<String>, usize)> = out
            .diagnostics
            .iter()
            .map(|d| match &d.primary {
                Some(s) => (out.files.name(s.file).map(str::to_owned), s.range.start),
                None => (None, 0),
            })
            .collect();
        assert_eq!(out.diagnostics[0].code, "E0902");
        let mut sorted = places.clone();
        sorted.sort();
        assert_eq!(places, sorted);
        let in_a = places
            .iter()
            .filter(|p| p.0.as_deref().is_some_and(|n| n.ends_with("a.pf")));
        let in_b = places
            .iter()
            .filter(|p| p.0.as_deref().is_some_and(|n| n.ends_with("b.pf")));
        assert!(in_a.count() >= 1);
        assert!(
            in_b.count() >= 2,
            "one error per broken function in b.pf: {places:?}"
        );
        // Everything after the missing file points into a file; the syntax errors
        // are among them (semantic ones may join them).
        assert!(out.diagnostics.iter().skip(1).all(|d| d.primary.is_some()));
        let syntax = out.diagnostics.iter().filter(|d| d.code == "E0001").count();
        assert!(syntax >= 3, "{:#?}", out.diagnostics);
    }

    /// A shader with two errors and scenes that bind it.
    fn broken_shader_and_scenes(dir: &std::path::Path, scenes: &[&str]) {
        fs::write(
            dir.join("mine.pf"),
            "surface mine(float Kd = 1) {\n    px_rc_ci = Kd * nothere;\n}\n",
        )
        .unwrap();
        for name in scenes {
            fs::write(
                dir.join(name),
                "Format 8 8 1\nWorldBegin\n  Surface \"mine\" \"Kd\" [0.5]\n  Sphere 1 -1 1 360\nWorldEnd\n",
            )
            .unwrap();
        }
    }

    /// The (file name, start, message) of each diagnostic.
    fn listed(out: &Outcome) -> Vec<(String, usize, String)> {
        out.diagnostics
            .iter()
            .map(|d| {
                let s = d
                    .primary
                    .as_ref()
                    .expect("every diagnostic here has a place");
                let name = out.files.name(s.file).unwrap_or_default();
                let file = std::path::Path::new(name).file_name().unwrap();
                (
                    file.to_string_lossy().into_owned(),
                    s.range.start,
                    d.message.clone(),
                )
            })
            .collect()
    }

    #[test]
    fn a_folder_s_shader_error_is_reported_once_though_its_scene_binds_the_shader() {
        let dir = scratch();
        broken_shader_and_scenes(&dir, &["s.rib"]);
        let alone = scratch();
        broken_shader_and_scenes(&alone, &[]);
        let config = pfman_ide::Config::default();
        // the shader on its own: its two errors
        let want = listed(&check_paths(std::slice::from_ref(&alone), &config));
        assert_eq!(want.len(), 2, "{want:?}");
        assert!(
            want.iter()
                .all(|(f, _, m)| f == "mine.pf" && m.contains("cannot find"))
        );
        // the folder with a scene binding it: the same two, once each
        let out = check_paths(std::slice::from_ref(&dir), &config);
        assert_eq!(out.checked, 2);
        assert_eq!(listed(&out), want);
        // the scene and the shader named apart, the shader by another spelling of
        // its path than the scene's shader path gives
        let other = dir.join(".").join("mine.pf");
        let out = check_paths(&[dir.join("s.rib"), other], &config);
        assert_eq!(listed(&out), want);
        // the scene alone still reports the errors of the shader it binds
        let out = check_paths(&[dir.join("s.rib")], &config);
        assert_eq!(out.checked, 1);
        assert_eq!(listed(&out), want);
    }

    #[test]
    fn two_scenes_binding_one_broken_shader_report_its_errors_once() {
        let dir = scratch();
        broken_shader_and_scenes(&dir, &["a.rib", "b.rib"]);
        let config = pfman_ide::Config::default();
        let out = check_paths(&[dir.join("a.rib"), dir.join("b.rib")], &config);
        assert_eq!(out.checked, 2);
        let got = listed(&out);
        assert_eq!(got.len(), 2, "{got:?}");
        let mut unique = got.clone();
        unique.dedup();
        assert_eq!(unique, got);
        // a scene's own problem at the same place in each scene is kept for each
        fs::write(
            dir.join("a.rib"),
            "Format 8 8 1\nWorldBegin\nBogus 1\nWorldEnd\n",
        )
        .unwrap();
        fs::write(
            dir.join("b.rib"),
            "Format 8 8 1\nWorldBegin\nBogus 1\nWorldEnd\n",
        )
        .unwrap();
        let out = check_paths(&[dir.join("a.rib"), dir.join("b.rib")], &config);
        let got = listed(&out);
        assert!(got.iter().any(|(f, _, _)| f == "a.rib"), "{got:?}");
        assert!(got.iter().any(|(f, _, _)| f == "b.rib"), "{got:?}");
    }
}
