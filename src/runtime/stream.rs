//! Streaming scenes: a scene file stored by region (format version 3, [`crate::scene::region`])
//! of which only the regions near the user are in memory. A background thread loads the
//! regions within [`StreamParams::radius_m`] of the focus the engine sets, nearest first,
//! drops those beyond the radius plus [`StreamParams::unload_margin_m`], keeps within
//! [`StreamParams::budget_bytes`], and publishes a new scene snapshot after each pass.
//!
//! A snapshot is a whole scene over the root: a region that is not loaded stands as one solid,
//! unlabelled leaf with no neighbours ([`Scene::unknown_leaves`]), so a plan never uses space
//! that was never loaded, and [`Plan::unknown_nearby`](crate::plan::Plan::unknown_nearby)
//! reports such regions within D_max. Planners take snapshots per job
//! ([`super::ReplanService::with_source`]); nothing they do waits for a file. Each snapshot's
//! per-scene setup (candidate lists, the exact-occlusion mesh) is built on the loading thread
//! before it is published, so the worker does not pay for it either.

use super::{SceneSource, SharedScene, Snapshot};
use crate::scene::format::RegionFile;
use crate::scene::octree::{NO_LABEL, Octree, OctreeParts, flags};
use crate::scene::region::{RegionData, RegionEntry};
use crate::scene::{LeafId, SceneError, point_box_dist2};
use glam::Vec3;
use parking_lot::{Condvar, Mutex, RwLock};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How a streaming scene chooses what to keep in memory.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct StreamParams {
    /// Regions whose cube comes within this distance of the focus are loaded, metres
    /// (default: the planner's default D_max, 250 m, plus 64 m).
    pub radius_m: f32,
    /// A loaded region is dropped once its cube is farther than `radius_m` plus this, metres
    /// (default 32 m): a user pacing at a boundary does not load and drop it over and over.
    pub unload_margin_m: f32,
    /// Most bytes of region data kept in memory (default 256 MiB); past it, the nearest regions
    /// are kept and the rest stay unknown (reported in [`StreamStats::over_budget`]). The
    /// published snapshot holds a copy of the loaded leaves plus its per-scene setup, and a
    /// running plan may still hold the previous one: the process holds a few times this.
    pub budget_bytes: u64,
}

impl Default for StreamParams {
    fn default() -> Self {
        StreamParams {
            radius_m: crate::plan::PlanParams::default().d_max + 64.0,
            unload_margin_m: 32.0,
            budget_bytes: 256 << 20,
        }
    }
}

impl StreamParams {
    /// Checks every field; the error names it.
    pub fn validate(&self) -> Result<(), SceneError> {
        if !(self.radius_m.is_finite() && self.radius_m >= 0.0) {
            return Err(SceneError::Invalid(format!(
                "radius_m must be ≥ 0 metres, got {}",
                self.radius_m
            )));
        }
        if !(self.unload_margin_m.is_finite() && self.unload_margin_m >= 0.0) {
            return Err(SceneError::Invalid(format!(
                "unload_margin_m must be ≥ 0 metres, got {}",
                self.unload_margin_m
            )));
        }
        Ok(())
    }
}

/// What a streaming scene holds and has done.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct StreamStats {
    /// Regions in the file.
    pub regions: usize,
    /// Regions in memory.
    pub resident: usize,
    /// Bytes of region data in memory.
    pub resident_bytes: u64,
    /// Leaves of the current snapshot (loaded leaves plus one per region not loaded).
    pub snapshot_leaves: usize,
    /// Regions within the radius of the last focus not loaded for want of budget.
    pub over_budget: usize,
    /// Regions within the radius of the last focus still waiting to be loaded.
    pub pending: usize,
    /// Regions loaded and dropped since the start.
    pub loaded_total: u64,
    /// Regions dropped since the start.
    pub dropped_total: u64,
    /// Snapshots published (the scene version).
    pub version: u64,
    /// Milliseconds each of the newest (up to 4,096) region loads took: read, check, decode.
    pub load_ms: Vec<f32>,
    /// Milliseconds each of the newest (up to 256) snapshots took to build: joining the
    /// regions and the per-scene setup.
    pub publish_ms: Vec<f32>,
    /// Regions whose bytes failed their checks (they stay unknown and are not read again).
    pub load_errors: usize,
    /// The last load error's message.
    pub last_error: Option<String>,
}

