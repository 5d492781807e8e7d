//! `specgraph view`: its arguments, the served page and the self-contained `--html` file.

use std::net::TcpListener;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use super::choices::Choices;
use super::error::ViewError;
use super::http::{serve, LIMITS};
use super::page::Viewer;
use super::routes::{route, Site};

/// Arguments of `view`.
#[derive(clap::Args, Clone, Debug)]
pub struct ViewArgs {
    /// The relightable EXR written by `write_image` (N bands + `specgraph.reconstruction`).
    pub file: PathBuf,
    /// Port on 127.0.0.1 (default: one the system picks).
    #[arg(long, value_name = "P")]
    pub port: Option<u16>,
    /// Do not open a browser; only print the URL.
    #[arg(long)]
    pub no_open: bool,
    /// Write the page as ONE self-contained HTML file (bands embedded as half floats) instead
    /// of serving it.
    #[arg(long, value_name = "OUT.html")]
    pub html: Option<PathBuf>,
    /// An illuminant table (CSV, first column `wavelength_nm`, its first sample column used)
    /// offered under its file stem; repeatable. Read and checked at start-up: requests choose
    /// among these and the shipped illuminants, and never name a file.
    #[arg(long = "illuminant", value_name = "FILE")]
    pub illuminants: Vec<PathBuf>,
}

fn listen(args: &ViewArgs) -> Result<TcpListener, ViewError> {
    let addr = format!("127.0.0.1:{}", args.port.unwrap_or(0));
    TcpListener::bind(&addr).map_err(|e| {
        ViewError::Server(format!(
            "cannot listen on {addr}: {e}{}",
            if args.port.is_some() {
                " (is the port in use? pick another with --port, or omit it)"
            } else {
                ""
            }
        ))
    })
}

fn serve_site(site: &Site, args: &ViewArgs) -> Result<(), ViewError> {
    let listener = listen(args)?;
    let port = listener
        .local_addr()
        .map_err(|e| ViewError::Server(format!("no local address: {e}")))?
        .port();
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .map_err(|e| ViewError::Server(format!("cannot install the Ctrl-C handler: {e}")))?;
    }
    let url = format!("http://127.0.0.1:{port}/");
    println!("serving {} at {url} (Ctrl-C stops)", args.file.display());
    let v = &site.viewer;
    if v.upload.2 > 1 {
        println!(
            "note: {}×{} is uploaded at 1/{} ({}×{}) to fit the viewer's budget",
            v.image.width, v.image.height, v.upload.2, v.upload.0, v.upload.1
        );
    }
    // A pipe reading our stdout (a test, a script) sees the URL now.
    use std::io::Write as _;
    let _ = std::io::stdout().flush();
    if !args.no_open {
        // Best effort: a machine without a desktop just has the printed URL.
        let _ = std::process::Command::new("xdg-open")
            .arg(&url)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn();
    }
    serve(&listener, &stop, &LIMITS, |method, target| {
        route(site, method, target)
    })
    .map_err(|e| ViewError::Server(format!("the server stopped: {e}")))?;
    println!("stopped");
    Ok(())
}

fn run(args: &ViewArgs) -> Result<(), ViewError> {
    let choices = Choices::load(&args.illuminants)?;
    match &args.html {
        Some(out) => {
            let out_err = |message: String| ViewError::Output {
                file: out.clone(),
                message,
            };
            match out.extension().and_then(|e| e.to_str()) {
                Some(e) if e.eq_ignore_ascii_case("html") => {}
                _ => return Err(out_err("the output must be an `.html` file".into())),
            }
            let v = Viewer::load(&args.file, "f16", false, &choices)?;
            specgraph_nodes::io::write_atomic(out, v.page(true).as_bytes())
                .map_err(|e| out_err(e.to_string()))?;
            println!(
                "wrote {} ({}×{}, {} bands, self-contained)",
                out.display(),
                v.image.width,
                v.image.height,
                v.image.stored_channels()
            );
            Ok(())
        }
        None => {
            let v = Viewer::load(&args.file, "f32", true, &choices)?;
            serve_site(&Site::new(v, choices), args)
        }
    }
}

pub fn view(args: &ViewArgs) -> u8 {
    match run(args) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}
