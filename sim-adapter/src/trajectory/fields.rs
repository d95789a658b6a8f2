//! Named, separated fields of a header line and its data lines, shared by
//! the CSV and `.fzp` readers.

use super::TrajectoryError;

/// A header: column names, upper-cased and trimmed.
#[derive(Debug, Clone)]
pub(super) struct Header {
    names: Vec<String>,
    line: usize,
}

impl Header {
    /// Splits a header line at `sep`.
    pub(super) fn parse(text: &str, sep: char, line: usize) -> Header {
        Header {
            names: text
                .split(sep)
                .map(|n| n.trim().to_ascii_uppercase())
                .collect(),
            line,
        }
    }

    /// Number of columns.
    pub(super) fn len(&self) -> usize {
        self.names.len()
    }

    /// Index of the first column named any of `aliases` (upper case).
    pub(super) fn find(&self, aliases: &[&str]) -> Option<usize> {
        aliases
            .iter()
            .find_map(|a| self.names.iter().position(|n| n == a))
    }

    /// Like [`Header::find`] but a missing column is an error.
    pub(super) fn require(
        &self,
        column: &'static str,
        aliases: &[&str],
    ) -> Result<usize, TrajectoryError> {
        self.find(aliases).ok_or(TrajectoryError::MissingColumn {
            line: self.line,
            column,
        })
    }

    /// The header's line number.
    pub(super) fn line(&self) -> usize {
        self.line
    }

    /// The column's name.
    pub(super) fn name(&self, i: usize) -> &str {
        self.names.get(i).map(String::as_str).unwrap_or("?")
    }
}

/// One data line split into fields, checked against the header width.
#[derive(Debug)]
pub(super) struct Row<'a> {
    fields: Vec<&'a str>,
    line: usize,
}

impl<'a> Row<'a> {
    /// Splits `text` at `sep`; the field count must match the header's
    /// (a trailing separator, as VISSIM writes, may add one empty field).
    pub(super) fn parse(
        text: &'a str,
        sep: char,
        line: usize,
        header: &Header,
    ) -> Result<Row<'a>, TrajectoryError> {
        let mut fields: Vec<&str> = text.split(sep).map(str::trim).collect();
        if fields.len() == header.len() + 1 && fields.last() == Some(&"") {
            fields.pop();
        }
        if fields.len() != header.len() {
            return Err(TrajectoryError::FieldCount {
                line,
                expected: header.len(),
                found: fields.len(),
            });
        }
        Ok(Row { fields, line })
    }

    /// The raw text of column `i`.
    pub(super) fn text(&self, i: usize) -> &'a str {
        self.fields.get(i).copied().unwrap_or("")
    }

    /// Column `i` as a finite number.
    pub(super) fn f64(&self, i: usize, header: &Header) -> Result<f64, TrajectoryError> {
        let t = self.text(i);
        match t.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.bad(i, header, "a finite number")),
        }
    }

    /// Column `i` as a vehicle number.
    pub(super) fn id(&self, i: usize, header: &Header) -> Result<u32, TrajectoryError> {
        self.text(i)
            .parse::<u32>()
            .map_err(|_| self.bad(i, header, "a vehicle number (0 ..= 4294967295)"))
    }

    /// Optional column as a number, `default` when the file has no such
    /// column.
    pub(super) fn f64_or(
        &self,
        i: Option<usize>,
        header: &Header,
        default: f64,
    ) -> Result<f64, TrajectoryError> {
        i.map_or(Ok(default), |i| self.f64(i, header))
    }

    /// An error naming this line and column.
    pub(super) fn bad(&self, i: usize, header: &Header, wanted: &'static str) -> TrajectoryError {
        TrajectoryError::BadValue {
            line: self.line,
            column: header.name(i).to_string(),
            value: self.text(i).to_string(),
            wanted,
        }
    }

    /// The line number.
    pub(super) fn line(&self) -> usize {
        self.line
    }
}
