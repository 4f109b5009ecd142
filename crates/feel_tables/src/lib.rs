//! Tidy tables written as Parquet (or CSV) with polars, so polars in Python
//! or Rust reads feel's results directly. Columns are flat (no nested
//! types: they have interop bugs between writers and readers). This is the
//! only crate that depends on polars; callers build a [`Table`] of plain
//! vectors.
//!
//! ```no_run
//! use feel_tables::Table;
//! let mut table = Table::new();
//! table.u32("location", vec![0, 1, 2]).f64("error", vec![0.5, 0.25, 0.0]);
//! table.write_parquet("errors.parquet".as_ref()).unwrap();
//! ```

use std::fs::File;
use std::path::{Path, PathBuf};

use polars::prelude::*;
use thiserror::Error;

/// What can go wrong writing a table.
#[derive(Debug, Error)]
pub enum TableError {
    /// The file could not be created or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// polars refused the table.
    #[error("{path}: {reason}")]
    Polars {
        /// The file.
        path: PathBuf,
        /// polars' message.
        reason: String,
    },
    /// Columns of different lengths.
    #[error("column {column} has {found} rows, the table {expected}")]
    Ragged {
        /// The column.
        column: String,
        /// Its rows.
        found: usize,
        /// The table's rows.
        expected: usize,
    },
}

/// The code of a null row of a [`StrColumn`].
const NULL_CODE: u32 = u32::MAX;

/// A string column built row by row, each distinct value stored once: rows
/// repeat a few values (a file's path, a joint's name) in runs, and a row
/// costs a comparison with the previous one, not a string of its own.
#[derive(Debug, Clone, Default)]
pub struct StrColumn {
    values: Vec<String>,
    codes: Vec<u32>,
    last: Option<u32>,
}

impl StrColumn {
    /// Appends a row.
    pub fn push(&mut self, value: &str) {
        let code = self.code(value);
        self.codes.push(code);
    }

    /// Appends `rows` rows of one value.
    pub fn push_repeat(&mut self, value: &str, rows: usize) {
        let code = self.code(value);
        self.codes.extend(std::iter::repeat_n(code, rows));
    }

    /// Appends a row that may be null.
    pub fn push_opt(&mut self, value: Option<&str>) {
        self.push_repeat_opt(value, 1);
    }

    /// Appends `rows` rows of one value that may be null.
    pub fn push_repeat_opt(&mut self, value: Option<&str>, rows: usize) {
        match value {
            Some(value) => self.push_repeat(value, rows),
            None => self.codes.extend(std::iter::repeat_n(NULL_CODE, rows)),
        }
    }

    /// The code of `value`, stored on first sight, for [`StrColumn::push_code`].
    pub fn code(&mut self, value: &str) -> u32 {
        let code = match self.last {
            Some(code) if self.values[code as usize] == value => code,
            _ => match self.values.iter().position(|v| v == value) {
                Some(at) => at as u32,
                None => {
                    self.values.push(value.to_owned());
                    (self.values.len() - 1) as u32
                }
            },
        };
        self.last = Some(code);
        code
    }

    /// Appends a row by a code from [`StrColumn::code`].
    pub fn push_code(&mut self, code: u32) {
        self.codes.push(code);
    }

    /// Rows so far.
    pub fn len(&self) -> usize {
        self.codes.len()
    }

    /// True without rows.
    pub fn is_empty(&self) -> bool {
        self.codes.is_empty()
    }
}

/// A table of named, flat columns, in order.
#[derive(Default)]
pub struct Table {
    columns: Vec<Entry>,
    ragged: Option<(String, usize, usize)>,
}

/// A column of a [`Table`]: polars' own, or strings kept as codes into
/// their distinct values until the table is written.
enum Entry {
    Polars(Column),
    Coded(Coded),
}

/// A string column of a few distinct values: `values` in the order the rows
/// first name them, each row a code into them. Parquet stores such a column
/// as that dictionary and the codes; handing polars the codes spares it
/// finding the distinct values again, a hash and a string comparison a row.
struct Coded {
    name: String,
    values: Vec<String>,
    codes: Vec<u32>,
}

impl Coded {
    /// Rows naming `values` by index, renumbered in the order first named.
    fn of(name: &str, values: &[&str], rows: impl Iterator<Item = usize>) -> Coded {
        let mut renumbered = vec![NULL_CODE; values.len()];
        let mut coded = Coded { name: name.to_owned(), values: Vec::new(), codes: Vec::new() };
        coded.codes.reserve(rows.size_hint().0);
        for index in rows {
            let code = &mut renumbered[index];
            if *code == NULL_CODE {
                *code = coded.values.len() as u32;
                coded.values.push(values[index].to_owned());
            }
            coded.codes.push(*code);
        }
        coded
    }

    /// The column as polars' strings, one per row.
    fn strings(&self) -> Column {
        let values = &self.values;
        StringChunked::from_iter_values(
            self.name.as_str().into(),
            self.codes.iter().map(|&c| values[c as usize].as_str()),
        )
        .into_column()
    }

