//! `dragonpath eval`: the planner's story quality over many situations, as users of the plugin
//! meet them — people standing where people stand, random stories, several scenes — rather than
//! the demo's three locations. Deterministic for a seed (apart from the timings).
//!
//! Every figure is computed here from the scene and the plan's curve, independently of what the
//! planner says about itself, except `visible_fraction`, `cost` and `plan_ms`, which are the
//! plan's own (the visible fraction is the exact-ray curve metric, checked elsewhere).

use super::Res;
use super::bench::percentile;
use super::situations::stand;
use dragonpath::bake::import;
use dragonpath::bake::procedural::{self, Preset};
use dragonpath::bake::{BakeParams, bake};
use dragonpath::plan::{
    Plan, PlanParams, PlanRequest, Prepared, PreviousPlan, StoryStep, UserPose, plan_with,
};
use dragonpath::scene::Scene;
use glam::Vec3;
use image::{Rgb, RgbImage};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use std::io::IsTerminal;
use std::path::Path;

/// A story action needs a place at least this compatible within [`STORY_RADIUS`].
const COMPATIBLE: f32 = 0.5;
/// Two consecutive places closer than this, metres, count as a step done in place (the
/// creature barely flies), whatever the planner's own separation setting.
const IN_PLACE_M: f32 = 1.0;
/// Radius in which a story's actions must have a compatible place, metres.
const STORY_RADIUS: f32 = 150.0;
/// Independent chains of the reference optimum, and their iteration multiplier.
const REFERENCE_CHAINS: u64 = 16;
const REFERENCE_ITERATIONS: u32 = 4;
/// Annealer seeds for the cost spread.
const SPREAD_SEEDS: u64 = 8;
/// Metres the user walks, one replan per metre, to measure how stable stories are.
const WALK_M: f32 = 10.0;

/// What to evaluate.
pub struct EvalOptions {
    /// Cases per scene.
    pub cases: usize,
    /// Seed of poses, stories and annealers.
    pub seed: u64,
    /// Also compute the reference optimum and the seed spread (≈ 70 plans per case).
    pub reference: bool,
}

/// Candidate places of the planner for a surface action: surface leaves within `d` of the eye.
fn candidates<'a>(prep: &'a Prepared, eye: Vec3, d: f32) -> impl Iterator<Item = (u32, Vec3)> + 'a {
    prep.surface
        .iter()
        .zip(&prep.surface_centers)
        .filter(move |(_, c)| c.distance_squared(eye) <= d * d)
        .map(|(&l, &c)| (l, c))
}

/// Is there a place for `action` at least [`COMPATIBLE`] within `d_max` that the user sees
/// (centre in the view frustum, exact ray to it unoccluded)?
fn feasible_in_view(
    scene: &Scene,
    prep: &Prepared,
    pose: &UserPose,
    action: usize,
    d_max: f32,
) -> bool {
    let f = pose.frustum();
    candidates(prep, pose.eye, d_max).any(|(l, c)| {
        scene.compatibility(l, action) >= COMPATIBLE
            && f.contains(c)
            && !scene.segment_occluded_exact(pose.eye, c + Vec3::Y * 0.25)
    })
}

/// Largest angle between curve tangents 1 m apart over the whole curve, degrees (no
/// exclusion around waypoints, unlike the plan's own metric).
fn max_turn_everywhere(plan: &Plan) -> f32 {
    let c = &plan.curve;
    let n = c.length().floor() as usize;
    let mut best = 0.0f32;
    let mut prev: Option<Vec3> = None;
    for k in 0..=n {
        let t = c.tangent(c.t_at_length(k as f32)).normalize_or_zero();
        if let Some(p) = prev
            && t != Vec3::ZERO
            && p != Vec3::ZERO
        {
            best = best.max(p.dot(t).clamp(-1.0, 1.0).acos().to_degrees());
        }
        prev = Some(t);
    }
    best
}

