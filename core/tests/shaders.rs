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
            // The entities' step is the model's own rule (`entities::dynamics`), which the CPU
            // reference runs on the host.
            let twin = if stem == "entities" { "entities/dynamics".to_string() } else { format!("cpu/{stem}") };
            assert!(std::path::Path::new(&format!("{}/src/{twin}.rs", env!("CARGO_MANIFEST_DIR"))).exists(), "no src/{twin}.rs");
        }
    }
}

/// Each stage's binding tables against its shader: every binding an entry point uses is in the
/// table it is bound with, under the same number, name and kind (uniform, storage read or
/// read-write), and every slot of a table is used by one of its entry points.
#[test]
fn every_stage_binds_what_its_shader_declares_and_uses() {
    use particle_sim_core::gpu::resources::Bind;
    use particle_sim_core::stages::SHADER_TABLES;
    use std::collections::BTreeSet;
    for (stem, tables) in SHADER_TABLES {
        let src = source(stem);
        let module = naga::front::wgsl::parse_str(&src).unwrap();
        let info = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::default())
            .validate(&module)
            .unwrap();
        for table in *tables {
            let mut used_by_some = BTreeSet::new();
            for entry in table.entries {
                let k = module.entry_points.iter().position(|e| e.name == *entry).unwrap_or_else(|| panic!("{stem}: no entry {entry}"));
                let uses = info.get_entry_point(k);
                for (h, var) in module.global_variables.iter() {
                    let Some(b) = &var.binding else { continue };
                    if uses[h].is_empty() {
                        continue;
                    }
                    let kind = match var.space {
                        naga::AddressSpace::Uniform => Bind::Uniform,
                        naga::AddressSpace::Storage { access } if access.contains(naga::StorageAccess::STORE) => Bind::ReadWrite,
                        naga::AddressSpace::Storage { .. } => Bind::Read,
                        other => panic!("{stem}: {other:?}"),
                    };
                    let name = var.name.as_deref().unwrap_or("");
                    assert_eq!(b.group, 0, "{stem}: {name}");
                    let slot = table.slots.iter().find(|s| s.binding == b.binding);
                    let slot = slot.unwrap_or_else(|| panic!("{stem} {entry}: binding {} ({name}) is not in its table", b.binding));
                    assert_eq!((slot.name, slot.kind), (name, kind), "{stem} {entry}: binding {}", b.binding);
                    used_by_some.insert(b.binding);
                }
            }
            let slots: BTreeSet<u32> = table.slots.iter().map(|s| s.binding).collect();
            assert_eq!(slots, used_by_some, "{stem} {:?}: slots no entry point uses", table.entries);
        }
    }
    // Every compute shader has its tables.
    for (stem, _) in STAGES {
        assert!(SHADER_TABLES.iter().any(|(s, _)| s == stem), "{stem} has no binding tables");
    }
}
