//! Tests of `settings.rs` (kept apart: the table and its checks are long enough).
use ros2_client::ParameterValue as RosValue;

use super::*;
use crate::registry::ValueError;
use crate::ros::params::checks::check_topic_name;
use crate::ros::params::from_ros;

/// Sets `name` from a ROS value, as every ROS source does (through `from_ros`).
fn ros(s: &mut NodeSettings, name: &str, v: RosValue, starting: bool) -> Result<(), SetError> {
    let spec = setting(name).ok_or_else(|| SetError::Unknown(name.to_string()))?;
    s.set(name, from_ros(spec, &v)?, starting)
}

#[test]
fn every_default_passes_its_own_check() {
    for spec in SETTINGS {
        let text = default_text(spec.name);
        let v = spec.parse_text(&text).unwrap_or_else(|e| panic!("{}: default '{text}': {e}", spec.name));
        assert_eq!(NodeSettings::default().get(spec.name).map(|d| spec.check(d).unwrap()), Some(v), "{}", spec.name);
    }
    let d = NodeSettings::default();
    assert_eq!((d.publish_rate, d.realtime_factor, d.image_rate, d.ball_radius), (30.0, 1.0, 0.0, 10));
    assert_eq!((d.qos, d.frame_id.as_str(), d.fields), (CloudQos::Reliable, "world", CloudFields::default()));
    assert_eq!((d.collider_radii.as_slice(), d.cloud_max_points, d.clock_rate), (&[0.05f32][..], 1_048_576, 100.0));
}

#[test]
fn values_are_checked_by_their_row_and_a_refusal_changes_nothing() {
    let mut s = NodeSettings::default();
    // Integers count as doubles for every rate.
    ros(&mut s, "publish_rate", RosValue::Integer(5), false).unwrap();
    ros(&mut s, "image_rate", RosValue::Double(2.5), false).unwrap();
    ros(&mut s, "fields", RosValue::String("speed,rgb".into()), false).unwrap();
    ros(&mut s, "qos", RosValue::String("sensor".into()), true).unwrap();
    let before = s.clone();
    assert_eq!((s.publish_rate, s.image_rate, s.qos), (5.0, 2.5, CloudQos::Sensor));
    let long = "x".repeat(100_000);
    for (name, v) in [
        ("publish_rate", RosValue::Double(0.0)),
        ("publish_rate", RosValue::Double(f64::INFINITY)),
        ("publish_rate", RosValue::String("5".into())),
        ("realtime_factor", RosValue::Double(-2.0)),
        ("frame_id", RosValue::String("".into())),
        ("frame_id", RosValue::String("a b".into())),
        ("frame_id", RosValue::String(long)),
        ("fields", RosValue::String("speed,nope".into())),
        ("ball_radius", RosValue::Integer(0)),
        ("ball_radius", RosValue::Double(3.0)),
        ("image_rate", RosValue::Double(-1.0)),
        ("image_rate", RosValue::Double(f64::NAN)),
        ("qos", RosValue::String("reliable".into())),
        ("bogus", RosValue::Double(1.0)),
    ] {
        let err = ros(&mut s, name, v.clone(), false).unwrap_err();
        assert_eq!(err.name(), Some(name), "{name}: {err}");
        assert!(err.to_string().len() < 200, "{name}: {err}");
    }
    assert_eq!(s, before);
}

#[test]
fn command_line_text_takes_the_rows_type() {
    let rate = setting("publish_rate").unwrap();
    assert_eq!(rate.parse_text("12.5").unwrap(), Value::Double(12.5));
    assert!(matches!(rate.parse_text("fast").unwrap_err(), ValueError::Unparsable { name: "publish_rate", .. }));
    assert_eq!(setting("ball_radius").unwrap().parse_text("4").unwrap(), Value::Integer(4));
    assert_eq!(setting("fields").unwrap().parse_text("rgb").unwrap(), Value::Text("rgb".into()));
}

#[test]
fn collider_lists_come_as_text_or_as_lists() {
    let mut s = NodeSettings::default();
    // A params file's YAML lists (as launch_ros passes them) or comma-separated text.
    ros(&mut s, "collider_frames", RosValue::StringArray(vec!["elbow".into(), "wrist".into()]), false).unwrap();
    ros(&mut s, "collider_radii", RosValue::DoubleArray(vec![0.1, 0.05, 0.07]), false).unwrap();
    ros(&mut s, "collider_pose_topics", RosValue::String("/gripper_pose".into()), true).unwrap();
    s.check_relations().unwrap();
    let want = [
        (ColliderSource::Frame("elbow".into()), 0.1),
        (ColliderSource::Frame("wrist".into()), 0.05),
        (ColliderSource::Topic("/gripper_pose".into()), 0.07),
    ];
    assert_eq!(s.collider_sources(), want);
    // One radius for every sphere.
    ros(&mut s, "collider_radii", RosValue::String("0.2".into()), false).unwrap();
    s.check_relations().unwrap();
    assert!(s.collider_sources().iter().all(|(_, r)| *r == 0.2));
    let before = s.clone();
    for (name, v) in [
        ("collider_frames", RosValue::String("a b".into())),
        ("collider_frames", RosValue::String(vec!["f"; 17].join(","))),
        ("collider_radii", RosValue::DoubleArray(vec![-1.0])),
        ("collider_radii", RosValue::String("".into())),
        ("collider_radii", RosValue::String("nan".into())),
    ] {
        assert!(ros(&mut s, name, v.clone(), false).is_err(), "{name} {v:?}");
    }
    // The pose topics are fixed at start.
    assert!(ros(&mut s, "collider_pose_topics", RosValue::String("/other".into()), false).is_err());
    assert_eq!(s, before);
}

