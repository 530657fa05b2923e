//! Figures made of panels, drawn with plotters into PNG (rasterised with
//! the embedded DejaVu Sans font: no system font or graphics library) and
//! SVG.
//!
//! Log axes are drawn as linear axes of `log10` of the data with tick
//! labels showing the values.

use crate::error::DataError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One data set of a line panel.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    /// `(x, y, standard error of y)`; NaN error: no bar.
    pub points: Vec<(f64, f64, f64)>,
    pub color: usize,
    pub marker: bool,
    pub line: bool,
    pub dashed: bool,
}

impl Series {
    pub fn markers(label: impl Into<String>, color: usize, points: Vec<(f64, f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            color,
            marker: true,
            line: false,
            dashed: false,
        }
    }

    pub fn line(label: impl Into<String>, color: usize, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points: points.into_iter().map(|(x, y)| (x, y, f64::NAN)).collect(),
            color,
            marker: false,
            line: true,
            dashed: false,
        }
    }

    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }

    pub fn with_line(mut self) -> Self {
        self.line = true;
        self
    }
}

/// A colour-coded scalar over cells (heat map) or polygons (surface map).
#[derive(Clone, Debug)]
pub struct ColourMap {
    /// Polygons in data coordinates (already in log10 where the axis is
    /// logarithmic) with their values; NaN: drawn grey.
    pub cells: Vec<(Vec<(f64, f64)>, f64)>,
    pub range: (f64, f64),
    pub label: String,
    /// Line segments drawn over the map (a level set).
    pub contour: Vec<((f64, f64), (f64, f64))>,
    /// Same scale on both axes (a drawing, not a graph).
    pub equal_aspect: bool,
}

#[derive(Clone, Debug)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    pub series: Vec<Series>,
    pub map: Option<ColourMap>,
    /// An x range drawn shaded behind the data (e.g. a steady window).
    pub shade: Option<(f64, f64)>,
}

impl Panel {
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_x: false,
            log_y: false,
            series: Vec::new(),
            map: None,
            shade: None,
        }
    }

    /// Shade `from..to` on the x axis.
    pub fn shaded(mut self, from: f64, to: f64) -> Self {
        self.shade = Some((from, to));
        self
    }

    pub fn log_x(mut self) -> Self {
        self.log_x = true;
        self
    }

    pub fn log_y(mut self) -> Self {
        self.log_y = true;
        self
    }

    /// Whether there is anything to draw.
    pub fn has_data(&self) -> bool {
        self.map.as_ref().is_some_and(|m| !m.cells.is_empty())
            || self.series.iter().any(|s| {
                s.points
                    .iter()
                    .any(|p| self.fx(p.0).is_finite() && self.fy(p.1).is_finite())
            })
    }

    fn fx(&self, x: f64) -> f64 {
        if self.log_x {
            if x > 0.0 {
                x.log10()
            } else {
                f64::NAN
            }
        } else {
            x
        }
    }

    fn fy(&self, y: f64) -> f64 {
        if self.log_y {
            if y > 0.0 {
                y.log10()
            } else {
                f64::NAN
            }
        } else {
            y
        }
    }
}

#[derive(Clone, Debug)]
pub struct Figure {
    pub title: String,
    pub panels: Vec<Panel>,
    pub columns: usize,
    /// Pixels per panel.
    pub panel_size: (u32, u32),
}

/// Ten distinguishable colours (matplotlib's "tab10").
const PALETTE: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