/// Distances from the eye along the curve, sampled every 0.5 m: (mean, min), metres.
fn distances(plan: &Plan, eye: Vec3) -> (f32, f32) {
    let c = &plan.curve;
    let n = (c.length() / 0.5).floor() as usize;
    let d: Vec<f32> = (0..=n)
        .map(|k| c.point_at_length(k as f32 * 0.5).distance(eye))
        .collect();
    let mean = d.iter().sum::<f32>() / d.len().max(1) as f32;
    (mean, d.iter().copied().fold(f32::INFINITY, f32::min))
}

fn plan_case(
    scene: &Scene,
    prep: &Prepared,
    pose: UserPose,
    story: &[String],
    params: PlanParams,
) -> Result<Plan, String> {
    let mut req = PlanRequest::new(pose, story.iter().map(|a| StoryStep::new(a)).collect());
    req.params = params;
    plan_with(scene, prep, &req, None).map_err(|e| e.to_string())
}

/// The `q` quantile by linear interpolation between order statistics (8 seeds have no
/// nearest-rank p90 other than their maximum).
fn quantile(v: &[f64], q: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    match s.len() {
        0 => f64::NAN,
        n => {
            let x = q * (n - 1) as f64;
            let (i, f) = (x.floor() as usize, x.fract());
            s[i] + (s[(i + 1).min(n - 1)] - s[i]) * f
        }
    }
}

/// Seen from `pose` by an exact ray (not the planner's depth maps).
fn seen_exact(scene: &Scene, pose: &UserPose, q: Vec3) -> bool {
    pose.frustum().contains(q) && !scene.segment_occluded_exact(pose.eye, q)
}

/// The visible fraction of the story's in-view part (the waypoints of actions `feasible` in
/// view and the curve between two such consecutive waypoints, every 0.5 m), checked by exact
/// rays; `None` without such waypoints. Also how many waypoints are out of view and how many
/// of those carry a look direction that points at them (within 1°).
fn in_view_part(
    scene: &Scene,
    pose: &UserPose,
    plan: &Plan,
    feasible: &[bool],
) -> (Option<f64>, usize, usize) {
    let c = &plan.curve;
    let mut pts: Vec<Vec3> = Vec::new();
    for (i, w) in plan.waypoints.iter().enumerate() {
        if !feasible.get(w.step).copied().unwrap_or(false) {
            continue;
        }
        pts.push(w.position);
        if let Some(n) = plan.waypoints.get(i + 1)
            && feasible.get(n.step).copied().unwrap_or(false)
        {
            let (a, b) = (c.length_at(w.curve_t), c.length_at(n.curve_t));
            let k = ((b - a) / 0.5).ceil().max(1.0) as usize;
            pts.extend((0..=k).map(|j| c.point_at_length(a + (b - a) * j as f32 / k as f32)));
        }
    }
    let part = (!pts.is_empty()).then(|| {
        pts.iter().filter(|&&q| seen_exact(scene, pose, q)).count() as f64 / pts.len() as f64
    });
    let (mut out, mut ok) = (0, 0);
    for w in &plan.waypoints {
        if seen_exact(scene, pose, w.position) {
            continue;
        }
        out += 1;
        let (y, p) = (w.look_yaw_deg.to_radians(), w.look_pitch_deg.to_radians());
        let dir = Vec3::new(-y.sin() * p.cos(), p.sin(), -y.cos() * p.cos());
        let to = (w.position - pose.eye).normalize_or_zero();
        ok += usize::from(dir.dot(to) >= 1f32.to_radians().cos());
    }
    (part, ok, out)
}

/// What a walk measured ([`walk`]).
struct Walked {
    /// Metres every waypoint moved between consecutive plans.
    moved: Vec<f32>,
    /// The last replan's cost over the cost of a fresh plan (same story, seed and parameters)
    /// for the pose where the walk ended: how far the kept story drifted from what planning
    /// anew there gives. `None` if the walk took no step or the fresh plan failed.
    end_cost_ratio: Option<f32>,
}

