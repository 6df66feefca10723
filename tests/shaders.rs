//! Every shader parses and validates with naga, no GPU needed (a stage with helper files once
//! with each; the subgroup helper with naga's subgroup capability); every file in shaders/ is used.

use particle_sim::gpu::shaders::{source_with, HELPERS, RENDER, STAGES};

#[test]
fn every_stage_parses_and_validates() {
    for (stem, _) in STAGES.iter().chain(std::iter::once(&RENDER)) {
        let helpers: Vec<Option<&str>> = HELPERS.iter().filter(|(_, s, _)| s == stem).map(|(h, _, _)| Some(*h)).collect();
        for helper in if helpers.is_empty() { vec![None] } else { helpers } {
            let name = format!("{stem}.wgsl with {helper:?}");
            let src = source_with(stem, helper);
            let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
            let subgroups = helper.is_some_and(|h| h.ends_with("subgroup"));
            let caps = if subgroups { naga::valid::Capabilities::SUBGROUP } else { naga::valid::Capabilities::default() };
            let mut v = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), caps);
            if subgroups {
                v.subgroup_stages(naga::valid::ShaderStages::COMPUTE).subgroup_operations(naga::valid::SubgroupOperationSet::all());
            }
            v.validate(&module).unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
            assert!(!module.entry_points.is_empty(), "{name} has no entry point");
        }
    }
}

#[test]
fn every_shader_file_is_a_stage() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
        if path.extension().is_some_and(|e| e == "wgsl") && stem != "common" && stem != RENDER.0 {
            // A helper file belongs to a stage and is named after it.
            let stage = match HELPERS.iter().find(|(h, _, _)| *h == stem) {
                Some((_, s, _)) => {
                    assert!(stem.starts_with(&format!("{s}_")), "helper {stem}.wgsl is not named after its stage {s}");
                    s.to_string()
                }
                None => stem,
            };
            assert!(STAGES.iter().any(|(s, _)| *s == stage), "{stage}.wgsl is not in STAGES");
            assert!(
                std::path::Path::new(&format!("{}/src/stages/{stage}.rs", env!("CARGO_MANIFEST_DIR"))).exists(),
                "no src/stages/{stage}.rs"
            );
            assert!(std::path::Path::new(&format!("{}/src/cpu/{stage}.rs", env!("CARGO_MANIFEST_DIR"))).exists(), "no src/cpu/{stage}.rs");
        }
    }
}
