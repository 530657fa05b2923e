//! `rodflow plot DIR`: the figures of Nagy et al. (2020) from a sweep
//! directory, as PNG and SVG in `DIR/figures/`.
//!
//! Which runs each panel uses (the paper's choices, adapted to the grid):
//! "alpha = 2" is the aspect ratio of the sweep nearest to 2, the
//! "quasistatic" panels use the fits of `analysis::fit_sweep` (the fit
//! range is the `FitOptions`), and panels the paper shows at `I = 1e-3`
//! use the smallest `I` of the sweep. Runs that differ in other varied
//! keys than alpha, mu_p and I are not told apart: the first one found is
//! used. A panel without data is left out, a figure without any panel is
//! skipped, each with a message.

pub mod chart;
pub mod run;

use crate::analysis::{fit::PowerLawFit, fit_table, FitOptions, GroupFit, INERTIAL_NUMBER};
use crate::error::DataError;
use crate::observe::Column;
use crate::sweep::index::{RunRow, RunsTable};
use chart::{level_set, ColourMap, Figure, Panel, Series};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const ALPHA: &str = crate::config::keys::name::ASPECT_RATIO;
const FRICTION: &str = crate::config::keys::name::FRICTION;

/// What `plot_sweep` did.
#[derive(Debug, Default)]
pub struct PlotReport {
    pub written: Vec<PathBuf>,
    /// One line per figure or panel left out, saying why.
    pub skipped: Vec<String>,
}

struct Run {
    name: String,
    alpha: f64,
    mup: f64,
    i: f64,
    row: RunRow,
}

struct Data {
    dir: PathBuf,
    runs: Vec<Run>,
    fits: Vec<GroupFit>,
}

