//! `index.html`: the demo's and the eval's results as one page a person opens, written beside
//! their figures. Self-contained: the PNG rasters are inlined as `data:` URIs, everything else
//! is inline SVG, CSS and one small script; no network, no external scripts or fonts.
//!
//! Each map figure is an SVG: a raster of the scene from above (or a compatibility map) under
//! vector marks — the view sector, the curve (dashed where the user cannot see it), the
//! waypoints named, the user — with a title per panel, a legend, a scale bar and a north arrow.
//!
//! The page checks itself: its script writes into `#page-check` how many of its images decoded
//! (`naturalWidth > 0`), how many of its figures drew (`getBBox()`), against the counts the
//! page was written with, and every script or load error. `cli/tests/browser.rs` reads that
//! back from headless Chromium's `--dump-dom`.

use super::figures::{View, action_colour};
use dragonpath::plan::{Plan, UserPose};
use glam::Vec3;
use image::RgbImage;
use serde_json::Value;
use std::fmt::Write as _;

/// Escapes text for HTML and XML text or a double- or single-quoted attribute value.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut o = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                o.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                o.push('=');
            }
        }
    }
    o
}

/// A raster as a `data:image/png;base64,…` URI.
pub fn png_uri(img: &RgbImage) -> String {
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png)
        .expect("PNG encoding into memory");
    format!("data:image/png;base64,{}", base64(buf.get_ref()))
}

fn rgb(c: [u8; 3]) -> String {
    format!("rgb({},{},{})", c[0], c[1], c[2])
}

/// A number of a JSON value with `d` decimals, times `scale`; "–" when absent.
fn num(v: &Value, scale: f64, d: usize) -> String {
    v.as_f64()
        .map_or("–".to_string(), |x| format!("{:.*}", d, x * scale))
}

/// A count as an integer, other numbers as [`num`].
fn count_or_num(v: &Value, d: usize) -> String {
    v.as_u64().map_or_else(|| num(v, 1.0, d), |n| n.to_string())
}

/// The colour of the curve where the user cannot see it (as in the PNGs).
const OCCLUDED: [u8; 3] = [220, 0, 220];
/// The user's marker.
const USER: [u8; 3] = [220, 30, 30];
/// The view sector's edges.
const SECTOR: [u8; 3] = [20, 160, 20];
/// How far the view sector is drawn, metres (as in the PNGs).
const SECTOR_REACH: f32 = 160.0;

/// One user and plan drawn over a map.
pub struct Track<'a> {
    /// The user (eye and view).
    pub user: &'a UserPose,
    /// The curve every 0.5 m with "seen by the user" (`figures::curve_samples`).
    pub samples: &'a [(Vec3, bool)],
    /// The plan (its waypoints).
    pub plan: &'a Plan,
    /// Colour of the curve where the user sees it.
    pub colour: [u8; 3],
    /// Name the waypoints and the user.
    pub labels: bool,
    /// Draw the user's view sector.
    pub sector: bool,
}

