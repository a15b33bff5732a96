//! The key table (`faultmon_config::keys::KEYS`) is the one definition of every config key; these
//! tests hold the raw defaults, the validation's ranges, the commented `config/faultmon.toml` and
//! the docs' key lists to it. `FAULTMON_WRITE_DOCS=1` rewrites the file's facts lines and the
//! docs' generated lists from the table instead of comparing them.

use faultmon_config::annotated;
use faultmon_config::keys::{self, Allowed, Given, Key, Takes, KEYS};
use faultmon_config::{Config, ConfigError};
use std::path::{Path, PathBuf};

const ROBOT: &str = "[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn writing() -> bool {
    std::env::var_os("FAULTMON_WRITE_DOCS").is_some()
}

fn literal(lit: &str) -> toml::Value {
    let t: toml::Table = toml::from_str(&format!("v = {lit}"))
        .unwrap_or_else(|e| panic!("the table's literal {lit:?}: {e}"));
    t["v"].clone()
}

/// The tree of a config with every default filled in (`[imu]` present, with its defaults).
fn defaults() -> toml::Value {
    let cfg = Config::from_toml(&format!("{ROBOT}[imu]\n"), "defaults").unwrap();
    toml::Value::try_from(&cfg.raw).unwrap()
}

/// Every leaf of a tree, a table that is itself a key counting as a leaf.
fn leaves(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
    match v {
        toml::Value::Table(t) if keys::find(prefix).is_none() => {
            for (k, v) in t {
                let path = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaves(&path, v, out);
            }
        }
        _ => out.push(prefix.to_string()),
    }
}

#[test]
fn the_table_names_every_key_once() {
    for (i, k) in KEYS.iter().enumerate() {
        assert!(
            KEYS[..i].iter().all(|o| o.name != k.name),
            "{} twice",
            k.name
        );
        assert!(!k.doc.is_empty() && k.doc.len() <= 160, "{}: doc", k.name);
    }
}

#[test]
fn every_default_is_the_tables() {
    let tree = defaults();
    for k in KEYS {
        let have = keys::lookup(&tree, k.name);
        match k.default {
            Given::Value(lit) => assert_eq!(
                have,
                Some(&literal(lit)),
                "{}: the raw default differs from the table's {lit}",
                k.name
            ),
            Given::Unset => assert_eq!(have, None, "{}: unset by default", k.name),
            Given::Required => {}
        }
    }
}

