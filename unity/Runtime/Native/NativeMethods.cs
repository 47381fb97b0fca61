// P/Invoke bindings mirroring include/dragonpath.h (ABI version 4). Blittable structs only:
// flags are uint, no bool, no managed references. Tests check sizes and offsets against the C
// compiler's (unity/Tests~/BindingTests.cs). Arrays native code writes into are [Out]: an array
// parameter is [In] by default, and a marshaler that copies instead of pinning (non-blittable
// elements, some IL2CPP paths) copies the array back to managed memory only when it is [Out].
using System;
using System.Runtime.InteropServices;

namespace DragonPath.Native
{
    public enum DpStatus : uint
    {
        Ok = 0, ErrNullArgument = 1, ErrInvalidArgument = 2, ErrBufferTooSmall = 3, ErrIo = 4,
        ErrCorruptData = 5, ErrUnsupportedVersion = 6, ErrLimit = 7, ErrUnknownTicket = 8,
        ErrNotReady = 9, ErrCancelled = 10, ErrUnreachable = 11, ErrNoCandidates = 12,
        ErrPanic = 13, ErrInternal = 14, ErrUnavailable = 15, ErrNotFound = 16,
    }

    public enum DpJobState : uint { Pending = 0, Running = 1, Done = 2, Failed = 3, Cancelled = 4 }

    public enum DpMode : uint { Flying = 0, Surface = 1, Traditional = 2 }

    public enum DpObstacleKind : uint { Sphere = 0, Capsule = 1, Box = 2 }

    /// <summary>Levels of the native log (DpLogCallback's <c>level</c>).</summary>
    public enum DpLogLevel : uint { Error = 0, Warning = 1, Info = 2 }

    /// <summary>Metres, DragonPath frame (right-handed, +Y up). Convert with <see cref="Frame"/>.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct DpVec3 { public float x, y, z; }

    /// <summary>Metres in double precision, DragonPath frame (for a geo-registered scene x east,
    /// y up, z south). Convert with <see cref="Frame"/>.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct DpVec3d { public double x, y, z; }

    /// <summary>A WGS84 position: latitude and longitude in degrees, height in metres above the
    /// ellipsoid (GPS / ARCore heights, not above sea level). A scene's geo frame is the position
    /// of its origin.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct DpGeoFrame { public double lat_deg, lon_deg, height_m; }

    [StructLayout(LayoutKind.Sequential)]
    public struct DpQuat { public float x, y, z, w; }

    [StructLayout(LayoutKind.Sequential)]
    public struct DpPose
    {
        public DpVec3 eye;
        public DpQuat orientation;
        public float vfov_deg, aspect, near_m, far_m;
    }

    [StructLayout(LayoutKind.Sequential)]
    public struct DpSceneInfo
    {
        public uint struct_size, leaf_count, solid_count, surface_count, flyable_count, triangle_count, action_count, label_count;
        public float min_voxel_m, clearance_m;
        public DpVec3 bounds_min, bounds_max;
        public ulong bytes_in_memory;
    }

    /// <summary>A sampled location for the compatibility predictor and the camera that
    /// photographs it (paper section 4), DragonPath frame: render from <c>eye</c> along
    /// <c>forward</c> (up is +Y) with vertical field of view <c>vfov_deg</c>. Made by the Editor's
    /// <c>CompatibilityBake.Sample</c> (<c>LocationSample</c> converts it to Unity's frame).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct DpLocationSample
    {
        public uint leaf;
        public DpVec3 point, eye, forward;
        public float vfov_deg;
    }

    [StructLayout(LayoutKind.Sequential)]
    public struct DpBakeParams
    {
        public uint struct_size;
        public float min_voxel_m, max_leaf_m, clearance_m, ceiling_m;
    }

    [StructLayout(LayoutKind.Sequential)]
    public struct DpBakeMesh
    {
        public uint struct_size;
        public IntPtr positions;
        public uint vertex_count;
        public IntPtr indices;
        public uint triangle_count;
        public IntPtr triangle_labels;
        public IntPtr label_names;
        public uint label_count;
    }

