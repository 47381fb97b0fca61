using System;
using System.IO;
using DragonPath.Native;
using UnityEngine;

namespace DragonPath
{
    /// <summary>Loads a .dpscene from StreamingAssets as bytes (works on UWP/HoloLens 2), by
    /// default on a worker thread: <see cref="Data"/> is null until <see cref="Status"/> is
    /// Loaded, and the components that need it wait. Selected in the Scene view, it draws the
    /// compatibility of <see cref="overlayAction"/>.</summary>
    [DisallowMultipleComponent]
    [AddComponentMenu("DragonPath/Dragon Path Scene")]
    [HelpURL(DragonPathDocs.Scene)]
    public class DragonPathScene : MonoBehaviour
    {
        [Tooltip("The baked .dpscene, relative to Assets/StreamingAssets (bake one with Window > DragonPath > Bake Scene or the dragonpath CLI).")]
        public string fileName = "campus.dpscene";
        [Tooltip("Read and load the file on a worker thread (the main thread keeps rendering; the director starts when it is loaded). Off: Awake blocks until it is loaded.")]
        public bool loadAsync = true;
        /// <summary>Action whose compatibility the Scene-view overlay shows (empty: none).</summary>
        [Tooltip("Selected in the Scene view, this component draws how well each surface suits this action (white: not at all, red: fully). Empty: no overlay.")]
        [DragonPathAction("", true)]
        public string overlayAction = "swim";
        [Tooltip("Where the baked scene's origin sits in the real world: put it on an ARAnchor / OpenXR spatial anchor / World Locking Tools pin. Position and rotation only (scale is ignored, with a warning). Empty: this GameObject's transform.")]
        public Transform sceneRoot;

        SceneRegistration _registration;
        SceneLoad _load;
        bool _published;
        string _path;
        SceneData _data;
        DpLeafInfo[] _overlay;
        string _overlayFor;

        /// <summary>The loaded scene (null while loading, after a failure, and after destroy).
        /// Owned by this component. Main thread.</summary>
        public SceneData Data { get { Publish(); return _data; } }

        /// <summary>NotStarted before Awake, then Loading, Loaded or Failed (see
        /// <see cref="Error"/>); Cancelled once destroyed while loading. Main thread.</summary>
        public SceneLoadStatus Status { get { Publish(); return _load != null ? _load.Status : SceneLoadStatus.NotStarted; } }

        /// <summary>Why the scene did not load (Status Failed): the file's exception or a
        /// <see cref="DragonPathException"/>. Logged once.</summary>
        public Exception Error { get { return _load != null ? _load.Error : null; } }

        /// <summary>Blocks until the load is over (Loaded or Failed), up to
        /// <paramref name="timeoutMs"/>; false on timeout. For tests and loading screens, not
        /// for the render thread.</summary>
        public bool WaitForLoad(int timeoutMs)
        {
            if (_load == null || !_load.Wait(timeoutMs)) return false;
            Publish();
            return true;
        }

        /// <summary>Places the scene in Unity world space through <see cref="sceneRoot"/> (this
        /// transform when empty), read on every conversion: the one object every conversion
        /// between Unity world space and this scene goes through (the director's user pose, the
        /// flight's curve, the gizmos). The same object for the component's lifetime. Main thread.</summary>
        public SceneRegistration Registration
        {
            get
            {
                if (_registration == null) _registration = new SceneRegistration();
                _registration.Root = sceneRoot != null ? sceneRoot : transform;
                return _registration;
            }
        }

        /// <summary><see cref="SceneData.QueryPoint(DpVec3, float)"/> of a Unity world point
        /// (through <see cref="Registration"/>). Throws if the scene is not loaded.</summary>
        public DpPointInfo QueryWorldPoint(Vector3 worldPoint, float clearanceCap = 0f)
        {
            var data = Data;
            if (data == null) throw new InvalidOperationException("DragonPath: " + fileName + " is not loaded (Status " + Status + ")");
            return data.QueryPoint(Registration.ToScene(worldPoint), clearanceCap);
        }