const KEEP_TIMES: usize = 4096;
const KEEP_PUBLISH_TIMES: usize = 256;
/// The loader looks at the focus at least this often.
const FOCUS_POLL: Duration = Duration::from_millis(50);
/// Regions loaded between looks at the focus within a pass, so a fast-moving user's nearest
/// regions come first.
const LOADS_PER_LOOK: usize = 16;

/// The static facts of the file the loader and the snapshots share.
struct Layout {
    entries: Vec<RegionEntry>,
    /// Each entry's first leaf, for finding a neighbour's region.
    first_leaf: Vec<u32>,
    /// Each region's cube, metres.
    bounds: Vec<(Vec3, Vec3)>,
    origin: Vec3,
    cell: f32,
    depth: u32,
    actions: usize,
    labels: usize,
}

struct Shared {
    focus: Mutex<Option<Vec3>>,
    /// Incremented by every `set_focus`; `settled` is the value a pass that ended with nothing
    /// left to load began with.
    focus_seq: std::sync::atomic::AtomicU64,
    settled: std::sync::atomic::AtomicU64,
    wake: Condvar,
    stop: AtomicBool,
    current: RwLock<Snapshot>,
    stats: Mutex<StreamStats>,
}

/// A scene streamed region by region from a version 3 file around a focus the engine moves.
/// Thread-safe; planners keep it alive.
pub struct StreamingScene {
    shared: Arc<Shared>,
    loader: Option<JoinHandle<()>>,
    layout: Arc<Layout>,
}

impl StreamingScene {
    /// Opens `path` (a scene stored by region) and starts the loading thread. The index is read
    /// and checked now; no region is loaded until [`StreamingScene::set_focus`].
    pub fn open(path: &Path, params: StreamParams) -> Result<StreamingScene, SceneError> {
        params.validate()?;
        let file = RegionFile::open(path)?;
        let (origin, cell, depth) = (file.head.origin(), file.head.cell(), file.head.depth());
        let entries = file.index().entries.clone();
        let layout = Arc::new(Layout {
            first_leaf: entries.iter().map(|e| e.first_leaf).collect(),
            bounds: entries.iter().map(|e| e.bounds(origin, cell)).collect(),
            entries,
            origin,
            cell,
            depth,
            actions: file.head.actions().len(),
            labels: file.head.labels().len(),
        });
        let resident: Vec<Option<Arc<RegionData>>> = vec![None; layout.entries.len()];
        let first = compose(&file, &layout, &resident)?;
        let shared = Arc::new(Shared {
            focus: Mutex::new(None),
            focus_seq: std::sync::atomic::AtomicU64::new(0),
            settled: std::sync::atomic::AtomicU64::new(0),
            wake: Condvar::new(),
            stop: AtomicBool::new(false),
            current: RwLock::new(Snapshot {
                scene: first,
                obstacles: Arc::new(Vec::new()),
                version: (1, 1),
            }),
            stats: Mutex::new(StreamStats {
                regions: layout.entries.len(),
                snapshot_leaves: layout.entries.len(),
                version: 1,
                ..Default::default()
            }),
        });
        let (s, l) = (shared.clone(), layout.clone());
        let loader = std::thread::Builder::new()
            .name("dragonpath-stream".into())
            .spawn(move || loader(s, l, file, resident, params))
            .map_err(|source| SceneError::Thread {
                what: "loading",
                source,
            })?;
        Ok(StreamingScene {
            shared,
            loader: Some(loader),
            layout,
        })
    }

    /// Moves the focus (the user's position, metres, scene frame). Cheap and non-blocking:
    /// call it every frame; the loader looks at it at least every 50 ms.
    pub fn set_focus(&self, p: Vec3) {
        let first = {
            let mut f = self.shared.focus.lock();
            let first = f.is_none();
            *f = Some(p);
            self.shared.focus_seq.fetch_add(1, Ordering::SeqCst);
            first
        };
        if first {
            self.shared.wake.notify_one();
        }
    }

