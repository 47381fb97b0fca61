// The live world under Mono against the real library: the C test's lawn, wall and pond built in
// Unity's frame (the wall at Unity +z, so a mirrored conversion would miss it), point and segment
// queries, obstacles (a rotated box checks the quaternion conversion), a live planner and its
// blocked check, the error paths, and no managed allocation in the per-frame calls; then
// SpatialMapCore and the DragonPathSpatialMap component fed like an ARMeshManager feeds them.
using System;
using System.Collections.Generic;
using System.Reflection;
using DragonPath;
using DragonPath.Native;
using UnityEngine;

static class WorldTests
{
    static void Expect(bool ok, string what) { BindingTests.Expect(ok, what); }

    static void Throws<T>(Action a, Func<T, bool> check, string what) where T : Exception
    {
        try { a(); Expect(false, what + " (no exception)"); }
        catch (T e) { Expect(check(e), what + ": " + e.Message); }
        catch (Exception e) { Expect(false, what + ": wrong exception " + e.GetType() + " " + e.Message); }
    }

    static Vector3 V(float x, float y, float z) { return new Vector3(x, y, z); }

    // Unity-frame chunks (Unity winding: clockwise seen from the front; the world ignores winding).
    static readonly int[] Quad = { 0, 1, 2, 0, 2, 3 };
    static readonly Vector3[] Lawn = { V(-64, 0, -64), V(-64, 0, 64), V(64, 0, 64), V(64, 0, -64) };
    static readonly Vector3[] Wall = { V(-8, 0, 31), V(-8, 12, 31), V(8, 12, 31), V(8, 0, 31) };
    static readonly Vector3[] Pond = { V(-30, 0.05f, 60), V(-30, 0.05f, 70), V(-20, 0.05f, 70), V(-20, 0.05f, 60) };

    static DragonPathWorld MakeWorld()
    {
        // Unity z −64..80 is the C test's native −80..64.
        var p = DragonPathWorld.DefaultParams(V(-64, -1, 80), V(64, 40, -64));
        p.min_voxel_m = 1f;
        p.max_leaf_m = 16f;
        p.clearance_m = 0.5f;
        p.ceiling_y_m = 60f;
        p.default_label = DragonPathWorld.LabelGrass;
        return new DragonPathWorld(p);
    }

    static void Feed(DragonPathWorld w)
    {
        w.UpdateChunk(1, Lawn, Quad, null);
        w.UpdateChunk(2, Wall, Quad, new[] { DragonPathWorld.LabelBuilding, DragonPathWorld.LabelBuilding });
        w.UpdateChunk(3, Pond, Quad, new[] { DragonPathWorld.LabelWater, DragonPathWorld.LabelWater });
    }

    static void Call(object o, string method)
    {
        o.GetType().GetMethod(method, BindingFlags.Instance | BindingFlags.NonPublic | BindingFlags.Public).Invoke(o, null);
    }

    static MeshFilter Filter(Vector3[] localVertices, Vector3 at, float yawDeg)
    {
        var mf = new MeshFilter();
        mf.sharedMesh = new Mesh { vertices = localVertices, triangles = (int[])Quad.Clone() };
        mf.transform.position = at;
        mf.transform.rotation = Quaternion.AngleAxisY(yawDeg);
        return mf;
    }

