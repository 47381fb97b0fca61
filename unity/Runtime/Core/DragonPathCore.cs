// Managed layer over the C ABI: exceptions for statuses, the ABI check, the one place that
// converts between Unity's left-handed frame and DragonPath's right-handed one, and
// allocation-free wrappers for the per-frame calls.
using System;
using System.IO;
using System.Text;
using System.Threading;
using System.Threading.Tasks;
using DragonPath.Native;
using UnityEngine;

namespace DragonPath
{
    /// <summary>A native call failed: the status and the library's message.</summary>
    public sealed class DragonPathException : Exception
    {
        public DpStatus Status { get; private set; }
        public DragonPathException(DpStatus status, string message) : base(status + ": " + message) { Status = status; }
    }

    /// <summary>Unity (left-handed, +Y up) ⇄ DragonPath (right-handed, +Y up): negate z.
    /// The only place in the package that knows about handedness. It maps the scene frame onto
    /// the scene root's local space (Unity axes); <see cref="SceneRegistration"/> places that
    /// root in Unity world space (the Vector3 APIs of the core classes are in root-local space,
    /// which is Unity world space when the root is at the origin, unrotated).</summary>
    public static class Frame
    {
        public static DpVec3 ToNative(Vector3 v) { DpVec3 r; r.x = v.x; r.y = v.y; r.z = -v.z; return r; }
        public static Vector3 FromNative(DpVec3 v) { return new Vector3(v.x, v.y, -v.z); }
        /// <summary>Mirroring z conjugates the rotation: (x, y, z, w) → (−x, −y, z, w). A Unity
        /// camera looks along its +Z; DragonPath's along −Z: the mirror maps one onto the other.</summary>
        public static DpQuat ToNative(Quaternion q) { DpQuat r; r.x = -q.x; r.y = -q.y; r.z = q.z; r.w = q.w; return r; }
        /// <summary>The inverse of <see cref="ToNative(Quaternion)"/> (the same conjugation).</summary>
        public static Quaternion FromNative(DpQuat q) { return new Quaternion(-q.x, -q.y, q.z, q.w); }
        /// <summary>The double-precision point of a geo-registered scene (x east, y up, z south)
        /// in Unity axes: x east, y up, z north (Cesium for Unity's and ARCore Geospatial's).</summary>
        public static Vector3 FromNative(DpVec3d v) { return new Vector3((float)v.x, (float)v.y, (float)-v.z); }
        /// <summary>The inverse of <see cref="FromNative(DpVec3d)"/>.</summary>
        public static DpVec3d ToNativeDouble(Vector3 v) { DpVec3d r; r.x = v.x; r.y = v.y; r.z = -(double)v.z; return r; }
        /// <summary>A scene-frame point in single precision (as <see cref="SceneRegistration"/> takes it).</summary>
        public static DpVec3 ToSingle(DpVec3d v) { DpVec3 r; r.x = (float)v.x; r.y = (float)v.y; r.z = (float)v.z; return r; }
        /// <summary>A scene-frame point in double precision.</summary>
        public static DpVec3d ToDouble(DpVec3 v) { DpVec3d r; r.x = v.x; r.y = v.y; r.z = v.z; return r; }

        /// <summary>The axis-aligned box between two scene-frame corners (bounds_min ≤ bounds_max
        /// on every axis, as DpSceneInfo and DpWorldParams have them) in Unity axes. Negating z
        /// turns the native maximum z into Unity's minimum, so the z bounds swap: Unity's min.z is
        /// −max.z. Converting each corner alone would give a box of negative depth.</summary>
        public static Bounds FromNative(DpVec3 boundsMin, DpVec3 boundsMax)
        {
            var b = new Bounds();
            b.SetMinMax(new Vector3(boundsMin.x, boundsMin.y, -boundsMax.z), new Vector3(boundsMax.x, boundsMax.y, -boundsMin.z));
            return b;
        }

        /// <summary>The unit direction of a native look (DpWaypoint.look_yaw_deg /
        /// look_pitch_deg: yaw about +Y, 0 along −Z, 90 along −X, right-handed; pitch above the
        /// horizon) in Unity axes. Native −Z is Unity +Z, so native yaw 0 looks along Unity +Z and
        /// native yaw 90 along Unity −X: Unity's heading (Quaternion.Euler(0, yaw, 0)) is −yaw.</summary>
        public static Vector3 LookDirection(float yawDeg, float pitchDeg)
        {
            double y = yawDeg * Math.PI / 180.0, p = pitchDeg * Math.PI / 180.0;
            DpVec3 n;
            n.x = (float)(-Math.Sin(y) * Math.Cos(p));
            n.y = (float)Math.Sin(p);
            n.z = (float)(-Math.Cos(y) * Math.Cos(p));
            return FromNative(n);
        }
    }

