// Location compatibility from the engine (paper section 4): sample the scene's surface locations,
// photograph each with a camera (a Unity camera in the Editor, the library's own renderer
// elsewhere), run a model on the photographs (the native ONNX predictor, or the engine's own, e.g.
// Unity Sentis) and bake the per-leaf mean (eq. 3) into a new scene. Engine-independent (no
// UnityEditor), so Mono runs it against the real library; the Unity camera is
// CameraSampleRenderer.cs and the Editor window DragonPathCompatibilityWindow.cs.
using System;
using System.Runtime.InteropServices;
using System.Text;
using DragonPath.Native;
using UnityEngine;

namespace DragonPath.Editor
{
    /// <summary>A surface location to photograph, with its camera. The native sample is kept as
    /// it came (its scene frame); the properties convert to Unity's frame (the scene root's local
    /// space; <see cref="SceneRegistration"/> for world space).</summary>
    public struct LocationSample
    {
        /// <summary>The sample as the library made it (scene frame).</summary>
        public DpLocationSample Native;

        /// <summary>Index of the surface leaf the location lies in.</summary>
        public uint Leaf { get { return Native.leaf; } }
        /// <summary>The location on the geometry, metres, Unity frame.</summary>
        public Vector3 Point { get { return Frame.FromNative(Native.point); } }
        /// <summary>Camera position, metres, Unity frame.</summary>
        public Vector3 Eye { get { return Frame.FromNative(Native.eye); } }
        /// <summary>Unit view direction towards <see cref="Point"/>, Unity frame (up is +Y).</summary>
        public Vector3 Forward { get { return Frame.FromNative(Native.forward); } }
        /// <summary>Vertical field of view, degrees (a Camera's fieldOfView).</summary>
        public float VerticalFovDeg { get { return Native.vfov_deg; } }
    }

    /// <summary>Photographs a location: writes a <c>width × height</c> RGB8 image (rows top to
    /// bottom, sRGB as a photo) of <paramref name="sample"/> seen from its camera into
    /// <paramref name="rgb"/> at <paramref name="offset"/> (<c>width × height × 3</c> bytes).</summary>
    public interface ISampleRenderer
    {
        void Render(LocationSample sample, int width, int height, byte[] rgb, int offset);
    }

    /// <summary>The library's CPU renderer (label colours, simple shading): for tools and tests,
    /// and engines without a render of the scene. A model trained on photographs does better on a
    /// Unity camera's render (<see cref="CameraSampleRenderer"/>).</summary>
    public sealed class BuiltInSampleRenderer : ISampleRenderer
    {
        readonly SceneData _scene;

        public BuiltInSampleRenderer(SceneData scene)
        {
            if (scene == null) throw new ArgumentNullException("scene");
            _scene = scene;
        }

        public void Render(LocationSample sample, int width, int height, byte[] rgb, int offset)
        {
            CompatibilityBake.CheckImage(rgb, offset, width, height, 1);
            var h = GCHandle.Alloc(rgb, GCHandleType.Pinned);
            try
            {
                Dp.Check(CompatibilityNative.dp_scene_render_location(_scene.Handle, ref sample.Native, (uint)width, (uint)height,
                    h.AddrOfPinnedObject() + offset, (UIntPtr)(width * height * 3)));
            }
            finally { h.Free(); }
        }
    }

    /// <summary>The learned location-compatibility predictor on ONNX Runtime, in the library
    /// (<see cref="Available"/> says whether this build has it). Thread-safe; calls are
    /// serialised natively.</summary>
    public sealed class Predictor : ILocationModel, IDisposable
    {
        readonly PredictorHandle _handle;
        readonly string[] _actions;

        /// <summary>Whether the loaded library was built with the predictor (the Editor's is; a
        /// headset build is not).</summary>
        public static bool Available { get { return CompatibilityNative.dp_has_predictor() == 1; } }

