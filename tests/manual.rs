//! The manual cannot drift: every command of faultmon's binaries quoted in the README, `docs/`,
//! the configs and the code (in backticks or a code block) exists, with each of its `--flags`,
//! and every link to a section of a document names a heading that is there.

use crate::util::{bin, lab_bin, root, ros_bin, top_bin};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The files a reader meets: the README, the manual, the configs, the systemd units and every
/// Rust source (doc comments and messages quote commands too).
fn files() -> Vec<PathBuf> {
    let r = root();
    let mut out = vec![r.join("README.md")];
    let mut stack = vec![
        r.join("docs"),
        r.join("config"),
        r.join("systemd"),
        r.join("src"),
        r.join("crates"),
        r.join("tests"),
        r.join("benches"),
    ];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                if p.file_name().is_some_and(|n| n != "target") {
                    stack.push(p);
                }
            } else if p
                .extension()
                .is_some_and(|x| x == "md" || x == "toml" || x == "rs" || x == "service")
            {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The quoted code of a text: backtick spans and the lines of shell blocks (```sh, ```bash,
/// ```console; other blocks hold output, diagrams and tables).
fn quoted(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut block: Option<bool> = None;
    for line in text.lines() {
        let l = line.trim_start_matches(['/', '!', '#', ' ']);
        if let Some(lang) = l.strip_prefix("```") {
            block = match block {
                Some(_) => None,
                None => Some(matches!(lang.trim(), "sh" | "bash" | "shell" | "console")),
            };
            continue;
        }
        match block {
            Some(true) => out.push(l.to_string()),
            Some(false) => {}
            None => {
                let mut parts = line.split('`');
                parts.next();
                while let Some(code) = parts.next() {
                    out.push(code.to_string());
                    parts.next();
                }
            }
        }
    }
    out
}

/// `faultmon…` invocations in a piece of code: (binary, subcommand or "", flags).
fn invocations(code: &str) -> Vec<(String, String, Vec<String>)> {
    let mut out = Vec::new();
    let words: Vec<&str> = code.split_whitespace().collect();
    for (i, w) in words.iter().enumerate() {
        let last = w.rsplit('/').next().unwrap_or(w);
        let name = last.trim_start_matches(|c: char| !(c.is_ascii_alphanumeric() || c == '-'));
        let name = name.trim_end_matches(['`', '"', '\'', ')', ',']);
        if !matches!(
            name,
            "faultmon" | "faultmon-lab" | "faultmon-top" | "faultmon-ros"
        ) {
            continue;
        }
        // A file or a crate (`crates/faultmon-ros`, `faultmon-ros.service`, `faultmon::x`), a
        // name (`faultmon: motion consistency`), an argument of another command (`cargo run -p
        // faultmon`, `journalctl -u faultmon -f`, `systemctl enable --now faultmon`): no command.
        let before = if i > 0 { words[i - 1] } else { "" };
        if w.starts_with("crates/")
            || w.contains("::")
            || w.ends_with(':')
            || before.ends_with(':')
            || before.starts_with('-')
            || matches!(
                before,
                "enable" | "start" | "stop" | "restart" | "status" | "kill"
            )
        {
            continue;
        }
        let mut sub = String::new();
        let mut flags = Vec::new();
        for (k, next) in words[i + 1..].iter().enumerate() {
            if next.starts_with("--") {
                let f = next
                    .split(['=', ','])
                    .next()
                    .unwrap_or(next)
                    .trim_end_matches(|c: char| !(c.is_ascii_alphanumeric() || c == '-'));
                if f.len() > 2
                    && f[2..]
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '-')
                {
                    flags.push(f.to_string());
                }
            } else if k == 0
                && next.chars().all(|c| c.is_ascii_lowercase() || c == '-')
                && matches!(name, "faultmon" | "faultmon-lab")
            {
                sub = next.to_string();
            } else if matches!(*next, "|" | "&&" | ";" | "#") || next.starts_with('#') {
                break;
            }
        }
        out.push((name.to_string(), sub, flags));
    }
    out
}

fn binary(name: &str) -> PathBuf {
    match name {
        "faultmon" => bin(),
        "faultmon-lab" => lab_bin(),
        "faultmon-top" => top_bin(),
        _ => ros_bin(),
    }
}

/// What `BIN [SUB] --help` prints, or `None` when it refuses (no such subcommand).
fn help(name: &str, sub: &str) -> Option<String> {
    let mut cmd = Command::new(binary(name));
    if !sub.is_empty() {
        cmd.arg(sub);
    }
    let out = cmd.arg("--help").output().expect("the binary runs");
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

/// A heading's anchor as the renderers make it: lower case, spaces to `-`, punctuation dropped.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

fn anchors(file: &Path) -> BTreeSet<String> {
    std::fs::read_to_string(file)
        .unwrap_or_default()
        .lines()
        .filter(|l| l.starts_with('#'))
        .map(|l| slug(l.trim_start_matches('#')))
        .collect()
}

#[test]
fn every_quoted_command_and_flag_exists() {
    // (binary, subcommand) → flags quoted, and where.
    let mut seen: BTreeMap<(String, String), (BTreeSet<String>, BTreeSet<String>)> =
        BTreeMap::new();
    let r = root();
    for f in files() {
        let Ok(text) = std::fs::read_to_string(&f) else {
            continue;
        };
        // This file quotes bad commands on purpose (nowhere else does).
        if f.ends_with("tests/manual.rs") {
            continue;
        }
        let at = f.strip_prefix(&r).unwrap_or(&f).display().to_string();
        for code in quoted(&text) {
            for (b, sub, flags) in invocations(&code) {
                let e = seen.entry((b, sub)).or_default();
                e.0.extend(flags);
                e.1.insert(at.clone());
            }
        }
    }
    let mut wrong = Vec::new();
    for ((b, sub), (flags, at)) in &seen {
        let shown = if sub.is_empty() {
            b.clone()
        } else {
            format!("{b} {sub}")
        };
        let Some(text) = help(b, sub) else {
            wrong.push(format!("`{shown}` is not a command (in {})", join(at)));
            continue;
        };
        // A command of faultmon or the lab whose subcommand was not quoted (`faultmon-lab
        // {tune,replay}`): its flags cannot be told apart.
        if sub.is_empty() && matches!(b.as_str(), "faultmon" | "faultmon-lab") {
            continue;
        }
        // Flags of the top level (`--config` of faultmon-top and faultmon-ros) or the command.
        let top = if sub.is_empty() {
            String::new()
        } else {
            help(b, "").unwrap_or_default()
        };
        for f in flags {
            let known = |t: &str| {
                t.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
                    .any(|w| w == f)
            };
            if !known(&text) && !known(&top) && f != "--help" && f != "--version" {
                wrong.push(format!("`{shown}` has no flag {f} (in {})", join(at)));
            }
        }
    }
    assert!(
        seen.len() >= 15,
        "the scan found too few commands to be working: {seen:?}"
    );
    assert!(
        wrong.is_empty(),
        "the manual drifted:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn every_section_link_names_a_heading() {
    let r = root();
    let mut wrong = Vec::new();
    let mut links = 0;
    for f in files()
        .into_iter()
        .filter(|f| f.extension().is_some_and(|x| x == "md"))
    {
        let text = std::fs::read_to_string(&f).unwrap();
        let dir = f.parent().unwrap_or(&r).to_path_buf();
        for part in text.split("](").skip(1) {
            let target = part.split(')').next().unwrap_or("");
            let Some((file, anchor)) = target.split_once('#') else {
                continue;
            };
            if file.contains("://") {
                continue;
            }
            let path = if file.is_empty() {
                f.clone()
            } else {
                dir.join(file)
            };
            links += 1;
            if !anchors(&path).contains(anchor) {
                wrong.push(format!(
                    "{}: ({target}): no heading #{anchor} in {}",
                    f.strip_prefix(&r).unwrap_or(&f).display(),
                    path.strip_prefix(&r).unwrap_or(&path).display()
                ));
            }
        }
    }
    assert!(links >= 5, "only {links} section links found");
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

fn join(s: &BTreeSet<String>) -> String {
    s.iter().take(4).cloned().collect::<Vec<_>>().join(", ")
}

#[test]
fn the_scan_sees_what_it_must() {
    let v = invocations("sudo ./target/robot/faultmon install-unit --ros --root /tmp # comment");
    assert_eq!(
        v,
        vec![(
            "faultmon".to_string(),
            "install-unit".to_string(),
            vec!["--ros".to_string(), "--root".to_string()]
        )]
    );
    assert!(invocations("crates/faultmon-ros/src").is_empty());
    assert!(invocations("faultmon-ros.service").is_empty());
    assert_eq!(slug("ROS 2 adapter's status"), "ros-2-adapters-status");
    assert_eq!(
        quoted("a `faultmon top` b\n```sh\nfaultmon run\n```"),
        vec!["faultmon top", "faultmon run"]
    );
}

/// CI runs exactly the README's test command (the second of "The two commands"), and that
/// command runs the test suite.
#[test]
fn ci_runs_the_readme_test_command() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let block = readme
        .split("## The two commands")
        .nth(1)
        .and_then(|s| s.split("```sh\n").nth(1))
        .and_then(|s| s.split("```").next())
        .expect("the README's two commands");
    let commands: Vec<&str> = block
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty())
        .collect();
    assert_eq!(commands.len(), 2, "{commands:?}");
    let test = commands[1];
    assert!(
        test.contains("cargo test"),
        "the test command runs no test suite: {test}"
    );
    let ci = std::fs::read_to_string(root().join(".ci/run")).unwrap();
    assert!(
        ci.lines().any(|l| l.trim() == test),
        ".ci/run does not run the README's test command `{test}`"
    );
}

/// The generated part of `docs/tests.md`: a table per suite of the integration binary (its
/// module's first doc line, then every test in it), from this binary's own `--list`.
fn generated_suites() -> String {
    let out = Command::new(std::env::current_exe().expect("the test binary"))
        .args(["--list", "--format", "terse"])
        .output()
        .expect("--list");
    let list = String::from_utf8_lossy(&out.stdout);
    let mut suites: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for line in list.lines() {
        let Some(name) = line.strip_suffix(": test") else {
            continue;
        };
        let (suite, test) = name.split_once("::").unwrap_or(("", name));
        suites
            .entry(suite.to_string())
            .or_default()
            .push(test.replace("::", " › "));
    }
    let mut md = String::new();
    for (suite, tests) in &suites {
        let file = root().join("tests").join(format!("{suite}.rs"));
        let text = std::fs::read_to_string(&file).unwrap_or_default();
        let about: String = text
            .lines()
            .take_while(|l| l.starts_with("//!"))
            .map(|l| l.trim_start_matches("//!").trim())
            .collect::<Vec<_>>()
            .join(" ");
        let first = about.split(". ").next().unwrap_or("").trim_end_matches('.');
        md.push_str(&format!(
            "### `{suite}` ({} test{}, `tests/{suite}.rs`)\n\n{first}.\n\n| test |\n|---|\n",
            tests.len(),
            if tests.len() == 1 { "" } else { "s" }
        ));
        for t in tests {
            md.push_str(&format!("| `{t}` |\n"));
        }
        md.push('\n');
    }
    md
}

const BEGIN: &str = "<!-- generated by tests/manual.rs (FAULTMON_WRITE_DOCS=1 rewrites it) -->\n";
const END: &str = "<!-- end of the generated suites -->\n";

/// `docs/tests.md` lists every suite of the integration binary and every test in it, as the
/// binary itself lists them: a test added, renamed or removed changes the page or fails here.
#[test]
fn the_tests_page_lists_every_suite_and_test() {
    let path = root().join("docs/tests.md");
    let page = std::fs::read_to_string(&path).expect("docs/tests.md");
    let want = generated_suites();
    let (Some(a), Some(b)) = (page.find(BEGIN), page.find(END)) else {
        panic!("docs/tests.md lacks the generated section's markers");
    };
    let got = &page[a + BEGIN.len()..b];
    if got != want && std::env::var("FAULTMON_WRITE_DOCS").as_deref() == Ok("1") {
        let new = format!("{}{BEGIN}{want}{}", &page[..a], &page[b..]);
        std::fs::write(&path, new).expect("write docs/tests.md");
        return;
    }
    assert!(
        got == want,
        "docs/tests.md's suites are not the test binary's: run FAULTMON_WRITE_DOCS=1 cargo test --release --test integration -- manual::the_tests_page"
    );
    assert!(want.matches("### `").count() >= 20, "{want}");
}

/// The (service, type name) pairs a text quotes: the C header's comments
/// (`Service "robot/pose", type name "faultmon.PoseSample.v1"`) or the contract's docs
/// (`` `"faultmon.PoseSample.v1"` on `robot/pose` ``), each comment read across its lines.
fn quoted_pairs(text: &str, header: bool) -> BTreeSet<(String, String)> {
    let flat: String = text
        .lines()
        .map(|l| l.trim_start().trim_start_matches("///").trim())
        .collect::<Vec<_>>()
        .join(" ");
    let between = |s: &str, open: &str, close: char| -> Option<String> {
        let a = s.find(open)? + open.len();
        Some(s[a..a + s[a..].find(close)?].to_string())
    };
    let mut out = BTreeSet::new();
    if header {
        for part in flat.split("Service \"").skip(1) {
            let service = part.split('"').next().unwrap_or("").to_string();
            if let Some(t) = between(part, "type name \"", '"') {
                out.insert((service, t));
            }
        }
    } else {
        for part in flat.split("`\"faultmon.").skip(1) {
            let t = format!("faultmon.{}", part.split('"').next().unwrap_or(""));
            // The first backticked name with a `/` inside that part of the sentence.
            let service = part
                .split('`')
                .skip(2)
                .step_by(2)
                .take(3)
                .find(|q| q.contains('/') && !q.starts_with('/'));
            if let Some(service) = service {
                out.insert((service.to_string(), t));
            }
        }
    }
    out
}

/// The C header and the contract's docs name each service with its type; both must say the same,
/// and every name must be one the default config derives (`daemon.service_prefix` and the input
/// keys' defaults, `faultmon_client::Domain`), each of the daemon's own services among them.
#[test]
fn the_service_names_in_the_header_and_the_contract_are_the_default_configs() {
    let read = |p: &str| std::fs::read_to_string(root().join(p)).unwrap();
    let header = quoted_pairs(&read("crates/faultmon-contract/include/faultmon.h"), true);
    let docs = quoted_pairs(&read("crates/faultmon-contract/src/lib.rs"), false);
    assert_eq!(
        header, docs,
        "faultmon.h and faultmon-contract's docs disagree on a service or its type"
    );
    let d = faultmon_client::Domain::default();
    let mut derived: BTreeSet<String> = faultmon_client::OWN_SERVICES
        .iter()
        .map(|(leaf, _)| d.own_service(leaf))
        .collect();
    derived.extend([
        d.encoder_service.clone(),
        d.pose_service.clone(),
        d.imu_service.clone(),
    ]);
    let named: BTreeSet<String> = header.iter().map(|(s, _)| s.clone()).collect();
    assert_eq!(
        named, derived,
        "the header names a service the default config does not derive, or misses one"
    );
    // The C client's header names the prefix, not the services.
    let c = read("crates/faultmon-client-c/include/faultmon_client.h");
    assert!(
        c.contains(&format!("\"{}/\"", faultmon_client::DEFAULT_SERVICE_PREFIX)),
        "faultmon_client.h names the default service prefix"
    );
}
