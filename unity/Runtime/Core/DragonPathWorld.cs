// A live world over dp_world_*: the headset's spatial map as mesh chunks and moving obstacles,
// updated while planners run. Inputs are in Unity's frame and go through Frame (the package's
// one handedness conversion); the per-frame calls (obstacles, queries) allocate nothing.
using System;
using System.Runtime.InteropServices;
using DragonPath.Native;
using UnityEngine;

namespace DragonPath
{
    /// <summary>A live world: mesh chunks and obstacles, thread-safe. Chunk updates rebuild the
    /// octree nodes they touch on the calling thread (milliseconds): call them off the render
    /// thread. Obstacles and queries cost microseconds: call them every frame.</summary>
    public sealed class DragonPathWorld : IDisposable
    {
        /// <summary>Built-in label indices for <see cref="UpdateChunk(ulong, Vector3[], int[], byte[])"/>.</summary>
        public const byte LabelGround = 0, LabelGrass = 1, LabelWater = 2, LabelTree = 3, LabelBuilding = 4, LabelRoad = 5, LabelRock = 6;
        /// <summary>The world's default label (<c>DpWorldParams.default_label</c>).</summary>
        public const byte LabelDefault = 255;

        static readonly uint ObstacleSize = (uint)Marshal.SizeOf(typeof(DpObstacle));

        public WorldHandle Handle { get; private set; }

        // Chunk positions converted to the native frame, reused across updates (grown only).
        readonly object _chunkLock = new object();
        float[] _positions = new float[0];

        /// <summary>The native defaults (a 64 × 32 × 64 m region around the origin, 0.25 m voxels).</summary>
        public static DpWorldParams DefaultParams()
        {
            DpWorldParams p;
            try
            {
                Dp.Check(NativeMethods.dp_world_params_default(out p));
            }
            catch (EntryPointNotFoundException)
            {
                throw WithoutLive();
            }
            return p;
        }

        static DragonPathException WithoutLive()
        {
            return new DragonPathException(DpStatus.ErrUnavailable,
                "this dragonpath native library was built without live worlds: build it with `--no-default-features --features live` " +
                "(a headset) or the default features");
        }

        /// <summary>The defaults with the region between two opposite corners given in Unity's frame.</summary>
        public static DpWorldParams DefaultParams(Vector3 corner, Vector3 oppositeCorner)
        {
            var p = DefaultParams();
            DpVec3 a = Frame.ToNative(corner), b = Frame.ToNative(oppositeCorner);
            p.bounds_min.x = Math.Min(a.x, b.x); p.bounds_min.y = Math.Min(a.y, b.y); p.bounds_min.z = Math.Min(a.z, b.z);
            p.bounds_max.x = Math.Max(a.x, b.x); p.bounds_max.y = Math.Max(a.y, b.y); p.bounds_max.z = Math.Max(a.z, b.z);
            return p;
        }

        /// <summary>An empty world (all sky) with the native defaults.</summary>
        public DragonPathWorld() : this(DefaultParams()) { }

        /// <summary>An empty world with <paramref name="p"/> (e.g. <see cref="DefaultParams(Vector3, Vector3)"/> changed).</summary>
        public DragonPathWorld(DpWorldParams p)
        {
            Dp.EnsureAbi();
            p.struct_size = (uint)Marshal.SizeOf(typeof(DpWorldParams));
            WorldHandle h;
            try
            {
                Dp.Check(NativeMethods.dp_world_create(ref p, out h));
            }
            catch (EntryPointNotFoundException)
            {
                throw WithoutLive();
            }
            Handle = h;
        }

        /// <summary>Adds or replaces chunk <paramref name="id"/> (e.g. a spatial surface's id):
        /// <paramref name="vertices"/> in Unity world space (metres), <paramref name="triangles"/>
        /// as a Unity mesh's (3 vertex indices each), <paramref name="labels"/> one per triangle or
        /// null for the world's default. The indices are passed as they are, exactly like the
        /// bake does: mirroring z flips the winding, and neither the bake nor the world depends
        /// on winding. Throws <see cref="DragonPathException"/> naming a bad vertex, index or label.</summary>
        public DpUpdateInfo UpdateChunk(ulong id, Vector3[] vertices, int[] triangles, byte[] labels)
        {
            if (vertices == null) throw new ArgumentNullException("vertices");
            if (triangles == null) throw new ArgumentNullException("triangles");
            return UpdateChunk(id, vertices, vertices.Length, triangles, triangles.Length, labels);
        }

        /// <summary>As <see cref="UpdateChunk(ulong, Vector3[], int[], byte[])"/> with the first
        /// <paramref name="vertexCount"/> vertices and <paramref name="indexCount"/> indices of
        /// reused buffers; <paramref name="labels"/> then holds at least indexCount / 3 labels.</summary>
        public DpUpdateInfo UpdateChunk(ulong id, Vector3[] vertices, int vertexCount, int[] triangles, int indexCount, byte[] labels)
        {
            if (vertices == null) throw new ArgumentNullException("vertices");
            if (triangles == null) throw new ArgumentNullException("triangles");
            if (vertexCount < 0 || vertexCount > vertices.Length)
                throw new ArgumentOutOfRangeException("vertexCount", "chunk " + id + ": " + vertexCount + " vertices of " + vertices.Length);
            if (indexCount < 0 || indexCount > triangles.Length || indexCount % 3 != 0)
                throw new ArgumentException("chunk " + id + ": " + indexCount + " triangle indices (of " + triangles.Length + ") are not whole triangles", "indexCount");
            int triangleCount = indexCount / 3;
            if (labels != null && labels.Length < triangleCount)
                throw new ArgumentException("chunk " + id + ": " + labels.Length + " labels for " + triangleCount + " triangles", "labels");
            lock (_chunkLock)
            {
                if (_positions.Length < 3 * vertexCount) _positions = new float[3 * vertexCount];
                for (int i = 0; i < vertexCount; i++)
                {
                    var p = Frame.ToNative(vertices[i]);
                    _positions[3 * i] = p.x;
                    _positions[3 * i + 1] = p.y;
                    _positions[3 * i + 2] = p.z;
                }
                DpUpdateInfo info;
                Dp.Check(NativeMethods.dp_world_update_chunk(Handle, id, _positions, (uint)vertexCount, triangles, (uint)triangleCount, labels, out info));
                return info;
            }
        }

