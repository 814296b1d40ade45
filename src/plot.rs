//! PNG figures of closed-loop runs, laid out like the paper's: trolley position, swing angle
//! and force against time (Figs. 2-4, 6, 8), and the true and estimated φd with the estimation
//! error (Figs. 5, 7, 9). Text is drawn with DejaVu Sans from the system (installed by
//! `scripts/setup-system.sh`), so the binary carries no font.

use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::cosim::Row;

/// Where the label font is read from.
pub const FONT_PATH: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

static FONT: OnceLock<Result<(), String>> = OnceLock::new();

/// Registers the font once per process; the error says which package provides it.
pub fn ensure_font() -> Result<()> {
    FONT.get_or_init(|| {
        let bytes = std::fs::read(FONT_PATH).map_err(|e| {
            format!(
                "cannot read the figure font {FONT_PATH}: {e} (install it with \
                 `apt-get install fonts-dejavu-core`, or run scripts/setup-system.sh)"
            )
        })?;
        // The font lives for the whole process, as plotters requires.
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| format!("{FONT_PATH} is not a usable TrueType font"))
    })
    .clone()
    .map_err(|e| anyhow!(e))
}

/// One curve: a label and the rows it is drawn from.
pub struct Series<'a> {
    /// Legend text.
    pub label: String,
    /// The run.
    pub rows: &'a [Row],
}

const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];
const GREY: RGBColor = RGBColor(110, 110, 110);

fn padded(lo: f64, hi: f64) -> Range<f64> {
    if !(lo.is_finite() && hi.is_finite()) {
        return -1.0..1.0;
    }
    if hi - lo < 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let w = lo.abs().max(1e-3);
        return lo - w..hi + w;
    }
    let pad = 0.06 * (hi - lo);
    lo - pad..hi + pad
}

type Curve = (String, RGBColor, Vec<(f64, f64)>);

/// Draws one panel with its curves and a legend.
fn panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    caption: &str,
    y_desc: &str,
    t_range: Range<f64>,
    curves: &[Curve],
    legend_at: SeriesLabelPosition,
) -> Result<()> {
    let (lo, hi) = curves
        .iter()
        .flat_map(|(_, _, pts)| pts.iter().map(|p| p.1))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 20))
        .margin(12)
        // room for the last x tick label ("20") to the right of the plot area
        .margin_right(36)
        .x_label_area_size(42)
        .y_label_area_size(80)
        .build_cartesian_2d(t_range, padded(lo, hi))
        .map_err(plot_err)?;
    mesh(&mut chart, "t (s)", y_desc, 15)?;
    for (label, color, pts) in curves {
        let c = *color;
        labelled_line(
            &mut chart,
            pts,
            c.stroke_width(2),
            label.as_str(),
            (c.stroke_width(3), 24),
        )?;
    }
    legend(&mut chart, legend_at, 15, 0.85)
}

/// The chart of every figure: a PNG, f64 on both axes.
pub type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A drawing error as the figures report it.
pub fn plot_err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plot: {e}")
}

/// The light grid, axis names and [`tick`] labels of every figure (labels of size `font`,
/// axis names one larger).
pub fn mesh(chart: &mut Chart<'_, '_>, x_desc: &str, y_desc: &str, font: u32) -> Result<()> {
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", font))
        .axis_desc_style(("sans-serif", font + 1))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(plot_err)
}

/// Draws `pts` as a line ([`segments`]) with a legend entry: a `legend_len` px stroke.
pub fn labelled_line<'b>(
    chart: &mut Chart<'b, 'b>,
    pts: &[(f64, f64)],
    style: ShapeStyle,
    label: impl Into<String>,
    (legend_style, legend_len): (ShapeStyle, i32),
) -> Result<()> {
    chart
        .draw_series(segments(pts, style))
        .map_err(plot_err)?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + legend_len, y)], legend_style));
    Ok(())
}

/// The legend box at `position`: white at `opacity`, black border, labels of size `font`.
pub fn legend<'b>(
    chart: &mut Chart<'b, 'b>,
    position: SeriesLabelPosition,
    font: u32,
    opacity: f64,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font(("sans-serif", font))
        .background_style(WHITE.mix(opacity))
        .border_style(BLACK)
        .draw()
        .map_err(plot_err)
}

/// Writes the finished figure to `path`.
pub fn present(root: &DrawingArea<BitMapBackend<'_>, Shift>, path: &Path) -> Result<()> {
    root.present()
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))
}

/// A tick label: the shortest decimal of the tick rounded to 1e-9 of its magnitude, so ticks
/// read `20`, `0.05`, `-0.1` and never `-0.0` or `0.30000000000000004`.
pub fn tick(v: f64) -> String {
    if v.abs() < 1e-12 {
        return "0".to_owned();
    }
    let scale = 10f64.powi(9 - v.abs().log10().floor() as i32);
    format!("{}", (v * scale).round() / scale + 0.0)
}

