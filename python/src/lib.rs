//! `rodflow._rodflow`: the compiled half of the `rodflow` Python package.
//!
//! It wraps the engine library (built without its command line) and adds
//! nothing to the physics: a configuration is checked by the same
//! validation as `rodflow run`, [`run`] and [`resume`] call the same
//! runner (so they write the same files), [`Simulation`] is the engine's
//! state stepped by its own pipeline. The pure-Python half
//! (`rodflow/__init__.py`) adds `read_run` and the friendlier entry points.
//!
//! Long calls release the GIL and run the work on a thread of their own
//! while the calling thread looks for signals every 100 ms: Ctrl-C raises
//! the stop flag of the run, which writes a checkpoint and returns, and the
//! call then raises `KeyboardInterrupt`.

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use rodflow::config::{overrides, template, Config as EngineConfig};
use rodflow::contact::Measure;
use rodflow::error::{ConfigError as EngineConfigError, RunError as EngineRunError};
use rodflow::observe::{Sampler, COLUMNS};
use rodflow::prepare::{self, Compressor};
use rodflow::runner::{self, Level, Monitor, Options, Progress};
use rodflow::sweep::status::hms;
use rodflow::sweep::{self, SweepMonitor, SweepOptions, SweepSpec};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

create_exception!(
    _rodflow,
    ConfigError,
    PyValueError,
    "A configuration value is missing, unknown or out of range. Attributes: `key` \
     (dotted name, or None), `value`, `allowed` (the allowed range), `line` (1-based line \
     of the TOML text, or None)."
);
create_exception!(
    _rodflow,
    RunError,
    PyRuntimeError,
    "A run could not go on: a blow-up (with its diagnosis and the checkpoint to resume \
     from), an unreadable run directory, a file that could not be written."
);

// ---------------------------------------------------------------- errors

fn line_of(text: &str, byte: usize) -> usize {
    text[..byte.min(text.len())].matches('\n').count() + 1
}

/// The engine's configuration error as a `rodflow.ConfigError`, with the
/// key, the value, the allowed range and the line of `text` it is on.
fn config_error(e: &EngineConfigError, text: &str, source: &str) -> PyErr {
    let (key, value, allowed, span) = match e {
        EngineConfigError::OutOfRange {
            key,
            value,
            allowed,
        } => (
            Some(key.clone()),
            Some(value.clone()),
            Some(allowed.clone()),
            overrides::locate(text, key),
        ),
        EngineConfigError::Parse { span, key, .. } => (key.clone(), None, None, span.clone()),
        EngineConfigError::Override { arg, .. } => (
            arg.split_once('=').map(|(k, _)| k.trim().to_string()),
            None,
            None,
            None,
        ),
    };
    // A dict's TOML is made here: its lines mean nothing to the user.
    let line = span
        .filter(|_| source != DICT)
        .map(|s| line_of(text, s.start));
    let message = match (e, line) {
        // The parser's detail already names the line.
        (EngineConfigError::Parse { message, .. }, _) if source == DICT => {
            format!("{source}: {message}")
        }
        (EngineConfigError::Parse { .. }, _) => format!("{source}: {e}"),
        (_, Some(l)) => format!("{source}, line {l}: {e}"),
        (_, None) => format!("{source}: {e}"),
    };
    let err = ConfigError::new_err(message);
    Python::attach(|py| {
        let v = err.value(py);
        let _ = v.setattr("key", key);
        let _ = v.setattr("value", value);
        let _ = v.setattr("allowed", allowed);
        let _ = v.setattr("line", line);
    });
    err
}

/// The source name of a configuration given as a dict.
const DICT: &str = "the dict";

fn run_error(e: EngineRunError) -> PyErr {
    match e {
        EngineRunError::Config(c) => config_error(&c, "", "configuration"),
        other => RunError::new_err(other.to_string()),
    }
}

/// A result file that is missing raises `FileNotFoundError`; any other
/// problem with one, `rodflow.RunError`.
fn data_error(e: rodflow::error::DataError) -> PyErr {
    use rodflow::error::DataError;
    let missing = match &e {
        DataError::Read { source, .. } => source
            .downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::NotFound),
        DataError::Missing { .. } => true,
        _ => false,
    };
    if missing {
        pyo3::exceptions::PyFileNotFoundError::new_err(e.to_string())
    } else {
        RunError::new_err(e.to_string())
    }
}

// ---------------------------------------------------------- TOML <-> Python

