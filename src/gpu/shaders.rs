/*!
Shader sources. Each stage's WGSL is `common.wgsl` followed by the stage file, both compiled in
with `include_str!` so the binary needs no files at run time.
*/

/// `shaders/common.wgsl`: structs and helpers of every stage.
pub const COMMON: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/common.wgsl"));

/// The stage files, by stem (the Rust wrapper in `src/stages/` has the same stem).
pub const STAGES: &[(&str, &str)] = &[
    ("hash", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/hash.wgsl"))),
    ("scan", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/scan.wgsl"))),
    ("reorder", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/reorder.wgsl"))),
    ("collide", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/collide.wgsl"))),
];

/// Helper files that a stage's wrapper puts before the stage file, as (helper, stage, source): the
/// scan's workgroup-wide step without and with subgroup operations (the wrapper picks one).
pub const HELPERS: &[(&str, &str, &str)] = &[
    ("scan_portable", "scan", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/scan_portable.wgsl"))),
    ("scan_subgroup", "scan", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/scan_subgroup.wgsl"))),
];

/// The render shader (its Rust side is `src/render.rs`).
pub const RENDER: (&str, &str) = ("render", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/render.wgsl")));

fn file(stem: &str) -> &'static str {
    let helpers = HELPERS.iter().map(|(h, _, b)| (*h, *b));
    STAGES
        .iter()
        .copied()
        .chain(helpers)
        .chain(std::iter::once(RENDER))
        .find(|(s, _)| *s == stem)
        .map(|(_, b)| b)
        .unwrap_or_else(|| panic!("no shader file '{stem}'"))
}

/// Full source of a stage with `helper` between the prelude and the stage file. (naga 30 takes
/// subgroup operations without `enable subgroups;`, which it refuses, and checks them against
/// the device's features.)
pub fn source_with(stem: &str, helper: Option<&str>) -> String {
    let helper = helper.map(file).unwrap_or("");
    format!("{COMMON}\n{helper}\n{}", file(stem))
}

/// Compiles a stage into a module.
pub fn module(device: &wgpu::Device, stem: &str) -> wgpu::ShaderModule {
    module_with(device, stem, None)
}

/// Compiles [`source_with`] into a module.
pub fn module_with(device: &wgpu::Device, stem: &str, helper: Option<&str>) -> wgpu::ShaderModule {
    let source = source_with(stem, helper);
    device.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some(stem), source: wgpu::ShaderSource::Wgsl(source.into()) })
}
