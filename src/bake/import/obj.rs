//! Wavefront OBJ import (tobj). Units are taken as metres, +Y up.

use super::{LabelRules, guarded};
use crate::bake::BakeError;
use crate::bake::TriangleSoup;
use crate::bake::soup::MAX_TRIANGLES;
use glam::Vec3;
use std::path::Path;

fn options() -> tobj::LoadOptions {
    tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    }
}

fn convert(
    models: Vec<tobj::Model>,
    materials: &[tobj::Material],
    rules: &LabelRules,
) -> Result<TriangleSoup, BakeError> {
    let mut soup = TriangleSoup::new();
    let total: usize = models.iter().map(|m| m.mesh.indices.len() / 3).sum();
    if total > MAX_TRIANGLES {
        return Err(BakeError::Limit {
            what: "triangle count",
            value: total as u64,
            max: MAX_TRIANGLES as u64,
        });
    }
    for m in models {
        let mat = m
            .mesh
            .material_id
            .and_then(|i| materials.get(i))
            .map(|x| x.name.as_str())
            .unwrap_or("");
        let label = rules.resolve(&mut soup, &[mat, &m.name])?;
        let p = &m.mesh.positions;
        if p.len() % 3 != 0 {
            return Err(BakeError::Malformed(format!(
                "OBJ object {:?}: positions not in triples",
                m.name
            )));
        }
        let base = soup.vertices.len() as u32;
        let nv = (p.len() / 3) as u32;
        soup.vertices
            .extend(p.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])));
        for t in m.mesh.indices.chunks_exact(3) {
            if t.iter().any(|&i| i >= nv) {
                return Err(BakeError::Malformed(format!(
                    "OBJ object {:?}: face index out of range",
                    m.name
                )));
            }
            soup.tri(base + t[0], base + t[1], base + t[2], label);
        }
    }
    soup.validate()?;
    Ok(soup)
}

/// Imports an OBJ file and its `.mtl` materials (a missing `.mtl` only loses material names).
pub fn import_obj(path: &Path, rules: &LabelRules) -> Result<TriangleSoup, BakeError> {
    super::readable(path)?;
    guarded("OBJ", || {
        let (models, mats) = tobj::load_obj(path, &options())
            .map_err(|e| BakeError::Malformed(format!("{}: {e}", path.display())))?;
        let mats = mats.unwrap_or_default();
        convert(models, &mats, rules)
    })
}

/// Imports OBJ text from memory (materials are not resolved; object names still label).
pub fn import_obj_bytes(bytes: &[u8], rules: &LabelRules) -> Result<TriangleSoup, BakeError> {
    guarded("OBJ", || {
        let mut r = std::io::BufReader::new(bytes);
        let (models, _) =
            tobj::load_obj_buf(&mut r, &options(), |_| Err(tobj::LoadError::OpenFileFailed))
                .map_err(|e| BakeError::Malformed(format!("OBJ: {e}")))?;
        convert(models, &[], rules)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_OBJECTS: &str = "o LakeWater\nv 0 0 0\nv 4 0 0\nv 0 0 4\nf 1 2 3\n\
                               o Hall\nv 0 0 0\nv 0 5 0\nv 1 5 0\nv 1 0 0\nf 4 5 6 7\n";

    #[test]
    fn obj_objects_get_labels_from_their_names_and_quads_are_triangulated() {
        let s = import_obj_bytes(
            TWO_OBJECTS.as_bytes(),
            &LabelRules::parse("hall = building").unwrap(),
        )
        .unwrap();
        assert_eq!(s.triangles.len(), 3);
        assert_eq!(s.labels[0], s.builtin("water"));
        assert_eq!(&s.labels[1..], &[s.builtin("building"); 2]);
    }

    #[test]
    fn obj_with_out_of_range_face_is_an_error() {
        let r = import_obj_bytes(b"v 0 0 0\nf 1 2 3\n", &LabelRules::default());
        assert!(r.is_err());
    }
}