/// Walks the user [`WALK_M`] metres along their view (over the ground, eye height kept) with
/// a replan per metre warm-started from the plan before. The walk stops early at a wall or a
/// drop.
fn walk(
    scene: &Scene,
    prep: &Prepared,
    pose: UserPose,
    story: &[String],
    params: &PlanParams,
    first: &Plan,
) -> Walked {
    let steps: Vec<StoryStep> = story.iter().map(|a| StoryStep::new(a)).collect();
    let fwd = (pose.forward() * Vec3::new(1.0, 0.0, 1.0)).normalize_or_zero();
    let mut prev = first.clone();
    let mut moved = Vec::new();
    let mut eye = pose.eye;
    let eye_height = pose.eye.y - ground_of(scene, pose.eye);
    for _ in 0..WALK_M as usize {
        let ahead = eye + fwd;
        let top = ahead + Vec3::Y * 2.0;
        let Some(t) = scene.ray_hit_exact(top, Vec3::NEG_Y, 6.0) else {
            break;
        };
        let next_eye = Vec3::new(ahead.x, top.y - t + eye_height, ahead.z);
        if scene.segment_occluded_exact(eye, next_eye) {
            break;
        }
        eye = next_eye;
        let p = UserPose { eye, ..pose };
        let Ok(req) = PlanRequest::replan(
            Some(PreviousPlan {
                plan: &prev,
                first_step: 0,
            }),
            &steps,
            0,
            None,
            vec![p],
            params.clone(),
        ) else {
            break;
        };
        let Ok(next) = plan_with(scene, prep, &req, None) else {
            break;
        };
        for (a, b) in prev.waypoints.iter().zip(&next.waypoints) {
            if a.step == b.step {
                moved.push(a.position.distance(b.position));
            }
        }
        prev = next;
    }
    let end_cost_ratio = (!moved.is_empty())
        .then(|| {
            let mut fresh = PlanRequest::new(UserPose { eye, ..pose }, steps);
            fresh.params = params.clone();
            plan_with(scene, prep, &fresh, None).ok()
        })
        .flatten()
        .map(|fresh| prev.costs.total / fresh.costs.total);
    Walked {
        moved,
        end_cost_ratio,
    }
}

/// Height of the ground under `eye` (within 6 m).
fn ground_of(scene: &Scene, eye: Vec3) -> f32 {
    scene
        .ray_hit_exact(eye, Vec3::NEG_Y, 6.0)
        .map_or(eye.y - dragonpath::plan::pose::EYE_HEIGHT, |t| eye.y - t)
}

