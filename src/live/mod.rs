//! Live scenes (docs/ARCHITECTURE.md §6): a [`World`] that the engine updates while planners
//! run, from the headset's spatial-mapping mesh chunks and from moving obstacles.
//!
//! The world owns the current [`Scene`] and hands each planner request an immutable snapshot
//! (an `Arc`), so planning never waits for an update and an update never waits for planning.
//! An update re-voxelizes only the chunk that changed and rebuilds the aligned nodes its solid
//! cells lie in ([`splice`]); the scene after any sequence of updates equals a full bake of the
//! same final geometry leaf for leaf. Obstacles (people, cars) are a separate, cheap list that
//! planners read at each request ([`crate::scene::obstacle`]).

mod splice;

pub use splice::{SpliceStats, SpliceTimes};

use crate::bake::leaves::LeafLimits;
use crate::bake::voxelize::Grid;
use crate::bake::{BakeError, BakeParams, TriangleSoup, fit_grid, leaf_limits, merge_cells};
use crate::runtime::{SceneSource, SharedScene, Snapshot};
use crate::scene::labels::{DEFAULT_ACTIONS, LabelSet};
use crate::scene::morton;
use crate::scene::obstacle::{Obstacle, ObstacleId};
use crate::scene::octree::NO_LABEL;
use crate::scene::{LabelId, MeshStore, Scene, SceneMesh};
use glam::Vec3;
use parking_lot::{Mutex, RwLock};
use splice::{CellBox, ChunkCells, Context, changed_cells};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

/// Identifies a mesh chunk (the engine's own id, e.g. a spatial-mapping surface id).
pub type ChunkId = u64;

/// Most triangles one chunk may have (a spatial-mapping surface holds a few thousand).
pub const MAX_CHUNK_TRIANGLES: usize = 1 << 20;
/// Most vertices one chunk may have.
pub const MAX_CHUNK_VERTICES: usize = 1 << 21;
/// Most chunks a world holds at once.
pub const MAX_CHUNKS: usize = 1 << 16;
/// Most obstacles a world holds at once.
pub const MAX_OBSTACLES: usize = 4096;

/// How a world is voxelized: fixed for its life, as its root cube is.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldParams {
    /// The region the world covers, (min, max) corners, metres: the root is the smallest
    /// power-of-two cube of `min_voxel` cells holding it (as a bake with these bounds).
    pub bounds: (Vec3, Vec3),
    /// Edge of the finest voxel, metres (> 0).
    pub min_voxel: f32,
    /// Largest edge a free leaf may have below `ceiling_y`, metres (≥ `min_voxel`).
    pub max_leaf: f32,
    /// Creature clearance radius, metres (≥ 0).
    pub clearance: f32,
    /// Height (frame y, metres) above which sky leaves may grow as big as the octree allows.
    /// A bake puts it `ceiling` above its highest geometry; a world cannot know its highest
    /// geometry in advance, so it is given.
    pub ceiling_y: f32,
    /// Action names to carry compatibility for (the semantic prior's).
    pub actions: Vec<String>,
    /// The labels chunk triangles refer to by id.
    pub labels: LabelSet,
    /// Label for chunks given without labels, and for triangles labelled [`NO_LABEL`].
    pub default_label: LabelId,
}

impl WorldParams {
    /// A world over `bounds` with the defaults of a bake at 0.25 m voxels (a room-to-street
    /// scale headset session): leaves up to 4 m, 0.5 m clearance, ceiling 20 m above the
    /// bounds' top, the paper's actions, the built-in labels, unlabelled geometry is "ground".
    pub fn new(bounds: (Vec3, Vec3)) -> WorldParams {
        WorldParams {
            bounds,
            min_voxel: 0.25,
            max_leaf: 4.0,
            clearance: 0.5,
            ceiling_y: bounds.1.y + 20.0,
            actions: DEFAULT_ACTIONS.iter().map(|s| s.to_string()).collect(),
            labels: LabelSet::default(),
            default_label: 0,
        }
    }

