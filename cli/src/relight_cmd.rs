//! `specgraph relight FILE.exr --illuminant SPEC [--display srgb] -o out.png`: Step B on a
//! relightable N-band (or spectral) EXR with no graph and no renderer. The work is
//! `specgraph_nodes::display::relight::relight_file`; this file parses and reports.

use std::path::PathBuf;

use specgraph_nodes::display::relight::{relight_file, RelightError, RelightOptions};

/// Arguments of `relight`.
#[derive(clap::Args, Clone, Debug)]
pub struct RelightArgs {
    /// The EXR written by `write_image` (N bands + `specgraph.reconstruction`, or spectral).
    pub file: PathBuf,
    /// The new illuminant: `D65`, `A`, `F11`, `daylight:3000`, `blackbody:2856`, `csv:lamp.csv`, …
    #[arg(long, value_name = "SPEC")]
    pub illuminant: String,
    /// Display profile: `srgb`, `adobe_rgb`, `display_p3`, `rec2020`, `primaries:<csv>`.
    #[arg(long, value_name = "PROFILE", default_value = "srgb")]
    pub display: String,
    /// Transfer curve override (default: the profile's).
    #[arg(long, value_name = "CURVE", default_value = "")]
    pub transfer: String,
    /// CIE observer: CIE1931_2, CIE1964_10, CIE2015_2, CIE2015_10.
    #[arg(long, value_name = "OBSERVER", default_value = "CIE1931_2")]
    pub observer: String,
    /// Gamut handling: Clip or PreserveHue.
    #[arg(long, value_name = "MODE", default_value = "Clip")]
    pub gamut: String,
    /// Chromatic adaptation to the display white: None (colorimetric), VonKries, Bradford,
    /// Cat02, Cat16.
    #[arg(long, value_name = "CAT", default_value = "None")]
    pub adaptation: String,
    /// The luminance Y that maps to display white (the graph's `display.y_white`; 100 = the
    /// perfect diffuser under the illuminant).
    #[arg(long, value_name = "Y", default_value_t = 100.0)]
    pub y_white: f64,
    /// PNG bits per channel: 8 or 16.
    #[arg(long, default_value_t = 8)]
    pub bits: u32,
    /// The PNG to write (atomically; only a regular file is replaced), or `-` for stdout (the
    /// summary line then goes to stderr).
    #[arg(short = 'o', long = "output", value_name = "PNG|-")]
    pub output: PathBuf,
}

fn parse_ident<T: serde::de::DeserializeOwned>(
    what: &str,
    v: &str,
    allowed: &str,
) -> Result<T, String> {
    ron::from_str::<T>(v.trim()).map_err(|_| format!("unknown {what} `{v}` (one of {allowed})"))
}

pub fn relight(args: &RelightArgs) -> u8 {
    let opts = (|| -> Result<RelightOptions, String> {
        Ok(RelightOptions {
            illuminant: args.illuminant.clone(),
            display: args.display.clone(),
            transfer: args.transfer.clone(),
            observer: parse_ident(
                "observer",
                &args.observer,
                "CIE1931_2, CIE1964_10, CIE2015_2, CIE2015_10",
            )?,
            gamut: parse_ident("gamut mode", &args.gamut, "Clip, PreserveHue")?,
            adaptation: parse_ident(
                "adaptation",
                &args.adaptation,
                "None, VonKries, Bradford, Cat02, Cat16",
            )?,
            // `display`'s own check (run by `relight_image`) rejects a non-positive value.
            y_white: args.y_white,
            bits: args.bits,
            ..Default::default()
        })
    })();
    let opts = match opts {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    // Relative `csv:`/`primaries:`/`lut:` paths resolve against the current folder.
    let base = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."));
    match relight_file(&args.file, &args.output, &opts, &base) {
        Ok(r) => {
            for w in &r.warnings {
                eprintln!("warning: {w}");
            }
            let line = format!(
                "relit {} ({}×{}, {} channels) under {} → {} ({} of {} pixels out of gamut)",
                args.file.display(),
                r.width,
                r.height,
                r.channels,
                args.illuminant,
                args.output.display(),
                r.out_of_gamut,
                r.width * r.height
            );
            // With `-o -` stdout is the PNG: the summary goes to stderr.
            match args.output.as_os_str() == "-" {
                true => eprintln!("{line}"),
                false => println!("{line}"),
            }
            0
        }
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                RelightError::Step(_) => 1,
                _ => 2,
            }
        }
    }
}
