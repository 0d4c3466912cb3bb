//! Typed views over the CST. Every accessor returns `Option` (or an iterator):
//! the tree may be broken, and a missing piece is simply absent.
//!
//! Layout (children in order; `?` optional, `*` repeated):
//! - `SourceFile`: items ([`Item`]: `Function`, `Typedef`, `VarDecl`, `ERROR`).
//! - `Function`: `ExternSpec`? `TypeRef` `Name` `ParamList` (`Block` | `;`).
//! - `Param`: `TypeRef` `Name`? `ArrayDim`* (`=` default `Expr`)?
//! - `TypeRef`: qualifier/attribute tokens* (keyword | `FixedType` | `NameRef`) `ArrayDim`*.
//! - `VarDecl` / `Typedef`: `TypeRef` `Declarator` (`,` `Declarator`)* `;`;
//!   `Declarator`: `Name` `ArrayDim`* (`=` `Expr`)?
//! - statements ([`Stmt`]) and expressions ([`Expr`]) as the grammar in `grammar.rs`.

use rowan::TextRange;

use crate::SyntaxKind::{self, *};
use crate::{SyntaxElement, SyntaxNode, SyntaxToken};

/// A typed view of a node of one kind.
pub trait AstNode: Sized {
    fn can_cast(kind: SyntaxKind) -> bool;
    fn cast(node: SyntaxNode) -> Option<Self>;
    fn syntax(&self) -> &SyntaxNode;
    fn range(&self) -> TextRange {
        self.syntax().text_range()
    }
}

fn child<N: AstNode>(parent: &SyntaxNode) -> Option<N> {
    parent.children().find_map(N::cast)
}

fn children<N: AstNode>(parent: &SyntaxNode) -> impl Iterator<Item = N> + use<N> {
    parent.children().filter_map(N::cast)
}

fn token(parent: &SyntaxNode, kind: SyntaxKind) -> Option<SyntaxToken> {
    parent
        .children_with_tokens()
        .filter_map(SyntaxElement::into_token)
        .find(|t| t.kind() == kind)
}

fn tokens(parent: &SyntaxNode) -> impl Iterator<Item = SyntaxToken> + use<> {
    parent
        .children_with_tokens()
        .filter_map(SyntaxElement::into_token)
        .filter(|t| !t.kind().is_trivia())
}

/// Children of `parent` of type `N` that come after the first token of `kind`.
fn child_after<N: AstNode>(parent: &SyntaxNode, kind: SyntaxKind) -> Option<N> {
    parent
        .children_with_tokens()
        .skip_while(|e| e.kind() != kind)
        .filter_map(SyntaxElement::into_node)
        .find_map(N::cast)
}

/// Children of `parent` of type `N` that come before the first token of `kind`.
fn child_before<N: AstNode>(parent: &SyntaxNode, kind: SyntaxKind) -> Option<N> {
    parent
        .children_with_tokens()
        .take_while(|e| e.kind() != kind)
        .filter_map(SyntaxElement::into_node)
        .find_map(N::cast)
}

