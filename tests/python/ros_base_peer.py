"""A closed loop around faultmon-ros, sharing no code with the project (Cyclone DDS from Python,
the ROS 2 messages as IDL under their DDS type names):

- a stand-in for twist_mux, written from its documented semantics: inputs with a priority and a
  timeout, locks that mask inputs of a strictly lower priority, a lock engaged while its last
  message said true or (timeout > 0) while it is silent for its timeout (and until its first
  message), the highest active unmasked input forwarded to the output on each of its messages;
  its parameters (topics.<n>.{topic,timeout,priority}, locks.<n>.{...}, use_stamped) served over
  the ROS 2 parameter services (list_parameters, get_parameters; rmw_cyclonedds framing);
- a differential base (radius 0.08 m, half width 0.2 m) that integrates the command it receives
  into wheel motion and a pose, with a command timeout of 0.5 s like diff_drive_controller and a
  deceleration of 2 m/s²: JointState (velocities) at 50 Hz, PoseWithCovarianceStamped at 20 Hz;
- a command source at 10 Hz like nav2's controller (0.4 m/s, 0.3 rad/s).

It prints one JSON line per event:
  {"t": S, "lock": B}                       the lock changed (as the peer read it)
  {"t": S, "diag": L, "message": M, "values": {...}}   a change of level or message
  {"t": S, "base_cmd_zero": true}            the base received a zero command after a non-zero one
  {"t": S, "base_timeout": true}             the base's own command timeout stopped it
  {"t": S, "still": true, "stamp": S}        the first wheel sample with every wheel slower than
                                              0.05 rad/s after motion (its stamp, session time)
  {"t": S, "moving": true}                   the wheels turn again
  {"t": S, "reset": B, "message": M}         a reset's reply
  {"t": 0, "ready": true, "start_epoch": E}
  {"t": S, "tick": true}                     every 0.5 s (so that a reader can act at a time)

usage: ros_base_peer.py --domain ID [--duration S] [--scale EPS@T] [--repair T] [--reset-at T]
       [--nav-zero T:S] [--lock-priority P] [--lock-timeout S] [--stop-priority P] [--no-stop-input]
       [--nav-priority P] [--second-base-writer] [--pose-gaps P:G]
"""

import argparse
import json
import math
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ros_msgs import *  # noqa: F401,F403 (the ROS 2 messages as IDL)


R = 0.08
B = 0.2
STILL = 0.05


