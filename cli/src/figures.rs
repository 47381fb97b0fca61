//! Figures for the demo: top views like the paper's figure 9 (PNG and SVG), side views, and
//! compatibility maps. Plain raster drawing; no fonts in the PNGs (the SVGs carry the names).

use dragonpath::plan::{Plan, UserPose};
use dragonpath::scene::Scene;
use dragonpath::scene::octree::flags;
use glam::{Vec2, Vec3};
use image::{Rgb, RgbImage};
use std::fmt::Write as _;
use std::path::Path;

/// Colour per built-in label (ground, grass, water, tree, building, road, rock, others).
pub fn label_colour(name: Option<&str>) -> [u8; 3] {
    match name {
        Some("ground") => [196, 178, 140],
        Some("grass") => [150, 200, 110],
        Some("water") => [70, 130, 220],
        Some("tree") => [40, 110, 50],
        Some("building") => [150, 150, 158],
        Some("road") => [90, 90, 95],
        Some("rock") => [120, 100, 85],
        Some(_) => [200, 160, 200],
        None => [235, 235, 235],
    }
}

/// Colour per action (drink, eat, sit, sleep, swim, others).
pub fn action_colour(name: &str) -> [u8; 3] {
    match name {
        "drink" => [0, 190, 190],
        "eat" => [240, 160, 0],
        "sit" => [160, 60, 200],
        "sleep" => [30, 30, 160],
        "swim" => [0, 90, 255],
        _ => [0, 0, 0],
    }
}

/// A square window of the scene's x/z plane mapped to pixels.
#[derive(Clone, Copy)]
pub struct View {
    /// Minimum x/z, metres.
    pub lo: Vec2,
    /// Metres per pixel.
    pub scale: f32,
    /// Pixels per side.
    pub px: u32,
}

impl View {
    /// A view of `size` metres centred at `c`, `px` pixels wide.
    pub fn around(c: Vec2, size: f32, px: u32) -> View {
        View {
            lo: c - Vec2::splat(size * 0.5),
            scale: size / px as f32,
            px,
        }
    }
    /// Pixel of a scene point (x right, z down: north up).
    pub fn px_of(&self, p: Vec3) -> (f32, f32) {
        (
            (p.x - self.lo.x) / self.scale,
            (p.z - self.lo.y) / self.scale,
        )
    }
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, Rgb(c));
    }
}

/// A disc of radius `r` pixels.
pub fn disc(img: &mut RgbImage, cx: f32, cy: f32, r: f32, c: [u8; 3]) {
    let ri = r.ceil() as i64;
    for dy in -ri..=ri {
        for dx in -ri..=ri {
            if (dx * dx + dy * dy) as f32 <= r * r {
                put(img, cx as i64 + dx, cy as i64 + dy, c);
            }
        }
    }
}

/// A line `w` pixels wide; `dash` > 0 draws dashes of that many pixels.
pub fn line(img: &mut RgbImage, a: (f32, f32), b: (f32, f32), w: f32, c: [u8; 3], dash: f32) {
    let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
    let n = (len * 2.0).ceil().max(1.0) as usize;
    for k in 0..=n {
        let t = k as f32 / n as f32;
        if dash > 0.0 && ((t * len / dash) as i64) % 2 == 1 {
            continue;
        }
        disc(
            img,
            a.0 + (b.0 - a.0) * t,
            a.1 + (b.1 - a.1) * t,
            w * 0.5,
            c,
        );
    }
}

/// The scene seen from above: surface leaves coloured by label, shaded by height.
pub fn top_view(scene: &Scene, view: View) -> RgbImage {
    let o = scene.octree();
    let mut img = RgbImage::from_pixel(view.px, view.px, Rgb([235, 235, 235]));
    let mut order: Vec<u32> = (0..o.leaf_count() as u32)
        .filter(|&l| o.leaf_flags(l) & flags::SURFACE != 0 && o.leaf_flags(l) & flags::OPEN != 0)
        .collect();
    order.sort_by(|&a, &b| o.leaf_center(a).y.total_cmp(&o.leaf_center(b).y));
    for l in order {
        let (lo, hi) = o.leaf_bounds(l);
        let c = label_colour(o.leaf_label(l).and_then(|i| scene.labels().name(i)));
        let shade = (1.0 + (lo.y / 60.0).clamp(-0.2, 0.35)).min(1.3);
        let c = c.map(|v| ((v as f32) * shade).min(255.0) as u8);
        let (x0, y0) = view.px_of(lo);
        let (x1, y1) = view.px_of(hi);
        for y in y0.floor() as i64..y1.ceil() as i64 {
            for x in x0.floor() as i64..x1.ceil() as i64 {
                put(&mut img, x, y, c);
            }
        }
    }
    img
}

