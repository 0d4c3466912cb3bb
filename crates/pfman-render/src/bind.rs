//! Binding a scene's shader references to compiled units: finding each shading
//! function by name, compiling it once, and turning the scene's values (and the
//! shader's folded defaults) into uniform arguments in eye space; the binding
//! errors E0730–E0734.

use std::collections::BTreeMap;

use pfman_codegen::{CompiledUnit, UniformArgs};
use pfman_diag::{Diagnostic, FileId, Files, Span};
use pfman_hir::env::rc_param;
use pfman_hir::hir::{Attr, ShadingKind};
use pfman_hir::{Database, Program, SourceFile};
use pfman_scene::{Matrix, ShaderRef};

use crate::{Stats, codes, raster};
use pfman_hir::sources::ShaderSources;

/// A varying parameter of one primitive's surface: what the rasterizer
/// interpolates, and the element format the shader declares.
pub(crate) struct VaryingParam {
    pub(crate) spec: raster::ParamSpec,
    pub(crate) base: pfman_codegen::value::Base,
}

/// Finds, compiles and binds shaders; keeps each unit compiled once.
pub(crate) struct Binder<'a> {
    db: &'a Database,
    program: Program,
    sources: &'a [SourceFile],
    shaders: &'a ShaderSources,
    ids: Vec<(SourceFile, FileId)>,
    pub(crate) units: BTreeMap<String, CompiledUnit>,
    /// Where each unit's shading function is: (file, item index).
    locs: BTreeMap<String, (SourceFile, u32)>,
    /// Each unit's parameter defaults by name (folded constants, flattened).
    defaults: BTreeMap<String, BTreeMap<String, Vec<f64>>>,
    /// What compiling cost: the shading functions and the functions they call.
    pub(crate) stats: Stats,
}

/// "a" or "an" before a shader kind's name.
fn article(kind: ShadingKind) -> &'static str {
    if kind.as_str().starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    }
}

/// E0733: `sref` names a shader of kind `found` (`None`: a plain function)
/// where one of kind `wanted` is.
fn wrong_kind(sref: &ShaderRef, found: Option<ShadingKind>, wanted: ShadingKind) -> Diagnostic {
    Diagnostic::error(
        codes::WRONG_KIND,
        format!(
            "`{}` is {}, not {} {} shader",
            sref.name,
            found.map_or("a plain function".to_string(), |k| format!(
                "{} {} shader",
                article(k),
                k.as_str()
            )),
            article(wanted),
            wanted.as_str()
        ),
    )
    .at_with(
        sref.name_span.clone(),
        format!(
            "{} {} shader is wanted here",
            article(wanted),
            wanted.as_str()
        ),
    )
    .with_help(format!(
        "name {} {} shader here",
        article(wanted),
        wanted.as_str()
    ))
}

/// The names among `candidates` close to `name` (a misspelling, by
/// [`pfman_diag::suggest`]'s rule), closest first, then by name, each once.
fn close_names<'c>(name: &str, candidates: impl IntoIterator<Item = &'c str>) -> Vec<&'c str> {
    let mut sorted: Vec<&str> = candidates.into_iter().collect();
    sorted.sort_unstable();
    sorted.dedup();
    pfman_diag::suggest::close_names(name, sorted)
}

/// `` `a` ``, `` `a` or `b` ``, `` `a`, `b` or `c` ``.
fn one_of(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
    match quoted.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => quoted.concat(),
    }
}

/// The defaults of function `index` of `file` that fold to constants, by
/// parameter name.
fn defaults_of(db: &Database, file: SourceFile, index: u32) -> BTreeMap<String, Vec<f64>> {
    let Some(sig) = pfman_hir::queries::fn_sig(db, file, index) else {
        return BTreeMap::new();
    };
    let defaults = pfman_hir::queries::param_defaults(db, file, index);
    let mut out = BTreeMap::new();
    for (p, d) in sig.params.iter().zip(defaults) {
        if let Some(v) = d {
            // each number rounded to binary32 first: what a float default holds
            let nums = v.flatten().into_iter().map(|x| f64::from(x as f32));
            out.insert(p.name.clone(), nums.collect());
        }
    }
    out
}

