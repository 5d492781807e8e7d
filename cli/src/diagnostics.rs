//! Rendering graph diagnostics: one greppable header line `path:line:col: error[code]: …`,
//! then the source snippet with a label (ariadne), then the help.

use std::io::IsTerminal;

use ariadne::{Config, IndexType, Label, Report, ReportKind, Source};
use specgraph_core::graph::LoadError;

pub fn print_load_error(e: &LoadError) {
    let path = e.path.display().to_string();
    let color = std::io::stderr().is_terminal();
    for d in &e.diagnostics {
        let node = d
            .node
            .as_ref()
            .map(|n| format!("node `{n}`: "))
            .unwrap_or_default();
        if d.line > 0 {
            eprintln!(
                "{path}:{}:{}: error[{}]: {node}{}",
                d.line, d.col, d.code, d.message
            );
        } else {
            eprintln!("{path}: error[{}]: {node}{}", d.code, d.message);
        }
        if let Some(span) = &d.span {
            let span = span.start.min(e.text.len())
                ..span.end.min(e.text.len()).max(span.start.min(e.text.len()));
            let mut report = Report::build(ReportKind::Error, (path.as_str(), span.clone()))
                .with_config(
                    Config::default()
                        .with_color(color)
                        .with_index_type(IndexType::Byte),
                )
                .with_message(format!("{node}{}", d.message))
                .with_label(Label::new((path.as_str(), span)).with_message(d.code));
            if let Some(h) = &d.help {
                report = report.with_help(h);
            }
            let _ = report
                .finish()
                .eprint((path.as_str(), Source::from(e.text.as_str())));
        } else if let Some(h) = &d.help {
            eprintln!("  help: {h}");
        }
    }
    eprintln!(
        "{path}: {} problem(s); nothing was run",
        e.diagnostics.len()
    );
}
