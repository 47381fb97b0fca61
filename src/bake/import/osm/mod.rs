//! OpenStreetMap `.osm.pbf` import (osmpbf): buildings and their parts (Simple 3D Buildings),
//! courtyards, canopies, trees and woods, water and the sea behind coastlines, lawns, rock,
//! roads and bridges, piers, walls and fences, benches and fountains, on a flat ground at
//! y = 0.
//!
//! **Where it is.** The scene is registered on Earth ([`GeoFrame`]): the origin is the centre
//! of the cut box (or `OsmOptions::origin`), nodes go through the exact tangent-plane
//! projection of [`crate::scene::geo`] (x east, y up, z south), and the soup carries the frame
//! into the scene file.
//!
//! **What is cut.** The data box is the extract's header box (else its nodes' bounds); the cut
//! box is that, or its intersection with `--bbox`/`--around`. A ring the extract cut short
//! (nodes outside the data box are missing) is closed along the box's edge; rings and lines are
//! clipped to the cut box; [`OsmStats::clipped`] and [`OsmStats::dropped`] count them by kind.
//!
//! **Heights** (Simple 3D Buildings): `height` (with `m`, `ft`, `'`/`"` and decimal commas) else
//! `building:levels` × [`LEVEL_HEIGHT`] (+ `roof:levels`) else [`DEFAULT_BUILDING_HEIGHT`]; walls
//! start at `min_height` else `building:min_level` × [`LEVEL_HEIGHT`]; a building whose
//! `building:part`s cover ≥ 90 % of it is drawn as its parts only; `building=roof` is a thin
//! canopy with open space under it. Roof shapes are drawn as the prism up to `height` (a
//! conservative volume). OSM has no elevation: the ground is flat.
//!
//! **Levels.** Tunnels (`tunnel` ≠ `no`, except `building_passage`) and features with a
//! negative `layer` or `location=underground` are left out. `layer` only orders crossings (it is
//! not an altitude), so a bridge deck is at [`BRIDGE_DECK_HEIGHT`] above the ground and each
//! `layer` above 1 adds [`BRIDGE_LAYER_STEP`]; piers are decks at [`PIER_DECK_HEIGHT`].
//!
//! OpenStreetMap data is © OpenStreetMap contributors, ODbL: credit it wherever it is shown.

pub mod geom;

use super::dem::Dem;
use super::guarded;
use crate::bake::BakeError;
use crate::bake::TriangleSoup;
use crate::bake::soup::MAX_TRIANGLES;
use crate::scene::{GeoFrame, LabelId};
use geom::{Polygon, Rect};
use glam::{DVec2, DVec3, Vec2, Vec3};
use osmpbf::{BlobDecode, BlobReader, Element, RelMemberType};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// Height of a building with neither `height` nor `building:levels`, metres.
pub const DEFAULT_BUILDING_HEIGHT: f32 = 9.0;
/// Height per `building:levels` (and `building:min_level`), metres.
pub const LEVEL_HEIGHT: f32 = 3.0;
/// Height of a tree without a `height` tag, metres.
pub const DEFAULT_TREE_HEIGHT: f32 = 8.0;
/// Height of a `building=roof` canopy without a `height` tag, metres.
pub const DEFAULT_CANOPY_HEIGHT: f32 = 3.0;
/// Thickness of a canopy, metres.
pub const CANOPY_THICKNESS: f32 = 0.3;
/// Height of a bridge deck above the ground, metres (`layer` ≤ 1).
pub const BRIDGE_DECK_HEIGHT: f32 = 5.0;
/// Extra deck height per `layer` above 1, metres: crossings keep their order.
pub const BRIDGE_LAYER_STEP: f32 = 4.0;
/// Height of a pier's deck above the water, metres: one 2 m voxel clear of the water's layer,
/// so the deck stays a place of its own at the coarsest usual resolution.
pub const PIER_DECK_HEIGHT: f32 = 2.0;
/// Share of a building outline its parts must cover for the outline to be left out.
pub const PARTS_REPLACE_OUTLINE: f64 = 0.9;

/// What to cut from an extract, where to put the origin, and the terrain.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OsmOptions {
    /// Keep only what lies in this box: south, west, north, east latitude/longitude, degrees.
    pub bbox: Option<[f64; 4]>,
    /// Keep only what lies within a square of half-side `radius` metres around `lat, lon`
    /// (degrees): `[lat, lon, radius]`.
    pub around: Option<[f64; 3]>,
    /// The scene origin; default: the centre of the cut box, at ellipsoidal height 0 without an
    /// elevation grid and at the grid's lowest height in the extract's box with one.
    pub origin: Option<GeoFrame>,
    /// An elevation grid: the ground, water, trees and every feature stand on it (buildings on
    /// the lowest ground under their footprint). Scene y is the grid's height minus the
    /// origin's, so the grid's vertical datum becomes the scene's. Without it the ground is flat.
    pub dem: Option<Dem>,
}

/// A building or building part as drawn (scene x/z footprint, metres).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Building {
    /// OSM id of the way or relation.
    pub osm_id: i64,
    /// Outer ring, scene (x, z).
    pub outline: Vec<Vec2>,
    /// Courtyards, scene (x, z).
    pub holes: Vec<Vec<Vec2>>,
    /// Scene height of the ground it stands on (the lowest under its footprint), metres.
    pub base: f32,
    /// Where the walls start, metres above `base`.
    pub min_height: f32,
    /// Top, metres above `base`.
    pub height: f32,
    /// A `building:part`.
    pub part: bool,
    /// A `building=roof` canopy (open beneath).
    pub canopy: bool,
    /// Cut by the extract or the cut box.
    pub clipped: bool,
}

/// What an import found and drew, for reports and tests. Positions are scene (x, z), metres.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OsmStats {
    /// Buildings and parts drawn (outlines their parts replace are not).
    pub buildings: Vec<Building>,
    /// OSM ids of the outlines left out because their `building:part`s cover them.
    pub outlines_replaced: Vec<i64>,
    /// Tree positions (x, z) and heights.
    pub trees: Vec<(Vec2, f32)>,
    /// Inland water polygons (outer rings), fountains' areas included.
    pub water: Vec<Vec<Vec2>>,
    /// Sea polygons from coastlines (outer rings).
    pub sea: Vec<Vec<Vec2>>,
    /// Sea area inside the cut box, m² (islands excluded).
    pub sea_area: f64,
    /// Lawn/park polygons.
    pub grass: Vec<Vec<Vec2>>,
    /// Road polylines drawn (bridges included).
    pub roads: usize,
    /// Bridge decks drawn.
    pub bridges: usize,
    /// Tunnels and underground features left out.
    pub tunnels: usize,
    /// Streams, rivers and canals drawn as water strips.
    pub streams: usize,
    /// Woodland polygons (filled with trees, which are counted in `trees`).
    pub woods: usize,
    /// Rocks: `natural=stone/rock` boulders and bare-rock areas.
    pub rocks: usize,
    /// Benches (seats).
    pub benches: usize,
    /// Fountains and drinking water (small basins).
    pub fountains: usize,
    /// Walls, fences and hedges.
    pub barriers: usize,
    /// Piers (decks over the water).
    pub piers: usize,
    /// Features cut by the extract's or the cut box's edge and kept clipped, by kind.
    pub clipped: BTreeMap<&'static str, usize>,
    /// Features dropped (nothing of them inside, or too few nodes), by kind.
    pub dropped: BTreeMap<&'static str, usize>,
    /// Where the scene is on Earth.
    pub geo: Option<GeoFrame>,
    /// The data box: south, west, north, east, degrees.
    pub data_box: [f64; 4],
    /// The cut box in scene metres: min (x, z) and max (x, z).
    pub cut: [Vec2; 2],
}

