// The director and the flight under Mono against the real library, on a simulated clock: no jump
// at handover with 250 ms latency, done actions kept and each action's event once, no starvation
// by supersedes, the request deadline, action names from the scene, live thresholds, and the
// components' OnEnable/OnDisable wiring.
using System;
using System.Collections.Generic;
using System.IO;
using System.Linq;
using System.Reflection;
using DragonPath;
using DragonPath.Native;
using UnityEngine;

/// <summary>A real planner whose results become visible only `latency` seconds of simulated time
/// after their request (then it waits for the real result, so the latency is exactly that).</summary>
sealed class DelayedPlanner : IPlanner
{
    readonly Planner _p;
    readonly double _latency;
    readonly Dictionary<ulong, double> _at = new Dictionary<ulong, double>();
    public double Now;

    public DelayedPlanner(Planner p, double latency) { _p = p; _latency = latency; }

    public ulong Request(DpPose pose, bool hasCreature, Vector3 pos, Vector3 heading, int done)
    {
        var t = _p.Request(pose, hasCreature, pos, heading, done);
        _at[t] = Now;
        return t;
    }

    public ulong RequestHandover(DpPose pose, PlanResult flying, float atLength, float speed, int done, float leadMs)
    {
        var t = _p.RequestHandover(pose, flying, atLength, speed, done, leadMs);
        _at[t] = Now;
        return t;
    }

    public DpJobState Poll(ulong t)
    {
        var s = _p.Poll(t);
        if (s == DpJobState.Cancelled || s == DpJobState.Failed) return s;
        if (Now - _at[t] < _latency - 1e-9) return DpJobState.Running;
        return _p.Wait(t, 60000);
    }

    public PlanResult TakeResult(ulong t) { return _p.TakeResult(t); }
    public void Cancel(ulong t) { _p.Cancel(t); }
}

/// <summary>A <see cref="DelayedPlanner"/> whose world and block checks are the test's: a version
/// it bumps and the one result it says is blocked; it counts the checks and records handovers.</summary>
sealed class BlockingPlanner : IBlockCheckingPlanner
{
    readonly DelayedPlanner _p;
    public ulong Version = 1;
    /// <summary>This result is blocked from <see cref="BlockedAt"/> on; others are not.</summary>
    public PlanResult BlockedResult;
    public float BlockedAt;
    public int Checks, Handovers;
    public float LastCheckFrom, LastHandoverAt;
    public PlanResult LastHandoverFlying;

    public BlockingPlanner(DelayedPlanner p) { _p = p; }

    public ulong WorldVersion { get { return Version; } }

    public DpBlockCheck CheckResult(PlanResult result, float fromLength)
    {
        Checks++;
        LastCheckFrom = fromLength;
        DpBlockCheck c;
        bool blocked = ReferenceEquals(result, BlockedResult) && fromLength <= BlockedAt;
        c.blocked = blocked ? 1u : 0u;
        c.at_length_m = blocked ? BlockedAt : 0f;
        return c;
    }

    public ulong Request(DpPose pose, bool hasCreature, Vector3 pos, Vector3 heading, int done)
    {
        return _p.Request(pose, hasCreature, pos, heading, done);
    }

    public ulong RequestHandover(DpPose pose, PlanResult flying, float atLength, float speed, int done, float leadMs)
    {
        Handovers++;
        LastHandoverFlying = flying;
        LastHandoverAt = atLength;
        return _p.RequestHandover(pose, flying, atLength, speed, done, leadMs);
    }

    public DpJobState Poll(ulong t) { return _p.Poll(t); }
    public PlanResult TakeResult(ulong t) { return _p.TakeResult(t); }
    public void Cancel(ulong t) { _p.Cancel(t); }
}

/// <summary>A <see cref="DelayedPlanner"/> whose <see cref="FailNth"/>-th finished request
/// fails instead (its real result is taken and freed): a planner that cannot reach the story.</summary>
sealed class FailingPlanner : IPlanner
{
    readonly DelayedPlanner _p;
    public int FailNth = 2;
    int _finished;
    readonly HashSet<ulong> _failed = new HashSet<ulong>();

    public FailingPlanner(DelayedPlanner p) { _p = p; }