macro_rules! ast_node {
    ($(#[$attr:meta])* $name:ident, $kind:ident) => {
        $(#[$attr])*
        #[derive(Clone, Debug, PartialEq, Eq, Hash)]
        pub struct $name(SyntaxNode);

        impl AstNode for $name {
            fn can_cast(kind: SyntaxKind) -> bool {
                kind == $kind
            }
            fn cast(node: SyntaxNode) -> Option<Self> {
                (node.kind() == $kind).then(|| $name(node))
            }
            fn syntax(&self) -> &SyntaxNode {
                &self.0
            }
        }
    };
}

macro_rules! ast_enum {
    ($(#[$attr:meta])* $name:ident { $($variant:ident),* $(,)? }) => {
        $(#[$attr])*
        #[derive(Clone, Debug, PartialEq, Eq, Hash)]
        pub enum $name {
            $($variant($variant),)*
        }

        impl AstNode for $name {
            fn can_cast(kind: SyntaxKind) -> bool {
                $($variant::can_cast(kind))||*
            }
            fn cast(node: SyntaxNode) -> Option<Self> {
                $(if $variant::can_cast(node.kind()) {
                    return $variant::cast(node).map($name::$variant);
                })*
                None
            }
            fn syntax(&self) -> &SyntaxNode {
                match self {
                    $($name::$variant(n) => n.syntax(),)*
                }
            }
        }

        $(impl From<$variant> for $name {
            fn from(n: $variant) -> Self {
                $name::$variant(n)
            }
        })*
    };
}

// ---------------------------------------------------------------- items

ast_node!(
    /// The whole file.
    SourceFile, SOURCE_FILE
);
ast_node!(
    /// A function definition (with a body) or prototype (ending in `;`).
    Function, FUNCTION
);
ast_node!(
    /// `extern "C"` / `extern "C++"`.
    ExternSpec, EXTERN_SPEC
);
ast_node!(ParamList, PARAM_LIST);
ast_node!(Param, PARAM);
ast_node!(
    /// A type: qualifiers and attributes, base, dimensions after the base.
    TypeRef, TYPE_REF
);
ast_node!(
    /// `fixed` or `fixed<size, exponent>`.
    FixedType, FIXED_TYPE
);
ast_node!(
    /// `[ expr ]` (the expression may be absent: `[]`).
    ArrayDim, ARRAY_DIM
);
ast_node!(
    /// A declared name.
    Name, NAME
);
ast_node!(
    /// A used name (variable, function, typedef'd type).
    NameRef, NAME_REF
);
ast_node!(
    /// `typedef type declarator, … ;`
    Typedef, TYPEDEF
);
ast_node!(
    /// `type declarator, … ;`
    VarDecl, VAR_DECL
);
ast_node!(
    /// `name dims* (= init)?`
    Declarator, DECLARATOR
);
ast_node!(
    /// Tokens the parser could not place.
    ErrorNode, ERROR
);

ast_enum!(
    /// A top-level item.
    Item { Function, Typedef, VarDecl, ErrorNode }
);

impl SourceFile {
    pub(crate) fn new_unchecked(node: SyntaxNode) -> SourceFile {
        SourceFile(node)
    }
    pub fn items(&self) -> impl Iterator<Item = Item> + use<> {
        children(&self.0)
    }
    pub fn functions(&self) -> impl Iterator<Item = Function> + use<> {
        children(&self.0)
    }
    pub fn typedefs(&self) -> impl Iterator<Item = Typedef> + use<> {
        children(&self.0)
    }
    /// Global declarations (`uniform float PI = 3.14159;`).
    pub fn var_decls(&self) -> impl Iterator<Item = VarDecl> + use<> {
        children(&self.0)
    }
}

/// The special return types of shading functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShadingKind {
    Surface,
    Light,
    Primitive,
    Interpolator,
    Image,
}

impl ShadingKind {
    /// The keyword: `surface`, `light`, ….
    pub fn as_str(self) -> &'static str {
        match self {
            ShadingKind::Surface => "surface",
            ShadingKind::Light => "light",
            ShadingKind::Primitive => "primitive",
            ShadingKind::Interpolator => "interpolator",
            ShadingKind::Image => "image",
        }
    }
}

impl Function {
    pub fn extern_spec(&self) -> Option<ExternSpec> {
        child(&self.0)
    }
    pub fn ret_type(&self) -> Option<TypeRef> {
        child(&self.0)
    }
    pub fn name(&self) -> Option<Name> {
        child(&self.0)
    }
    pub fn param_list(&self) -> Option<ParamList> {
        child(&self.0)
    }
    pub fn params(&self) -> impl Iterator<Item = Param> + use<> {
        self.param_list()
            .into_iter()
            .flat_map(|l| l.params().collect::<Vec<_>>())
    }
    pub fn body(&self) -> Option<Block> {
        child(&self.0)
    }
    /// A prototype: no body (it ends in `;`, or is broken before its body).
    pub fn is_prototype(&self) -> bool {
        self.body().is_none()
    }
    pub fn semicolon_token(&self) -> Option<SyntaxToken> {
        token(&self.0, SEMICOLON)
    }
    /// `surface`, `light`, … when the return type is one of them.
    pub fn shading_kind(&self) -> Option<ShadingKind> {
        match self.ret_type()?.base()? {
            BaseType::Shading(k) => Some(k),
            _ => None,
        }
    }
    /// The language of an `extern "C"` / `extern "C++"` prefix.
    pub fn linkage(&self) -> Option<Linkage> {
        self.extern_spec()?.linkage()
    }
}

/// The language an `extern` names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Linkage {
    C,
    Cpp,
}

impl ExternSpec {
    pub fn extern_token(&self) -> Option<SyntaxToken> {
        token(&self.0, EXTERN_KW)
    }
    pub fn string_token(&self) -> Option<SyntaxToken> {
        token(&self.0, STRING)
    }
    /// `Some(C)` for `"C"`, `Some(Cpp)` for `"C++"`, `None` otherwise.
    pub fn linkage(&self) -> Option<Linkage> {
        match self.string_token()?.text() {
            "\"C\"" => Some(Linkage::C),
            "\"C++\"" => Some(Linkage::Cpp),
            _ => None,
        }
    }
}

impl ParamList {
    pub fn params(&self) -> impl Iterator<Item = Param> + use<> {
        children(&self.0)
    }
    pub fn l_paren_token(&self) -> Option<SyntaxToken> {
        token(&self.0, L_PAREN)
    }
    pub fn r_paren_token(&self) -> Option<SyntaxToken> {
        token(&self.0, R_PAREN)
    }
}

impl Param {
    pub fn ty(&self) -> Option<TypeRef> {
        child(&self.0)
    }
    pub fn name(&self) -> Option<Name> {
        child(&self.0)
    }
    /// Dimensions written after the name (outer dimensions).
    pub fn dims(&self) -> impl Iterator<Item = ArrayDim> + use<> {
        children(&self.0)
    }
    pub fn eq_token(&self) -> Option<SyntaxToken> {
        token(&self.0, EQ)
    }
    /// The default value (`float Ka = 1`).
    pub fn default_value(&self) -> Option<Expr> {
        child_after(&self.0, EQ)
    }
}

/// A qualifier or attribute on a type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Qualifier {
    Uniform,
    Varying,
    Signed,
    Unsigned,
    Unit,
    TransformAsVector,
    TransformAsNormal,
    TransformAsPoint,
    TransformAsPlane,
    TransformAsTexture,
}

