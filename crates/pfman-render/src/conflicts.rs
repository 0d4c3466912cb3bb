//! Which file a scene's shader name binds to, when more than one could: two user
//! files (beside the scene, or on its search path) that define the same shading
//! function are E0735, naming both; a user file that shadows a standard shader is
//! allowed, with note N0736 saying so.

use std::collections::BTreeSet;

use pfman_diag::{Diagnostic, Files, Severity, Span};
use pfman_hir::Database;
use pfman_hir::sources::ShaderSources;
use pfman_scene::{Scene, ShaderRef};

use crate::codes;

/// Every shader reference of the scene (imager, surfaces, lights), in order.
fn references(scene: &Scene) -> impl Iterator<Item = &ShaderRef> {
    scene
        .imager
        .iter()
        .chain(&scene.surfaces)
        .chain(scene.lights.iter().map(|l| &l.shader))
}

/// For each shader name the scene uses (at its first reference): an E0735 error
/// when two or more user files of `shaders` define a shading function of that
/// name, a note N0736 when one user file does and a standard shader of that name
/// is shadowed by it. The files the diagnostics point into are added to `files`.
pub fn shader_conflicts(
    scene: &Scene,
    shaders: &ShaderSources,
    files: &mut Files,
) -> Vec<Diagnostic> {
    let db = Database::new();
    let sources = shaders.source_files(&db);
    conflicts_in(&db, &sources, scene, shaders, files)
}

/// [`shader_conflicts`] over `shaders`' sources already in `db` (`sources`,
/// in their order), so that a render indexes each file once.
pub(crate) fn conflicts_in(
    db: &Database,
    sources: &[pfman_hir::SourceFile],
    scene: &Scene,
    shaders: &ShaderSources,
    files: &mut Files,
) -> Vec<Diagnostic> {
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for sref in references(scene) {
        if !seen.insert(sref.name.as_str()) {
            continue;
        }
        let defs = shaders.definitions(db, sources, &sref.name);
        let (builtin, user): (Vec<_>, Vec<_>) =
            defs.iter().partition(|d| shaders.is_builtin(d.source));
        let path = |i: usize| shaders.sources[i].0.as_str();
        if user.len() >= 2 {
            let names: Vec<String> = user
                .iter()
                .map(|d| format!("`{}`", path(d.source)))
                .collect();
            let mut d = Diagnostic::error(
                codes::DUPLICATE_SHADER,
                format!(
                    "the shader `{}` is defined in {} files: {}",
                    sref.name,
                    user.len(),
                    names.join(" and ")
                ),
            )
            .at_with(sref.name_span.clone(), "which one is meant?");
            // one label per definition, in the files as they are on disk
            let mut added = Vec::new();
            for def in &user {
                let id = match added.iter().find(|(s, _)| *s == def.source) {
                    Some((_, id)) => *id,
                    None => {
                        let (p, t) = &shaders.sources[def.source];
                        let id = files.add(p.clone(), t.clone());
                        added.push((def.source, id));
                        id
                    }
                };
                d = d.with_label(Span::new(id, def.name_range.clone()), "defined here");
            }
            out.push(d.with_help(
                "scenes bind shaders by name: rename or remove one of the definitions, or move one file out of the scene's shader folders",
            ));
        } else if let (Some(mine), Some(standard)) = (user.first(), builtin.first()) {
            out.push(
                Diagnostic::new(
                    Severity::Note,
                    codes::SHADOWS_STANDARD,
                    format!(
                        "the shader `{}` is `{}`, which shadows the standard shader in `{}`",
                        sref.name,
                        path(mine.source),
                        path(standard.source)
                    ),
                )
                .at_with(sref.name_span.clone(), "binds to the user's file"),
            );
        }
    }
    out
}