    /// The bake parameters a full bake of the same geometry uses.
    pub fn bake_params(&self) -> BakeParams {
        BakeParams {
            bounds: Some(self.bounds),
            min_voxel: self.min_voxel,
            max_leaf: self.max_leaf,
            clearance: self.clearance,
            ceiling: 0.0,
            actions: self.actions.clone(),
        }
    }

    fn validate(&self) -> Result<(), BakeError> {
        let p = self.bake_params();
        if p.bounds.is_none() {
            unreachable!("bake_params always has bounds");
        }
        p.validate()?;
        if !self.ceiling_y.is_finite() {
            return Err(BakeError::Invalid(format!(
                "ceiling_y must be finite, got {}",
                self.ceiling_y
            )));
        }
        if self.default_label as usize >= self.labels.len() {
            return Err(BakeError::Invalid(format!(
                "default_label {} is not one of the {} labels",
                self.default_label,
                self.labels.len()
            )));
        }
        Ok(())
    }
}

/// Scene Understanding (OpenXR `XrSceneObjectTypeMSFT`) kinds mapped to built-in label names:
/// floor → ground, wall and ceiling → building, platform (tables, counters) → rock (a place to
/// sit), background, inferred and uncategorized → `None` (the world's default label).
pub fn scene_understanding_label(kind: i32) -> Option<&'static str> {
    match kind {
        3 => Some("ground"),
        2 | 4 => Some("building"),
        5 => Some("rock"),
        _ => None,
    }
}

/// Cuts a soup into chunks as a spatial-mapping session delivers them: triangles grouped by
/// the `tile` × `tile` metre x/z square their centroid lies in, each chunk with its own
/// vertices. Ids are the square's coordinates packed (x in the high 32 bits, z in the low).
pub fn chunk_soup(soup: &TriangleSoup, tile: f32) -> Vec<(ChunkId, SceneMesh)> {
    let mut out: BTreeMap<ChunkId, (SceneMesh, std::collections::HashMap<u32, u32>)> =
        BTreeMap::new();
    for (t, &l) in soup.triangles.iter().zip(&soup.labels) {
        let c = t.iter().map(|&v| soup.vertices[v as usize]).sum::<Vec3>() / 3.0;
        let (x, z) = ((c.x / tile).floor() as i32, (c.z / tile).floor() as i32);
        let id = (u64::from(x as u32) << 32) | u64::from(z as u32);
        let (m, remap) = out.entry(id).or_default();
        let tri = t.map(|v| {
            *remap.entry(v).or_insert_with(|| {
                m.vertices.push(soup.vertices[v as usize]);
                m.vertices.len() as u32 - 1
            })
        });
        m.triangles.push(tri);
        m.labels.push(l);
    }
    out.into_iter().map(|(id, (m, _))| (id, m)).collect()
}

/// One chunk as the world keeps it: its solid cells and its triangles (shared with every
/// snapshot's mesh).
struct Chunk {
    cells: ChunkCells,
    mesh: Arc<SceneMesh>,
}

struct State {
    chunks: BTreeMap<ChunkId, Chunk>,
}

/// What one update did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdateReport {
    /// The world's scene version after the update.
    pub version: u64,
    /// What the splice rebuilt.
    pub splice: SpliceStats,
    /// Wall time of the update on the calling thread, milliseconds.
    pub ms: f64,
    /// Where that time went, milliseconds.
    pub phases: UpdatePhases,
}

/// Wall time (milliseconds) of an update's phases on the calling thread.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdatePhases {
    /// Checking and voxelizing the chunk, and the changed cells.
    pub voxelize: f64,
    /// The octree splice (its own phases are in [`SpliceStats::ms`]).
    pub splice: f64,
    /// The world's mesh in chunk order.
    pub mesh: f64,
    /// Making the scene and publishing it.
    pub publish: f64,
}

