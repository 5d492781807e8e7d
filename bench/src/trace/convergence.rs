//! The references of time to equal relMSE (`paired`): each renderer's own, as two independent
//! halves; ours cached by settings in `out/bench_trace/` (Mitsuba's worker caches its own).

use super::common::*;
use super::mitsuba::*;

/// The seeds of the two reference halves (the paired rounds use seeds 100, 101, …).
pub(super) const CONV_REF_SEEDS: [u64; 2] = [1000, 1001];
/// Mitsuba's `specfilm` channels: (centre, FWHM) nm of the bench's virtual camera
/// `gaussian:6:420-680:60`, each normalised to unit area.
pub(super) const CONV_BANDS: [[f64; 2]; 6] = [
    [420.0, 60.0],
    [472.0, 60.0],
    [524.0, 60.0],
    [576.0, 60.0],
    [628.0, 60.0],
    [680.0, 60.0],
];

/// Our render at `settings`, read from `out/bench_trace/` when an earlier run stored the same
/// settings (the key names every setting that changes the image, and the tracer's node
/// version), else rendered and stored: (image, mask).
pub(super) fn cached_render(
    desc: &SceneDesc,
    env: &Image,
    paint: &SampleSet,
    settings: RenderSettings,
) -> (Vec<f32>, Vec<f32>) {
    use specgraph_core::Node as _;
    let key = format!(
        "ours_v{}_{}x{}_{}spp_d{}_seed{}_n{}",
        specgraph_nodes::trace::NBandTrace::VERSION,
        settings.width,
        settings.height,
        settings.spp,
        settings.max_depth,
        settings.seed,
        env.channels()
    );
    let dir = repo().join("out/bench_trace");
    let (img_path, mask_path) = (
        dir.join(format!("{key}.f32")),
        dir.join(format!("{key}_mask.f32")),
    );
    let px = (settings.width * settings.height) as usize;
    if let (Ok(i), Ok(m)) = (read_f32(&img_path), read_f32(&mask_path)) {
        if i.len() == px * env.channels() && m.len() == px {
            return (i, m);
        }
    }
    let (r, _, _) = timed_render_with(desc, env, Some(paint), settings);
    let bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    for (p, v) in [(&img_path, &r.image), (&mask_path, &r.mask)] {
        // Written whole then renamed, so an interrupted run leaves no truncated cache file.
        let tmp = p.with_extension("tmp");
        if std::fs::write(&tmp, bytes(v)).is_err() || std::fs::rename(&tmp, p).is_err() {
            println!("(cannot cache {})", p.display());
        }
    }
    (r.image, r.mask)
}
