/*!
Shader sources. Each stage's WGSL is `common.wgsl` followed by the stage file, both compiled in
with `include_str!` so the binary needs no files at run time.
*/

/// `shaders/common.wgsl`: structs and helpers of every stage.
pub const COMMON: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/common.wgsl"));

/// `shaders/entities.wgsl`: a stage, and a part of the scan's ([`PARTS`]).
const ENTITIES: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/entities.wgsl"));

/// The stage files, by stem (the Rust wrapper in `core/src/stages/` has the same stem).
pub const STAGES: &[(&str, &str)] = &[
    ("hash", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/hash.wgsl"))),
    ("scan", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/scan.wgsl"))),
    ("reorder", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/reorder.wgsl"))),
    ("collide", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/collide.wgsl"))),
    ("granular", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/granular.wgsl"))),
    ("wrench", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/wrench.wgsl"))),
    ("pack", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/pack.wgsl"))),
    ("stats", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/stats.wgsl"))),
    ("entities", ENTITIES),
];

/// The render shader (its Rust side is `core/src/render.rs`).
pub const RENDER: (&str, &str) = ("render", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/render.wgsl")));

/// What a stage's source has after its own file: the entities' step (the scan runs the step
/// before's in one more workgroup).
pub const PARTS: [(&str, &str); 1] = [("scan", ENTITIES)];

/// Full source of a stage: common prelude + stage file + its [`PARTS`].
pub fn source(stem: &str) -> String {
    let body = STAGES
        .iter()
        .chain(std::iter::once(&RENDER))
        .find(|(s, _)| *s == stem)
        .map(|(_, b)| *b)
        .unwrap_or_else(|| panic!("no shader stage '{stem}'"));
    let parts: String = PARTS.iter().filter(|(s, _)| *s == stem).map(|(_, p)| format!("\n{p}")).collect();
    format!("{COMMON}\n{body}{parts}")
}

/// Compiles a stage into a module. With `loop_bounds` false, naga's translation leaves out the
/// 64-bit iteration counter it otherwise adds to every loop (wgpu's guard against infinite loops
/// in untrusted shaders) and the zero-divisor guard of integer division; buffer bounds checks
/// stay. Sound for these shaders: every loop runs over a finite range (a particle range, a
/// workgroup, a fixed count), and every integer divisor is a nonzero constant.
pub fn module(device: &wgpu::Device, stem: &str, loop_bounds: bool) -> wgpu::ShaderModule {
    let desc = wgpu::ShaderModuleDescriptor { label: Some(stem), source: wgpu::ShaderSource::Wgsl(source(stem).into()) };
    if loop_bounds {
        return device.create_shader_module(desc);
    }
    let mut checks = wgpu::ShaderRuntimeChecks::checked();
    checks.force_loop_bounding = false;
    checks.int_div_checks = false;
    // SAFETY: the shaders are this crate's own, compiled in; see above for why neither guard can
    // trigger in them.
    unsafe { device.create_shader_module_trusted(desc, checks) }
}
