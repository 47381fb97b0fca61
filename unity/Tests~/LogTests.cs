// The native log callback under Mono against the real library: messages the library logs (every
// failed call logs its error) reach DragonPathLog's queue and drain in order, also from the
// planner's native worker thread and from many managed threads at once; a full queue drops and
// counts; uninstalling stops delivery; the components forward once per frame.
using System;
using System.Collections.Generic;
using Stopwatch = System.Diagnostics.Stopwatch;
using System.Reflection;
using System.Threading;
using System.Threading.Tasks;
using DragonPath;
using DragonPath.Native;
using UnityEngine;

static class LogTests
{
    static void Expect(bool ok, string what) { BindingTests.Expect(ok, what); }

    struct Msg
    {
        public DpLogLevel Level;
        public string Text;
    }

    static List<Msg> DrainAll()
    {
        var got = new List<Msg>();
        DragonPathLog.Drain((l, m) => got.Add(new Msg { Level = l, Text = m }));
        return got;
    }

    /// <summary>The exception's native text (after "Status: ").</summary>
    static string Fail(Action a)
    {
        try { a(); }
        catch (DragonPathException e) { return e.Message.Substring(e.Message.IndexOf(": ", StringComparison.Ordinal) + 2); }
        return null;
    }

    static bool WaitFor(Func<bool> cond, int ms)
    {
        var sw = Stopwatch.StartNew();
        while (!cond())
        {
            if (sw.ElapsedMilliseconds > ms) return false;
            Thread.Sleep(1);
        }
        return true;
    }

    static void NativeErrorsReachTheQueueInOrder(SceneData scene)
    {
        DragonPathLog.Install();
        Expect(DragonPathLog.Installed, "Install sets the callback");
        DrainAll();
        var a = Fail(() => SceneData.FromBytes(new byte[] { 1, 2, 3, 4, 5 }));
        var b = Fail(() => scene.FindAction("dance"));
        var c = Fail(() => scene.FindAction("fly"));
        Expect(a != null && b != null && c != null && b.Contains("dance"), "three native failures");
        Expect(DragonPathLog.Pending == 3, "each failure is queued by the callback (" + DragonPathLog.Pending + " pending)");
        var got = DrainAll();
        Expect(got.Count == 3 && got[0].Text == a && got[1].Text == b && got[2].Text == c,
            "drained in order with the native text: " + string.Join(" | ", got.ConvertAll(m => m.Text).ToArray()));
        Expect(got.TrueForAll(m => m.Level == DpLogLevel.Error), "a failure logs at level Error");
        Expect(DragonPathLog.Pending == 0 && DrainAll().Count == 0, "a drain empties the queue");

        // An empty drain allocates nothing (components drain every frame).
        Action<DpLogLevel, string> sink = (l, m) => { };
        long before = GC.GetTotalMemory(true);
        for (int i = 0; i < 10000; i++) DragonPathLog.Drain(sink);
        Expect(GC.GetTotalMemory(false) - before < 4096, "an empty drain allocates nothing");
    }

    static void PlannerWorkerMessagesAreQueuedAtInfo(SceneData scene)
    {
        DrainAll();
        DragonPathLog.Verbosity = DpLogLevel.Info;
        using (var planner = new Planner(scene))
        {
            planner.SetStory(new[] { scene.FindAction("sleep"), scene.FindAction("sit") });
            var t = planner.Request(BindingTests.UserPose(new Vector3(0, 2, 0), 0f), false, Vector3.zero, Vector3.zero, 0);
            Expect(planner.Wait(t, 60000) == DpJobState.Done, "plan done");
            // The worker logs as it finishes the job: maybe just after Wait returned.
            Expect(WaitFor(() => DragonPathLog.Pending > 0, 5000), "the planner's native worker thread logged");
            var got = DrainAll();
            Expect(got.Count == 1 && got[0].Level == DpLogLevel.Info && got[0].Text.Contains("replan " + t + " done"),
                "its Info message arrives intact: " + (got.Count > 0 ? got[0].Text : "none"));
            planner.TakeResult(t).Dispose();

            DragonPathLog.Verbosity = DpLogLevel.Warning;
            t = planner.Request(BindingTests.UserPose(new Vector3(1, 2, 0), 0f), false, Vector3.zero, Vector3.zero, 0);
            Expect(planner.Wait(t, 60000) == DpJobState.Done, "plan done");
            Thread.Sleep(100);
            Expect(DragonPathLog.Pending == 0, "at Verbosity Warning (the default) Info messages are not queued");
            planner.TakeResult(t).Dispose();
        }
    }

