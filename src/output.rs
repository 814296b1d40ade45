//! Writing runs to disk: CSV trajectories with every value exactly as computed (shortest
//! round-trip decimal), so that another tool reading them sees the same doubles.

use std::fmt::Write as _;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};

use crate::cosim::{Config, Row};
use crate::fmu::Value;

/// `v` as the shortest decimal that parses back to the same double; plain notation for
/// ordinary magnitudes, exponent notation for very small or large ones.
pub fn exact(v: f64) -> String {
    let mut s = String::new();
    push_exact(&mut s, v);
    s
}

fn push_exact(s: &mut String, v: f64) {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-5..1e16).contains(&a) {
        let _ = write!(s, "{v}");
    } else {
        let _ = write!(s, "{v:e}");
    }
}

/// The CSV header: every column with its unit, `t [s],x [m],...,theta [rad],...`.
pub fn csv_header() -> String {
    Row::COLUMNS
        .iter()
        .zip(Row::UNITS)
        .map(|(c, u)| format!("{c} [{u}]"))
        .collect::<Vec<_>>()
        .join(",")
}

/// Writes rows to a CSV file as they come, so a run of any length needs no memory for its
/// trajectory.
pub struct CsvWriter {
    path: std::path::PathBuf,
    w: BufWriter<std::fs::File>,
    line: String,
}

impl CsvWriter {
    /// Creates `path` and writes the header ([`csv_header`]).
    pub fn create(path: &Path) -> Result<CsvWriter> {
        let file = std::fs::File::create(path)
            .with_context(|| format!("cannot create {}", path.display()))?;
        let mut line = String::with_capacity(1 << 17);
        line.push_str(&csv_header());
        line.push('\n');
        Ok(CsvWriter {
            path: path.to_owned(),
            w: BufWriter::new(file),
            line,
        })
    }

    /// Appends one row.
    pub fn row(&mut self, r: &Row) -> Result<()> {
        for (i, v) in r.values().iter().enumerate() {
            if i > 0 {
                self.line.push(',');
            }
            push_exact(&mut self.line, *v);
        }
        self.line.push('\n');
        if self.line.len() > 1 << 16 {
            self.w
                .write_all(self.line.as_bytes())
                .with_context(|| format!("cannot write {}", self.path.display()))?;
            self.line.clear();
        }
        Ok(())
    }

    /// Writes what is buffered and closes the file.
    pub fn finish(mut self) -> Result<()> {
        self.w
            .write_all(self.line.as_bytes())
            .and_then(|()| self.w.flush())
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
}

/// Writes rows as CSV with the header of [`csv_header`].
pub fn write_rows(path: &Path, rows: &[Row]) -> Result<()> {
    let mut w = CsvWriter::create(path)?;
    for r in rows {
        w.row(r)?;
    }
    w.finish()
}

/// The resolved parameters of a run as TOML: the time grid, then `[controller]` and `[plant]`
/// with every value the run sets (the FMUs' defaults for the rest).
pub fn params_toml(cfg: &Config) -> String {
    let mut out = String::from(
        "# Resolved parameters of this run; every other variable keeps its FMU start value.\n",
    );
    let _ = writeln!(out, "h = {}", toml_number(cfg.h));
    let _ = writeln!(out, "t_end = {}", toml_number(cfg.t_end));
    let _ = writeln!(out, "settle_from = {}", toml_number(cfg.settle_from));
    for (table, list) in [("controller", &cfg.controller), ("plant", &cfg.plant)] {
        let _ = writeln!(out, "\n[{table}]");
        for (name, v) in list {
            let text = match v {
                Value::Real(x) => toml_number(*x),
                other => other.to_string(),
            };
            let _ = writeln!(out, "{name} = {text}");
        }
    }
    out
}

/// A double as a TOML float that reads back to the same value (`15.0`, `0.001`).
fn toml_number(v: f64) -> String {
    let s = exact(v);
    if s.contains(['.', 'e', 'n', 'i']) {
        s
    } else {
        format!("{s}.0")
    }
}

/// Creates `dir` (and parents) with a clear error.
pub fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the output folder {}", dir.display()))
}

#[cfg(test)]
mod tests {
    use super::exact;

    #[test]
    fn numbers_round_trip() {
        for v in [
            0.0,
            -0.0,
            1.0,
            0.1,
            15.0,
            -2.5e-7,
            1.0 / 3.0,
            123456.789,
            6.02e23,
            f64::MIN_POSITIVE,
            -70.4812345678901,
        ] {
            let s = exact(v);
            assert_eq!(
                s.parse::<f64>().unwrap().to_bits(),
                v.to_bits(),
                "{v} -> {s}"
            );
        }
        assert_eq!(exact(15.0), "15");
        assert_eq!(exact(-2.5e-7), "-2.5e-7");
    }

    #[test]
    fn params_toml_reads_back_as_a_scenario_file() {
        use crate::cosim::Config;
        use crate::fmu::Value;
        use crate::spec::RunFile;
        let cfg = Config {
            controller: vec![
                ("m".into(), Value::Real(12.0)),
                ("k1".into(), Value::Real(0.1 + 0.2)),
                ("law".into(), Value::Integer(2)),
            ],
            plant: vec![("disturbance_hold".into(), Value::Integer(1))],
            h: 1e-7,
            t_end: 20.0,
            settle_from: 10.0,
            coupling: Default::default(),
        };
        let text = super::params_toml(&cfg);
        let f: RunFile = toml::from_str(&text).unwrap();
        assert_eq!(
            (f.h, f.t_end, f.settle_from),
            (Some(1e-7), Some(20.0), Some(10.0))
        );
        assert_eq!(f.controller["k1"].to_string(), format!("{:?}", 0.1 + 0.2));
        assert_eq!(f.controller["law"].to_string(), "2");
        assert_eq!(f.plant["disturbance_hold"].to_string(), "1");
    }

    #[test]
    fn csv_header_names_every_column_with_its_unit() {
        let h = super::csv_header();
        assert!(h.starts_with("t [s],x [m],x_dot [m/s],theta [rad]"));
        assert_eq!(h.split(',').count(), crate::cosim::Row::COLUMNS.len());
    }
}
