// STUBS, not AR Foundation: the few com.unity.xr.arfoundation types the WorldAnchor sample
// (unity/Samples~/WorldAnchor) uses, with their real names and namespaces, so the sample
// type-checks under Mono. Nothing here runs an anchor; in Unity the package's own types are used.
namespace UnityEngine.XR.ARSubsystems
{
    /// <summary>Stub of AR Foundation's TrackingState.</summary>
    public enum TrackingState { None = 0, Limited = 1, Tracking = 2 }
}

namespace UnityEngine.XR.ARFoundation
{
    /// <summary>Stub of AR Foundation's ARAnchor (a MonoBehaviour: adding it to a GameObject
    /// creates an anchor at the GameObject's pose; AR Foundation then moves the GameObject).</summary>
    public class ARAnchor : MonoBehaviour
    {
        public UnityEngine.XR.ARSubsystems.TrackingState trackingState = UnityEngine.XR.ARSubsystems.TrackingState.Tracking;
        public bool pending;
    }
}
