//! A small column table written as CSV and Parquet side by side
//! (interfaces.md), and read back from CSV.
use crate::core::{CalibError, Result};
use std::path::Path;

/// One column.
#[derive(Debug, Clone, PartialEq)]
pub enum Col {
    F64(Vec<f64>),
    I64(Vec<i64>),
    Str(Vec<String>),
    Bool(Vec<bool>),
}

impl Col {
    fn len(&self) -> usize {
        match self {
            Col::F64(v) => v.len(),
            Col::I64(v) => v.len(),
            Col::Str(v) => v.len(),
            Col::Bool(v) => v.len(),
        }
    }

    fn cell(&self, i: usize) -> String {
        match self {
            Col::F64(v) => fmt_f64(v[i]),
            Col::I64(v) => v[i].to_string(),
            Col::Str(v) => csv_quote(&v[i]),
            Col::Bool(v) => v[i].to_string(),
        }
    }
}

fn fmt_f64(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        // shortest representation that round-trips
        format!("{x:?}")
    }
}

fn csv_quote(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Named columns of equal length.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    pub columns: Vec<(String, Col)>,
}

impl Table {
    /// An empty table.
    pub fn new() -> Self {
        Table::default()
    }

    /// Adds a column (builder style).
    pub fn with(mut self, name: &str, col: Col) -> Self {
        self.columns.push((name.to_string(), col));
        self
    }

    /// Number of rows (0 for no columns).
    pub fn rows(&self) -> usize {
        self.columns.first().map(|(_, c)| c.len()).unwrap_or(0)
    }

    /// Checks that all columns have the same length.
    pub fn validate(&self) -> Result<()> {
        let n = self.rows();
        for (name, c) in &self.columns {
            if c.len() != n {
                return Err(CalibError::Other(format!("table column {name} has {} rows, expected {n}", c.len())));
            }
        }
        Ok(())
    }

    /// A column by name.
    pub fn col(&self, name: &str) -> Option<&Col> {
        self.columns.iter().find(|(n, _)| n == name).map(|(_, c)| c)
    }

    /// A numeric column as f64 (I64 converted, Bool as 0/1).
    pub fn f64s(&self, name: &str) -> Option<Vec<f64>> {
        match self.col(name)? {
            Col::F64(v) => Some(v.clone()),
            Col::I64(v) => Some(v.iter().map(|&x| x as f64).collect()),
            Col::Bool(v) => Some(v.iter().map(|&x| if x { 1.0 } else { 0.0 }).collect()),
            Col::Str(_) => None,
        }
    }

    /// A string column (other types formatted).
    pub fn strs(&self, name: &str) -> Option<Vec<String>> {
        let c = self.col(name)?;
        Some((0..c.len()).map(|i| match c {
            Col::Str(v) => v[i].clone(),
            other => other.cell(i),
        }).collect())
    }

    /// CSV text with a header row.
    pub fn to_csv(&self) -> String {
        let mut s = String::new();
        let names: Vec<String> = self.columns.iter().map(|(n, _)| csv_quote(n)).collect();
        s.push_str(&names.join(","));
        s.push('\n');
        for i in 0..self.rows() {
            let cells: Vec<String> = self.columns.iter().map(|(_, c)| c.cell(i)).collect();
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        s
    }

    /// Parquet bytes (polars writer).
    pub fn to_parquet(&self) -> Result<Vec<u8>> {
        use polars::prelude::*;
        self.validate()?;
        let cols: Vec<Column> = self
            .columns
            .iter()
            .map(|(n, c)| {
                let name: PlSmallStr = n.as_str().into();
                match c {
                    Col::F64(v) => Column::new(name, v.as_slice()),
                    Col::I64(v) => Column::new(name, v.as_slice()),
                    Col::Str(v) => Column::new(name, v.iter().map(|s| s.as_str()).collect::<Vec<&str>>()),
                    Col::Bool(v) => Column::new(name, v.as_slice()),
                }
            })
            .collect();
        let mut df = DataFrame::new(self.rows(), cols).map_err(|e| CalibError::Other(format!("parquet: {e}")))?;
        let mut buf = Vec::new();
        ParquetWriter::new(&mut buf)
            .finish(&mut df)
            .map_err(|e| CalibError::Other(format!("parquet: {e}")))?;
        Ok(buf)
    }

    /// Parses CSV written by [`Table::to_csv`]: each column becomes I64,
    /// F64, Bool or Str, whichever parses for every row.
    pub fn from_csv(text: &str, path: &str) -> Result<Table> {
        let mut lines = text.lines().filter(|l| !l.is_empty());
        let header = lines.next().ok_or_else(|| CalibError::bad_file(path, "empty CSV"))?;
        let names = split_csv_line(header);
        let mut raw: Vec<Vec<String>> = vec![Vec::new(); names.len()];
        for (ln, line) in lines.enumerate() {
            let cells = split_csv_line(line);
            if cells.len() != names.len() {
                return Err(CalibError::bad_file(path, format!("row {} has {} cells, header has {}", ln + 2, cells.len(), names.len())));
            }
            for (k, c) in cells.into_iter().enumerate() {
                raw[k].push(c);
            }
        }
        let mut t = Table::new();
        for (name, cells) in names.into_iter().zip(raw) {
            let col = if !cells.is_empty() && cells.iter().all(|c| c.parse::<i64>().is_ok()) {
                Col::I64(cells.iter().map(|c| c.parse().unwrap_or(0)).collect())
            } else if !cells.is_empty() && cells.iter().all(|c| parse_f64(c).is_some()) {
                Col::F64(cells.iter().map(|c| parse_f64(c).unwrap_or(f64::NAN)).collect())
            } else if !cells.is_empty() && cells.iter().all(|c| c == "true" || c == "false") {
                Col::Bool(cells.iter().map(|c| c == "true").collect())
            } else {
                Col::Str(cells)
            };
            t.columns.push((name, col));
        }
        Ok(t)
    }

    /// Reads a CSV file.
    pub fn read_csv(path: &Path) -> Result<Table> {
        let text = std::fs::read_to_string(path).map_err(|e| CalibError::io(path, e))?;
        Table::from_csv(&text, &path.display().to_string())
    }
}

fn parse_f64(s: &str) -> Option<f64> {
    match s {
        "NaN" => Some(f64::NAN),
        "inf" => Some(f64::INFINITY),
        "-inf" => Some(f64::NEG_INFINITY),
        _ => s.parse().ok(),
    }
}

fn split_csv_line(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(ch) = chars.next() {
        match (ch, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            (c, _) => cur.push(c),
        }
    }
    out.push(cur);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Table {
        Table::new()
            .with("phi", Col::F64(vec![0.1, 0.2, 1.0 / 3.0]))
            .with("d", Col::I64(vec![8, 16, 32]))
            .with("lattice", Col::Str(vec!["sc".into(), "random, 2".into(), "fcc".into()]))
            .with("converged", Col::Bool(vec![true, false, true]))
    }

    #[test]
    fn csv_round_trip_is_exact() {
        let t = sample();
        let back = Table::from_csv(&t.to_csv(), "mem").unwrap();
        assert_eq!(back, t);
    }

    #[test]
    fn parquet_has_magic_bytes() {
        let bytes = sample().to_parquet().unwrap();
        assert_eq!(&bytes[..4], b"PAR1");
        assert_eq!(&bytes[bytes.len() - 4..], b"PAR1");
    }

    #[test]
    fn ragged_table_is_refused() {
        let t = Table::new().with("a", Col::F64(vec![1.0])).with("b", Col::F64(vec![]));
        assert!(t.to_parquet().is_err());
    }
}
