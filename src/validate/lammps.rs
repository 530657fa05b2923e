//! The LAMMPS cross-check: rodflow runs the cases of
//! `validation/lammps/reference*.csv` (written by
//! `bench/lammps/crosscheck.py`, which sheared the same packings in LAMMPS
//! with the same model) and compares the means over seeds.
//!
//! A case is a polydisperse sphere packing (alpha = 1, 10 %) prepared by
//! rodflow at p_y with seed `seed` and sheared at `I` with friction `mu_p`
//! for `strain`; both codes' time series are averaged from strain `from`
//! with block-averaging errors ([`crate::observe::blocking`], the same
//! estimator as the script's). rodflow is deterministic, so the runs here
//! reproduce the rodflow side of the script's table exactly.
//!
//! The full suite also holds the Hertz-Mindlin cases
//! (`validation/hertz/reference.csv`, `crosscheck.py --law hertz_mindlin`:
//! LAMMPS's `hertz/material` with `tangential mindlin`), whose rows name
//! the law and its parameters.

use super::{Check, Options, ValidateError};
use crate::config::{overrides, Config};
use crate::observe::blocking::mean_and_error;
use crate::observe::col;
use crate::runner;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;

/// LAMMPS's numbers of the full suite: 4 mu_p x 3 I x 3 seeds.
pub const FULL: &str = include_str!("../../validation/lammps/reference.csv");
/// LAMMPS's numbers of the quick suite: 2 cases at I = 0.1, one seed.
pub const QUICK: &str = include_str!("../../validation/lammps/reference-quick.csv");
/// LAMMPS's numbers of the Hertz-Mindlin suite: mu_p 0 and 0.5 at I 0.01
/// and 0.1 (part of the full suite; validation/hertz/README.md says how
/// many seeds each).
pub const HERTZ: &str = include_str!("../../validation/hertz/reference.csv");

/// The quantities compared, with their relative tolerance beyond the
/// 3 standard errors. The normal stress differences are over the imposed
/// `p_y`, row by row (`(sigma_xx - sigma_yy) / p_y`,
/// `(sigma_yy - sigma_zz) / p_y`): means of linear quantities, which
/// rodflow's interval averages and LAMMPS's instantaneous thermo values
/// estimate alike; they are judged on their errors alone.
pub const QUANTITIES: &[(&str, f64)] = &[
    ("mu", 0.02),
    ("p_yy_over_p", 0.01),
    ("phi", 0.003),
    ("z", 0.02),
    ("N1_over_p_y", 0.0),
    ("N2_over_p_y", 0.0),
];

/// One run of the cross-check.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct Case {
    pub particles: usize,
    pub strain: f64,
    /// Strain from which the time series are averaged.
    pub from: f64,
    pub mu_p: f64,
    pub inertial: f64,
    pub seed: u64,
    /// Hertz-Mindlin's Young's modulus, Poisson ratio and tangential
    /// damping; `None`: the linear law.
    pub hertz: Option<(f64, f64, f64)>,
}

impl Case {
    pub fn name(&self) -> String {
        let law = if self.hertz.is_some() { "hertz_" } else { "" };
        format!("{law}mup{}_I{}_seed{}", self.mu_p, self.inertial, self.seed)
    }

    /// How the checks name the case's group.
    fn group(&self) -> String {
        let law = if self.hertz.is_some() {
            "Hertz-Mindlin "
        } else {
            ""
        };
        format!("{law}spheres mu_p = {}, I = {}", self.mu_p, self.inertial)
    }

    /// The configuration: the default with the case's values, as
    /// `crosscheck.py` sets them on the command line.
    pub fn config(&self) -> Config {
        let mut sets: Vec<String> = [
            format!("particles.count={}", self.particles),
            "particles.aspect_ratio=1".into(),
            format!("contact.friction={}", self.mu_p),
            format!("shear.inertial_number={}", self.inertial),
            format!("run.seed={}", self.seed),
            format!("run.strain={}", self.strain),
            "run.threads=1".into(),
            "trajectory.enabled=false".into(),
        ]
        .into();
        if let Some((youngs, poisson, xt)) = self.hertz {
            sets.extend([
                "contact.law=hertz_mindlin".into(),
                format!("contact.youngs_modulus={youngs}"),
                format!("contact.poisson_ratio={poisson}"),
                format!("contact.tangential_damping={xt}"),
            ]);
        }
        overrides::resolve("", &sets).expect("a valid cross-check case")
    }
}

/// `(case, quantity) -> (mean, stderr)`.
pub type Estimates = BTreeMap<String, (f64, f64)>;