        /// <summary>The model's input size, pixels: images of another size are resized natively.</summary>
        public int InputWidth { get; private set; }
        public int InputHeight { get; private set; }
        public string[] ActionNames { get { return (string[])_actions.Clone(); } }
        /// <summary>The model's file name and checksum (and the head's).</summary>
        public string Source { get; private set; }

        Predictor(PredictorHandle h)
        {
            _handle = h;
            uint w, ht, n;
            Dp.Check(CompatibilityNative.dp_predictor_info(h, out w, out ht, out n));
            InputWidth = (int)w;
            InputHeight = (int)ht;
            _actions = new string[n];
            for (uint i = 0; i < n; i++)
            {
                uint k = i;
                _actions[i] = ReadString((byte[] b, UIntPtr cap, out UIntPtr len) => CompatibilityNative.dp_predictor_action_name(h, k, b, cap, out len));
            }
            Source = ReadString((byte[] b, UIntPtr cap, out UIntPtr len) => CompatibilityNative.dp_predictor_source(h, b, cap, out len));
        }

        /// <summary>Loads a full predictor (an ONNX model: <c>image</c> float32 [N,3,H,W]
        /// ImageNet-normalised RGB → [N,|A|] in [0, 1]), or a backbone with a
        /// <c>dragonpath train-head</c> file as <paramref name="headPath"/>.
        /// <paramref name="ortLibrary"/> is ONNX Runtime's shared library (null: the
        /// <c>ORT_DYLIB_PATH</c> environment variable). Throws a <see cref="DragonPathException"/>
        /// naming what is missing (<c>ErrIo</c> for the model file, <c>ErrUnavailable</c> for ONNX
        /// Runtime or a build without the predictor).</summary>
        public static Predictor Load(string modelPath, string headPath = null, string ortLibrary = null)
        {
            if (modelPath == null) throw new ArgumentNullException("modelPath");
            Dp.EnsureAbi();
            if (!Available)
                throw new DragonPathException(DpStatus.ErrUnavailable, "this build of the DragonPath library has no predictor (built without the onnx feature)");
            PredictorHandle h;
            Dp.Check(CompatibilityNative.dp_predictor_load(Dp.Utf8Z(modelPath), headPath == null ? null : Dp.Utf8Z(headPath),
                ortLibrary == null ? null : Dp.Utf8Z(ortLibrary), out h));
            try { return new Predictor(h); }
            catch { h.Dispose(); throw; }
        }

        public void Predict(byte[] rgb, int width, int height, int count, float[] values, int offset)
        {
            CompatibilityBake.CheckImage(rgb, 0, width, height, count);
            int need = count * _actions.Length;
            if (values == null) throw new ArgumentNullException("values");
            if (offset < 0 || values.Length - offset < need)
                throw new ArgumentException(count + " images need " + need + " values from " + offset + "; the buffer holds " + values.Length, "values");
            if (count == 0) return;
            var img = GCHandle.Alloc(rgb, GCHandleType.Pinned);
            var val = GCHandle.Alloc(values, GCHandleType.Pinned);
            try
            {
                UIntPtr n;
                Dp.Check(CompatibilityNative.dp_predictor_predict(_handle, img.AddrOfPinnedObject(), (uint)width, (uint)height, (UIntPtr)count,
                    val.AddrOfPinnedObject() + offset * sizeof(float), (UIntPtr)need, out n));
            }
            finally { img.Free(); val.Free(); }
        }

        public void Dispose() { _handle.Dispose(); }

        delegate DpStatus StringCopy(byte[] buf, UIntPtr cap, out UIntPtr len);

        /// <summary>A string copied as dp_last_error_message does (probed again when longer).</summary>
        static string ReadString(StringCopy copy)
        {
            var buf = new byte[256];
            UIntPtr len;
            var s = copy(buf, (UIntPtr)buf.Length, out len);
            if (s == DpStatus.ErrBufferTooSmall)
            {
                buf = new byte[(int)len + 1];
                s = copy(buf, (UIntPtr)buf.Length, out len);
            }
            Dp.Check(s);
            return Encoding.UTF8.GetString(buf, 0, (int)len);
        }
    }