    public ulong Request(DpPose pose, bool hasCreature, Vector3 pos, Vector3 heading, int done) { return _p.Request(pose, hasCreature, pos, heading, done); }
    public ulong RequestHandover(DpPose pose, PlanResult flying, float atLength, float speed, int done, float leadMs) { return _p.RequestHandover(pose, flying, atLength, speed, done, leadMs); }

    public DpJobState Poll(ulong t)
    {
        if (_failed.Contains(t)) return DpJobState.Failed;
        var s = _p.Poll(t);
        if (s == DpJobState.Done && ++_finished == FailNth) { _failed.Add(t); return DpJobState.Failed; }
        return s;
    }

    public PlanResult TakeResult(ulong t)
    {
        if (!_failed.Contains(t)) return _p.TakeResult(t);
        _p.TakeResult(t).Dispose();
        throw new DragonPathException(DpStatus.ErrUnreachable, "test: no way to the story");
    }

    public void Cancel(ulong t) { _p.Cancel(t); }
}

static class DirectorTests
{
    static void Expect(bool ok, string what) { BindingTests.Expect(ok, what); }

    static Planner MakePlanner(SceneData scene, float deadlineMs)
    {
        DpPlannerParams p;
        Dp.Check(NativeMethods.dp_planner_params_default(out p));
        p.deadline_ms = deadlineMs;
        var planner = new Planner(scene, p);
        planner.SetStory(new[] { scene.FindAction("sleep"), scene.FindAction("sit"), scene.FindAction("swim") });
        return planner;
    }

    /// <summary>The user walks back and forth along x (and turns at the ends) at `walk` m/s.</summary>
    static Vector3 UserAt(double t, float walk, float span)
    {
        double period = 2 * span / walk, u = (t % period) / period;
        float x = (float)(u < 0.5 ? -span / 2 + 2 * u * span : span / 2 - (2 * u - 1) * span);
        return new Vector3(x, 2f, 0f);
    }

    static void HandoverFlight(SceneData scene)
    {
        using (var planner = MakePlanner(scene, 0f))
        using (var flight = new StoryFlight())
        {
            var delayed = new DelayedPlanner(planner, 0.25);
            flight.Speed = 3f;
            flight.ActionNames = scene.ActionNames;
            var director = new StoryDirector(delayed, flight, 3);
            director.HandoverLeadMs = 300f;
            var names = new List<string>();
            var indices = new List<int>();
            int storyDone = 0, swaps = 0;
            flight.ActionReached += (i, n) => { indices.Add(i); names.Add(n); };
            flight.StoryDone += () => storyDone++;
            director.PlanReady += r => { if (r != null) swaps++; };
            const float dt = 0.02f;
            float maxJump = 0f, maxTurn = 0f, maxStep = 0f;
            int doneBefore = 0;
            bool monotonic = true;
            double t = 0;
            for (int frame = 0; frame < 60 * 50 && storyDone == 0; frame++, t += dt)
            {
                delayed.Now = t;
                var user = UserAt(t, 1.2f, 6f);
                bool had = flight.Plan != null;
                var before = flight.Follower.Position;
                var fwdBefore = flight.Follower.Forward;
                var plan = flight.Plan;
                director.Update(t, BindingTests.UserPose(user, 0f), user, Vector3.forward);
                if (had && !ReferenceEquals(plan, flight.Plan))
                {
                    maxJump = Math.Max(maxJump, Vector3.Distance(before, flight.Follower.Position));
                    if (!flight.Follower.Finished) maxTurn = Math.Max(maxTurn, Vector3.Angle(fwdBefore, flight.Follower.Forward));
                }
                var p0 = flight.Follower.Position;
                flight.Step(dt);
                maxStep = Math.Max(maxStep, Vector3.Distance(p0, flight.Follower.Position));
                if (flight.ActionsDone < doneBefore) monotonic = false;
                doneBefore = flight.ActionsDone;
            }
            Console.WriteLine("director: " + director.Requests + " requests, " + swaps + " plans taken, " + director.Superseded +
                " superseded, " + director.Discarded + " discarded (an action done meanwhile); jump at swaps " + maxJump +
                " m, turn " + maxTurn + "°, " + t.ToString("F1") + " s");
            Expect(storyDone == 1, "the story is done once (" + storyDone + ")");
            Expect(string.Join(",", indices) == "0,1,2", "each story action reached once, in order: " + string.Join(",", indices));
            Expect(string.Join(",", names) == "sleep,sit,swim", "events named from the scene: " + string.Join(",", names));
            Expect(monotonic && flight.ActionsDone == 3, "actions done never decrease (" + flight.ActionsDone + ")");
            Expect(swaps >= 3, "several plans taken while flying (" + swaps + ")");
            Expect(maxJump < 0.02f, "no jump where a replan lands with 250 ms latency (" + maxJump + " m)");
            Expect(maxTurn < 3f, "nor a turn (" + maxTurn + "°)");
            Expect(maxStep <= 3f * dt + 0.01f, "constant speed between swaps (" + maxStep + " m per frame)");
        }
    }

