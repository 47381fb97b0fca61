//! `dragonpath demo`: the paper's section 6.1 scenarios on the procedural campus, the figure 8
//! ablation, the user-study conditions, and the changing-viewpoint sequence, with figures.
//! Everything follows from the seed, the users' poses included (drawn near each location's
//! intended spot by the open-view sampler of [`super::situations`]); `--seeds` runs a list of
//! seeds and tabulates the properties `cli/tests/demo.rs` asserts pass rates of.

use super::figures::{self, View};
use super::report;
use super::situations;
use dragonpath::bake::procedural::{Layout, Preset, generate_with_layout};
use dragonpath::bake::{BakeParams, bake, virtual_objects};
use dragonpath::plan::{
    Creature, Mode, Plan, PlanParams, PlanRequest, Prepared, StoryStep, UserPose, plan_with,
    replan_request,
};
use dragonpath::scene::{LeafId, Scene};
use glam::{Mat4, Vec2, Vec3};
use image::{Rgb, RgbImage};
use indicatif::{ProgressBar, ProgressStyle};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::time::Instant;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn load_or_bake(path: &Path, make: impl FnOnce() -> Res<Scene>) -> Res<Scene> {
    if let Ok(s) = Scene::load(path) {
        return Ok(s);
    }
    let s = make()?;
    s.save(path)?;
    Ok(s)
}

/// Metres around a scenario's intended spot within which its user may stand, tried in turn.
const NEAR: [f32; 3] = [20.0, 40.0, 80.0];
/// Degrees either side of the intended direction the user may face.
const FACING: f32 = 45.0;
/// The demo user's head pitch, degrees (a little up, as people look at a flying creature).
const PITCH: f32 = 3.0;
/// Location 3's virtual pond: radius and distance of its centre ahead of the user, metres
/// (inside the view the pose sampler checks is open, [`situations::OPEN_VIEW`]).
const POND_RADIUS: f32 = 7.0;
const POND_AHEAD: f32 = 20.0;

/// Yaw from `from` toward `to` (0 looks along −Z, 90 along −X).
fn yaw_toward(from: Vec2, to: Vec2) -> f32 {
    let d = to - from;
    (-d.x).atan2(-d.y).to_degrees()
}

/// A user standing near `at` (within [`NEAR`]), facing within [`FACING`] of `toward`, on walkable
/// open ground with a view open for [`situations::OPEN_VIEW`] m (eval's sampler,
/// [`situations::stand_among`]), and accepted by `accept`; deterministic for the rng.
fn open_pose(
    scene: &Scene,
    prep: &Prepared,
    at: Vec2,
    toward: Vec2,
    rng: &mut ChaCha8Rng,
    accept: impl Fn(&UserPose) -> bool,
) -> Res<UserPose> {
    let yaw = yaw_toward(at, toward);
    for r in NEAR {
        let leaves: Vec<LeafId> = prep
            .surface
            .iter()
            .zip(&prep.surface_centers)
            .filter(|(_, c)| Vec2::new(c.x, c.z).distance(at) <= r)
            .map(|(&l, _)| l)
            .collect();
        for _ in 0..16 {
            let Some(p) = situations::stand_among(scene, &leaves, yaw - FACING..yaw + FACING, rng)
            else {
                break;
            };
            let f = p.forward();
            let p = UserPose::looking(p.eye, (-f.x).atan2(-f.z).to_degrees(), PITCH);
            if accept(&p) {
                return Ok(p);
            }
        }
    }
    Err(format!(
        "no user pose with an open view within {} m of ({:.0}, {:.0})",
        NEAR[NEAR.len() - 1],
        at.x,
        at.y
    )
    .into())
}

/// Where location 3's pond goes: [`POND_AHEAD`] metres ahead of the user, on the terrain.
fn pond_center(layout: &Layout, user: &UserPose) -> Vec3 {
    let f = user.forward();
    let xz =
        Vec2::new(user.eye.x, user.eye.z) + Vec2::new(f.x, f.z).normalize_or_zero() * POND_AHEAD;
    Vec3::new(xz.x, layout.ground_height(xz.x, xz.y) + 0.3, xz.y)
}

/// Is there room for the pond ahead of `user`: bare, nearly level terrain (nothing above it —
/// no building, tree, rock or water — at the centre and around the rim)?
fn pond_fits(scene: &Scene, layout: &Layout, user: &UserPose) -> bool {
    let c = pond_center(layout, user);
    let mut heights = Vec::new();
    let bare = std::iter::once(Vec2::ZERO)
        .chain((0..8).map(|k| {
            Vec2::from_angle(k as f32 * std::f32::consts::FRAC_PI_4) * (POND_RADIUS + 2.0)
        }))
        .all(|d| {
            let (x, z) = (c.x + d.x, c.z + d.y);
            let g = layout.ground_height(x, z);
            heights.push(g);
            let top = Vec3::new(x, g + 20.0, z);
            scene
                .ray_hit_exact(top, Vec3::NEG_Y, 40.0)
                .is_some_and(|t| (top.y - t - g).abs() < 0.3)
        });
    let (lo, hi) = heights
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &h| {
            (a.min(h), b.max(h))
        });
    bare && hi - lo < 1.5
}