    /// A copy of the counters.
    pub fn stats(&self) -> StreamStats {
        self.shared.stats.lock().clone()
    }

    /// The regions of the file: key, leaf run, counts, block range and checksum.
    pub fn regions(&self) -> &[RegionEntry] {
        &self.layout.entries
    }

    /// The root cube's min corner (metres), finest voxel edge (metres) and depth.
    pub fn root(&self) -> (Vec3, f32, u32) {
        (self.layout.origin, self.layout.cell, self.layout.depth)
    }

    /// Blocks until a pass begun after the last [`StreamingScene::set_focus`] has loaded
    /// (or left out for the budget) every region within the radius and published the result,
    /// or `timeout` passes; `true` if it got there. For tests and tools: an engine never needs
    /// to wait.
    pub fn wait_settled(&self, timeout: Duration) -> bool {
        let end = Instant::now().checked_add(timeout);
        // The focus as it is now: later moves (an engine thread setting it every frame) do
        // not move the goal.
        let want = self.shared.focus_seq.load(Ordering::SeqCst);
        loop {
            if want > 0 && self.shared.settled.load(Ordering::SeqCst) >= want {
                return true;
            }
            if end.is_some_and(|end| Instant::now() >= end) {
                return false;
            }
            self.shared.wake.notify_one();
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

impl SceneSource for StreamingScene {
    fn snapshot(&self) -> Snapshot {
        self.shared.current.read().clone()
    }
}

impl Drop for StreamingScene {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        self.shared.wake.notify_all();
        if let Some(h) = self.loader.take() {
            let _ = h.join();
        }
    }
}

/// A whole scene from the loaded regions, each missing one a solid placeholder leaf.
fn compose(
    file: &RegionFile,
    layout: &Layout,
    resident: &[Option<Arc<RegionData>>],
) -> Result<Arc<SharedScene>, SceneError> {
    let n: usize = resident
        .iter()
        .map(|r| r.as_ref().map_or(1, |d| d.leaf_count()))
        .sum();
    let mut local_first = Vec::with_capacity(resident.len());
    let mut at = 0u32;
    for r in resident {
        local_first.push(at);
        at += r.as_ref().map_or(1, |d| d.leaf_count() as u32);
    }
    let mut keys = Vec::with_capacity(n);
    let mut fl = Vec::with_capacity(n);
    let mut labels = Vec::with_capacity(n);
    let mut compat = Vec::with_capacity(n * layout.actions);
    let mut adj_offsets = Vec::with_capacity(n + 1);
    let mut adj: Vec<LeafId> = Vec::new();
    let mut unknown = Vec::new();
    let mut pieces = Vec::new();
    adj_offsets.push(0u32);
    // A neighbour's scene-wide id → its id here, if its region is loaded.
    let map = |g: u32| -> Option<u32> {
        let r = layout.first_leaf.partition_point(|&f| f <= g) - 1;
        resident[r]
            .as_ref()
            .map(|_| local_first[r] + (g - layout.first_leaf[r]))
    };
    for (r, d) in resident.iter().enumerate() {
        match d {
            Some(d) => {
                keys.extend_from_slice(&d.keys);
                fl.extend_from_slice(&d.flags);
                labels.extend_from_slice(&d.labels);
                compat.extend_from_slice(&d.compat);
                for i in 0..d.leaf_count() {
                    let (a, b) = (d.adj_offsets[i] as usize, d.adj_offsets[i + 1] as usize);
                    adj.extend(d.adj[a..b].iter().filter_map(|&g| map(g)));
                    adj_offsets.push(adj.len() as u32);
                }
                pieces.push(d.mesh.clone());
            }
            None => {
                unknown.push(keys.len() as LeafId);
                keys.push(layout.entries[r].key);
                fl.push(flags::SOLID);
                labels.push(NO_LABEL);
                compat.extend(std::iter::repeat_n(0u8, layout.actions));
                adj_offsets.push(adj.len() as u32);
            }
        }
    }
    let octree = Octree::from_parts(
        OctreeParts {
            origin: layout.origin,
            cell: layout.cell,
            depth: layout.depth,
            keys,
            flags: fl,
            labels,
            adj_offsets,
            adj,
        },
        layout.labels,
    )
    .map_err(SceneError::Malformed)?;
    let mut scene = file.head.scene(octree, compat, pieces)?;
    scene.unknown = unknown;
    let shared = SharedScene::new(scene);
    // Built here, so no planner's worker pays for them.
    shared.prepared();
    shared.scene.exact_mesh();
    Ok(shared)
}

fn ms(t: Instant) -> f32 {
    t.elapsed().as_secs_f32() * 1e3
}

fn push_capped(v: &mut Vec<f32>, x: f32, cap: usize) {
    if v.len() == cap {
        v.remove(0);
    }
    v.push(x);
}

fn loader(
    shared: Arc<Shared>,
    layout: Arc<Layout>,
    mut file: RegionFile,
    mut resident: Vec<Option<Arc<RegionData>>>,
    params: StreamParams,
) {
    let n = resident.len();
    let mut bytes: u64 = 0;
    let mut version = 1u64;
    // Regions whose bytes failed their checks: the file does not change under a stream, so
    // they are not read again (a corrupt region would otherwise be re-read every pass).
    let mut failed = vec![false; n];
    loop {
        let seq = shared.focus_seq.load(Ordering::SeqCst);
        let focus = {
            let mut f = shared.focus.lock();
            if shared.stop.load(Ordering::SeqCst) {
                return;
            }
            if f.is_none() {
                shared.wake.wait_for(&mut f, FOCUS_POLL);
            }
            *f
        };
        if shared.stop.load(Ordering::SeqCst) {
            return;
        }
        let Some(p) = focus else { continue };
        let pass = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pass(
                &shared,
                &layout,
                &mut file,
                &mut resident,
                &mut failed,
                &mut bytes,
                &mut version,
                &params,
                p,
            )
        }));
        match pass {
            Ok(true) => shared.settled.fetch_max(seq, Ordering::SeqCst),
            Ok(false) => return, // stopped
            Err(e) => {
                // A bug, not the file: say so and keep the last good snapshot.
                let msg = e
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                shared.stats.lock().last_error =
                    Some(format!("the loading thread panicked: {msg}"));
                shared.settled.fetch_max(seq, Ordering::SeqCst)
            }
        };
        // Until the focus moves: a short nap, then a new pass (cheap when nothing changed).
        let mut f = shared.focus.lock();
        if !shared.stop.load(Ordering::SeqCst) {
            shared.wake.wait_for(&mut f, FOCUS_POLL);
        }
    }
}

