// Editor flow "render the sample locations with a Unity camera → predict → bake compatibility"
// (paper section 4): reads a baked .dpscene from StreamingAssets, photographs its sampled
// surface locations with a camera of the open scene, scores them with the native ONNX predictor
// or a component of the app's own (ILocationModel, e.g. a Unity Sentis worker), and writes the
// scene with the predicted compatibility. The flow itself is CompatibilityBake
// (LocationCompatibility.cs), which Mono tests against the real library.
using System;
using System.IO;
using DragonPath.Native;
using UnityEditor;
using UnityEngine;

namespace DragonPath.Editor
{
    public class DragonPathCompatibilityWindow : EditorWindow
    {
        // Serialized: the settings survive script reloads and entering Play mode.
        [SerializeField] string _sceneFile = "scene.dpscene", _outFile = "scene.predicted.dpscene";
        [SerializeField] string _modelPath = "", _headPath = "", _ortLibrary = "";
        [SerializeField] Camera _camera;
        [SerializeField] DragonPathScene _placement;
        [SerializeField] MonoBehaviour _ownModel;
        [SerializeField] bool _builtInRenderer;
        [SerializeField] int _imagesPerVoxel = 2, _width = 224, _height = 224;

        [MenuItem("Window/DragonPath/Predict Compatibility")]
        static void Open() { GetWindow<DragonPathCompatibilityWindow>("DragonPath Compatibility"); }

        void OnGUI()
        {
            _sceneFile = EditorGUILayout.TextField("Scene in StreamingAssets", _sceneFile);
            _outFile = EditorGUILayout.TextField("Write to StreamingAssets", _outFile);
            _imagesPerVoxel = EditorGUILayout.IntField("Images per voxel", _imagesPerVoxel);
            _width = EditorGUILayout.IntField("Image width", _width);
            _height = EditorGUILayout.IntField("Image height", _height);
            _builtInRenderer = EditorGUILayout.Toggle("Library's renderer", _builtInRenderer);
            if (!_builtInRenderer)
            {
                _camera = (Camera)EditorGUILayout.ObjectField("Camera", _camera, typeof(Camera), true);
                _placement = (DragonPathScene)EditorGUILayout.ObjectField("Placed by (optional)", _placement, typeof(DragonPathScene), true);
            }
            _ownModel = (MonoBehaviour)EditorGUILayout.ObjectField("Own model (ILocationModel)", _ownModel, typeof(MonoBehaviour), true);
            if (_ownModel == null)
            {
                _modelPath = EditorGUILayout.TextField("ONNX model", _modelPath);
                _headPath = EditorGUILayout.TextField("Head (optional)", _headPath);
                _ortLibrary = EditorGUILayout.TextField("ONNX Runtime library (optional)", _ortLibrary);
            }
            else if (!(_ownModel is ILocationModel))
            {
                EditorGUILayout.HelpBox(_ownModel.GetType().Name + " does not implement DragonPath.ILocationModel.", MessageType.Error);
            }
            if (GUILayout.Button("Predict and save"))
            {
                Run();
                // The run showed progress bars and refreshed assets inside this OnGUI: end the
                // GUI pass here rather than finish a layout that no longer matches.
                GUIUtility.ExitGUI();
            }
        }

        void Run()
        {
            string root = Application.streamingAssetsPath;
            Predictor predictor = null;
            CameraSampleRenderer cameraRenderer = null;
            try
            {
                ILocationModel model = _ownModel as ILocationModel;
                if (_ownModel != null && model == null)
                    throw new ArgumentException(_ownModel.GetType().Name + " does not implement ILocationModel");
                if (model == null)
                {
                    predictor = Predictor.Load(_modelPath, _headPath.Length > 0 ? _headPath : null, _ortLibrary.Length > 0 ? _ortLibrary : null);
                    model = predictor;
                }
                using (var scene = SceneData.FromFile(Path.Combine(root, _sceneFile)))
                {
                    var samples = CompatibilityBake.Sample(scene, _imagesPerVoxel);
                    ISampleRenderer renderer;
                    if (_builtInRenderer) renderer = new BuiltInSampleRenderer(scene);
                    else
                    {
                        if (_camera == null) throw new ArgumentException("choose a camera to photograph the locations with (or the library's renderer)");
                        cameraRenderer = new CameraSampleRenderer(_camera, _placement != null ? _placement.Registration : null);
                        renderer = cameraRenderer;
                    }
                    string what = samples.Length + " locations";
                    using (var predicted = CompatibilityBake.Predict(scene, samples, renderer, model, _width, _height,
                               CompatibilityBake.DefaultBatch,
                               f => !EditorUtility.DisplayCancelableProgressBar("DragonPath", "Photographing and scoring " + what, f)))
                    {
                        var path = Path.Combine(root, _outFile);
                        Dp.Check(NativeMethods.dp_scene_save(predicted.Handle, Dp.Utf8Z(path)));
                        Debug.Log("DragonPath: compatibility of " + what + " for " + string.Join(", ", model.ActionNames) + " from " + model.Source + " → " + path);
                    }
                }
                AssetDatabase.Refresh();
            }
            catch (OperationCanceledException e) { Debug.LogWarning("DragonPath: " + e.Message); }
            catch (Exception e) when (e is DragonPathException || e is ArgumentException || e is IOException)
            {
                Debug.LogError("DragonPath compatibility failed: " + e.Message);
            }
            catch (Exception e) when (e is EntryPointNotFoundException || e is DllNotFoundException)
            {
                Debug.LogError("DragonPath compatibility failed: the native plugin is missing or older than this package (" +
                    e.Message + "); rebuild it (see the package documentation) and restart the Editor");
            }
            finally
            {
                EditorUtility.ClearProgressBar();
                if (cameraRenderer != null) cameraRenderer.Dispose();
                if (predictor != null) predictor.Dispose();
            }
        }
    }
}
