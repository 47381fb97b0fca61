// Registration with the real world under Mono against the real library: SceneRegistration's
// conversions checked against an independent rigid transform (Rodrigues in double precision and
// the z mirror written out), the order Frame and the root compose in, a rotated and translated
// root planning the same scene-space plan as the identity, the flown point carried by a moving
// root, and the components routing through DragonPathScene.sceneRoot.
using System;
using System.Collections.Generic;
using System.IO;
using System.Reflection;
using DragonPath;
using DragonPath.Native;
using UnityEngine;

static class RegistrationTests
{
    static void Expect(bool ok, string what) { BindingTests.Expect(ok, what); }

    static void Call(object o, string method)
    {
        o.GetType().GetMethod(method, BindingFlags.Instance | BindingFlags.NonPublic | BindingFlags.Public).Invoke(o, null);
    }

    static Vector3 V(float x, float y, float z) { return new Vector3(x, y, z); }
    static DpVec3 N(float x, float y, float z) { DpVec3 v; v.x = x; v.y = y; v.z = z; return v; }
    static float Dist(DpVec3 a, DpVec3 b) { return Vector3.Distance(V(a.x, a.y, a.z), V(b.x, b.y, b.z)); }
    /// <summary>The largest coordinate difference.</summary>
    static float Off(DpVec3 a, DpVec3 b) { return Math.Max(Math.Abs(a.x - b.x), Math.Max(Math.Abs(a.y - b.y), Math.Abs(a.z - b.z))); }
    static float Off(Vector3 a, Vector3 b) { return Math.Max(Math.Abs(a.x - b.x), Math.Max(Math.Abs(a.y - b.y), Math.Abs(a.z - b.z))); }
    static bool SameRotation(DpQuat a, DpQuat b, float eps)
    {
        return Math.Abs(Math.Abs(a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w) - 1f) < eps;
    }

    /// <summary>A root pose, independently: unit axis, angle in degrees, translation.</summary>
    struct Rigid
    {
        public double kx, ky, kz, deg;
        public Vector3 t;
        public Rigid(Vector3 axis, double deg, Vector3 t)
        {
            double n = Math.Sqrt(axis.x * axis.x + axis.y * axis.y + axis.z * axis.z);
            kx = axis.x / n; ky = axis.y / n; kz = axis.z / n; this.deg = deg; this.t = t;
        }
        public Quaternion Q { get { return Quaternion.AngleAxis((float)deg, V((float)kx, (float)ky, (float)kz)); } }
        /// <summary>Rodrigues: v cosθ + (k × v) sinθ + k (k·v)(1 − cosθ).</summary>
        public Vector3 Rotate(Vector3 v)
        {
            double th = deg * Math.PI / 180, c = Math.Cos(th), s = Math.Sin(th);
            double cx = ky * v.z - kz * v.y, cy = kz * v.x - kx * v.z, cz = kx * v.y - ky * v.x;
            double d = kx * v.x + ky * v.y + kz * v.z;
            return V((float)(v.x * c + cx * s + kx * d * (1 - c)), (float)(v.y * c + cy * s + ky * d * (1 - c)), (float)(v.z * c + cz * s + kz * d * (1 - c)));
        }
        /// <summary>A scene point in Unity world space: mirror z, rotate, translate.</summary>
        public Vector3 SceneToWorld(DpVec3 p) { return t + Rotate(V(p.x, p.y, -p.z)); }
    }

    static readonly Rigid[] Roots =
    {
        new Rigid(V(0, 1, 0), 90, V(0, 0, 0)),
        new Rigid(V(0, 1, 0), 37, V(10, -1.5f, 5)),
        new Rigid(V(0.3f, 1, -0.2f), -125, V(-42, 3, 17.25f)),
        new Rigid(V(1, 0.1f, 0.4f), 12, V(1000, 0, -2000)), // far from the app's origin
    };

