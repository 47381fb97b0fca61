//! Visibility of leaves from the user (paper eq. 8): frustum culling, then occlusion of the
//! eight corners (1 each) and the centre (8).
//!
//! Occlusion is answered from a per-pose depth map: the scene's triangles are rasterised
//! once into a small perspective depth buffer covering the user's frustum, and each sample
//! point is then a projection and one lookup instead of a ray cast. A point counts as seen if
//! it lies in the frustum and no surface nearer than it (with a 0.3 % + 5 cm tolerance, for
//! points lying on a surface) covers its pixel. The tests check it against exact ray casts.

use super::params::ViewerCombine;
use super::pose::{Frustum, UserPose};
use super::prepared::Prepared;
use crate::scene::{LeafId, Scene};
use glam::{Vec2, Vec3};

/// Relative depth tolerance of a depth-map lookup (measured best against exact rays: a
/// larger one lets grazing ground hide less than it does, a 3×3 far-spread more so).
const REL_BIAS: f32 = 0.003;
/// Absolute depth tolerance of a depth-map lookup, metres.
const ABS_BIAS: f32 = 0.05;

/// A perspective depth buffer of the scene seen from one pose.
#[derive(Clone, Debug)]
pub struct DepthMap {
    frustum: Frustum,
    w: usize,
    h: usize,
    /// 1 / view depth per pixel (0 = nothing drawn: open sky).
    inv_depth: Vec<f32>,
    /// The world's unit axes in camera space (z = depth): rotated once per map instead of
    /// three times per [`DepthMap::sigma`], the same numbers.
    axes: [Vec3; 3],
}

impl DepthMap {
    /// Rasterises the scene's triangles as seen from `pose` into `width` × (`width` / aspect)
    /// pixels.
    pub fn render(scene: &Scene, pose: &UserPose, width: u32) -> DepthMap {
        let mut map = DepthMap::blank(pose, width);
        let m = scene.mesh();
        let cam: Vec<Vec3> = m
            .vertices
            .iter()
            .map(|&v| map.frustum.to_camera(v))
            .collect();
        for t in &m.triangles {
            map.draw([cam[t[0] as usize], cam[t[1] as usize], cam[t[2] as usize]]);
        }
        map
    }

    /// As [`DepthMap::render`], skipping whole tiles of triangles outside the frustum.
    pub fn render_tiled(
        scene: &Scene,
        prepared: &Prepared,
        pose: &UserPose,
        width: u32,
    ) -> DepthMap {
        let mut map = DepthMap::blank(pose, width);
        // A tile's triangles are in increasing order: the piece cursor seldom searches.
        let mut piece = 0;
        for tile in &prepared.tiles {
            if !map.box_may_be_seen(tile.lo, tile.hi) {
                continue;
            }
            for &t in &prepared.tile_triangles[tile.range.start as usize..tile.range.end as usize] {
                let v = scene
                    .mesh
                    .triangle(t as usize, &mut piece)
                    .map(|p| map.frustum.to_camera(p));
                map.draw(v);
            }
        }
        map
    }

    fn blank(pose: &UserPose, width: u32) -> DepthMap {
        let w = width.max(4) as usize;
        let h = ((width as f32 / pose.aspect).round() as usize).max(4);
        let frustum = pose.frustum();
        let axes = [Vec3::X, Vec3::Y, Vec3::Z].map(|d| {
            let r = frustum.inv * d;
            Vec3::new(r.x, r.y, -r.z)
        });
        DepthMap {
            frustum,
            w,
            h,
            inv_depth: vec![0.0; w * h],
            axes,
        }
    }