/// SVG marks of `tracks` in `view`'s pixels: sectors, curves, waypoints, users.
fn marks(view: View, tracks: &[Track]) -> String {
    let mut s = String::new();
    for t in tracks.iter().filter(|t| t.sector) {
        let (ux, uy) = view.px_of(t.user.eye);
        let f = t.user.forward();
        let yaw = f.z.atan2(f.x);
        let half = ((t.user.vfov_deg.to_radians() * 0.5).tan() * t.user.aspect).atan();
        let r = SECTOR_REACH / view.scale;
        let (a, b) = (yaw - half, yaw + half);
        let _ = write!(
            s,
            r#"<path d="M{ux:.1},{uy:.1} L{:.1},{:.1} A{r:.1},{r:.1} 0 0 1 {:.1},{:.1} Z" fill="rgba(20,160,20,0.10)" stroke="{}" stroke-width="2" stroke-dasharray="7 5"/>"#,
            ux + a.cos() * r,
            uy + a.sin() * r,
            ux + b.cos() * r,
            uy + b.sin() * r,
            rgb(SECTOR)
        );
    }
    for t in tracks {
        // Runs of segments alike in "seen", one polyline each.
        let mut k = 1;
        while k < t.samples.len() {
            let seen = |i: usize| t.samples[i - 1].1 && t.samples[i].1;
            let run = seen(k);
            let mut pts = vec![view.px_of(t.samples[k - 1].0)];
            while k < t.samples.len() && seen(k) == run {
                pts.push(view.px_of(t.samples[k].0));
                k += 1;
            }
            let p: Vec<String> = pts.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
            let style = if run {
                format!(r#"stroke="{}" stroke-width="3""#, rgb(t.colour))
            } else {
                format!(
                    r#"stroke="{}" stroke-width="3" stroke-dasharray="6 4""#,
                    rgb(OCCLUDED)
                )
            };
            let _ = write!(
                s,
                r#"<polyline points="{}" fill="none" {style} stroke-linejoin="round"/>"#,
                p.join(" ")
            );
        }
    }
    // Markers first, then their labels, each placed where it overlaps no marker or label.
    let mut labels: Vec<(f32, f32, String, [u8; 3])> = Vec::new();
    let mut taken: Vec<[f32; 4]> = Vec::new();
    for t in tracks {
        for (i, w) in t.plan.waypoints.iter().enumerate() {
            let (x, y) = view.px_of(w.position);
            let _ = write!(
                s,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="6" fill="{}" stroke="white" stroke-width="2"/>"#,
                rgb(action_colour(&w.action))
            );
            taken.push([x - 6.0, y - 6.0, x + 6.0, y + 6.0]);
            if t.labels {
                let text = format!("{}. {} {:.2}", i + 1, w.action, w.compatibility);
                labels.push((x, y, text, action_colour(&w.action)));
            }
        }
        let (ux, uy) = view.px_of(t.user.eye);
        let _ = write!(
            s,
            r#"<circle cx="{ux:.1}" cy="{uy:.1}" r="{}" fill="{}" stroke="white" stroke-width="2"/>"#,
            if t.labels { 6 } else { 4 },
            rgb(USER)
        );
        taken.push([ux - 6.0, uy - 6.0, ux + 6.0, uy + 6.0]);
        if t.labels {
            labels.push((ux, uy, "user".to_string(), [34, 34, 34]));
        }
    }
    for (x, y, text, c) in labels {
        let (w, h) = (text.chars().count() as f32 * 8.2, 15.0);
        // (box left, box top, text x, anchor): right, left, above, below, right-down, left-down.
        let options = [
            (x + 9.0, y - h * 0.5, x + 9.0, "start"),
            (x - 9.0 - w, y - h * 0.5, x - 9.0, "end"),
            (x - w * 0.5, y - 9.0 - h, x, "middle"),
            (x - w * 0.5, y + 9.0, x, "middle"),
            (x + 7.0, y + 5.0, x + 7.0, "start"),
            (x - 7.0 - w, y + 5.0, x - 7.0, "end"),
        ];
        let free = |b: [f32; 4]| {
            !taken
                .iter()
                .any(|o| b[0] < o[2] && o[0] < b[2] && b[1] < o[3] && o[1] < b[3])
        };
        let (bx, by, tx, anchor) = options
            .iter()
            .copied()
            .find(|&(bx, by, ..)| free([bx, by, bx + w, by + h]))
            .unwrap_or(options[0]);
        taken.push([bx, by, bx + w, by + h]);
        let _ = write!(
            s,
            r#"<text class="lbl" x="{tx:.1}" y="{:.1}" text-anchor="{anchor}" fill="{}">{}</text>"#,
            by + h - 3.0,
            rgb(c),
            escape(&text)
        );
    }
    s
}

/// A scale bar (bottom left) and a north arrow (top right) for a map of `view`.
fn decor(view: View) -> String {
    let px = view.px as f32;
    let metres = view.scale * px;
    let bar = [
        5.0f32, 10.0, 20.0, 25.0, 50.0, 100.0, 200.0, 250.0, 500.0, 1000.0,
    ]
    .into_iter()
    .rev()
    .find(|&m| m <= metres * 0.25)
    .unwrap_or(5.0);
    let w = bar / view.scale;
    let (x, y) = (12.0, px - 16.0);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<g class="scale"><rect x="{:.1}" y="{:.1}" width="{:.1}" height="30" fill="rgba(255,255,255,0.8)"/><rect x="{x}" y="{y}" width="{:.1}" height="6" fill="black"/><rect x="{:.1}" y="{y}" width="{:.1}" height="6" fill="white" stroke="black" stroke-width="1"/><text x="{x}" y="{:.1}">0</text><text x="{:.1}" y="{:.1}" text-anchor="end">{bar:.0} m</text></g>"#,
        x - 6.0,
        y - 20.0,
        w + 12.0,
        w * 0.5,
        x + w * 0.5,
        w * 0.5,
        y - 4.0,
        x + w,
        y - 4.0,
    );
    let (nx, ny) = (px - 24.0, 14.0);
    let _ = write!(
        s,
        r#"<g class="north"><circle cx="{nx}" cy="{:.1}" r="16" fill="rgba(255,255,255,0.8)"/><path d="M{nx},{ny} L{:.1},{:.1} L{nx},{:.1} L{:.1},{:.1} Z" fill="black"/><text x="{nx}" y="{:.1}" text-anchor="middle" font-weight="bold">N</text></g>"#,
        ny + 16.0,
        nx + 7.0,
        ny + 20.0,
        ny + 15.0,
        nx - 7.0,
        ny + 20.0,
        ny + 34.0,
    );
    s
}

