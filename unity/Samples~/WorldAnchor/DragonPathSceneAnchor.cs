// Sample: puts a DragonPathScene on an AR Foundation anchor (HoloLens 2: OpenXR with the Mixed
// Reality OpenXR plugin; MRTK3 uses the same XR Origin). Needs com.unity.xr.arfoundation 5 or
// later and an ARAnchorManager on the XR Origin. See README.md beside this file.
using UnityEngine;
using UnityEngine.XR.ARFoundation;
using UnityEngine.XR.ARSubsystems;

namespace DragonPath.Samples
{
    /// <summary>Anchors the baked scene's origin at a chosen pose and keeps the dragon attached to
    /// it: <see cref="PlaceAt"/> creates an ARAnchor there and makes its transform the scene's
    /// <see cref="DragonPathScene.sceneRoot"/>. AR Foundation moves the anchor's GameObject when
    /// the device re-localizes; everything DragonPath shows is re-expressed through that root
    /// every frame, so nothing else has to move.</summary>
    [DisallowMultipleComponent]
    [AddComponentMenu("DragonPath/Samples/Dragon Path Scene Anchor")]
    [HelpURL(DragonPathDocs.Page + "#placing-the-scene-in-the-world")]
    public class DragonPathSceneAnchor : MonoBehaviour
    {
        [Tooltip("The scene to place.")]
        public DragonPathScene scene;
        [Tooltip("Optional: replans at once after a re-localization and pauses while the anchor is not tracked.")]
        public DragonPathDirector director;
        [Tooltip("Where the scene's origin goes (e.g. a marker the user placed with an MRTK3 manipulator, or the point where the baked campus's origin was surveyed). Empty: place it yourself with PlaceAt.")]
        public Transform placement;
        [Tooltip("Place the scene at the placement Transform in Start (off: call PlaceAt yourself).")]
        public bool placeOnStart = true;
        [Tooltip("An anchor pose change beyond this between two frames is a re-localization, metres.")]
        public float relocalizedMetres = 0.05f;

        ARAnchor _anchor;
        Vector3 _lastPosition;
        bool _tracked = true;

        /// <summary>The anchor the scene is on (null before <see cref="PlaceAt"/>).</summary>
        public ARAnchor Anchor { get { return _anchor; } }

        void Start()
        {
            if (placeOnStart && placement != null) PlaceAt(placement.position, placement.rotation);
        }

        /// <summary>Anchors the scene's origin at <paramref name="position"/>, turned about the
        /// vertical by <paramref name="rotation"/>'s heading (the baked scene's +Y stays up).
        /// Called again, it moves the scene to a new anchor and drops the old one.</summary>
        public void PlaceAt(Vector3 position, Quaternion rotation)
        {
            var forward = rotation * Vector3.forward;
            forward.y = 0f;
            var upright = forward.sqrMagnitude > 1e-6f ? Quaternion.LookRotation(forward.normalized, Vector3.up) : Quaternion.identity;

            // A new GameObject per anchor: adding ARAnchor creates the anchor at the object's pose
            // (AR Foundation 5+; on 6 ARAnchorManager.TryAddAnchorAsync does the same), and from
            // then on AR Foundation owns the object's pose: do not move it yourself.
            var go = new GameObject("DragonPath scene anchor");
            go.transform.SetPositionAndRotation(position, upright);
            var old = _anchor;
            _anchor = go.AddComponent<ARAnchor>();
            // The scene root: position and rotation only (keep its scale 1; scale a child for looks).
            // Parenting a root under the anchor works the same; assigning it is enough.
            scene.sceneRoot = go.transform;
            if (old != null) Destroy(old.gameObject);
            _lastPosition = go.transform.position;
            Replan();
        }

        void Update()
        {
            if (_anchor == null) return;
            bool tracked = _anchor.trackingState == TrackingState.Tracking;
            if (tracked != _tracked)
            {
                _tracked = tracked;
                // Lost: the anchor's pose is stale; the dragon keeps flying its curve in scene space
                // but no new plan is made from a user pose relative to a pose we do not trust.
                if (director != null) director.enabled = tracked; // enabled again: replans at once
            }
            var p = _anchor.transform.position;
            if (Vector3.Distance(p, _lastPosition) > relocalizedMetres)
            {
                // Re-localized: the root jumped to where the real place is now. The dragon, its
                // curve and the gizmos follow by themselves (re-expressed through the root every
                // frame); the user's pose relative to the scene changed, so plan again now rather
                // than waiting for the walk thresholds.
                Debug.Log("DragonPath: the scene anchor re-localized by " + Vector3.Distance(p, _lastPosition) + " m");
                Replan();
            }
            _lastPosition = p;
        }

        void Replan()
        {
            if (director != null && director.Core != null) director.Core.Restart();
        }
    }
}
