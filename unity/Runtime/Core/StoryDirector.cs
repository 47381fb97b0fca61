// When to replan and how a result joins the flight, engine-independent (DragonPathDirector drives
// it from Update with the main camera; the Mono tests drive it with a simulated clock).
using System;
using DragonPath.Native;
using UnityEngine;

namespace DragonPath
{
    /// <summary>What <see cref="StoryDirector"/> needs of a planner (<see cref="Planner"/>; tests
    /// wrap it to simulate latency).</summary>
    public interface IPlanner
    {
        ulong Request(DpPose pose, bool hasCreature, Vector3 creaturePosition, Vector3 creatureHeading, int actionsDone);
        ulong RequestHandover(DpPose pose, PlanResult flying, float atLength, float speed, int actionsDone, float leadMs);
        DpJobState Poll(ulong ticket);
        PlanResult TakeResult(ulong ticket);
        void Cancel(ulong ticket);
    }

    /// <summary>A planner that can tell whether a result is still flyable (<see cref="Planner"/>,
    /// on a live world or a fixed scene; tests fake it). <see cref="StoryDirector"/> checks the
    /// flown result with it when <see cref="WorldVersion"/> changes
    /// (<see cref="StoryDirector.ReplanWhenBlocked"/>).</summary>
    public interface IBlockCheckingPlanner : IPlanner
    {
        /// <summary>Changes whenever what <see cref="CheckResult"/> checks against may have changed
        /// (a live world: its scene and obstacle versions; a fixed scene: constant). Read every
        /// frame: cheap, no managed allocation.</summary>
        ulong WorldVersion { get; }
        /// <summary>Whether <paramref name="result"/>'s curve from arc length
        /// <paramref name="fromLength"/> metres on is blocked now, and where. No managed allocation.</summary>
        DpBlockCheck CheckResult(PlanResult result, float fromLength);
    }

    /// <summary>Replans when the user walked ≥ <see cref="ReplanMetres"/> or turned ≥
    /// <see cref="ReplanDegrees"/> (paper 6.2), polls without blocking, and joins each result to
    /// the flight:
    /// <list type="bullet">
    /// <item>while the creature flies, a request is a handover and the result is taken at the
    /// creature's nearest point on it (no jump);</item>
    /// <item>a result planned before the creature performed another action is discarded and
    /// requested again (it would repeat that action); actions done stay done;</item>
    /// <item>with <see cref="ReplanWhenBlocked"/> and a planner that checks results
    /// (<see cref="IBlockCheckingPlanner"/>), the flown result is checked from the creature on
    /// whenever the planner's world changed, and a blocked one is replanned like a walk (once per
    /// block: not again until that replan's result is taken);</item>
    /// <item>a new trigger supersedes the running request only within
    /// <see cref="KeepRunningAfter"/> × the expected latency of the first request since the last
    /// result; later ones let the running request finish and the newest pose is requested right
    /// after, so a user who keeps walking still gets a plan at least every
    /// (1 + KeepRunningAfter) latencies.</item>
    /// </list>
    /// <para>Events, all raised synchronously on the thread that calls <see cref="Update"/> and
    /// <see cref="StoryFlight.Step"/> (Unity's main thread; the planner's worker never calls
    /// managed code), in this order: <see cref="PlanReady"/> or <see cref="PlanFailed"/> (at
    /// most one per <see cref="Update"/> for a result, and a PlanFailed after it for a request the
    /// planner refused in that Update; never an action before the first PlanReady, since the
    /// flight has nothing to fly until then), <see cref="ActionStarted"/> for each story action
    /// as the creature reaches it, in story order, each once, and <see cref="StoryDone"/> right
    /// after the last one. StoryDone is the last event: the request still running then is
    /// cancelled (its result would only repeat or fail a finished story).</para></summary>
    public sealed class StoryDirector
    {
        public float ReplanMetres = 1f;
        public float ReplanDegrees = 20f;
        /// <summary>Handover lead, ms (0 = automatic, from the planner's measured latencies).</summary>
        public float HandoverLeadMs = 0f;
        /// <summary>Fraction of the expected latency after which a running request is not
        /// superseded by a new trigger (0 = never supersede, large = always).</summary>
        public float KeepRunningAfter = 0.5f;
        /// <summary>Check the flown result from the creature on whenever the planner's world
        /// changed (<see cref="IBlockCheckingPlanner.WorldVersion"/>) and replan when it is
        /// blocked (without such a planner: nothing happens).</summary>
        public bool ReplanWhenBlocked = true;

