"""An independent reader of faultmon's flight recordings: the `mcap` package (not faultmon's Rust
reader) opens the file as Foxglove would, and this script checks what the README promises.

usage: read_recording.py FILE.mcap TRIGGER      (TRIGGER: fault, stale or reset)

Checks: every channel is there with a JSON Schema and JSON messages; the message counts agree
with the daemon's own status counters (the last status in the file, and the counters when the
window closed); the event is the transition asked for, and the published states show it. Prints
a JSON summary; exits 1 with the reason on the first failed check.
"""

import json
import sys

from mcap.reader import make_reader

TOPICS = [
    "/faultmon/encoders", "/faultmon/poses",
    "/faultmon/imu", "/faultmon/resets", "/faultmon/safety",
    "/faultmon/status", "/faultmon/observations", "/faultmon/event", "/faultmon/config",
    "/faultmon/window", "/faultmon/ros",
]


def fail(msg):
    print(f"read_recording: {msg}", file=sys.stderr)
    sys.exit(1)


def main():
    path, trigger = sys.argv[1], sys.argv[2]
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            fail("no summary section")
        channels = {ch.topic: ch for ch in summary.channels.values()}
        for t in TOPICS:
            ch = channels.get(t)
            if ch is None:
                fail(f"no channel {t}")
            sc = summary.schemas.get(ch.schema_id)
            if sc is None or sc.encoding != "jsonschema" or ch.message_encoding != "json":
                fail(f"{t}: schema {sc and sc.encoding}, messages {ch.message_encoding}")
            if "properties" not in json.loads(sc.data):
                fail(f"{t}: the schema has no properties")
        msgs = {t: [] for t in TOPICS}
        offset = None
        for _schema, channel, message in reader.iter_messages():
            m = json.loads(message.data)
            # Each message's own instant on the daemon's clock; the log time is it + the offset.
            at = m.get("arrival_ns", m.get("made_ns", m.get("stamp_ns", m.get("at_ns", m.get("from_ns")))))
            if channel.topic == "/faultmon/window":
                at = m["to_ns"]
            if at is not None:
                if offset is None:
                    offset = message.log_time - at
                elif message.log_time - at != offset:
                    fail(f"{channel.topic}: log time {message.log_time} is not its instant {at} + {offset}")
            msgs[channel.topic].append((at, m))
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    if "faultmon" not in meta or "wall_clock_offset_ns" not in meta["faultmon"]:
        fail(f"metadata: {meta}")
    if int(meta["faultmon"]["wall_clock_offset_ns"]) != offset:
        fail(f"the log times are offset by {offset}, the metadata says {meta['faultmon']}")
    # The log times are wall-clock: within a day of now.
    import time
    first = min(t for ms in msgs.values() for t, _ in ms if t is not None) + offset
    if abs(first - time.time_ns()) > 86_400 * 10**9:
        fail(f"log time {first} is not wall-clock")
    window = msgs["/faultmon/window"][0][1]
    event = msgs["/faultmon/event"][0][1]
    if not window["complete_history"]:
        fail("the window does not hold the run since the daemon's start")
    enc, pose, obs = msgs["/faultmon/encoders"], msgs["/faultmon/poses"], msgs["/faultmon/observations"]
    # Against the last status published in the window.
    last = msgs["/faultmon/status"][-1][1]
    c = last["counters"]
    at = last["stamp_ns"]
    for name, got, want in [
        ("encoders", sum(1 for t, _ in enc if t <= at), c["encoder_accepted"] + c["encoder_rejected"]),
        ("poses", sum(1 for t, _ in pose if t <= at), c["pose_accepted"] + c["pose_rejected"]),
        ("observations", sum(1 for t, _ in obs if t <= at), c["observations"]),
    ]:
        if got != want:
            fail(f"{name} up to the last status: {got} messages, the status counts {want}")
    # Against the counters when the window closed.
    cc = window["counters_at_close"]
    for name, got, want in [
        ("encoders", len(enc), cc["encoder_accepted"] + cc["encoder_rejected"]),
        ("poses", len(pose), cc["pose_accepted"] + cc["pose_rejected"]),
        ("observations", len(obs), cc["observations"]),
        ("resets", sum(1 for _, r in msgs["/faultmon/resets"] if r["accepted"]), cc["resets"]),
    ]:
        if got != want:
            fail(f"{name} at close: {got} messages, the daemon counted {want}")
    if window["messages"].get("ros") != len(msgs["/faultmon/ros"]):
        fail(f"/faultmon/ros: {len(msgs['/faultmon/ros'])} messages, the window says {window['messages'].get('ros')}")
    if event["trigger"] != trigger:
        fail(f"event {event}")
    states = [s for _, s in msgs["/faultmon/safety"]]
    if trigger in ("fault", "stale"):
        want = trigger.upper()
        at_event = [s for s in states if s["stamp_ns"] == event["at_ns"]]
        before = [s for s in states if s["stamp_ns"] < event["at_ns"]]
        if event["state"] != want or not at_event or at_event[0]["state_name"] != want:
            fail(f"no {want} published at the event: {event}")
        if not before or before[-1]["state_name"] == want:
            fail("the state before the event is the same")
        if at_event[0]["input_stamp_ns"] != event["input_stamp_ns"]:
            fail("the event's input stamp is not the published one")
    else:
        if not event["reset_publisher_id"].strip("0"):
            fail(f"a reset without its publisher: {event}")
    # What a fleet searches its recordings by (Foxglove's metadata search).
    for k in ("robot", "state", "cause", "wheel", "scale_error", "stop_unix_ns", "config_hash"):
        if k not in meta["faultmon"]:
            fail(f"metadata faultmon has no {k}: {meta['faultmon']}")
    print(json.dumps({
        "metadata": meta["faultmon"],
        "channels": len(channels),
        "counts": {t: len(m) for t, m in msgs.items()},
        "event": event,
        "messages": window["messages"],
    }))


if __name__ == "__main__":
    main()