/// The rng of location `k`'s pose for a demo seed.
fn pose_rng(seed: u64, k: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ k)
}

/// The paper's figure 9 weights (λ_l 0.7, λ_vw 0.3), other defaults.
pub(crate) fn fig9_params(seed: u64) -> PlanParams {
    PlanParams {
        lambda_l: 0.7,
        lambda_vw: 0.3,
        seed,
        ..Default::default()
    }
}

fn story(actions: &[&str]) -> Vec<StoryStep> {
    actions.iter().map(|a| StoryStep::new(a)).collect()
}

/// Per action: the chosen place's strict percentile among the action's candidates (surface
/// leaves within D_max of the user) — the share of them strictly less compatible than it, so
/// ties never count for it — and the best strict percentile any candidate reaches (the share
/// strictly below the most compatible; below 1 where many places tie at the top).
fn rank(
    scene: &Scene,
    prep: &Prepared,
    user: &UserPose,
    plan: &Plan,
    d_max: f32,
) -> Vec<serde_json::Value> {
    plan.waypoints
        .iter()
        .map(|w| {
            let mut v: Vec<f32> = prep
                .surface
                .iter()
                .zip(&prep.surface_centers)
                .filter(|(_, c)| c.distance(user.eye) <= d_max)
                .map(|(&l, _)| scene.compatibility(l, w.action_index))
                .collect();
            v.sort_by(f32::total_cmp);
            let n = v.len().max(1) as f32;
            let below = v.partition_point(|&x| x < w.compatibility);
            let best = v.last().map_or(0, |&top| v.partition_point(|&x| x < top));
            serde_json::json!({
                "percentile": below as f32 / n,
                "best_percentile": best as f32 / n,
            })
        })
        .collect()
}

/// A named plan in the summary: the `plan` command's JSON ([`super::plan_json`]) plus the user
/// and, per waypoint, its rank among the candidates ([`rank`]).
fn scenario_json(
    name: &str,
    scene: &Scene,
    prep: &Prepared,
    user: &UserPose,
    plan: &Plan,
    d_max: f32,
) -> serde_json::Value {
    let mut j = super::plan_json(plan);
    j["name"] = serde_json::json!(name);
    j["user"] =
        serde_json::json!({ "eye": user.eye.to_array(), "forward": user.forward().to_array() });
    let ranks = rank(scene, prep, user, plan, d_max);
    if let Some(ws) = j["waypoints"].as_array_mut() {
        for (w, r) in ws.iter_mut().zip(ranks) {
            if let (Some(w), serde_json::Value::Object(r)) = (w.as_object_mut(), r) {
                w.extend(r);
            }
        }
    }
    j
}

/// The window that holds the user and the curve, at least `min` metres.
fn window(user: &UserPose, samples: &[(Vec3, bool)], min: f32, px: u32) -> View {
    let mut lo = Vec2::new(user.eye.x, user.eye.z);
    let mut hi = lo;
    for (p, _) in samples {
        lo = lo.min(Vec2::new(p.x, p.z));
        hi = hi.max(Vec2::new(p.x, p.z));
    }
    let size = (hi - lo).max_element().max(min) * 1.15;
    View::around((lo + hi) * 0.5, size, px)
}

fn save_png(img: &RgbImage, path: &Path) -> Res<()> {
    img.save(path)
        .map_err(|e| format!("writing {}: {e}", path.display()))?;
    Ok(())
}

/// Figure 9-like: top view with the curve, compatibility insets, and a side view.
fn scenario_figure(
    dir: &Path,
    file: &str,
    scene: &Scene,
    user: &UserPose,
    plan: &Plan,
    title: &str,
) -> Res<String> {
    let samples = figures::curve_samples(scene, user, plan);
    let view = window(user, &samples, 180.0, 800);
    let base = figures::top_view(scene, view);
    let mut top = base.clone();
    let mut insets = Vec::new();
    figures::overlay(&mut top, view, user, &samples, plan, [230, 20, 20]);
    let inset = 240;
    let side_h = 160;
    let mut fig = RgbImage::from_pixel(800 + inset, 800 + side_h, Rgb([255, 255, 255]));
    figures::paste(&mut fig, &top, 0, 0);
    for (k, w) in plan.waypoints.iter().enumerate().take(3) {
        let small = View {
            lo: view.lo,
            scale: view.scale * 800.0 / inset as f32,
            px: inset,
        };
        let map = figures::compat_map(scene, small, w.action_index, Some(w.position));
        figures::paste(&mut fig, &map, 800, (k as u32) * (inset + 20));
        insets.push(report::Inset {
            action: w.action.clone(),
            compatibility: w.compatibility,
            map,
        });
        let c = figures::action_colour(&w.action);
        for x in 800..800 + inset {
            for y in 0..6 {
                fig.put_pixel(x, (k as u32) * (inset + 20) + inset + 2 + y, Rgb(c));
            }
        }
    }
    let side = figures::side_view(scene, &samples, 800, side_h);
    figures::paste(&mut fig, &side, 0, 800);
    save_png(&fig, &dir.join(format!("{file}.png")))?;
    save_png(&top, &dir.join(format!("{file}-top.png")))?;
    figures::svg(
        &dir.join(format!("{file}.svg")),
        &format!("{file}-top.png"),
        view,
        user,
        &samples,
        plan,
        title,
    )?;
    let track = report::Track {
        user,
        samples: &samples,
        plan,
        colour: [230, 20, 20],
        labels: true,
        sector: true,
    };
    Ok(report::scenario_figure(
        title, &base, view, &track, &insets, &side,
    ))
}

