// The location sampler, the built-in renderer, the per-location values and the ONNX predictor,
// bound here rather than in the runtime: they are bake-time calls (a headset build of the
// library leaves them out, so the runtime must not reach for them).
using System;
using System.Runtime.InteropServices;
using DragonPath.Native;

namespace DragonPath.Editor
{
    /// <summary>Owns a DpPredictor*.</summary>
    internal sealed class PredictorHandle : SafeHandle
    {
        public PredictorHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }
        protected override bool ReleaseHandle() { CompatibilityNative.dp_predictor_free(handle); return true; }
    }

    internal static class CompatibilityNative
    {
        const string Lib = NativeMethods.Lib;
        const CallingConvention C = CallingConvention.Cdecl;

        [DllImport(Lib, CallingConvention = C)] internal static extern uint dp_has_predictor();
        [DllImport(Lib, CallingConvention = C)] internal static extern DpStatus dp_scene_sample_locations(SceneHandle scene, uint imagesPerVoxel, [Out] DpLocationSample[] outSamples, UIntPtr cap, out UIntPtr count);
        [DllImport(Lib, CallingConvention = C)] internal static extern DpStatus dp_scene_render_location(SceneHandle scene, ref DpLocationSample sample, uint width, uint height, IntPtr outRgb, UIntPtr cap);
        [DllImport(Lib, CallingConvention = C)] internal static extern DpStatus dp_scene_apply_location_values(SceneHandle scene, DpLocationSample[] samples, UIntPtr sampleCount, float[] values, uint actionCount, IntPtr[] actionNames, byte[] source, out SceneHandle outScene);
        [DllImport(Lib, CallingConvention = C)] internal static extern DpStatus dp_predictor_load(byte[] modelPath, byte[] headPath, byte[] ortLibrary, out PredictorHandle predictor);
        [DllImport(Lib, CallingConvention = C)] internal static extern void dp_predictor_free(IntPtr predictor);
        [DllImport(Lib, CallingConvention = C)] internal static extern DpStatus dp_predictor_info(PredictorHandle predictor, out uint width, out uint height, out uint actionCount);
        [DllImport(Lib, CallingConvention = C)] internal static extern DpStatus dp_predictor_action_name(PredictorHandle predictor, uint index, [Out] byte[] buf, UIntPtr cap, out UIntPtr len);
        [DllImport(Lib, CallingConvention = C)] internal static extern DpStatus dp_predictor_source(PredictorHandle predictor, [Out] byte[] buf, UIntPtr cap, out UIntPtr len);
        [DllImport(Lib, CallingConvention = C)] internal static extern DpStatus dp_predictor_predict(PredictorHandle predictor, IntPtr rgb, uint width, uint height, UIntPtr imageCount, IntPtr outValues, UIntPtr cap, out UIntPtr count);
    }
}
