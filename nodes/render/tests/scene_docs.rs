//! docs/scene.md, read at compile time so the examples cannot drift: every ```ron block
//! parses, passes the load-time checks and renders (8×4 N = 3 env, 1 spp) with objects in
//! view (mask coverage > 0), its meshes and named samples supplied here.

mod common;

use common::{try_render_in, Env, Mats, Run};
use specgraph_render::scene::SceneSource;

#[test]
fn every_example_of_docs_scene_md_renders() {
    let doc = include_str!("../../../docs/scene.md");
    let blocks: Vec<&str> = doc
        .split("```ron\n")
        .skip(1)
        .filter_map(|b| b.split("```").next())
        .collect();
    assert!(blocks.len() >= 8, "{} examples", blocks.len());
    let dir = tempfile::tempdir().unwrap();
    let tetra = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
    std::fs::write(dir.path().join("car.obj"), tetra).unwrap();
    std::fs::write(
        dir.path().join("car.ply"),
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
         property float z\nelement face 4\nproperty list uchar int vertex_indices\n\
         end_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n",
    )
    .unwrap();
    let env = Env {
        width: 8,
        height: 4,
        bands: 3,
        data: vec![0.5; 8 * 4 * 3],
    };
    for block in blocks {
        let desc = match ron::from_str(block) {
            Ok(SceneSource::Inline(d)) => *d,
            Ok(SceneSource::File(p)) => panic!("{block}\nnames a scene file {p}"),
            Err(e) => panic!("{block}\n{e}"),
        };
        if let Err(e) = desc.check() {
            panic!("{block}\n{e}");
        }
        let names: Vec<String> = block
            .split("Sample(\"")
            .skip(1)
            .filter_map(|s| s.split('"').next().map(str::to_string))
            .collect();
        let mats = Mats {
            values: vec![0.4; names.len() * 3],
            names,
            bands: 3,
        };
        let mats = (!mats.names.is_empty()).then_some(&mats);
        let r = match try_render_in(dir.path(), &desc, &env, mats, None, Run::new(16, 12, 1, 2)) {
            Ok(r) => r,
            Err(e) => panic!("{block}\n{e}"),
        };
        assert!(r.mask.iter().any(|&m| m > 0.0), "nothing in view:\n{block}");
    }
}