/// Random draws of the user-study baseline.
const RANDOM_DRAWS: usize = 20;

/// Surface places the user sees: within D_max, centre in the view frustum, an exact ray to
/// just above it unoccluded (the places a fair baseline may choose from).
fn places_in_view(scene: &Scene, prep: &Prepared, user: &UserPose, d_max: f32) -> Vec<LeafId> {
    let f = user.frustum();
    prep.surface
        .iter()
        .zip(&prep.surface_centers)
        .filter(|&(_, &c)| {
            c.distance(user.eye) <= d_max
                && f.contains(c)
                && !scene.segment_occluded_exact(user.eye, c + Vec3::Y * 0.25)
        })
        .map(|(&l, _)| l)
        .collect()
}

fn mean_compatibility(p: &Plan) -> f32 {
    p.waypoints.iter().map(|w| w.compatibility).sum::<f32>() / p.waypoints.len().max(1) as f32
}

/// Mean and sample standard deviation of every numeric field of `rows` (JSON objects).
fn mean_sd(rows: &[serde_json::Value]) -> (serde_json::Value, serde_json::Value) {
    let (mut mean, mut sd) = (serde_json::Map::new(), serde_json::Map::new());
    let Some(first) = rows.first().and_then(|r| r.as_object()) else {
        return (mean.into(), sd.into());
    };
    for k in first.keys() {
        let v: Vec<f64> = rows.iter().filter_map(|r| r[k].as_f64()).collect();
        if v.len() != rows.len() {
            continue;
        }
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        mean.insert(k.clone(), serde_json::json!(m));
        sd.insert(k.clone(), serde_json::json!(var.sqrt()));
    }
    (mean.into(), sd.into())
}

/// The user-study conditions (paper §7) for one user and story. Both baselines choose among
/// the places the user sees within D_max ([`places_in_view`]), so they are not handicapped by
/// places behind the user: the random baseline is [`RANDOM_DRAWS`] draws (metrics as mean and
/// `metrics_sd`), the designer takes per action the most compatible such place (nearest the
/// user among equals); both fly traditional A*.
fn user_study(
    scene: &Scene,
    prep: &Prepared,
    user: &UserPose,
    actions: &[&str],
    seed: u64,
) -> Res<Vec<serde_json::Value>> {
    let params = fig9_params(seed);
    let seen = places_in_view(scene, prep, user, params.d_max);
    if seen.is_empty() {
        return Err("the user-study baselines need a place in view".into());
    }
    let o = scene.octree();
    let run = |st: Vec<StoryStep>, mode: Mode| {
        let mut req = PlanRequest::new(*user, st);
        req.params = fig9_params(seed);
        req.params.mode = mode;
        plan_with(scene, prep, &req, None)
    };
    let mut rng = pose_rng(seed, 100);
    let mut draws = Vec::new();
    let mut failed = 0usize;
    while draws.len() < RANDOM_DRAWS && failed < RANDOM_DRAWS {
        let st = actions
            .iter()
            .map(|a| StoryStep::fixed(a, o.leaf_center(seen[rng.random_range(0..seen.len())])))
            .collect();
        match run(st, Mode::Traditional) {
            Ok(p) => {
                let mut m = serde_json::to_value(&p.metrics)?;
                m["mean_compatibility"] = serde_json::json!(mean_compatibility(&p));
                draws.push(m);
            }
            Err(_) => failed += 1,
        }
    }
    let (mean, sd) = mean_sd(&draws);
    let mut random = serde_json::json!({
        "name": "random in view + traditional A* (baseline)",
        "draws": draws.len(),
        "failed_draws": failed,
        "metrics": mean,
        "metrics_sd": sd,
    });
    random["mean_compatibility"] = random["metrics"]["mean_compatibility"].clone();
    random["mean_compatibility_sd"] = random["metrics_sd"]["mean_compatibility"].clone();
    let designer: Vec<StoryStep> = actions
        .iter()
        .map(|a| {
            let ai = scene.action_index(a).expect("built-in action");
            let best = seen
                .iter()
                .copied()
                .max_by(|&x, &y| {
                    let (cx, cy) = (scene.compatibility(x, ai), scene.compatibility(y, ai));
                    cx.total_cmp(&cy).then(
                        o.leaf_center(y)
                            .distance(user.eye)
                            .total_cmp(&o.leaf_center(x).distance(user.eye)),
                    )
                })
                .expect("a place in view");
            StoryStep::fixed(a, o.leaf_center(best))
        })
        .collect();
    let mut out = vec![random];
    for (name, st, mode) in [
        (
            "designer in view + traditional A*",
            designer,
            Mode::Traditional,
        ),
        (
            "annealed waypoints + traditional A*",
            story(actions),
            Mode::Traditional,
        ),
        (
            "annealed waypoints + modified A* (ours)",
            story(actions),
            Mode::Flying,
        ),
    ] {
        let p = run(st, mode)?;
        let mut j = scenario_json(name, scene, prep, user, &p, params.d_max);
        j["mean_compatibility"] = serde_json::json!(mean_compatibility(&p));
        out.push(j);
    }
    Ok(out)
}