    /// <summary>A plan's waypoint in Unity axes (<see cref="PlanResult.UnityWaypoints"/>):
    /// positions and directions in the scene root's local space (Unity world space when the
    /// root is at the origin, unrotated; <see cref="InWorld"/> places it through a registration).</summary>
    public struct Waypoint
    {
        /// <summary>Where the action is performed, metres.</summary>
        public Vector3 Position;
        /// <summary>Unit direction the user must look along, from their eye at the request, to
        /// see the waypoint: cue them with it when <see cref="OutOfView"/>.</summary>
        public Vector3 LookDirection;
        /// <summary>The scene's action id (a name: <see cref="SceneData.ActionNames"/>[Action]).</summary>
        public uint Action;
        /// <summary>Index of its step in the story the plan covers (the story from the actions
        /// done at the request on).</summary>
        public int Step;
        /// <summary>A position the story fixed (not chosen by the planner).</summary>
        public bool Fixed;
        /// <summary>No place met the compatibility floor; this is the best below it.</summary>
        public bool BelowFloor;
        /// <summary>Outside the user's view at the request (DP_WAYPOINT_OUT_OF_VIEW).</summary>
        public bool OutOfView;
        /// <summary>Location compatibility of the place with the action, 0–1.</summary>
        public float Compatibility;
        /// <summary>Visibility from the user, 0–1.</summary>
        public float Visibility;
        /// <summary>Arc length along the plan's curve to the waypoint, metres.</summary>
        public float ArcLength;

        /// <summary>Heading of <see cref="LookDirection"/> in Unity's convention: degrees about +Y,
        /// 0 along +Z, 90 along +X (as Quaternion.Euler(0, yaw, 0) turns Vector3.forward).</summary>
        public float LookYawDeg { get { return (float)(Math.Atan2(LookDirection.x, LookDirection.z) * 180.0 / Math.PI); } }
        /// <summary>Elevation of <see cref="LookDirection"/> above the horizon, degrees (Unity's
        /// Euler x is the negative of this).</summary>
        public float LookPitchDeg { get { return (float)(Math.Asin(Math.Max(-1f, Math.Min(1f, LookDirection.y))) * 180.0 / Math.PI); } }

        /// <summary>From the native waypoint (scene frame) and its arc length.</summary>
        public static Waypoint FromNative(DpWaypoint w, float arcLength)
        {
            Waypoint r;
            r.Position = Frame.FromNative(w.position);
            r.LookDirection = Frame.LookDirection(w.look_yaw_deg, w.look_pitch_deg);
            r.Action = w.action;
            r.Step = (int)w.step;
            r.Fixed = w.fixed_ != 0;
            r.BelowFloor = (w.flags & 1u) != 0; // DP_WAYPOINT_BELOW_FLOOR
            r.OutOfView = (w.flags & 2u) != 0; // DP_WAYPOINT_OUT_OF_VIEW
            r.Compatibility = w.compatibility;
            r.Visibility = w.visibility;
            r.ArcLength = arcLength;
            return r;
        }

        /// <summary>This waypoint in Unity world space through <paramref name="registration"/>
        /// (e.g. <see cref="DragonPathScene.Registration"/>): the position placed, the look
        /// direction rotated by the scene root.</summary>
        public Waypoint InWorld(SceneRegistration registration)
        {
            var r = this;
            r.Position = registration.FromLocalPoint(Position);
            r.LookDirection = registration.FromLocalDirection(LookDirection);
            return r;
        }
    }

    /// <summary>Status checks, error text, ABI check.</summary>
    public static class Dp
    {
        [ThreadStatic] static byte[] s_errorBuffer;

        /// <summary>The calling thread's last native error message.</summary>
        public static string LastError()
        {
            if (s_errorBuffer == null) s_errorBuffer = new byte[1024];
            UIntPtr len;
            var st = NativeMethods.dp_last_error_message(s_errorBuffer, (UIntPtr)s_errorBuffer.Length, out len);
            if (st == DpStatus.ErrBufferTooSmall)
            {
                s_errorBuffer = new byte[(int)len + 1];
                st = NativeMethods.dp_last_error_message(s_errorBuffer, (UIntPtr)s_errorBuffer.Length, out len);
            }
            return st == DpStatus.Ok ? Encoding.UTF8.GetString(s_errorBuffer, 0, (int)len) : "(no message)";
        }

        /// <summary>Throws <see cref="DragonPathException"/> unless <paramref name="s"/> is Ok.</summary>
        public static void Check(DpStatus s)
        {
            if (s != DpStatus.Ok) throw new DragonPathException(s, LastError());
        }

