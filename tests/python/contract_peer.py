"""A robot's publishers and a motor controller's reader written in Python against the message
contract alone (README, "The message contract"), with the iceoryx2 Python package and ctypes:
no faultmon code. The integration test `python_interop` runs it beside the real daemon.

It publishes a robot driving straight ahead: encoders at 100 Hz and poses at 10 Hz (and, with
`--imu`, IMU samples at 100 Hz), each sample followed by a notification on the event service of
the same name, on the services the test names (`--encoder-service` … `--safety-service`, as the
daemon's config derives them: this file hard-codes none). From `--fault-at` seconds one wheel
reports (1 + eps) of its travel; from `--jump-at` seconds the localization is 0.3 m off along x.
It reads the safety service, judges each state as the
contract says a motor controller must (`SafetyJudge`, the algorithm in include/faultmon.h), and
prints `STATE <state> <cause> allowed=<0|1> <min_probability>` whenever one of them changes.
"""

import argparse
import ctypes
import time

import iceoryx2 as iox2


class EncoderSample(ctypes.Structure):
    _fields_ = [
        ("stamp_ns", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("wheel_count", ctypes.c_uint32),
        ("_reserved", ctypes.c_uint32),
        ("position_rad", ctypes.c_double * 8),
    ]

    @staticmethod
    def type_name() -> str:
        return "faultmon.EncoderSample.v1"


class PoseSample(ctypes.Structure):
    _fields_ = [
        ("stamp_ns", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("x_m", ctypes.c_double),
        ("y_m", ctypes.c_double),
        ("theta_rad", ctypes.c_double),
        ("flags", ctypes.c_uint32),
        ("_reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "faultmon.PoseSample.v1"


class ImuSample(ctypes.Structure):
    _fields_ = [
        ("stamp_ns", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("angular_velocity_rad_s", ctypes.c_double * 3),
        ("linear_acceleration_m_s2", ctypes.c_double * 3),
        ("flags", ctypes.c_uint32),
        ("_reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "faultmon.ImuSample.v1"


class SafetyState(ctypes.Structure):
    _fields_ = [
        ("stamp_ns", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("input_stamp_ns", ctypes.c_uint64),
        ("state", ctypes.c_uint32),
        ("cause", ctypes.c_uint32),
        ("min_probability", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "faultmon.SafetyState.v1"


def now_ns() -> int:
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


FUTURE_TOLERANCE_NS = 5_000_000
ESTABLISHED_AFTER = 2


class SafetyJudge:
    """The newest state received (arrival order), from an established publisher, stamped
    neither in the future nor beyond the timeout: only then is motion allowed."""

    def __init__(self, timeout_ns: int):
        self.timeout_ns = timeout_ns
        self.latest = None
        self.publisher = None
        self.streak = 0

    def take(self, state: SafetyState, publisher: int) -> None:
        in_order = (
            self.publisher == publisher
            and self.latest is not None
            and state.seq > self.latest[0]
            and state.stamp_ns > self.latest[1]
        )
        self.streak = self.streak + 1 if in_order else 1
        self.publisher = publisher
        self.latest = (state.seq, state.stamp_ns, state.state, state.cause)

    def motion_allowed(self, now: int) -> bool:
        if self.latest is None:
            return False
        _, stamp, st, _ = self.latest
        return (
            st == 0
            and self.streak >= ESTABLISHED_AFTER
            and stamp <= now + FUTURE_TOLERANCE_NS
            and now - stamp <= self.timeout_ns
        )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--root-path", required=True)
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--wheel-rates", required=True, help="rad per metre forward, comma-separated")
    ap.add_argument("--speed", type=float, default=0.3)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--fault-at", type=float, default=1e9)
    ap.add_argument("--fault-wheel", type=int, default=1)
    ap.add_argument("--eps", type=float, default=-0.3)
    ap.add_argument("--imu", action="store_true", help="publish faultmon.ImuSample.v1 on --imu-service")
    # The service names, as the daemon's config derives them (the test passes them).
    ap.add_argument("--encoder-service", required=True)
    ap.add_argument("--pose-service", required=True)
    ap.add_argument("--imu-service", required=True)
    ap.add_argument("--safety-service", required=True)
    ap.add_argument("--jump-at", type=float, default=1e9)
    a = ap.parse_args()
    rates = [float(r) for r in a.wheel_rates.split(",")]

    cfg = iox2.config.default()
    cfg.global_cfg.root_path = iox2.Path.new(a.root_path)
    cfg.global_cfg.prefix = iox2.FileName.new(a.prefix)
    node = iox2.NodeBuilder.new().config(cfg).create(iox2.ServiceType.Ipc)

    def port(name, payload):
        svc = node.service_builder(iox2.ServiceName.new(name))
        pub = svc.publish_subscribe(payload).open_or_create().publisher_builder().create()
        ev = node.service_builder(iox2.ServiceName.new(name)).event().open_or_create()
        return pub, ev.notifier_builder().create()

    enc_pub, enc_note = port(a.encoder_service, EncoderSample)
    pose_pub, pose_note = port(a.pose_service, PoseSample)
    imu_pub, imu_note = port(a.imu_service, ImuSample) if a.imu else (None, None)
    safety = (
        node.service_builder(iox2.ServiceName.new(a.safety_service))
        .publish_subscribe(SafetyState)
        .open()
        .subscriber_builder()
        .create()
    )
    print("READY", flush=True)

    judge = SafetyJudge(timeout_ns=100_000_000)
    t0 = now_ns()
    angles = [0.0] * len(rates)
    last_t = 0.0
    k = 0
    seen = None
    while True:
        target = t0 + k * 10_000_000
        while now_ns() < target:
            time.sleep(0.0005)
        stamp = now_ns()
        t = (stamp - t0) * 1e-9
        if t > a.seconds:
            break
        dist = a.speed * (t - last_t)
        last_t = t
        for i, r in enumerate(rates):
            scale = 1.0 + a.eps if (i == a.fault_wheel and t >= a.fault_at) else 1.0
            angles[i] += r * dist * scale
        k += 1
        e = EncoderSample(stamp_ns=stamp, seq=k, wheel_count=len(rates), _reserved=0)
        for i, v in enumerate(angles):
            e.position_rad[i] = v
        enc_pub.loan_uninit().write_payload(e).send()
        enc_note.notify()
        if imu_pub is not None:
            m = ImuSample(stamp_ns=stamp, seq=k, flags=0, _reserved=0)
            m.linear_acceleration_m_s2[2] = 9.81
            imu_pub.loan_uninit().write_payload(m).send()
            imu_note.notify()
        if k % 10 == 0:
            jump = 0.3 if t >= a.jump_at else 0.0
            p = PoseSample(stamp_ns=stamp, seq=k // 10, x_m=a.speed * t + jump, y_m=0.0,
                           theta_rad=0.0, flags=0, _reserved=0)
            pose_pub.loan_uninit().write_payload(p).send()
            pose_note.notify()
        while True:
            s = safety.receive()
            if s is None:
                break
            st = s.payload().contents
            header = s.header() if callable(s.header) else s.header
            pid = header.publisher_id() if callable(header.publisher_id) else header.publisher_id
            judge.take(st, pid.value() if callable(pid.value) else pid.value)
            allowed = int(judge.motion_allowed(now_ns()))
            key = (st.state, st.cause, allowed)
            if key != seen:
                seen = key
                print(f"STATE {st.state} {st.cause} allowed={allowed} {st.min_probability:.3g}",
                      flush=True)
    print("DONE", flush=True)


if __name__ == "__main__":
    main()
