//! From the paths a user typed to source texts, with a coded diagnostic for every
//! way that can fail.
//!
//! - [`collect`] expands files and folders into a sorted, deduplicated list of the
//!   files a command reads (folders are searched recursively).
//! - [`read_source`] reads one file into a [`Files`] store as UTF-8 text.

use std::collections::BTreeSet;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use pfman_diag::{Diagnostic, FileId, Files, Span};

use crate::codes;

/// The kind of file a command reads, for searching folders and for messages.
#[derive(Clone, Copy, Debug)]
pub struct Kind {
    /// The file name extension, without the dot (matched ignoring ASCII case).
    pub extension: &'static str,
    /// The command, as the user types it (`pfman check`).
    pub command: &'static str,
    /// What such files hold, plural (`pfman shaders`).
    pub what: &'static str,
}

/// The files `pfman check` reads.
pub const SHADERS: Kind = Kind {
    extension: "pf",
    command: "pfman check",
    what: "pfman shaders",
};

/// The scenes `pfman check` also reads from the folders it is given.
pub const SCENES: Kind = Kind {
    extension: "rib",
    command: "pfman check",
    what: "RIB scenes",
};

/// The files of `kind` under the folder `root` (recursively, sorted), ignoring
/// what cannot be read (a [`collect`] of the same folder reports that).
pub fn find(root: &Path, kind: Kind) -> Vec<PathBuf> {
    let mut found = Vec::new();
    search_folder(root, kind, &mut found, &mut Vec::new());
    found.sort();
    found
}

impl Kind {
    fn matches(&self, path: &Path) -> bool {
        path.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case(self.extension))
    }
}

/// What [`collect`] found.
#[derive(Debug, Default)]
pub struct Collected {
    /// The files to read: sorted by path, each once.
    pub files: Vec<PathBuf>,
    /// Problems with the paths (E0902, E0903, E0905, E0906); none has a place in a file.
    pub diagnostics: Vec<Diagnostic>,
}

/// Expands `paths` into the files of `kind` to read.
///
/// A file is taken as it is, if its name ends in the kind's extension. A folder is
/// searched recursively for such files; symbolic links to files are followed, those
/// to folders inside a searched folder are not (a link loop cannot trap the search).
/// A folder that holds no such file is an error, so a mistyped folder does not pass
/// silently. The result is sorted by path and a file named twice (directly or
/// through a folder) is read once.
pub fn collect(paths: &[PathBuf], kind: Kind) -> Collected {
    let mut out = Collected::default();
    let mut found: Vec<PathBuf> = Vec::new();
    for path in paths {
        match fs::metadata(path) {
            Err(e) => out.diagnostics.push(io_error(path, &e)),
            Ok(meta) if meta.is_dir() => {
                let before = found.len();
                search_folder(path, kind, &mut found, &mut out.diagnostics);
                if found.len() == before {
                    out.diagnostics.push(empty_folder(path, kind));
                }
            }
            Ok(_) if kind.matches(path) => found.push(path.clone()),
            Ok(_) => out.diagnostics.push(wrong_kind(path, kind)),
        }
    }
    found.sort();
    // Deduplicate by the file itself, not its spelling (`a.pf` and `./a.pf`).
    let mut seen = BTreeSet::new();
    for path in found {
        let key = fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
        if seen.insert(key) {
            out.files.push(path);
        }
    }
    out
}

/// Depth-first search of `root` for files of `kind`, without recursion on the
/// call stack.
fn search_folder(root: &Path, kind: Kind, found: &mut Vec<PathBuf>, diags: &mut Vec<Diagnostic>) {
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let entries = match fs::read_dir(&dir) {
            Ok(entries) => entries,
            Err(e) => {
                diags.push(io_error(&dir, &e));
                continue;
            }
        };
        for entry in entries {
            let entry = match entry {
                Ok(entry) => entry,
                Err(e) => {
                    diags.push(io_error(&dir, &e));
                    continue;
                }
            };
            let path = entry.path();
            let file_type = match entry.file_type() {
                Ok(t) => t,
                Err(e) => {
                    diags.push(io_error(&path, &e));
                    continue;
                }
            };
            if file_type.is_dir() {
                stack.push(path);
            } else if kind.matches(&path) {
                // Regular files, and links to them; a dangling link is taken too, so
                // that reading it reports it. Links to anything else and special
                // files (reading a FIFO would block) are skipped.
                let take = file_type.is_file()
                    || (file_type.is_symlink()
                        && fs::metadata(&path).map_or(true, |m| m.is_file()));
                if take {
                    found.push(path);
                }
            }
        }
    }
}