impl OsmStats {
    /// Latitude/longitude of the local origin, degrees.
    pub fn origin_lat_lon(&self) -> (f64, f64) {
        self.geo.map_or((0.0, 0.0), |g| (g.lat_deg, g.lon_deg))
    }

    /// A one-line summary for the bake's output.
    pub fn summary(&self) -> String {
        let parts = self.buildings.iter().filter(|b| b.part).count();
        format!(
            "{} buildings ({parts} parts, {} courtyards), {} trees ({} woods), {} water areas, {:.2} ha of sea, {} streams, {} lawns, {} roads ({} bridges, {} tunnels left out), {} rocks, {} benches, {} fountains, {} walls/fences/hedges, {} piers; clipped {}; dropped {}",
            self.buildings.len(),
            self.buildings.iter().map(|b| b.holes.len()).sum::<usize>(),
            self.trees.len(),
            self.woods,
            self.water.len(),
            self.sea_area / 1e4,
            self.streams,
            self.grass.len(),
            self.roads,
            self.bridges,
            self.tunnels,
            self.rocks,
            self.benches,
            self.fountains,
            self.barriers,
            self.piers,
            counts(&self.clipped),
            counts(&self.dropped),
        )
    }
}

fn counts(m: &BTreeMap<&'static str, usize>) -> String {
    if m.is_empty() {
        return "none".into();
    }
    m.iter()
        .map(|(k, v)| format!("{v} {k}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Vertical extent of a building or part, metres above the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Heights {
    min: f32,
    top: f32,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Area {
    Building(Heights),
    Part(Heights),
    Canopy(Heights),
    Water,
    Grass,
    /// Woodland: trees scattered inside.
    Wood,
    Rock,
    /// A deck over the water.
    Pier,
    Fountain,
}

impl Area {
    fn kind(&self) -> &'static str {
        match self {
            Area::Building(_) | Area::Canopy(_) => "buildings",
            Area::Part(_) => "building parts",
            Area::Water | Area::Fountain => "water areas",
            Area::Grass => "lawns",
            Area::Wood => "woods",
            Area::Rock => "rock areas",
            Area::Pier => "piers",
        }
    }
}

/// Linear features.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Line {
    /// Width, and the deck height of a bridge.
    Road(f32, Option<f32>),
    Stream(f32),
    TreeRow,
    /// Height; a hedge is tree-labelled.
    Barrier(f32, bool),
    Pier(f32),
    Coast,
}

impl Line {
    fn kind(&self) -> &'static str {
        match self {
            Line::Road(..) => "roads",
            Line::Stream(_) => "streams",
            Line::TreeRow => "tree rows",
            Line::Barrier(..) => "walls/fences/hedges",
            Line::Pier(_) => "piers",
            Line::Coast => "coastlines",
        }
    }
}

/// Point features.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Point {
    Tree(f32),
    Rock,
    Bench,
    Fountain,
}

/// Spacing of trees scattered in woodland and along tree rows, metres.
const TREE_SPACING: f32 = 10.0;
/// Most trees one import places (woodland can be vast).
const MAX_TREES: usize = 200_000;

/// A length in metres from an OSM value: `12`, `12.5 m`, `12,5`, `40 ft`, `40'`, `12'6"`.
/// `None` for anything else, for non-positive values and for 1 km or more.
pub fn parse_length(s: &str) -> Option<f32> {
    let t = s.trim().replace(',', ".");
    let num_end = |u: &str| {
        u.find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(u.len())
    };
    let e = num_end(&t);
    let v: f32 = t[..e].parse().ok()?;
    let rest = t[e..].trim_start();
    let m = if let Some(r) = rest.strip_prefix('\'') {
        // Feet, then optional inches.
        let r = r.trim_start();
        let ie = num_end(r);
        let inches: f32 = if ie > 0 { r[..ie].parse().ok()? } else { 0.0 };
        (v * 12.0 + inches) * 0.0254
    } else if rest.starts_with("ft") || rest.starts_with("feet") {
        v * 0.3048
    } else if rest.starts_with('"') {
        v * 0.0254
    } else if rest.is_empty() || rest.starts_with('m') {
        v
    } else {
        return None;
    };
    (m.is_finite() && m > 0.0 && m < 1000.0).then_some(m)
}

/// A count (levels): a plain non-negative number below 200.
fn parse_count(s: &str) -> Option<f32> {
    let v: f32 = s.trim().replace(',', ".").parse().ok()?;
    (v.is_finite() && (0.0..200.0).contains(&v)).then_some(v)
}

type Tags<'a> = [(&'a str, &'a str)];

fn get<'a>(t: &Tags<'a>, k: &str) -> Option<&'a str> {
    t.iter().find(|(a, _)| *a == k).map(|(_, v)| *v)
}

fn heights(t: &Tags, default_top: f32) -> Heights {
    let levels = |k: &str| get(t, k).and_then(parse_count);
    let roof = get(t, "roof:height")
        .and_then(parse_length)
        .or_else(|| levels("roof:levels").map(|l| l * LEVEL_HEIGHT))
        .unwrap_or(0.0);
    let top = get(t, "height")
        .and_then(parse_length)
        .or_else(|| levels("building:levels").map(|l| l * LEVEL_HEIGHT + roof))
        .unwrap_or(default_top);
    let min = get(t, "min_height")
        .and_then(parse_length)
        .or_else(|| levels("building:min_level").map(|l| l * LEVEL_HEIGHT))
        .unwrap_or(0.0);
    // A top at or below the walls' start is a tagging error: one level above it.
    let top = if top > min + 0.1 {
        top
    } else {
        min + LEVEL_HEIGHT
    };
    Heights { min, top }
}

/// `true` for what lies below the surface: tunnels (not building passages, which are at the
/// ground under a building), negative layers, underground locations, indoor mapping.
fn underground(t: &Tags) -> bool {
    get(t, "tunnel").is_some_and(|v| v != "no" && v != "building_passage")
        || get(t, "layer")
            .and_then(|l| l.trim().parse::<i32>().ok())
            .is_some_and(|l| l < 0)
        || get(t, "location") == Some("underground")
        || get(t, "indoor").is_some_and(|v| v != "no")
}