/// The first of `sources` (in search order) that defines a function `name`
/// with a body, and its item index. Only the files whose name index
/// ([`pfman_hir::index::file_index`]) may define it are parsed.
pub(crate) fn binding_file(
    db: &Database,
    sources: &[SourceFile],
    name: &str,
) -> Option<(SourceFile, u32)> {
    sources
        .iter()
        .filter(|&&f| pfman_hir::index::file_index(db, f).may_define(name))
        .find_map(|&f| pfman_codegen::find_function(db, f, name).map(|i| (f, i)))
}

/// The files a scene reads (indices into `sources`, in search order): for each
/// name, the file it binds to ([`binding_file`]), then, until nothing is
/// added, every file that may define a prototype a read file declares (a call
/// of a prototype links to its definition in another file). The other files
/// are indexed, never parsed.
pub(crate) fn files_to_read<'n>(
    db: &Database,
    sources: &[SourceFile],
    names: impl IntoIterator<Item = &'n str>,
) -> Vec<usize> {
    let pos = |f: SourceFile| sources.iter().position(|x| *x == f);
    let mut read: Vec<usize> = names
        .into_iter()
        .filter_map(|n| binding_file(db, sources, n).and_then(|(f, _)| pos(f)))
        .collect();
    let mut done = 0;
    while done < read.len() {
        let f = sources[read[done]];
        done += 1;
        let protos: Vec<String> = pfman_hir::index::file_index(db, f)
            .prototypes()
            .map(str::to_string)
            .collect();
        for p in protos {
            for (i, &g) in sources.iter().enumerate() {
                if !read.contains(&i) && pfman_hir::index::file_index(db, g).may_define(&p) {
                    read.push(i);
                }
            }
        }
    }
    read.sort_unstable();
    read.dedup();
    read
}