        /// <summary>The Unity world position of a WGS84 position (degrees, metres above the
        /// ellipsoid), through <see cref="Registration"/>: put the scene root where the scene's
        /// geo frame origin is (e.g. an ARCore Geospatial anchor at <see cref="SceneData.TryGetGeoFrame"/>).
        /// Throws if the scene is not loaded or has no geo frame.</summary>
        public Vector3 GeoToWorld(double latDeg, double lonDeg, double heightM)
        {
            return Registration.FromScene(Frame.ToSingle(Loaded().GeoToScene(latDeg, lonDeg, heightM)));
        }

        /// <summary>The WGS84 position of a Unity world point; the inverse of <see cref="GeoToWorld"/>.</summary>
        public DpGeoFrame WorldToGeo(Vector3 worldPoint)
        {
            return Loaded().SceneToGeo(Frame.ToDouble(Registration.ToScene(worldPoint)));
        }

        SceneData Loaded()
        {
            var data = Data;
            if (data == null) throw new InvalidOperationException("DragonPath: " + fileName + " is not loaded (Status " + Status + ")");
            return data;
        }

        void OnDrawGizmosSelected()
        {
            if (Data == null || string.IsNullOrEmpty(overlayAction)) return;
            if (_overlay == null || _overlayFor != overlayAction)
            {
                // Tried once per action name, not on every repaint: a failed call logs an error.
                _overlayFor = overlayAction;
                _overlay = new DpLeafInfo[0];
                uint a;
                if (NativeMethods.dp_scene_find_action(Data.Handle, Dp.Utf8Z(overlayAction), out a) != DpStatus.Ok) return;
                UIntPtr n;
                NativeMethods.dp_scene_export_surface_leaves(Data.Handle, IntPtr.Zero, a, null, UIntPtr.Zero, out n);
                var leaves = new DpLeafInfo[(int)n];
                if (NativeMethods.dp_scene_export_surface_leaves(Data.Handle, IntPtr.Zero, a, leaves, n, out n) != DpStatus.Ok) return;
                _overlay = leaves;
            }
            var reg = Registration;
            DpVec3 up;
            up.x = 0f; up.y = 1f; up.z = 0f;
            var worldUp = reg.FromSceneDirection(up); // the scene's up, turned with the root
            foreach (var l in _overlay)
            {
                if (l.compatibility < 0.05f) continue;
                Gizmos.color = new Color(1f, 1f - l.compatibility, 1f - l.compatibility, 0.6f);
                var c = reg.FromScene(l.center);
                Gizmos.DrawLine(c, c + worldUp * l.size_m);
            }
        }

        void Awake()
        {
            DragonPathLog.ComponentAwake();
            // Unity's API on the main thread; only the path goes to the worker.
            var path = Path.Combine(Application.streamingAssetsPath, fileName);
            if (loadAsync) Begin(SceneLoad.FromFile(path), path);
            else
            {
                SceneData data = null;
                Exception error = null;
                try { data = SceneData.FromFile(path); }
                catch (Exception e) { error = e; }
                Begin(SceneLoad.Completed(data, error), path);
            }
        }

        /// <summary>Takes over <paramref name="load"/> (Awake's, or a test's).</summary>
        internal void Begin(SceneLoad load, string path)
        {
            _load = load;
            _path = path;
            _published = false;
            Publish();
        }

        /// <summary>Hands a finished load to the main thread: the scene becomes Data, a failure
        /// is logged once.</summary>
        void Publish()
        {
            if (_load == null || _published) return;
            var status = _load.Status;
            if (status == SceneLoadStatus.Loading) return;
            _published = true;
            if (status == SceneLoadStatus.Loaded)
            {
                _data = _load.Scene;
                _overlay = null;
            }
            else if (status == SceneLoadStatus.Failed)
                Debug.LogError("DragonPath: cannot load " + _path + ": " + _load.Error.Message);
        }

        void Update()
        {
            Publish();
            DragonPathLog.ComponentUpdate();
        }

        void OnDestroy()
        {
            // Frees the scene, or cancels the load and frees a scene that arrives later.
            if (_load != null) _load.Dispose();
            _data = null;
        }
    }
}
