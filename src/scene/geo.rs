//! Where a scene is on Earth: a WGS84 origin and the local tangent-plane frame around it.
//!
//! The scene frame of a geo-registered scene is **x east, y up, z south** (right-handed, +Y up,
//! as every scene). Horizontally, a point's scene `x` and `−z` are its east and north
//! coordinates on the plane tangent to the WGS84 ellipsoid at the origin (an exact
//! east-north-up transform through Earth-centred coordinates, in `f64`: no equirectangular
//! approximation, whose error reaches metres a few kilometres out). Vertically, scene `y` is the
//! height above the ellipsoid minus the origin's: a scene's ground stays flat (y = 0 is the
//! origin's ellipsoidal height everywhere), as a map built from 2D data is. Heights are
//! ellipsoidal (GPS, ARCore), not above sea level or the geoid, which differ by tens of metres.
//!
//! ```
//! use dragonpath::scene::geo::GeoFrame;
//! let f = GeoFrame::new(60.1716, 24.9441, 0.0).unwrap(); // Helsinki
//! let p = f.to_scene(60.1716 + 0.001, 24.9441, 2.0); // 0.001° north, 2 m up
//! assert!((p.x.abs()) < 1e-6 && (p.y - 2.0).abs() < 1e-9);
//! assert!((-p.z - 111.4).abs() < 0.1); // a thousandth of a degree of latitude ≈ 111.4 m here
//! let (lat, lon, h) = f.to_geo(p);
//! assert!((lat - 60.1726).abs() < 1e-9 && (lon - 24.9441).abs() < 1e-9 && (h - 2.0).abs() < 1e-6);
//! ```

use super::SceneError;
use glam::DVec3;

/// WGS84 semi-major axis, metres.
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
const E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// The geographic origin of a scene: the WGS84 point at scene (0, 0, 0). Degrees and metres
/// (height above the ellipsoid).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct GeoFrame {
    /// Latitude of the origin, degrees north, in [−90, 90].
    pub lat_deg: f64,
    /// Longitude of the origin, degrees east, in [−180, 180].
    pub lon_deg: f64,
    /// Height of the origin (of the scene's y = 0) above the WGS84 ellipsoid, metres.
    pub height_m: f64,
}

/// Earth-centred, Earth-fixed coordinates of a geodetic point, metres.
pub fn ecef(lat_deg: f64, lon_deg: f64, h: f64) -> DVec3 {
    let (sp, cp) = lat_deg.to_radians().sin_cos();
    let (sl, cl) = lon_deg.to_radians().sin_cos();
    let n = WGS84_A / (1.0 - E2 * sp * sp).sqrt();
    DVec3::new(
        (n + h) * cp * cl,
        (n + h) * cp * sl,
        (n * (1.0 - E2) + h) * sp,
    )
}

/// Geodetic latitude, longitude (degrees) and ellipsoidal height (metres) of an ECEF point
/// (Bowring's iteration; converges to well under a millimetre in three steps near the surface).
pub fn geodetic(p: DVec3) -> (f64, f64, f64) {
    let lon = p.y.atan2(p.x);
    let r = p.x.hypot(p.y);
    let mut lat = p.z.atan2(r * (1.0 - E2));
    let mut h = 0.0;
    for _ in 0..5 {
        let s = lat.sin();
        let n = WGS84_A / (1.0 - E2 * s * s).sqrt();
        h = if lat.cos().abs() > 1e-9 {
            r / lat.cos() - n
        } else {
            p.z.abs() - n * (1.0 - E2)
        };
        lat = p.z.atan2(r * (1.0 - E2 * n / (n + h)));
    }
    (lat.to_degrees(), lon.to_degrees(), h)
}

impl GeoFrame {
    /// A frame at a latitude and longitude (degrees) and ellipsoidal height (metres); an error
    /// names the value out of range.
    pub fn new(lat_deg: f64, lon_deg: f64, height_m: f64) -> Result<GeoFrame, SceneError> {
        if !(lat_deg.is_finite() && (-90.0..=90.0).contains(&lat_deg)) {
            return Err(SceneError::Invalid(format!(
                "latitude {lat_deg}° is not in [-90, 90]"
            )));
        }
        if !(lon_deg.is_finite() && (-180.0..=180.0).contains(&lon_deg)) {
            return Err(SceneError::Invalid(format!(
                "longitude {lon_deg}° is not in [-180, 180]"
            )));
        }
        if !(height_m.is_finite() && height_m.abs() <= 100_000.0) {
            return Err(SceneError::Invalid(format!(
                "origin height {height_m} m is not within ±100 km of the ellipsoid"
            )));
        }
        Ok(GeoFrame {
            lat_deg,
            lon_deg,
            height_m,
        })
    }

    /// Rows of the ECEF → east-north-up rotation at the origin.
    fn axes(&self) -> [DVec3; 3] {
        let (sp, cp) = self.lat_deg.to_radians().sin_cos();
        let (sl, cl) = self.lon_deg.to_radians().sin_cos();
        [
            DVec3::new(-sl, cl, 0.0),
            DVec3::new(-sp * cl, -sp * sl, cp),
            DVec3::new(cp * cl, cp * sl, sp),
        ]
    }

