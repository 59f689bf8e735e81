//! Row splitting and field parsing shared by the MRCLAM readers (`.dat` and the CSV re-export).

use crate::error::{Error, ErrorKind, excerpt};

/// How the fields of a row are separated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Separator {
    /// Any run of whitespace (MRCLAM `.dat`: TAB plus padding spaces).
    Whitespace,
    /// Commas, fields trimmed, surrounding double quotes removed (the CSV re-export).
    Comma,
}

/// One data row: its 1-based line number and its fields.
#[derive(Debug)]
pub(crate) struct Row<'a> {
    pub(crate) line: u64,
    pub(crate) fields: Vec<&'a str>,
}

/// What splitting a file found besides data rows.
#[derive(Debug, Default)]
pub(crate) struct Split<'a> {
    pub(crate) rows: Vec<Row<'a>>,
    /// Lines whose first non-blank character is `#`.
    pub(crate) comment_lines: usize,
    /// Blank lines.
    pub(crate) blank_lines: usize,
    /// The header line (CSV flavour only), with its line number.
    pub(crate) header: Option<(u64, &'a str)>,
}

/// Splits `bytes` into data rows.
///
/// `bytes` as UTF-8, or [`ErrorKind::NotUtf8`] naming `file` and the line of the first bad
/// byte.
pub(crate) fn utf8<'a>(file: &str, bytes: &'a [u8]) -> Result<&'a str, Error> {
    std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count() as u64
            + 1;
        Error::new(ErrorKind::NotUtf8)
            .with_file(file)
            .with_line(line)
    })
}

/// Lines end in `\n`, optionally preceded by `\r`; a leading UTF-8 byte-order mark is dropped.
/// A line whose first non-blank character is `#` is a comment; blank lines are skipped. With
/// [`Separator::Comma`], the first non-comment line is a header if none of its fields is a
/// number (a data row with a damaged first field stays a data row, and its error is reported).
pub(crate) fn split<'a>(file: &str, bytes: &'a [u8], sep: Separator) -> Result<Split<'a>, Error> {
    let text = utf8(file, bytes)?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut out = Split::default();
    let mut seen_data_or_header = false;
    // A final newline ends the last line; it does not start an empty one.
    let body = text.strip_suffix('\n').unwrap_or(text);
    for (i, raw) in body.split('\n').enumerate() {
        let line_no = i as u64 + 1;
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        let trimmed = line.trim();
        if trimmed.is_empty() {
            out.blank_lines += 1;
            continue;
        }
        if trimmed.starts_with('#') {
            out.comment_lines += 1;
            continue;
        }
        let fields: Vec<&str> = match sep {
            Separator::Whitespace => trimmed.split_whitespace().collect(),
            Separator::Comma => trimmed
                .split(',')
                .map(|f| {
                    let f = f.trim();
                    f.strip_prefix('"')
                        .and_then(|g| g.strip_suffix('"'))
                        .map_or(f, str::trim)
                })
                .collect(),
        };
        if !seen_data_or_header {
            seen_data_or_header = true;
            if sep == Separator::Comma && fields.iter().all(|f| f.parse::<f64>().is_err()) {
                out.header = Some((line_no, trimmed));
                continue;
            }
        }
        out.rows.push(Row {
            line: line_no,
            fields,
        });
    }
    Ok(out)
}