/// Figure 8: one top-view panel per ablation variant.
fn ablation_figure(
    out: &Path,
    campus: &Scene,
    user: &UserPose,
    plans: &[Plan],
    titles: &[&str],
) -> Res<String> {
    let user = *user;
    // Exact-ray samples once per plan: they size the window and draw the panel.
    let sampled: Vec<Vec<(Vec3, bool)>> = plans
        .iter()
        .map(|p| figures::curve_samples(campus, &user, p))
        .collect();
    let all: Vec<(Vec3, bool)> = sampled.concat();
    let view = window(&user, &all, 180.0, 420);
    let base = figures::top_view(campus, view);
    let mut grid = RgbImage::from_pixel(420 * 3 + 20, 420 * 2 + 10, Rgb([255, 255, 255]));
    for (k, (p, s)) in plans.iter().zip(&sampled).enumerate() {
        let mut panel = base.clone();
        figures::overlay(&mut panel, view, &user, s, p, [230, 20, 20]);
        figures::paste(
            &mut grid,
            &panel,
            (k as u32 % 3) * 430,
            (k as u32 / 3) * 430,
        );
    }
    save_png(&grid, &out.join("fig8-ablation.png"))?;
    let panels: Vec<(String, report::Track)> = plans
        .iter()
        .zip(&sampled)
        .zip(titles)
        .map(|((p, s), t)| {
            let track = report::Track {
                user: &user,
                samples: s,
                plan: p,
                colour: [230, 20, 20],
                labels: true,
                sector: true,
            };
            (t.to_string(), track)
        })
        .collect();
    Ok(report::ablation_figure(&base, view, &panels))
}

/// Figure 10: every replanned curve of the walking user, old to new from blue to red.
fn viewpoint_figure(
    out: &Path,
    campus: &Scene,
    user: &UserPose,
    curves: &[(UserPose, Plan)],
) -> Res<String> {
    let user = *user;
    let sampled: Vec<Vec<(Vec3, bool)>> = curves
        .iter()
        .map(|(u, p)| figures::curve_samples(campus, u, p))
        .collect();
    let all: Vec<(Vec3, bool)> = sampled.concat();
    let view = window(&user, &all, 180.0, 800);
    let base = figures::top_view(campus, view);
    let mut fig10 = base.clone();
    let colour = |k: usize| {
        let f = k as f32 / (curves.len() - 1).max(1) as f32;
        [
            (120.0 + 120.0 * f) as u8,
            (20.0 + 60.0 * (1.0 - f)) as u8,
            (200.0 * (1.0 - f)) as u8,
        ]
    };
    for (k, ((u, p), s)) in curves.iter().zip(&sampled).enumerate() {
        figures::overlay(&mut fig10, view, u, s, p, colour(k));
    }
    save_png(&fig10, &out.join("fig10-changing-viewpoint.png"))?;
    let last = curves.len() - 1;
    let tracks: Vec<report::Track> = curves
        .iter()
        .zip(&sampled)
        .enumerate()
        .map(|(k, ((u, p), s))| report::Track {
            user: u,
            samples: s,
            plan: p,
            colour: colour(k),
            labels: k == last,
            sector: k == 0 || k == last,
        })
        .collect();
    Ok(report::viewpoint_figure(&base, view, &tracks))
}

