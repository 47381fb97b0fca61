// Photographs location samples with a Unity camera: the scene as the app's own materials and
// lighting show it, which is what a model trained on photographs expects (the library's
// renderer paints label colours). Editor only; type-checked under Mono, run only in Unity.
using System;
using UnityEngine;

namespace DragonPath.Editor
{
    /// <summary>An <see cref="ISampleRenderer"/> on a Unity camera: a hidden copy of the camera you
    /// give (its clear flags, background, culling mask, clip planes, rendering path; the copy is
    /// made once) is put at each sample's eye (through the scene's registration, so a moved or
    /// rotated scene root is photographed where it is), looks at the location with the sample's
    /// vertical field of view and the image's aspect, renders into an sRGB
    /// <see cref="RenderTexture"/> and is read back as RGB8, rows top to bottom. The copy is
    /// perspective, not physical (a physical camera's gate fit would change the field of view) and
    /// fills the image; your camera is never changed. Main thread (Unity's API). Dispose frees
    /// the copy and the textures.</summary>
    public sealed class CameraSampleRenderer : ISampleRenderer, IDisposable
    {
        readonly SceneRegistration _registration;
        GameObject _holder;
        Camera _camera;
        RenderTexture _target;
        Texture2D _readback;

        /// <summary><paramref name="registration"/> places the scene in the world (null: the
        /// scene frame is Unity world space, as for a scene baked from the open Unity scene).
        /// Render pipelines' per-camera data (e.g. URP's) is not copied: the copy renders with the
        /// pipeline's defaults for a camera.</summary>
        public CameraSampleRenderer(Camera camera, SceneRegistration registration = null)
        {
            if (camera == null) throw new ArgumentNullException("camera");
            _registration = registration ?? new SceneRegistration();
            _holder = new GameObject("DragonPath sample camera");
            _holder.hideFlags = HideFlags.HideAndDontSave;
            _camera = _holder.AddComponent<Camera>();
            _camera.CopyFrom(camera);
            _camera.enabled = false; // rendered on demand only
            _camera.usePhysicalProperties = false;
            _camera.orthographic = false;
            _camera.rect = new Rect(0, 0, 1, 1);
        }

        public void Render(LocationSample sample, int width, int height, byte[] rgb, int offset)
        {
            if (_camera == null) throw new ObjectDisposedException("CameraSampleRenderer");
            CompatibilityBake.CheckImage(rgb, offset, width, height, 1);
            if (_target == null || _target.width != width || _target.height != height)
            {
                FreeTextures();
                // sRGB: the bytes read back are gamma-encoded like a photograph's, in either colour space.
                _target = new RenderTexture(width, height, 24, RenderTextureFormat.ARGB32, RenderTextureReadWrite.sRGB);
                _readback = new Texture2D(width, height, TextureFormat.RGB24, false);
            }
            var eye = _registration.FromScene(sample.Native.eye);
            var forward = _registration.FromSceneDirection(sample.Native.forward);
            // Up is +Y in the scene: the root's up in the world.
            var up = _registration.FromLocalDirection(Vector3.up);
            _camera.transform.SetPositionAndRotation(eye, Quaternion.LookRotation(forward, up));
            _camera.fieldOfView = sample.VerticalFovDeg;
            _camera.aspect = (float)width / height;
            _camera.targetTexture = _target;
            var oldActive = RenderTexture.active;
            try
            {
                _camera.Render();
                RenderTexture.active = _target;
                // Into the texture's CPU copy; no upload back to the GPU is needed to read it.
                _readback.ReadPixels(new Rect(0, 0, width, height), 0, 0);
                FlipRows(_readback.GetRawTextureData(), width, height, rgb, offset);
            }
            finally
            {
                RenderTexture.active = oldActive;
                _camera.targetTexture = null;
            }
        }

        /// <summary>Copies an RGB8 image whose rows run bottom to top (Unity's textures) into
        /// <paramref name="rgb"/> at <paramref name="offset"/> with rows top to bottom (the library's).</summary>
        public static void FlipRows(byte[] bottomUp, int width, int height, byte[] rgb, int offset)
        {
            int row = width * 3;
            if (bottomUp == null || bottomUp.Length < row * height)
                throw new ArgumentException("the read-back image holds " + (bottomUp == null ? 0 : bottomUp.Length) + " bytes, not " + row * height, "bottomUp");
            for (int y = 0; y < height; y++)
                Buffer.BlockCopy(bottomUp, (height - 1 - y) * row, rgb, offset + y * row, row);
        }

        void FreeTextures()
        {
            if (_target != null) { _target.Release(); UnityEngine.Object.DestroyImmediate(_target); _target = null; }
            if (_readback != null) { UnityEngine.Object.DestroyImmediate(_readback); _readback = null; }
        }

        public void Dispose()
        {
            FreeTextures();
            if (_holder != null) UnityEngine.Object.DestroyImmediate(_holder);
            _holder = null;
            _camera = null;
        }
    }
}