    static void RoundTripToSceneFromSceneWithin1e5()
    {
        float worst = 0, worstWorld = 0;
        for (int k = 0; k < 3; k++) // roots within 50 m of the app's origin
        {
            var r = Roots[k];
            var reg = new SceneRegistration(r.t, r.Q);
            for (int i = 0; i < 50; i++)
            {
                var p = N(-40 + 1.7f * i, 0.3f * i, 25 - 1.1f * i);
                worst = Math.Max(worst, Off(reg.ToScene(reg.FromScene(p)), p));
                var w = r.t + V(3 - 0.4f * i, 1.5f, 0.9f * i - 20);
                worstWorld = Math.Max(worstWorld, Off(reg.FromScene(reg.ToScene(w)), w));
            }
        }
        Expect(worst < 1e-5f, "ToScene(FromScene(p)) == p within 1e-5 per coordinate for rotated, translated roots (" + worst + " m)");
        // The batch form (a spatial mesh's vertices) gives the same numbers as one at a time.
        int same = 0, total = 0, untouched = 0;
        foreach (var r in Roots)
        {
            var reg = new SceneRegistration(r.t, r.Q);
            var pts = new Vector3[40];
            for (int i = 0; i < pts.Length; i++) pts[i] = r.t + V(3 - 0.4f * i, 1.5f + 0.1f * i, 0.9f * i - 20);
            var last = pts[pts.Length - 1];
            var one = new Vector3[pts.Length];
            for (int i = 0; i < pts.Length; i++) one[i] = reg.ToLocalPoint(pts[i]);
            reg.ToLocalPoints(pts, pts.Length - 1); // the last stays as it was
            for (int i = 0; i < pts.Length - 1; i++, total++)
                if (pts[i].x == one[i].x && pts[i].y == one[i].y && pts[i].z == one[i].z) same++;
            var l = pts[pts.Length - 1];
            if (l.x == last.x && l.y == last.y && l.z == last.z) untouched++;
        }
        Expect(untouched == Roots.Length, "only the first count points are converted");
        Expect(same == total, "ToLocalPoints equals ToLocalPoint point for point (" + same + " of " + total + ")");
        Expect(worstWorld < 1e-5f, "and FromScene(ToScene(w)) == w within 1e-5 (" + worstWorld + " m)");
        // 2 km out, a float's spacing is 1.2e-4 m: the round trip is as good as the coordinates.
        var far = new SceneRegistration(Roots[3].t, Roots[3].Q);
        float worstFar = 0;
        for (int i = 0; i < 50; i++)
        {
            var p = N(-40 + 1.7f * i, 0.3f * i, 25 - 1.1f * i);
            worstFar = Math.Max(worstFar, Off(far.ToScene(far.FromScene(p)), p));
        }
        Expect(worstFar < 4e-4f, "a root 2 km out round-trips within a few float spacings there (" + worstFar + " m)");
        var rot = new SceneRegistration(Roots[2].t, Roots[2].Q);
        var q = Frame.ToNative(Quaternion.AngleAxis(33, V(1, 2, 3)));
        Expect(SameRotation(rot.ToScene(rot.FromScene(q)), q, 1e-5f), "rotations round-trip too");
    }

    static void FromSceneMatchesAnIndependentRigidTransform()
    {
        float worst = 0, worstDir = 0;
        foreach (var r in Roots)
        {
            var reg = new SceneRegistration(r.t, r.Q);
            for (int i = 0; i < 20; i++)
            {
                var p = N(5 - i, 0.5f * i, 2 * i - 17);
                worst = Math.Max(worst, Vector3.Distance(reg.FromScene(p), r.SceneToWorld(p)));
                worstDir = Math.Max(worstDir, Vector3.Distance(reg.FromSceneDirection(p), r.Rotate(V(p.x, p.y, -p.z))));
            }
        }
        Expect(worst < 1e-3f, "scene points reach Unity world space as mirror z, rotate, translate (" + worst + " m)");
        Expect(worstDir < 1e-4f, "directions as mirror z, rotate (" + worstDir + ")");
    }

