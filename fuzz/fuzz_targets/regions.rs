//! Scenes stored by region (format version 3) on arbitrary bytes: the index reader, the merge
//! and the streaming reader give an error or a result, never a panic; a whole file merges into
//! itself; a scene that loads, split into parts and merged, gives back the same bytes, and the
//! streaming reader reads each of its regions.
#![no_main]
use dragonpath::scene::Scene;
use dragonpath::scene::format::{RegionFile, merge_parts, read_index};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let index = read_index(data);
    let mut streamed = 0usize;
    let mut streamed_all = false;
    if let Ok(mut f) = RegionFile::from_bytes(data.to_vec()) {
        let n = f.index().entries.len();
        streamed = (0..n).filter(|&i| f.read_region(i).is_ok()).count();
        streamed_all = streamed == n;
    }
    if let Ok(merged) = merge_parts(&[data]) {
        // Only a whole file (part 1 of 1) merges alone, and it is already canonical.
        assert_eq!(merged, data, "a whole file merges into itself");
    }
    if let Ok(scene) = Scene::from_bytes(data)
        && let Some(level) = scene.region_level()
    {
        assert!(matches!(index, Ok(Some(_))));
        assert!(streamed_all && streamed > 0, "what loads whole streams region by region");
        for parts in [2u32, 3] {
            let files: Vec<Vec<u8>> = (0..parts).map(|k| scene.part_bytes(level, k, parts)).collect();
            let refs: Vec<&[u8]> = files.iter().rev().map(|f| f.as_slice()).collect();
            assert_eq!(merge_parts(&refs).expect("parts merge"), data, "{parts} parts merge back");
        }
    }
});
