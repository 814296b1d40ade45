//! Writing runs to disk: CSV trajectories with every value exactly as computed (shortest
//! round-trip decimal), so that another tool reading them sees the same doubles.

use std::fmt::Write as _;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};

use crane_model::closed_loop::Coupling;

use crate::cosim::{Config, Master, Row};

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

/// A saved run as TOML, a scenario file that reruns it (`--config NAME.params.toml --scenario
/// none`): the time grid and coupling, the GUIDs of both FMUs, then `[controller]` and `[plant]`
/// with every parameter (and unconnected input) of each, set or at its start value, so that the
/// file means the same run whatever the start values of a later FMU ([`crate::saved`]).
pub fn params_toml(cfg: &Config, master: &Master) -> String {
    let mut out = String::from(
        "# Every parameter of both FMUs as this run had it, and the GUIDs of the FMUs: rerun with\n\
         # crane-dobc-fmu simulate --config FILE --scenario none (Python: config=FILE, scenario=\"none\").\n",
    );
    let _ = writeln!(out, "h = {}", toml_number(cfg.h));
    let _ = writeln!(out, "t_end = {}", toml_number(cfg.t_end));
    let _ = writeln!(out, "settle_from = {}", toml_number(cfg.settle_from));
    let _ = writeln!(out, "coupling = {:?}", coupling_name(cfg.coupling));
    out.push_str(&crate::saved::tables(cfg, master, &|_, _| false));
    out
}

/// The name `--coupling` and scenario files take.
pub fn coupling_name(c: Coupling) -> &'static str {
    match c {
        Coupling::GaussSeidel => "gauss-seidel",
        Coupling::Jacobi => "jacobi",
    }
}

/// A double as a TOML float that reads back to the same value (`15.0`, `0.001`).
pub fn toml_number(v: f64) -> String {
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
    fn csv_header_names_every_column_with_its_unit() {
        let h = super::csv_header();
        assert!(h.starts_with("t [s],x [m],x_dot [m/s],theta [rad]"));
        assert_eq!(h.split(',').count(), crate::cosim::Row::COLUMNS.len());
    }
}
