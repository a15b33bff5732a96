"""Writes one RB-Kairos session (the CSVs of data/rb-kairos) as a rosbag2 MCAP bag, the way
a ROS 2 robot would have recorded it: the wheels as sensor_msgs/msg/JointState with the robot's real
joint names in a shuffled order (a JointState's order is not stable), velocities only (the source
has no positions), the base odometry as nav_msgs/msg/Odometry on /odom, the IMU as
sensor_msgs/msg/Imu on /imu/data (at its sensor stamps), and the localization either
as geometry_msgs/msg/PoseWithCovarianceStamped on /amcl_pose (--pose amcl) or as the /tf chain
map -> odom -> base_link with a static base_link -> laser (--pose tf).

Stamps follow the CSV reader of faultmon exactly: a wheel sample's header stamp is its sensor time, a
pose's header stamp is its recording time minus the 0.015 s recording delay and its log time the
recording time, so that the bag and the CSV must give the same replay.

usage: kairos_to_bag.py DATA_DIR SESSION OUT_BAG_DIR --pose amcl|tf [--seed N]
"""

import argparse
import csv
import math
import random
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

JOINTS = {
    "back_left": "robot_back_left_wheel_joint",
    "back_right": "robot_back_right_wheel_joint",
    "front_left": "robot_front_left_wheel_joint",
    "front_right": "robot_front_right_wheel_joint",
}
WHEELS = ["back_left", "back_right", "front_left", "front_right"]
DELAY_S = 0.015

ts = get_typestore(Stores.ROS2_HUMBLE)
T = ts.types
Time = T["builtin_interfaces/msg/Time"]
Header = T["std_msgs/msg/Header"]


def ns(t_s):
    return int(round(t_s * 1e9))


def header(stamp_ns, frame):
    return Header(stamp=Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=frame)


def quat(yaw):
    return T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def pose(x, y, yaw):
    P = T["geometry_msgs/msg/Pose"]
    return P(position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0), orientation=quat(yaw))


def rows(path):
    with open(path, newline="") as f:
        r = csv.reader(f)
        next(r)
        return [[float(v) for v in row] for row in r if row]


def compose(a, b):
    ax, ay, at = a
    bx, by, bt = b
    return (ax + math.cos(at) * bx - math.sin(at) * by, ay + math.sin(at) * bx + math.cos(at) * by, at + bt)


def inverse(a):
    x, y, t = a
    return (-math.cos(t) * x - math.sin(t) * y, math.sin(t) * x - math.cos(t) * y, -t)


