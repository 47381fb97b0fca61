// Registration with the real world: where the baked scene's frame sits in Unity world space.
// Every conversion between Unity world space and the scene goes through here; Frame stays the one
// place that knows about handedness.
using System;
using DragonPath.Native;
using UnityEngine;

namespace DragonPath
{
    /// <summary>Places the scene in Unity world space through a scene root: a Transform the app
    /// puts on an ARAnchor / OpenXR spatial anchor / World Locking Tools pin (or a plain rigid pose,
    /// for tests and tools). The chain, scene to world:
    /// <code>
    /// scene frame (native: right-handed, +Y up, metres)
    ///   → Frame.FromNative (handedness only: z negated)
    ///   → the scene root's local space (Unity axes, metres)
    ///   → root position + root rotation (a rigid motion)
    ///   → Unity world space
    /// </code>
    /// and the reverse for world to scene. The root's scale is not used: metres stay metres. A
    /// root whose lossyScale is not 1 (within 1e-3 on each axis, mirroring included) is taken
    /// without its scale and a warning is logged once per registration.
    /// <para>The pose is read when a conversion is made (a Transform's on each call), never
    /// cached (<see cref="CaptureWorldToLocal"/> reads it once, for a worker): moving the root, e.g. an anchor re-localized, moves everything converted from then
    /// on. Plans, curves and waypoints stay in scene space; components re-express them in world
    /// space every frame, so a flight in progress stays attached to the anchor.</para>
    /// <para>Main thread when backed by a Transform (Unity's API); no managed allocation.</para></summary>
    public sealed class SceneRegistration
    {
        /// <summary>Scale further than this from 1 on any axis is warned about (and ignored).</summary>
        public const float ScaleTolerance = 1e-3f;

        Transform _root;
        Vector3 _position;
        Quaternion _rotation = Quaternion.identity;
        bool _scaleWarned;

        /// <summary>The identity: the scene frame is Unity world space (Frame only).</summary>
        public SceneRegistration() { }

        /// <summary>A plain rigid pose of the scene root in Unity world space (no Transform).</summary>
        public SceneRegistration(Vector3 position, Quaternion rotation) { SetPose(position, rotation); }

        /// <summary>The scene root is <paramref name="root"/> (null: the plain pose, identity).</summary>
        public SceneRegistration(Transform root) { _root = root; }

        /// <summary>The Transform whose world position and rotation place the scene; null: the
        /// plain pose of <see cref="SetPose"/>. Settable (e.g. once the anchor exists).</summary>
        public Transform Root
        {
            get { return _root; }
            set
            {
                if (!ReferenceEquals(_root, value)) _scaleWarned = false;
                _root = value;
            }
        }

        /// <summary>Sets the plain pose used while <see cref="Root"/> is null (the rotation is
        /// normalized; a zero quaternion is refused).</summary>
        public void SetPose(Vector3 position, Quaternion rotation)
        {
            double n = Math.Sqrt((double)rotation.x * rotation.x + (double)rotation.y * rotation.y +
                                 (double)rotation.z * rotation.z + (double)rotation.w * rotation.w);
            if (!(n > 1e-6) || double.IsInfinity(n))
                throw new ArgumentException("the scene root's rotation is not a rotation: " + rotation.x + ", " + rotation.y + ", " + rotation.z + ", " + rotation.w, "rotation");
            _position = position;
            _rotation = new Quaternion((float)(rotation.x / n), (float)(rotation.y / n), (float)(rotation.z / n), (float)(rotation.w / n));
        }

        /// <summary>The scene root's position in Unity world space now.</summary>
        public Vector3 Position { get { return _root != null ? _root.position : _position; } }

        /// <summary>The scene root's rotation in Unity world space now.</summary>
        public Quaternion Rotation
        {
            get
            {
                if (_root == null) return _rotation;
                CheckScale();
                return _root.rotation;
            }
        }

        /// <summary>Whether the root has a scale other than 1 (which is ignored).</summary>
        public bool HasNonUnitScale
        {
            get
            {
                if (_root == null) return false;
                var s = _root.lossyScale;
                return Math.Abs(s.x - 1f) > ScaleTolerance || Math.Abs(s.y - 1f) > ScaleTolerance || Math.Abs(s.z - 1f) > ScaleTolerance;
            }
        }

        void CheckScale()
        {
            if (_scaleWarned || !HasNonUnitScale) return;
            _scaleWarned = true;
            Debug.LogWarning("DragonPath: the scene root has scale " + _root.lossyScale +
                ": ignored, the scene is placed by its position and rotation only (metres stay metres). Scale a child of the root for looks instead.");
        }

        static Quaternion Inverse(Quaternion q) { return new Quaternion(-q.x, -q.y, -q.z, q.w); }

        /// <summary>q · v · q⁻¹ in double, plus an offset, rounded once: a scene tens of metres
        /// from the app's origin round-trips within a float's spacing there.</summary>
        static Vector3 Rotate(Quaternion q, double vx, double vy, double vz, double ox, double oy, double oz)
        {
            // v + 2w (u × v) + 2 u × (u × v), u = (x, y, z)
            double x = q.x, y = q.y, z = q.z, w = q.w;
            double tx = 2 * (y * vz - z * vy), ty = 2 * (z * vx - x * vz), tz = 2 * (x * vy - y * vx);
            return new Vector3(
                (float)(ox + vx + w * tx + (y * tz - z * ty)),
                (float)(oy + vy + w * ty + (z * tx - x * tz)),
                (float)(oz + vz + w * tz + (x * ty - y * tx)));
        }