/// Runs the demo; writes `summary.json` and, with `figures`, the figures into `out`; returns
/// the summary.
pub fn run(out: &Path, seed: u64, quiet: bool, with_figures: bool) -> Res<serde_json::Value> {
    std::fs::create_dir_all(out).map_err(|e| format!("creating {}: {e}", out.display()))?;
    let t0 = Instant::now();
    let bar = (!quiet).then(|| {
        let b = ProgressBar::new(9);
        b.set_style(
            ProgressStyle::with_template("{msg:40} {bar:30} {pos}/{len} {elapsed}")
                .expect("static template"),
        );
        b
    });
    let step = |msg: &str| {
        if let Some(b) = &bar {
            b.set_message(msg.to_string());
            b.inc(1);
        }
    };
    step("baking the campus");
    let (soup, layout) = generate_with_layout(Preset::Campus, seed);
    let campus = load_or_bake(&out.join(format!("campus-{seed}.dpscene")), || {
        Ok(bake(&soup, &BakeParams::default(), None)?)
    })?;
    // The user's pose per location: the paper's intent (near the lake looking at it; farther
    // off; far from it looking back into the campus, with a virtual pond ahead), the exact spot
    // and facing drawn from the seed among poses with an open view.
    let prep_c = Prepared::new(&campus);
    campus.exact_mesh();
    let lake = layout.lake_center;
    let l1 = open_pose(
        &campus,
        &prep_c,
        lake + Vec2::new(70.0, 0.0),
        lake,
        &mut pose_rng(seed, 1),
        |_| true,
    )?;
    let l2 = open_pose(
        &campus,
        &prep_c,
        lake + Vec2::new(-20.0, -80.0),
        lake + Vec2::new(-10.0, 10.0),
        &mut pose_rng(seed, 2),
        |_| true,
    )?;
    let far = Vec2::new(-lake.x, -lake.y).normalize_or_zero() * layout.size * 0.3;
    let l3 = open_pose(
        &campus,
        &prep_c,
        far,
        Vec2::ZERO,
        &mut pose_rng(seed, 3),
        |p| pond_fits(&campus, &layout, p),
    )?;
    let pond_c = pond_center(&layout, &l3);
    step("baking location 3 with a virtual pond");
    let with_pond = load_or_bake(&out.join(format!("campus-{seed}-pond.dpscene")), || {
        let mut s = soup.clone();
        virtual_objects::add_virtual(
            &mut s,
            &virtual_objects::pond(pond_c, POND_RADIUS)?,
            Mat4::IDENTITY,
        )?;
        Ok(bake(&s, &BakeParams::default(), None)?)
    })?;
    let prep_p = Prepared::new(&with_pond);
    with_pond.exact_mesh();
    let locations = [l1, l2, l3];
    let story_a = ["sleep", "sit", "swim"];
    let story_b = ["sit", "eat", "sleep"];
    let scenarios: [(&str, &[&str], usize); 4] = [
        ("storyA-location1", &story_a, 0),
        ("storyA-location2", &story_a, 1),
        ("storyA-location3", &story_a, 2),
        ("storyB-location3", &story_b, 2),
    ];
    let mut sc_json = Vec::new();
    let mut figs = report::DemoFigures::default();
    for (name, st, li) in scenarios {
        step(&format!("planning {name}"));
        let (scene, prep) = if li == 2 {
            (&with_pond, &prep_p)
        } else {
            (&campus, &prep_c)
        };
        let user = locations[li];
        let mut req = PlanRequest::new(user, story(st));
        req.params = fig9_params(seed);
        let plan = plan_with(scene, prep, &req, None)?;
        if with_figures {
            let svg = scenario_figure(
                out,
                &format!("fig9-{name}"),
                scene,
                &user,
                &plan,
                &format!("{name}: {}", st.join(" → ")),
            )?;
            figs.scenarios.push((name.to_string(), svg));
        }
        sc_json.push(scenario_json(
            name,
            scene,
            prep,
            &user,
            &plan,
            req.params.d_max,
        ));
    }

    // Figure 8: the ablation at location 1, story A.
    step("figure 8 ablation");
    let user = l1;
    let variants = std::iter::once(("all costs", (|_| {}) as fn(&mut PlanParams)))
        .chain(super::ABLATIONS.iter().map(|a| (a.title, a.apply)));
    let mut plans = Vec::new();
    let mut titles = Vec::new();
    let mut ab_json = Vec::new();
    for (name, f) in variants {
        titles.push(name);
        let mut req = PlanRequest::new(user, story(&story_a));
        req.params = fig9_params(seed);
        f(&mut req.params);
        let p = plan_with(&campus, &prep_c, &req, None)?;
        ab_json.push(scenario_json(
            name,
            &campus,
            &prep_c,
            &user,
            &p,
            req.params.d_max,
        ));
        plans.push(p);
    }
    if with_figures {
        figs.ablation = Some(ablation_figure(out, &campus, &user, &plans, &titles)?);
    }

    // The user-study conditions (paper §7), at location 1, story A.
    step("user-study conditions");
    let study = user_study(&campus, &prep_c, &user, &story_a, seed)?;

    // Figure 10: the user walks 10 m sideways, replanning every metre.
    step("changing viewpoint");
    let side = user.orientation * Vec3::X;
    let mut req = PlanRequest::new(user, story(&story_a));
    req.params = fig9_params(seed);
    let mut current = plan_with(&campus, &prep_c, &req, None)?;
    let mut curves = vec![(user, current.clone())];
    let mut times = Vec::new();
    let mut along = 0.0f32;
    let mut done = 0usize;
    for k in 1..=10 {
        along = (along + 6.0).min(current.curve.length() * 0.5);
        let t = current.curve.t_at_length(along);
        let creature = Creature {
            position: current.curve.eval(t),
            heading: current.curve.tangent(t),
        };
        let passed = current.waypoints.iter().filter(|w| w.curve_t <= t).count();
        let pose = UserPose {
            eye: user.eye + side * k as f32,
            ..user
        };
        let absolute_done = (done + passed).min(story_a.len() - 1);
        let r = replan_request(
            &current,
            absolute_done - done,
            creature,
            vec![pose],
            fig9_params(seed),
        )?;
        let t1 = Instant::now();
        let next = plan_with(&campus, &prep_c, &r, None)?;
        times.push(t1.elapsed().as_secs_f64() * 1e3);
        done = absolute_done;
        along = 0.0;
        current = next;
        curves.push((pose, current.clone()));
    }
    if with_figures {
        figs.viewpoint = Some(viewpoint_figure(out, &campus, &user, &curves)?);
    }

    step("writing summary");
    let summary = serde_json::json!({
        "seed": seed,
        "scenarios": sc_json,
        "ablation": ab_json,
        "user_study_conditions": study,
        "changing_viewpoint": { "steps_m": 1.0, "replan_ms": times },
        "total_s": t0.elapsed().as_secs_f64(),
        "credits": "procedural campus; no OpenStreetMap data in these figures",
    });
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?,
    )?;
    let page = report::demo_page(&summary, &figs, &serde_json::to_value(fig9_params(seed))?);
    let index = out.join("index.html");
    std::fs::write(&index, page).map_err(|e| format!("writing {}: {e}", index.display()))?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(summary)
}