fn to_toml(obj: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    // bool before int: Python's bool is an int.
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(obj.extract()?));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(obj.extract()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("{at}: keys must be strings")))?;
            let here = if at.is_empty() {
                k.clone()
            } else {
                format!("{at}.{k}")
            };
            table.insert(k, to_toml(&v, &here)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = obj.try_iter()?.collect::<PyResult<_>>()?;
        return Ok(toml::Value::Array(
            items
                .iter()
                .map(|v| to_toml(v, at))
                .collect::<PyResult<_>>()?,
        ));
    }
    // numpy scalars and the like: by value.
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    Err(PyTypeError::new_err(format!(
        "{at}: a configuration value is a bool, int, float, str, list or dict, not {}",
        obj.get_type().name()?
    )))
}

fn from_toml<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        toml::Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(from_toml(py, x)?)?;
            }
            list.into_any()
        }
        toml::Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, x) in t {
                d.set_item(k, from_toml(py, x)?)?;
            }
            d.into_any()
        }
    })
}

fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).expect("json");
    py.import("json")?.call_method1("loads", (text,))
}

// ------------------------------------------------------------------ Config

/// A validated run configuration (the TOML of `rodflow run`).
///
/// `Config()` is the built-in default. `Config(source)` takes a dict, a path
/// (`str` or `os.PathLike` naming a file) or TOML text; the explicit
/// constructors are `Config.from_file`, `Config.from_toml` and
/// `Config.from_dict`. `set` overrides values as `rodflow run --set` does
/// (`["contact.friction=0.2"]`). A bad value raises `rodflow.ConfigError`
/// naming the key and the allowed range.
#[pyclass(module = "rodflow._rodflow", name = "Config", frozen, eq)]
#[derive(Clone, PartialEq)]
struct Config {
    inner: EngineConfig,
}

impl Config {
    fn resolve(text: &str, source: &str, set: &[String]) -> PyResult<Self> {
        overrides::resolve(text, set)
            .map(|inner| Config { inner })
            .map_err(|e| config_error(&e, text, source))
    }

    fn from_path(path: &Path, set: &[String]) -> PyResult<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            pyo3::exceptions::PyOSError::new_err(format!("reading {}: {e}", path.display()))
        })?;
        Self::resolve(&text, &path.display().to_string(), set)
    }

    fn dict_text(d: &Bound<'_, PyDict>) -> PyResult<String> {
        match to_toml(d.as_any(), "")? {
            toml::Value::Table(t) => Ok(toml::to_string(&t).map_err(|e| {
                PyValueError::new_err(format!("the dict is not a configuration: {e}"))
            })?),
            _ => unreachable!("a dict converts to a table"),
        }
    }
}

