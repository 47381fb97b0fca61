//! OpenStreetMap `.osm.pbf` import (osmpbf): buildings extruded from their footprints, trees,
//! water, lawns and roads on a flat ground at y = 0.
//!
//! Coordinates are projected to local metres around the centre of the imported features
//! (equirectangular; ample for the few kilometres a scene spans): +x east, −z north, +y up.
//! OpenStreetMap data is © OpenStreetMap contributors, ODbL: credit it wherever it is shown.

use super::guarded;
use crate::bake::BakeError;
use crate::bake::TriangleSoup;
use crate::bake::soup::MAX_TRIANGLES;
use crate::scene::LabelId;
use glam::{DVec2, Vec2, Vec3};
use osmpbf::{Element, ElementReader, RelMemberType};
use std::collections::HashMap;
use std::path::Path;

/// Height of a building with neither `height` nor `building:levels`, metres.
pub const DEFAULT_BUILDING_HEIGHT: f32 = 9.0;
/// Height per `building:levels`, metres.
pub const LEVEL_HEIGHT: f32 = 3.0;
/// Height of a tree without a `height` tag, metres.
pub const DEFAULT_TREE_HEIGHT: f32 = 8.0;
const EARTH_RADIUS: f64 = 6_371_008.8;

/// What an import found, for reports and tests.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OsmStats {
    /// Buildings extruded, with footprint (local x/z ring) and height.
    pub buildings: Vec<(Vec<Vec2>, f32)>,
    /// Tree positions (x, z) and heights.
    pub trees: Vec<(Vec2, f32)>,
    /// Water polygons.
    pub water: Vec<Vec<Vec2>>,
    /// Lawn/park polygons.
    pub grass: Vec<Vec<Vec2>>,
    /// Road polylines drawn.
    pub roads: usize,
    /// Streams, rivers and canals drawn as water strips.
    pub streams: usize,
    /// Woodland polygons (filled with trees, which are counted in `trees`).
    pub woods: usize,
    /// Latitude/longitude of the local origin, degrees.
    pub origin_lat_lon: (f64, f64),
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Area {
    Building(f32),
    Water,
    Grass,
    /// Woodland: trees scattered inside.
    Wood,
}

/// Linear features, drawn as strips or rows on the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Line {
    Road(f32),
    Stream(f32),
    TreeRow,
}

/// Spacing of trees scattered in woodland and along tree rows, metres.
const TREE_SPACING: f32 = 10.0;
/// Most trees one import places (woodland can be vast).
const MAX_TREES: usize = 200_000;

fn leading_number(s: &str) -> Option<f32> {
    let t = s.trim();
    let end = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    t[..end]
        .parse::<f32>()
        .ok()
        .filter(|v| v.is_finite() && *v > 0.0 && *v < 1000.0)
}

fn classify<'a>(tags: impl Iterator<Item = (&'a str, &'a str)>) -> (Option<Area>, Option<Line>) {
    let t: Vec<(&str, &str)> = tags.collect();
    let get = |k: &str| t.iter().find(|(a, _)| *a == k).map(|(_, v)| *v);
    if get("building").is_some_and(|v| v != "no") {
        let h = get("height")
            .and_then(leading_number)
            .or_else(|| {
                get("building:levels")
                    .and_then(leading_number)
                    .map(|l| l * LEVEL_HEIGHT)
            })
            .unwrap_or(DEFAULT_BUILDING_HEIGHT);
        return (Some(Area::Building(h)), None);
    }
    let water = matches!(get("natural"), Some("water" | "bay"))
        || matches!(get("waterway"), Some("riverbank" | "dock"))
        || matches!(get("landuse"), Some("reservoir" | "basin"))
        || get("leisure") == Some("swimming_pool")
        || get("water").is_some();
    if water {
        return (Some(Area::Water), None);
    }
    let grass = matches!(
        get("leisure"),
        Some("park" | "garden" | "pitch" | "playground" | "golf_course")
    ) || matches!(
        get("landuse"),
        Some("grass" | "meadow" | "village_green" | "recreation_ground" | "cemetery")
    ) || matches!(get("natural"), Some("grassland" | "heath" | "scrub"));
    if grass {
        return (Some(Area::Grass), None);
    }
    if get("natural") == Some("wood") || get("landuse") == Some("forest") {
        return (Some(Area::Wood), None);
    }
    if get("natural") == Some("tree_row") {
        return (None, Some(Line::TreeRow));
    }
    if let Some(w) = get("waterway") {
        let width = match w {
            "river" => 10.0,
            "canal" => 6.0,
            _ => 2.0,
        };
        return (None, Some(Line::Stream(width)));
    }
    let road = get("highway").map(|h| match h {
        "motorway" | "trunk" | "primary" => 10.0,
        "secondary" | "tertiary" => 7.0,
        "residential" | "unclassified" | "service" | "living_street" => 5.0,
        _ => 2.5,
    });
    (None, road.map(Line::Road))
}