/// Prints the summary tables.
pub fn print(summary: &serde_json::Value, out: &Path) {
    let row = |j: &serde_json::Value| {
        let wps: Vec<String> = j["waypoints"]
            .as_array()
            .map(|a| {
                a.iter()
                    .map(|w| {
                        format!(
                            "{} {:.2}/{:.2}",
                            w["action"].as_str().unwrap_or("?"),
                            w["compatibility"].as_f64().unwrap_or(0.0),
                            w["visibility"].as_f64().unwrap_or(0.0)
                        )
                    })
                    .collect()
            })
            .unwrap_or_default();
        println!(
            "  {:<46} {:>5.0} % {:>6.0} m {:>5.0}° {:>5.0} m {:>6.1} ms  {}",
            j["name"].as_str().unwrap_or(""),
            j["metrics"]["visible_fraction"].as_f64().unwrap_or(0.0) * 100.0,
            j["metrics"]["length"].as_f64().unwrap_or(0.0),
            j["metrics"]["max_turn_deg"].as_f64().unwrap_or(0.0),
            j["metrics"]["mean_distance"].as_f64().unwrap_or(0.0),
            j["timings"]["total_ms"].as_f64().unwrap_or(0.0),
            wps.join(", ")
        );
    };
    let head = || {
        println!(
            "  {:<46} {:>7} {:>8} {:>6} {:>7} {:>9}  waypoints (compatibility/visibility)",
            "", "visible", "length", "turn", "dist", "time"
        )
    };
    println!("Section 6.1 scenarios (paper figure 9):");
    head();
    summary["scenarios"]
        .as_array()
        .into_iter()
        .flatten()
        .for_each(row);
    println!("Figure 8 ablation, story A at location 1:");
    head();
    summary["ablation"]
        .as_array()
        .into_iter()
        .flatten()
        .for_each(row);
    println!("User-study conditions (paper section 7), story A at location 1:");
    head();
    for j in summary["user_study_conditions"]
        .as_array()
        .into_iter()
        .flatten()
    {
        row(j);
        if let Some(sd) = j["metrics_sd"].as_object() {
            let g = |k: &str| sd.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
            println!(
                "  {:<46} ±{:>4.0} % ±{:>5.0} m ±{:>4.0}° ±{:>4.0} m  (sd over {} draws; mean compatibility {:.2} ± {:.2})",
                "",
                g("visible_fraction") * 100.0,
                g("length"),
                g("max_turn_deg"),
                g("mean_distance"),
                j["draws"],
                j["mean_compatibility"].as_f64().unwrap_or(f64::NAN),
                j["mean_compatibility_sd"].as_f64().unwrap_or(f64::NAN),
            );
        }
    }
    let t: Vec<String> = summary["changing_viewpoint"]["replan_ms"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|v| format!("{:.1}", v.as_f64().unwrap_or(0.0)))
        .collect();
    println!(
        "Changing viewpoint (figure 10): replans every 1 m took {} ms",
        t.join(", ")
    );
    println!(
        "Figures and summary.json in {} ({:.1} s)",
        out.display(),
        summary["total_s"].as_f64().unwrap_or(0.0)
    );
    let index = out.join("index.html");
    println!(
        "Open the report: {}",
        std::fs::canonicalize(&index).unwrap_or(index).display()
    );
}