/// The name a path is shown with in messages and diagnostics.
pub fn display_name(path: &Path) -> String {
    path.display().to_string()
}

/// The diagnostic for an I/O error on `path`: E0902 when it does not exist,
/// E0903 otherwise.
pub fn io_error(path: &Path, e: &io::Error) -> Diagnostic {
    let name = display_name(path);
    if e.kind() == io::ErrorKind::NotFound {
        Diagnostic::error(
            codes::NOT_FOUND,
            format!("no such file or folder: `{name}`"),
        )
        .with_help("check the spelling; a relative path starts from the current folder")
    } else {
        Diagnostic::error(codes::UNREADABLE, format!("cannot read `{name}`: {e}"))
            .with_help("check that the path exists and that you are allowed to read it")
    }
}

fn empty_folder(path: &Path, kind: Kind) -> Diagnostic {
    let name = display_name(path);
    Diagnostic::error(
        codes::EMPTY_FOLDER,
        format!("no .{} files in folder `{name}`", kind.extension),
    )
    .with_note(format!(
        "{} searches the folders it is given, and their subfolders, for {} (`*.{}`)",
        kind.command, kind.what, kind.extension
    ))
    .with_help("name a folder that holds such files, or name the files themselves")
}

fn wrong_kind(path: &Path, kind: Kind) -> Diagnostic {
    let name = display_name(path);
    Diagnostic::error(
        codes::WRONG_KIND,
        format!("`{name}` is not a .{} file", kind.extension),
    )
    .with_note(format!(
        "{} reads {}, whose names end in `.{}`",
        kind.command, kind.what, kind.extension
    ))
    .with_help(format!(
        "rename the file to end in `.{}` if it holds {}",
        kind.extension, kind.what
    ))
}

/// The largest source file `pfman` reads (16 MiB): larger ones are E0908, found
/// before more than this is read.
pub const MAX_SOURCE_BYTES: u64 = 16 << 20;

