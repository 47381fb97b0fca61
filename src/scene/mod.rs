//! Run-time scene data: the adaptive octree, labels, per-leaf action compatibility, the
//! labelled triangles for exact occlusion, and the `.dpscene` file format.
//!
//! A [`Scene`] is immutable once built and is `Send + Sync`: share it in an `Arc`.

pub mod error;
pub mod format;
pub mod geo;
pub mod labels;
pub mod morton;
pub mod obstacle;
pub mod occlusion;
pub mod octree;
pub mod query;
pub mod region;

pub use error::SceneError;
pub use geo::GeoFrame;
pub use labels::{LabelId, LabelSet};
pub use octree::{LeafId, LeafKind, Octree};

use glam::Vec3;
use parry3d::shape::TriMesh;
use std::sync::{Arc, OnceLock};

/// Labelled triangles of a scene (scene frame, metres).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneMesh {
    /// Vertex positions.
    pub vertices: Vec<Vec3>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
    /// Label id per triangle.
    pub labels: Vec<LabelId>,
}

/// A scene's triangles: one mesh (a bake, a file), or pieces shared with a live world (its
/// chunks, in chunk order) that are joined only if [`Scene::mesh`] is called; planners read
/// the pieces as they are, so an update does not copy the world's mesh.
pub(crate) struct MeshStore {
    pieces: Vec<Arc<SceneMesh>>,
    /// First global triangle index of each piece, and the total at the end.
    first_triangle: Vec<usize>,
    vertex_count: usize,
    joined: OnceLock<SceneMesh>,
}

impl MeshStore {
    /// One mesh.
    pub(crate) fn one(mesh: SceneMesh) -> MeshStore {
        MeshStore::pieces(vec![Arc::new(mesh)])
    }

    /// Pieces in order: piece k's triangles follow piece k − 1's, its vertex indices its own.
    pub(crate) fn pieces(pieces: Vec<Arc<SceneMesh>>) -> MeshStore {
        let mut first_triangle = Vec::with_capacity(pieces.len() + 1);
        let (mut t, mut v) = (0, 0);
        for p in &pieces {
            first_triangle.push(t);
            t += p.triangles.len();
            v += p.vertices.len();
        }
        first_triangle.push(t);
        MeshStore {
            pieces,
            first_triangle,
            vertex_count: v,
            joined: OnceLock::new(),
        }
    }

    /// The whole mesh (joined on first call when there are several pieces).
    pub(crate) fn get(&self) -> &SceneMesh {
        if self.pieces.len() == 1 {
            return &self.pieces[0];
        }
        self.joined.get_or_init(|| self.join(true))
    }

    /// The pieces joined into one new mesh, with the labels or without them (empty).
    pub(crate) fn join(&self, labels: bool) -> SceneMesh {
        let mut m = SceneMesh {
            vertices: Vec::with_capacity(self.vertex_count),
            triangles: Vec::with_capacity(self.triangle_count()),
            labels: Vec::with_capacity(if labels { self.triangle_count() } else { 0 }),
        };
        for p in &self.pieces {
            let base = m.vertices.len() as u32;
            m.vertices.extend_from_slice(&p.vertices);
            m.triangles
                .extend(p.triangles.iter().map(|t| t.map(|i| i + base)));
            if labels {
                m.labels.extend_from_slice(&p.labels);
            }
        }
        m
    }

    /// Triangles in all pieces.
    pub(crate) fn triangle_count(&self) -> usize {
        self.first_triangle.last().copied().unwrap_or(0)
    }

    /// Vertices in all pieces.
    pub(crate) fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// The pieces in order.
    pub(crate) fn parts(&self) -> &[Arc<SceneMesh>] {
        &self.pieces
    }

    /// Corners of triangle `t` (global index, `< triangle_count()`). `piece` is a cursor: the
    /// piece of the previous call, so that calls in increasing order cost no search.
    #[inline]
    pub(crate) fn triangle(&self, t: usize, piece: &mut usize) -> [Vec3; 3] {
        let k = *piece;
        if k + 1 >= self.first_triangle.len()
            || t < self.first_triangle[k]
            || t >= self.first_triangle[k + 1]
        {
            *piece = self.first_triangle.partition_point(|&f| f <= t) - 1;
        }
        let p = &self.pieces[*piece];
        p.triangles[t - self.first_triangle[*piece]].map(|i| p.vertices[i as usize])
    }

