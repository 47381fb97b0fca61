// The engine-independent half of DragonPathSpatialMap: spatial-map chunks go to a live world on a
// worker thread (a chunk update takes milliseconds: never on the render thread), the latest
// mesh of a chunk winning over older ones still queued, its vertices transformed there too (the
// main thread only copies them out of the mesh and reads two poses); people become capsule
// obstacles every frame without managed allocation.
using System;
using System.Collections.Generic;
using System.Threading;
using UnityEngine;

namespace DragonPath
{
    /// <summary>Feeds a <see cref="DragonPathWorld"/> from a spatial map: <see cref="Submit"/> /
    /// <see cref="Remove"/> from the main thread (they only queue), applied in order on one worker
    /// thread; <see cref="SetCapsules"/> every frame. Thread-safe.</summary>
    public sealed class SpatialMapCore : IDisposable
    {
        /// <summary>Obstacle ids used by <see cref="SetCapsules"/>: this plus the capsule's index.</summary>
        public const ulong CapsuleIdBase = 1UL << 48;

        sealed class Pending
        {
            public Vector3[] Vertices; // null: remove the chunk
            public int[] Triangles;
            public byte[] Labels;
            // Applied to Vertices on the worker when Transform is set: mesh → Unity world → root local.
            public bool HasTransform;
            public Matrix4x4 MeshToWorld;
            public SceneRegistration.WorldToLocal WorldToLocal;
        }

        readonly DragonPathWorld _world;
        readonly bool _ownsWorld;
        readonly object _lock = new object();
        readonly Dictionary<ulong, Pending> _pending = new Dictionary<ulong, Pending>();
        readonly Queue<ulong> _order = new Queue<ulong>();
        readonly HashSet<ulong> _applied = new HashSet<ulong>();
        readonly Thread _worker;
        bool _stop, _working;
        int _capsules;

        /// <summary>Chunk updates and removals applied, and refused by the library.</summary>
        public int Applied { get; private set; }
        public int Failed { get; private set; }
        /// <summary>Called on the worker thread when the library refuses a chunk (its id, the reason).</summary>
        public Action<ulong, DragonPathException> OnChunkError;

        public DragonPathWorld World { get { return _world; } }

        /// <summary>Feeds <paramref name="world"/>; disposing this disposes it too if <paramref name="ownsWorld"/>.</summary>
        public SpatialMapCore(DragonPathWorld world, bool ownsWorld)
        {
            if (world == null) throw new ArgumentNullException("world");
            _world = world;
            _ownsWorld = ownsWorld;
            _worker = new Thread(Work) { IsBackground = true, Name = "DragonPath spatial map" };
            _worker.Start();
        }

        /// <summary>Queues chunk <paramref name="id"/>'s new mesh: vertices in the scene root's
        /// local space (Unity axes; Unity world space for the identity registration: convert with
        /// <see cref="SceneRegistration.ToLocalPoint"/> on the main thread),
        /// a Unity mesh's triangles, labels per triangle or null for the world's default. The
        /// arrays are read later on the worker thread: do not change them afterwards.</summary>
        public void Submit(ulong id, Vector3[] worldVertices, int[] triangles, byte[] labels)
        {
            if (worldVertices == null) throw new ArgumentNullException("worldVertices");
            if (triangles == null) throw new ArgumentNullException("triangles");
            Enqueue(id, new Pending { Vertices = worldVertices, Triangles = triangles, Labels = labels });
        }

        /// <summary>Queues chunk <paramref name="id"/>'s new mesh as a spatial mesh gives it: vertices
        /// in the mesh's own space, the mesh's Transform.localToWorldMatrix and the registration's
        /// world → root local conversion, both read now (<see cref="SceneRegistration.CaptureWorldToLocal"/>,
        /// on the main thread); the vertices are transformed on the worker thread, in place: the
        /// array becomes the queue's, do not change or reuse it afterwards. Triangles and labels as
        /// in <see cref="Submit(ulong, Vector3[], int[], byte[])"/>.</summary>
        public void Submit(ulong id, Vector3[] meshVertices, Matrix4x4 meshToWorld, SceneRegistration.WorldToLocal worldToLocal, int[] triangles, byte[] labels)
        {
            if (meshVertices == null) throw new ArgumentNullException("meshVertices");
            if (triangles == null) throw new ArgumentNullException("triangles");
            Enqueue(id, new Pending
            {
                Vertices = meshVertices, Triangles = triangles, Labels = labels,
                HasTransform = true, MeshToWorld = meshToWorld, WorldToLocal = worldToLocal,
            });
        }

        /// <summary>Queues the removal of chunk <paramref name="id"/> (ignored if it never arrived).</summary>
        public void Remove(ulong id) { Enqueue(id, new Pending()); }

