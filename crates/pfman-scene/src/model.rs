//! The scene model: what a RIB scene says, after RenderMan's stacks have been
//! run. Every value a later stage may complain about keeps its [`Span`].

use std::path::{Path, PathBuf};

use pfman_diag::{FileId, Span};

use crate::math::Matrix;

/// A parsed scene: one camera, one world.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The file the scene was read from (spans point into it).
    pub file: FileId,
    /// The folder of the scene file, when it was read from a file
    /// ([`crate::parse_scene_file`]); relative search-path entries start there.
    pub base_dir: Option<PathBuf>,
    pub camera: Camera,
    /// `Option "searchpath" "shader" [...]`, split at `:`, with `&` expanded; empty
    /// when the scene names none (see [`Scene::shader_dirs`]).
    pub shader_path: Vec<SearchDir>,
    /// `Imager "name" …`, if the scene names one.
    pub imager: Option<ShaderRef>,
    /// Every `Surface` directive, in order; primitives refer to them by index.
    pub surfaces: Vec<ShaderRef>,
    /// Every `LightSource`, in order; primitives refer to them by index.
    pub lights: Vec<Light>,
    /// Every primitive, in order.
    pub primitives: Vec<Primitive>,
    /// The `WorldBegin` directive.
    pub world_span: Span,
}

impl Scene {
    /// The folders to look for a shader named by the scene, in order: the
    /// `searchpath` entries (relative ones resolved against the scene's folder),
    /// or, when the scene names none, the scene's folder alone. The built-in
    /// standard shaders come after these (the renderer's business).
    pub fn shader_dirs(&self) -> Vec<PathBuf> {
        let base = self.base_dir.clone().unwrap_or_else(|| PathBuf::from("."));
        if self.shader_path.is_empty() {
            return vec![base];
        }
        self.shader_path
            .iter()
            .map(|d| {
                let p = Path::new(&d.path);
                if p.is_absolute() {
                    p.to_path_buf()
                } else {
                    base.join(p)
                }
            })
            .collect()
    }

    /// The surface shader bound to a primitive, if any.
    pub fn surface_of(&self, prim: &Primitive) -> Option<&ShaderRef> {
        prim.attributes
            .surface
            .and_then(|SurfaceId(i)| self.surfaces.get(i))
    }

    /// The lights that illuminate a primitive.
    pub fn lights_of<'a>(&'a self, prim: &'a Primitive) -> impl Iterator<Item = &'a Light> + 'a {
        prim.attributes
            .lights
            .iter()
            .filter_map(|LightId(i)| self.lights.get(*i))
    }
}

/// One folder of the shader search path, as written.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchDir {
    pub path: String,
    /// The string it came from.
    pub span: Span,
}

/// The camera and the frame: what was current at `WorldBegin`.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// `Format xres yres aspect`: default 640 × 480, pixel aspect 1.
    pub width: u32,
    pub height: u32,
    pub pixel_aspect: f64,
    /// `PixelSamples x y`: default 1 × 1 (one sample per pixel).
    pub pixel_samples: [u32; 2],
    /// `Projection`: default orthographic, as in RenderMan.
    pub projection: Projection,
    /// `ScreenWindow left right bottom top`, when given; see [`Camera::screen_window`].
    pub screen_window: Option<[f64; 4]>,
    /// `Exposure gain gamma`: default 1, 1.
    pub exposure: Exposure,
    /// The transform current at `WorldBegin`: world space to camera space
    /// (RenderMan's camera space: +z looks into the screen, +y up, +x right).
    pub world_to_camera: Matrix,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            width: 640,
            height: 480,
            pixel_aspect: 1.0,
            pixel_samples: [1, 1],
            projection: Projection::Orthographic,
            screen_window: None,
            exposure: Exposure {
                gain: 1.0,
                gamma: 1.0,
            },
            world_to_camera: Matrix::IDENTITY,
        }
    }
}

impl Camera {
    /// The frame aspect ratio: `width · pixel_aspect / height`.
    pub fn frame_aspect(&self) -> f64 {
        f64::from(self.width) * self.pixel_aspect / f64::from(self.height.max(1))
    }

