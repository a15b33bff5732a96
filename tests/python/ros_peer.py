"""An independent ROS 2 peer for faultmon-ros, sharing no code with the project: Cyclone DDS
(the DDS of rmw_cyclonedds_cpp, through its Python binding) with the ROS 2 messages declared
as IDL structs under their ROS 2 DDS type names, as any ROS 2 node would put them on the wire.

It publishes one RB-Kairos session (the CSVs of data/rb-kairos) in real time, re-stamped on
the system clock as a live robot stamps its messages: the wheels as sensor_msgs/msg/JointState
(the robot's real joint names, in a shuffled order, velocities only, as the source has them),
the localization as geometry_msgs/msg/PoseWithCovarianceStamped on /amcl_pose or as the /tf
chain map -> odom -> base_link (with a static base_link -> laser on /tf_static), the IMU as
sensor_msgs/msg/Imu. It reads the lock (std_msgs/msg/Bool) and /diagnostics, and calls the
reset service (std_srvs/srv/Trigger, rmw_cyclonedds framing), printing one JSON line per event:

  {"t": S, "lock": true|false}                     every lock message
  {"t": S, "diag": LEVEL, "message": M, "values": {...}}   every change of level or message
  {"t": S, "reset": true|false, "message": M}      the reply to a reset
  {"t": 0, "ready": true, "start_epoch": E}       once the writers exist (E: session time 0)

t is seconds since the start of the session's replay (its first message).

A second, foreign participant (its own DomainParticipant, so its own GUID prefix, as a laptop
on the robot's network would be) can attack: --foreign-reset-at T (a Trigger request),
--foreign-lock-false T (std_msgs/Bool false on the lock at 200 Hz from T), --foreign-stop-cmd T
(a non-zero geometry_msgs/Twist on faultmon's stop topic at 50 Hz from T), --foreign-joints T
(a healthy copy of the wheels, unscaled, 5 ms behind the robot's, from T), --arm-joints (an
arm's joint_state broadcaster on /joint_states, other joints only, from the start). --pause T:S
holds the robot still for S seconds from T (wheels at zero speed, the pose unchanged, the gyro
at zero), the rest of the session after it.

  {"t": S, "foreign_reset": true|false, "message": M}   the reply to a foreign reset
  {"t": S, "foreign_guid": G, "what": W}                  a foreign writer's GUID

usage: ros_peer.py --data DIR --session NAME --domain ID [--pose amcl|tf] [--duration S]
       [--scale WHEEL:EPS@T] [--drop-joint NAME@T] [--future S@T] [--stamp-step S@T]
       [--wrong-joint-type] [--reset-at T ...] [--listen S] [--pause T:S ...]
       [--foreign-reset-at T ...] [--foreign-lock-false T] [--foreign-stop-cmd T] [--foreign-joints T] [--arm-joints]
"""

import argparse
import csv
import json
import math
import random
import sys
import time
from dataclasses import dataclass, field

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ros_msgs import *  # noqa: F401,F403 (the ROS 2 messages as IDL)


JOINTS = {
    "back_left": "robot_back_left_wheel_joint",
    "back_right": "robot_back_right_wheel_joint",
    "front_left": "robot_front_left_wheel_joint",
    "front_right": "robot_front_right_wheel_joint",
}
WHEELS = ["back_left", "back_right", "front_left", "front_right"]
DELAY_S = 0.015


def rows(path):
    with open(path, newline="") as f:
        r = csv.reader(f)
        next(r)
        return [[float(v) for v in row] for row in r if row]


