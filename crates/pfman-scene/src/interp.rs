//! Runs the directives the way a RenderMan renderer does: the transformation
//! stack, the attribute stack, the options, and the world's primitives and lights.

use std::ops::Range;

use pfman_diag::{Diagnostic, FileId, Span};

use crate::codes;
use crate::group::{Arg, Directive, Items};
use crate::math::Matrix;
use crate::model::*;

/// Every directive this subset knows (for "did you mean").
pub const DIRECTIVES: &[&str] = &[
    "AttributeBegin",
    "AttributeEnd",
    "Color",
    "ConcatTransform",
    "Exposure",
    "Format",
    "Identity",
    "Imager",
    "LightSource",
    "Opacity",
    "Option",
    "PixelSamples",
    "PointsPolygons",
    "Polygon",
    "Projection",
    "Rotate",
    "Scale",
    "ScreenWindow",
    "Sphere",
    "Surface",
    "TransformBegin",
    "TransformEnd",
    "Translate",
    "WorldBegin",
    "WorldEnd",
];

/// Largest `Format` resolution accepted (per side).
pub const MAX_RESOLUTION: u32 = 16384;
/// Largest `PixelSamples` accepted (per axis).
pub const MAX_PIXEL_SAMPLES: u32 = 64;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Block {
    World,
    Attribute,
    Transform,
}

impl Block {
    fn begin(self) -> &'static str {
        match self {
            Block::World => "WorldBegin",
            Block::Attribute => "AttributeBegin",
            Block::Transform => "TransformBegin",
        }
    }
    fn end(self) -> &'static str {
        match self {
            Block::World => "WorldEnd",
            Block::Attribute => "AttributeEnd",
            Block::Transform => "TransformEnd",
        }
    }
}

/// An open `WorldBegin`/`AttributeBegin`/`TransformBegin` block: where it began,
/// and the transform (and, for world and attribute blocks, the attributes) its
/// end restores.
struct SavedState {
    block: Block,
    begin: Range<usize>,
    ctm: Matrix,
    attrs: Option<Attributes>,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum WorldState {
    Before,
    Inside,
    After,
}

struct State {
    file: FileId,
    diags: Vec<Diagnostic>,
    ctm: Matrix,
    attrs: Attributes,
    stack: Vec<SavedState>,
    world: WorldState,
    world_span: Option<Range<usize>>,
    camera: Camera,
    shader_path: Vec<SearchDir>,
    imager: Option<ShaderRef>,
    surfaces: Vec<ShaderRef>,
    lights: Vec<Light>,
    primitives: Vec<Primitive>,
}

/// Interprets the directives of one file (of `len` bytes).
pub fn run(directives: &[Directive], file: FileId, len: usize) -> (Scene, Vec<Diagnostic>) {
    let mut s = State {
        file,
        diags: Vec::new(),
        ctm: Matrix::IDENTITY,
        attrs: Attributes::default(),
        stack: Vec::new(),
        world: WorldState::Before,
        world_span: None,
        camera: Camera::default(),
        shader_path: Vec::new(),
        imager: None,
        surfaces: Vec::new(),
        lights: Vec::new(),
        primitives: Vec::new(),
    };
    for d in directives {
        s.directive(d);
    }
    for f in std::mem::take(&mut s.stack) {
        let d = Diagnostic::error(
            codes::UNBALANCED_BLOCK,
            format!("`{}` is never closed", f.block.begin()),
        )
        .at_with(s.span(f.begin.clone()), "opened here")
        .with_note(format!("the file ends before its `{}`", f.block.end()))
        .with_help(format!(
            "add `{}` where the block should end",
            f.block.end()
        ));
        s.diags.push(d);
    }
    if s.world_span.is_none() {
        s.diags.push(
            Diagnostic::error(codes::OUTSIDE_WORLD, "the scene has no `WorldBegin`")
                .at_with(s.span(len..len), "the file ends here")
                .with_help("put the scene's lights and primitives between `WorldBegin` and `WorldEnd`, after the camera"),
        );
    }
    let scene = Scene {
        file,
        base_dir: None,
        camera: s.camera,
        shader_path: s.shader_path,
        imager: s.imager,
        surfaces: s.surfaces,
        lights: s.lights,
        primitives: s.primitives,
        world_span: Span::new(file, s.world_span.unwrap_or(len..len)),
    };
    (scene, s.diags)
}

/// The nearest of `candidates` to `name`, if it is near enough to be a typo
/// ([`pfman_diag::suggest`]'s rule).
pub fn nearest<'a>(name: &str, candidates: &[&'a str]) -> Option<&'a str> {
    pfman_diag::suggest::nearest(name, candidates.iter().copied())
}

fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// Standard primitive variables: type, per-element components, default class.
fn standard_var(name: &str) -> Option<(ParamType, usize, Class)> {
    Some(match name {
        "P" => (ParamType::Point, 3, Class::Vertex),
        "N" => (ParamType::Normal, 3, Class::Varying),
        "Cs" => (ParamType::Color, 3, Class::Varying),
        "Os" => (ParamType::Color, 3, Class::Varying),
        "st" => (ParamType::Float, 2, Class::Varying),
        "s" | "t" => (ParamType::Float, 1, Class::Varying),
        _ => return None,
    })
}

const TYPES: &str = "float, integer, string, color, point, vector, normal, hpoint, matrix";

impl State {
    fn span(&self, r: Range<usize>) -> Span {
        Span::new(self.file, r)
    }

