//! Values of an ASCII PLY body: one element per line, whitespace-separated; blank lines are
//! skipped.

use std::path::Path;

use crate::error::{Error, Location};
use crate::mesh::io::text::{self, Lines, Tokens};

use super::body::Values;
use super::header::{Element, Header, PropertyType, ScalarType};

pub(super) struct AsciiValues<'a, 'h> {
    lines: Lines<'a>,
    tokens: Tokens<'a>,
    /// All tokens of the current line.
    whole: Tokens<'a>,
    line: usize,
    /// Values read from the current line.
    taken: usize,
    element: Option<&'h Element>,
    /// The element before `element` in the header, and the row of `element` being read.
    previous: Option<&'h Element>,
    row: usize,
    path: &'a Path,
}

impl<'a> AsciiValues<'a, '_> {
    /// Values of `body`, whose first line is line `first_line` of the file.
    pub(super) fn new(body: &'a [u8], first_line: usize, path: &'a Path) -> Self {
        AsciiValues {
            lines: Lines::new(body, first_line),
            tokens: Tokens::new(&[]),
            whole: Tokens::new(&[]),
            line: first_line,
            taken: 0,
            element: None,
            previous: None,
            row: 0,
            path,
        }
    }

    /// The current line reads as an instance of `element` with scalar properties only: as many
    /// numbers as it has properties.
    fn fits(&self, element: &Element) -> bool {
        let scalars = (element.properties.iter()).all(|p| matches!(p.ty, PropertyType::Scalar(_)));
        scalars
            && self.whole.clone().count() == element.properties.len()
            && self.whole.clone().all(|t| text::parse_f64(t).is_some())
    }

    /// The next line with a token, as (number, tokens).
    fn next_data_line(&mut self) -> Option<(usize, Tokens<'a>)> {
        self.lines
            .by_ref()
            .map(|(number, line)| (number, Tokens::new(line)))
            .find(|(_, tokens)| tokens.clone().next().is_some())
    }
}

impl<'a, 'h> Values<'h> for AsciiValues<'a, 'h> {
    fn begin(&mut self, element: &'h Element, index: usize) -> Result<(), Error> {
        if !self.element.is_some_and(|e| std::ptr::eq(e, element)) {
            self.previous = self.element;
        }
        (self.element, self.row) = (Some(element), index);
        let Some((line, tokens)) = self.next_data_line() else {
            return Err(Error::CountMismatch {
                path: self.path.to_path_buf(),
                line: self.lines.next_number(),
                element: element.name.clone(),
                declared: element.count,
                found: index,
            });
        };
        (self.line, self.tokens, self.whole, self.taken) = (line, tokens.clone(), tokens, 0);
        Ok(())
    }

    fn next(&mut self, ty: ScalarType) -> Result<f64, Error> {
        let Some(token) = self.tokens.next() else {
            return Err(Error::Truncated {
                path: self.path.to_path_buf(),
                at: self.location(),
                expected: format!("{} value {}", ty.name(), self.taken + 1),
            });
        };
        self.taken += 1;
        let value = match ty.integer_range() {
            Some((min, max)) => text::parse_i64(token)
                .filter(|v| (min..=max).contains(v))
                .map(|v| v as f64),
            None => text::parse_f64(token),
        };
        value.ok_or_else(|| Error::BadValue {
            path: self.path.to_path_buf(),
            line: self.line,
            token: text::show(token),
            expected: ty.name().to_string(),
        })
    }

    fn end(&mut self) -> Result<(), Error> {
        let extra = self.tokens.by_ref().count();
        if extra == 0 {
            return Ok(());
        }
        Err(Error::ExtraValues {
            path: self.path.to_path_buf(),
            line: self.line,
            element: self.element.map_or_else(String::new, |e| e.name.clone()),
            expected: self.taken,
            found: self.taken + extra,
        })
    }

    fn finish(&mut self, header: &'h Header) -> Result<(), Error> {
        let Some((first_extra, _)) = self.next_data_line() else {
            return Ok(());
        };
        let extra = 1 + std::iter::from_fn(|| self.next_data_line()).count();
        let (element, declared) = header
            .elements
            .last()
            .map_or((String::new(), 0), |e| (e.name.clone(), e.count));
        Err(Error::CountMismatch {
            path: self.path.to_path_buf(),
            line: first_extra,
            element,
            declared,
            found: declared + extra,
        })
    }

    /// When the line is the first of its element and reads as an instance of the element
    /// before it, the count disagreement that explains `error`.
    fn explain(&self, error: Error) -> Error {
        match self.previous.filter(|p| self.row == 0 && self.fits(p)) {
            Some(previous) => Error::CountTooSmall {
                path: self.path.to_path_buf(),
                line: self.line,
                element: self.element.map_or_else(String::new, |e| e.name.clone()),
                previous: previous.name.clone(),
                declared: previous.count,
            },
            None => error,
        }
    }

    fn location(&self) -> Location {
        Location::Line(self.line)
    }
}