/// One case: a pose, a story, the plan and what is measured on it.
fn case(
    scene: &Scene,
    prep: &Prepared,
    pose: UserPose,
    story: &[String],
    seed: u64,
    opts: &EvalOptions,
) -> Value {
    let params = PlanParams {
        seed,
        ..Default::default()
    };
    let d_max = params.d_max;
    let plan = match plan_case(scene, prep, pose, story, params.clone()) {
        Ok(p) => p,
        Err(e) => {
            return json!({ "story": story, "eye": pose.eye.to_array(), "failed": true, "error": e });
        }
    };
    let mut below_with_alternative = 0usize;
    let waypoints: Vec<Value> = plan
        .waypoints
        .iter()
        .map(|w| {
            let vals: Vec<f32> = candidates(prep, pose.eye, d_max)
                .map(|(l, _)| scene.compatibility(l, w.action_index))
                .collect();
            let below = vals.iter().filter(|&&v| v < w.compatibility).count();
            let alternative = vals.iter().any(|&v| v >= COMPATIBLE);
            let bad = w.compatibility < COMPATIBLE && alternative;
            below_with_alternative += bad as usize;
            json!({
                "action": w.action,
                "position": w.position.to_array(),
                "compatibility": w.compatibility,
                "percentile": below as f32 / vals.len().max(1) as f32,
                "below_floor_with_alternative": bad,
                "feasible_in_view": feasible_in_view(scene, prep, &pose, w.action_index, d_max),
            })
        })
        .collect();
    let all_feasible = waypoints.iter().all(|w| w["feasible_in_view"] == true);
    let feasible: Vec<bool> = waypoints
        .iter()
        .map(|w| w["feasible_in_view"] == true)
        .collect();
    let (in_view_part, looks_ok, out_of_view) = in_view_part(scene, &pose, &plan, &feasible);
    let walk = walk(scene, prep, pose, story, &params, &plan);
    let (mean_d, min_d) = distances(&plan, pose.eye);
    // A story whose creature does the next action without flying there.
    let steps_in_place = plan
        .waypoints
        .windows(2)
        .filter(|w| w[0].position.distance(w[1].position) < IN_PLACE_M)
        .count();
    let mut j = json!({
        "story": story,
        "annealer_seed": seed,
        "eye": pose.eye.to_array(),
        "forward": pose.forward().to_array(),
        "visible_fraction": plan.metrics.visible_fraction,
        "feasible_in_view": all_feasible,
        "waypoints": waypoints,
        "below_floor_with_alternative": below_with_alternative,
        "steps_in_place": steps_in_place,
        "mean_distance_m": mean_d,
        "min_distance_m": min_d,
        "max_turn_deg": plan.metrics.max_turn_deg,
        "max_turn_everywhere_deg": max_turn_everywhere(&plan),
        "cost": plan.costs.total,
        "plan_ms": plan.timings.total_ms,
        "iterations": plan.iterations,
        "in_view_part_visible": in_view_part,
        "out_of_view_waypoints": out_of_view,
        "out_of_view_with_look_direction": looks_ok,
        "walk_displacements_m": walk.moved,
        "walk_end_cost_ratio": walk.end_cost_ratio,
    });
    if opts.reference {
        let long = PlanParams {
            max_iterations: params.max_iterations * REFERENCE_ITERATIONS,
            window: params.window * REFERENCE_ITERATIONS,
            ..params.clone()
        };
        // Costs of the plans that succeed under `n` annealer seeds from `first` on.
        let costs = |base: &PlanParams, first: u64, n: u64| -> Vec<f32> {
            (first..first + n)
                .filter_map(|k| {
                    let p = PlanParams {
                        seed: seed.wrapping_mul(1000).wrapping_add(k),
                        ..base.clone()
                    };
                    plan_case(scene, prep, pose, story, p)
                        .ok()
                        .map(|p| p.costs.total)
                })
                .collect()
        };
        let chains = costs(&long, 101, REFERENCE_CHAINS);
        // The default plan counts as one more chain: the reference is never worse than it.
        let reference = chains.iter().copied().fold(plan.costs.total, f32::min);
        let spread: Vec<f64> = costs(&params, 1, SPREAD_SEEDS)
            .into_iter()
            .map(f64::from)
            .collect();
        j["reference_cost"] = json!(reference);
        j["reference_chains_planned"] = json!(chains.len());
        j["cost_over_reference"] = json!(plan.costs.total / reference.max(1e-6));
        j["seed_spread_p90_over_p10"] =
            json!(quantile(&spread, 0.9) / quantile(&spread, 0.1).max(1e-9));
    }
    j
}

/// Evaluates `cases` situations on one scene.
pub fn eval_scene(
    name: &str,
    scene: &Scene,
    opts: &EvalOptions,
    progress: &dyn Fn(usize),
) -> Value {
    let prep = Prepared::new(scene);
    scene.exact_mesh();
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed ^ salt(name));
    let mut out = Vec::new();
    let mut attempts = 0;
    while out.len() < opts.cases && attempts < opts.cases * 20 && !prep.surface.is_empty() {
        attempts += 1;
        let Some(pose) = stand(scene, &prep, &mut rng) else {
            break;
        };
        // Actions with a compatible place within the story radius, in random order.
        let mut actions: Vec<usize> = (0..scene.actions().len())
            .filter(|&a| {
                candidates(&prep, pose.eye, STORY_RADIUS)
                    .any(|(l, _)| scene.compatibility(l, a) >= COMPATIBLE)
            })
            .collect();
        if actions.len() < 2 {
            continue;
        }
        for i in (1..actions.len()).rev() {
            actions.swap(i, rng.random_range(0..=i));
        }
        let k = rng.random_range(2..=actions.len().min(4));
        let story: Vec<String> = actions[..k]
            .iter()
            .map(|&a| scene.actions()[a].clone())
            .collect();
        let seed = rng.random_range(0..u64::MAX >> 1);
        out.push(case(scene, &prep, pose, &story, seed, opts));
        progress(out.len());
    }
    json!({ "scene": name, "cases": out })
}