#[pymethods]
impl Config {
    #[new]
    #[pyo3(signature = (source = None, set = Vec::new()))]
    fn new(source: Option<&Bound<'_, PyAny>>, set: Vec<String>) -> PyResult<Self> {
        let Some(source) = source else {
            return Self::resolve("", "the built-in default", &set);
        };
        if let Ok(d) = source.cast::<PyDict>() {
            return Self::resolve(&Self::dict_text(d)?, DICT, &set);
        }
        if let Ok(c) = source.extract::<PyRef<'_, Config>>() {
            let text = toml::to_string(&c.inner).expect("config serialises");
            return Self::resolve(&text, "the configuration", &set);
        }
        if !source.is_instance_of::<PyString>() {
            if let Ok(path) = source.extract::<PathBuf>() {
                return Self::from_path(&path, &set);
            }
            return Err(PyTypeError::new_err(
                "Config(source): a dict, a path, TOML text or None",
            ));
        }
        let text: String = source.extract()?;
        // One line without `=` or `[`: a file name.
        let looks_like_path = !text.contains('\n') && !text.contains('=') && !text.contains('[');
        if looks_like_path && !text.trim().is_empty() {
            return Self::from_path(Path::new(&text), &set);
        }
        Self::resolve(&text, "the TOML text", &set)
    }

    /// Read and validate a TOML file.
    #[staticmethod]
    #[pyo3(signature = (path, set = Vec::new()))]
    fn from_file(path: PathBuf, set: Vec<String>) -> PyResult<Self> {
        Self::from_path(&path, &set)
    }

    /// Parse and validate TOML text.
    #[staticmethod]
    #[pyo3(signature = (text, set = Vec::new()))]
    fn from_toml(text: &str, set: Vec<String>) -> PyResult<Self> {
        Self::resolve(text, "the TOML text", &set)
    }

    /// Validate a dict of sections (`{"contact": {"friction": 0.2}}`);
    /// missing keys take their defaults.
    #[staticmethod]
    #[pyo3(signature = (values, set = Vec::new()))]
    fn from_dict(values: &Bound<'_, PyDict>, set: Vec<String>) -> PyResult<Self> {
        Self::resolve(&Self::dict_text(values)?, DICT, &set)
    }

    /// A copy with `KEY=VALUE` overrides applied (and validated).
    fn with_set(&self, set: Vec<String>) -> PyResult<Self> {
        let text = toml::to_string(&self.inner).expect("config serialises");
        Self::resolve(&text, "the configuration", &set)
    }

    /// Every value, as a dict of sections.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let t = toml::Table::try_from(&self.inner).expect("config serialises");
        from_toml(py, &toml::Value::Table(t))
    }

    /// The TOML that `rodflow run` writes as the run's `config.toml`
    /// (every value with its comment).
    fn to_toml(&self) -> String {
        template::commented(&self.inner)
    }

    /// The value of a dotted key, e.g. `cfg["contact.friction"]`.
    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let t = toml::Table::try_from(&self.inner).expect("config serialises");
        let mut v = &toml::Value::Table(t);
        for part in key.split('.') {
            v = v
                .get(part)
                .ok_or_else(|| pyo3::exceptions::PyKeyError::new_err(key.to_string()))?;
        }
        from_toml(py, v)
    }

    /// Quantities that follow from the configuration: `shear_rate`,
    /// `inertial_time`, `collision_time`, `dt`, `sample_steps`,
    /// `measure_steps`, `shear_steps`, `max_shear_steps`, `trajectory_steps`.
    fn derived<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = self.inner.derived();
        let out = PyDict::new(py);
        out.set_item("shear_rate", d.shear_rate)?;
        out.set_item("inertial_time", d.inertial_time)?;
        out.set_item("collision_time", d.collision_time)?;
        out.set_item("dt", d.dt)?;
        out.set_item("sample_steps", d.sample_steps)?;
        out.set_item("measure_steps", d.measure_steps)?;
        out.set_item("shear_steps", d.shear_steps)?;
        out.set_item("max_shear_steps", d.max_shear_steps)?;
        out.set_item("trajectory_steps", d.trajectory_steps)?;
        Ok(out)
    }

    /// Warnings `rodflow run` would print for this configuration.
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings()
    }

    fn __repr__(&self) -> String {
        let c = &self.inner;
        format!(
            "rodflow.Config(count={}, aspect_ratio={}, friction={}, inertial_number={}, strain={}, seed={})",
            c.particles.count,
            c.particles.aspect_ratio,
            c.contact.friction,
            c.shear.inertial_number,
            c.run.strain,
            c.run.seed
        )
    }
}

// ------------------------------------------------- long calls and signals

/// Run `work` on a thread of its own with the GIL released; every 100 ms
/// look for signals on this (the calling) thread. A signal handler that
/// raises (Ctrl-C's `KeyboardInterrupt`) raises `stop`; the work is then
/// expected to checkpoint and return, and the call raises what the handler
/// raised. A panic of the work becomes a `RuntimeError`.
fn interruptible<T: Send>(
    py: Python<'_>,
    stop: &Arc<AtomicBool>,
    work: impl FnOnce() -> T + Send,
) -> PyResult<(T, Option<PyErr>)> {
    let mut raised: Option<PyErr> = None;
    let joined = std::thread::scope(|s| {
        let handle = s.spawn(work);
        loop {
            let finished = py.detach(|| {
                let t = Instant::now();
                while !handle.is_finished() && t.elapsed() < Duration::from_millis(100) {
                    std::thread::sleep(Duration::from_millis(2));
                }
                handle.is_finished()
            });
            if finished {
                break;
            }
            if raised.is_none() {
                if let Err(e) = py.check_signals() {
                    stop.store(true, Ordering::SeqCst);
                    raised = Some(e);
                }
            }
        }
        handle.join()
    });
    match joined {
        Ok(v) => Ok((v, raised)),
        Err(panic) => Err(PyRuntimeError::new_err(format!(
            "rodflow panicked: {}",
            rodflow::error::panic_message(panic.as_ref())
        ))),
    }
}

