//! A progress bar over the nodes of a run, drawn only on a terminal (indicatif hides it
//! otherwise), plus the per-node lines printed when a node finishes.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use specgraph_core::exec::{NodeReport, NodeStatus, RunObserver};

pub struct Progress {
    bar: ProgressBar,
    /// Print one line per finished node (off in watch mode, which prints its own summary).
    pub lines: bool,
    /// The per-node lines on stderr (stdout is `--stats-json -`'s).
    pub lines_on_stderr: bool,
}

impl Progress {
    pub fn new(lines: bool) -> Self {
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template("{bar:30} {pos}/{len} nodes {msg}") {
            bar.set_style(style);
        }
        Progress {
            bar,
            lines,
            lines_on_stderr: false,
        }
    }
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

pub fn status_line(r: &NodeReport) -> String {
    let detail = match &r.status {
        NodeStatus::Failed(m) | NodeStatus::Skipped(m) => format!(": {m}"),
        _ => String::new(),
    };
    format!(
        "{:>8}  {} ({})  {:.1} ms{detail}",
        r.status.word(),
        r.id,
        r.type_name,
        r.ms
    )
}

impl RunObserver for Progress {
    fn started(&self, total: usize) {
        self.bar.set_length(total as u64);
    }
    fn node_finished(&self, r: &NodeReport) {
        self.bar.inc(1);
        self.bar.set_message(r.id.clone());
        if self.lines {
            match self.lines_on_stderr {
                true => self.bar.suspend(|| eprintln!("{}", status_line(r))),
                false => self.bar.suspend(|| println!("{}", status_line(r))),
            }
        }
    }
}