    /// <summary>The flow: <see cref="Sample"/> → photograph each sample → a model → a new scene
    /// (<see cref="Predict"/>), or values computed elsewhere → a new scene (<see cref="Apply"/>).
    /// Runs on the calling thread; nothing holds more than one batch of images.</summary>
    public static class CompatibilityBake
    {
        /// <summary>Images photographed and scored at once by <see cref="Predict"/> unless told.</summary>
        public const int DefaultBatch = 32;
        /// <summary>Most bytes of images <see cref="Predict"/> holds at once: larger images make
        /// smaller batches (down to one image).</summary>
        public const long MaxBatchBytes = 256L << 20;

        /// <summary>The scene's sampled surface locations, <paramref name="imagesPerVoxel"/>
        /// (1–64) per finest-voxel footprint of every open surface leaf, each with its camera.
        /// Deterministic: the same scene gives the same samples.</summary>
        public static LocationSample[] Sample(SceneData scene, int imagesPerVoxel)
        {
            if (scene == null) throw new ArgumentNullException("scene");
            if (imagesPerVoxel < 1 || imagesPerVoxel > 64)
                throw new ArgumentOutOfRangeException("imagesPerVoxel", imagesPerVoxel, "1 to 64 images per voxel");
            UIntPtr n;
            var probe = CompatibilityNative.dp_scene_sample_locations(scene.Handle, (uint)imagesPerVoxel, null, UIntPtr.Zero, out n);
            if (probe != DpStatus.ErrBufferTooSmall && probe != DpStatus.Ok) Dp.Check(probe);
            var native = new DpLocationSample[(int)n];
            Dp.Check(CompatibilityNative.dp_scene_sample_locations(scene.Handle, (uint)imagesPerVoxel, native, n, out n));
            var samples = new LocationSample[native.Length];
            for (int i = 0; i < native.Length; i++) samples[i].Native = native[i];
            return samples;
        }

        /// <summary>A new scene whose compatibility for each of <paramref name="actionNames"/> is,
        /// per leaf, the mean of <paramref name="values"/> over the leaf's samples (paper eq. 3);
        /// leaves without samples get 0. <paramref name="values"/> holds
        /// <c>actionNames.Length</c> values in [0, 1] per sample, sample by sample.
        /// <paramref name="source"/> (may be null) is recorded as their provenance, after
        /// <c>engine:</c>. <paramref name="scene"/> is unchanged; the caller owns the new one.</summary>
        public static SceneData Apply(SceneData scene, LocationSample[] samples, float[] values, string[] actionNames, string source)
        {
            if (scene == null) throw new ArgumentNullException("scene");
            if (samples == null) throw new ArgumentNullException("samples");
            if (values == null) throw new ArgumentNullException("values");
            if (actionNames == null) throw new ArgumentNullException("actionNames");
            if (actionNames.Length == 0) throw new ArgumentException("no actions", "actionNames");
            if (values.Length != (long)samples.Length * actionNames.Length)
                throw new ArgumentException(samples.Length + " samples × " + actionNames.Length + " actions need " +
                    ((long)samples.Length * actionNames.Length) + " values, not " + values.Length, "values");
            var native = new DpLocationSample[samples.Length];
            for (int i = 0; i < samples.Length; i++) native[i] = samples[i].Native;
            var names = new IntPtr[actionNames.Length];
            try
            {
                for (int i = 0; i < names.Length; i++)
                {
                    if (actionNames[i] == null) throw new ArgumentNullException("actionNames[" + i + "]");
                    var b = Dp.Utf8Z(actionNames[i]);
                    names[i] = Marshal.AllocHGlobal(b.Length);
                    Marshal.Copy(b, 0, names[i], b.Length);
                }
                SceneHandle h;
                Dp.Check(CompatibilityNative.dp_scene_apply_location_values(scene.Handle, native, (UIntPtr)native.Length, values,
                    (uint)names.Length, names, source == null ? null : Dp.Utf8Z(source), out h));
                return new SceneData(h);
            }
            finally
            {
                foreach (var p in names) if (p != IntPtr.Zero) Marshal.FreeHGlobal(p);
            }
        }