    /// Calls `f` with every triangle's global index and corners, in order.
    pub(crate) fn for_each_triangle(&self, mut f: impl FnMut(usize, [Vec3; 3])) {
        let mut t = 0;
        for p in &self.pieces {
            for tri in &p.triangles {
                f(t, tri.map(|i| p.vertices[i as usize]));
                t += 1;
            }
        }
    }
}

/// Longest provenance string of a scene's compatibility, bytes.
pub const MAX_SOURCE_LEN: usize = 1024;

/// A baked scene.
pub struct Scene {
    pub(crate) octree: Octree,
    pub(crate) labels: LabelSet,
    pub(crate) actions: Vec<String>,
    /// Compatibility per leaf and action, leaf-major, quantised to `value / 255`.
    pub(crate) compat: Vec<u8>,
    pub(crate) compat_source: String,
    pub(crate) mesh: MeshStore,
    pub(crate) clearance: f32,
    /// Where the scene is on Earth, if its source said (an OSM import, `--origin`).
    pub(crate) geo: Option<GeoFrame>,
    /// parry3d BVH over `mesh`, built on first exact query (`None` for an empty mesh).
    pub(crate) bvh: OnceLock<Option<TriMesh>>,
    /// [`Scene::info`], computed on first use (a scan of every leaf); reset by
    /// [`Scene::set_compatibility`], the only change a built scene allows.
    pub(crate) info: OnceLock<SceneInfo>,
    /// Stored by region at this level (file version 3), or as one block (`None`).
    pub(crate) region_level: Option<u32>,
    /// Leaves standing for regions a streaming scene has not loaded: solid, unlabelled, with
    /// no neighbours, so nothing plans through them (sorted; empty for a whole scene).
    pub(crate) unknown: Vec<LeafId>,
}

impl PartialEq for Scene {
    fn eq(&self, o: &Self) -> bool {
        self.octree == o.octree
            && self.labels == o.labels
            && self.actions == o.actions
            && self.compat == o.compat
            && self.compat_source == o.compat_source
            && self.mesh() == o.mesh()
            && self.clearance.to_bits() == o.clearance.to_bits()
            && self.geo == o.geo
    }
}

impl std::fmt::Debug for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scene")
            .field("leaves", &self.octree.leaf_count())
            .field("min_voxel", &self.octree.min_voxel())
            .field("triangles", &self.mesh.triangle_count())
            .field("actions", &self.actions)
            .finish()
    }
}

/// Counts describing a scene, as `dragonpath info` prints them.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct SceneInfo {
    /// All leaves.
    pub leaves: usize,
    /// Leaves containing geometry.
    pub solid: usize,
    /// Free leaves (surface leaves included).
    pub free: usize,
    /// Free leaves resting on geometry.
    pub surface: usize,
    /// Free leaves the creature may occupy (open to the sky, clear of geometry).
    pub flyable: usize,
    /// Edge of the finest voxel, metres.
    pub min_voxel: f32,
    /// Edge of the largest leaf, metres.
    pub max_leaf: f32,
    /// Root cube min corner, metres.
    pub bounds_min: [f32; 3],
    /// Root cube max corner, metres.
    pub bounds_max: [f32; 3],
    /// Creature clearance radius used at bake, metres.
    pub clearance: f32,
    /// Triangles kept for exact occlusion.
    pub triangles: usize,
    /// Directed face adjacencies.
    pub adjacency: usize,
    /// Bytes of leaf data, adjacency and compatibility in memory.
    pub leaf_bytes: usize,
    /// `leaf_bytes / leaves`.
    pub bytes_per_leaf: f64,
    /// Bytes in memory including triangles.
    pub bytes_in_memory: usize,
    /// Labels present on solid or surface leaves, with leaf counts.
    pub labels: Vec<(String, usize)>,
    /// Actions with compatibility.
    pub actions: Vec<String>,
    /// Where the compatibility values came from.
    pub compat_source: String,
    /// Where the scene is on Earth (WGS84 origin; x east, y up, z south), if known.
    pub geo: Option<GeoFrame>,
}

impl Scene {
    /// Assembles a scene from parts, checking that their sizes agree.
    pub fn from_parts(
        octree: Octree,
        labels: LabelSet,
        actions: Vec<String>,
        compat: Vec<u8>,
        compat_source: String,
        mesh: SceneMesh,
        clearance: f32,
    ) -> Result<Scene, SceneError> {
        if compat.len() != octree.leaf_count() * actions.len() {
            return Err(SceneError::Invalid(format!(
                "compatibility has {} values for {} leaves × {} actions",
                compat.len(),
                octree.leaf_count(),
                actions.len()
            )));
        }
        if mesh.labels.len() != mesh.triangles.len() {
            return Err(SceneError::Invalid(
                "one label per triangle required".into(),
            ));
        }
        Ok(Scene {
            octree,
            labels,
            actions,
            compat,
            compat_source,
            mesh: MeshStore::one(mesh),
            clearance,
            geo: None,
            bvh: OnceLock::new(),
            info: OnceLock::new(),
            region_level: None,
            unknown: Vec::new(),
        })
    }

