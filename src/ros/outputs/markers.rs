/*!
`visualization_msgs/MarkerArray` on `markers`: what the node simulates besides the particles, for
RViz: the collider as a sphere (its radius, its pose at the state's stamp) and the box as a line
list, in the cloud's frame. Written when one of them changes, latched (transient local), so a
late RViz shows them too.
*/
use glam::Vec3;

use crate::layout::{Collider, MAX_COLLIDERS};
use crate::params::SimParams;
use crate::ros::wire::{ColorRgba, Header, Marker, MarkerArray, Point, Pose, Quaternion, Time, Vector3};

/// The markers of the scene `p` with the spheres `extra` in `frame` at `stamp`: namespace
/// `colliders` (id 0 the parameter's sphere, then `extra` from 1; a sphere of radius 0 is
/// deleted) and `box` (its 12 edges). The ids of up to [`MAX_COLLIDERS`] extra spheres are
/// always written, so a sphere that went away is deleted.
pub fn scene_markers(p: &SimParams, extra: &[Collider], frame: &str, stamp: Time) -> MarkerArray {
    let header = Header { stamp, frame_id: frame.to_string() };
    let identity = Quaternion { w: 1.0, ..Quaternion::default() };
    let sphere = |id: i32, center: Vec3, radius: f32, color: ColorRgba| {
        let d = 2.0 * radius as f64;
        Marker {
            header: header.clone(),
            ns: "colliders".into(),
            id,
            r#type: Marker::SPHERE,
            action: if radius > 0.0 { Marker::ADD } else { Marker::DELETE },
            pose: Pose { position: Point::from(center), orientation: identity },
            scale: Vector3 { x: d, y: d, z: d },
            color,
            ..Marker::default()
        }
    };
    let mut markers = vec![sphere(0, p.collider_center, p.collider_radius, ColorRgba { r: 0.9, g: 0.4, b: 0.1, a: 0.6 })];
    for k in 0..MAX_COLLIDERS {
        let (c, r) = extra.get(k).map_or((Vec3::ZERO, 0.0), |s| (s.center, s.radius));
        markers.push(sphere(k as i32 + 1, c, r, ColorRgba { r: 0.2, g: 0.6, b: 0.9, a: 0.6 }));
    }
    let (lo, hi) = (p.world_min, p.world_max);
    let corner =
        |i: u32| Vec3::new([lo.x, hi.x][(i & 1) as usize], [lo.y, hi.y][(i >> 1 & 1) as usize], [lo.z, hi.z][(i >> 2 & 1) as usize]);
    // Corners i and j share an edge when their indices differ in one bit.
    let mut points = Vec::with_capacity(24);
    for i in 0..8u32 {
        for bit in [1u32, 2, 4] {
            if i & bit == 0 {
                points.extend([Point::from(corner(i)), Point::from(corner(i | bit))]);
            }
        }
    }
    markers.push(Marker {
        header,
        ns: "box".into(),
        id: 0,
        r#type: Marker::LINE_LIST,
        action: Marker::ADD,
        pose: Pose { position: Point::default(), orientation: identity },
        scale: Vector3 { x: 0.005, y: 0.0, z: 0.0 },
        color: ColorRgba { r: 0.8, g: 0.8, b: 0.8, a: 1.0 },
        points,
        ..Marker::default()
    });
    MarkerArray { markers }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_collider_sphere_and_the_twelve_box_edges() {
        let p = SimParams::default();
        let robot = [Collider { center: Vec3::new(0.1, 0.2, 0.3), radius: 0.05, ..Collider::default() }];
        let m = scene_markers(&p, &robot, "world", Time::default());
        let (sphere, walls) = (&m.markers[0], m.markers.last().unwrap());
        assert_eq!(m.markers.len(), 2 + MAX_COLLIDERS);
        let link = &m.markers[1];
        assert_eq!((link.id, link.action, link.scale.x, link.pose.position), (1, Marker::ADD, 0.1f32 as f64, Point::from(robot[0].center)));
        assert!(m.markers[2..1 + MAX_COLLIDERS].iter().all(|s| s.action == Marker::DELETE));
        assert_eq!((sphere.r#type, sphere.action, sphere.header.frame_id.as_str()), (Marker::SPHERE, Marker::ADD, "world"));
        assert_eq!(sphere.scale.x, 2.0 * p.collider_radius as f64);
        assert_eq!(sphere.pose.position, Point::from(p.collider_center));
        assert_eq!(walls.points.len(), 24);
        // Every edge is parallel to an axis and as long as the box on that axis.
        let ext = p.world_max - p.world_min;
        for e in walls.points.chunks(2) {
            let d = Vec3::new((e[1].x - e[0].x) as f32, (e[1].y - e[0].y) as f32, (e[1].z - e[0].z) as f32);
            let along = d.cmpgt(Vec3::ZERO);
            assert!(along.bitmask().count_ones() == 1 && (d - Vec3::select(along, ext, Vec3::ZERO)).length() < 1e-6, "{d}");
        }
        let mut none = p;
        none.collider_radius = 0.0;
        assert_eq!(scene_markers(&none, &[], "world", Time::default()).markers[0].action, Marker::DELETE);
    }
}