fn classify(t: &Tags) -> (Option<Area>, Option<Line>) {
    if get(t, "building:part").is_some_and(|v| v != "no") {
        return (Some(Area::Part(heights(t, DEFAULT_BUILDING_HEIGHT))), None);
    }
    if let Some(b) = get(t, "building").filter(|v| *v != "no") {
        if b == "roof" {
            let top = get(t, "height")
                .and_then(parse_length)
                .unwrap_or(DEFAULT_CANOPY_HEIGHT);
            let min = get(t, "min_height")
                .and_then(parse_length)
                .filter(|m| *m < top)
                .unwrap_or(top - CANOPY_THICKNESS);
            return (Some(Area::Canopy(Heights { min, top })), None);
        }
        return (
            Some(Area::Building(heights(t, DEFAULT_BUILDING_HEIGHT))),
            None,
        );
    }
    if get(t, "natural") == Some("coastline") {
        return (None, Some(Line::Coast));
    }
    if get(t, "man_made") == Some("pier") {
        let w = get(t, "width").and_then(parse_length).unwrap_or(3.0);
        return (Some(Area::Pier), Some(Line::Pier(w)));
    }
    if get(t, "amenity") == Some("fountain") {
        return (Some(Area::Fountain), None);
    }
    let water = matches!(get(t, "natural"), Some("water" | "bay"))
        || matches!(get(t, "waterway"), Some("riverbank" | "dock"))
        || matches!(get(t, "landuse"), Some("reservoir" | "basin"))
        || get(t, "leisure") == Some("swimming_pool")
        || get(t, "water").is_some();
    if water {
        return (Some(Area::Water), None);
    }
    let grass = matches!(
        get(t, "leisure"),
        Some("park" | "garden" | "pitch" | "playground" | "golf_course")
    ) || matches!(
        get(t, "landuse"),
        Some("grass" | "meadow" | "village_green" | "recreation_ground" | "cemetery")
    ) || matches!(get(t, "natural"), Some("grassland" | "heath" | "scrub"));
    if grass {
        return (Some(Area::Grass), None);
    }
    if get(t, "natural") == Some("wood") || get(t, "landuse") == Some("forest") {
        return (Some(Area::Wood), None);
    }
    if matches!(
        get(t, "natural"),
        Some("bare_rock" | "rock" | "stone" | "scree")
    ) {
        return (Some(Area::Rock), None);
    }
    if get(t, "natural") == Some("tree_row") {
        return (None, Some(Line::TreeRow));
    }
    if let Some(b) = get(t, "barrier") {
        let hedge = b == "hedge";
        let default = match b {
            "wall" | "city_wall" => Some(2.0),
            "retaining_wall" => Some(1.5),
            "fence" | "hedge" => Some(1.5),
            _ => None,
        };
        if let Some(d) = default {
            let h = get(t, "height").and_then(parse_length).unwrap_or(d);
            return (None, Some(Line::Barrier(h.min(30.0), hedge)));
        }
    }
    let width = get(t, "width").and_then(parse_length);
    if let Some(w) = get(t, "waterway") {
        let d = match w {
            "river" => 10.0,
            "canal" => 6.0,
            _ => 2.0,
        };
        return (None, Some(Line::Stream(width.unwrap_or(d))));
    }
    let road = get(t, "highway").map(|h| match h {
        "motorway" | "trunk" | "primary" => 10.0,
        "secondary" | "tertiary" => 7.0,
        "residential" | "unclassified" | "service" | "living_street" => 5.0,
        _ => 2.5,
    });
    let deck = get(t, "bridge").filter(|v| *v != "no").map(|_| {
        let layer = get(t, "layer")
            .and_then(|l| l.trim().parse::<i32>().ok())
            .unwrap_or(1)
            .clamp(1, 5);
        BRIDGE_DECK_HEIGHT + BRIDGE_LAYER_STEP * (layer - 1) as f32
    });
    (
        None,
        road.map(|d| Line::Road(width.unwrap_or(d).min(50.0), deck)),
    )
}

fn classify_point(t: &Tags) -> Option<Point> {
    match (get(t, "natural"), get(t, "amenity")) {
        (Some("tree"), _) => Some(Point::Tree(
            get(t, "height")
                .and_then(parse_length)
                .unwrap_or(DEFAULT_TREE_HEIGHT)
                .min(40.0),
        )),
        (Some("stone" | "rock"), _) => Some(Point::Rock),
        (_, Some("bench")) => Some(Point::Bench),
        (_, Some("fountain" | "drinking_water")) => Some(Point::Fountain),
        _ if get(t, "leisure") == Some("picnic_table") => Some(Point::Bench),
        _ => None,
    }
}

/// A multipolygon's members.
struct Relation {
    id: i64,
    outers: Vec<i64>,
    inners: Vec<i64>,
    /// `None` for an old-style multipolygon, whose tags are on its outer way.
    area: Option<Area>,
}

struct Raw {
    /// Longitude, latitude.
    nodes: HashMap<i64, DVec2>,
    points: Vec<(i64, Point)>,
    ways: HashMap<i64, Vec<i64>>,
    areas: Vec<(i64, Vec<i64>, Area)>,
    /// What each tagged way is as an area, open or closed (for multipolygons' members).
    way_area: HashMap<i64, Area>,
    lines: Vec<(Vec<i64>, Line)>,
    relations: Vec<Relation>,
    tunnels: usize,
    /// The header's box: south, west, north, east.
    header_box: Option<[f64; 4]>,
}

fn read(blobs: BlobReader<impl std::io::Read + Send>) -> Result<Raw, BakeError> {
    let mut raw = Raw {
        nodes: HashMap::new(),
        points: Vec::new(),
        ways: HashMap::new(),
        areas: Vec::new(),
        way_area: HashMap::new(),
        lines: Vec::new(),
        relations: Vec::new(),
        tunnels: 0,
        header_box: None,
    };
    let mut element = |e: Element| match e {
        Element::Node(n) => {
            raw.nodes.insert(n.id(), DVec2::new(n.lon(), n.lat()));
            let t: Vec<(&str, &str)> = n.tags().collect();
            if let Some(p) = classify_point(&t) {
                raw.points.push((n.id(), p));
            }
        }
        Element::DenseNode(n) => {
            raw.nodes.insert(n.id(), DVec2::new(n.lon(), n.lat()));
            let t: Vec<(&str, &str)> = n.tags().collect();
            if !t.is_empty()
                && let Some(p) = classify_point(&t)
            {
                raw.points.push((n.id(), p));
            }
        }
        Element::Way(w) => {
            let refs: Vec<i64> = w.refs().collect();
            let t: Vec<(&str, &str)> = w.tags().collect();
            if !t.is_empty() {
                let (area, line) = classify(&t);
                if let Some(a) = area {
                    raw.way_area.insert(w.id(), a);
                }
                if (area.is_some() || line.is_some()) && underground(&t) {
                    raw.tunnels += 1;
                } else {
                    // An `area=no` closed way is a line (a roundabout, a closed fence).
                    let closed = refs.len() >= 4
                        && refs.first() == refs.last()
                        && get(&t, "area") != Some("no");
                    match (area, line) {
                        (Some(a), _) if closed && !matches!(line, Some(Line::Barrier(..))) => {
                            raw.areas.push((w.id(), refs.clone(), a))
                        }
                        (_, Some(l)) => raw.lines.push((refs.clone(), l)),
                        _ => {}
                    }
                }
            }
            raw.ways.insert(w.id(), refs);
        }
        Element::Relation(r) => {
            let t: Vec<(&str, &str)> = r.tags().collect();
            if get(&t, "type") != Some("multipolygon") {
                return;
            }
            let (area, _) = classify(&t);
            {
                if area.is_some() && underground(&t) {
                    raw.tunnels += 1;
                    return;
                }
                let (mut outers, mut inners) = (Vec::new(), Vec::new());
                for m in r.members() {
                    if m.member_type != RelMemberType::Way {
                        continue;
                    }
                    match m.role() {
                        Ok("inner") => inners.push(m.member_id),
                        Ok("outer" | "") => outers.push(m.member_id),
                        _ => {}
                    }
                }
                raw.relations.push(Relation {
                    id: r.id(),
                    outers,
                    inners,
                    area,
                });
            }
        }
    };
    for blob in blobs {
        let blob = blob.map_err(|e| BakeError::Malformed(format!("OSM PBF: {e}")))?;
        match blob
            .decode()
            .map_err(|e| BakeError::Malformed(format!("OSM PBF: {e}")))?
        {
            BlobDecode::OsmHeader(h) => {
                if let Some(b) = h.bbox() {
                    raw.header_box = Some([
                        b.top.min(b.bottom),
                        b.left.min(b.right),
                        b.top.max(b.bottom),
                        b.left.max(b.right),
                    ]);
                }
            }
            BlobDecode::OsmData(block) => block.for_each_element(&mut element),
            BlobDecode::Unknown(_) => {}
        }
    }
    Ok(raw)
}