impl Qualifier {
    pub fn from_kind(kind: SyntaxKind) -> Option<Qualifier> {
        Some(match kind {
            UNIFORM_KW => Qualifier::Uniform,
            VARYING_KW => Qualifier::Varying,
            SIGNED_KW => Qualifier::Signed,
            UNSIGNED_KW => Qualifier::Unsigned,
            UNIT_KW => Qualifier::Unit,
            TRANSFORM_AS_VECTOR_KW => Qualifier::TransformAsVector,
            TRANSFORM_AS_NORMAL_KW => Qualifier::TransformAsNormal,
            TRANSFORM_AS_POINT_KW => Qualifier::TransformAsPoint,
            TRANSFORM_AS_PLANE_KW => Qualifier::TransformAsPlane,
            TRANSFORM_AS_TEXTURE_KW => Qualifier::TransformAsTexture,
            _ => return None,
        })
    }
}

/// The base of a type, without qualifiers or dimensions.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum BaseType {
    Void,
    Float,
    /// `fixed` or `fixed<size, exponent>`.
    Fixed(FixedType),
    /// `surface`, `light`, … (return types of shading functions).
    Shading(ShadingKind),
    /// A typedef'd name.
    Named(NameRef),
}

impl TypeRef {
    /// The base type (`None` when the tree is broken there, as in `uniform x`).
    pub fn base(&self) -> Option<BaseType> {
        if let Some(f) = self.fixed_type() {
            return Some(BaseType::Fixed(f));
        }
        if let Some(n) = self.type_name() {
            return Some(BaseType::Named(n));
        }
        Some(match self.base_keyword()?.kind() {
            VOID_KW => BaseType::Void,
            FLOAT_KW => BaseType::Float,
            SURFACE_KW => BaseType::Shading(ShadingKind::Surface),
            LIGHT_KW => BaseType::Shading(ShadingKind::Light),
            PRIMITIVE_KW => BaseType::Shading(ShadingKind::Primitive),
            INTERPOLATOR_KW => BaseType::Shading(ShadingKind::Interpolator),
            IMAGE_KW => BaseType::Shading(ShadingKind::Image),
            _ => return None,
        })
    }

    /// Qualifier and attribute tokens, in order.
    pub fn qualifier_tokens(&self) -> impl Iterator<Item = SyntaxToken> + use<> {
        tokens(&self.0).filter(|t| t.kind().is_type_qualifier())
    }
    pub fn qualifiers(&self) -> impl Iterator<Item = (Qualifier, SyntaxToken)> + use<> {
        self.qualifier_tokens()
            .filter_map(|t| Qualifier::from_kind(t.kind()).map(|q| (q, t)))
    }
    pub fn has_qualifier(&self, q: Qualifier) -> bool {
        self.qualifiers().any(|(x, _)| x == q)
    }
    /// `void`, `float`, `surface`, `light`, `primitive`, `interpolator`, `image`.
    pub fn base_keyword(&self) -> Option<SyntaxToken> {
        tokens(&self.0).find(|t| t.kind().is_base_type_keyword())
    }
    pub fn fixed_type(&self) -> Option<FixedType> {
        child(&self.0)
    }
    /// A typedef'd name used as the base type.
    pub fn type_name(&self) -> Option<NameRef> {
        child(&self.0)
    }
    /// Dimensions written after the base type (inner dimensions).
    pub fn dims(&self) -> impl Iterator<Item = ArrayDim> + use<> {
        children(&self.0)
    }
}

