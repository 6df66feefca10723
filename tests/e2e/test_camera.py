"""The depth camera as perception code receives it, through rclpy: on a TF frame the test moves,
a 32FC1 depth image in metres (REP 118) with its camera_info, the colour image and its own,
all in the optical frame with one stamp."""

import time

import numpy as np
from geometry_msgs.msg import TransformStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image
from tf2_msgs.msg import TFMessage

from test_node import CPU, set_param

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


def down_from(ros, height):
    """The camera frame `cam` at (0.1, -0.05, height) in world, looking straight down (its
    optical z along -z: a half turn about x)."""
    t = TransformStamped()
    t.header.frame_id, t.header.stamp, t.child_frame_id = "world", ros.node.get_clock().now().to_msg(), "cam"
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = 0.1, -0.05, float(height)
    t.transform.rotation.x, t.transform.rotation.w = 1.0, 0.0
    return TFMessage(transforms=[t])


def test_a_depth_camera_on_a_moving_tf_frame(ros, start_node):
    from sensor_msgs.msg import PointCloud2
    node = start_node(*CPU, "--publish-rate", "5", "--image-rate", "4", "--image-width", "80", "--image-height", "60", "--camera-frame", "cam",
               "--depth-points-rate", "2")
    # The camera's frame on TF from the start, a moment after the node's (not worth a warning), as
    # a robot's state publisher streams it; depths_at moves it.
    tf = ros.node.create_publisher(TFMessage, "/tf", RELIABLE)
    height = [1.3]
    ros.node.create_timer(0.05, lambda: tf.publish(down_from(ros, height[0])))
    ros.listen()
    got = {k: [] for k in ("depth/image", "depth/camera_info", "color/image", "color/camera_info")}
    for k in got:
        ty = Image if k.endswith("image") else CameraInfo
        ros.node.create_subscription(ty, "/" + k, got[k].append, qos_profile_sensor_data)
    clouds = []
    ros.node.create_subscription(PointCloud2, "/depth/points", clouds.append, qos_profile_sensor_data)

    def depths_at(h, n=3):
        """The next n depth images with the camera at height `h` (medians of their valid pixels)."""
        height[0] = h
        t0, seen = time.monotonic(), len(got["depth/image"])
        while time.monotonic() - t0 < 30:
            ros.spin_for(0.05)
            fresh = got["depth/image"][seen:]
            # (The first after a move may come from a state before it.)
            if len(fresh) >= n + 1:
                return fresh[1:]
        raise AssertionError(f"no depth images at {h} m: {len(got['depth/image']) - seen}")

    ros.wait_sim_time(1.0)
    high = depths_at(1.3)
    m = high[-1]
    assert (m.encoding, m.width, m.height, m.step, m.is_bigendian) == ("32FC1", 80, 60, 320, 0)
    d = np.frombuffer(bytes(m.data), dtype="<f4").reshape(60, 80)
    valid = d[np.isfinite(d)]
    # Everything it sees is the floor (1.3 m down) or the pile on it, nothing nearer than the
    # pile's top: a view straight down, in metres.
    assert valid.size > 0.9 * d.size and valid.max() < 1.3 + 1e-3 and valid.min() > 1.0, (valid.min(), valid.max())
    # The registered cloud: organised like the image, x y z rgb in the optical frame; back in
    # world (the camera 1.3 m up, turned half about x) every point is the floor or the pile.
    ros.spin_until(lambda: clouds and clouds[-1].header.frame_id == "cam", 10, "depth/points")
    c = clouds[-1]
    assert (c.width, c.height, c.point_step, c.row_step, c.is_dense) == (80, 60, 16, 1280, False)
    assert [(f.name, f.offset, f.datatype) for f in c.fields] == [("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("rgb", 12, 7)]
    xyz = np.frombuffer(bytes(c.data), dtype="<f4").reshape(60, 80, 4)[:, :, :3].reshape(-1, 3)
    xyz = xyz[np.isfinite(xyz).all(axis=1)]
    world = np.column_stack([0.1 + xyz[:, 0], -0.05 - xyz[:, 1], 1.3 - xyz[:, 2]])
    assert len(world) > 0.9 * 80 * 60 and world[:, 2].min() > -1e-3 and world[:, 2].max() < 0.3, (world[:, 2].min(), world[:, 2].max())
    assert np.abs(world[:, :2]).max() <= 0.8 + 1e-3
    low = depths_at(0.9)
    d2 = np.frombuffer(bytes(low[-1].data), dtype="<f4").reshape(60, 80)
    shift = np.nanmedian(d) - np.nanmedian(d2)
    assert abs(shift - 0.4) < 0.03, f"the camera moved down 0.4 m, the median depth by {shift}"
    # One frame and stamp for the images and their camera_info; K from the field of view.
    ros.spin_until(lambda: got["color/image"] and got["depth/camera_info"] and got["color/camera_info"], 10, "colour and infos")
    stamps = {k: {(x.header.stamp.sec, x.header.stamp.nanosec) for x in v} for k, v in got.items()}
    assert stamps["depth/image"] & stamps["color/image"] & stamps["depth/camera_info"], "no stamp shared by depth, colour and info"
    assert all(x.header.frame_id == "cam" for v in got.values() for x in v)
    info = got["depth/camera_info"][-1]
    assert (info.width, info.height, info.k[2], info.k[5], list(info.d)) == (80, 60, 39.5, 29.5, [0.0] * 5)
    assert info.k[0] == info.k[4] == info.p[0] and info.p[3] == 0.0
    # Off, the fixed camera again: its frame is particle_sim_camera.
    assert set_param(ros, "camera_frame", "").successful
    n = len(got["depth/image"])
    ros.spin_until(lambda: len(got["depth/image"]) > n + 1 and got["depth/image"][-1].header.frame_id == "particle_sim_camera", 15, "the fixed camera")
    assert not set_param(ros, "camera_frame", "bad frame").successful
    # The camera's frame came a moment after the node started: not worth a warning.
    assert "no images until it is on TF" not in node.output()