    /// `false` only if the box is certainly outside the frustum (all corners beyond one plane).
    fn box_may_be_seen(&self, lo: Vec3, hi: Vec3) -> bool {
        let f = &self.frustum;
        let c: [Vec3; 8] = std::array::from_fn(|k| {
            f.to_camera(Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            ))
        });
        let all = |g: &dyn Fn(&Vec3) -> bool| c.iter().all(g);
        !(all(&|p| p.z < f.near)
            || all(&|p| p.z > f.far)
            || all(&|p| p.x > p.z * f.tan_h)
            || all(&|p| -p.x > p.z * f.tan_h)
            || all(&|p| p.y > p.z * f.tan_v)
            || all(&|p| -p.y > p.z * f.tan_v))
    }

    /// The frustum of the pose this map was rendered from.
    pub fn frustum(&self) -> &Frustum {
        &self.frustum
    }

    fn draw(&mut self, v: [Vec3; 3]) {
        let f = &self.frustum;
        // Trivial rejects: behind the near plane, beyond far, or wholly off one side.
        if v.iter().all(|p| p.z < f.near) || v.iter().all(|p| p.z > f.far) {
            return;
        }
        let side = |g: &dyn Fn(&Vec3) -> bool| v.iter().all(g);
        if side(&|p| p.x > p.z * f.tan_h)
            || side(&|p| -p.x > p.z * f.tan_h)
            || side(&|p| p.y > p.z * f.tan_v)
            || side(&|p| -p.y > p.z * f.tan_v)
        {
            return;
        }
        // Clip against the near plane (Sutherland–Hodgman, at most 4 vertices).
        let mut poly: [Vec3; 4] = [Vec3::ZERO; 4];
        let mut n = 0;
        for i in 0..3 {
            let (a, b) = (v[i], v[(i + 1) % 3]);
            let (ia, ib) = (a.z >= f.near, b.z >= f.near);
            if ia {
                poly[n] = a;
                n += 1;
            }
            if ia != ib {
                let t = (f.near - a.z) / (b.z - a.z);
                poly[n] = a + (b - a) * t;
                n += 1;
            }
        }
        let (w, h) = (self.w as f32, self.h as f32);
        let mut s = [(Vec2::ZERO, 0.0f32); 4];
        for i in 0..n {
            let p = poly[i];
            let x = (p.x / (p.z * f.tan_h) + 1.0) * 0.5 * w;
            let y = (1.0 - p.y / (p.z * f.tan_v)) * 0.5 * h;
            s[i] = (Vec2::new(x, y), 1.0 / p.z);
        }
        for k in 1..n.saturating_sub(1) {
            self.fill(s[0], s[k], s[k + 1]);
        }
    }

    /// The pixels a screen triangle may cover — columns `x0..=x1`, rows `y0..=y1`, as
    /// `(x0, x1, y0, y1)` — and the reciprocal of its doubled signed area; `None` if it has no
    /// area or lies off the map.
    fn pixel_box(
        &self,
        a: (Vec2, f32),
        b: (Vec2, f32),
        c: (Vec2, f32),
    ) -> Option<(usize, usize, usize, usize, f32)> {
        let area = (b.0 - a.0).perp_dot(c.0 - a.0);
        if area.abs() < 1e-12 {
            return None;
        }
        let lo = a.0.min(b.0).min(c.0);
        let hi = a.0.max(b.0).max(c.0);
        let x0 = (lo.x - 0.5).ceil().max(0.0) as usize;
        let y0 = (lo.y - 0.5).ceil().max(0.0) as usize;
        let x1 = ((hi.x - 0.5).floor() as isize).min(self.w as isize - 1);
        let y1 = ((hi.y - 0.5).floor() as isize).min(self.h as isize - 1);
        // Compared as unsigned: a start far right of the map saturates to `usize::MAX`.
        if x1 < 0 || y1 < 0 || x0 > x1 as usize || y0 > y1 as usize {
            return None;
        }
        Some((x0, x1 as usize, y0, y1 as usize, 1.0 / area))
    }

    fn fill(&mut self, a: (Vec2, f32), b: (Vec2, f32), c: (Vec2, f32)) {
        let Some((x0, x1, y0, y1, inv_area)) = self.pixel_box(a, b, c) else {
            return;
        };
        let (cb, ac) = (c.0 - b.0, a.0 - c.0);
        for y in y0..=y1 {
            let py = y as f32 + 0.5;
            let row = &mut self.inv_depth[y * self.w + x0..=y * self.w + x1];
            // Without branches, so the compiler runs several pixels at once; the same
            // arithmetic per pixel as one at a time.
            for (x, d) in (x0..).zip(row.iter_mut()) {
                let p = Vec2::new(x as f32 + 0.5, py);
                let w0 = cb.perp_dot(p - b.0) * inv_area;
                let w1 = ac.perp_dot(p - c.0) * inv_area;
                let w2 = 1.0 - w0 - w1;
                let z = w0 * a.1 + w1 * b.1 + w2 * c.1;
                let inside = (w0 >= 0.0) & (w1 >= 0.0) & (w2 >= 0.0);
                *d = if inside & (z > *d) { z } else { *d };
            }
        }
    }

    /// `true` if `p` is inside the frustum and no surface nearer than it covers it.
    #[inline]
    pub fn point_visible(&self, p: Vec3) -> bool {
        self.camera_point_visible(self.frustum.to_camera(p))
    }

    /// [`DepthMap::point_visible`] for a point already in camera space (z = depth).
    #[inline]
    fn camera_point_visible(&self, c: Vec3) -> bool {
        let f = &self.frustum;
        if !(c.z >= f.near && c.z <= f.far) {
            return false;
        }
        let (sx, sy) = (c.x / (c.z * f.tan_h), c.y / (c.z * f.tan_v));
        if !(sx.abs() <= 1.0 && sy.abs() <= 1.0) {
            return false;
        }
        let x = (((sx + 1.0) * 0.5 * self.w as f32) as usize).min(self.w - 1);
        let y = (((1.0 - sy) * 0.5 * self.h as f32) as usize).min(self.h - 1);
        let far_inv = self.inv_depth[y * self.w + x];
        far_inv == 0.0 || c.z <= (1.0 / far_inv) * (1.0 + REL_BIAS) + ABS_BIAS
    }

    /// Visibility σ of a leaf in `[0, 16]` (eq. 8): 1 per visible corner, 8 for the centre.
    pub fn sigma(&self, scene: &Scene, leaf: LeafId) -> u32 {
        let (lo, hi) = scene.octree().leaf_bounds(leaf);
        let s = hi.x - lo.x;
        // Camera-space corners from one transformed corner and the three rotated edges.
        let c0 = self.frustum.to_camera(lo);
        let [ex, ey, ez] = self.axes.map(|a| a * s);
        let mut n = 0;
        for k in 0..8 {
            let mut c = c0;
            if k & 1 != 0 {
                c += ex;
            }
            if k & 2 != 0 {
                c += ey;
            }
            if k & 4 != 0 {
                c += ez;
            }
            n += u32::from(self.camera_point_visible(c));
        }
        n + 8 * u32::from(self.camera_point_visible(c0 + (ex + ey + ez) * 0.5))
    }
}