impl FixedType {
    pub fn fixed_token(&self) -> Option<SyntaxToken> {
        token(&self.0, FIXED_KW)
    }
    /// Whether `<…>` follows (`false` for a bare, automatic `fixed`).
    pub fn has_args(&self) -> bool {
        token(&self.0, LT).is_some()
    }
    /// The size argument (before the `,`; the first argument if the `,` is missing).
    pub fn size(&self) -> Option<Expr> {
        match token(&self.0, COMMA) {
            Some(_) => child_before(&self.0, COMMA),
            None => child(&self.0),
        }
    }
    /// The exponent argument (after the `,`; the second argument if it is missing).
    pub fn exponent(&self) -> Option<Expr> {
        match token(&self.0, COMMA) {
            Some(_) => child_after(&self.0, COMMA),
            None => children(&self.0).nth(1),
        }
    }
}

impl ArrayDim {
    pub fn expr(&self) -> Option<Expr> {
        child(&self.0)
    }
}

impl Name {
    /// The name's token: an identifier (or, in a broken declaration that used
    /// a keyword as a name, that keyword).
    pub fn ident_token(&self) -> Option<SyntaxToken> {
        tokens(&self.0).next()
    }
    pub fn text(&self) -> String {
        self.ident_token()
            .map(|t| t.text().to_string())
            .unwrap_or_default()
    }
}

impl NameRef {
    /// The name's token: an identifier (or a keyword misused as a name).
    pub fn ident_token(&self) -> Option<SyntaxToken> {
        tokens(&self.0).next()
    }
    pub fn text(&self) -> String {
        self.ident_token()
            .map(|t| t.text().to_string())
            .unwrap_or_default()
    }
}

impl Typedef {
    pub fn ty(&self) -> Option<TypeRef> {
        child(&self.0)
    }
    pub fn declarators(&self) -> impl Iterator<Item = Declarator> + use<> {
        children(&self.0)
    }
}

impl VarDecl {
    pub fn extern_spec(&self) -> Option<ExternSpec> {
        child(&self.0)
    }
    pub fn ty(&self) -> Option<TypeRef> {
        child(&self.0)
    }
    pub fn declarators(&self) -> impl Iterator<Item = Declarator> + use<> {
        children(&self.0)
    }
}

impl Declarator {
    pub fn name(&self) -> Option<Name> {
        child(&self.0)
    }
    /// Dimensions written after the name (outer dimensions).
    pub fn dims(&self) -> impl Iterator<Item = ArrayDim> + use<> {
        children(&self.0)
    }
    pub fn eq_token(&self) -> Option<SyntaxToken> {
        token(&self.0, EQ)
    }
    pub fn initializer(&self) -> Option<Expr> {
        child_after(&self.0, EQ)
    }
}

// ---------------------------------------------------------------- statements

ast_node!(Block, BLOCK);
ast_node!(ExprStmt, EXPR_STMT);
ast_node!(EmptyStmt, EMPTY_STMT);
ast_node!(IfStmt, IF_STMT);
ast_node!(WhileStmt, WHILE_STMT);
ast_node!(
    /// `do body until (condition);`
    DoStmt, DO_STMT
);
ast_node!(ForStmt, FOR_STMT);
ast_node!(BreakStmt, BREAK_STMT);
ast_node!(ContinueStmt, CONTINUE_STMT);
ast_node!(ReturnStmt, RETURN_STMT);
ast_node!(
    /// `illuminance ()`, `(position)` or `(position, axis, angle)` + body.
    IlluminanceStmt, ILLUMINANCE_STMT
);
ast_node!(
    /// `illuminate (position)` or `(position, axis, angle)` + body.
    IlluminateStmt, ILLUMINATE_STMT
);
ast_node!(
    /// `solar ()` or `(axis, angle)` + body.
    SolarStmt, SOLAR_STMT
);

ast_enum!(
    /// A statement (a declaration or typedef is one too).
    Stmt {
        Block,
        ExprStmt,
        EmptyStmt,
        VarDecl,
        Typedef,
        IfStmt,
        WhileStmt,
        DoStmt,
        ForStmt,
        BreakStmt,
        ContinueStmt,
        ReturnStmt,
        IlluminanceStmt,
        IlluminateStmt,
        SolarStmt,
        ErrorNode,
    }
);

impl Block {
    pub fn stmts(&self) -> impl Iterator<Item = Stmt> + use<> {
        children(&self.0)
    }
    pub fn l_curly_token(&self) -> Option<SyntaxToken> {
        token(&self.0, L_CURLY)
    }
    pub fn r_curly_token(&self) -> Option<SyntaxToken> {
        token(&self.0, R_CURLY)
    }
}

impl ExprStmt {
    pub fn expr(&self) -> Option<Expr> {
        child(&self.0)
    }
}