    /// <summary>A setting the planner refuses (a negative flight speed, so every handover request
    /// is refused): Update never throws, PlanFailed reports it once, not at every trigger, the
    /// flight goes on, and once the speed is fixed the next trigger plans again.</summary>
    static void RefusedRequestsReportOnce(SceneData scene)
    {
        using (var planner = MakePlanner(scene, 0f))
        using (var flight = new StoryFlight())
        {
            var delayed = new DelayedPlanner(planner, 0.1);
            flight.Speed = 3f;
            var director = new StoryDirector(delayed, flight, 3);
            var failures = new List<string>();
            int ready = 0;
            director.PlanFailed += m => failures.Add(m);
            director.PlanReady += r => ready++;
            const float dt = 0.02f;
            double t = 0;
            bool threw = false;
            Action<int> run = frames =>
            {
                for (int f = 0; f < frames; f++, t += dt)
                {
                    delayed.Now = t;
                    var user = UserAt(t, 1.2f, 6f); // a trigger every metre
                    try { director.Update(t, BindingTests.UserPose(user, 0f), user, Vector3.forward); }
                    catch (Exception) { threw = true; }
                    flight.Step(dt);
                }
            };
            run(50); // the first plan: no creature flying yet, so no speed in the request
            Expect(ready >= 1 && failures.Count == 0 && flight.Plan != null, "the first plans are taken (" + ready + ", " + failures.Count + " failures)");
            int readyBefore = ready;
            flight.Speed = -1f;
            int requests = director.Requests;
            run(300); // 6 s of walking: several triggers
            Expect(!threw, "Update never throws for a refused request");
            Expect(director.RequestsRefused >= 3, "every trigger was refused (" + director.RequestsRefused + ")");
            Expect(failures.Count == 1 && failures[0].Contains("speed"), "reported once, naming the speed: " + string.Join(" | ", failures));
            Expect(director.Requests == requests && !director.Busy, "nothing was queued (" + director.Requests + " requests)");
            Expect(flight.Plan != null, "the flight goes on with the plan it had");
            flight.Speed = 3f;
            run(100);
            Expect(director.Requests > requests && ready > readyBefore, "fixed, the next trigger plans again (" + director.Requests + " requests, " + ready + " ready)");
            Expect(failures.Count == 1, "and nothing more is reported (" + failures.Count + ")");
        }
    }