    /// Where the scene is on Earth: the WGS84 point at scene (0, 0, 0), with the scene's x east,
    /// y up, z south (see [`geo`]). `None` for scenes not made from geographic data.
    pub fn geo(&self) -> Option<GeoFrame> {
        self.geo
    }

    /// Records (or clears) where the scene is on Earth.
    pub fn set_geo(&mut self, geo: Option<GeoFrame>) {
        self.geo = geo;
        self.info = OnceLock::new();
    }
    /// The octree.
    pub fn octree(&self) -> &Octree {
        &self.octree
    }
    /// The label set.
    pub fn labels(&self) -> &LabelSet {
        &self.labels
    }
    /// Action names, in compatibility order.
    pub fn actions(&self) -> &[String] {
        &self.actions
    }
    /// Index of an action by name (case-insensitive).
    pub fn action_index(&self, name: &str) -> Option<usize> {
        self.actions
            .iter()
            .position(|a| a.eq_ignore_ascii_case(name))
    }
    /// Compatibility `Z_a(v)` in `[0, 1]` of leaf `id` for action index `a` (paper eq. 3).
    #[inline]
    pub fn compatibility(&self, id: LeafId, a: usize) -> f32 {
        f32::from(self.compat[id as usize * self.actions.len() + a]) / 255.0
    }
    /// Where the compatibility values came from (model name + hash, or a prior).
    pub fn compat_source(&self) -> &str {
        &self.compat_source
    }
    /// The labelled triangles. A live world's snapshot joins its chunks' meshes on the first
    /// call (planning reads the pieces; saving, rendering a location image and the untiled
    /// depth map join them).
    pub fn mesh(&self) -> &SceneMesh {
        self.mesh.get()
    }
    /// Number of triangles (without joining a live snapshot's pieces).
    pub fn triangle_count(&self) -> usize {
        self.mesh.triangle_count()
    }
    /// Creature clearance radius the scene was baked with, metres.
    pub fn clearance(&self) -> f32 {
        self.clearance
    }
    /// Replaces the compatibility values (e.g. from a predictor), `n_leaves × n_actions`
    /// values in `[0, 1]`, leaf-major.
    pub fn set_compatibility(
        &mut self,
        actions: Vec<String>,
        values: &[f32],
        source: String,
    ) -> Result<(), SceneError> {
        if actions.len() > labels::MAX_ACTIONS {
            return Err(SceneError::Limit {
                what: "actions",
                value: actions.len() as u64,
                max: labels::MAX_ACTIONS as u64,
            });
        }
        for (i, a) in actions.iter().enumerate() {
            labels::check_name(a).map_err(|e| SceneError::Invalid(format!("action {i}: {e}")))?;
            if actions[..i].iter().any(|b| b.eq_ignore_ascii_case(a)) {
                return Err(SceneError::Invalid(format!("action {a:?} given twice")));
            }
        }
        if source.len() > MAX_SOURCE_LEN {
            return Err(SceneError::Invalid(format!(
                "compatibility source of {} bytes, at most {MAX_SOURCE_LEN}",
                source.len()
            )));
        }
        if values.len() != self.octree.leaf_count() * actions.len() {
            return Err(SceneError::Invalid(format!(
                "{} compatibility values for {} leaves × {} actions",
                values.len(),
                self.octree.leaf_count(),
                actions.len()
            )));
        }
        if let Some(v) = values.iter().find(|v| !(0.0..=1.0).contains(*v)) {
            return Err(SceneError::Invalid(format!(
                "compatibility {v} outside [0, 1]"
            )));
        }
        self.compat = values.iter().map(|v| (v * 255.0).round() as u8).collect();
        self.actions = actions;
        self.compat_source = source;
        self.info = OnceLock::new();
        Ok(())
    }

