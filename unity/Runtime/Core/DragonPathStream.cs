// A streaming scene over dp_stream_*: a scene stored by region (`dragonpath bake --region-size`)
// of which only the regions near the user are in memory, loaded on a native background thread.
// SetFocus costs a short uncontended lock and allocates nothing: call it every frame.
using System;
using System.Runtime.InteropServices;
using DragonPath.Native;
using UnityEngine;

namespace DragonPath
{
    /// <summary>A scene streamed region by region around a focus (the user's position). Planners
    /// made on it (<see cref="Planner(DragonPathStream)"/>) plan each request on the regions loaded
    /// when it starts; a region not loaded is unknown space they keep out of, and their results'
    /// <see cref="DpPlanMetrics.flags"/> carry <see cref="UnknownNearby"/> when one was within D_max.</summary>
    public sealed class DragonPathStream : IDisposable
    {
        /// <summary><c>DP_RESULT_UNKNOWN_NEARBY</c>: a plan was made with regions within D_max not loaded.</summary>
        public const uint UnknownNearby = 4;

        public StreamHandle Handle { get; private set; }

        /// <summary>The native defaults: regions within 314 m of the focus, at most 256 MiB.</summary>
        public static DpStreamParams DefaultParams()
        {
            Dp.EnsureAbi();
            DpStreamParams p;
            Dp.Check(NativeMethods.dp_stream_params_default(out p));
            return p;
        }

        /// <summary>Saves <paramref name="scene"/> stored by regions of about
        /// <paramref name="regionSize"/> metres: the file a stream opens.</summary>
        public static void SaveRegions(SceneData scene, string path, float regionSize = 64f)
        {
            if (scene == null) throw new ArgumentNullException("scene");
            if (path == null) throw new ArgumentNullException("path");
            Dp.Check(NativeMethods.dp_scene_save_regions(scene.Handle, Dp.Utf8Z(path), regionSize));
        }

        /// <summary>Opens <paramref name="path"/> with the native defaults.</summary>
        public DragonPathStream(string path) : this(path, DefaultParams()) { }

        /// <summary>Opens <paramref name="path"/> (a file path: on UWP, one the app may read, e.g.
        /// under Application.streamingAssetsPath) with <paramref name="p"/>. The region index is
        /// read now; regions load after the first <see cref="SetFocus(Vector3)"/>.</summary>
        public DragonPathStream(string path, DpStreamParams p)
        {
            if (path == null) throw new ArgumentNullException("path");
            Dp.EnsureAbi();
            p.struct_size = (uint)Marshal.SizeOf(typeof(DpStreamParams));
            StreamHandle h;
            Dp.Check(NativeMethods.dp_stream_open(Dp.Utf8Z(path), ref p, out h));
            Handle = h;
        }

        /// <summary>Moves the focus to the user's position in Unity's frame. No managed allocation.</summary>
        public void SetFocus(Vector3 position) { Dp.Check(NativeMethods.dp_stream_set_focus(Handle, Frame.ToNative(position))); }

        /// <summary>Moves the focus to a point in the scene frame (e.g. through
        /// <see cref="SceneRegistration.ToScene(Vector3)"/>). No managed allocation.</summary>
        public void SetFocus(DpVec3 scenePosition) { Dp.Check(NativeMethods.dp_stream_set_focus(Handle, scenePosition)); }

        /// <summary>What the stream holds now.</summary>
        public DpStreamStats Stats
        {
            get
            {
                var s = default(DpStreamStats);
                s.struct_size = (uint)Marshal.SizeOf(typeof(DpStreamStats));
                Dp.Check(NativeMethods.dp_stream_stats(Handle, ref s));
                return s;
            }
        }

        /// <summary>Blocks until the regions around the last focus are loaded, up to
        /// <paramref name="timeoutMs"/>; for tests and tools, never on the render thread.</summary>
        public bool WaitSettled(uint timeoutMs)
        {
            uint done;
            Dp.Check(NativeMethods.dp_stream_wait_settled(Handle, timeoutMs, out done));
            return done != 0;
        }

        /// <summary>The loaded part of the scene now (dispose it): regions not loaded are solid leaves.</summary>
        public SceneData Snapshot()
        {
            SceneHandle h;
            Dp.Check(NativeMethods.dp_stream_scene(Handle, out h));
            return new SceneData(h);
        }

        public void Dispose() { Handle.Dispose(); }
    }
}