    /// <summary>The spatial map: a component driven by its messages, meshes as an ARMeshManager
    /// gives them (local vertices, a transform), people as Transforms.</summary>
    static void SpatialMap()
    {
        var map = new DragonPathSpatialMap();
        map.regionCenter = V(0, 19.5f, 8);
        map.regionSize = V(128, 41, 144);
        map.minVoxel = 1f;
        map.maxLeaf = 16f;
        map.label = DragonPathWorld.LabelGrass;
        var person = new Transform { position = V(5, 0, -5) };
        map.people = new[] { person, null };
        Call(map, "Awake");
        Expect(map.Core != null && map.World != null, "the spatial map made its world");
        var world = map.World;
        // The wall as a mesh of its own frame: 16 m wide along local x, turned 90° about Unity +Y
        // and placed at Unity x = 31, so it spans Unity z −8..8 (local +x → Unity −z).
        var wallLocal = new[] { V(-8, 0, 0), V(-8, 12, 0), V(8, 12, 0), V(8, 0, 0) };
        var lawn = Filter(Lawn, Vector3.zero, 0f);
        var wall = Filter(wallLocal, V(31, 0, 0), 90f);
        map.OnMeshesChanged(new List<MeshFilter> { lawn, wall }, null, null);
        Expect(map.Core.WaitIdle(60000) && map.Core.Applied == 2 && map.Core.Failed == 0, "added meshes are applied on the worker");
        using (var snap = world.Snapshot())
        {
            var h = snap.FirstHit(V(0, 5, 0), V(60, 5, 0));
            Expect(h.Hit && Math.Abs(h.Point.x - 31f) < 1.5f, "the turned wall stands at Unity x = 31: " + h.Point);
            Expect(!snap.FirstHit(V(0, 5, 12), V(60, 5, 12)).Hit, "and no wider than its 16 m");
        }
        // Updated: the wall moved 10 m further; removed: the lawn; an unknown removal is ignored.
        wall.transform.position = V(41, 0, 0);
        map.OnMeshesChanged(null, new List<MeshFilter> { wall }, new List<MeshFilter> { lawn, Filter(Lawn, Vector3.zero, 0f) });
        Expect(map.Core.WaitIdle(60000) && map.Core.Applied == 4 && map.Core.Failed == 0, "updates and removals applied: " + map.Core.Applied);
        using (var snap = world.Snapshot())
        {
            var h = snap.FirstHit(V(0, 5, 0), V(60, 5, 0));
            Expect(h.Hit && Math.Abs(h.Point.x - 41f) < 1.5f, "the updated wall moved: " + h.Point);
            Expect((snap.QueryPoint(V(0, 0.2f, 0)).flags & 1) == 0, "the removed lawn is gone");
        }
        // The mesh's whole transform applies, its scale too (Unity's TransformPoint does): twice
        // as wide, the wall spans Unity z −16..16.
        wall.transform.position = V(41, 0, 0);
        wall.transform.lossyScale = V(2, 1, 1);
        map.OnMeshesChanged(null, new List<MeshFilter> { wall }, null);
        Expect(map.Core.WaitIdle(60000) && map.Core.Failed == 0, "a scaled mesh is applied");
        using (var snap = world.Snapshot())
            Expect(snap.FirstHit(V(0, 5, 12), V(60, 5, 12)).Hit && !snap.FirstHit(V(0, 5, 20), V(60, 5, 20)).Hit,
                "a mesh's transform scales it: the wall spans z −16..16");
        wall.transform.lossyScale = V(1, 1, 1);
        // Many updates of one chunk queued at once: the last wins.
        for (int i = 0; i < 20; i++)
        {
            wall.transform.position = V(20 + i, 0, 0);
            map.OnMeshesChanged(null, new List<MeshFilter> { wall }, null);
        }
        Expect(map.Core.WaitIdle(60000), "a burst of updates settles");
        using (var snap = world.Snapshot())
        {
            var h = snap.FirstHit(V(0, 5, 0), V(60, 5, 0));
            Expect(h.Hit && Math.Abs(h.Point.x - 39f) < 1.5f, "the last update of a burst wins: " + h.Point);
        }
        // A refused mesh is reported, not thrown on the main thread.
        var errors = new List<string>();
        map.Core.OnChunkError = (id, e) => { lock (errors) errors.Add(e.Message); };
        var bad = Filter(new[] { V(0, 0, 0), V(float.NaN, 0, 0), V(1, 0, 1), V(0, 0, 1) }, Vector3.zero, 0f);
        map.OnMeshesChanged(new List<MeshFilter> { bad }, null, null);
        Expect(map.Core.WaitIdle(60000) && map.Core.Failed == 1 && errors.Count == 1 && errors[0].Contains("vertex 1 is not finite"),
            "a NaN spatial vertex is reported: " + string.Join(";", errors.ToArray()));

        // People: a capsule per Transform, moved every frame, removed when they leave the list.
        Call(map, "Update");
        var near = world.QueryPoint(V(5.5f, 1f, -5));
        Expect(Math.Abs(near.obstacle_distance_m - 0.2f) < 1e-4f && near.flyable == 0, "a person is a capsule obstacle");
        person.position = V(-5, 0, 5);
        Call(map, "Update");
        Expect(world.QueryPoint(V(5.5f, 1f, -5)).obstacle_distance_m > 10f && world.QueryPoint(V(-5, 1, 5.5f)).obstacle_distance_m < 0.25f,
            "the capsule follows the person");
        long before = GC.GetTotalMemory(true);
        for (int i = 0; i < 5000; i++) { person.position = V(-5, 0, 5 + i * 1e-4f); Call0(map); }
        long after = GC.GetTotalMemory(false);
        Expect(after - before < 4096, "people updates allocate nothing (" + (after - before) + " bytes)");
        map.people = new Transform[0];
        Call(map, "Update");
        Expect(float.IsPositiveInfinity(world.QueryPoint(V(-5, 1, 5.5f)).obstacle_distance_m), "a person who left is no obstacle");

        // A planner on the map's world; destroying the map stops its worker and frees its world.
        using (var planner = new Planner(world))
        {
            Call(map, "OnDestroy");
            Expect(map.Core == null && map.World == null, "destroyed");
            Throws<ObjectDisposedException>(() => world.QueryPoint(V(0, 1, 0)), e => true, "the map's world is freed with it");
        }
    }

