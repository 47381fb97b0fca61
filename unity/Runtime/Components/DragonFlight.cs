using System;
using UnityEngine;

namespace DragonPath
{
    /// <summary>Moves the creature along the curve at constant speed, facing along the tangent,
    /// and raises <see cref="onAction"/> (and an Animator trigger of the same name) once per story
    /// action. Action names come from the scene (<see cref="SceneData.ActionNames"/>), set by the
    /// director.</summary>
    [DisallowMultipleComponent]
    [AddComponentMenu("DragonPath/Dragon Flight")]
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
            transform.position = Core.Follower.Position;
            if (Core.Follower.Forward.sqrMagnitude > 0f) transform.rotation = Quaternion.LookRotation(Core.Follower.Forward, Vector3.up);
        }

        void OnDrawGizmos()
        {
            var plan = Core != null ? Core.Plan : null;
            if (plan == null) return;
            Gizmos.color = Color.red;
            Vector3 prev, d;
            plan.EvaluateAtLength(0, out prev, out d);
            for (float s = 1f; s <= plan.Length; s += 1f)
            {
                Vector3 p;
                plan.EvaluateAtLength(s, out p, out d);
                Gizmos.DrawLine(prev, p);
                prev = p;
            }
            Gizmos.color = Color.blue;
            foreach (var w in plan.Waypoints) Gizmos.DrawSphere(Frame.FromNative(w.position), 0.5f);
        }

        void OnDestroy()
        {
            if (Core != null) Core.Dispose();
        }
    }
}