    fn err(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    fn directive(&mut self, d: &Directive) {
        let name = d.name.as_str();
        match name {
            "WorldBegin" => return self.world_begin(d),
            "WorldEnd" => return self.block_end(d, Block::World),
            "AttributeBegin" => return self.block_begin(d, Block::Attribute),
            "AttributeEnd" => return self.block_end(d, Block::Attribute),
            "TransformBegin" => return self.block_begin(d, Block::Transform),
            "TransformEnd" => return self.block_end(d, Block::Transform),
            _ => {}
        }
        if !DIRECTIVES.contains(&name) {
            let mut diag = Diagnostic::error(
                codes::UNKNOWN_DIRECTIVE,
                format!("unknown directive `{name}`"),
            )
            .at_with(
                self.span(d.name_range.clone()),
                "not a directive of this RIB subset",
            );
            diag = match nearest(name, DIRECTIVES) {
                Some(n) => diag.with_help(format!("did you mean `{n}`?")),
                None => {
                    diag.with_help("docs/scene-format.md lists the directives this subset reads")
                }
            };
            return self.err(diag);
        }
        if d.broken {
            return;
        }
        let options = [
            "Format",
            "PixelSamples",
            "Projection",
            "ScreenWindow",
            "Exposure",
            "Imager",
            "Option",
        ];
        if options.contains(&name) && self.world != WorldState::Before {
            let mut diag = Diagnostic::error(
                codes::OPTION_INSIDE_WORLD,
                format!(
                    "`{name}` sets up the camera or the frame, so it must come before `WorldBegin`"
                ),
            )
            .at_with(self.span(d.name_range.clone()), "too late here");
            if let Some(w) = self.world_span.clone() {
                diag = diag.with_label(self.span(w), "the world began here");
            }
            return self.err(diag.with_help(format!("move `{name}` before `WorldBegin`")));
        }
        let geometry_or_light = ["Sphere", "Polygon", "PointsPolygons", "LightSource"];
        if geometry_or_light.contains(&name) && self.world != WorldState::Inside {
            let what = if name == "LightSource" {
                "a light"
            } else {
                "a primitive"
            };
            let (why, help) = if self.world == WorldState::Before {
                ("before `WorldBegin`", "move it after `WorldBegin`")
            } else {
                ("after `WorldEnd`", "move it before `WorldEnd`")
            };
            return self.err(
                Diagnostic::error(codes::OUTSIDE_WORLD, format!("`{name}` is {what} {why}"))
                    .at_with(self.span(d.name_range.clone()), "outside the world")
                    .with_note("lights and primitives belong between `WorldBegin` and `WorldEnd`")
                    .with_help(help),
            );
        }
        match name {
            "Format" => self.format(d),
            "PixelSamples" => self.pixel_samples(d),
            "Projection" => self.projection(d),
            "ScreenWindow" => {
                if let Some(v) =
                    self.numbers(d, 4, "left right bottom top", "ScreenWindow -1 1 -1 1")
                {
                    if v[0] == v[1] || v[2] == v[3] {
                        self.err(
                            Diagnostic::error(codes::BAD_VALUE, "the screen window is empty")
                                .at_with(self.span(d.range()), "left = right or bottom = top")
                                .with_help("give a window with left ≠ right and bottom ≠ top, e.g. `ScreenWindow -1 1 -1 1`"),
                        );
                    } else {
                        self.camera.screen_window = Some([v[0], v[1], v[2], v[3]]);
                    }
                }
            }
            "Exposure" => {
                if let Some(v) = self.numbers(d, 2, "gain gamma", "Exposure 1 2.2") {
                    if !(v[0] >= 0.0 && v[1] > 0.0) {
                        self.err(
                            Diagnostic::error(codes::BAD_VALUE, format!("`Exposure {} {}`: the gain must be ≥ 0 and the gamma > 0", v[0], v[1]))
                                .at_with(self.span(d.range()), "out of range")
                                .with_help("RenderMan's default is `Exposure 1 1`; a display gamma is typically 2.2"),
                        );
                    } else {
                        self.camera.exposure = Exposure {
                            gain: v[0],
                            gamma: v[1],
                        };
                    }
                }
            }
            "Imager" => {
                if let Some(sh) = self.shader(d) {
                    self.imager = Some(sh);
                }
            }
            "Option" => self.option(d),
            "Identity" => {
                let ok = self.numbers(d, 0, "", "Identity").is_some();
                if ok {
                    self.ctm = Matrix::IDENTITY;
                }
            }
            "Translate" => {
                if let Some(v) = self.numbers(d, 3, "dx dy dz", "Translate 0 0 5") {
                    self.concat(d, Matrix::translate([v[0], v[1], v[2]]));
                }
            }
            "Scale" => {
                if let Some(v) = self.numbers(d, 3, "sx sy sz", "Scale 2 2 2") {
                    self.concat(d, Matrix::scale([v[0], v[1], v[2]]));
                }
            }
            "Rotate" => {
                if let Some(v) = self.numbers(d, 4, "angle dx dy dz", "Rotate 45 0 1 0") {
                    match Matrix::rotate(v[0], [v[1], v[2], v[3]]) {
                        Some(m) => self.concat(d, m),
                        None => self.err(
                            Diagnostic::error(codes::BAD_VALUE, "the rotation axis is zero")
                                .at_with(self.span(d.range()), "axis (0, 0, 0)")
                                .with_help("give the axis to rotate about, e.g. `Rotate 45 0 1 0` for the y axis"),
                        ),
                    }
                }
            }
            "ConcatTransform" => {
                if let Some(v) = self.numbers(
                    d,
                    16,
                    "a 4×4 matrix, row by row",
                    "ConcatTransform [1 0 0 0  0 1 0 0  0 0 1 0  0 0 5 1]",
                ) {
                    let mut a = [0.0; 16];
                    for (dst, src) in a.iter_mut().zip(&v) {
                        *dst = *src;
                    }
                    self.concat(d, Matrix::from_renderman(a));
                }
            }
            "Color" | "Opacity" => {
                let example = if name == "Color" {
                    "Color 1 0 0"
                } else {
                    "Opacity 1 1 1"
                };
                if let Some(v) = self.numbers(d, 3, "r g b", example) {
                    if name == "Color" {
                        self.attrs.color = [v[0], v[1], v[2]];
                    } else {
                        self.attrs.opacity = [v[0], v[1], v[2]];
                    }
                }
            }
            "Surface" => {
                if let Some(sh) = self.shader(d) {
                    self.attrs.surface = Some(SurfaceId(self.surfaces.len()));
                    self.surfaces.push(sh);
                }
            }
            "LightSource" => self.light(d),
            "Sphere" => self.sphere(d),
            "Polygon" => self.polygon(d),
            "PointsPolygons" => self.points_polygons(d),
            _ => {}
        }
    }

    fn concat(&mut self, d: &Directive, m: Matrix) {
        let r = self.ctm.mul(&m);
        if r.m.iter().flatten().all(|v| v.is_finite()) {
            self.ctm = r;
        } else {
            self.err(
                Diagnostic::error(codes::BAD_VALUE, "the transformation overflows")
                    .at_with(
                        self.span(d.range()),
                        "the current transform is no longer finite",
                    )
                    .with_help("use smaller numbers"),
            );
        }
    }

    fn world_begin(&mut self, d: &Directive) {
        self.no_args(d);
        if let Some(w) = self.world_span.clone() {
            self.err(
                Diagnostic::error(
                    codes::OUTSIDE_WORLD,
                    "a second `WorldBegin`: a scene has one world",
                )
                .at_with(self.span(d.name_range.clone()), "second world")
                .with_label(self.span(w), "the world began here")
                .with_help("put everything in one `WorldBegin` … `WorldEnd` block"),
            );
            // Read on as if the first world went on, so its `WorldEnd` matches.
            self.world = WorldState::Inside;
            self.stack.push(SavedState {
                block: Block::World,
                begin: d.name_range.clone(),
                ctm: self.ctm,
                attrs: Some(self.attrs.clone()),
            });
            self.ctm = Matrix::IDENTITY;
            return;
        }
        if let Some(f) = self.stack.last() {
            let (block, begin) = (f.block, f.begin.clone());
            self.err(
                Diagnostic::error(
                    codes::UNBALANCED_BLOCK,
                    format!("`WorldBegin` inside an open `{}`", block.begin()),
                )
                .at_with(
                    self.span(d.name_range.clone()),
                    "the world must begin at the top level",
                )
                .with_label(self.span(begin), "opened here")
                .with_help(format!(
                    "close the block with `{}` before `WorldBegin`",
                    block.end()
                )),
            );
        }
        self.world_span = Some(d.name_range.clone());
        self.world = WorldState::Inside;
        self.camera.world_to_camera = self.ctm;
        self.stack.push(SavedState {
            block: Block::World,
            begin: d.name_range.clone(),
            ctm: self.ctm,
            attrs: Some(self.attrs.clone()),
        });
        self.ctm = Matrix::IDENTITY;
    }

    fn block_begin(&mut self, d: &Directive, block: Block) {
        self.no_args(d);
        self.stack.push(SavedState {
            block,
            begin: d.name_range.clone(),
            ctm: self.ctm,
            attrs: (block == Block::Attribute).then(|| self.attrs.clone()),
        });
    }

    fn block_end(&mut self, d: &Directive, block: Block) {
        self.no_args(d);
        let Some(pos) = self.stack.iter().rposition(|f| f.block == block) else {
            let mut diag = Diagnostic::error(
                codes::UNBALANCED_BLOCK,
                format!("`{}` without `{}`", block.end(), block.begin()),
            )
            .at_with(self.span(d.name_range.clone()), "nothing to close");
            if let Some(f) = self.stack.last() {
                diag = diag.with_label(
                    self.span(f.begin.clone()),
                    format!("the open block is this `{}`", f.block.begin()),
                );
            }
            return self.err(diag.with_help(format!(
                "remove it, or add `{}` where the block starts",
                block.begin()
            )));
        };
        // Blocks opened inside this one and not closed.
        let inner: Vec<(Block, Range<usize>)> = self
            .stack
            .iter()
            .skip(pos + 1)
            .map(|f| (f.block, f.begin.clone()))
            .collect();
        for (b, begin) in inner.into_iter().rev() {
            self.err(
                Diagnostic::error(
                    codes::UNBALANCED_BLOCK,
                    format!(
                        "`{}` closes a block while `{}` is still open",
                        block.end(),
                        b.begin()
                    ),
                )
                .at_with(
                    self.span(d.name_range.clone()),
                    format!("expected `{}` first", b.end()),
                )
                .with_label(self.span(begin), "this block is still open")
                .with_help(format!(
                    "add `{}` before this `{}`",
                    b.end(),
                    block.end()
                )),
            );
        }
        self.stack.truncate(pos + 1);
        if let Some(f) = self.stack.pop() {
            self.ctm = f.ctm;
            if let Some(a) = f.attrs {
                self.attrs = a;
            }
        }
        if block == Block::World {
            self.world = WorldState::After;
        }
    }

    fn no_args(&mut self, d: &Directive) {
        if let (Some(first), Some(last)) = (d.args.first(), d.args.last()) {
            let r = first.range().start..last.range().end;
            self.err(
                Diagnostic::error(
                    codes::WRONG_ARGUMENTS,
                    format!("`{}` takes no arguments", d.name),
                )
                .at_with(self.span(r), "unexpected")
                .with_help("remove these values"),
            );
        }
    }

    /// Exactly `n` numbers, bare or in arrays, and nothing else.
    fn numbers(&mut self, d: &Directive, n: usize, what: &str, example: &str) -> Option<Vec<f64>> {
        let (v, rest) = self.take_numbers(d, &d.args, n, what, example)?;
        if let (Some(first), Some(last)) = (rest.first(), rest.last()) {
            let extra = rest
                .iter()
                .map(|a| match a {
                    Arg::Array {
                        items: Items::Nums(v),
                        ..
                    } => v.len(),
                    _ => 1,
                })
                .sum::<usize>();
            let r = first.range().start..last.range().end;
            self.err(
                self.count_error(d, n, n + extra, what, example)
                    .at_with(self.span(r), "too many"),
            );
            return None;
        }
        Some(v)
    }

    fn count_error(
        &self,
        d: &Directive,
        n: usize,
        found: usize,
        what: &str,
        example: &str,
    ) -> Diagnostic {
        let takes = if n == 0 {
            "takes no arguments".to_owned()
        } else {
            format!("takes {} ({what})", plural(n, "number", "numbers"))
        };
        Diagnostic::error(
            codes::WRONG_ARGUMENTS,
            format!("`{}` {takes}, found {found}", d.name),
        )
        .at(self.span(d.range()))
        .with_help(format!("write it as `{example}`"))
    }

    /// Takes the first `n` numbers from `args` (bare numbers or whole numeric
    /// arrays); returns them and the arguments after them.
    fn take_numbers<'a>(
        &mut self,
        d: &Directive,
        args: &'a [Arg],
        n: usize,
        what: &str,
        example: &str,
    ) -> Option<(Vec<f64>, &'a [Arg])> {
        let mut out = Vec::new();
        let mut used = 0;
        for a in args {
            if out.len() >= n {
                break;
            }
            match a {
                Arg::Num { value, .. } => out.push(*value),
                Arg::Array {
                    items: Items::Nums(v),
                    range,
                } => {
                    if out.len() + v.len() > n {
                        let found = out.len() + v.len();
                        self.err(
                            self.count_error(d, n, found, what, example)
                                .at_with(self.span(range.clone()), "too many numbers"),
                        );
                        return None;
                    }
                    out.extend(v.iter().map(|x| x.0));
                }
                Arg::Str { range, .. } | Arg::Array { range, .. } => {
                    self.err(
                        Diagnostic::error(
                            codes::WRONG_ARGUMENTS,
                            format!("`{}` expects a number here", d.name),
                        )
                        .at_with(self.span(range.clone()), "not a number")
                        .with_note(format!(
                            "`{}` takes {} ({what}) first",
                            d.name,
                            plural(n, "number", "numbers")
                        ))
                        .with_help(format!("write it as `{example}`")),
                    );
                    return None;
                }
            }
            used += 1;
        }
        if out.len() < n {
            let found = out.len();
            self.err(
                self.count_error(d, n, found, what, example)
                    .at_with(self.span(d.range()), "too few numbers"),
            );
            return None;
        }
        Some((out, args.get(used..).unwrap_or(&[])))
    }

