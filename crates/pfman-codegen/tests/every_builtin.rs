//! Nothing `pfman check` accepts may fail in the backend (issue 13): every
//! prelude overload and every intrinsic is called with varying arguments and
//! with uniform ones, lowered, and its stream validated and run on pfman-sim;
//! the uniform (host-folded) and varying results agree bit for bit.

use pfman_codegen::{ContextLayout, UniformArgs, compile_shader, find_function};
use pfman_hir::prelude::PRELUDE;
use pfman_hir::{Database, Program, SourceFile};
use pfman_sim::{FloatFmt, Preset, Region, RunOptions, num};

/// One prelude declaration: uniform (a host function) or varying, its name,
/// each parameter's element count (1 or 3), and whether it returns a 3-vector.
#[derive(Debug)]
struct Decl {
    varying: bool,
    name: String,
    params: Vec<usize>,
    returns_vec: bool,
}

fn prelude_decls() -> Vec<Decl> {
    let mut out = Vec::new();
    for line in PRELUDE.lines() {
        let line = line.trim();
        let varying = line.starts_with("varying ");
        if !(varying || line.starts_with("extern \"C\" ")) || !line.ends_with(");") {
            continue;
        }
        let (head, rest) = line
            .split_once('(')
            .expect("a declaration has a parameter list");
        let name = head.split_whitespace().last().expect("a name").to_string();
        let returns_vec = head.contains("float[3]");
        let inner = rest.trim_end_matches(");");
        let params = inner
            .split(',')
            .map(str::trim)
            .filter(|p| !p.is_empty())
            .map(|p| if p.ends_with("[3]") { 3 } else { 1 })
            .collect();
        out.push(Decl {
            varying,
            name,
            params,
            returns_vec,
        });
    }
    out
}

/// Argument values: parameter `i` of a call takes scalar `S[i]` or vector `V[i]`.
const S: [f64; 3] = [0.375, 0.8125, 0.25];
const V: [[f64; 3]; 3] = [[0.25, -0.5, 0.75], [0.0, 0.6, 0.8], [-0.125, 0.5, 0.375]];

/// The call's argument expressions: varying ones built from `px_rc_s` (0 on
/// every pixel, so the values equal the uniform ones), uniform ones from uniform
/// locals; `ty` is `float` or a fixed type for the locals.
fn args(d: &Decl, varying: bool, ty: &str) -> (String, Vec<String>) {
    let mut decls = String::new();
    let mut names = Vec::new();
    for (i, n) in d.params.iter().enumerate() {
        let q = if varying { "varying" } else { "uniform" };
        let plus = if varying { " + px_rc_s" } else { "" };
        let name = format!("a{i}");
        if *n == 3 {
            let v = V[i];
            decls += &format!(
                "    {q} {ty} {name}[3] = {{{:e}{plus}, {:e}, {:e}}};\n",
                v[0], v[1], v[2]
            );
        } else {
            decls += &format!("    {q} {ty} {name} = {:e}{plus};\n", S[i]);
        }
        names.push(name);
    }
    (decls, names)
}

/// Compiles `src`'s surface `t`, emits it for pixelflow, validates and runs the
/// stream with px_rc_s = 0; px_rc_ci's bits.
fn lower_and_run(src: &str) -> Result<[u64; 3], String> {
    let db = Database::new();
    let f = SourceFile::new(&db, "t.pf".into(), src.into());
    let p = Program::new(&db, vec![f]);
    let i = find_function(&db, f, "t").ok_or("no surface t")?;
    let u = compile_shader(&db, p, f, i).map_err(|ds| {
        format!(
            "does not compile: {:?}",
            ds.iter().map(|d| &d.message).collect::<Vec<_>>()
        )
    })?;
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let e = u
        .emit(&UniformArgs::new(), &layout, &preset)
        .map_err(|d| format!("does not emit: {} {}", d.code, d.message))?;
    pfman_sim::validate(&e.stream, &preset).map_err(|es| {
        format!(
            "invalid stream: {:?}",
            es.iter().map(|e| e.to_string()).collect::<Vec<_>>()
        )
    })?;
    let mut r = Region::new(&preset, (0, 0));
    let s = layout.fields["px_rc_s"][0];
    for pe in 0..r.pes() {
        r.write(pe, s, num::f64_to_float(0.0, FloatFmt::SINGLE));
    }
    pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).map_err(|es| {
        format!(
            "does not run: {:?}",
            es.iter().map(|e| e.to_string()).collect::<Vec<_>>()
        )
    })?;
    let ci = &layout.fields["px_rc_ci"];
    Ok([0, 1, 2].map(|c| num::to_f64(r.read(0, ci[c]), ci[c].fmt).to_bits()))
}

fn surface(decls: &str, call: &str, returns_vec: bool) -> String {
    let store = if returns_vec {
        format!("    px_rc_ci = {call};\n")
    } else {
        format!("    px_rc_ci[0] = {call};\n")
    };
    format!(
        "surface t(float px_rc_s, float px_rc_n[3], float px_rc_i[3], float px_rc_ci[3]) {{\n{decls}{store}}}\n"
    )
}