        /// <summary>Throws if the loaded library's ABI differs from these bindings'.</summary>
        public static void EnsureAbi() { EnsureAbi(NativeMethods.dp_abi_version()); }

        public static void EnsureAbi(uint libraryAbi)
        {
            if (libraryAbi != NativeMethods.AbiVersion)
                throw new DragonPathException(DpStatus.ErrInternal,
                    "the dragonpath native library has ABI version " + libraryAbi + " but these C# bindings expect " +
                    NativeMethods.AbiVersion + ": rebuild the plugin from the same DragonPath release as the package");
        }

        /// <summary>UTF-8 with a terminating NUL, for native string parameters.</summary>
        public static byte[] Utf8Z(string s)
        {
            var b = Encoding.UTF8.GetBytes(s ?? "");
            var z = new byte[b.Length + 1];
            Array.Copy(b, z, b.Length);
            return z;
        }

        /// <summary>A HoloLens-style pose from a Unity camera transform and lens.</summary>
        public static DpPose Pose(Vector3 position, Quaternion rotation, float verticalFovDeg, float aspect, float near, float far)
        {
            DpPose p;
            p.eye = Frame.ToNative(position);
            p.orientation = Frame.ToNative(rotation);
            p.vfov_deg = verticalFovDeg;
            p.aspect = aspect;
            p.near_m = near;
            p.far_m = far;
            return p;
        }
    }

    /// <summary>The first solid leaf a segment enters (<see cref="SceneData.FirstHit"/>), Unity frame.</summary>
    public struct SegmentHit
    {
        /// <summary>False if the segment stays in free space; the other fields are then zero.</summary>
        public bool Hit;
        public Vector3 Point;
        /// <summary>From the segment's start to <see cref="Point"/>, metres.</summary>
        public float Distance;
        public uint Leaf;
        /// <summary>Label index of the solid leaf, 255 for none.</summary>
        public uint Label;
    }

    /// <summary>A baked scene or a live world's snapshot (immutable, shareable by planners on any thread).</summary>
    public sealed class SceneData : IDisposable
    {
        public SceneHandle Handle { get; private set; }

        internal SceneData(SceneHandle h) { Handle = h; }

        /// <summary>Loads .dpscene bytes (e.g. read from StreamingAssets).</summary>
        public static SceneData FromBytes(byte[] bytes)
        {
            if (bytes == null) throw new ArgumentNullException("bytes");
            Dp.EnsureAbi();
            SceneHandle h;
            Dp.Check(NativeMethods.dp_scene_load_memory(bytes, (UIntPtr)bytes.Length, out h));
            return new SceneData(h);
        }

        /// <summary>Reads a .dpscene file as bytes (as StreamingAssets is read on UWP) and loads it,
        /// on the calling thread: blocking I/O and parsing, for tools and tests. Components use
        /// <see cref="FromFileAsync"/> (through <see cref="SceneLoad"/>).</summary>
        public static SceneData FromFile(string path)
        {
            if (path == null) throw new ArgumentNullException("path");
            return FromBytes(File.ReadAllBytes(path));
        }

        /// <summary><see cref="FromFile"/> on a worker thread (the thread pool): the render thread
        /// goes on. A scene is immutable and thread-safe, so the one made on the worker may be used
        /// on any thread. The task faults with the file's exception (e.g.
        /// <see cref="FileNotFoundException"/>) or a <see cref="DragonPathException"/> (its message
        /// read on the worker, whose error it is). Cancelled before the scene exists, or after it
        /// was loaded but before the task completed, the task is cancelled and no scene is left
        /// (a late one is freed); once the task completed, the caller owns the scene. With Unity's
        /// synchronization context <c>await</c> resumes on the main thread.</summary>
        public static Task<SceneData> FromFileAsync(string path, CancellationToken cancel = default(CancellationToken))
        {
            if (path == null) throw new ArgumentNullException("path");
            return Task.Run(() => LoadOnWorker(path, null, cancel), cancel);
        }

        /// <summary><see cref="FromBytes"/> on a worker thread; as <see cref="FromFileAsync"/>. The
        /// bytes are read during the task: do not change them until it completes.</summary>
        public static Task<SceneData> FromBytesAsync(byte[] bytes, CancellationToken cancel = default(CancellationToken))
        {
            if (bytes == null) throw new ArgumentNullException("bytes");
            return Task.Run(() => LoadOnWorker(null, bytes, cancel), cancel);
        }