        /// <summary>A plan was taken and is now flown (owned by the flight: do not dispose).</summary>
        public event Action<PlanResult> PlanReady;
        /// <summary>A request failed (the native message); the flight goes on with the plan it
        /// had, and the next trigger requests again. Also raised when the planner refuses a
        /// request outright (e.g. a negative speed or a camera the frustum cannot be made of:
        /// <see cref="RequestsRefused"/>), once until a request is accepted again, so a bad
        /// setting reports once instead of at every trigger, and never throws out of
        /// <see cref="Update"/>.</summary>
        public event Action<string> PlanFailed;
        /// <summary>The creature reached a story action and starts it: (index in the story,
        /// action name as the scene names it). Raised from the flight's
        /// <see cref="StoryFlight.ActionReached"/>, after that event's earlier subscribers.</summary>
        public event Action<int, string> ActionStarted;
        /// <summary>The last story action was started; nothing follows.</summary>
        public event Action StoryDone;
        /// <summary>The flown result is blocked from this arc length (metres along it) on; a
        /// replan was triggered.</summary>
        public event Action<float> Blocked;

        /// <summary>Requests issued, superseded while running, and results discarded because an
        /// action was done meanwhile (for diagnostics and tests).</summary>
        public int Requests { get; private set; }
        public int Superseded { get; private set; }
        public int Discarded { get; private set; }
        /// <summary>Requests the planner refused (<see cref="PlanFailed"/>); none was queued.</summary>
        public int RequestsRefused { get; private set; }
        string _refusal; // the last refusal reported, until a request is accepted
        /// <summary>Replans triggered because the flown result was blocked, and checks made.</summary>
        public int BlockedReplans { get; private set; }
        public int BlockChecks { get; private set; }
        /// <summary>Whether a request is in flight.</summary>
        public bool Busy { get { return _ticket != 0; } }
        /// <summary>Expected request-to-result time, seconds: the slowest of the last 8 (0.3 s
        /// before the first).</summary>
        public double ExpectedLatency
        {
            get
            {
                double m = 0;
                for (int i = 0; i < _latencyCount; i++) m = Math.Max(m, _latencies[i]);
                return _latencyCount == 0 ? 0.3 : m;
            }
        }

        readonly IPlanner _planner;
        readonly IBlockCheckingPlanner _checker; // null: the planner cannot check results
        readonly StoryFlight _flight;
        readonly int _storyLength;
        readonly ReplanTrigger _trigger = new ReplanTrigger();
        readonly double[] _latencies = new double[8];
        int _latencyCount, _latencyNext;
        ulong _ticket;
        double _requestedAt, _chainStart;
        int _doneAtRequest;
        bool _handover, _pending, _stopped;
        // The world version the flown result is known to be unblocked at, the version at the
        // running request, and a block's replan: triggered (not yet requested) or requested (its
        // result not yet taken). No check while either is set.
        ulong _checkedVersion, _versionAtRequest;
        bool _blockPending, _blockRequested;

        public StoryDirector(IPlanner planner, StoryFlight flight, int storyLength)
        {
            if (planner == null) throw new ArgumentNullException("planner");
            if (flight == null) throw new ArgumentNullException("flight");
            _planner = planner;
            _checker = planner as IBlockCheckingPlanner;
            _flight = flight;
            _storyLength = storyLength;
            flight.StoryLength = storyLength;
            flight.ActionReached += OnActionReached;
            flight.StoryDone += OnStoryDone;
        }

        void OnActionReached(int storyIndex, string name)
        {
            var h = ActionStarted;
            if (h != null) h(storyIndex, name);
        }

        void OnStoryDone()
        {
            // Before telling anyone: a listener that inspects the director sees it idle.
            if (_ticket != 0) _planner.Cancel(_ticket);
            _ticket = 0;
            _pending = false;
            var h = StoryDone;
            if (h != null) h();
        }

        /// <summary>Cancels the running request and stops requesting (OnDisable).</summary>
        public void Stop()
        {
            if (_ticket != 0) _planner.Cancel(_ticket);
            _ticket = 0;
            _pending = false;
            _blockPending = _blockRequested = false;
            _stopped = true;
        }

        /// <summary>Resumes after <see cref="Stop"/>: the next update requests a plan for the
        /// user's pose then, moved or not (OnEnable).</summary>
        public void Restart()
        {
            _stopped = false;
            _trigger.Reset();
        }

        /// <summary>One frame: <paramref name="now"/> in seconds (any monotonic clock), the user's
        /// pose in the scene frame (<see cref="SceneRegistration.ToScenePose"/>) and camera position
        /// and forward in the scene root's local space (<see cref="SceneRegistration.ToLocalPoint"/>,
        /// <see cref="SceneRegistration.ToLocalDirection"/>): the replan thresholds apply to the
        /// user's motion relative to the scene, so a re-localized anchor that moved the scene
        /// past them replans too.</summary>
        public void Update(double now, DpPose pose, Vector3 position, Vector3 forward)
        {
            if (_stopped) return;
            _trigger.MoveMetres = ReplanMetres; // live: changed thresholds apply at once
            _trigger.TurnDegrees = ReplanDegrees;
            if (_trigger.Check(position, forward)) _pending = true;
            PollRunning(now);
            CheckBlocked();
            if (!_pending || _flight.ActionsDone >= _storyLength) return;
            if (_ticket == 0) Issue(now, pose);
            else if (now - _chainStart < KeepRunningAfter * ExpectedLatency)
            {
                Superseded++;
                Issue(now, pose); // the planner cancels the younger one's predecessor
            }
            // else: the running request is about to finish; the pending pose goes right after it.
        }