impl IfStmt {
    pub fn condition(&self) -> Option<Expr> {
        child(&self.0)
    }
    pub fn then_branch(&self) -> Option<Stmt> {
        child_before(&self.0, ELSE_KW)
    }
    pub fn else_token(&self) -> Option<SyntaxToken> {
        token(&self.0, ELSE_KW)
    }
    pub fn else_branch(&self) -> Option<Stmt> {
        self.else_token()?;
        child_after(&self.0, ELSE_KW)
    }
}

impl WhileStmt {
    pub fn condition(&self) -> Option<Expr> {
        child(&self.0)
    }
    pub fn body(&self) -> Option<Stmt> {
        child(&self.0)
    }
}

impl DoStmt {
    pub fn body(&self) -> Option<Stmt> {
        child(&self.0)
    }
    pub fn until_token(&self) -> Option<SyntaxToken> {
        token(&self.0, UNTIL_KW)
    }
    /// The condition after `until` (the loop ends once it holds).
    pub fn condition(&self) -> Option<Expr> {
        self.until_token()?;
        child_after(&self.0, UNTIL_KW)
    }
}

impl ForStmt {
    /// The expression of the `n`th part of `for (init; cond; step)`.
    fn part(&self, n: usize) -> Option<Expr> {
        let mut seen = 0;
        let mut inside = false;
        for e in self.0.children_with_tokens() {
            match e.kind() {
                L_PAREN if !inside => inside = true,
                R_PAREN if inside => return None,
                SEMICOLON if inside => seen += 1,
                _ => {
                    if let (true, Some(node)) = (inside, e.into_node())
                        && seen == n
                    {
                        return Expr::cast(node);
                    }
                }
            }
        }
        None
    }
    pub fn init(&self) -> Option<Expr> {
        self.part(0)
    }
    /// A declaration written as the initialization (`for (float i = 0; …)`):
    /// not pfman, reported as an error, kept so that the names resolve.
    pub fn init_decl(&self) -> Option<VarDecl> {
        // inside the parentheses, before the first `;`
        let mut inside = false;
        for e in self.0.children_with_tokens() {
            match e.kind() {
                L_PAREN if !inside => inside = true,
                R_PAREN | SEMICOLON if inside => return None,
                _ => {
                    if let (true, Some(node)) = (inside, e.into_node()) {
                        return VarDecl::cast(node);
                    }
                }
            }
        }
        None
    }
    pub fn condition(&self) -> Option<Expr> {
        self.part(1)
    }
    pub fn step(&self) -> Option<Expr> {
        self.part(2)
    }
    /// The loop body: the statement after `for (…)` (not a declaration written
    /// as the initialization).
    pub fn body(&self) -> Option<Stmt> {
        let init = self.init_decl().map(|d| d.syntax().clone());
        self.0
            .children()
            .filter(|n| Some(n) != init.as_ref())
            .filter_map(Stmt::cast)
            .last()
    }
}

impl BreakStmt {
    pub fn break_token(&self) -> Option<SyntaxToken> {
        token(&self.0, BREAK_KW)
    }
}

impl ContinueStmt {
    pub fn continue_token(&self) -> Option<SyntaxToken> {
        token(&self.0, CONTINUE_KW)
    }
}

impl ReturnStmt {
    pub fn return_token(&self) -> Option<SyntaxToken> {
        token(&self.0, RETURN_KW)
    }
    pub fn expr(&self) -> Option<Expr> {
        child(&self.0)
    }
}

macro_rules! shading_stmt {
    ($name:ident, $kw:ident) => {
        impl $name {
            pub fn keyword_token(&self) -> Option<SyntaxToken> {
                token(&self.0, $kw)
            }
            pub fn arg_list(&self) -> Option<ArgList> {
                child(&self.0)
            }
            pub fn args(&self) -> impl Iterator<Item = Expr> + use<> {
                self.arg_list()
                    .into_iter()
                    .flat_map(|l| l.args().collect::<Vec<_>>())
            }
            pub fn body(&self) -> Option<Stmt> {
                child(&self.0)
            }
        }
    };
}
shading_stmt!(IlluminanceStmt, ILLUMINANCE_KW);
shading_stmt!(IlluminateStmt, ILLUMINATE_KW);
shading_stmt!(SolarStmt, SOLAR_KW);

impl IlluminanceStmt {
    /// The position, in the one- and three-argument forms.
    pub fn position(&self) -> Option<Expr> {
        self.args().next()
    }
    pub fn axis(&self) -> Option<Expr> {
        self.args().nth(1)
    }
    pub fn angle(&self) -> Option<Expr> {
        self.args().nth(2)
    }
}

