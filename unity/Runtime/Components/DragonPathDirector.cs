using DragonPath.Native;
using UnityEngine;

namespace DragonPath
{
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
}
