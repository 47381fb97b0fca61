//! The OSM importer's plane geometry (box clipping, closing rings the extract cut, the sea from
//! coastlines), the geo frame's round trip, and the elevation-grid readers, on arbitrary bytes.
#![no_main]
use dragonpath::bake::import::osm::geom::{self, Rect};
use dragonpath::scene::GeoFrame;
use glam::{DVec3, Vec2};
use libfuzzer_sys::fuzz_target;

const R: Rect = Rect {
    min: Vec2::new(-100.0, -50.0),
    max: Vec2::new(100.0, 50.0),
};

fn inside(p: Vec2) -> bool {
    p.is_finite() && p.cmpge(R.min - 1e-2).all() && p.cmple(R.max + 1e-2).all()
}

fuzz_target!(|data: &[u8]| {
    // Elevation grids: an error or a grid, never a panic or an allocation the bytes do not back.
    if let Ok(d) = dragonpath::bake::import::dem::Dem::from_geotiff(data, "fuzz") {
        assert!(d.heights.iter().all(|h| h.is_finite()));
    }
    if let Ok(d) =
        std::str::from_utf8(data).map(|t| dragonpath::bake::import::dem::Dem::parse(t, "fuzz"))
    {
        if let Ok(d) = d {
            assert!(d.heights.len() == d.cols * d.rows && d.height(0.0, 0.0).is_finite());
        }
    }
    if data.len() < 24 {
        return;
    }
    // The geo frame: a round trip of a point within 20 km comes back within a millimetre.
    let f = |i: usize| f64::from(i16::from_le_bytes([data[i], data[i + 1]]));
    if let Ok(frame) = GeoFrame::new(f(0) / 400.0, f(2) / 190.0, f(4) / 10.0) {
        let p = DVec3::new(f(6) * 0.6, f(8) / 30.0, f(10) * 0.6);
        let (lat, lon, h) = frame.to_geo(p);
        let q = frame.to_scene(lat, lon, h);
        // Near the poles east-north-up degenerates; elsewhere the round trip is exact.
        if frame.lat_deg.abs() < 85.0 {
            assert!((q - p).length() < 1e-3, "{frame:?} {p} → {q}");
        }
    }
    // Points: pairs of i16 scaled into (and a little beyond) the box; a zero pair splits runs.
    let pts: Vec<Option<Vec2>> = data[12..]
        .chunks_exact(4)
        .map(|c| {
            let x = i16::from_le_bytes([c[0], c[1]]);
            let y = i16::from_le_bytes([c[2], c[3]]);
            (x != 0 || y != 0).then(|| Vec2::new(x as f32 / 250.0, y as f32 / 500.0))
        })
        .collect();
    let runs: Vec<Vec<Vec2>> = pts
        .split(|p| p.is_none())
        .map(|r| r.iter().flatten().copied().collect::<Vec<_>>())
        .filter(|r| !r.is_empty())
        .collect();
    let all: Vec<Vec2> = runs.iter().flatten().copied().collect();
    if all.len() >= 3 {
        let c = geom::clip_ring(&all, &R);
        assert!(
            c.iter().all(|p| inside(*p)),
            "clip_ring left the box: {c:?}"
        );
        // A ring that winds round twice may clip to twice the box's area: only finite.
        assert!(geom::area(&c).is_finite());
    }
    for piece in geom::clip_line(&all, &R) {
        assert!(piece.len() >= 2 && piece.iter().all(|p| inside(*p)));
    }
    // Runs kept inside the box, as the extract keeps them.
    let kept: Vec<Vec<Vec2>> = runs
        .iter()
        .map(|r| r.iter().map(|p| p.clamp(R.min, R.max)).collect())
        .collect();
    if !kept.is_empty() {
        let ring = geom::close_cut_ring(&kept, &R);
        assert!(
            ring.iter().all(|p| inside(*p)),
            "close_cut_ring left the box"
        );
    }
    let (closed, open): (Vec<Vec<Vec2>>, Vec<Vec<Vec2>>) = kept
        .into_iter()
        .partition(|r| r.len() >= 3 && r.len() % 2 == 1);
    for w in geom::sea_polygons(&open, &closed, &R) {
        assert!(w.outer.iter().all(|p| inside(*p)), "sea outside the box");
        assert!(w.area().is_finite());
    }
});