def odom_at(odom, t_ns):
    """The odometry pose at t_ns: linear between neighbours, the nearest one outside."""
    stamps = [o[0] for o in odom]
    import bisect

    k = bisect.bisect_left(stamps, t_ns)
    if k < len(odom) and odom[k][0] == t_ns:
        return odom[k][1]
    if k == 0:
        return odom[0][1]
    if k >= len(odom):
        return odom[-1][1]
    (t0, a), (t1, b) = odom[k - 1], odom[k]
    f = (t_ns - t0) / (t1 - t0)
    dth = math.atan2(math.sin(b[2] - a[2]), math.cos(b[2] - a[2]))
    return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * dth)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("data")
    ap.add_argument("session")
    ap.add_argument("out")
    ap.add_argument("--pose", choices=["amcl", "tf"], required=True)
    ap.add_argument("--seed", type=int, default=7)
    a = ap.parse_args()
    data = Path(a.data)
    rng = random.Random(a.seed)
    msgs = []  # (log_ns, order, topic, message)

    for row in rows(data / f"{a.session}_wheels.csv"):
        t = ns(row[0])
        vel = dict(zip(WHEELS, row[5:9]))
        order = list(WHEELS)
        rng.shuffle(order)
        js = T["sensor_msgs/msg/JointState"](
            header=header(t, ""),
            name=[JOINTS[w] for w in order],
            position=np.array([], dtype=np.float64),
            velocity=np.array([vel[w] for w in order], dtype=np.float64),
            effort=np.array([], dtype=np.float64),
        )
        msgs.append((t + ns(DELAY_S), 0, "/joint_states", js))

    odom = []
    Odom = T["nav_msgs/msg/Odometry"]
    for row in rows(data / f"{a.session}_odom.csv"):
        t_bag, t = ns(row[0]), ns(row[1])
        odom.append((t, (row[2], row[3], row[4])))
        msg = Odom(
            header=header(t, "odom"),
            child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose(row[2], row[3], row[4]), covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](
                    linear=T["geometry_msgs/msg/Vector3"](x=row[5], y=row[6], z=0.0),
                    angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=row[7]),
                ),
                covariance=np.zeros(36),
            ),
        )
        msgs.append((t_bag, 1, "/odom", msg))

    TF = T["tf2_msgs/msg/TFMessage"]
    TS = T["geometry_msgs/msg/TransformStamped"]

    def transform(stamp, parent, child, p):
        tr = T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=p[0], y=p[1], z=0.0), rotation=quat(p[2])
        )
        return TS(header=header(stamp, parent), child_frame_id=child, transform=tr)

    poses = rows(data / f"{a.session}_robot_pose.csv")
    if a.pose == "tf":
        base_stamps = {t for t, _ in odom}
        for t, p in odom:
            msgs.append((t + ns(DELAY_S), 2, "/tf", TF(transforms=[transform(t, "odom", "base_link", p)])))
        prev = None
        for row in poses:
            t_bag = ns(row[0])
            stamp = ns(row[0] - DELAY_S)
            ob = odom_at(odom, stamp)
            if prev is not None and prev[0] == tuple(row[1:4]):
                # The localization repeated itself: the same chain, so that the composed pose
                # repeats bit for bit, as the CSV's does (faultmon merges exact repeats).
                ob = prev[1]
            prev = (tuple(row[1:4]), ob)
            if stamp not in base_stamps:
                # odom -> base_link at exactly the localization's stamp, so that the chain
                # composes to the recorded pose without interpolation.
                base_stamps.add(stamp)
                msgs.append((t_bag, 2, "/tf", TF(transforms=[transform(stamp, "odom", "base_link", ob)])))
            mo = compose((row[1], row[2], row[3]), inverse(ob))
            msgs.append((t_bag, 3, "/tf", TF(transforms=[transform(stamp, "map", "odom", mo)])))
        first = msgs[0][0] if msgs else 0
        static = TF(transforms=[transform(ns(1.0), "base_link", "laser", (0.3, 0.0, 0.0))])
        msgs.append((min(m[0] for m in msgs) if msgs else first, -1, "/tf_static", static))
    else:
        PWC = T["geometry_msgs/msg/PoseWithCovarianceStamped"]
        for row in poses:
            t_bag = ns(row[0])
            stamp = ns(row[0] - DELAY_S)
            cov = np.zeros(36)
            cov[0] = cov[7] = 0.0025
            cov[35] = 0.0007
            m = PWC(
                header=header(stamp, "map"),
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose(row[1], row[2], row[3]), covariance=cov),
            )
            msgs.append((t_bag, 3, "/amcl_pose", m))

    imu_path = data / f"{a.session}_imu.csv"
    if imu_path.exists():
        Imu = T["sensor_msgs/msg/Imu"]
        V3 = T["geometry_msgs/msg/Vector3"]
        for row in rows(imu_path):
            m = Imu(
                header=header(ns(row[1]), "imu_link"),
                orientation=quat(0.0),
                orientation_covariance=np.zeros(9),
                angular_velocity=V3(x=row[2], y=row[3], z=row[4]),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=V3(x=row[5], y=row[6], z=row[7]),
                linear_acceleration_covariance=np.zeros(9),
            )
            msgs.append((ns(row[0]), 4, "/imu/data", m))

    types = {
        "/imu/data": "sensor_msgs/msg/Imu",
        "/joint_states": "sensor_msgs/msg/JointState",
        "/odom": "nav_msgs/msg/Odometry",
        "/amcl_pose": "geometry_msgs/msg/PoseWithCovarianceStamped",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/tf_static": "tf2_msgs/msg/TFMessage",
    }
    msgs.sort(key=lambda m: (m[0], m[1]))
    with Writer(Path(a.out), version=8, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for topic in sorted({m[2] for m in msgs}):
            conns[topic] = w.add_connection(topic, types[topic], typestore=ts)
        for log_ns, _, topic, m in msgs:
            w.write(conns[topic], log_ns, ts.serialize_cdr(m, types[topic]))


if __name__ == "__main__":
    main()