    /// East, north and up of a geodetic point on the tangent plane at the origin, metres.
    pub fn enu(&self, lat_deg: f64, lon_deg: f64, h: f64) -> DVec3 {
        let d = ecef(lat_deg, lon_deg, h) - ecef(self.lat_deg, self.lon_deg, self.height_m);
        let [e, n, u] = self.axes();
        DVec3::new(e.dot(d), n.dot(d), u.dot(d))
    }

    /// Scene coordinates (x east, y up, z south; metres) of a geodetic point: x and −z its
    /// east and north on the tangent plane at the origin height, y its ellipsoidal height minus
    /// the origin's.
    pub fn to_scene(&self, lat_deg: f64, lon_deg: f64, h: f64) -> DVec3 {
        let p = self.enu(lat_deg, lon_deg, self.height_m);
        DVec3::new(p.x, h - self.height_m, -p.y)
    }

    /// The inverse of [`GeoFrame::to_scene`]: latitude, longitude (degrees) and ellipsoidal
    /// height (metres) of a scene point.
    pub fn to_geo(&self, p: DVec3) -> (f64, f64, f64) {
        let [e, n, u] = self.axes();
        let o = ecef(self.lat_deg, self.lon_deg, self.height_m);
        // The point at the origin height straight "below" (x, −z) on the tangent plane: walk
        // along the plane's normal until the ellipsoidal height is the origin's.
        let mut up = 0.0;
        let (mut lat, mut lon) = (self.lat_deg, self.lon_deg);
        for _ in 0..6 {
            let q = o + e * p.x + n * (-p.z) + u * up;
            let (la, lo, h) = geodetic(q);
            (lat, lon) = (la, lo);
            let err = h - self.height_m;
            up -= err;
            if err.abs() < 1e-7 {
                break;
            }
        }
        (lat, lon, self.height_m + p.y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance along the ellipsoid surface between nearby points, by a chord in ECEF:
    /// independent of the tangent-plane code.
    fn chord(a: (f64, f64), b: (f64, f64)) -> f64 {
        (ecef(a.0, a.1, 0.0) - ecef(b.0, b.1, 0.0)).length()
    }

    #[test]
    fn geodetic_inverts_ecef_to_a_tenth_of_a_millimetre() {
        let mut worst: f64 = 0.0;
        for i in 0..2000 {
            let lat = -89.0 + (i as f64 * 0.0891) % 178.0;
            let lon = -179.0 + (i as f64 * 7.31) % 358.0;
            let h = (i % 17) as f64 * 300.0 - 500.0;
            let (la, lo, hh) = geodetic(ecef(lat, lon, h));
            let back = ecef(la, lo, hh);
            worst = worst.max((back - ecef(lat, lon, h)).length());
        }
        assert!(worst < 1e-4, "worst {worst} m");
    }

    #[test]
    fn scene_round_trip_is_within_a_millimetre_over_five_kilometres_at_many_latitudes() {
        let mut worst: f64 = 0.0;
        let mut n = 0;
        for lat0 in [-70.0, -33.9, 0.0, 35.7, 51.5, 60.17, 78.2] {
            let f = GeoFrame::new(lat0, 24.94, 12.0).unwrap();
            for k in 0..400 {
                let a = k as f64 * 2.399_963; // the golden angle: no direction repeats
                let r = 5000.0 * ((k % 20) as f64 / 19.0);
                let p = DVec3::new(r * a.cos(), (k % 7) as f64 * 10.0, r * a.sin());
                let (lat, lon, h) = f.to_geo(p);
                let q = f.to_scene(lat, lon, h);
                worst = worst.max((q - p).length());
                n += 1;
            }
        }
        assert!(n == 2800 && worst < 1e-3, "worst {worst} m over {n} points");
    }

    #[test]
    fn scene_distances_match_the_ellipsoid_within_a_centimetre_at_five_kilometres() {
        // 0.045° of latitude ≈ 5 km; at 60° N the flat projection the importer used before was
        // off by metres here.
        for lat0 in [0.0, 45.0, 60.0] {
            let f = GeoFrame::new(lat0, 10.0, 0.0).unwrap();
            for (dlat, dlon) in [(0.045, 0.0), (0.0, 0.09), (0.03, 0.06), (-0.04, -0.05)] {
                let (lat, lon) = (lat0 + dlat, 10.0 + dlon);
                let p = f.to_scene(lat, lon, 0.0);
                let flat = p.x.hypot(p.z);
                let truth = chord((lat0, 10.0), (lat, lon));
                // The chord and the tangent-plane distance differ only by the curvature of a
                // 5 km arc (≈ d³/R² ≈ 3 mm).
                assert!(
                    (flat - truth).abs() < 0.01,
                    "{lat0}° +({dlat}, {dlon}): plane {flat} m, chord {truth} m"
                );
                assert!(p.x * dlon >= 0.0 && -p.z * dlat >= 0.0, "x east, z south");
            }
        }
    }

    #[test]
    fn out_of_range_origins_are_errors() {
        assert!(GeoFrame::new(90.5, 0.0, 0.0).is_err());
        assert!(GeoFrame::new(0.0, 181.0, 0.0).is_err());
        assert!(GeoFrame::new(f64::NAN, 0.0, 0.0).is_err());
        assert!(GeoFrame::new(0.0, 0.0, f64::INFINITY).is_err());
        assert!(GeoFrame::new(-90.0, 180.0, -50.0).is_ok());
    }
}
