//! Errors with a place: the file, the line and column, and what was expected there.
//!
//! Every error a scene can produce becomes a [`LoadError`]. Its `Display` form is the one users
//! see: `file:line:column: message`, followed by the offending line with a caret under it, in the
//! style of compiler diagnostics.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// A position in a source file, 1-based.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// Line number, from 1.
    pub line: usize,
    /// Column number in characters, from 1.
    pub column: usize,
    /// The text of that line, for the snippet.
    pub line_text: String,
    /// How many characters to underline.
    pub width: usize,
}

impl Location {
    /// The location of byte range `span` in `src`.
    pub fn from_span(src: &str, span: Range<usize>) -> Location {
        let start = span.start.min(src.len());
        let start = (0..=start)
            .rev()
            .find(|&i| src.is_char_boundary(i))
            .unwrap_or(0);
        let line_start = src[..start].rfind('\n').map_or(0, |i| i + 1);
        let line_end = src[start..].find('\n').map_or(src.len(), |i| start + i);
        let line = src[..start].matches('\n').count() + 1;
        let column = src[line_start..start].chars().count() + 1;
        let end = span.end.clamp(start, line_end);
        let end = (start..=end)
            .rev()
            .find(|&i| src.is_char_boundary(i))
            .unwrap_or(start);
        let width = src[start..end].chars().count().max(1);
        Location {
            line,
            column,
            line_text: src[line_start..line_end].trim_end_matches('\r').to_string(),
            width,
        }
    }
}

/// Why a scene could not be loaded.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadError {
    /// The file the error is in (the scene, or a mesh it includes).
    pub path: PathBuf,
    /// Where in it, when known.
    pub location: Option<Location>,
    /// What is wrong, and what was expected.
    pub message: String,
}

impl LoadError {
    /// An error at byte range `span` of the source `src` of file `path`.
    pub fn at(path: &Path, src: &str, span: Range<usize>, message: impl Into<String>) -> LoadError {
        LoadError {
            path: path.to_path_buf(),
            location: Some(Location::from_span(src, span)),
            message: message.into(),
        }
    }

    /// An error about a whole file.
    pub fn file(path: &Path, message: impl Into<String>) -> LoadError {
        LoadError {
            path: path.to_path_buf(),
            location: None,
            message: message.into(),
        }
    }

    /// The line, if known.
    pub fn line(&self) -> Option<usize> {
        self.location.as_ref().map(|l| l.line)
    }

    /// The column, if known.
    pub fn column(&self) -> Option<usize> {
        self.location.as_ref().map(|l| l.column)
    }
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.location {
            None => write!(f, "{}: {}", self.path.display(), self.message),
            Some(loc) => {
                write!(
                    f,
                    "{}:{}:{}: {}",
                    self.path.display(),
                    loc.line,
                    loc.column,
                    self.message
                )?;
                let gutter = loc.line.to_string().len();
                write!(
                    f,
                    "\n{:gutter$} |\n{} | {}\n{:gutter$} | {}{}",
                    "",
                    loc.line,
                    loc.line_text,
                    "",
                    " ".repeat(loc.column - 1),
                    "^".repeat(loc.width)
                )
            }
        }
    }
}

impl std::error::Error for LoadError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn location_counts_lines_and_characters() {
        let src = "a = 1\nbé = \"x\"\n";
        let at = src.find("\"x\"").unwrap();
        let loc = Location::from_span(src, at..at + 3);
        assert_eq!((loc.line, loc.column, loc.width), (2, 6, 3));
        assert_eq!(loc.line_text, "bé = \"x\"");
    }
}