fn distinct(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

fn nearest(values: &[f64], target: f64) -> Option<f64> {
    values
        .iter()
        .copied()
        .min_by(|a, b| (a - target).abs().total_cmp(&(b - target).abs()))
}

fn quantity_label(q: &str) -> &str {
    match Column::named(q) {
        Some(Column::mu) => "μ = σxy/p",
        Some(Column::N1_over_p) => "N₁/p",
        Some(Column::N2_over_p) => "N₂/p",
        Some(Column::phi) => "φ",
        Some(Column::z) => "z",
        _ => q,
    }
}

impl Data {
    fn alphas(&self) -> Vec<f64> {
        distinct(self.runs.iter().map(|r| r.alpha))
    }
    fn mups(&self) -> Vec<f64> {
        distinct(self.runs.iter().map(|r| r.mup))
    }
    fn is(&self) -> Vec<f64> {
        distinct(self.runs.iter().map(|r| r.i))
    }

    fn find(&self, alpha: f64, mup: f64, i: f64) -> Option<&Run> {
        self.runs
            .iter()
            .find(|r| r.alpha == alpha && r.mup == mup && r.i == i)
    }

    /// `(mean, stderr)` of a summary column.
    fn value(run: &Run, q: &str) -> Option<(f64, f64)> {
        let m = run.row.measured(q)?;
        Some((m.mean, m.err))
    }

    /// Points `(x, y, err)` of quantity `q` over the runs selected by `keep`,
    /// with `x` taken by `x`.
    fn points(
        &self,
        q: &str,
        keep: impl Fn(&Run) -> bool,
        x: impl Fn(&Run) -> f64,
    ) -> Vec<(f64, f64, f64)> {
        let mut p: Vec<(f64, f64, f64)> = self
            .runs
            .iter()
            .filter(|r| keep(r))
            .filter_map(|r| Self::value(r, q).map(|(y, e)| (x(r), y, e)))
            .collect();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        p.dedup_by(|a, b| a.0 == b.0);
        p
    }

    fn group_fit(&self, alpha: f64, mup: f64, q: &str) -> Option<&GroupFit> {
        self.fits.iter().find(|f| {
            f.quantity == q && f.param(ALPHA) == Some(alpha) && f.param(FRICTION) == Some(mup)
        })
    }

    /// The fit of `q` at `(alpha, mu_p)` if the data determine it.
    fn fit(&self, alpha: f64, mup: f64, q: &str) -> Option<&PowerLawFit> {
        self.group_fit(alpha, mup, q).and_then(GroupFit::determined)
    }

    fn column(&self, run: &Run, file: &str, x: &str, y: &str) -> Vec<(f64, f64)> {
        column_of(&self.dir.join("runs").join(&run.name).join(file), x, y)
    }
}

/// Columns `x` and `y` of a CSV file as points (missing: none).
fn column_of(path: &Path, x: &str, y: &str) -> Vec<(f64, f64)> {
    let Some((h, rows)) = read_table(path) else {
        return Vec::new();
    };
    let (Some(ix), Some(iy)) = (h.iter().position(|c| c == x), h.iter().position(|c| c == y))
    else {
        return Vec::new();
    };
    rows.iter().map(|r| (r[ix], r[iy])).collect()
}

/// A CSV file as its header and text records (missing or empty: `None`).
fn read_records(path: &Path) -> Option<(Vec<String>, Vec<csv::StringRecord>)> {
    let mut r = csv::Reader::from_path(path).ok()?;
    let header: Vec<String> = r.headers().ok()?.iter().map(String::from).collect();
    let records: Vec<csv::StringRecord> = r.records().filter_map(Result::ok).collect();
    (!records.is_empty()).then_some((header, records))
}

/// A CSV file as its header and numeric rows (unparsable cells: NaN).
fn read_table(path: &Path) -> Option<(Vec<String>, Vec<Vec<f64>>)> {
    let (header, records) = read_records(path)?;
    let rows = records
        .iter()
        .map(|rec| rec.iter().map(|s| s.parse().unwrap_or(f64::NAN)).collect())
        .collect();
    Some((header, rows))
}

/// The bare symbol of a quantity, for "quasistatic limit of ..." titles.
fn symbol(q: &str) -> &str {
    match Column::named(q) {
        Some(Column::mu) => "μ",
        _ => quantity_label(q),
    }
}

fn mup_label(m: f64) -> String {
    format!("μp = {m}")
}

fn alpha_label(a: f64) -> String {
    format!("α = {a}")
}

/// At most `n` values spread over `v` (first, last and between).
fn spread(v: &[f64], n: usize) -> Vec<f64> {
    if v.len() <= n {
        return v.to_vec();
    }
    let mut out: Vec<f64> = (0..n)
        .map(|k| v[(k * (v.len() - 1) + (n - 1) / 2) / (n - 1)])
        .collect();
    out.dedup();
    out
}

fn log_space(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| (lo.ln() + (hi / lo).ln() * k as f64 / (n - 1) as f64).exp())
        .collect()
}

/// Fig. 2: mu, N1/p, N2/p against I (alpha = 2), their quasistatic limits
/// against alpha, and against mu_p (alpha = 2).
fn fig2(d: &Data) -> Vec<Panel> {
    let (alphas, mups) = (d.alphas(), d.mups());
    let Some(a2) = nearest(&alphas, 2.0) else {
        return Vec::new();
    };
    let qs = [
        Column::mu.name(),
        Column::N1_over_p.name(),
        Column::N2_over_p.name(),
    ];
    let mut panels = Vec::new();
    for (k, q) in qs.iter().enumerate() {
        let mut p = Panel::new(
            format!(
                "({}) {} against I, α = {a2}",
                ["a", "b", "c"][k],
                quantity_label(q)
            ),
            "I",
            quantity_label(q),
        )
        .log_x();
        for (c, &m) in mups.iter().enumerate() {
            let pts = d.points(q, |r| r.alpha == a2 && r.mup == m, |r| r.i);
            let g = d.group_fit(a2, m, q);
            if let (Some(g), Some(lo), Some(hi)) = (g, pts.first(), pts.last()) {
                if let Some(f) = &g.fit {
                    let xs = log_space(lo.0, hi.0, 40);
                    let line = Series::line("", c, xs.iter().map(|&x| (x, f.eval(x))).collect());
                    // A fit the data do not determine: dashed (and its
                    // limit left out of the quasistatic panels).
                    p.series.push(if g.undetermined.is_empty() {
                        line
                    } else {
                        line.dashed()
                    });
                }
            }
            p.series.push(Series::markers(mup_label(m), c, pts));
        }
        panels.push(p);
    }
    for (k, q) in qs.iter().enumerate() {
        let title = format!(
            "({}) quasistatic limit of {} against α",
            ["d", "e", "f"][k],
            symbol(q)
        );
        panels.push(limits_against_alpha(d, q, title));
    }
    for (k, q) in qs.iter().enumerate() {
        let mut p = Panel::new(
            format!(
                "({}) quasistatic limit of {} against μp, α = {a2}",
                ["g", "h", "i"][k],
                symbol(q)
            ),
            "μp",
            format!("{} (I → 0)", symbol(q)),
        )
        .log_x();
        let pts = limits(d, q, mups.iter().map(|&m| (m, a2, m)));
        p.series.push(Series::markers("", 0, pts).with_line());
        panels.push(p);
    }
    panels
}

