//! Writes the CDR bytes of sample custom messages for tests/e2e/test_wire.py, which compares them
//! with rclpy's own serializer (padding bytes excepted), and checks the encoder here.

use particle_sim::registry::Value;
use particle_sim::ros::wire::{self, to_cdr};

fn out_dir() -> std::path::PathBuf {
    let d = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/wire");
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sample_stats() -> wire::SimStats {
    wire::SimStats {
        stamp: wire::Time { sec: 1_797_000_000, nanosec: 123_456_789 },
        step: 9_876_543_210,
        sim_time: 12.5,
        particle_count: 16_384,
        published_points: 4096,
        steps_per_second: 31_000.25,
        publish_rate: 29.5,
        realtime_factor: 0.75,
        kinetic_energy: 1.5e-5,
        max_speed: 0.125,
        grid_overflow: 3,
        contact_overflow: 2,
        backend: "gpu: llvmpipe (Vulkan)".into(),
    }
}

#[test]
fn custom_message_bytes() {
    let stats = sample_stats();
    let params = wire::SimParams::from(&particle_sim::params::Preset::CudaSample.params());
    let s = to_cdr(&stats).unwrap();
    let p = to_cdr(&params).unwrap();
    // Header, then stamp (int32, uint32), then step (uint64 at the next multiple of 8).
    assert_eq!(&s[..4], &[0, 1, 0, 0]);
    assert_eq!(&s[4..8], &1_797_000_000i32.to_le_bytes());
    assert_eq!(&s[12..20], &9_876_543_210u64.to_le_bytes());
    // SimParams: 23 parameters, 4 of them vec3 of float64, 2 strings ("cuda_sample", "custom":
    // a length, the bytes and a NUL, the next float64 8-aligned): 17*8 + 4*24 + (4+12) + (4+7+5).
    assert_eq!(p.len(), 4 + 17 * 8 + 4 * 24 + 16 + 16);
    std::fs::write(out_dir().join("SimStats.bin"), &s).unwrap();
    std::fs::write(out_dir().join("SimParams.bin"), &p).unwrap();
    // rclpy's fields by name: a vector as {x, y, z}.
    let named: serde_json::Map<String, serde_json::Value> = params
        .values()
        .into_iter()
        .map(|(n, v)| {
            let v = match v {
                Value::Vec3([x, y, z]) => serde_json::json!({ "x": x, "y": y, "z": z }),
                Value::Double(x) => serde_json::json!(x),
                Value::Text(s) => serde_json::json!(s),
                other => panic!("{n}: {other:?}"),
            };
            (n.to_string(), v)
        })
        .collect();
    let json = serde_json::json!({ "SimStats": stats, "SimParams": named });
    std::fs::write(out_dir().join("samples.json"), serde_json::to_string_pretty(&json).unwrap()).unwrap();
}

/// A cloud packed in place (the framing's head, the CPU twin's payload, the tail) is byte for
/// byte the message serde writes from the whole struct, whatever the frame id's length does to
/// the alignment; one goes to target/wire for rclpy to decode (tests/e2e/test_wire.py).
#[test]
fn a_packed_cloud_is_the_message_serde_writes() {
    use glam::Vec4;
    use particle_sim::cpu::pack;
    use particle_sim::pointcloud::{self, CloudRequest};
    let pos: Vec<Vec4> = (0..5).map(|i| Vec4::new(i as f32, -0.5 * i as f32, 0.25, 0.0)).collect();
    let vel: Vec<Vec4> = (0..5).map(|i| Vec4::new(0.0, 0.1 * i as f32, -1.0, 0.0)).collect();
    let ids: Vec<u32> = (0..5).collect();
    for frame in ["", "w", "map", "world", "particle_sim_camera_link"] {
        for fields in ["", "speed", "rgb,velocity", "speed,rgb,velocity"] {
            for max_points in [0, 3] {
                let fields: pointcloud::CloudFields = fields.parse().unwrap();
                let header = wire::Header { stamp: wire::Time { sec: 12, nanosec: 345_678 }, frame_id: frame.into() };
                let width = pointcloud::width(5, max_points);
                let (head, tail) = wire::PointCloud2::framing(header.clone(), fields, width).unwrap();
                let req = CloudRequest { fields, max_points, head, tail, buffer: Vec::new(), radius: 0.0 };
                let packed = pack::pack((&pos, &vel, &[]), &ids, req, (0, 0.0)).unwrap();
                let step = pointcloud::point_step(fields);
                let whole = wire::PointCloud2 {
                    header,
                    height: 1,
                    width: width as u32,
                    fields: pointcloud::fields(fields).iter().map(wire::PointField::from).collect(),
                    is_bigendian: false,
                    point_step: step,
                    row_step: step * width as u32,
                    data: packed.payload().to_vec(),
                    is_dense: true,
                };
                assert_eq!(packed.buffer, to_cdr(&whole).unwrap()[4..], "frame '{frame}', fields {fields}, max {max_points}");
                if frame == "world" && fields.velocity && fields.speed && max_points == 0 {
                    std::fs::write(out_dir().join("PackedCloud.bin"), [&[0u8, 1, 0, 0][..], &packed.buffer].concat()).unwrap();
                }
            }
        }
    }
}