fn colour(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

/// Viridis, linearly interpolated between 9 stops; `t` in [0, 1].
pub fn viridis(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (71.0, 44.0, 122.0),
        (59.0, 81.0, 139.0),
        (44.0, 113.0, 142.0),
        (33.0, 144.0, 141.0),
        (39.0, 173.0, 129.0),
        (92.0, 200.0, 99.0),
        (170.0, 220.0, 50.0),
        (253.0, 231.0, 37.0),
    ];
    if !t.is_finite() {
        return RGBColor(200, 200, 200);
    }
    let s = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (s.floor() as usize).min(STOPS.len() - 2);
    let f = s - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |u: f64, v: f64| (u + f * (v - u)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Register the embedded DejaVu Sans as plotters' `sans-serif` (regular
/// and bold): plotters is built without system font lookup, so any use of
/// it in this process (our figures, criterion's reports) needs this first.
pub fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Write `stem.png` and `stem.svg`.
pub fn save(figure: &Figure, stem: &Path) -> Result<Vec<PathBuf>, DataError> {
    register_font();
    let rows = figure.panels.len().div_ceil(figure.columns.max(1));
    let cols = figure.columns.min(figure.panels.len()).max(1);
    let size = (
        figure.panel_size.0 * cols as u32,
        figure.panel_size.1 * rows as u32 + 40,
    );
    // Appended, not `with_extension`: a stem may hold a dot (`alpha1.3`).
    let named = |suffix: &str| {
        let mut p = stem.as_os_str().to_owned();
        p.push(suffix);
        PathBuf::from(p)
    };
    let png = named(".png");
    let svg = named(".svg");
    // Drawn under temporary names (with the extension plotters reads the
    // image format from), then renamed: a figure is never half written.
    let tmp_png = named(".tmp.png");
    let tmp_svg = named(".tmp.svg");
    {
        let root = BitMapBackend::new(&tmp_png, size).into_drawing_area();
        let failed = |message: String| DataError::Draw {
            path: png.clone(),
            message,
        };
        draw(&root, figure, rows, cols).map_err(failed)?;
        root.present().map_err(|e| failed(e.to_string()))?;
    }
    {
        let root = SVGBackend::new(&tmp_svg, size).into_drawing_area();
        let failed = |message: String| DataError::Draw {
            path: svg.clone(),
            message,
        };
        draw(&root, figure, rows, cols).map_err(failed)?;
        root.present().map_err(|e| failed(e.to_string()))?;
    }
    for (tmp, path) in [(&tmp_png, &png), (&tmp_svg, &svg)] {
        std::fs::rename(tmp, path).map_err(DataError::write(path))?;
    }
    Ok(vec![png, svg])
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &Figure,
    rows: usize,
    cols: usize,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let body = root
        .titled(&figure.title, ("sans-serif", 22))
        .map_err(err)?;
    let areas = body.split_evenly((rows, cols));
    for (panel, area) in figure.panels.iter().zip(areas.iter()) {
        draw_panel(area, panel).map_err(err)?;
    }
    Ok(())
}

fn bounds(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return None;
    }
    // One value (e.g. a single point on a log axis at 1, where lo = 0):
    // a tenth of it, or of a decade, either side.
    let pad = if hi > lo {
        0.06 * (hi - lo)
    } else if lo != 0.0 {
        0.1 * lo.abs()
    } else {
        0.1
    };
    Some((lo - pad, hi + pad))
}

/// Tick label of a (possibly log10) axis value on an axis spanning `span`.
fn tick(log: bool, v: f64, span: f64) -> String {
    if log {
        let x = crate::sweep::spec::round_significant(10f64.powf(v), 2);
        format!("{x}")
    } else {
        // Rounding noise of a tick at zero (-5.6e-17) is zero.
        let x = crate::sweep::spec::round_significant(v, 3);
        if x == 0.0 || x.abs() < 1e-9 * span {
            "0".into()
        } else {
            format!("{x}")
        }
    }
}

/// The corner of the plot with the fewest data points near it, for the
/// legend.
fn legend_corner(points: &[(f64, f64)], xr: (f64, f64), yr: (f64, f64)) -> SeriesLabelPosition {
    let count = |right: bool, top: bool| {
        points
            .iter()
            .filter(|(x, y)| {
                let u = (x - xr.0) / (xr.1 - xr.0);
                let v = (y - yr.0) / (yr.1 - yr.0);
                (if right { u > 0.55 } else { u < 0.45 }) && (if top { v > 0.6 } else { v < 0.4 })
            })
            .count()
    };
    [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ]
    .into_iter()
    .min_by_key(|(_, r, t)| count(*r, *t))
    .map(|(p, _, _)| p)
    .expect("four corners")
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (chart_area, bar_area) = match &panel.map {
        Some(m) if !m.label.is_empty() => {
            let (w, _) = area.dim_in_pixel();
            let (a, b) = area.split_horizontally(w.saturating_sub(90));
            (a, Some(b))
        }
        _ => (area.clone(), None),
    };
    let mut xs: Vec<f64> = Vec::new();
    let mut ys: Vec<f64> = Vec::new();
    for s in &panel.series {
        for &(x, y, _) in &s.points {
            xs.push(panel.fx(x));
            ys.push(panel.fy(y));
        }
    }
    // Error bars widen the range only up to the spread of the values: a
    // badly determined point (a poor fit's limit) must not flatten the rest;
    // its bar is cut at the frame.
    let span = bounds(ys.iter().copied()).map_or(0.0, |(lo, hi)| hi - lo);
    for s in &panel.series {
        for &(_, y, e) in &s.points {
            if e.is_finite() {
                for v in [panel.fy(y + e), panel.fy(y - e)] {
                    let c = panel.fy(y);
                    if (v - c).abs() <= span.max(0.05 * c.abs()) {
                        ys.push(v);
                    }
                }
            }
        }
    }
    if let Some(m) = &panel.map {
        for (poly, _) in &m.cells {
            xs.extend(poly.iter().map(|p| p.0));
            ys.extend(poly.iter().map(|p| p.1));
        }
    }
    let (Some(mut xr), Some(mut yr)) = (bounds(xs.into_iter()), bounds(ys.into_iter())) else {
        return Ok(());
    };
    if panel.map.as_ref().is_some_and(|m| m.equal_aspect) {
        // Same data units per pixel on both axes, centred.
        let (w, h) = chart_area.dim_in_pixel();
        let (w, h) = ((w as f64 - 40.0).max(1.0), (h as f64 - 60.0).max(1.0));
        let per_px = ((xr.1 - xr.0) / w).max((yr.1 - yr.0) / h);
        let (cx, cy) = (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1));
        xr = (cx - 0.5 * per_px * w, cx + 0.5 * per_px * w);
        yr = (cy - 0.5 * per_px * h, cy + 0.5 * per_px * h);
    }
    let drawing = panel.map.as_ref().is_some_and(|m| m.equal_aspect);
    let mut chart = ChartBuilder::on(&chart_area)
        .caption(&panel.title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(if drawing { 0 } else { 38 })
        .y_label_area_size(if drawing { 0 } else { 60 })
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
    if !drawing {
        let (lx, ly) = (panel.log_x, panel.log_y);
        let (sx, sy) = (xr.1 - xr.0, yr.1 - yr.0);
        let fmt_x = move |v: &f64| tick(lx, *v, sx);
        let fmt_y = move |v: &f64| tick(ly, *v, sy);
        chart
            .configure_mesh()
            .x_desc(&panel.x_label)
            .y_desc(&panel.y_label)
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&fmt_x)
            .y_label_formatter(&fmt_y)
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(215, 215, 215))
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .draw()?;
    }
    if let Some(m) = &panel.map {
        let (lo, hi) = m.range;
        for (poly, v) in &m.cells {
            let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
            chart.draw_series(std::iter::once(Polygon::new(
                poly.clone(),
                viridis(t).filled(),
            )))?;
        }
        for &(a, b) in &m.contour {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![a, b],
                WHITE.stroke_width(3),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![a, b],
                BLACK.stroke_width(1),
            )))?;
        }
    }
    if let Some((a, b)) = panel.shade {
        let (a, b) = (panel.fx(a).max(xr.0), panel.fx(b).min(xr.1));
        if a.is_finite() && b.is_finite() && b > a {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(a, yr.0), (b, yr.1)],
                RGBColor(222, 232, 247).filled(),
            )))?;
        }
    }
    let mut labelled = false;
    let mut drawn: Vec<(f64, f64)> = Vec::new();
    for s in &panel.series {
        let c = colour(s.color);
        let pts: Vec<(f64, f64, f64)> = s
            .points
            .iter()
            .map(|&(x, y, e)| (panel.fx(x), panel.fy(y), e))
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        if pts.is_empty() {
            continue;
        }
        let xy: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
        drawn.extend(&xy);
        let style = c.stroke_width(2);
        if s.line && s.marker {
            chart.draw_series(xy.iter().map(|&p| Circle::new(p, 4, c.filled())))?;
        }
        let anno = if s.line {
            if s.dashed {
                chart.draw_series(DashedLineSeries::new(xy.clone(), 6, 4, style))?
            } else {
                chart.draw_series(LineSeries::new(xy.clone(), style))?
            }
        } else {
            chart.draw_series(xy.iter().map(|&p| Circle::new(p, 4, c.filled())))?
        };
        if !s.label.is_empty() {
            labelled = true;
            let (line, marker, dashed) = (s.line, s.marker, s.dashed);
            anno.label(s.label.clone()).legend(move |(x, y)| {
                let path = if line && !dashed {
                    vec![(x - 2, y), (x + 18, y)]
                } else if line {
                    vec![(x - 2, y), (x + 5, y)]
                } else {
                    vec![(x + 8, y), (x + 8, y)]
                };
                let dot = if marker { 4 } else { 0 };
                EmptyElement::at((x, y))
                    + PathElement::new(
                        path.iter().map(|p| (p.0 - x, p.1 - y)).collect::<Vec<_>>(),
                        c.stroke_width(2),
                    )
                    + Circle::new((8, 0), dot, c.filled())
            });
        }
        let bars: Vec<_> = pts
            .iter()
            .filter(|p| p.2.is_finite() && p.2 > 0.0)
            .map(|&(x, y, e)| {
                let (lo, hi) = if panel.log_y {
                    let v = 10f64.powf(y);
                    let lo = if v - e > 0.0 { (v - e).log10() } else { y };
                    (lo, (v + e).log10())
                } else {
                    (y - e, y + e)
                };
                ErrorBar::new_vertical(x, lo, y, hi, c.stroke_width(1), 6)
            })
            .collect();
        chart.draw_series(bars)?;
    }
    if labelled {
        chart
            .configure_series_labels()
            .position(legend_corner(&drawn, xr, yr))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 12))
            .draw()?;
    }
    if let (Some(bar), Some(m)) = (bar_area, &panel.map) {
        let (lo, hi) = m.range;
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            (lo - 0.5, lo + 0.5)
        };
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(30)
            .margin_bottom(40)
            .margin_right(8)
            .y_label_area_size(48)
            .build_cartesian_2d(0.0..1.0, lo..hi)?;
        cb.configure_mesh()
            .disable_x_mesh()
            .disable_y_mesh()
            .disable_x_axis()
            .y_labels(6)
            .y_desc(&m.label)
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 13))
            .draw()?;
        let n = 64;
        cb.draw_series((0..n).map(|i| {
            let a = lo + (hi - lo) * i as f64 / n as f64;
            let b = lo + (hi - lo) * (i + 1) as f64 / n as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                viridis((i as f64 + 0.5) / n as f64).filled(),
            )
        }))?;
    }
    Ok(())
}