    /// <summary>A replan requested just before the creature reaches its next action lands after
    /// it: that plan starts with the action just done, so it is dropped and requested again.</summary>
    static void DoneActionsKept(SceneData scene)
    {
        using (var planner = MakePlanner(scene, 0f))
        using (var flight = new StoryFlight())
        {
            var delayed = new DelayedPlanner(planner, 0.25);
            flight.Speed = 3f;
            flight.ActionNames = scene.ActionNames;
            var director = new StoryDirector(delayed, flight, 3);
            director.HandoverLeadMs = 300f;
            var reached = new List<int>();
            flight.ActionReached += (i, n) => reached.Add(i);
            const float dt = 0.02f;
            double t = 0;
            var user = new Vector3(0, 2, 0);
            Action frame = () =>
            {
                delayed.Now = t;
                director.Update(t, BindingTests.UserPose(user, 0f), user, Vector3.forward);
                flight.Step(dt);
                t += dt;
            };
            while (flight.Plan == null && t < 5) frame();
            Expect(flight.Plan != null, "the first plan lands");
            // Fly to 0.1 s before the second action (a first plan starts at the first one), then
            // the user moves: a replan is requested.
            float wp = flight.Plan.WaypointLengths[1];
            while (flight.Follower.Distance < wp - 0.3f && t < 60) frame();
            Expect(reached.Count == 1 && !director.Busy, "just before the second action (reached " + reached.Count + ", busy " + director.Busy + ", at " + flight.Follower.Distance + " of " + wp + " m, t " + t + ")");
            int requests = director.Requests;
            user = new Vector3(2, 2, 0);
            frame();
            Expect(director.Requests == requests + 1 && director.Busy, "the user moved: a replan is running");
            for (int i = 0; i < 14; i++) frame(); // 280 ms: the action is reached, then the result lands
            Expect(reached.Count == 2 && reached[1] == 1, "the second action was performed during the replan");
            Expect(director.Discarded == 1, "the plan that would repeat it is dropped (" + director.Discarded + " dropped)");
            Expect(director.Busy && director.Requests == requests + 2, "and requested again from the action done");
            for (int i = 0; i < 3000 && flight.ActionsDone < 3; i++) frame();
            Expect(string.Join(",", reached) == "0,1,2", "every action exactly once: " + string.Join(",", reached));
        }
    }

    /// <summary>A user who triggers a replan every frame: results must still land.</summary>
    static int PlansLanding(SceneData scene, float keepRunningAfter, out int superseded)
    {
        using (var planner = MakePlanner(scene, 0f))
        using (var flight = new StoryFlight())
        {
            var delayed = new DelayedPlanner(planner, 0.25);
            var director = new StoryDirector(delayed, flight, 3);
            director.KeepRunningAfter = keepRunningAfter;
            director.HandoverLeadMs = 300f;
            int landed = 0;
            director.PlanReady += r => landed++;
            for (int frame = 0; frame < 150; frame++) // 3 s
            {
                double t = frame * 0.02;
                delayed.Now = t;
                var user = new Vector3(frame % 2 == 0 ? 0f : 1.1f, 2f, 0f);
                director.Update(t, BindingTests.UserPose(user, 0f), user, Vector3.forward);
            }
            superseded = director.Superseded;
            return landed;
        }
    }

    static void Starvation(SceneData scene)
    {
        int sup;
        int always = PlansLanding(scene, 1e9f, out sup);
        Expect(always == 0 && sup > 100, "control: superseding on every trigger starves (" + always + " plans in 3 s, " + sup + " superseded)");
        int kept = PlansLanding(scene, 0.5f, out sup);
        Expect(kept >= 5, "a request about to finish is not superseded: " + kept + " plans in 3 s with a trigger every frame (" + sup + " superseded)");
    }

    static void Deadline(SceneData scene)
    {
        foreach (var deadline in new[] { 0.01f, 0f })
            using (var planner = MakePlanner(scene, deadline))
            {
                var t = planner.Request(BindingTests.UserPose(new Vector3(0, 2, 0), 0f), false, Vector3.zero, Vector3.zero, 0);
                Expect(planner.Wait(t, 60000) == DpJobState.Done, "plan with deadline " + deadline + " done");
                using (var r = planner.TakeResult(t))
                {
                    bool hit = (r.Metrics.flags & 1u) != 0;
                    Expect(hit == (deadline > 0f) && r.Waypoints.Length == 3,
                        "deadline " + deadline + " ms: cut short " + hit + ", still a whole plan (" + r.Waypoints.Length + " waypoints)");
                }
            }
    }

