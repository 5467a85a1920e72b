//! The Parquet backend, through the Apache `parquet` crate's low-level column writer
//! (no Arrow): the flight table buffered column by column and written one row group
//! of [`ROW_GROUP_ROWS`] rows at a time, Snappy-compressed. Floats are DOUBLE, the
//! tick INT64, ids and counts INT32, LED channels INT32 annotated as unsigned 8-bit,
//! liveness BOOLEAN, texts and names (`nav_mode`, `failsafe_action`) UTF-8 strings; an event without a drone has a null there.
//! The file's key-value metadata carries the run's provenance ([`Meta`]).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use swarmshow_files::AtomicFile;

use parquet::basic::{Compression, LogicalType, Repetition, Type as Physical};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int32Type, Int64Type};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::{ColumnPath, Type, TypePtr};

use super::fields::{Field, Get, Kind, Row};
use super::{EVENT_COLUMNS, EventSink, ExportError, FlightSink, Meta, event_kind};
use swarmshow_runtime::log::Event;

/// Rows of one row group: 65,536 rows of the full flight table buffer ≈ 32 MB.
pub const ROW_GROUP_ROWS: usize = 1 << 16;

fn failed(path: &Path) -> impl Fn(parquet::errors::ParquetError) -> ExportError + '_ {
    move |e| ExportError::Write {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

fn column(name: &str, physical: Physical, logical: Option<LogicalType>, optional: bool) -> TypePtr {
    let repetition = if optional {
        Repetition::OPTIONAL
    } else {
        Repetition::REQUIRED
    };
    // Only names and types from this module reach the builder; it cannot refuse them
    // (a unit test builds every schema).
    Arc::new(
        Type::primitive_type_builder(name, physical)
            .with_repetition(repetition)
            .with_logical_type(logical)
            .build()
            .unwrap_or_else(|e| unreachable!("column {name}: {e}")),
    )
}

fn schema(name: &str, columns: Vec<TypePtr>) -> TypePtr {
    Arc::new(
        Type::group_type_builder(name)
            .with_fields(columns)
            .build()
            .unwrap_or_else(|e| unreachable!("schema {name}: {e}")),
    )
}

/// The Parquet type of a flight column.
fn flight_column(f: &Field) -> TypePtr {
    match f.kind() {
        Kind::F64 => column(f.name, Physical::DOUBLE, None, false),
        Kind::I64 => column(f.name, Physical::INT64, None, false),
        Kind::I32 => column(f.name, Physical::INT32, None, false),
        Kind::Bool => column(f.name, Physical::BOOLEAN, None, false),
        Kind::U8 => column(
            f.name,
            Physical::INT32,
            Some(LogicalType::integer(8, false)),
            false,
        ),
        Kind::Str => column(
            f.name,
            Physical::BYTE_ARRAY,
            Some(LogicalType::String),
            false,
        ),
    }
}

/// The flight table's Parquet schema for `fields`.
pub fn flight_schema(fields: &[&Field]) -> TypePtr {
    schema(
        "swarmshow_flight",
        fields.iter().map(|f| flight_column(f)).collect(),
    )
}

/// The events table's Parquet schema.
pub fn events_schema() -> TypePtr {
    let [tick, time, kind, drone, other, detail] = EVENT_COLUMNS;
    schema(
        "swarmshow_events",
        vec![
            column(tick, Physical::INT64, None, false),
            column(time, Physical::DOUBLE, None, false),
            column(kind, Physical::BYTE_ARRAY, Some(LogicalType::String), false),
            column(drone, Physical::INT32, None, true),
            column(other, Physical::INT32, None, true),
            column(
                detail,
                Physical::BYTE_ARRAY,
                Some(LogicalType::String),
                false,
            ),
        ],
    )
}

/// Snappy everywhere; dictionary encoding only for the integer and name columns (ticks,
/// ids, counts, colours, modes repeat; measured floats almost never do, and trying a dictionary
/// on them costs time for nothing).
fn properties(fields: &[&Field]) -> Arc<WriterProperties> {
    let mut b = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_dictionary_enabled(false);
    for f in fields {
        if matches!(f.kind(), Kind::I64 | Kind::I32 | Kind::U8 | Kind::Str) {
            b = b.set_column_dictionary_enabled(ColumnPath::from(f.name), true);
        }
    }
    Arc::new(b.build())
}

/// End a table's file: the run's provenance as key-value metadata, the footer; the
/// caller commits it (sync, rename).
fn close(
    mut writer: SerializedFileWriter<AtomicFile>,
    path: &Path,
    meta: &Meta,
) -> Result<AtomicFile, ExportError> {
    for kv in key_values(meta) {
        writer.append_key_value_metadata(kv);
    }
    writer.into_inner().map_err(failed(path))
}

/// `<path>.partial` as the Parquet writer's file; errors name the partial file.
fn create(path: &Path) -> Result<(AtomicFile, PathBuf), ExportError> {
    let file = AtomicFile::create(path).map_err(|(at, e)| super::write_error(&at)(e))?;
    let partial = file.partial().to_path_buf();
    Ok((file, partial))
}

fn key_values(meta: &Meta) -> Vec<KeyValue> {
    meta.pairs()
        .into_iter()
        .map(|(k, v)| KeyValue::new(format!("swarmshow.{k}"), v))
        .collect()
}

/// One column's values of the current row group.
enum Buffer {
    F64(Vec<f64>),
    I64(Vec<i64>),
    I32(Vec<i32>),
    Bool(Vec<bool>),
    Str(Vec<ByteArray>),
}

impl Buffer {
    fn of(kind: Kind) -> Self {
        match kind {
            Kind::F64 => Buffer::F64(Vec::with_capacity(ROW_GROUP_ROWS)),
            Kind::I64 => Buffer::I64(Vec::with_capacity(ROW_GROUP_ROWS)),
            Kind::I32 | Kind::U8 => Buffer::I32(Vec::with_capacity(ROW_GROUP_ROWS)),
            Kind::Bool => Buffer::Bool(Vec::with_capacity(ROW_GROUP_ROWS)),
            Kind::Str => Buffer::Str(Vec::with_capacity(ROW_GROUP_ROWS)),
        }
    }
}

/// The flight table as Parquet.
pub struct ParquetFlight {
    path: PathBuf,
    writer: SerializedFileWriter<AtomicFile>,
    fields: Vec<&'static Field>,
    buffers: Vec<Buffer>,
    rows: usize,
}

impl ParquetFlight {
    /// Start the table at `path`.
    pub fn create(path: &Path, fields: &[&'static Field]) -> Result<Self, ExportError> {
        let (file, path) = create(path)?;
        let writer = SerializedFileWriter::new(file, flight_schema(fields), properties(fields))
            .map_err(failed(&path))?;
        Ok(Self {
            path,
            writer,
            fields: fields.to_vec(),
            buffers: fields.iter().map(|f| Buffer::of(f.kind())).collect(),
            rows: 0,
        })
    }

    fn flush_group(&mut self) -> Result<(), ExportError> {
        if self.rows == 0 {
            return Ok(());
        }
        let path = self.path.clone();
        let mut group = self.writer.next_row_group().map_err(failed(&path))?;
        for buffer in &mut self.buffers {
            let mut col = group.next_column().map_err(failed(&path))?.ok_or_else(|| {
                failed(&path)(parquet::errors::ParquetError::General(
                    "fewer columns in the schema than buffered".into(),
                ))
            })?;
            match buffer {
                Buffer::F64(v) => col
                    .typed::<DoubleType>()
                    .write_batch(v, None, None)
                    .map(|_| v.clear()),
                Buffer::I64(v) => col
                    .typed::<Int64Type>()
                    .write_batch(v, None, None)
                    .map(|_| v.clear()),
                Buffer::I32(v) => col
                    .typed::<Int32Type>()
                    .write_batch(v, None, None)
                    .map(|_| v.clear()),
                Buffer::Bool(v) => col
                    .typed::<BoolType>()
                    .write_batch(v, None, None)
                    .map(|_| v.clear()),
                Buffer::Str(v) => col
                    .typed::<ByteArrayType>()
                    .write_batch(v, None, None)
                    .map(|_| v.clear()),
            }
            .map_err(failed(&path))?;
            col.close().map_err(failed(&path))?;
        }
        group.close().map_err(failed(&path))?;
        self.rows = 0;
        Ok(())
    }
}

impl FlightSink for ParquetFlight {
    fn row(&mut self, row: &Row) -> Result<(), ExportError> {
        for (f, b) in self.fields.iter().zip(&mut self.buffers) {
            match (f.get, b) {
                (Get::F64(g), Buffer::F64(v)) => v.push(g(row)),
                (Get::I64(g), Buffer::I64(v)) => v.push(g(row)),
                (Get::I32(g), Buffer::I32(v)) => v.push(g(row)),
                (Get::U8(g), Buffer::I32(v)) => v.push(i32::from(g(row))),
                (Get::Bool(g), Buffer::Bool(v)) => v.push(g(row)),
                (Get::Str(g), Buffer::Str(v)) => v.push(ByteArray::from(g(row).as_bytes())),
                // Buffer::of made each buffer for its field's kind.
                _ => unreachable!("buffer of another kind than its column"),
            }
        }
        self.rows += 1;
        if self.rows == ROW_GROUP_ROWS {
            self.flush_group()?;
        }
        Ok(())
    }

    fn finish(mut self: Box<Self>, meta: &Meta) -> Result<AtomicFile, ExportError> {
        self.flush_group()?;
        close(self.writer, &self.path, meta)
    }
}

/// The events table as Parquet.
pub struct ParquetEvents {
    path: PathBuf,
    writer: SerializedFileWriter<AtomicFile>,
    tick: Vec<i64>,
    time: Vec<f64>,
    kind: Vec<ByteArray>,
    drone: (Vec<i32>, Vec<i16>),
    other: (Vec<i32>, Vec<i16>),
    detail: Vec<ByteArray>,
}

impl ParquetEvents {
    /// Start the table at `path`.
    pub fn create(path: &Path) -> Result<Self, ExportError> {
        let (file, path) = create(path)?;
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .build();
        let writer = SerializedFileWriter::new(file, events_schema(), Arc::new(props))
            .map_err(failed(&path))?;
        Ok(Self {
            path,
            writer,
            tick: Vec::new(),
            time: Vec::new(),
            kind: Vec::new(),
            drone: (Vec::new(), Vec::new()),
            other: (Vec::new(), Vec::new()),
            detail: Vec::new(),
        })
    }

    fn flush_group(&mut self) -> Result<(), ExportError> {
        if self.tick.is_empty() {
            return Ok(());
        }
        let path = self.path.clone();
        let mut group = self.writer.next_row_group().map_err(failed(&path))?;
        let mut k = 0;
        while let Some(mut col) = group.next_column().map_err(failed(&path))? {
            match k {
                0 => col.typed::<Int64Type>().write_batch(&self.tick, None, None),
                1 => col
                    .typed::<DoubleType>()
                    .write_batch(&self.time, None, None),
                2 => col
                    .typed::<ByteArrayType>()
                    .write_batch(&self.kind, None, None),
                3 => col
                    .typed::<Int32Type>()
                    .write_batch(&self.drone.0, Some(&self.drone.1), None),
                4 => col
                    .typed::<Int32Type>()
                    .write_batch(&self.other.0, Some(&self.other.1), None),
                _ => col
                    .typed::<ByteArrayType>()
                    .write_batch(&self.detail, None, None),
            }
            .map_err(failed(&path))?;
            col.close().map_err(failed(&path))?;
            k += 1;
        }
        group.close().map_err(failed(&path))?;
        self.tick.clear();
        self.time.clear();
        self.kind.clear();
        self.drone.0.clear();
        self.drone.1.clear();
        self.other.0.clear();
        self.other.1.clear();
        self.detail.clear();
        Ok(())
    }
}

/// Push an optional id: its value when present, and its definition level (1 present,
/// 0 null).
fn optional(column: &mut (Vec<i32>, Vec<i16>), v: Option<u32>) {
    match v {
        Some(x) => {
            column.0.push(x as i32);
            column.1.push(1);
        }
        None => column.1.push(0),
    }
}

impl EventSink for ParquetEvents {
    fn event(&mut self, e: &Event, time_s: f64) -> Result<(), ExportError> {
        self.tick.push(e.tick as i64);
        self.time.push(time_s);
        self.kind
            .push(ByteArray::from(event_kind(e.kind).as_bytes().to_vec()));
        optional(&mut self.drone, e.drone);
        optional(&mut self.other, e.other);
        self.detail
            .push(ByteArray::from(e.detail.as_bytes().to_vec()));
        if self.tick.len() == ROW_GROUP_ROWS {
            self.flush_group()?;
        }
        Ok(())
    }

    fn finish(mut self: Box<Self>, meta: &Meta) -> Result<AtomicFile, ExportError> {
        self.flush_group()?;
        close(self.writer, &self.path, meta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_builds() {
        let all: Vec<&Field> = super::super::fields::FIELDS.iter().collect();
        let s = flight_schema(&all);
        assert_eq!(s.get_fields().len(), all.len());
        assert_eq!(events_schema().get_fields().len(), EVENT_COLUMNS.len());
    }
}