    /// The screen window in effect: the one given, or RenderMan's default
    /// (`-a a -1 1` for a frame aspect `a ≥ 1`, `-1 1 -1/a 1/a` otherwise).
    pub fn screen_window(&self) -> [f64; 4] {
        if let Some(w) = self.screen_window {
            return w;
        }
        let a = self.frame_aspect();
        if a >= 1.0 {
            [-a, a, -1.0, 1.0]
        } else {
            [-1.0, 1.0, -1.0 / a, 1.0 / a]
        }
    }

    /// Camera space → the screen plane: `(x, y)` for an orthographic camera,
    /// `(x/z, y/z) / tan(fov/2)` for a perspective one (`None` for a point at or
    /// behind the eye, `z ≤ 0`).
    pub fn camera_to_screen(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        match self.projection {
            Projection::Orthographic => Some([p[0], p[1]]),
            Projection::Perspective { fov } => {
                if p[2] <= 0.0 {
                    return None;
                }
                let k = 1.0 / (fov.to_radians() / 2.0).tan();
                Some([k * p[0] / p[2], k * p[1] / p[2]])
            }
        }
    }

    /// The screen plane → raster coordinates: the screen window's top-left
    /// corner is raster `(0, 0)`, its bottom-right `(width, height)`; pixel
    /// `(i, j)` covers `[i, i+1) × [j, j+1)`, its center at `(i + ½, j + ½)`.
    pub fn screen_to_raster(&self, s: [f64; 2]) -> [f64; 2] {
        let [l, r, b, t] = self.screen_window();
        [
            (s[0] - l) / (r - l) * f64::from(self.width),
            (t - s[1]) / (t - b) * f64::from(self.height),
        ]
    }

    /// Raster coordinates → the screen plane (the inverse of [`Camera::screen_to_raster`]).
    pub fn raster_to_screen(&self, r: [f64; 2]) -> [f64; 2] {
        let [l, rt, b, t] = self.screen_window();
        [
            l + r[0] / f64::from(self.width.max(1)) * (rt - l),
            t - r[1] / f64::from(self.height.max(1)) * (t - b),
        ]
    }

    /// A world-space point → `(raster x, raster y, camera-space z)`; `None` when a
    /// perspective camera cannot see it (at or behind the eye).
    pub fn world_to_raster(&self, p: [f64; 3]) -> Option<[f64; 3]> {
        let c = self.world_to_camera.transform_point(p);
        let s = self.camera_to_screen(c)?;
        let [x, y] = self.screen_to_raster(s);
        Some([x, y, c[2]])
    }

    /// The camera-space ray through a raster point: `(origin, direction)`. For a
    /// perspective camera it starts at the eye with direction `(sx·t, sy·t, 1)`,
    /// `t = tan(fov/2)`; for an orthographic one it starts at `(sx, sy, 0)` and
    /// runs along +z. (`(sx, sy)` is the raster point on the screen plane.)
    pub fn raster_ray(&self, r: [f64; 2]) -> ([f64; 3], [f64; 3]) {
        let [sx, sy] = self.raster_to_screen(r);
        match self.projection {
            Projection::Orthographic => ([sx, sy, 0.0], [0.0, 0.0, 1.0]),
            Projection::Perspective { fov } => {
                let t = (fov.to_radians() / 2.0).tan();
                ([0.0; 3], [sx * t, sy * t, 1.0])
            }
        }
    }
}

/// How camera space projects onto the screen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// `Projection "orthographic"`: screen x, y are camera x, y.
    Orthographic,
    /// `Projection "perspective" "fov" [deg]`: screen x, y are camera x/z, y/z
    /// scaled so that the screen window's shorter side spans `fov` degrees
    /// (default 90).
    Perspective { fov: f64 },
}

/// `Exposure gain gamma`: a pixel value is `(gain · c)^(1/gamma)`, then clamped to [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exposure {
    pub gain: f64,
    pub gamma: f64,
}

/// Index into [`Scene::surfaces`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SurfaceId(pub usize);

/// Index into [`Scene::lights`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LightId(pub usize);

