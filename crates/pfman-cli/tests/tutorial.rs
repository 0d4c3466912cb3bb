//! `docs/tutorial.md` cannot rot: its files are written and its commands run with
//! the real binary, in the order the page gives them, in one fresh folder.
//!
//! The page's fenced blocks are read by their info strings:
//!
//! - ```` ```pf file=PATH ```` (or `rib`, or any language, with `file=`): the block
//!   is the whole content of `PATH` (relative to the folder) from here on.
//! - ```` ```diff file=PATH ````: an edit of `PATH`. Lines starting with a space are
//!   context, `-` lines are removed, `+` lines added (the rest of each line after
//!   that first character is the text). The old text (context and `-` lines, in
//!   order) must occur exactly once in the file; it is replaced by the new text
//!   (context and `+` lines).
//! - ```` ```sh ````: every line starting with `$ ` is a command, run with `sh -c`
//!   in the folder with this build's `pfman` first on `PATH`; it must exit 0, or
//!   `N` for ```` ```sh exit=N ````. Other lines are comments.
//! - ```` ```sh notest ````: shown, not run (building the toolkit, opening an
//!   editor). Such a block may not hold a `pfman` command: every `pfman` command of
//!   the page runs.
//! - ```` ```text ````: output of the last command run. Every non-empty line must be
//!   part of a line of its stdout or stderr, with numbers masked on both sides (a
//!   run of digits, `.` and `,` not preceded by a letter, digit or `_` matches any
//!   such run), so the page shows real figures without the test breaking when a
//!   cost changes. ```` ```text exact ```` compares without masking.
//!
//! Other blocks (```` ```lua ````, ```` ```json ````, plain ```` ``` ````) are shown
//! only.

use std::fs;
use std::path::Path;

use pfman_tests::{Run, run_shell, scratch_dir, workspace_root};

fn pfman() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_pfman"))
}

/// A fenced block: its info string's words and its lines.
struct Block {
    line: usize,
    info: Vec<String>,
    body: Vec<String>,
}

impl Block {
    fn lang(&self) -> &str {
        self.info.first().map_or("", String::as_str)
    }
    fn attr(&self, key: &str) -> Option<&str> {
        self.info
            .iter()
            .find_map(|w| w.strip_prefix(key).and_then(|rest| rest.strip_prefix('=')))
    }
    fn flag(&self, word: &str) -> bool {
        self.info.iter().skip(1).any(|w| w == word)
    }
    fn text(&self) -> String {
        let mut s = self.body.join("\n");
        s.push('\n');
        s
    }
}

fn blocks(page: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut open: Option<Block> = None;
    for (i, line) in page.lines().enumerate() {
        match open.as_mut() {
            None => {
                if let Some(info) = line.strip_prefix("```") {
                    open = Some(Block {
                        line: i + 1,
                        info: info.split_whitespace().map(str::to_string).collect(),
                        body: Vec::new(),
                    });
                }
            }
            Some(b) => {
                if line.trim_end() == "```" {
                    out.extend(open.take());
                } else {
                    b.body.push(line.to_string());
                }
            }
        }
    }
    assert!(
        open.is_none(),
        "docs/tutorial.md: a fenced block is never closed"
    );
    out
}

