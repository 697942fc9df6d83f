//! One command line split into its arguments, and the one helper every command
//! uses to read them, so that argument counts, argument names and number
//! errors are reported the same way everywhere.

use super::error::{CfgError, CfgErrorKind, NumberKind};
use super::limits::Limit;

/// The shape of a command: its name and its arguments' names (with units) in
/// TI's order. The last `optional` arguments may be left out.
pub(super) struct CommandSpec {
    pub name: &'static str,
    pub args: &'static [&'static str],
    pub optional: usize,
}

/// Where a command sits, for building errors.
#[derive(Clone, Copy)]
pub(super) struct Location<'a> {
    pub file: &'a str,
    pub line: Option<usize>,
    pub command: &'static str,
}

impl Location<'_> {
    pub fn error(&self, kind: CfgErrorKind) -> CfgError {
        CfgError {
            file: self.file.to_owned(),
            line: self.line,
            command: self.command,
            kind,
        }
    }
}

/// Why an argument's text is not the number it must be.
pub(super) enum BadNumber {
    NotANumber,
    NotFinite,
}

/// A number an argument may hold.
pub(super) trait ArgValue: Copy {
    const KIND: NumberKind;
    fn parse_arg(text: &str) -> Result<Self, BadNumber>;
}

impl ArgValue for f64 {
    const KIND: NumberKind = NumberKind::Real;
    fn parse_arg(text: &str) -> Result<Self, BadNumber> {
        match text.parse::<f64>() {
            Ok(value) if value.is_finite() => Ok(value),
            Ok(_) => Err(BadNumber::NotFinite),
            Err(_) => Err(BadNumber::NotANumber),
        }
    }
}

impl ArgValue for u32 {
    const KIND: NumberKind = NumberKind::Unsigned;
    fn parse_arg(text: &str) -> Result<Self, BadNumber> {
        text.parse().map_err(|_| BadNumber::NotANumber)
    }
}

impl ArgValue for i32 {
    const KIND: NumberKind = NumberKind::Signed;
    fn parse_arg(text: &str) -> Result<Self, BadNumber> {
        text.parse().map_err(|_| BadNumber::NotANumber)
    }
}

/// A command's arguments, checked against its [`CommandSpec`] for count.
pub(super) struct Args<'t, 'f> {
    spec: &'static CommandSpec,
    tokens: Vec<&'t str>,
    pub at: Location<'f>,
}

impl<'t, 'f> Args<'t, 'f> {
    /// Checks the argument count of `tokens` (the words after the command name).
    pub fn new(
        spec: &'static CommandSpec,
        tokens: Vec<&'t str>,
        file: &'f str,
        line: usize,
    ) -> Result<Self, CfgError> {
        let at = Location {
            file,
            line: Some(line),
            command: spec.name,
        };
        let max = spec.args.len();
        let min = max - spec.optional;
        if !(min..=max).contains(&tokens.len()) {
            return Err(at.error(CfgErrorKind::ArgCount {
                min,
                max,
                found: tokens.len(),
            }));
        }
        Ok(Self { spec, tokens, at })
    }

    /// Number of arguments present.
    pub fn len(&self) -> usize {
        self.tokens.len()
    }

    /// Argument `i` (0-based), parsed as `T`; errors name it 1-based.
    pub fn get<T: ArgValue>(&self, i: usize) -> Result<T, CfgError> {
        let text = self.tokens[i];
        let name = self.spec.args[i];
        let index = i + 1;
        T::parse_arg(text).map_err(|bad| {
            let text = text.to_owned();
            self.at.error(match bad {
                BadNumber::NotANumber => CfgErrorKind::NotANumber {
                    index,
                    name,
                    text,
                    expected: T::KIND,
                },
                BadNumber::NotFinite => CfgErrorKind::NotFinite { index, name, text },
            })
        })
    }

    /// Argument `i` as `T`, which must satisfy `ok`; `expected` says what it
    /// must be when it does not.
    pub fn get_where<T: ArgValue>(
        &self,
        i: usize,
        ok: impl Fn(T) -> bool,
        expected: &'static str,
    ) -> Result<T, CfgError> {
        let value = self.get::<T>(i)?;
        if ok(value) {
            Ok(value)
        } else {
            Err(self.invalid(i, expected))
        }
    }

    /// Argument `i` as `T`, within the device's `limit`.
    pub fn get_in<T: ArgValue + PartialOrd>(
        &self,
        i: usize,
        limit: &Limit<T>,
    ) -> Result<T, CfgError> {
        self.get_where(i, |value: T| limit.range.contains(&value), limit.expected)
    }

    /// Every argument present must be a number; for commands that are
    /// checked but not interpreted.
    pub fn check_all_numeric(&self) -> Result<(), CfgError> {
        (0..self.len()).try_for_each(|i| self.get::<f64>(i).map(drop))
    }

    /// An [`CfgErrorKind::InvalidValue`] error for argument `i`.
    pub fn invalid(&self, i: usize, expected: &'static str) -> CfgError {
        self.at.error(CfgErrorKind::InvalidValue {
            index: i + 1,
            name: self.spec.args[i],
            text: self.tokens[i].to_owned(),
            expected,
        })
    }
}
