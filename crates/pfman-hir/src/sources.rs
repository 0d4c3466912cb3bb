//! The shader sources a scene is rendered with, for the pipeline (`pfman-render`)
//! and the reference renderer (`pfman-ref`) alike: files searched by name in the
//! order they were added, then the embedded standard shaders.
//!
//! This knows nothing of scenes: callers pass the folders to search
//! ([`ShaderSources::for_dirs`] with `scene.shader_dirs()`). [`ShaderSources::definitions`]
//! says which sources define a shading function of a given name, so a binder can
//! tell a name that two user files define (ambiguous) from a user file that shadows
//! a standard shader (allowed).

use std::collections::BTreeSet;
use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::db::{Database, Db, SourceFile};
use crate::queries;

/// The standard shaders (`fixtures/shaders`), embedded: `(file name, text)`.
pub const STANDARD_SHADERS: &[(&str, &str)] = &[
    (
        "ambientlight.pf",
        include_str!("../../../fixtures/shaders/ambientlight.pf"),
    ),
    (
        "constant.pf",
        include_str!("../../../fixtures/shaders/constant.pf"),
    ),
    (
        "distantlight.pf",
        include_str!("../../../fixtures/shaders/distantlight.pf"),
    ),
    (
        "matte.pf",
        include_str!("../../../fixtures/shaders/matte.pf"),
    ),
    (
        "metal.pf",
        include_str!("../../../fixtures/shaders/metal.pf"),
    ),
    (
        "plastic.pf",
        include_str!("../../../fixtures/shaders/plastic.pf"),
    ),
    (
        "pointlight.pf",
        include_str!("../../../fixtures/shaders/pointlight.pf"),
    ),
    (
        "spotlight.pf",
        include_str!("../../../fixtures/shaders/spotlight.pf"),
    ),
];

/// The prefix of a standard shader's path (`<builtin>/matte.pf`).
pub const BUILTIN_PREFIX: &str = "<builtin>/";

/// Shader sources, searched by name in the order they were added.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ShaderSources {
    /// `(path, text)` of every source, in search order. The standard shaders'
    /// paths start with [`BUILTIN_PREFIX`].
    pub sources: Vec<(String, String)>,
    /// Every file and folder searched, for a "not found" message (folders end in
    /// `/`).
    pub places: Vec<String>,
}

/// One definition of a shading function among the sources.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Definition {
    /// Which source: an index into [`ShaderSources::sources`].
    pub source: usize,
    /// The function's item index in that file.
    pub index: u32,
    /// The byte range of the function's name in the source's text.
    pub name_range: Range<usize>,
}

impl ShaderSources {
    /// No shaders.
    pub fn new() -> ShaderSources {
        ShaderSources::default()
    }

    /// The embedded standard shaders alone.
    pub fn standard() -> ShaderSources {
        let mut s = ShaderSources::new();
        s.add_standard();
        s
    }

    /// The `*.pf` files of `dirs` (each folder's sorted by name), then the standard
    /// shaders: what a scene can name, given its `shader_dirs()`.
    pub fn for_dirs(dirs: &[PathBuf]) -> ShaderSources {
        let mut s = ShaderSources::new();
        for dir in dirs {
            s.add_dir(dir);
        }
        s.add_standard();
        s
    }

    /// Adds one source (searched after those added before).
    pub fn add(&mut self, path: impl Into<String>, text: impl Into<String>) {
        let path = path.into();
        self.places.push(path.clone());
        self.sources.push((path, text.into()));
    }

    /// Adds the embedded standard shaders.
    pub fn add_standard(&mut self) {
        for (name, text) in STANDARD_SHADERS {
            self.add(format!("{BUILTIN_PREFIX}{name}"), *text);
        }
    }