/// A shader named by `Surface`, `LightSource` or `Imager`, with the parameter
/// values the scene gave it. The values are not checked against the shader (this
/// crate does not read shaders): the binder does that, with these spans.
#[derive(Clone, Debug, PartialEq)]
pub struct ShaderRef {
    pub name: String,
    /// The shader-name string.
    pub name_span: Span,
    /// The whole directive, from its name to its last argument.
    pub span: Span,
    pub params: Vec<Param>,
}

impl ShaderRef {
    pub fn param(&self, name: &str) -> Option<&Param> {
        self.params.iter().find(|p| p.name == name)
    }
}

/// A light: its shader, the transform current when it was declared (light
/// space → world space: RenderMan's "shader space" for its `from`/`to`), and its
/// handle, if written (`LightSource "pointlight" 1 …`).
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    pub shader: ShaderRef,
    pub handle: Option<String>,
    pub light_to_world: Matrix,
}

/// One entry of a parameter list: `"Kd" [0.8]`, `"uniform color Cs" [1 0 0]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The name without its inline declaration (`Cs` in `"color Cs"`).
    pub name: String,
    /// The whole name string, declaration included.
    pub name_span: Span,
    /// The inline declaration, if the name had one.
    pub decl: Option<Decl>,
    pub values: Values,
    /// The value: the bracketed array, or the single number or string.
    pub value_span: Span,
    /// One span per element of `values`.
    pub element_spans: Vec<Span>,
}

impl Param {
    /// The numbers, when the value is numeric.
    pub fn numbers(&self) -> Option<&[f64]> {
        match &self.values {
            Values::Numbers(v) => Some(v),
            Values::Strings(_) => None,
        }
    }
}

/// A parameter's value: numbers or strings (an empty array is `Numbers([])`).
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    Numbers(Vec<f64>),
    Strings(Vec<String>),
}

impl Values {
    pub fn len(&self) -> usize {
        match self {
            Values::Numbers(v) => v.len(),
            Values::Strings(v) => v.len(),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// An inline declaration: `[class] type[[n]]`, as in `"uniform float[2] st"`.
#[derive(Clone, Debug, PartialEq)]
pub struct Decl {
    pub class: Option<Class>,
    pub ty: ParamType,
    /// `n` of `type[n]`.
    pub array_len: Option<usize>,
}

impl Decl {
    /// Numbers (or strings) per element: the type's components times the array length.
    pub fn components(&self) -> usize {
        self.ty.components() * self.array_len.unwrap_or(1)
    }
}

/// RenderMan's storage classes: how many values a primitive variable has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Class {
    /// One for the whole primitive.
    Constant,
    /// One per face (one for a sphere or a `Polygon`).
    Uniform,
    /// One per vertex (a sphere: its 4 parametric corners), interpolated.
    Varying,
    /// One per vertex, like varying (this subset interpolates both linearly).
    Vertex,
    /// One per vertex of each face (`PointsPolygons`: the sum of `nverts`).
    FaceVarying,
}

impl Class {
    pub fn as_str(self) -> &'static str {
        match self {
            Class::Constant => "constant",
            Class::Uniform => "uniform",
            Class::Varying => "varying",
            Class::Vertex => "vertex",
            Class::FaceVarying => "facevarying",
        }
    }
}

/// RenderMan's parameter types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ParamType {
    Float,
    Integer,
    String,
    Color,
    Point,
    Vector,
    Normal,
    HPoint,
    Matrix,
}

impl ParamType {
    pub fn components(self) -> usize {
        match self {
            ParamType::Float | ParamType::Integer | ParamType::String => 1,
            ParamType::Color | ParamType::Point | ParamType::Vector | ParamType::Normal => 3,
            ParamType::HPoint => 4,
            ParamType::Matrix => 16,
        }
    }
    pub fn as_str(self) -> &'static str {
        match self {
            ParamType::Float => "float",
            ParamType::Integer => "integer",
            ParamType::String => "string",
            ParamType::Color => "color",
            ParamType::Point => "point",
            ParamType::Vector => "vector",
            ParamType::Normal => "normal",
            ParamType::HPoint => "hpoint",
            ParamType::Matrix => "matrix",
        }
    }
}