    /// The column as polars writes it to Parquet: an enum of its values
    /// (written as their dictionary, then the codes) where polars would
    /// dictionary-encode the strings the same way (up to 128 rows, or at
    /// most one value in two rows: polars writes plain strings above about
    /// three in four) and put all the codes in one page (up to
    /// [`ENUM_ROWS`] rows); else its strings.
    fn for_parquet(&self) -> PolarsResult<Column> {
        let rows = self.codes.len();
        if rows == 0 || rows > ENUM_ROWS || rows > 128 && self.values.len() * 2 > rows {
            return Ok(self.strings());
        }
        // An enum's codes are written as they are (a categorical's would be
        // renumbered per row group, through a hash map).
        let categories = FrozenCategories::new(self.values.iter().map(String::as_str))?;
        let physical = categories.physical();
        let dtype = DataType::from_frozen_categories(categories);
        let name: PlSmallStr = self.name.as_str().into();
        // One value (a run's reading, say): its first row, repeated, as
        // polars repeats a value, not each row's code looked up again.
        let codes = if self.values.len() == 1 { &self.codes[..1] } else { &self.codes[..] };
        let series = match physical {
            CategoricalPhysical::U8 => CategoricalChunked::<Categorical8Type>::from_cats_and_dtype(
                UInt8Chunked::from_vec(name, codes.iter().map(|&c| c as u8).collect()),
                dtype,
            )
            .into_series(),
            CategoricalPhysical::U16 => CategoricalChunked::<Categorical16Type>::from_cats_and_dtype(
                UInt16Chunked::from_vec(name, codes.iter().map(|&c| c as u16).collect()),
                dtype,
            )
            .into_series(),
            CategoricalPhysical::U32 => CategoricalChunked::<Categorical32Type>::from_cats_and_dtype(
                UInt32Chunked::from_vec(name, codes.to_vec()),
                dtype,
            )
            .into_series(),
        };
        let series = if series.len() < rows { series.new_from_index(0, rows) } else { series };
        Ok(series.into_column())
    }
}

impl Entry {
    fn name(&self) -> &str {
        match self {
            Entry::Polars(column) => column.name().as_str(),
            Entry::Coded(coded) => &coded.name,
        }
    }

    fn len(&self) -> usize {
        match self {
            Entry::Polars(column) => column.len(),
            Entry::Coded(coded) => coded.codes.len(),
        }
    }
}

impl Table {
    /// An empty table.
    pub fn new() -> Table {
        Table::default()
    }

    /// True if the table has a column called `name`.
    pub fn has(&self, name: &str) -> bool {
        self.columns.iter().any(|c| c.name() == name)
    }

    fn push(&mut self, column: Column) -> &mut Table {
        self.push_entry(Entry::Polars(column))
    }

    fn push_entry(&mut self, column: Entry) -> &mut Table {
        if let Some(first) = self.columns.first()
            && first.len() != column.len()
            && self.ragged.is_none()
        {
            self.ragged = Some((column.name().to_string(), column.len(), first.len()));
        }
        self.columns.push(column);
        self
    }

    /// Adds a `u32` column.
    pub fn u32(&mut self, name: &str, values: Vec<u32>) -> &mut Table {
        self.push(Column::new(name.into(), values))
    }

    /// Adds a `u64` column.
    pub fn u64(&mut self, name: &str, values: Vec<u64>) -> &mut Table {
        self.push(Column::new(name.into(), values))
    }

    /// Adds an `i64` column.
    pub fn i64(&mut self, name: &str, values: Vec<i64>) -> &mut Table {
        self.push(Column::new(name.into(), values))
    }

    /// Adds an `f64` column.
    pub fn f64(&mut self, name: &str, values: Vec<f64>) -> &mut Table {
        self.push(Column::new(name.into(), values))
    }

    /// Adds an `f64` column with missing values.
    pub fn opt_f64(&mut self, name: &str, values: Vec<Option<f64>>) -> &mut Table {
        self.push(Column::new(name.into(), values))
    }

    /// Adds a boolean column.
    pub fn bool(&mut self, name: &str, values: Vec<bool>) -> &mut Table {
        self.push(Column::new(name.into(), values))
    }

    /// Adds a string column.
    pub fn str(&mut self, name: &str, values: Vec<String>) -> &mut Table {
        self.push(Column::new(name.into(), values))
    }

    /// Adds a `u32` column with missing values.
    pub fn opt_u32(&mut self, name: &str, values: Vec<Option<u32>>) -> &mut Table {
        self.push(Column::new(name.into(), values))
    }

    /// Adds a string column built with [`StrColumn`] (nulls where its rows
    /// were pushed as `None`).
    pub fn strs(&mut self, name: &str, column: StrColumn) -> &mut Table {
        let values: Vec<&str> = column.values.iter().map(String::as_str).collect();
        if !column.codes.contains(&NULL_CODE) {
            return self.str_of(name, &values, column.codes.iter().map(|&c| c as usize));
        }
        let rows = column.codes.iter().map(|&c| values.get(c as usize).copied());
        let column = StringChunked::from_iter_options(name.into(), rows);
        self.push(column.into_column())
    }

