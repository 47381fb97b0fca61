// Stand-ins for the UnityEditor/UnityEngine types the Editor sources use: only for
// type-checking them under Mono (they are compiled, never run).
using System;

namespace UnityEngine
{
    // Mesh, MeshFilter and Transform.TransformPoint: UnityEngineStub.cs (the runtime uses them too).
    public class TerrainData
    {
        public int heightmapResolution = 33;
        public Vector3 size;
        public float GetInterpolatedHeight(float x, float y) { return 0; }
    }
    public class Terrain : Component { public TerrainData terrainData = new TerrainData(); }
    public class ScriptableObject : Object { public static T[] FindObjectsOfType<T>() { return new T[0]; } }
    public static class GUILayout { public static bool Button(string text) { return false; } }
    public static class TransformExt { }
}

namespace UnityEditor
{
    [AttributeUsage(AttributeTargets.Method)]
    public sealed class MenuItem : Attribute { public MenuItem(string path) { } }
    public class EditorWindow : UnityEngine.ScriptableObject
    {
        public static T GetWindow<T>(string title) where T : EditorWindow, new() { return new T(); }
    }
    public static class EditorGUILayout
    {
        public static string TextField(string label, string v) { return v; }
        public static float FloatField(string label, float v) { return v; }
        public static void LabelField(string label, string v) { }
    }
    public static class EditorUtility
    {
        public static bool DisplayCancelableProgressBar(string t, string i, float p) { return false; }
        public static void ClearProgressBar() { }
    }
    public static class AssetDatabase { public static void Refresh() { } }
}