#[test]
fn every_prelude_overload_lowers_with_varying_and_uniform_arguments() {
    let decls = prelude_decls();
    // the prelude's size: every built-in has a uniform and a varying overload
    assert!(decls.len() >= 60, "{} declarations", decls.len());
    let mut failures = Vec::new();
    let mut lowered = 0;
    for d in decls.iter().filter(|d| d.varying) {
        let (vd, vn) = args(d, true, "float");
        let call = format!("{}({})", d.name, vn.join(", "));
        let vary = lower_and_run(&surface(&vd, &call, d.returns_vec));
        // the uniform overload of the same name and shape, where there is one
        let uni = decls
            .iter()
            .any(|u| !u.varying && u.name == d.name && u.params == d.params)
            .then(|| {
                let (ud, un) = args(d, false, "float");
                let call = format!("{}({})", d.name, un.join(", "));
                lower_and_run(&surface(&ud, &call, d.returns_vec))
            });
        match (&vary, &uni) {
            (Err(e), _) => failures.push(format!("varying {call}: {e}")),
            (_, Some(Err(e))) => failures.push(format!("uniform {call}: {e}")),
            (Ok(v), Some(Ok(u))) if v != u => failures.push(format!(
                "{call}: uniform {:?} and varying {:?} differ",
                u.map(f64::from_bits),
                v.map(f64::from_bits)
            )),
            _ => lowered += 1,
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(lowered >= 30, "{lowered}");
}

#[test]
fn two_argument_atan_lowers_with_a_varying_or_zero_x() {
    // issue 13, defect 1: atan(y, x) with x varying or the constant 0 selected
    // between two flags into a float field (E0811 when simulated)
    let cases = [
        (
            "varying float y = 0.5 + px_rc_s;",
            "atan(y, 0)",
            (0.5f64).atan2(0.0),
        ),
        (
            "varying float y = 0.5 + px_rc_s;",
            "atan(y, -1 + px_rc_s)",
            0.5f64.atan2(-1.0),
        ),
        ("varying float y = px_rc_s;", "atan(y, px_rc_s)", 0.0),
        (
            "varying float y = -0.5 + px_rc_s;",
            "atan(y, 0.25 + px_rc_s)",
            (-0.5f64).atan2(0.25),
        ),
        (
            "uniform float y = 0.5;",
            "atan(y, 0 + px_rc_s)",
            0.5f64.atan2(0.0),
        ),
    ];
    for (decl, call, want) in cases {
        let src = surface(&format!("    {decl}\n"), call, false);
        let got = lower_and_run(&src).unwrap_or_else(|e| panic!("{call}: {e}"));
        let g = f64::from_bits(got[0]);
        assert!((g - want).abs() <= 1e-6, "{call}: {g} vs {want}");
    }
}

#[test]
fn every_intrinsic_lowers_with_varying_and_uniform_arguments() {
    let mut failures = Vec::new();
    let fx = "fixed<16, 8>";
    for (name, n) in [
        ("abs", 1),
        ("sign", 1),
        ("floor", 1),
        ("ceil", 1),
        ("min", 2),
        ("max", 2),
        ("clamp", 3),
    ] {
        let d = Decl {
            varying: true,
            name: name.into(),
            params: vec![1; n],
            returns_vec: false,
        };
        let mut bits = Vec::new();
        for varying in [true, false] {
            let (decls, names) = args(&d, varying, fx);
            let call = format!("{name}({})", names.join(", "));
            match lower_and_run(&surface(&decls, &call, false)) {
                Ok(b) => bits.push(b),
                Err(e) => failures.push(format!("{call} ({varying}): {e}")),
            }
        }
        if bits.len() == 2 && bits[0] != bits[1] {
            failures.push(format!("{name}: uniform and varying differ"));
        }
    }
    // the float built-ins of uniform and varying fixed values (converted)
    for call in ["sqrt(a0)", "normalize(a0)[1]", "sin(a0)", "pow(a0, 2)"] {
        for varying in [true, false] {
            let q = if varying { "varying" } else { "uniform" };
            let plus = if varying { " + px_rc_s" } else { "" };
            let decl = if call.starts_with("normalize") {
                format!("    {q} {fx} a0[3] = {{0.25{plus}, 0.5, 0.75}};\n")
            } else {
                format!("    {q} {fx} a0 = 0.375{plus};\n")
            };
            if let Err(e) = lower_and_run(&surface(&decl, call, false)) {
                failures.push(format!("{call} ({q} fixed): {e}"));
            }
        }
    }
    // printf and the light-loop functions
    for (decls, call, vec) in [
        (
            "    varying float a = 0.5 + px_rc_s;\n",
            "a; printf(\"%f\\n\", a)",
            false,
        ),
        (
            "    uniform float a = 0.5;\n",
            "a; printf(\"%f\\n\", a)",
            false,
        ),
        ("", "diffuse(px_rc_n)", true),
        ("", "specular(px_rc_n, px_rc_i, 0.1 + px_rc_s)", true),
        ("", "phong(px_rc_n, px_rc_i, 20 + px_rc_s)", true),
        ("", "ambient()", true),
    ] {
        if let Err(e) = lower_and_run(&surface(decls, call, vec)) {
            failures.push(format!("{call}: {e}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
