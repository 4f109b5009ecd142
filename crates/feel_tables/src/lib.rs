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

/// A table of named, flat columns, in order.
#[derive(Default)]
pub struct Table {
    columns: Vec<Column>,
    ragged: Option<(String, usize, usize)>,
}

impl Table {
    /// An empty table.
    pub fn new() -> Table {
        Table::default()
    }

    fn push(&mut self, column: Column) -> &mut Table {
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

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Column::len)
    }

    fn frame(&self, path: &Path) -> Result<DataFrame, TableError> {
        if let Some((column, found, expected)) = self.ragged.clone() {
            return Err(TableError::Ragged { column, found, expected });
        }
        DataFrame::new(self.rows(), self.columns.clone())
            .map_err(|e| TableError::Polars { path: path.into(), reason: e.to_string() })
    }

    /// Writes the table as Parquet (zstd, statistics on, written serially so
    /// the bytes do not depend on the thread count). Returns the file size.
    pub fn write_parquet(&self, path: &Path) -> Result<u64, TableError> {
        let mut frame = self.frame(path)?;
        let file = File::create(path).map_err(|source| TableError::Io { path: path.into(), source })?;
        ParquetWriter::new(file)
            .with_compression(ParquetCompression::Zstd(None))
            .set_parallel(false)
            .finish(&mut frame)
            .map_err(|e| TableError::Polars { path: path.into(), reason: e.to_string() })
    }

    /// Writes the table as CSV with a header row.
    pub fn write_csv(&self, path: &Path) -> Result<(), TableError> {
        let mut frame = self.frame(path)?;
        let mut file = File::create(path).map_err(|source| TableError::Io { path: path.into(), source })?;
        CsvWriter::new(&mut file)
            .include_header(true)
            .finish(&mut frame)
            .map_err(|e| TableError::Polars { path: path.into(), reason: e.to_string() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ragged_columns_are_refused() {
        let mut table = Table::new();
        table.u32("a", vec![1, 2]).f64("b", vec![1.0]);
        let err = table.write_parquet(Path::new("/tmp/never-written.parquet")).unwrap_err();
        assert!(err.to_string().contains("column b has 1 rows"), "{err}");
    }

    #[test]
    fn parquet_and_csv_are_written_deterministically() {
        let dir = std::env::temp_dir().join(format!("feel-tables-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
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
        assert!(csv.starts_with("n,x,s,even\n0,0.0,row 0,true\n"), "{}", &csv[..40]);
    }
}