    static void StopRestartAndLiveThresholds(SceneData scene)
    {
        using (var planner = MakePlanner(scene, 0f))
        using (var flight = new StoryFlight())
        {
            var delayed = new DelayedPlanner(planner, 0.25);
            var director = new StoryDirector(delayed, flight, 3);
            var at = new Vector3(0, 2, 0);
            director.Update(0, BindingTests.UserPose(at, 0f), at, Vector3.forward);
            Expect(director.Requests == 1 && director.Busy, "the first update requests");
            director.Stop();
            Expect(!director.Busy, "stop cancels the running request");
            for (int i = 1; i < 20; i++)
            {
                var p = new Vector3(i * 2f, 2, 0);
                delayed.Now = i * 0.1;
                director.Update(i * 0.1, BindingTests.UserPose(p, 0f), p, Vector3.forward);
            }
            Expect(director.Requests == 1, "no requests while stopped (" + director.Requests + ")");
            director.Restart();
            delayed.Now = 2.0;
            director.Update(2.0, BindingTests.UserPose(at, 0f), at, Vector3.forward);
            Expect(director.Requests == 2, "restart requests at once, moved or not (" + director.Requests + ")");
            delayed.Now = 3.0;
            director.Update(3.0, BindingTests.UserPose(at, 0f), at, Vector3.forward); // lands
            director.ReplanMetres = 100f;
            var moved = new Vector3(5, 2, 0);
            delayed.Now = 3.1;
            director.Update(3.1, BindingTests.UserPose(moved, 0f), moved, Vector3.forward);
            Expect(director.Requests == 2, "a raised threshold applies at once (" + director.Requests + ")");
            director.ReplanMetres = 1f;
            delayed.Now = 3.2;
            director.Update(3.2, BindingTests.UserPose(moved, 0f), moved, Vector3.forward);
            Expect(director.Requests == 3, "and a lowered one (" + director.Requests + ")");
        }
    }

    /// <summary>The flown result blocked at a version bump: one handover replan from where the
    /// creature is, no check while the versions stand still, none repeated while that replan
    /// runs, the new result checked for what changed meanwhile; off: nothing.</summary>
    static void BlockedReplan(SceneData scene)
    {
        using (var planner = MakePlanner(scene, 0f))
        using (var flight = new StoryFlight())
        {
            var delayed = new DelayedPlanner(planner, 0.25);
            var fake = new BlockingPlanner(delayed);
            flight.Speed = 2f;
            var director = new StoryDirector(fake, flight, 3);
            director.HandoverLeadMs = 300f;
            Expect(director.ReplanWhenBlocked, "replanning when blocked is on by default");
            var blockedAt = new List<float>();
            director.Blocked += s => blockedAt.Add(s);
            const float dt = 0.02f;
            double t = 0;
            var user = new Vector3(0, 2, 0); // standing still: no walk or turn triggers
            float distanceAtUpdate = 0f;
            Action frame = () =>
            {
                delayed.Now = t;
                distanceAtUpdate = flight.Follower.Distance;
                director.Update(t, BindingTests.UserPose(user, 0f), user, Vector3.forward);
                flight.Step(dt);
                t += dt;
            };
            while (flight.Plan == null && t < 5) frame();
            // Past the second action, so none is reached while the replans run (a plan would be
            // discarded and requested again: correct, but not what is tested here).
            while (flight.ActionsDone < 2 && t < 60) frame();
            for (int i = 0; i < 5; i++) frame();
            var wl = flight.Plan.WaypointLengths;
            Console.WriteLine("blocked replan: blocked at " + flight.Follower.Distance + " m, the last action at " + wl[wl.Length - 1] + " m");
            Expect(flight.ActionsDone == 2 && wl[wl.Length - 1] - flight.Follower.Distance > 5f,
                "flying to the last action (" + flight.Follower.Distance + " of " + wl[wl.Length - 1] + " m)");
            Expect(flight.Plan != null && director.Requests == 1 && fake.Checks == 0,
                "the versions stand still: no check (" + fake.Checks + " checks, " + director.Requests + " requests)");

            // The world changes and the flown result is blocked ahead of the creature.
            var flown = flight.Plan;
            fake.BlockedResult = flown;
            fake.BlockedAt = flight.Follower.Distance + 3f;
            fake.Version++;
            frame();
            Expect(fake.Checks == 1 && Math.Abs(fake.LastCheckFrom - distanceAtUpdate) < 1e-6f,
                "a version bump checks once, from the creature's arc length (" + fake.LastCheckFrom + " vs " + distanceAtUpdate + ")");
            Expect(director.BlockedReplans == 1 && director.Requests == 2 && director.Busy && blockedAt.Count == 1 &&
                   blockedAt[0] == fake.BlockedAt, "blocked: one replan and the event with where (" + string.Join(",", blockedAt) + ")");
            Expect(fake.Handovers == 1 && ReferenceEquals(fake.LastHandoverFlying, flown) &&
                   Math.Abs(fake.LastHandoverAt - distanceAtUpdate) < 1e-6f,
                "a handover from the flown result at the creature (" + fake.LastHandoverAt + " m)");

            // While that replan runs the world keeps changing (a walking person): no new trigger.
            int checks = fake.Checks;
            int landed = 0;
            director.PlanReady += r => landed++;
            for (int i = 0; i < 40 && landed == 0; i++) { fake.Version++; frame(); }
            Expect(landed == 1, "the replan lands");
            Expect(director.BlockedReplans == 1 && director.Requests == 2 && blockedAt.Count == 1,
                "no repeated trigger while the replan for the block is in flight (" + director.Requests + " requests, " + director.Discarded + " discarded, " + director.Superseded + " superseded, done " + flight.ActionsDone + ", at " + flight.Follower.Distance + " of " + flight.Plan.Length + ")");
            Expect(fake.Checks == checks + 1 && !ReferenceEquals(flight.Plan, flown),
                "the new result is checked at once for what changed during its planning (" + (fake.Checks - checks) + " checks)");
            checks = fake.Checks;
            for (int i = 0; i < 25; i++) frame();
            Expect(fake.Checks == checks && director.Requests == 2, "the versions stand still again: no check, no request");

            // Off: a blocked result at a version bump is neither checked nor replanned.
            director.ReplanWhenBlocked = false;
            fake.BlockedResult = flight.Plan;
            fake.BlockedAt = flight.Follower.Distance + 2f;
            for (int i = 0; i < 10; i++) { fake.Version++; frame(); }
            Expect(fake.Checks == checks && director.Requests == 2 && director.BlockedReplans == 1,
                "option off: no check, no replan (" + director.Requests + " requests)");
            // On again: the change made meanwhile is not lost.
            director.ReplanWhenBlocked = true;
            frame();
            Expect(fake.Checks == checks + 1 && director.BlockedReplans == 2 && director.Requests == 3,
                "on again: the next frame checks and replans (" + director.BlockedReplans + " blocked replans)");
        }
    }