/// A stable per-scene salt for the case generator (FNV-1a of the scene's name).
fn salt(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, x| {
        (h ^ u64::from(x)).wrapping_mul(0x0100_0000_01b3)
    })
}

fn median(v: &[f64]) -> f64 {
    percentile(v, 0.5)
}

/// Aggregates over every case of every scene.
pub fn summarize(scenes: &[Value]) -> Value {
    let cases: Vec<&Value> = scenes
        .iter()
        .flat_map(|s| s["cases"].as_array().into_iter().flatten())
        .filter(|c| c["failed"] != true)
        .collect();
    let failed = scenes
        .iter()
        .flat_map(|s| s["cases"].as_array().into_iter().flatten())
        .filter(|c| c["failed"] == true)
        .count();
    let vis = |f: &dyn Fn(&&Value) -> bool| -> Vec<f64> {
        cases
            .iter()
            .filter(|c| f(c))
            .filter_map(|c| c["visible_fraction"].as_f64())
            .collect()
    };
    let feasible = vis(&|c| c["feasible_in_view"] == true);
    let infeasible = vis(&|c| c["feasible_in_view"] != true);
    let all = vis(&|_| true);
    let share =
        |v: &[f64], t: f64| v.iter().filter(|&&x| x >= t).count() as f64 / v.len().max(1) as f64;
    let waypoints: usize = cases
        .iter()
        .map(|c| c["waypoints"].as_array().map_or(0, Vec::len))
        .sum();
    let below: u64 = cases
        .iter()
        .filter_map(|c| c["below_floor_with_alternative"].as_u64())
        .sum();
    let in_place: u64 = cases
        .iter()
        .filter_map(|c| c["steps_in_place"].as_u64())
        .sum();
    let ratios: Vec<f64> = cases
        .iter()
        .filter_map(|c| c["cost_over_reference"].as_f64())
        .collect();
    let spreads: Vec<f64> = cases
        .iter()
        .filter_map(|c| c["seed_spread_p90_over_p10"].as_f64())
        .collect();
    let ms: Vec<f64> = cases.iter().filter_map(|c| c["plan_ms"].as_f64()).collect();
    let in_view_parts: Vec<f64> = cases
        .iter()
        .filter(|c| c["feasible_in_view"] != true)
        .filter_map(|c| c["in_view_part_visible"].as_f64())
        .collect();
    let out_of_view: u64 = cases
        .iter()
        .filter_map(|c| c["out_of_view_waypoints"].as_u64())
        .sum();
    let looks: u64 = cases
        .iter()
        .filter_map(|c| c["out_of_view_with_look_direction"].as_u64())
        .sum();
    let moved: Vec<f64> = cases
        .iter()
        .flat_map(|c| c["walk_displacements_m"].as_array().into_iter().flatten())
        .filter_map(Value::as_f64)
        .collect();
    let drift: Vec<f64> = cases
        .iter()
        .filter_map(|c| c["walk_end_cost_ratio"].as_f64())
        .collect();
    json!({
        "cases": cases.len(),
        "failed_plans": failed,
        "visible_ge_0_9_share": share(&all, 0.9),
        "visible_median": median(&all),
        "feasible_in_view_cases": feasible.len(),
        "feasible_visible_ge_0_9_share": share(&feasible, 0.9),
        "feasible_visible_median": median(&feasible),
        "infeasible_visible_median": median(&infeasible),
        "infeasible_in_view_part_ge_0_9_share": (!in_view_parts.is_empty())
            .then(|| share(&in_view_parts, 0.9)),
        "infeasible_in_view_part_median": (!in_view_parts.is_empty())
            .then(|| median(&in_view_parts)),
        "out_of_view_waypoints": out_of_view,
        "out_of_view_with_look_direction_share": (out_of_view > 0)
            .then(|| looks as f64 / out_of_view as f64),
        "walk_displacement_median_m": (!moved.is_empty()).then(|| median(&moved)),
        "walk_displacement_p90_m": (!moved.is_empty()).then(|| quantile(&moved, 0.9)),
        "walk_end_cost_ratio_median": (!drift.is_empty()).then(|| median(&drift)),
        "walk_end_cost_ratio_p90": (!drift.is_empty()).then(|| quantile(&drift, 0.9)),
        "walk_end_over_5pct_share": (!drift.is_empty())
            .then(|| drift.iter().filter(|&&r| r > 1.05).count() as f64 / drift.len() as f64),
        "waypoints": waypoints,
        "waypoints_below_floor_with_alternative_share": below as f64 / waypoints.max(1) as f64,
        "steps_in_place": in_place,
        "cost_within_5pct_of_reference_share": (!ratios.is_empty())
            .then(|| ratios.iter().filter(|&&r| r <= 1.05).count() as f64 / ratios.len() as f64),
        "seed_spread_median": (!spreads.is_empty()).then(|| median(&spreads)),
        "seed_spread_le_1_10_share": (!spreads.is_empty())
            .then(|| spreads.iter().filter(|&&s| s <= 1.10).count() as f64 / spreads.len() as f64),
        "plan_ms_p50": median(&ms),
    })
}