impl<'a> Binder<'a> {
    /// A binder over `program` (the files read, [`files_to_read`]) among all
    /// `sources` (searched by name through the index); the program's files are
    /// added to `files`, so diagnostics in them render.
    pub(crate) fn new(
        db: &'a Database,
        program: Program,
        sources: &'a [SourceFile],
        shaders: &'a ShaderSources,
        files: &mut Files,
    ) -> Binder<'a> {
        let mut ids = Vec::new();
        for (&sf, (p, t)) in sources.iter().zip(&shaders.sources) {
            if program.files(db).contains(&sf) {
                ids.push((sf, files.add(p.clone(), t.clone())));
            }
        }
        Binder {
            db,
            program,
            sources,
            shaders,
            ids,
            units: BTreeMap::new(),
            locs: BTreeMap::new(),
            defaults: BTreeMap::new(),
            stats: Stats::default(),
        }
    }

    /// The id of a program file in the registry.
    pub(crate) fn file_id(&self, f: SourceFile) -> Option<FileId> {
        self.ids.iter().find(|x| x.0 == f).map(|x| x.1)
    }

    /// A diagnostic of a shader file, located in the files registered so far.
    pub(crate) fn diagnostic(&self, d: &pfman_hir::checks::FileDiagnostic) -> Diagnostic {
        let ids = &self.ids;
        let id_of = |f: SourceFile| ids.iter().find(|x| x.0 == f).map(|x| x.1);
        d.to_diagnostic(self.db, &id_of)
    }

    /// W0737 for each item of the files read that has errors but is outside
    /// what the bound shaders reach (their functions, the prototypes they
    /// call, the typedefs and constants those name): the errors did not stop
    /// the render, and the user should hear of them.
    pub(crate) fn unused_errors(&self) -> Vec<Diagnostic> {
        let mut reached = Vec::new();
        for &(file, index) in self.locs.values() {
            reached.extend(pfman_codegen::reach(self.db, self.program, file, index).items());
        }
        unused_with_errors(
            self.db,
            self.program,
            &reached,
            &|f| self.file_id(f),
            "this scene",
        )
    }

    /// A note naming the searched files with syntax errors: a shader whose header
    /// does not parse is not found by name, and the user should hear why.
    fn unparsable_note(&self) -> Option<String> {
        let broken: Vec<String> = self
            .sources
            .iter()
            .zip(&self.shaders.sources)
            .filter(|(f, _)| !pfman_hir::queries::parse(self.db, **f).errors().is_empty())
            .map(|(_, (p, _))| p.clone())
            .collect();
        (!broken.is_empty()).then(|| {
            format!(
                "{} searched {} syntax errors, so a shader in {} may not be recognized: {} (run `pfman check` on {})",
                if broken.len() == 1 { "a file" } else { "files" },
                if broken.len() == 1 { "has" } else { "have" },
                if broken.len() == 1 { "it" } else { "them" },
                broken.join(", "),
                if broken.len() == 1 { "it" } else { "them" },
            )
        })
    }

    /// E0730: no shading function `sref` names among the sources: where it
    /// looked, a close name of the wanted kind (or the shaders of that kind
    /// there are), and the searched files that do not parse.
    fn not_found(&self, sref: &ShaderRef, kind: ShadingKind) -> Diagnostic {
        let mut d = Diagnostic::error(
            codes::UNKNOWN_SHADER,
            format!(
                "no {} shader named `{}`: looked in {}",
                kind.as_str(),
                sref.name,
                if self.shaders.places.is_empty() {
                    "no files".to_string()
                } else {
                    self.shaders.places.join(", ")
                }
            ),
        )
        .at_with(sref.name_span.clone(), "named here");
        let search = "put the shader's .pf file in a folder of the scene's shader search path (Option \"searchpath\" \"shader\")";
        // every searched file's names (the index: no file is parsed for this)
        let mut names: Vec<String> = self
            .sources
            .iter()
            .flat_map(|&f| pfman_hir::index::file_index(self.db, f).functions.iter())
            .filter(|f| f.has_body && f.kind == Some(kind))
            .map(|f| f.name.clone())
            .collect();
        names.sort();
        names.dedup();
        let close = close_names(&sref.name, names.iter().map(String::as_str));
        d = if close.is_empty() {
            if !names.is_empty() {
                d = d.with_note(format!(
                    "the {} shaders found: {}",
                    kind.as_str(),
                    names.join(", ")
                ));
            }
            d.with_help(search)
        } else {
            d.with_help(format!("did you mean {}?", one_of(&close)))
                .with_note(format!("or {search}"))
        };
        if let Some(note) = self.unparsable_note() {
            d = d.with_note(note);
        }
        d
    }

    fn unit(
        &mut self,
        sref: &ShaderRef,
        kind: ShadingKind,
    ) -> Result<&CompiledUnit, Vec<Diagnostic>> {
        if !self.units.contains_key(&sref.name) {
            let found = binding_file(self.db, self.sources, &sref.name)
                .filter(|(f, _)| self.program.files(self.db).contains(f));
            let Some((file, index)) = found else {
                return Err(vec![self.not_found(sref, kind)]);
            };
            let unit = pfman_codegen::compile_shader(self.db, self.program, file, index).map_err(
                |ds| {
                    let ids = &self.ids;
                    let id_of = |f: SourceFile| ids.iter().find(|x| x.0 == f).map(|x| x.1);
                    ds.iter()
                        .map(|d| d.to_diagnostic(self.db, &id_of))
                        .collect::<Vec<_>>()
                },
            )?;
            self.stats.shaders_compiled.push(sref.name.clone());
            self.stats.functions_compiled += unit.functions().len();
            for (name, _) in unit.functions() {
                if !self.stats.functions.contains(&name) {
                    self.stats.functions.push(name);
                }
            }
            self.units.insert(sref.name.clone(), unit);
            self.locs.insert(sref.name.clone(), (file, index));
            self.defaults
                .insert(sref.name.clone(), defaults_of(self.db, file, index));
        }
        let unit = self.units.get(&sref.name).ok_or_else(Vec::new)?;
        if unit.kind != Some(kind) {
            return Err(vec![wrong_kind(sref, unit.kind, kind)]);
        }
        Ok(unit)
    }

    /// A surface's uniform values (as [`Binder::bind`], then a `constant`
    /// primitive variable of a parameter's name overrides the list, and so does
    /// a `uniform` one on a primitive of one face) and its varying parameters:
    /// each other primitive variable naming a parameter, which must be
    /// `varying` in the shader (E0734 otherwise).
    pub(crate) fn bind_surface(
        &mut self,
        sref: &ShaderRef,
        to_eye: &Matrix,
        prim: &pfman_scene::Primitive,
    ) -> Result<(UniformArgs, Vec<VaryingParam>), Vec<Diagnostic>> {
        let mut args = self.bind(sref, ShadingKind::Surface, to_eye)?;
        let unit = self.unit(sref, ShadingKind::Surface)?;
        let params = unit
            .signature()
            .map(|s| s.params.clone())
            .unwrap_or_default();
        let one_face = !matches!(prim.geometry, pfman_scene::Geometry::PointsPolygons { .. });
        let mut varying = Vec::new();
        let mut errors = Vec::new();
        for (pi, p) in params.iter().enumerate().filter(|(_, p)| !p.is_rc) {
            let Some(v) = prim.var(&p.name) else { continue };
            let single = v.class == pfman_scene::Class::Constant
                || (v.class == pfman_scene::Class::Uniform && one_face);
            if single {
                let value = if v.class == pfman_scene::Class::Constant {
                    v.param.numbers()
                } else {
                    v.element(0)
                };
                if let Some(n) = value {
                    args.insert(p.name.clone(), transform(&p.attrs, n, to_eye));
                }
                continue;
            }
            let want = p.ty.element_count() as usize;
            if p.qual == pfman_hir::ty::Qual::Uniform {
                errors.push(self.must_be_uniform(sref, pi, v));
                continue;
            }
            if v.components != want {
                errors.push(
                    Diagnostic::error(
                        codes::BAD_VALUE,
                        format!(
                            "parameter `{}` of `{}` is a {} ({want} number{}), but each of this {} variable's values has {}",
                            p.name,
                            sref.name,
                            p.ty,
                            if want == 1 { "" } else { "s" },
                            v.class.as_str(),
                            v.components
                        ),
                    )
                    .at_with(v.param.name_span.clone(), "declared here")
                    .with_help(format!("declare it with the parameter's type (e.g. `\"{} {} {}\"`)", v.class.as_str(), p.ty, p.name)),
                );
                continue;
            }
            let Some(base) = pfman_codegen::value::base_of(p.ty.base) else {
                continue;
            };
            varying.push(VaryingParam {
                spec: raster::ParamSpec {
                    name: p.name.clone(),
                    count: want,
                    attrs: p
                        .attrs
                        .iter()
                        .filter(|a| !matches!(a, Attr::Unit))
                        .cloned()
                        .collect(),
                    unit: p.attrs.contains(&Attr::Unit),
                },
                base,
            });
        }
        if errors.is_empty() {
            Ok((args, varying))
        } else {
            Err(errors)
        }
    }

    /// E0734: a primitive variable that varies over the primitive names
    /// parameter `pi` of `sref`'s shader, which is uniform there. Says why: it
    /// is declared `uniform` or without a qualifier (shader parameters default
    /// to uniform), and what the semantic model reports when the parameter is
    /// taken as varying (a use that needs it uniform, `uniform_reason`), if
    /// anything.
    fn must_be_uniform(&self, sref: &ShaderRef, pi: usize, v: &pfman_scene::PrimVar) -> Diagnostic {
        let name = &v.param.name;
        let reason = self.locs.get(&sref.name).and_then(|&(file, index)| {
            pfman_hir::queries::uniform_reason(self.db, file, index, pi as u32).as_ref()
        });
        let written = reason.and_then(|r| r.written);
        let blocked = reason.and_then(|r| r.blocking.clone());
        let declared = match written {
            Some(_) => format!("it is declared `uniform` in `{}`", sref.name),
            None => format!(
                "it is declared without a qualifier in `{}`, and shader parameters are uniform unless declared `varying`",
                sref.name
            ),
        };
        let mut d = Diagnostic::error(
            codes::VARYING_PRIMVAR,
            format!(
                "parameter `{name}` must be uniform in the shader, but this {} primitive variable gives it per {}: {declared}",
                v.class.as_str(),
                match v.class {
                    pfman_scene::Class::Uniform => "face",
                    pfman_scene::Class::FaceVarying => "face corner",
                    _ => "vertex",
                }
            ),
        )
        .at_with(v.param.name_span.clone(), "varies over the primitive");
        d = match blocked {
            Some(why) => d
                .with_note(format!("declared `varying`, the shader would not check: {why}"))
                .with_help("give one value (in the Surface parameter list or as a `constant` variable), or change the shader so the parameter need not be uniform"),
            None => d.with_help(
                "declare it `varying` in the shader to take per-pixel values, or give one value (in the Surface parameter list or as a `constant` variable)",
            ),
        };
        d
    }

    /// The uniform values of a shader instance: the directive's list, each
    /// transformed by its parameter's attributes with `to_eye`.
    pub(crate) fn bind(
        &mut self,
        sref: &ShaderRef,
        kind: ShadingKind,
        to_eye: &Matrix,
    ) -> Result<UniformArgs, Vec<Diagnostic>> {
        let unit = self.unit(sref, kind)?;
        let params = unit
            .signature()
            .map(|s| s.params.clone())
            .unwrap_or_default();
        let mut args = UniformArgs::new();
        let mut errors = Vec::new();
        for given in &sref.params {
            let decl = params.iter().find(|p| p.name == given.name && !p.is_rc);
            let Some(decl) = decl else {
                let names: Vec<&str> = params
                    .iter()
                    .filter(|p| !p.is_rc && rc_param(&p.name).is_none())
                    .map(|p| p.name.as_str())
                    .collect();
                errors.push(
                    Diagnostic::error(
                        codes::UNDECLARED_PARAMETER,
                        format!(
                            "the {} shader `{}` has no parameter `{}` (it declares: {})",
                            kind.as_str(),
                            sref.name,
                            given.name,
                            if names.is_empty() {
                                "none".to_string()
                            } else {
                                names.join(", ")
                            }
                        ),
                    )
                    .at_with(given.name_span.clone(), "not a parameter of the shader")
                    .with_help(
                        match close_names(&given.name, names.iter().copied()).as_slice() {
                            [] => "use one of the declared names, or drop the value".to_string(),
                            close => format!("did you mean {}?", one_of(close)),
                        },
                    ),
                );
                continue;
            };
            let want = decl.ty.element_count() as usize;
            match given.numbers() {
                Some(n) if n.len() == want => {
                    args.insert(decl.name.clone(), transform(&decl.attrs, n, to_eye));
                }
                _ => errors.push(
                    Diagnostic::error(
                        codes::BAD_VALUE,
                        format!(
                            "parameter `{}` of `{}` is a {} ({want} number{}), but the scene gives {}",
                            decl.name,
                            sref.name,
                            decl.ty,
                            if want == 1 { "" } else { "s" },
                            match given.numbers() {
                                Some(n) => format!("{} number{}", n.len(), if n.len() == 1 { "" } else { "s" }),
                                None => "strings".to_string(),
                            }
                        ),
                    )
                    .at_with(given.value_span.clone(), "this value")
                    .with_help(format!("give exactly {want} number{}", if want == 1 { "" } else { "s" })),
                ),
            }
        }
        // defaults are carried to eye space like given values (docs/rendering.md)
        let defaults = self.defaults.get(&sref.name);
        for p in params.iter().filter(|p| !p.is_rc) {
            let moves = p
                .attrs
                .iter()
                .any(|a| !matches!(a, Attr::TransformAsTexture));
            if moves
                && !args.contains_key(&p.name)
                && let Some(d) = defaults.and_then(|d| d.get(&p.name))
            {
                args.insert(p.name.clone(), transform(&p.attrs, d, to_eye));
            }
        }
        if errors.is_empty() {
            Ok(args)
        } else {
            Err(errors)
        }
    }
}

