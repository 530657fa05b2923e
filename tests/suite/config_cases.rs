//! Bad configurations are refused with a message naming the key, the bad
//! value and the allowed range. Each file in `tests/configs/bad/` carries
//! the expected message in a `# expect:` comment on the bad line; the
//! library must give that message, and `rodflow run FILE` must show it with
//! the file name and the line, without panicking.

use rodflow::Config;
use std::path::Path;
use std::process::Command;

/// `(path, text, expected message, 1-based line of the expect comment)`.
fn bad_cases() -> Vec<(std::path::PathBuf, String, String, usize)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/configs/bad");
    let mut cases: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|entry| {
            let path = entry.unwrap().path();
            let text = std::fs::read_to_string(&path).unwrap();
            let (line, expect) = text
                .lines()
                .enumerate()
                .find_map(|(k, l)| l.split_once("# expect:").map(|(_, e)| (k + 1, e.trim())))
                .unwrap_or_else(|| panic!("{}: no `# expect:` comment", path.display()));
            let expect = expect.to_string();
            (path, text, expect, line)
        })
        .collect();
    cases.sort();
    cases
}

/// Collapse the box drawing and line wrapping of a rendered diagnostic.
fn flat(text: &str) -> String {
    text.replace(['│', '×', '·', '╭', '╰', '─', '┬', '┴'], " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn every_bad_config_is_refused_with_its_message() {
    let cases = bad_cases();
    for (path, text, expect, _) in &cases {
        let err = Config::from_toml(text)
            .expect_err(&format!("{} must be refused", path.display()))
            .to_string();
        assert!(
            err.contains(expect.as_str()),
            "{}: got `{err}`, expected `{expect}`",
            path.display()
        );
    }
    assert!(cases.len() >= 20, "{} cases", cases.len());
}

#[test]
fn the_command_line_shows_the_message_at_the_bad_line() {
    let out = tempfile::tempdir().unwrap();
    for (path, _, expect, line) in bad_cases() {
        let run = Command::new(env!("CARGO_BIN_EXE_rodflow"))
            .arg("run")
            .arg(&path)
            .arg("--out")
            .arg(out.path().join("never"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{}: {stderr}", path.display());
        assert!(!stderr.contains("panicked"), "{stderr}");
        let name = path.display().to_string();
        assert!(
            stderr.contains(&format!("{name}:{line}:")),
            "{}: the diagnostic does not point at line {line}:\n{stderr}",
            path.display()
        );
        assert!(
            flat(&stderr).contains(&flat(&expect)),
            "{}: `{expect}` missing from\n{stderr}",
            path.display()
        );
    }
    assert!(!out.path().join("never").exists(), "nothing may be written");
}

/// `--set KEY VALUE` (a space for the `=`): the value would be taken for
/// the configuration file; the bad `--set` is what is reported.
#[test]
fn a_set_without_its_equals_sign_is_reported_as_such() {
    let out = tempfile::tempdir().unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_rodflow"))
        .args(["run", "--set", "particles.count", "300", "--out"])
        .arg(out.path().join("never"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(
        flat(&stderr).contains(&flat(
            "bad --set `particles.count`: expected KEY=VALUE, e.g. particles.count=VALUE"
        )),
        "{stderr}"
    );
    assert!(!stderr.contains("reading 300"), "{stderr}");
    assert!(!out.path().join("never").exists());
}

#[test]
fn overrides_are_checked_like_the_file() {
    let run = Command::new(env!("CARGO_BIN_EXE_rodflow"))
        .args([
            "run",
            "--set",
            "run.strain=2",
            "--set",
            "contact.friction=-1",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("command line"), "{stderr}");
    assert!(stderr.contains("--set contact.friction=-1"), "{stderr}");
    assert!(
        flat(&stderr).contains("`contact.friction` = -1 is out of range: allowed is mu_p >= 0"),
        "{stderr}"
    );
}

/// Among several `--set`, a wrong type is blamed on its own argument, with
/// a label; an integer beyond 64 bits is called that.
#[test]
fn the_bad_one_of_several_overrides_is_pointed_at() {
    let rodflow = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_rodflow"))
            .args(args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = rodflow(&[
        "run",
        "--set",
        "run.strain=3",
        "--set",
        "contact.friction=abc",
    ]);
    assert!(e.contains("bad --set `contact.friction=abc`"), "{e}");
    assert!(!e.contains("run.strain=3 contact.friction"), "{e}");
    assert!(e.contains("here"), "{e}");
    // An empty value: the key, the type in words and the range, no Rust type.
    let e = flat(&rodflow(&["run", "--set", "run.strain="]));
    assert!(
        e.contains(
            "`run.strain` must be a number, allowed: a finite positive number; found nothing"
        ),
        "{e}"
    );
    assert!(!e.contains("f64"), "{e}");
    let e = rodflow(&["run", "--set", "particles.count=99999999999999999999"]);
    assert!(flat(&e).contains("too large for an integer"), "{e}");
    let e = rodflow(&["resume", "no/such/run"]);
    assert!(e.contains("no such directory"), "{e}");
}

/// A run draws its figures (and `rodflow plot RUN` again); `resume --set
/// run.strain=` below what the run reached is refused and leaves the
/// directory as it was.
#[test]
fn a_run_cannot_be_shortened_on_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    let bin = env!("CARGO_BIN_EXE_rodflow");
    let d = dir.to_str().unwrap();
    let o = Command::new(bin)
        .args([
            "run",
            "--quiet",
            "--out",
            d,
            "--set",
            "particles.count=100",
            "--set",
            "run.strain=0.6",
        ])
        .args(["--set", "trajectory.enabled=false"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The run drew its figures.
    // (100 grains are too few for the local deformation: that figure is skipped.)
    for name in [
        "run_timeseries",
        "run_orientation",
        "run_velocity",
        "run_surface",
    ] {
        let png = std::fs::read(dir.join("figures").join(format!("{name}.png"))).unwrap();
        assert!(
            png.len() > 5_000 && png.starts_with(b"\x89PNG"),
            "{name}.png"
        );
        let svg = std::fs::read_to_string(dir.join("figures").join(format!("{name}.svg"))).unwrap();
        assert!(svg.contains("<svg"), "{name}.svg");
    }
    let plot = Command::new(bin).args(["plot", d]).output().unwrap();
    assert!(
        plot.status.success(),
        "{}",
        String::from_utf8_lossy(&plot.stderr)
    );
    assert!(String::from_utf8_lossy(&plot.stdout).contains("run_timeseries.png"));
    let before = std::fs::read(dir.join("config.toml")).unwrap();
    let o = Command::new(bin)
        .args(["resume", d, "--set", "run.strain=0.3"])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        flat(&e).contains("at least the strain this run has reached"),
        "{e}"
    );
    assert_eq!(std::fs::read(dir.join("config.toml")).unwrap(), before);
}

#[test]
fn good_configs_are_accepted() {
    for text in [
        "",
        "[particles]\naspect_ratio = 1.0\n",
        "[particles]\ncount = 4000\naspect_ratio = 3.0\n[contact]\nfriction = 0.0\n",
        "[shear]\ninertial_number = 0.001\n[run]\nthreads = 1\nseed = 42\n",
        "[trajectory]\nenabled = false\n[checkpoint]\nwall_minutes = 0\nevery_steps = 1000\n",
        &rodflow::config::template::default_toml(),
    ] {
        Config::from_toml(text).unwrap_or_else(|e| panic!("`{text}` refused: {e}"));
    }
}

/// The closing line of a run: steady means with error bars (phi and z
/// too), the window's start to two decimals, and no NaN for a short run.
#[test]
fn the_closing_line_has_error_bars() {
    let tmp = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_rodflow"))
        .args(["run", "--out", tmp.path().join("r").to_str().unwrap()])
        .args(["--set", "particles.count=100", "--set", "run.strain=0.3"])
        .args([
            "--set",
            "trajectory.enabled=false",
            "--set",
            "deformation.enabled=false",
        ])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    let line = e.lines().find(|l| l.starts_with("steady state")).expect(&e);
    assert!(line.contains("phi = ") && line.contains("z = "), "{line}");
    assert_eq!(line.matches("+-").count(), 4, "{line}");
    assert!(!line.contains("NaN"), "{line}");
    let from = line
        .split("strain >= ")
        .nth(1)
        .unwrap()
        .split(')')
        .next()
        .unwrap();
    assert!(
        from.split('.').nth(1).is_some_and(|d| d.len() == 2),
        "{line}"
    );
    assert!(e.contains("figures in"), "{e}");
}

/// `run --out` into a directory of other files is refused before anything
/// is written; `plot` on a directory that is neither a sweep nor a run
/// says what it looked for.
#[test]
fn wrong_directories_are_refused_with_what_was_expected() {
    let tmp = tempfile::tempdir().unwrap();
    let notes = tmp.path().join("notes");
    std::fs::create_dir(&notes).unwrap();
    std::fs::write(notes.join("b.txt"), "mine").unwrap();
    std::fs::write(notes.join("a.txt"), "mine").unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_rodflow"))
        .args(["run", "--set", "particles.count=100", "--out"])
        .arg(&notes)
        .output()
        .unwrap();
    let e = flat(&String::from_utf8_lossy(&run.stderr));
    assert_eq!(run.status.code(), Some(1), "{e}");
    assert!(
        e.contains("is not empty and holds no run (a.txt, b.txt)"),
        "{e}"
    );
    let mut left: Vec<_> = std::fs::read_dir(&notes)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    left.sort();
    assert_eq!(left, ["a.txt", "b.txt"], "nothing may be written");
    let plot = Command::new(env!("CARGO_BIN_EXE_rodflow"))
        .arg("plot")
        .arg(&notes)
        .output()
        .unwrap();
    let e = flat(&String::from_utf8_lossy(&plot.stderr));
    assert_eq!(plot.status.code(), Some(1), "{e}");
    assert!(e.contains("has neither runs.csv nor timeseries.csv"), "{e}");
    assert!(e.contains("or a run directory"), "{e}");
}