        static SceneData LoadOnWorker(string path, byte[] bytes, CancellationToken cancel)
        {
            if (bytes == null) bytes = File.ReadAllBytes(path);
            cancel.ThrowIfCancellationRequested();
            var scene = FromBytes(bytes);
            if (cancel.IsCancellationRequested)
            {
                // Cancelled while the library parsed: nobody will take this scene.
                scene.Dispose();
                cancel.ThrowIfCancellationRequested();
            }
            return scene;
        }

        /// <summary>The scene's extent (its octree's bounds), metres, in Unity axes in the scene
        /// root's local space: <see cref="DpSceneInfo"/>'s bounds with z negated and min/max z
        /// swapped (<see cref="Frame.FromNative(DpVec3, DpVec3)"/>). For world space, transform
        /// the corners through <see cref="SceneRegistration.FromLocalPoint"/>.</summary>
        public Bounds UnityBounds
        {
            get { var i = Info; return Frame.FromNative(i.bounds_min, i.bounds_max); }
        }

        /// <summary>Counts, resolution and the native-frame bounds (see <see cref="UnityBounds"/>
        /// for Unity's).</summary>
        public DpSceneInfo Info
        {
            get
            {
                var i = new DpSceneInfo();
                i.struct_size = (uint)System.Runtime.InteropServices.Marshal.SizeOf(typeof(DpSceneInfo));
                Dp.Check(NativeMethods.dp_scene_info(Handle, ref i));
                return i;
            }
        }

        /// <summary>The scene's action names, indexed by action id (read from the scene once:
        /// a scene baked or predicted with its own actions names them, not a fixed list).</summary>
        public string[] ActionNames
        {
            get
            {
                if (_actionNames == null)
                {
                    var n = (int)Info.action_count;
                    var names = new string[n];
                    var buf = new byte[256];
                    for (int i = 0; i < n; i++)
                    {
                        UIntPtr len;
                        Dp.Check(NativeMethods.dp_scene_action_name(Handle, (uint)i, buf, (UIntPtr)buf.Length, out len));
                        names[i] = Encoding.UTF8.GetString(buf, 0, (int)len);
                    }
                    _actionNames = names;
                }
                return (string[])_actionNames.Clone();
            }
        }
        string[] _actionNames;

        /// <summary>The scene's label names, indexed by label (<see cref="DpPointInfo.label"/>,
        /// <see cref="DpLeafInfo.label"/>, <see cref="SegmentHit.Label"/>; 255 is none): the
        /// built-in ones (<see cref="DragonPathLabel.BuiltInLabels"/>) first, then the bake's own.
        /// Read once; a copy.</summary>
        public string[] LabelNames
        {
            get
            {
                if (_labelNames == null)
                {
                    var n = (int)Info.label_count;
                    var names = new string[n];
                    var buf = new byte[256];
                    for (int i = 0; i < n; i++)
                    {
                        UIntPtr len;
                        var st = NativeMethods.dp_scene_label_name(Handle, (uint)i, buf, (UIntPtr)buf.Length, out len);
                        if (st == DpStatus.ErrBufferTooSmall)
                        {
                            buf = new byte[(int)len + 1];
                            st = NativeMethods.dp_scene_label_name(Handle, (uint)i, buf, (UIntPtr)buf.Length, out len);
                        }
                        Dp.Check(st);
                        names[i] = Encoding.UTF8.GetString(buf, 0, (int)len);
                    }
                    _labelNames = names;
                }
                return (string[])_labelNames.Clone();
            }
        }
        string[] _labelNames;

        public uint FindAction(string name)
        {
            uint a;
            Dp.Check(NativeMethods.dp_scene_find_action(Handle, Dp.Utf8Z(name), out a));
            return a;
        }

        /// <summary>What point <paramref name="p"/> (Unity frame) is: leaf, DP_LEAF_* flags,
        /// flyable, label; the distance to solid geometry is searched up to
        /// <paramref name="clearanceCap"/> metres (0: not searched, the cheapest). No managed
        /// allocation.</summary>
        public DpPointInfo QueryPoint(Vector3 p, float clearanceCap = 0f)
        {
            DpPointInfo i;
            Dp.Check(NativeMethods.dp_scene_query_point(Handle, Frame.ToNative(p), clearanceCap, out i));
            return i;
        }

        /// <summary><see cref="QueryPoint(Vector3, float)"/> of a point in the scene frame, e.g. a
        /// Unity world point through <see cref="SceneRegistration.ToScene(Vector3)"/>.</summary>
        public DpPointInfo QueryPoint(DpVec3 scenePoint, float clearanceCap = 0f)
        {
            DpPointInfo i;
            Dp.Check(NativeMethods.dp_scene_query_point(Handle, scenePoint, clearanceCap, out i));
            return i;
        }

