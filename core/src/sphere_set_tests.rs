use super::*;

fn parse(text: &str) -> Result<SphereSet, SphereFileError> {
    SphereSet::parse(text, "t.yml", None, &Access::anywhere())
}

fn what(e: SphereFileError) -> Shape {
    match e {
        SphereFileError::Shape { what, .. } => what,
        other => panic!("not a shape fault: {other}"),
    }
}

#[test]
fn both_nestings_read_the_same_links_in_order() {
    let flat = "collision_spheres:\n  base:\n    - center: [0, 0, 0.05]\n      radius: 0.08\n  link1:\n    - {center: [0.1, 0, 0], radius: 0.05}\n    - {center: [0.2, 0, 0], radius: 0.04}\n";
    let nested = "robot_cfg:\n  kinematics:\n    urdf_path: arm.urdf\n    base_link: base\n    collision_spheres:\n      base:\n        - center: [0, 0, 0.05]\n          radius: 0.08\n      link1:\n        - {center: [0.1, 0, 0], radius: 0.05}\n        - {center: [0.2, 0, 0], radius: 0.04}\n";
    let a = parse(flat).unwrap();
    let b = parse(nested).unwrap();
    assert_eq!(a.links, b.links);
    assert_eq!(a.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(), ["base", "link1"]);
    assert_eq!(a.total(), 3);
    assert_eq!(a.links[1].spheres[1], (Vec3::new(0.2, 0.0, 0.0), 0.04));
    assert_eq!(b.notes, ["not used here (cuRobo's own): urdf_path, base_link"]);
}

/// A robot configuration in the shape cuRobo ships them (its franka.yml's structure, our own
/// values): quoted keys, a flow mapping with a trailing comma, `False`, a key given twice, the
/// sphere file named relative to the configuration, a buffer, links picked by name.
const CUROBO_CFG: &str = r#"##
## comment lines as cuRobo's files begin
##
robot_cfg:
  kinematics:
    use_usd_kinematics: False
    usd_flip_joints: ["j1", "j2"]
    usd_flip_joints: {
    "j1": "Z",
     "j2": "Y",
    }
    urdf_path: "robot/arm/arm.urdf"
    base_link: "base_link"
    collision_link_names:
      [
        "arm_link0",
        "arm_link1",
        "attached_object",
      ]
    collision_spheres: "spheres/arm.yml"
    collision_sphere_buffer: 0.0025
    extra_collision_spheres: {"attached_object": 4}
    lock_joints: {"j7": 0.04}
    cspace:
      joint_names: ["j1", "j2"]
      retract_config: [0.0, -1.3]
      max_jerk: 500.0
"#;

const CUROBO_SPHERES: &str = r#"collision_spheres:
    arm_link0:
        - "center": [0.0, 0.0, 0.085]
          "radius": 0.03 #0.07
    arm_link1:
        - "center": [0.0, -0.08, 0.0]
          "radius": 0.055
        - "center": [0.0, 0.0, -0.12]
          "radius": 0.06
    arm_unused:
        - "center": [0.0, 0.0, 0.0]
          "radius": 0.01
"#;

#[test]
fn a_configuration_as_curobo_ships_it_loads_as_curobo_reads_it() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("spheres")).unwrap();
    std::fs::write(dir.path().join("spheres/arm.yml"), CUROBO_SPHERES).unwrap();
    let cfg = dir.path().join("arm.yml");
    std::fs::write(&cfg, CUROBO_CFG).unwrap();
    let s = SphereSet::load(&cfg, &Access::anywhere()).unwrap();
    assert_eq!(s.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(), ["arm_link0", "arm_link1"]);
    // The buffer is added to every radius.
    assert_eq!(s.links[0].spheres[0].1, 0.03 + 0.0025);
    assert_eq!(s.links[1].spheres[1].1, 0.06 + 0.0025);
    let notes = s.notes.join("; ");
    for said in [
        "1 links of the sphere file are not in collision_link_names",
        "1 links of collision_link_names have no spheres",
        "use_usd_kinematics, usd_flip_joints, urdf_path, base_link, extra_collision_spheres, lock_joints, cspace",
        "usd_flip_joints at line 8, column 5 is given twice",
    ] {
        assert!(notes.contains(said), "{notes}");
    }
    // A per-link buffer, the later entry winning.
    let text = CUROBO_CFG.replace("collision_sphere_buffer: 0.0025", "collision_sphere_buffer: {arm_link1: 0.01, arm_link1: 0.02}");
    std::fs::write(&cfg, text).unwrap();
    let s = SphereSet::load(&cfg, &Access::anywhere()).unwrap();
    assert_eq!((s.links[0].spheres[0].1, s.links[1].spheres[0].1), (0.03, 0.055 + 0.02));
}

#[test]
fn a_named_sphere_file_is_read_only_where_access_allows() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("arm.yml");
    std::fs::write(&cfg, "robot_cfg:\n  kinematics:\n    collision_spheres: ../../../../etc/passwd\n").unwrap();
    let access = Access::within([(dir.path().to_path_buf(), "test".to_string())]);
    let e = SphereSet::load(&cfg, &access).unwrap_err();
    assert!(matches!(e, SphereFileError::File(TextFileError::NotAllowed { .. })), "{e}");
    let e = parse("robot_cfg:\n  kinematics:\n    collision_spheres: x.yml\n").unwrap_err();
    assert_eq!(what(e), Shape::NoFolder);
}