struct Raw {
    nodes: HashMap<i64, DVec2>,
    trees: Vec<(i64, f32)>,
    ways: HashMap<i64, Vec<i64>>,
    areas: Vec<(Vec<i64>, Area)>,
    lines: Vec<(Vec<i64>, Line)>,
    relations: Vec<(Vec<i64>, Area)>,
}

fn read(reader: ElementReader<impl std::io::Read + Send>) -> Result<Raw, BakeError> {
    let mut raw = Raw {
        nodes: HashMap::new(),
        trees: Vec::new(),
        ways: HashMap::new(),
        areas: Vec::new(),
        lines: Vec::new(),
        relations: Vec::new(),
    };
    let tree_tags = |id: i64, tags: &mut dyn Iterator<Item = (&str, &str)>| {
        let t: Vec<(&str, &str)> = tags.collect();
        if t.iter().any(|&(k, v)| k == "natural" && v == "tree") {
            let h = t
                .iter()
                .find(|(k, _)| *k == "height")
                .and_then(|(_, v)| leading_number(v))
                .unwrap_or(DEFAULT_TREE_HEIGHT);
            Some((id, h.min(40.0)))
        } else {
            None
        }
    };
    reader
        .for_each(|e| match e {
            Element::Node(n) => {
                raw.nodes.insert(n.id(), DVec2::new(n.lon(), n.lat()));
                if let Some(t) = tree_tags(n.id(), &mut n.tags()) {
                    raw.trees.push(t);
                }
            }
            Element::DenseNode(n) => {
                raw.nodes.insert(n.id(), DVec2::new(n.lon(), n.lat()));
                if let Some(t) = tree_tags(n.id(), &mut n.tags()) {
                    raw.trees.push(t);
                }
            }
            Element::Way(w) => {
                let refs: Vec<i64> = w.refs().collect();
                let (area, line) = classify(w.tags());
                let closed = refs.len() >= 4 && refs.first() == refs.last();
                if let (Some(a), true) = (area, closed) {
                    raw.areas.push((refs.clone(), a));
                } else if let Some(l) = line {
                    raw.lines.push((refs.clone(), l));
                }
                raw.ways.insert(w.id(), refs);
            }
            Element::Relation(r) => {
                let tags: Vec<(&str, &str)> = r.tags().collect();
                if !tags
                    .iter()
                    .any(|&(k, v)| k == "type" && v == "multipolygon")
                {
                    return;
                }
                if let (Some(a), _) = classify(tags.into_iter()) {
                    let outers: Vec<i64> = r
                        .members()
                        .filter(|m| {
                            m.member_type == RelMemberType::Way
                                && m.role().is_ok_and(|x| x == "outer" || x.is_empty())
                        })
                        .map(|m| m.member_id)
                        .collect();
                    raw.relations.push((outers, a));
                }
            }
        })
        .map_err(|e| BakeError::Malformed(format!("OSM PBF: {e}")))?;
    Ok(raw)
}

/// Chains way node lists into closed rings by matching end points.
fn assemble_rings(mut parts: Vec<Vec<i64>>) -> Vec<Vec<i64>> {
    let mut rings = Vec::new();
    while let Some(mut ring) = parts.pop() {
        loop {
            if ring.len() >= 4 && ring.first() == ring.last() {
                rings.push(ring);
                break;
            }
            let end = *ring.last().expect("non-empty");
            let Some(k) = parts
                .iter()
                .position(|p| p.first() == Some(&end) || p.last() == Some(&end))
            else {
                break;
            };
            let mut p = parts.swap_remove(k);
            if p.first() != Some(&end) {
                p.reverse();
            }
            ring.extend_from_slice(&p[1..]);
        }
    }
    rings
}

/// Imports a `.osm.pbf` file.
pub fn import_osm(path: &Path) -> Result<(TriangleSoup, OsmStats), BakeError> {
    super::readable(path)?;
    guarded("OSM", || {
        let reader = ElementReader::from_path(path)
            .map_err(|e| BakeError::Malformed(format!("{}: {e}", path.display())))?;
        build(read(reader)?)
    })
}

/// Imports `.osm.pbf` bytes.
pub fn import_osm_bytes(bytes: &[u8]) -> Result<(TriangleSoup, OsmStats), BakeError> {
    guarded("OSM", || {
        build(read(ElementReader::new(std::io::Cursor::new(bytes)))?)
    })
}

