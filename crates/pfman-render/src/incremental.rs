//! Rendering again after an edit, re-running only the regions whose inputs
//! changed ([`Incremental`]).
//!
//! A region's result (its filtered pixels after the imager, its figures, the
//! debug pixel's trace) is a pure function of what the simulator is given for
//! it: the machine, the region's bounds and sample passes, the rasterizer's
//! scratch, and, per primitive whose raster bounds touch it (in scene order),
//! the rasterization instructions of every sample pass (which hold the
//! geometry, the camera and the G-buffer fields written) and the stream its
//! instance runs there (with its read-back fields); then the imager's stream.
//! The memo keys each region by a 128-bit fingerprint of each of those parts
//! (two independently keyed SipHash digests of their exact `Debug` text, which
//! keeps every bit of an immediate, −0 included), and reuses the last result
//! when every part is unchanged. Planning (binding, emitting) runs again on
//! each render: it is what turns an edit into changed streams; it runs on a
//! salsa database kept across renders, so parsing, checking and compiling
//! re-run only for the shader files that changed.
//!
//! Why a memo and not a salsa query: the streams come out of the host
//! programs (`CompiledUnit::emit_with`) and the scene, neither of which is a
//! salsa input (`pfman-hir`'s database holds the shader texts), and a
//! region's result (sums in `f64`, figures) is not a value salsa can compare;
//! keyed by the content of everything a region reads, the memo re-runs
//! exactly what a query over those inputs would.

use std::collections::HashMap;
use std::hash::{BuildHasher, Hasher, RandomState};

use pfman_diag::{Diagnostic, Files};
use pfman_hir::sources::ShaderSources;
use pfman_scene::Scene;
use pfman_sim::Preset;

use crate::plan::{Instance, Plan};
use crate::{RenderOptions, RenderOutput, Stats, raster};

/// Why a region's result was reused.
pub const UNCHANGED: &str = "unchanged since the last render";

/// A renderer that keeps each region's last result and re-runs only the
/// regions whose inputs changed: the image and the figures (but
/// `host_seconds` and the reuse figures) are those of a fresh [`crate::render`].
/// `pfman simulate --watch` feeds it each edit.
#[derive(Default)]
pub struct Incremental {
    pub(crate) memo: Memo,
    /// The shader sources' salsa database, kept: a render after a scene edit
    /// parses, checks and compiles nothing again.
    store: crate::plan::SourceStore,
}

impl Incremental {
    /// A renderer with nothing kept: its first render runs every region.
    pub fn new() -> Incremental {
        Incremental::default()
    }

    /// Renders `scene` as [`crate::render_with`] does, reusing the result of
    /// each region whose inputs are those of the last render
    /// ([`Stats::regions_reused`], [`Stats::region_reuse`] say which ran again
    /// and why).
    pub fn render(
        &mut self,
        scene: &Scene,
        shaders: &ShaderSources,
        preset: &Preset,
        files: &mut Files,
        options: &RenderOptions,
    ) -> Result<RenderOutput, Vec<Diagnostic>> {
        let plan = crate::plan::plan_in(
            scene,
            shaders,
            preset,
            files,
            crate::plan_options(options),
            &mut self.store,
        )?;
        crate::execute::execute_reusing(&plan, options, Some(&mut self.memo))
    }

    /// Forgets every kept result and the database: the next render parses,
    /// compiles and runs everything.
    pub fn forget(&mut self) {
        self.memo.kept.clear();
        self.store = crate::plan::SourceStore::default();
    }
}

/// The kept results, by region index, and the hashers' keys.
#[derive(Default)]
pub(crate) struct Memo {
    pub(crate) kept: HashMap<usize, (RegionKey, RegionDone)>,
    keys: (RandomState, RandomState),
}

/// One region's result: its pixels (row-major in the region), figures and
/// debug trace.
pub(crate) type RegionDone = (Vec<[f64; 3]>, Stats, Vec<String>);

/// What a region's result depends on, fingerprinted part by part (so that a
/// change can be explained).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct RegionKey {
    /// The machine, bounds, sample passes, raster scratch and debug pixel.
    globals: u128,
    /// Per primitive touching the region, in scene order.
    prims: Vec<PrimKey>,
    /// The imager's stream (0: none).
    imager: u128,
}

#[derive(Clone, Debug, PartialEq, Eq)]
struct PrimKey {
    index: usize,
    /// Its rasterization instructions, every sample pass.
    raster: u128,
    /// The stream its instance runs here, with its read-back fields.
    stream: u128,
    shader: String,
}

