using System;
using DragonPath.Native;
using UnityEngine;

namespace DragonPath
{
    /// <summary>Moves the creature along the curve at constant speed, facing along the tangent,
    /// and raises <see cref="onAction"/> (and an Animator trigger of the same name) once per story
    /// action. Action names come from the scene (<see cref="SceneData.ActionNames"/>), set by the
    /// director.</summary>
    [DisallowMultipleComponent]
    [AddComponentMenu("DragonPath/Dragon Flight")]
    [HelpURL(DragonPathDocs.Flight)]
    public class DragonFlight : MonoBehaviour
    {
        [Tooltip("Flight speed along the curve, metres per second.")]
        public float speed = 6f;
        [Tooltip("Optional: receives a trigger named after each action as the creature reaches it.")]
        public Animator animator;
        [Tooltip("Raised once per story action with the action's name (as the scene names it).")]
        public ActionEvent onAction = new ActionEvent();

        /// <summary>The engine-independent flight (plan, follower, actions done).</summary>
        public StoryFlight Core { get; private set; }
        public CurveFollower Follower { get { return Core.Follower; } }
        /// <summary>Story actions performed so far (across replans).</summary>
        public int ActionsDone { get { return Core.ActionsDone; } }
        /// <summary>The plan being flown (null before the first).</summary>
        public PlanResult Plan { get { return Core.Plan; } }

        void Awake()
        {
            DragonPathLog.ComponentAwake();
            Core = new StoryFlight();
            Core.ActionReached += OnReached;
        }

        void OnReached(int storyIndex, string name)
        {
            onAction.Invoke(name);
            if (animator != null) animator.SetTrigger(name);
        }

        void Update()
        {
            DragonPathLog.ComponentUpdate();
            if (Core.Plan == null) return;
            Core.Speed = speed;
            Core.Step(Time.deltaTime);
            Place();
        }

        void LateUpdate()
        {
            // Again after every Update: an anchor re-localized (or moved by the app) this frame
            // carries the dragon with it, whatever ran first.
            if (Core != null && Core.Plan != null) Place();
        }

        /// <summary>The curve's point in the scene frame, re-expressed in Unity world space through
        /// the follower's registration (the scene root's pose now).</summary>
        void Place()
        {
            var f = Core.Follower;
            transform.position = f.Position;
            var forward = f.Forward;
            if (forward.sqrMagnitude > 0f) transform.rotation = Quaternion.LookRotation(forward, f.Registration.FromLocalDirection(Vector3.up));
        }

        void OnDrawGizmos()
        {
            var plan = Core != null ? Core.Plan : null;
            if (plan == null) return;
            var reg = Core.Follower.Registration;
            Gizmos.color = Color.red;
            DpVec3 p, d;
            plan.EvaluateInScene(0, out p, out d);
            var prev = reg.FromScene(p);
            for (float s = 1f; s <= plan.Length; s += 1f)
            {
                plan.EvaluateInScene(s, out p, out d);
                var next = reg.FromScene(p);
                Gizmos.DrawLine(prev, next);
                prev = next;
            }
            Gizmos.color = Color.blue;
            foreach (var w in plan.Waypoints) Gizmos.DrawSphere(reg.FromScene(w.position), 0.5f);
        }

        void OnDestroy()
        {
            if (Core != null) Core.Dispose();
        }
    }
}
