//! The one diagnostics entry point, [`diagnostics`]: what is wrong with a file,
//! for `pfman check` and the language server alike.
//!
//! - A shader (any file of the program): the parser's and the semantic model's
//!   diagnostics (pfman-hir, checked with the rest of the program, so prototypes
//!   and definitions in other files count), then, once the file has no errors,
//!   whether each of its shading functions fits the machine's pixel memory
//!   (pfman-codegen, E0601).
//! - A scene (a file whose path ends in `.rib`, kept out of the program): its
//!   syntax (pfman-scene, E07xx), then its binding to the shaders it names, each
//!   compiled and emitted for the machine (`pfman_render::check_scene`; the
//!   shaders come from the scene's shader folders on disk and the standard ones).
//!
//! Everything comes back as [`pfman_diag::Diagnostic`], with spans in a
//! [`FileRegistry`] that gives every file of the database an id the first time a
//! diagnostic points into it (the prelude gets none: labels there become notes).
//! hir's compact [`FileDiagnostic`] stays the form its salsa queries return.

use std::collections::HashMap;
use std::path::Path;

use pfman_diag::{Diagnostic, FileId, Files};
use pfman_hir::FileDiagnostic;
use pfman_sim::Preset;

use crate::{Db, Program, SourceFile};

/// How to check: the machine the shaders must fit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Config {
    /// The machine preset's name (`pixelflow`, `pxpl5`: [`Preset::NAMES`]).
    pub preset: String,
    /// Overrides of the preset's figures, `KEY=VALUE` as `--set` takes them,
    /// applied in order.
    pub overrides: Vec<String>,
}

impl Default for Config {
    fn default() -> Config {
        Config {
            preset: "pixelflow".into(),
            overrides: Vec::new(),
        }
    }
}

impl Config {
    /// The machine this configuration describes, and a message for each part of
    /// it that could not be applied: an unknown preset falls back to
    /// `pixelflow`, an override that does not apply is skipped. (The command
    /// line refuses such a configuration before it checks anything; the
    /// language server warns and goes on.)
    pub fn machine(&self) -> (Preset, Vec<String>) {
        let mut problems = Vec::new();
        let mut preset = Preset::by_name(&self.preset).unwrap_or_else(|| {
            problems.push(format!(
                "no machine preset named `{}` (known: {}); checking pixel memory for pixelflow",
                self.preset,
                Preset::NAMES.join(", ")
            ));
            Preset::pixelflow()
        });
        for o in &self.overrides {
            if let Err(m) = preset.apply_override(o) {
                problems.push(format!("`{o}`: {m}"));
            }
        }
        (preset, problems)
    }
}

/// The texts diagnostics point into (a [`pfman_diag::Files`] store), and the id
/// each [`SourceFile`] has there.
#[derive(Default)]
pub struct FileRegistry {
    files: Files,
    ids: HashMap<SourceFile, FileId>,
}

impl FileRegistry {
    pub fn new() -> FileRegistry {
        FileRegistry::default()
    }

    /// A registry over a store that already holds some texts (the command line
    /// reads files into it); [`FileRegistry::bind`] says which file is which.
    pub fn with_files(files: Files) -> FileRegistry {
        FileRegistry {
            files,
            ids: HashMap::new(),
        }
    }

    /// Records that `file` is `id` of the store (its text is already there).
    pub fn bind(&mut self, file: SourceFile, id: FileId) {
        self.ids.insert(file, id);
    }

    /// The id of `file`, adding it (under its path, with its text) the first
    /// time; `None` for the prelude, which diagnostics mention in notes.
    pub fn register(&mut self, db: &dyn Db, file: SourceFile) -> Option<FileId> {
        if db.prelude() == Some(file) {
            return None;
        }
        if let Some(id) = self.ids.get(&file) {
            return Some(*id);
        }
        let id = self.files.add(file.path(db).clone(), file.text(db).clone());
        self.ids.insert(file, id);
        Some(id)
    }

    /// The id of `file`, if it has one.
    pub fn id(&self, file: SourceFile) -> Option<FileId> {
        self.ids.get(&file).copied()
    }

    /// The database file that `id` is, if it is one (a scene's shaders are read
    /// from disk into the store and are none).
    pub fn source(&self, id: FileId) -> Option<SourceFile> {
        self.ids.iter().find(|(_, i)| **i == id).map(|(f, _)| *f)
    }

    pub fn files(&self) -> &Files {
        &self.files
    }

    pub fn files_mut(&mut self) -> &mut Files {
        &mut self.files
    }

    pub fn into_files(self) -> Files {
        self.files
    }

    /// `d` as a [`pfman_diag::Diagnostic`], registering the files it points into.
    pub fn convert(&mut self, db: &dyn Db, d: &FileDiagnostic) -> Diagnostic {
        self.register(db, d.file);
        for (f, _, _) in &d.labels {
            self.register(db, *f);
        }
        d.to_diagnostic(db, &|f| self.id(f))
    }
}

/// Whether `file` is a scene (its path ends in `.rib`, in any case).
pub fn is_scene(db: &dyn Db, file: SourceFile) -> bool {
    Path::new(file.path(db))
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("rib"))
}

/// The diagnostics of `file`: a shader checked as part of `program`, or a
/// scene (see the module's documentation), sorted by position (diagnostics at
/// one place in the order they were found). Spans are in `files`.
pub fn diagnostics(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    config: &Config,
    files: &mut FileRegistry,
) -> Vec<Diagnostic> {
    let (machine, _) = config.machine();
    let mut out = if is_scene(db, file) {
        scene_diagnostics(db, file, &machine, files)
    } else {
        shader_diagnostics(db, program, file, &machine, files)
    };
    let id = files.id(file);
    out.sort_by_key(|d| {
        d.primary
            .as_ref()
            .map(|s| (Some(s.file) != id, s.file, s.range.start))
    });
    out
}