    /// <summary>Holds <paramref name="core"/>'s worker inside a chunk update (its error callback
    /// blocks on a bad chunk) with a lawn chunk (8) queued behind; set the returned event to let go.</summary>
    static System.Threading.ManualResetEvent HoldTheWorker(SpatialMapCore core)
    {
        var inside = new System.Threading.ManualResetEvent(false);
        var release = new System.Threading.ManualResetEvent(false);
        core.OnChunkError = (id, e) => { inside.Set(); release.WaitOne(); };
        core.Submit(7, new[] { V(0, 0, 0), V(float.NaN, 0, 0), V(1, 0, 1) }, new[] { 0, 1, 2 }, null);
        Expect(inside.WaitOne(60000), "the worker is busy with a chunk");
        core.Submit(8, Lawn, Quad, null);
        return release;
    }

    /// <summary>Disposes <paramref name="core"/> on a background thread that sets <paramref name="done"/> after.</summary>
    static System.Threading.Thread DisposeElsewhere(SpatialMapCore core, System.Threading.ManualResetEvent done)
    {
        var t = new System.Threading.Thread(() => { core.Dispose(); done.Set(); }) { IsBackground = true };
        t.Start();
        return t;
    }

    /// <summary>Disposing (OnDestroy on the main thread) does not wait for a chunk update in
    /// progress: the worker is held inside one (its error callback blocks), Dispose must still
    /// return, the owned world must be unusable at once, and the chunk queued behind is dropped.</summary>
    static void DisposeDoesNotWaitForTheWorker()
    {
        var core = new SpatialMapCore(MakeWorld(), true);
        var world = core.World;
        var release = HoldTheWorker(core);
        var returned = new System.Threading.ManualResetEvent(false);
        var t = DisposeElsewhere(core, returned);
        Expect(returned.WaitOne(20000), "Dispose returns while the worker is busy");
        Throws<ObjectDisposedException>(() => world.QueryPoint(V(0, 1, 0)), e => true, "the owned world is disposed at once");
        release.Set();
        Expect(t.Join(60000), "the disposing thread ends");
        Expect(core.WaitIdle(60000) && core.Applied == 0 && core.Failed == 1, "the worker stops; the chunk queued behind is dropped (" + core.Applied + " applied)");
        Throws<ObjectDisposedException>(() => core.Submit(9, Lawn, Quad, null), e => true, "a disposed map takes no chunks");

        // The free a native call in flight defers: a reference held as the P/Invoke marshaler
        // holds one around dp_world_update_chunk. Meanwhile another call sees the live world or
        // is refused (.NET closes the handle at once, Mono 6.8 once the reference goes), never
        // freed memory; after, every call is refused.
        var held = MakeWorld();
        var heldCore = new SpatialMapCore(held, true);
        bool added = false;
        held.Handle.DangerousAddRef(ref added);
        heldCore.Dispose();
        try { held.QueryPoint(V(0, 1, 0)); } catch (ObjectDisposedException) { }
        Expect(added, "a reference was taken");
        held.Handle.DangerousRelease(); // the native free happens here
        Expect(held.Handle.IsClosed, "released and closed");
        Throws<ObjectDisposedException>(() => held.QueryPoint(V(0, 1, 0)), e => true, "refused once freed");

        // A world that stays the caller's is waited for: once Dispose returns, nothing changes it.
        using (var own = MakeWorld())
        {
            var mine = new SpatialMapCore(own, false);
            var go = HoldTheWorker(mine);
            var done = new System.Threading.ManualResetEvent(false);
            var d = DisposeElsewhere(mine, done);
            Expect(!done.WaitOne(300), "Dispose of a core that does not own its world waits for the worker");
            go.Set();
            Expect(done.WaitOne(60000) && d.Join(60000), "and returns once it is done");
            Expect(mine.Applied == 0 && (own.QueryPoint(V(0, 0.2f, 0)).flags & 1) == 0, "the chunk queued behind never landed");
            own.UpdateChunk(8, Lawn, Quad, null);
            Expect((own.QueryPoint(V(0, 0.2f, 0)).flags & 1) != 0, "(the probe sees the lawn when it lands)");
        }
    }

