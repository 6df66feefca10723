"""What robot_state_publisher does, for the examples and tests: a URDF's joints (origin, axis,
type, mimic) turned into TF. Fixed joints go on /tf_static once, moving ones on /tf with each
joint state; each transform is the joint's origin (xyz, then rpy as fixed-axis roll, pitch,
yaw) followed by its motion (a turn about the axis, or a slide along it).

    robot = Robot(open("panda.urdf").read())
    static, moving = robot.tf_messages({"panda_joint1": 0.3}, stamp)
"""
import math
import xml.etree.ElementTree as ET

import numpy as np


def rpy_matrix(r, p, y):
    """URDF's rpy: Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def axis_matrix(axis, angle):
    """A turn by `angle` about the unit vector `axis` (Rodrigues)."""
    x, y, z = axis
    c, s, t = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    return np.array([[t * x * x + c, t * x * y - s * z, t * x * z + s * y],
                     [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
                     [t * x * z - s * y, t * y * z + s * x, t * z * z + c]])


def quaternion(m):
    """(x, y, z, w) of a rotation matrix (Shepperd's method: stable for every rotation)."""
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2 * math.sqrt(tr + 1)
        return ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4)
    i = int(np.argmax([m[0, 0], m[1, 1], m[2, 2]]))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2 * math.sqrt(1 + m[i, i] - m[j, j] - m[k, k])
    q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
    q[i], q[j], q[k] = s / 4, (m[j, i] + m[i, j]) / s, (m[k, i] + m[i, k]) / s
    return tuple(q)


def floats(text, default):
    return [float(v) for v in text.split()] if text else default


class Joint:
    def __init__(self, e):
        self.name, self.type = e.get("name"), e.get("type")
        self.parent, self.child = e.find("parent").get("link"), e.find("child").get("link")
        o = e.find("origin")
        self.xyz = np.array(floats(o.get("xyz") if o is not None else None, [0.0, 0.0, 0.0]))
        self.rot = rpy_matrix(*floats(o.get("rpy") if o is not None else None, [0.0, 0.0, 0.0]))
        a = e.find("axis")
        self.axis = np.array(floats(a.get("xyz") if a is not None else None, [1.0, 0.0, 0.0]))
        self.axis /= np.linalg.norm(self.axis)
        m = e.find("mimic")
        self.mimic = None if m is None else (m.get("joint"), float(m.get("multiplier", 1)), float(m.get("offset", 0)))

    def moves(self):
        return self.type not in ("fixed", "floating", "planar")

    def local(self, q):
        """(offset, rotation) of the child frame in the parent's at joint position `q`."""
        if self.type == "prismatic":
            return self.xyz + self.rot @ (self.axis * q), self.rot
        if self.type in ("revolute", "continuous"):
            return self.xyz, self.rot @ axis_matrix(self.axis, q)
        return self.xyz, self.rot


class Robot:
    def __init__(self, urdf):
        root = ET.fromstring(urdf)
        self.name = root.get("name")
        self.joints = [Joint(e) for e in root.findall("joint")]
        children = {j.child for j in self.joints}
        self.root = next(e.get("name") for e in root.findall("link") if e.get("name") not in children)

    def positions(self, given):
        """Every moving joint's position: `given`, mimics followed, the rest 0."""
        q = {j.name: float(given.get(j.name, 0.0)) for j in self.joints if j.moves()}
        for j in self.joints:
            if j.mimic and j.mimic[0] in q:
                q[j.name] = j.mimic[1] * q[j.mimic[0]] + j.mimic[2]
        return q

    def tf_messages(self, given, stamp):
        """(static, moving) TransformStamped lists, as robot_state_publisher publishes them."""
        from geometry_msgs.msg import TransformStamped
        q = self.positions(given)
        static, moving = [], []
        for j in self.joints:
            offset, rot = j.local(q.get(j.name, 0.0))
            t = TransformStamped()
            t.header.frame_id, t.header.stamp, t.child_frame_id = j.parent, stamp, j.child
            t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = map(float, offset)
            t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = map(float, quaternion(rot))
            (moving if j.moves() else static).append(t)
        return static, moving

    def poses(self, given, base=(np.zeros(3), np.eye(3))):
        """Each link's (origin, rotation) in the frame `base` puts the root link in."""
        q = self.positions(given)
        out = {self.root: base}
        pending = list(self.joints)
        while pending:
            ready = [j for j in pending if j.parent in out]
            if not ready:
                break
            for j in ready:
                o, r = out[j.parent]
                offset, rot = j.local(q.get(j.name, 0.0))
                out[j.child] = (o + r @ offset, r @ rot)
                pending.remove(j)
        return out
