// Location compatibility from the engine (unity/Editor/LocationCompatibility.cs) under Mono
// against the real library and ONNX Runtime ($ORT_DYLIB_PATH): sampling, the library's renderer
// standing in for a Unity camera, the native predictor and a model of the app's own, batches,
// cancelling, errors; and the flow's scene against the CLI's bake with the same model
// (`dragonpath bake --model`, the third argument), leaf for leaf.
using System;
using System.Collections.Generic;
using DragonPath;
using DragonPath.Editor;
using DragonPath.Native;
using UnityEngine;

static class CompatibilityTests
{
    static void Expect(bool ok, string what) { BindingTests.Expect(ok, what); }

    static void Throws<T>(Action a, Func<T, bool> check, string what) where T : Exception
    {
        try { a(); Expect(false, what + " (no exception)"); }
        catch (T e) { Expect(check(e), what + ": " + e.Message); }
        catch (Exception e) { Expect(false, what + ": wrong exception " + e.GetType() + " " + e.Message); }
    }

    /// <summary>A model of the app's own (as a Unity Sentis worker would be), computed from the
    /// pixels: "bright" is the mean brightness, "blue" the share of pixels bluer than red and
    /// green. It records the batch sizes it was called with.</summary>
    sealed class PixelModel : ILocationModel
    {
        public readonly List<int> Batches = new List<int>();
        public string[] ActionNames { get { return new[] { "bright", "blue" }; } }
        public string Source { get { return "pixels:v1"; } }

        public void Predict(byte[] rgb, int width, int height, int count, float[] values, int offset)
        {
            Batches.Add(count);
            int px = width * height;
            for (int i = 0; i < count; i++)
            {
                double sum = 0;
                int blue = 0;
                for (int p = 0; p < px; p++)
                {
                    int o = (i * px + p) * 3;
                    byte r = rgb[o], g = rgb[o + 1], b = rgb[o + 2];
                    sum += (r + g + b) / (3.0 * 255.0);
                    if (b > r && b > g) blue++;
                }
                values[offset + i * 2] = (float)(sum / px);
                values[offset + i * 2 + 1] = (float)blue / px;
            }
        }
    }

    /// <summary>Compatibility of every surface leaf for each action, leaf order.</summary>
    static float[][] LeafCompatibility(SceneData scene)
    {
        UIntPtr n;
        NativeMethods.dp_scene_export_surface_leaves(scene.Handle, IntPtr.Zero, 0, null, UIntPtr.Zero, out n);
        var leaves = new DpLeafInfo[(int)n];
        var all = new float[scene.Info.action_count][];
        for (uint a = 0; a < all.Length; a++)
        {
            Dp.Check(NativeMethods.dp_scene_export_surface_leaves(scene.Handle, IntPtr.Zero, a, leaves, n, out n));
            all[a] = new float[leaves.Length];
            for (int i = 0; i < leaves.Length; i++) all[a][i] = leaves[i].compatibility;
        }
        return all;
    }

    static bool Same(float[][] a, float[][] b, out string why)
    {
        why = "";
        if (a.Length != b.Length) { why = a.Length + " against " + b.Length + " actions"; return false; }
        for (int k = 0; k < a.Length; k++)
        {
            if (a[k].Length != b[k].Length) { why = a[k].Length + " against " + b[k].Length + " leaves"; return false; }
            for (int i = 0; i < a[k].Length; i++)
                if (a[k][i] != b[k][i]) { why = "action " + k + " leaf " + i + ": " + a[k][i] + " against " + b[k][i]; return false; }
        }
        return true;
    }