    static readonly MethodInfo s_update = typeof(DragonPathSpatialMap).GetMethod("Update", BindingFlags.Instance | BindingFlags.NonPublic);
    static readonly object[] s_none = new object[0];
    static void Call0(DragonPathSpatialMap map) { s_update.Invoke(map, s_none); }

    /// <summary>StoryDirector on a live planner: a ball put on the flown curve ahead of the
    /// creature triggers one handover replan whose result is not blocked; a world changing away
    /// from the curve costs a check per frame and no allocation.</summary>
    static void DirectorReplansWhenBlocked()
    {
        using (var world = MakeWorld())
        {
            Feed(world);
            DpPlannerParams pp;
            Dp.Check(NativeMethods.dp_planner_params_default(out pp));
            pp.seed = 3;
            using (var planner = new Planner(world, pp))
            using (var flight = new StoryFlight())
            {
                using (var snap = world.Snapshot()) planner.SetStory(new[] { snap.FindAction("sit"), snap.FindAction("swim") });
                ulong v0 = planner.WorldVersion;
                world.SetSphere(5, V(-50, 5, -50), 0.2f);
                Expect(planner.WorldVersion == v0 + 1, "a live planner's world version follows its world (" + v0 + ", " + planner.WorldVersion + ")");
                world.RemoveObstacle(5);
                flight.Speed = 3f;
                var director = new StoryDirector(planner, flight, 2);
                director.HandoverLeadMs = 300f;
                float blockedAt = -1f;
                int landed = 0;
                director.Blocked += s => blockedAt = s;
                director.PlanReady += r => landed++;
                var user = V(0, 1.7f, 0);
                var pose = BindingTests.UserPose(user, 180f); // facing away from the pond: a long flight to it
                var clock = System.Diagnostics.Stopwatch.StartNew();
                Action<int> waitFor = n =>
                {
                    for (int i = 0; i < 6000 && landed < n; i++)
                    {
                        director.Update(clock.Elapsed.TotalSeconds, pose, user, Vector3.forward);
                        if (landed < n) System.Threading.Thread.Sleep(10);
                    }
                };
                waitFor(1);
                Expect(landed == 1 && director.Requests == 1 && director.BlockChecks == 0, "the first plan lands, unchecked (the world stood still)");
                flight.Step(1f / 3f); // a metre along
                float d = flight.Follower.Distance, len = flight.Plan.Length;
                Expect(len - d > 8f, "a curve long enough to block ahead (" + d + " of " + len + " m)");
                float sb = d + 0.5f * (len - d);
                Vector3 ball, tan;
                flight.Plan.EvaluateAtLength(sb, out ball, out tan);
                var flown = flight.Plan;
                world.SetSphere(1, ball, 0.2f);
                Expect(planner.CheckResult(flown, d).blocked == 1, "control: the ball blocks the flown curve");
                director.Update(clock.Elapsed.TotalSeconds, pose, user, Vector3.forward);
                Expect(director.BlockChecks == 1 && director.BlockedReplans == 1 && director.Requests == 2 && director.Busy,
                    "a ball on the curve ahead: checked and replanned (" + director.BlockedReplans + " blocked replans, " + director.Requests + " requests)");
                Expect(blockedAt > sb - 0.96f && blockedAt <= sb, "blocked just before the ball (" + blockedAt + " m, ball at " + sb + " m)");
                waitFor(2);
                Expect(landed == 2 && !ReferenceEquals(flight.Plan, flown) && director.BlockedReplans == 1 && director.Requests == 2,
                    "the replan lands, once (" + director.Requests + " requests)");
                var check = planner.CheckResult(flight.Plan, flight.Follower.Distance);
                Expect(check.blocked == 0, "the new flight goes around the ball (blocked " + check.blocked + " at " + check.at_length_m + " m)");
                for (int i = 0; i < 20; i++) director.Update(clock.Elapsed.TotalSeconds, pose, user, Vector3.forward);
                Expect(director.Requests == 2 && !director.Busy, "and nothing more is requested");

                // A person moving far from the curve: a check every frame, no replan, no allocation.
                int checks = director.BlockChecks;
                long before = GC.GetTotalMemory(true);
                for (int i = 0; i < 2000; i++)
                {
                    world.SetCapsule(2, V(-50, 0, -50 + i * 1e-3f), V(-50, 1.8f, -50 + i * 1e-3f), 0.3f);
                    director.Update(clock.Elapsed.TotalSeconds, pose, user, Vector3.forward);
                }
                long after = GC.GetTotalMemory(false);
                Expect(director.BlockChecks == checks + 2000 && director.Requests == 2, "a check per world change (" + (director.BlockChecks - checks) + ")");
                Expect(after - before < 4096, "director frames with checks allocate nothing (" + (after - before) + " bytes)");
            }
        }
    }

