using System;
using DragonPath.Native;
using UnityEngine;
using UnityEngine.Events;

namespace DragonPath
{
    /// <summary>Holds the story, watches the main camera and replans as the user moves (see
    /// <see cref="StoryDirector"/>: handovers without jumps, done actions kept, a request deadline,
    /// no starving supersedes). Thresholds are read every frame; disabling cancels the running
    /// request, enabling replans at once.
    /// <para>Plans on <see cref="scene"/>'s baked .dpscene, or with <see cref="spatialMap"/> on
    /// that live world (the headset's spatial mesh and the people around), where a flown path
    /// that becomes blocked is replanned (<see cref="replanWhenBlocked"/>).</para>
    /// <para>Events (C# and inspector): plan ready, plan failed, action started, story done, path
    /// blocked, on the main thread in the order <see cref="StoryDirector"/> defines. For each occurrence the C#
    /// event is raised first, then the UnityEvent. The director updates before the flight
    /// (<c>[DefaultExecutionOrder(-100)]</c>), so within a frame a plan's PlanReady comes before
    /// the actions the flight then reaches on it. Subscribe at any time: the events exist before
    /// the scene is loaded.</para></summary>
    [DefaultExecutionOrder(-100)]
    [DisallowMultipleComponent]
    [AddComponentMenu("DragonPath/Dragon Path Director")]
    [HelpURL(DragonPathDocs.Director)]
    public class DragonPathDirector : MonoBehaviour
    {
        [Tooltip("The scene component whose baked .dpscene is planned on (not needed with a spatial map).")]
        public DragonPathScene scene;
        [Tooltip("Optional: plan on this spatial map's live world (the headset's mesh and the people around) instead of the scene's .dpscene; the map's registration places the user.")]
        public DragonPathSpatialMap spatialMap;
        [Tooltip("The creature's flight component.")]
        public DragonFlight flight;
        [Tooltip("Story actions in order, by the names the scene's actions have.")]
        [DragonPathAction("scene")]
        public string[] story = { "sleep", "sit", "swim" };
        [Tooltip("Replan when the user walked this far, metres (paper 6.2: 1 m).")]
        public float replanMetres = 1f;
        [Tooltip("Replan when the user turned this much, degrees (paper 6.2: 20°).")]
        public float replanDegrees = 20f;
        [Tooltip("HoloLens 2 holographic frustum: vertical field of view, degrees.")]
        public float verticalFov = 29f;
        [Tooltip("HoloLens 2 holographic frustum: aspect ratio.")]
        public float aspect = 1.52f;
        [Tooltip("Handover lead, ms: how long after a request its result joins the flown curve. 0 = automatic (from measured latencies).")]
        public float handoverLeadMs = 0f;
        [Tooltip("Planning deadline per request, ms (annealing stops with the best plan so far). 0 = none.")]
        public float deadlineMs = 500f;
        [Tooltip("A new trigger supersedes the running request only while it is younger than this fraction of the expected latency.")]
        public float keepRunningAfter = 0.5f;
        [Tooltip("When the planner's world changes, check the flown curve from the creature on and replan when it is blocked (solid geometry or a moving obstacle). A baked scene never changes: this matters for planners on a live world.")]
        public bool replanWhenBlocked = true;

        [Tooltip("Raised when a new plan is taken and the creature flies it (the first plan, and every replan after).")]
        public UnityEvent onPlanReady = new UnityEvent();
        [Tooltip("Raised when a plan request fails, with the reason; the creature keeps flying the plan it had and the next trigger requests again.")]
        public PlanFailedEvent onPlanFailed = new PlanFailedEvent();
        [Tooltip("Raised when the creature reaches a story action and starts it, with the action's name (each story action once, in story order).")]
        public ActionEvent onActionStarted = new ActionEvent();
        [Tooltip("Raised once, right after the last story action started; no event follows it.")]
        public UnityEvent onStoryDone = new UnityEvent();
        [Tooltip("Raised when the live world changed so that the flown path is blocked ahead of the creature (a person stepped in, the spatial map grew a wall), with the arc length along the flown curve where, metres; a replan from the creature is already requested.")]
        public PathBlockedEvent onPathBlocked = new PathBlockedEvent();

        /// <summary>A new plan is flown (owned by the flight: read it, do not dispose it). Then
        /// <see cref="onPlanReady"/>.</summary>
        public event Action<PlanResult> PlanReady;
        /// <summary>A request failed: the native message (also logged). Then <see cref="onPlanFailed"/>.</summary>
        public event Action<string> PlanFailed;
        /// <summary>The creature starts a story action: (index in <see cref="story"/>, action
        /// name). Then <see cref="onActionStarted"/>.</summary>
        public event Action<int, string> ActionStarted;
        /// <summary>The last story action started. Then <see cref="onStoryDone"/>.</summary>
        public event Action StoryDone;
        /// <summary>The flown path is blocked from this arc length on (metres along the flown
        /// curve); a replan was requested. Then <see cref="onPathBlocked"/>. Only a live world
        /// (<see cref="spatialMap"/>) changes, so only there.</summary>
        public event Action<float> PathBlocked;

        /// <summary>The engine-independent director (null until the scene is loaded: while it
        /// loads the director waits; if it fails to load, the director disables itself).</summary>
        public StoryDirector Core { get; private set; }
        Planner _planner;

