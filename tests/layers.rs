//! Every arrow points down: each workspace crate depends (outside its tests) only on the crates
//! below it, as `docs/architecture.md` draws them. The ROS 2 adapter and the dashboard never
//! depend on the daemon; the engine and the flight file never on a port; no crate on the lab.

use crate::util::root;
use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

/// The layers, bottom up: a crate may depend on the crates listed with it, nothing else of ours.
const ALLOWED: [(&str, &[&str]); 13] = [
    ("faultmon-contract", &[]),
    ("faultmon-core", &["faultmon-contract"]),
    ("faultmon-client", &["faultmon-contract"]),
    // The C surface over the client, nothing else.
    ("faultmon-client-c", &["faultmon-client"]),
    ("faultmon-ros-map", &["faultmon-core"]),
    (
        "faultmon-config",
        &["faultmon-contract", "faultmon-core", "faultmon-client"],
    ),
    (
        "faultmon-engine",
        &[
            "faultmon-config",
            "faultmon-contract",
            "faultmon-core",
            "faultmon-client",
        ],
    ),
    (
        "faultmon-flight-file",
        &[
            "faultmon-config",
            "faultmon-contract",
            "faultmon-core",
            "faultmon-client",
        ],
    ),
    (
        "faultmon",
        &[
            "faultmon-config",
            "faultmon-engine",
            "faultmon-flight-file",
            "faultmon-contract",
            "faultmon-core",
            "faultmon-client",
        ],
    ),
    (
        "faultmon-top",
        &["faultmon-config", "faultmon-contract", "faultmon-client"],
    ),
    (
        "faultmon-fleet",
        &["faultmon-config", "faultmon-contract", "faultmon-client"],
    ),
    (
        "faultmon-ros",
        &[
            "faultmon-config",
            "faultmon-contract",
            "faultmon-client",
            "faultmon-ros-map",
        ],
    ),
    (
        "faultmon-lab",
        &[
            "faultmon",
            "faultmon-config",
            "faultmon-engine",
            "faultmon-flight-file",
            "faultmon-contract",
            "faultmon-core",
            "faultmon-client",
            "faultmon-ros-map",
        ],
    ),
];

/// Each workspace member's normal (not dev, not build) dependencies on other members.
fn workspace_arrows() -> BTreeMap<String, BTreeSet<String>> {
    let out = Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(root())
        .output()
        .expect("cargo metadata");
    assert!(
        out.status.success(),
        "cargo metadata: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).expect("metadata JSON");
    let packages = meta["packages"].as_array().expect("packages");
    let members: BTreeSet<String> = packages
        .iter()
        .map(|p| p["name"].as_str().unwrap_or_default().to_string())
        .collect();
    packages
        .iter()
        .map(|p| {
            let deps = p["dependencies"]
                .as_array()
                .into_iter()
                .flatten()
                .filter(|d| d["kind"].is_null())
                .filter_map(|d| d["name"].as_str())
                .filter(|n| members.contains(*n))
                .map(str::to_string)
                .collect();
            (p["name"].as_str().unwrap_or_default().to_string(), deps)
        })
        .collect()
}

#[test]
fn every_crate_depends_only_on_the_layers_below_it() {
    let allowed: BTreeMap<&str, BTreeSet<&str>> = ALLOWED
        .iter()
        .map(|(c, deps)| (*c, deps.iter().copied().collect()))
        .collect();
    let arrows = workspace_arrows();
    assert!(arrows.len() >= 11, "the workspace's crates: {arrows:?}");
    for (krate, deps) in &arrows {
        let Some(ok) = allowed.get(krate.as_str()) else {
            panic!("{krate} is not placed in a layer: add it to ALLOWED in tests/layers.rs and to docs/architecture.md");
        };
        for d in deps {
            assert!(
                ok.contains(d.as_str()),
                "{krate} depends on {d}, which is not below it (allowed: {ok:?})"
            );
        }
    }
}

/// The daemon's plumbing is its own crate, so that the adapter, the dashboard and the fleet
/// sidecar reach it without the daemon's writer, sd-notify or thread-priority.
#[test]
fn the_adapter_and_the_dashboard_do_not_depend_on_the_daemon() {
    let arrows = workspace_arrows();
    for c in [
        "faultmon-ros",
        "faultmon-top",
        "faultmon-fleet",
        "faultmon-config",
        "faultmon-engine",
    ] {
        assert!(
            !arrows[c].contains("faultmon"),
            "{c} depends on the daemon package"
        );
    }
}

/// The fleet's network stays out of the robot's safety path: the daemon's build holds no zenoh,
/// no tokio (they come with `faultmon-fleet` only).
#[test]
fn the_daemon_links_no_zenoh() {
    let out = Command::new(env!("CARGO"))
        .args([
            "tree",
            "-p",
            "faultmon",
            "-e",
            "normal",
            "--prefix",
            "none",
            "--offline",
        ])
        .current_dir(root())
        .output()
        .expect("cargo tree");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let tree = String::from_utf8_lossy(&out.stdout);
    let crates: BTreeSet<&str> = tree
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert!(
        crates.contains("iceoryx2"),
        "cargo tree printed the daemon's crates: {tree}"
    );
    for c in crates {
        assert!(
            !c.starts_with("zenoh") && c != "tokio",
            "the daemon links {c}"
        );
    }
}