    /// <summary>The components on a live world: a DragonPathDirector with a spatial map (no
    /// scene) plans on the map's world with the world's action names, and a ball put on the
    /// flown curve ahead raises PathBlocked, then onPathBlocked, with where, once.</summary>
    static void DirectorComponentOnSpatialMap()
    {
        var map = new DragonPathSpatialMap();
        map.regionCenter = V(0, 19.5f, 8);
        map.regionSize = V(128, 41, 144);
        map.minVoxel = 1f;
        map.maxLeaf = 16f;
        Call(map, "Awake");
        Feed(map.World);
        var fl = new DragonFlight();
        fl.speed = 3f;
        Call(fl, "Awake");
        var dir = new DragonPathDirector();
        dir.spatialMap = map;
        dir.flight = fl;
        dir.story = new[] { "sit", "swim" };
        var events = new List<string>();
        int landed = 0;
        dir.PlanReady += r => landed++;
        dir.PathBlocked += s => events.Add("cs " + s);
        dir.onPathBlocked.AddListener(s => events.Add("ue " + s));
        Camera.main = new Camera();
        Camera.main.transform.position = V(0, 1.7f, 0);
        Camera.main.transform.rotation = Quaternion.AngleAxisY(180f); // away from the pond: a long flight
        Call(dir, "OnEnable");
        var clock = System.Diagnostics.Stopwatch.StartNew();
        Action frame = () =>
        {
            Time.realtimeSinceStartup = (float)clock.Elapsed.TotalSeconds;
            Time.frameCount++;
            Call(dir, "Update");
            Call(map, "Update");
        };
        for (int i = 0; i < 6000 && landed == 0; i++) { frame(); if (landed == 0) System.Threading.Thread.Sleep(10); }
        Expect(landed == 1 && dir.Core != null && fl.Plan != null, "a director with a spatial map and no scene plans on the map's world");
        Expect(fl.Core.ActionNames != null && string.Join(",", fl.Core.ActionNames).Contains("swim"), "with the world's action names");
        fl.Core.Step(1f / 3f); // a metre along
        float d = fl.Follower.Distance, len = fl.Plan.Length;
        Expect(len - d > 8f, "a curve long enough to block ahead (" + d + " of " + len + " m)");
        float sb = d + 0.5f * (len - d);
        Vector3 ball, tan;
        fl.Plan.EvaluateAtLength(sb, out ball, out tan);
        map.World.SetSphere(1, ball, 0.2f);
        frame();
        Expect(events.Count == 2 && events[0].StartsWith("cs ") && events[1] == "ue " + events[0].Substring(3),
            "a ball on the flown curve: PathBlocked, then onPathBlocked, with the same arc length (" + string.Join(",", events.ToArray()) + ")");
        float at = events.Count > 0 ? float.Parse(events[0].Substring(3)) : -1f;
        Expect(at > sb - 0.96f && at <= sb, "blocked just before the ball (" + at + " m, ball at " + sb + " m)");
        Expect(dir.Core.BlockedReplans == 1 && dir.Core.Busy, "and a replan is running");
        for (int i = 0; i < 6000 && landed == 1; i++) { frame(); if (landed == 1) System.Threading.Thread.Sleep(10); }
        Expect(landed == 2 && events.Count == 2, "the replan lands; the event came once");
        Call(dir, "OnDestroy");
        Call(fl, "OnDestroy");
        Call(map, "OnDestroy");
    }

