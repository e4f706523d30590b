//! Headless PNG line/scatter charts (diagnostics such as energy or pressure
//! histories).
//!
//! Text is rendered with an embedded copy of DejaVu Sans through plotters'
//! `ab_glyph` backend, so no system fonts (fontconfig/freetype) are needed at
//! run time. The font licence is in `crates/isph-cli/assets/LICENSE-DejaVu.txt`.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

/// Width of every chart, in pixels.
pub const WIDTH: u32 = 1000;
/// Height of every chart, in pixels.
pub const HEIGHT: u32 = 700;

/// Font family name under which the embedded font is registered.
const FONT_FAMILY: &str = "sans-serif";
/// DejaVu Sans, embedded so the binary needs no system fonts.
const FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Relative margin added on each side of the data range.
const MARGIN: f64 = 0.05;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A polyline through the points, in order; it is broken at non-finite
    /// points.
    Line,
    /// One filled circle per point.
    Points,
}

/// One named data series (x, y).
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Legend text; an empty label gives no legend entry.
    pub label: &'a str,
    /// The data points `(x, y)`; points with a non-finite coordinate are
    /// skipped.
    pub points: &'a [(f64, f64)],
    /// How the series is drawn.
    pub style: Style,
}

/// Error writing a chart; every variant names the output file.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// No series had a single point with both coordinates finite, so there is
    /// nothing to plot (the file is not written).
    #[error("plot {}: no finite data points to plot", .path.display())]
    NoData {
        /// The chart file that was to be written.
        path: PathBuf,
    },
    /// The embedded font could not be registered.
    #[error("plot {}: font setup failed: {message}", .path.display())]
    Font {
        /// The chart file that was to be written.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// Drawing or encoding/writing the PNG failed.
    #[error("plot {}: {message}", .path.display())]
    Draw {
        /// The chart file that was to be written.
        path: PathBuf,
        /// What went wrong, as reported by the plotting backend.
        message: String,
    },
}

/// Registers the embedded font with plotters, once per process.
fn ensure_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES)
                .map_err(|_| "embedded DejaVuSans.ttf is not a valid font".to_string())
        })
        .clone()
}

/// Distinct colour for series number `i`: the ten "Tableau 10" colours, then
/// hues spread by the golden angle.
fn series_colour(i: usize) -> RGBColor {
    const BASE: [(u8, u8, u8); 10] = [
        (0x1f, 0x77, 0xb4),
        (0xff, 0x7f, 0x0e),
        (0x2c, 0xa0, 0x2c),
        (0xd6, 0x27, 0x28),
        (0x94, 0x67, 0xbd),
        (0x8c, 0x56, 0x4b),
        (0xe3, 0x77, 0xc2),
        (0x7f, 0x7f, 0x7f),
        (0xbc, 0xbd, 0x22),
        (0x17, 0xbe, 0xcf),
    ];
    if let Some(&(r, g, b)) = BASE.get(i) {
        return RGBColor(r, g, b);
    }
    let hue = (0.07 + (i - BASE.len()) as f64 * 0.618_033_988_75).fract();
    let (r, g, b) = HSLColor(hue, 0.65, 0.45).rgb();
    RGBColor(r, g, b)
}

/// Whether both coordinates of a point are finite.
fn is_finite(&(x, y): &(f64, f64)) -> bool {
    x.is_finite() && y.is_finite()
}

/// Smallest and largest finite x and y over all series, or `None` if no
/// point is finite.
fn data_bounds(series: &[Series<'_>]) -> Option<((f64, f64), (f64, f64))> {
    series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| is_finite(p))
        .fold(None, |acc, &(x, y)| {
            Some(match acc {
                None => ((x, x), (y, y)),
                Some(((x0, x1), (y0, y1))) => ((x0.min(x), x1.max(x)), (y0.min(y), y1.max(y))),
            })
        })
}

/// Largest magnitude kept on an axis. plotters' tick generator loops forever
/// if the axis width `end - start` overflows to infinity, so data beyond this
/// is clamped (and clipped from the chart) to keep the padded width finite.
const AXIS_LIMIT: f64 = f64::MAX / 4.0;

