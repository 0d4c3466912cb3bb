//! Syntax errors and their stable codes (the E00xx range).

use rowan::TextRange;

/// One syntax error: a stable code, a message in rustc's style, where it is,
/// and (usually) a line on how to fix it.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct SyntaxError {
    pub code: &'static str,
    pub message: String,
    pub range: TextRange,
    pub help: Option<String>,
}

impl SyntaxError {
    pub(crate) fn new(code: &'static str, message: impl Into<String>, range: TextRange) -> Self {
        SyntaxError {
            code,
            message: message.into(),
            range,
            help: None,
        }
    }

    /// An empty value to move real errors out of a list with.
    pub(crate) fn placeholder() -> Self {
        SyntaxError::new("", String::new(), TextRange::default())
    }

    pub(crate) fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
}

impl std::fmt::Display for SyntaxError {
    /// `error[E0001] at 10..10: expected ';' after the expression, found '}'`
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "error[{}] at {:?}: {}",
            self.code, self.range, self.message
        )
    }
}

impl std::error::Error for SyntaxError {}

/// The codes, named. Each is listed in `docs/diagnostics.md`.
pub mod codes {
    /// A `;` is missing (after an expression, declaration, `return`, prototype…).
    pub const EXPECTED_SEMICOLON: &str = "E0001";
    /// A `(` is not closed by a `)`.
    pub const EXPECTED_R_PAREN: &str = "E0002";
    /// A `{` is not closed by a `}`.
    pub const EXPECTED_R_CURLY: &str = "E0003";
    /// A `[` is not closed by a `]`.
    pub const EXPECTED_R_BRACK: &str = "E0004";
    /// An expression was needed (an operand, a condition, an initializer…).
    pub const EXPECTED_EXPR: &str = "E0005";
    /// A type was needed (after `typedef`, in a parameter list, after `extern "C"`).
    pub const EXPECTED_TYPE: &str = "E0006";
    /// A name was needed (after a type in a declaration, a parameter, a typedef).
    pub const EXPECTED_NAME: &str = "E0007";
    /// A `(` was needed after `if`, `while`, `for`, `until` or a shading statement.
    pub const EXPECTED_L_PAREN: &str = "E0008";
    /// Some other specific token was needed (`until`, `>`, `,`, `:`, `{`, `"C"`).
    pub const EXPECTED_TOKEN: &str = "E0009";
    /// Something that is not a function, prototype, typedef or declaration at top level.
    pub const EXPECTED_ITEM: &str = "E0010";
    /// Something that cannot start a statement inside a block.
    pub const EXPECTED_STMT: &str = "E0011";
    /// Expressions or statements nested deeper than the parser's limit.
    pub const TOO_DEEP: &str = "E0012";
    /// A `/*` comment with no `*/`.
    pub const UNTERMINATED_COMMENT: &str = "E0013";
    /// A string literal with no closing `"` on its line.
    pub const UNTERMINATED_STRING: &str = "E0014";
    /// A backslash escape that C does not define.
    pub const BAD_ESCAPE: &str = "E0015";
    /// A character that starts no token.
    pub const UNKNOWN_CHAR: &str = "E0016";
    /// A number with an exponent marker but no exponent digits (`1e`, `2.5e+`).
    pub const BAD_NUMBER: &str = "E0017";
    /// A `$` not followed by the digits of an Einstein index.
    pub const BAD_EINSTEIN: &str = "E0018";
    /// `illuminance`, `illuminate` or `solar` with a number of arguments it has no form for.
    pub const SHADING_STMT_ARITY: &str = "E0019";
    /// `extern` naming a language other than `"C"` or `"C++"`.
    pub const BAD_EXTERN_LANG: &str = "E0020";
    /// `else` with no `if`, or `until` with no `do`.
    pub const DANGLING_KEYWORD: &str = "E0021";
}

/// Every code this crate can emit.
pub const DIAGNOSTIC_CODES: &[&str] = &[
    codes::EXPECTED_SEMICOLON,
    codes::EXPECTED_R_PAREN,
    codes::EXPECTED_R_CURLY,
    codes::EXPECTED_R_BRACK,
    codes::EXPECTED_EXPR,
    codes::EXPECTED_TYPE,
    codes::EXPECTED_NAME,
    codes::EXPECTED_L_PAREN,
    codes::EXPECTED_TOKEN,
    codes::EXPECTED_ITEM,
    codes::EXPECTED_STMT,
    codes::TOO_DEEP,
    codes::UNTERMINATED_COMMENT,
    codes::UNTERMINATED_STRING,
    codes::BAD_ESCAPE,
    codes::UNKNOWN_CHAR,
    codes::BAD_NUMBER,
    codes::BAD_EINSTEIN,
    codes::SHADING_STMT_ARITY,
    codes::BAD_EXTERN_LANG,
    codes::DANGLING_KEYWORD,
];
