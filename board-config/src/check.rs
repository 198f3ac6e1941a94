//! The checker every section reports its out-of-range values to, in file order.

use std::fmt::Display;
use std::ops::RangeInclusive;

use crate::ProfileError;

/// Collects [`ProfileError::Invalid`] for one file; each section's `check` adds to it.
pub(crate) struct Checker<'a> {
    file: &'a str,
    out: Vec<ProfileError>,
}

impl<'a> Checker<'a> {
    /// An empty list of problems for `file`.
    pub(crate) fn new(file: &'a str) -> Self {
        Checker {
            file,
            out: Vec::new(),
        }
    }

    /// The problems found, in the order they were checked.
    pub(crate) fn into_problems(self) -> Vec<ProfileError> {
        self.out
    }

    /// Reports `key = value` as not `expected` unless `ok`.
    pub(crate) fn check(&mut self, key: &str, value: &str, ok: bool, expected: &str) {
        if !ok {
            self.out.push(ProfileError::Invalid {
                file: self.file.to_string(),
                key: key.to_string(),
                value: value.to_string(),
                expected: expected.to_string(),
            });
        }
    }

    /// Reports `key = v` as not `expected` unless `range` holds it (NaN never is).
    pub(crate) fn range<T: PartialOrd + Display>(
        &mut self,
        key: &str,
        v: T,
        range: &RangeInclusive<T>,
        expected: &str,
    ) {
        self.check(key, &v.to_string(), range.contains(&v), expected);
    }
}