    /// A leading non-empty string argument (a shader, projection or option name).
    fn lead_string(
        &mut self,
        d: &Directive,
        what: &str,
        example: &str,
    ) -> Option<(String, Range<usize>)> {
        match d.args.first() {
            Some(Arg::Str { value, range }) if !value.is_empty() => {
                Some((value.clone(), range.clone()))
            }
            other => {
                let r = other.map_or(d.range(), Arg::range);
                self.err(
                    Diagnostic::error(
                        codes::WRONG_ARGUMENTS,
                        format!("`{}` expects {what} first", d.name),
                    )
                    .at_with(
                        self.span(r),
                        if other.is_some() {
                            "not a non-empty string"
                        } else {
                            "missing"
                        },
                    )
                    .with_help(format!("write it as `{example}`")),
                );
                None
            }
        }
    }

    /// A parameter list: `"name" value` pairs.
    fn params(&mut self, d: &Directive, args: &[Arg]) -> Option<Vec<Param>> {
        let mut out: Vec<Param> = Vec::new();
        let mut ok = true;
        let mut it = args.iter();
        while let Some(a) = it.next() {
            let Arg::Str {
                value: name,
                range: name_range,
            } = a
            else {
                self.err(
                    Diagnostic::error(codes::MALFORMED_PARAMETER, format!("expected a parameter name in `{}`'s parameter list", d.name))
                        .at_with(self.span(a.range()), "a value with no name")
                        .with_help("a parameter list is pairs of a quoted name and a value, as in `\"Kd\" [0.8]`; check the count of the arguments before it"),
                );
                ok = false;
                break;
            };
            let Some(value) = it.next() else {
                self.err(
                    Diagnostic::error(
                        codes::MALFORMED_PARAMETER,
                        format!("parameter \"{name}\" has no value"),
                    )
                    .at_with(self.span(name_range.clone()), "no value follows")
                    .with_help(format!("give it a value, as in `\"{name}\" [1]`")),
                );
                ok = false;
                break;
            };
            let Some(param) = self.param(name, name_range.clone(), value) else {
                ok = false;
                continue;
            };
            if let Some(prev) = out.iter().find(|p| p.name == param.name) {
                let prev_span = prev.name_span.clone();
                self.err(
                    Diagnostic::error(
                        codes::DUPLICATE_PARAMETER,
                        format!("parameter \"{}\" is given twice", param.name),
                    )
                    .at_with(param.name_span.clone(), "again here")
                    .with_label(prev_span, "first here")
                    .with_help("keep one of them"),
                );
                ok = false;
                continue;
            }
            out.push(param);
        }
        ok.then_some(out)
    }

