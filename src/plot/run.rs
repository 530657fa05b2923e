//! `rodflow plot RUN_DIR`: the figures of one run, as PNG and SVG in
//! `RUN_DIR/figures/`, in the look of the sweep figures:
//! - `run_timeseries`: mu, p_yy/p_y, phi, z, S and theta against strain,
//!   the steady window shaded and its mean +- standard error dashed;
//! - `run_orientation`: the distributions of the in-plane and out-of-plane
//!   angles;
//! - `run_velocity`: the distributions of the velocity fluctuation
//!   components and their autocorrelation;
//! - `run_deformation`: the distributions of the local shear rate and
//!   vorticity;
//! - `run_surface`: the force and dissipation maps on the grain profile.
//!
//! A figure whose files are missing (an observer switched off) is skipped
//! with a message.

use super::chart::{ColourMap, Panel, Series};
use super::{column_of, read_table, save_figures, surface_cells_of, Planned, PlotReport};
use crate::error::DataError;
use crate::observe::Column;
use std::path::Path;

/// The steady window and means of `summary.json` (what the figures need).
struct Summary {
    window: Option<(f64, f64)>,
    value: Option<crate::observe::Summary>,
}

impl Summary {
    fn read(dir: &Path) -> Self {
        let value = crate::observe::Summary::read(dir);
        let window = value.as_ref().and_then(|s| {
            let w = &s.steady_window;
            w.from_strain.finite().zip(w.to_strain.finite())
        });
        Summary { window, value }
    }

    fn mean(&self, q: &str) -> Option<(f64, f64)> {
        let c = self.value.as_ref()?.columns.get(q)?;
        Some((c.mean.finite()?, c.stderr.get()))
    }
}

/// One panel of a time-series column against strain.
fn series_panel(
    (header, rows): &(Vec<String>, Vec<Vec<f64>>),
    summary: &Summary,
    (column, label, scale): (&str, &str, f64),
) -> Panel {
    let mut p = Panel::new(label.to_string(), "strain γ̇t", label.to_string());
    let (Some(ix), Some(iy)) = (
        header.iter().position(|c| c == Column::strain.name()),
        header.iter().position(|c| c == column),
    ) else {
        return p;
    };
    let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r[ix], r[iy] / scale)).collect();
    let (x0, x1) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    p.series.push(Series::line("", 0, pts));
    if let Some((from, to)) = summary.window {
        p = p.shaded(from, to);
        if let Some((m, e)) = summary.mean(column) {
            let (m, e) = (m / scale, e / scale);
            let level = |y: f64| vec![(from.max(x0), y), (to.min(x1), y)];
            p.series
                .push(Series::line(format!("steady {m:.4} ± {e:.2e}"), 1, level(m)).dashed());
            if e.is_finite() && e > 0.0 {
                for y in [m - e, m + e] {
                    p.series.push(Series::line("", 1, level(y)).dashed());
                }
            }
        }
    }
    p
}

/// Lines of columns `ys` of a CSV file against column `x` (only positive
/// values where `positive`, for log axes).
fn lines(path: &Path, x: &str, ys: &[(&str, &str)], positive: bool) -> Vec<Series> {
    ys.iter()
        .enumerate()
        .map(|(c, (col, label))| {
            let pts: Vec<(f64, f64)> = column_of(path, x, col)
                .into_iter()
                .filter(|p| !positive || p.1 > 0.0)
                .collect();
            Series::line(label.to_string(), c, pts)
        })
        .collect()
}

