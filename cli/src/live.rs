//! `dragonpath demo --live`: a simulated spatial-mapping session on the procedural campus. A
//! user walks over open ground; the campus arrives in 8 m mesh chunks as they come within
//! [`REVEAL`] metres of the user (with vertex noise, re-sent "improving" while in range, and once
//! noise-free at the end) into a [`World`]; pedestrians (capsules) walk across the dragon's
//! flight; the story is planned by a [`ReplanService`] on the world's snapshots and replanned
//! with the latency-aware handover when the user has walked or turned enough and whenever
//! [`first_blocked`] reports the flight ahead blocked.
//!
//! The clock is simulated (steps of [`DT`] seconds): the loop waits for each replan's result,
//! so the run measures correctness, not latency, and everything but the timings follows from
//! the seed.

use super::bench::percentile;
use super::figures::{self, View};
use super::report;
use super::situations;
use dragonpath::bake::procedural::{Layout, Preset, generate_with_layout};
use dragonpath::bake::{BakeParams, TriangleSoup, bake};
use dragonpath::live::{ChunkId, World, WorldParams, chunk_soup};
use dragonpath::plan::blocked::first_blocked;
use dragonpath::plan::handover::direction_at;
use dragonpath::plan::pose::EYE_HEIGHT;
use dragonpath::plan::{Creature, Plan, Prepared, StoryStep, UserPose};
use dragonpath::runtime::{Handover, JobState, ReplanInput, ReplanService, SceneSource};
use dragonpath::scene::obstacle::Obstacle;
use dragonpath::scene::{LeafId, Scene, SceneMesh};
use glam::{Vec2, Vec3};
use image::{Rgb, RgbImage};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// Simulated time step, seconds.
pub const DT: f32 = 0.1;
/// Edge of a mesh chunk, metres.
pub const TILE: f32 = 8.0;
/// A chunk arrives when its x/z bounds come this close to the user, metres.
pub const REVEAL: f32 = 15.0;
/// Vertex noise of a chunk before the final re-send, ± metres per coordinate.
pub const NOISE: f32 = 0.02;
/// A chunk in range is re-sent ("improving") this often, seconds.
const RESEND_S: f32 = 3.0;
/// The user's walking speed, metres per second.
const WALK_SPEED: f32 = 1.4;
/// The creature's speed along its curve, metres per second.
const CREATURE_SPEED: f32 = 3.0;
/// The handover's lead, milliseconds (fixed, not measured: the clock is simulated).
const LEAD_MS: f32 = 200.0;
/// Flown curves are checked every this many metres.
const SAMPLE_M: f32 = 0.25;
/// Pedestrians at once.
const PEDESTRIANS: usize = 4;
/// Their radius and height, metres, and speed range, metres per second.
const PED_RADIUS: f32 = 0.3;
const PED_HEIGHT: f32 = 1.8;
const PED_SPEED: std::ops::Range<f32> = 1.2..1.5;
/// Metres above the campus's highest geometry where the world's sky leaves may grow.
const CEILING_MARGIN: f32 = 20.0;
/// Replan when the user has walked this far (metres) or turned this much (degrees) since the
/// last plan.
const REPLAN_WALK_M: f32 = 5.0;
const REPLAN_TURN_DEG: f32 = 30.0;
/// The story the dragon tells (the demo's story B: every action has places on open campus
/// ground; swim and drink need water the walk may never reveal).
const STORY: [&str; 3] = ["sit", "eat", "sleep"];
/// Seconds the creature rests at the end of its story before telling it again.
const REST_S: f32 = 3.0;
/// Seconds the creature flies on after the final noise-free re-send.
const TAIL_S: f32 = 5.0;
/// The user's head pitch, degrees.
const PITCH: f32 = 3.0;

/// Options of a live session.
pub struct LiveOptions {
    /// Seed of the campus, the walk, the noise and the pedestrians.
    pub seed: u64,
    /// Seconds the user walks.
    pub walk_s: f32,
    /// Write the figure and the page.
    pub figures: bool,
}

/// Yaw (degrees, 0 = −Z, 90 = −X) of a walking direction.
fn yaw_of(d: Vec2) -> f32 {
    (-d.x).atan2(-d.y).to_degrees()
}

/// Is the straight walk from `a` to `b` (x/z) open ground: away from the lake, off building
/// footprints (with a metre's margin), and nothing in the way at knee height (exact rays,
/// metre by metre along the terrain)?
fn walkable(truth: &Scene, layout: &Layout, a: Vec2, b: Vec2) -> bool {
    let n = (a.distance(b).ceil() as usize).max(1);
    let knee = |p: Vec2| Vec3::new(p.x, layout.ground_height(p.x, p.y) + 0.8, p.y);
    let m = 1.0;
    (0..=n).all(|k| {
        let p = a.lerp(b, k as f32 / n as f32);
        let q = a.lerp(b, (k + 1).min(n) as f32 / n as f32);
        p.distance(layout.lake_center) > layout.lake_radius + 3.0
            && layout.buildings.iter().all(|(lo, hi)| {
                !(p.x > lo.x - m && p.x < hi.x + m && p.y > lo.z - m && p.y < hi.z + m)
            })
            && (k == n || !truth.segment_occluded_exact(knee(p), knee(q)))
    })
}