/// A live scene: mesh chunks in, immutable scene snapshots out; obstacles beside.
pub struct World {
    params: WorldParams,
    grid: Grid,
    limits: LeafLimits,
    /// Writers (chunk updates) take this in turn; readers never do.
    state: Mutex<State>,
    /// The current scene and its version (1 for the empty world, +1 per update); the lock is
    /// held only to clone or swap them, and they change together.
    current: RwLock<(Arc<SharedScene>, u64)>,
    /// The obstacles and their version (+1 per change), changed together.
    obstacles: Mutex<(BTreeMap<ObstacleId, Obstacle>, u64)>,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("params", &self.params)
            .field("scene_version", &self.scene_version())
            .finish()
    }
}

impl World {
    /// An empty world (no geometry yet: all sky).
    pub fn new(params: WorldParams) -> Result<World, BakeError> {
        params.validate()?;
        let bp = params.bake_params();
        let grid = fit_grid(&TriangleSoup::new(), &bp)?;
        let limits = leaf_limits(&bp, &grid, params.ceiling_y);
        let mut empty = TriangleSoup::new();
        empty.label_set = params.labels.clone();
        let scene = crate::bake::bake_on(&empty, &bp, grid, params.ceiling_y, None)?;
        Ok(World {
            params,
            grid,
            limits,
            state: Mutex::new(State {
                chunks: BTreeMap::new(),
            }),
            current: RwLock::new((SharedScene::new(scene), 1)),
            obstacles: Mutex::new((BTreeMap::new(), 1)),
        })
    }

    /// The parameters the world was made with.
    pub fn params(&self) -> &WorldParams {
        &self.params
    }

    /// The current scene (an immutable snapshot: later updates do not change it).
    pub fn scene(&self) -> Arc<SharedScene> {
        self.current.read().0.clone()
    }

    /// The scene version: 1 for the empty world, +1 per chunk update or removal.
    pub fn scene_version(&self) -> u64 {
        self.current.read().1
    }

    /// (scene version, obstacle version): both 1 for a new world.
    pub fn versions(&self) -> (u64, u64) {
        (self.current.read().1, self.obstacles.lock().1)
    }

    /// The scene and its version, read together.
    pub fn versioned_scene(&self) -> (Arc<SharedScene>, u64) {
        self.current.read().clone()
    }

    /// A full bake of the world's current geometry (its chunks in id order) on its grid: what
    /// the live scene must equal leaf for leaf. Costs a whole bake; for checks and tools.
    pub fn full_bake(&self) -> Result<Scene, BakeError> {
        let cur = self.scene();
        let m = cur.scene.mesh();
        let soup = TriangleSoup {
            vertices: m.vertices.clone(),
            triangles: m.triangles.clone(),
            labels: m.labels.clone(),
            label_set: self.params.labels.clone(),
            geo: None,
        };
        crate::bake::bake_on(
            &soup,
            &self.params.bake_params(),
            self.grid,
            self.params.ceiling_y,
            None,
        )
    }

    /// Bytes the world holds: its current scene ([`crate::scene::SceneInfo::bytes_in_memory`])
    /// plus each chunk's solid cells (a Morton code, and a label unless the chunk has one),
    /// kept to rebuild nodes.
    pub fn bytes_in_memory(&self) -> usize {
        let cells: usize = self
            .state
            .lock()
            .chunks
            .values()
            .map(|c| c.cells.bytes())
            .sum();
        self.scene().scene.info().bytes_in_memory + cells
    }

    /// Chunk ids present, ascending.
    pub fn chunk_ids(&self) -> Vec<ChunkId> {
        self.state.lock().chunks.keys().copied().collect()
    }

