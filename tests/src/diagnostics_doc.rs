//! Parses `docs/diagnostics.md`, the index of every diagnostic code.
//!
//! The format (one entry per code, grouped under `## ` sections by owner):
//!
//! ````markdown
//! ### E0001: expected ';'
//! One or two sentences: what it means and how to fix it.
//! ```pf
//! float x = 1
//! ```
//! ````
//!
//! The first fenced block after an entry's heading is its example; the block's info
//! string names the command that runs it ([`Runner`]).

/// The command an example is run through, from its fenced block's info string.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Runner {
    /// ```` ```pf ````: the block is a shader, run as `pfman check FILE.pf`.
    Check,
    /// ```` ```pfs ````: the block is an instruction stream, run as `pfman run FILE.pfs`.
    Run,
    /// ```` ```rib ````: the block is a scene, checked as `pfman check FILE.rib`.
    CheckScene,
    /// ```` ```console ````: lines starting with `$ ` are shell commands, run in
    /// order in an empty folder; other lines are the output a reader can expect.
    Console,
    /// Any other info string (an error in the document).
    Unknown(String),
}

/// An example: its runner and the text between the fences.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Example {
    pub runner: Runner,
    pub body: String,
    /// 1-based line of the opening fence.
    pub line: usize,
}

/// One `### CODE: title` entry.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    pub code: String,
    pub title: String,
    /// 1-based line of the heading.
    pub line: usize,
    /// Prose between the heading and the example.
    pub explanation: String,
    /// `None` when the entry has no fenced block (an error in the document).
    pub example: Option<Example>,
}

impl Example {
    /// The shell commands of a console example (the text after each `$ `).
    pub fn commands(&self) -> Vec<&str> {
        self.body
            .lines()
            .filter_map(|l| l.strip_prefix("$ "))
            .map(str::trim)
            .collect()
    }
}

impl Example {
    /// The output a console example shows (its non-empty lines that are not `$ `
    /// commands), trailing spaces trimmed.
    pub fn shown_output(&self) -> Vec<&str> {
        self.body
            .lines()
            .filter(|l| !l.starts_with("$ "))
            .map(str::trim_end)
            .filter(|l| !l.is_empty())
            .collect()
    }
}

/// Whether `s` is a diagnostic code: `E`, `W` or `N` and four digits.
pub fn is_code(s: &str) -> bool {
    s.len() == 5
        && (s.starts_with('E') || s.starts_with('W') || s.starts_with('N'))
        && s[1..].chars().all(|c| c.is_ascii_digit())
}

/// The entries of the document, in order. Headings at level 3 whose text starts
/// with a code and a colon are entries; other headings end the previous entry.
pub fn parse(text: &str) -> Vec<Entry> {
    let mut entries: Vec<Entry> = Vec::new();
    // Whether the current entry (the last one) may still take prose and an example.
    let mut open = false;
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    while let Some((n, line)) = lines.next() {
        if let Some(fence) = fence_info(line) {
            // Read the block through its closing fence, whoever it belongs to.
            let mut body = String::new();
            for (_, l) in lines.by_ref() {
                if l.trim_start().starts_with("```") {
                    break;
                }
                body.push_str(l);
                body.push('\n');
            }
            if open {
                if let Some(entry) = entries.last_mut() {
                    entry.example = Some(Example {
                        runner: runner(fence),
                        body,
                        line: n,
                    });
                }
                open = false;
            }
            continue;
        }
        if line.starts_with('#') {
            open = false;
            if let Some(rest) = line.strip_prefix("### ")
                && let Some((code, title)) = rest.split_once(':')
                && is_code(code.trim())
            {
                entries.push(Entry {
                    code: code.trim().to_owned(),
                    title: title.trim().to_owned(),
                    line: n,
                    explanation: String::new(),
                    example: None,
                });
                open = true;
            }
            continue;
        }
        if open
            && let Some(entry) = entries.last_mut()
            && (!entry.explanation.is_empty() || !line.trim().is_empty())
        {
            entry.explanation.push_str(line);
            entry.explanation.push('\n');
        }
    }
    for e in &mut entries {
        e.explanation = e.explanation.trim().to_owned();
    }
    entries
}

fn fence_info(line: &str) -> Option<&str> {
    line.trim_start().strip_prefix("```").map(str::trim)
}

fn runner(info: &str) -> Runner {
    match info.split_whitespace().next().unwrap_or("") {
        "pf" => Runner::Check,
        "pfs" => Runner::Run,
        "rib" => Runner::CheckScene,
        "console" => Runner::Console,
        other => Runner::Unknown(other.to_owned()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "\
# Diagnostics

Intro with a block that belongs to no entry:
```console
$ pfman --help
```

## E00xx: syntax

### E0001: expected ';'
Means a semicolon is missing.

Add it.
```pf
float x = 1
```
Trailing prose is not part of the example.
```pf
not the example either
```

### E0902: no such file
```console
$ mkdir x
$ pfman check missing.pf
error[E0902]: no such file or folder: `missing.pf`
```

### W0101: no example yet

## Not an entry: heading

### Not a code: heading
```pf
ignored
```
";

    #[test]
    fn entries_take_their_first_block_only() {
        let entries = parse(DOC);
        let codes: Vec<&str> = entries.iter().map(|e| e.code.as_str()).collect();
        assert_eq!(codes, ["E0001", "E0902", "W0101"]);
        let e = &entries[0];
        assert_eq!(e.title, "expected ';'");
        assert_eq!(e.line, 10);
        assert_eq!(e.explanation, "Means a semicolon is missing.\n\nAdd it.");
        let ex = e.example.as_ref().unwrap();
        assert_eq!(ex.runner, Runner::Check);
        assert_eq!(ex.body, "float x = 1\n");
        assert_eq!(ex.line, 14);
        let ex = entries[1].example.as_ref().unwrap();
        assert_eq!(ex.runner, Runner::Console);
        assert_eq!(ex.commands(), ["mkdir x", "pfman check missing.pf"]);
        assert_eq!(
            ex.shown_output(),
            ["error[E0902]: no such file or folder: `missing.pf`"]
        );
        assert_eq!(entries[2].example, None);
    }

    #[test]
    fn info_strings_pick_the_runner() {
        assert_eq!(runner("pfs"), Runner::Run);
        assert_eq!(runner("rib"), Runner::CheckScene);
        assert_eq!(runner("pf linenos"), Runner::Check);
        assert_eq!(runner("rust"), Runner::Unknown("rust".into()));
        assert!(is_code("W0203") && is_code("E0001"));
        assert!(!is_code("E001") && !is_code("X0001") && !is_code("E00x1"));
    }
}
