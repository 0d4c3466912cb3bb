//! "Did you mean …?": the names a misspelt name is likely meant to be, one rule
//! for every crate that suggests one (names in scope, shaders and parameters a
//! scene names, RIB directives, presets and `--set` keys, instruction mnemonics).
//!
//! A misspelling of `name` is a candidate within [`tolerance`] edits of it by
//! [`distance`]: insertions, deletions, substitutions and transpositions of
//! characters (Damerau–Levenshtein), case aside. Closest first; at one distance,
//! the one that also matches `name`'s case more closely, then the first given
//! (so a caller lists candidates in its order of preference: innermost scope
//! first, or sorted by name). A candidate equal to `name` is never suggested.

/// The edits between `a` and `b`, case aside: insertions, deletions,
/// substitutions and transpositions of characters.
pub fn distance(a: &str, b: &str) -> usize {
    strsim::damerau_levenshtein(&a.to_lowercase(), &b.to_lowercase())
}

/// How many edits a misspelling of `name` may have: one per three characters,
/// at least one, and fewer than `name` has characters (a one-letter name has
/// no misspellings: any other letter is as likely meant).
pub fn tolerance(name: &str) -> usize {
    let len = name.chars().count();
    (len / 3).max(1).min(len.saturating_sub(1))
}

/// The items whose names (`key`) are misspellings of `name`, closest first (see
/// the module's doc for the order).
pub fn close_by<T>(
    name: &str,
    items: impl IntoIterator<Item = T>,
    key: impl Fn(&T) -> &str,
) -> Vec<T> {
    let most = tolerance(name);
    let len = name.chars().count();
    let mut close: Vec<(usize, usize, usize, T)> = Vec::new();
    for (order, item) in items.into_iter().enumerate() {
        let c = key(&item);
        // the length difference alone is that many edits: skip the far ones
        // without computing a distance (a long name costs nothing)
        if c.is_empty() || c == name || c.chars().count().abs_diff(len) > most {
            continue;
        }
        let d = distance(name, c);
        if d <= most {
            let cased = strsim::damerau_levenshtein(name, c);
            close.push((d, cased, order, item));
        }
    }
    close.sort_by_key(|&(d, cased, order, _)| (d, cased, order));
    close.into_iter().map(|(_, _, _, item)| item).collect()
}

/// The names among `candidates` that are misspellings of `name`, closest first.
pub fn close_names<'c>(name: &str, candidates: impl IntoIterator<Item = &'c str>) -> Vec<&'c str> {
    close_by(name, candidates, |c| c)
}

/// The candidate `name` is most likely a misspelling of, if any.
pub fn nearest<'c>(name: &str, candidates: impl IntoIterator<Item = &'c str>) -> Option<&'c str> {
    close_names(name, candidates).into_iter().next()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_third_of_the_name_at_least_one_fewer_than_its_length() {
        assert_eq!(tolerance(""), 0);
        assert_eq!(tolerance("x"), 0);
        assert_eq!(tolerance("Kd"), 1);
        assert_eq!(tolerance("Kdd"), 1);
        assert_eq!(tolerance("plastic"), 2);
        assert_eq!(tolerance("roughness"), 3);
        // characters, not bytes
        assert_eq!(tolerance("ääd"), 1);
    }

    #[test]
    fn distance_counts_character_edits_case_aside() {
        assert_eq!(distance("Kd", "kd"), 0);
        assert_eq!(distance("dK", "Kd"), 1); // a transposition
        assert_eq!(distance("rougness", "roughness"), 1);
        assert_eq!(distance("ädd", "add"), 1);
        assert_eq!(distance("Plastik", "plastic"), 1);
    }

    #[test]
    fn misspellings_closest_first_then_by_case_then_as_given() {
        let params = ["Ka", "Kd", "roughness"];
        assert_eq!(close_names("Kdd", params), ["Kd"]);
        assert_eq!(close_names("Kx", params), ["Ka", "Kd"]);
        assert_eq!(close_names("ROUGHNES", params), ["roughness"]);
        assert_eq!(nearest("platsic", ["metal", "plastic"]), Some("plastic"));
        // a case difference alone is close, and the same case wins a tie
        assert_eq!(nearest("kd", ["Ks", "Kd"]), Some("Kd"));
        assert_eq!(close_names("kd", ["KD", "Kd", "kd"]), ["Kd", "KD"]);
        // at one distance, the first given
        assert_eq!(close_names("ab", ["xb", "ax"]), ["xb", "ax"]);
        assert_eq!(nearest("mix", ["max", "min"]), Some("max"));
        assert_eq!(nearest("mix", ["min", "max"]), Some("min"));
    }

    #[test]
    fn names_far_off_the_name_itself_and_empty_ones_are_not_suggested() {
        assert_eq!(nearest("y", ["x"]), None);
        assert_eq!(nearest("Kdd", ["Ks", "roughness"]), None);
        assert_eq!(nearest("abcdef", ["abxyzf"]), None);
        assert_eq!(nearest("x", [""]), None);
        assert_eq!(nearest("nothere", []), None);
        assert_eq!(nearest("matte", ["matte"]), None);
        assert!(close_names("shiny", ["constant", "matte", "metal", "plastic"]).is_empty());
        let long = "a".repeat(100_000);
        assert_eq!(nearest(&long, ["add", "and"]), None);
    }

    #[test]
    fn items_keep_what_they_carry() {
        let scope = [
            ("Kd", "a parameter"),
            ("kd", "a variable"),
            ("Ks", "a constant"),
        ];
        let found = close_by("kD", scope, |(n, _)| n);
        // `kd` has one case change, `Kd` two; `Ks` is one edit off
        assert_eq!(
            found,
            [
                ("kd", "a variable"),
                ("Kd", "a parameter"),
                ("Ks", "a constant")
            ]
        );
    }
}
