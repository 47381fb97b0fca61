// Stand-ins for the UnityEditor/UnityEngine types the Editor sources use: only for
// type-checking them under Mono (they are compiled, never run).
using System;
using UnityEngine;

namespace UnityEngine
{
    // Mesh, MeshFilter and Transform.TransformPoint: UnityEngineStub.cs (the runtime uses Mesh and MeshFilter too).
    public class TerrainData
    {
        public int heightmapResolution = 33;
        public Vector3 size;
        public float GetInterpolatedHeight(float x, float y) { return 0; }
    }
    public class Terrain : Component { public TerrainData terrainData = new TerrainData(); }
    public class ScriptableObject : Object { public static T[] FindObjectsOfType<T>() { return new T[0]; } }
    public static class GUILayout { public static bool Button(string text) { return false; } }
    public static class GUIUtility { public static void ExitGUI() { } }
    // Rect: UnityEngineStub.cs (Texture2D.ReadPixels takes one).
    public class GUIContent
    {
        public string text, tooltip;
        public GUIContent() { }
        public GUIContent(string text) { this.text = text; }
        public GUIContent(string text, string tooltip) { this.text = text; this.tooltip = tooltip; }
        public static GUIContent none { get { return new GUIContent(""); } }
    }
    public static class TransformExt { }
}

namespace UnityEditor
{
    [AttributeUsage(AttributeTargets.Method)]
    public sealed class MenuItem : Attribute { public MenuItem(string path) { } }
    public class EditorWindow : UnityEngine.ScriptableObject
    {
        public static T GetWindow<T>(string title) where T : EditorWindow, new() { return new T(); }
        public void Repaint() { }
    }
    public static class EditorApplication
    {
        /// <summary>Unity: raised after any change to the open scenes' hierarchy.</summary>
        public static event Action hierarchyChanged { add { } remove { } }
    }
    public static class EditorGUILayout
    {
        public static string TextField(string label, string v) { return v; }
        public static float FloatField(string label, float v) { return v; }
        public static void LabelField(string label, string v) { }
        public static int IntField(string label, int v) { return v; }
        public static bool Toggle(string label, bool v) { return v; }
        public static UnityEngine.Object ObjectField(string label, UnityEngine.Object obj, Type objType, bool allowSceneObjects) { return obj; }
        public static void HelpBox(string message, MessageType type) { }
    }
    public enum MessageType { None = 0, Info = 1, Warning = 2, Error = 3 }
    public static class EditorGUIUtility { public static float singleLineHeight { get { return 18f; } } }
    public enum SerializedPropertyType { Generic = -1, Integer = 0, Boolean = 1, Float = 2, String = 3, ObjectReference = 5 }
    public class SerializedObject
    {
        public UnityEngine.Object targetObject { get { return null; } }
        public SerializedProperty FindProperty(string propertyPath) { return null; }
    }
    public class SerializedProperty
    {
        public SerializedObject serializedObject { get { return null; } }
        public SerializedPropertyType propertyType { get { return SerializedPropertyType.String; } }
        public string stringValue { get; set; }
        public UnityEngine.Object objectReferenceValue { get; set; }
        public bool hasMultipleDifferentValues { get { return false; } }
    }
    public abstract class GUIDrawer { }
    public abstract class PropertyDrawer : GUIDrawer
    {
        public UnityEngine.PropertyAttribute attribute { get { return null; } }
        public System.Reflection.FieldInfo fieldInfo { get { return null; } }
        public virtual void OnGUI(Rect position, SerializedProperty property, GUIContent label) { }
        public virtual float GetPropertyHeight(SerializedProperty property, GUIContent label) { return 18f; }
    }
    [AttributeUsage(AttributeTargets.Class, AllowMultiple = true, Inherited = false)]
    public sealed class CustomPropertyDrawer : Attribute
    {
        public CustomPropertyDrawer(Type type) { }
        public CustomPropertyDrawer(Type type, bool useForChildren) { }
    }
    public static class EditorGUI
    {
        public static bool showMixedValue { get; set; }
        public static GUIContent BeginProperty(Rect totalPosition, GUIContent label, SerializedProperty property) { return label; }
        public static void EndProperty() { }
        public static void BeginChangeCheck() { }
        public static bool EndChangeCheck() { return false; }
        public static Rect PrefixLabel(Rect totalPosition, GUIContent label) { return totalPosition; }
        public static bool PropertyField(Rect position, SerializedProperty property, GUIContent label) { return false; }
        public static string TextField(Rect position, GUIContent label, string text) { return text; }
        public static string TextField(Rect position, string text) { return text; }
        public static int Popup(Rect position, GUIContent label, int selectedIndex, GUIContent[] displayedOptions) { return selectedIndex; }
        public static int Popup(Rect position, int selectedIndex, string[] displayedOptions) { return selectedIndex; }
    }
    public static class EditorUtility
    {
        public static bool DisplayCancelableProgressBar(string t, string i, float p) { return false; }
        public static void ClearProgressBar() { }
    }
    public static class AssetDatabase { public static void Refresh() { } }
}