/// Chains way node lists into rings by matching end points: the closed rings, and what could
/// not be closed (chains whose ends the extract lost), each as one open chain.
fn assemble_rings(mut parts: Vec<Vec<i64>>) -> (Vec<Vec<i64>>, Vec<Vec<i64>>) {
    let (mut rings, mut open) = (Vec::new(), Vec::new());
    parts.retain(|p| !p.is_empty());
    while let Some(mut ring) = parts.pop() {
        loop {
            if ring.len() >= 4 && ring.first() == ring.last() {
                rings.push(ring);
                break;
            }
            let (first, end) = (ring[0], *ring.last().expect("non-empty"));
            if let Some(k) = parts
                .iter()
                .position(|p| p.first() == Some(&end) || p.last() == Some(&end))
            {
                let mut p = parts.swap_remove(k);
                if p.first() != Some(&end) {
                    p.reverse();
                }
                ring.extend_from_slice(&p[1..]);
            } else if let Some(k) = parts
                .iter()
                .position(|p| p.first() == Some(&first) || p.last() == Some(&first))
            {
                // Grow backwards too, so a chain broken by a missing way is one piece.
                let mut p = parts.swap_remove(k);
                if p.last() != Some(&first) {
                    p.reverse();
                }
                p.extend_from_slice(&ring[1..]);
                ring = p;
            } else {
                open.push(ring);
                break;
            }
        }
    }
    (rings, open)
}

/// Imports a `.osm.pbf` file: everything in the extract, origin at the centre of its box.
pub fn import_osm(path: &Path) -> Result<(TriangleSoup, OsmStats), BakeError> {
    import_osm_with(path, &OsmOptions::default())
}

/// Imports a `.osm.pbf` file with a cut box and origin.
pub fn import_osm_with(
    path: &Path,
    opts: &OsmOptions,
) -> Result<(TriangleSoup, OsmStats), BakeError> {
    super::readable(path)?;
    guarded("OSM", || {
        let reader = BlobReader::from_path(path)
            .map_err(|e| BakeError::Malformed(format!("{}: {e}", path.display())))?;
        build(read(reader)?, opts)
    })
}

/// Imports `.osm.pbf` bytes.
pub fn import_osm_bytes(bytes: &[u8]) -> Result<(TriangleSoup, OsmStats), BakeError> {
    guarded("OSM", || {
        build(
            read(BlobReader::new(std::io::Cursor::new(bytes)))?,
            &OsmOptions::default(),
        )
    })
}

/// Node positions resolved: east-north metres, or `None` where the extract lacks the node.
struct Projected {
    at: HashMap<i64, Vec2>,
}

impl Projected {
    fn get(&self, id: &i64) -> Option<Vec2> {
        self.at.get(id).copied()
    }
    /// Runs of present nodes of a closed ring (without its repeated end), in ring order, and
    /// whether any node was missing.
    fn ring_runs(&self, refs: &[i64]) -> (Vec<Vec<Vec2>>, bool) {
        let body = if refs.len() > 1 && refs.first() == refs.last() {
            &refs[..refs.len() - 1]
        } else {
            refs
        };
        let (mut runs, mut cur, mut missing) = (Vec::new(), Vec::new(), false);
        // Start after a missing node so a run is not split at the ring's seam.
        let start = body
            .iter()
            .position(|r| self.get(r).is_none())
            .map_or(0, |k| k + 1);
        for k in 0..body.len() {
            match self.get(&body[(start + k) % body.len()]) {
                Some(p) => cur.push(p),
                None => {
                    missing = true;
                    if !cur.is_empty() {
                        runs.push(std::mem::take(&mut cur));
                    }
                }
            }
        }
        if !cur.is_empty() {
            runs.push(cur);
        }
        (runs, missing)
    }
    /// Runs of present nodes of a line.
    fn line_runs(&self, refs: &[i64]) -> (Vec<Vec<Vec2>>, bool) {
        let (mut runs, mut cur, mut missing) = (Vec::new(), Vec::new(), false);
        for r in refs {
            match self.get(r) {
                Some(p) => cur.push(p),
                None => {
                    missing = true;
                    if cur.len() >= 2 {
                        runs.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                }
            }
        }
        if cur.len() >= 2 {
            runs.push(cur);
        }
        (runs, missing)
    }
}

/// Scene (x, z) of an east-north point.
fn xz(p: Vec2) -> Vec2 {
    Vec2::new(p.x, -p.y)
}

fn xz_ring(r: &[Vec2]) -> Vec<Vec2> {
    r.iter().map(|p| xz(*p)).collect()
}

struct Cutter {
    data: Rect,
    cut: Rect,
    clipped: BTreeMap<&'static str, usize>,
    dropped: BTreeMap<&'static str, usize>,
}

impl Cutter {
    /// A ring as drawn: closed along the data box where the extract cut it, clipped to the cut
    /// box; `None` (counted as dropped) when nothing of it is left.
    fn ring(
        &mut self,
        p: &Projected,
        refs: &[i64],
        kind: &'static str,
    ) -> Option<(Vec<Vec2>, bool)> {
        let (runs, missing) = p.ring_runs(refs);
        let n: usize = runs.iter().map(Vec::len).sum();
        if n == 0 || (!missing && n < 3) {
            *self.dropped.entry(kind).or_default() += 1;
            return None;
        }
        let ring = if missing {
            geom::close_cut_ring(&runs, &self.data)
        } else {
            runs.into_iter().next().expect("one run")
        };
        let inside = ring.iter().all(|q| self.cut.contains(*q));
        let ring = if inside {
            ring
        } else {
            geom::clip_ring(&ring, &self.cut)
        };
        if ring.len() < 3 || geom::area(&ring) < 0.01 {
            *self.dropped.entry(kind).or_default() += 1;
            return None;
        }
        let clipped = missing || !inside;
        if clipped {
            *self.clipped.entry(kind).or_default() += 1;
        }
        Some((ring, clipped))
    }