/// Exact visibility σ of a leaf by ray casts against the triangles (the reference).
pub fn sigma_exact(scene: &Scene, pose: &UserPose, leaf: LeafId) -> u32 {
    let f = pose.frustum();
    let (lo, hi) = scene.octree().leaf_bounds(leaf);
    let seen = |p: Vec3| f.contains(p) && !scene.segment_occluded_exact(pose.eye, p);
    let mut s = 0;
    for k in 0..8 {
        let c = Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        s += u32::from(seen(c));
    }
    s + 8 * u32::from(seen((lo + hi) * 0.5))
}

/// Lazily computed, memoised visibility cost `C_v` (eq. 8) per leaf for one or more viewers.
#[derive(Clone, Debug)]
pub struct Visibility {
    maps: Vec<DepthMap>,
    combine: ViewerCombine,
    /// `C_v` per leaf; NaN until first asked.
    cache: super::scratch::Memo,
}

impl Visibility {
    /// Renders a depth map per viewer. Nothing per leaf is computed yet.
    pub fn new(
        scene: &Scene,
        prepared: &Prepared,
        viewers: &[UserPose],
        combine: ViewerCombine,
        width: u32,
    ) -> Visibility {
        Visibility {
            maps: viewers
                .iter()
                .map(|p| DepthMap::render_tiled(scene, prepared, p, width))
                .collect(),
            combine,
            cache: super::scratch::Memo::new(scene.octree().leaf_count()),
        }
    }
    /// The depth maps, one per viewer.
    pub fn maps(&self) -> &[DepthMap] {
        &self.maps
    }
    /// `C_v(v) = (V_max − σ_v) / V_max` in `[0, 1]` (0 = fully visible).
    #[inline]
    pub fn cost(&mut self, scene: &Scene, leaf: LeafId) -> f32 {
        let c = self.cache.get(leaf as usize);
        if !c.is_nan() {
            return c;
        }
        let sig = self.maps.iter().map(|m| m.sigma(scene, leaf) as f32);
        let s = match self.combine {
            ViewerCombine::Best => sig.fold(0.0, f32::max),
            ViewerCombine::Mean => sig.sum::<f32>() / self.maps.len().max(1) as f32,
        };
        let c = (16.0 - s) / 16.0;
        self.cache.set(leaf as usize, c);
        c
    }
    /// `true` if `p` is seen by the first viewer (in frustum, not covered).
    pub fn point_visible(&self, p: Vec3) -> bool {
        self.maps.iter().any(|m| m.point_visible(p))
    }
}