    /// Adds a string column of one value in every row.
    pub fn str_const(&mut self, name: &str, value: &str, rows: usize) -> &mut Table {
        let values = if rows > 0 { vec![value.to_owned()] } else { Vec::new() };
        self.push_entry(Entry::Coded(Coded { name: name.to_owned(), values, codes: vec![0; rows] }))
    }

    /// Adds a string column whose rows each name one of a few `values` by
    /// index (policy, class names): no string is allocated per row.
    pub fn str_of(&mut self, name: &str, values: &[&str], rows: impl Iterator<Item = usize>) -> &mut Table {
        self.push_entry(Entry::Coded(Coded::of(name, values, rows)))
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Entry::len)
    }

    fn frame(&self, path: &Path) -> Result<DataFrame, TableError> {
        self.check_ragged()?;
        self.frame_with(|coded| Ok(coded.strings()))
            .map_err(|e| TableError::Polars { path: path.into(), reason: e.to_string() })
    }

    /// The table as polars writes it to Parquet: coded string columns go
    /// in as enums ([`Coded::for_parquet`]) but are written (under
    /// [`Table::schema`]) and read back as strings.
    fn parquet_frame(&self) -> PolarsResult<DataFrame> {
        self.frame_with(Coded::for_parquet)
    }

    /// The columns' names and types as written (coded strings as strings).
    fn schema(&self) -> Schema {
        self.columns
            .iter()
            .map(|entry| match entry {
                Entry::Polars(column) => column.field().into_owned(),
                Entry::Coded(coded) => Field::new(coded.name.as_str().into(), DataType::String),
            })
            .collect()
    }

    fn check_ragged(&self) -> Result<(), TableError> {
        match self.ragged.clone() {
            Some((column, found, expected)) => Err(TableError::Ragged { column, found, expected }),
            None => Ok(()),
        }
    }

    /// The frame of the table's columns, each coded one as `coded` makes it.
    fn frame_with(&self, coded: impl Fn(&Coded) -> PolarsResult<Column>) -> PolarsResult<DataFrame> {
        let columns = self
            .columns
            .iter()
            .map(|entry| match entry {
                Entry::Polars(column) => Ok(column.clone()),
                Entry::Coded(c) => coded(c),
            })
            .collect::<PolarsResult<Vec<Column>>>()?;
        DataFrame::new(self.rows(), columns)
    }

    /// The table as a [`ReadTable`] in memory (for aggregation without a
    /// file); `name` stands for the file in error messages.
    pub fn into_read(self, name: &Path) -> Result<ReadTable, TableError> {
        let frame = self.frame(name)?;
        Ok(ReadTable { path: name.into(), frame })
    }

    /// Writes the table as Parquet (zstd, statistics on). Columns are
    /// encoded in parallel, but row groups are cut by row count alone and
    /// written in order, so the bytes do not depend on the thread count.
    /// Returns the file size.
    pub fn write_parquet(&self, path: &Path) -> Result<u64, TableError> {
        // A table of more rows than an enum is written for goes to polars
        // as strings, to be cut into row groups as it cuts them.
        let mut strings = if self.rows() > ENUM_ROWS { Some(self.frame(path)?) } else { None };
        self.check_ragged()?;
        let file = File::create(path).map_err(|source| TableError::Io { path: path.into(), source })?;
        let mut sink = Sink::buffered(file);
        let written = match strings.as_mut() {
            Some(frame) => parquet_writer(&mut sink).finish(frame),
            None => self.write_one_row_group(&mut sink),
        };
        sink.result(path, written)
    }

    /// Writes the table to `sink` as one row group, as polars writes a table
    /// of up to [`ENUM_ROWS`] rows.
    fn write_one_row_group(&self, sink: impl std::io::Write) -> PolarsResult<u64> {
        let mut writer = parquet_writer(sink).batched(&self.schema())?;
        writer.write_batch(&self.parquet_frame()?)?;
        writer.finish()
    }

    /// Writes the table as CSV with a header row.
    pub fn write_csv(&self, path: &Path) -> Result<(), TableError> {
        let file = File::create(path).map_err(|source| TableError::Io { path: path.into(), source })?;
        self.write_csv_to(path, file)
    }

    /// Writes the table as CSV with a header row to `sink` (standard output,
    /// say); `name` names it in errors.
    pub fn write_csv_to(&self, name: &Path, sink: impl std::io::Write) -> Result<(), TableError> {
        let mut frame = self.frame(name)?;
        let mut sink = Sink { inner: sink, failed: None };
        let written = CsvWriter::new(&mut sink).include_header(true).finish(&mut frame);
        sink.result(name, written)
    }
}

/// The most rows a coded string column is written as an enum: a data page
/// (1 MiB) holds them all whatever the width of its codes. Polars' own
/// dictionary has 32-bit codes, and a page of those holds 2^20 / 5 rows;
/// an enum of a few values has 8-bit ones, so a longer column would be cut
/// into pages elsewhere than polars cuts it.
const ENUM_ROWS: usize = (1 << 20) / 5;