/// The segments where the bilinear interpolation of `grid` (values at the
/// nodes `xs` x `ys`, `grid[j][i]` at `(xs[i], ys[j])`) crosses `level`
/// (marching squares; saddles split by the cell mean).
pub fn level_set(
    xs: &[f64],
    ys: &[f64],
    grid: &[Vec<f64>],
    level: f64,
) -> Vec<((f64, f64), (f64, f64))> {
    let mut out = Vec::new();
    for j in 0..ys.len().saturating_sub(1) {
        for i in 0..xs.len().saturating_sub(1) {
            // Corners counter-clockwise from (i, j).
            let c = [
                (xs[i], ys[j], grid[j][i]),
                (xs[i + 1], ys[j], grid[j][i + 1]),
                (xs[i + 1], ys[j + 1], grid[j + 1][i + 1]),
                (xs[i], ys[j + 1], grid[j + 1][i]),
            ];
            if c.iter().any(|p| !p.2.is_finite()) {
                continue;
            }
            let mut cross = Vec::new();
            for e in 0..4 {
                let (a, b) = (c[e], c[(e + 1) % 4]);
                if (a.2 - level) * (b.2 - level) < 0.0 || (a.2 == level && b.2 != level) {
                    let t = (level - a.2) / (b.2 - a.2);
                    cross.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
                }
            }
            match cross.len() {
                2 => out.push((cross[0], cross[1])),
                4 => {
                    let mean = c.iter().map(|p| p.2).sum::<f64>() / 4.0;
                    // Crossings are on edges 0..3 in order (edge e joins
                    // corners e and e + 1). A centre on corner 0's side
                    // joins corners 0 and 2: the lines cut off corners 1
                    // (edges 0, 1) and 3 (edges 2, 3); otherwise they cut
                    // off corners 0 (edges 3, 0) and 2 (edges 1, 2).
                    if (mean - level) * (c[0].2 - level) > 0.0 {
                        out.push((cross[0], cross[1]));
                        out.push((cross[2], cross[3]));
                    } else {
                        out.push((cross[0], cross[3]));
                        out.push((cross[1], cross[2]));
                    }
                }
                _ => {}
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_set_of_a_plane() {
        // f = x on a 3 x 3 grid: the 0.5 level is the line x = 0.5.
        let xs = [0.0, 1.0, 2.0];
        let ys = [0.0, 1.0, 2.0];
        let grid: Vec<Vec<f64>> = ys.iter().map(|_| xs.to_vec()).collect();
        let segs = level_set(&xs, &ys, &grid, 0.5);
        assert_eq!(segs.len(), 2);
        for (a, b) in segs {
            assert!((a.0 - 0.5).abs() < 1e-12 && (b.0 - 0.5).abs() < 1e-12);
        }
    }

    #[test]
    fn saddles_keep_the_centre_side_connected() {
        // Corners (0,0) 0.8, (1,0) 0.2, (1,1) 0.9, (0,1) 0.3; mean 0.55 is
        // above the level like the high corners, so the two lines cut off
        // the low corners (1,0) and (0,1).
        let grid = vec![vec![0.8, 0.2], vec![0.3, 0.9]];
        let segs = level_set(&[0.0, 1.0], &[0.0, 1.0], &grid, 0.5);
        assert_eq!(segs.len(), 2);
        let cuts_off = |corner: (f64, f64)| {
            segs.iter().any(|(a, b)| {
                // Both ends on the two edges through this corner.
                let on = |p: &(f64, f64)| p.0 == corner.0 || p.1 == corner.1;
                on(a) && on(b)
            })
        };
        assert!(cuts_off((1.0, 0.0)) && cuts_off((0.0, 1.0)), "{segs:?}");
        assert!(!cuts_off((0.0, 0.0)) && !cuts_off((1.0, 1.0)), "{segs:?}");
    }

    #[test]
    fn viridis_ends() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), RGBColor(200, 200, 200));
    }
}
