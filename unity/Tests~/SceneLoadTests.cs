// Async scene loads under Mono against the real library: a scene loaded on a worker thread plans
// and answers queries like one loaded on the main thread; a missing or corrupt file surfaces its
// error (the native text read on the worker); disposing or destroying during a load frees a
// scene that arrives late; the director waits for a scene that is loading and stops, once, for
// one that failed; no task exception goes unobserved.
using System;
using System.Collections.Generic;
using System.IO;
using System.Reflection;
using System.Threading;
using System.Threading.Tasks;
using DragonPath;
using DragonPath.Native;
using UnityEngine;

static class SceneLoadTests
{
    static void Expect(bool ok, string what) { BindingTests.Expect(ok, what); }

    static int s_unobserved;

    static void Call(object o, string method)
    {
        o.GetType().GetMethod(method, BindingFlags.Instance | BindingFlags.NonPublic | BindingFlags.Public).Invoke(o, null);
    }

    static bool WaitFor(Func<bool> cond, int ms)
    {
        var end = DateTime.UtcNow.AddMilliseconds(ms);
        while (!cond())
        {
            if (DateTime.UtcNow > end) return false;
            Thread.Sleep(1);
        }
        return true;
    }

    static DpWaypoint[] Plan(SceneData scene)
    {
        DpPlannerParams p;
        Dp.Check(NativeMethods.dp_planner_params_default(out p));
        p.deadline_ms = 0f;
        p.seed = 7;
        using (var planner = new Planner(scene, p))
        {
            planner.SetStory(new[] { scene.FindAction("sleep"), scene.FindAction("sit"), scene.FindAction("swim") });
            var t = planner.Request(BindingTests.UserPose(new Vector3(0, 2, 0), 0f), false, Vector3.zero, Vector3.zero, 0);
            if (planner.Wait(t, 60000) != DpJobState.Done) return new DpWaypoint[0];
            using (var r = planner.TakeResult(t)) return r.Waypoints;
        }
    }

    static bool Same(DpWaypoint[] a, DpWaypoint[] b)
    {
        if (a.Length == 0 || a.Length != b.Length) return false;
        for (int i = 0; i < a.Length; i++)
            if (a[i].position.x != b[i].position.x || a[i].position.y != b[i].position.y || a[i].position.z != b[i].position.z || a[i].action != b[i].action)
                return false;
        return true;
    }

    static void AsyncLoadPlansAndQueriesLikeASyncLoad(byte[] bytes, string path)
    {
        using (var sync = SceneData.FromBytes(bytes))
        using (var load = SceneLoad.FromFile(path))
        {
            Expect(load.Wait(30000) && load.Status == SceneLoadStatus.Loaded && load.Scene != null && load.Error == null,
                "an async load of the scene file completes: " + load.Status);
            var scene = load.Scene;
            var a = sync.Info;
            var b = scene.Info;
            Expect(a.leaf_count == b.leaf_count && a.surface_count == b.surface_count && a.flyable_count == b.flyable_count &&
                a.action_count == b.action_count && a.bytes_in_memory == b.bytes_in_memory,
                "the scene made on the worker has the sync scene's info (" + b.leaf_count + " leaves)");
            Expect(string.Join(",", scene.ActionNames) == string.Join(",", sync.ActionNames), "and its action names");
            bool same = true;
            for (int x = -40; x <= 40; x += 8)
                for (int y = 0; y <= 24; y += 4)
                    for (int z = -40; z <= 40; z += 8)
                    {
                        var p = new Vector3(x, y, z);
                        var qa = sync.QueryPoint(p, 4f);
                        var qb = scene.QueryPoint(p, 4f);
                        if (qa.leaf != qb.leaf || qa.flags != qb.flags || qa.label != qb.label || qa.clearance_m != qb.clearance_m) same = false;
                        var ha = sync.FirstHit(p, new Vector3(-x, 30 - y, -z));
                        var hb = scene.FirstHit(p, new Vector3(-x, 30 - y, -z));
                        if (ha.Hit != hb.Hit || ha.Leaf != hb.Leaf || ha.Distance != hb.Distance) same = false;
                    }
            Expect(same, "point and segment queries on the main thread answer as on the sync scene");
            Expect(Same(Plan(sync), Plan(scene)), "a seeded plan on it equals the same plan on the sync scene");
        }

        var task = SceneData.FromBytesAsync(bytes);
        Expect(task.Wait(30000) && task.Status == TaskStatus.RanToCompletion, "FromBytesAsync completes");
        using (var scene = task.Result) Expect(scene.Info.leaf_count > 1000, "with the scene");
        using (var scene = SceneData.FromFile(path)) Expect(scene.Info.leaf_count > 1000, "the synchronous FromFile stays for tools and tests");
    }

