/*!
`visualization_msgs/MarkerArray` on `markers`: what the node simulates besides the particles, for
RViz: every collider sphere (the parameter's, and each of every link's: its radius, its pose at
the state's stamp) and the box as a line list, in the cloud's frame. Written when one of them
changes, at most [`MARKERS_RATE`] times a second (a sphere a robot moves changes every turn),
latched (transient local), so a late RViz shows them too.
*/
use glam::Vec3;
use ros2_client::Publisher;

use crate::layout::Collider;
use crate::params::SimParams;
use crate::ros::outputs::{Output, Setup, Turn};
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::qos;
use crate::ros::wire::{ColorRgba, Header, Marker, MarkerArray, Point, Pose, Quaternion, Time, Vector3};
use crate::ros::NodeError;

/// Most `markers` messages a second (RViz draws at its frame rate; each is every sphere).
pub const MARKERS_RATE: f64 = 30.0;

/// The `markers` publisher and what it last showed.
pub struct Markers {
    publisher: Publisher<MarkerArray>,
    /// Every sphere's centre and radius, the box, the frame.
    shown: Option<(Vec<[f32; 4]>, [f32; 6], String)>,
}

impl Markers {
    /// The latched publisher.
    pub fn new(s: &mut Setup) -> Result<Self, NodeError> {
        Ok(Self { publisher: s.names.publisher(s.node, "markers", &qos::latched())?, shown: None })
    }

    /// The markers again when a sphere, the box or the frame changed.
    pub fn publish_if_changed(&mut self, p: &SimParams, spheres: &[Collider], frame: &str, stamp: Time) {
        let (lo, hi) = (p.world_min, p.world_max);
        let now = (
            spheres.iter().map(|s| [s.center.x, s.center.y, s.center.z, s.radius]).collect::<Vec<_>>(),
            [lo.x, lo.y, lo.z, hi.x, hi.y, hi.z],
            frame.to_string(),
        );
        if self.shown.as_ref() == Some(&now) {
            return;
        }
        let before = self.shown.as_ref().map_or(0, |(s, ..)| s.len().saturating_sub(1));
        let extra = spheres.get(1..).unwrap_or(&[]);
        let mut shown = *p;
        if let Some(first) = spheres.first() {
            (shown.collider_center, shown.collider_radius) = (first.center, first.radius);
        }
        if let Err(e) = self.publisher.publish(scene_markers(&shown, extra, before, frame, stamp)) {
            log::debug!("markers not written: {e:?}");
        }
        self.shown = Some(now);
    }
}

impl Output for Markers {
    fn rate(&self, _: &NodeSettings) -> f64 {
        MARKERS_RATE
    }

    fn due(&mut self, t: &mut Turn) {
        self.publish_if_changed(t.sim.params(), &t.sim.packed_bodies().spheres, &t.settings.frame_id, t.stamp);
    }
}

/// The markers of the scene `p` with the spheres `extra` in `frame` at `stamp`: namespace
/// `colliders` (id 0 the parameter's sphere, then `extra` from 1; a sphere of radius 0 is
/// deleted) and `box` (its 12 edges). Of the `shown` extra spheres the last markers showed,
/// those beyond `extra` are deleted.
pub fn scene_markers(p: &SimParams, extra: &[Collider], shown: usize, frame: &str, stamp: Time) -> MarkerArray {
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
    for k in 0..extra.len().max(shown) {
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
        // Five spheres shown before, one now: four deleted.
        let m = scene_markers(&p, &robot, 5, "world", Time::default());
        let (sphere, walls) = (&m.markers[0], m.markers.last().unwrap());
        assert_eq!(m.markers.len(), 2 + 5);
        let link = &m.markers[1];
        assert_eq!((link.id, link.action, link.scale.x, link.pose.position), (1, Marker::ADD, 0.1f32 as f64, Point::from(robot[0].center)));
        assert!(m.markers[2..6].iter().all(|s| s.action == Marker::DELETE));
        let many = vec![robot[0]; 1000];
        let m = scene_markers(&p, &many, 0, "world", Time::default());
        assert_eq!(m.markers.iter().filter(|s| s.ns == "colliders" && s.action == Marker::ADD).count(), 1001);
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
        assert_eq!(scene_markers(&none, &[], 0, "world", Time::default()).markers[0].action, Marker::DELETE);
    }
}