// The fixtures are baked: without the bake half (the Miri layer) there is nothing to test here.
#[cfg(all(test, feature = "bake"))]
mod tests {
    use super::*;
    use crate::plan::pose::EYE_HEIGHT;
    use crate::testutil::small;
    use rand::{RngExt, SeedableRng};

    /// The fill before it ran without branches: over the same pixels, one at a time,
    /// skipping those outside.
    fn fill_one_at_a_time(m: &mut DepthMap, a: (Vec2, f32), b: (Vec2, f32), c: (Vec2, f32)) {
        let Some((x0, x1, y0, y1, inv_area)) = m.pixel_box(a, b, c) else {
            return;
        };
        for y in y0..=y1 {
            for x in x0..=x1 {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let w0 = (c.0 - b.0).perp_dot(p - b.0) * inv_area;
                let w1 = (a.0 - c.0).perp_dot(p - c.0) * inv_area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * a.1 + w1 * b.1 + w2 * c.1;
                let d = &mut m.inv_depth[y * m.w + x];
                if z > *d {
                    *d = z;
                }
            }
        }
    }

    /// Regression (found by the `live` fuzz target): a triangle whose box starts far right of
    /// the map made the start column saturate and a row slice out of range.
    #[test]
    fn a_triangle_far_right_of_the_map_draws_nothing() {
        let pose = UserPose::looking(Vec3::ZERO, 0.0, 0.0);
        let mut m = DepthMap::blank(&pose, 320);
        // From the first row, where the start's index is the saturated column itself.
        let far = Vec2::new(f32::INFINITY, 0.2);
        m.fill(
            (far, 1.0),
            (Vec2::new(1e30, 3.0), 1.0),
            (Vec2::new(1e30, 0.2), 1.0),
        );
        m.fill(
            (Vec2::new(1e30, 0.0), 1.0),
            (Vec2::new(2e30, 50.0), 1.0),
            (Vec2::new(3e30, 9.0), 1.0),
        );
        assert!(m.inv_depth.iter().all(|&z| z == 0.0));
    }