/// The user's walk: x/z corners of straight legs over open ground, from a pose of the
/// situations sampler, each leg 15–35 m toward a spot the sampler accepts, at most 70° off the
/// current heading (wider if none), until `length` metres. Deterministic for the rng.
fn walk_path(
    truth: &Scene,
    prep: &Prepared,
    layout: &Layout,
    length: f32,
    rng: &mut ChaCha8Rng,
) -> Res<Vec<Vec2>> {
    let start = situations::stand(truth, prep, rng).ok_or("no open ground to start the walk")?;
    let f = start.forward();
    let mut heading = Vec2::new(f.x, f.z).normalize_or(Vec2::X);
    let mut pts = vec![Vec2::new(start.eye.x, start.eye.z)];
    let mut total = 0.0;
    'legs: while total < length {
        let here = *pts.last().expect("a start");
        for spread in [70.0f32, 120.0, 180.0] {
            let leaves: Vec<LeafId> = prep
                .surface
                .iter()
                .zip(&prep.surface_centers)
                .filter(|(_, c)| {
                    let d = Vec2::new(c.x, c.z) - here;
                    (15.0..=35.0).contains(&d.length())
                        && d.normalize().angle_to(heading).abs().to_degrees() <= spread
                })
                .map(|(&l, _)| l)
                .collect();
            for _ in 0..12 {
                let Some(p) = situations::stand_among(truth, &leaves, 0.0..360.0, rng) else {
                    break;
                };
                let to = Vec2::new(p.eye.x, p.eye.z);
                if walkable(truth, layout, here, to) {
                    total += here.distance(to);
                    heading = (to - here).normalize();
                    pts.push(to);
                    continue 'legs;
                }
            }
        }
        if pts.len() < 2 {
            return Err("no walkable leg from the start".into());
        }
        // Nowhere new to go: walk back along the last leg.
        let back = pts[pts.len() - 2];
        total += here.distance(back);
        heading = (back - here).normalize();
        pts.push(back);
    }
    Ok(pts)
}

/// Where the walk is after `d` metres, and its direction there.
fn walk_at(path: &[Vec2], mut d: f32) -> (Vec2, Vec2) {
    for w in path.windows(2) {
        let len = w[0].distance(w[1]);
        let dir = (w[1] - w[0]).normalize_or(Vec2::X);
        if d <= len {
            return (w[0] + dir * d, dir);
        }
        d -= len;
    }
    let n = path.len();
    let dir = if n >= 2 {
        (path[n - 1] - path[n - 2]).normalize_or(Vec2::X)
    } else {
        Vec2::X
    };
    (path[n - 1], dir)
}

/// ±`amp` metres of uniform noise on every vertex.
fn jitter(m: &SceneMesh, rng: &mut impl Rng, amp: f32) -> SceneMesh {
    let mut m = m.clone();
    for v in &mut m.vertices {
        *v += Vec3::new(
            rng.random_range(-amp..amp),
            rng.random_range(-amp..amp),
            rng.random_range(-amp..amp),
        );
    }
    m
}

