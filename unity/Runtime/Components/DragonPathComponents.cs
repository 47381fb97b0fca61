// The Unity components: a scene from StreamingAssets, a director that replans as the user moves,
// a flight that follows the curve, and a label for baking.
using System;
using System.IO;
using DragonPath.Native;
using UnityEngine;
using UnityEngine.Events;

namespace DragonPath
{
    /// <summary>Labels a mesh for the editor bake window (ground, grass, water, tree, building,
    /// road, rock, or your own).</summary>
    public class DragonPathLabel : MonoBehaviour
    {
        public string label = "ground";
    }

    /// <summary>Loads a .dpscene from StreamingAssets as bytes (works on UWP/HoloLens 2).
    /// Selected in the Scene view, it draws the compatibility of <see cref="overlayAction"/>.</summary>
    public class DragonPathScene : MonoBehaviour
    {
        public string fileName = "campus.dpscene";
        /// <summary>Action whose compatibility the Scene-view overlay shows (empty: none).</summary>
        public string overlayAction = "swim";
        public SceneData Data { get; private set; }
        DpLeafInfo[] _overlay;
        string _overlayFor;

        void OnDrawGizmosSelected()
        {
            if (Data == null || string.IsNullOrEmpty(overlayAction)) return;
            if (_overlay == null || _overlayFor != overlayAction)
            {
                uint a;
                if (NativeMethods.dp_scene_find_action(Data.Handle, Dp.Utf8Z(overlayAction), out a) != DpStatus.Ok) return;
                UIntPtr n;
                NativeMethods.dp_scene_export_surface_leaves(Data.Handle, IntPtr.Zero, a, null, UIntPtr.Zero, out n);
                _overlay = new DpLeafInfo[(int)n];
                if (NativeMethods.dp_scene_export_surface_leaves(Data.Handle, IntPtr.Zero, a, _overlay, n, out n) != DpStatus.Ok) { _overlay = null; return; }
                _overlayFor = overlayAction;
            }
            foreach (var l in _overlay)
            {
                if (l.compatibility < 0.05f) continue;
                Gizmos.color = new Color(1f, 1f - l.compatibility, 1f - l.compatibility, 0.6f);
                var c = Frame.FromNative(l.center);
                Gizmos.DrawLine(c, c + Vector3.up * l.size_m);
            }
        }

        void Awake()
        {
            var path = Path.Combine(Application.streamingAssetsPath, fileName);
            try
            {
                Data = SceneData.FromBytes(File.ReadAllBytes(path));
            }
            catch (Exception e)
            {
                Debug.LogError("DragonPath: cannot load " + path + ": " + e.Message);
            }
        }

        void OnDestroy()
        {
            if (Data != null) Data.Dispose();
        }
    }

    [Serializable]
    public class ActionEvent : UnityEvent<string> { }

    /// <summary>Holds the story, watches the main camera, requests a replan when the user moved
    /// ≥ 1 m or turned beyond the threshold (paper 6.2), and polls each frame without blocking.</summary>
    public class DragonPathDirector : MonoBehaviour
    {
        public DragonPathScene scene;
        public DragonFlight flight;
        public string[] story = { "sleep", "sit", "swim" };
        public float replanMetres = 1f;
        public float replanDegrees = 20f;
        /// <summary>HoloLens 2 holographic frustum (vertical degrees, aspect).</summary>
        public float verticalFov = 29f, aspect = 1.52f;

        /// <summary>Handover lead, milliseconds: how long after a request its result joins the curve
        /// the creature flies. 0 = automatic (from the planner's measured latencies).</summary>
        public float handoverLeadMs = 0f;

        Planner _planner;
        readonly ReplanTrigger _trigger = new ReplanTrigger();
        ulong _ticket;
        int _doneBefore;
        bool _handover;

        void Start()
        {
            if (scene == null || scene.Data == null) { enabled = false; return; }
            _planner = new Planner(scene.Data);
            var ids = new uint[story.Length];
            for (int i = 0; i < story.Length; i++) ids[i] = scene.Data.FindAction(story[i]);
            _planner.SetStory(ids);
            _trigger.MoveMetres = replanMetres;
            _trigger.TurnDegrees = replanDegrees;
        }