    /// Adds or replaces chunk `id`. `mesh.labels` are ids into the world's labels, one per
    /// triangle, or empty for the default label; [`NO_LABEL`] also means the default label.
    /// Runs on the calling thread (milliseconds for a spatial-mapping chunk); planners keep the
    /// snapshot they started with.
    pub fn update_chunk(&self, id: ChunkId, mesh: SceneMesh) -> Result<UpdateReport, BakeError> {
        let t0 = Instant::now();
        let mesh = self.check_chunk(mesh)?;
        let cells = self.voxelize(&mesh);
        let mut st = self.state.lock();
        if !st.chunks.contains_key(&id) && st.chunks.len() >= MAX_CHUNKS {
            return Err(BakeError::Limit {
                what: "chunk count",
                value: st.chunks.len() as u64 + 1,
                max: MAX_CHUNKS as u64,
            });
        }
        let old = self.scene();
        let total: usize = old.scene.triangle_count()
            - st.chunks.get(&id).map_or(0, |c| c.mesh.triangles.len())
            + mesh.triangles.len();
        if total > crate::bake::soup::MAX_TRIANGLES {
            return Err(BakeError::Limit {
                what: "triangle count of the world",
                value: total as u64,
                max: crate::bake::soup::MAX_TRIANGLES as u64,
            });
        }
        let changed = changed_cells(st.chunks.get(&id).map(|c| &c.cells), Some(&cells));
        st.chunks.insert(
            id,
            Chunk {
                cells,
                mesh: Arc::new(mesh),
            },
        );
        let report = self.commit(&mut st, old, &changed, t0);
        Ok(report)
    }

    /// Removes chunk `id`; `None` if there is no such chunk.
    pub fn remove_chunk(&self, id: ChunkId) -> Option<UpdateReport> {
        let t0 = Instant::now();
        let mut st = self.state.lock();
        let old = self.scene();
        let previous = st.chunks.remove(&id)?;
        let changed = changed_cells(Some(&previous.cells), None);
        Some(self.commit(&mut st, old, &changed, t0))
    }

    /// Splices the octree for the `changed` cells (and their bounds), makes the mesh from the
    /// chunks' shared meshes and publishes the new scene.
    fn commit(
        &self,
        st: &mut State,
        old: Arc<SharedScene>,
        changed: &(Vec<u64>, Option<CellBox>),
        t0: Instant,
    ) -> UpdateReport {
        let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
        let mut phases = UpdatePhases {
            voxelize: ms(t0),
            ..UpdatePhases::default()
        };
        let t1 = Instant::now();
        let ctx = Context {
            limits: &self.limits,
            prio: self.params.labels.priorities(),
            clear_cells: self.params.clearance / self.grid.cell,
            actions: &self.params.actions,
        };
        let (octree, compat, stats) = match changed.1 {
            Some(d) => splice::splice(
                &old.scene,
                &ctx,
                &changed.0,
                d,
                st.chunks.values().map(|c| &c.cells),
            ),
            None => (
                old.scene.octree().clone(),
                old.scene.compat.clone(),
                SpliceStats::default(),
            ),
        };
        phases.splice = ms(t1);
        let t2 = Instant::now();
        // The mesh: the chunks' own meshes in chunk id order (a bake of the chunks
        // concatenated in that order has the same triangles), shared, not copied.
        let pieces: Vec<Arc<SceneMesh>> = st.chunks.values().map(|c| c.mesh.clone()).collect();
        phases.mesh = ms(t2);
        let t3 = Instant::now();
        let mut scene = Scene::from_parts(
            octree,
            self.params.labels.clone(),
            self.params.actions.clone(),
            compat,
            crate::bake::prior::PRIOR_SOURCE.to_string(),
            SceneMesh::default(),
            self.params.clearance,
        )
        .expect("the splice keeps one compatibility row per leaf");
        scene.mesh = MeshStore::pieces(pieces);
        // Debug builds check every invariant of the spliced octree, as the loader does.
        debug_assert!(
            crate::scene::octree::Octree::from_parts(
                scene.octree().clone().into_parts(),
                self.params.labels.len()
            )
            .is_ok(),
            "the splice broke an octree invariant"
        );
        let shared = SharedScene::new(scene);
        let version = {
            let mut cur = self.current.write();
            cur.1 += 1;
            cur.0 = shared;
            cur.1
        };
        // Timed with the rest: the old scene is freed here unless a planner still holds it.
        drop(old);
        phases.publish = ms(t3);
        UpdateReport {
            version,
            splice: stats,
            ms: ms(t0),
            phases,
        }
    }