/// x/z bounds of a chunk (min, max).
fn chunk_bounds(m: &SceneMesh) -> (Vec2, Vec2) {
    m.vertices.iter().fold(
        (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
        |(lo, hi), v| (lo.min(Vec2::new(v.x, v.z)), hi.max(Vec2::new(v.x, v.z))),
    )
}

/// Distance from `p` to the x/z box `b`.
fn box_distance(b: (Vec2, Vec2), p: Vec2) -> f32 {
    (b.0 - p).max(Vec2::ZERO).max(p - b.1).length()
}

/// The world's parameters for the campus: its bounds as a bake fits them (a 3/8-voxel margin
/// below), the demo's voxels, leaves and clearance, and `ceiling_y` [`CEILING_MARGIN`] above
/// the highest geometry rounded to the middle of a cell row (so a full bake's `top + ceiling`
/// lands in the same row whatever its rounding).
pub fn world_params(soup: &TriangleSoup) -> Res<WorldParams> {
    let bp = BakeParams::default();
    let (lo, hi) = soup.bounds().ok_or("empty campus")?;
    let bounds = (lo - Vec3::new(0.0, 0.375 * bp.min_voxel, 0.0), hi);
    let mut p = WorldParams::new(bounds);
    p.min_voxel = bp.min_voxel;
    p.max_leaf = bp.max_leaf;
    p.clearance = bp.clearance;
    p.actions = bp.actions.clone();
    p.labels = soup.label_set.clone();
    p.default_label = soup.label_set.id("ground").unwrap_or(0);
    // The grid's origin, from an empty world with these bounds.
    let origin_y = World::new(p.clone())?.scene().scene.octree().origin().y;
    let rows = ((hi.y + CEILING_MARGIN - origin_y) / bp.min_voxel).ceil();
    p.ceiling_y = origin_y + (rows - 0.5) * bp.min_voxel;
    Ok(p)
}

/// A full bake of `chunks` concatenated in id order (the world's mesh order), on the world's
/// bounds, with the ceiling placed at the world's `ceiling_y`.
pub fn full_bake(p: &WorldParams, chunks: &BTreeMap<ChunkId, SceneMesh>) -> Res<Scene> {
    let mut soup = TriangleSoup::new();
    soup.label_set = p.labels.clone();
    for m in chunks.values() {
        let base = soup.vertices.len() as u32;
        soup.vertices.extend_from_slice(&m.vertices);
        soup.triangles
            .extend(m.triangles.iter().map(|t| t.map(|v| v + base)));
        soup.labels.extend_from_slice(&m.labels);
    }
    let top = soup.bounds().map_or(p.bounds.0.y, |b| b.1.y);
    let params = BakeParams {
        bounds: Some(p.bounds),
        min_voxel: p.min_voxel,
        max_leaf: p.max_leaf,
        clearance: p.clearance,
        ceiling: (p.ceiling_y - top).max(0.0),
        actions: p.actions.clone(),
    };
    Ok(bake(&soup, &params, None)?)
}

/// A pedestrian walking a straight line on the terrain.
struct Pedestrian {
    from: Vec2,
    dir: Vec2,
    speed: f32,
    born: f32,
    life: f32,
    /// x/z positions every step, for the figure.
    track: Vec<Vec2>,
}

impl Pedestrian {
    fn at(&self, t: f32) -> Vec2 {
        self.from + self.dir * self.speed * (t - self.born).max(0.0)
    }
    fn capsule(&self, layout: &Layout, t: f32) -> Obstacle {
        let p = self.at(t);
        let g = layout.ground_height(p.x, p.y);
        Obstacle::Capsule {
            a: Vec3::new(p.x, g, p.y),
            b: Vec3::new(p.x, g + PED_HEIGHT, p.y),
            radius: PED_RADIUS,
        }
    }
}

/// A pedestrian timed to cross the creature's curve: a point 6–40 m ahead on the curve
/// (preferring low points, where a person can be in the way), approached from the side so it
/// gets there about when the creature does. Without a curve, one crossing the user's walk.
fn spawn(
    rng: &mut ChaCha8Rng,
    t: f32,
    flight: Option<(&Plan, f32)>,
    user: Vec2,
    layout: &Layout,
) -> Pedestrian {
    let speed = rng.random_range(PED_SPEED);
    let (cross, eta, along) = match flight {
        Some((p, s)) if p.curve.length() - s > 2.0 => {
            let len = p.curve.length();
            let picks: Vec<f32> = (0..24)
                .map(|_| (s + rng.random_range(6.0f32..40.0)).min(len))
                .collect();
            let height = |d: f32| {
                let q = p.curve.point_at_length(d);
                q.y - layout.ground_height(q.x, q.z)
            };
            let d = picks
                .iter()
                .copied()
                .find(|&d| height(d) < 2.5)
                .unwrap_or(picks[0]);
            let q = p.curve.point_at_length(d);
            let tan = direction_at(&p.curve, p.curve.t_at_length(d));
            (
                Vec2::new(q.x, q.z),
                (d - s) / CREATURE_SPEED,
                Vec2::new(tan.x, tan.z).normalize_or(Vec2::X),
            )
        }
        _ => (
            user + Vec2::from_angle(rng.random_range(0.0..std::f32::consts::TAU)) * 6.0,
            4.0,
            Vec2::X,
        ),
    };
    // Across the flight: 60–120° off its direction, either side.
    let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let dir = Vec2::from_angle(side * rng.random_range(60.0f32..120.0).to_radians()).rotate(along);
    let reach = speed * eta.clamp(2.0, 20.0);
    Pedestrian {
        from: cross - dir * reach,
        dir,
        speed,
        born: t,
        life: 2.0 * reach / speed,
        track: Vec::new(),
    }
}

/// One flown stretch of a curve, for the figure: samples and whether it was the first plan.
struct Flown {
    points: Vec<Vec3>,
}

/// Counters of the session.
#[derive(Default)]
struct Counts {
    updates: usize,
    update_ms: Vec<f64>,
    replans: usize,
    replan_reasons: BTreeMap<&'static str, usize>,
    replan_failures: usize,
    failure_messages: Vec<String>,
    blocked_events: usize,
    blocked_solid: usize,
    blocked_obstacle: usize,
    samples: usize,
    in_solid: usize,
    obstacle_hits: usize,
    min_obstacle_distance: f32,
    handover_max_jump: f32,
    story_loops: usize,
    hover_steps: usize,
    plan_ms: Vec<f64>,
    tellings: usize,
    still_samples: usize,
    still_hits: usize,
    still_in_solid: usize,
    still_blocked: usize,
    still_blocked_in_lead: usize,
    still_blocked_examples: Vec<String>,
}

/// Runs the session; writes `live.json` and, with figures, `live-session.png` and `live.html`
/// into `out`; returns the summary.
pub fn run(out: &Path, opts: &LiveOptions) -> Res<serde_json::Value> {
    std::fs::create_dir_all(out).map_err(|e| format!("creating {}: {e}", out.display()))?;
    let t0 = Instant::now();
    let seed = opts.seed;
    let (soup, layout) = generate_with_layout(Preset::Campus, seed);
    // The simulator's ground truth (where people can stand and walk); the planner never sees it.
    let truth = bake(&soup, &BakeParams::default(), None)?;
    let truth_prep = Prepared::new(&truth);
    truth.exact_mesh();
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ 0x11fe);
    let path = walk_path(
        &truth,
        &truth_prep,
        &layout,
        WALK_SPEED * opts.walk_s,
        &mut rng,
    )?;

    let params = world_params(&soup)?;
    let world = Arc::new(World::new(params.clone())?);
    let chunks = chunk_soup(&soup, TILE);
    let bounds: Vec<(Vec2, Vec2)> = chunks.iter().map(|(_, m)| chunk_bounds(m)).collect();
    let mut revealed: Vec<Option<f32>> = vec![None; chunks.len()];
    let mut next_send: Vec<f32> = vec![f32::INFINITY; chunks.len()];
    let mut sent: BTreeMap<ChunkId, SceneMesh> = BTreeMap::new();

    let source: Arc<dyn SceneSource> = world.clone();
    let svc = ReplanService::with_source(source, None)?;
    let story: Arc<Vec<StoryStep>> = Arc::new(STORY.iter().map(|a| StoryStep::new(a)).collect());
    let plan_params = Arc::new(super::demo::fig9_params(seed));

    let mut c = Counts {
        min_obstacle_distance: f32::INFINITY,
        ..Default::default()
    };
    let mut current: Option<Arc<Plan>> = None;
    // The story index of the current plan's first waypoint.
    let mut base_done = 0usize;
    let mut s = 0.0f32;
    let mut last_plan_pose: Option<UserPose> = None;
    let mut retry_at = 0.0f32;
    // When the creature reached the end of its story (it rests there, then tells it again).
    let mut ended_at: Option<f32> = None;
    let mut flown: Vec<Flown> = Vec::new();
    let mut peds: Vec<Pedestrian> = Vec::new();
    let mut old_peds: Vec<Vec<Vec2>> = Vec::new();
    let mut user_track: Vec<Vec2> = Vec::new();
    let mut next_sample = 0.0f32;
    let mut flown_total = 0.0f32;
    let walk_steps = (opts.walk_s / DT).round() as usize;
    let steps = walk_steps + (TAIL_S / DT).round() as usize;
    let mut final_sent = false;

    let wait = |ticket| svc.wait(ticket, Duration::from_secs(600));

    for k in 0..=steps {
        let t = k as f32 * DT;
        // 1. The user.
        let walked = WALK_SPEED * t.min(opts.walk_s);
        let (xz, dir) = walk_at(&path, walked);
        let eye = Vec3::new(xz.x, layout.ground_height(xz.x, xz.y) + EYE_HEIGHT, xz.y);
        let user = UserPose::looking(eye, yaw_of(dir), PITCH);
        user_track.push(xz);

        // 2. Spatial mapping: new chunks in range, noisy re-sends, and the final exact pass.
        if k <= walk_steps {
            for (i, (id, m)) in chunks.iter().enumerate() {
                let near = box_distance(bounds[i], xz) <= REVEAL;
                let due = match revealed[i] {
                    None => near,
                    Some(_) => near && t >= next_send[i],
                };
                if !due {
                    continue;
                }
                let noisy = jitter(m, &mut rng, NOISE);
                let r = world.update_chunk(*id, noisy.clone())?;
                c.updates += 1;
                c.update_ms.push(r.ms);
                sent.insert(*id, noisy);
                if revealed[i].is_none() {
                    revealed[i] = Some(t);
                    next_send[i] = t + RESEND_S * rng.random_range(0.7..1.3);
                } else {
                    next_send[i] += RESEND_S;
                }
            }
        } else if !final_sent {
            final_sent = true;
            for (i, (id, m)) in chunks.iter().enumerate() {
                if revealed[i].is_some() {
                    let r = world.update_chunk(*id, m.clone())?;
                    c.updates += 1;
                    c.update_ms.push(r.ms);
                    sent.insert(*id, m.clone());
                }
            }
        }

        // 3. Pedestrians: keep PEDESTRIANS crossing the flight, moved every step.
        let fl = current.as_deref().map(|p| (p, s));
        peds.retain_mut(|p| {
            let alive = t - p.born <= p.life;
            if !alive {
                old_peds.push(std::mem::take(&mut p.track));
            }
            alive
        });
        for i in 0..PEDESTRIANS as u64 {
            if peds.len() <= i as usize {
                // A pedestrian left: its id is removed, then a new one comes in under it.
                world.remove_obstacle(i + 1);
                peds.push(spawn(&mut rng, t, fl, xz, &layout));
            }
        }
        for (i, p) in peds.iter_mut().enumerate() {
            p.track.push(p.at(t));
            world.set_obstacle(i as u64 + 1, p.capsule(&layout, t))?;
        }

        // 4. The story: a first plan, replans when the user moved, when the flight ahead is
        //    blocked, and a new telling when the story is over.
        let snap = world.snapshot();
        let reason: Option<&'static str> = match &current {
            None => (t >= retry_at).then_some("first plan"),
            Some(p) => {
                let done = base_done + passed(p, s);
                let over = done >= story.len() || s >= p.curve.length() - 1e-3;
                // Checked while the story goes on (blocked_events count these reports).
                let blocked = (!over)
                    .then(|| first_blocked(&snap.scene.scene, &snap.obstacles, &p.curve, s, 0.25))
                    .flatten();
                if let Some(b) = blocked {
                    c.blocked_events += 1;
                    let q = p.curve.point_at_length(b);
                    let o = snap.scene.scene.octree();
                    if o.locate(q).is_some_and(|l| o.is_solid(l)) {
                        c.blocked_solid += 1;
                    } else {
                        c.blocked_obstacle += 1;
                    }
                }
                let lp = last_plan_pose.unwrap_or(user);
                let moved = lp.eye.distance(user.eye) >= REPLAN_WALK_M
                    || lp.forward().angle_between(user.forward()).to_degrees() >= REPLAN_TURN_DEG;
                if over {
                    let end = *ended_at.get_or_insert(t);
                    (s >= p.curve.length() - 1e-3 && t >= end + REST_S).then_some("story over")
                } else if t < retry_at {
                    None
                } else if blocked.is_some() {
                    Some("blocked")
                } else if moved {
                    Some("user moved")
                } else {
                    None
                }
            }
        };
        if let Some(why) = reason {
            let (input, done) = match (&current, why) {
                (Some(p), "story over") => {
                    c.story_loops += 1;
                    let end = p.curve.length();
                    let tt = p.curve.t_at_length(end);
                    let cr = Creature {
                        position: p.curve.eval(tt),
                        heading: direction_at(&p.curve, tt),
                    };
                    (
                        ReplanInput {
                            viewers: vec![user],
                            creature: Some(cr),
                            actions_done: 0,
                            handover: None,
                        },
                        0,
                    )
                }
                (Some(p), _) => {
                    // Actions the creature will have passed when it reaches the join.
                    let lead_m = CREATURE_SPEED * LEAD_MS / 1e3;
                    let done = (base_done + passed(p, s + lead_m)).min(story.len() - 1);
                    (
                        ReplanInput {
                            viewers: vec![user],
                            creature: None,
                            actions_done: done,
                            handover: Some(Handover {
                                flying: p.clone(),
                                at_length: s,
                                speed: CREATURE_SPEED,
                                lead_ms: Some(LEAD_MS),
                            }),
                        },
                        done,
                    )
                }
                (None, _) => (
                    ReplanInput {
                        viewers: vec![user],
                        creature: None,
                        actions_done: 0,
                        handover: None,
                    },
                    0,
                ),
            };
            let here = current.as_ref().map(|p| p.curve.point_at_length(s));
            let tw = Instant::now();
            let ticket = svc.request(input, story.clone(), plan_params.clone());
            match wait(ticket) {
                Ok(JobState::Done(np)) => {
                    c.plan_ms.push(tw.elapsed().as_secs_f64() * 1e3);
                    if matches!(why, "blocked" | "user moved") {
                        c.replans += 1;
                    } else {
                        c.tellings += 1;
                    }
                    ended_at = None;
                    *c.replan_reasons.entry(why).or_default() += 1;
                    if let (Some(h), "blocked" | "user moved") = (here, why) {
                        c.handover_max_jump = c
                            .handover_max_jump
                            .max(np.curve.point_at_length(0.0).distance(h));
                    }
                    // Is the new flight blocked already (by what the planner was given)?
                    let snap = world.snapshot();
                    if let Some(b) =
                        first_blocked(&snap.scene.scene, &snap.obstacles, &np.curve, 0.0, 0.25)
                    {
                        c.still_blocked += 1;
                        let lead_m = CREATURE_SPEED * LEAD_MS / 1e3;
                        if b <= lead_m + 1e-3 {
                            c.still_blocked_in_lead += 1;
                        }
                        if c.still_blocked_examples.len() < 8 {
                            let q = np.curve.point_at_length(b);
                            let d = snap
                                .obstacles
                                .iter()
                                .map(|o| o.distance_to_point(q))
                                .fold(f32::INFINITY, f32::min);
                            c.still_blocked_examples.push(format!(
                                "t={t:.1} s ({why}): new curve of {:.1} m blocked at {b:.2} m, obstacle {d:.2} m away",
                                np.curve.length()
                            ));
                        }
                    }
                    if std::env::var_os("DP_LIVE_DEBUG").is_some() {
                        eprintln!(
                            "t={t:.1} {why} done={done} len={:.1} wps={:?}",
                            np.curve.length(),
                            np.waypoints
                                .iter()
                                .map(|w| (w.action.clone(), w.position, w.curve_t))
                                .collect::<Vec<_>>()
                        );
                    }
                    current = Some(np);
                    base_done = done;
                    s = 0.0;
                    last_plan_pose = Some(user);
                    flown.push(Flown { points: Vec::new() });
                }
                Ok(other) => {
                    c.replan_failures += 1;
                    if c.failure_messages.len() < 5 {
                        c.failure_messages.push(match other {
                            JobState::Failed(e) => format!("t={t:.1} s ({why}): {e}"),
                            o => format!("t={t:.1} s ({why}): {o:?}"),
                        });
                    }
                    // Try again in a second (the creature flies on, or hovers if blocked).
                    retry_at = t + 1.0;
                }
                Err(e) => return Err(format!("replan ticket: {e:?}").into()),
            }
        }

        // 5. The creature flies on; its samples are checked against the scene and obstacles
        //    now.
        let Some(p) = current.clone() else { continue };
        let len = p.curve.length();
        let step = (CREATURE_SPEED * DT).min(len - s);
        let snap = world.snapshot();
        // It holds still only where its next step would take it into solid geometry or into an
        // obstacle itself (inside the clearance it flies on: its replanned curve leads away).
        let o = snap.scene.scene.octree();
        let blocked_now = step > 0.0
            && (1..=4).any(|k| {
                let q = p.curve.point_at_length(s + step * k as f32 / 4.0);
                o.locate(q).is_some_and(|l| o.is_solid(l))
                    || snap
                        .obstacles
                        .iter()
                        .any(|ob| ob.distance_to_point(q) == 0.0)
            });
        if step <= 0.0 || blocked_now {
            // Holding still (blocked, or resting at the story's end): not flying, so not among
            // the flown samples; its point is counted apart, every step.
            c.hover_steps += usize::from(blocked_now);
            let q = p.curve.point_at_length(s);
            let d = snap
                .obstacles
                .iter()
                .map(|ob| ob.distance_to_point(q))
                .fold(f32::INFINITY, f32::min);
            c.still_samples += 1;
            c.still_hits += usize::from(d == 0.0);
            c.still_in_solid += usize::from(o.locate(q).is_some_and(|l| o.is_solid(l)));
            continue;
        }
        while next_sample <= flown_total + step {
            let q = p.curve.point_at_length(s + (next_sample - flown_total));
            if check(&mut c, &snap.scene.scene, &snap.obstacles, q)
                && std::env::var_os("DP_LIVE_DEBUG").is_some()
            {
                eprintln!("t={t:.1} hit at {q} (s {s:.2} of {len:.2})");
            }
            if let Some(f) = flown.last_mut() {
                f.points.push(q);
            }
            next_sample += SAMPLE_M;
        }
        s += step.max(0.0);
        flown_total += step.max(0.0);
    }
    drop(svc);

    // The final scene against a full bake of the final chunks.
    let final_scene = world.scene();
    let full = full_bake(&params, &sent)?;
    let matches = final_scene.scene == full;
    let diff = (!matches).then(|| describe_diff(&final_scene.scene, &full));
    let stat = |v: &[f64]| {
        serde_json::json!({
            "p50": percentile(v, 0.5),
            "p95": percentile(v, 0.95),
            "max": v.iter().copied().fold(0.0, f64::max),
        })
    };
    let tris: Vec<usize> = chunks.iter().map(|(_, m)| m.triangles.len()).collect();
    let summary = serde_json::json!({
        "seed": seed,
        "walk_s": opts.walk_s,
        "walk_m": WALK_SPEED * opts.walk_s,
        "simulated_s": steps as f32 * DT,
        "dt_s": (f64::from(DT) * 1e3).round() / 1e3,
        "clock": "simulated; each replan's result is waited for (correctness, not latency, is measured)",
        "story": STORY,
        "world": {
            "min_voxel": params.min_voxel,
            "max_leaf": params.max_leaf,
            "clearance": params.clearance,
            "ceiling_y": params.ceiling_y,
            "ceiling_rule": format!("highest campus geometry + {CEILING_MARGIN} m, on the middle of a cell row"),
            "bounds": [params.bounds.0.to_array(), params.bounds.1.to_array()],
        },
        "chunks_total": chunks.len(),
        "chunks_revealed": sent.len(),
        "chunk_triangles_mean": tris.iter().sum::<usize>() as f64 / tris.len().max(1) as f64,
        "chunk_triangles_max": tris.iter().copied().max().unwrap_or(0),
        "updates": c.updates,
        "update_ms": stat(&c.update_ms),
        "replans": c.replans,
        "replan_reasons": c.replan_reasons,
        "replan_failures": c.replan_failures,
        "replan_failure_messages": c.failure_messages,
        "replan_wall_ms": stat(&c.plan_ms),
        "story_loops": c.story_loops,
        "tellings": c.tellings,
        "replans_note": "replans: handover replans (blocked ahead, or the user walked 5 m / turned 30°); tellings: the first plan and each new telling after the story ended and the creature rested 3 s",
        "still_samples": c.still_samples,
        "still_in_solid_samples": c.still_in_solid,
        "still_obstacle_hits": c.still_hits,
        "still_note": "the creature's point once per step while it holds still (resting at the story's end, or where its next step would enter solid or an obstacle): not flown, so not in the creature_* samples",
        "blocked_events": c.blocked_events,
        "blocked_by_solid": c.blocked_solid,
        "blocked_by_obstacle": c.blocked_obstacle,
        "hover_steps": c.hover_steps,
        "replans_blocked_at_once": c.still_blocked,
        "replans_blocked_within_handover_lead": c.still_blocked_in_lead,
        "replans_blocked_examples": c.still_blocked_examples,
        "flown_m": flown_total,
        "creature_samples": c.samples,
        "creature_in_solid_samples": c.in_solid,
        "creature_obstacle_hits": c.obstacle_hits,
        "creature_min_obstacle_distance_m": c.min_obstacle_distance,
        "handover_max_jump_m": c.handover_max_jump,
        "pedestrians": old_peds.len() + peds.len(),
        "final_matches_full_bake": matches,
        "final_diff": diff,
        "bytes_in_memory": {
            "world": final_scene.scene.info().bytes_in_memory,
            "full_bake": full.info().bytes_in_memory,
            // The scene plus the per-chunk solid cells the world keeps to rebuild nodes.
            "world_total": world.bytes_in_memory(),
            "world_total_over_full_bake": world.bytes_in_memory() as f64
                / full.info().bytes_in_memory.max(1) as f64,
        },
        "leaves": {
            "world": final_scene.scene.octree().leaf_count(),
            "full_bake": full.octree().leaf_count(),
        },
        "total_s": t0.elapsed().as_secs_f64(),
    });
    std::fs::write(
        out.join("live.json"),
        serde_json::to_string_pretty(&summary)?,
    )?;
    if opts.figures {
        for p in &peds {
            old_peds.push(p.track.clone());
        }
        let img = figure(
            &final_scene.scene,
            &chunks,
            &bounds,
            &revealed,
            &user_track,
            &old_peds,
            &flown,
            steps as f32 * DT,
        );
        img.save(out.join("live-session.png"))
            .map_err(|e| format!("writing live-session.png: {e}"))?;
        let page = report::live_page(&summary, &img);
        std::fs::write(out.join("live.html"), page)
            .map_err(|e| format!("writing live.html: {e}"))?;
    }
    Ok(summary)
}