impl Memo {
    /// A 128-bit fingerprint of what `write` writes.
    fn fingerprint(&self, write: impl FnOnce(&mut dyn std::fmt::Write)) -> u128 {
        struct Two(std::hash::DefaultHasher, std::hash::DefaultHasher);
        impl std::fmt::Write for Two {
            fn write_str(&mut self, s: &str) -> std::fmt::Result {
                self.0.write(s.as_bytes());
                self.1.write(s.as_bytes());
                Ok(())
            }
        }
        let mut two = Two(self.keys.0.build_hasher(), self.keys.1.build_hasher());
        write(&mut two);
        (u128::from(two.0.finish()) << 64) | u128::from(two.1.finish())
    }

    /// Each instance's streams fingerprinted once: the main one and each
    /// variant's.
    pub(crate) fn instance_prints(&self, plan: &Plan<'_>) -> Vec<Option<(u128, Vec<u128>)>> {
        let print = |s: &pfman_sim::Stream, lc: &[(usize, usize)], inst: &Instance| {
            self.fingerprint(|w| {
                let _ = write!(w, "{:?}|{lc:?}|{:?}|{:?}|", inst.ci, inst.oi, inst.shader);
                for i in &s.instrs {
                    let _ = write!(w, "{i:?};");
                }
            })
        };
        plan.instances
            .iter()
            .map(|inst| {
                inst.as_ref().map(|inst| {
                    (
                        print(&inst.emitted, &inst.light_code, inst),
                        inst.variants
                            .iter()
                            .map(|v| print(&v.emitted, &v.light_code, inst))
                            .collect(),
                    )
                })
            })
            .collect()
    }

    /// The key of region `r`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn key(
        &self,
        plan: &Plan<'_>,
        prints: &[Option<(u128, Vec<u128>)>],
        prepared: &[raster::Prepared],
        r: usize,
        bounds: [u32; 4],
        touching: &[usize],
        samples: (u32, u32),
        debug: Option<(u32, u32)>,
    ) -> RegionKey {
        let cam = &plan.scene.camera;
        let globals = self.fingerprint(|w| {
            let _ = write!(
                w,
                "{:?}|{bounds:?}|{samples:?}|{:?}|{debug:?}",
                plan.preset, plan.fields
            );
        });
        let em = crate::execute::emitter(&plan.fields, plan.preset, cam, bounds[0], bounds[1]);
        let none = raster::Target::default();
        let (sx, sy) = samples;
        let prims = touching
            .iter()
            .filter_map(|&k| prepared.get(k))
            .map(|p| {
                let inst = plan.instances.get(p.index).and_then(Option::as_ref);
                let target = inst.map_or(&none, |i| i.target_for(r));
                let raster = self.fingerprint(|w| {
                    for b in 0..sy {
                        for a in 0..sx {
                            let off = crate::execute::sample_offset(a, b, samples);
                            for i in em.primitive(p, cam, off, target) {
                                let _ = write!(w, "{i:?};");
                            }
                            let _ = write!(w, "|");
                        }
                    }
                });
                let stream = match (inst, prints.get(p.index).and_then(Option::as_ref)) {
                    (Some(inst), Some((main, variants))) => inst
                        .by_region
                        .get(&r)
                        .and_then(|&v| variants.get(v))
                        .copied()
                        .unwrap_or(*main),
                    _ => 0,
                };
                PrimKey {
                    index: p.index,
                    raster,
                    stream,
                    shader: inst.map_or_else(String::new, |i| i.shader.clone()),
                }
            })
            .collect();
        let imager = plan.imager.as_ref().map_or(0, |s| {
            self.fingerprint(|w| {
                for i in &s.instrs {
                    let _ = write!(w, "{i:?};");
                }
            })
        });
        RegionKey {
            globals,
            prims,
            imager,
        }
    }
}

/// Why region `new` must run again given its last key (`None`: nothing kept),
/// or `None` when its result can be reused.
pub(crate) fn why(old: Option<&RegionKey>, new: &RegionKey) -> Option<String> {
    let Some(old) = old else {
        return Some("not rendered before".to_string());
    };
    if old == new {
        return None;
    }
    if old.globals != new.globals {
        return Some("the machine, the image size or the sampling changed".to_string());
    }
    let mut parts = Vec::new();
    let old_ids: Vec<usize> = old.prims.iter().map(|p| p.index).collect();
    let new_ids: Vec<usize> = new.prims.iter().map(|p| p.index).collect();
    if old_ids != new_ids {
        parts.push("the primitives that may cover it changed".to_string());
    } else {
        for (o, n) in old.prims.iter().zip(&new.prims) {
            let mut what = Vec::new();
            if o.raster != n.raster {
                what.push("its rasterization (geometry, camera or G-buffer fields)");
            }
            if o.stream != n.stream || o.shader != n.shader {
                what.push("its stream");
            }
            if !what.is_empty() {
                parts.push(format!(
                    "primitive {} (`{}`): {} changed",
                    n.index,
                    n.shader,
                    what.join(" and ")
                ));
            }
        }
    }
    if old.imager != new.imager {
        parts.push("the imager's stream changed".to_string());
    }
    Some(parts.join("; "))
}