impl<'a> Row<'a> {
    /// Field `col` (0-based) or a [`ErrorKind::MissingColumn`] error naming `expected`.
    pub(crate) fn field(
        &self,
        file: &str,
        col: usize,
        expected: &'static str,
    ) -> Result<&'a str, Error> {
        match self.fields.get(col) {
            Some(f) if !f.is_empty() => Ok(f),
            _ => Err(self.err(file, col, ErrorKind::MissingColumn { expected })),
        }
    }

    /// The error `kind` located at column `col` (0-based) of this row.
    pub(crate) fn err(&self, file: &str, col: usize, kind: ErrorKind) -> Error {
        Error::new(kind)
            .with_file(file)
            .with_line(self.line)
            .with_column(col as u64 + 1)
    }

    /// Errors if the row has more than `n` fields.
    pub(crate) fn expect_len(&self, file: &str, n: usize) -> Result<(), Error> {
        match self.fields.get(n) {
            Some(extra) => Err(self.err(
                file,
                n,
                ErrorKind::ExtraColumn {
                    found: excerpt(extra),
                },
            )),
            None => Ok(()),
        }
    }

    /// Field `col` as a finite `f64`.
    pub(crate) fn f64(&self, file: &str, col: usize, expected: &'static str) -> Result<f64, Error> {
        let s = self.field(file, col, expected)?;
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.err(
                file,
                col,
                ErrorKind::BadValue {
                    expected,
                    found: excerpt(s),
                },
            )),
        }
    }

    /// Field `col` as a finite `f64` within the documented bound of `q` (named `what` in the
    /// error).
    pub(crate) fn bounded(
        &self,
        file: &str,
        col: usize,
        expected: &'static str,
        what: &str,
        q: crate::dataset::Quantity,
    ) -> Result<f64, Error> {
        let v = self.f64(file, col, expected)?;
        q.check(what, v).map_err(|expected| {
            self.err(
                file,
                col,
                ErrorKind::Invalid {
                    expected,
                    found: excerpt(self.fields[col]),
                },
            )
        })?;
        Ok(v)
    }

    /// Field `col` as a `u32` id.
    pub(crate) fn u32(&self, file: &str, col: usize, expected: &'static str) -> Result<u32, Error> {
        let s = self.field(file, col, expected)?;
        s.parse::<u32>().map_err(|_| {
            self.err(
                file,
                col,
                ErrorKind::BadValue {
                    expected,
                    found: excerpt(s),
                },
            )
        })
    }

    /// Field `col` as a [`Stamp`].
    pub(crate) fn stamp(
        &self,
        file: &str,
        col: usize,
        expected: &'static str,
    ) -> Result<Stamp, Error> {
        let s = self.field(file, col, expected)?;
        Stamp::parse(s).ok_or_else(|| {
            self.err(
                file,
                col,
                ErrorKind::BadValue {
                    expected,
                    found: excerpt(s),
                },
            )
        })
    }
}

/// An absolute time stamp split into whole seconds and a fraction in `[0, 1)`.
///
/// `1248446188.323` becomes `(1248446188, 0.323)` by reading the digits, not through the `f64`
/// `1248446188.323` (which is only good to about 2e-7 s). Differences of stamps are then exact
/// in the whole seconds, and the fractions keep full `f64` precision.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub(crate) struct Stamp {
    whole: i64,
    frac: f64,
}

/// Largest whole-second magnitude accepted (far beyond any Unix time; keeps `i64 -> f64` exact).
const MAX_WHOLE: i64 = 1 << 52;

impl Stamp {
    /// Parses a decimal time stamp; `None` if it is not a finite number of magnitude < 2^52.
    pub(crate) fn parse(s: &str) -> Option<Stamp> {
        let v: f64 = s.parse().ok()?;
        if !v.is_finite() || v.abs() >= MAX_WHOLE as f64 {
            return None;
        }
        // Plain non-negative decimals (the MRCLAM case): split the digits.
        let digits = s.strip_prefix('+').unwrap_or(s);
        if let Some((int, frac)) = digits.split_once('.').or(Some((digits, "")))
            && !int.is_empty()
            && int.bytes().all(|b| b.is_ascii_digit())
            && frac.bytes().all(|b| b.is_ascii_digit())
        {
            let whole: i64 = int.parse().ok()?;
            let frac: f64 = if frac.is_empty() {
                0.0
            } else {
                format!("0.{frac}").parse().ok()?
            };
            // "0.9999999999999999999" rounds to 1.0: carry it.
            return Some(if frac >= 1.0 {
                Stamp {
                    whole: whole.checked_add(1)?,
                    frac: frac - 1.0,
                }
            } else {
                Stamp { whole, frac }
            });
        }
        // Anything else (a sign, an exponent): go through the f64.
        let whole = v.floor();
        let frac = v - whole;
        // v − floor(v) can round up to 1.0 for tiny negative v: carry it.
        Some(if frac >= 1.0 {
            Stamp {
                whole: whole as i64 + 1,
                frac: frac - 1.0,
            }
        } else {
            Stamp {
                whole: whole as i64,
                frac,
            }
        })
    }