        void Update()
        {
            var cam = Camera.main;
            if (_planner == null || cam == null) return;
            var t = cam.transform;
            if (_trigger.Check(t.position, t.forward))
            {
                var pose = Dp.Pose(t.position, t.rotation, verticalFov, aspect, cam.nearClipPlane, cam.farClipPlane);
                bool flying = flight != null && flight.Plan != null && flight.Follower.Distance > 0f;
                _doneBefore = flight != null ? flight.ActionsDone : 0;
                if (_doneBefore >= story.Length) return;
                // Latency-aware handover: the result follows the flown curve from the creature for
                // the lead, then the new plan; the swap below resumes at the creature's nearest point.
                _handover = flying;
                _ticket = flying
                    ? _planner.RequestHandover(pose, flight.Plan, flight.Follower.Distance,
                        flight.Follower.Finished ? 0f : flight.speed, _doneBefore, handoverLeadMs)
                    : _planner.Request(pose, false, Vector3.zero, Vector3.zero, _doneBefore);
            }
            if (_ticket != 0)
            {
                var state = _planner.Poll(_ticket);
                if (state == DpJobState.Done)
                {
                    if (flight != null)
                    {
                        var result = _planner.TakeResult(_ticket);
                        float resume = 0f, off;
                        if (_handover && flight.Plan != null) resume = result.NearestLength(flight.Follower.Position, out off);
                        flight.SetPlan(result, _doneBefore, resume);
                    }
                    _ticket = 0;
                }
                else if (state == DpJobState.Failed)
                {
                    try { _planner.TakeResult(_ticket); }
                    catch (DragonPathException e) { Debug.LogError("DragonPath replan failed: " + e.Message); }
                    _ticket = 0;
                }
                else if (state == DpJobState.Cancelled) _ticket = 0;
            }
        }

        void OnDestroy()
        {
            if (_planner != null) _planner.Dispose();
        }
    }

    /// <summary>Moves the creature along the curve at constant speed, facing along the tangent,
    /// and raises <see cref="onAction"/> (and an Animator trigger of the same name) at each waypoint.</summary>
    public class DragonFlight : MonoBehaviour
    {
        public float speed = 6f;
        public Animator animator;
        public ActionEvent onAction = new ActionEvent();
        public string[] actionNames = { "drink", "eat", "sit", "sleep", "swim" };
        public CurveFollower Follower { get; private set; }
        /// <summary>Story actions performed so far (across replans).</summary>
        public int ActionsDone { get; private set; }

        PlanResult _plan;
        int _base;
        Action<int> _reached;

        /// <summary>The plan being flown (null before the first).</summary>
        public PlanResult Plan { get { return _plan; } }

        void Awake()
        {
            Follower = new CurveFollower();
            _reached = OnReached; // cached: no per-frame delegate allocation
        }

        /// <summary>Follows a new plan whose first waypoint is story action `storyOffset`, from arc
        /// length `startDistance` metres (a handover: where the creature is on it).</summary>
        public void SetPlan(PlanResult plan, int storyOffset, float startDistance = 0f)
        {
            if (_plan != null) _plan.Dispose();
            _plan = plan;
            _base = storyOffset;
            Follower.SetPlan(plan, startDistance);
        }

        void OnReached(int i)
        {
            // The waypoint's own story step: steps the plan dropped before it count as done.
            ActionsDone = _base + (int)_plan.Waypoints[i].step + 1;
            var a = _plan.Waypoints[i].action;
            var name = a < actionNames.Length ? actionNames[a] : a.ToString();
            onAction.Invoke(name);
            if (animator != null) animator.SetTrigger(name);
        }

        void Update()
        {
            if (_plan == null) return;
            Follower.Step(Time.deltaTime, speed, _reached);
            transform.position = Follower.Position;
            if (Follower.Forward.sqrMagnitude > 0f) transform.rotation = Quaternion.LookRotation(Follower.Forward, Vector3.up);
        }

        void OnDrawGizmos()
        {
            if (_plan == null) return;
            Gizmos.color = Color.red;
            Vector3 prev, d;
            _plan.EvaluateAtLength(0, out prev, out d);
            for (float s = 1f; s <= _plan.Length; s += 1f)
            {
                Vector3 p;
                _plan.EvaluateAtLength(s, out p, out d);
                Gizmos.DrawLine(prev, p);
                prev = p;
            }
            Gizmos.color = Color.blue;
            foreach (var w in _plan.Waypoints) Gizmos.DrawSphere(Frame.FromNative(w.position), 0.5f);
        }

        void OnDestroy()
        {
            if (_plan != null) _plan.Dispose();
        }
    }
}
