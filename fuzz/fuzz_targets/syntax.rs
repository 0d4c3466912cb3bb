//! The lexer and parser on any text: no panic, the token lengths add up to the
//! text, the tree's text is the input byte for byte (losslessness), and every
//! error range lies inside the text.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (tokens, lex_errors) = pfman_syntax::lexer::tokenize(text);
    let total: usize = tokens.iter().map(|t| usize::from(t.len)).sum();
    assert_eq!(total, text.len(), "the tokens cover the text");
    let parse = pfman_syntax::parse(text);
    assert_eq!(parse.syntax().to_string(), text, "the tree is lossless");
    for e in lex_errors.iter().chain(parse.errors()) {
        assert!(usize::from(e.range.end()) <= text.len(), "{e:?}");
        assert!(text.is_char_boundary(usize::from(e.range.start())), "{e:?}");
        assert!(text.is_char_boundary(usize::from(e.range.end())), "{e:?}");
    }
});