/// polars' Parquet writer as feel writes every table: zstd, statistics on,
/// columns encoded in parallel.
fn parquet_writer<W: std::io::Write>(sink: W) -> ParquetWriter<W> {
    ParquetWriter::new(sink).with_compression(ParquetCompression::Zstd(None)).set_parallel(true)
}

/// A Parquet file written a table at a time, each a row group: a table of
/// millions of rows in bounded memory. Every table must have the first
/// one's columns; the row groups are the tables, so the bytes depend on
/// how the caller cuts them, never on the thread count.
pub struct TableWriter {
    path: PathBuf,
    writer: Option<polars::io::parquet::write::BatchedWriter<SharedSink>>,
    /// The file, buffered, with the first I/O error met writing it.
    sink: SharedSink,
}

/// A [`Sink`] that both polars' writer and the [`TableWriter`] holding it
/// reach: the writer writes through it, the table writer flushes it after
/// the footer and takes the error it kept.
#[derive(Clone)]
struct SharedSink(std::sync::Arc<std::sync::Mutex<Sink<std::io::BufWriter<File>>>>);

impl std::io::Write for SharedSink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.lock().map_err(|_| std::io::Error::other("a table writer panicked"))?.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.0.lock().map_err(|_| std::io::Error::other("a table writer panicked"))?.flush()
    }
}

impl TableWriter {
    /// Creates (truncates) `path`.
    pub fn create(path: &Path) -> Result<TableWriter, TableError> {
        let file = File::create(path).map_err(|source| TableError::Io { path: path.into(), source })?;
        let sink = SharedSink(std::sync::Arc::new(std::sync::Mutex::new(Sink::buffered(file))));
        Ok(TableWriter { path: path.into(), writer: None, sink })
    }

    /// Appends `table`'s rows as one row group.
    pub fn write(&mut self, table: &Table) -> Result<(), TableError> {
        table.check_ragged()?;
        let polars_error =
            |e: PolarsError| TableError::Polars { path: self.path.clone(), reason: e.to_string() };
        let frame = table.parquet_frame().map_err(polars_error)?;
        let writer = match self.writer.as_mut() {
            Some(writer) => writer,
            None => {
                let writer =
                    parquet_writer(self.sink.clone()).batched(&table.schema()).map_err(polars_error)?;
                self.writer.insert(writer)
            }
        };
        let written = writer.write_batch(&frame);
        self.check(written)
    }

    /// The first I/O error the sink kept, else polars' own.
    fn check<T>(&mut self, written: PolarsResult<T>) -> Result<T, TableError> {
        let kept = self.sink.0.lock().ok().and_then(|mut sink| sink.failed.take());
        if let Some(source) = kept {
            return Err(TableError::Io { path: self.path.clone(), source });
        }
        written.map_err(|e| TableError::Polars { path: self.path.clone(), reason: e.to_string() })
    }

    /// Writes the footer (an empty `empty` table first if nothing was
    /// written, so the file has its columns), flushes the file and returns
    /// its size.
    pub fn finish(mut self, empty: &Table) -> Result<u64, TableError> {
        if self.writer.is_none() {
            self.write(empty)?;
        }
        let finished = match self.writer.as_ref() {
            Some(writer) => writer.finish(),
            None => Ok(0),
        };
        let size = self.check(finished)?;
        // polars flushes after its footer; flushing here as well keeps the
        // buffered end of the file from depending on that.
        let flushed = std::io::Write::flush(&mut self.sink);
        self.check(flushed.map_err(PolarsError::from))?;
        Ok(size)
    }
}

/// A writer that keeps the first I/O error it met: polars reports a failed
/// write in its own words ("Invalid thrift: transport error"), and the cause
/// (a full disk, say) would be lost.
struct Sink<W> {
    inner: W,
    failed: Option<std::io::Error>,
}

impl<W: std::io::Write> std::io::Write for Sink<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.inner.write(buf).map_err(|e| self.keep(e))
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush().map_err(|e| self.keep(e))
    }
}

impl Sink<std::io::BufWriter<File>> {
    /// A file written through a buffer: polars writes a page's header, and
    /// the footer, a few bytes at a time, and each write would otherwise be
    /// a system call (tens of thousands for a file of replayed episodes).
    fn buffered(file: File) -> Self {
        Sink { inner: std::io::BufWriter::with_capacity(1 << 16, file), failed: None }
    }
}

impl<W: std::io::Write> Sink<W> {
    /// Keeps `error` (the first one) and hands polars a copy.
    fn keep(&mut self, error: std::io::Error) -> std::io::Error {
        let copy = std::io::Error::new(error.kind(), error.to_string());
        if self.failed.is_none() {
            self.failed = Some(error);
        }
        copy
    }

    /// What writing through the sink came to, flushed: the I/O error itself
    /// if there was one.
    fn result<T>(mut self, path: &Path, written: PolarsResult<T>) -> Result<T, TableError> {
        let flushed = std::io::Write::flush(&mut self);
        if let Some(source) = self.failed.take() {
            return Err(TableError::Io { path: path.into(), source });
        }
        let value = written.map_err(|e| TableError::Polars { path: path.into(), reason: e.to_string() })?;
        flushed.map_err(|source| TableError::Io { path: path.into(), source })?;
        Ok(value)
    }
}

