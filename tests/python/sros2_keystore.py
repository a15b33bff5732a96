"""An SROS2 keystore for the DDS Security tests, made with the openssl command line as `ros2
security create_keystore` / `create_enclave` lay it out (no ROS installation here): one
identity CA and one permissions CA, a signed governance that admits only authenticated
participants and controls every topic's readers and writers, and per enclave
enclaves/<name>/{cert.pem, key.pem, identity_ca.cert.pem, permissions_ca.cert.pem,
governance.p7s, permissions.p7s}.

usage: sros2_keystore.py DIR --domain ID ENCLAVE=PUBLISH;SUBSCRIBE ...
       [--forged ENCLAVE=PUBLISH;SUBSCRIBE]   (permissions signed by a CA nobody trusts)

PUBLISH and SUBSCRIBE are comma-separated DDS topic expressions (fnmatch patterns, as the DDS
Security specification has them: rt/joint_states, rq/faultmon/resetRequest, *).
"""

import argparse
import os
import subprocess
import sys

# Every ROS 2 participant reads and writes these besides its own topics.
ROS_COMMON = ["ros_discovery_info", "rt/rosout", "rt/parameter_events"]


def run(*args, cwd):
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


def ca(dir_, name):
    run("req", "-x509", "-newkey", "param:ec.pem", "-keyout", f"{name}.key.pem", "-nodes",
        "-out", f"{name}.cert.pem", "-days", "3650", "-subj", f"/O=faultmon test/CN={name}", cwd=dir_)


def sign(dir_, signer, src, out):
    run("smime", "-sign", "-in", src, "-text", "-out", out, "-signer", f"{signer}.cert.pem",
        "-inkey", f"{signer}.key.pem", cwd=dir_)


def governance(domain):
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id>{domain}</id></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>NONE</discovery_protection_kind>
      <liveliness_protection_kind>NONE</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>false</enable_discovery_protection>
          <enable_liveliness_protection>false</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>NONE</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"""


def topics(names):
    return "".join(f"<topic>{t}</topic>" for t in names)


def permissions(name, domain, publish, subscribe):
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{name}">
      <subject_name>CN={name},O=faultmon test</subject_name>
      <validity><not_before>2020-01-01T00:00:00</not_before><not_after>2100-01-01T00:00:00</not_after></validity>
      <allow_rule>
        <domains><id>{domain}</id></domains>
        <publish><topics>{topics(publish + ROS_COMMON)}</topics></publish>
        <subscribe><topics>{topics(subscribe + ROS_COMMON)}</topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
"""


def enclave(root, name, domain, spec, permissions_signer, serial):
    pub, _, sub = spec.partition(";")
    publish = [t for t in pub.split(",") if t]
    subscribe = [t for t in sub.split(",") if t]
    d = os.path.join(root, "enclaves", name)
    os.makedirs(d, exist_ok=True)
    run("req", "-newkey", "param:../../ec.pem", "-keyout", "key.pem", "-nodes", "-out", "req.pem",
        "-subj", f"/O=faultmon test/CN={name}", cwd=d)
    run("x509", "-req", "-days", "3650", "-in", "req.pem", "-CA", "../../identity_ca.cert.pem",
        "-CAkey", "../../identity_ca.key.pem", "-out", "cert.pem", "-set_serial", str(serial), cwd=d)
    os.remove(os.path.join(d, "req.pem"))
    # A forged enclave believes in its own permissions CA: it starts, and is refused by every
    # participant that trusts the real one.
    with open(os.path.join(root, "identity_ca.cert.pem"), "rb") as src, open(os.path.join(d, "identity_ca.cert.pem"), "wb") as dst:
        dst.write(src.read())
    with open(os.path.join(root, f"{permissions_signer}.cert.pem"), "rb") as src, open(os.path.join(d, "permissions_ca.cert.pem"), "wb") as dst:
        dst.write(src.read())
    sign(root, permissions_signer, "governance.xml", os.path.join(d, "governance.p7s"))
    with open(os.path.join(d, "permissions.xml"), "w") as f:
        f.write(permissions(name, domain, publish, subscribe))
    sign(root, permissions_signer, os.path.join(d, "permissions.xml"),
         os.path.join(d, "permissions.p7s"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--forged", action="append", default=[])
    ap.add_argument("enclaves", nargs="+")
    a = ap.parse_args()
    root = os.path.abspath(a.dir)
    os.makedirs(root, exist_ok=True)
    run("ecparam", "-name", "prime256v1", "-out", "ec.pem", cwd=root)
    ca(root, "identity_ca")
    ca(root, "permissions_ca")
    ca(root, "rogue_ca")
    with open(os.path.join(root, "governance.xml"), "w") as f:
        f.write(governance(a.domain))
    sign(root, "permissions_ca", "governance.xml", "governance.p7s")
    serial = 2
    for e, signer in [(e, "permissions_ca") for e in a.enclaves] + [(e, "rogue_ca") for e in a.forged]:
        name, _, spec = e.partition("=")
        enclave(root, name, a.domain, spec, signer, serial)
        serial += 1
    print(root)


if __name__ == "__main__":
    try:
        main()
    except subprocess.CalledProcessError as e:
        sys.stderr.write(f"openssl {' '.join(e.cmd[1:])}: {e.stderr.decode(errors='replace')}\n")
        sys.exit(1)
