// What the bindings hand to Unity code in Unity's frame: a scene's bounds (z negated, so min and
// max z swap) and a plan's waypoints (positions and look directions).
using System;
using DragonPath;
using DragonPath.Native;
using UnityEngine;

static class UnityFrameTests
{
    static void Expect(bool ok, string what) { BindingTests.Expect(ok, what); }

    static DpVec3 V(float x, float y, float z) { DpVec3 v; v.x = x; v.y = y; v.z = z; return v; }

    static bool Near(Vector3 a, Vector3 b, float eps) { return Vector3.Distance(a, b) <= eps; }

    static void BoundsSwapZ()
    {
        var b = Frame.FromNative(V(-1, 0, 2), V(3, 4, 5));
        Expect(Near(b.min, new Vector3(-1, 0, -5), 1e-6f) && Near(b.max, new Vector3(3, 4, -2), 1e-6f),
            "native z 2…5 is Unity z −5…−2: min and max z swap (" + b.min + " " + b.max + ")");
        Expect(b.size.x == 4f && b.size.y == 4f && b.size.z == 3f, "positive size on every axis (" + b.size + ")");
        Expect(b.Contains(Frame.FromNative(V(0, 1, 4.5f))) && !b.Contains(Frame.FromNative(V(0, 1, -4.5f))),
            "a native point inside is inside in Unity, its z mirror is not");
        // Control: converting each corner alone gives a box of negative depth that holds nothing.
        var naive = new Bounds();
        naive.SetMinMax(Frame.FromNative(V(-1, 0, 2)), Frame.FromNative(V(3, 4, 5)));
        Expect(naive.size.z < 0f && !naive.Contains(Frame.FromNative(V(0, 1, 4.5f))), "control: corners converted alone are not a box");
    }

    static void SceneBounds(SceneData scene)
    {
        var info = scene.Info;
        var b = scene.UnityBounds;
        Expect(b.min.z == -info.bounds_max.z && b.max.z == -info.bounds_min.z && b.min.x == info.bounds_min.x && b.max.y == info.bounds_max.y,
            "SceneData.UnityBounds: the info's bounds, z negated and swapped (" + b.min + " " + b.max + ")");
        uint swim = scene.FindAction("swim");
        UIntPtr n;
        NativeMethods.dp_scene_export_surface_leaves(scene.Handle, IntPtr.Zero, swim, null, UIntPtr.Zero, out n);
        var leaves = new DpLeafInfo[(int)n];
        Dp.Check(NativeMethods.dp_scene_export_surface_leaves(scene.Handle, IntPtr.Zero, swim, leaves, n, out n));
        int outside = 0;
        float minZ = float.MaxValue, maxZ = float.MinValue;
        foreach (var l in leaves)
        {
            var c = Frame.FromNative(l.center);
            if (!b.Contains(c)) outside++;
            minZ = Math.Min(minZ, c.z);
            maxZ = Math.Max(maxZ, c.z);
        }
        Expect(leaves.Length > 100 && outside == 0, "every surface leaf's centre (Unity frame) is inside UnityBounds (" + outside + " of " + leaves.Length + " outside)");
        Expect(maxZ - minZ > 0.5f * b.size.z, "the leaves span the bounds' depth (" + minZ + "…" + maxZ + " in " + b.min.z + "…" + b.max.z + ")");
    }

    static void LookDirections()
    {
        // Native yaw 0 looks along −Z (Unity +Z), yaw 90 along −X (Unity −X), pitch up is up.
        Expect(Near(Frame.LookDirection(0, 0), new Vector3(0, 0, 1), 1e-6f), "native yaw 0 looks along Unity +Z");
        Expect(Near(Frame.LookDirection(90, 0), new Vector3(-1, 0, 0), 1e-6f), "native yaw 90 looks along Unity −X");
        var up = Frame.LookDirection(30, 90);
        Expect(Near(up, new Vector3(0, 1, 0), 1e-6f), "pitch 90 looks straight up");
        Waypoint w = default(Waypoint);
        w.LookDirection = Frame.LookDirection(90, 30);
        Expect(Math.Abs(w.LookYawDeg + 90f) < 1e-3f && Math.Abs(w.LookPitchDeg - 30f) < 1e-3f,
            "Unity heading −90 (Quaternion.Euler(0, −90, 0) * forward is −X), pitch 30 (" + w.LookYawDeg + ", " + w.LookPitchDeg + ")");
    }

    /// <summary>A real plan from an eye away from the origin: each waypoint's Unity position is the
    /// native one with z negated, and its look direction points from the eye to it.</summary>
    static void PlanWaypoints(SceneData scene)
    {
        var eye = new Vector3(3, 2, -4);
        using (var planner = new Planner(scene))
        {
            planner.SetStory(new[] { scene.FindAction("sleep"), scene.FindAction("sit"), scene.FindAction("swim") });
            var t = planner.Request(BindingTests.UserPose(eye, 30f), false, Vector3.zero, Vector3.zero, 0);
            Expect(planner.Wait(t, 60000) == DpJobState.Done, "plan from an eye off the origin");
            using (var plan = planner.TakeResult(t))
            {
                var u = plan.UnityWaypoints;
                Expect(u.Length == plan.Waypoints.Length && u.Length == 3, "a Unity waypoint per native one");
                float worst = 0f;
                for (int i = 0; i < u.Length; i++)
                {
                    var nw = plan.Waypoints[i];
                    Expect(u[i].Position.x == nw.position.x && u[i].Position.y == nw.position.y && u[i].Position.z == -nw.position.z,
                        "waypoint " + i + ": position with z negated");
                    Expect(u[i].Action == nw.action && u[i].Step == (int)nw.step && u[i].ArcLength == plan.WaypointLengths[i],
                        "waypoint " + i + ": action, step and arc length carried");
                    var toIt = u[i].Position - eye;
                    worst = Math.Max(worst, Vector3.Angle(u[i].LookDirection, toIt));
                    Expect(Math.Abs(u[i].LookDirection.magnitude - 1f) < 1e-4f, "waypoint " + i + ": a unit look direction");
                }
                Console.WriteLine("waypoint looks: worst " + worst + "° from eye-to-waypoint");
                Expect(worst < 1f, "each look direction points from the eye to its waypoint (worst " + worst + "°)");
                var reg = new SceneRegistration(new Vector3(10, 0, 0), Quaternion.AngleAxisY(90f));
                var w = u[0].InWorld(reg);
                Expect(Near(w.Position, reg.FromLocalPoint(u[0].Position), 1e-5f) && Near(w.LookDirection, reg.FromLocalDirection(u[0].LookDirection), 1e-5f),
                    "InWorld places the position and turns the look with the root");
            }
        }
    }

    public static void Run(SceneData scene)
    {
        BoundsSwapZ();
        SceneBounds(scene);
        LookDirections();
        PlanWaypoints(scene);
    }
}
