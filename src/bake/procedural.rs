//! A deterministic procedural campus: rolling terrain with a lake, lawns, a road cross,
//! buildings with flat or gabled roofs, trees (trunk + canopy) and shore rocks.

use super::TriangleSoup;
use glam::{Vec2, Vec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::str::FromStr;

/// Size presets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// 128 m square: unit tests.
    Small,
    /// 512 m square: the paper's campus scale, the default for demos and benchmarks.
    Campus,
    /// 2 km square with many more buildings: stress and benchmarks.
    City,
}

impl FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "small" => Ok(Preset::Small),
            "campus" => Ok(Preset::Campus),
            "city" => Ok(Preset::City),
            _ => Err(format!("unknown preset {s:?} (small, campus, city)")),
        }
    }
}

struct Spec {
    size: f32,
    grid: f32,
    hill: f32,
    lake_radius: f32,
    buildings: usize,
    footprint: (f32, f32),
    height: (f32, f32),
    groves: usize,
    trees: usize,
    rocks: usize,
}

fn spec(p: Preset) -> Spec {
    match p {
        Preset::Small => Spec {
            size: 128.0,
            grid: 2.0,
            hill: 0.8,
            lake_radius: 16.0,
            buildings: 3,
            footprint: (10.0, 18.0),
            height: (6.0, 14.0),
            groves: 3,
            trees: 30,
            rocks: 4,
        },
        Preset::Campus => Spec {
            size: 512.0,
            grid: 4.0,
            hill: 2.0,
            lake_radius: 45.0,
            buildings: 24,
            footprint: (16.0, 40.0),
            height: (8.0, 30.0),
            groves: 14,
            trees: 300,
            rocks: 10,
        },
        Preset::City => Spec {
            size: 2048.0,
            grid: 8.0,
            hill: 4.0,
            lake_radius: 110.0,
            buildings: 220,
            footprint: (20.0, 60.0),
            height: (10.0, 90.0),
            groves: 40,
            trees: 1500,
            rocks: 20,
        },
    }
}

/// Where things are on a generated campus (metres, scene frame; x/z in `[-size/2, size/2]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Edge of the square terrain.
    pub size: f32,
    /// Lake centre (x, z).
    pub lake_center: Vec2,
    /// Lake radius where the bowl reaches the water level.
    pub lake_radius: f32,
    /// Height of the water surface.
    pub water_level: f32,
    /// Building boxes (min, max), roofs excluded.
    pub buildings: Vec<(Vec3, Vec3)>,
    /// Tree trunk bases.
    pub trees: Vec<Vec3>,
    /// Road centre lines as (x = const or z = const, half width): `(along_x, coordinate, half)`.
    pub roads: Vec<(bool, f32, f32)>,
    terrain: Terrain,
}

/// Nearest a standing user may be to a building's footprint, metres (see [`Layout::standing_eye`]).
pub const STANDING_MARGIN: f32 = 6.0;

impl Layout {
    /// Terrain height at (x, z), metres (before buildings and water).
    pub fn ground_height(&self, x: f32, z: f32) -> f32 {
        self.terrain.height(x, z)
    }

    /// The eye of a user standing on the terrain at (x, z), `eye_height` metres above the
    /// ground (callers pass `plan::pose::EYE_HEIGHT`; the bake half does not reach the planner).
    pub fn eye_at(&self, x: f32, z: f32, eye_height: f32) -> Vec3 {
        Vec3::new(x, self.ground_height(x, z) + eye_height, z)
    }

    /// The eye of a user standing at (x, z) (`eye_height` above the ground) if that is open
    /// ground where people stand: the eye
    /// is in a flyable leaf of `scene` (free, open to the sky, clear of geometry) and no
    /// building footprint is within [`STANDING_MARGIN`]. The one placement rule of the demo,
    /// the benchmarks and the tests.
    pub fn standing_eye(
        &self,
        scene: &crate::scene::Scene,
        x: f32,
        z: f32,
        eye_height: f32,
    ) -> Option<Vec3> {
        let eye = self.eye_at(x, z, eye_height);
        let o = scene.octree();
        let m = STANDING_MARGIN;
        let clear = self
            .buildings
            .iter()
            .all(|(lo, hi)| !(x > lo.x - m && x < hi.x + m && z > lo.z - m && z < hi.z + m));
        (clear && o.locate(eye).is_some_and(|l| o.is_flyable(l))).then_some(eye)
    }
}