/// Waypoints of `p` at or before arc length `s`.
fn passed(p: &Plan, s: f32) -> usize {
    let t = p.curve.t_at_length(s.min(p.curve.length()));
    p.waypoints.iter().filter(|w| w.curve_t <= t).count()
}

/// Counts one flown sample: inside a solid leaf, inside an obstacle (uninflated); `true` for
/// the latter.
fn check(c: &mut Counts, scene: &Scene, obstacles: &[Obstacle], q: Vec3) -> bool {
    let o = scene.octree();
    c.samples += 1;
    if o.locate(q).is_some_and(|l| o.is_solid(l)) {
        c.in_solid += 1;
    }
    let d = obstacles
        .iter()
        .map(|ob| ob.distance_to_point(q))
        .fold(f32::INFINITY, f32::min);
    c.min_obstacle_distance = c.min_obstacle_distance.min(d);
    if d == 0.0 {
        c.obstacle_hits += 1;
    }
    d == 0.0
}

/// Where two scenes first differ, in words.
fn describe_diff(a: &Scene, b: &Scene) -> String {
    let (x, y) = (a.octree(), b.octree());
    if x.leaf_count() != y.leaf_count() {
        return format!("{} vs {} leaves", x.leaf_count(), y.leaf_count());
    }
    if let Some(l) = (0..x.leaf_count() as LeafId)
        .find(|&l| x.leaf_code(l) != y.leaf_code(l) || x.leaf_flags(l) != y.leaf_flags(l))
    {
        return format!("leaf {l} differs (code or flags)");
    }
    if a.mesh() != b.mesh() {
        return "meshes differ".into();
    }
    "scenes differ elsewhere (labels, adjacency or compatibility)".into()
}