    fn param(&mut self, written: &str, name_range: Range<usize>, value: &Arg) -> Option<Param> {
        let name_span = self.span(name_range);
        let words: Vec<&str> = written.split_whitespace().collect();
        let (decl, name) = match words.split_last() {
            None => {
                self.err(
                    Diagnostic::error(codes::MALFORMED_PARAMETER, "an empty parameter name")
                        .at_with(name_span, "empty")
                        .with_help("name the parameter, as in `\"Kd\" [0.8]`"),
                );
                return None;
            }
            Some((name, [])) => (None, (*name).to_owned()),
            Some((name, decl_words)) => match parse_decl(decl_words) {
                Ok(d) => (Some(d), (*name).to_owned()),
                Err(why) => {
                    self.err(
                        Diagnostic::error(codes::MALFORMED_PARAMETER, format!("malformed declaration \"{written}\""))
                            .at_with(name_span, why)
                            .with_note(format!("a declaration is `[class] type[[n]] name`: the classes are constant, uniform, varying, vertex, facevarying; the types {TYPES}"))
                            .with_help("write it as, e.g., \"uniform float Kd\" or \"varying color Cs\""),
                    );
                    return None;
                }
            },
        };
        let (values, value_span, element_spans) = match value {
            Arg::Num { value, range, .. } => (
                Values::Numbers(vec![*value]),
                range.clone(),
                vec![self.span(range.clone())],
            ),
            Arg::Str { value, range } => (
                Values::Strings(vec![value.clone()]),
                range.clone(),
                vec![self.span(range.clone())],
            ),
            Arg::Array {
                items: Items::Nums(v),
                range,
            } => (
                Values::Numbers(v.iter().map(|x| x.0).collect()),
                range.clone(),
                v.iter().map(|x| self.span(x.2.clone())).collect(),
            ),
            Arg::Array {
                items: Items::Strs(v),
                range,
            } => (
                Values::Strings(v.iter().map(|x| x.0.clone()).collect()),
                range.clone(),
                v.iter().map(|x| self.span(x.1.clone())).collect(),
            ),
        };
        let param = Param {
            name,
            name_span,
            decl,
            values,
            value_span: self.span(value_span),
            element_spans,
        };
        if let Some(decl) = &param.decl {
            let string_ty = decl.ty == ParamType::String;
            let is_strings = matches!(param.values, Values::Strings(_));
            let k = decl.components();
            let bad = if string_ty != is_strings && !param.values.is_empty() {
                Some(format!(
                    "declared {} but given {}",
                    decl.ty.as_str(),
                    if is_strings { "strings" } else { "numbers" }
                ))
            } else if param.values.is_empty() || !param.values.len().is_multiple_of(k) {
                Some(format!(
                    "a {} has {} per value, but {} given",
                    decl_text(decl),
                    plural(k, "number", "numbers"),
                    param.values.len()
                ))
            } else {
                None
            };
            if let Some(why) = bad {
                self.err(
                    Diagnostic::error(
                        codes::MALFORMED_PARAMETER,
                        format!(
                            "the value of \"{}\" does not fit its declaration",
                            param.name
                        ),
                    )
                    .at_with(param.value_span.clone(), why)
                    .with_label(param.name_span.clone(), "declared here")
                    .with_help("give values of the declared type and size, or fix the declaration"),
                );
                return None;
            }
        }
        Some(param)
    }