        /// <summary>The first solid leaf the segment <paramref name="from"/>–<paramref name="to"/>
        /// (Unity frame) enters. No managed allocation.</summary>
        public SegmentHit FirstHit(Vector3 from, Vector3 to)
        {
            DpSegmentHit h;
            Dp.Check(NativeMethods.dp_scene_first_hit(Handle, Frame.ToNative(from), Frame.ToNative(to), out h));
            SegmentHit r;
            r.Hit = h.hit != 0;
            r.Point = r.Hit ? Frame.FromNative(h.point) : Vector3.zero;
            r.Distance = h.distance_m;
            r.Leaf = h.leaf;
            r.Label = h.label;
            return r;
        }

        /// <summary>Where the scene is on Earth: the WGS84 position of its origin, around which
        /// the scene is x east, y up, z north in Unity axes. False (and a zero frame) for a scene
        /// not made from geographic data. No managed allocation.</summary>
        public bool TryGetGeoFrame(out DpGeoFrame frame)
        {
            var st = NativeMethods.dp_scene_geo_frame(Handle, out frame);
            if (st == DpStatus.ErrNotFound) { frame = default(DpGeoFrame); return false; }
            Dp.Check(st);
            return true;
        }

        /// <summary>The DragonPath-frame point (double precision; x east, y up, z south) of a WGS84
        /// position: latitude, longitude in degrees, height in metres above the ellipsoid. Throws
        /// (ErrNotFound) for a scene without a geo frame.</summary>
        public DpVec3d GeoToScene(double latDeg, double lonDeg, double heightM)
        {
            DpVec3d p;
            Dp.Check(NativeMethods.dp_scene_geo_to_scene(Handle, latDeg, lonDeg, heightM, out p));
            return p;
        }

        /// <summary>The WGS84 position of a DragonPath-frame point (double precision); the inverse
        /// of <see cref="GeoToScene"/>.</summary>
        public DpGeoFrame SceneToGeo(DpVec3d scenePoint)
        {
            DpGeoFrame g;
            Dp.Check(NativeMethods.dp_scene_scene_to_geo(Handle, scenePoint, out g));
            return g;
        }

        /// <summary>The Unity-frame position (x east, y up, z north; metres from the scene origin,
        /// in the scene root's local space) of a WGS84 position. Throws (ErrNotFound) for a scene
        /// without a geo frame.</summary>
        public Vector3 GeoToUnity(double latDeg, double lonDeg, double heightM)
        {
            return Frame.FromNative(GeoToScene(latDeg, lonDeg, heightM));
        }

        /// <summary>The WGS84 position of a Unity-frame point (scene root's local space); the
        /// inverse of <see cref="GeoToUnity"/>.</summary>
        public DpGeoFrame UnityToGeo(Vector3 p)
        {
            return SceneToGeo(Frame.ToNativeDouble(p));
        }

        /// <summary>A new scene that is this one with the geo frame <paramref name="frame"/>
        /// (null: none), e.g. a scene baked from a mesh whose place on Earth the app knows; this
        /// scene is unchanged. The caller owns the new scene.</summary>
        public SceneData WithGeoFrame(DpGeoFrame? frame)
        {
            SceneHandle h;
            if (frame.HasValue)
            {
                var f = frame.Value;
                Dp.Check(NativeMethods.dp_scene_with_geo_frame(Handle, ref f, out h));
            }
            else Dp.Check(NativeMethods.dp_scene_without_geo_frame(Handle, IntPtr.Zero, out h));
            return new SceneData(h);
        }

        public void Dispose() { Handle.Dispose(); }
    }

    /// <summary>A finished plan. Per-frame evaluation allocates nothing.</summary>
    public sealed class PlanResult : IDisposable
    {
        readonly ResultHandle _h;
        public float Length { get; private set; }
        /// <summary>Waypoints in story order as the library gives them (DragonPath frame; for Unity
        /// axes use <see cref="UnityWaypoints"/>) and their arc lengths along the curve.</summary>
        public DpWaypoint[] Waypoints { get; private set; }
        /// <summary><see cref="Waypoints"/> in Unity axes (the scene root's local space): positions
        /// with z negated, look directions converted, arc lengths included. Made once per plan.</summary>
        public Waypoint[] UnityWaypoints { get; private set; }
        /// <summary>Story steps left out for want of a compatible place (below_floor = drop),
        /// as indices into the story this plan covers; usually empty.</summary>
        public uint[] DroppedSteps { get; private set; }
        public float[] WaypointLengths { get; private set; }

