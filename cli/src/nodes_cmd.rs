//! `specgraph nodes [--json]`: every node type with its ports, params and doc.

use std::path::PathBuf;

use specgraph_core::node::NodeOrigin;

pub fn nodes(json: bool, plugins: &[PathBuf]) -> u8 {
    let reg = match crate::run_steps::registry(plugins) {
        Ok(r) => r,
        Err(c) => return c,
    };
    let descs: Vec<_> = reg.iter().map(|t| t.descriptor().clone()).collect();
    if json {
        match serde_json::to_string_pretty(&descs) {
            Ok(s) => println!("{s}"),
            Err(e) => {
                eprintln!("error: {e}");
                return 1;
            }
        }
        return 0;
    }
    for d in descs {
        let origin = match &d.origin {
            NodeOrigin::Builtin => String::new(),
            NodeOrigin::Plugin {
                plugin, version, ..
            } => format!("  [plugin {plugin} {version}]"),
        };
        let sink = if d.sink { "  [sink]" } else { "" };
        println!("{} (v{}){sink}{origin}", d.type_name, d.version);
        for line in d.doc.lines() {
            println!("    {line}");
        }
        for p in &d.inputs {
            let req = match (p.many, p.required) {
                (true, _) => ", list",
                (false, true) => "",
                (false, false) => ", optional",
            };
            println!("    in  {}: {}{req} — {}", p.name, p.ty, p.doc);
        }
        for p in &d.outputs {
            let follows = p
                .follows
                .as_ref()
                .map(|i| format!(", the kind of `{i}`"))
                .unwrap_or_default();
            println!("    out {}: {}{follows} — {}", p.name, p.ty, p.doc);
        }
        println!("    params: {}", d.default_params);
        println!();
    }
    0
}