/// One aggregate of [`ReadTable::group`], named by its output column.
#[derive(Debug, Clone, Copy)]
pub enum Agg<'a> {
    /// Rows in the group.
    Count(&'a str),
    /// Sum of an integer or boolean column (as `u64`; `true` counts 1).
    Sum {
        /// The input column.
        column: &'a str,
        /// The output column.
        out: &'a str,
    },
    /// Mean of a numeric column (as `f64`).
    Mean {
        /// The input column.
        column: &'a str,
        /// The output column.
        out: &'a str,
    },
}

/// A table read back from Parquet or CSV, with typed column access.
#[derive(Debug, Clone)]
pub struct ReadTable {
    path: PathBuf,
    frame: DataFrame,
}

impl ReadTable {
    /// Reads `path`: Parquet if it ends in `.parquet`, else CSV with a header row.
    pub fn open(path: &Path) -> Result<ReadTable, TableError> {
        let polars = |e: PolarsError| TableError::Polars { path: path.into(), reason: e.to_string() };
        let frame = if path.extension().is_some_and(|e| e == "parquet") {
            let file = File::open(path).map_err(|source| TableError::Io { path: path.into(), source })?;
            ParquetReader::new(file).finish().map_err(polars)?
        } else {
            if !path.exists() {
                let source = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
                return Err(TableError::Io { path: path.into(), source });
            }
            CsvReadOptions::default()
                .with_has_header(true)
                .try_into_reader_with_file_path(Some(path.into()))
                .and_then(|reader| reader.finish())
                .map_err(polars)?
        };
        Ok(ReadTable { path: path.into(), frame })
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.frame.height()
    }