/// Axis range covering `[lo, hi]` with a 5 % margin each side. A degenerate
/// (zero or vanishingly small) span is widened to ±5 % of the value, or ±0.5
/// around zero. The result is finite, with `start < end` and a finite width.
fn padded_range(lo: f64, hi: f64) -> Range<f64> {
    let (lo, hi) = (
        lo.clamp(-AXIS_LIMIT, AXIS_LIMIT),
        hi.clamp(-AXIS_LIMIT, AXIS_LIMIT),
    );
    let span = hi - lo;
    let scale = lo.abs().max(hi.abs());
    if span > scale * 1e-12 {
        let margin = MARGIN * span;
        (lo - margin)..(hi + margin)
    } else {
        let centre = 0.5 * (lo + hi);
        let half = MARGIN * scale;
        // Around zero (or for subnormal values, where `half` underflows) fall
        // back to a unit-wide axis.
        let half = if centre - half < centre + half {
            half
        } else {
            0.5
        };
        (centre - half)..(centre + half)
    }
}

/// Number of labelled ticks requested per axis.
const N_TICKS: usize = 10;

/// How the tick labels of one axis are written. plotters' default labels
/// lose all digits for small values (1e-7 shows as "0.0") and grow very long
/// for large ones, so the number of digits is derived from the tick spacing.
#[derive(Debug, Clone, Copy)]
struct TickFormat {
    /// Decimal exponent of the tick spacing.
    step_exp: i32,
    /// Scientific notation, for axes whose values are very large or small.
    scientific: bool,
}

impl TickFormat {
    /// Format for an axis spanning `range` (finite, `start < end`) with
    /// [`N_TICKS`] labelled ticks.
    fn for_range(range: &Range<f64>) -> Self {
        // The tick values the mesh will draw (same computation, same hint).
        let ticks = RangedCoordf64::from(range.clone()).key_points(N_TICKS);
        let step = match ticks.as_slice() {
            [a, b, ..] if b > a => b - a,
            // A single tick: about a tenth of the width (an underestimate
            // only costs an extra digit).
            _ => (range.end - range.start) / (N_TICKS + 1) as f64,
        };
        // The spacing is 1, 2 or 5 × 10^k up to rounding; the small offset
        // keeps e.g. 0.999…9 in the decade of 1.
        let step_exp = (step.log10() + 1e-6).floor().clamp(-400.0, 400.0) as i32;
        let magnitude = range.start.abs().max(range.end.abs());
        Self {
            step_exp,
            scientific: !(1e-3..1e5).contains(&magnitude),
        }
    }

    /// Label text for the tick value `v`.
    fn label(self, v: f64) -> String {
        // Snap rounding noise at zero (e.g. -1e-17 would read as "-0.0").
        let v = if v.abs() < 1e-6 * 10f64.powi(self.step_exp) {
            0.0
        } else {
            v + 0.0 // turns -0.0 into 0.0
        };
        if self.scientific {
            if v == 0.0 {
                return "0".to_string();
            }
            let digits = (v.abs().log10().floor() as i32 - self.step_exp).clamp(0, 16) as usize;
            format!("{v:.digits$e}")
        } else {
            let decimals = (-self.step_exp).clamp(0, 16) as usize;
            format!("{v:.decimals$}")
        }
    }
}

/// Splits a polyline at its non-finite points into finite runs.
fn finite_runs(points: &[(f64, f64)]) -> impl Iterator<Item = &[(f64, f64)]> {
    points
        .split(|p| !is_finite(p))
        .filter(|run| !run.is_empty())
}

/// Writes a 2D chart of `series` to the PNG file `path` (1000×700 px) with a
/// title, axis labels and a legend.
///
/// The axis ranges cover every finite point of every series with a 5 %
/// margin; points with a non-finite coordinate are ignored (a [`Style::Line`]
/// series is broken there). Each series gets its own colour. A range that is
/// degenerate (e.g. all x equal) is widened so the chart can still be drawn.
///
/// # Errors
///
/// [`PlotError::NoData`] if no series has a finite point (nothing is
/// written), [`PlotError::Font`] if the embedded font cannot be registered,
/// and [`PlotError::Draw`] if drawing or writing the file fails (e.g. its
/// directory does not exist).
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
) -> Result<(), PlotError> {
    overlay_chart(path, title, x_label, y_label, series, None)
}

/// A shaded band `(x, lower, upper)`, e.g. the 2.5–97.5 % percentiles of repeated
/// experiments, drawn behind the series of an [`overlay_chart`].
#[derive(Debug, Clone, Copy)]
pub struct Band<'a> {
    /// Legend text; an empty label gives no legend entry.
    pub label: &'a str,
    /// `(x, lower, upper)` sorted by x; points with a non-finite value are skipped.
    pub points: &'a [(f64, f64, f64)],
}