#[test]
fn bad_files_are_refused_with_where_and_what() {
    let many: String = (0..MAX_SPHERES).map(|_| "    - {center: [0, 0, 0], radius: 0.01}\n").collect();
    let sphere = |link: &str, why| Shape::Sphere { link: link.into(), index: 0, why };
    let cases = [
        ("[1, 2]", Shape::NotAMapping),
        ("collision_spheres: {a: [{center: [0, 0], radius: 1}]}", sphere("a", "center must be three numbers")),
        ("collision_spheres: {a: [{center: [0, 0, 0], radius: -1}]}", sphere("a", "radius must be in [0, 1000] m")),
        ("collision_spheres: {a: [{center: [0, 0, 0], radius: .nan}]}", sphere("a", "radius must be in [0, 1000] m")),
        ("collision_spheres: {a: [{center: [.inf, 0, 0], radius: 1}]}", sphere("a", "center must be finite and within 1000 m of the link")),
        (
            "collision_spheres: {a: [{center: [0, 0, 0], radius: 1, colour: red}]}",
            sphere("a", "an unknown key (expected center and radius)"),
        ),
        ("collision_spheres: {a: [{center: [0, 0, 0]}]}", sphere("a", "no radius")),
        ("collision_spheres: {a: [{center: [0, 0, 0], radius: 1, radius: 2}]}", sphere("a", "center or radius is given twice")),
        ("collision_spheres: {a: 3}", Shape::NotAList("a".into())),
        ("collision_spheres: {'a b': []}", Shape::LinkName),
        ("spheres: {}", Shape::UnknownTop),
        ("robot_cfg: {kinematics: {}}", Shape::NoSpheres),
        ("robot_cfg: {}", Shape::NoKinematics),
        ("collision_spheres: {a: [{center: [0, 0, 0], radius: 1}], a: []}", Shape::LinkTwice("a".into())),
        (
            "robot_cfg: {kinematics: {collision_spheres: {a: [{center: [0, 0, 0], radius: 0.01}]}, collision_sphere_buffer: -1}}",
            Shape::NegativeRadius("a".into()),
        ),
        ("robot_cfg: {kinematics: {collision_spheres: {a: []}, collision_sphere_buffer: [1]}}", Shape::Buffer),
    ];
    for (text, want) in cases {
        assert_eq!(what(parse(text).unwrap_err()), want, "{text}");
    }
    assert_eq!(what(parse(&format!("collision_spheres:\n  a:\n{many}")).unwrap_err()), Shape::TooManySpheres { max: MAX_SPHERES - 1 });
    assert!(matches!(parse("collision_spheres: {a: [{center: [0, 0, 0, radius: 1}]}"), Err(SphereFileError::Yaml { .. })));
    // Where: the line and column of the fault.
    let e = parse("collision_spheres:\n  a:\n    - {center: [0, 0, 0], radius: x}\n").unwrap_err();
    assert!(matches!(e, SphereFileError::Shape { at: Mark { line: 3, column: 35 }, .. }), "{e}");
}

#[test]
fn no_refusal_quotes_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let secret = "root:$6$c2VjcmV0$aGFzaGhhc2hoYXNo:19000:0:99999:7:::\ndaemon:*:19000:0:99999:7:::\n";
    let shadow = dir.path().join("shadow");
    std::fs::write(&shadow, secret).unwrap();
    let keyed = dir.path().join("keyed.yml");
    std::fs::write(&keyed, "hunter2_password: [1]\n").unwrap();
    for p in [&shadow, &keyed] {
        let e = SphereSet::load(p, &Access::anywhere()).unwrap_err().to_string();
        assert!(!e.contains("root") && !e.contains("c2Vj") && !e.contains("hunter2"), "{e}");
    }
}

#[test]
fn endless_or_missing_files_are_refused() {
    assert!(matches!(
        SphereSet::load(Path::new("/dev/zero"), &Access::anywhere()),
        Err(SphereFileError::File(TextFileError::NotAFile { .. }))
    ));
    assert!(matches!(
        SphereSet::load(Path::new("/nonexistent/arm.yml"), &Access::anywhere()),
        Err(SphereFileError::File(TextFileError::Io { .. }))
    ));
    let deep = format!("collision_spheres: {}{}", "{a: ".repeat(100), "}".repeat(100));
    assert!(matches!(parse(&deep), Err(SphereFileError::Yaml { why: YamlError::TooDeep { .. }, .. })));
}

#[test]
fn a_set_written_as_yaml_reads_back_the_same() {
    let set = SphereSet {
        links: vec![
            LinkSpheres { name: "panda_link0".into(), spheres: vec![(Vec3::new(0.1, -0.000123, 1e-7), 0.0425), (Vec3::ZERO, 1.0 / 3.0)] },
            LinkSpheres { name: "a/b.c-d".into(), spheres: vec![(Vec3::new(-2.5, 0.0, 3.0), 0.001)] },
        ],
        notes: Vec::new(),
    };
    let text = set.to_yaml("fitted by a test\nwith a second line");
    assert!(text.starts_with("# fitted by a test with a second line\n"), "{text}");
    assert_eq!(parse(&text).unwrap(), set);
}
