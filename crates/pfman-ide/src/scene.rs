//! Scenes (`.rib`) in the editor: what a string of a shader directive
//! (`Surface "matte" "Kd" [0.8]`, `LightSource`, `Imager`) names. The shader
//! is the one the scene binds ([`pfman_hir::sources::ShaderSources`] over the
//! scene's search path, then the standard shaders), so goto definition, hover
//! and completion agree with `pfman check scene.rib`.
//!
//! - [`goto_shader`]: from the shader's name, or one of its parameters' names,
//!   to the shader's definition.
//! - [`hover`]: a shader's signature; a parameter's type and default.
//! - [`completions`]: the shader's parameter names, in its parameter list; in
//!   the name's string, the shaders of the directive's kind the scene can name.
//!
//! The scene is read token by token ([`pfman_scene::lexer`]), so a scene that
//! does not parse yet (being typed) still answers.

use std::path::Path;

use pfman_hir::env::FnSig;
use pfman_hir::queries::{ast_id_map, fn_sig};
use pfman_hir::sources::{BUILTIN_PREFIX, ShaderSources};
use pfman_scene::lexer::{TokenKind, lex};

use crate::completion::{CompletionItem, CompletionKind};
use crate::fixed::{signature_text, type_text};
use crate::hover::HoverResult;
use crate::{Database, Db, SourceFile, TextRange, TextSize};

/// The directives whose first string names a shader.
const SHADER_DIRECTIVES: &[&str] = &["Surface", "LightSource", "Imager"];

/// A place in a shader a scene names: a file on disk (its path as the search
/// found it) or a standard shader (`<builtin>/matte.pf`), with its text, which
/// the ranges are in.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShaderPlace {
    pub path: String,
    pub text: String,
    /// The whole function, and its name (or the parameter's name).
    pub full_range: TextRange,
    pub focus_range: TextRange,
}

impl ShaderPlace {
    /// Whether it is one of the embedded standard shaders (no file on disk).
    pub fn is_builtin(&self) -> bool {
        self.path.starts_with(BUILTIN_PREFIX)
    }
}

/// What a string of the scene at the cursor is.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Role {
    /// The shader's name.
    Shader,
    /// A parameter's name (the inline declaration dropped: `Cs` of `"color Cs"`).
    Param(String),
}

/// The string at `offset` of a scene: its role, the shader it belongs to, the
/// string's range (quotes included) and the text of it before the cursor.
struct AtCursor {
    role: Role,
    /// The directive (`Surface`, `LightSource`, `Imager`).
    directive: String,
    shader: String,
    range: TextRange,
    typed: String,
}

fn size(n: usize) -> TextSize {
    TextSize::try_from(n).unwrap_or_default()
}

fn at_cursor(text: &str, offset: TextSize) -> Option<AtCursor> {
    let o = usize::from(offset);
    let (tokens, _) = lex(text, pfman_diag::FileId(0));
    let mut directive: Option<&str> = None;
    // the arguments of the current directive, as the positions RIB gives them
    let mut args: Vec<(usize, bool)> = Vec::new(); // (token index, is a string)
    let mut depth = 0;
    let mut shader: Option<String> = None;
    for (i, t) in tokens.iter().enumerate() {
        match &t.kind {
            TokenKind::Name(n) => {
                directive = Some(n.as_str());
                args.clear();
                shader = None;
                depth = 0;
                continue;
            }
            TokenKind::LBracket => {
                if depth == 0 {
                    args.push((i, false));
                }
                depth += 1;
                continue;
            }
            TokenKind::RBracket => {
                depth = 0;
                continue;
            }
            _ if depth > 0 => continue,
            TokenKind::Str(s) => {
                if args.is_empty() {
                    shader = Some(s.clone());
                }
                args.push((i, true));
            }
            TokenKind::Number { .. } | TokenKind::Error => args.push((i, false)),
        }
        // inside the string: after its opening quote, before its closing one
        // (an unterminated string runs to its end)
        let written = text.get(t.range.clone()).unwrap_or("");
        let closed = written.len() >= 2 && written.ends_with('"');
        let inside = t.range.start < o && (o < t.range.end || (!closed && o == t.range.end));
        let Some(d) = directive.filter(|d| SHADER_DIRECTIVES.contains(d)) else {
            continue;
        };
        if !inside {
            continue;
        }
        let TokenKind::Str(value) = &t.kind else {
            return None;
        };
        let k = args.len() - 1;
        // the shader's name: what is typed so far (it need not name one yet)
        let shader = if k == 0 {
            value.clone()
        } else {
            shader.clone()?
        };
        // a light's handle (a number after its name) is no parameter
        let first_param = if d == "LightSource" && args.get(1).is_some_and(|(_, s)| !s) {
            2
        } else {
            1
        };
        let role = if k == 0 {
            Role::Shader
        } else if k >= first_param && (k - first_param).is_multiple_of(2) {
            Role::Param(value.rsplit(' ').next().unwrap_or("").to_string())
        } else {
            return None;
        };
        let typed = text.get(t.range.start + 1..o).unwrap_or("").to_string();
        return Some(AtCursor {
            role,
            directive: d.to_string(),
            shader,
            range: TextRange::new(size(t.range.start), size(t.range.end)),
            typed,
        });
    }
    None
}

