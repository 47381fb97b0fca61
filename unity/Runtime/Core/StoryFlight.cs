// The creature's flight through the story, engine-independent (DragonFlight drives it from
// Update): follows the current plan at constant speed and reports each story action once.
using System;
using DragonPath.Native;
using UnityEngine;

namespace DragonPath
{
    /// <summary>Flies the current plan at <see cref="Speed"/> and counts story actions across
    /// replans. Each story action is reported once: a plan's waypoint for a story step already done
    /// (reached on an earlier plan) is flown through silently.</summary>
    public sealed class StoryFlight : IDisposable
    {
        /// <summary>Metres per second along the curve.</summary>
        public float Speed = 6f;
        /// <summary>Action names by action id (from <see cref="SceneData.ActionNames"/>); an id
        /// past the end is reported as its number.</summary>
        public string[] ActionNames = new string[0];
        /// <summary>Raised when the creature reaches a story action: (story index, action name).</summary>
        public event Action<int, string> ActionReached;
        /// <summary>Raised once, when the last story action is done.</summary>
        public event Action StoryDone;

        public CurveFollower Follower { get; private set; }
        /// <summary>Story actions performed so far (across replans); never decreases.</summary>
        public int ActionsDone { get; private set; }
        /// <summary>Steps in the story (set by the director; 0 = unknown, no StoryDone).</summary>
        public int StoryLength { get; set; }
        /// <summary>The plan being flown (null before the first). Owned by the flight.</summary>
        public PlanResult Plan { get { return _plan; } }

        PlanResult _plan;
        int _base;
        readonly Action<int> _reached;

        public StoryFlight()
        {
            Follower = new CurveFollower();
            _reached = OnReached; // cached: no per-frame delegate allocation
        }

        /// <summary>Follows a new plan whose first waypoint is story action
        /// <paramref name="storyOffset"/>, from arc length <paramref name="startDistance"/> metres
        /// (a handover: where the creature is on it). Takes ownership of the plan.</summary>
        public void SetPlan(PlanResult plan, int storyOffset, float startDistance)
        {
            if (plan == null) throw new ArgumentNullException("plan");
            if (_plan != null && !ReferenceEquals(_plan, plan)) _plan.Dispose();
            _plan = plan;
            _base = storyOffset;
            Follower.SetPlan(plan, startDistance);
        }

        /// <summary>The name of action id <paramref name="action"/>.</summary>
        public string NameOf(uint action)
        {
            return action < ActionNames.Length ? ActionNames[action] : action.ToString();
        }

        /// <summary>Advances by Speed × dt metres, reporting the actions reached.</summary>
        public void Step(float dt)
        {
            if (_plan != null) Follower.Step(dt, Speed, _reached);
        }

        void OnReached(int i)
        {
            var w = _plan.Waypoints[i];
            // The waypoint's own story step: steps the plan dropped before it count as done.
            int story = _base + (int)w.step;
            if (story < ActionsDone) return; // done on an earlier plan: never twice
            ActionsDone = story + 1;
            var h = ActionReached;
            if (h != null) h(story, NameOf(w.action));
            if (StoryLength > 0 && ActionsDone >= StoryLength)
            {
                var d = StoryDone;
                if (d != null) d();
            }
        }

        public void Dispose()
        {
            if (_plan != null) _plan.Dispose();
            _plan = null;
        }
    }
}