    static void DirectionsAreRotatedNotTranslated()
    {
        var r = Roots[2];
        var placed = new SceneRegistration(r.t, r.Q);
        var turnedOnly = new SceneRegistration(Vector3.zero, r.Q);
        var d = V(0.6f, -0.2f, 0.77f);
        var a = placed.ToSceneDirection(d);
        var b = turnedOnly.ToSceneDirection(d);
        Expect(Dist(a, b) < 1e-6f, "a direction's scene vector does not depend on the root's position");
        Expect(Math.Abs(V(a.x, a.y, a.z).magnitude - d.magnitude) < 1e-5f, "and keeps its length");
        var back = placed.FromSceneDirection(a);
        Expect(Vector3.Distance(back, d) < 1e-5f, "and comes back unchanged (" + back + ")");
        var p = placed.ToScene(d);
        Expect(Dist(p, a) > 10f, "while the same vector as a point is translated");
    }

    static void HandednessStaysInFrameAndComposesBeforeTheRoot()
    {
        // Identity: exactly Frame.
        var id = new SceneRegistration();
        var v = V(1, 2, 3);
        var n = id.ToScene(v);
        Expect(n.x == 1f && n.y == 2f && n.z == -3f && id.FromScene(N(1, 2, -3)).z == 3f, "the identity registration is Frame alone");
        // A 90° yaw root (Unity: +Z → +X). The scene's forward (−Z, the native camera's view) is
        // the root's +Z, so it must come out along Unity +X; rotating before mirroring would give −X.
        var yaw = new SceneRegistration(Vector3.zero, Quaternion.AngleAxis(90, Vector3.up));
        var f = yaw.FromScene(N(0, 0, -1));
        Expect(Vector3.Distance(f, V(1, 0, 0)) < 1e-6f, "90° yaw root: the scene's −Z is Unity +X (" + f + "): Frame first, then the root");
        var x = yaw.FromScene(N(1, 0, 0));
        Expect(Vector3.Distance(x, V(0, 0, -1)) < 1e-6f, "and the scene's +X is Unity −Z (" + x + ")");
        // The root-local step has no mirror: a plain inverse rotation.
        var local = yaw.ToLocalPoint(V(1, 0, 0));
        Expect(Vector3.Distance(local, V(0, 0, 1)) < 1e-6f, "the root-local step is the rigid motion alone (" + local + ")");
        Expect(Dist(yaw.ToScene(V(4, 5, 6)), Frame.ToNative(yaw.ToLocalPoint(V(4, 5, 6)))) == 0f, "and ToScene is Frame of it, nothing else");
        // A camera turned with the root looks along the scene's forward: the scene pose is unturned.
        var pose = yaw.ToScenePose(V(0, 2, 0), Quaternion.AngleAxis(90, Vector3.up), 29, 1.5f, 0.1f, 500);
        Expect(SameRotation(pose.orientation, Dp.Pose(V(0, 2, 0), Quaternion.identity, 29, 1.5f, 0.1f, 500).orientation, 1e-6f),
            "a camera yawed with the root has the unturned scene orientation");
    }

    static void NonUnitScaleIsIgnoredWithOneWarning()
    {
        var root = new Transform { position = V(3, 0, 4), rotation = Quaternion.AngleAxis(20, Vector3.up) };
        var unit = new SceneRegistration(root.position, root.rotation);
        var reg = new SceneRegistration(root);
        root.lossyScale = V(2, 2, 2);
        int warnings = 0;
        Debug.Logged = (kind, m) => { if (kind == "LogWarning" && m.Contains("scale")) warnings++; };
        var p = N(10, 1, -7);
        var a = reg.FromScene(p);
        reg.FromScene(p);
        reg.ToScene(a);
        Debug.Logged = null;
        Expect(reg.HasNonUnitScale && Vector3.Distance(a, unit.FromScene(p)) < 1e-5f, "a scaled root places the scene as an unscaled one: metres stay metres");
        Expect(warnings == 1, "and says so once (" + warnings + " warnings)");
    }

    static DpPose LocalUser() { return BindingTests.UserPose(V(0, 2, 0), 0f); }