    fn shader(&mut self, d: &Directive) -> Option<ShaderRef> {
        let (name, name_range) = self.lead_string(
            d,
            "a shader name",
            &format!("{} \"name\" \"param\" [value]", d.name),
        )?;
        let params = self.params(d, d.args.get(1..).unwrap_or(&[]))?;
        Some(ShaderRef {
            name,
            name_span: self.span(name_range),
            span: self.span(d.range()),
            params,
        })
    }

    fn light(&mut self, d: &Directive) {
        let Some((name, name_range)) = self.lead_string(
            d,
            "a light shader name",
            "LightSource \"pointlight\" 1 \"from\" [0 2 0]",
        ) else {
            return;
        };
        let rest = d.args.get(1..).unwrap_or(&[]);
        // An optional handle: a number, or a string when the rest is not pairs.
        let (handle, rest) = match rest.first() {
            Some(Arg::Num { value, .. }) => {
                (Some(format!("{value}")), rest.get(1..).unwrap_or(&[]))
            }
            Some(Arg::Str { value, .. }) if rest.len() % 2 == 1 => {
                (Some(value.clone()), rest.get(1..).unwrap_or(&[]))
            }
            _ => (None, rest),
        };
        let Some(params) = self.params(d, rest) else {
            return;
        };
        let shader = ShaderRef {
            name,
            name_span: self.span(name_range),
            span: self.span(d.range()),
            params,
        };
        self.attrs.lights.push(LightId(self.lights.len()));
        self.lights.push(Light {
            shader,
            handle,
            light_to_world: self.ctm,
        });
    }

    fn format(&mut self, d: &Directive) {
        let Some(v) = self.numbers(
            d,
            3,
            "xresolution yresolution pixelaspectratio",
            "Format 640 480 1",
        ) else {
            return;
        };
        let res_ok = |x: f64| x.fract() == 0.0 && x >= 1.0 && x <= f64::from(MAX_RESOLUTION);
        if !(res_ok(v[0]) && res_ok(v[1])) {
            return self.err(
                Diagnostic::error(codes::BAD_FORMAT, format!("`Format {} {}`: the resolution must be whole numbers from 1 to {MAX_RESOLUTION}", v[0], v[1]))
                    .at_with(self.span(d.range()), "bad resolution")
                    .with_help("write the image size in pixels, e.g. `Format 640 480 1`"),
            );
        }
        if v[2] <= 0.0 {
            return self.err(
                Diagnostic::error(
                    codes::BAD_FORMAT,
                    format!("the pixel aspect ratio {} is not positive", v[2]),
                )
                .at_with(self.span(d.range()), "bad pixel aspect ratio")
                .with_help("use 1 for square pixels"),
            );
        }
        self.camera.width = v[0] as u32;
        self.camera.height = v[1] as u32;
        self.camera.pixel_aspect = v[2];
    }

    fn pixel_samples(&mut self, d: &Directive) {
        let Some(v) = self.numbers(d, 2, "xsamples ysamples", "PixelSamples 2 2") else {
            return;
        };
        let ok = |x: f64| x.fract() == 0.0 && x >= 1.0 && x <= f64::from(MAX_PIXEL_SAMPLES);
        if !(ok(v[0]) && ok(v[1])) {
            return self.err(
                Diagnostic::error(codes::BAD_PIXEL_SAMPLES, format!("`PixelSamples {} {}`: each must be a whole number from 1 to {MAX_PIXEL_SAMPLES}", v[0], v[1]))
                    .at_with(self.span(d.range()), "bad sample counts")
                    .with_help("`PixelSamples 1 1` is one sample per pixel; `PixelSamples 2 2` is four"),
            );
        }
        self.camera.pixel_samples = [v[0] as u32, v[1] as u32];
    }