        void Enqueue(ulong id, Pending p)
        {
            lock (_lock)
            {
                if (_stop) throw new ObjectDisposedException("SpatialMapCore");
                if (!_pending.ContainsKey(id)) _order.Enqueue(id);
                _pending[id] = p;
                Monitor.PulseAll(_lock);
            }
        }

        /// <summary>Blocks until every queued chunk is applied, up to <paramref name="timeoutMs"/>;
        /// false on timeout. For tests and loading screens, not for the render thread.</summary>
        public bool WaitIdle(int timeoutMs)
        {
            var end = DateTime.UtcNow.AddMilliseconds(timeoutMs);
            lock (_lock)
            {
                while (_order.Count > 0 || _working)
                {
                    var left = end - DateTime.UtcNow;
                    if (left <= TimeSpan.Zero) return false;
                    Monitor.Wait(_lock, left);
                }
                return true;
            }
        }

        void Work()
        {
            while (true)
            {
                ulong id;
                Pending p;
                lock (_lock)
                {
                    _working = false;
                    Monitor.PulseAll(_lock);
                    while (_order.Count == 0 && !_stop) Monitor.Wait(_lock);
                    if (_stop) return;
                    id = _order.Dequeue();
                    p = _pending[id];
                    _pending.Remove(id);
                    _working = true;
                }
                try
                {
                    if (p.Vertices != null)
                    {
                        if (p.HasTransform)
                        {
                            var v = p.Vertices;
                            for (int i = 0; i < v.Length; i++) v[i] = p.WorldToLocal.Apply(p.MeshToWorld.MultiplyPoint3x4(v[i]));
                        }
                        _world.UpdateChunk(id, p.Vertices, p.Triangles, p.Labels);
                        _applied.Add(id);
                    }
                    else if (_applied.Remove(id))
                        _world.RemoveChunk(id);
                    else
                        continue;
                    lock (_lock)
                    {
                        // Disposed while it ran: not counted (Dispose said the queue was dropped).
                        if (_stop) { _working = false; Monitor.PulseAll(_lock); return; }
                        Applied++;
                    }
                }
                catch (Exception) when (Stopped)
                {
                    // Disposed during this update (the world may be freed under it): nothing to report.
                    lock (_lock)
                    {
                        _working = false;
                        Monitor.PulseAll(_lock);
                    }
                    return;
                }
                catch (DragonPathException e)
                {
                    Report(id, e);
                }
                catch (Exception e)
                {
                    // A malformed mesh (e.g. a partial triangle): reported the same way.
                    Report(id, new DragonPathException(Native.DpStatus.ErrInvalidArgument, e.Message));
                }
            }
        }

        /// <summary>The people now: capsule i from <paramref name="bottoms"/>[i] to
        /// <paramref name="tops"/>[i] (Unity axes, the scene root's local space) for i &lt; <paramref name="count"/>; capsules of
        /// the previous call beyond count are removed. Main thread, every frame, no managed allocation.</summary>
        public void SetCapsules(Vector3[] bottoms, Vector3[] tops, int count, float radius)
        {
            if (count < 0 || count > bottoms.Length || count > tops.Length) throw new ArgumentOutOfRangeException("count");
            // Every id below _capsules may exist (also after a refused capsule threw midway).
            if (count > _capsules) _capsules = count;
            for (int i = 0; i < count; i++) _world.SetCapsule(CapsuleIdBase + (ulong)i, bottoms[i], tops[i], radius);
            // Ids that were never set are no error here: the status is not checked.
            for (int i = count; i < _capsules; i++) Native.NativeMethods.dp_world_remove_obstacle(_world.Handle, CapsuleIdBase + (ulong)i);
            _capsules = count;
        }

        bool Stopped { get { lock (_lock) return _stop; } }

        void Report(ulong id, DragonPathException e)
        {
            lock (_lock)
            {
                if (_stop) return;
                Failed++;
            }
            var cb = OnChunkError;
            if (cb != null) cb(id, e);
        }

        /// <summary>Stops the worker (chunks still queued are dropped) and, if owned, frees the
        /// world. An owned world is freed without waiting: a chunk update in progress on the worker
        /// (milliseconds) finishes there, neither counted nor reported, and the world's native
        /// memory is freed when that call returns (its SafeHandle defers the free: meanwhile another
        /// use of the world either still works or throws ObjectDisposedException, as the runtime
        /// decides, and never touches freed memory; after, it throws), so OnDestroy on the main thread does not
        /// stall a frame. A world that stays the caller's is waited for instead: once Dispose
        /// returns, this core changes it no more. An <see cref="OnChunkError"/> callback already
        /// running may still be running when Dispose returns; none starts after.</summary>
        public void Dispose()
        {
            lock (_lock)
            {
                if (_stop) return;
                _stop = true;
                _order.Clear();
                _pending.Clear();
                Monitor.PulseAll(_lock);
            }
            if (_ownsWorld) _world.Dispose();
            else if (Thread.CurrentThread != _worker) _worker.Join();
        }
    }
}