    static void OverflowDropsAndCounts(SceneData scene)
    {
        DrainAll();
        DragonPathLog.Install(4);
        long dropped0 = DragonPathLog.Dropped;
        for (int i = 0; i < 10; i++) Fail(() => scene.FindAction("x" + i));
        Expect(DragonPathLog.Pending == 4, "a full queue holds its capacity (" + DragonPathLog.Pending + ")");
        Expect(DragonPathLog.Dropped - dropped0 == 6, "and counts the dropped messages (" + (DragonPathLog.Dropped - dropped0) + ")");
        var got = DrainAll();
        Expect(got.Count == 5 && got[0].Text.Contains("\"x0\"") && got[3].Text.Contains("\"x3\""),
            "the oldest are kept, in order, then one notice");
        Expect(got.Count == 5 && got[4].Level == DpLogLevel.Warning && got[4].Text.StartsWith("6 native log message(s) dropped", StringComparison.Ordinal),
            "the notice says how many were dropped: " + (got.Count == 5 ? got[4].Text : ""));
        Expect(DrainAll().Count == 0, "the notice comes once");
        Fail(() => scene.FindAction("after"));
        Expect(DragonPathLog.Pending == 1, "after a drain there is room again");
        DrainAll();

        // Many threads failing at once while the main thread drains: every message is delivered
        // or counted, none twice, nothing crashes.
        DragonPathLog.Install(64);
        dropped0 = DragonPathLog.Dropped;
        const int threads = 4, each = 2000;
        var tasks = new Task[threads];
        for (int k = 0; k < threads; k++)
        {
            int kk = k;
            tasks[k] = Task.Run(() => { for (int i = 0; i < each; i++) Fail(() => scene.FindAction("flood" + kk + "_" + i)); });
        }
        int delivered = 0;
        var seen = new HashSet<string>();
        bool dup = false;
        Action<DpLogLevel, string> count = (l, m) =>
        {
            if (!m.Contains("flood")) return;
            delivered++;
            if (!seen.Add(m)) dup = true;
        };
        while (!Task.WaitAll(tasks, 1)) DragonPathLog.Drain(count);
        DragonPathLog.Drain(count);
        long dropped = DragonPathLog.Dropped - dropped0;
        Console.WriteLine("log flood: " + delivered + " delivered, " + dropped + " dropped of " + threads * each);
        Expect(delivered + dropped == threads * each && !dup,
            "a flood from " + threads + " threads: " + delivered + " delivered + " + dropped + " dropped = " + threads * each);
        Expect(dropped > 0 && DragonPathLog.Pending == 0, "the flood overflowed the bounded queue");
        DragonPathLog.Install(); // back to the default capacity
        Expect(DragonPathLog.Capacity == DragonPathLog.DefaultCapacity, "Install again only sets the capacity");
    }

    static void UninstallStopsDelivery(SceneData scene)
    {
        DrainAll();
        Fail(() => scene.FindAction("before"));
        DragonPathLog.Uninstall();
        Expect(!DragonPathLog.Installed, "Uninstall clears the callback");
        Fail(() => scene.FindAction("unheard"));
        var got = DrainAll();
        Expect(got.Count == 1 && got[0].Text.Contains("before"), "after Uninstall nothing is queued; what was queued still drains");
        DragonPathLog.Uninstall();
        Expect(!DragonPathLog.Installed, "Uninstall twice is harmless");
        DragonPathLog.Install();
        Fail(() => scene.FindAction("again"));
        got = DrainAll();
        Expect(got.Count == 1 && got[0].Text.Contains("again"), "Install after Uninstall delivers again");
        DragonPathLog.Uninstall();
    }

    static void Call(object o, string method)
    {
        o.GetType().GetMethod(method, BindingFlags.Instance | BindingFlags.NonPublic | BindingFlags.Public).Invoke(o, null);
    }

    /// <summary>The components install the callback when they wake and forward to the Console
    /// once per frame, whichever of them updates first.</summary>
    static void ComponentsForwardToTheConsoleOncePerFrame(SceneData scene)
    {
        Expect(!DragonPathLog.Installed, "uninstalled before the components wake");
        var fl = new DragonFlight();
        Call(fl, "Awake");
        Expect(DragonPathLog.Installed, "a component installs the callback in Awake");
        var map = new DragonPathSpatialMap();
        var logged = new List<string>();
        Debug.Logged = (kind, m) => logged.Add(kind + " " + m);
        try
        {
            var a = Fail(() => scene.FindAction("dance"));
            Time.frameCount++;
            Call(fl, "Update");
            Expect(logged.Count == 1 && logged[0] == "LogError DragonPath: " + a, "Update forwards a native error to Debug.LogError: " + string.Join(" | ", logged.ToArray()));
            Fail(() => scene.FindAction("tango"));
            Call(map, "Update");
            Expect(logged.Count == 1 && DragonPathLog.Pending == 1, "a second component in the same frame does not drain again");
            Time.frameCount++;
            Call(map, "Update");
            Expect(logged.Count == 2 && logged[1].StartsWith("LogError DragonPath: ", StringComparison.Ordinal) && logged[1].Contains("tango"),
                "the next frame's first Update forwards it");

            DragonPathLog.ConsoleForwarding = false;
            Fail(() => scene.FindAction("waltz"));
            Time.frameCount++;
            Call(fl, "Update");
            Expect(logged.Count == 2 && DragonPathLog.Pending == 1, "with ConsoleForwarding off the components leave the queue alone");
            DragonPathLog.ConsoleForwarding = true;
            DrainAll();
        }
        finally
        {
            Debug.Logged = null;
            Call(fl, "OnDestroy");
            DragonPathLog.Uninstall();
        }
    }

    public static void Run(SceneData scene)
    {
        NativeErrorsReachTheQueueInOrder(scene);
        PlannerWorkerMessagesAreQueuedAtInfo(scene);
        OverflowDropsAndCounts(scene);
        UninstallStopsDelivery(scene);
        ComponentsForwardToTheConsoleOncePerFrame(scene);
    }
}