/// The reference file's cases and LAMMPS's estimates.
pub fn reference(text: &str) -> Result<Vec<(Case, Estimates)>, ValidateError> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let mut out: Vec<(Case, Estimates)> = Vec::new();
    for (k, rec) in r.deserialize::<BTreeMap<String, String>>().enumerate() {
        let line = k + 2;
        let rec = rec.map_err(|e| ValidateError::Reference {
            line,
            message: e.to_string(),
        })?;
        let num = |key: &str| -> Result<f64, ValidateError> {
            rec.get(key)
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| ValidateError::Reference {
                    line,
                    message: format!("no number in `{key}`"),
                })
        };
        let hertz = match rec.get("law").map(String::as_str) {
            None | Some("") | Some("linear") => None,
            Some("hertz_mindlin") => Some((
                num("youngs_modulus")?,
                num("poisson_ratio")?,
                num("tangential_damping")?,
            )),
            Some(other) => {
                return Err(ValidateError::Reference {
                    line,
                    message: format!("unknown law `{other}`"),
                })
            }
        };
        let case = Case {
            particles: num("particles")? as usize,
            strain: num("strain")?,
            from: num("from")?,
            mu_p: num("mu_p")?,
            inertial: num("I")?,
            seed: num("seed")? as u64,
            hertz,
        };
        let quantity = rec.get("quantity").cloned().unwrap_or_default();
        let value = (num("mean")?, num("stderr")?);
        match out.iter_mut().find(|(c, _)| *c == case) {
            Some((_, e)) => {
                e.insert(quantity, value);
            }
            None => out.push((case, BTreeMap::from([(quantity, value)]))),
        }
    }
    Ok(out)
}

/// rodflow's estimates of a finished case from its time-series rows.
pub fn estimates(rows: &[Vec<f64>], case: &Case, pressure: f64) -> Estimates {
    let strain = col::strain;
    let kept: Vec<&Vec<f64>> = rows.iter().filter(|r| r[strain] >= case.from).collect();
    let series = |f: &dyn Fn(&Vec<f64>) -> f64| -> (f64, f64) {
        let x: Vec<f64> = kept.iter().map(|r| f(r)).collect();
        mean_and_error(&x)
    };
    let (mu, p, phi, z) = (col::mu, col::p_yy, col::phi, col::z);
    let (xx, yy, zz) = (col::sigma_xx, col::sigma_yy, col::sigma_zz);
    BTreeMap::from([
        ("mu".to_string(), series(&|r| r[mu])),
        ("p_yy_over_p".to_string(), series(&|r| r[p] / pressure)),
        ("phi".to_string(), series(&|r| r[phi])),
        ("z".to_string(), series(&|r| r[z])),
        (
            "N1_over_p_y".to_string(),
            series(&|r| (r[xx] - r[yy]) / pressure),
        ),
        (
            "N2_over_p_y".to_string(),
            series(&|r| (r[yy] - r[zz]) / pressure),
        ),
    ])
}

/// Run every case of `refs` into `dir`, `jobs` at a time; `say` hears of
/// each finished one.
pub fn run_cases(
    refs: &[(Case, Estimates)],
    dir: &Path,
    jobs: usize,
    say: &(dyn Fn(&str) + Sync),
) -> Result<Vec<Estimates>, ValidateError> {
    let next = Mutex::new(0usize);
    let results: Mutex<Vec<Option<Result<Estimates, ValidateError>>>> =
        Mutex::new((0..refs.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, refs.len().max(1)) {
            scope.spawn(|| loop {
                let k = {
                    let mut n = next.lock().expect("queue");
                    let k = *n;
                    *n += 1;
                    k
                };
                let Some((case, _)) = refs.get(k) else { break };
                let out = dir.join(case.name());
                // A fresh run each time: validate reruns, it does not resume.
                let _ = std::fs::remove_dir_all(&out);
                let config = case.config();
                let result = runner::run(&config, &out, &mut runner::Silent)
                    .map(|o| estimates(&o.rows, case, config.shear.pressure))
                    .map_err(|source| ValidateError::Run {
                        case: case.name(),
                        source,
                    });
                if let Ok(e) = &result {
                    say(&format!(
                        "  {}: mu = {:.4} +- {:.4}",
                        case.name(),
                        e["mu"].0,
                        e["mu"].1
                    ));
                }
                results.lock().expect("results")[k] = Some(result);
            });
        }
    });
    results
        .into_inner()
        .expect("results")
        .into_iter()
        .map(|r| r.expect("every case ran"))
        .collect()
}

/// The mean over seeds and its error from the seeds' errors.
fn over_seeds(values: &[(f64, f64)]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().map(|v| v.0).sum::<f64>() / n;
    let err = values.iter().map(|v| v.1 * v.1).sum::<f64>().sqrt() / n;
    (mean, err)
}

