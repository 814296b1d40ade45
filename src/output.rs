//! Writing runs to disk: CSV trajectories with every value exactly as computed (shortest
//! round-trip decimal), so that another tool reading them sees the same doubles.

use std::fmt::Write as _;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};

use crate::cosim::Row;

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

/// Writes rows as CSV with the header of [`Row::COLUMNS`].
pub fn write_rows(path: &Path, rows: &[Row]) -> Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut w = BufWriter::new(file);
    let mut line = String::with_capacity(256);
    line.push_str(&Row::COLUMNS.join(","));
    line.push('\n');
    for r in rows {
        for (i, v) in r.values().iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            push_exact(&mut line, *v);
        }
        line.push('\n');
        if line.len() > 1 << 16 {
            w.write_all(line.as_bytes())?;
            line.clear();
        }
    }
    w.write_all(line.as_bytes())?;
    w.flush()
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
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
}