/// The shaders a scene can name: its search path (or its folder), then the
/// standard shaders, as the binder searches them.
fn sources_of(db: &dyn Db, scene: SourceFile) -> ShaderSources {
    let path = Path::new(scene.path(db));
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    let dirs = match pfman_scene::parse_scene(pfman_diag::FileId(0), scene.text(db)) {
        Ok(mut s) => {
            s.base_dir = Some(dir);
            s.shader_dirs()
        }
        Err(_) => vec![dir],
    };
    ShaderSources::for_dirs(&dirs)
}

/// The shader named `name` that the scene binds: the first definition in search
/// order, with a database of its own holding the sources.
struct Bound {
    db: Database,
    file: SourceFile,
    index: u32,
    path: String,
}

impl Bound {
    fn sig(&self) -> Option<&FnSig> {
        fn_sig(&self.db, self.file, self.index)
    }

    fn place(&self, focus: Option<TextRange>) -> Option<ShaderPlace> {
        let spans = ast_id_map(&self.db, self.file)
            .items
            .get(self.index as usize)?;
        Some(ShaderPlace {
            path: self.path.clone(),
            text: self.file.text(&self.db).clone(),
            full_range: spans.node,
            focus_range: focus.or(spans.name).unwrap_or(spans.node),
        })
    }

    /// The name's range of parameter `name`, and its default's text.
    fn param(&self, name: &str) -> Option<(usize, Option<TextRange>, Option<String>)> {
        let sig = self.sig()?;
        let i = sig.params.iter().position(|p| p.name == name)?;
        let spans = ast_id_map(&self.db, self.file)
            .items
            .get(self.index as usize)?;
        let (n, _, default) = spans.params.get(i).copied()?;
        let text = self.file.text(&self.db);
        let default = default.and_then(|r| {
            text.get(usize::from(r.start())..usize::from(r.end()))
                .map(str::to_string)
        });
        Some((i, n, default))
    }
}

fn bind(db: &dyn Db, scene: SourceFile, name: &str) -> Option<Bound> {
    let sources = sources_of(db, scene);
    let own = Database::default();
    let files = sources.source_files(&own);
    let def = sources.definitions(&own, &files, name).into_iter().next()?;
    let file = *files.get(def.source)?;
    let path = sources.sources.get(def.source)?.0.clone();
    Some(Bound {
        db: own,
        file,
        index: def.index,
        path,
    })
}

/// Goto definition in a scene: from a shader's name to its definition, from a
/// parameter's name to that parameter of the shader.
pub fn goto_shader(db: &dyn Db, scene: SourceFile, offset: TextSize) -> Option<ShaderPlace> {
    let at = at_cursor(scene.text(db), offset)?;
    let bound = bind(db, scene, &at.shader)?;
    match &at.role {
        Role::Shader => bound.place(None),
        Role::Param(p) => {
            let (_, name, _) = bound.param(p)?;
            bound.place(Some(name?))
        }
    }
}

/// Hover in a scene: the shader's signature (and where it was found), or a
/// parameter's type and default.
pub fn hover(db: &dyn Db, scene: SourceFile, offset: TextSize) -> Option<HoverResult> {
    let at = at_cursor(scene.text(db), offset)?;
    let bound = bind(db, scene, &at.shader)?;
    let sig = bound.sig()?;
    let markdown = match &at.role {
        Role::Shader => {
            let mut s = format!("```pf\n{}\n```\n\n", signature_text(sig));
            if bound.path.starts_with(BUILTIN_PREFIX) {
                s.push_str("a standard shader");
            } else {
                s.push_str(&format!("from `{}`", bound.path));
            }
            s
        }
        Role::Param(p) => {
            let (i, _, default) = bound.param(p)?;
            let param = sig.params.get(i)?;
            let mut s = format!("```pf\n{} {}", type_text(&param.ty, param.qual), param.name);
            if let Some(d) = &default {
                s.push_str(&format!(" = {d}"));
            }
            s.push_str(&format!(
                "\n```\n\nparameter of {} `{}`",
                sig.kind.map_or("function", |k| k.as_str()),
                sig.name
            ));
            if default.is_none() {
                s.push_str(" (no default: the scene must give it)");
            }
            s
        }
    };
    Some(HoverResult {
        range: at.range,
        markdown,
    })
}