def emit(obj):
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def stamp(t):
    ns = int(round(t * 1e9))
    return Time(sec=ns // 10**9, nanosec=ns % 10**9)


def pv(v):
    z = dict(bool_value=False, integer_value=0, double_value=0.0, string_value="", byte_array_value=[],
             bool_array_value=[], integer_array_value=[], double_array_value=[], string_array_value=[])
    if isinstance(v, bool):
        return ParameterValue(type=1, **{**z, "bool_value": v})
    if isinstance(v, int):
        return ParameterValue(type=2, **{**z, "integer_value": v})
    if isinstance(v, float):
        return ParameterValue(type=3, **{**z, "double_value": v})
    if isinstance(v, str):
        return ParameterValue(type=4, **{**z, "string_value": v})
    return ParameterValue(type=0, **z)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--scale", help="EPS@T: the left wheel reports (1 + EPS) of its speed from T")
    ap.add_argument("--repair", type=float, help="T: the left wheel reports right again from T")
    ap.add_argument("--reset-at", type=float, action="append", default=[])
    ap.add_argument("--nav-zero", help="T:S: the command source sends zeros for S seconds from T")
    ap.add_argument("--lock-priority", type=int, default=254)
    ap.add_argument("--lock-timeout", type=float, default=0.2)
    ap.add_argument("--stop-priority", type=int, default=255)
    ap.add_argument("--no-stop-input", action="store_true")
    ap.add_argument("--nav-priority", type=int, default=10)
    ap.add_argument("--second-base-writer", action="store_true")
    ap.add_argument("--pose-gaps", help="P:G: no pose for G seconds every P seconds (a stop each, no reset needed)")
    args = ap.parse_args()
    gaps = None
    if args.pose_gaps:
        a, b = args.pose_gaps.split(":")
        gaps = (float(a), float(b))

    eps, eps_t = (0.0, 1e9)
    if args.scale:
        e, t = args.scale.split("@")
        eps, eps_t = float(e), float(t)
    nav_zero = None
    if args.nav_zero:
        a, b = args.nav_zero.split(":")
        nav_zero = (float(a), float(a) + float(b))

    dp = DomainParticipant(args.domain)
    rel = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    w_joints = DataWriter(dp, Topic(dp, "rt/joint_states", JointState), rel)
    w_pose = DataWriter(dp, Topic(dp, "rt/amcl_pose", PoseWithCovarianceStamped), rel)
    w_nav = DataWriter(dp, Topic(dp, "rt/cmd_vel_nav", Twist), rel)
    w_out = DataWriter(dp, Topic(dp, "rt/cmd_vel", Twist), rel)
    w_other = DataWriter(dp, Topic(dp, "rt/cmd_vel", Twist), rel) if args.second_base_writer else None
    r_out = DataReader(dp, Topic(dp, "rt/cmd_vel", Twist), rel)
    r_nav = DataReader(dp, Topic(dp, "rt/cmd_vel_nav", Twist), rel)
    r_stop = DataReader(dp, Topic(dp, "rt/faultmon/cmd_vel_stop", Twist), rel)
    r_lock = DataReader(dp, Topic(dp, "rt/faultmon/lock", Bool), rel)
    r_diag = DataReader(dp, Topic(dp, "rt/diagnostics", DiagnosticArray), rel)
    rq_list = DataReader(dp, Topic(dp, "rq/twist_mux/list_parametersRequest", ListRequest), rel)
    rr_list = DataWriter(dp, Topic(dp, "rr/twist_mux/list_parametersReply", ListResponse), rel)
    rq_get = DataReader(dp, Topic(dp, "rq/twist_mux/get_parametersRequest", GetRequest), rel)
    rr_get = DataWriter(dp, Topic(dp, "rr/twist_mux/get_parametersReply", GetResponse), rel)
    w_reset = DataWriter(dp, Topic(dp, "rq/faultmon/resetRequest", TriggerRequest), rel)
    r_reset = DataReader(dp, Topic(dp, "rr/faultmon/resetReply", TriggerResponse), rel)

    # twist_mux's configuration, as its parameters.
    params = {
        "use_stamped": False,
        "topics.navigation.topic": "cmd_vel_nav",
        "topics.navigation.timeout": 0.5,
        "topics.navigation.priority": args.nav_priority,
        "locks.faultmon.topic": "/faultmon/lock",
        "locks.faultmon.timeout": args.lock_timeout,
        "locks.faultmon.priority": args.lock_priority,
    }
    if not args.no_stop_input:
        params["topics.faultmon_stop.topic"] = "/faultmon/cmd_vel_stop"
        params["topics.faultmon_stop.timeout"] = 0.2
        params["topics.faultmon_stop.priority"] = args.stop_priority
    inputs = {"navigation": {"reader": r_nav, "timeout": 0.5, "priority": args.nav_priority, "last": None, "msg": None}}
    if not args.no_stop_input:
        inputs["faultmon_stop"] = {"reader": r_stop, "timeout": 0.2, "priority": args.stop_priority, "last": None, "msg": None}
    lock = {"timeout": args.lock_timeout, "priority": args.lock_priority, "last": None, "value": False}

    time.sleep(1.5)
    start = time.time() + 0.2
    emit({"t": 0.0, "ready": True, "start_epoch": start})

    # The base.
    v = w = 0.0
    target = (0.0, 0.0)
    last_cmd = None
    x = y = th = 0.0
    sim_t = 0.0
    dt = 0.005
    next_js = next_pose = next_nav = 0.0
    last_lock_printed = None
    last_diag = None
    resets = sorted(args.reset_at)
    reset_seq = 0
    my_guid = [7, 7, 7, 7, 1, 2, 3, 4]
    moving = False
    prev_nonzero = False
    timed_out = False

    def locked(now):
        if lock["last"] is None:
            return lock["timeout"] > 0
        if lock["value"]:
            return True
        return lock["timeout"] > 0 and now - lock["last"] > lock["timeout"]

    def active(i, now):
        return i["last"] is not None and (i["timeout"] <= 0 or now - i["last"] <= i["timeout"])

    next_tick = 0.5
    while True:
        now = time.time() - start
        if now > args.duration:
            break
        if now >= next_tick:
            next_tick += 0.5
            emit({"t": round(now, 4), "tick": True})
        # twist_mux: the lock, then each input's messages in arrival order.
        for s in r_lock.take(N=100):
            if isinstance(s, Bool):
                lock["last"] = now
                lock["value"] = bool(s.data)
                if s.data != last_lock_printed:
                    last_lock_printed = bool(s.data)
                    emit({"t": round(now, 4), "lock": bool(s.data)})
        mask = lock["priority"] if locked(now) else -1
        for name, i in inputs.items():
            for s in i["reader"].take(N=100):
                if not isinstance(s, Twist):
                    continue
                i["last"] = now
                i["msg"] = s
                if i["priority"] < mask:
                    continue
                higher = [o for o in inputs.values() if o is not i and active(o, now)
                          and o["priority"] > i["priority"] and o["priority"] >= mask]
                if not higher:
                    w_out.write(s)
        if w_other is not None and int(now * 10) != int((now - dt) * 10):
            w_other.write(Twist(linear=Vector3(x=0.3, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=0.0)))
        # The base: its command, its timeout, its deceleration.
        for s in r_out.take(N=100):
            if isinstance(s, Twist):
                last_cmd = now
                target = (s.linear.x, s.angular.z)
                nonzero = target != (0.0, 0.0)
                if prev_nonzero and not nonzero:
                    emit({"t": round(now, 4), "base_cmd_zero": True})
                prev_nonzero = nonzero
                timed_out = False
        if last_cmd is not None and now - last_cmd > 0.5 and not timed_out:
            timed_out = True
            if target != (0.0, 0.0):
                emit({"t": round(now, 4), "base_timeout": True})
            target = (0.0, 0.0)
            prev_nonzero = False
        while sim_t < now:
            tv, tw = target
            acc = 2.0 * dt
            v += max(-acc, min(acc, tv - v))
            w += max(-acc / B, min(acc / B, tw - w))
            x += v * math.cos(th) * dt
            y += v * math.sin(th) * dt
            th += w * dt
            sim_t += dt
            wall = start + sim_t
            if sim_t >= next_js:
                next_js += 0.02
                left = (v - w * B) / R
                right = (v + w * B) / R
                reported = left * (1.0 + eps) if eps_t <= sim_t < (args.repair or 1e9) else left
                w_joints.write(JointState(header=Header(stamp=stamp(wall), frame_id=""),
                                          name=["left", "right"], position=[], velocity=[reported, right], effort=[]))
                still = abs(left) < STILL and abs(right) < STILL
                if moving and still:
                    moving = False
                    emit({"t": round(now, 4), "still": True, "stamp": round(sim_t, 4)})
                elif not moving and not still:
                    moving = True
                    emit({"t": round(now, 4), "moving": True, "stamp": round(sim_t, 4)})
            if sim_t >= next_pose:
                next_pose += 0.05
                if gaps and sim_t >= gaps[0] and (sim_t % gaps[0]) < gaps[1]:
                    continue
                q = Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * th), w=math.cos(0.5 * th))
                w_pose.write(PoseWithCovarianceStamped(
                    header=Header(stamp=stamp(wall - 0.01), frame_id="map"),
                    pose=PoseWithCovariance(pose=Pose(position=Point(x=x, y=y, z=0.0), orientation=q),
                                            covariance=[0.0] * 36)))
        # The command source, at 10 Hz.
        if now >= next_nav:
            next_nav += 0.1
            zero = nav_zero is not None and nav_zero[0] <= now < nav_zero[1]
            w_nav.write(Twist(linear=Vector3(x=0.0 if zero else 0.4, y=0.0, z=0.0),
                              angular=Vector3(x=0.0, y=0.0, z=0.0 if zero else 0.3)))
        # twist_mux's parameter services.
        for s in rq_list.take(N=10):
            if isinstance(s, ListRequest):
                names = [n for n in params if any(n.startswith(p) for p in s.prefixes)] if s.prefixes else list(params)
                rr_list.write(ListResponse(guid=s.guid, seq_high=s.seq_high, seq_low=s.seq_low,
                                           result=ListParametersResult(names=names, prefixes=[])))
        for s in rq_get.take(N=10):
            if isinstance(s, GetRequest):
                rr_get.write(GetResponse(guid=s.guid, seq_high=s.seq_high, seq_low=s.seq_low,
                                         values=[pv(params.get(n)) for n in s.names]))
        # Listening.
        for s in r_diag.take(N=100):
            if isinstance(s, DiagnosticArray):
                for st in s.status:
                    values = {kv.key: kv.value for kv in st.values}
                    key = (int(st.level), st.message, values.get("last_stop"))
                    if key != last_diag:
                        last_diag = key
                        emit({"t": round(now, 4), "diag": int(st.level), "message": st.message, "values": values})
        for s in r_reset.take(N=10):
            if isinstance(s, TriggerResponse) and list(s.guid) == my_guid:
                emit({"t": round(now, 4), "reset": bool(s.success), "message": s.message})
        while resets and now >= resets[0]:
            resets.pop(0)
            reset_seq += 1
            w_reset.write(TriggerRequest(guid=my_guid, seq_high=0, seq_low=reset_seq, structure_needs_at_least_one_member=0))
            emit({"t": round(now, 4), "reset_requested": reset_seq})
        time.sleep(0.002)
    emit({"t": round(time.time() - start, 4), "done": True})


if __name__ == "__main__":
    main()