    static void AsyncLoadOfAMissingFileFails()
    {
        var missing = Path.Combine(Path.GetTempPath(), "dragonpath-no-such-" + Guid.NewGuid() + ".dpscene");
        using (var load = SceneLoad.FromFile(missing))
        {
            Expect(load.Wait(30000) && load.Status == SceneLoadStatus.Failed && load.Scene == null,
                "an async load of a missing file fails: " + load.Status);
            Expect(load.Error is FileNotFoundException && load.Error.Message.Contains("dragonpath-no-such-"),
                "with the file's exception: " + (load.Error != null ? load.Error.GetType().Name + " " + load.Error.Message : "none"));
        }
    }

    static void AsyncLoadOfACorruptFileFails(byte[] bytes)
    {
        var corrupt = (byte[])bytes.Clone();
        corrupt[corrupt.Length / 2] ^= 0x20;
        var path = Path.Combine(Path.GetTempPath(), "dragonpath-corrupt-" + Guid.NewGuid() + ".dpscene");
        File.WriteAllBytes(path, corrupt);
        try
        {
            using (var load = SceneLoad.FromFile(path))
            {
                Expect(load.Wait(30000) && load.Status == SceneLoadStatus.Failed, "an async load of a corrupt file fails: " + load.Status);
                var e = load.Error as DragonPathException;
                // The native message is per thread: read on the worker, where the load failed.
                Expect(e != null && e.Status == DpStatus.ErrCorruptData && e.Message.Contains("checksum"),
                    "with the library's status and message from the worker thread: " + (load.Error != null ? load.Error.Message : "none"));
            }
            var task = SceneData.FromBytesAsync(new byte[] { 1, 2, 3 });
            try { task.Wait(30000); Expect(false, "FromBytesAsync of garbage faults"); }
            catch (AggregateException ae)
            {
                var e = ae.InnerException as DragonPathException;
                Expect(e != null && e.Status == DpStatus.ErrCorruptData, "FromBytesAsync of garbage faults with ErrCorruptData");
            }
        }
        finally { File.Delete(path); }
    }

