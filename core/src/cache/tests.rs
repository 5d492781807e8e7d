//! Outputs, results and layers: lazy decoding, entries, read-through and verification.

use super::disk::DiskCache;
use std::sync::Arc;

use super::*;
use crate::value::Value;
use crate::value::{ChannelLayout, Image, LinearMap};

fn named(n: usize) -> ChannelLayout {
    ChannelLayout::Named((0..n).map(|i| format!("c{i}")).collect())
}

/// A 6-channel image of `px` pixels (24·px bytes), its values made from `seed`.
fn image(px: usize, seed: u32) -> Image {
    let data = (0..px * 6)
        .map(|i| ((i as u32).wrapping_mul(2654435761) ^ seed) as f32 * 1e-9)
        .collect();
    Image::new(px, 1, named(6), data)
}

fn result_of(values: Vec<(&str, Value)>) -> NodeResult {
    let mut r = NodeResult::default();
    for (port, v) in values {
        r.outputs
            .insert(port.into(), Output::of(Arc::new(v)).unwrap());
    }
    r
}

fn files(dir: &std::path::Path, ext: &str) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(files(&p, ext));
        } else if p.extension().is_some_and(|x| x == ext) {
            out.push(p);
        }
    }
    out
}

fn disk_layers(dir: &std::path::Path) -> Layers {
    Layers::new(vec![Box::new(DiskCache::open(dir).unwrap())])
}

#[test]
fn deferred_outputs_share_one_blob_and_their_entries_hold_only_the_map() {
    let dir = tempfile::tempdir().unwrap();
    let layers = disk_layers(dir.path());
    let base = image(20_000, 1); // 480 000 bytes of pixels
    let map = LinearMap {
        input: named(6),
        output: named(3),
        data: (0..18).map(f64::from).collect(),
    };
    let chain = [
        base.clone(),
        base.then_linear(&map),
        base.then_linear(&map).then_linear(&LinearMap {
            input: named(3),
            output: named(3),
            data: vec![2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 2.0],
        }),
    ];
    let mut w = Vec::new();
    for (i, img) in chain.iter().enumerate() {
        let r = result_of(vec![("image", Value::Image(img.clone()))]);
        let key = Hash::of(&[i as u8]);
        let (entry, blobs) = r.to_entry(&key).unwrap();
        assert_eq!(blobs.len(), 1);
        // The pending map and the header, never the pixels.
        assert!(entry.len() < 2000, "entry {i}: {} bytes", entry.len());
        layers.put(&key, &entry, &blobs, &mut w);
    }
    assert!(w.is_empty(), "{w:?}");
    let blobs = files(dir.path(), "blob");
    assert_eq!(blobs.len(), 1, "one blob for the three outputs");
    assert_eq!(std::fs::metadata(&blobs[0]).unwrap().len(), 480_000);
    // Read back, by a fresh store: each value decodes to what was stored.
    let layers = disk_layers(dir.path());
    let mut decoded = Vec::new();
    for (i, img) in chain.iter().enumerate() {
        let hit = layers.get(&Hash::of(&[i as u8]), &mut w).unwrap();
        let out = &hit.result.outputs["image"];
        assert!(!out.is_decoded(), "lazy");
        let v = out.value().unwrap().clone();
        assert_eq!(*v, Value::Image(img.clone()));
        decoded.push(v);
    }
    // One buffer in memory for the three decoded outputs.
    let data = |v: &Value| match v {
        Value::Image(i) => i.data.clone(),
        _ => unreachable!(),
    };
    assert!(Arc::ptr_eq(&data(&decoded[0]), &data(&decoded[2])));
    assert!(w.is_empty(), "{w:?}");
}