def stamp(t):
    ns = int(round(t * 1e9))
    return Time(sec=ns // 10**9, nanosec=ns % 10**9)


def quat(yaw):
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def at(spec):
    """'VALUE@T' -> (VALUE, T)."""
    v, t = spec.split("@")
    return v, float(t)


def emit(obj):
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", required=True)
    ap.add_argument("--session", required=True)
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--pose", choices=["amcl", "tf"], default="amcl")
    ap.add_argument("--duration", type=float, default=1e9)
    ap.add_argument("--scale", help="WHEEL:EPS@T: the wheel's rates times (1 + EPS) from T")
    ap.add_argument("--drop-joint", help="JOINT@T: the joint left out of every JointState from T")
    ap.add_argument("--future", help="S@T: every stamp S seconds ahead from T")
    ap.add_argument("--stamp-step", help="S@T: every stamp S seconds later from T, session time or an epoch (a clock step)")
    ap.add_argument("--wrong-joint-type", action="store_true", help="/joint_states as std_msgs/String")
    ap.add_argument("--no-pose", action="store_true")
    ap.add_argument("--reset-at", type=float, action="append", default=[])
    ap.add_argument("--listen", type=float, default=1.0, help="seconds to keep listening after the data")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--pause", action="append", default=[], help="T:S: stand still S seconds from T")
    ap.add_argument("--foreign-reset-at", type=float, action="append", default=[])
    ap.add_argument("--foreign-lock-false", type=float)
    ap.add_argument("--foreign-stop-cmd", type=float)
    ap.add_argument("--foreign-joints", type=float)
    ap.add_argument("--arm-joints", action="store_true")
    args = ap.parse_args()

    rng = random.Random(args.seed)
    base = f"{args.data}/{args.session}"
    wheels = rows(f"{base}_wheels.csv")
    poses = rows(f"{base}_robot_pose.csv")
    imu = rows(f"{base}_imu.csv")
    t0 = wheels[0][0]

    scale = None
    if args.scale:
        v, ts = at(args.scale)
        w, eps = v.split(":")
        scale = (WHEELS.index(w), float(eps), ts)
    drop = at(args.drop_joint) if args.drop_joint else None
    future = (float(at(args.future)[0]), at(args.future)[1]) if args.future else None
    step = (float(at(args.stamp_step)[0]), at(args.stamp_step)[1]) if args.stamp_step else None

    # Events in session time: (t_csv, kind, row).
    events = [(r[0], "wheels", r) for r in wheels]
    events += [(r[0], "pose", r) for r in poses]
    events += [(r[1], "imu", r) for r in imu]
    events.sort(key=lambda e: e[0])

    # Pauses: the session after T is shifted by S; in between, the robot stands still where it
    # was at T (zero wheel speeds, the last pose, a still gyro), at the session's own rates.
    for spec in sorted(args.pause, key=lambda p: float(p.split(":")[0])):
        pt, ps = (float(v) for v in spec.split(":"))
        at_csv = t0 + pt
        last = {}
        for e in events:
            if e[0] >= at_csv:
                break
            last[e[1]] = e[2]
        shifted = [(e[0] + ps, e[1], e[2]) if e[0] >= at_csv else e for e in events]
        still = []
        periods = {"wheels": 0.02, "pose": 0.1, "imu": 0.01}
        for kind, row in last.items():
            k = 0
            while k * periods[kind] < ps:
                tt = at_csv + k * periods[kind]
                r = list(row)
                if kind == "wheels":
                    r[0] = tt
                    for i in range(5, 9):
                        r[i] = 0.0
                elif kind == "pose":
                    r[0] = tt
                else:
                    r[1] = tt
                    r[2] = r[3] = r[4] = 0.0
                still.append((tt, kind, r))
                k += 1
        events = sorted(shifted + still, key=lambda e: e[0])

    dp = DomainParticipant(args.domain)
    reliable = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    latched = Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.TransientLocal,
        Policy.History.KeepLast(10),
    )
    if args.wrong_joint_type:
        w_joints = DataWriter(dp, Topic(dp, "rt/joint_states", String), reliable)
    else:
        w_joints = DataWriter(dp, Topic(dp, "rt/joint_states", JointState), reliable)
    w_imu = DataWriter(dp, Topic(dp, "rt/imu/data", Imu), reliable)
    if args.pose == "amcl":
        w_pose = DataWriter(dp, Topic(dp, "rt/amcl_pose", PoseWithCovarianceStamped), latched)
    else:
        w_tf = DataWriter(dp, Topic(dp, "rt/tf", TFMessage), reliable)
        w_tf_static = DataWriter(dp, Topic(dp, "rt/tf_static", TFMessage), latched)
    r_lock = DataReader(dp, Topic(dp, "rt/faultmon/lock", Bool), reliable)
    r_diag = DataReader(dp, Topic(dp, "rt/diagnostics", DiagnosticArray), reliable)
    w_reset = DataWriter(dp, Topic(dp, "rq/faultmon/resetRequest", TriggerRequest), reliable)
    r_reset = DataReader(dp, Topic(dp, "rr/faultmon/resetReply", TriggerResponse), reliable)
    my_guid = [rng.randrange(256) for _ in range(8)]
    reset_seq = 0

    # The foreign participant: another process on the network, as far as DDS can tell.
    fdp = DomainParticipant(args.domain)
    f_reset = DataWriter(fdp, Topic(fdp, "rq/faultmon/resetRequest", TriggerRequest), reliable)
    f_reset_r = DataReader(fdp, Topic(fdp, "rr/faultmon/resetReply", TriggerResponse), reliable)
    f_lock = None  # created at --foreign-lock-false T: a forger who joins mid-session
    f_stop = None  # created at --foreign-stop-cmd T: a driver above every lock in twist_mux
    next_f_stop = 0.0
    f_joints = DataWriter(fdp, Topic(fdp, "rt/joint_states", JointState), reliable) if args.foreign_joints is not None else None
    a_joints = DataWriter(fdp, Topic(fdp, "rt/joint_states", JointState), reliable) if args.arm_joints else None
    f_guid = [rng.randrange(256) for _ in range(8)]
    f_seq = 0
    f_resets = sorted(args.foreign_reset_at)
    next_f_lock = 0.0
    next_arm = 0.0
    pending_f_joints = []
    for w, what in [(f_joints, "joints"), (a_joints, "arm"), (f_reset, "reset")]:
        if w is not None:
            emit({"t": 0.0, "foreign_guid": str(w.guid), "what": what})

    # Discovery before the first message (the adapter subscribes once it sees the pose topic).
    time.sleep(1.5)
    start = time.time() + 0.2
    emit({"t": 0.0, "ready": True, "start_epoch": start})
    # A time given as an epoch (the tests' clock-step instant) becomes session time.
    if step and step[1] > 1e9:
        step = (step[0], step[1] - start)
    if args.pose == "tf":
        static = TransformStamped(
            header=Header(stamp=stamp(start), frame_id="base_link"),
            child_frame_id="laser",
            transform=Transform(translation=Vector3(x=0.3, y=0.0, z=0.2), rotation=quat(0.0)),
        )
        w_tf_static.write(TFMessage(transforms=[static]))

    angle = 0.0
    last_diag = None
    resets = sorted(args.reset_at)
    end_s = min(events[-1][0] - t0, args.duration)

    def listen(now_s):
        nonlocal last_diag
        for s in r_lock.take(N=1000):
            if isinstance(s, Bool):
                emit({"t": round(now_s, 4), "lock": bool(s.data)})
        for s in r_diag.take(N=100):
            if isinstance(s, DiagnosticArray):
                for st in s.status:
                    values = {kv.key: kv.value for kv in st.values}
                    key = (int(st.level), st.message, values.get("wheel"))
                    if key != last_diag:
                        last_diag = key
                        emit({"t": round(now_s, 4), "diag": int(st.level), "message": st.message, "values": values, "hardware_id": st.hardware_id})
        for s in r_reset.take(N=10):
            if isinstance(s, TriggerResponse) and list(s.guid) == my_guid:
                emit({"t": round(now_s, 4), "reset": bool(s.success), "message": s.message})
        for s in f_reset_r.take(N=10):
            if isinstance(s, TriggerResponse) and list(s.guid) == f_guid:
                emit({"t": round(now_s, 4), "foreign_reset": bool(s.success), "message": s.message})

    def foreign(now_s):
        nonlocal f_seq, next_f_lock, next_arm, f_lock, f_stop, next_f_stop
        while f_resets and now_s >= f_resets[0]:
            f_resets.pop(0)
            f_seq += 1
            f_reset.write(TriggerRequest(guid=f_guid, seq_high=0, seq_low=f_seq, structure_needs_at_least_one_member=0))
            emit({"t": round(now_s, 4), "foreign_reset_requested": f_seq})
        if f_lock is None and args.foreign_lock_false is not None and now_s >= args.foreign_lock_false:
            f_lock = DataWriter(fdp, Topic(fdp, "rt/faultmon/lock", Bool), reliable)
            emit({"t": round(now_s, 4), "foreign_guid": str(f_lock.guid), "what": "lock"})
        if f_stop is None and args.foreign_stop_cmd is not None and now_s >= args.foreign_stop_cmd:
            f_stop = DataWriter(fdp, Topic(fdp, "rt/faultmon/cmd_vel_stop", Twist), reliable)
            emit({"t": round(now_s, 4), "foreign_guid": str(f_stop.guid), "what": "stop"})
        if f_stop is not None and now_s >= next_f_stop:
            f_stop.write(Twist(linear=Vector3(x=0.5, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=0.0)))
            next_f_stop = now_s + 0.02
        if f_lock is not None and now_s >= next_f_lock:
            f_lock.write(Bool(data=False))
            next_f_lock = now_s + 0.005
        if a_joints is not None and now_s >= next_arm:
            a_joints.write(JointState(header=Header(stamp=stamp(time.time()), frame_id=""),
                                      name=["arm_joint_1", "arm_joint_2"], position=[0.1, 0.2],
                                      velocity=[0.0, 0.0], effort=[]))
            next_arm = now_s + 0.02
        while pending_f_joints and time.time() >= pending_f_joints[0][0]:
            f_joints.write(pending_f_joints.pop(0)[1])

    def reset(now_s):
        nonlocal reset_seq
        reset_seq += 1
        w_reset.write(TriggerRequest(guid=my_guid, seq_high=0, seq_low=reset_seq, structure_needs_at_least_one_member=0))
        emit({"t": round(now_s, 4), "reset_requested": reset_seq})

    k = 0
    while True:
        now_s = time.time() - start
        while resets and now_s >= resets[0]:
            resets.pop(0)
            reset(now_s)
        foreign(now_s)
        if k < len(events) and events[k][0] - t0 <= end_s:
            t_csv, kind, r = events[k]
            rel = t_csv - t0
            if rel > now_s:
                listen(now_s)
                time.sleep(min(rel - now_s, 0.005))
                continue
            k += 1
            shift = 0.0
            if future and rel >= future[1]:
                shift += future[0]
            if step and rel >= step[1]:
                shift += step[0]
            wall = start + rel + shift
            if kind == "wheels":
                rates = r[5:9]
                if scale and rel >= scale[2]:
                    rates = list(rates)
                    rates[scale[0]] *= 1.0 + scale[1]
                if args.wrong_joint_type:
                    w_joints.write(String(data="not a JointState"))
                    continue
                order = list(range(4))
                rng.shuffle(order)
                names = [JOINTS[WHEELS[i]] for i in order]
                vel = [rates[i] for i in order]
                if drop and rel >= drop[1]:
                    keep = [j for j, n in enumerate(names) if n != drop[0]]
                    names = [names[j] for j in keep]
                    vel = [vel[j] for j in keep]
                w_joints.write(
                    JointState(
                        header=Header(stamp=stamp(wall), frame_id=""),
                        name=names,
                        position=[],
                        velocity=vel,
                        effort=[],
                    )
                )
                if f_joints is not None and rel >= args.foreign_joints:
                    # The healthy copy: the recording's own rates, 5 ms behind, stamped 5 ms later.
                    healthy = JointState(
                        header=Header(stamp=stamp(wall + 0.005), frame_id=""),
                        name=[JOINTS[w] for w in WHEELS],
                        position=[],
                        velocity=list(r[5:9]),
                        effort=[],
                    )
                    pending_f_joints.append((time.time() + 0.005, healthy))
            elif kind == "pose" and not args.no_pose:
                x, y, yaw = r[1], r[2], r[3]
                ps = stamp(wall - DELAY_S)
                if args.pose == "amcl":
                    w_pose.write(
                        PoseWithCovarianceStamped(
                            header=Header(stamp=ps, frame_id="map"),
                            pose=PoseWithCovariance(
                                pose=Pose(position=Point(x=x, y=y, z=0.0), orientation=quat(yaw)),
                                covariance=[0.0] * 36,
                            ),
                        )
                    )
                else:
                    # map -> odom carries the localization; odom -> base_link the identity at
                    # the same stamp and just after it (so that the chain composes at once).
                    tfs = [
                        TransformStamped(
                            header=Header(stamp=ps, frame_id="odom"),
                            child_frame_id="base_link",
                            transform=Transform(translation=Vector3(x=0.0, y=0.0, z=0.0), rotation=quat(0.0)),
                        ),
                        TransformStamped(
                            header=Header(stamp=ps, frame_id="map"),
                            child_frame_id="odom",
                            transform=Transform(translation=Vector3(x=x, y=y, z=0.0), rotation=quat(yaw)),
                        ),
                    ]
                    w_tf.write(TFMessage(transforms=tfs))
            elif kind == "imu":
                w_imu.write(
                    Imu(
                        header=Header(stamp=stamp(wall), frame_id="imu_link"),
                        orientation=quat(0.0),
                        orientation_covariance=[0.0] * 9,
                        angular_velocity=Vector3(x=r[2], y=r[3], z=r[4]),
                        angular_velocity_covariance=[0.0] * 9,
                        linear_acceleration=Vector3(x=r[5], y=r[6], z=r[7]),
                        linear_acceleration_covariance=[0.0] * 9,
                    )
                )
            continue
        # The data is over: keep listening (and resetting) for a while.
        if now_s > end_s + args.listen and not resets and not f_resets:
            break
        foreign(now_s)
        listen(now_s)
        time.sleep(0.002)
    listen(time.time() - start)
    emit({"t": round(time.time() - start, 4), "done": True})


if __name__ == "__main__":
    main()
