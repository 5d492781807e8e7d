//! Colorimetry: observers (CMFs), tristimulus integration, CIELAB, and the `to_xyz` node.

pub mod lab;
pub mod observer;
pub mod xyz;

pub mod to_xyz;