#[test]
fn an_entry_whose_blob_is_missing_is_a_reported_deleted_miss() {
    let dir = tempfile::tempdir().unwrap();
    let layers = disk_layers(dir.path());
    let r = result_of(vec![("image", Value::Image(image(10_000, 2)))]);
    let key = Hash::of(b"k");
    let (entry, blobs) = r.to_entry(&key).unwrap();
    let mut w = Vec::new();
    layers.put(&key, &entry, &blobs, &mut w);
    for b in files(dir.path(), "blob") {
        std::fs::remove_file(b).unwrap();
    }
    assert!(layers.get(&key, &mut w).is_none());
    assert!(
        w[0].contains("is missing") && w[0].contains("deleted"),
        "{w:?}"
    );
    assert!(
        files(dir.path(), "entry").is_empty(),
        "the entry is deleted"
    );
    // Recomputed and written again: whole.
    layers.put(&key, &entry, &blobs, &mut w);
    assert!(layers.get(&key, &mut w).is_some());
    assert_eq!(w.len(), 1, "{w:?}");
}

#[test]
fn a_corrupt_blob_is_refused_when_decoded_and_deleted() {
    let dir = tempfile::tempdir().unwrap();
    let layers = disk_layers(dir.path());
    let img = image(10_000, 3);
    let r = result_of(vec![("image", Value::Image(img))]);
    let key = Hash::of(b"corrupt");
    let (entry, blobs) = r.to_entry(&key).unwrap();
    drop(r);
    let mut w = Vec::new();
    layers.put(&key, &entry, &blobs, &mut w);
    drop(blobs);
    let blob = files(dir.path(), "blob").remove(0);
    let mut b = std::fs::read(&blob).unwrap();
    b[1000] ^= 1;
    std::fs::write(&blob, &b).unwrap();
    let hit = layers.get(&key, &mut w).unwrap();
    let e = hit.result.outputs["image"].value().unwrap_err();
    assert!(e.contains("corrupt cache blob"), "{e}");
    assert!(!blob.exists(), "the corrupt blob is deleted");
    // Its entry is now a miss (its blob is gone), so the scheduler recomputes it.
    assert!(layers.get(&key, &mut w).is_none());
}

#[test]
fn eviction_never_leaves_an_entry_whose_blob_is_gone() {
    let dir = tempfile::tempdir().unwrap();
    // Room for about three images: every put after that evicts.
    let cap = 3 * 240_000 + 50_000;
    let layers = Layers::new(vec![Box::new(
        DiskCache::open_with_cap(dir.path(), cap).unwrap(),
    )]);
    let map = LinearMap {
        input: named(6),
        output: named(1),
        data: vec![1.0; 6],
    };
    let mut w = Vec::new();
    let mut keys = Vec::new();
    for i in 0..12u32 {
        // Each image, and a deferred output of it (the same blob), as Step B writes them.
        let img = image(10_000, i);
        for (j, v) in [img.clone(), img.then_linear(&map)].into_iter().enumerate() {
            let key = Hash::of(&[i as u8, j as u8]);
            let r = result_of(vec![("image", Value::Image(v))]);
            let (entry, blobs) = r.to_entry(&key).unwrap();
            layers.put(&key, &entry, &blobs, &mut w);
            keys.push(key);
        }
        // Re-read an old one now and then: its blob becomes recent with it.
        if i % 3 == 2 {
            let _ = layers.get(&keys[keys.len() / 2], &mut w);
        }
        // Every entry left refers only to blobs that are there.
        let check = disk_layers(dir.path());
        for e in files(dir.path(), "entry") {
            let name = e.file_stem().unwrap().to_str().unwrap().to_string();
            let key = Hash::from_hex(&name).unwrap();
            let bytes = std::fs::read(&e).unwrap();
            let parsed = entry::parse(bytes, &key).unwrap();
            for b in parsed.blobs() {
                assert!(
                    check.stores()[0].touch_blob(&b.hash).unwrap(),
                    "after image {i}: entry {name} lost its blob"
                );
            }
        }
    }
    assert!(w.is_empty(), "{w:?}");
    let s = layers.stores()[0].stats().unwrap();
    assert!(s.bytes <= cap, "{} > {cap}", s.bytes);
    assert!(s.blobs >= 1 && s.entries >= 2, "{s:?}");
}