impl IlluminateStmt {
    pub fn position(&self) -> Option<Expr> {
        self.args().next()
    }
    pub fn axis(&self) -> Option<Expr> {
        self.args().nth(1)
    }
    pub fn angle(&self) -> Option<Expr> {
        self.args().nth(2)
    }
}

impl SolarStmt {
    pub fn axis(&self) -> Option<Expr> {
        self.args().next()
    }
    pub fn angle(&self) -> Option<Expr> {
        self.args().nth(1)
    }
}

// ---------------------------------------------------------------- expressions

ast_node!(
    /// A number or string literal.
    Literal, LITERAL
);
ast_node!(
    /// `$1`, `$2`, …
    EinsteinIndex, EINSTEIN_INDEX
);
ast_node!(ParenExpr, PAREN_EXPR);
ast_node!(PrefixExpr, PREFIX_EXPR);
ast_node!(PostfixExpr, POSTFIX_EXPR);
ast_node!(
    /// Binary operators, assignments and the comma operator.
    BinExpr, BIN_EXPR
);
ast_node!(
    /// `cond ? a : b`
    ConditionalExpr, CONDITIONAL_EXPR
);
ast_node!(
    /// `(type) expr`
    CastExpr, CAST_EXPR
);
ast_node!(CallExpr, CALL_EXPR);
ast_node!(ArgList, ARG_LIST);
ast_node!(IndexExpr, INDEX_EXPR);
ast_node!(
    /// `{ e, … }`
    InlineArray, INLINE_ARRAY
);

ast_enum!(
    /// Any expression (an `ERROR` node where one was expected and broken).
    Expr {
        Literal,
        NameRef,
        EinsteinIndex,
        ParenExpr,
        PrefixExpr,
        PostfixExpr,
        BinExpr,
        ConditionalExpr,
        CastExpr,
        CallExpr,
        IndexExpr,
        InlineArray,
        ErrorNode,
    }
);

/// What a literal is.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum LiteralKind {
    Int,
    Float,
    String,
}

impl Literal {
    pub fn token(&self) -> Option<SyntaxToken> {
        tokens(&self.0).next()
    }
    pub fn kind(&self) -> Option<LiteralKind> {
        Some(match self.token()?.kind() {
            INT_NUMBER => LiteralKind::Int,
            FLOAT_NUMBER => LiteralKind::Float,
            STRING => LiteralKind::String,
            _ => return None,
        })
    }
    /// The value of a number literal (`None` for strings or malformed numbers).
    pub fn number_value(&self) -> Option<f64> {
        let t = self.token()?;
        match t.kind() {
            INT_NUMBER | FLOAT_NUMBER => t.text().parse().ok(),
            _ => None,
        }
    }
    /// The value of an integer literal, if it fits in `u64`.
    pub fn int_value(&self) -> Option<u64> {
        let t = self.token()?;
        (t.kind() == INT_NUMBER).then(|| t.text().parse().ok())?
    }
    /// The contents of a string literal with escapes decoded.
    pub fn string_value(&self) -> Option<String> {
        let t = self.token()?;
        (t.kind() == STRING).then(|| unescape(t.text()))
    }
}

fn unescape(quoted: &str) -> String {
    let inner = quoted.strip_prefix('"').unwrap_or(quoted);
    let inner = inner.strip_suffix('"').unwrap_or(inner);
    let mut out = String::with_capacity(inner.len());
    let mut chars = inner.chars().peekable();
    while let Some(c) = chars.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        match chars.next() {
            Some('n') => out.push('\n'),
            Some('t') => out.push('\t'),
            Some('r') => out.push('\r'),
            Some('a') => out.push('\u{7}'),
            Some('b') => out.push('\u{8}'),
            Some('f') => out.push('\u{c}'),
            Some('v') => out.push('\u{b}'),
            Some('x') => {
                let mut v = 0u32;
                while let Some(d) = chars.peek().and_then(|c| c.to_digit(16)) {
                    v = v.wrapping_mul(16).wrapping_add(d);
                    chars.next();
                }
                out.push(char::from_u32(v & 0xff).unwrap_or('\u{fffd}'));
            }
            Some(d @ '0'..='7') => {
                let mut v = d.to_digit(8).unwrap_or(0);
                for _ in 0..2 {
                    match chars.peek().and_then(|c| c.to_digit(8)) {
                        Some(x) => {
                            v = v * 8 + x;
                            chars.next();
                        }
                        None => break,
                    }
                }
                out.push(char::from_u32(v & 0xff).unwrap_or('\u{fffd}'));
            }
            Some(other) => out.push(other),
            None => out.push('\\'),
        }
    }
    out
}

