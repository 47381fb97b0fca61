//! The OBJ importer on arbitrary bytes.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let rules = dragonpath::bake::import::LabelRules::default();
    if let Ok(soup) = dragonpath::bake::import::obj::import_obj_bytes(data, &rules) {
        soup.validate().expect("an imported soup is valid");
    }
});
