//! The one error type of the crate: what went wrong, and where (file, line, column).

use std::fmt;

/// An error from reading, validating or writing a [`Dataset`](crate::Dataset).
///
/// It carries where the problem is, as far as that is known: the file (its name, as given to the
/// reader), the 1-based line, and the 1-based column. A *column* is a data column as the file
/// formats count them (the n-th whitespace- or comma-separated field of a row, the way the MRCLAM
/// README numbers `col 1..4`), not a character offset. [`Display`](fmt::Display) prints the
/// location first, compiler style, then what was expected and what was found:
///
/// ```text
/// Robot1_Odometry.dat:17:2: expected forward velocity v (m/s) as a finite number, found "abc"
/// ```
///
/// The same type reports dataset validation failures (file = the stream, e.g. `controls`, no line)
/// and I/O failures (file = the path, no line).
#[derive(Clone, Debug, PartialEq)]
pub struct Error {
    file: Option<String>,
    line: Option<u64>,
    column: Option<u64>,
    kind: ErrorKind,
}

/// What went wrong; see [`Error`] for where.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The file could not be read or written.
    Io {
        /// The operating system's message.
        message: String,
    },
    /// The bytes are not UTF-8 text.
    NotUtf8,
    /// The file holds no data rows (only comments, blank lines or a header, or nothing at all).
    Empty {
        /// What the file should have held.
        expected: &'static str,
    },
    /// A row ended before a required column.
    MissingColumn {
        /// The column that is missing, with its unit.
        expected: &'static str,
    },
    /// A row has more columns than the format defines.
    ExtraColumn {
        /// The first surplus field.
        found: String,
    },
    /// A field is not a number of the required kind (a finite float, an integer id, ...).
    BadValue {
        /// What the field should hold, e.g. `range (m) as a finite number`.
        expected: &'static str,
        /// The text found (truncated to 40 characters).
        found: String,
    },
    /// A time stamp is earlier than the one before it (or equal where equal is not allowed).
    NonMonotonic {
        /// The stream, e.g. `odometry`.
        stream: &'static str,
        /// The previous time stamp, as read.
        previous: String,
        /// The offending time stamp, as read.
        found: String,
    },
    /// An id appears twice in a table that maps ids to things.
    DuplicateId {
        /// The table, e.g. `barcode table`.
        table: &'static str,
        /// The repeated id.
        id: String,
    },
    /// An id refers to nothing that exists (only where the format treats it as an error).
    UnknownId {
        /// What the id should name, e.g. `a landmark id listed in landmarks.csv`.
        expected: &'static str,
        /// The id found.
        id: String,
    },
    /// A CSV header does not name the expected columns.
    BadHeader {
        /// The expected header.
        expected: String,
        /// The header found.
        found: String,
    },
    /// The TOML manifest (or a scenario file) is malformed.
    Manifest {
        /// The parser's message.
        message: String,
    },
    /// A value is well-formed but outside what a dataset allows (validation).
    Invalid {
        /// What was expected, e.g. `a finite, non-negative range`.
        expected: String,
        /// What was found.
        found: String,
    },
}

/// Longest excerpt of user text an error message repeats.
const MAX_FOUND: usize = 40;

/// `s` cut to at most [`MAX_FOUND`] characters (on a character boundary), with `…` if cut.
pub(crate) fn excerpt(s: &str) -> String {
    let mut out: String = s.chars().take(MAX_FOUND).collect();
    if s.chars().nth(MAX_FOUND).is_some() {
        out.push('…');
    }
    out
}

impl Error {
    /// A new error of `kind` with no location yet.
    pub fn new(kind: ErrorKind) -> Self {
        Error {
            file: None,
            line: None,
            column: None,
            kind,
        }
    }