    /// The file it came from (or the name given to an in-memory table).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Group by `keys` and aggregate, with polars: one row per distinct key
    /// combination, in the order the combinations first appear.
    pub fn group(&self, keys: &[&str], aggs: &[Agg<'_>]) -> Result<ReadTable, TableError> {
        for name in keys.iter().copied().chain(aggs.iter().filter_map(|a| match a {
            Agg::Count(_) => None,
            Agg::Sum { column, .. } | Agg::Mean { column, .. } => Some(*column),
        })) {
            self.find(name)?;
        }
        let polars = |e: PolarsError| TableError::Polars { path: self.path.clone(), reason: e.to_string() };
        // polars' eager group-by: the lazy engine is a large build for these
        // few aggregates.
        let grouped = self.frame.group_by_stable(keys.iter().copied()).map_err(polars)?;
        let mut columns = grouped.keys();
        for agg in aggs {
            let column = match *agg {
                Agg::Count(out) => {
                    let sizes: Vec<u64> = grouped.get_groups().iter().map(|g| g.len() as u64).collect();
                    Column::new(out.into(), sizes)
                }
                Agg::Sum { column, out } | Agg::Mean { column, out } => {
                    let mean = matches!(agg, Agg::Mean { .. });
                    let dtype = if mean { DataType::Float64 } else { DataType::UInt64 };
                    let mut frame = self.frame.clone();
                    frame.with_column(self.find(column)?.cast(&dtype).map_err(polars)?).map_err(polars)?;
                    let regrouped =
                        frame.group_by_stable(keys.iter().copied()).map_err(polars)?.select([column]);
                    #[allow(deprecated)] // polars' eager aggregates, without the lazy engine
                    let aggregated = if mean { regrouped.mean() } else { regrouped.sum() }.map_err(polars)?;
                    let mut result = aggregated
                        .column(&format!("{column}_{}", if mean { "mean" } else { "sum" }))
                        .map_err(polars)?
                        .clone();
                    result.rename(out.into());
                    result
                }
            };
            columns.push(column);
        }
        let frame = DataFrame::new_infer_height(columns).map_err(polars)?;
        Ok(ReadTable { path: self.path.clone(), frame })
    }

    /// The column `name` as `dtype`, strictly: a missing value, a value of
    /// another kind (text in a number column, a fraction in an integer
    /// column) or one out of the type's range is an error naming the row
    /// (1-based, not counting a CSV's header) and the value.
    fn column(&self, name: &str, dtype: &DataType) -> Result<Column, TableError> {
        let found = self.find(name)?;
        let bad = |row: usize, what: String| TableError::Polars {
            path: self.path.clone(),
            reason: format!("column '{name}' row {}: {what}", row + 1),
        };
        if found.null_count() > 0 {
            let row = (0..found.len()).find(|&i| found.get(i).is_ok_and(|v| v.is_null())).unwrap_or(0);
            return Err(bad(row, "missing value".into()));
        }
        let source = found.dtype();
        let kind = match dtype {
            DataType::UInt32 | DataType::UInt64 => "a whole number",
            DataType::Float64 => "a number",
            DataType::Boolean => "true or false",
            _ => "text",
        };
        let compatible = match dtype {
            DataType::UInt32 | DataType::UInt64 => source.is_integer(),
            DataType::Float64 => source.is_integer() || source.is_float(),
            DataType::Boolean => *source == DataType::Boolean,
            _ => true,
        };
        if !compatible {
            // The first value that is not of the kind wanted.
            let row = (0..found.len())
                .find(|&i| {
                    found.get(i).is_ok_and(|v| match dtype {
                        DataType::UInt32 | DataType::UInt64 => {
                            v.extract::<i128>().is_none()
                                || v.extract::<f64>().is_some_and(|f| f.fract() != 0.0)
                        }
                        DataType::Float64 => v.extract::<f64>().is_none(),
                        _ => true,
                    })
                })
                .unwrap_or(0);
            let value = found.get(row).map(|v| v.to_string()).unwrap_or_default();
            return Err(bad(row, format!("{value} is not {kind} (the column is {source})")));
        }
        found.strict_cast(dtype).map_err(|_| {
            let max = if *dtype == DataType::UInt32 { u64::from(u32::MAX) } else { u64::MAX };
            let row = (0..found.len())
                .find(|&i| {
                    found
                        .get(i)
                        .is_ok_and(|v| v.extract::<i128>().is_none_or(|n| n < 0 || n > i128::from(max)))
                })
                .unwrap_or(0);
            let value = found.get(row).map(|v| v.to_string()).unwrap_or_default();
            bad(row, format!("{value} is out of range for {dtype} (0 to {max})"))
        })
    }

    /// True if the table has a column called `name`.
    pub fn has(&self, name: &str) -> bool {
        self.frame.column(name).is_ok()
    }

    /// The columns' names, in the table's order.
    pub fn names(&self) -> Vec<String> {
        self.frame.get_column_names().into_iter().map(|n| n.to_string()).collect()
    }

    /// The column `name`, or an error naming it and the file.
    fn find(&self, name: &str) -> Result<&Column, TableError> {
        self.frame.column(name).map_err(|_| TableError::Polars {
            path: self.path.clone(),
            reason: format!("no column '{name}'"),
        })
    }

    fn typed_error(&self, name: &str, e: PolarsError) -> TableError {
        TableError::Polars { path: self.path.clone(), reason: format!("column '{name}': {e}") }
    }

    /// A column as `u32` (cast if it was read as another integer type).
    pub fn u32(&self, name: &str) -> Result<Vec<u32>, TableError> {
        let c = self.column(name, &DataType::UInt32)?;
        Ok(c.u32().map_err(|e| self.typed_error(name, e))?.into_no_null_iter().collect())
    }

    /// A column as `u64`.
    pub fn u64(&self, name: &str) -> Result<Vec<u64>, TableError> {
        let c = self.column(name, &DataType::UInt64)?;
        Ok(c.u64().map_err(|e| self.typed_error(name, e))?.into_no_null_iter().collect())
    }

    /// A column as `i64`.
    pub fn i64(&self, name: &str) -> Result<Vec<i64>, TableError> {
        let c = self.column(name, &DataType::Int64)?;
        Ok(c.i64().map_err(|e| self.typed_error(name, e))?.into_no_null_iter().collect())
    }

    /// A column as `f64`.
    pub fn f64(&self, name: &str) -> Result<Vec<f64>, TableError> {
        let c = self.column(name, &DataType::Float64)?;
        Ok(c.f64().map_err(|e| self.typed_error(name, e))?.into_no_null_iter().collect())
    }

    /// A nullable `f64` column (`None` where missing).
    pub fn opt_f64(&self, name: &str) -> Result<Vec<Option<f64>>, TableError> {
        let found = self.find(name)?;
        let source = found.dtype();
        if !(source.is_integer() || source.is_float() || *source == DataType::Null) {
            let row = (0..found.len())
                .find(|&i| found.get(i).is_ok_and(|v| !v.is_null() && v.extract::<f64>().is_none()))
                .unwrap_or(0);
            let value = found.get(row).map(|v| v.to_string()).unwrap_or_default();
            return Err(TableError::Polars {
                path: self.path.clone(),
                reason: format!(
                    "column '{name}' row {}: {value} is not a number (the column is {source})",
                    row + 1
                ),
            });
        }
        let cast = found.cast(&DataType::Float64).map_err(|e| self.typed_error(name, e))?;
        Ok(cast.f64().map_err(|e| self.typed_error(name, e))?.iter().collect())
    }

    /// A column as booleans.
    pub fn bool(&self, name: &str) -> Result<Vec<bool>, TableError> {
        let c = self.column(name, &DataType::Boolean)?;
        Ok(c.bool().map_err(|e| self.typed_error(name, e))?.iter().map(|v| v.unwrap_or(false)).collect())
    }

    /// A column as strings.
    pub fn str(&self, name: &str) -> Result<Vec<String>, TableError> {
        let c = self.column(name, &DataType::String)?;
        Ok(c.str()
            .map_err(|e| self.typed_error(name, e))?
            .iter()
            .map(|v| v.unwrap_or_default().to_owned())
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn group_counts_sums_and_means_in_first_appearance_order() {
        let mut t = Table::new();
        t.str("p", ["b", "a", "b", "a", "b"].map(String::from).to_vec())
            .u32("n", vec![1, 2, 3, 4, 5])
            .bool("ok", vec![true, false, true, true, false]);
        let read = t.into_read(Path::new("memory")).unwrap();
        let g = read
            .group(
                &["p"],
                &[
                    Agg::Count("rows"),
                    Agg::Sum { column: "n", out: "n_sum" },
                    Agg::Sum { column: "ok", out: "ok_sum" },
                    Agg::Mean { column: "n", out: "n_mean" },
                ],
            )
            .unwrap();
        assert_eq!(g.str("p").unwrap(), ["b", "a"]);
        assert_eq!(g.u64("rows").unwrap(), [3, 2]);
        assert_eq!(g.u64("n_sum").unwrap(), [9, 6]);
        assert_eq!(g.u64("ok_sum").unwrap(), [2, 1]);
        assert_eq!(g.f64("n_mean").unwrap(), [3.0, 3.0]);
        let err = read.group(&["q"], &[Agg::Count("rows")]).unwrap_err().to_string();
        let mut t = Table::new();
        t.opt_f64("x", vec![Some(1.5), None]);
        let read = t.into_read(Path::new("memory")).unwrap();
        assert_eq!(read.opt_f64("x").unwrap(), [Some(1.5), None]);
        assert!(read.f64("x").unwrap_err().to_string().contains("missing value"));
        assert!(err.contains("memory") && err.contains("no column 'q'"), "{err}");
    }

    #[test]
    fn interned_indexed_and_constant_strings_write_the_same_bytes_as_owned_ones() {
        let scratch = tempfile::Builder::new().prefix("feel-tables-str-").tempdir().unwrap();
        let dir = scratch.path();
        let joints = ["bh_j11_joint", "bh_j12_joint", "table_yaw"];
        let rows: Vec<usize> = (0..5000).map(|i| (i * 7 + i / 13) % joints.len()).collect();
        let mut owned = Table::new();
        owned
            .str("joint", rows.iter().map(|&i| joints[i].to_owned()).collect())
            .str("file", rows.iter().map(|&i| format!("file-{}", i / 2)).collect())
            .str("draws", vec!["with-replacement".to_owned(); rows.len()]);
        let mut interned = StrColumn::default();
        for &i in &rows {
            interned.push(joints[i]);
        }
        let mut files = StrColumn::default();
        for &i in &rows {
            files.push_repeat(&format!("file-{}", i / 2), 1);
        }
        let mut built = Table::new();
        built.strs("joint", interned).strs("file", files).str_const("draws", "with-replacement", rows.len());
        let mut indexed = Table::new();
        indexed
            .str_of("joint", &joints, rows.iter().copied())
            .str_of("file", &["file-0", "file-1"], rows.iter().map(|&i| i / 2))
            .str_of("draws", &["with-replacement"], rows.iter().map(|_| 0));
        let bytes = |t: &Table, name: &str| {
            let path = dir.join(name);
            t.write_parquet(&path).unwrap();
            std::fs::read(path).unwrap()
        };
        let expected = bytes(&owned, "owned.parquet");
        assert_eq!(bytes(&built, "built.parquet"), expected);
        assert_eq!(bytes(&indexed, "indexed.parquet"), expected);
    }

    #[test]
    fn indexed_strings_write_polars_own_bytes_in_every_shape_and_read_back_as_strings() {
        let scratch = tempfile::Builder::new().prefix("feel-tables-coded-").tempdir().unwrap();
        let dir = scratch.path();
        let names: Vec<String> = (0..300).map(|i| format!("value-{i:03}")).collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        // (rows, each row's value): few values; each row its own under
        // polars' 128-row limit and over it (plain strings then); unused
        // values; one value in every row; as many rows as an enum is written
        // for (one page); a table polars cuts into row groups (strings
        // then); none.
        let shapes: [(usize, Vec<usize>); 8] = [
            (5000, (0..5000).map(|i| (i * 7 + i / 13) % 3).collect()),
            (100, (0..100).rev().collect()),
            (200, (0..200).map(|i| (i * 37) % 199).collect()),
            (1000, (0..1000).map(|i| 2 + i % 5).collect()),
            (70_000, vec![5; 70_000]),
            (ENUM_ROWS, (0..ENUM_ROWS).map(|i| (i / 1000) % 4).collect()),
            (3 * ENUM_ROWS + 7, (0..3 * ENUM_ROWS + 7).map(|i| (i / 100_003) % 9).collect()),
            (0, Vec::new()),
        ];
        for (rows, codes) in shapes {
            assert_eq!(codes.len(), rows);
            let mut owned = Table::new();
            owned
                .str("s", codes.iter().map(|&i| names[i].clone()).collect())
                .u32("n", (0..rows as u32).collect());
            let mut indexed = Table::new();
            indexed.str_of("s", &refs, codes.iter().copied()).u32("n", (0..rows as u32).collect());
            let (a, b) =
                (dir.join(format!("owned-{rows}.parquet")), dir.join(format!("indexed-{rows}.parquet")));
            owned.write_parquet(&a).unwrap();
            indexed.write_parquet(&b).unwrap();
            assert!(
                std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(),
                "{rows} rows: the files differ"
            );
            let read = ReadTable::open(&b).unwrap();
            let expected: Vec<&str> = codes.iter().map(|&i| refs[i]).collect();
            assert_eq!(read.str("s").unwrap(), expected, "{rows} rows");
        }
        // Streamed row groups, each naming the values in its own order.
        // The last longer than an enum is written for.
        let groups =
            [vec![4, 1, 4, 0], vec![0, 2, 2, 9, 1], vec![7], (0..ENUM_ROWS + 1).map(|i| 3 - i % 3).collect()];
        let (a, b) = (dir.join("owned-groups.parquet"), dir.join("indexed-groups.parquet"));
        let (mut owned_writer, mut indexed_writer) =
            (TableWriter::create(&a).unwrap(), TableWriter::create(&b).unwrap());
        for group in &groups {
            let mut owned = Table::new();
            owned
                .str("s", group.iter().map(|&i| names[i].clone()).collect())
                .str("k", vec!["a".into(); group.len()]);
            let mut indexed = Table::new();
            indexed.str_of("s", &refs[..10], group.iter().copied()).str_const("k", "a", group.len());
            owned_writer.write(&owned).unwrap();
            indexed_writer.write(&indexed).unwrap();
        }
        let mut empty = Table::new();
        empty.str("s", Vec::new()).str("k", Vec::new());
        owned_writer.finish(&empty).unwrap();
        indexed_writer.finish(&empty).unwrap();
        assert!(std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(), "streamed: the files differ");
        let read = ReadTable::open(&b).unwrap();
        let expected: Vec<&str> = groups.iter().flatten().map(|&i| refs[i]).collect();
        assert_eq!(read.str("s").unwrap(), expected);
    }

    /// /dev/full takes every open and refuses every write: a table small
    /// enough to wait in the buffer until the footer, and one that fills
    /// it on the way, both fail with the disk's own error and the path.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_full_disk_is_reported_however_much_was_buffered() {
        let full = Path::new("/dev/full");
        for rows in [3u32, 200_000] {
            let mut t = Table::new();
            t.u32("n", (0..rows).collect()).str_const("s", "x", rows as usize);
            let is_full = |err: &TableError| {
                matches!(err, TableError::Io { path, source }
                    if path == full && source.kind() == std::io::ErrorKind::StorageFull)
            };
            let err = t.write_parquet(full).unwrap_err();
            assert!(is_full(&err), "{rows} rows, write_parquet: {err}");
            let mut writer = TableWriter::create(full).unwrap();
            let err = match writer.write(&t) {
                Ok(()) => writer.finish(&t).unwrap_err(),
                Err(err) => err,
            };
            assert!(is_full(&err), "{rows} rows, TableWriter: {err}");
        }
    }

    #[test]
    fn ragged_columns_are_refused() {
        let mut table = Table::new();
        table.u32("a", vec![1, 2]).f64("b", vec![1.0]);
        let err = table.write_parquet(Path::new("/tmp/never-written.parquet")).unwrap_err();
        assert!(err.to_string().contains("column b has 1 rows"), "{err}");
    }

    #[test]
    fn parquet_and_csv_are_written_deterministically() {
        let scratch = tempfile::Builder::new().prefix("feel-tables-").tempdir().unwrap();
        let dir = scratch.path();
        let make = || {
            let mut t = Table::new();
            t.u32("n", (0..1000).collect())
                .f64("x", (0..1000).map(|i| f64::from(i) / 7.0).collect())
                .str("s", (0..1000).map(|i| format!("row {i}")).collect())
                .bool("even", (0..1000).map(|i| i % 2 == 0).collect());
            t
        };
        make().write_parquet(&dir.join("a.parquet")).unwrap();
        make().write_parquet(&dir.join("b.parquet")).unwrap();
        let a = std::fs::read(dir.join("a.parquet")).unwrap();
        assert_eq!(a, std::fs::read(dir.join("b.parquet")).unwrap());
        assert_eq!(&a[..4], b"PAR1");
        make().write_csv(&dir.join("a.csv")).unwrap();
        let csv = std::fs::read_to_string(dir.join("a.csv")).unwrap();
        assert!(csv.starts_with("n,x,s,even\n0,0.0,row 0,true\n"), "{csv}");
        // Both read back to the same values, f64 bit for bit.
        for file in ["a.parquet", "a.csv"] {
            let back = ReadTable::open(&dir.join(file)).unwrap();
            assert_eq!(back.rows(), 1000);
            assert_eq!(back.u32("n").unwrap(), (0..1000).collect::<Vec<u32>>());
            assert_eq!(back.f64("x").unwrap(), (0..1000).map(|i| f64::from(i) / 7.0).collect::<Vec<f64>>());
            assert_eq!(back.str("s").unwrap()[999], "row 999");
            let err = back.f64("missing").unwrap_err().to_string();
            assert!(err.contains("no column 'missing'") && err.contains(file), "{err}");
        }
    }
}
