//! Progress of a run: an `indicatif` bar on a terminal, plain lines every ~10% otherwise.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};

const TEMPLATE: &str = "{spinner:.green} [{elapsed_precise}] {wide_bar:.cyan/blue} \
                        {pos}/{len} steps, {sps}, eta {eta}, t = {sim_time}";

/// Progress reporter for a run of `total_steps` steps.
///
/// * `enabled` and stderr is a terminal: an `indicatif` bar on stderr showing the bar, steps
///   done/total, steps/s, ETA and the simulated time.
/// * `enabled` and stderr is not a terminal (CI logs, redirected output): one plain line on
///   stderr each time another 10% is done, e.g.
///   `step 1200/6000 (20%), 812 steps/s, eta 6 s, t = 0.012 s`, and a closing line from
///   [`Progress::finish`] when the run stopped before 100%.
/// * not `enabled` (`--quiet`): prints nothing.
pub struct Progress {
    mode: Mode,
}

enum Mode {
    Off,
    Bar {
        pb: ProgressBar,
        /// Simulated time as f64 bits, read by the template key (no allocation per step).
        sim_time: Arc<AtomicU64>,
        started: bool,
    },
    Plain(Plain),
}

struct Plain {
    total: u64,
    start: Instant,
    first_step: Option<u64>,
    step: u64,
    sim_time: f64,
    /// Next tenth (1..=10) to report.
    next_tenth: u64,
    finished: bool,
}

impl Progress {
    /// A reporter for `total_steps` steps; see the type's docs for what `enabled` does.
    pub fn new(total_steps: u64, enabled: bool) -> Self {
        let mode = if !enabled {
            Mode::Off
        } else if std::io::stderr().is_terminal() {
            Self::bar(total_steps, ProgressDrawTarget::stderr())
        } else {
            Mode::Plain(Plain {
                total: total_steps,
                start: Instant::now(),
                first_step: None,
                step: 0,
                sim_time: 0.0,
                next_tenth: 1,
                finished: false,
            })
        };
        Progress { mode }
    }

    fn bar(total: u64, target: ProgressDrawTarget) -> Mode {
        let sim_time = Arc::new(AtomicU64::new(0f64.to_bits()));
        let t = Arc::clone(&sim_time);
        let style = ProgressStyle::with_template(TEMPLATE)
            .expect("progress template is valid")
            .progress_chars("=> ")
            .with_key("sps", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.0} steps/s", s.per_sec());
            })
            .with_key("sim_time", move |_: &ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{}", fmt_sim_time(f64::from_bits(t.load(Ordering::Relaxed))));
            });
        let pb = ProgressBar::with_draw_target(Some(total), target).with_style(style);
        Mode::Bar { pb, sim_time, started: false }
    }

    /// Reports that `step` steps are done and the simulation is at `sim_time` seconds. Cheap
    /// enough to call every step.
    pub fn set(&mut self, step: u64, sim_time: f64) {
        match &mut self.mode {
            Mode::Off => {}
            Mode::Bar { pb, sim_time: t, started } => {
                t.store(sim_time.to_bits(), Ordering::Relaxed);
                pb.set_position(step);
                if !*started {
                    // A run resumed at step N should not count N steps as done in no time.
                    *started = true;
                    pb.reset_eta();
                }
            }
            Mode::Plain(p) => {
                if let Some(line) = p.update(step, sim_time, Instant::now()) {
                    eprintln!("{line}");
                }
            }
        }
    }

    /// Prints a message without garbling the bar (nothing when disabled).
    pub fn println(&self, msg: &str) {
        match &self.mode {
            Mode::Off => {}
            Mode::Bar { pb, .. } => pb.println(msg),
            Mode::Plain(_) => eprintln!("{msg}"),
        }
    }

    /// Ends the report: the bar stays on screen at its final state; in plain mode a closing
    /// line is printed unless the 100% line already was. Calling it again does nothing.
    pub fn finish(&mut self) {
        match &mut self.mode {
            Mode::Off => {}
            Mode::Bar { pb, .. } => {
                if !pb.is_finished() {
                    pb.finish();
                    // The bar leaves the cursor at its end: what is printed next (the
                    // summary) starts a line of its own.
                    if !pb.is_hidden() {
                        eprintln!();
                    }
                }
            }
            Mode::Plain(p) => {
                if let Some(line) = p.finish(Instant::now()) {
                    eprintln!("{line}");
                }
            }
        }
    }
}

impl Plain {
    fn rate(&self, now: Instant) -> f64 {
        let done = self.step.saturating_sub(self.first_step.unwrap_or(0));
        let secs = now.duration_since(self.start).as_secs_f64();
        if secs > 0.0 {
            done as f64 / secs
        } else {
            0.0
        }
    }