/// A thick polyline as separate two-point segments. Plotters draws a thick polyline with
/// mitred joins that are not clipped, so a near-vertical step (the error at a disturbance
/// jump) used to shoot a spike through the x axis; segments have no joins.
pub fn segments(
    pts: &[(f64, f64)],
    style: ShapeStyle,
) -> impl Iterator<Item = PathElement<(f64, f64)>> + '_ {
    pts.windows(2)
        .map(move |w| PathElement::new(vec![w[0], w[1]], style))
}

fn t_range(series: &[Series<'_>]) -> Range<f64> {
    let end = series
        .iter()
        .filter_map(|s| s.rows.last().map(|r| r.t))
        .fold(0.0f64, f64::max);
    0.0..end.max(1e-9)
}

fn curve(label: &str, color: RGBColor, rows: &[Row], f: impl Fn(&Row) -> f64) -> Curve {
    (
        label.to_owned(),
        color,
        rows.iter().map(|r| (r.t, f(r))).collect(),
    )
}

/// A white figure 1100 px wide and `height` high with `title` on top and `panels` areas
/// stacked below it.
fn titled_panels<'a>(
    path: &'a Path,
    height: u32,
    title: &str,
    panels: usize,
) -> Result<(Area<'a>, Vec<Area<'a>>)> {
    ensure_font()?;
    let root = BitMapBackend::new(path, (1100, height)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (top, body) = root.split_vertically(40);
    top.titled(title, ("sans-serif", 24)).map_err(plot_err)?;
    let areas = body.split_evenly((panels, 1));
    Ok((root, areas))
}

/// A drawing area of a PNG figure.
type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// Trolley position (with the target), swing angle (deg) and force against time, one curve
/// per series (the paper's Figs. 2-4, 6, 8; several series compare laws).
pub fn response(path: &Path, title: &str, series: &[Series<'_>], target: f64) -> Result<()> {
    let (root, areas) = titled_panels(path, 1050, title, 3)?;
    let tr = t_range(series);
    let color = |i: usize| COLORS[i % COLORS.len()];
    // The target first, so the trolley curve is drawn over it once it arrives.
    let mut x_curves: Vec<Curve> = vec![(
        format!("target p_d = {target} m"),
        GREY,
        vec![(tr.start, target), (tr.end, target)],
    )];
    x_curves.extend(
        series
            .iter()
            .enumerate()
            .map(|(i, s)| curve(&s.label, color(i), s.rows, |r| r.x)),
    );
    panel(
        &areas[0],
        "Trolley position",
        "x (m)",
        tr.clone(),
        &x_curves,
        SeriesLabelPosition::LowerRight,
    )?;
    let th: Vec<Curve> = series
        .iter()
        .enumerate()
        .map(|(i, s)| curve(&s.label, color(i), s.rows, |r| r.theta.to_degrees()))
        .collect();
    panel(
        &areas[1],
        "Payload swing",
        "θ (deg)",
        tr.clone(),
        &th,
        SeriesLabelPosition::UpperRight,
    )?;
    let f: Vec<Curve> = series
        .iter()
        .enumerate()
        .map(|(i, s)| curve(&s.label, color(i), s.rows, |r| r.force))
        .collect();
    panel(
        &areas[2],
        "Control input",
        "F (N)",
        tr,
        &f,
        SeriesLabelPosition::UpperRight,
    )?;
    present(&root, path)
}

/// True φd (from the plant) and the observer's φ̂d, and the error φ̂d − φd (Figs. 5, 7, 9).
pub fn observer(path: &Path, title: &str, rows: &[Row]) -> Result<()> {
    let (root, areas) = titled_panels(path, 760, title, 2)?;
    let tr = 0.0..rows.last().map_or(1.0, |r| r.t.max(1e-9));
    panel(
        &areas[0],
        "Lumped disturbance φd and its estimate",
        "φd (1/s²)",
        tr.clone(),
        // The estimate first and the true value over it, thinner, so both stay visible.
        &[
            curve("observer estimate (phi_d_hat)", COLORS[1], rows, |r| {
                r.phi_d_hat
            }),
            curve("true φd (plant output phi_d)", COLORS[0], rows, |r| {
                r.phi_d
            }),
        ],
        SeriesLabelPosition::UpperRight,
    )?;
    panel(
        &areas[1],
        "Estimation error",
        "estimate − φd (1/s²)",
        tr,
        &[curve("phi_d_hat − phi_d", COLORS[2], rows, |r| {
            r.phi_d_hat - r.phi_d
        })],
        SeriesLabelPosition::UpperRight,
    )?;
    present(&root, path)
}

#[cfg(test)]
mod tests {
    use super::tick;

    #[test]
    fn ticks_are_short_and_never_negative_zero() {
        assert_eq!(tick(20.0), "20");
        assert_eq!(tick(-0.0), "0");
        assert_eq!(tick(1e-17), "0");
        assert_eq!(tick(0.1 + 0.2), "0.3");
        assert_eq!(tick(-0.05), "-0.05");
        assert_eq!(tick(2.5e-4), "0.00025");
    }
}
