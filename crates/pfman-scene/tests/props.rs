//! Nothing panics: random bytes and random token soups parse to a scene or to
//! coded diagnostics whose spans lie inside the text.

use pfman_diag::{FileId, Files};
use pfman_scene::*;
use proptest::prelude::*;

fn check(text: &str) {
    let mut files = Files::new();
    let id = files.add("soup.rib", text);
    match parse_scene(id, text) {
        Ok(scene) => {
            for p in &scene.primitives {
                assert!(p.span.range.end <= text.len());
                for v in &p.vars {
                    assert_eq!(
                        v.param.values.len(),
                        p.geometry.count(v.class) * v.components
                    );
                }
            }
        }
        Err(diags) => {
            assert!(!diags.is_empty());
            for d in &diags {
                assert!(DIAGNOSTIC_CODES.contains(&d.code.as_str()), "{}", d.code);
                assert!(d.is_error());
                let span = d
                    .primary
                    .as_ref()
                    .expect("every scene diagnostic has a place");
                assert_eq!(span.file, id);
                assert!(
                    span.range.start <= span.range.end && span.range.end <= text.len(),
                    "{span:?}"
                );
                assert!(
                    text.is_char_boundary(span.range.start)
                        && text.is_char_boundary(span.range.end)
                );
                assert!(!d.message.is_empty() && d.help.is_some(), "{d:?}");
                let _ = pfman_diag::render_human(&files, d, false);
            }
        }
    }
}

fn token() -> impl Strategy<Value = String> {
    let names = DIRECTIVES.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    prop_oneof![
        4 => proptest::sample::select(names),
        1 => "[A-Za-z]{1,8}",
        4 => (-1000i32..1000).prop_map(|n| n.to_string()),
        2 => (-10.0f64..10.0).prop_map(|f| format!("{f}")),
        1 => "[0-9eE.+-]{1,6}",
        2 => proptest::sample::select(vec![
            "\"P\"", "\"Cs\"", "\"N\"", "\"st\"", "\"Kd\"", "\"fov\"", "\"perspective\"",
            "\"orthographic\"", "\"matte\"", "\"uniform float Kd\"", "\"varying color Cs\"",
            "\"searchpath\"", "\"shader\"", "\"a:&\"", "\"\"", "\"facevarying float[2] st\"",
        ]).prop_map(str::to_owned),
        3 => proptest::sample::select(vec!["[", "]", "[0 0 0 1 0 0 0 1 0]", "[3]", "[0 1 2]", "[1 0 0]"]).prop_map(str::to_owned),
        1 => proptest::sample::select(vec!["#c\n", "\n", "\"open", "@", "é", "\\"]).prop_map(str::to_owned),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        check(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn random_token_soups_never_panic(tokens in proptest::collection::vec(token(), 0..80)) {
        check(&tokens.join(" "));
    }

    #[test]
    fn soups_inside_a_world_never_panic(tokens in proptest::collection::vec(token(), 0..60)) {
        check(&format!("Format 8 8 1 WorldBegin {} WorldEnd", tokens.join(" ")));
    }

    /// The demo scene with any stretch of up to 40 bytes cut out never panics.
    #[test]
    fn mutated_demo_never_panics(cut in 0usize..2000, len in 0usize..40) {
        let demo = include_str!("../../../fixtures/scenes/demo.rib");
        let mut start = cut.min(demo.len());
        while !demo.is_char_boundary(start) { start -= 1; }
        let mut end = (start + len).min(demo.len());
        while !demo.is_char_boundary(end) { end -= 1; }
        let mutated = format!("{}{}", &demo[..start], &demo[end..]);
        check(&mutated);
    }
}

#[test]
fn a_parsed_scene_is_a_value_the_renderer_can_share() {
    fn send_sync<T: Send + Sync + Clone>() {}
    send_sync::<Scene>();
    // The same text parses to the same scene.
    let text = include_str!("../../../fixtures/scenes/demo.rib");
    assert_eq!(parse_scene(FileId(0), text), parse_scene(FileId(0), text));
}
