// Photographs location samples with a Unity camera: the scene as the app's own materials and
// lighting show it, which is what a model trained on photographs expects (the library's
// renderer paints label colours). Editor only; type-checked under Mono, run only in Unity.
using System;
using UnityEngine;

namespace DragonPath.Editor
{
    /// <summary>An <see cref="ISampleRenderer"/> on a Unity <see cref="Camera"/>: for each sample
    /// it puts the camera at the sample's eye (through the scene's registration, so a scene root
    /// that is moved or rotated is photographed where it is), looks at the location with the
    /// sample's field of view, renders into a <see cref="RenderTexture"/> and reads it back as
    /// sRGB RGB8, rows top to bottom. The camera's pose, field of view, aspect and target are put
    /// back after every render. Main thread (Unity's API). Dispose frees the textures.</summary>
    public sealed class CameraSampleRenderer : ISampleRenderer, IDisposable
    {
        readonly Camera _camera;
        readonly SceneRegistration _registration;
        RenderTexture _target;
        Texture2D _readback;

        /// <summary><paramref name="registration"/> places the scene in the world (null: the
        /// scene frame is Unity world space, as for a scene baked from the open Unity scene).</summary>
        public CameraSampleRenderer(Camera camera, SceneRegistration registration = null)
        {
            if (camera == null) throw new ArgumentNullException("camera");
            _camera = camera;
            _registration = registration ?? new SceneRegistration();
        }

        public void Render(LocationSample sample, int width, int height, byte[] rgb, int offset)
        {
            CompatibilityBake.CheckImage(rgb, offset, width, height, 1);
            if (_target == null || _target.width != width || _target.height != height)
            {
                Free();
                // sRGB: the bytes read back are gamma-encoded like a photograph's, in either colour space.
                _target = new RenderTexture(width, height, 24, RenderTextureFormat.ARGB32, RenderTextureReadWrite.sRGB);
                _readback = new Texture2D(width, height, TextureFormat.RGB24, false);
            }
            var t = _camera.transform;
            var position = t.position;
            var rotation = t.rotation;
            float fov = _camera.fieldOfView, aspect = _camera.aspect;
            var oldTarget = _camera.targetTexture;
            var oldActive = RenderTexture.active;
            try
            {
                var eye = _registration.FromScene(sample.Native.eye);
                var forward = _registration.FromSceneDirection(sample.Native.forward);
                // Up is +Y in the scene: the root's up in the world.
                var up = _registration.FromLocalDirection(Vector3.up);
                t.SetPositionAndRotation(eye, Quaternion.LookRotation(forward, up));
                _camera.fieldOfView = sample.VerticalFovDeg;
                _camera.aspect = (float)width / height;
                _camera.targetTexture = _target;
                _camera.Render();
                RenderTexture.active = _target;
                _readback.ReadPixels(new Rect(0, 0, width, height), 0, 0);
                _readback.Apply(false);
                // Unity's rows run bottom to top; the library's top to bottom.
                var raw = _readback.GetRawTextureData();
                int row = width * 3;
                for (int y = 0; y < height; y++)
                    Buffer.BlockCopy(raw, (height - 1 - y) * row, rgb, offset + y * row, row);
            }
            finally
            {
                RenderTexture.active = oldActive;
                _camera.targetTexture = oldTarget;
                _camera.fieldOfView = fov;
                _camera.aspect = aspect;
                t.SetPositionAndRotation(position, rotation);
            }
        }

        void Free()
        {
            if (_target != null) { _target.Release(); UnityEngine.Object.DestroyImmediate(_target); _target = null; }
            if (_readback != null) { UnityEngine.Object.DestroyImmediate(_readback); _readback = null; }
        }

        public void Dispose() { Free(); }
    }
}