/// Applies a parameter's `transform_as_*` and `unit` attributes to its elements
/// (each 3-vector, or each 4-vector for planes), as `docs/rendering.md` says:
/// the transforms in the order written, then `unit`.
pub(crate) fn transform(attrs: &[Attr], n: &[f64], m: &Matrix) -> Vec<f64> {
    let mut out = n.to_vec();
    let inv_t = m.inverse().map(|i| i.transpose());
    for a in attrs {
        match a {
            Attr::TransformAsPoint | Attr::TransformAsVector | Attr::TransformAsNormal => {
                for ch in out.chunks_exact_mut(3) {
                    let v = [ch[0], ch[1], ch[2]];
                    let r = match a {
                        Attr::TransformAsPoint => m.transform_point(v),
                        Attr::TransformAsVector => m.transform_vector(v),
                        _ => inv_t.map_or(v, |t| t.transform_vector(v)),
                    };
                    ch.copy_from_slice(&r);
                }
            }
            Attr::TransformAsPlane => {
                if let Some(t) = inv_t {
                    for ch in out.chunks_exact_mut(4) {
                        let v = [ch[0], ch[1], ch[2], ch[3]];
                        let mut r = [0.0; 4];
                        for (i, ri) in r.iter_mut().enumerate() {
                            *ri = (0..4).map(|k| t.m[i][k] * v[k]).sum();
                        }
                        ch.copy_from_slice(&r);
                    }
                }
            }
            // `unit` applies last, whatever the order written (below)
            Attr::TransformAsTexture | Attr::Unit => {}
        }
    }
    if attrs.contains(&Attr::Unit) {
        for ch in out.chunks_exact_mut(3) {
            // scaled by the largest component first: no overflow or underflow
            let big = ch.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if big > 0.0 && big.is_finite() {
                let s = [ch[0] / big, ch[1] / big, ch[2] / big];
                let l = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
                for (x, y) in ch.iter_mut().zip(s) {
                    *x = y / l;
                }
            }
        }
    }
    out
}