/// Up to `limit + 1` bytes of the file at `path` (one more than the limit, so a
/// caller can tell a file that is too large), whatever its metadata says.
fn read_at_most(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    fs::File::open(path)?
        .take(limit + 1)
        .read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// Reads `path` as UTF-8 text into `files`.
///
/// A file that does not exist is E0902, one that cannot be read E0903. A file that is
/// not valid UTF-8 is E0904; it is still added to `files` (invalid bytes replaced by
/// U+FFFD) so the diagnostic can point at the first invalid byte, whose offset in
/// the diagnostic is its offset in the file on disk.
pub fn read_source(files: &mut Files, path: &Path) -> Result<FileId, Box<Diagnostic>> {
    let bytes = read_at_most(path, MAX_SOURCE_BYTES).map_err(|e| Box::new(io_error(path, &e)))?;
    let name = display_name(path);
    if bytes.len() as u64 > MAX_SOURCE_BYTES {
        return Err(Box::new(
            Diagnostic::error(
                codes::TOO_LARGE,
                format!(
                    "`{name}` is larger than {} MiB, the largest source file pfman reads",
                    MAX_SOURCE_BYTES >> 20
                ),
            )
            .with_help("split the shaders into several files"),
        ));
    }
    match String::from_utf8(bytes) {
        Ok(text) => Ok(files.add(name, text)),
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let lossy = String::from_utf8_lossy(e.as_bytes()).into_owned();
            let id = files.add(name.clone(), lossy);
            // The text before `at` is unchanged by the lossy conversion; U+FFFD
            // takes three bytes.
            let span = Span::new(id, at..at + '\u{FFFD}'.len_utf8());
            Err(Box::new(
                Diagnostic::error(codes::NOT_UTF8, format!("`{name}` is not valid UTF-8"))
                    .at_with(span, format!("invalid UTF-8 at byte {at}"))
                    .with_note("pfman reads source files as UTF-8 text")
                    .with_help("convert the file to UTF-8 (for example with `iconv -t UTF-8`)"),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A fresh empty folder under the system's temporary folder.
    fn scratch() -> PathBuf {
        static N: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "pfman-cli-files-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn codes_of(ds: &[Diagnostic]) -> Vec<&str> {
        ds.iter().map(|d| d.code.as_str()).collect()
    }

    #[test]
    fn folders_are_searched_recursively_sorted_and_deduplicated() {
        let dir = scratch();
        fs::create_dir_all(dir.join("b/deeper")).unwrap();
        fs::write(dir.join("z.pf"), "").unwrap();
        fs::write(dir.join("b/a.PF"), "").unwrap();
        fs::write(dir.join("b/deeper/c.pf"), "").unwrap();
        fs::write(dir.join("b/notes.txt"), "").unwrap();
        let got = collect(&[dir.clone(), dir.join("z.pf")], SHADERS);
        assert!(got.diagnostics.is_empty(), "{:?}", got.diagnostics);
        assert_eq!(
            got.files,
            vec![
                dir.join("b/a.PF"),
                dir.join("b/deeper/c.pf"),
                dir.join("z.pf")
            ]
        );
    }

    #[test]
    fn each_bad_path_gets_its_own_code() {
        let dir = scratch();
        fs::create_dir_all(dir.join("empty/sub")).unwrap();
        fs::write(dir.join("scene.rib"), "").unwrap();
        fs::write(dir.join("ok.pf"), "").unwrap();
        let got = collect(
            &[
                dir.join("missing.pf"),
                dir.join("empty"),
                dir.join("scene.rib"),
                dir.join("ok.pf"),
            ],
            SHADERS,
        );
        assert_eq!(codes_of(&got.diagnostics), ["E0902", "E0905", "E0906"]);
        assert_eq!(got.files, vec![dir.join("ok.pf")]);
        assert!(got.diagnostics.iter().all(|d| d.primary.is_none()));
        assert!(got.diagnostics[0].message.contains("missing.pf"));
    }

    #[cfg(unix)]
    #[test]
    fn link_loops_neither_hang_the_search_nor_pass_silently() {
        let dir = scratch();
        fs::create_dir_all(dir.join("d")).unwrap();
        fs::write(dir.join("d/a.pf"), "").unwrap();
        std::os::unix::fs::symlink(dir.join("d"), dir.join("d/back")).unwrap();
        std::os::unix::fs::symlink("loop.pf", dir.join("loop.pf")).unwrap();
        let got = collect(&[dir.join("d")], SHADERS);
        assert_eq!(got.files, vec![dir.join("d/a.pf")]);
        let got = collect(&[dir.join("loop.pf")], SHADERS);
        assert_eq!(codes_of(&got.diagnostics), ["E0903"]);
    }

    #[cfg(unix)]
    #[test]
    fn dangling_links_are_reported_and_special_files_skipped() {
        let dir = scratch();
        fs::write(dir.join("a.pf"), "").unwrap();
        std::os::unix::fs::symlink(dir.join("gone.pf"), dir.join("dangling.pf")).unwrap();
        let status = std::process::Command::new("mkfifo")
            .arg(dir.join("pipe.pf"))
            .status()
            .unwrap();
        assert!(status.success());
        let got = collect(std::slice::from_ref(&dir), SHADERS);
        assert!(got.diagnostics.is_empty(), "{:?}", got.diagnostics);
        assert_eq!(got.files, vec![dir.join("a.pf"), dir.join("dangling.pf")]);
        let mut files = Files::new();
        let d = read_source(&mut files, &dir.join("dangling.pf")).unwrap_err();
        assert_eq!(d.code, "E0902");
    }

    #[test]
    fn invalid_utf8_points_at_the_first_bad_byte() {
        let dir = scratch();
        let path = dir.join("bad.pf");
        fs::write(&path, b"float x;\nfloat \xff y;\n").unwrap();
        let mut files = Files::new();
        let d = read_source(&mut files, &path).unwrap_err();
        assert_eq!(d.code, "E0904");
        let span = d.primary.clone().unwrap();
        let pos = files.position(span.file, span.range.start);
        assert_eq!((pos.line, pos.column, pos.offset), (2, 7, 15));
        let shown = pfman_diag::render_human(&files, &d, false);
        assert!(shown.contains("bad.pf:2:7"), "{shown}");
    }

    #[test]
    fn reading_a_missing_file_is_e0902() {
        let dir = scratch();
        let mut files = Files::new();
        let d = read_source(&mut files, &dir.join("nope.pf")).unwrap_err();
        assert_eq!(d.code, "E0902");
        let ok = dir.join("ok.pf");
        fs::write(&ok, "surface s() {}\n").unwrap();
        let id = read_source(&mut files, &ok).unwrap();
        assert_eq!(files.text(id), Some("surface s() {}\n"));
    }
}
