//! The Rust mirrors of GPU structs match naga's layout of `shaders/common.wgsl`.

use std::mem::{offset_of, size_of};

use particle_sim_core::gpu::shaders::COMMON;
use particle_sim_core::layout::{Collider, EntityBody, EntityLaw, Link, PackUniforms, RenderUniforms, SimUniforms, StatsPartial, Wrench};

fn rust_offset(member: &str) -> usize {
    match member {
        "gravity" => offset_of!(SimUniforms, gravity),
        "dt" => offset_of!(SimUniforms, dt),
        "world_min" => offset_of!(SimUniforms, world_min),
        "particle_radius" => offset_of!(SimUniforms, particle_radius),
        "world_max" => offset_of!(SimUniforms, world_max),
        "drag_factor" => offset_of!(SimUniforms, drag_factor),
        "broad_min" => offset_of!(SimUniforms, broad_min),
        "broad_inv_cell" => offset_of!(SimUniforms, broad_inv_cell),
        "broad_size" => offset_of!(SimUniforms, broad_size),
        "wall_restitution" => offset_of!(SimUniforms, wall_restitution),
        "grid_size" => offset_of!(SimUniforms, grid_size),
        "num_particles" => offset_of!(SimUniforms, num_particles),
        "num_cells" => offset_of!(SimUniforms, num_cells),
        "stiffness" => offset_of!(SimUniforms, stiffness),
        "damping" => offset_of!(SimUniforms, damping),
        "shear" => offset_of!(SimUniforms, shear),
        "attraction" => offset_of!(SimUniforms, attraction),
        "inv_cell_size" => offset_of!(SimUniforms, inv_cell_size),
        "max_per_cell" => offset_of!(SimUniforms, max_per_cell),
        "num_spheres" => offset_of!(SimUniforms, num_spheres),
        "num_links" => offset_of!(SimUniforms, num_links),
        "particle_mass" => offset_of!(SimUniforms, particle_mass),
        "_pad0" => offset_of!(SimUniforms, _pad0),
        "_pad1" => offset_of!(SimUniforms, _pad1),
        "contact_model" => offset_of!(SimUniforms, contact_model),
        "friction" => offset_of!(SimUniforms, friction),
        "wall_friction" => offset_of!(SimUniforms, wall_friction),
        "rolling_friction" => offset_of!(SimUniforms, rolling_friction),
        "normal_stiffness" => offset_of!(SimUniforms, normal_stiffness),
        "tangential_ratio" => offset_of!(SimUniforms, tangential_ratio),
        "damping_coef" => offset_of!(SimUniforms, damping_coef),
        "particle_density" => offset_of!(SimUniforms, particle_density),
        other => panic!("WGSL member '{other}' of SimUniforms has no Rust mirror"),
    }
}

/// naga's layout of struct `name` in common.wgsl: (size, (member, offset) in order).
fn wgsl_struct(name: &str) -> (usize, Vec<(String, usize)>) {
    let module = naga::front::wgsl::parse_str(COMMON).expect("common.wgsl parses");
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).expect("layout");
    let (handle, ty) =
        module.types.iter().find(|(_, t)| t.name.as_deref() == Some(name)).unwrap_or_else(|| panic!("{name} in common.wgsl"));
    let naga::TypeInner::Struct { members, span } = &ty.inner else { panic!("{name} is not a struct") };
    assert_eq!(layouter[handle].size, *span, "{name}: layouter and struct span agree");
    (*span as usize, members.iter().map(|m| (m.name.clone().unwrap(), m.offset as usize)).collect())
}

#[test]
fn sim_uniforms_match_naga_layout() {
    let (size, members) = wgsl_struct("SimUniforms");
    assert_eq!(size, size_of::<SimUniforms>(), "struct size");
    // Every Rust field is a WGSL member (all 4-byte scalars or vec3s), so the sizes agree only
    // if the counts do.
    assert_eq!(members.len(), 32);
    for (name, offset) in members {
        assert_eq!(offset, rust_offset(&name), "offset of {name}");
    }
    assert_eq!(size_of::<SimUniforms>() % 16, 0, "uniform structs are 16-byte multiples");
}

#[test]
fn render_uniforms_match_naga_layout() {
    let (size, members) = wgsl_struct("RenderUniforms");
    assert_eq!(size, size_of::<RenderUniforms>());
    let rust = |m: &str| match m {
        "view_proj" => offset_of!(RenderUniforms, view_proj),
        "camera_right" => offset_of!(RenderUniforms, camera_right),
        "radius" => offset_of!(RenderUniforms, radius),
        "camera_up" => offset_of!(RenderUniforms, camera_up),
        "max_speed" => offset_of!(RenderUniforms, max_speed),
        "camera_pos" => offset_of!(RenderUniforms, camera_pos),
        "num_particles" => offset_of!(RenderUniforms, num_particles),
        "light_dir" => offset_of!(RenderUniforms, light_dir),
        "color_mode" => offset_of!(RenderUniforms, color_mode),
        "box_min" => offset_of!(RenderUniforms, box_min),
        "num_spheres" => offset_of!(RenderUniforms, num_spheres),
        "box_max" => offset_of!(RenderUniforms, box_max),
        "_pad1" => offset_of!(RenderUniforms, _pad1),
        other => panic!("WGSL member '{other}' of RenderUniforms has no Rust mirror"),
    };
    assert_eq!(members.len(), 13);
    for (name, offset) in members {
        assert_eq!(offset, rust(&name), "offset of {name}");
    }
}

