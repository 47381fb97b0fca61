// The bake entry points and the progress callback, bound here rather than in the runtime: only
// the Editor bakes (headset builds of the library leave the bake out), and the delegate type
// stays out of the runtime's public API, so no caller can hand native code a lambda or an
// instance method (IL2CPP can marshal only static methods marked [MonoPInvokeCallback]).
using System;
using System.Runtime.InteropServices;
using DragonPath.Native;

namespace DragonPath.Editor
{
    internal static class BakeNative
    {
        /// <summary>DpProgressCallback: called on the baking thread with the fraction done;
        /// return 0 to cancel.</summary>
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)]
        internal delegate uint DpProgressCallback(IntPtr userdata, float fraction);

        [DllImport(NativeMethods.Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern DpStatus dp_bake_params_default(out DpBakeParams p);

        [DllImport(NativeMethods.Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern DpStatus dp_scene_bake(ref DpBakeMesh mesh, ref DpBakeParams p, DpProgressCallback progress, IntPtr userdata, out SceneHandle scene);
    }
}
