//! Every shader parses and validates with naga, no GPU needed; every file in shaders/ is used.

use particle_sim_core::gpu::shaders::{source, RENDER, STAGES};

#[test]
fn every_stage_parses_and_validates() {
    for (stem, _) in STAGES.iter().chain(std::iter::once(&RENDER)) {
        let src = source(stem);
        let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{stem}.wgsl: {}", e.emit_to_string(&src)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::default())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{stem}.wgsl: {}", e.emit_to_string(&src)));
        assert!(!module.entry_points.is_empty(), "{stem} has no entry point");
    }
}

#[test]
fn every_shader_file_is_a_stage() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
        if path.extension().is_some_and(|e| e == "wgsl") && stem != "common" && stem != RENDER.0 {
            assert!(STAGES.iter().any(|(s, _)| *s == stem), "{stem}.wgsl is not in STAGES");
            assert!(
                std::path::Path::new(&format!("{}/src/stages/{stem}.rs", env!("CARGO_MANIFEST_DIR"))).exists(),
                "no src/stages/{stem}.rs"
            );
            assert!(std::path::Path::new(&format!("{}/src/cpu/{stem}.rs", env!("CARGO_MANIFEST_DIR"))).exists(), "no src/cpu/{stem}.rs");
        }
    }
}
