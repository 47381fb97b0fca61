//! The OpenStreetMap PBF importer on arbitrary bytes.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok((soup, _)) = dragonpath::bake::import::osm::import_osm_bytes(data) {
        soup.validate().expect("an imported soup is valid");
    }
});