/// The outcome of a run or resume as Python sees it.
fn finish_run(
    result: Result<runner::Outcome, EngineRunError>,
    raised: Option<PyErr>,
    out: &Path,
) -> PyResult<String> {
    match result {
        Ok(_) => match raised {
            // Interrupted after the last step: the run is complete, but the
            // user asked to stop.
            Some(e) => Err(e),
            None => Ok(out.display().to_string()),
        },
        Err(e @ EngineRunError::Interrupted { .. }) => Err(PyKeyboardInterrupt::new_err(format!(
            "{e}; rodflow.resume({:?}) goes on",
            out.display().to_string()
        ))),
        Err(e) => Err(run_error(e)),
    }
}

/// Progress and messages on stderr, as plain lines at most every few
/// seconds (the command line's bar needs a terminal; notebooks have none).
struct Printer {
    quiet: bool,
    last: Option<Instant>,
    every: Duration,
}

impl Printer {
    fn new(quiet: bool) -> Self {
        Printer {
            quiet,
            last: None,
            every: Duration::from_secs(5),
        }
    }

    fn due(&mut self) -> bool {
        let now = Instant::now();
        if self.quiet || self.last.is_some_and(|t| now - t < self.every) {
            return false;
        }
        self.last = Some(now);
        true
    }
}

impl Monitor for Printer {
    fn message(&mut self, level: Level, text: &str) {
        if !self.quiet || level != Level::Info {
            eprintln!("{}", level.render(text));
        }
    }

    fn preparing(&mut self, sim: &rodflow::Simulation) {
        if self.due() {
            eprintln!(
                "preparing: step {}, p = {:.4e}, phi = {:.4}",
                sim.step_count(),
                sim.pressure(),
                sim.volume_fraction()
            );
        }
    }

    fn shearing(&mut self, p: &Progress) {
        if self.due() {
            eprintln!(
                "strain {:.3} of {:.3} ({:.0}%): mu = {:.4}, p_yy = {:.4e}, {:.3e} particle-steps/s, {} left",
                p.strain,
                p.target_strain,
                100.0 * p.fraction(),
                p.mu,
                p.p_yy,
                p.particle_steps_per_second,
                hms(p.remaining())
            );
        }
    }
}

/// The run's figures, as `rodflow run` draws them after a run.
fn draw_figures(out: &Path, quiet: bool) {
    match rodflow::plot::run::plot_run(out) {
        Ok(_) => {
            if !quiet {
                eprintln!("figures in {}", out.join("figures").display());
            }
        }
        Err(e) => eprintln!("warning: the run's figures were not drawn: {e}"),
    }
}

/// Run one simulation as `rodflow run CONFIG --out OUT` does (the same
/// files). Returns the run directory. The GIL is released; Ctrl-C writes
/// a checkpoint and raises `KeyboardInterrupt` (`resume(out)` goes on).
#[pyfunction]
#[pyo3(signature = (config, out, quiet = false))]
fn run(py: Python<'_>, config: &Config, out: PathBuf, quiet: bool) -> PyResult<String> {
    let stop = Arc::new(AtomicBool::new(false));
    let options = Options {
        stop: Some(stop.clone()),
    };
    let cfg = config.inner.clone();
    let dir = out.clone();
    let (result, raised) = interruptible(py, &stop, move || {
        let mut monitor = Printer::new(quiet);
        let r = runner::run_with(&cfg, &dir, &options, &mut monitor);
        if r.is_ok() {
            draw_figures(&dir, quiet);
        }
        r
    })?;
    finish_run(result, raised, &out)
}

/// Continue an interrupted run (or extend a finished one, e.g.
/// `set=["run.strain=20"]`) from its newest intact checkpoint, as
/// `rodflow resume DIR` does. Returns the run directory.
#[pyfunction]
#[pyo3(signature = (dir, set = Vec::new(), quiet = false))]
fn resume(py: Python<'_>, dir: PathBuf, set: Vec<String>, quiet: bool) -> PyResult<String> {
    let stop = Arc::new(AtomicBool::new(false));
    let options = Options {
        stop: Some(stop.clone()),
    };
    let d = dir.clone();
    let (result, raised) = interruptible(py, &stop, move || {
        let mut monitor = Printer::new(quiet);
        let r = runner::resume(&d, &set, &options, &mut monitor);
        if r.is_ok() {
            draw_figures(&d, quiet);
        }
        r
    })?;
    finish_run(result, raised, &dir)
}

struct SweepPrinter {
    quiet: bool,
    last: std::sync::Mutex<Option<Instant>>,
}