/// Colour of the shaded band of an [`overlay_chart`].
const BAND_COLOUR: RGBColor = RGBColor(0x9e, 0xb9, 0xd4);

/// Smallest and largest finite x and y over the series and the band.
fn overlay_bounds(
    series: &[Series<'_>],
    band: Option<&Band<'_>>,
) -> Option<((f64, f64), (f64, f64))> {
    let band_points: Vec<(f64, f64)> = band
        .map(|b| {
            b.points
                .iter()
                .flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)])
                .collect()
        })
        .unwrap_or_default();
    let mut all: Vec<Series<'_>> = series.to_vec();
    all.push(Series {
        label: "",
        points: &band_points,
        style: Style::Points,
    });
    data_bounds(&all)
}

/// Writes a time-series overlay (1000×700 px): the simulation and reference series as in
/// [`line_chart`], and optionally a shaded band behind them (the band's finite points, drawn as
/// one polygon between its lower and upper curves).
///
/// # Errors
///
/// As [`line_chart`]; [`PlotError::NoData`] if neither the series nor the band has a finite
/// point.
pub fn overlay_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
    band: Option<Band<'_>>,
) -> Result<(), PlotError> {
    let ((x_min, x_max), (y_min, y_max)) =
        overlay_bounds(series, band.as_ref()).ok_or_else(|| PlotError::NoData {
            path: path.to_path_buf(),
        })?;
    ensure_font().map_err(|message| PlotError::Font {
        path: path.to_path_buf(),
        message,
    })?;
    let draw_err = |e: &dyn std::fmt::Display| PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let partial = partial_path(path);
    let root = BitMapBackend::new(&partial, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(&e))?;
    let (x_range, y_range) = (padded_range(x_min, x_max), padded_range(y_min, y_max));
    let (x_ticks, y_ticks) = (
        TickFormat::for_range(&x_range),
        TickFormat::for_range(&y_range),
    );
    let x_tick_label = move |v: &f64| x_ticks.label(*v);
    let y_tick_label = move |v: &f64| y_ticks.label(*v);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT_FAMILY, 30))
        .margin(20)
        .x_label_area_size(60)
        .y_label_area_size(90)
        .build_cartesian_2d(x_range, y_range)
        .map_err(|e| draw_err(&e))?;
    chart
        .configure_mesh()
        .x_labels(N_TICKS)
        .y_labels(N_TICKS)
        .x_label_formatter(&x_tick_label)
        .y_label_formatter(&y_tick_label)
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style((FONT_FAMILY, 16))
        .axis_desc_style((FONT_FAMILY, 20))
        .light_line_style(RGBColor(0xee, 0xee, 0xee))
        .bold_line_style(RGBColor(0xcc, 0xcc, 0xcc))
        .draw()
        .map_err(|e| draw_err(&e))?;

    let mut any_label = false;
    if let Some(b) = band {
        let finite: Vec<(f64, f64, f64)> = b
            .points
            .iter()
            .copied()
            .filter(|&(x, lo, hi)| x.is_finite() && lo.is_finite() && hi.is_finite())
            .collect();
        let outline: Vec<(f64, f64)> = finite
            .iter()
            .map(|&(x, _, hi)| (x, hi))
            .chain(finite.iter().rev().map(|&(x, lo, _)| (x, lo)))
            .collect();
        let style = BAND_COLOUR.filled();
        let annotation = chart
            .draw_series(std::iter::once(Polygon::new(outline, style)))
            .map_err(|e| draw_err(&e))?;
        if !b.label.is_empty() {
            any_label = true;
            annotation
                .label(b.label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 24, y + 6)], style));
        }
    }
    for (i, s) in series.iter().enumerate() {
        let colour = series_colour(i);
        match s.style {
            Style::Line => {
                let style = colour.stroke_width(2);
                for (k, run) in finite_runs(s.points).enumerate() {
                    let annotation = chart
                        .draw_series(LineSeries::new(run.iter().copied(), style))
                        .map_err(|e| draw_err(&e))?;
                    if k == 0 && !s.label.is_empty() {
                        any_label = true;
                        annotation.label(s.label).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 24, y)], style)
                        });
                    }
                }
            }
            Style::Points => {
                let style = colour.filled();
                let annotation = chart
                    .draw_series(
                        s.points
                            .iter()
                            .filter(|p| is_finite(p))
                            .map(|&p| Circle::new(p, 3, style)),
                    )
                    .map_err(|e| draw_err(&e))?;
                if !s.label.is_empty() {
                    any_label = true;
                    annotation
                        .label(s.label)
                        .legend(move |(x, y)| Circle::new((x + 12, y), 4, style));
                }
            }
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT_FAMILY, 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| draw_err(&e))?;
    }
    root.present().map_err(|e| draw_err(&e))?;
    drop(root);
    std::fs::rename(&partial, path).map_err(|e| draw_err(&e))
}