    static void CancelledLoadFreesALateScene(byte[] bytes, string path)
    {
        // A load whose worker finishes only after its owner gave up (the test plays the worker).
        var gate = new TaskCompletionSource<SceneData>();
        var cancel = new CancellationTokenSource();
        var load = new SceneLoad(gate.Task, cancel);
        load.Dispose();
        Expect(cancel.IsCancellationRequested && load.Status == SceneLoadStatus.Cancelled, "Dispose during a load cancels it");
        var late = SceneData.FromBytes(bytes);
        gate.SetResult(late);
        Expect(WaitFor(() => late.Handle.IsClosed, 5000), "a scene arriving after Dispose is freed");
        Expect(load.Scene == null && load.Status == SceneLoadStatus.Cancelled, "and never handed out");

        // A load that fails after its owner gave up: its exception is still observed.
        var failing = new TaskCompletionSource<SceneData>();
        var gone = new SceneLoad(failing.Task, new CancellationTokenSource());
        gone.Dispose();
        failing.SetException(new IOException("late failure"));
        Expect(gone.Status == SceneLoadStatus.Cancelled && gone.Error is IOException, "a failure after Dispose is observed, status stays Cancelled");

        // Cancelled before the worker runs: no scene is made.
        var pre = new CancellationTokenSource();
        pre.Cancel();
        var t = SceneData.FromFileAsync(path, pre.Token);
        try { t.Wait(30000); } catch (AggregateException) { }
        Expect(t.IsCanceled, "a pre-cancelled FromFileAsync is cancelled: " + t.Status);

        // The real worker, disposed at once: whenever its scene arrives, it is freed.
        for (int i = 0; i < 20; i++)
        {
            var real = SceneLoad.FromFile(path);
            if (i % 2 == 1) Thread.Sleep(i); // sometimes mid-parse
            real.Dispose();
            var w = real.Worker;
            try { w.Wait(30000); } catch (AggregateException) { }
            Expect(w.IsCompleted && (w.Status != TaskStatus.RanToCompletion || WaitFor(() => w.Result.Handle.IsClosed, 5000)) && real.Scene == null,
                "a real load disposed at once leaves no live scene (" + w.Status + ")");
        }

        // A loaded scene is freed by Dispose.
        var done = SceneLoad.FromFile(path);
        done.Wait(30000);
        var s = done.Scene;
        done.Dispose();
        Expect(s != null && s.Handle.IsClosed && done.Scene == null, "Dispose after the load frees the scene");
    }

    /// <summary>DragonPathScene loading on a worker (by default), the director waiting for it,
    /// and the scene destroyed while loading.</summary>
    static void ComponentsWaitForTheAsyncScene(byte[] bytes, string scenePath)
    {
        Application.streamingAssetsPath = Path.GetDirectoryName(Path.GetFullPath(scenePath));
        var logged = new List<string>();
        Debug.Logged = (kind, m) => logged.Add(kind + " " + m);
        try
        {
            var sc = new DragonPathScene();
            sc.fileName = Path.GetFileName(scenePath);
            Expect(sc.loadAsync && sc.Status == SceneLoadStatus.NotStarted, "async by default; NotStarted before Awake");
            Call(sc, "Awake");
            Expect(sc.WaitForLoad(30000) && sc.Status == SceneLoadStatus.Loaded && sc.Data != null && sc.Data.Info.leaf_count > 1000,
                "DragonPathScene loads StreamingAssets on a worker thread: " + sc.Status);
            Call(sc, "OnDestroy");

            // The director waits while the scene loads (the test holds the worker back).
            var gate = new TaskCompletionSource<SceneData>();
            var waiting = new DragonPathScene();
            waiting.Begin(new SceneLoad(gate.Task, new CancellationTokenSource()), "gated.dpscene");
            var fl = new DragonFlight();
            Call(fl, "Awake");
            var dir = new DragonPathDirector();
            dir.scene = waiting;
            dir.flight = fl;
            Camera.main = new Camera();
            Camera.main.transform.position = new Vector3(0, 2, 0);
            Call(dir, "Awake");
            Call(dir, "OnEnable");
            for (int i = 0; i < 3; i++) Call(dir, "Update");
            Expect(waiting.Status == SceneLoadStatus.Loading && waiting.Data == null && dir.Core == null && dir.enabled,
                "while the scene loads the director waits, enabled, without a planner");
            gate.SetResult(SceneData.FromBytes(bytes));
            Call(dir, "Update");
            Expect(dir.Core != null && dir.Core.Requests == 1 && waiting.Data != null,
                "the frame the scene arrives the director starts and requests");
            Call(dir, "OnDestroy");
            Call(waiting, "OnDestroy");
            Expect(waiting.Data == null, "a destroyed scene component has no Data");

            // A scene that does not load: logged once by the scene, once by the director, which stops.
            logged.Clear();
            var bad = new DragonPathScene();
            bad.fileName = "dragonpath-missing.dpscene";
            Call(bad, "Awake");
            Expect(bad.WaitForLoad(30000) && bad.Status == SceneLoadStatus.Failed && bad.Error is FileNotFoundException,
                "a missing StreamingAssets file fails the scene's load with FileNotFoundException");
            var dir2 = new DragonPathDirector();
            dir2.scene = bad;
            dir2.flight = fl;
            for (int i = 0; i < 3; i++) { Call(bad, "Update"); if (dir2.enabled) Call(dir2, "Update"); }
            int sceneErrors = logged.FindAll(m => m.StartsWith("LogError DragonPath: cannot load ", StringComparison.Ordinal) && m.Contains("dragonpath-missing.dpscene")).Count;
            int directorErrors = logged.FindAll(m => m.StartsWith("LogError DragonPath: the director has no scene", StringComparison.Ordinal)).Count;
            Expect(sceneErrors == 1 && directorErrors == 1 && !dir2.enabled && dir2.Core == null,
                "the failure is logged once by the scene and once by the director, which disables itself: " + string.Join(" | ", logged.ToArray()));
            Call(dir2, "OnDestroy");
            Call(bad, "OnDestroy");

            // Destroyed while loading: the scene that arrives later is freed.
            var lateGate = new TaskCompletionSource<SceneData>();
            var gone = new DragonPathScene();
            gone.Begin(new SceneLoad(lateGate.Task, new CancellationTokenSource()), "late.dpscene");
            Call(gone, "OnDestroy");
            var late = SceneData.FromBytes(bytes);
            lateGate.SetResult(late);
            Expect(WaitFor(() => late.Handle.IsClosed, 5000) && gone.Data == null && gone.Status == SceneLoadStatus.Cancelled,
                "a scene arriving after its component was destroyed is freed");
            Call(fl, "OnDestroy");
        }
        finally
        {
            Debug.Logged = null;
            DragonPathLog.Uninstall();
            DragonPathLog.Drain((l, m) => { });
        }
    }

