//! The `rodflow` command line.

pub mod progress;

use crate::config::{overrides, template};
use crate::runner;
use clap::{Parser, Subcommand};
use miette::{miette, IntoDiagnostic};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "rodflow",
    version,
    about = "DEM rheology of sheared frictional spherocylinders"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run one shear simulation (the built-in default without CONFIG).
    Run {
        /// TOML configuration; see `rodflow config` for every key.
        config: Option<PathBuf>,
        /// Output directory (default: runs/<config name>-NNN).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a value, e.g. --set contact.friction=0.2 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// No progress bar or log lines.
        #[arg(long)]
        quiet: bool,
    },
    /// Print the full default configuration as commented TOML.
    Config,
}

pub fn main() -> miette::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Config => {
            print!("{}", template::default_toml());
            Ok(())
        }
        Command::Run {
            config,
            out,
            set,
            quiet,
        } => {
            let (text, stem) = match &config {
                Some(path) => (
                    std::fs::read_to_string(path)
                        .into_diagnostic()
                        .map_err(|e| e.wrap_err(format!("reading {}", path.display())))?,
                    path.file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or("run".into()),
                ),
                None => (String::new(), "default".to_string()),
            };
            let cfg = overrides::resolve(&text, &set).map_err(|e| {
                let source = config
                    .as_ref()
                    .map(|p| p.display().to_string())
                    .unwrap_or("the built-in default".into());
                miette!(
                    help = "`rodflow config` prints every key with its default and meaning",
                    "{e}"
                )
                .wrap_err(format!("configuration from {source}"))
            })?;
            let out =
                out.unwrap_or_else(|| crate::io::run_dir::fresh(&PathBuf::from("runs"), &stem));
            let mut monitor = progress::Terminal::new(quiet);
            let outcome = runner::run(&cfg, &out, &mut monitor).map_err(|e| miette!("{e}"))?;
            if !quiet {
                let s = &outcome.summary;
                let get = |k: &str| s[k]["mean"].as_f64().unwrap_or(f64::NAN);
                let err = |k: &str| s[k]["stderr"].as_f64().unwrap_or(f64::NAN);
                eprintln!(
                    "steady state (strain >= {}): mu = {:.4} +- {:.4}, p_yy/p_y = {:.4} +- {:.4}, phi = {:.4}, z = {:.3}",
                    s["run"]["averaged_from_strain"], get("mu"), err("mu"),
                    get("p_yy") / cfg.shear.pressure, err("p_yy") / cfg.shear.pressure,
                    get("phi"), get("z")
                );
                eprintln!(
                    "{:.3e} particle-steps per second; outputs in {}",
                    s["particle_steps_per_second"].as_f64().unwrap_or(0.0),
                    out.display()
                );
            }
            println!("{}", out.display());
            Ok(())
        }
    }
}
