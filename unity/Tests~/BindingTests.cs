// Tests of the C# layer under Mono against the real libdragonpath.so:
//   mono BindingTests.exe <layout.txt from tests/c/abi_layout.c> <scene.dpscene> <the same scene baked with --model>
// Prints "N passed, N failed". The native log: LogTests.cs; async scene loads: SceneLoadTests.cs;
// the live world: WorldTests.cs; the director: DirectorTests.cs; placing the scene in the world:
// RegistrationTests.cs; the geo frame: GeoTests.cs; the components' attributes: ConventionTests.cs; bounds and waypoints in Unity's frame:
// UnityFrameTests.cs; the inspector drop-downs' choices: ChoiceTests.cs; compatibility from the
// engine's photographs and models: CompatibilityTests.cs.
using System;
using System.Collections.Generic;
using System.IO;
using System.Runtime.InteropServices;
using DragonPath;
using DragonPath.Native;
using UnityEngine;

static class BindingTests
{
    static int passed, failed;

    internal static void Expect(bool ok, string what)
    {
        if (ok) passed++;
        else { failed++; Console.Error.WriteLine("FAILED: " + what); }
    }

    static void Throws<T>(Action a, Func<T, bool> check, string what) where T : Exception
    {
        try { a(); Expect(false, what + " (no exception)"); }
        catch (T e) { Expect(check(e), what + ": " + e.Message); }
        catch (Exception e) { Expect(false, what + ": wrong exception " + e.GetType() + " " + e.Message); }
    }

    static Type Find(string name) { return typeof(DpVec3).Assembly.GetType("DragonPath.Native." + name); }

    static void Layout(string path)
    {
        foreach (var line in File.ReadAllLines(path))
        {
            var p = line.Split(' ');
            var t = Find(p[0]);
            if (t == null) { Expect(false, "no C# struct " + p[0]); continue; }
            if (p[1] == "sizeof") Expect(Marshal.SizeOf(t) == int.Parse(p[2]), p[0] + " size C " + p[2] + " C# " + Marshal.SizeOf(t));
            else
            {
                var field = p[1] == "fixed" ? "fixed_" : p[1];
                var off = (int)Marshal.OffsetOf(t, field);
                Expect(off == int.Parse(p[2]), p[0] + "." + field + " offset C " + p[2] + " C# " + off);
            }
        }
    }

    internal static DpPose UserPose(Vector3 at, float yawDeg)
    {
        return Dp.Pose(at, Quaternion.AngleAxisY(yawDeg), 29f, 1.52f, 0.1f, 500f);
    }