/// Samples of the curve every 0.5 m with "seen by the user" per sample (exact rays).
pub fn curve_samples(scene: &Scene, user: &UserPose, plan: &Plan) -> Vec<(Vec3, bool)> {
    let len = plan.curve.length();
    let n = ((len / 0.5).ceil() as usize).max(1);
    let f = user.frustum();
    (0..=n)
        .map(|k| {
            let q = plan.curve.point_at_length(len * k as f32 / n as f32);
            (
                q,
                f.contains(q) && !scene.segment_occluded_exact(user.eye, q),
            )
        })
        .collect()
}

/// Draws the user, the view sector, the curve (dashed where occluded) and the waypoints.
pub fn overlay(
    img: &mut RgbImage,
    view: View,
    user: &UserPose,
    samples: &[(Vec3, bool)],
    plan: &Plan,
    colour: [u8; 3],
) {
    let u = view.px_of(user.eye);
    let fwd = user.forward();
    let yaw = fwd.z.atan2(fwd.x);
    let half = (user.vfov_deg.to_radians() * 0.5).tan() * user.aspect;
    let half = half.atan();
    let reach = 160.0 / view.scale;
    for s in [-half, half] {
        let a = yaw + s;
        line(
            img,
            u,
            (u.0 + a.cos() * reach, u.1 + a.sin() * reach),
            2.0,
            [20, 160, 20],
            6.0,
        );
    }
    for w in samples.windows(2) {
        let seen = w[0].1 && w[1].1;
        let c = if seen { colour } else { [220, 0, 220] };
        line(
            img,
            view.px_of(w[0].0),
            view.px_of(w[1].0),
            3.0,
            c,
            if seen { 0.0 } else { 4.0 },
        );
    }
    for wp in &plan.waypoints {
        let (x, y) = view.px_of(wp.position);
        disc(img, x, y, 7.0, [255, 255, 255]);
        disc(img, x, y, 5.0, action_colour(&wp.action));
    }
    disc(img, u.0, u.1, 7.0, [255, 255, 255]);
    disc(img, u.0, u.1, 5.0, [220, 30, 30]);
}

/// A compatibility map of one action: red intensity per surface leaf, the waypoint in blue.
pub fn compat_map(scene: &Scene, view: View, action: usize, mark: Option<Vec3>) -> RgbImage {
    let o = scene.octree();
    let mut img = RgbImage::from_pixel(view.px, view.px, Rgb([255, 255, 255]));
    let mut order: Vec<u32> = (0..o.leaf_count() as u32)
        .filter(|&l| o.leaf_flags(l) & flags::SURFACE != 0 && o.leaf_flags(l) & flags::OPEN != 0)
        .collect();
    order.sort_by(|&a, &b| o.leaf_center(a).y.total_cmp(&o.leaf_center(b).y));
    for l in order {
        let z = scene.compatibility(l, action);
        let c = [255, (255.0 * (1.0 - z)) as u8, (255.0 * (1.0 - z)) as u8];
        let (lo, hi) = o.leaf_bounds(l);
        let (x0, y0) = view.px_of(lo);
        let (x1, y1) = view.px_of(hi);
        for y in y0.floor() as i64..y1.ceil().max(y0.floor() + 1.0) as i64 {
            for x in x0.floor() as i64..x1.ceil().max(x0.floor() + 1.0) as i64 {
                put(&mut img, x, y, c);
            }
        }
    }
    if let Some(m) = mark {
        let (x, y) = view.px_of(m);
        disc(&mut img, x, y, 4.0, [255, 255, 255]);
        disc(&mut img, x, y, 3.0, [0, 60, 255]);
    }
    img
}