/// Draw the figures of the run in `dir` into `dir/figures`.
pub fn plot_run(dir: &Path) -> Result<PlotReport, DataError> {
    let missing = |message: &str| DataError::Missing {
        dir: dir.to_path_buf(),
        message: message.to_string(),
    };
    let ts = read_table(&dir.join("timeseries.csv")).ok_or_else(|| {
        missing("no timeseries.csv with rows: is it a run directory (or a sweep, with runs.csv)?")
    })?;
    let summary = Summary::read(dir);
    let config = std::fs::read_to_string(dir.join("config.toml"))
        .ok()
        .and_then(|t| crate::Config::from_toml(&t).ok())
        .ok_or_else(|| missing("no readable config.toml"))?;
    let (p_y, alpha) = (config.shear.pressure, config.particles.aspect_ratio);
    let out = dir.join("figures");
    std::fs::create_dir_all(&out).map_err(DataError::write(&out))?;

    let columns = [
        (Column::mu.name(), "μ = σxy/p", 1.0),
        (Column::p_yy.name(), "p_yy / p_y", p_y),
        (Column::phi.name(), "φ", 1.0),
        (Column::z.name(), "z", 1.0),
        (Column::S.name(), "nematic order S", 1.0),
        (Column::theta.name(), "alignment angle θ (deg)", 1.0),
    ];
    let timeseries: Vec<Panel> = columns
        .iter()
        .map(|&c| series_panel(&ts, &summary, c))
        .collect();

    let orient = dir.join("orientation_histograms.csv");
    let mut o = Panel::new("angle distributions", "angle (deg)", "pdf (per radian)");
    o.series = lines(
        &orient,
        "angle_deg",
        &[
            ("p_theta", "θ (in the flow-gradient plane)"),
            ("p_phi", "φ (towards vorticity)"),
        ],
        false,
    );

    let vd = dir.join("velocity_distribution.csv");
    let mut v = Panel::new("velocity fluctuations", "v* / rms(v*)", "pdf").log_y();
    v.series = lines(
        &vd,
        "v_over_rms",
        &[("p_x", "x"), ("p_y", "y"), ("p_z", "z")],
        true,
    );
    let acf = dir.join("velocity_autocorrelation.csv");
    let mut a = Panel::new("autocorrelation of v*", "strain lag γ̇t", "C");
    a.series = lines(
        &acf,
        "strain_lag",
        &[("C", "all"), ("C_x", "x"), ("C_y", "y"), ("C_z", "z")],
        false,
    );

    let ld = dir.join("local_deformation.csv");
    let mut d = Panel::new("local rates", "rate / γ̇", "pdf").log_y();
    d.series = lines(
        &ld,
        "rate_over_gamma_dot",
        &[
            ("p_eps", "pure shear ε̇_loc"),
            ("p_omega", "vorticity ω_loc"),
        ],
        true,
    );

    let maps = surface_cells_of(
        &dir.join("surface_map.csv"),
        alpha,
        &["force_norm", "power_norm"],
    );
    let surface: Vec<Panel> = maps
        .into_iter()
        .zip([
            ("force", "|⟨F_k⟩| / (A_k p)"),
            ("dissipation", "N⟨P_k⟩A / (σxy γ̇ V A_k)"),
        ])
        .map(|(cells, (title, label))| {
            let hi = cells
                .iter()
                .map(|c| c.1)
                .filter(|v| v.is_finite())
                .fold(0.0, f64::max);
            let mut p = Panel::new(title, "", "");
            p.map = Some(ColourMap {
                cells,
                range: (0.0, hi.max(1e-12)),
                label: label.to_string(),
                contour: Vec::new(),
                equal_aspect: true,
            });
            p
        })
        .collect();

    let name = dir.file_name().map_or_else(
        || dir.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let figures: Vec<Planned> = vec![
        (
            "run_timeseries".into(),
            format!("{name}: time series (steady window shaded)"),
            timeseries,
            3,
            (480, 340),
        ),
        (
            "run_orientation".into(),
            format!("{name}: orientation"),
            vec![o],
            1,
            (560, 400),
        ),
        (
            "run_velocity".into(),
            format!("{name}: velocity fluctuations"),
            vec![v, a],
            2,
            (520, 380),
        ),
        (
            "run_deformation".into(),
            format!("{name}: local deformation"),
            vec![d],
            1,
            (560, 400),
        ),
        (
            "run_surface".into(),
            format!("{name}: force and dissipation on the grain surface"),
            surface,
            2,
            (420, 260),
        ),
    ];
    let mut report = PlotReport::default();
    save_figures(
        &out,
        figures,
        ("no data in the run", "the run wrote none of its files"),
        &mut report,
    )?;
    Ok(report)
}