impl EinsteinIndex {
    pub fn token(&self) -> Option<SyntaxToken> {
        token(&self.0, EINSTEIN)
    }
    /// `1` for `$1`.
    pub fn index(&self) -> Option<u32> {
        self.token()?.text().get(1..)?.parse().ok()
    }
}

impl ParenExpr {
    pub fn expr(&self) -> Option<Expr> {
        child(&self.0)
    }
}

/// A prefix operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PrefixOp {
    Inc,
    Dec,
    Neg,
    Not,
}

impl PrefixExpr {
    pub fn op_token(&self) -> Option<SyntaxToken> {
        tokens(&self.0).next()
    }
    pub fn op_kind(&self) -> Option<PrefixOp> {
        Some(match self.op_token()?.kind() {
            PLUS2 => PrefixOp::Inc,
            MINUS2 => PrefixOp::Dec,
            MINUS => PrefixOp::Neg,
            BANG => PrefixOp::Not,
            _ => return None,
        })
    }
    pub fn operand(&self) -> Option<Expr> {
        child(&self.0)
    }
}

/// A postfix operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PostfixOp {
    Inc,
    Dec,
}

impl PostfixExpr {
    pub fn operand(&self) -> Option<Expr> {
        child(&self.0)
    }
    pub fn op_token(&self) -> Option<SyntaxToken> {
        tokens(&self.0).find(|t| matches!(t.kind(), PLUS2 | MINUS2))
    }
    pub fn op_kind(&self) -> Option<PostfixOp> {
        Some(match self.op_token()?.kind() {
            PLUS2 => PostfixOp::Inc,
            MINUS2 => PostfixOp::Dec,
            _ => return None,
        })
    }
}

/// A binary operator of Figure 1 (assignments and `,` included).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    /// `^`: xor / cross product / wedge product.
    Caret,
    Mul,
    Div,
    Rem,
    Add,
    Sub,
    BitAnd,
    BitOr,
    Shl,
    Shr,
    Lt,
    Le,
    Ge,
    Gt,
    Eq,
    Ne,
    And,
    Or,
    Assign,
    AddAssign,
    SubAssign,
    MulAssign,
    DivAssign,
    CaretAssign,
    RemAssign,
    Comma,
}

impl BinOp {
    pub fn from_kind(kind: SyntaxKind) -> Option<BinOp> {
        Some(match kind {
            CARET => BinOp::Caret,
            STAR => BinOp::Mul,
            SLASH => BinOp::Div,
            PERCENT => BinOp::Rem,
            PLUS => BinOp::Add,
            MINUS => BinOp::Sub,
            AMP => BinOp::BitAnd,
            PIPE => BinOp::BitOr,
            SHL => BinOp::Shl,
            SHR => BinOp::Shr,
            LT => BinOp::Lt,
            LTEQ => BinOp::Le,
            GTEQ => BinOp::Ge,
            GT => BinOp::Gt,
            EQ2 => BinOp::Eq,
            NEQ => BinOp::Ne,
            AMP2 => BinOp::And,
            PIPE2 => BinOp::Or,
            EQ => BinOp::Assign,
            PLUSEQ => BinOp::AddAssign,
            MINUSEQ => BinOp::SubAssign,
            STAREQ => BinOp::MulAssign,
            SLASHEQ => BinOp::DivAssign,
            CARETEQ => BinOp::CaretAssign,
            PERCENTEQ => BinOp::RemAssign,
            COMMA => BinOp::Comma,
            _ => return None,
        })
    }

    pub fn is_assignment(self) -> bool {
        matches!(
            self,
            BinOp::Assign
                | BinOp::AddAssign
                | BinOp::SubAssign
                | BinOp::MulAssign
                | BinOp::DivAssign
                | BinOp::CaretAssign
                | BinOp::RemAssign
        )
    }

    /// For a compound assignment, the operator it applies (`+=` → `+`).
    pub fn compound_op(self) -> Option<BinOp> {
        Some(match self {
            BinOp::AddAssign => BinOp::Add,
            BinOp::SubAssign => BinOp::Sub,
            BinOp::MulAssign => BinOp::Mul,
            BinOp::DivAssign => BinOp::Div,
            BinOp::CaretAssign => BinOp::Caret,
            BinOp::RemAssign => BinOp::Rem,
            _ => return None,
        })
    }

    pub fn is_comparison(self) -> bool {
        matches!(
            self,
            BinOp::Lt | BinOp::Le | BinOp::Ge | BinOp::Gt | BinOp::Eq | BinOp::Ne
        )
    }
}