    internal static void Run(byte[] bytes, string cliPredictedPath)
    {
        using (var scene = SceneData.FromBytes(bytes))
        {
            // Sampling: deterministic, in leaf order, each camera looking at its location.
            var samples = CompatibilityBake.Sample(scene, 1);
            var again = CompatibilityBake.Sample(scene, 1);
            var denser = CompatibilityBake.Sample(scene, 2);
            Expect(samples.Length > 100 && denser.Length > samples.Length, "samples: " + samples.Length + " at 1 per voxel, " + denser.Length + " at 2");
            bool same = again.Length == samples.Length, ordered = true, aimed = true, unity = true;
            double worst = 0;
            for (int i = 0; i < samples.Length; i++)
            {
                var s = samples[i];
                if (same && !(again[i].Native.leaf == s.Native.leaf && again[i].Native.eye.x == s.Native.eye.x && again[i].Native.forward.z == s.Native.forward.z)) same = false;
                if (i > 0 && samples[i - 1].Leaf > s.Leaf) ordered = false;
                var toPoint = s.Point - s.Eye;
                double angle = Vector3.Angle(toPoint, s.Forward);
                worst = Math.Max(worst, angle);
                if (angle > 0.5 || Math.Abs(s.Forward.magnitude - 1f) > 1e-4f || !(s.VerticalFovDeg > 1f && s.VerticalFovDeg < 179f)) aimed = false;
                if (s.Eye.z != -s.Native.eye.z || s.Point.x != s.Native.point.x || s.Forward.z != -s.Native.forward.z) unity = false;
            }
            Expect(same, "sampling is deterministic");
            Expect(ordered, "samples come in leaf order");
            Expect(aimed, "each camera looks at its location (worst " + worst.ToString("F3") + "°) with a unit direction and a field of view");
            Expect(unity, "a sample's Unity frame is the scene frame with z negated");
            Throws<ArgumentOutOfRangeException>(() => CompatibilityBake.Sample(scene, 0), e => e.Message.Contains("1 to 64"), "0 images per voxel");
            Throws<ArgumentOutOfRangeException>(() => CompatibilityBake.Sample(scene, 65), e => e.Message.Contains("1 to 64"), "65 images per voxel");

            // The library's renderer, standing in for a Unity camera: an image with content, at an offset.
            var renderer = new BuiltInSampleRenderer(scene);
            const int w = 12, h = 10, img = w * h * 3;
            var two = new byte[2 * img];
            renderer.Render(samples[0], w, h, two, 0);
            renderer.Render(samples[0], w, h, two, img);
            bool equal = true, varied = false;
            for (int i = 0; i < img; i++) { if (two[i] != two[img + i]) equal = false; if (two[i] != two[0]) varied = true; }
            Expect(equal && varied, "the renderer draws the same non-uniform image wherever the buffer puts it");
            Throws<ArgumentException>(() => renderer.Render(samples[0], w, h, two, img + 1), e => e.Message.Contains("need " + img + " bytes"), "a buffer too small for the image is refused before native code");
            Throws<ArgumentOutOfRangeException>(() => renderer.Render(samples[0], 0, h, two, 0), e => e.Message.Contains("1 to 4096"), "a zero-width image");

            // The native predictor: found, described, explained when it cannot load (the missing
            // ONNX Runtime first: a process keeps the first one it loads).
            Expect(Predictor.Available, "this build has the predictor");
            Throws<DragonPathException>(() => Predictor.Load("tests/fixtures/missing.onnx"), e => e.Status == DpStatus.ErrIo && e.Message.Contains("missing.onnx"), "a missing model names its path");
            Throws<DragonPathException>(() => Predictor.Load("tests/fixtures/predictor.onnx", null, "/nonexistent/libonnxruntime.so"), e => e.Status == DpStatus.ErrUnavailable && e.Message.Contains("/nonexistent/libonnxruntime.so"), "a missing ONNX Runtime names its path");
            using (var predictor = Predictor.Load("tests/fixtures/predictor.onnx"))
            using (var cli = SceneData.FromFile(cliPredictedPath))
            {
                Expect(predictor.InputWidth == 8 && predictor.InputHeight == 8, "the model's input size " + predictor.InputWidth + "×" + predictor.InputHeight);
                Expect(string.Join(",", predictor.ActionNames) == "drink,eat,sit,sleep,swim", "the model's actions " + string.Join(",", predictor.ActionNames));
                Expect(predictor.Source.StartsWith("model:predictor.onnx#"), "the model's provenance " + predictor.Source);

                // The flow at the CLI's render size, in batches of 7 (the CLI runs 64), gives the
                // compatibility the CLI's bake with the same model gives: same locations, same
                // images, same model, the same mean per leaf.
                var fractions = new List<float>();
                using (var flow = CompatibilityBake.Predict(scene, samples, renderer, predictor, 8, 8, 7, f => { fractions.Add(f); return true; }))
                {
                    Expect(string.Join(",", flow.ActionNames) == string.Join(",", cli.ActionNames), "the flow's actions are the model's: " + string.Join(",", flow.ActionNames));
                    string why;
                    Expect(Same(LeafCompatibility(flow), LeafCompatibility(cli), out why), "the flow's compatibility is the CLI bake's, leaf for leaf " + why);
                    Expect(!Same(LeafCompatibility(flow), LeafCompatibility(scene), out why), "and not the prior's");
                }
                bool rising = fractions.Count == (samples.Length + 6) / 7;
                for (int i = 1; i < fractions.Count; i++) if (!(fractions[i] > fractions[i - 1])) rising = false;
                Expect(rising && fractions.Count > 0 && fractions[fractions.Count - 1] == 1f, "progress once per batch, rising to 1 (" + fractions.Count + " calls)");

                var values = new float[5];
                Throws<ArgumentException>(() => predictor.Predict(two, w, h, 1, values, 1), e => e.Message.Contains("need 5 values"), "too few values for the images");
            }

            // A model of the app's own: the batch cut changes nothing; each leaf holding one
            // location carries that location's value.
            var model = new PixelModel();
            var one = CompatibilityBake.PredictValues(samples, renderer, model, 6, 6, 1);
            model.Batches.Clear();
            var batched = CompatibilityBake.PredictValues(samples, renderer, model, 6, 6, 50);
            bool sameValues = one.Length == samples.Length * 2 && batched.Length == one.Length;
            for (int i = 0; sameValues && i < one.Length; i++) if (one[i] != batched[i]) sameValues = false;
            int full = 0, last = 0, others = 0;
            for (int i = 0; i < model.Batches.Count; i++)
            {
                if (model.Batches[i] == 50) full++;
                else if (i == model.Batches.Count - 1) last = model.Batches[i];
                else others++;
            }
            Expect(sameValues, "values in batches of 50 equal values one image at a time");
            Expect(full == samples.Length / 50 && last == samples.Length % 50 && others == 0, "batches of 50 and a last of " + last);
            using (var own = CompatibilityBake.Predict(scene, samples, renderer, model, 6, 6, 50))
            {
                Expect(string.Join(",", own.ActionNames) == "bright,blue", "the own model's actions name the scene's: " + string.Join(",", own.ActionNames));
                // Each leaf's compatibility is the mean of its locations' values (eq. 3), averaged
                // here independently, read at a point the scene says lies in that leaf.
                int leaves = 0, found = 0, match = 0;
                for (int i = 0; i < samples.Length;)
                {
                    int j = i;
                    double bright = 0, blue = 0;
                    for (; j < samples.Length && samples[j].Leaf == samples[i].Leaf; j++) { bright += one[j * 2]; blue += one[j * 2 + 1]; }
                    int n = j - i;
                    leaves++;
                    // Above the location (it lies on the ground, often in the solid cell below
                    // its open leaf).
                    foreach (var up in new[] { 0.05f, 0.2f, 0.45f, 0.9f, 1.4f, 2.1f })
                    {
                        var p = samples[i].Native.point;
                        p.y += up;
                        if (own.QueryPoint(p).leaf != samples[i].Leaf) continue;
                        found++;
                        float b, u;
                        Dp.Check(NativeMethods.dp_scene_compatibility_at(own.Handle, p, 0, out b));
                        Dp.Check(NativeMethods.dp_scene_compatibility_at(own.Handle, p, 1, out u));
                        if (Math.Abs(b - bright / n) <= 0.5 / 255 + 1e-5 && Math.Abs(u - blue / n) <= 0.5 / 255 + 1e-5) match++;
                        break;
                    }
                    i = j;
                }
                Expect(found == leaves && match == found, "each leaf holds the mean of its locations' values: " + match + " of " + found + " leaves read (" + leaves + " sampled)");
            }

            // Unity's read-back rows run bottom to top; the library's top to bottom.
            var bottomUp = new byte[] { 1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4, 4, 5, 5, 5, 6, 6, 6 }; // 2 × 3, rows (1 2) (3 4) (5 6)
            var topDown = new byte[20];
            CameraSampleRenderer.FlipRows(bottomUp, 2, 3, topDown, 2);
            Expect(topDown[2] == 5 && topDown[5] == 6 && topDown[8] == 3 && topDown[11] == 4 && topDown[14] == 1 && topDown[19] == 2 && topDown[0] == 0,
                "the camera's read-back comes out top row first, at the offset: " + string.Join(",", topDown));
            Throws<ArgumentException>(() => CameraSampleRenderer.FlipRows(new byte[17], 2, 3, topDown, 0), e => e.Message.Contains("17 bytes"), "a short read-back is refused");

            // Cancelling, and values the library refuses.
            int calls = 0;
            Throws<OperationCanceledException>(() => CompatibilityBake.Predict(scene, samples, renderer, model, 6, 6, 20, f => ++calls < 2), e => e.Message.Contains("40 of " + samples.Length), "progress returning false cancels after that batch");
            Throws<ArgumentException>(() => CompatibilityBake.Apply(scene, samples, new float[samples.Length], new[] { "bright", "blue" }, null), e => e.Message.Contains("need " + (samples.Length * 2)), "too few values for the samples");
            var wrong = new float[samples.Length];
            wrong[3] = 1.5f;
            Throws<DragonPathException>(() => CompatibilityBake.Apply(scene, samples, wrong, new[] { "rest" }, null), e => e.Status == DpStatus.ErrInvalidArgument, "a value above 1 is refused natively");
        }
    }
}