/// A map panel at (x, y): the raster (by `href`, or `<use>` of a shared `#id` when it starts
/// with `#`), the marks, the scale bar and north arrow, clipped to the panel.
fn map_panel(x: f32, y: f32, view: View, href: &str, tracks: &[Track]) -> String {
    let px = view.px;
    let img = if let Some(id) = href.strip_prefix('#') {
        format!(r##"<use href="#{}"/>"##, escape(id))
    } else {
        format!(
            r#"<image href="{}" width="{px}" height="{px}"/>"#,
            escape(href)
        )
    };
    format!(
        r#"<svg x="{x}" y="{y}" width="{px}" height="{px}" viewBox="0 0 {px} {px}">{img}{}{}<rect width="{px}" height="{px}" fill="none" stroke="rgb(153,153,153)"/></svg>"#,
        marks(view, tracks),
        decor(view)
    )
}

/// A legend at (x, y), one entry per line: the markers and the actions named in `actions`.
fn legend(x: f32, y: f32, actions: &[String], compat: bool) -> String {
    let mut s = format!(r#"<g class="legend" transform="translate({x},{y})">"#);
    let mut row = 0.0f32;
    let mut entry = |mark: String, text: &str| {
        let _ = write!(
            s,
            r#"<g transform="translate(0,{row})">{mark}<text x="30" y="5">{}</text></g>"#,
            escape(text)
        );
        row += 19.0;
    };
    entry(
        format!(
            r#"<circle cx="10" cy="0" r="6" fill="{}" stroke="white" stroke-width="2"/>"#,
            rgb(USER)
        ),
        "the user",
    );
    let mut seen: Vec<&String> = Vec::new();
    for a in actions {
        if seen.contains(&a) {
            continue;
        }
        seen.push(a);
        entry(
            format!(
                r#"<circle cx="10" cy="0" r="6" fill="{}" stroke="white" stroke-width="2"/>"#,
                rgb(action_colour(a))
            ),
            &format!("{a} (waypoint, compatibility)"),
        );
    }
    entry(
        format!(
            r#"<line x1="0" y1="0" x2="22" y2="0" stroke="{}" stroke-width="3"/>"#,
            rgb([230, 20, 20])
        ),
        "flight the user sees",
    );
    entry(
        format!(
            r#"<line x1="0" y1="0" x2="22" y2="0" stroke="{}" stroke-width="3" stroke-dasharray="6 4"/>"#,
            rgb(OCCLUDED)
        ),
        "flight hidden from the user",
    );
    entry(
        format!(
            r#"<path d="M0,4 L22,-6 L22,8 Z" fill="rgba(20,160,20,0.15)" stroke="{}" stroke-width="1.5" stroke-dasharray="4 3"/>"#,
            rgb(SECTOR)
        ),
        "user's view (HoloLens 2)",
    );
    if compat {
        entry(
            r#"<rect x="0" y="-6" width="22" height="12" fill="url(#compat-ramp)" stroke="rgb(153,153,153)"/>"#
                .to_string(),
            "compatibility 0 → 1",
        );
        entry(
            r#"<circle cx="10" cy="0" r="4" fill="rgb(0,60,255)" stroke="white"/>"#.to_string(),
            "chosen place",
        );
    }
    s.push_str("</g>");
    s
}

/// The label colours of the top views (as `figures::label_colour`), for the legend.
fn ground_legend(x: f32, y: f32) -> String {
    let mut s = format!(r#"<g class="legend" transform="translate({x},{y})">"#);
    for (k, name) in [
        "grass", "tree", "building", "road", "water", "ground", "rock",
    ]
    .iter()
    .enumerate()
    {
        let c = super::figures::label_colour(Some(name));
        let _ = write!(
            s,
            r#"<rect x="0" y="{}" width="14" height="12" fill="{}" stroke="rgb(119,119,119)"/><text x="20" y="{}">{name}</text>"#,
            k as f32 * 17.0 - 6.0,
            rgb(c),
            k as f32 * 17.0 + 4.0
        );
    }
    s.push_str("</g>");
    s
}

const RAMP: &str = r#"<defs><linearGradient id="compat-ramp"><stop offset="0" stop-color="white"/><stop offset="1" stop-color="red"/></linearGradient></defs>"#;

/// One inset of a scenario figure: the compatibility map of an action.
pub struct Inset {
    /// The action.
    pub action: String,
    /// The chosen place's compatibility.
    pub compatibility: f32,
    /// The map (`figures::compat_map`).
    pub map: RgbImage,
}

/// The figure of a section 6.1 scenario: top view with the flight, the compatibility maps of
/// its actions, the height along the flight.
#[allow(clippy::too_many_arguments)]
pub fn scenario_figure(
    title: &str,
    base: &RgbImage,
    view: View,
    track: &Track,
    insets: &[Inset],
    side: &RgbImage,
) -> String {
    let px = view.px as f32;
    let (iw, ih) = (insets.first().map_or(240, |i| i.map.width()) as f32, 270.0);
    // Room to the right of the insets for their titles.
    let width = px + 20.0 + iw + 40.0;
    let side_y = 28.0 + px + 30.0;
    let height = side_y + side.height() as f32 + 26.0;
    let mut s = format!(
        r#"<svg class="fig" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {height}" width="{width}" role="img" aria-label="{}">{RAMP}"#,
        escape(title)
    );
    let _ = write!(
        s,
        r#"<text class="title" x="0" y="19">{}</text>"#,
        escape(title)
    );
    s.push_str(&map_panel(
        0.0,
        28.0,
        view,
        &png_uri(base),
        std::slice::from_ref(track),
    ));
    for (k, i) in insets.iter().enumerate() {
        let y = 28.0 + k as f32 * ih;
        let _ = write!(
            s,
            r#"<text class="sub" x="{}" y="{}">{}. {} compatibility, chosen {:.2}</text><image x="{}" y="{}" width="{iw}" height="{iw}" href="{}"/><rect x="{}" y="{}" width="{iw}" height="{iw}" fill="none" stroke="rgb(153,153,153)"/>"#,
            px + 20.0,
            y + 12.0,
            k + 1,
            escape(&i.action),
            i.compatibility,
            px + 20.0,
            y + 18.0,
            png_uri(&i.map),
            px + 20.0,
            y + 18.0,
        );
    }
    let _ = write!(
        s,
        r#"<text class="sub" x="0" y="{}">Height along the flight (red: seen, magenta: hidden; brown: the ground below it)</text><image x="0" y="{}" width="{}" height="{}" href="{}"/><text class="axis" x="0" y="{}">0 m</text><text class="axis" x="{px}" y="{}" text-anchor="end">{:.0} m along the flight</text>"#,
        side_y - 6.0,
        side_y,
        side.width(),
        side.height(),
        png_uri(side),
        side_y + side.height() as f32 + 16.0,
        side_y + side.height() as f32 + 16.0,
        track.plan.metrics.length
    );
    let actions: Vec<String> = track
        .plan
        .waypoints
        .iter()
        .map(|w| w.action.clone())
        .collect();
    s.push_str(&legend(px + 24.0, side_y + 6.0, &actions, true));
    s.push_str("</svg>");
    s
}

/// Figure 8: the ablation panels over one shared top view, each titled.
pub fn ablation_figure(base: &RgbImage, view: View, panels: &[(String, Track)]) -> String {
    let px = view.px as f32;
    let (cols, gap, head) = (3usize, 12.0f32, 40.0f32);
    let rows = panels.len().div_ceil(cols);
    let width = cols as f32 * (px + gap) - gap;
    let grid_h = rows as f32 * (px + head + gap);
    let entries = panels.first().map_or(0, |(_, t)| t.plan.waypoints.len()) + 5;
    let height = grid_h + entries as f32 * 19.0 + 10.0;
    let mut s = format!(
        r#"<svg class="fig" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {height}" width="{width}" role="img" aria-label="figure 8 ablation"><defs><image id="ablation-base" href="{}" width="{px}" height="{px}"/></defs>"#,
        png_uri(base)
    );
    for (k, (title, t)) in panels.iter().enumerate() {
        let (x, y) = (
            (k % cols) as f32 * (px + gap),
            (k / cols) as f32 * (px + head + gap),
        );
        let m = &t.plan.metrics;
        let _ = write!(
            s,
            r#"<text class="sub" x="{x}" y="{}" font-weight="bold">{}. {}</text><text class="axis" x="{x}" y="{}">{:.0} % seen, {:.0} m long, max turn {:.0}°, mean distance {:.0} m</text>"#,
            y + 15.0,
            k + 1,
            escape(title),
            y + 32.0,
            m.visible_fraction * 100.0,
            m.length,
            m.max_turn_deg,
            m.mean_distance
        );
        s.push_str(&map_panel(
            x,
            y + head,
            view,
            "#ablation-base",
            std::slice::from_ref(t),
        ));
    }
    let actions: Vec<String> = panels
        .first()
        .map(|(_, t)| t.plan.waypoints.iter().map(|w| w.action.clone()).collect())
        .unwrap_or_default();
    // The legend in two columns under the grid.
    let l = legend(0.0, grid_h + 8.0, &actions, false);
    s.push_str(&l);
    s.push_str(&ground_legend(px + gap + 30.0, grid_h + 8.0));
    s.push_str("</svg>");
    s
}

/// Figure 10: every replanned curve of the walking user over one top view, old to new.
pub fn viewpoint_figure(base: &RgbImage, view: View, tracks: &[Track]) -> String {
    let px = view.px as f32;
    let width = px + 260.0;
    let height = px + 28.0;
    let mut s = format!(
        r#"<svg class="fig" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {height}" width="{width}" role="img" aria-label="figure 10 changing viewpoint"><defs><linearGradient id="walk-ramp"><stop offset="0" stop-color="rgb(120,80,200)"/><stop offset="1" stop-color="rgb(240,20,0)"/></linearGradient></defs>"#
    );
    let _ = write!(
        s,
        r#"<text class="title" x="0" y="19">The user walks 10 m sideways; a replan every metre</text>"#
    );
    s.push_str(&map_panel(0.0, 28.0, view, &png_uri(base), tracks));
    let actions: Vec<String> = tracks
        .last()
        .map(|t| t.plan.waypoints.iter().map(|w| w.action.clone()).collect())
        .unwrap_or_default();
    let _ = write!(
        s,
        r#"<g class="legend" transform="translate({},40)"><rect x="0" y="-6" width="22" height="12" fill="url(#walk-ramp)"/><text x="30" y="5">first plan → last plan</text></g>"#,
        px + 16.0
    );
    s.push_str(&legend(px + 16.0, 64.0, &actions, false));
    s.push_str(&ground_legend(px + 16.0, 64.0 + 7.0 * 19.0 + 10.0));
    s.push_str("</svg>");
    s
}

/// Figures of a demo run, as [`scenario_figure`] and the others wrote them.
#[derive(Default)]
pub struct DemoFigures {
    /// Per scenario, by name.
    pub scenarios: Vec<(String, String)>,
    /// Figure 8.
    pub ablation: Option<String>,
    /// Figure 10.
    pub viewpoint: Option<String>,
}

const STYLE: &str = r#"
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; margin: 0; color: #222; background: #fafafa; }
main { max-width: 1300px; margin: 0 auto; padding: 16px 28px 40px; }
h1 { margin: 8px 0 4px; } h2 { margin-top: 36px; border-bottom: 1px solid #ccc; padding-bottom: 4px; }
p.lead { color: #444; max-width: 900px; }
table { border-collapse: collapse; margin: 8px 0 16px; font-size: 14px; background: white; }
th, td { border: 1px solid #ddd; padding: 4px 8px; text-align: right; vertical-align: top; }
th { background: #f0f0f0; } td.l, th.l { text-align: left; }
td.l:first-child { white-space: nowrap; }
figure { margin: 16px 0 28px; background: white; padding: 10px; border: 1px solid #ddd; }
figure svg { max-width: 100%; height: auto; display: block; }
figcaption { font-size: 14px; color: #333; max-width: 1000px; margin-top: 6px; }
svg text { font-family: system-ui, "DejaVu Sans", sans-serif; font-size: 13px; fill: #222; }
svg text.title { font-size: 17px; font-weight: bold; }
svg text.sub { font-size: 14px; }
svg text.axis { font-size: 12px; fill: #444; }
svg text.lbl { font-size: 14px; font-weight: bold; paint-order: stroke; stroke: white; stroke-width: 3px; }
.wp { white-space: nowrap; }
footer { margin-top: 40px; font-size: 13px; color: #555; }
#page-check[data-result="fail"] { color: #b00; font-weight: bold; }
"#;

/// The page's self-check (see the module docs): reads the expected counts from `#page-check`
/// and writes what loaded, what drew and every error into it.
const CHECK_SCRIPT: &str = r#"
(function () {
  var errors = [];
  window.onerror = function (msg, src, line) {
    errors.push(String(msg) + (line ? ' (line ' + line + ')' : ''));
  };
  window.addEventListener('error', function (e) {
    var t = e.target;
    if (t && t !== window && t.tagName) { errors.push('could not load an ' + t.tagName.toLowerCase()); }
  }, true);
  function probe(src) {
    return new Promise(function (done) {
      var i = new Image();
      i.onload = function () { done(i.naturalWidth > 0); };
      i.onerror = function () { done(false); };
      i.src = src;
    });
  }
  window.addEventListener('load', function () {
    var el = document.getElementById('page-check');
    var all = function (q) { return Array.prototype.slice.call(document.querySelectorAll(q)); };
    var imgs = all('img'), inSvg = all('svg image'), figs = all('svg.fig');
    var drawn = figs.filter(function (s) { var b = s.getBBox(); return b.width > 0 && b.height > 0; }).length;
    var decoded = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
    Promise.all(inSvg.map(function (i) { return probe(i.getAttribute('href')); })).then(function (r) {
      var loaded = decoded + r.filter(Boolean).length, total = imgs.length + inSvg.length;
      var wantImages = +el.getAttribute('data-expect-images'), wantFigures = +el.getAttribute('data-expect-figures');
      var ok = loaded === total && total === wantImages && drawn === figs.length && figs.length === wantFigures && errors.length === 0;
      el.setAttribute('data-images', loaded + '/' + total + '/' + wantImages);
      el.setAttribute('data-figures', drawn + '/' + figs.length + '/' + wantFigures);
      el.setAttribute('data-errors', errors.join(' | '));
      el.setAttribute('data-result', ok ? 'ok' : 'fail');
      el.textContent = 'Page check: ' + loaded + ' of ' + wantImages + ' images decoded, ' + drawn + ' of ' +
        wantFigures + ' figures drawn, ' + (errors.length ? 'errors: ' + errors.join('; ') : 'no errors') + '.';
    });
  });
})();
"#;

/// The whole page around `body`, with the self-check's expected counts taken from `body`.
fn page(title: &str, body: &str) -> String {
    let images = body.matches("<img ").count() + body.matches("<image ").count();
    let figures = body.matches(r#"<svg class="fig""#).count();
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>{t}</title><style>{STYLE}</style><script>{CHECK_SCRIPT}</script></head>
<body><main>
{body}
<footer><p id="page-check" data-expect-images="{images}" data-expect-figures="{figures}" data-result="pending">Page check: not run (scripts off?).</p></footer>
</main></body></html>
"#,
        t = escape(title)
    )
}

/// A figure with its caption.
fn figure(svg: &str, caption: &str) -> String {
    format!("<figure>{svg}<figcaption>{caption}</figcaption></figure>\n")
}

/// A plan's waypoints as a cell: action, compatibility, its strict percentile among the
/// candidates, the visibility.
fn waypoints_cell(j: &Value) -> String {
    let w: Vec<String> = j["waypoints"]
        .as_array()
        .into_iter()
        .flatten()
        .enumerate()
        .map(|(k, w)| {
            let a = w["action"].as_str().unwrap_or("?");
            let [r, g, b] = action_colour(a);
            let pct = w["percentile"]
                .as_f64()
                .map_or(String::new(), |p| format!(", p{:.0}", p * 100.0));
            format!(
                r#"<span class="wp"><b style="color:rgb({r},{g},{b})">{}. {}</b> {}{pct}, vis. {}</span>"#,
                k + 1,
                escape(a),
                num(&w["compatibility"], 1.0, 2),
                num(&w["visibility"], 1.0, 2)
            )
        })
        .collect();
    w.join("<br>")
}

const PLAN_HEAD: &str = r#"<tr><th class="l">plan</th><th>visible</th><th>length</th><th>mean distance</th><th>min distance</th><th>max turn</th><th>plan time</th><th class="l">waypoints: compatibility, percentile among candidates, visibility</th></tr>"#;

fn plan_row(j: &Value) -> String {
    let m = &j["metrics"];
    format!(
        r#"<tr><td class="l">{}</td><td>{} %</td><td>{} m</td><td>{} m</td><td>{} m</td><td>{}°</td><td>{} ms</td><td class="l">{}</td></tr>"#,
        escape(j["name"].as_str().unwrap_or("")),
        num(&m["visible_fraction"], 100.0, 0),
        num(&m["length"], 1.0, 0),
        num(&m["mean_distance"], 1.0, 1),
        num(&m["min_distance"], 1.0, 1),
        num(&m["max_turn_deg"], 1.0, 0),
        num(&j["timings"]["total_ms"], 1.0, 1),
        waypoints_cell(j)
    )
}

fn plan_table(rows: &Value) -> String {
    let mut s = format!("<table>{PLAN_HEAD}");
    for j in rows.as_array().into_iter().flatten() {
        s.push_str(&plan_row(j));
    }
    s.push_str("</table>\n");
    s
}

/// A parameter table of a JSON object's scalar fields.
fn params_table(p: &Value) -> String {
    let mut s = String::from(r#"<table><tr><th class="l">parameter</th><th>value</th></tr>"#);
    for (k, v) in p.as_object().into_iter().flatten() {
        let v = match v {
            Value::String(x) => x.clone(),
            // The parameters are f32: their shortest f32 form, not the f64 widening's digits.
            Value::Number(n) if n.is_f64() => format!("{}", n.as_f64().unwrap_or(0.0) as f32),
            other => other.to_string(),
        };
        let _ = write!(
            s,
            r#"<tr><td class="l">{}</td><td>{}</td></tr>"#,
            escape(k),
            escape(&v)
        );
    }
    s.push_str("</table>\n");
    s
}

const TOP_VIEW_READING: &str = "The campus from above, north up (the arrow): lawns light green, tree canopies dark green, buildings grey, roads dark grey, water blue, bare ground tan. The red dot is the user; the green wedge is what the HoloLens 2 shows them. The red line is the dragon's flight, dashed magenta where the user cannot see it; numbered dots are the story's actions in order, with the compatibility of the chosen place (1 = ideal).";

/// The demo's page: `summary` is `summary.json`, `params` the plan parameters of the figure-9
/// scenarios.
pub fn demo_page(summary: &Value, figs: &DemoFigures, params: &Value) -> String {
    let seed = &summary["seed"];
    let mut b = String::new();
    let _ = write!(
        b,
        r##"<h1>DragonPath demo — seed {seed}</h1>
<p class="lead">The paper's dragon stories (<i>Dragon's Path</i>, section 6.1) planned on the procedural campus: where each action happens and how the dragon flies there so that the user sees it, near them and smoothly. Every number below is in <code>summary.json</code> beside this page.</p>
<p><a href="#scenarios">Scenarios</a> · <a href="#ablation">Figure 8 ablation</a> · <a href="#study">User-study conditions</a> · <a href="#viewpoint">Changing viewpoint</a> · <a href="#params">Parameters</a></p>
<h2 id="scenarios">Section 6.1 scenarios (paper figure 9)</h2>
<p>Story A is sleep → sit → swim, story B sit → eat → sleep. Location 3 has no water nearby: the demo adds a virtual pond ahead of the user. <i>Visible</i> is the share of the flight the user sees (exact rays); the percentile is the share of candidate places (within D<sub>max</sub>) strictly less compatible than the chosen one.</p>
"##
    );
    b.push_str(&plan_table(&summary["scenarios"]));
    for (name, svg) in &figs.scenarios {
        b.push_str(&figure(
            svg,
            &format!(
                "<b>{}.</b> {TOP_VIEW_READING} Right: the compatibility map of each action in story order, same area (redder = more suitable), the chosen place in blue. Bottom: height of the flight above the ground along its length.",
                escape(name)
            ),
        ));
    }
    b.push_str(r#"<h2 id="ablation">Figure 8 ablation: story A at location 1</h2>
<p>The same story planned with one cost term switched off at a time, and with the traditional shortest-path A*.</p>
"#);
    b.push_str(&plan_table(&summary["ablation"]));
    if let Some(svg) = &figs.ablation {
        b.push_str(&figure(
            svg,
            &format!("{TOP_VIEW_READING} Expect: without visibility more of the flight is hidden; without distance it strays farther; without smoothness it turns more sharply; traditional A* flies shortest, not where the user sees; without compatibility the places suit the actions less."),
        ));
    }
    b.push_str(r#"<h2 id="study">User-study conditions (paper section 7): story A at location 1</h2>
<p>The baselines choose among the places the user sees within D<sub>max</sub>. The random baseline is the mean ± standard deviation over its draws; the others are single plans.</p>
<table><tr><th class="l">condition</th><th>visible</th><th>length</th><th>mean distance</th><th>max turn</th><th>mean compatibility</th><th class="l">waypoints</th></tr>"#);
    for j in summary["user_study_conditions"]
        .as_array()
        .into_iter()
        .flatten()
    {
        let (m, sd) = (&j["metrics"], &j["metrics_sd"]);
        let pm = |k: &str, scale: f64, d: usize, unit: &str| {
            if sd.is_object() {
                format!("{} ± {}{unit}", num(&m[k], scale, d), num(&sd[k], scale, d))
            } else {
                format!("{}{unit}", num(&m[k], scale, d))
            }
        };
        let comp = if sd.is_object() {
            format!(
                "{} ± {}",
                num(&j["mean_compatibility"], 1.0, 2),
                num(&j["mean_compatibility_sd"], 1.0, 2)
            )
        } else {
            num(&j["mean_compatibility"], 1.0, 2)
        };
        let wps = if sd.is_object() {
            format!("{} random draws", j["draws"])
        } else {
            waypoints_cell(j)
        };
        let _ = write!(
            b,
            r#"<tr><td class="l">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{comp}</td><td class="l">{wps}</td></tr>"#,
            escape(j["name"].as_str().unwrap_or("")),
            pm("visible_fraction", 100.0, 0, " %"),
            pm("length", 1.0, 0, " m"),
            pm("mean_distance", 1.0, 1, " m"),
            pm("max_turn_deg", 1.0, 0, "°"),
        );
    }
    b.push_str("</table>\n");
    let times: Vec<String> = summary["changing_viewpoint"]["replan_ms"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|v| num(v, 1.0, 1))
        .collect();
    let _ = write!(
        b,
        r#"<h2 id="viewpoint">Changing viewpoint (paper figure 10)</h2>
<p>The user walks 10 m sideways from location 1; the dragon replans every metre from where it is on its flight. Replan times: {} ms.</p>
"#,
        times.join(", ")
    );
    if let Some(svg) = &figs.viewpoint {
        b.push_str(&figure(
            svg,
            "Every replanned flight over the campus, the first plan purple, the last red; the small red dots are the user's positions, the wedges their view at the start and the end. The labelled waypoints are the last plan's.",
        ));
    }
    if figs.scenarios.is_empty() {
        b.push_str("<p>Figures skipped (<code>--no-figures</code>).</p>\n");
    }
    let _ = write!(
        b,
        r#"<h2 id="params">Parameters</h2>
<p>Seed {seed} (the procedural campus, the users' poses and the annealer); the run took {} s. The figure-9 weights are the paper's (λ<sub>l</sub> 0.7, λ<sub>vw</sub> 0.3), other parameters at their defaults:</p>
"#,
        num(&summary["total_s"], 1.0, 1)
    );
    b.push_str(&params_table(params));
    let _ = writeln!(
        b,
        "<p>Data: {}.</p>",
        escape(summary["credits"].as_str().unwrap_or(""))
    );
    page(&format!("DragonPath demo, seed {seed}"), &b)
}

/// The eval's histogram of the visible fraction: `bins[k]` = (feasible in view, others) with a
/// visible fraction in [k/10, (k+1)/10) (the last bin closed).
pub fn histogram_figure(bins: &[[u32; 2]; 10]) -> String {
    let (w, h, left, bottom, top) = (720.0f32, 330.0f32, 50.0f32, 46.0f32, 34.0f32);
    let max = bins.iter().map(|b| b[0] + b[1]).max().unwrap_or(0).max(1);
    let plot_h = h - bottom - top;
    let bw = (w - left - 240.0) / 10.0;
    let mut s = format!(
        r#"<svg class="fig" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {w} {h}" width="{w}" role="img" aria-label="histogram of the visible fraction"><text class="title" x="0" y="19">Visible fraction of the flight, cases per bin</text>"#
    );
    let y_of = |n: f32| top + plot_h * (1.0 - n / max as f32);
    let step = (max as f32 / 5.0).ceil().max(1.0) as u32;
    for t in (0..=max).step_by(step as usize) {
        let y = y_of(t as f32);
        let _ = write!(
            s,
            r##"<line x1="{left}" x2="{}" y1="{y:.1}" y2="{y:.1}" stroke="#e4e4e4"/><text class="axis" x="{}" y="{:.1}" text-anchor="end">{t}</text>"##,
            left + bw * 10.0,
            left - 6.0,
            y + 4.0
        );
    }
    for (k, b) in bins.iter().enumerate() {
        let x = left + k as f32 * bw;
        let mut base = 0.0f32;
        for (i, c) in [(0usize, "rgb(40,90,200)"), (1, "rgb(230,140,30)")] {
            let n = b[i] as f32;
            if n > 0.0 {
                let _ = write!(
                    s,
                    r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{c}"><title>{} cases</title></rect>"#,
                    x + 2.0,
                    y_of(base + n),
                    bw - 4.0,
                    y_of(base) - y_of(base + n),
                    b[i]
                );
            }
            base += n;
        }
        if b[0] + b[1] > 0 {
            let _ = write!(
                s,
                r#"<text class="axis" x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
                x + bw * 0.5,
                y_of(base) - 4.0,
                b[0] + b[1]
            );
        }
    }
    for k in 0..=10 {
        let x = left + k as f32 * bw;
        let _ = write!(
            s,
            r#"<line x1="{x:.1}" x2="{x:.1}" y1="{}" y2="{}" stroke="black"/><text class="axis" x="{x:.1}" y="{}" text-anchor="middle">{:.1}</text>"#,
            h - bottom,
            h - bottom + 5.0,
            h - bottom + 18.0,
            k as f32 / 10.0
        );
    }
    let _ = write!(
        s,
        r#"<line x1="{left}" x2="{}" y1="{}" y2="{}" stroke="black"/><line x1="{left}" x2="{left}" y1="{top}" y2="{}" stroke="black"/><text class="axis" x="{}" y="{}" text-anchor="middle">visible fraction of the flight (exact rays)</text><text class="axis" transform="translate(14,{}) rotate(-90)" text-anchor="middle">cases</text>"#,
        left + bw * 10.0,
        h - bottom,
        h - bottom,
        h - bottom,
        left + bw * 5.0,
        h - 8.0,
        top + plot_h * 0.5
    );
    let lx = left + bw * 10.0 + 16.0;
    let _ = write!(
        s,
        r#"<g class="legend"><rect x="{lx}" y="{top}" width="14" height="12" fill="rgb(40,90,200)"/><text x="{}" y="{}">every action feasible in view</text><rect x="{lx}" y="{}" width="14" height="12" fill="rgb(230,140,30)"/><text x="{}" y="{}">some action has no</text><text x="{}" y="{}">compatible place in view</text></g>"#,
        lx + 20.0,
        top + 11.0,
        top + 22.0,
        lx + 20.0,
        top + 33.0,
        lx + 20.0,
        top + 48.0
    );
    s.push_str("</svg>");
    s
}

/// The eval's page: `report` is `eval.json`, `labels` the summary's rows (key, label) in the
/// order `dragonpath eval` prints them, `worst` the worst cases (scene, case), `osm` whether
/// OpenStreetMap data was evaluated.
pub fn eval_page(
    report: &Value,
    labels: &[(&str, &str)],
    bins: &[[u32; 2]; 10],
    worst: &[(&Value, &Value)],
    params: &Value,
    osm: bool,
) -> String {
    let mut b = String::new();
    let _ = write!(
        b,
        r#"<h1>DragonPath eval — seed {}</h1>
<p class="lead">The planner's story quality over many situations: people standing on open ground facing an open view, random 2–4-action stories, on each scene below. Every number is in <code>eval.json</code> beside this page.</p>
<h2>Summary</h2><table><tr><th class="l">measure</th><th>value</th></tr>"#,
        report["seed"]
    );
    for (k, label) in labels {
        let _ = write!(
            b,
            r#"<tr><td class="l">{}</td><td>{}</td></tr>"#,
            escape(label),
            count_or_num(&report["summary"][*k], 2)
        );
    }
    b.push_str("</table>\n");
    b.push_str(&figure(
        &histogram_figure(bins),
        "Each bar counts the cases whose flight the user sees for that share of its length, blue where every action of the story had a compatible place in the user's view, orange where some action had none (there the planner must fly out of view).",
    ));
    b.push_str(r#"<h2>Worst cases (visible fraction)</h2><table><tr><th class="l">scene</th><th class="l">eye (x, y, z)</th><th>visible</th><th>in-view part visible</th><th>mean distance</th><th>max turn</th><th>plan time</th><th class="l">waypoints: compatibility</th></tr>"#);
    for (scene, c) in worst {
        let eye: Vec<String> = c["eye"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|x| num(x, 1.0, 0))
            .collect();
        let wps: Vec<String> = c["waypoints"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|w| {
                format!(
                    "{} {}{}",
                    escape(w["action"].as_str().unwrap_or("?")),
                    num(&w["compatibility"], 1.0, 2),
                    if w["feasible_in_view"] == true {
                        ""
                    } else {
                        " (none in view)"
                    }
                )
            })
            .collect();
        let _ = write!(
            b,
            r#"<tr><td class="l">{}</td><td class="l">{}</td><td>{}</td><td>{}</td><td>{} m</td><td>{}°</td><td>{} ms</td><td class="l">{}</td></tr>"#,
            escape(scene.as_str().unwrap_or("?")),
            eye.join(", "),
            num(&c["visible_fraction"], 1.0, 2),
            num(&c["in_view_part_visible"], 1.0, 2),
            num(&c["mean_distance_m"], 1.0, 1),
            num(&c["max_turn_deg"], 1.0, 0),
            num(&c["plan_ms"], 1.0, 1),
            wps.join(", ")
        );
    }
    b.push_str("</table>\n<h2>Scenes</h2><table><tr><th class=\"l\">scene</th><th>cases</th><th>failed</th></tr>");
    for s in report["scenes"].as_array().into_iter().flatten() {
        let cases = s["cases"].as_array().map_or(&[][..], Vec::as_slice);
        let _ = write!(
            b,
            r#"<tr><td class="l">{}</td><td>{}</td><td>{}</td></tr>"#,
            escape(s["scene"].as_str().unwrap_or("?")),
            cases.len(),
            cases.iter().filter(|c| c["failed"] == true).count()
        );
    }
    b.push_str("</table>\n");
    let _ = writeln!(
        b,
        r#"<h2>Parameters</h2><p>Seed {} (poses, stories and each case's annealer seed), {} cases per scene, reference optimum and seed spread {}. Plan parameters: the defaults, with each case's own annealer seed:</p>"#,
        report["seed"],
        report["cases_per_scene"],
        if report["reference"] == true {
            "computed"
        } else {
            "skipped (--no-reference)"
        }
    );
    b.push_str(&params_table(params));
    if osm {
        b.push_str(
            "<p>Map data © OpenStreetMap contributors, ODbL (openstreetmap.org/copyright).</p>\n",
        );
    } else {
        b.push_str("<p>Data: procedural scenes and scene files; no OpenStreetMap data.</p>\n");
    }
    page(&format!("DragonPath eval, seed {}", report["seed"]), &b)
}

/// The live session's page (`dragonpath demo --live`): its numbers and its figure.
pub fn live_page(s: &Value, img: &RgbImage) -> String {
    let seed = &s["seed"];
    let mut b = String::new();
    let _ = write!(
        b,
        r#"<h1>DragonPath live session — seed {seed}</h1>
<p class="lead">A simulated spatial-mapping session on the procedural campus: the user walks {} m; the campus arrives in {} m mesh chunks as they come within {} m of the user, with ±{} cm vertex noise, re-sent while in range and once noise-free at the end; pedestrians cross the dragon's flight. The clock is simulated (steps of {} s) and each replan's result is waited for: this measures correctness, not latency. Every number is in <code>live.json</code> beside this page.</p>
<table><tr><th class="l">measure</th><th>value</th></tr>"#,
        num(&s["walk_m"], 1.0, 0),
        super::live::TILE,
        super::live::REVEAL,
        super::live::NOISE * 100.0,
        super::live::DT,
    );
    let rows: [(&str, String); 13] = [
        (
            "chunks revealed / total",
            format!("{} / {}", s["chunks_revealed"], s["chunks_total"]),
        ),
        ("chunk updates", count_or_num(&s["updates"], 0)),
        (
            "update time p50 / p95 / max",
            format!(
                "{} / {} / {} ms",
                num(&s["update_ms"]["p50"], 1.0, 2),
                num(&s["update_ms"]["p95"], 1.0, 2),
                num(&s["update_ms"]["max"], 1.0, 2)
            ),
        ),
        ("replans", count_or_num(&s["replans"], 0)),
        ("failed replans", count_or_num(&s["replan_failures"], 0)),
        ("blocked events", count_or_num(&s["blocked_events"], 0)),
        ("flown", format!("{} m", num(&s["flown_m"], 1.0, 0))),
        (
            "samples every 0.25 m",
            count_or_num(&s["creature_samples"], 0),
        ),
        (
            "samples in a solid leaf",
            count_or_num(&s["creature_in_solid_samples"], 0),
        ),
        (
            "samples inside a pedestrian",
            count_or_num(&s["creature_obstacle_hits"], 0),
        ),
        (
            "closest to a pedestrian",
            format!("{} m", num(&s["creature_min_obstacle_distance_m"], 1.0, 2)),
        ),
        (
            "final scene equals a full bake",
            s["final_matches_full_bake"].to_string(),
        ),
        (
            "memory: world / full bake",
            format!(
                "{} / {} bytes",
                s["bytes_in_memory"]["world"], s["bytes_in_memory"]["full_bake"]
            ),
        ),
    ];
    for (k, v) in rows {
        let _ = write!(
            b,
            r#"<tr><td class="l">{}</td><td>{}</td></tr>"#,
            escape(k),
            escape(&v)
        );
    }
    b.push_str("</table>\n");
    b.push_str(&figure(
        &format!(
            r#"<svg class="fig" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {w} {h}" width="{w}" height="{h}"><image href="{}" x="0" y="0" width="{w}" height="{h}"/><text class="title" x="12" y="24">Live session, seed {seed}: revealed chunks by first arrival, walk, pedestrians, flights</text></svg>"#,
            png_uri(img),
            w = img.width(),
            h = img.height()
        ),
        "The campus from above as the world has it at the end (unrevealed areas pale). Revealed chunks are tinted by when they first arrived, blue early to yellow late; the red line is the user's walk (the dot its start), black lines the pedestrians' tracks, and the white-to-magenta lines the stretches of flight the dragon actually flew, first plan to last.",
    ));
    page(&format!("DragonPath live session, seed {seed}"), &b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_covers_markup_and_both_quotes() {
        assert_eq!(
            escape(r#"<a href="x">Tom & 'Jerry'</a>"#),
            "&lt;a href=&quot;x&quot;&gt;Tom &amp; &#39;Jerry&#39;&lt;/a&gt;"
        );
        assert_eq!(escape("λ 0.7 → ±"), "λ 0.7 → ±");
        assert_eq!(escape("&amp;"), "&amp;amp;");
    }

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o, "{i:?}");
        }
        assert_eq!(base64(&[0xff, 0xfe, 0xfd]), "//79");
    }

    #[test]
    fn the_eval_page_credits_openstreetmap_only_where_its_data_appears() {
        let r = serde_json::json!({
            "seed": 1, "cases_per_scene": 1, "reference": false,
            "summary": { "cases": 1 },
            "scenes": [{ "scene": "test.osm.pbf <&>", "cases": [] }],
        });
        let page = |osm| eval_page(&r, &[("cases", "cases")], &[[0; 2]; 10], &[], &r, osm);
        let credit = "© OpenStreetMap contributors, ODbL";
        assert!(page(true).contains(credit));
        assert!(!page(false).contains(credit));
        assert!(page(false).contains("test.osm.pbf &lt;&amp;&gt;"));
    }

    #[test]
    fn the_page_expects_what_it_holds() {
        let img = RgbImage::from_pixel(2, 2, image::Rgb([1, 2, 3]));
        let body = format!(
            r#"<svg class="fig"><image href="{}"/></svg><img src="{}">"#,
            png_uri(&img),
            png_uri(&img)
        );
        let p = page("a <title>", &body);
        assert!(p.contains(r#"data-expect-images="2" data-expect-figures="1""#));
        assert!(p.contains("<title>a &lt;title&gt;</title>"));
        assert!(p.contains("data:image/png;base64,iVBORw0KGgo"));
    }
}
