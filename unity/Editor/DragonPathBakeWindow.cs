// Editor bake: collects the MeshFilters and Terrains under each DragonPathLabel (on its object and
// its children, down to a child with a label of its own), bakes them natively with a cancellable
// progress bar, and writes the .dpscene into StreamingAssets. The labelled objects are found once
// and again when the hierarchy changes, not on every repaint (FindObjectsOfType walks every
// object of the open scenes).
using System;
using System.Collections.Generic;
using System.IO;
using System.Runtime.InteropServices;
using DragonPath.Native;
using UnityEditor;
using UnityEngine;

namespace DragonPath.Editor
{
    public class DragonPathBakeWindow : EditorWindow
    {
        string _fileName = "scene.dpscene";
        float _minVoxel = 2f, _maxLeaf = 32f, _clearance = 1f;

        /// <summary>What a bake would read: each mesh or terrain with the label that applies to it.</summary>
        struct Source
        {
            public DragonPathLabel label;
            public MeshFilter mesh;
            public Terrain terrain;
        }

        Source[] _sources; // null: find again
        int _labelCount;

        [MenuItem("Window/DragonPath/Bake Scene")]
        static void Open() { GetWindow<DragonPathBakeWindow>("DragonPath Bake"); }

        void OnEnable() { EditorApplication.hierarchyChanged += OnHierarchyChanged; }

        void OnDisable() { EditorApplication.hierarchyChanged -= OnHierarchyChanged; }

        void OnHierarchyChanged()
        {
            // Objects or labels added, removed, re-parented: find them again on the next repaint.
            _sources = null;
            Repaint();
        }

        void OnGUI()
        {
            _fileName = EditorGUILayout.TextField("File in StreamingAssets", _fileName);
            _minVoxel = EditorGUILayout.FloatField("Min voxel (m)", _minVoxel);
            _maxLeaf = EditorGUILayout.FloatField("Max leaf (m)", _maxLeaf);
            _clearance = EditorGUILayout.FloatField("Creature clearance (m)", _clearance);
            if (_sources == null) _sources = Collect(out _labelCount);
            int terrains = 0;
            foreach (var s in _sources) if (s.terrain != null) terrains++;
            EditorGUILayout.LabelField("Labelled objects", _labelCount.ToString());
            EditorGUILayout.LabelField("Meshes / terrains", (_sources.Length - terrains) + " / " + terrains);
            if (GUILayout.Button("Bake"))
            {
                // Found again: a mesh edited without a hierarchy change (a new sharedMesh) counts.
                _sources = Collect(out _labelCount);
                Bake(_sources);
            }
        }

        /// <summary>Each labelled object's meshes and terrains, its children's included; a child
        /// with a label of its own is that label's (the nearest label up the hierarchy wins), so
        /// nothing is baked twice.</summary>
        static Source[] Collect(out int labelCount)
        {
            var labels = FindObjectsOfType<DragonPathLabel>();
            labelCount = labels.Length;
            var sources = new List<Source>();
            foreach (var l in labels)
            {
                foreach (var t in l.GetComponentsInChildren<Terrain>())
                    if (t.GetComponentInParent<DragonPathLabel>() == l) sources.Add(new Source { label = l, terrain = t });
                foreach (var mf in l.GetComponentsInChildren<MeshFilter>())
                    // A terrain's object is baked as the terrain (as before), not also as a mesh.
                    if (mf.GetComponentInParent<DragonPathLabel>() == l && mf.sharedMesh != null && mf.GetComponent<Terrain>() == null)
                        sources.Add(new Source { label = l, mesh = mf });
            }
            return sources.ToArray();
        }

        // Called by the native bake on this (the calling) thread; static and marked, as every
        // delegate the package hands to native code.
        [AOT.MonoPInvokeCallback(typeof(BakeNative.DpProgressCallback))]
        static uint OnProgress(IntPtr userdata, float f)
        {
            return EditorUtility.DisplayCancelableProgressBar("DragonPath", "Baking octree", f) ? 0u : 1u;
        }

