"""A PointCloud2 subscriber in its own process (so a test can SIGSTOP or kill it): prints one line
per received cloud, `<count> <bytes of points>`, to stdout.

    python cloud_listener.py TOPIC reliable|sensor DEPTH
"""
import sys

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from sensor_msgs.msg import PointCloud2


def main():
    topic, reliability, depth = sys.argv[1], sys.argv[2], int(sys.argv[3])
    rel = ReliabilityPolicy.RELIABLE if reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT
    qos = QoSProfile(depth=depth, reliability=rel, history=HistoryPolicy.KEEP_LAST)
    rclpy.init()
    node = rclpy.create_node("cloud_listener")
    count = [0]

    def on_cloud(m):
        count[0] += 1
        print(count[0], m.width * m.height * m.point_step, flush=True)

    node.create_subscription(PointCloud2, topic, on_cloud, qos)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass


if __name__ == "__main__":
    main()
