//! Time series read from CSV (stimuli, references, results) and the way an importer reads a
//! stimulus between its rows.
//!
//! A table's first column is time. Between rows a value is interpolated linearly; a time
//! listed twice is a jump, where the first row is the value just before and the last row the
//! value from then on (the convention of FMPy and the FMI Cross-Check), so a zero-order hold is
//! written as pairs of rows at each switching time.

use anyhow::{Result, anyhow, bail};

/// Which side of a jump a value is read at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The value just before the time (the first of repeated rows).
    Left,
    /// The value from the time on (the last of repeated rows).
    Right,
}

/// Two times closer than this (relative to max(1, |t|)) are the same instant: a time computed
/// as start + k h and the same time printed and parsed back may differ in the last bits.
pub const SAME_INSTANT: f64 = 1e-10;

/// Whether `a` and `b` are the same instant ([`SAME_INSTANT`]).
pub fn same_instant(a: f64, b: f64) -> bool {
    (a - b).abs() <= SAME_INSTANT * a.abs().max(b.abs()).max(1.0)
}

/// A CSV table: a time column and named signal columns.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// The signal names, in column order (time excluded).
    pub names: Vec<String>,
    /// The time column, non-decreasing.
    pub time: Vec<f64>,
    /// One column per name.
    pub columns: Vec<Vec<f64>>,
}

impl Table {
    /// Parses CSV text whose first line names the columns (quotes allowed) and whose first
    /// column is time; `what` names the file in errors.
    pub fn parse(text: &str, what: &str) -> Result<Table> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let (_, header) = lines.next().ok_or_else(|| {
            anyhow!("{what} is empty: a header line naming the columns is needed")
        })?;
        let mut names: Vec<String> = header
            .split(',')
            .map(|n| n.trim().trim_matches('"').to_owned())
            .collect();
        if names.len() < 2 {
            bail!("{what}: the header `{header}` names no signal besides time");
        }
        names.remove(0);
        let mut time = Vec::new();
        let mut columns = vec![Vec::new(); names.len()];
        for (i, line) in lines {
            let mut cells = line.split(',');
            let number = |cell: Option<&str>| -> Result<f64> {
                let cell = cell.ok_or_else(|| {
                    anyhow!(
                        "{what} line {}: fewer cells than the header's {}",
                        i + 1,
                        names.len() + 1
                    )
                })?;
                let v: f64 = cell.trim().parse().map_err(|_| {
                    anyhow!("{what} line {}: `{}` is not a number", i + 1, cell.trim())
                })?;
                if !v.is_finite() {
                    bail!("{what} line {}: `{}` is not finite", i + 1, cell.trim());
                }
                Ok(v)
            };
            let t = number(cells.next())?;
            if let Some(&last) = time.last()
                && t < last
            {
                bail!(
                    "{what} line {}: time {t} is before the previous row's {last}",
                    i + 1
                );
            }
            time.push(t);
            for c in &mut columns {
                c.push(number(cells.next())?);
            }
            if cells.next().is_some() {
                bail!(
                    "{what} line {}: more cells than the header's {}",
                    i + 1,
                    names.len() + 1
                );
            }
        }
        if time.is_empty() {
            bail!("{what} has a header but no rows");
        }
        Ok(Table {
            names,
            time,
            columns,
        })
    }

    /// The column called `name`.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// Column `c` read at `t` from `side`: constant before the first and after the last row,
    /// linear between rows, the first or last of rows at the same instant.
    pub fn value(&self, c: usize, t: f64, side: Side) -> f64 {
        let ys = &self.columns[c];
        read(&self.time, ys, t, side).unwrap_or(if t < self.time[0] {
            ys[0]
        } else {
            ys[ys.len() - 1]
        })
    }

    /// The first instant after `t` (not the same instant) at which the table jumps (a time
    /// listed twice).
    pub fn next_jump_after(&self, t: f64) -> Option<f64> {
        let ts = &self.time;
        let start = ts.partition_point(|&x| x <= t || same_instant(x, t));
        (start.max(1)..ts.len())
            .find(|&i| same_instant(ts[i - 1], ts[i]) && !same_instant(ts[i], t) && ts[i] > t)
            .map(|i| ts[i])
    }

    /// Whether the table jumps at `t`.
    pub fn jumps_at(&self, t: f64) -> bool {
        let ts = &self.time;
        let lo = ts.partition_point(|&x| x < t && !same_instant(x, t));
        lo + 1 < ts.len() && same_instant(ts[lo], t) && same_instant(ts[lo + 1], t)
    }
}

