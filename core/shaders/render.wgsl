// Stage render: particles as depth-correct sphere impostors (a camera-facing quad per particle,
// ray-sphere intersection per pixel), every collider sphere the same way, and the box outline.
// Rust: core/src/render.rs. CPU twin: none (tests/render.rs checks pixels against projections).

@group(0) @binding(0) var<uniform> ru: RenderUniforms;
@group(0) @binding(1) var<storage, read> rpos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> rvel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> rspheres: array<Collider>;

struct SphereOut {
    @builtin(position) clip: vec4<f32>,
    // World position of this corner of the quad.
    @location(0) world: vec3<f32>,
    @location(1) @interpolate(flat) center: vec3<f32>,
    @location(2) @interpolate(flat) radius: f32,
    @location(3) @interpolate(flat) color: vec3<f32>,
}

fn quad_corner(vi: u32) -> vec2<f32> {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0));
    return corners[vi];
}

fn sphere_vertex(center: vec3<f32>, radius: f32, color: vec3<f32>, vi: u32) -> SphereOut {
    // A quad facing the camera, a little larger than the sphere so perspective cannot cut it.
    let c = quad_corner(vi) * radius * 1.5;
    let world = center + ru.camera_right * c.x + ru.camera_up * c.y;
    var o: SphereOut;
    o.clip = ru.view_proj * vec4<f32>(world, 1.0);
    o.world = world;
    o.center = center;
    o.radius = radius;
    o.color = color;
    return o;
}

@vertex
fn vs_particle(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> SphereOut {
    let p = rpos[ii].xyz;
    var color = vec3<f32>(0.85, 0.55, 0.2);
    if (ru.color_mode == 1u && ru.max_speed > 0.0) {
        color = speed_color(length(rvel[ii].xyz) / ru.max_speed) / 255.0;
    }
    return sphere_vertex(p, ru.radius, color, vi);
}

// One instance per collider sphere (radius 0: a quad of no size, nothing drawn).
@vertex
fn vs_collider(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> SphereOut {
    let s = rspheres[ii];
    return sphere_vertex(s.center, s.radius, vec3<f32>(0.7, 0.7, 0.75), vi);
}

struct FragOut {
    @location(0) color: vec4<f32>,
    // The surface's z in the camera's optical frame (along the view), m: the depth image.
    @location(1) range: f32,
    @builtin(frag_depth) depth: f32,
}

// The camera's view direction (unit): up x right, for the orthonormal axes the Rust side gives.
fn camera_forward() -> vec3<f32> {
    return cross(ru.camera_up, ru.camera_right);
}

@fragment
fn fs_sphere(in: SphereOut) -> FragOut {
    // Ray from the camera through this pixel's point on the quad, against the sphere.
    let d = normalize(in.world - ru.camera_pos);
    let oc = ru.camera_pos - in.center;
    let b = dot(oc, d);
    let disc = b * b - (dot(oc, oc) - in.radius * in.radius);
    if (disc < 0.0) {
        discard;
    }
    let t = -b - sqrt(disc);
    let hit = ru.camera_pos + t * d;
    let n = normalize(hit - in.center);
    let diffuse = max(dot(n, ru.light_dir), 0.0);
    let h = normalize(ru.light_dir - d);
    let spec = pow(max(dot(n, h), 0.0), 40.0) * 0.35;
    var o: FragOut;
    o.color = vec4<f32>(in.color * (0.25 + 0.75 * diffuse) + vec3<f32>(spec), 1.0);
    o.range = dot(hit - ru.camera_pos, camera_forward());
    let clip = ru.view_proj * vec4<f32>(hit, 1.0);
    o.depth = clip.z / clip.w;
    return o;
}

struct LineOut {
    @builtin(position) clip: vec4<f32>,
}

@vertex
fn vs_box(@builtin(vertex_index) vi: u32) -> LineOut {
    // 12 edges, 2 vertices each; corner k has bit 0 = x, bit 1 = y, bit 2 = z.
    var ends = array<u32, 24>(0u, 1u, 2u, 3u, 4u, 5u, 6u, 7u, 0u, 2u, 1u, 3u, 4u, 6u, 5u, 7u,
                              0u, 4u, 1u, 5u, 2u, 6u, 3u, 7u);
    let k = ends[vi];
    let p = select(ru.box_min, ru.box_max, vec3<bool>((k & 1u) != 0u, (k & 2u) != 0u, (k & 4u) != 0u));
    var o: LineOut;
    o.clip = ru.view_proj * vec4<f32>(p, 1.0);
    return o;
}

@fragment
fn fs_line() -> @location(0) vec4<f32> {
    return vec4<f32>(0.8, 0.8, 0.8, 1.0);
}

struct FaceOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
}

// The box's six faces, two triangles each, drawn only where the camera is on the inside of a
// face's plane (the floor from above, the far walls from outside the box): they are what a
// camera sees behind the particles, and never hide one inside the box.
@vertex
fn vs_faces(@builtin(vertex_index) vi: u32) -> FaceOut {
    let face = vi / 6u;
    let axis = face / 2u;
    let high = (face % 2u) == 1u;
    var quad = array<vec2<f32>, 6>(vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 0.0), vec2<f32>(1.0, 1.0),
                                   vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 1.0), vec2<f32>(0.0, 1.0));
    let uv = quad[vi % 6u];
    var t = vec3<f32>(0.0);
    t[(axis + 1u) % 3u] = uv.x;
    t[(axis + 2u) % 3u] = uv.y;
    t[axis] = select(0.0, 1.0, high);
    let p = mix(ru.box_min, ru.box_max, t);
    let inside = select(ru.camera_pos[axis] > ru.box_min[axis], ru.camera_pos[axis] < ru.box_max[axis], high);
    var o: FaceOut;
    // A face seen from outside collapses to a point: no fragment.
    o.clip = select(vec4<f32>(0.0, 0.0, 2.0, 1.0), ru.view_proj * vec4<f32>(p, 1.0), inside);
    o.world = p;
    return o;
}

struct FaceFrag {
    @location(0) color: vec4<f32>,
    @location(1) range: f32,
}

@fragment
fn fs_face(in: FaceOut) -> FaceFrag {
    var o: FaceFrag;
    o.color = vec4<f32>(0.11, 0.12, 0.14, 1.0);
    o.range = dot(in.world - ru.camera_pos, camera_forward());
    return o;
}
