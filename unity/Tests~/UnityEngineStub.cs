// A tiny stand-in for the UnityEngine types the Runtime sources use, so they compile and run
// under Mono in CI. Only behaviour the tests rely on is implemented.
using System;

namespace UnityEngine
{
    public struct Vector3
    {
        public float x, y, z;
        public Vector3(float x, float y, float z) { this.x = x; this.y = y; this.z = z; }
        public static Vector3 zero { get { return new Vector3(0, 0, 0); } }
        public static Vector3 up { get { return new Vector3(0, 1, 0); } }
        public static Vector3 forward { get { return new Vector3(0, 0, 1); } }
        public float sqrMagnitude { get { return x * x + y * y + z * z; } }
        public float magnitude { get { return (float)Math.Sqrt(sqrMagnitude); } }
        public Vector3 normalized { get { var m = magnitude; return m > 1e-9f ? this / m : zero; } }
        public static Vector3 operator +(Vector3 a, Vector3 b) { return new Vector3(a.x + b.x, a.y + b.y, a.z + b.z); }
        public static Vector3 operator -(Vector3 a, Vector3 b) { return new Vector3(a.x - b.x, a.y - b.y, a.z - b.z); }
        public static Vector3 operator *(Vector3 a, float s) { return new Vector3(a.x * s, a.y * s, a.z * s); }
        public static Vector3 operator /(Vector3 a, float s) { return new Vector3(a.x / s, a.y / s, a.z / s); }
        public static float Dot(Vector3 a, Vector3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
        public static float Distance(Vector3 a, Vector3 b) { return (a - b).magnitude; }
        public static float Angle(Vector3 a, Vector3 b)
        {
            var d = Dot(a.normalized, b.normalized);
            return (float)(Math.Acos(Math.Max(-1.0, Math.Min(1.0, d))) * 180.0 / Math.PI);
        }
        public override string ToString() { return "(" + x + ", " + y + ", " + z + ")"; }
    }

    public struct Quaternion
    {
        public float x, y, z, w;
        public Quaternion(float x, float y, float z, float w) { this.x = x; this.y = y; this.z = z; this.w = w; }
        public static Quaternion identity { get { return new Quaternion(0, 0, 0, 1); } }
        /// <summary>Rotation about +Y by degrees (Unity: left-handed, clockwise seen from above).</summary>
        public static Quaternion AngleAxisY(float deg)
        {
            var h = deg * Math.PI / 360.0;
            return new Quaternion(0, (float)Math.Sin(h), 0, (float)Math.Cos(h));
        }
        /// <summary>Rotation by <paramref name="angle"/> degrees about <paramref name="axis"/> (Unity's AngleAxis).</summary>
        public static Quaternion AngleAxis(float angle, Vector3 axis)
        {
            var h = angle * Math.PI / 360.0;
            var a = axis.normalized * (float)Math.Sin(h);
            return new Quaternion(a.x, a.y, a.z, (float)Math.Cos(h));
        }
        public static Quaternion LookRotation(Vector3 forward, Vector3 up) { return identity; }
        /// <summary>The Hamilton product: rotate by <paramref name="b"/>, then by <paramref name="a"/>.</summary>
        public static Quaternion operator *(Quaternion a, Quaternion b)
        {
            return new Quaternion(
                a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
                a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z);
        }
        public static Vector3 operator *(Quaternion q, Vector3 v)
        {
            // v + 2w(u × v) + 2u × (u × v), u = (x, y, z).
            var u = new Vector3(q.x, q.y, q.z);
            var t = Cross(u, v) * 2f;
            return v + t * q.w + Cross(u, t);
        }
        static Vector3 Cross(Vector3 a, Vector3 b) { return new Vector3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x); }
    }

    public struct Bounds
    {
        Vector3 _center, _extents;
        public Bounds(Vector3 center, Vector3 size) { _center = center; _extents = size * 0.5f; }
        public Vector3 center { get { return _center; } set { _center = value; } }
        public Vector3 size { get { return _extents * 2f; } set { _extents = value * 0.5f; } }
        public Vector3 extents { get { return _extents; } set { _extents = value; } }
        public Vector3 min { get { return _center - _extents; } }
        public Vector3 max { get { return _center + _extents; } }
        /// <summary>As Unity's: no reordering, so a min above max gives a negative size.</summary>
        public void SetMinMax(Vector3 min, Vector3 max) { _extents = (max - min) * 0.5f; _center = min + _extents; }
        public bool Contains(Vector3 p)
        {
            var a = min; var b = max;
            return p.x >= a.x && p.x <= b.x && p.y >= a.y && p.y <= b.y && p.z >= a.z && p.z <= b.z;
        }
    }

    public struct Color
    {
        public float r, g, b, a;
        public Color(float r, float g, float b, float a) { this.r = r; this.g = g; this.b = b; this.a = a; }
        public static Color red { get { return new Color(1, 0, 0, 1); } }
        public static Color blue { get { return new Color(0, 0, 1, 1); } }
    }