    static PlanResult PlanFor(SceneData scene, DpPose pose)
    {
        using (var planner = new Planner(scene))
        {
            planner.SetStory(new[] { scene.FindAction("sleep"), scene.FindAction("sit"), scene.FindAction("swim") });
            var t = planner.Request(pose, false, Vector3.zero, Vector3.zero, 0);
            Expect(planner.Wait(t, 60000) == DpJobState.Done, "plan done");
            return planner.TakeResult(t);
        }
    }

    static void RotatedRootPlansTheSamePlanInSceneSpace(SceneData scene)
    {
        var r = Roots[1];
        var reg = new SceneRegistration(r.t, r.Q);
        // The user where the identity test stands, relative to the scene: in Unity world space
        // that is the root's pose times the local one.
        var worldEye = r.t + r.Rotate(V(0, 2, 0));
        var worldRot = r.Q * Quaternion.identity;
        var pose = reg.ToScenePose(worldEye, worldRot, 29f, 1.52f, 0.1f, 500f);
        var local = LocalUser();
        Expect(Dist(pose.eye, local.eye) < 1e-5f && SameRotation(pose.orientation, local.orientation, 1e-5f),
            "the transformed user pose is the identity's pose in the scene frame");
        using (var a = PlanFor(scene, local))
        using (var b = PlanFor(scene, pose))
        {
            bool same = a.Waypoints.Length == 3 && a.Waypoints.Length == b.Waypoints.Length && Math.Abs(a.Length - b.Length) < 1e-2f;
            for (int i = 0; same && i < a.Waypoints.Length; i++)
                same = a.Waypoints[i].action == b.Waypoints[i].action && Dist(a.Waypoints[i].position, b.Waypoints[i].position) < 1e-3f;
            Expect(same, "a rotated, translated root plans the identity's plan in scene space (" + a.Length + " / " + b.Length + " m)");
            // The flown curve comes back through the root: a few points against the rigid transform.
            var f = new CurveFollower();
            f.Registration = reg;
            f.SetPlan(b);
            float worst = 0, worstTangent = 0;
            for (int k = 0; k <= 8; k++)
            {
                f.SetPlan(b, k * b.Length / 8);
                DpVec3 p, d;
                b.EvaluateInScene(k * b.Length / 8, out p, out d);
                worst = Math.Max(worst, Vector3.Distance(f.Position, r.SceneToWorld(p)));
                worstTangent = Math.Max(worstTangent, Vector3.Distance(f.Forward, r.Rotate(V(d.x, d.y, -d.z))));
            }
            Expect(worst < 1e-4f, "curve points reach Unity world space through the root (" + worst + " m off the independent transform)");
            Expect(worstTangent < 1e-4f, "tangents are turned by the root (" + worstTangent + ")");
            var w = b.Waypoints[2].position;
            Expect(Vector3.Distance(reg.FromScene(w), r.SceneToWorld(w)) < 1e-4f, "and so are waypoints");
        }
    }

    static void MovingTheRootMidFlightMovesTheFlownPointByTheRootsMotion(SceneData scene)
    {
        var root = new Transform { position = V(2, 0, -3), rotation = Quaternion.AngleAxis(-30, Vector3.up) };
        using (var plan = PlanFor(scene, LocalUser()))
        {
            var f = new CurveFollower();
            f.Registration = new SceneRegistration(root);
            f.SetPlan(plan);
            for (int i = 0; i < 50; i++) f.Step(0.02f, 6f, null);
            var scenePos = f.ScenePosition;
            var before = f.Position;
            // Translated only: the point moves by exactly the translation.
            var shift = V(1.25f, 0.5f, -4f);
            root.position = root.position + shift;
            var moved = f.Position - before;
            Expect(Vector3.Distance(moved, shift) < 1e-5f, "a translated root moves the flown point by its translation (" + moved + ")");
            // Turned and moved (a re-localized anchor): newRoot · oldRoot⁻¹ applied to the point.
            var oldP = root.position;
            var oldQ = root.rotation;
            var turn = Quaternion.AngleAxis(7, V(0.1f, 1, 0));
            root.rotation = turn * oldQ;
            root.position = root.position + V(-0.3f, 0.02f, 0.4f);
            var expected = root.position + turn * (VAt(f, oldP, oldQ) - oldP);
            Expect(Vector3.Distance(f.Position, expected) < 1e-4f, "a turned and moved root carries the flown point rigidly (" + Vector3.Distance(f.Position, expected) + " m)");
            Expect(Dist(f.ScenePosition, scenePos) == 0f, "while the flight in scene space is untouched");
            // And the flight goes on from there, on the same curve.
            f.Step(0.02f, 6f, null);
            DpVec3 p, d;
            plan.EvaluateInScene(f.Distance, out p, out d);
            Expect(Vector3.Distance(f.Position, new SceneRegistration(root.position, root.rotation).FromScene(p)) < 1e-5f,
                "the next step flies the curve as the moved root places it");
        }
    }

