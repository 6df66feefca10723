//! Tests of `settings.rs` (kept apart: the table and its checks are long enough).
use super::*;
use crate::ros::params::checks::check_topic_name;

#[test]
fn every_default_passes_its_own_check() {
    let d = NodeSettings::default();
    for (s, v) in SETTINGS.iter().zip(&d.values) {
        assert_ne!(*v, RosValue::NotSet, "{}: default '{}'", s.name, s.default);
    }
    assert_eq!((d.publish_rate(), d.realtime_factor(), d.image_rate(), d.ball_radius()), (30.0, 1.0, 0.0, 10));
    assert_eq!((d.qos(), d.frame_id(), d.fields()), (CloudQos::Reliable, "world", CloudFields::default()));
}

#[test]
fn values_are_checked_by_their_row_and_a_refusal_changes_nothing() {
    let mut s = NodeSettings::default();
    // Integers count as doubles for every rate.
    s.set(PUBLISH_RATE, &RosValue::Integer(5), false).unwrap();
    s.set(IMAGE_RATE, &RosValue::Double(2.5), false).unwrap();
    s.set(FIELDS, &RosValue::String("speed,rgb".into()), false).unwrap();
    s.set(QOS, &RosValue::String("sensor".into()), true).unwrap();
    let before = s.clone();
    assert_eq!((s.publish_rate(), s.image_rate(), s.qos()), (5.0, 2.5, CloudQos::Sensor));
    let long = "x".repeat(100_000);
    for (name, v) in [
        (PUBLISH_RATE, RosValue::Double(0.0)),
        (PUBLISH_RATE, RosValue::Double(f64::INFINITY)),
        (PUBLISH_RATE, RosValue::String("5".into())),
        (REALTIME_FACTOR, RosValue::Double(-2.0)),
        (FRAME_ID, RosValue::String("".into())),
        (FRAME_ID, RosValue::String("a b".into())),
        (FRAME_ID, RosValue::String(long)),
        (FIELDS, RosValue::String("speed,nope".into())),
        (BALL_RADIUS, RosValue::Integer(0)),
        (BALL_RADIUS, RosValue::Double(3.0)),
        (IMAGE_RATE, RosValue::Double(-1.0)),
        (IMAGE_RATE, RosValue::Double(f64::NAN)),
        (QOS, RosValue::String("reliable".into())),
        ("bogus", RosValue::Double(1.0)),
    ] {
        let err = s.set(name, &v, false).unwrap_err();
        assert!(err.contains(name) && err.len() < 200, "{name}: {err}");
    }
    assert_eq!(s, before);
}

#[test]
fn command_line_text_takes_the_rows_type() {
    let rate = setting(PUBLISH_RATE).unwrap();
    assert_eq!(rate.parse("12.5").unwrap(), RosValue::Double(12.5));
    assert!(rate.parse("fast").unwrap_err().contains("--publish-rate"));
    assert_eq!(setting(BALL_RADIUS).unwrap().parse("4").unwrap(), RosValue::Integer(4));
    assert_eq!(setting(FIELDS).unwrap().parse("rgb").unwrap(), RosValue::String("rgb".into()));
}

#[test]
fn collider_lists_come_as_text_or_as_lists() {
    let mut s = NodeSettings::default();
    // A params file's YAML lists (as launch_ros passes them) or comma-separated text.
    s.set(COLLIDER_FRAMES, &RosValue::StringArray(vec!["elbow".into(), "wrist".into()]), false).unwrap();
    s.set(COLLIDER_RADII, &RosValue::DoubleArray(vec![0.1, 0.05, 0.07]), false).unwrap();
    s.set(COLLIDER_POSE_TOPICS, &RosValue::String("/gripper_pose".into()), true).unwrap();
    s.check_relations().unwrap();
    let want = [
        (ColliderSource::Frame("elbow".into()), 0.1),
        (ColliderSource::Frame("wrist".into()), 0.05),
        (ColliderSource::Topic("/gripper_pose".into()), 0.07),
    ];
    assert_eq!(s.collider_sources(), want);
    // One radius for every sphere.
    s.set(COLLIDER_RADII, &RosValue::String("0.2".into()), false).unwrap();
    s.check_relations().unwrap();
    assert!(s.collider_sources().iter().all(|(_, r)| *r == 0.2));
    let before = s.clone();
    for (name, v) in [
        (COLLIDER_FRAMES, RosValue::String("a b".into())),
        (COLLIDER_FRAMES, RosValue::String(vec!["f"; 17].join(","))),
        (COLLIDER_RADII, RosValue::DoubleArray(vec![-1.0])),
        (COLLIDER_RADII, RosValue::String("".into())),
        (COLLIDER_RADII, RosValue::String("nan".into())),
    ] {
        assert!(s.set(name, &v, false).is_err(), "{name} {v:?}");
    }
    // The pose topics are fixed at start.
    assert!(s.set(COLLIDER_POSE_TOPICS, &RosValue::String("/other".into()), false).is_err());
    assert_eq!(s, before);
}