/// Blue (early) to yellow (late).
fn time_colour(f: f32) -> [u8; 3] {
    let f = f.clamp(0.0, 1.0);
    [
        (40.0 + 215.0 * f) as u8,
        (60.0 + 160.0 * f) as u8,
        (200.0 * (1.0 - f)) as u8,
    ]
}

/// The session from above: the final scene, each revealed chunk tinted by when it first
/// arrived (blue early, yellow late), the user's walk (red), the pedestrians' tracks (black),
/// the flown curves (white to magenta, first plan to last).
#[allow(clippy::too_many_arguments)]
fn figure(
    scene: &Scene,
    chunks: &[(ChunkId, SceneMesh)],
    bounds: &[(Vec2, Vec2)],
    revealed: &[Option<f32>],
    user: &[Vec2],
    peds: &[Vec<Vec2>],
    flown: &[Flown],
    duration: f32,
) -> RgbImage {
    let mut lo = Vec2::splat(f32::INFINITY);
    let mut hi = Vec2::splat(f32::NEG_INFINITY);
    for (b, r) in bounds.iter().zip(revealed) {
        if r.is_some() {
            lo = lo.min(b.0);
            hi = hi.max(b.1);
        }
    }
    for f in flown {
        for p in &f.points {
            lo = lo.min(Vec2::new(p.x, p.z));
            hi = hi.max(Vec2::new(p.x, p.z));
        }
    }
    if !lo.is_finite() {
        lo = Vec2::splat(-50.0);
        hi = Vec2::splat(50.0);
    }
    let px = 900;
    let view = View::around((lo + hi) * 0.5, (hi - lo).max_element().max(60.0) * 1.1, px);
    let mut img = figures::top_view(scene, view);
    // Unrevealed ground stays pale; revealed chunks get a tint by first arrival.
    for (((_, _), b), r) in chunks.iter().zip(bounds).zip(revealed) {
        let Some(t) = r else { continue };
        let tint = time_colour(t / duration.max(1e-3));
        let (x0, y0) = view.px_of(Vec3::new(b.0.x, 0.0, b.0.y));
        let (x1, y1) = view.px_of(Vec3::new(b.1.x, 0.0, b.1.y));
        for y in (y0.floor().max(0.0) as u32)..(y1.ceil().min(px as f32) as u32) {
            for x in (x0.floor().max(0.0) as u32)..(x1.ceil().min(px as f32) as u32) {
                let c = img.get_pixel(x, y).0;
                let m = |k: usize| ((c[k] as f32) * 0.55 + (tint[k] as f32) * 0.45) as u8;
                img.put_pixel(x, y, Rgb([m(0), m(1), m(2)]));
            }
        }
    }
    let at = |p: Vec2| view.px_of(Vec3::new(p.x, 0.0, p.y));
    for tr in peds {
        for w in tr.windows(2) {
            figures::line(&mut img, at(w[0]), at(w[1]), 1.5, [20, 20, 20], 0.0);
        }
    }
    for w in user.windows(2) {
        figures::line(&mut img, at(w[0]), at(w[1]), 3.0, [220, 30, 30], 0.0);
    }
    let n = flown.len().max(2) - 1;
    for (k, f) in flown.iter().enumerate() {
        let g = k as f32 / n as f32;
        let c = [255, (255.0 * (1.0 - g)) as u8, (255.0 - 60.0 * g) as u8];
        for w in f.points.windows(2) {
            figures::line(&mut img, view.px_of(w[0]), view.px_of(w[1]), 2.5, c, 0.0);
        }
    }
    if let Some(&u) = user.first() {
        let (x, y) = at(u);
        figures::disc(&mut img, x, y, 6.0, [255, 255, 255]);
        figures::disc(&mut img, x, y, 4.0, [220, 30, 30]);
    }
    img
}

