using System;
using System.IO;
using DragonPath.Native;
using UnityEngine;

namespace DragonPath
{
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
            DragonPathLog.ComponentAwake();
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

        void Update()
        {
            DragonPathLog.ComponentUpdate();
        }

        void OnDestroy()
        {
            if (Data != null) Data.Dispose();
        }
    }
}