/// Side view: height over arc length, the ground below the curve in brown.
pub fn side_view(scene: &Scene, samples: &[(Vec3, bool)], w: u32, h: u32) -> RgbImage {
    let mut img = RgbImage::from_pixel(w, h, Rgb([250, 250, 255]));
    if samples.len() < 2 {
        return img;
    }
    let o = scene.octree();
    let ground = |p: Vec3| {
        let mut q = p;
        while let Some(l) = o.locate(q) {
            if o.is_solid(l) {
                return o.leaf_bounds(l).1.y;
            }
            q.y = o.leaf_bounds(l).0.y - 0.01;
        }
        q.y
    };
    let ys: Vec<f32> = samples.iter().map(|s| s.0.y).collect();
    let gs: Vec<f32> = samples.iter().map(|s| ground(s.0)).collect();
    let lo = gs.iter().chain(&ys).fold(f32::INFINITY, |a, &b| a.min(b)) - 2.0;
    let hi = ys.iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b)) + 5.0;
    let py = |y: f32| (h as f32 - 1.0) * (1.0 - (y - lo) / (hi - lo).max(1.0));
    let n = samples.len() as f32 - 1.0;
    // Wide enough that the ground's columns meet however few samples a short flight has.
    let column = (w as f32 / n).max(1.0) + 1.0;
    for (k, g) in gs.iter().enumerate() {
        let x = k as f32 / n * (w as f32 - 1.0);
        line(
            &mut img,
            (x, py(*g)),
            (x, h as f32),
            column,
            [170, 140, 100],
            0.0,
        );
    }
    for k in 1..samples.len() {
        let (a, b) = (k as f32 - 1.0, k as f32);
        let c = if samples[k].1 {
            [220, 30, 30]
        } else {
            [220, 0, 220]
        };
        line(
            &mut img,
            (a / n * (w as f32 - 1.0), py(ys[k - 1])),
            (b / n * (w as f32 - 1.0), py(ys[k])),
            2.0,
            c,
            0.0,
        );
    }
    img
}

/// Pastes `src` into `dst` at (x, y).
pub fn paste(dst: &mut RgbImage, src: &RgbImage, x: u32, y: u32) {
    for (sx, sy, p) in src.enumerate_pixels() {
        if x + sx < dst.width() && y + sy < dst.height() {
            dst.put_pixel(x + sx, y + sy, *p);
        }
    }
}

/// An SVG version of a top view overlay with action names (background as an embedded PNG).
pub fn svg(
    path: &Path,
    png_name: &str,
    view: View,
    user: &UserPose,
    samples: &[(Vec3, bool)],
    plan: &Plan,
    title: &str,
) -> std::io::Result<()> {
    let mut s = String::new();
    let px = view.px;
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" width="{px}" height="{}" font-family="sans-serif">"#,
        px + 24
    );
    let _ = writeln!(
        s,
        r#"<image xlink:href="{png_name}" x="0" y="24" width="{}" height="{}"/>"#,
        px, px
    );
    let _ = writeln!(s, r#"<text x="6" y="17" font-size="15">{title}</text>"#);
    for wp in &plan.waypoints {
        let (x, y) = view.px_of(wp.position);
        let [r, g, b] = action_colour(&wp.action);
        let _ = writeln!(
            s,
            r#"<text x="{:.0}" y="{:.0}" font-size="14" fill="rgb({r},{g},{b})" stroke="white" stroke-width="0.6">{} ({:.2})</text>"#,
            x + 9.0,
            y + 24.0 - 8.0,
            wp.action,
            wp.compatibility
        );
    }
    let (ux, uy) = view.px_of(user.eye);
    let _ = writeln!(
        s,
        r#"<text x="{:.0}" y="{:.0}" font-size="13">user</text>"#,
        ux + 9.0,
        uy + 24.0 + 14.0
    );
    let seen = samples.iter().filter(|p| p.1).count() as f32 / samples.len().max(1) as f32;
    let _ = writeln!(
        s,
        r#"<text x="6" y="{}" font-size="12">curve {:.0} m, {:.0} % visible (dashed magenta: occluded)</text>"#,
        px + 18,
        plan.metrics.length,
        seen * 100.0
    );
    s.push_str("</svg>\n");
    std::fs::write(path, s)
}