/// A PNG histogram of the visible fraction, ten bins, feasible-in-view cases stacked in blue
/// under the others in orange.
pub fn histogram(scenes: &[Value], path: &Path) -> Res<()> {
    let bins = visible_bins(scenes);
    let max = bins.iter().map(|b| b[0] + b[1]).max().unwrap_or(1).max(1);
    let (w, h, bar) = (440u32, 240u32, 40u32);
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    for (i, b) in bins.iter().enumerate() {
        let x0 = 20 + i as u32 * (bar + 2);
        let mut y = h - 20;
        for (k, colour) in [(0, Rgb([40, 90, 200])), (1, Rgb([230, 140, 30]))] {
            let px = b[k] * (h - 40) / max;
            for yy in y.saturating_sub(px)..y {
                for xx in x0..x0 + bar {
                    img.put_pixel(xx, yy, colour);
                }
            }
            y = y.saturating_sub(px);
        }
    }
    for xx in 10..w - 10 {
        img.put_pixel(xx, h - 20, Rgb([0, 0, 0]));
    }
    img.save(path)
        .map_err(|e| format!("writing {}: {e}", path.display()))?;
    Ok(())
}

/// The visible fraction in ten bins, per bin (every action feasible in view, others).
pub fn visible_bins(scenes: &[Value]) -> [[u32; 2]; 10] {
    let mut bins = [[0u32; 2]; 10];
    for c in scenes
        .iter()
        .flat_map(|s| s["cases"].as_array().into_iter().flatten())
    {
        if let Some(v) = c["visible_fraction"].as_f64() {
            let b = ((v * 10.0) as usize).min(9);
            bins[b][usize::from(c["feasible_in_view"] != true)] += 1;
        }
    }
    bins
}