        internal PlanResult(ResultHandle h)
        {
            _h = h;
            float len;
            Dp.Check(NativeMethods.dp_result_length(h, out len));
            Length = len;
            UIntPtr n;
            NativeMethods.dp_result_waypoints(h, null, UIntPtr.Zero, out n);
            Waypoints = new DpWaypoint[(int)n];
            Dp.Check(NativeMethods.dp_result_waypoints(h, Waypoints, n, out n));
            NativeMethods.dp_result_dropped_steps(h, null, UIntPtr.Zero, out n);
            DroppedSteps = new uint[(int)n];
            // An empty array may marshal as NULL (a size probe): ask only when there is data.
            if (n != UIntPtr.Zero)
                Dp.Check(NativeMethods.dp_result_dropped_steps(h, DroppedSteps, n, out n));
            WaypointLengths = new float[Waypoints.Length];
            for (int i = 0; i < Waypoints.Length; i++)
                Dp.Check(NativeMethods.dp_result_length_at(h, Waypoints[i].curve_t, out WaypointLengths[i]));
            UnityWaypoints = new Waypoint[Waypoints.Length];
            for (int i = 0; i < Waypoints.Length; i++) UnityWaypoints[i] = Waypoint.FromNative(Waypoints[i], WaypointLengths[i]);
        }

        /// <summary>Arc length (metres) of the curve's point nearest to <paramref name="position"/>
        /// (Unity axes, the scene root's local space); <paramref name="distance"/> is how far that
        /// point is, metres. After a handover, resume the creature there.</summary>
        public float NearestLength(Vector3 position, out float distance)
        {
            return NearestLengthInScene(Frame.ToNative(position), out distance);
        }

        /// <summary><see cref="NearestLength"/> of a point in the scene frame (e.g.
        /// <see cref="CurveFollower.ScenePosition"/>: independent of where the scene is placed).</summary>
        public float NearestLengthInScene(DpVec3 scenePoint, out float distance)
        {
            float s;
            Dp.Check(NativeMethods.dp_result_length_nearest(_h, scenePoint, out s, out distance));
            return s;
        }

        internal ResultHandle Handle { get { return _h; } }

        /// <summary>Position and unit tangent at arc length s metres, Unity axes in the scene
        /// root's local space (Unity world space for the identity registration; otherwise use
        /// <see cref="EvaluateInScene"/> and <see cref="SceneRegistration.FromScene(DpVec3)"/>).</summary>
        public void EvaluateAtLength(float s, out Vector3 position, out Vector3 tangent)
        {
            DpVec3 p, d;
            EvaluateInScene(s, out p, out d);
            position = Frame.FromNative(p);
            tangent = Frame.FromNative(d);
        }

        /// <summary>Position and unit tangent in the scene frame at arc length s metres. No
        /// managed allocation.</summary>
        public void EvaluateInScene(float s, out DpVec3 position, out DpVec3 tangent)
        {
            Dp.Check(NativeMethods.dp_result_evaluate_at_length(_h, s, out position, out tangent));
        }

        public DpPlanMetrics Metrics
        {
            get { DpPlanMetrics m; Dp.Check(NativeMethods.dp_result_metrics(_h, out m)); return m; }
        }

        public void Dispose() { _h.Dispose(); }
    }

    /// <summary>A planner with its own native worker thread. Calls return at once.</summary>
    public sealed class Planner : IDisposable, IBlockCheckingPlanner
    {
        readonly PlannerHandle _h;
        DpReplanRequest _request;
        // A live planner's world, for its versions (null: a fixed scene).
        readonly DragonPathWorld _world;
        ulong _worldVersion;

        public Planner(SceneData scene)
        {
            DpPlannerParams p;
            Dp.Check(NativeMethods.dp_planner_params_default(out p));
            Dp.Check(NativeMethods.dp_planner_create(scene.Handle, ref p, out _h));
            _request.struct_size = (uint)System.Runtime.InteropServices.Marshal.SizeOf(typeof(DpReplanRequest));
        }

        public Planner(SceneData scene, DpPlannerParams p)
        {
            Dp.Check(NativeMethods.dp_planner_create(scene.Handle, ref p, out _h));
            _request.struct_size = (uint)System.Runtime.InteropServices.Marshal.SizeOf(typeof(DpReplanRequest));
        }

        /// <summary>A planner on a live world: each request plans on the world (chunks and
        /// obstacles) as it is when the worker starts it. The planner keeps the world alive.</summary>
        public Planner(DragonPathWorld world)
        {
            DpPlannerParams p;
            Dp.Check(NativeMethods.dp_planner_params_default(out p));
            Dp.Check(NativeMethods.dp_planner_create_live(world.Handle, ref p, out _h));
            _request.struct_size = (uint)System.Runtime.InteropServices.Marshal.SizeOf(typeof(DpReplanRequest));
            _world = world;
        }