    /// The depth map is bit for bit the one the per-pixel fill drew: 40 maps of 300 random
    /// triangles each, small and large, partly off screen, thin and degenerate, both windings.
    #[test]
    fn the_branch_free_fill_draws_the_same_bits_as_one_pixel_at_a_time() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let pose = UserPose::looking(Vec3::ZERO, 0.0, 0.0);
        let mut covered = 0usize;
        for _ in 0..40 {
            let (mut got, mut want) = (DepthMap::blank(&pose, 320), DepthMap::blank(&pose, 320));
            let (w, h) = (got.w as f32, got.h as f32);
            for _ in 0..300 {
                let size = [2.0f32, 12.0, 80.0, 400.0][rng.random_range(0..4usize)];
                let o = Vec2::new(
                    rng.random_range(-20.0..w + 20.0),
                    rng.random_range(-20.0..h + 20.0),
                );
                let mut v = || {
                    let p =
                        o + Vec2::new(rng.random_range(-size..size), rng.random_range(-size..size));
                    (p, rng.random_range(0.001f32..2.0))
                };
                let (mut a, b, mut c) = (v(), v(), v());
                match rng.random_range(0..20) {
                    // On the line through a and b: no area.
                    0 | 1 => c = (a.0 + (b.0 - a.0) * 0.3, c.1),
                    // A vertex far off (a point just in front of the eye projects there).
                    2 => a.0.x = [1e30, -1e30, f32::INFINITY][rng.random_range(0..3usize)],
                    3 => a.0 = Vec2::splat(1e30),
                    _ => {}
                }
                got.fill(a, b, c);
                fill_one_at_a_time(&mut want, a, b, c);
            }
            let bits = |m: &DepthMap| m.inv_depth.iter().map(|z| z.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want));
            covered += got.inv_depth.iter().filter(|&&z| z > 0.0).count();
        }
        assert!(covered > 40 * 320 * 100, "{covered} pixels drawn");
    }

    /// What the planner uses — [`DepthMap::render_tiled`] at the planner's 320 px and
    /// [`DepthMap::sigma`] — against [`sigma_exact`], leaf by leaf: every free leaf whose box
    /// may be seen, on three small campuses from four standing poses each.
    #[test]
    fn planner_sigma_from_the_tiled_320_px_map_agrees_with_exact_rays_leaf_by_leaf() {
        let mut leaves = 0usize;
        let mut seen = 0usize;
        let mut equal = 0usize;
        let mut close = 0usize;
        let mut abs_err = 0u64;
        let mut worst = 0u32;
        let mut centre_differs = 0usize;
        let mut n_poses = 0usize;
        for seed in [1u64, 4, 7, 9] {
            let f = small(seed);
            let (s, layout) = (&f.scene, &f.layout);
            let prep = Prepared::new(s);
            let o = s.octree();
            let c = layout.lake_center;
            let spots = [
                (30.0f32, 0.0f32, 90.0f32),
                (-25.0, 10.0, 270.0),
                (0.0, 35.0, 0.0),
                (10.0, -35.0, 160.0),
                (45.0, 30.0, 40.0),
                (-40.0, -30.0, 210.0),
            ];
            let poses: Vec<UserPose> = spots
                .iter()
                .filter_map(|&(dx, dz, yaw)| {
                    let eye = layout.standing_eye(s, c.x + dx, c.y + dz, EYE_HEIGHT)?;
                    Some(UserPose::looking(eye, yaw, 3.0))
                })
                .collect();
            assert!(poses.len() >= 4, "seed {seed}: {} poses", poses.len());
            n_poses += poses.len();
            for pose in &poses {
                let map = DepthMap::render_tiled(s, &prep, pose, 320);
                let untiled = DepthMap::render(s, pose, 320);
                // Skipping tiles outside the frustum drops nothing the view holds.
                assert_eq!(map.inv_depth, untiled.inv_depth, "seed {seed}: {pose:?}");
                let frustum = pose.frustum();
                for l in 0..o.leaf_count() as LeafId {
                    let (lo, hi) = o.leaf_bounds(l);
                    if o.is_solid(l)
                        || !map.box_may_be_seen(lo, hi)
                        || lo.distance(pose.eye) > 250.0
                    {
                        continue;
                    }
                    let (fast, exact) = (map.sigma(s, l), sigma_exact(s, pose, l));
                    leaves += 1;
                    if fast.max(exact) == 0 {
                        continue;
                    }
                    seen += 1;
                    let d = fast.abs_diff(exact);
                    equal += usize::from(d == 0);
                    close += usize::from(d <= 2);
                    abs_err += u64::from(d);
                    let centre = (lo + hi) * 0.5;
                    let exact_centre =
                        frustum.contains(centre) && !s.segment_occluded_exact(pose.eye, centre);
                    centre_differs += usize::from(map.point_visible(centre) != exact_centre);
                    worst = worst.max(d);
                }
            }
        }
        let (eq, cl, mae) = (
            equal as f64 / seen as f64,
            close as f64 / seen as f64,
            abs_err as f64 / seen as f64 / 16.0,
        );
        let centre = centre_differs as f64 / seen as f64;
        println!(
            "{n_poses} poses, {leaves} leaves, {seen} seen by either: equal {eq:.4}, within 2 {cl:.4}, centre differs {centre:.4}, mean |ΔC_v| {mae:.4}, worst {worst}"
        );
        // Measured when written: equal 0.941, within 2 0.992, centre differs 0.007, mean
        // |ΔC_v| 0.0074 (the disagreements sit on silhouettes and grazing ground).
        assert!(seen > 10_000, "{seen} leaves seen");
        assert!(eq >= 0.92, "σ equal for {eq:.4} of the leaves");
        assert!(cl >= 0.985, "σ within 2 for {cl:.4} of the leaves");
        assert!(centre <= 0.015, "centre visibility differs for {centre:.4}");
        assert!(mae <= 0.012, "mean |ΔC_v| {mae:.4}");
    }
}
