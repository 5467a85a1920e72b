//! The CSV backend: RFC 4180 text, one header line of column names, `,` between
//! values, `\n` after each row. Floats are written in their shortest form that reads
//! back to the same bits (`0.1`, `1e-7`, `NaN`, `inf`); flags as `1`/`0`; an absent
//! value (an event without a drone) as an empty field.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::fields::{Field, Get, Row};
use super::{EventSink, ExportError, FlightSink, Meta, write_error};
use swarmshow_files::AtomicFile;
use swarmshow_runtime::log::Event;

/// Bytes buffered before a write to the file.
const BUFFER: usize = 1 << 20;

/// `<path>.partial`, buffered; errors name the partial file.
fn create(path: &Path) -> Result<(BufWriter<AtomicFile>, PathBuf), ExportError> {
    let file = AtomicFile::create(path).map_err(|(at, e)| write_error(&at)(e))?;
    let partial = file.partial().to_path_buf();
    Ok((BufWriter::with_capacity(BUFFER, file), partial))
}

/// Everything written, the file still at its partial name: the caller commits it.
fn finish(out: BufWriter<AtomicFile>, path: &Path) -> Result<AtomicFile, ExportError> {
    out.into_inner()
        .map_err(|e| write_error(path)(e.into_error()))
}

/// A float in its shortest round-trip form (`1.0`, `0.1`, `1e-7`, `NaN`, `inf`,
/// `-inf`), which pandas, polars and MATLAB read back to the same bits.
fn float(line: &mut String, x: f64) {
    line.push_str(zmij::Buffer::new().format(x));
}

/// An integer.
fn int(line: &mut String, x: impl itoa::Integer) {
    line.push_str(itoa::Buffer::new().format(x));
}

/// A text field, quoted when it holds a comma, a quote or a line break.
fn text(line: &mut String, s: &str) {
    if s.contains([',', '"', '\n', '\r']) {
        line.push('"');
        line.push_str(&s.replace('"', "\"\""));
        line.push('"');
    } else {
        line.push_str(s);
    }
}

/// The flight table as CSV.
pub struct CsvFlight {
    path: PathBuf,
    out: BufWriter<AtomicFile>,
    fields: Vec<&'static Field>,
    line: String,
}

impl CsvFlight {
    /// Start the table that will be `path` (written at `<path>.partial`) with its header
    /// line.
    pub fn create(path: &Path, fields: &[&'static Field]) -> Result<Self, ExportError> {
        let (mut out, path) = create(path)?;
        let header: Vec<&str> = fields.iter().map(|f| f.name).collect();
        writeln!(out, "{}", header.join(",")).map_err(write_error(&path))?;
        Ok(Self {
            path,
            out,
            fields: fields.to_vec(),
            line: String::with_capacity(1024),
        })
    }
}

impl FlightSink for CsvFlight {
    fn row(&mut self, row: &Row) -> Result<(), ExportError> {
        let line = &mut self.line;
        line.clear();
        for (k, f) in self.fields.iter().enumerate() {
            if k > 0 {
                line.push(',');
            }
            match f.get {
                Get::F64(g) => float(line, g(row)),
                Get::I64(g) => int(line, g(row)),
                Get::I32(g) => int(line, g(row)),
                Get::Bool(g) => line.push(if g(row) { '1' } else { '0' }),
                Get::U8(g) => int(line, g(row)),
                Get::Str(g) => text(line, g(row)),
            }
        }
        line.push('\n');
        self.out
            .write_all(line.as_bytes())
            .map_err(write_error(&self.path))
    }

    fn finish(self: Box<Self>, _meta: &Meta) -> Result<AtomicFile, ExportError> {
        finish(self.out, &self.path)
    }
}

/// The events table as CSV: `tick,time_s,kind,drone,other,detail`.
pub struct CsvEvents {
    path: PathBuf,
    out: BufWriter<AtomicFile>,
    line: String,
}

impl CsvEvents {
    /// Start the table that will be `path` (written at `<path>.partial`) with its header
    /// line.
    pub fn create(path: &Path) -> Result<Self, ExportError> {
        let (mut out, path) = create(path)?;
        writeln!(out, "{}", super::EVENT_COLUMNS.join(",")).map_err(write_error(&path))?;
        Ok(Self {
            path,
            out,
            line: String::new(),
        })
    }
}

impl EventSink for CsvEvents {
    fn event(&mut self, e: &Event, time_s: f64) -> Result<(), ExportError> {
        let line = &mut self.line;
        line.clear();
        int(line, e.tick);
        line.push(',');
        float(line, time_s);
        line.push(',');
        line.push_str(super::event_kind(e.kind));
        line.push(',');
        if let Some(d) = e.drone {
            int(line, d);
        }
        line.push(',');
        if let Some(o) = e.other {
            int(line, o);
        }
        line.push(',');
        text(line, &e.detail);
        line.push('\n');
        self.out
            .write_all(line.as_bytes())
            .map_err(write_error(&self.path))
    }

    fn finish(self: Box<Self>, _meta: &Meta) -> Result<AtomicFile, ExportError> {
        finish(self.out, &self.path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_are_written_to_read_back_to_the_same_bits() {
        for x in [
            0.1,
            -0.0,
            1.0,
            1e-7,
            123456789.123,
            f64::MIN_POSITIVE,
            f64::MAX,
            0.1 + 0.2,
            -2.5e20,
        ] {
            let mut s = String::new();
            float(&mut s, x);
            let back: f64 = s.parse().expect("parses");
            assert_eq!(back.to_bits(), x.to_bits(), "{x} as {s}");
        }
        let mut s = String::new();
        float(&mut s, f64::NAN);
        assert_eq!(s, "NaN");
        s.clear();
        float(&mut s, f64::NEG_INFINITY);
        assert_eq!(s.parse::<f64>().ok(), Some(f64::NEG_INFINITY), "{s}");
    }

    #[test]
    fn text_with_commas_or_quotes_is_quoted() {
        let mut s = String::new();
        text(&mut s, "plain");
        assert_eq!(s, "plain");
        s.clear();
        text(&mut s, "a, \"b\"");
        assert_eq!(s, "\"a, \"\"b\"\"\"");
    }
}
