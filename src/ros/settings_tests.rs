//! Tests of `settings.rs` (kept apart: the table and its checks are long enough).
use super::*;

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
    s.set(COLLIDER_RADII, &RosValue::DoubleArray(vec![0.1, 0.05]), false).unwrap();
    s.set(COLLIDER_POSE_TOPICS, &RosValue::String("/gripper_pose".into()), true).unwrap();
    let want = [
        (ColliderSource::Frame("elbow".into()), 0.1),
        (ColliderSource::Frame("wrist".into()), 0.05),
        (ColliderSource::Topic("/gripper_pose".into()), 0.05),
    ];
    assert_eq!(s.collider_sources(), want);
    // One radius for every sphere.
    s.set(COLLIDER_RADII, &RosValue::String("0.2".into()), false).unwrap();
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