    fn projection(&mut self, d: &Directive) {
        let Some((name, name_range)) = self.lead_string(
            d,
            "a projection name",
            "Projection \"perspective\" \"fov\" [45]",
        ) else {
            return;
        };
        let Some(params) = self.params(d, d.args.get(1..).unwrap_or(&[])) else {
            return;
        };
        let projection = match name.as_str() {
            "orthographic" => {
                if let Some(p) = params.first() {
                    return self.err(
                        Diagnostic::error(
                            codes::BAD_PROJECTION,
                            format!(
                                "`Projection \"orthographic\"` takes no parameters; found \"{}\"",
                                p.name
                            ),
                        )
                        .at_with(p.name_span.clone(), "not a parameter of this projection")
                        .with_help("remove it"),
                    );
                }
                Projection::Orthographic
            }
            "perspective" => {
                let mut fov = 90.0;
                for p in &params {
                    if p.name != "fov" {
                        return self.err(
                            Diagnostic::error(
                                codes::BAD_PROJECTION,
                                format!(
                                    "`Projection \"perspective\"` takes only \"fov\"; found \"{}\"",
                                    p.name
                                ),
                            )
                            .at_with(p.name_span.clone(), "not a parameter of this projection")
                            .with_help("write `Projection \"perspective\" \"fov\" [45]`"),
                        );
                    }
                    match p.numbers() {
                        Some([f]) if *f > 0.0 && *f < 180.0 => fov = *f,
                        _ => {
                            return self.err(
                                Diagnostic::error(codes::BAD_PROJECTION, "\"fov\" must be one angle in degrees, greater than 0 and less than 180")
                                    .at_with(p.value_span.clone(), "bad field of view")
                                    .with_help("write e.g. `\"fov\" [45]`"),
                            );
                        }
                    }
                }
                Projection::Perspective { fov }
            }
            other => {
                let mut diag = Diagnostic::error(
                    codes::BAD_PROJECTION,
                    format!("unknown projection \"{other}\""),
                )
                .at_with(self.span(name_range), "not a projection")
                .with_note("this subset knows \"perspective\" and \"orthographic\"");
                if let Some(n) = nearest(other, &["perspective", "orthographic"]) {
                    diag = diag.with_help(format!("did you mean \"{n}\"?"));
                } else {
                    diag = diag.with_help("use \"perspective\" or \"orthographic\"");
                }
                return self.err(diag);
            }
        };
        if self.ctm != Matrix::IDENTITY {
            return self.err(
                Diagnostic::error(codes::TRANSFORM_BEFORE_PROJECTION, "a transformation before `Projection`")
                    .at_with(self.span(d.name_range.clone()), "the current transform is not the identity here")
                    .with_note("in RenderMan the transforms before `Projection` act on the screen, which this subset does not support")
                    .with_help("put `Projection` before the camera's `Translate`/`Rotate`/`Scale`"),
            );
        }
        self.camera.projection = projection;
    }

    fn option(&mut self, d: &Directive) {
        let Some((name, name_range)) = self.lead_string(
            d,
            "an option name",
            "Option \"searchpath\" \"shader\" [\"shaders:&\"]",
        ) else {
            return;
        };
        let Some(params) = self.params(d, d.args.get(1..).unwrap_or(&[])) else {
            return;
        };
        if name != "searchpath" {
            return self.err(
                Diagnostic::error(codes::UNKNOWN_OPTION, format!("unknown option \"{name}\""))
                    .at_with(self.span(name_range), "not an option of this subset")
                    .with_help(
                        "the only option is `Option \"searchpath\" \"shader\" [\"dir:dir\"]`",
                    ),
            );
        }
        for p in params {
            if p.name != "shader" {
                self.err(
                    Diagnostic::error(
                        codes::UNKNOWN_OPTION,
                        format!("unknown search path \"{}\"", p.name),
                    )
                    .at_with(p.name_span.clone(), "not a search path of this subset")
                    .with_help(
                        "the only search path is \"shader\", where shader sources are found",
                    ),
                );
                continue;
            }
            let Values::Strings(v) = &p.values else {
                self.err(
                    Diagnostic::error(
                        codes::MALFORMED_PARAMETER,
                        "the shader search path must be a string",
                    )
                    .at_with(p.value_span.clone(), "not a string")
                    .with_help("write `Option \"searchpath\" \"shader\" [\"shaders:&\"]`"),
                );
                continue;
            };
            let span = p.value_span.clone();
            let previous = std::mem::take(&mut self.shader_path);
            let mut next = Vec::new();
            for dir in v.iter().flat_map(|s| s.split(':')) {
                match dir {
                    "" => {}
                    "&" => {
                        if previous.is_empty() {
                            next.push(SearchDir {
                                path: ".".into(),
                                span: span.clone(),
                            });
                        } else {
                            next.extend(previous.iter().cloned());
                        }
                    }
                    d => next.push(SearchDir {
                        path: d.to_owned(),
                        span: span.clone(),
                    }),
                }
            }
            self.shader_path = next;
        }
    }

    fn integers(
        &mut self,
        d: &Directive,
        arg: Option<&Arg>,
        what: &str,
        min: f64,
    ) -> Option<Vec<(usize, Range<usize>)>> {
        let example = "PointsPolygons [3 3] [0 1 2  0 2 3] \"P\" [0 0 0  1 0 0  1 1 0  0 1 0]";
        let items: Vec<(f64, Range<usize>)> = match arg {
            Some(Arg::Array {
                items: Items::Nums(v),
                ..
            }) => v.iter().map(|x| (x.0, x.2.clone())).collect(),
            Some(Arg::Num { value, range, .. }) => vec![(*value, range.clone())],
            other => {
                let r = other.map_or(d.range(), Arg::range);
                self.err(
                    Diagnostic::error(
                        codes::WRONG_ARGUMENTS,
                        format!("`PointsPolygons` expects an array of {what} here"),
                    )
                    .at_with(
                        self.span(r),
                        if other.is_some() {
                            "not an array of numbers"
                        } else {
                            "missing"
                        },
                    )
                    .with_help(format!("write it as `{example}`")),
                );
                return None;
            }
        };
        let mut out = Vec::new();
        for (v, r) in items {
            if !(v.fract() == 0.0 && v >= min && v <= f64::from(u32::MAX)) {
                self.err(
                    Diagnostic::error(
                        codes::WRONG_ARGUMENTS,
                        format!("`PointsPolygons` {what} must be whole numbers ≥ {min}"),
                    )
                    .at_with(self.span(r), format!("{v} is not"))
                    .with_help(format!("write it as `{example}`")),
                );
                return None;
            }
            out.push((v as usize, r));
        }
        Some(out)
    }