    /// <summary>The order of the director's events on a flight with a replan trigger every
    /// frame and one failed request: the first event is PlanReady, a failure is reported and
    /// recovered from, each action starts once in story order, StoryDone comes right after the
    /// last and is the last event (the request running then is cancelled), all on this thread.</summary>
    static void EventOrder(SceneData scene)
    {
        using (var planner = MakePlanner(scene, 0f))
        using (var flight = new StoryFlight())
        {
            var delayed = new DelayedPlanner(planner, 0.25);
            var failing = new FailingPlanner(delayed);
            flight.Speed = 4f;
            flight.ActionNames = scene.ActionNames;
            var director = new StoryDirector(failing, flight, 3);
            director.HandoverLeadMs = 300f;
            var log = new List<string>();
            var threads = new HashSet<int>();
            Action<string> note = e => { log.Add(e); threads.Add(System.Threading.Thread.CurrentThread.ManagedThreadId); };
            director.PlanReady += r => note("ready");
            director.PlanFailed += m => note("failed " + m);
            director.ActionStarted += (i, n) => note("action " + i + " " + n);
            director.StoryDone += () => note("done");
            bool busyBeforeDone = false, busyAfterDone = true;
            int requestsAtDone = -1, eventsAtDone = -1;
            const float dt = 0.02f;
            double t = 0;
            for (int frame = 0; frame < 60 * 60 && eventsAtDone < 0; frame++, t += dt)
            {
                delayed.Now = t;
                var user = new Vector3(frame % 2 == 0 ? 0f : 1.1f, 2f, 0f); // a trigger every frame
                director.Update(t, BindingTests.UserPose(user, 0f), user, Vector3.forward);
                bool busy = director.Busy;
                flight.Step(dt);
                if (log.Count > 0 && log[log.Count - 1] == "done")
                {
                    busyBeforeDone = busy;
                    busyAfterDone = director.Busy;
                    requestsAtDone = director.Requests;
                    eventsAtDone = log.Count;
                }
            }
            // The user goes on walking after the story: nothing more happens.
            for (int frame = 0; frame < 100; frame++, t += dt)
            {
                delayed.Now = t;
                var user = new Vector3(frame % 2 == 0 ? 0f : 1.1f, 2f, 0f);
                director.Update(t, BindingTests.UserPose(user, 0f), user, Vector3.forward);
                flight.Step(dt);
            }
            Console.WriteLine("events: " + string.Join(" | ", log.ToArray()));
            Expect(log.Count > 0 && log[0] == "ready", "the first event is PlanReady (" + (log.Count > 0 ? log[0] : "none") + ")");
            var failedAt = log.FindIndex(e => e.StartsWith("failed"));
            Expect(log.Count(e => e.StartsWith("failed")) == 1 && log[failedAt] == "failed ErrUnreachable: test: no way to the story",
                "the failed request is reported once, with the planner's message");
            Expect(log.FindIndex(failedAt + 1, e => e == "ready") > failedAt, "and a later trigger's plan is ready again");
            var actions = log.Where(e => e.StartsWith("action")).ToArray();
            Expect(string.Join(",", actions) == "action 0 sleep,action 1 sit,action 2 swim", "each action starts once, in story order: " + string.Join(",", actions));
            Expect(eventsAtDone == log.Count && log.Count(e => e == "done") == 1, "StoryDone is raised once and is the last event (" + (log.Count - eventsAtDone) + " after it)");
            Expect(eventsAtDone >= 2 && log[eventsAtDone - 2] == "action 2 swim", "StoryDone comes right after the last action started");
            Expect(busyBeforeDone && !busyAfterDone, "the request running when the story was done is cancelled (busy before " + busyBeforeDone + ", after " + busyAfterDone + ")");
            Expect(director.Requests == requestsAtDone && !director.Busy, "no request after the story is done (" + director.Requests + " vs " + requestsAtDone + ")");
            Expect(threads.Count == 1 && threads.Contains(System.Threading.Thread.CurrentThread.ManagedThreadId), "every event on the thread that updates the director");
        }
    }