    /// <summary>The unobserved-exception check itself: a faulted task nobody looks at is reported.</summary>
    static bool DetectorWorks()
    {
        int before = s_unobserved;
        MakeUnobserved();
        for (int i = 0; i < 5 && s_unobserved == before; i++)
        {
            GC.Collect();
            GC.WaitForPendingFinalizers();
        }
        return s_unobserved > before;
    }

    static void MakeUnobserved()
    {
        OnOwnThread(() =>
        {
            var tcs = new TaskCompletionSource<int>();
            tcs.SetException(new InvalidOperationException("nobody looks"));
        });
    }

    /// <summary>Mono scans stacks conservatively: tasks made on a thread that has ended are
    /// surely unreachable when the collector runs.</summary>
    static void OnOwnThread(Action a)
    {
        var th = new Thread(() =>
        {
            try { a(); }
            catch (Exception e) { Expect(false, "unexpected " + e); }
        });
        th.Start();
        th.Join();
    }

    public static void Run(byte[] bytes, string scenePath)
    {
        EventHandler<UnobservedTaskExceptionEventArgs> onUnobserved = (s, e) => { Interlocked.Increment(ref s_unobserved); e.SetObserved(); };
        TaskScheduler.UnobservedTaskException += onUnobserved;
        try
        {
            OnOwnThread(() =>
            {
                AsyncLoadPlansAndQueriesLikeASyncLoad(bytes, scenePath);
                AsyncLoadOfAMissingFileFails();
                AsyncLoadOfACorruptFileFails(bytes);
                CancelledLoadFreesALateScene(bytes, scenePath);
                ComponentsWaitForTheAsyncScene(bytes, scenePath);
            });
            for (int i = 0; i < 3; i++)
            {
                GC.Collect();
                GC.WaitForPendingFinalizers();
            }
            int unobserved = s_unobserved;
            bool detects = DetectorWorks();
            Expect(unobserved == 0, "no task exception of a scene load goes unobserved (" + unobserved + ")");
            Expect(detects, "(the unobserved-exception check detects a faulted task nobody observed)");
        }
        finally { TaskScheduler.UnobservedTaskException -= onUnobserved; }
    }
}
