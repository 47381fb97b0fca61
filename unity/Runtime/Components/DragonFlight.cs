using System;
using UnityEngine;

namespace DragonPath
{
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