fn build(raw: Raw) -> Result<(TriangleSoup, OsmStats), BakeError> {
    let mut areas = raw.areas;
    for (outers, a) in raw.relations {
        let parts: Vec<Vec<i64>> = outers
            .iter()
            .filter_map(|w| raw.ways.get(w).cloned())
            .collect();
        areas.extend(assemble_rings(parts).into_iter().map(|r| (r, a)));
    }
    // Local origin: centre of the bounds of everything imported.
    let used = areas
        .iter()
        .flat_map(|(r, _)| r.iter())
        .chain(raw.lines.iter().flat_map(|(r, _)| r.iter()))
        .chain(raw.trees.iter().map(|(id, _)| id))
        .filter_map(|id| raw.nodes.get(id));
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for p in used {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if !lo.is_finite() {
        return Err(BakeError::Invalid(
            "the OSM data holds no buildings, trees, water, lawns or roads".into(),
        ));
    }
    let c = (lo + hi) * 0.5;
    let k = EARTH_RADIUS * std::f64::consts::PI / 180.0;
    let coslat = c.y.to_radians().cos();
    let project = |ll: DVec2| {
        Vec2::new(
            ((ll.x - c.x) * k * coslat) as f32,
            (-(ll.y - c.y) * k) as f32,
        )
    };
    let ring = |refs: &[i64]| -> Option<Vec<Vec2>> {
        let pts: Option<Vec<Vec2>> = refs[..refs.len() - 1]
            .iter()
            .map(|id| raw.nodes.get(id).map(|p| project(*p)))
            .collect();
        pts.filter(|p| p.len() >= 3)
    };

    let mut soup = TriangleSoup::new();
    let mut stats = OsmStats {
        origin_lat_lon: (c.y, c.x),
        ..Default::default()
    };
    let (ground, grass, water, tree, building, road) = (
        soup.builtin("ground"),
        soup.builtin("grass"),
        soup.builtin("water"),
        soup.builtin("tree"),
        soup.builtin("building"),
        soup.builtin("road"),
    );
    let (plo, phi) = (
        project(DVec2::new(lo.x, hi.y)),
        project(DVec2::new(hi.x, lo.y)),
    );
    let m = 30.0;
    soup.push_quad(
        Vec3::new(plo.x - m, 0.0, plo.y - m),
        Vec3::new(plo.x - m, 0.0, phi.y + m),
        Vec3::new(phi.x + m, 0.0, phi.y + m),
        Vec3::new(phi.x + m, 0.0, plo.y - m),
        ground,
    );
    let mut tree_spots: Vec<(Vec2, f32)> = Vec::new();
    for (refs, area) in &areas {
        let Some(pts) = ring(refs) else { continue };
        match *area {
            Area::Building(h) => {
                push_polygon(&mut soup, &pts, h, building);
                for (i, a) in pts.iter().enumerate() {
                    let b = pts[(i + 1) % pts.len()];
                    soup.push_quad(
                        Vec3::new(a.x, 0.0, a.y),
                        Vec3::new(b.x, 0.0, b.y),
                        Vec3::new(b.x, h, b.y),
                        Vec3::new(a.x, h, a.y),
                        building,
                    );
                }
                stats.buildings.push((pts, h));
            }
            Area::Water => {
                push_polygon(&mut soup, &pts, 0.0, water);
                stats.water.push(pts);
            }
            Area::Grass => {
                push_polygon(&mut soup, &pts, 0.0, grass);
                stats.grass.push(pts);
            }
            Area::Wood => {
                push_polygon(&mut soup, &pts, 0.0, grass);
                let (lo, hi) = pts
                    .iter()
                    .fold((pts[0], pts[0]), |(a, b), p| (a.min(*p), b.max(*p)));
                let mut y = lo.y;
                while y < hi.y && tree_spots.len() < MAX_TREES {
                    let mut x = lo.x;
                    while x < hi.x && tree_spots.len() < MAX_TREES {
                        // Deterministic jitter so woods do not look planted.
                        let j = jitter(x, y) * TREE_SPACING * 0.4;
                        let p = Vec2::new(x + j.x, y + j.y);
                        if inside(&pts, p) {
                            tree_spots.push((p, DEFAULT_TREE_HEIGHT + j.x * 0.3));
                        }
                        x += TREE_SPACING;
                    }
                    y += TREE_SPACING;
                }
                stats.woods += 1;
            }
        }
        if soup.triangles.len() > MAX_TRIANGLES {
            return Err(BakeError::Limit {
                what: "triangle count",
                value: soup.triangles.len() as u64,
                max: MAX_TRIANGLES as u64,
            });
        }
    }
    for (refs, line) in &raw.lines {
        let pts: Vec<Vec2> = refs
            .iter()
            .filter_map(|id| raw.nodes.get(id))
            .map(|p| project(*p))
            .collect();
        let (width, label) = match *line {
            Line::Road(w) => (w, road),
            Line::Stream(w) => (w, water),
            Line::TreeRow => {
                for w in pts.windows(2) {
                    let n = (w[1].distance(w[0]) / TREE_SPACING).ceil().max(1.0) as usize;
                    for k in 0..n {
                        if tree_spots.len() < MAX_TREES {
                            tree_spots
                                .push((w[0].lerp(w[1], k as f32 / n as f32), DEFAULT_TREE_HEIGHT));
                        }
                    }
                }
                continue;
            }
        };
        for w in pts.windows(2) {
            let d = w[1] - w[0];
            if d.length() < 1e-3 {
                continue;
            }
            let n = d.perp().normalize() * (width * 0.5);
            let (a, b) = (w[0], w[1]);
            soup.push_quad(
                Vec3::new(a.x - n.x, 0.0, a.y - n.y),
                Vec3::new(a.x + n.x, 0.0, a.y + n.y),
                Vec3::new(b.x + n.x, 0.0, b.y + n.y),
                Vec3::new(b.x - n.x, 0.0, b.y - n.y),
                label,
            );
        }
        match line {
            Line::Road(_) => stats.roads += 1,
            _ => stats.streams += 1,
        }
    }
    tree_spots.extend(
        raw.trees
            .iter()
            .filter_map(|&(id, h)| raw.nodes.get(&id).map(|p| (project(*p), h))),
    );
    for &(p, h) in &tree_spots {
        let base = Vec3::new(p.x, 0.0, p.y);
        let trunk = h * 0.4;
        soup.push_box(
            base - Vec3::new(0.3, 0.0, 0.3),
            base + Vec3::new(0.3, trunk, 0.3),
            tree,
        );
        let r = (h * 0.3).clamp(1.5, 8.0);
        soup.push_ellipsoid(
            base + Vec3::new(0.0, trunk + r * 0.8, 0.0),
            Vec3::new(r, r * 0.8, r),
            8,
            tree,
        );
        stats.trees.push((p, h));
    }
    soup.validate()?;
    Ok((soup, stats))
}

/// Even–odd point-in-polygon test.
fn inside(poly: &[Vec2], p: Vec2) -> bool {
    let mut c = false;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            c = !c;
        }
        j = i;
    }
    c
}