    /// A copy of this scene with other compatibility values (see [`Scene::set_compatibility`]);
    /// the original, which planners may be using, is untouched.
    pub fn with_compatibility(
        &self,
        actions: Vec<String>,
        values: &[f32],
        source: String,
    ) -> Result<Scene, SceneError> {
        let mut s = Scene::from_parts(
            self.octree.clone(),
            self.labels.clone(),
            Vec::new(),
            Vec::new(),
            String::new(),
            SceneMesh::default(),
            self.clearance,
        )?;
        s.mesh = MeshStore::pieces(self.mesh.parts().to_vec());
        // New compatibility does not move the scene on Earth, nor change how it is stored.
        s.geo = self.geo;
        s.region_level = self.region_level;
        s.unknown = self.unknown.clone();
        s.set_compatibility(actions, values, source)?;
        Ok(s)
    }

    /// A copy of this scene with another geo frame (or none); the original, which planners
    /// may be using, is untouched. The mesh is shared, not copied.
    pub fn with_geo(&self, geo: Option<GeoFrame>) -> Scene {
        Scene {
            octree: self.octree.clone(),
            labels: self.labels.clone(),
            actions: self.actions.clone(),
            compat: self.compat.clone(),
            compat_source: self.compat_source.clone(),
            mesh: MeshStore::pieces(self.mesh.parts().to_vec()),
            clearance: self.clearance,
            geo,
            bvh: OnceLock::new(),
            info: OnceLock::new(),
            region_level: self.region_level,
            unknown: self.unknown.clone(),
        }
    }

    /// The region level the scene is stored by (file version 3, [`region`]): regions are
    /// cubes of `2^level` finest cells. `None`: stored as one block (versions 1 and 2).
    pub fn region_level(&self) -> Option<u32> {
        self.region_level
    }

    /// Stores the scene by regions of about `size_m` metres ([`region::level_for_size`]) from
    /// now on, or as one block (`None`). What is in it does not change.
    pub fn set_region_size(&mut self, size_m: Option<f32>) {
        self.region_level =
            size_m.map(|s| region::level_for_size(s, self.octree.cell, self.octree.depth));
    }

    /// Leaves that stand for regions a streaming scene has not loaded (empty for a scene
    /// loaded whole): solid, with no neighbours, never planned through.
    pub fn unknown_leaves(&self) -> &[LeafId] {
        &self.unknown
    }

    /// Summary counts.
    pub fn info(&self) -> SceneInfo {
        self.info_ref().clone()
    }

    /// [`Scene::info`] without the copy: computed once per scene, then cached.
    pub fn info_ref(&self) -> &SceneInfo {
        self.info.get_or_init(|| self.compute_info())
    }

    fn compute_info(&self) -> SceneInfo {
        let o = &self.octree;
        let n = o.leaf_count();
        let (mut solid, mut surface, mut flyable) = (0, 0, 0);
        let mut max_level = 0;
        let mut per_label = vec![0usize; self.labels.len()];
        for i in 0..n as LeafId {
            max_level = max_level.max(o.leaf_level(i));
            match o.leaf_kind(i) {
                LeafKind::Solid => solid += 1,
                LeafKind::Surface => surface += 1,
                LeafKind::Free => {}
            }
            if o.is_flyable(i) {
                flyable += 1;
            }
            if let Some(c) = o.leaf_label(i).and_then(|l| per_label.get_mut(l as usize)) {
                *c += 1;
            }
        }
        let leaf_bytes = o.bytes_in_memory() + self.compat.len();
        let mesh_bytes = self.mesh.vertex_count() * 12 + self.mesh.triangle_count() * 13;
        let (lo, hi) = o.root_bounds();
        SceneInfo {
            leaves: n,
            solid,
            free: n - solid,
            surface,
            flyable,
            min_voxel: o.min_voxel(),
            max_leaf: o.min_voxel() * (1u32 << max_level) as f32,
            bounds_min: lo.to_array(),
            bounds_max: hi.to_array(),
            clearance: self.clearance,
            triangles: self.mesh.triangle_count(),
            adjacency: o.adjacency_len(),
            leaf_bytes,
            bytes_per_leaf: leaf_bytes as f64 / n.max(1) as f64,
            bytes_in_memory: leaf_bytes + mesh_bytes,
            labels: per_label
                .iter()
                .enumerate()
                .filter(|(_, c)| **c > 0)
                .map(|(i, c)| (self.labels.names()[i].clone(), *c))
                .collect(),
            actions: self.actions.clone(),
            compat_source: self.compat_source.clone(),
            geo: self.geo,
        }
    }
}

/// Axis-aligned box helper: squared distance from a point to a box (0 inside).
#[inline]
#[cfg_attr(not(feature = "bake"), allow(dead_code))]
pub(crate) fn point_box_dist2(p: Vec3, min: Vec3, max: Vec3) -> f32 {
    let d = (min - p).max(Vec3::ZERO).max(p - max);
    d.length_squared()
}
