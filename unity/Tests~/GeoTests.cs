// The geo frame under Mono against the real library: a scene without one says so, a frame given
// it round-trips WGS84 positions within a centimetre, Unity axes are x east, y up, z north, and
// DragonPathScene's world conversions go through its scene root.
using System;
using System.IO;
using System.Reflection;
using DragonPath;
using DragonPath.Native;
using UnityEngine;

static class GeoTests
{
    static void Expect(bool ok, string what) { BindingTests.Expect(ok, what); }

    static void Call(object o, string method)
    {
        o.GetType().GetMethod(method, BindingFlags.Instance | BindingFlags.NonPublic | BindingFlags.Public).Invoke(o, null);
    }

    /// <summary>Metres per degree of latitude (the WGS84 meridian series): independent of the
    /// library's tangent plane.</summary>
    static double MetresPerDegreeLat(double latDeg)
    {
        double p = latDeg * Math.PI / 180.0;
        return 111132.954 - 559.822 * Math.Cos(2 * p) + 1.175 * Math.Cos(4 * p);
    }

    /// <summary>Horizontal distance between two nearby WGS84 positions, metres.</summary>
    static double Apart(DpGeoFrame a, DpGeoFrame b)
    {
        double m = MetresPerDegreeLat(a.lat_deg);
        double n = (a.lat_deg - b.lat_deg) * m;
        double e = (a.lon_deg - b.lon_deg) * m * Math.Cos(a.lat_deg * Math.PI / 180.0);
        return Math.Sqrt(n * n + e * e);
    }

    internal static void Run(byte[] bytes)
    {
        using (var plain = SceneData.FromBytes(bytes))
        {
            DpGeoFrame none;
            Expect(!plain.TryGetGeoFrame(out none), "a baked scene has no geo frame");
            try { plain.GeoToUnity(60, 25, 0); Expect(false, "GeoToUnity without a frame throws"); }
            catch (DragonPathException e) { Expect(e.Status == DpStatus.ErrNotFound, "GeoToUnity without a frame: ErrNotFound, " + e.Message); }

            var origin = new DpGeoFrame { lat_deg = 60.1716, lon_deg = 24.9441, height_m = 20 };
            try { plain.WithGeoFrame(new DpGeoFrame { lat_deg = 95, lon_deg = 0, height_m = 0 }); Expect(false, "latitude 95 refused"); }
            catch (DragonPathException e) { Expect(e.Status == DpStatus.ErrInvalidArgument && e.Message.Contains("latitude"), "latitude 95 refused: " + e.Message); }
            using (var geo = plain.WithGeoFrame(origin))
            {
                DpGeoFrame g;
                Expect(geo.TryGetGeoFrame(out g) && g.lat_deg == origin.lat_deg && g.lon_deg == origin.lon_deg && g.height_m == origin.height_m,
                    "WithGeoFrame then TryGetGeoFrame");
                Expect(!plain.TryGetGeoFrame(out g), "the original keeps no frame");

                // Unity axes: north is +z, east +x, up +y.
                double m = MetresPerDegreeLat(origin.lat_deg);
                var north = geo.GeoToUnity(origin.lat_deg + 0.001, origin.lon_deg, origin.height_m + 2);
                Expect(Math.Abs(north.z - 0.001 * m) < 0.05 && Math.Abs(north.x) < 1e-3 && Math.Abs(north.y - 2) < 1e-4,
                    "0.001° north is +z by the meridian's metres, 2 m up is +y: " + north.x + " " + north.y + " " + north.z);
                var east = geo.GeoToUnity(origin.lat_deg, origin.lon_deg + 0.001, origin.height_m);
                Expect(east.x > 50 && east.x < 60 && Math.Abs(east.z) < 0.01, "0.001° east is +x: " + east.x + " " + east.z);
                // The same point through the DragonPath frame: z is negated in one place only.
                var sp = geo.GeoToScene(origin.lat_deg + 0.001, origin.lon_deg, origin.height_m);
                Expect(Math.Abs(sp.z + north.z) < 1e-3, "scene z is south, Unity z north");

                bool roundTrip = true;
                double worst = 0;
                foreach (var d in new[] { 0.0, 0.0003, -0.002, 0.01, -0.04 })
                {
                    var want = new DpGeoFrame { lat_deg = origin.lat_deg + d, lon_deg = origin.lon_deg - 1.3 * d, height_m = origin.height_m + 100 * d };
                    // Double precision through the scene frame, several kilometres out.
                    var back = geo.SceneToGeo(geo.GeoToScene(want.lat_deg, want.lon_deg, want.height_m));
                    worst = Math.Max(worst, Apart(want, back));
                    roundTrip = roundTrip && Math.Abs(back.height_m - want.height_m) < 0.01;
                    // Single precision through Unity's Vector3 (floats: fine near the origin).
                    if (Math.Abs(d) <= 0.002)
                    {
                        var ub = geo.UnityToGeo(geo.GeoToUnity(want.lat_deg, want.lon_deg, want.height_m));
                        worst = Math.Max(worst, Apart(want, ub));
                    }
                }
                Expect(roundTrip && worst < 0.01, "WGS84 ⇄ scene ⇄ Unity round trips within 1 cm (worst " + worst + " m)");

                using (var cleared = geo.WithGeoFrame(null))
                    Expect(!cleared.TryGetGeoFrame(out g), "WithGeoFrame(null) clears the frame");

                // DragonPathScene: a geo scene file, its root moved and turned.
                var dir = Path.Combine(Path.GetTempPath(), "dp-geo-mono-" + System.Diagnostics.Process.GetCurrentProcess().Id);
                Directory.CreateDirectory(dir);
                var file = Path.Combine(dir, "geo.dpscene");
                Dp.Check(NativeMethods.dp_scene_save(geo.Handle, Dp.Utf8Z(file)));
                Application.streamingAssetsPath = dir;
                var sc = new DragonPathScene();
                sc.fileName = "geo.dpscene";
                sc.loadAsync = false;
                Call(sc, "Awake");
                sc.sceneRoot = new Transform { position = new Vector3(3, -1, 7), rotation = Quaternion.AngleAxisY(30f) };
                DpGeoFrame loaded;
                Expect(sc.Data != null && sc.Data.TryGetGeoFrame(out loaded) && loaded.lat_deg == origin.lat_deg, "the geo frame survives the file");
                var w = sc.GeoToWorld(origin.lat_deg + 0.0005, origin.lon_deg + 0.0005, origin.height_m + 1);
                var local = geo.GeoToUnity(origin.lat_deg + 0.0005, origin.lon_deg + 0.0005, origin.height_m + 1);
                Expect(Vector3.Distance(w, sc.Registration.FromLocalPoint(local)) < 1e-3f, "GeoToWorld goes through the scene root");
                var wg = sc.WorldToGeo(w);
                Expect(Apart(wg, new DpGeoFrame { lat_deg = origin.lat_deg + 0.0005, lon_deg = origin.lon_deg + 0.0005 }) < 0.01 && Math.Abs(wg.height_m - origin.height_m - 1) < 0.01,
                    "WorldToGeo inverts GeoToWorld within 1 cm");
                Call(sc, "OnDestroy");
                Directory.Delete(dir, true);
            }
        }
    }
}