/// The shading functions of the kind `directive` takes (`Surface`: surface
/// shaders, …) that the scene can name, in search order, each name once.
fn shader_names_for(
    db: &dyn Db,
    scene: SourceFile,
    directive: &str,
    range: TextRange,
) -> Vec<CompletionItem> {
    let kind = match directive {
        "Surface" => "surface",
        "LightSource" => "light",
        _ => "image",
    };
    let sources = sources_of(db, scene);
    let own = Database::default();
    let mut out: Vec<CompletionItem> = Vec::new();
    for (i, f) in sources.source_files(&own).into_iter().enumerate() {
        let env = pfman_hir::queries::file_env(&own, f);
        let mut sigs: Vec<&FnSig> = env
            .sigs
            .values()
            .filter(|s| s.has_body && s.kind.is_some_and(|k| k.as_str() == kind))
            .collect();
        sigs.sort_by_key(|s| s.loc.index);
        for sig in sigs {
            if out.iter().any(|c| c.label == sig.name) {
                continue; // found earlier on the search path: that one binds
            }
            let place = sources.sources.get(i).map_or("", |(p, _)| p.as_str());
            out.push(CompletionItem {
                documentation: Some(format!("from `{place}`")),
                range,
                ..CompletionItem::new(&sig.name, CompletionKind::Function, signature_text(sig))
            });
        }
    }
    out
}

/// Completion in a scene: in a parameter name's string, the parameters of the
/// shader (those the pipeline binds, `px_rc_*`, left out); in the shader's
/// name, the shaders of that kind the scene can name.
pub fn completions(db: &dyn Db, scene: SourceFile, offset: TextSize) -> Vec<CompletionItem> {
    let text = scene.text(db);
    let Some(at) = at_cursor(text, offset) else {
        return Vec::new();
    };
    if at.role == Role::Shader {
        let start = at.range.start() + TextSize::from(1);
        let range = TextRange::new(start.min(offset), offset);
        let mut names = shader_names_for(db, scene, &at.directive, range);
        names.retain(|c| c.label.starts_with(at.typed.as_str()));
        return names;
    }
    let Some(bound) = bind(db, scene, &at.shader) else {
        return Vec::new();
    };
    let Some(sig) = bound.sig() else {
        return Vec::new();
    };
    // the name typed up to the cursor (after an inline declaration) is replaced
    let typed = at.typed.rsplit(' ').next().unwrap_or("");
    let start = at.range.start() + TextSize::from(1) + size(at.typed.len() - typed.len());
    let range = TextRange::new(start.min(offset), offset);
    sig.params
        .iter()
        .filter(|p| !p.is_rc && p.name.starts_with(typed))
        .map(|p| {
            let default = bound.param(&p.name).and_then(|(_, _, d)| d);
            let detail = match &default {
                Some(d) => format!("{} = {d}", type_text(&p.ty, p.qual)),
                None => type_text(&p.ty, p.qual),
            };
            CompletionItem {
                documentation: Some(format!("parameter of `{}`", sig.name)),
                range,
                ..CompletionItem::new(&p.name, CompletionKind::Parameter, detail)
            }
        })
        .collect()
}

/// The shader names of a scene: each string right after `Surface`,
/// `LightSource` or `Imager`, with the range of its contents (quotes left out).
fn shader_names(text: &str) -> Vec<(String, TextRange)> {
    let (tokens, _) = lex(text, pfman_diag::FileId(0));
    tokens
        .windows(2)
        .filter_map(|w| match (&w[0].kind, &w[1].kind) {
            (TokenKind::Name(d), TokenKind::Str(s)) if SHADER_DIRECTIVES.contains(&d.as_str()) => {
                let r = &w[1].range;
                // `"name"` as written, with no escape inside
                (r.len() == s.len() + 2).then(|| {
                    (
                        s.clone(),
                        TextRange::new(size(r.start + 1), size(r.end - 1)),
                    )
                })
            }
            _ => None,
        })
        .collect()
}

/// The edits a rename of shading function `old` to `new` makes in `scenes`:
/// every string naming it, in the scenes that bind that name to the renamed
/// shader (`is_renamed` says whether a source path the binder found is one of
/// the shader's files).
pub fn rename_in_scenes(
    db: &dyn Db,
    scenes: &[SourceFile],
    old: &str,
    new: &str,
    is_renamed: &dyn Fn(&str) -> bool,
) -> Vec<crate::nav::TextEdit> {
    let mut out = Vec::new();
    for &scene in scenes {
        let names = shader_names(scene.text(db));
        if !names.iter().any(|(n, _)| n == old) {
            continue;
        }
        if !bind(db, scene, old).is_some_and(|b| is_renamed(&b.path)) {
            continue;
        }
        out.extend(
            names
                .into_iter()
                .filter(|(n, _)| n == old)
                .map(|(_, range)| crate::nav::TextEdit {
                    file: scene,
                    range,
                    new_text: new.to_string(),
                }),
        );
    }
    out
}