impl BinExpr {
    /// The operator token: the first non-trivia token that is a direct child.
    pub fn op_token(&self) -> Option<SyntaxToken> {
        tokens(&self.0).find(|t| BinOp::from_kind(t.kind()).is_some())
    }
    pub fn op_kind(&self) -> Option<BinOp> {
        BinOp::from_kind(self.op_token()?.kind())
    }
    pub fn lhs(&self) -> Option<Expr> {
        let op = self.op_token()?;
        self.0
            .children_with_tokens()
            .take_while(|e| e.as_token() != Some(&op))
            .filter_map(SyntaxElement::into_node)
            .find_map(Expr::cast)
    }
    pub fn rhs(&self) -> Option<Expr> {
        let op = self.op_token()?;
        self.0
            .children_with_tokens()
            .skip_while(|e| e.as_token() != Some(&op))
            .filter_map(SyntaxElement::into_node)
            .find_map(Expr::cast)
    }
}

impl ConditionalExpr {
    pub fn condition(&self) -> Option<Expr> {
        child_before(&self.0, QUESTION)
    }
    pub fn then_expr(&self) -> Option<Expr> {
        let q = token(&self.0, QUESTION)?;
        self.0
            .children_with_tokens()
            .skip_while(|e| e.as_token() != Some(&q))
            .take_while(|e| e.kind() != COLON)
            .filter_map(SyntaxElement::into_node)
            .find_map(Expr::cast)
    }
    pub fn else_expr(&self) -> Option<Expr> {
        token(&self.0, COLON)?;
        child_after(&self.0, COLON)
    }
}

impl CastExpr {
    pub fn ty(&self) -> Option<TypeRef> {
        child(&self.0)
    }
    pub fn expr(&self) -> Option<Expr> {
        child(&self.0)
    }
}

impl CallExpr {
    pub fn callee(&self) -> Option<Expr> {
        child(&self.0)
    }
    /// The called name, when the callee is a plain name (`diffuse(N)`).
    pub fn callee_name(&self) -> Option<NameRef> {
        match self.callee()? {
            Expr::NameRef(n) => Some(n),
            _ => None,
        }
    }
    pub fn arg_list(&self) -> Option<ArgList> {
        child(&self.0)
    }
    pub fn args(&self) -> impl Iterator<Item = Expr> + use<> {
        self.arg_list()
            .into_iter()
            .flat_map(|l| l.args().collect::<Vec<_>>())
    }
}

impl ArgList {
    pub fn args(&self) -> impl Iterator<Item = Expr> + use<> {
        children(&self.0)
    }
}

impl IndexExpr {
    pub fn base(&self) -> Option<Expr> {
        child_before(&self.0, L_BRACK)
    }
    pub fn index(&self) -> Option<Expr> {
        child_after(&self.0, L_BRACK)
    }
}

impl InlineArray {
    pub fn elements(&self) -> impl Iterator<Item = Expr> + use<> {
        children(&self.0)
    }
}

impl ErrorNode {
    /// The first error-looking token, for messages.
    pub fn first_token(&self) -> Option<SyntaxToken> {
        tokens(&self.0).next()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse;

    #[test]
    fn fixed_arguments_survive_a_missing_comma() {
        let p = parse("fixed<16 8> a; fixed<4, 2> b;");
        let fixed: Vec<FixedType> = p
            .syntax()
            .descendants()
            .filter_map(FixedType::cast)
            .collect();
        let args = |f: &FixedType| {
            (
                f.size().map(|e| e.syntax().text().to_string()),
                f.exponent().map(|e| e.syntax().text().to_string()),
            )
        };
        assert_eq!(args(&fixed[0]), (Some("16".into()), Some("8".into())));
        assert_eq!(args(&fixed[1]), (Some("4".into()), Some("2".into())));
        assert_eq!(p.errors().len(), 1);
    }

    #[test]
    fn unescape_decodes() {
        assert_eq!(unescape(r#""a\n\t\"\\\x41\101""#), "a\n\t\"\\AA");
    }

    #[test]
    fn function_accessors() {
        let p = parse("surface plastic(float Ka = 1, uniform float Kd[3] = .5) { return; }");
        let f = p.tree().functions().next().expect("function");
        assert_eq!(f.name().map(|n| n.text()), Some("plastic".into()));
        assert_eq!(f.shading_kind(), Some(ShadingKind::Surface));
        let params: Vec<_> = f.params().collect();
        assert_eq!(params.len(), 2);
        assert_eq!(params[1].name().map(|n| n.text()), Some("Kd".into()));
        assert!(
            params[1]
                .ty()
                .is_some_and(|t| t.has_qualifier(Qualifier::Uniform))
        );
        assert_eq!(params[1].dims().count(), 1);
        let d = params[0].default_value().expect("default");
        assert_eq!(d.syntax().text().to_string(), "1");
        assert!(!f.is_prototype());
    }
}