        // ---- Unity world ⇄ the scene root's local space (Unity axes): the rigid part only ----

        /// <summary>A world point in the root's local space (Unity axes, metres).</summary>
        public Vector3 ToLocalPoint(Vector3 world)
        {
            var p = Position;
            return Rotate(Inverse(Rotation), (double)world.x - p.x, (double)world.y - p.y, (double)world.z - p.z, 0, 0, 0);
        }
        /// <summary><see cref="ToLocalPoint"/> of the first <paramref name="count"/> points, in
        /// place, with the root's pose read once (a mesh's thousands of vertices would otherwise
        /// ask Unity for it per vertex); the same numbers.</summary>
        public void ToLocalPoints(Vector3[] points, int count)
        {
            var f = CaptureWorldToLocal();
            for (int i = 0; i < count; i++) points[i] = f.Apply(points[i]);
        }

        /// <summary><see cref="ToLocalPoint"/> as the root is now, as a value any thread may apply
        /// later: the root's pose is read here (the main thread, when backed by a Transform), once.</summary>
        public WorldToLocal CaptureWorldToLocal() { return new WorldToLocal(Position, Inverse(Rotation)); }

        /// <summary>A captured Unity world → root local conversion (<see cref="CaptureWorldToLocal"/>):
        /// <see cref="ToLocalPoint"/>'s numbers, for a worker thread. The default value is the identity.</summary>
        public struct WorldToLocal
        {
            readonly Vector3 _position;
            readonly Quaternion _inverse;
            readonly bool _set;

            internal WorldToLocal(Vector3 position, Quaternion inverse)
            {
                _position = position;
                _inverse = inverse;
                _set = true;
            }

            /// <summary>A Unity world point in the root's local space (Unity axes, metres).</summary>
            public Vector3 Apply(Vector3 world)
            {
                if (!_set) return world;
                var p = _position;
                return Rotate(_inverse, (double)world.x - p.x, (double)world.y - p.y, (double)world.z - p.z, 0, 0, 0);
            }
        }
        /// <summary>A world direction in the root's local space: rotated, not translated.</summary>
        public Vector3 ToLocalDirection(Vector3 world) { return Rotate(Inverse(Rotation), world.x, world.y, world.z, 0, 0, 0); }
        public Quaternion ToLocalRotation(Quaternion world) { return Inverse(Rotation) * world; }
        public Vector3 FromLocalPoint(Vector3 local)
        {
            var p = Position;
            return Rotate(Rotation, local.x, local.y, local.z, p.x, p.y, p.z);
        }
        public Vector3 FromLocalDirection(Vector3 local) { return Rotate(Rotation, local.x, local.y, local.z, 0, 0, 0); }
        public Quaternion FromLocalRotation(Quaternion local) { return Rotation * local; }

        // ---- Unity world ⇄ the scene frame (native): the rigid part, then Frame ----

        /// <summary>A Unity world point in the scene frame.</summary>
        public DpVec3 ToScene(Vector3 worldPoint) { return Frame.ToNative(ToLocalPoint(worldPoint)); }
        /// <summary>A Unity world direction (or any free vector) in the scene frame.</summary>
        public DpVec3 ToSceneDirection(Vector3 worldDirection) { return Frame.ToNative(ToLocalDirection(worldDirection)); }
        /// <summary>A Unity world rotation in the scene frame.</summary>
        public DpQuat ToScene(Quaternion worldRotation) { return Frame.ToNative(ToLocalRotation(worldRotation)); }

        /// <summary>The user's pose for the planner: a Unity camera's world position and rotation
        /// and its lens, in the scene frame.</summary>
        public DpPose ToScenePose(Vector3 worldPosition, Quaternion worldRotation, float verticalFovDeg, float aspect, float near, float far)
        {
            return Dp.Pose(ToLocalPoint(worldPosition), ToLocalRotation(worldRotation), verticalFovDeg, aspect, near, far);
        }

        /// <summary>A scene point (a curve point, waypoint, leaf centre) in Unity world space.</summary>
        public Vector3 FromScene(DpVec3 scenePoint) { return FromLocalPoint(Frame.FromNative(scenePoint)); }
        /// <summary>A scene direction (a tangent) in Unity world space: rotated, not translated.</summary>
        public Vector3 FromSceneDirection(DpVec3 sceneDirection) { return FromLocalDirection(Frame.FromNative(sceneDirection)); }
        /// <summary>A scene rotation in Unity world space.</summary>
        public Quaternion FromScene(DpQuat sceneRotation) { return FromLocalRotation(Frame.FromNative(sceneRotation)); }

        /// <summary>A scene pose's eye and orientation in Unity world space.</summary>
        public void FromScene(DpPose pose, out Vector3 worldPosition, out Quaternion worldRotation)
        {
            worldPosition = FromScene(pose.eye);
            worldRotation = FromScene(pose.orientation);
        }
    }
}
