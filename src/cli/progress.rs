//! Progress on stderr: a bar on a terminal, plain log lines otherwise.

use crate::runner::{Level, Monitor, Progress};
use crate::sim::Simulation;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

pub struct Terminal {
    quiet: bool,
    bar: Option<ProgressBar>,
    last_log: Option<Instant>,
    tty: bool,
}

impl Terminal {
    pub fn new(quiet: bool) -> Self {
        Self {
            quiet,
            bar: None,
            last_log: None,
            tty: std::io::stderr().is_terminal(),
        }
    }

    fn due(&mut self) -> bool {
        let now = Instant::now();
        match self.last_log {
            Some(t) if now - t < Duration::from_secs(10) => false,
            _ => {
                self.last_log = Some(now);
                true
            }
        }
    }
}

/// One line of progress: strain, mu, p_yy, speed, time left.
fn status(p: &Progress) -> String {
    format!(
        "strain {:.3}/{:.2}: mu = {:.4}, p_yy = {:.4e}, {:.3e} particle-steps/s, {} left",
        p.strain,
        p.target_strain,
        p.mu,
        p.p_yy,
        p.particle_steps_per_second,
        hms(p.remaining())
    )
}

/// Seconds as `h:mm:ss` (`?` when unknown).
pub use crate::sweep::status::hms;

impl Monitor for Terminal {
    fn message(&mut self, level: Level, text: &str) {
        if self.quiet && level == Level::Info {
            return;
        }
        let text = level.render(text);
        match &self.bar {
            Some(b) => b.println(text),
            None => eprintln!("{text}"),
        }
    }

    fn preparing(&mut self, sim: &Simulation) {
        if !self.quiet && self.due() {
            eprintln!(
                "preparing: step {}, phi = {:.4}, p = {:.3e}",
                sim.step,
                sim.volume_fraction(),
                sim.pressure()
            );
        }
    }

    fn shearing(&mut self, p: &Progress) {
        if self.quiet {
            return;
        }
        if self.tty {
            let bar = self.bar.get_or_insert_with(|| {
                let b = ProgressBar::new(1000);
                b.set_style(ProgressStyle::with_template("{bar:30} {msg}").expect("template"));
                b
            });
            bar.set_position((p.fraction() * 1000.0) as u64);
            bar.set_message(status(p));
        } else if self.due() {
            eprintln!("{}", status(p));
        }
    }

    fn finished(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}