/// One checked property of the demo: its name in the per-seed table and how one seed's
/// summary fares (passed, out of).
struct Property {
    name: &'static str,
    check: fn(&serde_json::Value) -> (usize, usize),
}

fn metric(v: &serde_json::Value, k: &str) -> f64 {
    v["metrics"][k].as_f64().unwrap_or(f64::NAN)
}

fn json_mean_compatibility(v: &serde_json::Value) -> f64 {
    let w = v["waypoints"].as_array().map_or(&[][..], Vec::as_slice);
    w.iter()
        .filter_map(|x| x["compatibility"].as_f64())
        .sum::<f64>()
        / w.len().max(1) as f64
}

fn named<'a>(list: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    list.as_array()
        .and_then(|a| a.iter().find(|v| v["name"] == name))
        .unwrap_or(&serde_json::Value::Null)
}

/// A one-of-one property from a comparison.
fn one(ok: bool) -> (usize, usize) {
    (usize::from(ok), 1)
}

/// What `cli/tests/demo.rs` asserts pass rates of, in the order of the per-seed table.
const PROPERTIES: [Property; 11] = [
    Property {
        name: "visible ≥ 0.9",
        check: |s| {
            let sc = s["scenarios"].as_array().map_or(&[][..], Vec::as_slice);
            let ok = sc.iter().filter(|v| metric(v, "visible_fraction") >= 0.9);
            (ok.count(), sc.len())
        },
    },
    Property {
        name: "percentile ≥ 0.9",
        check: |s| {
            let w: Vec<&serde_json::Value> = s["scenarios"]
                .as_array()
                .into_iter()
                .flatten()
                .flat_map(|v| v["waypoints"].as_array().into_iter().flatten())
                .collect();
            let ok = w.iter().filter(|x| x["percentile"].as_f64() >= Some(0.9));
            (ok.count(), w.len())
        },
    },
    Property {
        name: "swims in the pond",
        check: |s| {
            let w = &s["scenarios"][2]["waypoints"];
            let swim = w
                .as_array()
                .and_then(|a| a.iter().find(|x| x["action"] == "swim"));
            one(swim.is_some_and(|x| x["compatibility"].as_f64() > Some(0.9)))
        },
    },
    Property {
        name: "no vis.: less visible",
        check: |s| {
            let (a, f) = (&s["ablation"], named(&s["ablation"], "all costs"));
            let v = metric(named(a, "without visibility"), "visible_fraction");
            one(v < metric(f, "visible_fraction") - 0.1)
        },
    },
    Property {
        name: "no dist.: farther",
        check: |s| {
            let (a, f) = (&s["ablation"], named(&s["ablation"], "all costs"));
            let v = metric(named(a, "without distance"), "mean_distance");
            one(v > metric(f, "mean_distance"))
        },
    },
    Property {
        name: "no smooth.: sharper",
        check: |s| {
            let (a, f) = (&s["ablation"], named(&s["ablation"], "all costs"));
            let v = metric(named(a, "without smoothness"), "max_turn_deg");
            one(v > metric(f, "max_turn_deg"))
        },
    },
    Property {
        name: "trad.: shorter",
        check: |s| {
            let (a, f) = (&s["ablation"], named(&s["ablation"], "all costs"));
            one(metric(named(a, "traditional A*"), "length") < metric(f, "length"))
        },
    },
    Property {
        name: "trad.: farther or less visible",
        check: |s| {
            let (a, f) = (&s["ablation"], named(&s["ablation"], "all costs"));
            let t = named(a, "traditional A*");
            one(metric(t, "mean_distance") > metric(f, "mean_distance")
                || metric(t, "visible_fraction") < metric(f, "visible_fraction"))
        },
    },
    Property {
        name: "no compat.: −0.2 compat.",
        check: |s| {
            let (a, f) = (&s["ablation"], named(&s["ablation"], "all costs"));
            let v = json_mean_compatibility(named(a, "without compatibility"));
            one(v < json_mean_compatibility(f) - 0.2)
        },
    },
    Property {
        name: "ours ≥ random (mean) visible",
        check: |s| {
            let st = &s["user_study_conditions"];
            one(metric(&st[3], "visible_fraction") >= metric(&st[0], "visible_fraction"))
        },
    },
    Property {
        name: "ours ≥ designer visible",
        check: |s| {
            let st = &s["user_study_conditions"];
            one(metric(&st[3], "visible_fraction") >= metric(&st[1], "visible_fraction"))
        },
    },
];

/// A list of demo seeds (`--seeds`).
#[derive(Clone, Debug)]
pub struct Seeds(pub Vec<u64>);