    /// Seconds from `t0` to `self`, computed as `(whole − whole0) + (frac − frac0)`.
    pub(crate) fn since(&self, t0: &Stamp) -> f64 {
        (self.whole - t0.whole) as f64 + (self.frac - t0.frac)
    }

    /// The stamp as one `f64` (rounded; for [`Dataset::t0`](crate::Dataset::t0)).
    pub(crate) fn to_f64(self) -> f64 {
        self.whole as f64 + self.frac
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_mrclam_layout() {
        let text = b"# c1\r\n# c2\r\n1248446188.323 \t  0.086 \t -0.398 \r\n\r\n  1 \t 5 \r\n";
        let s = split("f", text, Separator::Whitespace).unwrap();
        assert_eq!(s.comment_lines, 2);
        assert_eq!(s.blank_lines, 1);
        assert_eq!(s.rows.len(), 2);
        assert_eq!(s.rows[0].line, 3);
        assert_eq!(s.rows[0].fields, vec!["1248446188.323", "0.086", "-0.398"]);
        assert_eq!(s.rows[1].fields, vec!["1", "5"]);
    }

    #[test]
    fn splits_csv_with_header_and_quotes() {
        let text = b"time,v,w\n1.5, 0.1 ,\"-0.2\"\n";
        let s = split("f", text, Separator::Comma).unwrap();
        assert_eq!(s.header.map(|h| h.0), Some(1));
        assert_eq!(s.rows[0].fields, vec!["1.5", "0.1", "-0.2"]);
        // No header: the first row is data.
        let s = split("f", b"1,2\n", Separator::Comma).unwrap();
        assert!(s.header.is_none());
        assert_eq!(s.rows.len(), 1);
    }

    #[test]
    fn non_utf8_names_the_line() {
        let e = split("f.dat", b"1 2\n3 \xff\n", Separator::Whitespace).unwrap_err();
        assert_eq!((e.file(), e.line()), (Some("f.dat"), Some(2)));
    }

    #[test]
    fn field_errors_name_line_and_column() {
        let s = split("f", b"1 x\n", Separator::Whitespace).unwrap();
        let e = s.rows[0]
            .f64("f", 1, "v [m/s] as a finite number")
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "f:1:2: expected v [m/s] as a finite number, found \"x\""
        );
        let e = s.rows[0].f64("f", 2, "w [rad/s]").unwrap_err();
        assert!(
            e.to_string()
                .contains("f:1:3: expected w [rad/s], found end of row")
        );
        assert!(
            s.rows[0]
                .expect_len("f", 1)
                .unwrap_err()
                .to_string()
                .contains("extra field \"x\"")
        );
        let s = split("f", b"NaN 1\n", Separator::Whitespace).unwrap();
        assert!(s.rows[0].f64("f", 0, "t").is_err());
    }

    #[test]
    fn stamps_keep_millisecond_digits() {
        let a = Stamp::parse("1248446182.116").unwrap();
        let b = Stamp::parse("1248446188.323").unwrap();
        // 6.207 exactly as the nearest f64 of 0.323 − 0.116 plus 6.
        assert_eq!(b.since(&a), 6.0 + (0.323 - 0.116));
        assert!((b.since(&a) - 6.207).abs() < 1e-15);
        // Through f64 the difference would be off by up to ~2.4e-7 (ulp of 1.2e9).
        assert_eq!(
            Stamp::parse("12")
                .unwrap()
                .since(&Stamp::parse("10.5").unwrap()),
            1.5
        );
        assert_eq!(
            Stamp::parse("-1.25")
                .unwrap()
                .since(&Stamp::parse("0").unwrap()),
            -1.25
        );
        assert_eq!(Stamp::parse("1e3").unwrap().to_f64(), 1000.0);
        assert_eq!(
            Stamp::parse("0.99999999999999999999").unwrap().to_f64(),
            1.0
        );
        assert!(Stamp::parse("inf").is_none());
        assert!(Stamp::parse("nan").is_none());
        assert!(Stamp::parse("1e300").is_none());
        assert!(Stamp::parse("").is_none());
        assert!(a < b);
    }
}