    /// An [`ErrorKind::Invalid`] error about `what` (used by validation).
    pub(crate) fn invalid(
        stream: &str,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> Self {
        Error::new(ErrorKind::Invalid {
            expected: expected.into(),
            found: found.into(),
        })
        .with_file(stream)
    }

    /// An [`ErrorKind::Io`] error for `path`.
    pub(crate) fn io(path: impl fmt::Display, e: &std::io::Error) -> Self {
        Error::new(ErrorKind::Io {
            message: e.to_string(),
        })
        .with_file(path.to_string())
    }

    /// Sets the file.
    pub fn with_file(mut self, file: impl Into<String>) -> Self {
        self.file = Some(file.into());
        self
    }

    /// Sets the 1-based line.
    pub fn with_line(mut self, line: u64) -> Self {
        self.line = Some(line);
        self
    }

    /// Sets the 1-based column (data column, see [`Error`]).
    pub fn with_column(mut self, column: u64) -> Self {
        self.column = Some(column);
        self
    }

    /// The file (or stream) the error is about, if known.
    pub fn file(&self) -> Option<&str> {
        self.file.as_deref()
    }

    /// The 1-based line, if known.
    pub fn line(&self) -> Option<u64> {
        self.line
    }

    /// The 1-based data column, if known.
    pub fn column(&self) -> Option<u64> {
        self.column
    }

    /// What went wrong.
    pub fn kind(&self) -> &ErrorKind {
        &self.kind
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(file) = &self.file {
            f.write_str(file)?;
            if let Some(line) = self.line {
                write!(f, ":{line}")?;
                if let Some(col) = self.column {
                    write!(f, ":{col}")?;
                }
            }
            f.write_str(": ")?;
        }
        fmt::Display::fmt(&self.kind, f)
    }
}

impl fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ErrorKind::Io { message } => write!(f, "I/O error: {message}"),
            ErrorKind::NotUtf8 => f.write_str("expected UTF-8 text, found invalid bytes"),
            ErrorKind::Empty { expected } => {
                write!(f, "expected {expected}, found no data rows")
            }
            ErrorKind::MissingColumn { expected } => {
                write!(f, "expected {expected}, found end of row")
            }
            ErrorKind::ExtraColumn { found } => {
                write!(f, "expected end of row, found extra field {found:?}")
            }
            ErrorKind::BadValue { expected, found } => {
                write!(f, "expected {expected}, found {found:?}")
            }
            ErrorKind::NonMonotonic {
                stream,
                previous,
                found,
            } => write!(
                f,
                "expected {stream} time stamps in increasing order, found {found} after {previous}"
            ),
            ErrorKind::DuplicateId { table, id } => {
                write!(f, "expected each id once in the {table}, found {id} again")
            }
            ErrorKind::UnknownId { expected, id } => write!(f, "expected {expected}, found {id}"),
            ErrorKind::BadHeader { expected, found } => {
                write!(f, "expected the header {expected:?}, found {found:?}")
            }
            ErrorKind::Manifest { message } => write!(f, "malformed TOML: {message}"),
            ErrorKind::Invalid { expected, found } => {
                write!(f, "expected {expected}, found {found}")
            }
        }
    }
}

impl std::error::Error for Error {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_puts_location_first() {
        let e = Error::new(ErrorKind::BadValue {
            expected: "range [m] as a finite number",
            found: "abc".into(),
        })
        .with_file("Robot1_Measurement.dat")
        .with_line(17)
        .with_column(3);
        assert_eq!(
            e.to_string(),
            "Robot1_Measurement.dat:17:3: expected range [m] as a finite number, found \"abc\""
        );
        assert_eq!(
            (e.file(), e.line(), e.column()),
            (Some("Robot1_Measurement.dat"), Some(17), Some(3))
        );
        let e = Error::new(ErrorKind::NotUtf8);
        assert_eq!(e.to_string(), "expected UTF-8 text, found invalid bytes");
    }

    #[test]
    fn excerpt_cuts_on_char_boundary() {
        let long: String = "é".repeat(50);
        let e = excerpt(&long);
        assert_eq!(e.chars().count(), MAX_FOUND + 1);
        assert!(e.ends_with('…'));
        assert_eq!(excerpt("short"), "short");
    }
}
