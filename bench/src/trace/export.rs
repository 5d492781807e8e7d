//! What the peer renderer reads: the standard knot as OBJ and environments as EXR, spectrally
//! flat or with RGB's channel order (the library writes no files; the benchmark does).

use std::path::Path;

use specgraph_core::{ChannelLayout, Image};

/// An environment whose every band is the band mean of `env` (spectrally flat, so Mitsuba's
/// sRGB → spectrum upsampling of it is exact), with `n` bands.
pub(super) fn grey_of(env: &Image, n: usize) -> Image {
    let c = env.channels();
    let data = env
        .data
        .chunks_exact(c)
        .flat_map(|p| {
            let m = p.iter().sum::<f32>() / c as f32;
            std::iter::repeat_n(m, n)
        })
        .collect();
    let names = (0..n).map(|b| format!("band{b:03}")).collect();
    Image::new(env.width, env.height, ChannelLayout::Named(names), data)
}

/// A 3-band image with its bands in reverse order: specgraph's band 0 is the short-wavelength
/// end, an RGB file's first channel is red.
pub(super) fn as_rgb(env: &Image) -> Image {
    let data = env
        .data
        .chunks_exact(3)
        .flat_map(|p| [p[2], p[1], p[0]])
        .collect();
    Image::new(env.width, env.height, env.layout.clone(), data)
}

/// Write a mesh (the standard knot: world space, with normals) as OBJ.
pub(super) fn write_mesh_obj(
    path: &Path,
    mesh: &specgraph_render::mesh::TriangleMesh,
) -> Result<(), String> {
    std::fs::write(path, mesh.to_obj()).map_err(|e| format!("{}: {e}", path.display()))
}

/// Write an environment image as a float EXR: channels `R`, `G`, `B` for 3 bands (what
/// Mitsuba 3's `envmap` reads), else `band000`, `band001`, … (zero-padded so they sort in band
/// order). Rows are written top (zenith) first, as the equirectangular convention expects.
pub(super) fn write_environment_exr(path: &Path, env: &Image) -> Result<(), String> {
    use exr::prelude as x;
    let env = env.materialize();
    let n = env.channels();
    let names: Vec<String> = if n == 3 {
        vec!["R".into(), "G".into(), "B".into()]
    } else {
        (0..n).map(|b| format!("band{b:03}")).collect()
    };
    let channels: Vec<x::AnyChannel<x::FlatSamples>> = names
        .iter()
        .enumerate()
        .map(|(c, name)| {
            let plane: Vec<f32> = env.data.iter().skip(c).step_by(n).copied().collect();
            x::AnyChannel::new(name.as_str(), x::FlatSamples::F32(plane))
        })
        .collect();
    let layer = x::Layer::new(
        (env.width, env.height),
        x::LayerAttributes::named("environment"),
        x::Encoding::FAST_LOSSLESS,
        x::AnyChannels::sort(channels.into()),
    );
    x::WritableImage::write(&x::Image::from_layer(layer))
        .to_file(path)
        .map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn environment_exr_round_trips() {
        // Written with exr, read back with exr: same size, channels and values.
        let env = super::super::common::synthetic_environment(3, 16, 8);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("env.exr");
        write_environment_exr(&p, &env).unwrap();
        let img = exr::prelude::read_all_flat_layers_from_file(&p).unwrap();
        let layer = &img.layer_data[0];
        assert_eq!(layer.size.0, 16);
        let g = layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == "G")
            .unwrap();
        for (i, v) in g.sample_data.values_as_f32().enumerate() {
            assert_eq!(v, env.data[i * 3 + 1]);
        }
    }
}