    /// <summary>The follower's position under the root pose (p, q): what it was before the move.</summary>
    static Vector3 VAt(CurveFollower f, Vector3 p, Quaternion q) { return new SceneRegistration(p, q).FromScene(f.ScenePosition); }

    static void TheComponentsGoThroughTheSceneRoot(string scenePath)
    {
        Application.streamingAssetsPath = Path.GetDirectoryName(Path.GetFullPath(scenePath));
        var r = Roots[1];
        var anchor = new Transform { position = r.t, rotation = r.Q };
        var sc = new DragonPathScene();
        sc.fileName = Path.GetFileName(scenePath);
        sc.loadAsync = false;
        Call(sc, "Awake");
        Expect(ReferenceEquals(sc.Registration.Root, sc.transform), "without a sceneRoot the scene is placed by its own transform");
        var reg = sc.Registration;
        sc.sceneRoot = anchor;
        Expect(ReferenceEquals(sc.Registration, reg) && ReferenceEquals(reg.Root, anchor), "assigning sceneRoot re-roots the same registration");
        // Point queries through the root: the world point over the scene's point answers as it.
        bool same = true;
        for (int x = -30; x <= 30; x += 10)
            for (int z = -30; z <= 30; z += 10)
            {
                var localP = V(x + 0.37f, 1.43f, z + 0.61f); // off the leaves' boundaries
                var a = sc.QueryWorldPoint(reg.FromLocalPoint(localP), 4f);
                var b = sc.Data.QueryPoint(localP, 4f);
                if (a.leaf != b.leaf || a.flags != b.flags || a.label != b.label) same = false;
            }
        Expect(same, "QueryWorldPoint goes through the root: a world point answers as its scene point");

        var fl = new DragonFlight();
        Call(fl, "Awake");
        var dir = new DragonPathDirector();
        dir.scene = sc;
        dir.flight = fl;
        Camera.main = new Camera();
        Camera.main.transform.position = r.t + r.Rotate(V(0, 2, 0));
        Camera.main.transform.rotation = r.Q;
        fl.speed = 6f;
        Call(dir, "OnEnable");
        for (int frame = 0; frame < 3000 && (fl.Plan == null || fl.Follower.Distance < 5f); frame++)
        {
            Time.realtimeSinceStartup += 0.02f;
            Time.frameCount++;
            System.Threading.Thread.Sleep(2);
            Call(dir, "Update");
            Call(fl, "Update");
        }
        Expect(fl.Plan != null && fl.Follower.Distance >= 5f, "the dragon flies with a placed scene root");
        Expect(ReferenceEquals(fl.Follower.Registration, reg), "the director hands the flight the scene's registration");
        Expect(Vector3.Distance(fl.transform.position, r.SceneToWorld(fl.Follower.ScenePosition)) < 1e-4f,
            "the dragon's transform is its scene position through the root");
        using (var expected = PlanFor(sc.Data, LocalUser()))
            Expect(Math.Abs(expected.Length - fl.Plan.Length) < 1e-2f,
                "the director planned for the camera's pose relative to the root (" + fl.Plan.Length + " m, identity " + expected.Length + " m)");
        // Re-localized: the anchor jumps; the dragon moves with it in the same frame (LateUpdate)
        // and the director replans for the user's new pose relative to the scene.
        int requests = dir.Core.Requests;
        var oldWorld = fl.transform.position;
        var shift = V(0.5f, 0f, 2.5f);
        anchor.position = anchor.position + shift;
        Call(fl, "LateUpdate");
        Expect(Vector3.Distance(fl.transform.position - oldWorld, shift) < 1e-5f, "a re-localized anchor carries the dragon by its motion at once");
        Time.realtimeSinceStartup += 0.02f;
        Call(dir, "Update");
        Expect(dir.Core.Requests > requests, "and the director replans: the user moved 2.5 m relative to the scene");

        // The spatial map in the scene's frame: a person at a Unity world position is an obstacle
        // at that position's scene point.
        var map = new DragonPathSpatialMap();
        map.scene = sc;
        map.regionCenter = V(0, 10, 0);
        map.regionSize = V(64, 24, 64);
        map.minVoxel = 1f;
        map.maxLeaf = 16f;
        var person = new Transform { position = reg.FromLocalPoint(V(5, 0, -5)) };
        map.people = new[] { person };
        Call(map, "Awake");
        Call(map, "Update");
        var near = map.World.QueryPoint(reg.ToScene(person.position + V(0.5f, 1f, 0)));
        var far = map.World.QueryPoint(Frame.ToNative(person.position + V(0.5f, 1f, 0)));
        Expect(Math.Abs(near.obstacle_distance_m - 0.2f) < 1e-3f, "a person's capsule lies at their scene position (" + near.obstacle_distance_m + " m)");
        Expect(far.obstacle_distance_m > 5f, "not at their Unity world coordinates taken as scene ones");
        // A spatial mesh in its own frame (a 16 m wall along its local x), its transform in Unity
        // world space: turned 90° and placed at the scene's local x = 20, where the worker puts it.
        var wall = new MeshFilter();
        wall.sharedMesh = new Mesh { vertices = new[] { V(-8, 0, 0), V(-8, 12, 0), V(8, 12, 0), V(8, 0, 0) }, triangles = new[] { 0, 1, 2, 0, 2, 3 } };
        wall.transform.position = reg.FromLocalPoint(V(20, 0, 0));
        wall.transform.rotation = reg.Rotation * Quaternion.AngleAxisY(90f);
        map.OnMeshesChanged(new List<MeshFilter> { wall }, null, null);
        Expect(map.Core.WaitIdle(60000) && map.Core.Applied == 1 && map.Core.Failed == 0, "the registered map applies a mesh");
        using (var snap = map.World.Snapshot())
        {
            var h = snap.FirstHit(V(0, 5, 0), V(30, 5, 0));
            Expect(h.Hit && Math.Abs(h.Point.x - 20f) < 1.5f && Math.Abs(h.Point.z) < 0.5f, "a spatial mesh lands at its scene position: " + h.Point);
            Expect(!snap.FirstHit(V(0, 5, 10), V(30, 5, 10)).Hit, "turned with its transform: it spans the scene's z −8..8");
        }
        Call(map, "OnDestroy");

        Call(dir, "OnDestroy");
        Call(fl, "OnDestroy");
        Call(sc, "OnDestroy");
        DragonPathLog.Uninstall();
    }

    public static void Run(byte[] bytes, string scenePath)
    {
        RoundTripToSceneFromSceneWithin1e5();
        FromSceneMatchesAnIndependentRigidTransform();
        DirectionsAreRotatedNotTranslated();
        HandednessStaysInFrameAndComposesBeforeTheRoot();
        NonUnitScaleIsIgnoredWithOneWarning();
        using (var scene = SceneData.FromBytes(bytes))
        {
            RotatedRootPlansTheSamePlanInSceneSpace(scene);
            MovingTheRootMidFlightMovesTheFlownPointByTheRootsMotion(scene);
        }
        TheComponentsGoThroughTheSceneRoot(scenePath);
    }
}
