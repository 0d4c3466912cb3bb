//! [`Shared`]: a value behind an `Arc` that clones in O(1) and copies itself
//! only when it is changed while shared (copy on write).
//!
//! The file environment's maps ([`crate::env::FileEnv`]) are `Shared`: a
//! compiled unit keeps a copy of the environment of every file it reaches, so a
//! file of n shading functions would otherwise copy its whole environment n
//! times (quadratic time and memory). Reading goes through `Deref`; changing
//! (`insert`, `entry`, …) through `DerefMut`, which copies the value first if
//! another clone still holds it. Equality compares the pointers first.

use std::fmt;
use std::ops::{Deref, DerefMut};
use std::sync::Arc;

#[derive(Default, PartialEq, Eq, Hash)]
pub struct Shared<T>(Arc<T>);

impl<T> Shared<T> {
    pub fn new(value: T) -> Shared<T> {
        Shared(Arc::new(value))
    }
}

impl<T> Clone for Shared<T> {
    fn clone(&self) -> Self {
        Shared(Arc::clone(&self.0))
    }
}

impl<T> Deref for Shared<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

impl<T: Clone> DerefMut for Shared<T> {
    fn deref_mut(&mut self) -> &mut T {
        Arc::make_mut(&mut self.0)
    }
}

impl<T: fmt::Debug> fmt::Debug for Shared<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl<T> From<T> for Shared<T> {
    fn from(value: T) -> Self {
        Shared::new(value)
    }
}

impl<'a, T> IntoIterator for &'a Shared<T>
where
    &'a T: IntoIterator,
{
    type Item = <&'a T as IntoIterator>::Item;
    type IntoIter = <&'a T as IntoIterator>::IntoIter;
    fn into_iter(self) -> Self::IntoIter {
        (&*self.0).into_iter()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[test]
    fn a_clone_shares_until_one_side_changes() {
        let mut a: Shared<BTreeMap<u32, String>> = Shared::default();
        a.insert(1, "one".into());
        let b = a.clone();
        assert!(Arc::ptr_eq(&a.0, &b.0));
        a.insert(2, "two".into());
        assert!(!Arc::ptr_eq(&a.0, &b.0));
        assert_eq!(b.len(), 1);
        assert_eq!(a.len(), 2);
        let names: Vec<&String> = (&a).into_iter().map(|(_, v)| v).collect();
        assert_eq!(names, ["one", "two"]);
        assert_ne!(a, b);
        let c = b.clone();
        assert_eq!(b, c);
    }
}