        public Planner(DragonPathWorld world, DpPlannerParams p)
        {
            Dp.Check(NativeMethods.dp_planner_create_live(world.Handle, ref p, out _h));
            _request.struct_size = (uint)System.Runtime.InteropServices.Marshal.SizeOf(typeof(DpReplanRequest));
            _world = world;
        }

        /// <summary>A planner on a streaming scene: each request plans on the regions loaded when
        /// it starts. The planner keeps the stream alive.</summary>
        public Planner(DragonPathStream stream) : this(stream, DefaultPlannerParams()) { }

        public Planner(DragonPathStream stream, DpPlannerParams p)
        {
            Dp.Check(NativeMethods.dp_planner_create_streaming(stream.Handle, ref p, out _h));
            _request.struct_size = (uint)System.Runtime.InteropServices.Marshal.SizeOf(typeof(DpReplanRequest));
        }

        static DpPlannerParams DefaultPlannerParams()
        {
            DpPlannerParams p;
            Dp.Check(NativeMethods.dp_planner_params_default(out p));
            return p;
        }

        public void SetStory(uint[] actions)
        {
            Dp.Check(NativeMethods.dp_planner_set_story(_h, actions, (UIntPtr)actions.Length, null, null));
        }

        /// <summary>Queues a replan; no managed allocation.</summary>
        public ulong Request(DpPose pose, bool hasCreature, Vector3 creaturePosition, Vector3 creatureHeading, int actionsDone)
        {
            _request.pose = pose;
            _request.has_creature = hasCreature ? 1u : 0u;
            _request.creature_position = Frame.ToNative(creaturePosition);
            _request.creature_heading = Frame.ToNative(creatureHeading);
            _request.actions_done = (uint)actionsDone;
            ulong t;
            Dp.Check(NativeMethods.dp_planner_request_replan(_h, ref _request, out t));
            return t;
        }

        /// <summary>Queues a replan for a creature flying <paramref name="flying"/> at
        /// <paramref name="speed"/> m/s, <paramref name="atLength"/> metres along it (latency-aware
        /// handover): the result's curve follows <paramref name="flying"/> from there for
        /// <paramref name="leadMs"/> of flight (0 = automatic, from measured latencies), then the new
        /// plan. On taking it, resume at <see cref="PlanResult.NearestLength"/> of the creature.
        /// No managed allocation.</summary>
        public ulong RequestHandover(DpPose pose, PlanResult flying, float atLength, float speed, int actionsDone, float leadMs = 0f)
        {
            var h = flying.Handle;
            bool added = false;
            try
            {
                h.DangerousAddRef(ref added);
                _request.pose = pose;
                _request.has_creature = 1u;
                _request.creature_position = default(DpVec3);
                _request.creature_heading = default(DpVec3);
                _request.actions_done = (uint)actionsDone;
                _request.creature_curve = h.DangerousGetHandle();
                _request.creature_curve_length_m = atLength;
                _request.creature_speed_mps = speed;
                _request.handover_lead_ms = leadMs;
                ulong t;
                Dp.Check(NativeMethods.dp_planner_request_replan(_h, ref _request, out t));
                return t;
            }
            finally
            {
                _request.creature_curve = IntPtr.Zero;
                if (added) h.DangerousRelease();
            }
        }

        /// <summary>Never blocks.</summary>
        public DpJobState Poll(ulong ticket)
        {
            uint s;
            Dp.Check(NativeMethods.dp_planner_poll(_h, ticket, out s));
            return (DpJobState)s;
        }

        /// <summary>Blocks up to timeoutMs; not for the render thread.</summary>
        public DpJobState Wait(ulong ticket, uint timeoutMs)
        {
            uint s;
            Dp.Check(NativeMethods.dp_planner_wait(_h, ticket, timeoutMs, out s));
            return (DpJobState)s;
        }

        public void Cancel(ulong ticket) { Dp.Check(NativeMethods.dp_planner_cancel(_h, ticket)); }

        public PlanResult TakeResult(ulong ticket)
        {
            ResultHandle r;
            Dp.Check(NativeMethods.dp_planner_take_result(_h, ticket, out r));
            return new PlanResult(r);
        }

        /// <summary>Is <paramref name="result"/>'s curve, from arc length <paramref name="fromLength"/>
        /// metres on (the creature's position on it), still flyable in the planner's scene now (a
        /// live planner: the world's geometry and obstacles)? Call it when the world's versions
        /// change; replan when blocked. No managed allocation.</summary>
        public DpBlockCheck CheckResult(PlanResult result, float fromLength = 0f)
        {
            DpBlockCheck c;
            Dp.Check(NativeMethods.dp_planner_check_result(_h, result.Handle, fromLength, out c));
            return c;
        }