/// The attributes a primitive was given.
#[derive(Clone, Debug, PartialEq)]
pub struct Attributes {
    /// `Color`: default `[1, 1, 1]` (the shader's `Cs` unless the primitive has one).
    pub color: [f64; 3],
    /// `Opacity`: default `[1, 1, 1]` (`Os`).
    pub opacity: [f64; 3],
    /// `Surface`: `None` when no `Surface` is in effect (RenderMan would use its
    /// "defaultsurface"; the renderer decides).
    pub surface: Option<SurfaceId>,
    /// The current light list: the lights declared so far in this attribute
    /// block and those enclosing it.
    pub lights: Vec<LightId>,
}

impl Default for Attributes {
    fn default() -> Self {
        Attributes {
            color: [1.0; 3],
            opacity: [1.0; 3],
            surface: None,
            lights: Vec::new(),
        }
    }
}

/// One geometric primitive.
#[derive(Clone, Debug, PartialEq)]
pub struct Primitive {
    /// The directive, from its name to its last argument.
    pub span: Span,
    /// Object space → world space (the transform current at the primitive).
    pub object_to_world: Matrix,
    pub attributes: Attributes,
    pub geometry: Geometry,
    /// Every parameter the primitive was given, `"P"` included, each with its
    /// storage class settled and its length checked against the geometry. A
    /// variable named like a parameter of the surface shader overrides it on
    /// this primitive (RenderMan's rule; the binder applies it).
    pub vars: Vec<PrimVar>,
}

impl Primitive {
    pub fn var(&self, name: &str) -> Option<&PrimVar> {
        self.vars.iter().find(|v| v.param.name == name)
    }
}

/// The shape of a primitive, in object space.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// `Sphere radius zmin zmax thetamax`: `zmin`, `zmax` clamped to
    /// `[-|radius|, |radius|]`; `thetamax` in degrees.
    Sphere {
        radius: f64,
        zmin: f64,
        zmax: f64,
        thetamax: f64,
    },
    /// `Polygon "P" [...]`: one convex planar polygon.
    Polygon { points: Vec<[f64; 3]> },
    /// `PointsPolygons [nverts] [vertices] "P" [...]`: faces indexing shared points.
    PointsPolygons {
        nverts: Vec<usize>,
        vertices: Vec<usize>,
        points: Vec<[f64; 3]>,
    },
}

impl Geometry {
    /// Values a variable of `class` must have on this geometry (elements, not
    /// numbers). A sphere's 4 varying values belong to its parametric corners
    /// `(u, v)` = (0, 0), (1, 0), (0, 1), (1, 1), in that order.
    pub fn count(&self, class: Class) -> usize {
        match (self, class) {
            (_, Class::Constant) => 1,
            (Geometry::PointsPolygons { nverts, .. }, Class::Uniform) => nverts.len(),
            (_, Class::Uniform) => 1,
            (Geometry::Sphere { .. }, _) => 4,
            (Geometry::Polygon { points }, _) => points.len(),
            (Geometry::PointsPolygons { points, .. }, Class::Varying | Class::Vertex) => {
                points.len()
            }
            (Geometry::PointsPolygons { vertices, .. }, Class::FaceVarying) => vertices.len(),
        }
    }
}

/// A primitive variable: a parameter with its class and shape settled.
#[derive(Clone, Debug, PartialEq)]
pub struct PrimVar {
    pub param: Param,
    pub class: Class,
    /// The type, when declared inline or standard (`P`, `N`, `Cs`, `Os`, `st`,
    /// `s`, `t`); `None` for an undeclared name (a shader parameter the binder types).
    pub ty: Option<ParamType>,
    /// Numbers per element (1 when the type is unknown).
    pub components: usize,
}

impl PrimVar {
    /// Element `i` (its `components` numbers), if numeric and in range.
    pub fn element(&self, i: usize) -> Option<&[f64]> {
        let n = self.param.numbers()?;
        n.get(i * self.components..(i + 1) * self.components)
    }
}