/// One pass around focus `p`: drop, load, publish. `false` if the stream is stopping.
#[allow(clippy::too_many_arguments)]
fn pass(
    shared: &Shared,
    layout: &Layout,
    file: &mut RegionFile,
    resident: &mut [Option<Arc<RegionData>>],
    failed: &mut [bool],
    bytes: &mut u64,
    version: &mut u64,
    params: &StreamParams,
    mut p: Vec3,
) -> bool {
    let keep2 = (params.radius_m + params.unload_margin_m).powi(2);
    let want2 = params.radius_m * params.radius_m;
    let dist2 = |r: usize, p: Vec3| point_box_dist2(p, layout.bounds[r].0, layout.bounds[r].1);
    let mut changed = false;
    let evict = |r: usize, resident: &mut [Option<Arc<RegionData>>], bytes: &mut u64| {
        if let Some(d) = resident[r].take() {
            *bytes -= d.bytes_in_memory() as u64;
            shared.stats.lock().dropped_total += 1;
        }
    };
    // Drop what is beyond the margin.
    for r in 0..resident.len() {
        if resident[r].is_some() && dist2(r, p) > keep2 {
            evict(r, resident, bytes);
            changed = true;
        }
    }
    // Load what is within the radius, nearest first, looking at the focus again every few
    // loads so the order follows a moving user. Past the budget, a region is loaded in place
    // of farther ones (farthest first), or left out for this pass.
    let mut skipped = vec![false; resident.len()];
    loop {
        let mut want: Vec<(f32, usize)> = (0..resident.len())
            .filter(|&r| resident[r].is_none() && !failed[r] && !skipped[r])
            .map(|r| (dist2(r, p), r))
            .filter(|&(d, _)| d <= want2)
            .collect();
        want.sort_by(|a, b| a.0.total_cmp(&b.0));
        shared.stats.lock().pending = want.len();
        if want.is_empty() {
            break;
        }
        for &(d, r) in want.iter().take(LOADS_PER_LOOK) {
            if shared.stop.load(Ordering::SeqCst) {
                return false;
            }
            // A block's size (about its size in memory) is known before it is read.
            let need = layout.entries[r].length;
            if *bytes + need > params.budget_bytes {
                let mut farther: Vec<(f32, usize)> = (0..resident.len())
                    .filter(|&q| resident[q].is_some())
                    .map(|q| (dist2(q, p), q))
                    .filter(|&(dq, _)| dq > d)
                    .collect();
                farther.sort_by(|a, b| b.0.total_cmp(&a.0));
                for (_, q) in farther {
                    if *bytes + need <= params.budget_bytes {
                        break;
                    }
                    evict(q, resident, bytes);
                    changed = true;
                }
                if *bytes + need > params.budget_bytes {
                    skipped[r] = true;
                    continue;
                }
            }
            let t = Instant::now();
            match file.read_region(r) {
                Ok(d) => {
                    *bytes += d.bytes_in_memory() as u64;
                    resident[r] = Some(Arc::new(d));
                    changed = true;
                    let mut st = shared.stats.lock();
                    st.loaded_total += 1;
                    push_capped(&mut st.load_ms, ms(t), KEEP_TIMES);
                }
                Err(e) => {
                    failed[r] = true;
                    let mut st = shared.stats.lock();
                    st.load_errors += 1;
                    st.last_error = Some(e.to_string());
                }
            }
        }
        if let Some(q) = *shared.focus.lock() {
            p = q;
        }
    }
    if changed {
        let t = Instant::now();
        match compose(file, layout, resident) {
            Ok(scene) => {
                *version += 1;
                let leaves = scene.scene.octree().leaf_count();
                let old = std::mem::replace(
                    &mut *shared.current.write(),
                    Snapshot {
                        scene,
                        obstacles: Arc::new(Vec::new()),
                        version: (*version, 1),
                    },
                );
                // Freed after the lock is released: the last reference to an old snapshot
                // frees tens of megabytes, which a planner taking a snapshot must not wait for.
                drop(old);
                let mut st = shared.stats.lock();
                st.snapshot_leaves = leaves;
                st.version = *version;
                push_capped(&mut st.publish_ms, ms(t), KEEP_PUBLISH_TIMES);
            }
            Err(e) => shared.stats.lock().last_error = Some(e.to_string()),
        }
    }
    let over_budget = (0..resident.len())
        .filter(|&r| skipped[r] && resident[r].is_none())
        .count();
    let mut st = shared.stats.lock();
    st.resident = resident.iter().filter(|r| r.is_some()).count();
    st.resident_bytes = *bytes;
    st.over_budget = over_budget;
    st.pending = 0;
    true
}

