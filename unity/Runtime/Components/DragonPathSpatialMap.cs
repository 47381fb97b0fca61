using System;
using System.Collections.Generic;
using UnityEngine;

namespace DragonPath
{
    /// <summary>A live world fed by the headset's spatial map and the people around. Forward an
    /// ARMeshManager's changes to <see cref="OnMeshesChanged"/> (e.g. <c>meshManager.meshesChanged
    /// += e => map.OnMeshesChanged(e.added, e.updated, e.removed)</c>); meshes are read here and
    /// applied on a worker thread (<see cref="SpatialMapCore"/>). Plan on <see cref="World"/> with
    /// <c>new Planner(map.World)</c>.</summary>
    [DisallowMultipleComponent]
    [AddComponentMenu("DragonPath/Dragon Path Spatial Map")]
    [HelpURL(DragonPathDocs.SpatialMap)]
    public class DragonPathSpatialMap : MonoBehaviour
    {
        [Tooltip("Optional: the scene whose frame the world is in (its scene root places it in the real world). Empty: the world's frame is Unity world space.")]
        public DragonPathScene scene;
        [Tooltip("Centre of the region the world covers, metres, in the scene root's local space (Unity world space without a scene).")]
        public Vector3 regionCenter = new Vector3(0, 12, 0);
        [Tooltip("Size of the region the world covers, metres.")]
        public Vector3 regionSize = new Vector3(64, 32, 64);
        [Tooltip("Finest voxel edge, metres.")]
        public float minVoxel = 0.25f;
        [Tooltip("Largest free leaf edge, metres.")]
        public float maxLeaf = 4f;
        [Tooltip("Creature clearance radius, metres.")]
        public float clearance = 0.5f;
        [Tooltip("Label of the spatial mesh's triangles (built-in: 0 ground, 1 grass, 2 water, 3 tree, 4 building, 5 road, 6 rock).")]
        public int label = DragonPathWorld.LabelGround;
        [Tooltip("People to fly around: a capsule from each Transform's position (their feet) up by personHeight.")]
        public Transform[] people = new Transform[0];
        [Tooltip("Height of each person's capsule above their Transform's position, metres.")]
        public float personHeight = 1.8f;
        [Tooltip("Radius of each person's capsule, metres (the creature's clearance is added by the planner).")]
        public float personRadius = 0.3f;

        /// <summary>The engine-independent half (null if the world could not be made).</summary>
        public SpatialMapCore Core { get; private set; }
        public DragonPathWorld World { get { return Core != null ? Core.World : null; } }

        Vector3[] _bottoms = new Vector3[0], _tops = new Vector3[0];
        readonly SceneRegistration _identity = new SceneRegistration();

        /// <summary>Where the world's frame is in Unity world space: <see cref="scene"/>'s
        /// registration, or the identity. Every mesh vertex and person goes through it (read on
        /// the main thread when a mesh is submitted, applied to its vertices on the worker: a
        /// chunk keeps the scene position it had when it was submitted).</summary>
        public SceneRegistration Registration { get { return scene != null ? scene.Registration : _identity; } }
        string _lastError;

        void Awake()
        {
            DragonPathLog.ComponentAwake();
            try
            {
                var half = regionSize * 0.5f;
                var p = DragonPathWorld.DefaultParams(regionCenter - half, regionCenter + half);
                p.min_voxel_m = minVoxel;
                p.max_leaf_m = maxLeaf;
                p.clearance_m = clearance;
                p.ceiling_y_m = System.Math.Max(p.ceiling_y_m, p.bounds_max.y + 20f);
                p.default_label = (uint)label;
                Core = new SpatialMapCore(new DragonPathWorld(p), true);
                Core.OnChunkError = (id, e) => Debug.LogError("DragonPath: spatial mesh " + id + " refused: " + e.Message);
            }
            catch (Exception e)
            {
                // A refused parameter, or no plugin at all (DllNotFoundException): disabled, so
                // the director reports it instead of waiting for the world.
                Debug.LogError("DragonPath: cannot create the spatial map's world: " + e.Message);
                enabled = false;
            }
        }

        /// <summary>An ARMeshManager's meshesChanged lists (any may be null).</summary>
        public void OnMeshesChanged(List<MeshFilter> added, List<MeshFilter> updated, List<MeshFilter> removed)
        {
            if (Core == null) return;
            if (added != null) foreach (var mf in added) Submit(mf);
            if (updated != null) foreach (var mf in updated) Submit(mf);
            if (removed != null) foreach (var mf in removed) if (mf != null) Core.Remove(ChunkId(mf));
        }

        static ulong ChunkId(MeshFilter mf) { return (ulong)(uint)mf.GetInstanceID(); }

        void Submit(MeshFilter mf)
        {
            if (mf == null || mf.sharedMesh == null) return;
            // Unity's mesh and transform API works on the main thread only: copy the arrays and
            // read the two poses here; the worker transforms the vertices (thousands a chunk).
            var mesh = mf.sharedMesh;
            Core.Submit(ChunkId(mf), mesh.vertices, mf.transform.localToWorldMatrix, Registration.CaptureWorldToLocal(), mesh.triangles, null);
        }

        void Update()
        {
            DragonPathLog.ComponentUpdate();
            if (Core == null) return;
            if (_bottoms.Length < people.Length)
            {
                _bottoms = new Vector3[people.Length];
                _tops = new Vector3[people.Length];
            }
            int n = 0;
            var reg = Registration;
            foreach (var person in people)
            {
                if (person == null) continue;
                // Upright in the real world (Unity's up), then into the scene's frame.
                _bottoms[n] = reg.ToLocalPoint(person.position);
                _tops[n] = reg.ToLocalPoint(person.position + Vector3.up * personHeight);
                n++;
            }
            try
            {
                Core.SetCapsules(_bottoms, _tops, n, personRadius);
                _lastError = null;
            }
            catch (DragonPathException e)
            {
                // Said once, not every frame.
                if (_lastError != e.Message) Debug.LogError("DragonPath: people obstacles: " + e.Message);
                _lastError = e.Message;
            }
        }

        void OnDestroy()
        {
            if (Core != null) Core.Dispose();
            Core = null;
        }
    }
}