    static void Call(object o, string method)
    {
        var m = o.GetType().GetMethod(method, BindingFlags.Instance | BindingFlags.NonPublic | BindingFlags.Public);
        m.Invoke(o, null);
    }

    /// <summary>The MonoBehaviours as Unity would drive them (messages called by name).</summary>
    static void Components(string scenePath)
    {
        Application.streamingAssetsPath = Path.GetDirectoryName(Path.GetFullPath(scenePath));
        var sc = new DragonPathScene();
        sc.fileName = Path.GetFileName(scenePath);
        sc.loadAsync = false;
        Call(sc, "Awake");
        Expect(sc.Data != null && sc.Status == SceneLoadStatus.Loaded, "DragonPathScene with loadAsync off loads from StreamingAssets in Awake");
        var fl = new DragonFlight();
        Call(fl, "Awake");
        var actions = new List<string>();
        fl.onAction.AddListener(actions.Add);
        var dir = new DragonPathDirector();
        dir.scene = sc;
        dir.flight = fl;
        // Subscribed before the director has started (its Core does not exist yet).
        var events = new List<string>();
        dir.PlanReady += p => events.Add("cs ready");
        dir.onPlanReady.AddListener(() => events.Add("ue ready"));
        dir.PlanFailed += m => events.Add("cs failed");
        dir.onPlanFailed.AddListener(m => events.Add("ue failed"));
        dir.ActionStarted += (i, n) => events.Add("cs action " + n);
        dir.onActionStarted.AddListener(n => events.Add("ue action " + n));
        dir.StoryDone += () => events.Add("cs done");
        dir.onStoryDone.AddListener(() => events.Add("ue done"));
        fl.onAction.AddListener(n => events.Add("flight " + n));
        Camera.main = new Camera();
        Camera.main.transform.position = new Vector3(0, 2, 0);
        Call(dir, "OnEnable");
        Call(dir, "Update");
        Expect(dir.Core != null && dir.Core.Requests == 1, "the director starts once the scene is loaded and requests");
        Call(dir, "OnDisable");
        Camera.main.transform.position = new Vector3(5, 2, 0);
        Call(dir, "Update");
        Expect(dir.Core.Requests == 1 && !dir.Core.Busy, "a disabled director cancelled its request and requests nothing");
        Call(dir, "OnEnable");
        Call(dir, "Update");
        Expect(dir.Core.Requests == 2, "enabled again, it replans at once");
        Expect(dir.replanWhenBlocked && dir.Core.ReplanWhenBlocked, "replanning when blocked is on by default");
        dir.replanWhenBlocked = false;
        Call(dir, "Update");
        Expect(!dir.Core.ReplanWhenBlocked, "and the serialized field reaches the director");
        dir.replanWhenBlocked = true;
        fl.speed = 40f;
        // The components forward the native log once a frame: a normal flight has nothing to say.
        var forwarded = new List<string>();
        Debug.Logged = (kind, m) => forwarded.Add(kind + " " + m);
        Expect(DragonPathLog.Installed, "the components installed the native log");
        DragonPathLog.Drain((l, m) => { }); // what earlier tests provoked on purpose
        for (int frame = 0; frame < 3000 && actions.Count < 3; frame++)
        {
            Time.realtimeSinceStartup += 0.02f;
            Time.frameCount++;
            System.Threading.Thread.Sleep(2);
            Call(dir, "Update");
            Call(fl, "Update");
        }
        Debug.Logged = null;
        Expect(forwarded.Count == 0, "a normal flight forwards no native errors or warnings: " + string.Join(" | ", forwarded.ToArray()));
        Expect(string.Join(",", actions) == "sleep,sit,swim", "onAction per story action, named from the scene: " + string.Join(",", actions));
        bool paired = true;
        for (int i = 0; i < events.Count; i++)
            if (events[i].StartsWith("cs ")) paired &= i + 1 < events.Count && events[i + 1] == "ue " + events[i].Substring(3);
        Expect(paired && events.Count > 0 && events[0] == "cs ready", "each director event: the C# event, then the UnityEvent; the first is plan ready: " + string.Join(",", events.ToArray()));
        // How many plans land depends on timing: the rest without them.
        var rest = string.Join(",", events.Where(e => !e.EndsWith(" ready")).ToArray());
        Expect(rest == "flight sleep,cs action sleep,ue action sleep,flight sit,cs action sit,ue action sit," +
                       "flight swim,cs action swim,ue action swim,cs done,ue done",
            "the flight's onAction, then the director's action started, per action; story done last: " + rest);
        var order = (DefaultExecutionOrder)typeof(DragonPathDirector).GetCustomAttributes(typeof(DefaultExecutionOrder), false).FirstOrDefault();
        Expect(order != null && order.order < 0 && !typeof(DragonFlight).IsDefined(typeof(DefaultExecutionOrder), false),
            "the director updates before the flight (a plan is ready before the actions flown on it)");
        Expect(Vector3.Distance(fl.transform.position, fl.Follower.Position) < 1e-6f, "the transform follows the flight");
        Call(dir, "OnDestroy");

        var bad = new DragonPathDirector();
        bad.scene = sc;
        bad.flight = fl;
        bad.story = new[] { "sleep", "dance" };
        Call(bad, "Update");
        Expect(bad.Core == null && !bad.enabled, "a story action the scene lacks disables the director (logged once)");
        Call(bad, "OnDestroy");
        Call(fl, "OnDestroy");
        Call(sc, "OnDestroy");
        DragonPathLog.Uninstall();
    }

    public static void Run(byte[] bytes, string scenePath)
    {
        using (var scene = SceneData.FromBytes(bytes))
        {
            var names = scene.ActionNames;
            Expect(string.Join(",", names) == "drink,eat,sit,sleep,swim", "action names read from the scene: " + string.Join(",", names));
            names[0] = "changed";
            Expect(scene.ActionNames[0] == "drink", "ActionNames is a copy");
            HandoverFlight(scene);
            RefusedRequestsReportOnce(scene);
            DoneActionsKept(scene);
            Starvation(scene);
            Deadline(scene);
            StopRestartAndLiveThresholds(scene);
            BlockedReplan(scene);
            EventOrder(scene);
        }
        Components(scenePath);
    }
}