#[test]
fn more_spheres_than_slots_or_radii_that_fit_no_rule_are_refused() {
    let mut s = NodeSettings::default();
    let frames: Vec<String> = (0..16).map(|k| format!("f{k}")).collect();
    ros(&mut s, "collider_frames", RosValue::StringArray(frames), false).unwrap();
    s.check_relations().unwrap();
    // 16 frames and a pose topic: 17 spheres for 16 slots.
    ros(&mut s, "collider_pose_topics", RosValue::String("/p".into()), true).unwrap();
    assert_eq!(s.check_relations().unwrap_err(), Relation::TooManySingles { frames: 16, topics: 1, max: 16 });
    // 3 frames with 2 radii, 1 frame with 5: neither one for all nor one each.
    let mut s = NodeSettings::default();
    ros(&mut s, "collider_frames", RosValue::String("a,b,c".into()), false).unwrap();
    ros(&mut s, "collider_radii", RosValue::String("0.1,0.2".into()), false).unwrap();
    assert_eq!(s.check_relations().unwrap_err(), Relation::Radii { radii: 2, spheres: 3 });
    ros(&mut s, "collider_frames", RosValue::String("a".into()), false).unwrap();
    ros(&mut s, "collider_radii", RosValue::String("0.1,0.2,0.3,0.4,0.5".into()), false).unwrap();
    assert_eq!(s.check_relations().unwrap_err(), Relation::Radii { radii: 5, spheres: 1 });
}

#[test]
fn rates_are_zero_or_at_least_a_millihertz() {
    let mut s = NodeSettings::default();
    for (name, x) in [
        ("publish_rate", 5e-324),
        ("publish_rate", 0.0),
        ("publish_rate", 1e-4),
        ("image_rate", 5e-324),
        ("clock_rate", 1e-9),
        ("clock_rate", 1001.0),
    ] {
        let e = ros(&mut s, name, RosValue::Double(x), false).unwrap_err();
        assert!(matches!(e, SetError::Value(ValueError::NotARate { name: n, .. }) if n == name), "{name} {x}: {e}");
    }
    ros(&mut s, "image_rate", RosValue::Double(0.0), false).unwrap();
    ros(&mut s, "clock_rate", RosValue::Double(1e-3), false).unwrap();
    ros(&mut s, "publish_rate", RosValue::Integer(1000), false).unwrap();
}

#[test]
fn megabyte_values_are_refused_without_being_echoed() {
    let mut s = NodeSettings::default();
    let huge = "q".repeat(1 << 20);
    for name in ["qos", "fields", "frame_id", "collider_frames", "collider_radii"] {
        let e = ros(&mut s, name, RosValue::String(huge.clone()), true).unwrap_err().to_string();
        assert!(e.len() < 200, "{name}: {} bytes", e.len());
    }
    // Under the text bound, the echo is still cut.
    for name in ["qos", "fields"] {
        let e = ros(&mut s, name, RosValue::String("z".repeat(10_000)), true).unwrap_err().to_string();
        assert!(e.len() < 200, "{name}: {} bytes", e.len());
    }
}

#[test]
fn pose_topics_follow_the_ros_name_rules() {
    for ok in ["/a/b", "~/pose", "gripper_pose", "/robot_1/tool"] {
        check_topic_name(ok).unwrap();
    }
    let empty = "an empty token ('//', or a '/' at the end)";
    let letters = "tokens are letters, digits and _ (~ only as a leading '~/')";
    for (bad, why) in [
        ("//x", empty),
        ("/z/", empty),
        ("a//b", empty),
        ("/1a", "a token starts with a digit"),
        ("/a~b", letters),
        ("/a b", letters),
        ("/gripper__finger", "'__' is reserved"),
    ] {
        assert_eq!(check_topic_name(bad).unwrap_err(), TextError::BadName { text: bad.into(), what: "a topic name", why }, "{bad}");
    }
    let mut s = NodeSettings::default();
    let e = ros(&mut s, "collider_pose_topics", RosValue::String("//x,~/y,/z/".into()), true).unwrap_err();
    assert!(matches!(&e, SetError::Value(ValueError::Text { why: TextError::BadName { text, .. }, .. }) if text == "//x"), "{e}");
}
