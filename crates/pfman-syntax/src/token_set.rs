//! [`TokenSet`]: a set of token kinds as a bitset, so that the grammar names
//! each set it tests for once (`STMT_KEYWORDS.contains(p.current())`) instead
//! of repeating `matches!` lists.

use crate::SyntaxKind;

/// A set of token kinds (never nodes: a node kind is in no set).
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) struct TokenSet(u128);

// Every token kind fits in the bits.
const _: () = assert!((SyntaxKind::EOF as u16) < 128);

impl TokenSet {
    pub(crate) const fn new(kinds: &[SyntaxKind]) -> TokenSet {
        let mut bits = 0u128;
        let mut i = 0;
        while i < kinds.len() {
            bits |= mask(kinds[i]);
            i += 1;
        }
        TokenSet(bits)
    }

    pub(crate) const fn union(self, other: TokenSet) -> TokenSet {
        TokenSet(self.0 | other.0)
    }

    pub(crate) const fn contains(self, kind: SyntaxKind) -> bool {
        self.0 & mask(kind) != 0
    }
}

const fn mask(kind: SyntaxKind) -> u128 {
    let raw = kind as u16;
    if raw <= SyntaxKind::EOF as u16 {
        1u128 << raw
    } else {
        0
    }
}

impl std::fmt::Debug for TokenSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kinds = (0..=SyntaxKind::EOF as u16)
            .filter(|raw| self.0 & (1u128 << raw) != 0)
            .map(|raw| {
                <crate::PfLanguage as rowan::Language>::kind_from_raw(rowan::SyntaxKind(raw))
            });
        f.debug_set().entries(kinds).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use SyntaxKind::*;

    #[test]
    fn holds_exactly_its_kinds() {
        let set = TokenSet::new(&[L_PAREN, EOF, WHITESPACE]);
        assert!(set.contains(L_PAREN) && set.contains(EOF) && set.contains(WHITESPACE));
        assert!(!set.contains(R_PAREN) && !set.contains(IDENT));
        // Nodes are in no set, and do not alias a token's bit.
        assert!(!set.contains(SOURCE_FILE) && !set.contains(ERROR));
        let both = set.union(TokenSet::new(&[IDENT]));
        assert!(both.contains(IDENT) && both.contains(L_PAREN));
        assert!(!TokenSet::new(&[]).contains(WHITESPACE));
        assert_eq!(
            format!("{:?}", TokenSet::new(&[COMMA, SEMICOLON])),
            "{SEMICOLON, COMMA}"
        );
    }
}