    static void Main(string[] args)
    {
        Layout(args[0]);
        var bytes = File.ReadAllBytes(args[1]);

        // ABI check and errors with the native text.
        Dp.EnsureAbi();
        Throws<DragonPathException>(() => Dp.EnsureAbi(999), e => e.Message.Contains("ABI version 999"), "ABI mismatch is explained");
        Throws<DragonPathException>(() => SceneData.FromBytes(new byte[] { 1, 2, 3, 4, 5 }), e => e.Status == DpStatus.ErrCorruptData, "bad bytes");
        var corrupt = (byte[])bytes.Clone();
        corrupt[corrupt.Length / 2] ^= 0x20;
        Throws<DragonPathException>(() => SceneData.FromBytes(corrupt), e => e.Status == DpStatus.ErrCorruptData && e.Message.Contains("checksum"), "flipped byte");

        using (var scene = SceneData.FromBytes(bytes))
        {
            var info = scene.Info;
            Expect(info.leaf_count > 1000 && info.action_count == 5, "scene info " + info.leaf_count);
            Throws<DragonPathException>(() => scene.FindAction("dance"), e => e.Status == DpStatus.ErrInvalidArgument && e.Message.Contains("dance"), "unknown action names itself");

            // Handedness: Unity yaw 90° looks along +X; the native side must see leaves at +X.
            var eye = new Vector3(0, 20, 0);
            var pose = UserPose(eye, 90f);
            uint swim = scene.FindAction("swim");
            UIntPtr n;
            NativeMethods.dp_scene_export_surface_leaves(scene.Handle, IntPtr.Zero, swim, null, UIntPtr.Zero, out n);
            var leaves = new DpLeafInfo[(int)n];
            var poseMem = Marshal.AllocHGlobal(Marshal.SizeOf(typeof(DpPose)));
            Marshal.StructureToPtr(pose, poseMem, false);
            Dp.Check(NativeMethods.dp_scene_export_surface_leaves(scene.Handle, poseMem, swim, leaves, n, out n));
            Marshal.FreeHGlobal(poseMem);
            int ahead = 0, behind = 0, right = 0;
            foreach (var l in leaves)
            {
                var c = Frame.FromNative(l.center);
                if (l.visibility > 0.5f)
                {
                    if (c.x > 0) ahead++; else behind++;
                    if (c.z < 0) right++;
                }
            }
            Expect(ahead > 10 && behind == 0, "seen leaves lie along Unity +X: ahead " + ahead + " behind " + behind);
            var v = new Vector3(1, 2, 3);
            var back = Frame.FromNative(Frame.ToNative(v));
            Expect(Frame.ToNative(v).z == -3f && back.x == 1f && back.z == 3f, "z is mirrored once");

            // Plan, read, follow.
            using (var planner = new Planner(scene))
            {
                planner.SetStory(new[] { scene.FindAction("sleep"), scene.FindAction("sit"), swim });
                var ticket = planner.Request(UserPose(new Vector3(0, 2, 0), 0f), false, Vector3.zero, Vector3.zero, 0);
                Expect(planner.Wait(ticket, 60000) == DpJobState.Done, "plan done");
                using (var plan = planner.TakeResult(ticket))
                {
                    Expect(plan.Length > 0 && plan.Waypoints.Length == 3, "three waypoints");
                    var f = new CurveFollower();
                    f.SetPlan(plan);
                    var reached = new List<int>();
                    Action<int> onWp = i => reached.Add(i);
                    var last = f.Position;
                    float maxStep = 0;
                    int steps = 0;
                    while (!f.Finished && steps++ < 100000)
                    {
                        f.Step(0.05f, 8f, onWp);
                        maxStep = Math.Max(maxStep, Vector3.Distance(last, f.Position));
                        last = f.Position;
                    }
                    Expect(f.Finished, "follower reaches the end");
                    Expect(reached.Count == 3 && reached[0] == 0 && reached[2] == 2, "waypoint events in order: " + string.Join(",", reached));
                    Expect(maxStep <= 0.4f + 0.05f, "constant speed: no step longer than speed × dt (" + maxStep + ")");
                    Vector3 end, tan;
                    plan.EvaluateAtLength(plan.Length, out end, out tan);
                    Expect(Vector3.Distance(end, f.Position) < 1e-3f, "ends at the curve's end");
                    var wpEnd = Frame.FromNative(plan.Waypoints[2].position);
                    Expect(Vector3.Distance(wpEnd, end) < 0.05f, "the curve ends at the last waypoint");

                    // Latency-aware handover: fly this plan at 3 m/s, request from its middle, take the
                    // result 250 ms later and resume where the creature is: no jump.
                    float s0 = 0.5f * plan.Length;
                    var th = planner.RequestHandover(UserPose(new Vector3(1, 2, 0), 0f), plan, s0, 3f, 1, 300f);
                    Expect(planner.Wait(th, 60000) == DpJobState.Done, "handover plan done");
                    using (var next = planner.TakeResult(th))
                    {
                        Vector3 now, nowDir, at, atDir;
                        plan.EvaluateAtLength(s0 + 0.75f, out now, out nowDir);
                        float off;
                        float resume = next.NearestLength(now, out off);
                        var g = new CurveFollower();
                        g.SetPlan(next, resume);
                        next.EvaluateAtLength(resume, out at, out atDir);
                        Expect(off < 0.01f && Vector3.Distance(g.Position, now) < 0.01f && Math.Abs(resume - 0.75f) < 0.02f,
                            "handover resumes where the creature is (" + off + " m off, at " + resume + " m)");
                        Expect(Vector3.Angle(nowDir, atDir) < 2f, "and flies on the same way (" + Vector3.Angle(nowDir, atDir) + "°)");
                        Expect(g.Reached == 0, "no waypoint of the new plan before the resume point");
                        Throws<DragonPathException>(() => next.NearestLength(new Vector3(float.NaN, 0, 0), out off),
                            e => e.Status == DpStatus.ErrInvalidArgument, "a NaN point is refused");
                        Throws<DragonPathException>(() => planner.RequestHandover(UserPose(Vector3.zero, 0f), plan, s0, -1f, 1),
                            e => e.Status == DpStatus.ErrInvalidArgument && e.Message.Contains("speed"), "a negative speed is refused");
                    }

                    // Per-frame calls allocate nothing.
                    long before = GC.GetTotalMemory(true);
                    for (int i = 0; i < 20000; i++)
                    {
                        Vector3 p, d;
                        plan.EvaluateAtLength(i * 0.01f, out p, out d);
                        planner.Poll(ticket);
                    }
                    long after = GC.GetTotalMemory(false);
                    Expect(after - before < 4096, "per-frame calls allocate nothing (" + (after - before) + " bytes)");
                }

                // Many replans: managed memory does not grow.
                // Two windows of 50: a leak grows both; the runtime taking one more heap chunk
                // (64 KiB steps under Mono) grows only one.
                long start = 0, middle = 0;
                for (int k = 0; k < 120; k++)
                {
                    if (k == 20) start = GC.GetTotalMemory(true);
                    if (k == 70) middle = GC.GetTotalMemory(true);
                    var t = planner.Request(UserPose(new Vector3(k % 7, 2, 0), k * 3f), false, Vector3.zero, Vector3.zero, 0);
                    while (planner.Poll(t) < DpJobState.Done) System.Threading.Thread.Sleep(1);
                    using (var r = planner.TakeResult(t)) Expect(r.Waypoints.Length == 3, "replan " + k);
                }
                long after100 = GC.GetTotalMemory(true);
                long grown = Math.Min(middle - start, after100 - middle);
                Expect(grown < 64 * 1024, "50 replans grow managed memory by " + grown + " bytes in both windows");
                Throws<DragonPathException>(() => planner.Poll(987654321), e => e.Status == DpStatus.ErrUnknownTicket, "stale ticket");
            }
            var disposed = SceneData.FromBytes(bytes);
            disposed.Dispose();
            Throws<ObjectDisposedException>(() => disposed.FindAction("sit"), e => true, "a disposed handle is refused, not dereferenced");
        }

        var trig = new ReplanTrigger();
        Expect(trig.Check(Vector3.zero, Vector3.forward), "first check replans");
        Expect(!trig.Check(new Vector3(0.5f, 0, 0), Vector3.forward), "half a metre does not");
        Expect(trig.Check(new Vector3(1.1f, 0, 0), Vector3.forward), "a metre does");
        Expect(trig.Check(new Vector3(1.1f, 0, 0), new Vector3(0.5f, 0, 0.86f)), "a 30° turn does");

        using (var scene = SceneData.FromBytes(bytes)) LogTests.Run(scene);
        SceneLoadTests.Run(bytes, args[1]);
        WorldTests.Run();
        StreamTests.Run(bytes);
        DirectorTests.Run(bytes, args[1]);
        RegistrationTests.Run(bytes, args[1]);
        GeoTests.Run(bytes);
        ConventionTests.Run();
        using (var scene = SceneData.FromBytes(bytes)) UnityFrameTests.Run(scene);
        using (var scene = SceneData.FromBytes(bytes)) ChoiceTests.Run(bytes, scene);
        CompatibilityTests.Run(bytes, args[2]);

        Console.WriteLine(passed + " passed, " + failed + " failed");
        Environment.Exit(failed == 0 ? 0 : 1);
    }
}
