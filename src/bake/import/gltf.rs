//! glTF 2.0 / GLB import (gltf crate): metres, +Y up, right-handed, as the format defines.

use super::{LabelRules, guarded};
use crate::bake::BakeError;
use crate::bake::TriangleSoup;
use crate::bake::soup::MAX_TRIANGLES;
use glam::{Mat4, Vec3};
use std::path::Path;

fn err(e: impl std::fmt::Display) -> BakeError {
    BakeError::Malformed(format!("glTF: {e}"))
}

/// Rejects GLB headers whose declared length is shorter than the header itself (the gltf crate
/// would underflow on them).
fn check_glb_header(bytes: &[u8]) -> Result<(), BakeError> {
    if bytes.starts_with(b"glTF") {
        if bytes.len() < 12 {
            return Err(err("GLB header truncated"));
        }
        let len = u32::from_le_bytes(bytes[8..12].try_into().expect("4")) as usize;
        if len < 12 || len > bytes.len() {
            return Err(err(format!(
                "GLB declares {len} bytes, file has {}",
                bytes.len()
            )));
        }
    }
    Ok(())
}

/// Parses and validates a glTF document. The gltf crate's own validation indexes accessors
/// named by mesh primitives without a bounds check (a panic on a lying file, found by the
/// fuzzer: `fuzz/artifacts`, regression test `primitive_naming_a_missing_accessor_is_an_error`),
/// so those indices are checked first.
fn parse(bytes: &[u8]) -> Result<(gltf::Document, Option<Vec<u8>>), BakeError> {
    check_glb_header(bytes)?;
    let g = gltf::Gltf::from_slice_without_validation(bytes).map_err(err)?;
    let root = g.document.as_json();
    let n = root.accessors.len();
    for (mi, m) in root.meshes.iter().enumerate() {
        for p in &m.primitives {
            let bad = p
                .attributes
                .values()
                .map(|a| a.value())
                .chain(p.indices.iter().map(|i| i.value()))
                .find(|&a| a >= n);
            if let Some(a) = bad {
                return Err(err(format!("mesh {mi} refers to accessor {a} of {n}")));
            }
        }
    }
    let blob = g.blob;
    let doc = gltf::Document::from_json(g.document.into_json()).map_err(err)?;
    Ok((doc, blob))
}

fn convert(
    doc: &gltf::Document,
    buffers: &[gltf::buffer::Data],
    rules: &LabelRules,
) -> Result<TriangleSoup, BakeError> {
    let mut soup = TriangleSoup::new();
    let scene = doc.default_scene().or_else(|| doc.scenes().next());
    let roots: Vec<gltf::Node> = match &scene {
        Some(s) => s.nodes().collect(),
        None => doc.nodes().collect(),
    };
    // Depth-first with an explicit stack; depth bounded to survive cyclic or absurd files.
    let mut stack: Vec<(gltf::Node, Mat4, usize)> =
        roots.into_iter().map(|n| (n, Mat4::IDENTITY, 0)).collect();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > 64 {
            return Err(err("node hierarchy deeper than 64"));
        }
        let m = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                if prim.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                let mat = prim.material().name().unwrap_or("").to_string();
                let label = rules.resolve(
                    &mut soup,
                    &[&mat, mesh.name().unwrap_or(""), node.name().unwrap_or("")],
                )?;
                let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
                let Some(pos) = reader.read_positions() else {
                    continue;
                };
                let base = soup.vertices.len() as u32;
                soup.vertices
                    .extend(pos.map(|p| m.transform_point3(Vec3::from(p))));
                let nv = soup.vertices.len() as u32 - base;
                let idx: Vec<u32> = match reader.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..nv).collect(),
                };
                if soup.triangles.len() + idx.len() / 3 > MAX_TRIANGLES {
                    return Err(BakeError::Limit {
                        what: "triangle count",
                        value: (soup.triangles.len() + idx.len() / 3) as u64,
                        max: MAX_TRIANGLES as u64,
                    });
                }
                for t in idx.chunks_exact(3) {
                    if t.iter().any(|&i| i >= nv) {
                        return Err(err("index out of range"));
                    }
                    soup.tri(base + t[0], base + t[1], base + t[2], label);
                }
            }
        }
        for c in node.children() {
            stack.push((c, m, depth + 1));
        }
    }
    soup.validate()?;
    Ok(soup)
}