impl SweepMonitor for SweepPrinter {
    fn update(&self, o: &sweep::Overview) {
        if self.quiet {
            return;
        }
        let mut last = self.last.lock().expect("lock");
        let now = Instant::now();
        if last.is_some_and(|t| now - t < Duration::from_secs(5)) {
            return;
        }
        *last = Some(now);
        let running: Vec<String> = o
            .running
            .iter()
            .map(|(n, f)| format!("{n} {:.0}%", 100.0 * f))
            .collect();
        eprintln!(
            "{}/{} done, {} failed, running [{}], {} left",
            o.done,
            o.total,
            o.failed,
            running.join(", "),
            hms(o.remaining)
        );
    }

    fn message(&self, run: &str, level: Level, text: &str) {
        if !self.quiet || level != Level::Info {
            eprintln!("{run}: {}", level.render(text));
        }
    }
}

/// Run (or go on with) a sweep file as `rodflow sweep FILE` does: the same
/// directory layout, claims and `runs.csv`, so the command line and Python
/// can share a sweep directory. `only=["alpha=2"]` takes a slice of the
/// grid. Returns the sweep directory.
#[pyfunction]
#[pyo3(signature = (file, out = None, jobs = 0, only = Vec::new(), retry_failed = false, quiet = false))]
fn run_sweep(
    py: Python<'_>,
    file: PathBuf,
    out: Option<PathBuf>,
    jobs: usize,
    only: Vec<String>,
    retry_failed: bool,
    quiet: bool,
) -> PyResult<String> {
    let spec = SweepSpec::read(&file).map_err(|e| ConfigError::new_err(e.to_string()))?;
    let only = only
        .iter()
        .map(|o| spec.only(o).map_err(ConfigError::new_err))
        .collect::<PyResult<Vec<_>>>()?;
    let out = out.unwrap_or_else(|| sweep::default_dir(&file));
    let stop = Arc::new(AtomicBool::new(false));
    let options = SweepOptions {
        jobs,
        retry_failed,
        stop: Some(stop.clone()),
        only,
        ..Default::default()
    };
    let dir = out.clone();
    let (result, raised) = interruptible(py, &stop, move || {
        let monitor = SweepPrinter {
            quiet,
            last: Default::default(),
        };
        sweep::run_sweep(&spec, &dir, &options, &monitor)
    })?;
    let outcome = result.map_err(|e| RunError::new_err(e.to_string()))?;
    if outcome.interrupted || raised.is_some() {
        return Err(PyKeyboardInterrupt::new_err(format!(
            "sweep interrupted: every running run wrote a checkpoint; rodflow.sweep({:?}, out={:?}) goes on",
            file.display().to_string(),
            out.display().to_string()
        )));
    }
    if !quiet {
        eprintln!(
            "{}: {} of {} runs done, {} failed; index in {}",
            out.display(),
            outcome.count(sweep::Status::Done),
            outcome.runs.len(),
            outcome.count(sweep::Status::Failed),
            out.join("runs.csv").display()
        );
    }
    Ok(out.display().to_string())
}

/// The mu(I) fits of a sweep directory, as `rodflow fit DIR` writes them
/// (`fits.csv`); returns the path of the file.
#[pyfunction]
fn fit(dir: PathBuf) -> PyResult<String> {
    rodflow::analysis::fit_sweep(&dir, &Default::default()).map_err(data_error)?;
    Ok(dir.join("fits.csv").display().to_string())
}

// -------------------------------------------------------------- Simulation

/// A simulation in memory: the engine's state, stepped by its own pipeline.
///
/// `Simulation(config)` places the grains (dilute, random orientations);
/// `prepare()` compresses them to the imposed pressure and starts the shear
/// (what `rodflow run` does before its first row); `step(n)` advances `n`
/// time steps. The arrays are copies, in the engine's current particle
/// order (which a neighbour rebuild may change: `ids` gives each grain's
/// identity). Lengths are in grain diameters, forces in `k d` (see
/// `docs/MODEL.md`).
#[pyclass(module = "rodflow._rodflow", name = "Simulation")]
struct Simulation {
    sim: rodflow::Simulation,
    config: EngineConfig,
    pool: rayon::ThreadPool,
    prepared: bool,
}

fn array2(rows: impl ExactSizeIterator<Item = [f64; 3]>) -> Array2<f64> {
    let n = rows.len();
    let flat: Vec<f64> = rows.flatten().collect();
    Array2::from_shape_vec((n, 3), flat).expect("shape")
}