/// Parses `A-B` or `A,B,C` (or a mix: `1-5,9`) into seeds.
pub fn parse_seeds(s: &str) -> Result<Seeds, String> {
    let mut out = Vec::new();
    for part in s.split(',') {
        let num = |x: &str| {
            x.trim()
                .parse::<u64>()
                .map_err(|e| format!("{x:?} is not a seed: {e}"))
        };
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (num(a)?, num(b)?);
                if a > b {
                    return Err(format!("empty seed range {part}"));
                }
                out.extend(a..=b);
            }
            None => out.push(num(part)?),
        }
    }
    Ok(Seeds(out))
}

/// Runs the demo for every seed (each in `out/seed-N`) and returns the per-seed summaries, the
/// per-seed property table and each property's pass rate over all seeds.
pub fn run_seeds(out: &Path, seeds: &[u64], with_figures: bool) -> Res<serde_json::Value> {
    let mut summaries = Vec::new();
    let mut rows = Vec::new();
    let mut totals = [(0usize, 0usize); PROPERTIES.len()];
    for &seed in seeds {
        let t = Instant::now();
        let s = run(&out.join(format!("seed-{seed}")), seed, true, with_figures)?;
        let cells: Vec<(usize, usize)> = PROPERTIES.iter().map(|p| (p.check)(&s)).collect();
        for (t, c) in totals.iter_mut().zip(&cells) {
            t.0 += c.0;
            t.1 += c.1;
        }
        eprintln!("demo: seed {seed} in {:.1} s", t.elapsed().as_secs_f64());
        rows.push(serde_json::json!({
            "seed": seed,
            "passed": cells.iter().map(|c| c.0).collect::<Vec<_>>(),
            "of": cells.iter().map(|c| c.1).collect::<Vec<_>>(),
        }));
        summaries.push(s);
    }
    // The figure-8 means over the seeds (the paper's claims are about these).
    let variants: Vec<String> = summaries
        .first()
        .and_then(|s| s["ablation"].as_array())
        .into_iter()
        .flatten()
        .filter_map(|v| v["name"].as_str().map(String::from))
        .collect();
    let ablation_means: Vec<serde_json::Value> = variants
        .iter()
        .map(|n| {
            let rows: Vec<serde_json::Value> = summaries
                .iter()
                .map(|s| {
                    let v = named(&s["ablation"], n);
                    let mut m = v["metrics"].clone();
                    m["mean_compatibility"] = serde_json::json!(json_mean_compatibility(v));
                    m
                })
                .collect();
            let mut m = mean_sd(&rows).0;
            m["name"] = serde_json::json!(n);
            m
        })
        .collect();
    Ok(serde_json::json!({
        "seeds": seeds,
        "properties": PROPERTIES.iter().map(|p| p.name).collect::<Vec<_>>(),
        "table": rows,
        "pass_rates": PROPERTIES
            .iter()
            .zip(&totals)
            .map(|(p, t)| (p.name.to_string(), serde_json::json!(t.0 as f64 / t.1.max(1) as f64)))
            .collect::<serde_json::Map<_, _>>(),
        "ablation_means": ablation_means,
        "summaries": summaries,
    }))
}

/// Prints [`run_seeds`]' table as Markdown (the README's per-seed table).
pub fn print_seeds(r: &serde_json::Value) {
    let names: Vec<&str> = PROPERTIES.iter().map(|p| p.name).collect();
    println!("| seed | {} |", names.join(" | "));
    println!("|---:|{}", "---:|".repeat(names.len()));
    for row in r["table"].as_array().into_iter().flatten() {
        let cells: Vec<String> = (0..names.len())
            .map(|k| {
                let (p, n) = (row["passed"][k].as_u64(), row["of"][k].as_u64());
                match (p, n) {
                    (Some(p), Some(1)) => if p == 1 { "✓" } else { "✗" }.to_string(),
                    (Some(p), Some(n)) => format!("{p}/{n}"),
                    _ => "?".to_string(),
                }
            })
            .collect();
        println!("| {} | {} |", row["seed"], cells.join(" | "));
    }
    let rates: Vec<String> = names
        .iter()
        .map(|n| format!("{:.2}", r["pass_rates"][*n].as_f64().unwrap_or(f64::NAN)))
        .collect();
    println!("| pass rate | {} |", rates.join(" | "));
    println!();
    println!("Figure 8 means over the seeds:");
    println!(
        "  {:<24} {:>8} {:>8} {:>7} {:>8} {:>8}",
        "", "visible", "length", "turn", "dist", "compat."
    );
    for m in r["ablation_means"].as_array().into_iter().flatten() {
        let n = m["name"].as_str().unwrap_or("?");
        let g = |k: &str| m[k].as_f64().unwrap_or(f64::NAN);
        println!(
            "  {n:<24} {:>7.0}% {:>6.0} m {:>6.0}° {:>6.0} m {:>8.2}",
            g("visible_fraction") * 100.0,
            g("length"),
            g("max_turn_deg"),
            g("mean_distance"),
            g("mean_compatibility")
        );
    }
}