        /// <summary>Where the scene (or the spatial map's world) is in Unity world space.</summary>
        SceneRegistration Registration
        {
            get
            {
                if (spatialMap != null) return spatialMap.Registration;
                return scene != null ? scene.Registration : _identity;
            }
        }
        readonly SceneRegistration _identity = new SceneRegistration();

        bool EnsureStarted()
        {
            if (Core != null) return true;
            if (flight == null || flight.Core == null) return false;
            SceneData data = null, snapshot = null;
            DragonPathWorld world = null;
            if (spatialMap != null)
            {
                world = spatialMap.World;
                if (world == null)
                {
                    // Not awake yet (its GameObject inactive): wait. Awake and failed: say so once, stop.
                    if (!spatialMap.enabled)
                    {
                        Debug.LogError("DragonPath: the director's spatial map has no world (it logged why)");
                        enabled = false;
                    }
                    return false;
                }
            }
            else
            {
                if (scene == null) return false;
                data = scene.Data;
                if (data == null)
                {
                    // Still loading (on a worker thread): wait. It will not load: say so once, stop.
                    var status = scene.Status;
                    if (status == SceneLoadStatus.Failed || status == SceneLoadStatus.Cancelled)
                    {
                        Debug.LogError("DragonPath: the director has no scene: " + scene.fileName + " did not load");
                        enabled = false;
                    }
                    return false;
                }
            }
            try
            {
                if (world != null)
                {
                    // The world's actions, as of now (a live world keeps the actions it was made with).
                    snapshot = world.Snapshot();
                    data = snapshot;
                }
                DpPlannerParams p;
                Dp.Check(NativeMethods.dp_planner_params_default(out p));
                p.deadline_ms = deadlineMs;
                _planner = world != null ? new Planner(world, p) : new Planner(data, p);
                var ids = new uint[story.Length];
                for (int i = 0; i < story.Length; i++) ids[i] = data.FindAction(story[i]);
                _planner.SetStory(ids);
                flight.Core.ActionNames = data.ActionNames;
            }
            catch (Exception e)
            {
                // e.g. a story action the scene does not have, or no story, or no plugin: say so
                // once, not every frame, and leave no planner (nor its thread) behind.
                Debug.LogError("DragonPath: cannot start the director: " + e.Message);
                if (_planner != null) _planner.Dispose();
                _planner = null;
                enabled = false;
                return false;
            }
            finally
            {
                if (snapshot != null) snapshot.Dispose();
            }
            // The flight is re-expressed through the scene's root, the pose is taken through it.
            flight.Core.Follower.Registration = Registration;
            Core = new StoryDirector(_planner, flight.Core, story.Length);
            Core.PlanReady += OnPlanReady;
            Core.PlanFailed += OnPlanFailed;
            Core.ActionStarted += OnActionStarted;
            Core.StoryDone += OnStoryDone;
            Core.Blocked += OnPathBlocked;
            return true;
        }

        void OnPlanReady(PlanResult plan)
        {
            var h = PlanReady;
            if (h != null) h(plan);
            onPlanReady.Invoke();
        }

        void OnPlanFailed(string message)
        {
            Debug.LogError("DragonPath replan failed: " + message);
            var h = PlanFailed;
            if (h != null) h(message);
            onPlanFailed.Invoke(message);
        }

        void OnActionStarted(int storyIndex, string name)
        {
            var h = ActionStarted;
            if (h != null) h(storyIndex, name);
            onActionStarted.Invoke(name);
        }

        void OnStoryDone()
        {
            var h = StoryDone;
            if (h != null) h();
            onStoryDone.Invoke();
        }

        void OnPathBlocked(float atLengthM)
        {
            var h = PathBlocked;
            if (h != null) h(atLengthM);
            onPathBlocked.Invoke(atLengthM);
        }

        void Awake()
        {
            DragonPathLog.ComponentAwake();
        }

        void OnEnable()
        {
            if (Core != null) Core.Restart();
        }

        void OnDisable()
        {
            if (Core != null) Core.Stop();
        }

        void Update()
        {
            DragonPathLog.ComponentUpdate();
            var cam = Camera.main;
            if (cam == null || !EnsureStarted()) return;
            Core.ReplanMetres = replanMetres;
            Core.ReplanDegrees = replanDegrees;
            Core.HandoverLeadMs = handoverLeadMs;
            Core.KeepRunningAfter = keepRunningAfter;
            Core.ReplanWhenBlocked = replanWhenBlocked;
            var t = cam.transform;
            var reg = Registration;
            var pose = reg.ToScenePose(t.position, t.rotation, verticalFov, aspect, cam.nearClipPlane, cam.farClipPlane);
            try
            {
                Core.Update(Time.realtimeSinceStartup, pose, reg.ToLocalPoint(t.position), reg.ToLocalDirection(t.forward));
                _updateError = null;
            }
            catch (DragonPathException e)
            {
                // Refused requests arrive as PlanFailed; anything else from the planner is
                // reported once per message, and the next frame tries again.
                if (e.Message != _updateError) Debug.LogError("DragonPath director: " + e.Message);
                _updateError = e.Message;
            }
        }

        string _updateError;

        void OnDestroy()
        {
            if (Core != null) Core.Stop();
            if (_planner == null) return;
            // Freeing a planner joins its worker (until its plan reaches the next annealing step,
            // tens of ms on a headset): off the main thread, so a scene change does not stall.
            var planner = _planner;
            _planner = null;
            System.Threading.ThreadPool.QueueUserWorkItem(_ => planner.Dispose());
        }
    }
}
