//! A relightable EXR in, a PNG out, written atomically.

use std::io::Write;
use std::path::Path;

use specgraph_formats::png::png_bytes;
use specgraph_spectra::display::deferred::DisplayEncoding;

use super::step_b::{reconstruction, relight_image};
use super::{RelightError, RelightOptions, RelightReport};

/// Relight `input` (an EXR) and write the PNG `output` atomically: on any error nothing is
/// written (an existing `output` is left as it was). `output` `-` is standard output (the PNG
/// written there whole, once it is encoded).
pub fn relight_file(
    input: &Path,
    output: &Path,
    opts: &RelightOptions,
    base_dir: &Path,
) -> Result<RelightReport, RelightError> {
    let out_err = |m: String| RelightError::Output {
        file: output.to_path_buf(),
        message: m,
    };
    let to_stdout = output.as_os_str() == "-";
    match output.extension().and_then(|e| e.to_str()) {
        _ if to_stdout => {}
        Some(e) if e.eq_ignore_ascii_case("png") => {}
        _ => return Err(out_err("the output must be a `.png` file".into())),
    }
    if !matches!(opts.bits, 0 | 8 | 16) {
        return Err(out_err(format!(
            "PNG bits must be 8 or 16, not {}",
            opts.bits
        )));
    }
    let in_err = |m: String| RelightError::Input {
        file: input.to_path_buf(),
        message: m,
    };
    // `exr::read`'s message already names what is wrong; the file is `input`.
    let image = specgraph_formats::exr::read(input).map_err(|e| in_err(e.message))?;
    reconstruction(&image).map_err(in_err)?;
    let (deferred, warnings) = relight_image(&image, opts, base_dir)?;
    let enc = DisplayEncoding::of(&deferred)
        .map_err(|e| RelightError::Step(e.to_string()))?
        .ok_or_else(|| RelightError::Step("display did not defer its encoding".into()))?;
    let (bytes, oog) = png_bytes(&deferred, &enc, opts.bits).map_err(|e| out_err(e.to_string()))?;
    let record = if to_stdout {
        let mut out = std::io::stdout().lock();
        out.write_all(&bytes)
            .and_then(|()| out.flush())
            .map_err(|e| out_err(format!("cannot write to stdout: {e}")))?;
        None
    } else {
        Some(crate::io::write_atomic(output, &bytes).map_err(|e| out_err(e.to_string()))?)
    };
    Ok(RelightReport {
        width: image.width,
        height: image.height,
        channels: image.stored_channels(),
        out_of_gamut: oog,
        warnings,
        file: record,
    })
}
