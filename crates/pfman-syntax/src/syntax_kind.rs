//! The kinds of tokens and nodes in the pfman syntax tree, and the rowan
//! [`Language`](rowan::Language) that ties them to rowan's untyped tree.
//!
//! Every kind is named once, in the `syntax_kinds!` table at the end of this
//! file, with its spelling where it has a fixed one: the [`SyntaxKind`] enum,
//! the raw-value map, [`SyntaxKind::text`], [`SyntaxKind::from_keyword`],
//! [`KEYWORDS`] and [`SyntaxKind::FIXED_TEXT_TOKENS`] are generated from it.

/// Generates the kinds from one table. The groups come in discriminant order:
/// trivia and literals, punctuation (with spelling), keywords (with spelling),
/// the two special tokens, then nodes.
macro_rules! syntax_kinds {
    (
        trivia_and_literals { $( $(#[$lm:meta])* $lit:ident, )* }
        punctuation { $( $(#[$pm:meta])* $punct:ident = $ptext:literal, )* }
        keywords { $( $kw:ident = $ktext:literal, )* }
        special_tokens { $( $(#[$sm:meta])* $special:ident, )* }
        nodes { $( $(#[$nm:meta])* $node:ident, )* }
    ) => {
        /// Every kind of token and node. Tokens come first (up to [`SyntaxKind::EOF`]),
        /// nodes after; [`SyntaxKind::is_token`] tells them apart.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        #[repr(u16)]
        #[allow(non_camel_case_types)]
        pub enum SyntaxKind {
            $( $(#[$lm])* $lit, )*
            $( #[doc = concat!("`", $ptext, "`")] $(#[$pm])* $punct, )*
            $( #[doc = concat!("The keyword `", $ktext, "`.")] $kw, )*
            $( $(#[$sm])* $special, )*
            $( $(#[$nm])* $node, )*
            #[doc(hidden)]
            __LAST,
        }

        /// Every kind in discriminant order (lets raw values map back without `unsafe`).
        const ALL_KINDS: [SyntaxKind; SyntaxKind::__LAST as usize] = [
            $( SyntaxKind::$lit, )*
            $( SyntaxKind::$punct, )*
            $( SyntaxKind::$kw, )*
            $( SyntaxKind::$special, )*
            $( SyntaxKind::$node, )*
        ];

        /// Every keyword of the language, as spelled in source (the completion list and
        /// the name checks of the editor use it; [`SyntaxKind::from_keyword`] reads it).
        pub const KEYWORDS: &[&str] = &[$( $ktext, )*];

        impl SyntaxKind {
            /// Every token with a fixed spelling (punctuation, then keywords), in
            /// discriminant order.
            pub const FIXED_TEXT_TOKENS: &[SyntaxKind] = &[
                $( SyntaxKind::$punct, )*
                $( SyntaxKind::$kw, )*
            ];

            /// The keyword spelled `ident`, if it is one.
            pub fn from_keyword(ident: &str) -> Option<SyntaxKind> {
                let kind = match ident {
                    $( $ktext => SyntaxKind::$kw, )*
                    _ => return None,
                };
                Some(kind)
            }

            /// How the token is spelled, for fixed-text tokens; `None` for names,
            /// literals, trivia and nodes.
            pub fn text(self) -> Option<&'static str> {
                let s = match self {
                    $( SyntaxKind::$punct => $ptext, )*
                    $( SyntaxKind::$kw => $ktext, )*
                    _ => return None,
                };
                Some(s)
            }
        }
    };
}

use crate::token_set::TokenSet;
use SyntaxKind::*;

/// The attributes among the type qualifiers: `unit transform_as_*`.
pub(crate) const ATTRIBUTE_KEYWORDS: TokenSet = TokenSet::new(&[
    UNIT_KW,
    TRANSFORM_AS_VECTOR_KW,
    TRANSFORM_AS_NORMAL_KW,
    TRANSFORM_AS_POINT_KW,
    TRANSFORM_AS_PLANE_KW,
    TRANSFORM_AS_TEXTURE_KW,
]);

/// Qualifiers and attributes that may precede a base type.
pub(crate) const TYPE_QUALIFIERS: TokenSet =
    TokenSet::new(&[UNIFORM_KW, VARYING_KW, SIGNED_KW, UNSIGNED_KW]).union(ATTRIBUTE_KEYWORDS);

/// The shading-function return types.
pub(crate) const SHADING_KEYWORDS: TokenSet = TokenSet::new(&[
    SURFACE_KW,
    LIGHT_KW,
    PRIMITIVE_KW,
    INTERPOLATOR_KW,
    IMAGE_KW,
]);

/// Keywords that are a base type by themselves (`fixed` is handled apart).
pub(crate) const BASE_TYPE_KEYWORDS: TokenSet =
    TokenSet::new(&[VOID_KW, FLOAT_KW]).union(SHADING_KEYWORDS);

/// Assignment operators (`= += -= *= /= ^= %=`).
pub(crate) const ASSIGNMENT_OPS: TokenSet =
    TokenSet::new(&[EQ, PLUSEQ, MINUSEQ, STAREQ, SLASHEQ, CARETEQ, PERCENTEQ]);

impl SyntaxKind {
    /// Whitespace and comments: carried in the tree, skipped by the parser.
    pub fn is_trivia(self) -> bool {
        matches!(self, WHITESPACE | COMMENT)
    }

    pub fn is_token(self) -> bool {
        (self as u16) <= (EOF as u16)
    }

    pub fn is_keyword(self) -> bool {
        (VOID_KW as u16..=TRANSFORM_AS_TEXTURE_KW as u16).contains(&(self as u16))
    }

    /// Qualifiers and attributes that may precede a base type:
    /// `uniform varying signed unsigned unit transform_as_*`.
    pub fn is_type_qualifier(self) -> bool {
        TYPE_QUALIFIERS.contains(self)
    }

    /// Keywords that are a base type by themselves (`fixed` is handled apart).
    pub fn is_base_type_keyword(self) -> bool {
        BASE_TYPE_KEYWORDS.contains(self)
    }

    /// The shading-function return types.
    pub fn is_shading_keyword(self) -> bool {
        SHADING_KEYWORDS.contains(self)
    }

    /// Assignment operators (`= += -= *= /= ^= %=`).
    pub fn is_assignment_op(self) -> bool {
        ASSIGNMENT_OPS.contains(self)
    }

    /// A short human description for messages: `';'`, `identifier`, `end of file`.
    pub fn describe(self) -> String {
        match self {
            WHITESPACE => "whitespace".into(),
            COMMENT => "a comment".into(),
            INT_NUMBER | FLOAT_NUMBER => "a number".into(),
            STRING => "a string literal".into(),
            EINSTEIN => "an Einstein index".into(),
            IDENT => "an identifier".into(),
            ERROR_TOKEN => "an unknown character".into(),
            EOF => "end of file".into(),
            k => match k.text() {
                Some(t) if k.is_keyword() => format!("keyword '{t}'"),
                Some(t) => format!("'{t}'"),
                None => format!("{k:?}"),
            },
        }
    }

    fn from_raw_u16(raw: u16) -> SyntaxKind {
        if raw < __LAST as u16 {
            ALL_KINDS[raw as usize]
        } else {
            ERROR
        }
    }
}

impl From<SyntaxKind> for rowan::SyntaxKind {
    fn from(kind: SyntaxKind) -> Self {
        rowan::SyntaxKind(kind as u16)
    }
}

/// The rowan language of pfman trees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PfLanguage {}

impl rowan::Language for PfLanguage {
    type Kind = SyntaxKind;

    fn kind_from_raw(raw: rowan::SyntaxKind) -> SyntaxKind {
        SyntaxKind::from_raw_u16(raw.0)
    }

    fn kind_to_raw(kind: SyntaxKind) -> rowan::SyntaxKind {
        kind.into()
    }
}

/// A node of the pfman syntax tree.
pub type SyntaxNode = rowan::SyntaxNode<PfLanguage>;
/// A token of the pfman syntax tree.
pub type SyntaxToken = rowan::SyntaxToken<PfLanguage>;
/// A node or a token.
pub type SyntaxElement = rowan::SyntaxElement<PfLanguage>;

syntax_kinds! {
    trivia_and_literals {
        // ---- trivia ----
        /// Spaces, tabs, newlines.
        WHITESPACE,
        /// `// …` or `/* … */` (an unterminated block comment runs to the end of the file).
        COMMENT,

        // ---- literals and names ----
        /// `1`, `42`.
        INT_NUMBER,
        /// `1.`, `.5`, `1.5`, `1e-3`.
        FLOAT_NUMBER,
        /// `"…"` with C escapes.
        STRING,
        /// An Einstein summation index: `$1`, `$2`, …
        EINSTEIN,
        /// An identifier that is not a keyword.
        IDENT,
    }
    punctuation {
        L_PAREN = "(",
        R_PAREN = ")",
        L_BRACK = "[",
        R_BRACK = "]",
        L_CURLY = "{",
        R_CURLY = "}",
        SEMICOLON = ";",
        COMMA = ",",
        QUESTION = "?",
        COLON = ":",
        PLUS2 = "++",
        MINUS2 = "--",
        PLUS = "+",
        MINUS = "-",
        STAR = "*",
        SLASH = "/",
        PERCENT = "%",
        CARET = "^",
        BANG = "!",
        AMP = "&",
        PIPE = "|",
        AMP2 = "&&",
        PIPE2 = "||",
        SHL = "<<",
        SHR = ">>",
        LT = "<",
        LTEQ = "<=",
        GT = ">",
        GTEQ = ">=",
        EQ2 = "==",
        NEQ = "!=",
        EQ = "=",
        PLUSEQ = "+=",
        MINUSEQ = "-=",
        STAREQ = "*=",
        SLASHEQ = "/=",
        CARETEQ = "^=",
        /// (not in Figure 1; accepted as the assignment form of `%`)
        PERCENTEQ = "%=",
    }
    keywords {
        VOID_KW = "void",
        FLOAT_KW = "float",
        FIXED_KW = "fixed",
        SIGNED_KW = "signed",
        UNSIGNED_KW = "unsigned",
        UNIFORM_KW = "uniform",
        VARYING_KW = "varying",
        TYPEDEF_KW = "typedef",
        EXTERN_KW = "extern",
        RETURN_KW = "return",
        IF_KW = "if",
        ELSE_KW = "else",
        WHILE_KW = "while",
        DO_KW = "do",
        UNTIL_KW = "until",
        FOR_KW = "for",
        BREAK_KW = "break",
        CONTINUE_KW = "continue",
        ILLUMINANCE_KW = "illuminance",
        ILLUMINATE_KW = "illuminate",
        SOLAR_KW = "solar",
        SURFACE_KW = "surface",
        LIGHT_KW = "light",
        PRIMITIVE_KW = "primitive",
        INTERPOLATOR_KW = "interpolator",
        IMAGE_KW = "image",
        UNIT_KW = "unit",
        TRANSFORM_AS_VECTOR_KW = "transform_as_vector",
        TRANSFORM_AS_NORMAL_KW = "transform_as_normal",
        TRANSFORM_AS_POINT_KW = "transform_as_point",
        TRANSFORM_AS_PLANE_KW = "transform_as_plane",
        TRANSFORM_AS_TEXTURE_KW = "transform_as_texture",
    }
    special_tokens {
        /// Characters that start no token (and a `$` without digits).
        ERROR_TOKEN,
        /// End of input: seen by the parser, never stored in the tree.
        EOF,
    }
    nodes {
        /// The whole file.
        SOURCE_FILE,
        /// A function definition or prototype, with its optional `extern "C"` prefix.
        FUNCTION,
        /// `extern "C"` / `extern "C++"`.
        EXTERN_SPEC,
        /// `( param, … )` of a function.
        PARAM_LIST,
        /// One formal parameter: type, name, dimensions, default.
        PARAM,
        /// A type: qualifiers and attributes, base type, dimensions after the base.
        TYPE_REF,
        /// `fixed` or `fixed<size, exponent>`.
        FIXED_TYPE,
        /// `[ expr ]` in a type or declarator.
        ARRAY_DIM,
        /// The name being declared (function, parameter, variable, typedef).
        NAME,
        /// A name used: a variable, a function, or a typedef'd type.
        NAME_REF,
        /// `typedef type declarator, … ;`
        TYPEDEF,
        /// `type declarator, … ;` (global or local).
        VAR_DECL,
        /// One declared name with its dimensions and initializer.
        DECLARATOR,

        // statements
        BLOCK,
        EXPR_STMT,
        EMPTY_STMT,
        IF_STMT,
        WHILE_STMT,
        DO_STMT,
        FOR_STMT,
        BREAK_STMT,
        CONTINUE_STMT,
        RETURN_STMT,
        ILLUMINANCE_STMT,
        ILLUMINATE_STMT,
        SOLAR_STMT,

        // expressions
        LITERAL,
        EINSTEIN_INDEX,
        PAREN_EXPR,
        PREFIX_EXPR,
        POSTFIX_EXPR,
        /// Binary operators, including assignments and the comma operator.
        BIN_EXPR,
        /// `cond ? a : b`
        CONDITIONAL_EXPR,
        CAST_EXPR,
        CALL_EXPR,
        /// `( arg, … )` of a call or a shading statement.
        ARG_LIST,
        INDEX_EXPR,
        /// `{ e, … }`
        INLINE_ARRAY,

        /// Tokens the parser could not fit anywhere.
        ERROR,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_round_trip_covers_every_kind() {
        for raw in 0..(__LAST as u16) {
            assert_eq!(SyntaxKind::from_raw_u16(raw) as u16, raw);
        }
        assert_eq!(SyntaxKind::from_raw_u16(u16::MAX), ERROR);
    }

    #[test]
    fn keywords_round_trip() {
        for raw in (VOID_KW as u16)..=(TRANSFORM_AS_TEXTURE_KW as u16) {
            let kind = SyntaxKind::from_raw_u16(raw);
            let text = kind.text().unwrap_or_default();
            assert_eq!(SyntaxKind::from_keyword(text), Some(kind));
        }
    }

    #[test]
    fn keywords_lists_every_keyword_kind_once() {
        let kinds: Vec<SyntaxKind> = KEYWORDS
            .iter()
            .map(|k| SyntaxKind::from_keyword(k).expect("a keyword"))
            .collect();
        assert!(kinds.iter().all(|k| k.is_keyword()));
        let span = TRANSFORM_AS_TEXTURE_KW as u16 - VOID_KW as u16 + 1;
        assert_eq!(kinds.len(), span as usize);
        for (k, text) in kinds.iter().zip(KEYWORDS) {
            assert_eq!(k.text(), Some(*text));
        }
    }

    #[test]
    fn fixed_text_tokens_are_the_tokens_with_a_spelling() {
        let with_text: Vec<SyntaxKind> = ALL_KINDS
            .iter()
            .copied()
            .filter(|k| k.text().is_some())
            .collect();
        assert_eq!(with_text, SyntaxKind::FIXED_TEXT_TOKENS);
        assert!(with_text.iter().all(|k| k.is_token() && !k.is_trivia()));
        assert_eq!(with_text.first(), Some(&L_PAREN));
        assert_eq!(with_text.last(), Some(&TRANSFORM_AS_TEXTURE_KW));
    }
}