/// Refuses relative buffer URIs whose percent-escapes do not decode to UTF-8: the gltf crate
/// unwraps that decoding, and a panic is no answer even where it is caught.
fn check_buffer_uris(doc: &gltf::Document) -> Result<(), BakeError> {
    for b in doc.buffers() {
        let gltf::buffer::Source::Uri(uri) = b.source() else {
            continue;
        };
        if uri.contains(':') {
            continue; // a scheme (data:, file:): the crate does not percent-decode these
        }
        let (mut bytes, mut rest) = (Vec::with_capacity(uri.len()), uri.as_bytes());
        while let Some((&c, tail)) = rest.split_first() {
            let hex = |d: u8| (d as char).to_digit(16);
            match (c, tail) {
                (b'%', [h, l, more @ ..]) if hex(*h).is_some() && hex(*l).is_some() => {
                    bytes.push((hex(*h).unwrap_or(0) * 16 + hex(*l).unwrap_or(0)) as u8);
                    rest = more;
                }
                _ => {
                    bytes.push(c);
                    rest = tail;
                }
            }
        }
        if String::from_utf8(bytes).is_err() {
            return Err(err(format!(
                "buffer {}: URI {uri:?} does not decode to UTF-8",
                b.index()
            )));
        }
    }
    Ok(())
}

/// Imports a `.gltf` (with external or embedded buffers) or `.glb` file.
pub fn import_gltf(path: &Path, rules: &LabelRules) -> Result<TriangleSoup, BakeError> {
    let bytes = std::fs::read(path).map_err(|e| BakeError::Io {
        op: "reading",
        path: path.to_path_buf(),
        source: e,
    })?;
    guarded("glTF", || {
        let (doc, blob) = parse(&bytes)?;
        check_buffer_uris(&doc)?;
        let buffers = gltf::import_buffers(&doc, path.parent(), blob).map_err(err)?;
        convert(&doc, &buffers, rules)
    })
}

/// Imports a GLB (or a `.gltf` with only embedded buffers) from memory.
pub fn import_gltf_bytes(bytes: &[u8], rules: &LabelRules) -> Result<TriangleSoup, BakeError> {
    guarded("glTF", || {
        let (doc, blob) = parse(bytes)?;
        check_buffer_uris(&doc)?;
        let buffers = gltf::import_buffers(&doc, None, blob).map_err(err)?;
        convert(&doc, &buffers, rules)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-triangle glTF with an embedded buffer and a translated node named "pond".
    fn pond_gltf() -> String {
        let mut buf = Vec::new();
        for v in [0.0f32, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 2.0] {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        let b64 = base64_encode(&buf);
        format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
            "nodes":[{{"name":"pond","mesh":0,"translation":[10,1,0]}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[2,0,2]}}],
            "bufferViews":[{{"buffer":0,"byteLength":36}}],
            "buffers":[{{"byteLength":36,"uri":"data:application/octet-stream;base64,{b64}"}}]}}"#
        )
    }

    fn base64_encode(b: &[u8]) -> String {
        const T: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut s = String::new();
        for c in b.chunks(3) {
            let n = (u32::from(c[0]) << 16)
                | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
                | u32::from(*c.get(2).unwrap_or(&0));
            for k in 0..4 {
                if k <= c.len() {
                    s.push(T[((n >> (18 - 6 * k)) & 63) as usize] as char);
                } else {
                    s.push('=');
                }
            }
        }
        s
    }

    #[test]
    fn gltf_node_transform_and_name_label_apply() {
        let s = import_gltf_bytes(
            pond_gltf().as_bytes(),
            &LabelRules::parse("pond = water").unwrap(),
        )
        .unwrap();
        assert_eq!(s.triangles.len(), 1);
        assert_eq!(s.labels[0], s.builtin("water"));
        assert_eq!(s.vertices[1], Vec3::new(12.0, 1.0, 0.0));
    }

    #[test]
    fn primitive_naming_a_missing_accessor_is_an_error() {
        // The fuzzer's first find: POSITION refers to accessor 5 of 1.
        let g = pond_gltf().replace(r#""POSITION":0"#, r#""POSITION":5"#);
        let e = import_gltf_bytes(g.as_bytes(), &LabelRules::default()).unwrap_err();
        assert!(e.to_string().contains("accessor 5 of 1"), "{e}");
    }

    #[test]
    fn a_buffer_uri_with_non_utf8_percent_escapes_is_an_error_not_a_panic() {
        // Found by fuzzing (fuzz/artifacts/gltf): "%AA" decodes to a lone 0xAA byte.
        let g = pond_gltf().replace("data:application/octet-stream;base64,", "bad%AAname");
        let e = import_gltf_bytes(g.as_bytes(), &LabelRules::default()).unwrap_err();
        assert!(e.to_string().contains("UTF-8"), "{e}");
        // Valid escapes still pass through to the crate (which then looks for the file).
        let ok = pond_gltf().replace("data:application/octet-stream;base64,", "caf%C3%A9");
        let e = import_gltf_bytes(ok.as_bytes(), &LabelRules::default()).unwrap_err();
        assert!(!e.to_string().contains("UTF-8"), "{e}");
    }

    #[test]
    fn glb_with_lying_length_is_an_error_not_a_panic() {
        let mut b = b"glTF".to_vec();
        b.extend_from_slice(&2u32.to_le_bytes());
        b.extend_from_slice(&4u32.to_le_bytes());
        assert!(import_gltf_bytes(&b, &LabelRules::default()).is_err());
    }
}