/// The summary's rows as `dragonpath eval` prints them (and the report shows them): (key, label).
pub const SUMMARY_ROWS: [(&str, &str); 22] = [
    ("cases", "cases planned"),
    ("failed_plans", "plans that failed"),
    ("visible_median", "visible fraction, median"),
    ("visible_ge_0_9_share", "share of cases visible ≥ 0.9"),
    (
        "feasible_in_view_cases",
        "cases with every action feasible in view",
    ),
    (
        "feasible_visible_ge_0_9_share",
        "  of those, share visible ≥ 0.9 (goal ≥ 0.95)",
    ),
    (
        "feasible_visible_median",
        "  of those, median visible (goal ≥ 0.98)",
    ),
    ("infeasible_visible_median", "other cases, median visible"),
    (
        "infeasible_in_view_part_ge_0_9_share",
        "  of those, in-view part visible ≥ 0.9, share",
    ),
    (
        "infeasible_in_view_part_median",
        "  of those, in-view part visible, median",
    ),
    (
        "out_of_view_with_look_direction_share",
        "out-of-view waypoints with their look direction (goal 1)",
    ),
    (
        "walk_displacement_median_m",
        "walking 10 m: waypoint moved per replan, median m (goal ≤ 2)",
    ),
    ("walk_displacement_p90_m", "  p90, m"),
    (
        "walk_end_cost_ratio_median",
        "  at the walk's end, cost / a fresh plan's there, median",
    ),
    ("walk_end_cost_ratio_p90", "    p90"),
    (
        "walk_end_over_5pct_share",
        "    share over 1.05 (the kept story drifted)",
    ),
    (
        "waypoints_below_floor_with_alternative_share",
        "waypoints < 0.5 with a ≥ 0.5 place in reach (goal 0)",
    ),
    (
        "steps_in_place",
        "consecutive places < 1 m apart, count (goal 0)",
    ),
    (
        "cost_within_5pct_of_reference_share",
        "cost within 5 % of the reference (goal ≥ 0.9)",
    ),
    (
        "seed_spread_le_1_10_share",
        "8-seed cost spread p90/p10 ≤ 1.10, share",
    ),
    ("seed_spread_median", "8-seed cost spread p90/p10, median"),
    ("plan_ms_p50", "plan time p50, ms"),
];

/// The `n` cases of lowest visible fraction, with their scene's name: (scene, case).
pub fn worst_cases(report: &Value, n: usize) -> Vec<(&Value, &Value)> {
    let mut worst: Vec<(&Value, &Value)> = report["scenes"]
        .as_array()
        .into_iter()
        .flatten()
        .flat_map(|s| {
            s["cases"]
                .as_array()
                .into_iter()
                .flatten()
                .map(move |c| (&s["scene"], c))
        })
        .filter(|(_, c)| c["visible_fraction"].is_number())
        .collect();
    worst.sort_by(|a, b| {
        a.1["visible_fraction"]
            .as_f64()
            .unwrap_or(0.0)
            .total_cmp(&b.1["visible_fraction"].as_f64().unwrap_or(0.0))
    });
    worst.truncate(n);
    worst
}

/// Prints the aggregate table and the worst cases.
pub fn print(report: &Value) {
    let f = |v: &Value| v.as_f64().map_or("-".to_string(), |x| format!("{x:.2}"));
    println!("{:<44} {:>8}", "scene", "cases");
    for s in report["scenes"].as_array().into_iter().flatten() {
        println!(
            "{:<44} {:>8}",
            s["scene"].as_str().unwrap_or("?"),
            s["cases"].as_array().map_or(0, Vec::len)
        );
    }
    let a = &report["summary"];
    println!();
    for (k, label) in SUMMARY_ROWS {
        println!("{label:<58} {}", f(&a[k]));
    }
    let worst = worst_cases(report, 5);
    println!("\nworst cases (visible fraction):");
    for (s, c) in &worst {
        let wps: Vec<String> = c["waypoints"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|w| {
                format!(
                    "{} {:.2}{}",
                    w["action"].as_str().unwrap_or("?"),
                    w["compatibility"].as_f64().unwrap_or(0.0),
                    if w["feasible_in_view"] == true {
                        ""
                    } else {
                        " (none in view)"
                    }
                )
            })
            .collect();
        println!(
            "  {:<20} eye {:?}: {:.2} visible — {}",
            s.as_str().unwrap_or("?"),
            c["eye"]
                .as_array()
                .map(|e| e
                    .iter()
                    .map(|x| x.as_f64().unwrap_or(0.0).round())
                    .collect::<Vec<_>>())
                .unwrap_or_default(),
            c["visible_fraction"].as_f64().unwrap_or(0.0),
            wps.join(", ")
        );
    }
}