#[test]
fn more_spheres_than_slots_or_radii_that_fit_no_rule_are_refused() {
    let mut s = NodeSettings::default();
    let frames: Vec<String> = (0..16).map(|k| format!("f{k}")).collect();
    s.set(COLLIDER_FRAMES, &RosValue::StringArray(frames), false).unwrap();
    s.check_relations().unwrap();
    // 16 frames and a pose topic: 17 spheres for 16 slots.
    s.set(COLLIDER_POSE_TOPICS, &RosValue::String("/p".into()), true).unwrap();
    let e = s.check_relations().unwrap_err();
    assert!(e.contains("17 spheres") && e.contains("at most 16"), "{e}");
    // 3 frames with 2 radii, 1 frame with 5: neither one for all nor one each.
    let mut s = NodeSettings::default();
    s.set(COLLIDER_FRAMES, &RosValue::String("a,b,c".into()), false).unwrap();
    s.set(COLLIDER_RADII, &RosValue::String("0.1,0.2".into()), false).unwrap();
    assert!(s.check_relations().unwrap_err().contains("2 radii for 3 spheres"));
    s.set(COLLIDER_FRAMES, &RosValue::String("a".into()), false).unwrap();
    s.set(COLLIDER_RADII, &RosValue::String("0.1,0.2,0.3,0.4,0.5".into()), false).unwrap();
    assert!(s.check_relations().unwrap_err().contains("5 radii for 1 spheres"));
}

#[test]
fn rates_are_zero_or_at_least_a_millihertz() {
    let mut s = NodeSettings::default();
    for (name, x) in
        [(PUBLISH_RATE, 5e-324), (PUBLISH_RATE, 0.0), (PUBLISH_RATE, 1e-4), (IMAGE_RATE, 5e-324), (CLOCK_RATE, 1e-9), (CLOCK_RATE, 1001.0)]
    {
        let e = s.set(name, &RosValue::Double(x), false).unwrap_err();
        assert!(e.contains(name) && e.contains("[0.001, 1000]"), "{name} {x}: {e}");
    }
    s.set(IMAGE_RATE, &RosValue::Double(0.0), false).unwrap();
    s.set(CLOCK_RATE, &RosValue::Double(1e-3), false).unwrap();
    s.set(PUBLISH_RATE, &RosValue::Integer(1000), false).unwrap();
}

#[test]
fn megabyte_values_are_refused_without_being_echoed() {
    let mut s = NodeSettings::default();
    let huge = "q".repeat(1 << 20);
    for name in [QOS, FIELDS, FRAME_ID, COLLIDER_FRAMES, COLLIDER_RADII] {
        let e = s.set(name, &RosValue::String(huge.clone()), true).unwrap_err();
        assert!(e.len() < 200, "{name}: {} bytes", e.len());
    }
    // Under the text bound, the echo is still cut.
    for name in [QOS, FIELDS] {
        let e = s.set(name, &RosValue::String("z".repeat(10_000)), true).unwrap_err();
        assert!(e.len() < 200, "{name}: {} bytes", e.len());
    }
}

#[test]
fn pose_topics_follow_the_ros_name_rules() {
    for ok in ["/a/b", "~/pose", "gripper_pose", "/robot_1/tool"] {
        check_topic_name(ok).unwrap();
    }
    for (bad, why) in [
        ("//x", "empty token"),
        ("/z/", "empty token"),
        ("a//b", "empty token"),
        ("/1a", "digit"),
        ("/a~b", "letters"),
        ("/a b", "letters"),
    ] {
        let e = check_topic_name(bad).unwrap_err();
        assert!(e.contains(why) && e.contains(bad), "{bad}: {e}");
    }
    let mut s = NodeSettings::default();
    let e = s.set(COLLIDER_POSE_TOPICS, &RosValue::String("//x,~/y,/z/".into()), true).unwrap_err();
    assert!(e.contains("'//x'"), "{e}");
}
