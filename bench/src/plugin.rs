//! Plugin figure (issue: plugins): the overhead of calling a node through the plugin C ABI
//! against the same node built in, on a 1920×1080×6 image, measured in the same run.
//!
//! Both sides go through the engine's `NodeInstance::evaluate` with the same input value. The
//! built-in side is the filmic plugin's own curve (`specgraph_plugin_filmic::aces`, linked as an
//! rlib) in a typed `Node` with rows in parallel; the plugin side loads the filmic cdylib and
//! calls it through the ABI (input materialised and passed by pointer, output written into a
//! host buffer).

use std::path::PathBuf;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use specgraph_core::node::{Builtin, NodeType};
use specgraph_core::{
    ChannelLayout, EvalContext, Image, Inputs, Node, NodeError, Outputs, PortSpec, PortType,
    SpectralGrid, Value,
};

use crate::timing::{median_ms, repo};

#[derive(Default, Serialize, Deserialize)]
#[serde(default)]
struct BuiltinFilmic {
    exposure: f32,
}

impl Node for BuiltinFilmic {
    const TYPE: &'static str = "builtin_filmic";
    const VERSION: u32 = 1;
    const DOC: &'static str = "The filmic plugin's ACES curve, built in (benchmark baseline).";
    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::input("image", PortType::Image, "")]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Image, "")]
    }
    fn evaluate(&self, _ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let img = inputs.image("image")?.materialize();
        let gain = 2f32.powf(self.exposure);
        let row = img.width * img.stored_channels();
        let mut out = vec![0.0f32; img.data.len()];
        out.par_chunks_mut(row)
            .zip(img.data.par_chunks(row))
            .for_each(|(d, s)| {
                for (d, s) in d.iter_mut().zip(s) {
                    *d = specgraph_plugin_filmic::aces(s * gain);
                }
            });
        Ok(Outputs::one(
            "out",
            Value::Image(Image::new(img.width, img.height, img.layout.clone(), out)),
        ))
    }
}

pub fn run() {
    println!("== plugin ==");
    let so = repo().join(format!(
        "target/release/{}specgraph_plugin_filmic{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    ));
    if !so.exists() {
        println!("(build the plugins first: cargo build --release --workspace)");
        return;
    }
    let (w, h, c) = (1920, 1080, 6);
    let data: Vec<f32> = (0..w * h * c).map(|i| (i % 1013) as f32 * 0.004).collect();
    let layout = ChannelLayout::Named((0..c).map(|i| format!("B{i}")).collect());
    let inputs = Inputs::new().with("image", Value::Image(Image::new(w, h, layout, data)));
    let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, &PathBuf::from("."));

    let builtin = Builtin::<BuiltinFilmic>::new()
        .configure(None)
        .expect("configure built-in");
    let (types, _) = specgraph_core::plugin::load_plugin(&so).expect("plugin loads");
    let plugin = types
        .iter()
        .find(|t| t.descriptor().type_name == "filmic_tone")
        .expect("filmic_tone")
        .configure(Some("(exposure: 0.0, curve: Aces)"))
        .expect("configure plugin");

    // Same numbers from both: the plugin computes the same curve.
    let a = builtin.evaluate(&ctx, &inputs).expect("built-in runs");
    let b = plugin.evaluate(&ctx, &inputs).expect("plugin runs");
    match (a.map.get("out"), b.map.get("out")) {
        (Some(Value::Image(x)), Some(Value::Image(y))) => assert_eq!(x.data, y.data),
        _ => panic!("both produce an image"),
    }
    let t_builtin = median_ms(9, || builtin.evaluate(&ctx, &inputs).expect("runs"));
    let t_plugin = median_ms(9, || plugin.evaluate(&ctx, &inputs).expect("runs"));
    println!(
        "filmic_tone on 1920×1080×6: plugin (C ABI) {t_plugin:.2} ms, same node built in {t_builtin:.2} ms, ratio {:.2}",
        t_plugin / t_builtin
    );
}
