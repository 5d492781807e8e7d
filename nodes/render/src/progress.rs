//! The render's progress bar (indicatif): drawn on an interactive terminal only, it never
//! affects the pixels.

/// The progress bar: samples done of the most the render can take, with a remaining-time
/// estimate from the rate so far (capped by the time budget). Drawn on an interactive terminal
/// only; it never affects the pixels.
pub struct Progress {
    pub bar: indicatif::ProgressBar,
    start: std::time::Instant,
    budget_s: f32,
}

impl Progress {
    pub fn new(total: u64, budget_s: f32) -> Self {
        let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            let bar = indicatif::ProgressBar::new(total);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "nband_trace {wide_bar} {percent:>3}% {msg}",
            ) {
                bar.set_style(style);
            }
            bar
        } else {
            indicatif::ProgressBar::hidden()
        };
        Progress {
            bar,
            start: std::time::Instant::now(),
            budget_s,
        }
    }

    pub fn inc(&self, samples: u64) {
        if self.bar.is_hidden() {
            return;
        }
        self.bar.inc(samples);
        let (done, total) = (self.bar.position(), self.bar.length().unwrap_or(0));
        let elapsed = self.start.elapsed().as_secs_f64();
        let mut left = remaining_seconds(elapsed, done, total);
        if self.budget_s > 0.0 {
            left = left.min((self.budget_s as f64 - elapsed).max(0.0));
        }
        self.bar.set_message(format!("~{left:.0} s left"));
    }

    /// Samples a converged pixel will not take: the total shrinks, so the estimate does too.
    pub fn skip(&self, samples: u64) {
        if let Some(t) = self.bar.length() {
            self.bar.set_length(t.saturating_sub(samples));
        }
    }
}

/// Time left at a constant rate: elapsed · (total − done) / done (∞ before any work is done).
pub fn remaining_seconds(elapsed_s: f64, done: u64, total: u64) -> f64 {
    if done == 0 {
        return f64::INFINITY;
    }
    elapsed_s * total.saturating_sub(done) as f64 / done as f64
}