        /// <summary>A Terrain's heightmap as triangles (every `step` samples).</summary>
        static void AddTerrain(Terrain t, string label, List<float> positions, List<uint> indices, List<uint> triLabels, List<string> names)
        {
            int li = names.IndexOf(label);
            if (li < 0) { names.Add(label); li = names.Count - 1; }
            var data = t.terrainData;
            int res = data.heightmapResolution;
            int step = Math.Max(1, res / 256);
            int n = (res - 1) / step + 1;
            uint baseIndex = (uint)(positions.Count / 3);
            var size = data.size;
            var origin = t.transform.position;
            for (int j = 0; j < n; j++)
                for (int i = 0; i < n; i++)
                {
                    float u = (float)(i * step) / (res - 1), v = (float)(j * step) / (res - 1);
                    var p = Frame.ToNative(origin + new Vector3(u * size.x, data.GetInterpolatedHeight(u, v), v * size.z));
                    positions.Add(p.x); positions.Add(p.y); positions.Add(p.z);
                }
            for (int j = 0; j + 1 < n; j++)
                for (int i = 0; i + 1 < n; i++)
                {
                    uint a = baseIndex + (uint)(j * n + i), b = a + 1, c = a + (uint)n, d = c + 1;
                    indices.Add(a); indices.Add(c); indices.Add(b); triLabels.Add((uint)li);
                    indices.Add(b); indices.Add(c); indices.Add(d); triLabels.Add((uint)li);
                }
        }

        void Bake(Source[] sources)
        {
            var positions = new List<float>();
            var indices = new List<uint>();
            var triLabels = new List<uint>();
            var names = new List<string>();
            foreach (var s in sources)
            {
                if (s.label == null) continue; // destroyed since collected
                if (s.terrain != null)
                {
                    AddTerrain(s.terrain, s.label.label, positions, indices, triLabels, names);
                    continue;
                }
                var mf = s.mesh;
                if (mf == null || mf.sharedMesh == null) continue;
                int li = names.IndexOf(s.label.label);
                if (li < 0) { names.Add(s.label.label); li = names.Count - 1; }
                var m = mf.sharedMesh;
                uint baseIndex = (uint)(positions.Count / 3);
                // The mesh's own transform: a child's vertices are in its space, not the label's.
                var t = mf.transform;
                foreach (var v in m.vertices)
                {
                    var p = Frame.ToNative(t.TransformPoint(v));
                    positions.Add(p.x); positions.Add(p.y); positions.Add(p.z);
                }
                var tris = m.triangles;
                // Mirroring z flips winding; the bake does not care about winding.
                for (int i = 0; i < tris.Length; i += 3)
                {
                    indices.Add(baseIndex + (uint)tris[i]);
                    indices.Add(baseIndex + (uint)tris[i + 1]);
                    indices.Add(baseIndex + (uint)tris[i + 2]);
                    triLabels.Add((uint)li);
                }
            }
            var pos = GCHandle.Alloc(positions.ToArray(), GCHandleType.Pinned);
            var idx = GCHandle.Alloc(indices.ToArray(), GCHandleType.Pinned);
            var lab = GCHandle.Alloc(triLabels.ToArray(), GCHandleType.Pinned);
            var namePtrs = new IntPtr[names.Count];
            for (int i = 0; i < names.Count; i++) namePtrs[i] = Marshal.StringToCoTaskMemUTF8(names[i]);
            var np = GCHandle.Alloc(namePtrs, GCHandleType.Pinned);
            // Kept alive across the native call (and past it, below).
            BakeNative.DpProgressCallback cb = OnProgress;
            try
            {
                var mesh = new DpBakeMesh
                {
                    struct_size = (uint)Marshal.SizeOf(typeof(DpBakeMesh)),
                    positions = pos.AddrOfPinnedObject(),
                    vertex_count = (uint)(positions.Count / 3),
                    indices = idx.AddrOfPinnedObject(),
                    triangle_count = (uint)triLabels.Count,
                    triangle_labels = lab.AddrOfPinnedObject(),
                    label_names = np.AddrOfPinnedObject(),
                    label_count = (uint)names.Count,
                };
                DpBakeParams p;
                Dp.Check(BakeNative.dp_bake_params_default(out p));
                p.min_voxel_m = _minVoxel;
                p.max_leaf_m = _maxLeaf;
                p.clearance_m = _clearance;
                SceneHandle scene;
                Dp.Check(BakeNative.dp_scene_bake(ref mesh, ref p, cb, IntPtr.Zero, out scene));
                using (scene)
                {
                    Directory.CreateDirectory(Application.streamingAssetsPath);
                    var path = Path.Combine(Application.streamingAssetsPath, _fileName);
                    Dp.Check(NativeMethods.dp_scene_save(scene, Dp.Utf8Z(path)));
                    Debug.Log("DragonPath: baked " + path);
                }
                AssetDatabase.Refresh();
            }
            catch (DragonPathException e)
            {
                Debug.LogError("DragonPath bake failed: " + e.Message);
            }
            finally
            {
                EditorUtility.ClearProgressBar();
                pos.Free(); idx.Free(); lab.Free(); np.Free();
                foreach (var n in namePtrs) Marshal.FreeCoTaskMem(n);
                GC.KeepAlive(cb);
            }
        }
    }
}