        /// <summary>The world's scene version + obstacle version for a live planner (each only
        /// grows, so the sum changes whenever either does); 0 for a fixed scene. Once the world is
        /// disposed nothing can change it: the last value. No managed allocation.</summary>
        public ulong WorldVersion
        {
            get
            {
                if (_world == null || _world.Handle.IsClosed) return _worldVersion;
                try
                {
                    ulong s, o;
                    _world.GetVersions(out s, out o);
                    _worldVersion = s + o;
                }
                catch (ObjectDisposedException) { } // disposed meanwhile: frozen since
                return _worldVersion;
            }
        }

        public void Dispose() { _h.Dispose(); }
    }

    /// <summary>Moves along a plan at constant speed (arc-length table) and reports waypoints.
    /// Engine-independent: DragonFlight drives it from Update.</summary>
    public sealed class CurveFollower
    {
        PlanResult _plan;
        int _next;
        SceneRegistration _registration = new SceneRegistration();
        public float Distance { get; private set; }
        /// <summary>Where the creature is and flies, in the scene frame: what the flight is. The
        /// world-space <see cref="Position"/> and <see cref="Forward"/> are made from these.</summary>
        public DpVec3 ScenePosition { get; private set; }
        public DpVec3 SceneForward { get; private set; }
        /// <summary>Places the scene in Unity world space (default: the identity). Set by the
        /// director from its <see cref="DragonPathScene.Registration"/>.</summary>
        public SceneRegistration Registration
        {
            get { return _registration; }
            set { _registration = value ?? new SceneRegistration(); }
        }
        /// <summary>The creature's position in Unity world space, re-expressed through
        /// <see cref="Registration"/> on every read: the scene root's pose now, so a moved or
        /// re-localized anchor carries a flight in progress with it.</summary>
        public Vector3 Position { get { return _registration.FromScene(ScenePosition); } }
        /// <summary>The unit tangent in Unity world space (rotated by the root, not translated).</summary>
        public Vector3 Forward { get { return _registration.FromSceneDirection(SceneForward); } }
        /// <summary>Actions of the current plan already reached.</summary>
        public int Reached { get { return _next; } }
        public bool Finished { get { return _plan == null || Distance >= _plan.Length; } }

        /// <summary>Follows a new plan from its start (a replan starts at the creature).</summary>
        public void SetPlan(PlanResult plan) { SetPlan(plan, 0f); }

        /// <summary>Follows a new plan from arc length <paramref name="startDistance"/> metres (a
        /// handover resumes at <see cref="PlanResult.NearestLength"/> of the creature); waypoints
        /// before it are not reported.</summary>
        public void SetPlan(PlanResult plan, float startDistance)
        {
            _plan = plan;
            Distance = Math.Max(0f, Math.Min(plan.Length, startDistance));
            _next = 0;
            while (_next < plan.WaypointLengths.Length && plan.WaypointLengths[_next] < Distance - 1e-3f) _next++;
            DpVec3 p, d;
            plan.EvaluateInScene(Distance, out p, out d);
            ScenePosition = p;
            if (SqrLength(d) > 1e-12f || Distance == 0f) SceneForward = d;
        }

        static float SqrLength(DpVec3 v) { return v.x * v.x + v.y * v.y + v.z * v.z; }

        /// <summary>Advances by speed × dt metres; calls onWaypoint(index) for each reached.</summary>
        public void Step(float dt, float speed, Action<int> onWaypoint)
        {
            if (_plan == null) return;
            Distance = Math.Min(_plan.Length, Distance + Math.Max(0f, dt * speed));
            DpVec3 p, d;
            _plan.EvaluateInScene(Distance, out p, out d);
            ScenePosition = p;
            if (SqrLength(d) > 1e-12f) SceneForward = d;
            while (_next < _plan.WaypointLengths.Length && _plan.WaypointLengths[_next] <= Distance + 1e-3f)
            {
                if (onWaypoint != null) onWaypoint(_next);
                _next++;
            }
        }
    }

    /// <summary>Paper 6.2: replan when the user walked ≥ 1 m or turned beyond a threshold.</summary>
    public sealed class ReplanTrigger
    {
        public float MoveMetres = 1f;
        public float TurnDegrees = 20f;
        Vector3 _pos, _fwd;
        bool _armed;

        /// <summary>The next <see cref="Check"/> replans, wherever the user is.</summary>
        public void Reset() { _armed = false; }

        public bool Check(Vector3 position, Vector3 forward)
        {
            if (!_armed || Vector3.Distance(position, _pos) >= MoveMetres || Vector3.Angle(forward, _fwd) >= TurnDegrees)
            {
                _pos = position;
                _fwd = forward;
                _armed = true;
                return true;
            }
            return false;
        }
    }
}