        void Issue(double now, DpPose pose)
        {
            // Superseding restarts the planning; the window counts from the first request since the
            // last result, so a trigger every frame cannot supersede forever.
            if (_ticket == 0) _chainStart = now;
            _pending = false;
            if (_blockPending) { _blockPending = false; _blockRequested = true; }
            if (_checker != null) _versionAtRequest = _checker.WorldVersion; // before the worker reads the world
            _doneAtRequest = _flight.ActionsDone;
            bool handover = _flight.Plan != null;
            ulong ticket;
            try
            {
                ticket = handover
                    ? _planner.RequestHandover(pose, _flight.Plan, _flight.Follower.Distance,
                        _flight.Follower.Finished ? 0f : _flight.Speed, _doneAtRequest, HandoverLeadMs)
                    : _planner.Request(pose, false, Vector3.zero, Vector3.zero, _doneAtRequest);
            }
            catch (DragonPathException e)
            {
                // Nothing was queued: the running request (if any) goes on; a block stays to be
                // requested; the next trigger tries again.
                RequestsRefused++;
                if (_blockRequested) { _blockRequested = false; _blockPending = true; }
                if (e.Message != _refusal)
                {
                    _refusal = e.Message;
                    var f = PlanFailed;
                    if (f != null) f(e.Message);
                }
                return;
            }
            _refusal = null;
            _handover = handover;
            _ticket = ticket;
            _requestedAt = now;
            Requests++;
        }

        void PollRunning(double now)
        {
            if (_ticket == 0) return;
            var state = _planner.Poll(_ticket);
            if (state == DpJobState.Done)
            {
                PlanResult result;
                try { result = _planner.TakeResult(_ticket); }
                catch (DragonPathException e)
                {
                    _ticket = 0;
                    _blockRequested = false;
                    var f = PlanFailed;
                    if (f != null) f(e.Message);
                    return;
                }
                _ticket = 0;
                _latencies[_latencyNext] = now - _requestedAt;
                _latencyNext = (_latencyNext + 1) % _latencies.Length;
                _latencyCount = Math.Min(_latencyCount + 1, _latencies.Length);
                if (_flight.ActionsDone != _doneAtRequest)
                {
                    // Planned from an earlier action: flying it would repeat what was just done.
                    result.Dispose();
                    Discarded++;
                    _pending = true;
                    return;
                }
                float resume = 0f, off;
                // In the scene frame: where the scene is placed does not matter here.
                if (_handover && _flight.Plan != null) resume = result.NearestLengthInScene(_flight.Follower.ScenePosition, out off);
                _flight.SetPlan(result, _doneAtRequest, resume);
                // Planned on the world as it was at the request or later: checked again when it
                // changed since (a block triggered after the request is still to be requested).
                _checkedVersion = _versionAtRequest;
                _blockRequested = false;
                var h = PlanReady;
                if (h != null) h(result);
            }
            else if (state == DpJobState.Failed)
            {
                var ticket = _ticket;
                _ticket = 0;
                _blockRequested = false; // checked again at the world's next change
                string message = "replan failed";
                try { _planner.TakeResult(ticket).Dispose(); }
                catch (DragonPathException e) { message = e.Message; }
                var h = PlanFailed;
                if (h != null) h(message);
            }
            else if (state == DpJobState.Cancelled)
            {
                _ticket = 0;
                _pending = true;
            }
        }

        /// <summary>When the world changed since the flown result was last known unblocked:
        /// checks it from the creature on and, blocked, triggers a replan (the pending request
        /// goes out like a walk's: a handover, superseding or after the running one).</summary>
        void CheckBlocked()
        {
            if (_checker == null || !ReplanWhenBlocked || _blockPending || _blockRequested) return;
            var plan = _flight.Plan;
            if (plan == null || _flight.ActionsDone >= _storyLength) return;
            ulong version = _checker.WorldVersion; // read before the check: a change during it is seen next frame
            if (version == _checkedVersion) return;
            _checkedVersion = version;
            BlockChecks++;
            var check = _checker.CheckResult(plan, _flight.Follower.Distance);
            if (check.blocked == 0) return;
            BlockedReplans++;
            _blockPending = true;
            _pending = true;
            var h = Blocked;
            if (h != null) h(check.at_length_m);
        }
    }
}