    [StructLayout(LayoutKind.Sequential)]
    public struct DpPlannerParams
    {
        public uint struct_size;
        public float lambda_way, lambda_path, lambda_l, lambda_vw, lambda_vp, lambda_d, lambda_s, lambda_g, lambda_h;
        public float d_max_m, convergence;
        public uint mode;
        public ulong seed;
        public float deadline_ms, comfort_near_m, comfort_far_m, neck_weight, neck_free_deg;
        public uint viewer_combine;
        public float min_compatibility;
        public uint below_floor;
        public uint chains;
        public float replan_hysteresis;
        public uint keep_in_view;
        public float view_margin_deg;
        public float min_step_separation_m;
    }

    [StructLayout(LayoutKind.Sequential)]
    public struct DpReplanRequest
    {
        public uint struct_size;
        public DpPose pose;
        public uint has_creature;
        public DpVec3 creature_position, creature_heading;
        public uint actions_done;
        /// <summary>The DpResult* the creature flies (handover), or IntPtr.Zero; see Planner.RequestHandover.</summary>
        public IntPtr creature_curve;
        /// <summary>Arc length on creature_curve (metres), speed along it (m/s), lead (ms, 0 = automatic).</summary>
        public float creature_curve_length_m, creature_speed_mps, handover_lead_ms;
    }

    [StructLayout(LayoutKind.Sequential)]
    public struct DpWaypoint
    {
        public DpVec3 position;
        public uint action, fixed_;
        public float curve_t, compatibility, visibility;
        public uint flags;
        // Right-handed scene frame; in Unity, look at Frame.FromNative(position) instead.
        public float look_yaw_deg, look_pitch_deg;
        public uint step;
    }

    [StructLayout(LayoutKind.Sequential)]
    public struct DpCostBreakdown { public float compatibility, waypoint_visibility, path_visibility, distance, smoothness, neck, total; }

    [StructLayout(LayoutKind.Sequential)]
    public struct DpPlanMetrics
    {
        public float visible_fraction, length_m, max_turn_deg, mean_distance_m, min_distance_m, plan_ms;
        public uint iterations, flags;
    }

    [StructLayout(LayoutKind.Sequential)]
    public struct DpLeafInfo
    {
        public DpVec3 center;
        public float size_m;
        public uint flags, label;
        public float compatibility, visibility;
    }

    /// <summary>What a point of a scene or world is (DP_LEAF_* flags; label 255 = none).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct DpPointInfo
    {
        public uint leaf, flags, flyable, label;
        public float clearance_m, obstacle_distance_m;
    }

    /// <summary>The first solid leaf along a segment; point in the DragonPath frame.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct DpSegmentHit
    {
        public uint hit;
        public DpVec3 point;
        public float distance_m;
        public uint leaf, label;
    }

    [StructLayout(LayoutKind.Sequential)]
    public struct DpBlockCheck
    {
        public uint blocked;
        public float at_length_m;
    }

    /// <summary>A live world's region and resolution (DragonPath frame: bounds_min.z is the
    /// most negative native z, i.e. −(Unity's largest z)).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct DpWorldParams
    {
        public uint struct_size;
        public DpVec3 bounds_min, bounds_max;
        public float min_voxel_m, max_leaf_m, clearance_m, ceiling_y_m;
        public uint default_label;
    }

    [StructLayout(LayoutKind.Sequential)]
    public struct DpUpdateInfo
    {
        public ulong scene_version;
        public uint nodes_rebuilt, leaves_removed, leaves_inserted;
        public float update_ms;
    }

    /// <summary>How a streaming scene chooses what to keep in memory (metres; bytes).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct DpStreamParams
    {
        public uint struct_size;
        public float radius_m, unload_margin_m;
        public ulong budget_bytes;
    }

    /// <summary>What a streaming scene holds and has done.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct DpStreamStats
    {
        public uint struct_size, regions, resident, over_budget, pending;
        public ulong resident_bytes, loaded_total, dropped_total, version;
        public float load_ms_p50, load_ms_p95, load_ms_max;
        public uint load_errors;
    }

    /// <summary>Sphere: centre a, radius. Capsule: a–b, radius. Box: centre a, half extents b, rotation.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct DpObstacle
    {
        public uint struct_size, kind;
        public DpVec3 a, b;
        public float radius_m;
        public DpQuat rotation;
    }