        /// <summary>Photographs every sample with <paramref name="renderer"/> at
        /// <c>width × height</c>, scores the photographs with <paramref name="model"/>
        /// <paramref name="batch"/> at a time (fewer if they would pass <see cref="MaxBatchBytes"/>) and returns the scene <see cref="Apply"/> makes of
        /// the values (the model's actions and source). <paramref name="progress"/> (may be null)
        /// gets the fraction done after each batch; returning false cancels with
        /// <see cref="OperationCanceledException"/>. <paramref name="scene"/> is unchanged.</summary>
        public static SceneData Predict(SceneData scene, LocationSample[] samples, ISampleRenderer renderer, ILocationModel model,
            int width, int height, int batch = DefaultBatch, Func<float, bool> progress = null)
        {
            var values = PredictValues(samples, renderer, model, width, height, batch, progress);
            return Apply(scene, samples, values, model.ActionNames, model.Source);
        }

        /// <summary>The values <see cref="Predict"/> applies: <c>model.ActionNames.Length</c> per
        /// sample, sample by sample.</summary>
        public static float[] PredictValues(LocationSample[] samples, ISampleRenderer renderer, ILocationModel model,
            int width, int height, int batch = DefaultBatch, Func<float, bool> progress = null)
        {
            if (samples == null) throw new ArgumentNullException("samples");
            if (renderer == null) throw new ArgumentNullException("renderer");
            if (model == null) throw new ArgumentNullException("model");
            if (batch < 1) throw new ArgumentOutOfRangeException("batch", batch, "at least one image per batch");
            CheckSize(width, height);
            int actions = model.ActionNames.Length;
            if (actions == 0) throw new ArgumentException("the model scores no actions", "model");
            int img = width * height * 3;
            // At most MaxBatchBytes of images at once (a 4096² image is 48 MiB), at least one.
            int per = (int)Math.Max(1, Math.Min(Math.Min(batch, Math.Max(1, samples.Length)), MaxBatchBytes / img));
            var rgb = new byte[(long)per * img];
            var values = new float[(long)samples.Length * actions];
            for (int start = 0; start < samples.Length; start += per)
            {
                int n = Math.Min(per, samples.Length - start);
                for (int k = 0; k < n; k++) renderer.Render(samples[start + k], width, height, rgb, k * img);
                model.Predict(rgb, width, height, n, values, start * actions);
                if (progress != null && !progress((float)(start + n) / samples.Length))
                    throw new OperationCanceledException("compatibility prediction cancelled after " + (start + n) + " of " + samples.Length + " locations");
            }
            return values;
        }

        /// <summary>Sides the library accepts (its renderer's and predictor's limit).</summary>
        public const int MaxSide = 4096;

        static void CheckSize(int width, int height)
        {
            if (width < 1 || height < 1 || width > MaxSide || height > MaxSide)
                throw new ArgumentOutOfRangeException("width", width + "×" + height, "image sides 1 to " + MaxSide + " pixels");
        }

        internal static void CheckImage(byte[] rgb, int offset, int width, int height, int count)
        {
            if (rgb == null) throw new ArgumentNullException("rgb");
            CheckSize(width, height);
            if (count < 0) throw new ArgumentOutOfRangeException("count", count, "a count of images");
            long need = (long)width * height * 3 * count;
            if (offset < 0 || rgb.Length - (long)offset < need)
                throw new ArgumentException(count + " images of " + width + "×" + height + " need " + need + " bytes from " + offset + "; the buffer holds " + rgb.Length, "rgb");
        }
    }
}