/// Colour of a value at fraction `s` ∈ [0, 1] of the colour scale: linear between five stops
/// from dark blue (low) through cyan and yellow to dark red (high).
pub fn scale_colour(s: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (0.10, 0.10, 0.55),
        (0.00, 0.55, 0.95),
        (0.30, 0.85, 0.70),
        (0.98, 0.85, 0.15),
        (0.70, 0.05, 0.05),
    ];
    let s = if s.is_finite() {
        s.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = s * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let channel = |u: f64, v: f64| ((u + (v - u) * f) * 255.0).round() as u8;
    RGBColor(channel(a.0, b.0), channel(a.1, b.1), channel(a.2, b.2))
}

/// Width of the colour-bar strip of a [`pressure_snapshot`], in pixels.
const COLOUR_BAR_WIDTH: u32 = 170;

/// Extends one of two padded ranges so that one data unit has the same length in pixels on
/// both axes of a plotting area `width × height` px.
fn equal_aspect(x: Range<f64>, y: Range<f64>, width: f64, height: f64) -> (Range<f64>, Range<f64>) {
    let (sx, sy) = (x.end - x.start, y.end - y.start);
    let widen = |r: Range<f64>, span: f64| {
        let c = 0.5 * (r.start + r.end);
        (c - 0.5 * span)..(c + 0.5 * span)
    };
    if sx / sy > width / height {
        (x, widen(y, sx * height / width))
    } else {
        (widen(x, sy * width / height), y)
    }
}