    /// The line to print for this update, if another tenth is complete.
    fn update(&mut self, step: u64, sim_time: f64, now: Instant) -> Option<String> {
        if self.first_step.is_none() {
            self.first_step = Some(step);
            // Start the rate clock at the first report and skip tenths already done (resume).
            self.start = now;
            self.next_tenth = tenths(step, self.total) + 1;
        }
        self.step = step;
        self.sim_time = sim_time;
        if self.finished || self.total == 0 {
            return None;
        }
        let tenth = tenths(step, self.total);
        if tenth < self.next_tenth {
            return None;
        }
        self.next_tenth = tenth + 1;
        let rate = self.rate(now);
        let left = self.total.saturating_sub(step);
        let eta = if rate > 0.0 {
            fmt_duration(Duration::from_secs_f64((left as f64 / rate).min(1e9)))
        } else {
            "?".to_string()
        };
        Some(format!(
            "step {step}/{} ({}%), {rate:.0} steps/s, eta {eta}, t = {}",
            self.total,
            percent(step, self.total),
            fmt_sim_time(sim_time)
        ))
    }

    fn finish(&mut self, now: Instant) -> Option<String> {
        if self.finished {
            return None;
        }
        self.finished = true;
        if self.total > 0 && self.next_tenth > 10 {
            return None; // the 100% line was printed
        }
        let secs = now.duration_since(self.start).as_secs_f64();
        Some(format!(
            "done: step {}/{} ({}%) in {}, {:.0} steps/s, t = {}",
            self.step,
            self.total,
            percent(self.step, self.total),
            fmt_duration(Duration::from_secs_f64(secs)),
            self.rate(now),
            fmt_sim_time(self.sim_time)
        ))
    }
}

/// Completed tenths of the run, 0..=10.
fn tenths(step: u64, total: u64) -> u64 {
    if total == 0 {
        return 10;
    }
    ((step.min(total) as u128 * 10) / total as u128) as u64
}

fn percent(step: u64, total: u64) -> u64 {
    if total == 0 {
        return 100;
    }
    ((step.min(total) as u128 * 100) / total as u128) as u64
}

/// `6 s`, `95 s`, `12 min`, `3.4 h`.
fn fmt_duration(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// Simulated time with four significant digits: `0 s`, `0.01235 s`, `12.35 s`, `3.500e-5 s`.
fn fmt_sim_time(t: f64) -> String {
    let a = t.abs();
    if t == 0.0 {
        "0 s".to_string()
    } else if (1e-3..1e4).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{t:.decimals$} s")
    } else {
        format!("{t:.3e} s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(total: u64, t0: Instant) -> Plain {
        Plain { total, start: t0, first_step: None, step: 0, sim_time: 0.0, next_tenth: 1, finished: false }
    }

    #[test]
    fn plain_mode_reports_each_tenth_once() {
        let t0 = Instant::now();
        let mut p = plain(6000, t0);
        let mut lines = Vec::new();
        for step in 0..=6000u64 {
            // 1000 steps/s of wall time, 1 µs of simulated time per step.
            let now = t0 + Duration::from_millis(step);
            if let Some(l) = p.update(step, step as f64 * 1e-6, now) {
                lines.push(l);
            }
        }
        assert_eq!(lines.len(), 10, "{lines:#?}");
        assert_eq!(lines[1], "step 1200/6000 (20%), 1000 steps/s, eta 5 s, t = 0.001200 s");
        assert!(lines[9].starts_with("step 6000/6000 (100%)"), "{}", lines[9]);
        assert_eq!(p.finish(t0 + Duration::from_secs(6)), None);
    }

    #[test]
    fn plain_mode_closing_line_when_stopped_early() {
        let t0 = Instant::now();
        let mut p = plain(100, t0);
        p.update(0, 0.0, t0);
        p.update(55, 0.5, t0 + Duration::from_secs(11));
        let line = p.finish(t0 + Duration::from_secs(11)).unwrap();
        assert_eq!(line, "done: step 55/100 (55%) in 11 s, 5 steps/s, t = 0.5000 s");
        assert_eq!(p.finish(t0 + Duration::from_secs(12)), None);
    }

    #[test]
    fn plain_mode_resumed_run_skips_done_tenths() {
        let t0 = Instant::now();
        let mut p = plain(1000, t0);
        assert_eq!(p.update(500, 0.0, t0), None);
        let l = p.update(600, 0.0, t0 + Duration::from_secs(1)).unwrap();
        assert!(l.starts_with("step 600/1000 (60%), 100 steps/s"), "{l}");
    }

    #[test]
    fn disabled_and_hidden_bar_do_not_panic() {
        let mut p = Progress::new(10, false);
        p.set(3, 0.1);
        p.println("quiet");
        p.finish();
        let mut p = Progress { mode: Progress::bar(10, ProgressDrawTarget::hidden()) };
        for i in 0..=10 {
            p.set(i, i as f64 * 0.01);
        }
        p.finish();
        p.finish();
        let mut p = Progress::new(0, true); // zero-length run
        p.set(0, 0.0);
        p.finish();
    }

    #[test]
    fn formats() {
        assert_eq!(fmt_sim_time(0.0), "0 s");
        assert_eq!(fmt_sim_time(0.0123456), "0.01235 s");
        assert_eq!(fmt_sim_time(12.3456), "12.35 s");
        assert_eq!(fmt_sim_time(3.5e-5), "3.500e-5 s");
        assert_eq!(fmt_duration(Duration::from_secs(6)), "6 s");
        assert_eq!(fmt_duration(Duration::from_secs(600)), "10 min");
        assert_eq!(fmt_duration(Duration::from_secs(3 * 3600)), "3.0 h");
    }
}