    /// <summary>DpLogCallback: any thread; <c>message</c> is valid during the call only. Bound by
    /// <see cref="DragonPath.DragonPathLog"/>, the one caller of dp_set_log_callback.</summary>
    [UnmanagedFunctionPointer(CallingConvention.Cdecl)]
    internal delegate void DpLogCallback(IntPtr userdata, uint level, IntPtr message);

    /// <summary>The one class with DllImports of the runtime (the Editor's bake binding is in the
    /// Editor assembly). Every entry point is Cdecl. Delegates passed to native code are not
    /// public: IL2CPP can only marshal static methods marked <c>[AOT.MonoPInvokeCallback]</c>, so
    /// the package passes only its own.</summary>
    public static class NativeMethods
    {
        public const string Lib = "dragonpath";
        /// <summary>The ABI these bindings were written against (DP_ABI_VERSION).</summary>
        public const uint AbiVersion = 4;

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern uint dp_abi_version();
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern IntPtr dp_version_string();
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern IntPtr dp_status_string(uint status);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_last_error_message([Out] byte[] buf, UIntPtr cap, out UIntPtr len);
        /// <summary>Set and cleared only by <see cref="DragonPath.DragonPathLog"/> (it keeps the delegate alive).</summary>
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] internal static extern DpStatus dp_set_log_callback(DpLogCallback callback, IntPtr userdata);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_load_memory(byte[] data, UIntPtr len, out SceneHandle scene);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_load_file(byte[] utf8Path, out SceneHandle scene);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_save(SceneHandle scene, byte[] utf8Path);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern void dp_scene_free(IntPtr scene);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_info(SceneHandle scene, ref DpSceneInfo info);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_action_name(SceneHandle scene, uint index, [Out] byte[] buf, UIntPtr cap, out UIntPtr len);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_label_name(SceneHandle scene, uint index, [Out] byte[] buf, UIntPtr cap, out UIntPtr len);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_find_action(SceneHandle scene, byte[] utf8Name, out uint index);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_compatibility_at(SceneHandle scene, DpVec3 point, uint action, out float value);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_export_surface_leaves(SceneHandle scene, IntPtr pose, uint action, [Out] DpLeafInfo[] leaves, UIntPtr cap, out UIntPtr count);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_query_point(SceneHandle scene, DpVec3 p, float clearanceCapM, out DpPointInfo info);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_first_hit(SceneHandle scene, DpVec3 from, DpVec3 to, out DpSegmentHit hit);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_geo_frame(SceneHandle scene, out DpGeoFrame frame);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_geo_to_scene(SceneHandle scene, double latDeg, double lonDeg, double heightM, out DpVec3d point);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_scene_to_geo(SceneHandle scene, DpVec3d point, out DpGeoFrame geo);
        /// <summary>The frame by reference; <see cref="dp_scene_without_geo_frame"/> passes NULL (none).</summary>
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_with_geo_frame(SceneHandle scene, ref DpGeoFrame frame, out SceneHandle result);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl, EntryPoint = "dp_scene_with_geo_frame")] public static extern DpStatus dp_scene_without_geo_frame(SceneHandle scene, IntPtr noFrame, out SceneHandle result);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_planner_params_default(out DpPlannerParams p);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_planner_create(SceneHandle scene, ref DpPlannerParams p, out PlannerHandle planner);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_planner_create_live(WorldHandle world, ref DpPlannerParams p, out PlannerHandle planner);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_planner_check_result(PlannerHandle planner, ResultHandle result, float fromLengthM, out DpBlockCheck check);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern void dp_planner_free(IntPtr planner);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_planner_set_story(PlannerHandle planner, uint[] actions, UIntPtr count, DpVec3[] fixedPositions, byte[] fixedMask);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_planner_request_replan(PlannerHandle planner, ref DpReplanRequest request, out ulong ticket);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_planner_poll(PlannerHandle planner, ulong ticket, out uint state);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_planner_wait(PlannerHandle planner, ulong ticket, uint timeoutMs, out uint state);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_planner_cancel(PlannerHandle planner, ulong ticket);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_planner_take_result(PlannerHandle planner, ulong ticket, out ResultHandle result);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern void dp_result_free(IntPtr result);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_result_control_points(ResultHandle result, [Out] DpVec3[] points, UIntPtr cap, out UIntPtr count);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_result_waypoints(ResultHandle result, [Out] DpWaypoint[] waypoints, UIntPtr cap, out UIntPtr count);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_result_dropped_steps(ResultHandle result, [Out] uint[] steps, UIntPtr cap, out UIntPtr count);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_result_costs(ResultHandle result, out DpCostBreakdown costs);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_result_metrics(ResultHandle result, out DpPlanMetrics metrics);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_result_evaluate(ResultHandle result, float t, out DpVec3 position, out DpVec3 tangent);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_result_evaluate_at_length(ResultHandle result, float s, out DpVec3 position, out DpVec3 tangent);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_result_length(ResultHandle result, out float length);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_result_length_at(ResultHandle result, float t, out float length);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_result_length_nearest(ResultHandle result, DpVec3 point, out float length, out float distance);

        // Scenes stored by region and streamed (the run half, in every build).
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_scene_save_regions(SceneHandle scene, byte[] pathUtf8, float regionSizeM);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_stream_params_default(out DpStreamParams p);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_stream_open(byte[] pathUtf8, ref DpStreamParams p, out StreamHandle stream);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern void dp_stream_free(IntPtr stream);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_stream_set_focus(StreamHandle stream, DpVec3 position);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_stream_stats(StreamHandle stream, ref DpStreamStats stats);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_stream_wait_settled(StreamHandle stream, uint timeoutMs, out uint settled);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_stream_scene(StreamHandle stream, out SceneHandle scene);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_planner_create_streaming(StreamHandle stream, ref DpPlannerParams p, out PlannerHandle planner);

        // Live worlds (cargo feature `live`, in every default and headset build).
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_world_params_default(out DpWorldParams p);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_world_create(ref DpWorldParams p, out WorldHandle world);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern void dp_world_free(IntPtr world);
        /// <summary>positions: 3 floats per vertex (DragonPath frame); indices: 3 per triangle
        /// (int and uint32_t share their bits; negative ones are refused as out of range);
        /// labels: one per triangle, or null for the world's default.</summary>
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_world_update_chunk(WorldHandle world, ulong chunkId, float[] positions, uint vertexCount, int[] indices, uint triangleCount, byte[] labels, out DpUpdateInfo info);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_world_remove_chunk(WorldHandle world, ulong chunkId, out DpUpdateInfo info);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_world_set_obstacle(WorldHandle world, ulong obstacleId, ref DpObstacle obstacle);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_world_remove_obstacle(WorldHandle world, ulong obstacleId);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_world_scene(WorldHandle world, out SceneHandle scene);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_world_versions(WorldHandle world, out ulong sceneVersion, out ulong obstacleVersion);
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)] public static extern DpStatus dp_world_query_point(WorldHandle world, DpVec3 p, float clearanceCapM, out DpPointInfo info);
    }

    /// <summary>Owns a DpScene*; freed exactly once by the runtime.</summary>
    public sealed class SceneHandle : SafeHandle
    {
        public SceneHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }
        protected override bool ReleaseHandle() { NativeMethods.dp_scene_free(handle); return true; }
    }

    /// <summary>Owns a DpPlanner*: freeing it cancels and joins its worker.</summary>
    public sealed class PlannerHandle : SafeHandle
    {
        public PlannerHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }
        protected override bool ReleaseHandle() { NativeMethods.dp_planner_free(handle); return true; }
    }

    /// <summary>Owns a DpWorld*; planners created on it keep the world alive.</summary>
    public sealed class WorldHandle : SafeHandle
    {
        public WorldHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }
        protected override bool ReleaseHandle() { NativeMethods.dp_world_free(handle); return true; }
    }

    /// <summary>Owns a DpStream*; planners created on it keep the stream alive.</summary>
    public sealed class StreamHandle : SafeHandle
    {
        public StreamHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }
        protected override bool ReleaseHandle() { NativeMethods.dp_stream_free(handle); return true; }
    }

    /// <summary>Owns a DpResult*.</summary>
    public sealed class ResultHandle : SafeHandle
    {
        public ResultHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }
        protected override bool ReleaseHandle() { NativeMethods.dp_result_free(handle); return true; }
    }
}