/// W0737 for each item of `program` that has errors but is outside `reached`
/// (and what that depends on): errors that did not stop `user` ("this scene",
/// "`f`"), of which the user should still hear. `file_id` locates a file; items
/// of files it does not know are left out.
pub fn unused_with_errors(
    db: &Database,
    program: Program,
    reached: &[pfman_hir::item_tree::ItemLoc],
    file_id: &dyn Fn(SourceFile) -> Option<FileId>,
    user: &str,
) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    for u in pfman_hir::checks::unreached_errors(db, program, reached) {
        let Some(first) = u.errors.first() else {
            continue;
        };
        let Some(id) = file_id(u.file) else {
            continue;
        };
        let path = u.file.path(db);
        let span = |r: &pfman_hir::checks::FileDiagnostic| {
            Span::new(id, usize::from(r.range.start())..usize::from(r.range.end()))
        };
        let more = match u.errors.len() {
            1 => String::new(),
            n => format!(" (and {} more)", n - 1),
        };
        let d = match &u.item {
            Some((index, name)) => {
                let at = pfman_hir::queries::ast_id_map(db, u.file)
                    .items
                    .get(*index as usize)
                    .map_or(first.range, |s| s.name.unwrap_or(s.node));
                let at = Span::new(id, usize::from(at.start())..usize::from(at.end()));
                Diagnostic::warning(
                        codes::UNUSED_WITH_ERRORS,
                        format!("`{name}` has errors and is not used by {user}"),
                    )
                    .at_with(at, format!("not used by {user}"))
                    .with_label(
                        span(first),
                        format!("{}: {}{more}", first.code, first.message),
                    )
                    .with_help(format!(
                        "{user} goes on without `{name}`; `pfman check {path}` lists its errors, which stop whatever uses it"
                    ))
            }
            None => Diagnostic::warning(
                codes::UNUSED_WITH_ERRORS,
                format!("`{path}` has errors outside what {user} uses"),
            )
            .at_with(
                span(first),
                format!("{}: {}{more}", first.code, first.message),
            )
            .with_help(format!(
                "{user} goes on; `pfman check {path}` lists the errors"
            )),
        };
        out.push(d);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{close_names, one_of};

    #[test]
    fn close_names_are_misspellings_closest_first() {
        let params = ["Ka", "Kd", "roughness"];
        assert_eq!(close_names("Kdd", params), ["Kd"]);
        assert_eq!(close_names("Kx", params), ["Ka", "Kd"]);
        assert_eq!(close_names("ROUGHNES", params), ["roughness"]);
        assert!(close_names("shiny", ["constant", "matte", "metal", "plastic"]).is_empty());
        assert_eq!(close_names("platsic", ["metal", "plastic"]), ["plastic"]);
    }

    #[test]
    fn one_of_joins_with_or() {
        assert_eq!(one_of(&["a"]), "`a`");
        assert_eq!(one_of(&["a", "b"]), "`a` or `b`");
        assert_eq!(one_of(&["a", "b", "c"]), "`a`, `b` or `c`");
    }
}