#[test]
fn every_key_an_accepted_file_can_hold_is_in_the_table() {
    let mut files = vec![root().join("config/faultmon.toml")];
    for e in std::fs::read_dir(root().join("config/examples")).unwrap() {
        files.push(e.unwrap().path());
    }
    let mut trees = vec![("defaults".to_string(), defaults())];
    for f in files {
        let cfg = Config::from_file(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        trees.push((
            f.display().to_string(),
            toml::Value::try_from(&cfg.raw).unwrap(),
        ));
    }
    for (origin, tree) in trees {
        let mut found = Vec::new();
        leaves("", &tree, &mut found);
        for name in found {
            assert!(
                keys::find(&name).is_some(),
                "{origin}: {name} is not in faultmon_config::keys::KEYS"
            );
        }
    }
}

/// The key an error names, without an element index.
fn error_key(e: &ConfigError) -> Option<String> {
    match e {
        ConfigError::OutOfRange { key, .. } | ConfigError::Invalid { key, .. } => {
            Some(key.split('[').next().unwrap_or(key).to_string())
        }
        _ => None,
    }
}

/// The probes of a key's own bounds: (value, accepted?). Bounds that depend on another key
/// (`also`) are only probed from outside: inside, the other key decides.
fn probes(k: &Key) -> Vec<(String, bool)> {
    let mut out = Vec::new();
    match k.allowed {
        Allowed::Number {
            min,
            max,
            min_open,
            max_open,
        } => {
            let span = if max.is_finite() { max - min } else { 1.0 };
            let below = if min_open {
                min
            } else {
                min - if min == 0.0 { 1e-3 } else { min.abs() * 0.5 }
            };
            let above = if max.is_infinite() || max_open {
                max
            } else {
                max + max.abs().max(1e-3) * 0.5
            };
            let low = if min_open { min + span * 1e-3 } else { min };
            let high = if max.is_infinite() {
                1e6
            } else if max_open {
                max - span * 1e-3
            } else {
                max
            };
            out.push((format!("{below:?}"), false));
            out.push((format!("{above:?}"), false));
            if k.also.is_empty() {
                out.push((format!("{low:?}"), true));
                out.push((format!("{high:?}"), true));
            }
        }
        Allowed::Integer { min, max } => {
            out.push(((min - 1).to_string(), false));
            if max < i64::MAX {
                out.push(((max + 1).to_string(), false));
            }
            if k.also.is_empty() {
                out.push((min.to_string(), true));
                out.push((max.min(1 << 40).to_string(), true));
            }
        }
        Allowed::OneOf(names) => {
            out.push(("\"no-such-value\"".to_string(), false));
            if k.also.is_empty() {
                for n in names {
                    out.push((format!("\"{n}\""), true));
                }
            }
        }
        Allowed::Flag | Allowed::Text(_) => {}
    }
    // A per-element bound applies to every element of the key's array.
    if let Given::Value(lit) = k.default {
        if lit.starts_with('[') {
            let n = if lit == "[]" { 1 } else { 3 };
            for (v, _) in &mut out {
                *v = format!("[{}]", vec![v.as_str(); n].join(", "));
            }
        }
    }
    out
}

fn set(tree: &mut toml::Value, name: &str, value: toml::Value) {
    let mut t = tree;
    let parts: Vec<&str> = name.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        t = t
            .as_table_mut()
            .unwrap()
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(Default::default()));
    }
    t.as_table_mut()
        .unwrap()
        .insert(parts[parts.len() - 1].to_string(), value);
}