/// One check per (mu_p, I) and quantity: rodflow's mean over seeds against
/// LAMMPS's.
pub fn checks(refs: &[(Case, Estimates)], ours: &[Estimates]) -> Vec<Check> {
    type Key = (bool, f64, f64);
    let mut groups: Vec<(Key, Vec<usize>)> = Vec::new();
    for (k, (case, _)) in refs.iter().enumerate() {
        let key = (case.hertz.is_some(), case.mu_p, case.inertial);
        match groups.iter_mut().find(|(g, _)| *g == key) {
            Some((_, v)) => v.push(k),
            None => groups.push((key, vec![k])),
        }
    }
    groups.sort_by(|a, b| {
        let ((ha, ma, ia), (hb, mb, ib)) = (a.0, b.0);
        ha.cmp(&hb).then(ma.total_cmp(&mb)).then(ia.total_cmp(&ib))
    });
    let mut out = Vec::new();
    for (_, members) in groups {
        let c = refs[members[0]].0;
        for &(q, tolerance) in QUANTITIES {
            let pick = |e: &Estimates| e.get(q).copied().unwrap_or((f64::NAN, f64::NAN));
            let a: Vec<(f64, f64)> = members.iter().map(|&k| pick(&ours[k])).collect();
            let b: Vec<(f64, f64)> = members.iter().map(|&k| pick(&refs[k].1)).collect();
            out.push(Check::against_value(
                super::LAMMPS,
                c.group(),
                q,
                over_seeds(&a),
                over_seeds(&b),
                tolerance,
                format!(
                    "LAMMPS pair granular, {} seed(s), {} grains, strain {} averaged from {}",
                    members.len(),
                    c.particles,
                    c.strain,
                    c.from
                ),
            ));
        }
    }
    out
}

/// The LAMMPS part of the suite.
pub fn run(
    options: &Options,
    jobs: usize,
    say: &(dyn Fn(&str) + Sync),
) -> Result<Vec<Check>, ValidateError> {
    let mut refs = reference(if options.quick { QUICK } else { FULL })?;
    if !options.quick {
        refs.extend(reference(HERTZ)?);
    }
    say(&format!(
        "LAMMPS cross-check: {} rodflow runs of spheres ({} at a time) into {}",
        refs.len(),
        jobs,
        options.out.join("lammps").display()
    ));
    let ours = run_cases(&refs, &options.out.join("lammps"), jobs, say)?;
    Ok(checks(&refs, &ours))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_references_parse_and_cover_their_suites() {
        let full = reference(FULL).unwrap();
        let quick = reference(QUICK).unwrap();
        let hertz = reference(HERTZ).unwrap();
        assert!(!quick.is_empty());
        // Hertz-Mindlin: 2 frictions x 2 I (1-3 seeds each: the I = 0.01
        // cases take half an hour of LAMMPS each), each naming its law.
        let mut groups: Vec<(String, String)> = hertz
            .iter()
            .map(|(c, _)| (c.mu_p.to_string(), c.inertial.to_string()))
            .collect();
        groups.dedup();
        assert_eq!(groups.len(), 4, "{groups:?}");
        assert!(hertz
            .iter()
            .all(|(c, _)| c.hertz == Some((100.0, 0.3, 1.0))));
        assert!(full.iter().all(|(c, _)| c.hertz.is_none()));
        for (c, _) in &hertz {
            let config = c.config();
            assert_eq!(config.contact.law, crate::config::LawKind::HertzMindlin);
        }
        // Every case has every quantity, the normal stress differences
        // included (the full suite was run again for them, 2026-12-22).
        for (_, e) in quick.iter().chain(&full).chain(&hertz) {
            for (q, _) in QUANTITIES {
                let &(m, s) = e.get(*q).unwrap_or_else(|| panic!("{q} missing"));
                assert!(m.is_finite() && s > 0.0, "{q}: {m} +- {s}");
            }
        }
        let cases = |r: &[(Case, Estimates)]| {
            let mut v: Vec<(String, String)> = r
                .iter()
                .map(|(c, _)| (c.mu_p.to_string(), c.inertial.to_string()))
                .collect();
            v.dedup();
            v.len()
        };
        assert!(cases(&full) >= cases(&quick));
        // Every case is a valid configuration.
        for (c, _) in &full {
            assert_eq!(c.config().particles.count, c.particles);
        }
    }

    #[test]
    fn seeds_are_combined_into_one_check_per_case_and_quantity() {
        let case = |seed| Case {
            particles: 100,
            strain: 2.0,
            from: 1.0,
            mu_p: 0.5,
            inertial: 0.1,
            seed,
            hertz: None,
        };
        let est = |mu: f64| -> Estimates {
            QUANTITIES
                .iter()
                .map(|(q, _)| (q.to_string(), (if *q == "mu" { mu } else { 1.0 }, 0.01)))
                .collect()
        };
        let refs = vec![(case(1), est(0.40)), (case(2), est(0.42))];
        let ours = vec![est(0.41), est(0.43)];
        let c = checks(&refs, &ours);
        assert_eq!(c.len(), QUANTITIES.len());
        let mu = c.iter().find(|c| c.quantity == "mu").unwrap();
        assert!((mu.value - 0.42).abs() < 1e-12);
        assert!((mu.error - 0.01 / 2f64.sqrt()).abs() < 1e-12);
        let super::super::Reference::Value { mean, error } = mu.reference else {
            panic!("a value reference")
        };
        assert!((mean - 0.41).abs() < 1e-12 && (error - 0.01 / 2f64.sqrt()).abs() < 1e-12);
    }
}