/// A repeatable offset in `[-1, 1]²` from a position (integer hash of the grid point).
fn jitter(x: f32, y: f32) -> Vec2 {
    let mut h = (x.to_bits() as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ (y.to_bits() as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
    h ^= h >> 31;
    h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    let u = |v: u64| (v & 0xffff) as f32 / 32767.5 - 1.0;
    Vec2::new(u(h), u(h >> 16))
}

/// Triangulates a simple polygon (ear clipping) at height `y`, facing up.
fn push_polygon(soup: &mut TriangleSoup, pts: &[Vec2], y: f32, label: LabelId) {
    let flat: Vec<f64> = pts
        .iter()
        .flat_map(|p| [f64::from(p.x), f64::from(p.y)])
        .collect();
    let Ok(idx) = earcutr::earcut(&flat, &[], 2) else {
        return;
    };
    let base = soup.vertices.len() as u32;
    for p in pts {
        soup.vertex(Vec3::new(p.x, y, p.y));
    }
    for t in idx.chunks_exact(3) {
        soup.tri(
            base + t[0] as u32,
            base + t[2] as u32,
            base + t[1] as u32,
            label,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn building_height_comes_from_height_then_levels_then_default() {
        let h = |tags: &[(&str, &str)]| match classify(tags.iter().copied()).0 {
            Some(Area::Building(h)) => h,
            _ => -1.0,
        };
        assert_eq!(h(&[("building", "yes"), ("height", "12.5 m")]), 12.5);
        assert_eq!(h(&[("building", "yes"), ("building:levels", "4")]), 12.0);
        assert_eq!(h(&[("building", "yes")]), DEFAULT_BUILDING_HEIGHT);
        assert_eq!(h(&[("building", "no")]), -1.0);
        assert_eq!(
            classify([("natural", "water")].into_iter()).0,
            Some(Area::Water)
        );
        assert_eq!(
            classify([("leisure", "park")].into_iter()).0,
            Some(Area::Grass)
        );
    }

    #[test]
    fn rings_are_assembled_from_open_ways() {
        let rings = assemble_rings(vec![vec![1, 2, 3], vec![5, 4, 3], vec![5, 1]]);
        assert_eq!(rings.len(), 1);
        assert_eq!(rings[0].len(), 6);
        assert_eq!(rings[0].first(), rings[0].last());
    }

    #[test]
    fn garbage_bytes_are_an_error() {
        assert!(import_osm_bytes(b"\x00\x00\x00\x10not a pbf at all").is_err());
        assert!(import_osm_bytes(b"").is_err());
    }
}
