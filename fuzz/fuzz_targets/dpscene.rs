//! The .dpscene loader on arbitrary bytes: an error or a scene, never a panic; a scene that
//! loads must save back to the same bytes.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(scene) = dragonpath::scene::Scene::from_bytes(data) {
        assert_eq!(
            scene.to_bytes(),
            data,
            "a loaded scene re-saves bit-exactly"
        );
        let o = scene.octree();
        // Queries on whatever loaded stay in bounds.
        let (lo, hi) = o.root_bounds();
        let _ = o.locate((lo + hi) * 0.5);
        for i in 0..o.leaf_count().min(64) as u32 {
            let _ = o.neighbours(i);
        }
        let _ = scene.segment_occluded_voxel(lo, hi);
    }
});