    [Flags] public enum HideFlags { None = 0, HideInHierarchy = 1, HideInInspector = 2, DontSaveInEditor = 4, NotEditable = 8, DontSaveInBuild = 16, DontUnloadUnusedAsset = 32, DontSave = 52, HideAndDontSave = 61 }
    public class Object
    {
        public HideFlags hideFlags;
        static int s_next;
        readonly int _id = System.Threading.Interlocked.Increment(ref s_next);
        public int GetInstanceID() { return _id; }
        public static void Destroy(Object o) { }
        public static void DestroyImmediate(Object o) { }
    }
    public class Component : Object
    {
        public Transform transform = new Transform(); public GameObject gameObject;
        public T GetComponent<T>() { return default(T); }
        /// <summary>Unity: this object's and its active descendants' components, depth first.</summary>
        public T[] GetComponentsInChildren<T>() { return new T[0]; }
        /// <summary>Unity: the first on this object or its nearest active ancestor.</summary>
        public T GetComponentInParent<T>() { return default(T); }
    }
    public class GameObject : Object
    {
        public Transform transform = new Transform();
        public GameObject(string name) { }
        public T AddComponent<T>() where T : Component, new() { var c = new T(); c.transform = transform; c.gameObject = this; return c; }
    }
    public class Behaviour : Component { public bool enabled = true; }
    public class MonoBehaviour : Behaviour { }
    public class Transform
    {
        public Vector3 position; public Quaternion rotation = Quaternion.identity; public Vector3 forward = Vector3.forward;
        /// <summary>Read-only in Unity (the product of the parents' scales); set by tests here.</summary>
        public Vector3 lossyScale = new Vector3(1, 1, 1);
        public void SetPositionAndRotation(Vector3 p, Quaternion r) { position = p; rotation = r; }
        // No hierarchy here: lossyScale stands for the parents' scales (Unity's matrix would also
        // carry a rotated, non-uniformly scaled parent's shear).
        public Vector3 TransformPoint(Vector3 p) { return localToWorldMatrix.MultiplyPoint3x4(p); }
        public Matrix4x4 localToWorldMatrix { get { return Matrix4x4.TRS(position, rotation, lossyScale); } }
    }
    /// <summary>The part of Unity's Matrix4x4 the package uses: TRS and MultiplyPoint3x4.</summary>
    public struct Matrix4x4
    {
        public float m00, m01, m02, m03, m10, m11, m12, m13, m20, m21, m22, m23, m30, m31, m32, m33;
        public static Matrix4x4 TRS(Vector3 t, Quaternion q, Vector3 s)
        {
            float x = q.x, y = q.y, z = q.z, w = q.w;
            var m = new Matrix4x4();
            m.m00 = (1 - 2 * (y * y + z * z)) * s.x; m.m01 = 2 * (x * y - z * w) * s.y; m.m02 = 2 * (x * z + y * w) * s.z; m.m03 = t.x;
            m.m10 = 2 * (x * y + z * w) * s.x; m.m11 = (1 - 2 * (x * x + z * z)) * s.y; m.m12 = 2 * (y * z - x * w) * s.z; m.m13 = t.y;
            m.m20 = 2 * (x * z - y * w) * s.x; m.m21 = 2 * (y * z + x * w) * s.y; m.m22 = (1 - 2 * (x * x + y * y)) * s.z; m.m23 = t.z;
            m.m33 = 1;
            return m;
        }
        public Vector3 MultiplyPoint3x4(Vector3 p)
        {
            return new Vector3(m00 * p.x + m01 * p.y + m02 * p.z + m03, m10 * p.x + m11 * p.y + m12 * p.z + m13, m20 * p.x + m21 * p.y + m22 * p.z + m23);
        }
    }
    public class Mesh : Object
    {
        Vector3[] _vertices = new Vector3[0];
        // Unity's getters return copies.
        public Vector3[] vertices { get { return (Vector3[])_vertices.Clone(); } set { _vertices = (Vector3[])value.Clone(); } }
        public int[] triangles = new int[0];
    }
    public class MeshFilter : Component { public Mesh sharedMesh; }
    public class Animator { public void SetTrigger(string name) { } }
    public class Camera : Behaviour
    {
        public static Camera main; public float nearClipPlane = 0.1f, farClipPlane = 500f;
        public float fieldOfView = 60f, aspect = 1f; public RenderTexture targetTexture;
        public bool usePhysicalProperties, orthographic; public Rect rect = new Rect(0, 0, 1, 1);
        public void Render() { }
        public void CopyFrom(Camera other) { }
    }
    public struct Rect
    {
        public float x, y, width, height;
        public Rect(float x, float y, float width, float height) { this.x = x; this.y = y; this.width = width; this.height = height; }
        public float xMax { get { return x + width; } }
    }
    public enum RenderTextureFormat { ARGB32 = 0 }
    public enum RenderTextureReadWrite { Default = 0, Linear = 1, sRGB = 2 }
    public enum TextureFormat { RGB24 = 3 }
    public class Texture : Object { public int width, height; }
    public class RenderTexture : Texture
    {
        public static RenderTexture active;
        public RenderTexture(int width, int height, int depth, RenderTextureFormat format, RenderTextureReadWrite readWrite) { this.width = width; this.height = height; }
        public void Release() { }
    }
    public class Texture2D : Texture
    {
        public Texture2D(int width, int height, TextureFormat format, bool mipChain) { this.width = width; this.height = height; }
        public void ReadPixels(Rect source, int destX, int destY) { }
        public void Apply(bool updateMipmaps) { }
        public byte[] GetRawTextureData() { return new byte[width * height * 3]; }
    }
    public static class Time { public static float deltaTime = 0.02f; public static float realtimeSinceStartup; public static int frameCount; }
    // The attributes with Unity's signatures (and the properties Unity reads, so the convention
    // tests can read them too).
    /// <summary>Unity's base of inspector attributes (a PropertyDrawer draws the fields marked
    /// with a subclass).</summary>
    [AttributeUsage(AttributeTargets.Field, Inherited = true, AllowMultiple = false)]
    public abstract class PropertyAttribute : Attribute
    {
        public int order { get; set; }
        protected PropertyAttribute() { }
    }
    [AttributeUsage(AttributeTargets.Field, Inherited = true, AllowMultiple = false)]
    public class TooltipAttribute : PropertyAttribute
    {
        public readonly string tooltip;
        public TooltipAttribute(string tooltip) { this.tooltip = tooltip; }
    }
    [AttributeUsage(AttributeTargets.Class, Inherited = false)] public sealed class DisallowMultipleComponent : Attribute { }
    [AttributeUsage(AttributeTargets.Class, Inherited = false)]
    public sealed class AddComponentMenu : Attribute
    {
        public AddComponentMenu(string menuName) { componentMenu = menuName; }
        public AddComponentMenu(string menuName, int order) { componentMenu = menuName; componentOrder = order; }
        public string componentMenu { get; private set; }
        public int componentOrder { get; private set; }
    }
    [AttributeUsage(AttributeTargets.Class, AllowMultiple = false)]
    public class HelpURLAttribute : Attribute
    {
        readonly string _url;
        public HelpURLAttribute(string url) { _url = url; }
        public virtual string URL { get { return _url; } }
    }
    /// <summary>Unity runs the Update of classes with a lower order first (default 0).</summary>
    [AttributeUsage(AttributeTargets.Class)]
    public class DefaultExecutionOrder : Attribute
    {
        public DefaultExecutionOrder(int order) { this.order = order; }
        public int order { get; private set; }
    }
    [AttributeUsage(AttributeTargets.Field | AttributeTargets.Property, Inherited = true, AllowMultiple = false)]
    public sealed class HideInInspector : Attribute { }
    [AttributeUsage(AttributeTargets.Field, Inherited = true, AllowMultiple = false)]
    public sealed class SerializeField : Attribute { }
    public static class Application
    {
        public static string streamingAssetsPath = ".";
        public static event Action quitting { add { } remove { } }
    }
    public static class Debug
    {
        /// <summary>Test hook: sees every message ("Log", "LogWarning", "LogError"; the text).</summary>
        public static Action<string, string> Logged;
        public static void Log(object o) { Console.WriteLine(o); Tell("Log", o); }
        public static void LogWarning(object o) { Console.Error.WriteLine(o); Tell("LogWarning", o); }
        public static void LogError(object o) { Console.Error.WriteLine(o); Tell("LogError", o); }
        static void Tell(string kind, object o) { var l = Logged; if (l != null) l(kind, o == null ? "Null" : o.ToString()); }
    }
    public static class Gizmos
    {
        public static Color color;
        public static void DrawLine(Vector3 a, Vector3 b) { }
        public static void DrawSphere(Vector3 c, float r) { }
    }
}

namespace UnityEngine.Events
{
    // Unity's signatures; the listeners run in the order they were added, as in Unity.
    public delegate void UnityAction();
    public delegate void UnityAction<T0>(T0 arg0);
    public abstract class UnityEventBase { }
    [Serializable]
    public class UnityEvent : UnityEventBase
    {
        UnityAction _e;
        public void AddListener(UnityAction call) { _e += call; }
        public void RemoveListener(UnityAction call) { _e -= call; }
        public void Invoke() { if (_e != null) _e(); }
    }
    [Serializable]
    public class UnityEvent<T0> : UnityEventBase
    {
        UnityAction<T0> _e;
        public void AddListener(UnityAction<T0> call) { _e += call; }
        public void RemoveListener(UnityAction<T0> call) { _e -= call; }
        public void Invoke(T0 arg0) { if (_e != null) _e(arg0); }
    }
}

namespace AOT
{
    // UnityEngine.CoreModule's marker for methods IL2CPP turns into native-callable functions.
    [AttributeUsage(AttributeTargets.Method)]
    public sealed class MonoPInvokeCallbackAttribute : Attribute { public MonoPInvokeCallbackAttribute(Type type) { } }
}
