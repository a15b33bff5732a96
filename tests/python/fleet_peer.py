"""An independent fleet peer: the Python zenoh client (eclipse-zenoh, pinned) on the fleet's
router, no faultmon code.

  fleet_peer.py watch ENDPOINT SCHEMA   one JSON line per state document and per liveliness
                                        change of faultmon/*; each document checked against
                                        the published schema (a mismatch is a line too)
  fleet_peer.py fetch ENDPOINT ROBOT OUT  lists faultmon/ROBOT/stops, fetches the newest
                                        recording into OUT, prints what it did
  fleet_peer.py put ENDPOINT KEY SEQ    puts a forged state (seq SEQ) on KEY ten times

FLEET_USER and FLEET_PASSWORD, when set, authenticate the peer (zenoh's user/password);
FLEET_TLS_CA names the certificate authority of a tls/ router. ENDPOINT "multicast": a peer that
finds the others by multicast scouting, no router.
"""
import json
import os
import sys
import threading
import time

import zenoh


def session(endpoint):
    conf = zenoh.Config()
    if endpoint == "multicast":
        # One LAN, no router: a peer that finds the others by UDP multicast scouting.
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "true")
        conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
        return zenoh.open(conf)
    conf.insert_json5("mode", '"client"')
    # FLEET_USER / FLEET_PASSWORD: zenoh's user/password authentication (the ACL's subject).
    # FLEET_TLS_CA: the certificate authority of a tls/ endpoint's router.
    if os.environ.get("FLEET_TLS_CA"):
        conf.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(os.environ["FLEET_TLS_CA"]))
    if os.environ.get("FLEET_USER"):
        conf.insert_json5("transport/auth/usrpwd", json.dumps(
            {"user": os.environ["FLEET_USER"], "password": os.environ["FLEET_PASSWORD"]}))
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def out(**kw):
    kw["at_unix_ms"] = int(time.time() * 1000)
    sys.stdout.write(json.dumps(kw) + "\n")
    sys.stdout.flush()


TYPES = {"string": str, "integer": int, "number": (int, float), "boolean": bool, "array": list,
         "null": type(None), "object": dict}


def schema_errors(doc, schema):
    """The published schema's own rules, checked here without faultmon's code: required keys,
    no others, each value's type, const, enum and array items."""
    errs = []
    props = schema["properties"]
    for k in schema["required"]:
        if k not in doc:
            errs.append(f"missing {k}")
    for k, v in doc.items():
        if k not in props:
            errs.append(f"unexpected {k}")
            continue
        p = props[k]
        if "const" in p and v != p["const"]:
            errs.append(f"{k} is not {p['const']}")
        if "enum" in p and v not in p["enum"]:
            errs.append(f"{k}={v!r} not in {p['enum']}")
        if "type" in p:
            ts = p["type"] if isinstance(p["type"], list) else [p["type"]]
            ok = any(isinstance(v, TYPES[t]) and not (t in ("integer", "number") and isinstance(v, bool)) for t in ts)
            if not ok:
                errs.append(f"{k}={v!r} is not {ts}")
        if p.get("type") == "array" and "items" in p:
            if not all(isinstance(x, TYPES[p["items"]["type"]]) for x in v):
                errs.append(f"{k} items are not {p['items']['type']}")
    return errs


def watch(endpoint, schema_path):
    schema = json.load(open(schema_path))
    s = session(endpoint)

    def on_state(sample):
        key = str(sample.key_expr)
        try:
            doc = json.loads(sample.payload.to_bytes())
        except ValueError as e:
            out(kind="schema_error", key=key, errors=[f"not JSON: {e}"])
            return
        errs = schema_errors(doc, schema)
        if errs:
            out(kind="schema_error", key=key, errors=errs)
        out(kind="state", key=key, robot=doc.get("robot"), state=doc.get("state"),
            causes=doc.get("causes"), wheel=doc.get("wheel"), seq=doc.get("seq"),
            config_hash=doc.get("config_hash"))

    def on_alive(sample):
        out(kind="alive", key=str(sample.key_expr), alive=sample.kind == zenoh.SampleKind.PUT)

    subs = [s.declare_subscriber("faultmon/*/state", on_state),
            s.liveliness().declare_subscriber("faultmon/*/alive", on_alive, history=True)]
    out(kind="ready")
    # Until the test closes stdin.
    sys.stdin.read()
    for x in subs:
        x.undeclare()
    s.close()


def fetch(endpoint, robot, path):
    s = session(endpoint)
    stops = None
    for _ in range(50):
        for reply in s.get(f"faultmon/{robot}/stops", timeout=5.0):
            if reply.ok is not None:
                stops = json.loads(reply.ok.payload.to_bytes())
        if stops:
            break
        time.sleep(0.2)
    if not stops:
        out(kind="fetch", error="no recording listed", stops=stops)
        return 1
    newest = stops[0]["id"]
    data = None
    for reply in s.get(f"faultmon/{robot}/stops/{newest}", timeout=10.0):
        if reply.ok is not None:
            data = reply.ok.payload.to_bytes()
        else:
            out(kind="fetch", error=reply.err.payload.to_bytes().decode())
    bad = []
    for reply in s.get(f"faultmon/{robot}/stops/../../etc/passwd", timeout=5.0):
        bad.append("ok" if reply.ok is not None else reply.err.payload.to_bytes().decode())
    if data is not None:
        open(path, "wb").write(data)
    out(kind="fetch", id=newest, listed=len(stops), bytes=None if data is None else len(data),
        listed_bytes=stops[0]["bytes"], traversal=bad)
    s.close()
    return 0 if data is not None else 1


def put(endpoint, key, seq):
    """A forged state document on KEY, marked with SEQ, a few times over a second."""
    s = session(endpoint)
    doc = {"schema": "faultmon.fleet.state/1", "robot": key.split("/")[1], "seq": int(seq),
           "state": "OK", "causes": [], "attribution": None, "wheel": None, "epsilon": None,
           "min_probability": None, "since_unix_ms": 0, "latched": False, "resets": 0,
           "last_stop_time_s": None, "config_hash": "fnv1a64:0000000000000000", "tuning": None,
           "published_unix_ms": int(time.time() * 1000)}
    for _ in range(10):
        s.put(key, json.dumps(doc))
        time.sleep(0.1)
    s.close()
    out(kind="put", key=key)


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "watch":
        watch(sys.argv[2], sys.argv[3])
    elif cmd == "fetch":
        sys.exit(fetch(sys.argv[2], sys.argv[3], sys.argv[4]))
    elif cmd == "put":
        put(sys.argv[2], sys.argv[3], sys.argv[4])
    else:
        sys.exit(f"unknown command {cmd}")
