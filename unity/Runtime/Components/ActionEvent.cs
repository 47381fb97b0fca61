using System;
using UnityEngine.Events;

namespace DragonPath
{
    /// <summary>An inspector event with a story action's name (as the scene names it). A class of
    /// its own, as UnityEvent&lt;T&gt; fields are serialized only as a named subclass before Unity 2020.1.</summary>
    [Serializable]
    public class ActionEvent : UnityEvent<string> { }

    /// <summary>An inspector event with why a plan request failed (the native message).</summary>
    [Serializable]
    public class PlanFailedEvent : UnityEvent<string> { }

    /// <summary>An inspector event with the arc length along the flown curve, metres, from which
    /// the path is blocked.</summary>
    [Serializable]
    public class PathBlockedEvent : UnityEvent<float> { }
}