/// Writes a particle snapshot (1000×700 px): one disc per particle at `positions` \[m\], of
/// diameter `spacing` \[m\] on the chart's scale (at least 2 px), coloured by `values` on a scale
/// from their minimum to their maximum, with equal axis scales and a labelled colour bar titled
/// `value_label`. Particles with a non-finite position or value are skipped.
///
/// # Errors
///
/// [`PlotError::NoData`] if no particle is finite or `positions` and `values` differ in length;
/// otherwise as [`line_chart`].
pub fn pressure_snapshot(
    path: &Path,
    title: &str,
    positions: &[(f64, f64)],
    values: &[f64],
    spacing: f64,
    value_label: &str,
) -> Result<(), PlotError> {
    let no_data = || PlotError::NoData {
        path: path.to_path_buf(),
    };
    if positions.len() != values.len() {
        return Err(no_data());
    }
    let particles: Vec<((f64, f64), f64)> = positions
        .iter()
        .copied()
        .zip(values.iter().copied())
        .filter(|(p, v)| is_finite(p) && v.is_finite())
        .collect();
    let points: Vec<(f64, f64)> = particles.iter().map(|p| p.0).collect();
    let ((x_min, x_max), (y_min, y_max)) = data_bounds(&[Series {
        label: "",
        points: &points,
        style: Style::Points,
    }])
    .ok_or_else(no_data)?;
    let (v_min, v_max) = particles
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    ensure_font().map_err(|message| PlotError::Font {
        path: path.to_path_buf(),
        message,
    })?;
    let draw_err = |e: &dyn std::fmt::Display| PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let partial = partial_path(path);
    let root = BitMapBackend::new(&partial, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(&e))?;
    let root = root
        .titled(title, (FONT_FAMILY, 30))
        .map_err(|e| draw_err(&e))?;
    let (main, bar) = root.split_horizontally(WIDTH - COLOUR_BAR_WIDTH);

    // Plotting area: the main area less the margins and the label areas.
    let (main_w, main_h) = main.dim_in_pixel();
    let (area_w, area_h) = (
        f64::from(main_w.saturating_sub(2 * 20 + 90).max(1)),
        f64::from(main_h.saturating_sub(2 * 20 + 60).max(1)),
    );
    let (x_range, y_range) = equal_aspect(
        padded_range(x_min - 0.5 * spacing, x_max + 0.5 * spacing),
        padded_range(y_min - 0.5 * spacing, y_max + 0.5 * spacing),
        area_w,
        area_h,
    );
    let pixels_per_metre = area_w / (x_range.end - x_range.start);
    let radius = (0.5 * spacing * pixels_per_metre).round().max(1.0) as i32;
    let (x_ticks, y_ticks) = (
        TickFormat::for_range(&x_range),
        TickFormat::for_range(&y_range),
    );
    let x_tick_label = move |v: &f64| x_ticks.label(*v);
    let y_tick_label = move |v: &f64| y_ticks.label(*v);
    let mut chart = ChartBuilder::on(&main)
        .margin(20)
        .x_label_area_size(60)
        .y_label_area_size(90)
        .build_cartesian_2d(x_range, y_range)
        .map_err(|e| draw_err(&e))?;
    chart
        .configure_mesh()
        .x_labels(N_TICKS)
        .y_labels(N_TICKS)
        .x_label_formatter(&x_tick_label)
        .y_label_formatter(&y_tick_label)
        .x_desc("x [m]")
        .y_desc("y [m]")
        .label_style((FONT_FAMILY, 16))
        .axis_desc_style((FONT_FAMILY, 20))
        .light_line_style(RGBColor(0xf4, 0xf4, 0xf4))
        .bold_line_style(RGBColor(0xdd, 0xdd, 0xdd))
        .draw()
        .map_err(|e| draw_err(&e))?;
    let v_span = v_max - v_min;
    let fraction = move |v: f64| {
        if v_span > 0.0 {
            (v - v_min) / v_span
        } else {
            0.5
        }
    };
    chart
        .draw_series(
            particles
                .iter()
                .map(|&(p, v)| Circle::new(p, radius, scale_colour(fraction(v)).filled())),
        )
        .map_err(|e| draw_err(&e))?;

    let bar_range = padded_range(v_min, v_max);
    let bar_ticks = TickFormat::for_range(&bar_range);
    let bar_tick_label = move |v: &f64| bar_ticks.label(*v);
    let mut scale = ChartBuilder::on(&bar)
        .caption(value_label, (FONT_FAMILY, 18))
        .margin_top(20)
        .margin_bottom(80)
        .margin_right(10)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..1.0, bar_range.clone())
        .map_err(|e| draw_err(&e))?;
    scale
        .configure_mesh()
        .disable_x_mesh()
        .disable_x_axis()
        .disable_y_mesh()
        .y_labels(N_TICKS)
        .y_label_formatter(&bar_tick_label)
        .label_style((FONT_FAMILY, 16))
        .draw()
        .map_err(|e| draw_err(&e))?;
    const BAR_STEPS: usize = 100;
    let step = (v_max - v_min) / BAR_STEPS as f64;
    if step > 0.0 {
        scale
            .draw_series((0..BAR_STEPS).map(|k| {
                let v0 = v_min + k as f64 * step;
                Rectangle::new(
                    [(0.0, v0), (1.0, v0 + step)],
                    scale_colour((k as f64 + 0.5) / BAR_STEPS as f64).filled(),
                )
            }))
            .map_err(|e| draw_err(&e))?;
    }
    let extremes = format!("min {}\nmax {}", fmt_extreme(v_min), fmt_extreme(v_max));
    for (k, line) in extremes.lines().enumerate() {
        bar.draw_text(
            line,
            &(FONT_FAMILY, 16).into_text_style(&bar),
            (10, (HEIGHT as i32 - 110) + 22 * k as i32),
        )
        .map_err(|e| draw_err(&e))?;
    }
    root.present().map_err(|e| draw_err(&e))?;
    drop(root);
    std::fs::rename(&partial, path).map_err(|e| draw_err(&e))
}