    fn sphere(&mut self, d: &Directive) {
        let Some((v, rest)) = self.take_numbers(
            d,
            &d.args,
            4,
            "radius zmin zmax thetamax",
            "Sphere 1 -1 1 360",
        ) else {
            return;
        };
        let Some(params) = self.params(d, rest) else {
            return;
        };
        let r = v[0];
        if r == 0.0 {
            return self.err(
                Diagnostic::error(codes::BAD_GEOMETRY, "a sphere of radius 0")
                    .at_with(self.span(d.range()), "nothing to draw")
                    .with_help("give a non-zero radius, e.g. `Sphere 1 -1 1 360`"),
            );
        }
        if let Some(p) = params.iter().find(|p| p.name == "P") {
            return self.err(
                Diagnostic::error(codes::MALFORMED_PARAMETER, "a `Sphere` takes no \"P\"")
                    .at_with(p.name_span.clone(), "not for a sphere")
                    .with_help("a sphere's shape comes from its numbers (radius zmin zmax thetamax); remove \"P\""),
            );
        }
        let a = r.abs();
        let geometry = Geometry::Sphere {
            radius: r,
            zmin: v[1].clamp(-a, a),
            zmax: v[2].clamp(-a, a),
            thetamax: v[3],
        };
        self.primitive(d, geometry, params);
    }

