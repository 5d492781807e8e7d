//! Running Mitsuba 3 (`bench/mitsuba_trace.py`) and reading what it wrote.

use super::common::*;

/// What `mitsuba_trace.py` reported, or why it could not run.
pub(super) struct Peer {
    pub(super) json: serde_json::Value,
}

impl Peer {
    pub(super) fn variant(&self, v: &str) -> Option<&serde_json::Value> {
        self.json.get("variants")?.get(v)
    }
    pub(super) fn num(&self, v: &str, key: &str) -> Option<f64> {
        self.variant(v)?.get(key)?.as_f64()
    }
}

pub(super) fn run_mitsuba(config: &Path) -> Result<Peer, String> {
    let script = repo().join("bench/mitsuba_trace.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(config)
        .stderr(std::process::Stdio::inherit())
        .output()
        .map_err(|e| format!("cannot run python3 {}: {e}", script.display()))?;
    if !out.status.success() {
        return Err(format!(
            "{} exited with {} (see its message above)",
            script.display(),
            out.status
        ));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or_default();
    serde_json::from_str(last)
        .map(|json| Peer { json })
        .map_err(|e| format!("unreadable output from the script ({e}): {last}"))
}

/// Mean over pixels with `mask == 1` (and, separately, `mask == 0`) of the channel mean.
pub(super) fn masked_means(data: &[f32], channels: usize, mask: &[f32]) -> (f64, f64, usize) {
    let (mut obj, mut bg, mut no, mut nb) = (0.0f64, 0.0f64, 0usize, 0usize);
    for (p, m) in data.chunks_exact(channels).zip(mask) {
        let v = p.iter().map(|&x| x as f64).sum::<f64>() / channels as f64;
        if *m == 1.0 {
            obj += v;
            no += 1;
        } else if *m == 0.0 {
            bg += v;
            nb += 1;
        }
    }
    (obj / no.max(1) as f64, bg / nb.max(1) as f64, no)
}

pub(super) fn read_f32(path: &Path) -> Result<Vec<f32>, String> {
    let b = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(b.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}