fn vectors<'py>(py: Python<'py>, v: &[glam::DVec3]) -> Bound<'py, PyArray2<f64>> {
    array2(v.iter().map(|x| x.to_array())).into_pyarray(py)
}

fn scalars<'py>(py: Python<'py>, v: impl Iterator<Item = f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from_iter(v).into_pyarray(py)
}

fn tensor<'py>(py: Python<'py>, t: &[[f64; 3]; 3]) -> Bound<'py, PyArray2<f64>> {
    array2(t.iter().copied()).into_pyarray(py)
}

impl Simulation {
    /// Run `f` on the simulation's thread pool with the GIL released, in
    /// slices of `chunk` steps with a signal check between them.
    fn advance(
        &mut self,
        py: Python<'_>,
        mut left: u64,
        mut one: impl FnMut(&mut rodflow::Simulation) -> Result<bool, EngineRunError> + Send,
    ) -> PyResult<bool> {
        const CHUNK: u64 = 500;
        while left > 0 {
            let n = left.min(CHUNK);
            let (sim, pool) = (&mut self.sim, &self.pool);
            let done = py.detach(|| {
                pool.install(|| {
                    for _ in 0..n {
                        if one(sim)? {
                            return Ok(true);
                        }
                    }
                    Ok(false)
                })
            });
            if done.map_err(run_error)? {
                return Ok(true);
            }
            left -= n;
            py.check_signals()?;
        }
        Ok(false)
    }
}

#[pymethods]
impl Simulation {
    #[new]
    fn new(py: Python<'_>, config: &Config) -> PyResult<Self> {
        let cfg = config.inner.clone();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(cfg.run.threads)
            .build()
            .map_err(|e| RunError::new_err(format!("thread pool: {e}")))?;
        let sim = py
            .detach(|| pool.install(|| prepare::initial_packing(&cfg)))
            .map_err(|e| run_error(e.into()))?;
        Ok(Simulation {
            sim,
            config: cfg,
            pool,
            prepared: false,
        })
    }