#[derive(Clone, Debug, PartialEq)]
struct Terrain {
    waves: Vec<(f32, f32, f32, f32, f32)>,
    lake_center: Vec2,
    lake_r: f32,
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Depth of the lake bowl below the surrounding terrain, metres.
const BOWL_DEPTH: f32 = 4.0;
/// Water surface height, metres (the terrain is flattened to 0 around the lake).
const WATER_LEVEL: f32 = -1.0;

impl Terrain {
    fn height(&self, x: f32, z: f32) -> f32 {
        let d = Vec2::new(x, z).distance(self.lake_center) / self.lake_r;
        let base: f32 = self
            .waves
            .iter()
            .map(|&(a, fx, px, fz, pz)| a * (fx * x + px).sin() * (fz * z + pz).sin())
            .sum();
        base * smoothstep(1.2, 2.2, d) - BOWL_DEPTH * (1.0 - smoothstep(0.55, 1.25, d))
    }
}

/// Generates the scene for a preset and seed. Same inputs, same triangles.
pub fn generate(preset: Preset, seed: u64) -> TriangleSoup {
    generate_with_layout(preset, seed).0
}

/// Generates the scene and reports where its features are (for demos and tests).
pub fn generate_with_layout(preset: Preset, seed: u64) -> (TriangleSoup, Layout) {
    let sp = spec(preset);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let half = sp.size * 0.5;
    let lake_center = Vec2::new(
        rng.random_range(-0.3..-0.15) * sp.size,
        rng.random_range(0.12..0.28) * sp.size,
    );
    let waves = (0..4)
        .map(|k| {
            let f = std::f32::consts::TAU / (sp.size / (1.5 + k as f32 * 1.3));
            (
                sp.hill / (1.0 + k as f32),
                f * rng.random_range(0.8..1.2),
                rng.random_range(0.0..std::f32::consts::TAU),
                f * rng.random_range(0.8..1.2),
                rng.random_range(0.0..std::f32::consts::TAU),
            )
        })
        .collect();
    let terrain = Terrain {
        waves,
        lake_center,
        lake_r: sp.lake_radius,
    };
    let roads = vec![
        (true, rng.random_range(-0.08..0.0) * sp.size, 4.0),
        (false, rng.random_range(0.05..0.15) * sp.size, 4.0),
    ];
    let on_road = |p: Vec2, margin: f32| {
        roads.iter().any(|&(along_x, c, w)| {
            let v = if along_x { p.y } else { p.x };
            (v - c).abs() < w + margin
        })
    };
    let lake_dist = |p: Vec2| p.distance(lake_center) / sp.lake_radius;

    let mut soup = TriangleSoup::new();
    let (ground, grass, water, tree, building, road, rock) = (
        soup.builtin("ground"),
        soup.builtin("grass"),
        soup.builtin("water"),
        soup.builtin("tree"),
        soup.builtin("building"),
        soup.builtin("road"),
        soup.builtin("rock"),
    );

    // Buildings first, so the lawn labelling can leave plazas around them.
    let mut buildings: Vec<(Vec3, Vec3)> = Vec::new();
    let mut attempts = 0;
    while buildings.len() < sp.buildings && attempts < sp.buildings * 200 {
        attempts += 1;
        let w = rng.random_range(sp.footprint.0..sp.footprint.1);
        let d = rng.random_range(sp.footprint.0..sp.footprint.1);
        let c = Vec2::new(
            rng.random_range(-half + w..half - w),
            rng.random_range(-half + d..half - d),
        );
        let (lo, hi) = (c - Vec2::new(w, d) * 0.5, c + Vec2::new(w, d) * 0.5);
        let corners = [lo, hi, Vec2::new(lo.x, hi.y), Vec2::new(hi.x, lo.y), c];
        if corners
            .iter()
            .any(|&p| lake_dist(p) < 1.6 || on_road(p, 6.0))
            || roads.iter().any(|&(along_x, rc, rw)| {
                let (a, b) = if along_x { (lo.y, hi.y) } else { (lo.x, hi.x) };
                a < rc + rw + 6.0 && b > rc - rw - 6.0
            })
            || buildings.iter().any(|(bl, bh)| {
                lo.x < bh.x + 12.0 && hi.x > bl.x - 12.0 && lo.y < bh.z + 12.0 && hi.y > bl.z - 12.0
            })
        {
            continue;
        }
        let h = rng.random_range(sp.height.0..sp.height.1);
        let base = corners
            .iter()
            .map(|p| terrain.height(p.x, p.y))
            .fold(f32::INFINITY, f32::min)
            - 1.0;
        buildings.push((
            Vec3::new(lo.x, base, lo.y),
            Vec3::new(hi.x, base + 1.0 + h, hi.y),
        ));
    }
    let near_building = |p: Vec2, m: f32| {
        buildings
            .iter()
            .any(|(bl, bh)| p.x > bl.x - m && p.x < bh.x + m && p.y > bl.z - m && p.y < bh.z + m)
    };

    // Terrain grid with labels per quad, water quads where the bowl dips below the water level.
    let n = (sp.size / sp.grid).round() as u32;
    let at = |i: u32, j: u32| Vec2::new(-half + i as f32 * sp.grid, -half + j as f32 * sp.grid);
    let base_index = soup.vertices.len() as u32;
    for j in 0..=n {
        for i in 0..=n {
            let p = at(i, j);
            soup.vertex(Vec3::new(p.x, terrain.height(p.x, p.y), p.y));
        }
    }
    let vid = |i: u32, j: u32| base_index + j * (n + 1) + i;
    let mut min_h = f32::INFINITY;
    for j in 0..n {
        for i in 0..n {
            let c = at(i, j) + Vec2::splat(sp.grid * 0.5);
            let label = if on_road(c, 0.0) {
                road
            } else if lake_dist(c) < 1.4 || near_building(c, 5.0) {
                ground
            } else {
                grass
            };
            soup.tri(vid(i, j), vid(i, j + 1), vid(i + 1, j + 1), label);
            soup.tri(vid(i, j), vid(i + 1, j + 1), vid(i + 1, j), label);
            let hs = [vid(i, j), vid(i + 1, j), vid(i, j + 1), vid(i + 1, j + 1)]
                .map(|v| soup.vertices[v as usize].y);
            min_h = hs.iter().fold(min_h, |m, &h| m.min(h));
            // Only the lake holds water; low ground elsewhere stays dry.
            if lake_dist(c) < 1.5 && hs.iter().any(|&h| h < WATER_LEVEL) {
                let (a, b) = (at(i, j), at(i + 1, j + 1));
                let y = WATER_LEVEL;
                soup.push_quad(
                    Vec3::new(a.x, y, a.y),
                    Vec3::new(a.x, y, b.y),
                    Vec3::new(b.x, y, b.y),
                    Vec3::new(b.x, y, a.y),
                    water,
                );
            }
        }
    }
    // Skirts down to the lowest point seal the space under the terrain from the sky: the bake
    // never floods free space through the root's bottom layer (see `bake::mark_open`).
    let floor = min_h - 2.0;
    for k in 0..n {
        for (a, b) in [
            (vid(k, 0), vid(k + 1, 0)),
            (vid(k + 1, n), vid(k, n)),
            (vid(0, k + 1), vid(0, k)),
            (vid(n, k), vid(n, k + 1)),
        ] {
            let (pa, pb) = (soup.vertices[a as usize], soup.vertices[b as usize]);
            soup.push_quad(
                pa,
                pb,
                Vec3::new(pb.x, floor, pb.z),
                Vec3::new(pa.x, floor, pa.z),
                ground,
            );
        }
    }
    for (k, (lo, hi)) in buildings.iter().enumerate() {
        soup.push_box(*lo, *hi, building);
        if k % 3 == 0 {
            // Gabled roof along the longer side.
            let ridge_h = ((hi.x - lo.x).min(hi.z - lo.z) * 0.3).min(8.0);
            let y0 = hi.y;
            let y1 = hi.y + ridge_h;
            if hi.x - lo.x >= hi.z - lo.z {
                let zm = (lo.z + hi.z) * 0.5;
                let (a, b, c, d) = (
                    Vec3::new(lo.x, y0, lo.z),
                    Vec3::new(hi.x, y0, lo.z),
                    Vec3::new(hi.x, y0, hi.z),
                    Vec3::new(lo.x, y0, hi.z),
                );
                let (r0, r1) = (Vec3::new(lo.x, y1, zm), Vec3::new(hi.x, y1, zm));
                soup.push_quad(a, r0, r1, b, building);
                soup.push_quad(d, c, r1, r0, building);
                soup.push_triangle(a, d, r0, building);
                soup.push_triangle(b, r1, c, building);
            } else {
                let xm = (lo.x + hi.x) * 0.5;
                let (a, b, c, d) = (
                    Vec3::new(lo.x, y0, lo.z),
                    Vec3::new(hi.x, y0, lo.z),
                    Vec3::new(hi.x, y0, hi.z),
                    Vec3::new(lo.x, y0, hi.z),
                );
                let (r0, r1) = (Vec3::new(xm, y1, lo.z), Vec3::new(xm, y1, hi.z));
                soup.push_quad(a, d, r1, r0, building);
                soup.push_quad(b, r0, r1, c, building);
                soup.push_triangle(a, r0, b, building);
                soup.push_triangle(d, c, r1, building);
            }
        }
    }

    // Trees: groves on lawns and a row along each road.
    let mut trees: Vec<Vec3> = Vec::new();
    let free_spot = |p: Vec2, trees: &[Vec3]| {
        p.x.abs() < half - 4.0
            && p.y.abs() < half - 4.0
            && lake_dist(p) > 1.25
            && !on_road(p, 2.5)
            && !near_building(p, 4.0)
            && trees.iter().all(|t| Vec2::new(t.x, t.z).distance(p) > 6.0)
    };
    let per_grove = (sp.trees * 2 / 3) / sp.groves.max(1);
    let mut tries = 0;
    let mut groves = 0;
    while groves < sp.groves && tries < sp.groves * 100 {
        tries += 1;
        let c = Vec2::new(rng.random_range(-half..half), rng.random_range(-half..half));
        if !free_spot(c, &trees) {
            continue;
        }
        groves += 1;
        for _ in 0..per_grove * 4 {
            let p = c + Vec2::new(rng.random_range(-18.0..18.0), rng.random_range(-18.0..18.0));
            if free_spot(p, &trees) {
                trees.push(Vec3::new(p.x, terrain.height(p.x, p.y), p.y));
            }
            if trees.len() >= groves * per_grove {
                break;
            }
        }
    }
    for &(along_x, c, w) in &roads {
        let mut s = -half + 10.0;
        while s < half - 10.0 && trees.len() < sp.trees {
            for side in [-1.0, 1.0] {
                let p = if along_x {
                    Vec2::new(s, c + side * (w + 3.5))
                } else {
                    Vec2::new(c + side * (w + 3.5), s)
                };
                if free_spot(p, &trees) {
                    trees.push(Vec3::new(p.x, terrain.height(p.x, p.y), p.y));
                }
            }
            s += 14.0;
        }
    }
    for t in &trees {
        let trunk_h = rng.random_range(3.0..5.0);
        soup.push_box(
            *t - Vec3::new(0.3, 0.5, 0.3),
            *t + Vec3::new(0.3, trunk_h, 0.3),
            tree,
        );
        let r = Vec3::new(
            rng.random_range(2.5..4.0),
            rng.random_range(2.0..3.5),
            rng.random_range(2.5..4.0),
        );
        soup.push_ellipsoid(*t + Vec3::new(0.0, trunk_h + r.y * 0.6, 0.0), r, 8, tree);
    }
    for k in 0..sp.rocks {
        let ang = std::f32::consts::TAU * (k as f32 + rng.random_range(0.0..0.5)) / sp.rocks as f32;
        let p = lake_center
            + Vec2::new(ang.cos(), ang.sin()) * sp.lake_radius * rng.random_range(1.3..1.5);
        let r = Vec3::new(
            rng.random_range(0.8..1.6),
            rng.random_range(0.6..1.0),
            rng.random_range(0.8..1.6),
        );
        soup.push_ellipsoid(
            Vec3::new(p.x, terrain.height(p.x, p.y) + r.y * 0.4, p.y),
            r,
            6,
            rock,
        );
    }
    let layout = Layout {
        size: sp.size,
        lake_center,
        lake_radius: sp.lake_radius,
        water_level: WATER_LEVEL,
        buildings,
        trees,
        roads,
        terrain,
    };
    (soup, layout)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_soup_other_seed_other_soup() {
        let a = generate(Preset::Small, 3);
        assert_eq!(a, generate(Preset::Small, 3));
        assert_ne!(a, generate(Preset::Small, 4));
    }

    #[test]
    fn campus_has_every_feature() {
        let (soup, layout) = generate_with_layout(Preset::Campus, 1);
        assert!(
            layout.buildings.len() >= 15,
            "{} buildings",
            layout.buildings.len()
        );
        assert!(layout.trees.len() >= 150, "{} trees", layout.trees.len());
        for name in [
            "ground", "grass", "water", "tree", "building", "road", "rock",
        ] {
            let id = soup.label_set.id(name).unwrap();
            assert!(soup.labels.contains(&id), "no {name} triangles");
        }
        let (lo, hi) = soup.bounds().unwrap();
        assert!((hi.x - lo.x - 512.0).abs() < 1.0 && (hi.z - lo.z - 512.0).abs() < 1.0);
        // The lake bowl is below the water level at its centre.
        let c = layout.lake_center;
        assert!(layout.ground_height(c.x, c.y) < layout.water_level - 1.0);
    }
}