    public static void Run()
    {
        SpatialMap();
        DisposeDoesNotWaitForTheWorker();
        DirectorReplansWhenBlocked();
        DirectorComponentOnSpatialMap();
        var d = DragonPathWorld.DefaultParams();
        Expect(d.min_voxel_m == 0.25f && d.bounds_min.x == -32f && d.bounds_max.y == 28f, "world defaults");
        var c = DragonPathWorld.DefaultParams(V(1, 2, 3), V(-4, 5, -6));
        Expect(c.bounds_min.x == -4f && c.bounds_max.x == 1f && c.bounds_min.z == -3f && c.bounds_max.z == 6f && c.bounds_min.y == 2f,
            "bounds from Unity corners are mirrored and ordered");

        using (var world = MakeWorld())
        {
            Expect(world.SceneVersion == 1 && world.ObstacleVersion == 1, "a new world's versions");
            var empty = world.QueryPoint(V(0, 0.2f, 0));
            Expect((empty.flags & 1) == 0, "an empty world is sky");
            var u = world.UpdateChunk(1, Lawn, Quad, null);
            Expect(u.scene_version == 2 && u.nodes_rebuilt > 0 && u.leaves_inserted > 0 && u.update_ms >= 0f, "lawn chunk rebuilds nodes");
            Feed(world);
            Expect(world.SceneVersion == 5, "chunk updates count (replacing one is an update)");

            // Above the lawn: free, flyable, about 3 m clear; on it: solid grass.
            var above = world.QueryPoint(V(10, 3.5f, -10), 8f);
            Expect((above.flags & 1) == 0 && above.flyable == 1 && above.clearance_m > 1.5f && above.clearance_m < 4f &&
                   float.IsPositiveInfinity(above.obstacle_distance_m), "a point above the lawn is flyable (" + above.clearance_m + " m clear)");
            var on = world.QueryPoint(V(0, 0.2f, 0));
            Expect((on.flags & 1) != 0 && on.label == DragonPathWorld.LabelGrass && on.clearance_m == 0f, "the lawn is solid grass");

            using (var snap = world.Snapshot())
            {
                // The wall stands at Unity z = 31: towards +z it is hit at about 30 m, towards −z nothing is.
                var h = snap.FirstHit(V(0, 5, 0), V(0, 5, 60));
                Expect(h.Hit && h.Label == DragonPathWorld.LabelBuilding && Math.Abs(h.Distance - 30f) < 2.5f && h.Point.z > 27f && h.Point.z < 32f,
                    "FirstHit meets the wall along Unity +z at " + h.Point + ", " + h.Distance + " m");
                Expect(!snap.FirstHit(V(0, 5, 0), V(0, 5, -60)).Hit, "nothing along Unity −z");
                Expect(!snap.FirstHit(V(0, 20, 0), V(0, 20, 60)).Hit, "nothing over the wall");
                Expect((snap.QueryPoint(V(0, 0.2f, 0)).flags & 1) != 0, "SceneData.QueryPoint on the snapshot");
                uint swim = snap.FindAction("swim");
                float z;
                Dp.Check(NativeMethods.dp_scene_compatibility_at(snap.Handle, Frame.ToNative(V(-25, 1, 65)), swim, out z));
                Expect(z > 0.9f, "the pond (Unity z 60..70) suits swimming: " + z);
                world.RemoveChunk(2);
                Expect(snap.FirstHit(V(0, 5, 0), V(0, 5, 60)).Hit, "a snapshot does not change with the world");
                using (var snap2 = world.Snapshot()) Expect(!snap2.FirstHit(V(0, 5, 0), V(0, 5, 60)).Hit, "a new snapshot has no wall");
                world.UpdateChunk(2, Wall, Quad, new[] { DragonPathWorld.LabelBuilding, DragonPathWorld.LabelBuilding });
            }

            // Obstacles in Unity's frame.
            ulong ov = world.ObstacleVersion;
            world.SetCapsule(7, V(5, 0, -5), V(5, 1.8f, -5), 0.3f);
            var near = world.QueryPoint(V(5.5f, 1f, -5));
            Expect(Math.Abs(near.obstacle_distance_m - 0.2f) < 1e-4f && near.flyable == 0, "a person makes the point beside them unflyable");
            Expect(world.QueryPoint(V(5.5f, 1f, 5)).obstacle_distance_m > 9f, "and not the mirrored point");
            world.SetCapsule(7, V(20, 0, -5), V(20, 1.8f, -5), 0.3f);
            Expect(world.QueryPoint(V(5.5f, 1f, -5)).obstacle_distance_m > 14f, "a moved obstacle");
            world.SetSphere(8, V(0, 4, 0), 1f);
            Expect(Math.Abs(world.QueryPoint(V(0, 4, 2)).obstacle_distance_m - 1f) < 1e-4f, "a sphere obstacle");
            // A 4 × 1 × 1 box turned 30° about Unity +Y: its long axis is Unity (cos 30°, 0, −sin 30°).
            var centre = V(-5, 1, 5);
            world.SetBox(9, centre, V(2, 0.5f, 0.5f), Quaternion.AngleAxisY(30f));
            Expect(world.QueryPoint(centre + V(0.866f, 0, -0.5f) * 1.8f).obstacle_distance_m == 0f, "inside the box along its turned long axis");
            Expect(world.QueryPoint(centre + V(0.866f, 0, 0.5f) * 1.8f).obstacle_distance_m > 1f, "outside it along the mirrored axis");
            Expect(world.ObstacleVersion == ov + 4, "obstacle changes count: " + world.ObstacleVersion);
            world.RemoveObstacle(9);
            world.RemoveObstacle(8);
            world.RemoveObstacle(7);

            // A live planner plans on the world; a ball on its curve blocks it; the replan avoids it.
            DpPlannerParams pp;
            Dp.Check(NativeMethods.dp_planner_params_default(out pp));
            pp.seed = 3;
            using (var planner = new Planner(world, pp))
            using (var snap = world.Snapshot())
            {
                planner.SetStory(new[] { snap.FindAction("sit"), snap.FindAction("swim") });
                var pose = BindingTests.UserPose(V(0, 1.7f, 0), 0f);
                var t = planner.Request(pose, true, V(25, 25, 20), V(-1, 0, 0), 0);
                Expect(planner.Wait(t, 60000) == DpJobState.Done, "live plan done");
                using (var res = planner.TakeResult(t))
                {
                    var swimAt = Frame.FromNative(res.Waypoints[1].position);
                    Expect(res.Waypoints.Length == 2 && res.Waypoints[1].compatibility > 0.9f && swimAt.z > 58f && swimAt.z < 72f,
                        "the live plan swims in the pond at Unity " + swimAt);
                    Expect(planner.CheckResult(res).blocked == 0, "a fresh curve is not blocked");
                    Vector3 mid, tan;
                    res.EvaluateAtLength(0.5f * res.Length, out mid, out tan);
                    world.SetSphere(1, mid, 0.2f);
                    var check = planner.CheckResult(res);
                    Expect(check.blocked == 1 && check.at_length_m > 0.5f * res.Length - 0.96f && check.at_length_m <= 0.5f * res.Length,
                        "a ball on the curve blocks it just before the ball (" + check.at_length_m + " of " + res.Length + " m)");
                    Vector3 end;
                    res.EvaluateAtLength(res.Length, out end, out tan);
                    Expect(planner.CheckResult(res, res.Length).blocked == (Vector3.Distance(end, mid) < 0.7f ? 1u : 0u), "checked from the end");
                    Throws<DragonPathException>(() => planner.CheckResult(res, float.NaN),
                        e => e.Status == DpStatus.ErrInvalidArgument && e.Message.Contains("from_length_m"), "a NaN arc length is refused");

                    // Per-frame calls allocate nothing.
                    long before = GC.GetTotalMemory(true);
                    for (int i = 0; i < 5000; i++)
                    {
                        world.SetCapsule(2, V(i * 0.001f, 0, 3), V(i * 0.001f, 1.8f, 3), 0.3f);
                        world.SetBox(3, V(-10, 1, -10), V(1, 1, 1), Quaternion.AngleAxisY(i));
                        world.QueryPoint(V(1, 2, 3));
                        snap.QueryPoint(V(1, 2, 3));
                        snap.FirstHit(V(0, 5, 0), V(0, 5, 40));
                        if (i % 10 == 0) planner.CheckResult(res, 0.5f * res.Length);
                    }
                    long after = GC.GetTotalMemory(false);
                    Expect(after - before < 4096, "obstacle, query and check calls allocate nothing (" + (after - before) + " bytes)");
                    world.RemoveObstacle(2);
                    world.RemoveObstacle(3);
                }
                var t2 = planner.Request(pose, true, V(25, 25, 20), V(-1, 0, 0), 0);
                Expect(planner.Wait(t2, 60000) == DpJobState.Done, "replan done");
                using (var res2 = planner.TakeResult(t2)) Expect(planner.CheckResult(res2).blocked == 0, "the replan goes around the ball");
            }

            // Errors: the library's message names the problem; the world is left as it was.
            ulong sv = world.SceneVersion;
            Throws<DragonPathException>(() => world.UpdateChunk(9, Lawn, Quad, new byte[] { 0, 99 }),
                e => e.Status == DpStatus.ErrInvalidArgument && e.Message.Contains("label id 99"), "a bad label is named");
            var nan = (Vector3[])Lawn.Clone();
            nan[1].y = float.NaN;
            Throws<DragonPathException>(() => world.UpdateChunk(9, nan, Quad, null),
                e => e.Status == DpStatus.ErrInvalidArgument && e.Message.Contains("vertex 1 is not finite"), "a NaN vertex is named");
            Throws<DragonPathException>(() => world.UpdateChunk(9, Lawn, new[] { 0, 1, 4 }, null),
                e => e.Status == DpStatus.ErrInvalidArgument && e.Message.Contains("refers to vertex"), "an index past the vertices");
            Throws<DragonPathException>(() => world.UpdateChunk(9, Lawn, new[] { 0, -1, 2 }, null),
                e => e.Status == DpStatus.ErrInvalidArgument && e.Message.Contains("refers to vertex"), "a negative index");
            Throws<ArgumentException>(() => world.UpdateChunk(9, Lawn, Quad, new byte[] { 1 }), e => e.Message.Contains("1 labels for 2 triangles"), "too few labels");
            Throws<ArgumentException>(() => world.UpdateChunk(9, Lawn, new[] { 0, 1 }, null), e => e.Message.Contains("not whole triangles"), "half a triangle");
            Throws<ArgumentNullException>(() => world.UpdateChunk(9, null, Quad, null), e => true, "no vertices");
            Throws<DragonPathException>(() => world.RemoveChunk(42), e => e.Message.Contains("no chunk 42"), "an unknown chunk is named");
            Throws<DragonPathException>(() => world.RemoveObstacle(42), e => e.Message.Contains("no obstacle 42"), "an unknown obstacle is named");
            Throws<DragonPathException>(() => world.SetSphere(4, V(0, 1, 0), -1f), e => e.Message.Contains("radius"), "a negative radius");
            Throws<DragonPathException>(() => world.SetCapsule(4, V(0, float.NaN, 0), V(0, 1, 0), 0.3f), e => e.Message.Contains("not finite"), "a NaN capsule end");
            Throws<DragonPathException>(() => world.SetBox(4, V(0, 1, 0), V(1, 1, 1), default(Quaternion)), e => e.Message.Contains("rotation"), "a zero quaternion");
            Throws<DragonPathException>(() => world.QueryPoint(V(1e6f, 0, 0)), e => e.Status == DpStatus.ErrInvalidArgument, "a point outside the world");
            Expect(world.SceneVersion == sv, "failed updates leave the world alone");

            // Buffers reused across updates: only the counts given are read.
            var big = new Vector3[16];
            Array.Copy(Pond, big, 4);
            var idx = new int[30];
            Array.Copy(Quad, idx, 6);
            var lab = new byte[10];
            lab[0] = lab[1] = DragonPathWorld.LabelWater;
            for (int i = 4; i < big.Length; i++) big[i] = V(float.NaN, 0, 0);
            world.UpdateChunk(3, big, 4, idx, 6, lab);
            Expect(world.SceneVersion == sv + 1, "a chunk from the front of reused buffers");
        }

        Throws<DragonPathException>(() =>
        {
            var p = DragonPathWorld.DefaultParams();
            p.bounds_max = p.bounds_min;
            new DragonPathWorld(p).Dispose();
        }, e => e.Status == DpStatus.ErrInvalidArgument, "empty bounds");

        // A live planner keeps its world alive; a disposed world is refused, not dereferenced.
        Planner kept;
        var w2 = MakeWorld();
        Feed(w2);
        kept = new Planner(w2);
        uint sit, swim2;
        using (var s = w2.Snapshot()) { sit = s.FindAction("sit"); swim2 = s.FindAction("swim"); }
        w2.Dispose();
        Throws<ObjectDisposedException>(() => w2.QueryPoint(V(0, 1, 0)), e => true, "a disposed world is refused");
        using (kept)
        {
            kept.SetStory(new[] { sit, swim2 });
            var t = kept.Request(BindingTests.UserPose(V(0, 1.7f, 0), 0f), false, Vector3.zero, Vector3.zero, 0);
            Expect(kept.Wait(t, 60000) == DpJobState.Done, "a live planner plans after its world was disposed");
        }
    }
}