        /// <summary>Removes chunk <paramref name="id"/> (throws if the world has none).</summary>
        public DpUpdateInfo RemoveChunk(ulong id)
        {
            DpUpdateInfo info;
            Dp.Check(NativeMethods.dp_world_remove_chunk(Handle, id, out info));
            return info;
        }

        /// <summary>Adds or moves obstacle <paramref name="id"/>: a ball (Unity frame, metres). No managed allocation.</summary>
        public void SetSphere(ulong id, Vector3 center, float radius)
        {
            var o = default(DpObstacle);
            o.kind = (uint)DpObstacleKind.Sphere;
            o.a = Frame.ToNative(center);
            o.radius_m = radius;
            Set(id, ref o);
        }

        /// <summary>Adds or moves obstacle <paramref name="id"/>: a capsule from <paramref name="a"/>
        /// to <paramref name="b"/> (a standing person: feet to head). No managed allocation.</summary>
        public void SetCapsule(ulong id, Vector3 a, Vector3 b, float radius)
        {
            var o = default(DpObstacle);
            o.kind = (uint)DpObstacleKind.Capsule;
            o.a = Frame.ToNative(a);
            o.b = Frame.ToNative(b);
            o.radius_m = radius;
            Set(id, ref o);
        }

        /// <summary>Adds or moves obstacle <paramref name="id"/>: a box with its centre, half
        /// extents along its own axes and rotation (a Transform's position, lossyScale / 2 of a
        /// unit cube, rotation). No managed allocation.</summary>
        public void SetBox(ulong id, Vector3 center, Vector3 halfExtents, Quaternion rotation)
        {
            var o = default(DpObstacle);
            o.kind = (uint)DpObstacleKind.Box;
            o.a = Frame.ToNative(center);
            // Half extents are lengths along the box's axes: the mirror maps those axes onto the
            // native ones through the converted rotation, so they stay as they are.
            o.b.x = halfExtents.x; o.b.y = halfExtents.y; o.b.z = halfExtents.z;
            o.rotation = Frame.ToNative(rotation);
            Set(id, ref o);
        }

        void Set(ulong id, ref DpObstacle o)
        {
            o.struct_size = ObstacleSize;
            Dp.Check(NativeMethods.dp_world_set_obstacle(Handle, id, ref o));
        }

        /// <summary>Removes obstacle <paramref name="id"/> (throws if there is none).</summary>
        public void RemoveObstacle(ulong id) { Dp.Check(NativeMethods.dp_world_remove_obstacle(Handle, id)); }

        /// <summary>What point <paramref name="p"/> (Unity frame) is now, obstacles included; the
        /// distance to solid geometry is searched up to <paramref name="clearanceCap"/> metres (0: not
        /// searched, the cheapest, as <see cref="SceneData.QueryPoint"/>). No managed allocation.</summary>
        public DpPointInfo QueryPoint(Vector3 p, float clearanceCap = 0f)
        {
            DpPointInfo i;
            Dp.Check(NativeMethods.dp_world_query_point(Handle, Frame.ToNative(p), clearanceCap, out i));
            return i;
        }

        /// <summary><see cref="QueryPoint(Vector3, float)"/> of a point in the scene frame, e.g. a
        /// Unity world point through <see cref="SceneRegistration.ToScene(Vector3)"/>. No managed allocation.</summary>
        public DpPointInfo QueryPoint(DpVec3 scenePoint, float clearanceCap = 0f)
        {
            DpPointInfo i;
            Dp.Check(NativeMethods.dp_world_query_point(Handle, scenePoint, clearanceCap, out i));
            return i;
        }

        /// <summary>The world's scene now: an immutable snapshot (dispose it) that later updates do not change.</summary>
        public SceneData Snapshot()
        {
            SceneHandle h;
            Dp.Check(NativeMethods.dp_world_scene(Handle, out h));
            return new SceneData(h);
        }

        /// <summary>The scene version (+1 per chunk update) and the obstacle version (+1 per
        /// obstacle change); check running plans (<see cref="Planner.CheckResult"/>) when either changes.</summary>
        public void GetVersions(out ulong sceneVersion, out ulong obstacleVersion)
        {
            Dp.Check(NativeMethods.dp_world_versions(Handle, out sceneVersion, out obstacleVersion));
        }

        public ulong SceneVersion { get { ulong s, o; GetVersions(out s, out o); return s; } }
        public ulong ObstacleVersion { get { ulong s, o; GetVersions(out s, out o); return o; } }

        public void Dispose() { Handle.Dispose(); }
    }
}
