//! A contact matrix (METHOD.md §1): one row per hold sample, one column per
//! channel of the hand (the BH8's fingers 1–3, spread and wrist yaw; any
//! other hand's own list).

/// Samples × channels, row-major.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Matrix {
    channels: usize,
    values: Vec<f64>,
}

impl Matrix {
    /// An empty matrix of `channels` columns.
    pub fn new(channels: usize) -> Matrix {
        Matrix { channels, values: Vec::new() }
    }

    /// An empty matrix of `channels` columns with room for `samples` rows.
    pub fn with_capacity(channels: usize, samples: usize) -> Matrix {
        Matrix { channels, values: Vec::with_capacity(channels * samples) }
    }

    /// The matrix of fixed-width `rows`.
    pub fn from_rows<const C: usize>(rows: &[[f64; C]]) -> Matrix {
        Matrix { channels: C, values: rows.iter().flatten().copied().collect() }
    }

    /// The matrix of `channels` columns whose rows, one after the other,
    /// are `values`; `None` unless `values` fills whole rows.
    pub fn from_values(channels: usize, values: Vec<f64>) -> Option<Matrix> {
        (channels > 0 && values.len().is_multiple_of(channels)).then_some(Matrix { channels, values })
    }

    /// Appends a row; `false` (and nothing appended) unless it has one value
    /// per channel.
    pub fn push_row(&mut self, row: &[f64]) -> bool {
        if row.len() != self.channels {
            return false;
        }
        self.values.extend_from_slice(row);
        true
    }

    /// Number of columns.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Number of rows.
    pub fn samples(&self) -> usize {
        self.values.len().checked_div(self.channels).unwrap_or(0)
    }

    /// True when it has no rows.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Row `sample`.
    pub fn row(&self, sample: usize) -> &[f64] {
        &self.values[sample * self.channels..][..self.channels]
    }

    /// The rows in order.
    pub fn rows(&self) -> std::slice::ChunksExact<'_, f64> {
        self.values.chunks_exact(self.channels.max(1))
    }

    /// Column `channel`, sample by sample.
    pub fn column(&self, channel: usize) -> impl Iterator<Item = f64> + '_ {
        self.rows().map(move |row| row[channel])
    }

    /// Every value, row after row.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_and_columns_are_read_back_as_written() {
        let m = Matrix::from_rows(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        assert_eq!((m.channels(), m.samples()), (3, 2));
        assert_eq!(m.row(1), [4.0, 5.0, 6.0]);
        assert_eq!(m.column(2).collect::<Vec<_>>(), [3.0, 6.0]);
        let mut built = Matrix::with_capacity(3, 2);
        assert!(built.push_row(&[1.0, 2.0, 3.0]) && built.push_row(&[4.0, 5.0, 6.0]));
        assert!(!built.push_row(&[7.0]));
        assert_eq!(built, m);
        assert_eq!(Matrix::from_values(3, m.values().to_vec()), Some(m));
        assert_eq!(Matrix::from_values(3, vec![1.0]), None);
        assert_eq!(Matrix::from_values(0, vec![]), None);
        assert_eq!(Matrix::new(0).samples(), 0);
        assert_eq!(Matrix::new(0).rows().count(), 0);
    }
}