fn shader_diagnostics(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    machine: &Preset,
    files: &mut FileRegistry,
) -> Vec<Diagnostic> {
    // this file's part of the program's check, memoized per file: an edit
    // elsewhere costs this file a memo verification, not a check
    let mut found: Vec<FileDiagnostic> = pfman_hir::check_file(db, program, file).clone();
    // whether the file's shaders fit the machine's pixel memory, once the file
    // checks (while it has errors, those are what matter)
    if !found
        .iter()
        .any(|d| d.severity == pfman_diag::Severity::Error)
    {
        found.extend(pfman_codegen::memory_diagnostics(
            db, program, file, machine,
        ));
    }
    found.iter().map(|d| files.convert(db, d)).collect()
}

fn scene_diagnostics(
    db: &dyn Db,
    file: SourceFile,
    machine: &Preset,
    files: &mut FileRegistry,
) -> Vec<Diagnostic> {
    let Some(id) = files.register(db, file) else {
        return Vec::new();
    };
    let text = files.files().text(id).unwrap_or_default().to_string();
    match pfman_scene::parse_scene(id, &text) {
        Ok(mut scene) => {
            let path = Path::new(file.path(db));
            let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
            scene.base_dir = Some(dir.unwrap_or(Path::new(".")).to_path_buf());
            let shaders = pfman_hir::sources::ShaderSources::for_dirs(&scene.shader_dirs());
            pfman_render::check_scene(&scene, &shaders, machine, files.files_mut())
        }
        Err(ds) => ds,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Database;

    const MATTE: &str = include_str!("../../../fixtures/shaders/matte.pf");

    fn one(db: &Database, path: &str, text: &str) -> (Program, SourceFile) {
        let f = SourceFile::new(db, path.into(), text.into());
        (Program::new(db, vec![f]), f)
    }

    #[test]
    fn the_config_names_the_machine() {
        let (m, problems) = Config::default().machine();
        assert_eq!((m.name.as_str(), problems.len()), ("pixelflow", 0));
        let c = Config {
            preset: "pxpl5".into(),
            overrides: vec!["mem_bits=4096".into(), "bogus=1".into()],
        };
        let (m, problems) = c.machine();
        assert_eq!((m.name.as_str(), m.mem_bits), ("pxpl5+mem_bits=4096", 4096));
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert!(problems[0].contains("bogus"), "{problems:?}");
        let (m, problems) = Config {
            preset: "cray".into(),
            overrides: Vec::new(),
        }
        .machine();
        assert_eq!(m.name, "pixelflow");
        assert!(problems[0].contains("cray") && problems[0].contains("pxpl5"));
    }

    #[test]
    fn memory_is_checked_once_the_file_has_no_errors() {
        let db = Database::new();
        let pxpl5 = Config {
            preset: "pxpl5".into(),
            overrides: Vec::new(),
        };
        let (program, file) = one(&db, "matte.pf", MATTE);
        let mut reg = FileRegistry::new();
        let ds = diagnostics(&db, program, file, &pxpl5, &mut reg);
        let codes: Vec<&str> = ds.iter().map(|d| d.code.as_str()).collect();
        assert_eq!(codes, ["E0601"]);
        let span = ds[0].primary.as_ref().expect("a place");
        assert_eq!(reg.source(span.file), Some(file));
        assert_eq!(reg.files().text(span.file), Some(MATTE));
        // the default machine holds it
        let ds = diagnostics(&db, program, file, &Config::default(), &mut reg);
        assert!(ds.is_empty(), "{ds:?}");
        // with a semantic error: that error, and no memory check
        let broken = format!("{MATTE}\nfloat broken() {{ return nowhere; }}\n");
        let (program, file) = one(&db, "broken.pf", &broken);
        let ds = diagnostics(&db, program, file, &pxpl5, &mut FileRegistry::new());
        let codes: Vec<&str> = ds.iter().map(|d| d.code.as_str()).collect();
        assert_eq!(codes, ["E0101"]);
    }

    #[test]
    fn a_scene_is_parsed_and_bound() {
        let db = Database::new();
        let text = "WorldBegin\nSurface \"shiny\"\nSphere 1 -1 1 360\nWorldEnd\n";
        let scene = SourceFile::new(&db, "nowhere/s.rib".into(), text.into());
        assert!(is_scene(&db, scene));
        let no_shaders = Program::new(&db, Vec::new());
        let mut reg = FileRegistry::new();
        let ds = diagnostics(&db, no_shaders, scene, &Config::default(), &mut reg);
        assert_eq!(ds.len(), 1, "{ds:?}");
        assert_eq!(ds[0].code, "E0730");
        // the shader search path starts at the scene's folder
        assert!(ds[0].message.contains("nowhere/"), "{}", ds[0].message);
        let span = ds[0].primary.as_ref().expect("a place");
        assert_eq!(reg.source(span.file), Some(scene));
        assert_eq!(&text[span.range.clone()], "\"shiny\"");
        // a syntax error stops before binding
        let bad = SourceFile::new(&db, "s.RIB".into(), "Surface \"matte\n".into());
        let ds = diagnostics(&db, no_shaders, bad, &Config::default(), &mut reg);
        assert_eq!(ds[0].code, "E0702", "{ds:?}");
        assert!(ds.iter().all(|d| d.code.starts_with("E07")), "{ds:?}");
    }
}