/// Fig. 3: alignment angle and circular variances against alpha (smallest
/// I), and against mu_p for alpha = 2.
fn fig3(d: &Data) -> Vec<Panel> {
    let (alphas, mups, is) = (d.alphas(), d.mups(), d.is());
    let (Some(&i0), Some(a2)) = (is.first(), nearest(&alphas, 2.0)) else {
        return Vec::new();
    };
    let qs = [
        (Column::theta.name(), "⟨θ⟩ (degrees)"),
        (Column::var_2theta.name(), "Var[2θ]"),
        (Column::var_2phi.name(), "Var[2φ]"),
    ];
    let mut panels = Vec::new();
    for (k, (q, label)) in qs.iter().enumerate() {
        let mut p = Panel::new(
            format!("({}) {label} against α, I = {i0}", ["a", "b", "c"][k]),
            "α",
            *label,
        );
        for (c, &m) in mups.iter().enumerate() {
            let pts = d.points(q, |r| r.mup == m && r.i == i0, |r| r.alpha);
            p.series
                .push(Series::markers(mup_label(m), c, pts).with_line());
        }
        panels.push(p);
    }
    for (k, (q, label)) in qs.iter().enumerate() {
        let mut p = Panel::new(
            format!(
                "({}) {label} against μp, α = {a2}, I = {i0}",
                ["d", "e", "f"][k]
            ),
            "μp",
            *label,
        )
        .log_x();
        let pts = d.points(q, |r| r.alpha == a2 && r.i == i0, |r| r.mup);
        p.series.push(Series::markers("", 0, pts).with_line());
        panels.push(p);
    }
    panels
}

/// Quasistatic limits `(x, X_c, error)` of `q` from the fits at the
/// `(x, alpha, mu_p)` of `at` that have one.
fn limits(d: &Data, q: &str, at: impl Iterator<Item = (f64, f64, f64)>) -> Vec<(f64, f64, f64)> {
    at.filter_map(|(x, a, m)| d.fit(a, m, q).map(|f| (x, f.x_c, f.x_c_err)))
        .collect()
}

/// The quasistatic limit of `q` against alpha, one series per mu_p.
fn limits_against_alpha(d: &Data, q: &str, title: String) -> Panel {
    let mut p = Panel::new(title, "α", format!("{} (I → 0)", symbol(q)));
    let alphas = d.alphas();
    for (c, &m) in d.mups().iter().enumerate() {
        let pts = limits(d, q, alphas.iter().map(|&a| (a, a, m)));
        p.series
            .push(Series::markers(mup_label(m), c, pts).with_line());
    }
    p
}

/// Fig. 4: quasistatic volume fraction and coordination against alpha.
fn fig4(d: &Data) -> Vec<Panel> {
    vec![
        limits_against_alpha(d, Column::phi.name(), "(a) φ_c against α".into()),
        limits_against_alpha(d, Column::z.name(), "(b) z_c against α".into()),
    ]
}