/// Prints the session's table.
pub fn print(s: &serde_json::Value, out: &Path) {
    let g = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    println!(
        "Live session, seed {}: {:.0} s walk ({:.0} m), {:.1} s simulated in steps of {} s; {} of {} chunks revealed",
        s["seed"],
        g(&s["walk_s"]),
        g(&s["walk_m"]),
        g(&s["simulated_s"]),
        s["dt_s"],
        s["chunks_revealed"],
        s["chunks_total"]
    );
    println!("  (the clock is simulated: each replan is waited for; timings are wall clock)");
    let rows: Vec<(&str, String)> = vec![
        ("updates", s["updates"].to_string()),
        (
            "update_ms p50/p95/max",
            format!(
                "{:.2} / {:.2} / {:.2}",
                g(&s["update_ms"]["p50"]),
                g(&s["update_ms"]["p95"]),
                g(&s["update_ms"]["max"])
            ),
        ),
        (
            "replans, tellings (failed)",
            format!(
                "{}, {} ({}) {}",
                s["replans"], s["tellings"], s["replan_failures"], s["replan_reasons"]
            ),
        ),
        (
            "blocked_events (solid/obstacle)",
            format!(
                "{} ({}/{})",
                s["blocked_events"], s["blocked_by_solid"], s["blocked_by_obstacle"]
            ),
        ),
        ("hover steps", s["hover_steps"].to_string()),
        (
            "flown, samples",
            format!("{:.0} m, {}", g(&s["flown_m"]), s["creature_samples"]),
        ),
        (
            "creature_in_solid_samples",
            s["creature_in_solid_samples"].to_string(),
        ),
        (
            "creature_obstacle_hits",
            format!(
                "{} (closest {:.2} m)",
                s["creature_obstacle_hits"],
                g(&s["creature_min_obstacle_distance_m"])
            ),
        ),
        (
            "holding still: samples, in solid, hits",
            format!(
                "{}, {}, {}",
                s["still_samples"], s["still_in_solid_samples"], s["still_obstacle_hits"]
            ),
        ),
        (
            "handover max jump",
            format!("{:.4} m", g(&s["handover_max_jump_m"])),
        ),
        (
            "final_matches_full_bake",
            s["final_matches_full_bake"].to_string(),
        ),
        (
            "bytes in memory world/bake",
            format!(
                "{} / {} (with the chunks' cells: {}, ×{:.3})",
                s["bytes_in_memory"]["world"],
                s["bytes_in_memory"]["full_bake"],
                s["bytes_in_memory"]["world_total"],
                g(&s["bytes_in_memory"]["world_total_over_full_bake"])
            ),
        ),
        ("total", format!("{:.1} s", g(&s["total_s"]))),
    ];
    for (k, v) in rows {
        println!("  {k:<34} {v}");
    }
    println!("live.json in {}", out.display());
}