/// The series (`ts` non-decreasing) read at `t` from `side`: at rows of the same instant the
/// first (`Left`) or last (`Right`), between rows linear, outside the span `None`.
pub fn read(ts: &[f64], ys: &[f64], t: f64, side: Side) -> Option<f64> {
    let n = ts.len();
    let lo = ts.partition_point(|&x| x < t && !same_instant(x, t));
    if lo < n && same_instant(ts[lo], t) {
        let mut hi = lo;
        while hi + 1 < n && same_instant(ts[hi + 1], t) {
            hi += 1;
        }
        return Some(match side {
            Side::Left => ys[lo],
            Side::Right => ys[hi],
        });
    }
    if lo == 0 || lo == n {
        return None;
    }
    let w = (t - ts[lo - 1]) / (ts[lo] - ts[lo - 1]);
    Some(ys[lo - 1] + w * (ys[lo] - ys[lo - 1]))
}

/// Formats a table as CSV with a header, every number in Rust's shortest round-trip form.
pub fn to_csv(names: &[String], time: &[f64], columns: &[Vec<f64>]) -> String {
    let mut out = String::from("time");
    for n in names {
        out.push(',');
        out.push_str(n);
    }
    out.push('\n');
    for (i, t) in time.iter().enumerate() {
        out.push_str(&format!("{t:?}"));
        for c in columns {
            out.push_str(&format!(",{:?}", c[i]));
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn zoh() -> Table {
        Table::parse("time,F\n0,1\n1,1\n1,2\n2,2\n2,3\n3,3\n", "zoh.csv").unwrap()
    }

    #[test]
    fn a_repeated_time_is_a_jump_read_from_either_side() {
        let t = zoh();
        assert_eq!(t.value(0, 1.0, Side::Left), 1.0);
        assert_eq!(t.value(0, 1.0, Side::Right), 2.0);
        assert_eq!(t.value(0, 1.5, Side::Left), 2.0);
        assert_eq!(
            t.value(0, 0.999_999_999_999_9, Side::Right),
            2.0,
            "same instant"
        );
        assert_eq!(t.value(0, -1.0, Side::Left), 1.0);
        assert_eq!(t.value(0, 9.0, Side::Left), 3.0);
        assert_eq!(t.next_jump_after(0.0), Some(1.0));
        assert_eq!(t.next_jump_after(1.0), Some(2.0));
        assert_eq!(t.next_jump_after(2.0), None);
        assert!(t.jumps_at(2.0) && !t.jumps_at(3.0) && !t.jumps_at(0.5));
    }

    #[test]
    fn between_rows_the_value_is_linear() {
        let t = Table::parse("\"time\",\"u\"\n0,0\n2,4\n", "lin.csv").unwrap();
        assert_eq!(t.value(0, 0.5, Side::Left), 1.0);
        assert_eq!(t.column("u"), Some(&[0.0, 4.0][..]));
    }

    #[test]
    fn malformed_files_are_refused_with_the_line() {
        for (text, needle) in [
            ("", "empty"),
            ("time\n0\n", "names no signal"),
            ("time,u\n", "no rows"),
            ("time,u\n0,1\n1\n", "line 3: fewer cells"),
            ("time,u\n0,x\n", "`x` is not a number"),
            ("time,u\n1,0\n0,0\n", "before the previous"),
            ("time,u\n0,1,2\n", "more cells"),
            ("time,u\n0,nan\n", "not finite"),
        ] {
            let e = Table::parse(text, "f.csv").unwrap_err().to_string();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }
}