    /// The pieces of a line inside the cut box.
    fn line(&mut self, p: &Projected, refs: &[i64], kind: &'static str) -> Vec<Vec<Vec2>> {
        let (runs, missing) = p.line_runs(refs);
        let mut cut = false;
        let mut out = Vec::new();
        for r in runs {
            if r.iter().all(|q| self.cut.contains(*q)) {
                out.push(r);
            } else {
                cut = true;
                out.extend(geom::clip_line(&r, &self.cut));
            }
        }
        if out.is_empty() {
            *self.dropped.entry(kind).or_default() += 1;
        } else if missing || cut {
            *self.clipped.entry(kind).or_default() += 1;
        }
        out
    }
}

/// One polygon to draw, east-north metres.
struct Shape {
    osm_id: i64,
    poly: Polygon,
    area: Area,
    clipped: bool,
}

fn build(raw: Raw, opts: &OsmOptions) -> Result<(TriangleSoup, OsmStats), BakeError> {
    // The data box: the header's, else the nodes' bounds.
    let data_box = match raw.header_box {
        Some(b) => b,
        None => {
            let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
            for p in raw.nodes.values() {
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
            if !lo.is_finite() {
                return Err(BakeError::Invalid("the OSM data holds no nodes".into()));
            }
            [lo.y, lo.x, hi.y, hi.x]
        }
    };
    let check = |b: [f64; 4], what: &str| -> Result<[f64; 4], BakeError> {
        let ok = b.iter().all(|v| v.is_finite())
            && (-90.0..=90.0).contains(&b[0])
            && (-90.0..=90.0).contains(&b[2])
            && (-180.0..=180.0).contains(&b[1])
            && (-180.0..=180.0).contains(&b[3])
            && b[0] < b[2]
            && b[1] < b[3];
        if ok {
            Ok(b)
        } else {
            Err(BakeError::Invalid(format!(
                "{what} {b:?} is not a south < north, west < east box in degrees"
            )))
        }
    };
    let data_box = check(data_box, "the extract's box")?;
    let cut_box = match opts.bbox {
        Some(b) => check(b, "--bbox")?,
        None => data_box,
    };
    let centre = |b: [f64; 4]| ((b[0] + b[2]) * 0.5, (b[1] + b[3]) * 0.5);
    let (clat, clon) = match opts.around {
        Some([lat, lon, _]) => (lat, lon),
        None => centre(if opts.bbox.is_some() {
            cut_box
        } else {
            data_box
        }),
    };
    // Scene y = the grid's height − the origin's: by default the grid's lowest height in the
    // extract's box, so the lowest ground is at y = 0.
    let dem = opts.dem.as_ref();
    let lowest = dem.map_or(0.0, |d| lowest_in(d, data_box));
    let frame = match opts.origin {
        Some(f) => f,
        None => GeoFrame::new(clat, clon, f64::from(lowest))
            .map_err(|e| BakeError::Invalid(e.to_string()))?,
    };
    let en = |lon: f64, lat: f64| {
        let p = frame.to_scene(lat, lon, frame.height_m);
        Vec2::new(p.x as f32, -p.z as f32)
    };
    // A lat/lon box in metres: the largest axis-aligned box inside its projected corners.
    let rect_of = |b: [f64; 4]| {
        let c = [
            en(b[1], b[0]),
            en(b[3], b[0]),
            en(b[3], b[2]),
            en(b[1], b[2]),
        ];
        Rect {
            min: Vec2::new(c[0].x.max(c[3].x), c[0].y.max(c[1].y)),
            max: Vec2::new(c[1].x.min(c[2].x), c[2].y.min(c[3].y)),
        }
    };
    let data = rect_of(data_box);
    let mut cut = rect_of(cut_box)
        .intersect(&data)
        .ok_or_else(|| BakeError::Invalid("--bbox does not overlap the extract".into()))?;
    if let Some([lat, lon, r]) = opts.around {
        if !(r.is_finite() && r > 0.0 && r <= 50_000.0) {
            return Err(BakeError::Invalid(format!(
                "--around radius {r} m is not in (0, 50000]"
            )));
        }
        let c = en(lon, lat);
        let r = r as f32;
        cut = Rect {
            min: c - Vec2::splat(r),
            max: c + Vec2::splat(r),
        }
        .intersect(&cut)
        .ok_or_else(|| BakeError::Invalid("--around does not overlap the extract".into()))?;
    }
    let proj = Projected {
        at: raw
            .nodes
            .iter()
            .map(|(id, p)| (*id, en(p.x, p.y)))
            .collect(),
    };
    drop(raw.nodes);
    let ground_at = Ground {
        dem,
        frame,
        step: dem.map_or(f32::INFINITY, |d| {
            let cell_m = (d.cell.1 * 111_000.0) as f32;
            let side = (cut.max - cut.min).max_element();
            cell_m.max(2.0).max(side / 512.0)
        }),
    };
    let mut cutter = Cutter {
        data,
        cut,
        clipped: BTreeMap::new(),
        dropped: BTreeMap::new(),
    };

    // Multipolygons take their kind from their tags, else (old style) from their first tagged
    // outer way; an outer way of the same kind is drawn once, as part of its multipolygon.
    let mut relations: Vec<(&Relation, Area)> = Vec::new();
    let mut in_relation: HashMap<i64, Area> = HashMap::new();
    for rel in &raw.relations {
        let area = rel
            .area
            .or_else(|| rel.outers.iter().find_map(|w| raw.way_area.get(w).copied()));
        if let Some(a) = area {
            relations.push((rel, a));
            for w in &rel.outers {
                in_relation.insert(*w, a);
            }
        }
    }
    // Polygons: closed ways, and multipolygons with their inner rings as holes.
    let mut shapes: Vec<Shape> = Vec::new();
    for (id, refs, area) in &raw.areas {
        if in_relation.get(id).is_some_and(|a| a.kind() == area.kind()) {
            continue;
        }
        if let Some((outer, clipped)) = cutter.ring(&proj, refs, area.kind()) {
            shapes.push(Shape {
                osm_id: *id,
                poly: Polygon {
                    outer,
                    holes: Vec::new(),
                },
                area: *area,
                clipped,
            });
        }
    }
    for &(rel, rel_area) in &relations {
        let ways = |ids: &[i64]| -> (Vec<Vec<i64>>, usize) {
            let found: Vec<Vec<i64>> = ids
                .iter()
                .filter_map(|w| raw.ways.get(w).cloned())
                .collect();
            let lost = ids.len() - found.len();
            (found, lost)
        };
        let kind = rel_area.kind();
        let (outer_ways, lost_outer) = ways(&rel.outers);
        let (inner_ways, _) = ways(&rel.inners);
        let (rings, open) = assemble_rings(outer_ways);
        let mut outers: Vec<(Vec<Vec2>, bool)> = rings
            .iter()
            .filter_map(|r| cutter.ring(&proj, r, kind))
            .collect();
        if !open.is_empty() {
            // The extract lost the member ways that join these: one ring through all of them,
            // closed along the data box's edge, each chain's present nodes as runs.
            let mut runs: Vec<Vec<Vec2>> = Vec::new();
            for c in &open {
                runs.extend(proj.line_runs(c).0);
                // A lone present node is still a point the ring passes.
                if runs.is_empty()
                    && let Some(p) = c.iter().find_map(|r| proj.get(r))
                {
                    runs.push(vec![p]);
                }
            }
            if runs.iter().map(Vec::len).sum::<usize>() >= 2 {
                let ring = geom::close_cut_ring(&runs, &data);
                let ring = geom::clip_ring(&ring, &cut);
                if ring.len() >= 3 && geom::area(&ring) > 0.01 {
                    *cutter.clipped.entry(kind).or_default() += 1;
                    outers.push((ring, true));
                } else {
                    *cutter.dropped.entry(kind).or_default() += 1;
                }
            } else {
                *cutter.dropped.entry(kind).or_default() += 1;
            }
        } else if outers.is_empty() && lost_outer > 0 {
            *cutter.dropped.entry(kind).or_default() += 1;
        }
        let (inner_rings, _) = assemble_rings(inner_ways);
        let mut holes: Vec<Vec<Vec2>> = inner_rings
            .iter()
            .filter_map(|r| {
                let (runs, missing) = proj.ring_runs(r);
                (!missing && runs.len() == 1 && runs[0].len() >= 3).then(|| runs[0].clone())
            })
            .collect();
        for (outer, clipped) in outers {
            let (mine, rest): (Vec<_>, Vec<_>) = holes
                .into_iter()
                .partition(|h| geom::inside(&outer, geom::interior_point(h)));
            holes = rest;
            shapes.push(Shape {
                osm_id: rel.id,
                poly: Polygon { outer, holes: mine },
                area: rel_area,
                clipped,
            });
        }
    }

    // Outlines their parts cover are left out (Simple 3D Buildings).
    let part_spots: Vec<(Vec2, f64)> = shapes
        .iter()
        .filter(|s| matches!(s.area, Area::Part(_)))
        .map(|s| (geom::interior_point(&s.poly.outer), s.poly.area()))
        .collect();
    let mut outlines_replaced = Vec::new();
    if !part_spots.is_empty() {
        shapes.retain(|s| {
            if !matches!(s.area, Area::Building(_)) {
                return true;
            }
            // The bounding box first: a city has thousands of parts and outlines.
            let (lo, hi) = s
                .poly
                .outer
                .iter()
                .fold((Vec2::MAX, Vec2::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
            let covered: f64 = part_spots
                .iter()
                .filter(|(p, _)| {
                    p.cmpge(lo).all() && p.cmple(hi).all() && geom::inside(&s.poly.outer, *p)
                })
                .map(|(_, a)| a)
                .sum();
            let replaced = covered >= PARTS_REPLACE_OUTLINE * s.poly.area();
            if replaced {
                outlines_replaced.push(s.osm_id);
            }
            !replaced
        });
    }

    let mut soup = TriangleSoup::new();
    soup.geo = Some(frame);
    let mut stats = OsmStats {
        geo: Some(frame),
        data_box,
        cut: [
            xz(Vec2::new(cut.min.x, cut.max.y)),
            xz(Vec2::new(cut.max.x, cut.min.y)),
        ],
        outlines_replaced,
        tunnels: raw.tunnels,
        ..Default::default()
    };
    let (ground, grass, water, tree, building, road, rock) = (
        soup.builtin("ground"),
        soup.builtin("grass"),
        soup.builtin("water"),
        soup.builtin("tree"),
        soup.builtin("building"),
        soup.builtin("road"),
        soup.builtin("rock"),
    );
    let bench = soup.label("bench")?;
    let barrier = soup.label("barrier")?;
    let cut_ring = vec![
        cut.min,
        Vec2::new(cut.max.x, cut.min.y),
        cut.max,
        Vec2::new(cut.min.x, cut.max.y),
    ];
    let cut_poly = Polygon {
        outer: cut_ring,
        holes: Vec::new(),
    };
    if ground_at.dem.is_some() {
        push_terrain(&mut soup, &cut, &ground_at, ground);
    } else {
        push_polygon(&mut soup, &cut_poly, &|_| 0.0, ground, true, f32::INFINITY);
    }

    // The sea: coastline ways joined, cut, and closed along the cut box.
    let coast_ways: Vec<Vec<i64>> = raw
        .lines
        .iter()
        .filter(|(_, l)| *l == Line::Coast)
        .map(|(r, _)| r.clone())
        .collect();
    if !coast_ways.is_empty() {
        let (rings, chains) = assemble_rings(coast_ways);
        let (mut open, mut closed) = (Vec::new(), Vec::new());
        for r in rings {
            let (runs, missing) = proj.ring_runs(&r);
            if !missing && runs.len() == 1 && runs[0].iter().all(|q| cut.contains(*q)) {
                closed.push(runs.into_iter().next().expect("one run"));
            } else {
                // A cut ring becomes open pieces in its own direction: started at a node that
                // is missing or outside the cut box, so no piece begins or ends at the seam.
                let body = &r[..r.len() - 1];
                let k = body
                    .iter()
                    .position(|id| proj.get(id).is_none_or(|q| !cut.contains(q)))
                    .unwrap_or(0);
                let mut line: Vec<i64> = body[k..].iter().chain(&body[..k]).copied().collect();
                line.push(line[0]);
                open.extend(cutter.line(&proj, &line, "coastlines"));
            }
        }
        for c in chains {
            open.extend(cutter.line(&proj, &c, "coastlines"));
        }
        for poly in geom::sea_polygons(&open, &closed, &cut) {
            stats.sea_area += poly.area();
            let y = ground_at.lowest(&poly.outer);
            push_polygon(&mut soup, &poly, &|_| y, water, true, f32::INFINITY);
            stats.sea.push(xz_ring(&poly.outer));
        }
    }

    let mut tree_spots: Vec<(Vec2, f32)> = Vec::new();
    for s in &shapes {
        match s.area {
            Area::Building(h) | Area::Part(h) | Area::Canopy(h) => {
                let canopy = matches!(s.area, Area::Canopy(_));
                let base = ground_at.lowest(&s.poly.outer);
                push_prism(
                    &mut soup,
                    &s.poly,
                    base + h.min,
                    base + h.top,
                    building,
                    !canopy,
                    h.min > 0.0,
                );
                stats.buildings.push(Building {
                    base,
                    osm_id: s.osm_id,
                    outline: xz_ring(&s.poly.outer),
                    holes: s.poly.holes.iter().map(|h| xz_ring(h)).collect(),
                    min_height: h.min,
                    height: h.top,
                    part: matches!(s.area, Area::Part(_)),
                    canopy,
                    clipped: s.clipped,
                });
            }
            Area::Water | Area::Fountain => {
                // Still water is level: at the lowest ground of its shore.
                let y = ground_at.lowest(&s.poly.outer);
                push_polygon(&mut soup, &s.poly, &|_| y, water, true, f32::INFINITY);
                stats.water.push(xz_ring(&s.poly.outer));
                stats.fountains += usize::from(s.area == Area::Fountain);
            }
            Area::Grass => {
                push_polygon(
                    &mut soup,
                    &s.poly,
                    &|p| ground_at.at(p),
                    grass,
                    true,
                    ground_at.step,
                );
                stats.grass.push(xz_ring(&s.poly.outer));
            }
            Area::Rock => {
                push_polygon(
                    &mut soup,
                    &s.poly,
                    &|p| ground_at.at(p),
                    rock,
                    true,
                    ground_at.step,
                );
                stats.rocks += 1;
            }
            Area::Pier => {
                let base = ground_at.lowest(&s.poly.outer);
                push_prism(
                    &mut soup,
                    &s.poly,
                    base + PIER_DECK_HEIGHT - 0.3,
                    base + PIER_DECK_HEIGHT,
                    ground,
                    false,
                    true,
                );
                stats.piers += 1;
            }
            Area::Wood => {
                push_polygon(
                    &mut soup,
                    &s.poly,
                    &|p| ground_at.at(p),
                    grass,
                    true,
                    ground_at.step,
                );
                let pts = &s.poly.outer;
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
                        if geom::inside(pts, p) && !s.poly.holes.iter().any(|h| geom::inside(h, p))
                        {
                            tree_spots.push((p, DEFAULT_TREE_HEIGHT + j.x * 0.3));
                        }
                        x += TREE_SPACING;
                    }
                    y += TREE_SPACING;
                }
                stats.woods += 1;
            }
        }
        limit(&soup)?;
    }
    for (refs, line) in &raw.lines {
        if *line == Line::Coast {
            continue;
        }
        let pieces = cutter.line(&proj, refs, line.kind());
        if pieces.is_empty() {
            continue;
        }
        match *line {
            Line::TreeRow => {
                for pts in &pieces {
                    for w in pts.windows(2) {
                        let n = (w[1].distance(w[0]) / TREE_SPACING).ceil().max(1.0) as usize;
                        for k in 0..n {
                            if tree_spots.len() < MAX_TREES {
                                tree_spots.push((
                                    w[0].lerp(w[1], k as f32 / n as f32),
                                    DEFAULT_TREE_HEIGHT,
                                ));
                            }
                        }
                    }
                }
            }
            Line::Road(w, deck) => {
                for pts in &pieces {
                    let lift = deck.unwrap_or(0.0);
                    push_strip(
                        &mut soup,
                        pts,
                        w,
                        &|p| ground_at.at(p) + lift,
                        road,
                        ground_at.step,
                    );
                }
                stats.roads += 1;
                stats.bridges += usize::from(deck.is_some());
            }
            Line::Stream(w) => {
                for pts in &pieces {
                    push_strip(
                        &mut soup,
                        pts,
                        w,
                        &|p| ground_at.at(p),
                        water,
                        ground_at.step,
                    );
                }
                stats.streams += 1;
            }
            Line::Pier(w) => {
                for pts in &pieces {
                    let y = ground_at.lowest(pts) + PIER_DECK_HEIGHT;
                    push_strip(&mut soup, pts, w, &|_| y, ground, f32::INFINITY);
                }
                stats.piers += 1;
            }
            Line::Barrier(h, hedge) => {
                for pts in &pieces {
                    let label = if hedge { tree } else { barrier };
                    push_wall(&mut soup, pts, h, &|p| ground_at.at(p), label);
                }
                stats.barriers += 1;
            }
            Line::Coast => {}
        }
        limit(&soup)?;
    }
    for &(id, point) in &raw.points {
        let Some(p) = proj.get(&id) else { continue };
        if !cut.contains(p) {
            continue;
        }
        let base = Vec3::new(p.x, ground_at.at(p), -p.y);
        match point {
            Point::Tree(h) => tree_spots.push((p, h)),
            Point::Rock => {
                // Resting on the ground: nothing below y = 0, where the scene's bottom layer
                // starts (a buried half would lower the whole grid).
                soup.push_ellipsoid(base + Vec3::Y * 0.8, Vec3::new(1.0, 0.8, 1.0), 8, rock);
                stats.rocks += 1;
            }
            Point::Bench => {
                soup.push_box(
                    base - Vec3::new(0.9, 0.0, 0.25),
                    base + Vec3::new(0.9, 0.45, 0.25),
                    bench,
                );
                stats.benches += 1;
            }
            Point::Fountain => {
                soup.push_box(
                    base - Vec3::new(0.8, 0.0, 0.8),
                    base + Vec3::new(0.8, 0.5, 0.8),
                    water,
                );
                stats.fountains += 1;
            }
        }
    }
    for &(p, h) in &tree_spots {
        if !cut.contains(p) {
            continue;
        }
        let base = Vec3::new(p.x, ground_at.at(p), -p.y);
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
        stats.trees.push((xz(p), h));
    }
    limit(&soup)?;
    stats.clipped = cutter.clipped;
    stats.dropped = cutter.dropped;
    soup.validate()?;
    Ok((soup, stats))
}

fn limit(soup: &TriangleSoup) -> Result<(), BakeError> {
    if soup.triangles.len() > MAX_TRIANGLES {
        return Err(BakeError::Limit {
            what: "triangle count",
            value: soup.triangles.len() as u64,
            max: MAX_TRIANGLES as u64,
        });
    }
    Ok(())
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

/// Triangulates a polygon with holes (ear clipping) at the heights `y` gives, facing up or
/// down, splitting triangles until no edge is longer than `max_edge` metres (so a draped
/// surface follows the terrain between its outline's vertices).
fn push_polygon(
    soup: &mut TriangleSoup,
    poly: &Polygon,
    y: &dyn Fn(Vec2) -> f32,
    label: LabelId,
    up: bool,
    max_edge: f32,
) {
    let mut flat: Vec<f64> = Vec::new();
    let mut hole_idx = Vec::new();
    let mut pts: Vec<Vec2> = Vec::new();
    for (k, ring) in std::iter::once(&poly.outer).chain(&poly.holes).enumerate() {
        if k > 0 {
            hole_idx.push(pts.len());
        }
        for p in ring {
            flat.extend([f64::from(p.x), f64::from(p.y)]);
            pts.push(*p);
        }
    }
    let Ok(idx) = earcutr::earcut(&flat, &hole_idx, 2) else {
        return;
    };
    for t in idx.chunks_exact(3) {
        let (a, b, c) = (pts[t[0]], pts[t[1]], pts[t[2]]);
        // Counter-clockwise in east-north is clockwise seen from above in x/z (z is south):
        // pick the order whose normal points the way asked.
        let ccw = (b - a).perp_dot(c - a) > 0.0;
        let tri = if ccw == up { [a, b, c] } else { [a, c, b] };
        push_split(soup, tri, y, label, max_edge, 0);
    }
}

/// One triangle of east-north points at heights `y`, split in four while an edge is longer than
/// `max_edge` (at most 6 times).
fn push_split(
    soup: &mut TriangleSoup,
    [a, b, c]: [Vec2; 3],
    y: &dyn Fn(Vec2) -> f32,
    label: LabelId,
    max_edge: f32,
    depth: u32,
) {
    let longest = a.distance(b).max(b.distance(c)).max(c.distance(a));
    if longest > max_edge && depth < 6 {
        let (ab, bc, ca) = ((a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5);
        for t in [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]] {
            push_split(soup, t, y, label, max_edge, depth + 1);
        }
        return;
    }
    let v = |soup: &mut TriangleSoup, p: Vec2| soup.vertex(Vec3::new(p.x, y(p), -p.y));
    let (i, j, k) = (v(soup, a), v(soup, b), v(soup, c));
    soup.tri(i, j, k, label);
}

/// The ground's height under a point (scene y, metres): 0 everywhere without an elevation grid.
struct Ground<'a> {
    dem: Option<&'a Dem>,
    frame: GeoFrame,
    /// Spacing of the terrain mesh and longest edge of draped surfaces, metres.
    step: f32,
}

impl Ground<'_> {
    fn at(&self, p: Vec2) -> f32 {
        match self.dem {
            None => 0.0,
            Some(d) => {
                let (lat, lon, _) =
                    self.frame
                        .to_geo(DVec3::new(f64::from(p.x), 0.0, -f64::from(p.y)));
                d.height(lon, lat) - self.frame.height_m as f32
            }
        }
    }

    /// The lowest ground under any of `pts`.
    fn lowest(&self, pts: &[Vec2]) -> f32 {
        if self.dem.is_none() {
            return 0.0;
        }
        pts.iter()
            .map(|p| self.at(*p))
            .fold(f32::INFINITY, f32::min)
    }
}

/// The lowest height of the grid's cells inside a south, west, north, east box (of all cells if
/// none is inside).
fn lowest_in(d: &Dem, b: [f64; 4]) -> f32 {
    let mut low = f32::INFINITY;
    for j in 0..d.rows {
        let lat = d.origin.1 + d.cell.1 * j as f64;
        if lat < b[0] || lat > b[2] {
            continue;
        }
        for i in 0..d.cols {
            let lon = d.origin.0 + d.cell.0 * i as f64;
            if lon >= b[1] && lon <= b[3] {
                low = low.min(d.heights[j * d.cols + i]);
            }
        }
    }
    if low.is_finite() {
        low
    } else {
        d.heights.iter().copied().fold(f32::INFINITY, f32::min)
    }
}

/// The ground as a height-field mesh over the cut box.
fn push_terrain(soup: &mut TriangleSoup, cut: &Rect, g: &Ground, label: LabelId) {
    let size = cut.max - cut.min;
    let (nx, nz) = (
        ((size.x / g.step).ceil() as usize).clamp(1, 512),
        ((size.y / g.step).ceil() as usize).clamp(1, 512),
    );
    let base = soup.vertices.len() as u32;
    for j in 0..=nz {
        for i in 0..=nx {
            let p = cut.min + size * Vec2::new(i as f32 / nx as f32, j as f32 / nz as f32);
            soup.vertex(Vec3::new(p.x, g.at(p), -p.y));
        }
    }
    let at = |i: usize, j: usize| base + (j * (nx + 1) + i) as u32;
    for j in 0..nz {
        for i in 0..nx {
            // Counter-clockwise in east-north: facing up.
            soup.tri(at(i, j), at(i + 1, j), at(i + 1, j + 1), label);
            soup.tri(at(i, j), at(i + 1, j + 1), at(i, j + 1), label);
        }
    }
}

/// A solid from `min` to `top` (scene heights) over a polygon: a roof, with `floor` a floor (where
/// it floats), and with `walls` the walls round the outline and every courtyard.
fn push_prism(
    soup: &mut TriangleSoup,
    poly: &Polygon,
    min: f32,
    top: f32,
    label: LabelId,
    walls: bool,
    floor: bool,
) {
    push_polygon(soup, poly, &|_| top, label, true, f32::INFINITY);
    if floor {
        push_polygon(soup, poly, &|_| min, label, false, f32::INFINITY);
    }
    if !walls {
        return;
    }
    for ring in std::iter::once(&poly.outer).chain(&poly.holes) {
        for (i, a) in ring.iter().enumerate() {
            let b = ring[(i + 1) % ring.len()];
            soup.push_quad(
                Vec3::new(a.x, min, -a.y),
                Vec3::new(b.x, min, -b.y),
                Vec3::new(b.x, top, -b.y),
                Vec3::new(a.x, top, -a.y),
                label,
            );
        }
    }
}

/// A strip of `width` along a polyline at the heights `y` gives, in pieces no longer than
/// `max_edge` metres.
fn push_strip(
    soup: &mut TriangleSoup,
    pts: &[Vec2],
    width: f32,
    y: &dyn Fn(Vec2) -> f32,
    label: LabelId,
    max_edge: f32,
) {
    // The ground under the last point: each point's height is looked up once (with a grid,
    // a lookup is a geodetic conversion).
    let mut last: Option<(Vec2, f32)> = None;
    for w in pts.windows(2) {
        let d = w[1] - w[0];
        if d.length() < 1e-3 {
            continue;
        }
        let n = d.perp().normalize() * (width * 0.5);
        let k = (d.length() / max_edge).ceil().clamp(1.0, 64.0) as usize;
        let mut ya = match last {
            Some((p, h)) if p == w[0] => h,
            _ => y(w[0]),
        };
        for s in 0..k {
            let (a, b) = (
                w[0] + d * (s as f32 / k as f32),
                w[0] + d * ((s + 1) as f32 / k as f32),
            );
            // A strip's cross-section is level: the height of its centre line.
            let yb = y(b);
            let at = |p: Vec2, h: f32| Vec3::new(p.x, h, -p.y);
            soup.push_quad(
                at(a - n, ya),
                at(b - n, yb),
                at(b + n, yb),
                at(a + n, ya),
                label,
            );
            ya = yb;
            last = Some((b, yb));
        }
    }
}

/// A thin vertical wall of height `h` along a polyline, standing on the heights `base` gives.
fn push_wall(
    soup: &mut TriangleSoup,
    pts: &[Vec2],
    h: f32,
    base: &dyn Fn(Vec2) -> f32,
    label: LabelId,
) {
    for w in pts.windows(2) {
        if w[0].distance(w[1]) < 1e-3 {
            continue;
        }
        let (a, b) = (w[0], w[1]);
        let (ya, yb) = (base(a), base(b));
        soup.push_quad(
            Vec3::new(a.x, ya, -a.y),
            Vec3::new(b.x, yb, -b.y),
            Vec3::new(b.x, yb + h, -b.y),
            Vec3::new(a.x, ya + h, -a.y),
            label,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tags<'a>(t: &'a [(&'a str, &'a str)]) -> Vec<(&'a str, &'a str)> {
        t.to_vec()
    }

    #[test]
    fn building_height_comes_from_height_then_levels_then_default() {
        let h = |t: &[(&str, &str)]| match classify(&tags(t)).0 {
            Some(Area::Building(h)) => h.top,
            _ => -1.0,
        };
        assert_eq!(h(&[("building", "yes"), ("height", "12.5 m")]), 12.5);
        assert_eq!(h(&[("building", "yes"), ("building:levels", "4")]), 12.0);
        assert_eq!(
            h(&[
                ("building", "yes"),
                ("building:levels", "4"),
                ("roof:height", "2")
            ]),
            14.0
        );
        assert_eq!(h(&[("building", "yes")]), DEFAULT_BUILDING_HEIGHT);
        assert_eq!(h(&[("building", "no")]), -1.0);
        assert_eq!(
            classify(&tags(&[("natural", "water")])).0,
            Some(Area::Water)
        );
        assert_eq!(classify(&tags(&[("leisure", "park")])).0, Some(Area::Grass));
    }

    #[test]
    fn lengths_read_units_and_decimal_commas() {
        assert_eq!(parse_length("12"), Some(12.0));
        assert_eq!(parse_length("12,5"), Some(12.5));
        assert_eq!(parse_length(" 7.5 m"), Some(7.5));
        assert!((parse_length("10 ft").unwrap() - 3.048).abs() < 1e-4);
        assert!((parse_length("10'").unwrap() - 3.048).abs() < 1e-4);
        assert!((parse_length("12'6\"").unwrap() - 3.81).abs() < 1e-4);
        assert_eq!(parse_length("tall"), None);
        assert_eq!(parse_length("-3"), None);
        assert_eq!(parse_length("5 km"), None);
    }

    #[test]
    fn parts_floating_parts_and_canopies_get_their_vertical_extent() {
        let part = classify(&tags(&[
            ("building:part", "yes"),
            ("height", "30"),
            ("min_height", "12"),
        ]))
        .0;
        assert_eq!(
            part,
            Some(Area::Part(Heights {
                min: 12.0,
                top: 30.0
            }))
        );
        let levels = classify(&tags(&[
            ("building:part", "yes"),
            ("building:levels", "5"),
            ("building:min_level", "2"),
        ]))
        .0;
        assert_eq!(
            levels,
            Some(Area::Part(Heights {
                min: 6.0,
                top: 15.0
            }))
        );
        let roof = classify(&tags(&[("building", "roof"), ("height", "4")])).0;
        assert_eq!(
            roof,
            Some(Area::Canopy(Heights {
                min: 4.0 - CANOPY_THICKNESS,
                top: 4.0
            }))
        );
    }

    #[test]
    fn tunnels_and_underground_features_are_below_the_surface() {
        assert!(underground(&tags(&[
            ("highway", "primary"),
            ("tunnel", "yes")
        ])));
        assert!(underground(&tags(&[
            ("highway", "service"),
            ("layer", "-1")
        ])));
        assert!(underground(&tags(&[
            ("waterway", "stream"),
            ("tunnel", "culvert")
        ])));
        assert!(!underground(&tags(&[
            ("highway", "service"),
            ("tunnel", "building_passage")
        ])));
        assert!(!underground(&tags(&[
            ("highway", "primary"),
            ("bridge", "yes")
        ])));
        let deck = |layer: &str| match classify(&tags(&[
            ("highway", "primary"),
            ("bridge", "yes"),
            ("layer", layer),
        ]))
        .1
        {
            Some(Line::Road(_, d)) => d,
            _ => None,
        };
        assert_eq!(deck("1"), Some(BRIDGE_DECK_HEIGHT));
        assert_eq!(deck("2"), Some(BRIDGE_DECK_HEIGHT + BRIDGE_LAYER_STEP));
    }

    #[test]
    fn rings_are_assembled_from_open_ways() {
        let (rings, open) = assemble_rings(vec![vec![1, 2, 3], vec![5, 4, 3], vec![5, 1]]);
        assert_eq!(rings.len(), 1);
        assert!(open.is_empty());
        assert_eq!(rings[0].len(), 6);
        assert_eq!(rings[0].first(), rings[0].last());
        // A member lost: one open chain from the rest, grown both ways.
        let (rings, open) = assemble_rings(vec![vec![1, 2, 3], vec![5, 6], vec![3, 4, 5]]);
        assert!(rings.is_empty());
        assert_eq!(open, vec![vec![1, 2, 3, 4, 5, 6]]);
    }

    #[test]
    fn garbage_bytes_are_an_error() {
        assert!(import_osm_bytes(b"\x00\x00\x00\x10not a pbf at all").is_err());
        assert!(import_osm_bytes(b"").is_err());
    }
}