/// Nodes (log10 I, log10 mu_p) and the collisional fraction on them for
/// one alpha (NaN where a run is missing).
fn regime_grid(d: &Data, alpha: f64) -> (Vec<f64>, Vec<f64>, Vec<Vec<f64>>) {
    let is = d.is();
    let mups: Vec<f64> = d.mups().into_iter().filter(|&m| m > 0.0).collect();
    let grid = mups
        .iter()
        .map(|&m| {
            is.iter()
                .map(|&i| {
                    d.find(alpha, m, i)
                        .and_then(|r| r.row.measured(Column::collisional_fraction.name()))
                        .map(|m| m.mean)
                        .unwrap_or(f64::NAN)
                })
                .collect()
        })
        .collect();
    (
        is.iter().map(|x| x.log10()).collect(),
        mups.iter().map(|x| x.log10()).collect(),
        grid,
    )
}

/// Cell edges around nodes: midpoints, half a spacing beyond the ends.
fn edges(nodes: &[f64]) -> Vec<f64> {
    let n = nodes.len();
    if n == 0 {
        return Vec::new();
    }
    if n == 1 {
        return vec![nodes[0] - 0.25, nodes[0] + 0.25];
    }
    let mut e = vec![nodes[0] - 0.5 * (nodes[1] - nodes[0])];
    e.extend(nodes.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    e.push(nodes[n - 1] + 0.5 * (nodes[n - 1] - nodes[n - 2]));
    e
}

/// Fig. 5: the dissipation regimes.
fn fig5(d: &Data) -> Vec<Panel> {
    let alphas = d.alphas();
    let Some(a2) = nearest(&alphas, 2.0) else {
        return Vec::new();
    };
    let mut panels = Vec::new();
    let (xs, ys, grid) = regime_grid(d, a2);
    let (ex, ey) = (edges(&xs), edges(&ys));
    let mut cells = Vec::new();
    for (j, row) in grid.iter().enumerate() {
        for (i, &v) in row.iter().enumerate() {
            if v.is_finite() {
                cells.push((
                    vec![
                        (ex[i], ey[j]),
                        (ex[i + 1], ey[j]),
                        (ex[i + 1], ey[j + 1]),
                        (ex[i], ey[j + 1]),
                    ],
                    v,
                ));
            }
        }
    }
    let mut a = Panel::new(
        format!("(a) collisional fraction of the dissipation, α = {a2} (line: 50 %)"),
        "I",
        "μp",
    )
    .log_x()
    .log_y();
    a.map = Some(ColourMap {
        cells,
        range: (0.0, 1.0),
        label: "P_coll / (P_coll + P_slide)".into(),
        contour: level_set(&xs, &ys, &grid, 0.5),
        equal_aspect: false,
    });
    panels.push(a);
    let mut b = Panel::new("(b) 50 % level set of the collisional fraction", "I", "μp")
        .log_x()
        .log_y();
    for (c, &alpha) in alphas.iter().enumerate() {
        let (xs, ys, grid) = regime_grid(d, alpha);
        for (k, (p, q)) in level_set(&xs, &ys, &grid, 0.5).into_iter().enumerate() {
            let label = if k == 0 {
                alpha_label(alpha)
            } else {
                String::new()
            };
            b.series.push(Series::line(
                label,
                c,
                vec![
                    (10f64.powf(p.0), 10f64.powf(p.1)),
                    (10f64.powf(q.0), 10f64.powf(q.1)),
                ],
            ));
        }
    }
    panels.push(b);
    for (k, (q, label)) in [("mu_coll", "μ_coll"), ("mu_slide", "μ_slide")]
        .iter()
        .enumerate()
    {
        let mut p = Panel::new(
            format!(
                "({}) {} against I, α = {a2}",
                ["c", "d"][k],
                if k == 0 {
                    "collisional contribution μ_coll"
                } else {
                    "sliding contribution μ_slide"
                }
            ),
            "I",
            *label,
        )
        .log_x()
        .log_y();
        for (c, &m) in d.mups().iter().enumerate() {
            let pts = d.points(q, |r| r.alpha == a2 && r.mup == m, |r| r.i);
            p.series
                .push(Series::markers(mup_label(m), c, pts).with_line());
        }
        panels.push(p);
    }
    panels
}

/// Fig. 6: velocity fluctuations.
fn fig6(d: &Data) -> Vec<Panel> {
    let (alphas, mups, is) = (d.alphas(), d.mups(), d.is());
    let (Some(&i0), Some(&i1), Some(a2)) = (is.first(), is.last(), nearest(&alphas, 2.0)) else {
        return Vec::new();
    };
    let v2 = "⟨v*²⟩/(γ̇d)²";
    let mut a = Panel::new(
        format!("(a) velocity variance against μp, I = {i0}"),
        "μp",
        v2,
    )
    .log_x()
    .log_y();
    for (c, &al) in alphas.iter().enumerate() {
        let pts = d.points(Column::v2.name(), |r| r.alpha == al && r.i == i0, |r| r.mup);
        a.series
            .push(Series::markers(alpha_label(al), c, pts).with_line());
    }
    let mut b = Panel::new(
        format!("(b) distribution of v*ₓ, α = {a2}, I = {i0}"),
        "v*ₓ / rms(v*ₓ)",
        "pdf",
    )
    .log_y();
    for (c, &m) in mups.iter().enumerate() {
        if let Some(r) = d.find(a2, m, i0) {
            let pts = d.column(r, "velocity_distribution.csv", "v_over_rms", "p_x");
            b.series.push(Series::line(
                mup_label(m),
                c,
                pts.into_iter().filter(|p| p.1 > 0.0).collect(),
            ));
        }
    }
    let mut cpanel = Panel::new(
        format!("(c) velocity variance against I, α = {a2}"),
        "I",
        v2,
    )
    .log_x()
    .log_y();
    for (c, &m) in mups.iter().enumerate() {
        let pts = d.points(Column::v2.name(), |r| r.alpha == a2 && r.mup == m, |r| r.i);
        cpanel
            .series
            .push(Series::markers(mup_label(m), c, pts).with_line());
    }
    let mut dp = Panel::new(
        format!("(d) autocorrelation of v*, α = {a2}: I = {i0} (solid), {i1} (dashed)"),
        "γ̇ t",
        "C(t)",
    );
    for (c, &m) in spread(&mups, 3).iter().enumerate() {
        // The legend names each friction once, on its first curve drawn
        // (the dashed one when the low-I run is not there).
        let mut labelled = false;
        for (k, &i) in [i0, i1].iter().enumerate() {
            if k == 1 && i1 == i0 {
                continue;
            }
            if let Some(r) = d.find(a2, m, i) {
                let pts = d.column(r, "velocity_autocorrelation.csv", "strain_lag", "C");
                let label = if labelled {
                    String::new()
                } else {
                    mup_label(m)
                };
                labelled = true;
                let s = Series::line(label, c, pts);
                dp.series.push(if k == 1 { s.dashed() } else { s });
            }
        }
    }
    vec![a, b, cpanel, dp]
}

/// Fig. 7: local deformation.
fn fig7(d: &Data) -> Vec<Panel> {
    let (alphas, mups, is) = (d.alphas(), d.mups(), d.is());
    let (Some(&i0), Some(a2)) = (is.first(), nearest(&alphas, 2.0)) else {
        return Vec::new();
    };
    let mut a = Panel::new(
        format!("(a) local ε̇_loc (solid), ω_loc (dashed), α = {a2}, I = {i0}"),
        "rate / γ̇",
        "pdf",
    )
    .log_y();
    for (c, &m) in mups.iter().enumerate() {
        if let Some(r) = d.find(a2, m, i0) {
            let keep = |v: Vec<(f64, f64)>| v.into_iter().filter(|p| p.1 > 0.0).collect::<Vec<_>>();
            a.series.push(Series::line(
                mup_label(m),
                c,
                keep(d.column(r, "local_deformation.csv", "rate_over_gamma_dot", "p_eps")),
            ));
            a.series.push(
                Series::line(
                    "",
                    c,
                    keep(d.column(r, "local_deformation.csv", "rate_over_gamma_dot", "p_omega")),
                )
                .dashed(),
            );
        }
    }
    let mut b = Panel::new(
        format!("(b) widths against μp, α = {a2}, I = {i0}"),
        "μp",
        "standard deviation / γ̇",
    )
    .log_x();
    b.series.push(
        Series::markers(
            "ε̇_loc",
            0,
            d.points(
                Column::eps_loc_std.name(),
                |r| r.alpha == a2 && r.i == i0,
                |r| r.mup,
            ),
        )
        .with_line(),
    );
    b.series.push(
        Series::markers(
            "ω_loc",
            1,
            d.points(
                Column::omega_loc_std.name(),
                |r| r.alpha == a2 && r.i == i0,
                |r| r.mup,
            ),
        )
        .with_line()
        .dashed(),
    );
    vec![a, b]
}

/// Polygons with their values (a colour map's cells).
type Cells = Vec<(Vec<(f64, f64)>, f64)>;

/// The surface map of a run drawn on the grain's profile: per (part,
/// band) the area-weighted mean over the azimuth sectors of `column`.
fn surface_cells(d: &Data, run: &Run, columns: &[&str]) -> Vec<Cells> {
    surface_cells_of(
        &d.dir.join("runs").join(&run.name).join("surface_map.csv"),
        run.alpha,
        columns,
    )
}

/// [`surface_cells`] of a `surface_map.csv` file of grains of aspect ratio
/// `alpha`.
fn surface_cells_of(path: &Path, alpha: f64, columns: &[&str]) -> Vec<Cells> {
    let Some((h, records)) = read_records(path) else {
        return vec![Vec::new(); columns.len()];
    };
    let col = |name: &str| h.iter().position(|c| c == name);
    let (Some(part), Some(band), Some(lo), Some(hi), Some(area)) = (
        col("part"),
        col("band"),
        col("range_min"),
        col("range_max"),
        col("area"),
    ) else {
        return vec![Vec::new(); columns.len()];
    };
    let num = |r: &csv::StringRecord, k: usize| -> f64 {
        r.get(k).and_then(|s| s.parse().ok()).unwrap_or(f64::NAN)
    };
    columns
        .iter()
        .map(|c| match col(c) {
            Some(value) => {
                let mut acc: BTreeMap<(String, i64), (f64, f64, f64, f64)> = BTreeMap::new();
                for r in &records {
                    let e = acc
                        .entry((r.get(part).unwrap_or("").to_string(), num(r, band) as i64))
                        .or_insert((num(r, lo), num(r, hi), 0.0, 0.0));
                    e.2 += num(r, value) * num(r, area);
                    e.3 += num(r, area);
                }
                profile_cells(alpha, acc)
            }
            None => Vec::new(),
        })
        .collect()
}

/// Cells of the grain's profile from per-(part, band) `(range_min,
/// range_max, sum of value * area, area)`.
fn profile_cells(alpha: f64, acc: BTreeMap<(String, i64), (f64, f64, f64, f64)>) -> Cells {
    let (rad, half) = (0.5, 0.5 * (alpha - 1.0));
    let inner = 0.6 * rad;
    let mut cells = Vec::new();
    for ((part, _), (lo, hi, sum, a)) in acc {
        if a <= 0.0 {
            continue;
        }
        let v = sum / a;
        match part.as_str() {
            "belt" => {
                for s in [1.0, -1.0] {
                    cells.push((
                        vec![
                            (lo, s * inner),
                            (hi, s * inner),
                            (hi, s * rad),
                            (lo, s * rad),
                        ],
                        v,
                    ));
                }
            }
            cap => {
                let sign = if cap == "top_cap" { 1.0 } else { -1.0 };
                for s in [1.0, -1.0] {
                    let arc = |rho: f64| -> Vec<(f64, f64)> {
                        (0..=8)
                            .map(|k| {
                                let t = (lo + (hi - lo) * k as f64 / 8.0).to_radians();
                                (sign * (half + rho * t.cos()), s * rho * t.sin())
                            })
                            .collect()
                    };
                    let mut poly = arc(rad);
                    poly.extend(arc(inner).into_iter().rev());
                    cells.push((poly, v));
                }
            }
        }
    }
    cells
}

/// Fig. 8: force and dissipation maps on the grain surface (one figure
/// per aspect ratio, the paper's alpha = 1.3 and 2 or the nearest).
fn fig8(d: &Data, alpha: f64) -> Vec<Panel> {
    let (mups, is) = (d.mups(), d.is());
    let Some(&i0) = is.first() else {
        return Vec::new();
    };
    let columns = [
        ("force_norm", "|⟨F_k⟩| / (A_k p)"),
        ("power_norm", "N⟨P_k⟩A / (σxy γ̇ V A_k)"),
    ];
    let chosen = spread(&mups, 4);
    // maps[mu_p][column]: the cells of one surface map.
    let names: Vec<&str> = columns.iter().map(|(c, _)| *c).collect();
    let maps: Vec<Vec<Cells>> = chosen
        .iter()
        .map(|&m| match d.find(alpha, m, i0) {
            Some(r) => surface_cells(d, r, &names),
            None => vec![Vec::new(); names.len()],
        })
        .collect();
    let mut panels = Vec::new();
    for (k, (_, label)) in columns.iter().enumerate() {
        let hi = maps
            .iter()
            .flat_map(|m| m[k].iter().map(|c| c.1))
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        for (j, &m) in chosen.iter().enumerate() {
            let mut p = Panel::new(
                format!("{}, μp = {m}", if k == 0 { "force" } else { "dissipation" }),
                "",
                "",
            );
            p.map = Some(ColourMap {
                cells: maps[j][k].clone(),
                range: (0.0, hi.max(1e-12)),
                label: label.to_string(),
                contour: Vec::new(),
                equal_aspect: true,
            });
            panels.push(p);
        }
    }
    // Row-major with two columns: force and dissipation side by side.
    let n = chosen.len();
    (0..n)
        .flat_map(|j| [panels[j].clone(), panels[n + j].clone()])
        .collect()
}

/// A figure to draw: file name, title, panels, columns, pixels per panel.
type Planned = (String, String, Vec<Panel>, usize, (u32, u32));

/// Draw `figures` into `out` as PNG and SVG, leaving out the panels
/// without data and the figures without any, each with a message saying
/// `why` (a panel's, a figure's).
fn save_figures(
    out: &Path,
    figures: Vec<Planned>,
    (panel_why, figure_why): (&str, &str),
    report: &mut PlotReport,
) -> Result<(), DataError> {
    for (name, title, panels, columns, size) in figures {
        let (keep, drop): (Vec<Panel>, Vec<Panel>) = panels.into_iter().partition(Panel::has_data);
        for p in &drop {
            report.skipped.push(format!(
                "{name}: panel \"{}\" left out: {panel_why}",
                p.title
            ));
        }
        if keep.is_empty() {
            report
                .skipped
                .push(format!("{name}: skipped: {figure_why}"));
            continue;
        }
        let figure = Figure {
            title,
            panels: keep,
            columns,
            panel_size: size,
        };
        report
            .written
            .extend(chart::save(&figure, &out.join(&name))?);
    }
    Ok(())
}

/// Draw every figure the sweep in `dir` has data for into `dir/figures`.
pub fn plot_sweep(dir: &Path, options: &FitOptions) -> Result<PlotReport, DataError> {
    let table = RunsTable::read(dir)?.combine_seeds();
    let mut fit_options = options.clone();
    for &q in crate::analysis::DEFAULT_QUANTITIES {
        if !fit_options.quantities.iter().any(|x| x == q) {
            fit_options.quantities.push(q.to_string());
        }
    }
    let fits = fit_table(&table, &fit_options);
    let runs: Vec<Run> = table
        .done()
        .filter_map(|row| {
            Some(Run {
                name: row.run.clone(),
                alpha: row.param(ALPHA)?,
                mup: row.param(FRICTION)?,
                i: row.param(INERTIAL_NUMBER)?,
                row: row.clone(),
            })
        })
        .collect();
    let mut report = PlotReport::default();
    let undetermined = fits.iter().filter(|f| !f.undetermined.is_empty()).count();
    if undetermined > 0 {
        report.skipped.push(format!(
            "{undetermined} fits are not determined by the data (fits.csv says why): their \
             curves are dashed and their quasistatic limits left out; {}",
            crate::analysis::undetermined_advice(options)
        ));
    }
    if runs.is_empty() {
        return Err(DataError::Missing {
            dir: dir.to_path_buf(),
            message: "no finished run in runs.csv: nothing to plot".into(),
        });
    }
    let data = Data {
        dir: dir.to_path_buf(),
        runs,
        fits,
    };
    let out = dir.join("figures");
    std::fs::create_dir_all(&out).map_err(DataError::write(&out))?;
    let alphas = data.alphas();
    let mut figures: Vec<Planned> = vec![
        (
            "fig2_rheology".into(),
            "Rheology: μ(I), N₁/p, N₂/p and their quasistatic limits".into(),
            fig2(&data),
            3,
            (520, 380),
        ),
        (
            "fig3_orientation".into(),
            "Shear alignment and orientational order".into(),
            fig3(&data),
            3,
            (520, 380),
        ),
        (
            "fig4_packing".into(),
            "Quasistatic volume fraction and coordination number".into(),
            fig4(&data),
            2,
            (520, 380),
        ),
        (
            "fig5_regimes".into(),
            "Dissipation regimes".into(),
            fig5(&data),
            2,
            (600, 420),
        ),
        (
            "fig6_velocity".into(),
            "Velocity fluctuations".into(),
            fig6(&data),
            2,
            (560, 400),
        ),
        (
            "fig7_deformation".into(),
            "Local deformation on mesoscopic scales".into(),
            fig7(&data),
            2,
            (560, 400),
        ),
    ];
    let mut shapes: Vec<f64> = [1.3, 2.0]
        .iter()
        .filter_map(|&t| nearest(&alphas, t))
        .collect();
    shapes.dedup();
    for a in shapes {
        figures.push((
            format!("fig8_surface_alpha{a}"),
            format!(
                "Force and dissipation on the grain surface, α = {a}, I = {}",
                data.is()[0]
            ),
            fig8(&data, a),
            2,
            (420, 230),
        ));
    }
    save_figures(
        &out,
        figures,
        (
            "no data in the sweep",
            "the sweep has no data for any of its panels",
        ),
        &mut report,
    )?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(alpha: f64, mup: f64, i: f64, cf: f64) -> Run {
        let m = |mean, err| crate::sweep::index::Measured { mean, err };
        let name = format!("a{alpha}_m{mup}_i{i}");
        let row = RunRow {
            quantities: [
                ("collisional_fraction".to_string(), m(cf, f64::NAN)),
                ("mu".to_string(), m(0.3, 0.01)),
            ]
            .into(),
            ..RunRow::new(&name, crate::sweep::Status::Done)
        };
        Run {
            name,
            alpha,
            mup,
            i,
            row,
        }
    }

    fn data(runs: Vec<Run>) -> Data {
        Data {
            dir: PathBuf::from("/nonexistent"),
            runs,
            fits: Vec::new(),
        }
    }

    #[test]
    fn frictionless_only_sweeps_have_no_regime_map() {
        // mu_p = 0 cannot go on a log axis: no cells, no panic.
        let d = data(vec![run(2.0, 0.0, 0.01, 0.9), run(2.0, 0.0, 0.1, 0.95)]);
        let panels = fig5(&d);
        assert!(!panels[0].has_data() && !panels[1].has_data());
        // Distribution files and columns missing: empty panels, no panic.
        for panels in [
            fig2(&d),
            fig3(&d),
            fig4(&d),
            fig6(&d),
            fig7(&d),
            fig8(&d, 2.0),
        ] {
            assert!(panels.iter().all(|p| !p.has_data() || p.map.is_none()));
        }
        assert!(fig8(&d, 2.0).iter().all(|p| !p.has_data()));
    }

    #[test]
    fn one_value_per_axis_is_drawn() {
        let d = data(vec![run(2.0, 0.1, 0.01, 0.4)]);
        let panels = fig5(&d);
        assert!(panels[0].has_data(), "a single cell");
        assert!(panels[0].map.as_ref().unwrap().contour.is_empty());
    }
}