#[cfg(all(test, feature = "bake"))]
mod tests {
    use super::*;
    use crate::plan::{PlanRequest, StoryStep, UserPose, plan_with};
    use crate::scene::Scene;
    use std::path::PathBuf;

    /// The small campus stored by regions of 16 m, written to a file of its own.
    fn file(name: &str) -> (&'static Scene, PathBuf) {
        let s = &crate::testutil::small(2).scene;
        let mut r = Scene::from_bytes(&s.to_bytes()).unwrap();
        r.set_region_size(Some(16.0));
        let dir = std::env::temp_dir().join(format!("dp-stream-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("s.dpscene");
        r.save(&p).unwrap();
        (s, p)
    }

    fn settle(st: &StreamingScene, p: Vec3) -> Snapshot {
        st.set_focus(p);
        assert!(st.wait_settled(Duration::from_secs(60)), "{:?}", st.stats());
        st.snapshot()
    }

    /// Every loaded region's leaves, flags, compatibility and adjacency are the whole scene's;
    /// every other region is one solid leaf with no neighbours.
    fn check_against_whole(whole: &Scene, st: &StreamingScene, snap: &Snapshot) -> usize {
        let s = &snap.scene.scene;
        let o = s.octree();
        let w = whole.octree();
        let a = whole.actions().len();
        let mut loaded = 0;
        // Whole id → snapshot id, for loaded leaves.
        let mut id_of = vec![None; w.leaf_count()];
        for e in st.regions() {
            let at = o.locate_code(e.code());
            if s.unknown_leaves().binary_search(&at).is_ok() {
                assert_eq!(o.keys[at as usize], e.key);
                assert!(o.is_solid(at) && o.neighbours(at).is_empty());
                continue;
            }
            loaded += 1;
            for (k, g) in e.leaf_range().enumerate() {
                id_of[g as usize] = Some(at + k as u32);
            }
        }
        for g in 0..w.leaf_count() {
            let Some(l) = id_of[g] else { continue };
            let (g32, l) = (g as u32, l as usize);
            assert_eq!(o.keys[l], w.keys[g]);
            assert_eq!(o.flags[l], w.flags[g]);
            assert_eq!(
                s.compat[l * a..(l + 1) * a],
                whole.compat[g * a..(g + 1) * a]
            );
            let want: Vec<u32> = w
                .neighbours(g32)
                .iter()
                .filter_map(|&n| id_of[n as usize])
                .collect();
            assert_eq!(o.neighbours(l as u32), want.as_slice(), "leaf {g}");
        }
        loaded
    }

    #[test]
    fn a_streaming_scene_loads_exactly_the_regions_within_its_radius_and_drops_those_left_behind() {
        let (whole, p) = file("radius");
        let params = StreamParams {
            radius_m: 20.0,
            unload_margin_m: 8.0,
            budget_bytes: u64::MAX,
        };
        let st = StreamingScene::open(&p, params).unwrap();
        // Before any focus: nothing loaded, every region unknown.
        assert_eq!(
            st.snapshot().scene.scene.unknown_leaves().len(),
            st.regions().len()
        );
        let (lo, hi) = whole.octree().root_bounds();
        let c = (lo + hi) * 0.5;
        let foci = [
            Vec3::new(lo.x + 5.0, lo.y + 5.0, lo.z + 5.0),
            Vec3::new(c.x, lo.y + 8.0, c.z),
            Vec3::new(hi.x - 5.0, lo.y + 8.0, hi.z - 5.0),
        ];
        let mut prev: Option<Vec3> = None;
        for f in foci {
            let snap = settle(&st, f);
            let loaded = check_against_whole(whole, &st, &snap);
            let stats = st.stats();
            assert_eq!(stats.resident, loaded);
            for (r, e) in st.regions().iter().enumerate() {
                let (a, b) = e.bounds(lo, whole.octree().min_voxel());
                let d = point_box_dist2(f, a, b).sqrt();
                let is_loaded = !snap
                    .scene
                    .scene
                    .unknown_leaves()
                    .contains(&snap.scene.scene.octree().locate_code(e.code()));
                let near_prev = prev.is_some_and(|q| point_box_dist2(q, a, b).sqrt() <= 20.0);
                if d <= 20.0 {
                    assert!(is_loaded, "region {r} at {d:.1} m not loaded");
                } else if d > 28.0 || !near_prev {
                    assert!(!is_loaded, "region {r} at {d:.1} m loaded");
                }
            }
            prev = Some(f);
        }
        let stats = st.stats();
        assert!(stats.dropped_total > 0 && stats.loaded_total as usize > stats.resident);
        assert!(stats.load_ms.len() as u64 == stats.loaded_total.min(4096));
        assert!(stats.last_error.is_none());
    }

    #[test]
    fn a_streaming_scene_stays_within_its_budget_keeping_the_nearest_regions() {
        let (whole, p) = file("budget");
        let all = StreamingScene::open(
            &p,
            StreamParams {
                radius_m: 1e4,
                ..Default::default()
            },
        )
        .unwrap();
        let (lo, hi) = whole.octree().root_bounds();
        let f = Vec3::new((lo.x + hi.x) / 2.0, lo.y + 6.0, (lo.z + hi.z) / 2.0);
        settle(&all, f);
        let total = all.stats().resident_bytes;
        assert_eq!(all.stats().resident, all.regions().len());
        let budget = total / 3;
        let st = StreamingScene::open(
            &p,
            StreamParams {
                radius_m: 1e4,
                budget_bytes: budget,
                ..Default::default()
            },
        )
        .unwrap();
        let snap = settle(&st, f);
        let stats = st.stats();
        assert!(stats.resident_bytes <= budget, "{stats:?}");
        assert!(stats.over_budget > 0 && stats.resident > 0, "{stats:?}");
        check_against_whole(whole, &st, &snap);
        // The nearest region is loaded.
        let o = whole.octree();
        let near = st
            .regions()
            .iter()
            .min_by(|a, b| {
                let d = |e: &RegionEntry| {
                    let (x, y) = e.bounds(lo, o.min_voxel());
                    point_box_dist2(f, x, y)
                };
                d(a).total_cmp(&d(b))
            })
            .unwrap();
        let s = &snap.scene.scene;
        assert!(
            !s.unknown_leaves()
                .contains(&s.octree().locate_code(near.code()))
        );
    }

    #[test]
    fn plans_on_a_streaming_scene_stay_in_loaded_space_and_report_unknown_regions_near() {
        let (whole, p) = file("plan");
        let lay = &crate::testutil::small(2).layout;
        let c = lay.lake_center;
        let eye = lay.eye_at(c.x + 30.0, c.y, crate::plan::pose::EYE_HEIGHT);
        let pose = UserPose::looking(eye, 90.0, 0.0);
        let story: Vec<StoryStep> = ["sit", "swim"].map(StoryStep::new).to_vec();
        let req = PlanRequest::new(pose, story);
        for radius in [60.0f32, 1e4] {
            let st = StreamingScene::open(
                &p,
                StreamParams {
                    radius_m: radius,
                    ..Default::default()
                },
            )
            .unwrap();
            let snap = settle(&st, eye);
            let s = &snap.scene;
            let plan = plan_with(&s.scene, s.prepared(), &req, None).unwrap();
            let unknown = s.scene.unknown_leaves();
            assert!(plan.path.iter().all(|l| unknown.binary_search(l).is_err()));
            if radius < 250.0 {
                assert!(
                    plan.unknown_nearby > 0,
                    "regions within D_max are not loaded"
                );
            } else {
                assert_eq!(plan.unknown_nearby, 0);
                assert!(unknown.is_empty());
                // Everything loaded: the same plan as on the whole scene.
                let full =
                    crate::runtime::SharedScene::new(Scene::from_bytes(&whole.to_bytes()).unwrap());
                let want = plan_with(&full.scene, full.prepared(), &req, None).unwrap();
                assert_eq!(plan.waypoints.len(), want.waypoints.len());
                assert!(
                    (plan.costs.total - want.costs.total).abs() < 1e-4,
                    "{} vs {}",
                    plan.costs.total,
                    want.costs.total
                );
            }
        }
    }

    #[test]
    fn a_corrupt_region_stays_unknown_and_says_why() {
        let (_, p) = file("corrupt");
        let mut b = std::fs::read(&p).unwrap();
        // Flip a byte inside the first block (RDAT is the last section; its first block
        // starts at its offset).
        let n = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
        let e = 64 + (n - 1) * 24;
        let rdat = u64::from_le_bytes(b[e + 8..e + 16].try_into().unwrap()) as usize;
        b[rdat + 1] ^= 0x40;
        std::fs::write(&p, &b).unwrap();
        let st = StreamingScene::open(
            &p,
            StreamParams {
                radius_m: 1e4,
                ..Default::default()
            },
        )
        .unwrap();
        let snap = settle(&st, Vec3::ZERO);
        let stats = st.stats();
        assert!(
            stats
                .last_error
                .as_deref()
                .is_some_and(|m| m.contains("checksum")),
            "{stats:?}"
        );
        assert_eq!(stats.resident, st.regions().len() - 1);
        assert_eq!(stats.load_errors, 1);
        assert_eq!(snap.scene.scene.unknown_leaves().len(), 1);
        // Not read again on later passes.
        st.set_focus(Vec3::new(1.0, 0.0, 0.0));
        assert!(st.wait_settled(Duration::from_secs(60)));
        assert_eq!(st.stats().load_errors, 1);
        assert_eq!(st.stats().loaded_total, stats.loaded_total);
    }

    #[test]
    fn past_its_budget_a_stream_loads_the_region_under_the_user_in_place_of_farther_ones() {
        let (whole, p) = file("evict");
        let (lo, hi) = whole.octree().root_bounds();
        let y = lo.y + 6.0;
        let a = Vec3::new(lo.x + 20.0, y, (lo.z + hi.z) / 2.0);
        // A budget that holds what lies within the radius of `a`, no more.
        let params = StreamParams {
            radius_m: 40.0,
            unload_margin_m: 1e4,
            budget_bytes: u64::MAX,
        };
        let probe = StreamingScene::open(&p, params).unwrap();
        settle(&probe, a);
        let budget = probe.stats().resident_bytes;
        drop(probe);
        let st = StreamingScene::open(
            &p,
            StreamParams {
                budget_bytes: budget,
                ..params
            },
        )
        .unwrap();
        settle(&st, a);
        // 30 m on, well inside the unload margin: nothing is dropped for distance, so the regions
        // ahead load only in place of those farthest behind.
        let b = a + Vec3::new(30.0, 0.0, 0.0);
        let snap = settle(&st, b);
        let stats = st.stats();
        assert!(
            stats.resident_bytes <= budget && stats.dropped_total > 0,
            "{stats:?}"
        );
        let s = &snap.scene.scene;
        let o = s.octree();
        let here = o.locate(b).unwrap();
        assert!(
            s.unknown_leaves().binary_search(&here).is_err(),
            "the region under the user is loaded"
        );
        // Every region within 16 m of the user is loaded (what the budget held around `a` holds
        // far more than that).
        let cell = whole.octree().min_voxel();
        let d = |e: &RegionEntry| {
            let (x, y) = e.bounds(lo, cell);
            point_box_dist2(b, x, y)
        };
        let loaded = |e: &RegionEntry| {
            s.unknown_leaves()
                .binary_search(&o.locate_code(e.code()))
                .is_err()
        };
        let near: Vec<&RegionEntry> = st.regions().iter().filter(|e| d(e) <= 256.0).collect();
        assert!(
            near.len() > 1 && near.iter().all(|e| loaded(e)),
            "{} near",
            near.len()
        );
        check_against_whole(whole, &st, &snap);
    }

    #[test]
    fn a_streaming_snapshot_is_not_saved_as_if_it_were_the_scene() {
        let (_, p) = file("save");
        let st = StreamingScene::open(
            &p,
            StreamParams {
                radius_m: 10.0,
                ..Default::default()
            },
        )
        .unwrap();
        let snap = settle(&st, Vec3::ZERO);
        let m = snap
            .scene
            .scene
            .save(&p.with_file_name("copy.dpscene"))
            .unwrap_err()
            .to_string();
        assert!(m.contains("not loaded"), "{m}");
    }

    #[test]
    fn bad_parameters_and_files_are_errors_that_say_what() {
        let (s, p) = file("params");
        let m = StreamingScene::open(
            &p,
            StreamParams {
                radius_m: f32::NAN,
                ..Default::default()
            },
        )
        .err()
        .unwrap()
        .to_string();
        assert!(m.contains("radius_m"), "{m}");
        let q = p.with_file_name("one.dpscene");
        s.save(&q).unwrap();
        let m = StreamingScene::open(&q, StreamParams::default())
            .err()
            .unwrap()
            .to_string();
        assert!(m.contains("without regions"), "{m}");
        let m = StreamingScene::open(&p.with_file_name("missing"), StreamParams::default())
            .err()
            .unwrap()
            .to_string();
        assert!(m.contains("opening"), "{m}");
    }
}