/// Every number replaced by `#`: a run of digits, `.` and `,` that starts with a
/// digit not preceded by a letter, digit or `_` (so `E0201` and `px_rc_n` stay).
fn mask(s: &str) -> String {
    let chars: Vec<char> = s.chars().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let glued = i > 0 && (chars[i - 1].is_alphanumeric() || chars[i - 1] == '_');
        if c.is_ascii_digit() && !glued {
            let mut j = i;
            while j < chars.len()
                && (chars[j].is_ascii_digit()
                    || ((chars[j] == '.' || chars[j] == ',')
                        && chars.get(j + 1).is_some_and(char::is_ascii_digit)))
            {
                j += 1;
            }
            out.push('#');
            i = j;
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

/// `old` (context and `-` lines) replaced by `new` (context and `+` lines).
fn apply_diff(b: &Block, file: &str, current: &str) -> Result<String, String> {
    let (mut old, mut new) = (String::new(), String::new());
    for l in &b.body {
        let (tag, rest) = match l.chars().next() {
            Some(c) => (c, &l[c.len_utf8()..]),
            None => (' ', ""),
        };
        match tag {
            ' ' => {
                old.push_str(rest);
                old.push('\n');
                new.push_str(rest);
                new.push('\n');
            }
            '-' => {
                old.push_str(rest);
                old.push('\n');
            }
            '+' => {
                new.push_str(rest);
                new.push('\n');
            }
            _ => return Err(format!("a diff line starts with {tag:?}: {l:?}")),
        }
    }
    match current.matches(&old).count() {
        1 => Ok(current.replacen(&old, &new, 1)),
        n => Err(format!(
            "the diff's old text occurs {n} times in {file} (wanted once):\n{old}"
        )),
    }
}

#[test]
fn every_command_of_the_tutorial_runs_as_shown() {
    let path = workspace_root().join("docs/tutorial.md");
    let page =
        fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let dir = scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), "tutorial");
    let bin_dir = pfman().parent().expect("the binary is in a folder");
    let mut last: Option<(String, Run)> = None;
    let mut problems = Vec::new();
    let (mut commands, mut failing, mut outputs, mut files) = (0, 0, 0, 0);
    for b in blocks(&page) {
        let at = format!("docs/tutorial.md:{}", b.line);
        match (b.lang(), b.attr("file")) {
            ("diff", Some(file)) => {
                let target = dir.join(file);
                let current = fs::read_to_string(&target).unwrap_or_default();
                match apply_diff(&b, file, &current) {
                    Ok(next) => fs::write(&target, next).expect("write the edited file"),
                    Err(e) => problems.push(format!("{at}: {e}")),
                }
            }
            (_, Some(file)) => {
                let target = dir.join(file);
                if let Some(parent) = target.parent() {
                    fs::create_dir_all(parent).expect("create the file's folder");
                }
                fs::write(&target, b.text()).expect("write the file");
                files += 1;
            }
            ("sh", None) if b.flag("notest") => {
                for l in &b.body {
                    if l.trim_start()
                        .strip_prefix("$ ")
                        .is_some_and(|c| c.starts_with("pfman "))
                    {
                        problems.push(format!(
                            "{at}: a `notest` block runs pfman ({l:?}): every pfman command must run"
                        ));
                    }
                }
            }
            ("sh", None) => {
                let want: i32 = match b.attr("exit").map(str::parse) {
                    None => 0,
                    Some(Ok(n)) => n,
                    Some(Err(_)) => {
                        problems.push(format!("{at}: bad exit= in the info string"));
                        continue;
                    }
                };
                for l in &b.body {
                    let Some(cmd) = l.trim_start().strip_prefix("$ ") else {
                        continue;
                    };
                    let r = run_shell(cmd, &dir, bin_dir);
                    commands += 1;
                    if want != 0 {
                        failing += 1;
                    }
                    if r.status != Some(want) {
                        problems.push(format!(
                            "{at}: `{cmd}` exited {:?}, the page says {want}\n{}",
                            r.status,
                            r.output()
                        ));
                    }
                    if r.stderr.contains("panicked") {
                        problems.push(format!("{at}: `{cmd}` panicked\n{}", r.stderr));
                    }
                    last = Some((cmd.to_string(), r));
                }
            }
            ("text", None) => {
                let Some((cmd, r)) = &last else {
                    problems.push(format!("{at}: output shown before any command"));
                    continue;
                };
                outputs += 1;
                let exact = b.flag("exact");
                let norm = |s: &str| if exact { s.to_string() } else { mask(s) };
                let got: Vec<String> = r.output().lines().map(|l| norm(l.trim_end())).collect();
                for want in b
                    .body
                    .iter()
                    .map(|l| l.trim_end())
                    .filter(|l| !l.is_empty())
                {
                    let w = norm(want);
                    if !got.iter().any(|g| g.contains(&w)) {
                        problems.push(format!(
                            "{at}: `{cmd}` did not print {want:?}; it printed:\n{}",
                            r.output()
                        ));
                    }
                }
            }
            _ => {}
        }
    }
    if files < 2 || commands < 5 || failing < 1 || outputs < 3 {
        problems.push(format!(
            "docs/tutorial.md has too little to test: {files} files, {commands} commands \
             ({failing} expected to fail), {outputs} outputs"
        ));
    }
    assert!(problems.is_empty(), "{}", problems.join("\n\n"));
}

#[test]
fn masking_keeps_codes_and_names_and_hides_figures() {
    assert_eq!(mask("shade  205  11,083 cycles"), "shade  #  # cycles");
    assert_eq!(mask("error[E0121] at 19:16"), "error[E0121] at #:#");
    assert_eq!(mask("px_rc_n fixed<15,14> 0.5."), "px_rc_n fixed<#> #.");
    assert_ne!(mask("1536 of 2048 bits"), mask("1536 of 2048 bytes"));
}