/// The `eval` command: bakes or loads each scene, evaluates it, writes `eval.json` and the
/// histogram into `out`, and prints the table (or the JSON).
pub fn run(
    presets: &[Preset],
    scene_seeds: &[u64],
    osm: Vec<std::path::PathBuf>,
    files: Vec<std::path::PathBuf>,
    opts: &EvalOptions,
    out: &Path,
    json: bool,
) -> Res<()> {
    // A mistyped path fails before anything is baked or written (no empty report directory
    // left behind, no minutes of baking the other scenes first).
    for f in osm.iter().chain(&files) {
        let m = std::fs::metadata(f).map_err(|e| crate::named(f, e))?;
        if !m.is_file() {
            return Err(format!("{}: not a file", f.display()).into());
        }
    }
    type MakeScene = Box<dyn Fn() -> Res<Scene>>;
    let with_osm = !osm.is_empty();
    let mut sources: Vec<(String, MakeScene)> = Vec::new();
    for &p in presets {
        for &ss in scene_seeds {
            sources.push((
                format!("{p:?}-{ss}").to_lowercase(),
                Box::new(move || {
                    Ok(bake(
                        &procedural::generate(p, ss),
                        &BakeParams::default(),
                        None,
                    )?)
                }),
            ));
        }
    }
    for o in osm {
        let name = o
            .file_name()
            .map_or("osm".into(), |n| n.to_string_lossy().into_owned());
        sources.push((
            name,
            Box::new(move || {
                let (soup, _) = import::osm::import_osm(&o)?;
                Ok(bake(&soup, &BakeParams::default(), None)?)
            }),
        ));
    }
    for f in files {
        let name = f.display().to_string();
        sources.push((
            name,
            Box::new(move || Ok(Scene::load(&f).map_err(|e| crate::named(&f, e))?)),
        ));
    }
    let mut scenes = Vec::new();
    for (name, make) in sources {
        if !json {
            eprintln!("eval: {name}: baking or loading");
        }
        let s = make()?;
        let quiet = json || !std::io::stderr().is_terminal();
        let report = |n: usize| {
            if !quiet {
                eprint!("\reval: {name}: {n}/{} cases", opts.cases);
            }
        };
        scenes.push(eval_scene(&name, &s, opts, &report));
        if !quiet {
            eprintln!();
        }
    }
    let report = serde_json::json!({
        "seed": opts.seed,
        "cases_per_scene": opts.cases,
        "reference": opts.reference,
        "summary": summarize(&scenes),
        "scenes": scenes,
    });
    // Made only now: a scene that fails to load or bake leaves no empty report folder.
    std::fs::create_dir_all(out).map_err(|e| format!("creating {}: {e}", out.display()))?;
    let path = out.join("eval.json");
    std::fs::write(&path, serde_json::to_vec_pretty(&report).expect("json"))
        .map_err(|e| format!("writing {}: {e}", path.display()))?;
    histogram(
        &report["scenes"].as_array().cloned().unwrap_or_default(),
        &out.join("visible-histogram.png"),
    )?;
    let page = super::report::eval_page(
        &report,
        &SUMMARY_ROWS,
        &visible_bins(report["scenes"].as_array().map_or(&[][..], Vec::as_slice)),
        &worst_cases(&report, 10),
        &serde_json::to_value(PlanParams::default()).expect("json"),
        with_osm,
    );
    let index = out.join("index.html");
    std::fs::write(&index, page).map_err(|e| format!("writing {}: {e}", index.display()))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report).expect("json"));
    } else {
        print(&report);
        println!("\neval.json and visible-histogram.png in {}", out.display());
        println!(
            "Open the report: {}",
            std::fs::canonicalize(&index).unwrap_or(index).display()
        );
    }
    Ok(())
}