#[test]
fn colliders_links_wrenches_pack_uniforms_and_stats_partials_match_naga_layout() {
    check_struct("Collider", size_of::<Collider>(), &|m| match m {
        "center" => Some(offset_of!(Collider, center)),
        "radius" => Some(offset_of!(Collider, radius)),
        "velocity" => Some(offset_of!(Collider, velocity)),
        "link" => Some(offset_of!(Collider, link)),
        "spin" => Some(offset_of!(Collider, spin)),
        "_pad0" => Some(offset_of!(Collider, _pad0)),
        _ => None,
    });
    check_struct("Link", size_of::<Link>(), &|m| match m {
        "origin" => Some(offset_of!(Link, origin)),
        "first" => Some(offset_of!(Link, first)),
        "rotation" => Some(offset_of!(Link, rotation)),
        "count" => Some(offset_of!(Link, count)),
        "_pad0" => Some(offset_of!(Link, _pad0)),
        "_pad1" => Some(offset_of!(Link, _pad1)),
        "_pad2" => Some(offset_of!(Link, _pad2)),
        _ => None,
    });
    check_struct("PackUniforms", size_of::<PackUniforms>(), &|m| match m {
        "n" => Some(offset_of!(PackUniforms, n)),
        "words" => Some(offset_of!(PackUniforms, words)),
        "fields" => Some(offset_of!(PackUniforms, fields)),
        "subset" => Some(offset_of!(PackUniforms, subset)),
        "radius" => Some(offset_of!(PackUniforms, radius)),
        "spins" => Some(offset_of!(PackUniforms, spins)),
        "_pad0" => Some(offset_of!(PackUniforms, _pad0)),
        "_pad1" => Some(offset_of!(PackUniforms, _pad1)),
        _ => None,
    });
    check_struct("Wrench", size_of::<Wrench>(), &|m| match m {
        "force" => Some(offset_of!(Wrench, force)),
        "_pad0" => Some(offset_of!(Wrench, _pad0)),
        "torque" => Some(offset_of!(Wrench, torque)),
        "_pad1" => Some(offset_of!(Wrench, _pad1)),
        _ => None,
    });
    check_struct("StatsPartial", size_of::<StatsPartial>(), &|m| match m {
        "sum" => Some(offset_of!(StatsPartial, sum)),
        "lo" => Some(offset_of!(StatsPartial, lo)),
        "hi" => Some(offset_of!(StatsPartial, hi)),
        _ => None,
    });
}

#[test]
fn entity_bodies_and_laws_match_naga_layout() {
    check_struct("EntityBody", size_of::<EntityBody>(), &|m| {
        Some(match m {
            "position" => offset_of!(EntityBody, position),
            "mass" => offset_of!(EntityBody, mass),
            "orientation" => offset_of!(EntityBody, orientation),
            "velocity" => offset_of!(EntityBody, velocity),
            "motion" => offset_of!(EntityBody, motion),
            "spin" => offset_of!(EntityBody, spin),
            "link" => offset_of!(EntityBody, link),
            "com" => offset_of!(EntityBody, com),
            "first" => offset_of!(EntityBody, first),
            "inertia_x" => offset_of!(EntityBody, inertia_x),
            "count" => offset_of!(EntityBody, count),
            "inertia_y" => offset_of!(EntityBody, inertia_y),
            "reach" => offset_of!(EntityBody, reach),
            "inertia_z" => offset_of!(EntityBody, inertia_z),
            "_pad1" => offset_of!(EntityBody, _pad1),
            "accel" => offset_of!(EntityBody, accel),
            "_pad2" => offset_of!(EntityBody, _pad2),
            "angular_accel" => offset_of!(EntityBody, angular_accel),
            "_pad3" => offset_of!(EntityBody, _pad3),
            _ => return None,
        })
    });
    check_struct("EntityLaw", size_of::<EntityLaw>(), &|m| {
        Some(match m {
            "walls" => offset_of!(EntityLaw, walls),
            "pairs" => offset_of!(EntityLaw, pairs),
            "count" => offset_of!(EntityLaw, count),
            "_pad0" => offset_of!(EntityLaw, _pad0),
            "_pad1" => offset_of!(EntityLaw, _pad1),
            "_pad2" => offset_of!(EntityLaw, _pad2),
            _ => return None,
        })
    });
}

/// Struct `name` of common.wgsl is `size` bytes with each member at the offset `rust` gives.
fn check_struct(name: &str, size: usize, rust: &dyn Fn(&str) -> Option<usize>) {
    let (wgsl_size, members) = wgsl_struct(name);
    assert_eq!(wgsl_size, size, "{name} size");
    for (m, offset) in members {
        assert_eq!(Some(offset), rust(&m), "{name}.{m}");
    }
}