    /// Compress to the imposed pressure (the preparation of `rodflow run`)
    /// and start the shear: strain and step count start at 0. Returns the
    /// compression report (`steps`, `converged`, `pressure`,
    /// `volume_fraction`). Ctrl-C raises `KeyboardInterrupt`.
    fn prepare<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        if self.prepared {
            return Err(RunError::new_err(
                "prepare(): the simulation is already prepared and sheared",
            ));
        }
        let mut compressor = Compressor::new(&self.config, self.sim.step_count());
        let mut report = None;
        let found = &mut report;
        self.advance(py, u64::MAX, |sim| {
            if let Some(r) = compressor.advance(sim)? {
                *found = Some(r);
                return Ok(true);
            }
            Ok(false)
        })?;
        let r = report.expect("the compression ends");
        prepare::start_shear(&mut self.sim, &self.config);
        self.prepared = true;
        let d = PyDict::new(py);
        d.set_item("steps", r.steps)?;
        d.set_item("time", r.time)?;
        d.set_item("converged", r.converged)?;
        d.set_item("pressure", r.pressure)?;
        d.set_item("volume_fraction", r.volume_fraction)?;
        Ok(d)
    }

    /// Advance `n` time steps (each measured in full, so the stress and
    /// the contacts are those of the last step). The GIL is released;
    /// Ctrl-C stops between slices of 500 steps with `KeyboardInterrupt`.
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        self.advance(py, n, |sim| {
            sim.step_measured(Measure::Full)?;
            Ok(false)
        })?;
        Ok(())
    }

    /// Whether `prepare()` has run (the shear has started).
    #[getter]
    fn prepared(&self) -> bool {
        self.prepared
    }

    #[getter]
    fn config(&self) -> Config {
        Config {
            inner: self.config.clone(),
        }
    }

    /// Number of grains.
    fn __len__(&self) -> usize {
        self.sim.particles().len()
    }

    /// Steps since the shear started (since placement before `prepare`).
    #[getter]
    fn step_count(&self) -> u64 {
        self.sim.step_count()
    }

    #[getter]
    fn time(&self) -> f64 {
        self.sim.time()
    }

    /// Accumulated shear strain.
    #[getter]
    fn strain(&self) -> f64 {
        self.sim.strain()
    }

    #[getter]
    fn dt(&self) -> f64 {
        self.sim.dt()
    }

    /// Identities (stable under the engine's re-sorting), uint32.
    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        Array1::from_vec(self.sim.particles().id().to_vec()).into_pyarray(py)
    }

    /// Centres, (N, 3), inside the box `[0, L)`.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors(py, self.sim.particles().pos())
    }

    /// Orientations as unit quaternions `(w, x, y, z)` (GSD's and OVITO's
    /// order), (N, 4); the body axis is the body `z`.
    #[getter]
    fn orientations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let q = self.sim.particles().orient();
        let flat: Vec<f64> = q.iter().flat_map(|q| [q.w, q.x, q.y, q.z]).collect();
        Array2::from_shape_vec((q.len(), 4), flat)
            .expect("shape")
            .into_pyarray(py)
    }

    /// Unit symmetry axes, (N, 3).
    #[getter]
    fn axes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors(py, self.sim.particles().axis())
    }

    /// Velocities (with the mean shear flow `gamma_dot y` in `x`), (N, 3).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors(py, self.sim.particles().vel())
    }

    /// Angular velocities, world frame, (N, 3).
    #[getter]
    fn angular_velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors(py, self.sim.particles().omega())
    }

    /// Angular momenta, world frame, (N, 3).
    #[getter]
    fn angular_momenta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors(py, self.sim.particles().ang_mom())
    }

    /// Total contact force on each grain in the last step, (N, 3).
    #[getter]
    fn forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors(py, self.sim.particles().force())
    }

    /// Total contact torque about each centre in the last step, (N, 3).
    #[getter]
    fn torques<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors(py, self.sim.particles().torque())
    }

    /// Diameters `2 R` (N,).
    #[getter]
    fn diameters<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        scalars(py, self.sim.particles().radius().iter().map(|r| 2.0 * r))
    }

    /// Lengths of the cylinder parts `2 h` (N,): 0 for a sphere; the whole
    /// grain is `2 h + 2 R` long.
    #[getter]
    fn cylinder_lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        scalars(
            py,
            self.sim.particles().half_length().iter().map(|h| 2.0 * h),
        )
    }

    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        scalars(py, self.sim.particles().mass().iter().copied())
    }

    /// The box: `lengths` (3,), the Lees-Edwards image `offset` in x (the
    /// image above is shifted by it), `shear_rate`, `strain`, `volume`.
    #[getter]
    fn r#box<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let b = self.sim.domain();
        let d = PyDict::new(py);
        d.set_item(
            "lengths",
            Array1::from_vec(b.lengths().to_array().to_vec()).into_pyarray(py),
        )?;
        d.set_item("offset", b.offset)?;
        d.set_item("shear_rate", b.shear_rate)?;
        d.set_item("strain", self.sim.strain())?;
        d.set_item("volume", b.volume())?;
        Ok(d)
    }

    /// The Cauchy stress of the last step, (3, 3): `-(K + W) / V` with the
    /// kinetic tensor `K = sum m v* v*` (`v*` relative to the mean flow)
    /// and the contact virial `W = sum l F`, `l = x_i - x_j` (minimum
    /// image), `F` on `i`; compression is negative, `p_yy = -sigma_yy`.
    fn stress<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        tensor(py, &self.sim.stress())
    }

    /// The contact virial `W = sum l F` of the last step, (3, 3).
    fn virial<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        tensor(py, &self.sim.contacts().virial)
    }

    /// The kinetic tensor `K = sum m v* v*` of the last step, (3, 3).
    fn kinetic_tensor<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        tensor(py, self.sim.kinetic())
    }

    /// The contacts of the last step (touching pairs), as arrays of
    /// length M: `pairs` (M, 2) particle indices (into the arrays above),
    /// `ids` (M, 2) their identities, `branch` (M, 3) `x_i - x_j` (minimum
    /// image), `normals` (M, 3) unit normals pointing from `j` to `i`,
    /// `points` (M, 3) contact points (relative to the centre of `i`:
    /// `arms`), `overlaps` (M,), `normal_forces`, `tangential_forces`
    /// (M, 3) on `i` from `j` (their sum is the contact force), `sliding`
    /// (M,) bool (at the Coulomb limit).
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = self.sim.particles();
        let dom = self.sim.domain();
        let mut pairs = Vec::new();
        let mut ids = Vec::new();
        let (mut branch, mut normals, mut points, mut arms) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut overlaps, mut fn_, mut ft, mut sliding) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let list = self.sim.neighbours();
        let touching = list.pairs().iter().zip(list.details());
        for (pair, detail) in touching.filter(|(q, _)| q.touching()) {
            let (i, j) = (pair.i as usize, pair.j as usize);
            let (dr, _) = dom.minimum_image(p.pos()[i] - p.pos()[j]);
            let cp = rodflow::geometry::closest_points(
                dr,
                p.axis()[i],
                p.half_length()[i],
                p.axis()[j],
                p.half_length()[j],
            );
            let sep = cp.separation(dr, p.axis()[i], p.axis()[j]);
            // The kernel's normal (a perpendicular one where axes cross).
            let (n, dist) = rodflow::geometry::contact_normal(
                sep,
                p.radius()[i] + p.radius()[j],
                p.axis()[i],
                p.axis()[j],
            );
            let f_n = detail.force.dot(n) * n;
            pairs.push([i as u32, j as u32]);
            ids.push([p.id()[i], p.id()[j]]);
            branch.push(dr.to_array());
            normals.push(n.to_array());
            points.push((p.pos()[i] + detail.arm_i).to_array());
            arms.push(detail.arm_i.to_array());
            overlaps.push(p.radius()[i] + p.radius()[j] - dist);
            fn_.push(f_n.to_array());
            ft.push((detail.force - f_n).to_array());
            sliding.push(pair.sliding());
        }
        let m = pairs.len();
        let u32s = |v: Vec<[u32; 2]>| {
            Array2::from_shape_vec((m, 2), v.into_iter().flatten().collect()).expect("shape")
        };
        let d = PyDict::new(py);
        d.set_item("pairs", u32s(pairs).into_pyarray(py))?;
        d.set_item("ids", u32s(ids).into_pyarray(py))?;
        d.set_item("branch", array2(branch.into_iter()).into_pyarray(py))?;
        d.set_item("normals", array2(normals.into_iter()).into_pyarray(py))?;
        d.set_item("points", array2(points.into_iter()).into_pyarray(py))?;
        d.set_item("arms", array2(arms.into_iter()).into_pyarray(py))?;
        d.set_item("overlaps", Array1::from_vec(overlaps).into_pyarray(py))?;
        d.set_item("normal_forces", array2(fn_.into_iter()).into_pyarray(py))?;
        d.set_item("tangential_forces", array2(ft.into_iter()).into_pyarray(py))?;
        d.set_item("sliding", Array1::from_vec(sliding).into_pyarray(py))?;
        Ok(d)
    }

    /// The time-series quantities of the last step alone (the columns of
    /// `timeseries.csv`: `mu`, `p_yy`, `phi`, `z`, `S`, `theta`, ...), as
    /// a dict of floats.
    fn observables<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut sampler = Sampler::default();
        sampler.accumulate(&self.sim);
        let row = sampler.row(&self.sim, &self.config);
        let d = PyDict::new(py);
        for (name, value) in COLUMNS.iter().zip(row) {
            d.set_item(*name, value)?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "rodflow.Simulation({} grains, alpha = {}, step {}, strain {:.4}, {})",
            self.sim.particles().len(),
            self.config.particles.aspect_ratio,
            self.sim.step_count(),
            self.sim.strain(),
            if self.prepared {
                "shearing"
            } else {
                "placed, not prepared"
            }
        )
    }
}

/// The column names of `timeseries.csv`, in order.
#[pyfunction]
fn timeseries_columns() -> Vec<&'static str> {
    COLUMNS.to_vec()
}

/// The built-in default configuration as commented TOML (`rodflow config`).
#[pyfunction]
fn default_toml() -> String {
    template::default_toml()
}

/// The summary of a run directory as a dict (its `summary.json`).
#[pyfunction]
fn read_summary<'py>(py: Python<'py>, dir: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        pyo3::exceptions::PyFileNotFoundError::new_err(format!("{}: {e}", path.display()))
    })?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| RunError::new_err(format!("{}: {e}", path.display())))?;
    json_to_py(py, &v)
}

#[pymodule]
fn _rodflow(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("RunError", m.py().get_type::<RunError>())?;
    m.add_class::<Config>()?;
    m.add_class::<Simulation>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(resume, m)?)?;
    m.add_function(wrap_pyfunction!(run_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(timeseries_columns, m)?)?;
    m.add_function(wrap_pyfunction!(default_toml, m)?)?;
    m.add_function(wrap_pyfunction!(read_summary, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