    /// Validates a chunk and gives every triangle a label id.
    fn check_chunk(&self, mut mesh: SceneMesh) -> Result<SceneMesh, BakeError> {
        if mesh.triangles.len() > MAX_CHUNK_TRIANGLES {
            return Err(BakeError::Limit {
                what: "chunk triangle count",
                value: mesh.triangles.len() as u64,
                max: MAX_CHUNK_TRIANGLES as u64,
            });
        }
        if mesh.vertices.len() > MAX_CHUNK_VERTICES {
            return Err(BakeError::Limit {
                what: "chunk vertex count",
                value: mesh.vertices.len() as u64,
                max: MAX_CHUNK_VERTICES as u64,
            });
        }
        if mesh.labels.is_empty() {
            mesh.labels = vec![self.params.default_label; mesh.triangles.len()];
        }
        for l in &mut mesh.labels {
            if *l == NO_LABEL {
                *l = self.params.default_label;
            }
        }
        let soup = TriangleSoup {
            vertices: mesh.vertices,
            triangles: mesh.triangles,
            labels: mesh.labels,
            label_set: self.params.labels.clone(),
            geo: None,
        };
        soup.validate()?;
        Ok(SceneMesh {
            vertices: soup.vertices,
            triangles: soup.triangles,
            labels: soup.labels,
        })
    }

    /// The chunk's solid cells, exactly as a bake voxelizes its triangles.
    fn voxelize(&self, mesh: &SceneMesh) -> ChunkCells {
        let mut cells = Vec::new();
        for (t, &l) in mesh.triangles.iter().zip(&mesh.labels) {
            let tri = t.map(|v| mesh.vertices[v as usize]);
            self.grid.voxelize_triangle(tri, &mut |c| {
                cells.push((morton::encode(c[0], c[1], c[2]), l))
            });
        }
        let (codes, labels) = merge_cells(cells, self.params.labels.priorities());
        ChunkCells::new(codes, labels)
    }

    /// Adds or moves obstacle `id` (cheap: a map insert under a short lock; planners read the
    /// obstacles at their next request). Setting an obstacle to what it already is changes
    /// nothing, the obstacle version included: an engine that sets its tracked people every
    /// frame does not make its flown path look changed every frame.
    pub fn set_obstacle(&self, id: ObstacleId, obstacle: Obstacle) -> Result<(), BakeError> {
        obstacle
            .validate()
            .map_err(|e| BakeError::Invalid(format!("obstacle {id}: {e}")))?;
        let mut g = self.obstacles.lock();
        if !g.0.contains_key(&id) && g.0.len() >= MAX_OBSTACLES {
            return Err(BakeError::Limit {
                what: "obstacle count",
                value: g.0.len() as u64 + 1,
                max: MAX_OBSTACLES as u64,
            });
        }
        if g.0.insert(id, obstacle) != Some(obstacle) {
            g.1 += 1;
        }
        Ok(())
    }

    /// Removes obstacle `id`; `false` if there is none.
    pub fn remove_obstacle(&self, id: ObstacleId) -> bool {
        let mut g = self.obstacles.lock();
        let had = g.0.remove(&id).is_some();
        if had {
            g.1 += 1;
        }
        had
    }

    /// The obstacles now, in id order.
    pub fn obstacles(&self) -> Vec<Obstacle> {
        self.obstacles.lock().0.values().copied().collect()
    }
}

impl SceneSource for World {
    fn snapshot(&self) -> Snapshot {
        let (scene, sv) = self.versioned_scene();
        let (obstacles, ov) = {
            let g = self.obstacles.lock();
            (g.0.values().copied().collect(), g.1)
        };
        Snapshot {
            scene,
            obstacles: Arc::new(obstacles),
            version: (sv, ov),
        }
    }
}

#[cfg(test)]
mod tests;