/// A colour-bar extreme with four significant digits.
fn fmt_extreme(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e5).contains(&v.abs()) {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

/// Where a chart is drawn before it is renamed to `path`, so that `path` is a whole PNG or
/// absent: `.<name>.partial.png` beside it (the encoder takes the format from the extension).
fn partial_path(path: &Path) -> std::path::PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "chart".to_string(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.partial.png"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A fresh path under the system temp directory.
    fn temp_png(tag: &str) -> PathBuf {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        std::env::temp_dir().join(format!(
            "isph-plot-{tag}-{}-{n}-{nanos}.png",
            std::process::id()
        ))
    }

    /// Reads the PNG signature and the IHDR width/height of a file.
    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).expect("read PNG");
        assert!(bytes.len() > 24, "file too short for a PNG");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        assert_eq!(&bytes[12..16], b"IHDR", "first chunk is IHDR");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&bytes[16..20]), be(&bytes[20..24]))
    }

    #[test]
    fn writes_png_with_line_and_points() {
        let line: Vec<(f64, f64)> = (0..=200)
            .map(|i| {
                let t = f64::from(i) * 0.05;
                (t, (-0.3 * t).exp() * (2.0 * t).cos())
            })
            .collect();
        let mut dots: Vec<(f64, f64)> = (0..=20)
            .map(|i| {
                let t = f64::from(i) * 0.5;
                (t, (-0.3 * t).exp() * (2.0 * t).cos() + 0.05)
            })
            .collect();
        dots.push((f64::NAN, 1.0)); // ignored
        dots.push((3.0, f64::INFINITY)); // ignored
        let path = temp_png("chart");
        line_chart(
            &path,
            "Damped oscillation",
            "time t [s]",
            "amplitude ρ [kg/m³]",
            &[
                Series {
                    label: "analytic",
                    points: &line,
                    style: Style::Line,
                },
                Series {
                    label: "SPH",
                    points: &dots,
                    style: Style::Points,
                },
            ],
        )
        .expect("chart written");
        assert!(path.exists());
        assert_eq!(png_size(&path), (WIDTH, HEIGHT));
        assert_eq!((WIDTH, HEIGHT), (1000, 700));
        std::fs::remove_file(&path).ok();
    }

    #[test]
    fn degenerate_ranges_do_not_panic() {
        let path = temp_png("degenerate");
        // All x equal, and a single point (both ranges degenerate), plus a
        // line broken by a NaN.
        let same_x = [(2.0, 1.0), (2.0, 3.0), (2.0, f64::NAN), (2.0, 5.0)];
        let single = [(0.0, 0.0)];
        line_chart(
            &path,
            "degenerate",
            "x",
            "y",
            &[
                Series {
                    label: "same x",
                    points: &same_x,
                    style: Style::Line,
                },
                Series {
                    label: "",
                    points: &single,
                    style: Style::Points,
                },
            ],
        )
        .expect("chart written");
        assert_eq!(png_size(&path), (WIDTH, HEIGHT));
        std::fs::remove_file(&path).ok();
    }

    #[test]
    fn no_finite_points_is_an_error() {
        let path = temp_png("empty");
        let bad = [(f64::NAN, 1.0), (0.0, f64::INFINITY)];
        let err = line_chart(
            &path,
            "t",
            "x",
            "y",
            &[Series {
                label: "bad",
                points: &bad,
                style: Style::Line,
            }],
        )
        .expect_err("no finite data");
        assert!(matches!(err, PlotError::NoData { .. }));
        assert!(err.to_string().contains(&*path.to_string_lossy()));
        assert!(!path.exists());

        let err = line_chart(&path, "t", "x", "y", &[]).expect_err("no series");
        assert!(matches!(err, PlotError::NoData { .. }));
    }

    #[test]
    fn unwritable_path_is_an_error() {
        let path = std::env::temp_dir()
            .join(format!("isph-plot-missing-dir-{}", std::process::id()))
            .join("chart.png");
        let err = line_chart(
            &path,
            "t",
            "x",
            "y",
            &[Series {
                label: "a",
                points: &[(0.0, 0.0), (1.0, 1.0)],
                style: Style::Line,
            }],
        )
        .expect_err("missing directory");
        assert!(matches!(err, PlotError::Draw { .. }), "{err}");
        assert!(err.to_string().contains("chart.png"));
    }

    #[test]
    fn padded_range_cases() {
        let r = padded_range(0.0, 10.0);
        assert!((r.start + 0.5).abs() < 1e-12 && (r.end - 10.5).abs() < 1e-12);
        let r = padded_range(4.0, 4.0);
        assert!((r.start - 3.8).abs() < 1e-12 && (r.end - 4.2).abs() < 1e-12);
        assert_eq!(padded_range(0.0, 0.0), -0.5..0.5);
        for (lo, hi) in [
            (-f64::MAX, f64::MAX),
            (f64::MAX, f64::MAX),
            (-f64::MAX, -f64::MAX),
            (1e300, 1e300 * (1.0 + 1e-14)),
            (5e-324, 5e-324),
        ] {
            let r = padded_range(lo, hi);
            assert!(r.start < r.end, "{lo}..{hi} -> {r:?}");
            assert!((r.end - r.start).is_finite(), "{lo}..{hi} -> {r:?}");
        }
    }

    #[test]
    fn tick_labels_keep_significant_digits() {
        let f = TickFormat::for_range(&(-0.5..10.5)); // ticks every 1
        assert_eq!(f.label(2.0), "2");
        let f = TickFormat::for_range(&(-0.65..1.1)); // ticks every 0.2
        assert_eq!(f.label(0.4), "0.4");
        assert_eq!(f.label(-1e-17), "0.0");
        assert_eq!(f.label(-0.0), "0.0");
        let f = TickFormat::for_range(&(0.0..5e-7)); // ticks every 1e-7
        assert_eq!(f.label(2e-7), "2e-7");
        assert_eq!(f.label(0.0), "0");
        let f = TickFormat::for_range(&(0.0..2.4e-6)); // ticks every 5e-7
        assert_eq!(f.label(1.5e-6), "1.5e-6");
        let f = TickFormat::for_range(&(0.0..5e7)); // ticks every 1e7
        assert_eq!(f.label(4e7), "4e7");
        let f = TickFormat::for_range(&(101_325.0..101_326.0)); // every 0.1
        assert_eq!(f.label(101_325.5), "1.013255e5");
    }

    #[test]
    fn series_colours_are_distinct() {
        let colours: Vec<_> = (0..30).map(|i| series_colour(i).rgb()).collect();
        for (i, a) in colours.iter().enumerate() {
            for b in &colours[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }

    #[test]
    fn overlay_with_band_writes_png() {
        let band: Vec<(f64, f64, f64)> = (0..=50)
            .map(|i| {
                let t = f64::from(i) * 0.1;
                (t, t.sin() - 0.2, t.sin() + 0.2)
            })
            .collect();
        let line: Vec<(f64, f64)> = band.iter().map(|&(t, _, _)| (t, t.sin())).collect();
        let path = temp_png("overlay");
        overlay_chart(
            &path,
            "band",
            "t* [-]",
            "p* [-]",
            &[Series {
                label: "sim",
                points: &line,
                style: Style::Line,
            }],
            Some(Band {
                label: "2.5–97.5 %",
                points: &band,
            }),
        )
        .expect("chart written");
        assert_eq!(png_size(&path), (WIDTH, HEIGHT));
        std::fs::remove_file(&path).ok();
        // A band alone has data; nothing at all has none.
        let path = temp_png("overlay-band-only");
        overlay_chart(
            &path,
            "t",
            "x",
            "y",
            &[],
            Some(Band {
                label: "",
                points: &band,
            }),
        )
        .expect("band only");
        std::fs::remove_file(&path).ok();
        let err = overlay_chart(&path, "t", "x", "y", &[], None).expect_err("no data");
        assert!(matches!(err, PlotError::NoData { .. }));
    }

    #[test]
    fn snapshot_writes_png_and_checks_lengths() {
        let positions: Vec<(f64, f64)> = (0..200)
            .map(|k| (0.05 * f64::from(k % 20), 0.05 * f64::from(k / 20)))
            .collect();
        let values: Vec<f64> = positions.iter().map(|p| 4905.0 - 9810.0 * p.1).collect();
        let path = temp_png("snapshot");
        pressure_snapshot(&path, "still water", &positions, &values, 0.05, "p [Pa]")
            .expect("snapshot written");
        assert_eq!(png_size(&path), (WIDTH, HEIGHT));
        std::fs::remove_file(&path).ok();
        let err = pressure_snapshot(&path, "t", &positions, &values[1..], 0.05, "p")
            .expect_err("length mismatch");
        assert!(matches!(err, PlotError::NoData { .. }));
    }

    #[test]
    fn colour_scale_ends_and_clamps() {
        assert_eq!(scale_colour(0.0), RGBColor(26, 26, 140));
        assert_eq!(scale_colour(1.0), RGBColor(179, 13, 13));
        assert_eq!(scale_colour(-3.0), scale_colour(0.0));
        assert_eq!(scale_colour(f64::NAN), scale_colour(0.0));
        assert_ne!(scale_colour(0.5), scale_colour(0.0));
    }
}