    /// Adds every `*.pf` file of a folder, sorted by name; a file already added
    /// (the same folder named twice on a search path) is not added again. A
    /// folder that cannot be read, or a file that cannot be read as text, adds
    /// nothing, but the folder is still listed as searched (a shader not found is
    /// reported when it is bound).
    pub fn add_dir(&mut self, dir: &Path) {
        if let Ok(rd) = std::fs::read_dir(dir) {
            let mut paths: Vec<PathBuf> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "pf"))
                .collect();
            paths.sort();
            let known: BTreeSet<PathBuf> = self
                .sources
                .iter()
                .filter_map(|(p, _)| std::fs::canonicalize(p).ok())
                .collect();
            for p in paths {
                if std::fs::canonicalize(&p).is_ok_and(|c| known.contains(&c)) {
                    continue;
                }
                if let Ok(text) = std::fs::read_to_string(&p) {
                    self.sources.push((p.display().to_string(), text));
                }
            }
        }
        self.places.push(format!("{}/", dir.display()));
    }

    /// Whether source `i` is one of the embedded standard shaders.
    pub fn is_builtin(&self, i: usize) -> bool {
        self.sources
            .get(i)
            .is_some_and(|(p, _)| p.starts_with(BUILTIN_PREFIX))
    }

    /// The sources as salsa inputs of `db`, in search order (one per source).
    pub fn source_files(&self, db: &Database) -> Vec<SourceFile> {
        self.sources
            .iter()
            .map(|(p, t)| SourceFile::new(db, p.clone(), t.clone()))
            .collect()
    }

    /// Every definition (with a body) of a shading function `name` in `files`
    /// (the [`ShaderSources::source_files`] of these sources), in search order.
    /// Only the files whose name index ([`crate::index::file_index`]) may
    /// define `name` are parsed.
    pub fn definitions(&self, db: &dyn Db, files: &[SourceFile], name: &str) -> Vec<Definition> {
        let mut out = Vec::new();
        for (source, &file) in files.iter().enumerate() {
            if !crate::index::file_index(db, file).may_define(name) {
                continue;
            }
            let env = queries::file_env(db, file);
            let mut found: Vec<u32> = env
                .sigs
                .values()
                .filter(|s| s.kind.is_some() && s.has_body && s.name == name)
                .map(|s| s.loc.index)
                .collect();
            found.sort_unstable();
            for index in found {
                let name_range = queries::ast_id_map(db, file)
                    .items
                    .get(index as usize)
                    .map_or(0..0, |s| {
                        let r = s.name.unwrap_or(s.node);
                        usize::from(r.start())..usize::from(r.end())
                    });
                out.push(Definition {
                    source,
                    index,
                    name_range,
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    fn scratch() -> PathBuf {
        static N: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "pfman-hir-sources-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn the_standard_shaders_are_the_fixtures() {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/shaders");
        let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".pf"))
            .collect();
        on_disk.sort();
        let embedded: Vec<&str> = STANDARD_SHADERS.iter().map(|(n, _)| *n).collect();
        assert_eq!(embedded, on_disk);
        for (name, text) in STANDARD_SHADERS {
            assert_eq!(std::fs::read_to_string(dir.join(name)).unwrap(), *text);
        }
        let s = ShaderSources::standard();
        assert_eq!(s.sources.len(), STANDARD_SHADERS.len());
        assert!((0..s.sources.len()).all(|i| s.is_builtin(i)));
        assert!(!s.is_builtin(s.sources.len()));
    }

    #[test]
    fn folders_come_first_sorted_each_file_once() {
        let dir = scratch();
        std::fs::write(dir.join("b.pf"), "surface b() {}\n").unwrap();
        std::fs::write(dir.join("a.pf"), "surface a() {}\n").unwrap();
        std::fs::write(dir.join("notes.txt"), "").unwrap();
        let missing = dir.join("missing");
        let s = ShaderSources::for_dirs(&[dir.clone(), missing.clone(), dir.clone()]);
        let paths: Vec<&str> = s.sources.iter().map(|(p, _)| p.as_str()).collect();
        assert_eq!(paths.len(), 2 + STANDARD_SHADERS.len(), "{paths:?}");
        assert!(paths[0].ends_with("a.pf") && paths[1].ends_with("b.pf"));
        assert!(!s.is_builtin(0) && s.is_builtin(2));
        // every folder is listed as searched, the missing one too
        let folders: Vec<&String> = s.places.iter().filter(|p| p.ends_with('/')).collect();
        assert_eq!(folders.len(), 3, "{:?}", s.places);
        assert!(folders[1].starts_with(&missing.display().to_string()));
    }

    #[test]
    fn definitions_name_every_file_defining_a_shading_function() {
        let mut s = ShaderSources::new();
        s.add(
            "one.pf",
            "surface matte() {}\nfloat helper() { return 1; }\n",
        );
        s.add("two.pf", "// again\nsurface matte() {}\n");
        s.add("proto.pf", "surface matte();\n");
        s.add_standard();
        let db = Database::new();
        let files = s.source_files(&db);
        let defs = s.definitions(&db, &files, "matte");
        let sources: Vec<usize> = defs.iter().map(|d| d.source).collect();
        // the two user definitions and the standard one; a prototype is none
        assert_eq!(sources.len(), 3, "{defs:?}");
        assert_eq!(&sources[..2], &[0, 1]);
        assert!(s.is_builtin(sources[2]));
        let (_, two) = &s.sources[1];
        assert_eq!(&two[defs[1].name_range.clone()], "matte");
        // plain functions are not shading functions
        assert!(s.definitions(&db, &files, "helper").is_empty());
        assert!(s.definitions(&db, &files, "nosuch").is_empty());
    }
}