#[test]
fn validation_holds_every_range_of_the_table_at_both_ends() {
    let base: toml::Value = toml::from_str(&format!("{ROBOT}[imu]\n")).unwrap();
    let mut probed = 0;
    let mut wrong = Vec::new();
    for k in KEYS {
        for (value, accepted) in probes(k) {
            let mut tree = base.clone();
            set(&mut tree, k.name, literal(&value));
            let text = toml::to_string(&tree).unwrap();
            let got = Config::from_toml(&text, "probe");
            // A value of the wrong type for its field (a negative count) is the parser's to
            // refuse, naming the key too.
            let named = match &got {
                Err(ConfigError::Syntax { message, .. }) => {
                    message.contains(&format!(" {}: ", k.name))
                }
                Err(e) => error_key(e).as_deref() == Some(k.name),
                Ok(_) => false,
            };
            let ok = if accepted {
                !named && !matches!(got, Err(ConfigError::Syntax { .. }))
            } else {
                named
            };
            probed += 1;
            if !ok {
                wrong.push(format!(
                    "{} = {value}: the table says {} ({}), validation: {}",
                    k.name,
                    if accepted { "accepted" } else { "refused" },
                    k.allowed_text(),
                    match &got {
                        Ok(_) => "accepted".to_string(),
                        Err(e) => e.to_string(),
                    }
                ));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "{} of {probed} probes:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
    assert!(probed > 300, "{probed} probes");
}

/// The file with every facts line written from the table (the old ones removed first), and the
/// keys of the table it never sets.
fn with_facts(text: &str) -> (String, Vec<&'static str>) {
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with("#: ") && !l.starts_with("# #: "))
        .collect();
    let kept = kept.join("\n");
    let lines = annotated::key_lines(&kept);
    let mut out = Vec::new();
    for (i, line) in kept.lines().enumerate() {
        if let Some(l) = lines.iter().find(|l| l.line == i) {
            let prefix = if l.in_commented_section { "# " } else { "" };
            out.push(format!("{prefix}{}", l.key.facts_line()));
        }
        out.push(line.to_string());
    }
    let missing = KEYS
        .iter()
        .map(|k| k.name)
        .filter(|n| !lines.iter().any(|l| l.key.name == *n))
        .collect();
    (out.join("\n") + "\n", missing)
}

/// A robot's copy differs from the shipped file by key, never by the prose around it.
#[test]
fn a_key_is_set_in_the_commented_file_by_its_name() {
    let text = std::fs::read_to_string(root().join("config/faultmon.toml")).unwrap();
    let mut t = text.clone();
    for (name, lit) in [
        ("daemon.iceoryx2_config", "\"/etc/iceoryx2/iceoryx2.toml\""),
        ("daemon.restart_interlock", "true"),
        ("recorder.enabled", "true"),
        ("detectors.wheel.z", "5.5"),
    ] {
        t = annotated::set(&t, name, lit).unwrap();
    }
    let tree: toml::Value = toml::from_str(&t).unwrap();
    assert_eq!(
        keys::lookup(&tree, "daemon.iceoryx2_config").and_then(|v| v.as_str()),
        Some("/etc/iceoryx2/iceoryx2.toml")
    );
    assert_eq!(
        keys::lookup(&tree, "daemon.restart_interlock"),
        Some(&toml::Value::Boolean(true))
    );
    assert_eq!(
        keys::lookup(&tree, "recorder.enabled"),
        Some(&toml::Value::Boolean(true))
    );
    assert_eq!(
        keys::lookup(&tree, "detectors.wheel.z"),
        Some(&toml::Value::Float(5.5))
    );
    // Only those lines changed.
    let changed = text.lines().zip(t.lines()).filter(|(a, b)| a != b).count();
    assert_eq!((changed, text.lines().count()), (4, t.lines().count()));
    // A key of a section commented out as a whole is not one line's to bring in.
    assert_eq!(
        annotated::set(&text, "imu.deadline_ms", "50.0"),
        Err(annotated::SetError::NoLine("imu.deadline_ms"))
    );
    assert!(annotated::set(&text, "daemon.no_such_key", "1").is_err());
}

#[test]
fn the_shipped_config_carries_every_key_with_the_tables_facts() {
    let path = root().join("config/faultmon.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let (want, missing) = with_facts(&text);
    assert!(
        missing.is_empty(),
        "config/faultmon.toml never sets {missing:?}"
    );
    if writing() {
        std::fs::write(&path, &want).unwrap();
    } else {
        assert!(
            text == want,
            "config/faultmon.toml's facts lines are not the table's: FAULTMON_WRITE_DOCS=1 cargo test -p faultmon-config --test keys"
        );
    }
    assert!(
        !text.contains("Needs a restart") && !text.contains("restart is needed"),
        "whether a key needs a restart is the facts line's to say"
    );
}

/// Replaces what lies between `begin` and `end` in a doc (both markers kept), or checks it.
fn generated(doc: &str, begin: &str, end: &str, body: &str) {
    let path = root().join(doc);
    let text = std::fs::read_to_string(&path).unwrap();
    let (head, rest) = text
        .split_once(begin)
        .unwrap_or_else(|| panic!("{doc} lacks the marker {begin}"));
    let (old, tail) = rest
        .split_once(end)
        .unwrap_or_else(|| panic!("{doc} lacks the marker {end}"));
    let new_body = format!("\n{body}");
    if writing() {
        std::fs::write(&path, format!("{head}{begin}{new_body}{end}{tail}")).unwrap();
    } else {
        assert!(
            old == new_body,
            "{doc}'s generated part is not the table's: FAULTMON_WRITE_DOCS=1 cargo test -p faultmon-config --test keys"
        );
    }
}

#[test]
fn the_docs_key_reference_is_the_table() {
    let mut body = String::new();
    let mut section = "";
    for k in KEYS {
        if k.section() != section {
            section = k.section();
            body.push_str(&format!(
                "\n**`[{section}]`**\n\n| key | unit | default | allowed | on SIGHUP | meaning |\n|---|---|---|---|---|---|\n"
            ));
        }
        body.push_str(&format!(
            "| `{}` | {} | `{}` | {} | {} | {} |\n",
            k.leaf(),
            k.unit,
            k.default_text(),
            k.allowed_text().replace('|', "or"),
            k.takes_text(),
            k.doc.replace('|', "\\|")
        ));
    }
    generated(
        "docs/configuration.md",
        "<!-- generated by crates/faultmon-config/tests/keys.rs from faultmon_config::keys::KEYS; FAULTMON_WRITE_DOCS=1 rewrites it -->",
        "<!-- end of the generated key reference -->",
        &(body + "\n"),
    );
    let removed: String = keys::REMOVED
        .iter()
        .map(|r| format!("| `{}` | {} |\n", r.name, r.instead.replace('|', "\\|")))
        .collect();
    generated(
        "docs/configuration.md",
        "<!-- generated: the removed keys, from faultmon_config::keys::REMOVED -->",
        "<!-- end of the generated removed keys -->",
        &format!("\n| removed key | what to write instead |\n|---|---|\n{removed}\n"),
    );
    let restart: Vec<String> = KEYS
        .iter()
        .filter(|k| k.takes == Takes::Restart)
        .map(|k| format!("`{}`", k.name))
        .collect();
    generated(
        "docs/contract.md",
        "<!-- generated: the keys that need a restart, from faultmon_config::keys::KEYS -->",
        "<!-- end of the generated restart list -->",
        &format!("  {}.\n  ", restart.join(", ")),
    );
}

#[test]
fn sighup_refuses_exactly_the_tables_restart_keys() {
    let base: toml::Value = toml::from_str(&format!("{ROBOT}[imu]\n")).unwrap();
    let cfg = |t: &toml::Value| Config::from_toml(&toml::to_string(t).unwrap(), "t").unwrap();
    let old = cfg(&base);
    let mut changed_keys = 0;
    for k in KEYS {
        // A different valid value: a flag flipped, a number moved inside its bounds.
        let Given::Value(lit) = k.default else {
            continue;
        };
        let default = literal(lit);
        let changed = match k.allowed {
            Allowed::Flag if k.also.is_empty() => toml::Value::Boolean(lit != "true"),
            Allowed::Number { .. } | Allowed::Integer { .. } => {
                match probes(k)
                    .into_iter()
                    .filter(|(_, ok)| *ok)
                    .map(|(p, _)| literal(&p))
                    .find(|p| *p != default)
                {
                    Some(p) => p,
                    None => continue,
                }
            }
            // A name: another name.
            Allowed::Text(_) | Allowed::OneOf(_) => match default.as_str() {
                Some(s) if !s.is_empty() => toml::Value::String(format!("{s}_2")),
                _ => continue,
            },
            _ => continue,
        };
        let mut tree = base.clone();
        set(&mut tree, k.name, changed);
        let Ok(new) = Config::from_toml(&toml::to_string(&tree).unwrap(), "t") else {
            continue;
        };
        changed_keys += 1;
        let want = (k.takes == Takes::Restart).then_some(k.name);
        assert_eq!(keys::restart_key(&old.raw, &new.raw), want, "{}", k.name);
    }
    assert!(changed_keys > 80, "{changed_keys} keys changed");
}

#[test]
fn a_removed_key_is_refused_naming_it_and_what_to_write() {
    for r in keys::REMOVED {
        assert!(
            keys::find(r.name).is_none(),
            "{} is removed and in the table",
            r.name
        );
        let (section, leaf) = r.name.rsplit_once('.').unwrap();
        let text = format!("{ROBOT}[{section}]\n{leaf} = 1.0\n");
        let e = Config::from_toml(&text, "old.toml").expect_err(r.name);
        let msg = e.to_string();
        assert_eq!(error_key(&e).as_deref(), Some(r.name), "{msg}");
        assert!(msg.contains(r.instead), "{msg}");
    }
    // A moved key names a key of the table that takes its place.
    for r in keys::REMOVED
        .iter()
        .filter(|r| r.instead.starts_with("moved"))
    {
        let new = r.instead.split("write it as ").nth(1).unwrap();
        let leaf = new.split(' ').next().unwrap();
        let section = new.split('[').nth(1).unwrap().trim_end_matches(']');
        let name = format!("{section}.{leaf}");
        assert!(
            keys::find(&name).is_some(),
            "{}: {name} is not a key",
            r.name
        );
    }
}
