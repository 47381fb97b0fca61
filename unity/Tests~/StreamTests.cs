// The streaming scene under Mono against the real library: the small scene saved by region,
// streamed around a focus given in Unity's frame, a planner on it, and the error paths.
using System;
using System.IO;
using DragonPath;
using DragonPath.Native;
using UnityEngine;

static class StreamTests
{
    static void Expect(bool ok, string what) { BindingTests.Expect(ok, what); }

    internal static void Run(byte[] bytes)
    {
        var path = Path.Combine(Path.GetTempPath(), "dp-mono-stream-" + System.Diagnostics.Process.GetCurrentProcess().Id + ".dpscene");
        uint leaves;
        uint sit;
        using (var scene = SceneData.FromBytes(bytes))
        {
            DragonPathStream.SaveRegions(scene, path, 16f);
            leaves = scene.Info.leaf_count;
            sit = scene.FindAction("sit");
        }
        var p = DragonPathStream.DefaultParams();
        Expect(p.radius_m > 250f && p.budget_bytes == 256UL << 20, "stream defaults");
        p.radius_m = 40f;
        try
        {
            var bad = p;
            bad.radius_m = float.NaN;
            new DragonPathStream(path, bad).Dispose();
            Expect(false, "a NaN radius throws");
        }
        catch (DragonPathException e) { Expect(e.Status == DpStatus.ErrInvalidArgument && e.Message.Contains("radius_m"), "a NaN radius throws naming the field: " + e.Message); }
        try
        {
            new DragonPathStream(path + ".missing", p).Dispose();
            Expect(false, "a missing file throws");
        }
        catch (DragonPathException e) { Expect(e.Status == DpStatus.ErrIo, "a missing file is an I/O error: " + e.Message); }

        using (var stream = new DragonPathStream(path, p))
        {
            Expect(stream.Stats.resident == 0 && stream.Stats.regions > 8, "nothing loaded before a focus");
            // The user 10 m along Unity +z: the native focus is at −10 (Frame mirrors z).
            stream.SetFocus(new Vector3(0f, 1.7f, 10f));
            Expect(stream.WaitSettled(60000), "the stream settles");
            var st = stream.Stats;
            Expect(st.resident > 0 && st.resident < st.regions && st.load_errors == 0, "only regions near the focus: " + st.resident + " of " + st.regions);
            using (var snap = stream.Snapshot()) Expect(snap.Info.leaf_count < leaves, "the snapshot holds less than the scene");
            long before = GC.GetAllocatedBytesForCurrentThread();
            for (int i = 0; i < 100; i++) stream.SetFocus(new Vector3(0f, 1.7f, 10f + 0.01f * i));
            Expect(GC.GetAllocatedBytesForCurrentThread() - before == 0, "SetFocus allocates nothing");
            using (var planner = new Planner(stream))
            {
                planner.SetStory(new[] { sit });
                var t = planner.Request(BindingTests.UserPose(new Vector3(0f, 1.7f, 10f), 0f), false, Vector3.zero, Vector3.zero, 0);
                Expect(planner.Wait(t, 60000) == DpJobState.Done, "a streamed plan finishes");
                using (var res = planner.TakeResult(t))
                    Expect((res.Metrics.flags & DragonPathStream.UnknownNearby) != 0, "unknown regions within D_max are flagged");
            }
        }
        File.Delete(path);
    }
}