    fn take_points(
        &mut self,
        d: &Directive,
        params: &[Param],
        example: &str,
    ) -> Option<Vec<[f64; 3]>> {
        let Some(p) = params.iter().find(|p| p.name == "P") else {
            self.err(
                Diagnostic::error(codes::BAD_GEOMETRY, format!("`{}` has no \"P\"", d.name))
                    .at_with(self.span(d.range()), "no vertex positions")
                    .with_help(format!("give the vertices as \"P\", e.g. `{example}`")),
            );
            return None;
        };
        let nums = match p.numbers() {
            Some(n) if !n.is_empty() && n.len() % 3 == 0 => n,
            _ => {
                self.err(
                    Diagnostic::error(
                        codes::VERTEX_COUNT_MISMATCH,
                        "\"P\" must be points: 3 numbers (x y z) per vertex",
                    )
                    .at_with(p.value_span.clone(), format!("{} values", p.values.len()))
                    .with_help(format!("write e.g. `{example}`")),
                );
                return None;
            }
        };
        Some(nums.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    }

    fn polygon(&mut self, d: &Directive) {
        let example = "Polygon \"P\" [0 0 0  1 0 0  0 1 0]";
        let Some(params) = self.params(d, &d.args) else {
            return;
        };
        let Some(points) = self.take_points(d, &params, example) else {
            return;
        };
        if points.len() < 3 {
            return self.err(
                Diagnostic::error(
                    codes::BAD_GEOMETRY,
                    format!(
                        "a polygon needs at least 3 vertices; this one has {}",
                        points.len()
                    ),
                )
                .at_with(self.span(d.range()), "too few vertices")
                .with_help(format!("write e.g. `{example}`")),
            );
        }
        self.primitive(d, Geometry::Polygon { points }, params);
    }

    fn points_polygons(&mut self, d: &Directive) {
        let example = "PointsPolygons [3] [0 1 2] \"P\" [0 0 0  1 0 0  0 1 0]";
        let Some(nverts) = self.integers(d, d.args.first(), "vertex counts", 3.0) else {
            return;
        };
        let Some(vertices) = self.integers(d, d.args.get(1), "vertex indices", 0.0) else {
            return;
        };
        let Some(params) = self.params(d, d.args.get(2..).unwrap_or(&[])) else {
            return;
        };
        let Some(points) = self.take_points(d, &params, example) else {
            return;
        };
        let total: usize = nverts
            .iter()
            .map(|n| n.0)
            .fold(0usize, usize::saturating_add);
        if nverts.is_empty() || total != vertices.len() {
            let r = d.args.get(1).map_or(d.range(), Arg::range);
            return self.err(
                Diagnostic::error(
                    codes::BAD_GEOMETRY,
                    format!(
                        "the vertex counts add up to {total}, but {} given",
                        plural(vertices.len(), "vertex index is", "vertex indices are")
                    ),
                )
                .at_with(self.span(r), format!("{} here", vertices.len()))
                .with_help("give one index per vertex of every face, face after face"),
            );
        }
        for (i, r) in &vertices {
            if *i >= points.len() {
                return self.err(
                    Diagnostic::error(
                        codes::BAD_GEOMETRY,
                        format!(
                            "vertex index {i} is out of range: \"P\" has {}",
                            plural(points.len(), "point", "points")
                        ),
                    )
                    .at_with(self.span(r.clone()), "no such point")
                    .with_help(format!(
                        "indices run from 0 to {}",
                        points.len().saturating_sub(1)
                    )),
                );
            }
        }
        let geometry = Geometry::PointsPolygons {
            nverts: nverts.into_iter().map(|n| n.0).collect(),
            vertices: vertices.into_iter().map(|n| n.0).collect(),
            points,
        };
        self.primitive(d, geometry, params);
    }

    fn primitive(&mut self, d: &Directive, geometry: Geometry, params: Vec<Param>) {
        let mut vars = Vec::new();
        for p in params {
            let standard = standard_var(&p.name);
            let (ty, components, class) = match (&p.decl, standard) {
                (Some(decl), std) => (
                    Some(decl.ty),
                    decl.components(),
                    decl.class.or(std.map(|s| s.2)).unwrap_or(Class::Uniform),
                ),
                (None, Some((ty, k, class))) => {
                    // One value's worth of a standard varying name: one for the primitive.
                    let class = if p.name != "P" && p.values.len() == k {
                        Class::Uniform
                    } else {
                        class
                    };
                    (Some(ty), k, class)
                }
                (None, None) => (None, p.values.len().max(1), Class::Constant),
            };
            if ty.is_some_and(|t| t != ParamType::String) && matches!(p.values, Values::Strings(_))
            {
                self.err(
                    Diagnostic::error(
                        codes::MALFORMED_PARAMETER,
                        format!("\"{}\" takes numbers, not strings", p.name),
                    )
                    .at_with(p.value_span.clone(), "strings")
                    .with_help("give numbers"),
                );
                continue;
            }
            let count = geometry.count(class);
            let expected = count.saturating_mul(components);
            if p.values.len() != expected {
                let shape = match &geometry {
                    Geometry::Sphere { .. } => "a sphere has 4 (its parametric corners)".to_owned(),
                    Geometry::Polygon { points } => format!(
                        "this polygon has {}",
                        plural(points.len(), "vertex", "vertices")
                    ),
                    Geometry::PointsPolygons {
                        points,
                        nverts,
                        vertices,
                    } => format!(
                        "these polygons have {}, {} and {} face-vertices",
                        plural(points.len(), "point", "points"),
                        plural(nverts.len(), "face", "faces"),
                        vertices.len()
                    ),
                };
                let ty_text = ty.map_or("value", ParamType::as_str);
                self.err(
                    Diagnostic::error(
                        codes::VERTEX_COUNT_MISMATCH,
                        format!(
                            "\"{}\" has {}; a {} {ty_text} here needs {expected}",
                            p.name,
                            plural(p.values.len(), "number", "numbers"),
                            class.as_str()
                        ),
                    )
                    .at_with(p.value_span.clone(), format!("{} values", p.values.len()))
                    .with_note(format!(
                        "{} per value × {count}: {shape}",
                        plural(components, "number", "numbers")
                    ))
                    .with_help(count_help(
                        class,
                        &geometry,
                        p.decl.is_none() && standard.is_some(),
                    )),
                );
                continue;
            }
            vars.push(PrimVar {
                param: p,
                class,
                ty,
                components,
            });
        }
        self.primitives.push(Primitive {
            span: self.span(d.range()),
            object_to_world: self.ctm,
            attributes: self.attrs.clone(),
            geometry,
            vars,
        });
    }
}

/// What to give a variable of `class` on `geometry`.
fn count_help(class: Class, geometry: &Geometry, standard_undeclared: bool) -> String {
    let per_face = matches!(geometry, Geometry::PointsPolygons { .. });
    match class {
        Class::Constant => "give one value for the whole primitive".to_owned(),
        Class::Uniform if per_face => "give one value per face".to_owned(),
        Class::Uniform => "give one value for the whole primitive".to_owned(),
        Class::FaceVarying if per_face => {
            "give one value per vertex of each face, face after face".to_owned()
        }
        Class::Varying | Class::Vertex | Class::FaceVarying => {
            let each = match geometry {
                Geometry::Sphere { .. } => "one value per corner of the sphere's parametric patch",
                Geometry::Polygon { .. } => "one value per vertex",
                Geometry::PointsPolygons { .. } => "one value per point of \"P\"",
            };
            if standard_undeclared {
                format!("give {each}, or one value for the whole primitive")
            } else {
                format!("give {each}, or declare it uniform or constant")
            }
        }
    }
}

fn decl_text(d: &Decl) -> String {
    let mut s = String::new();
    if let Some(c) = d.class {
        s.push_str(c.as_str());
        s.push(' ');
    }
    s.push_str(d.ty.as_str());
    if let Some(n) = d.array_len {
        s.push_str(&format!("[{n}]"));
    }
    s
}

/// `[class] type[[n]]` (the words before a parameter's name).
fn parse_decl(words: &[&str]) -> Result<Decl, String> {
    let (class, rest) = match words.split_first() {
        Some((w, rest)) => match *w {
            "constant" => (Some(Class::Constant), rest),
            "uniform" => (Some(Class::Uniform), rest),
            "varying" => (Some(Class::Varying), rest),
            "vertex" => (Some(Class::Vertex), rest),
            "facevarying" => (Some(Class::FaceVarying), rest),
            _ => (None, words),
        },
        None => (None, words),
    };
    let [ty] = rest else {
        return Err(if rest.is_empty() {
            "no type".to_owned()
        } else {
            "too many words".to_owned()
        });
    };
    let (base, array_len) = match ty.split_once('[') {
        Some((base, n)) => {
            let n = n
                .strip_suffix(']')
                .and_then(|n| n.parse::<usize>().ok())
                .filter(|n| *n >= 1 && *n <= 4096);
            match n {
                Some(n) => (base, Some(n)),
                None => return Err(format!("bad array size in `{ty}`")),
            }
        }
        None => (*ty, None),
    };
    let ty = match base {
        "float" => ParamType::Float,
        "integer" | "int" => ParamType::Integer,
        "string" => ParamType::String,
        "color" => ParamType::Color,
        "point" => ParamType::Point,
        "vector" => ParamType::Vector,
        "normal" => ParamType::Normal,
        "hpoint" => ParamType::HPoint,
        "matrix" => ParamType::Matrix,
        other => return Err(format!("unknown type `{other}`")),
    };
    Ok(Decl {
        class,
        ty,
        array_len,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_finds_typos_ignoring_case_and_nothing_far() {
        assert_eq!(nearest("Spher", DIRECTIVES), Some("Sphere"));
        assert_eq!(nearest("worldbegin", DIRECTIVES), Some("WorldBegin"));
        assert_eq!(
            nearest("persective", &["perspective", "orthographic"]),
            Some("perspective")
        );
        assert_eq!(
            nearest("Frobnicate", &["perspective", "orthographic"]),
            None
        );
        assert_eq!(nearest("x", &[]), None);
        assert_eq!(nearest("kD", &["Ka", "Kd"]), Some("Kd"));
        assert_eq!(nearest("Kdd", &["Ka", "Kd"]), Some("Kd"));
    }
}
