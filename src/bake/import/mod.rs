//! Importers: OBJ, glTF/GLB and OpenStreetMap `.osm.pbf`, with labels from names.

pub mod dem;
pub mod gltf;
pub mod obj;
pub mod osm;

use super::TriangleSoup;
use crate::bake::BakeError;
use crate::scene::LabelId;
use std::path::Path;

/// How imported geometry gets its labels.
///
/// A name (material first, then mesh/object/node) is matched against the rules in order: the
/// first rule whose pattern occurs in the name (case-insensitive) wins; then a label whose own
/// name occurs in it ("Lake_Water" → water); then `default`. With `single` set, every triangle
/// of the file gets that label.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LabelRules {
    /// `(pattern, label)` pairs, tried in order.
    pub rules: Vec<(String, String)>,
    /// Label for names that match nothing (`ground` if `None`).
    pub default: Option<String>,
    /// One label for the whole file.
    pub single: Option<String>,
}

impl LabelRules {
    /// Parses a mapping file: one `pattern = label` per line, `#` comments, and optionally
    /// `* = label` for the default.
    pub fn parse(text: &str) -> Result<LabelRules, BakeError> {
        let mut r = LabelRules::default();
        for (n, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let Some((p, l)) = line.split_once('=') else {
                return Err(BakeError::Invalid(format!(
                    "label map line {}: expected `pattern = label`",
                    n + 1
                )));
            };
            let (p, l) = (p.trim(), l.trim());
            crate::scene::labels::check_name(l)
                .map_err(|e| BakeError::Invalid(format!("label map line {}: {e}", n + 1)))?;
            if p == "*" {
                r.default = Some(l.to_string());
            } else if p.is_empty() {
                return Err(BakeError::Invalid(format!(
                    "label map line {}: empty pattern",
                    n + 1
                )));
            } else {
                r.rules.push((p.to_ascii_lowercase(), l.to_string()));
            }
        }
        Ok(r)
    }
    /// Reads and parses a mapping file.
    pub fn load(path: &Path) -> Result<LabelRules, BakeError> {
        let text = std::fs::read_to_string(path).map_err(|e| BakeError::Io {
            op: "reading",
            path: path.to_path_buf(),
            source: e,
        })?;
        Self::parse(&text)
    }
    /// Label id for the given names (most specific first), added to `soup`'s label set.
    pub fn resolve(&self, soup: &mut TriangleSoup, names: &[&str]) -> Result<LabelId, BakeError> {
        if let Some(s) = &self.single {
            return soup.label(s);
        }
        let lower: Vec<String> = names.iter().map(|n| n.to_ascii_lowercase()).collect();
        for n in &lower {
            if let Some((_, l)) = self.rules.iter().find(|(p, _)| n.contains(p.as_str())) {
                return soup.label(l);
            }
        }
        for n in &lower {
            let hit = soup
                .label_set
                .names()
                .iter()
                .position(|l| n.contains(l.as_str()));
            if let Some(i) = hit {
                return Ok(i as LabelId);
            }
        }
        soup.label(self.default.as_deref().unwrap_or("ground"))
    }
}

/// Runs an importer, turning a panic inside a third-party parser into an error: a corrupt
/// file must never take the host down.
pub(crate) fn guarded<T>(
    what: &str,
    f: impl FnOnce() -> Result<T, BakeError>,
) -> Result<T, BakeError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(_) => Err(BakeError::Malformed(format!(
            "{what}: the parser failed on this input"
        ))),
    }
}

/// Checks that `path` can be opened, so a missing file reads as an I/O error, not as a
/// malformed one.
pub(crate) fn readable(path: &Path) -> Result<(), BakeError> {
    std::fs::File::open(path)
        .map(drop)
        .map_err(|e| BakeError::Io {
            op: "reading",
            path: path.to_path_buf(),
            source: e,
        })
}

/// Imports a mesh file by extension: `.obj`, `.gltf`, `.glb`.
pub fn import_mesh(path: &Path, rules: &LabelRules) -> Result<TriangleSoup, BakeError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "obj" => obj::import_obj(path, rules),
        "gltf" | "glb" => gltf::import_gltf(path, rules),
        _ => Err(BakeError::Invalid(format!(
            "{}: unknown mesh format (expected .obj, .gltf or .glb)",
            path.display()
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_file_is_an_io_error_naming_it() {
        for p in ["/nonexistent/site.obj", "/nonexistent/site.glb"] {
            let e = import_mesh(Path::new(p), &LabelRules::default()).unwrap_err();
            assert!(matches!(e, BakeError::Io { .. }), "{e}");
            assert!(e.to_string().contains(p), "{e}");
        }
        let e = osm::import_osm(Path::new("/nonexistent/x.osm.pbf")).unwrap_err();
        assert!(matches!(e, BakeError::Io { .. }), "{e}");
    }

    #[test]
    fn rules_match_in_order_then_builtin_names_then_default() {
        let r = LabelRules::parse("# campus\nlake = water\nhall=building\n* = grass\n").unwrap();
        let mut s = TriangleSoup::new();
        assert_eq!(
            r.resolve(&mut s, &["LakeSurface"]).unwrap(),
            s.builtin("water")
        );
        assert_eq!(
            r.resolve(&mut s, &["Main_Hall_01"]).unwrap(),
            s.builtin("building")
        );
        assert_eq!(
            r.resolve(&mut s, &["big_rock_3"]).unwrap(),
            s.builtin("rock")
        );
        assert_eq!(r.resolve(&mut s, &["mystery"]).unwrap(), s.builtin("grass"));
        assert!(LabelRules::parse("no equals here").is_err());
        let single = LabelRules {
            single: Some("bench".into()),
            ..Default::default()
        };
        let id = single.resolve(&mut s, &["lake"]).unwrap();
        assert_eq!(s.label_set.name(id), Some("bench"));
    }
}
