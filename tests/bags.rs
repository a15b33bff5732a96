//! rosbag2 (MCAP) recordings as input. The real RB-Kairos sessions, written as bags by
//! `tests/python/kairos_to_bag.py` (the `rosbags` package) — JointState with the robot's joint
//! names shuffled, the pose as `/amcl_pose` in one bag and as the `/tf` chain in another — must
//! replay, tune and calibrate exactly as their CSVs do. Every bad input gets its message and exit
//! code, on a bag written here from the simulated robot (no data or Python needed for those).

use crate::util::{lab_bin, root, shipped_config, succeeds, OutputWithin, CHILD_TIMEOUT};
use faultmon_lab::recording::Recording;
use faultmon_ros_map::msgs::{self, names};
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("faultmon-bag-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

use crate::util::kairos_data as kairos;

fn python_has_rosbags() -> bool {
    crate::util::python_has("rosbags, numpy", "rosbags==0.11.9")
}

const SESSIONS: [&str; 4] = [
    "normal_plan",
    "normal_plan_1",
    "window_plan",
    "window_plan_1",
];

fn faultmon(args: &[&str]) -> String {
    let out = succeeds(Command::new(lab_bin()).current_dir(root()).args(args));
    String::from_utf8(out.stdout).unwrap()
}

/// `faultmon ARGS` with the bags after `--bag` each.
fn with_bags(args: &[&str], bags: &[PathBuf], extra: &[&str]) -> String {
    let mut a: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    for b in bags {
        a.push("--bag".into());
        a.push(b.display().to_string());
    }
    a.extend(extra.iter().map(|s| s.to_string()));
    faultmon(&a.iter().map(String::as_str).collect::<Vec<_>>())
}

#[test]
fn kairos_bags_replay_tune_and_calibrate_exactly_as_their_csvs() {
    let Some(data) = kairos() else { return };
    if !python_has_rosbags() {
        return;
    }
    let dir = scratch("kairos");
    let mut amcl = Vec::new();
    let mut tf = Vec::new();
    for (k, s) in SESSIONS.iter().enumerate() {
        for (mode, list) in [("amcl", &mut amcl), ("tf", &mut tf)] {
            let out = dir.join(mode).join(s);
            std::fs::create_dir_all(out.parent().unwrap()).unwrap();
            succeeds(
                Command::new("python3")
                    .arg(root().join("tests/python/kairos_to_bag.py"))
                    .args([&data, Path::new(s), &out])
                    .args(["--pose", mode, "--seed", &k.to_string()]),
            );
            assert!(out.join("metadata.yaml").exists());
            list.push(out);
        }
    }
    let d = data.display().to_string();
    let csv = |args: &[&str], extra: &[&str]| {
        let mut a = args.to_vec();
        a.extend(["--data", &d]);
        a.extend(extra);
        faultmon(&a)
    };
    for inject in [&[][..], &["--inject", "scale:back_right:-0.2@0.25"][..]] {
        let want = csv(&["replay"], inject);
        assert_eq!(want.matches("session ").count(), 4, "{want}");
        assert_eq!(with_bags(&["replay"], &amcl, inject), want, "/amcl_pose");
        let mut tf_args = inject.to_vec();
        tf_args.extend(["--pose-topic", "/tf"]);
        assert_eq!(with_bags(&["replay"], &tf, &tf_args), want, "/tf");
    }
    // The injected fault is found in each session (the output above is the CSV's to the letter).
    let inj = csv(&["replay"], &["--inject", "scale:back_right:-0.2@0.25"]);
    assert!(inj.matches("wheel-seq fired at").count() >= 3, "{inj}");
    // Tune prints its proposal to 17 digits, where a yaw that went through a quaternion and back
    // differs in the last one: the same proposal to 1e-9.
    let tune = csv(&["tune"], &[]);
    assert!(tune.contains("[detectors"), "{tune}");
    same_numbers(&with_bags(&["tune"], &amcl, &[]), &tune);
    same_numbers(&with_bags(&["tune"], &tf, &["--pose-topic", "/tf"]), &tune);
    let cal = csv(&["calibrate"], &[]);
    assert!(cal.contains("radius 0.12"), "{cal}");
    assert_eq!(with_bags(&["calibrate"], &amcl, &[]), cal);
    assert_eq!(with_bags(&["calibrate"], &tf, &[]), cal);
    // The experiment's real-data study runs on the bags as on the CSVs.
    let cfg =
        faultmon_config::Config::from_file(&root().join("config/examples/rb-kairos.toml")).unwrap();
    let source = faultmon_lab::replay::Source::Bags(amcl.clone(), Box::new(cfg.ros.clone()));
    faultmon_lab::experiment::study::real_study(&cfg, &source, Path::new("rb-kairos.toml"))
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

/// `a` and `b` are the same text but for numbers, which agree to 1e-9 (relative).
fn same_numbers(a: &str, b: &str) {
    let split = |s: &str| -> Vec<String> {
        s.split(|c: char| c.is_whitespace() || c == ',' || c == '[' || c == ']')
            .filter(|t| !t.is_empty())
            .map(str::to_string)
            .collect()
    };
    let (ta, tb) = (split(a), split(b));
    assert_eq!(ta.len(), tb.len(), "{a}\n---\n{b}");
    for (x, y) in ta.iter().zip(&tb) {
        match (x.parse::<f64>(), y.parse::<f64>()) {
            (Ok(u), Ok(v)) => assert!(
                (u - v).abs() <= 1e-9 * u.abs().max(v.abs()),
                "{x} vs {y}\n{a}\n---\n{b}"
            ),
            _ => assert_eq!(x, y, "{a}\n---\n{b}"),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// A bag written here, from the simulated robot: every bad input, and the position path.

/// A channel of a bag being written.
struct Bag {
    w: mcap::Writer<std::io::BufWriter<std::fs::File>>,
    channels: std::collections::BTreeMap<String, u16>,
}

impl Bag {
    fn create(path: &Path) -> Bag {
        let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
        Bag {
            w: mcap::Writer::new(f).unwrap(),
            channels: Default::default(),
        }
    }

    fn write<T: serde::Serialize>(&mut self, topic: &str, ty: &str, log_ns: u64, m: &T) {
        let id = match self.channels.get(topic) {
            Some(id) => *id,
            None => {
                let schema = self.w.add_schema(ty, "ros2msg", b"").unwrap();
                let id = self
                    .w
                    .add_channel(schema, topic, "cdr", &Default::default())
                    .unwrap();
                self.channels.insert(topic.to_string(), id);
                id
            }
        };
        let data = msgs::encode(m).unwrap();
        self.w
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: id,
                    sequence: 0,
                    log_time: log_ns,
                    publish_time: log_ns,
                },
                &data,
            )
            .unwrap();
    }

    fn finish(mut self) {
        self.w.finish().unwrap();
    }
}

fn header(ns: u64, frame: &str) -> msgs::Header {
    msgs::Header {
        stamp: msgs::Time::from_ns(ns),
        frame_id: frame.into(),
    }
}

/// Writes `rec` as a bag: JointState with positions (names reversed, plus a caster joint),
/// `/amcl_pose`, and `/tf` (map → odom identity, odom → base_link the pose); `backwards` makes
/// that many JointState stamps go back by 15 ms (behind the sample before).
fn write_bag(rec: &Recording, path: &Path, backwards: usize) {
    let mut b = Bag::create(path);
    let n = rec.wheel_names.len();
    let (mut e, mut p) = (0, 0);
    while e < rec.encoders.len() || p < rec.poses.len() {
        let take_pose = e >= rec.encoders.len()
            || (p < rec.poses.len() && rec.poses[p].arrival_ns <= rec.encoders[e].stamp_ns);
        if take_pose {
            let rp = &rec.poses[p];
            let pose = msgs::Pose {
                position: msgs::Vector3 {
                    x: rp.pose[0],
                    y: rp.pose[1],
                    z: 0.0,
                },
                orientation: msgs::Quaternion::from_yaw(rp.pose[2]),
            };
            let m = msgs::PoseWithCovarianceStamped {
                header: header(rp.stamp_ns, "map"),
                pose: msgs::PoseWithCovariance {
                    pose,
                    covariance: Default::default(),
                },
            };
            b.write("/amcl_pose", names::POSE_COV, rp.arrival_ns, &m);
            let tf = |parent: &str, child: &str, t: msgs::Transform| msgs::TransformStamped {
                header: header(rp.stamp_ns, parent),
                child_frame_id: child.into(),
                transform: t,
            };
            let m = msgs::TfMessage {
                transforms: vec![
                    tf("map", "odom", msgs::Transform::default()),
                    tf(
                        "odom",
                        "base_link",
                        msgs::Transform {
                            translation: pose.position,
                            rotation: pose.orientation,
                        },
                    ),
                ],
            };
            b.write("/tf", names::TF, rp.arrival_ns, &m);
            p += 1;
        } else {
            let s = &rec.encoders[e];
            let mut stamp = s.stamp_ns;
            if e > 10 && e % 50 == 0 && e / 50 <= backwards {
                stamp -= 15_000_000;
            }
            let mut name: Vec<String> = rec.wheel_names.iter().rev().cloned().collect();
            let mut position: Vec<f64> = s.angles_rad[..n].iter().rev().copied().collect();
            name.push("caster_joint".into());
            position.push(0.0);
            let m = msgs::JointState {
                header: header(stamp, ""),
                name,
                position,
                velocity: vec![],
                effort: vec![],
            };
            b.write("/joint_states", names::JOINT_STATE, s.stamp_ns, &m);
            e += 1;
        }
    }
    b.finish();
}

fn sim_bag(dir: &Path, backwards: usize) -> (Recording, PathBuf) {
    let cfg = shipped_config();
    let params = faultmon_lab::sim::SimParams {
        seed: 5,
        ..Default::default()
    };
    let rec = faultmon_lab::publishers::record(&cfg, &params, &[], 20.0);
    let path = dir.join(if backwards > 0 {
        "back.mcap"
    } else {
        "sim.mcap"
    });
    write_bag(&rec, &path, backwards);
    (rec, path)
}

#[test]
fn a_bag_reads_back_what_was_written_by_position_and_through_tf() {
    let dir = scratch("roundtrip");
    let (rec, path) = sim_bag(&dir, 0);
    let cfg = shipped_config();
    let ros = cfg.ros.clone();
    let names = cfg.kinematics.names();
    let odo = faultmon_lab::bag::Purpose::Monitor;
    let back = faultmon_lab::bag::read_bag(&path, &ros, names, 0.0, odo).unwrap();
    assert_eq!(back.encoders, rec.encoders, "positions, matched by name");
    assert_eq!(back.poses.len(), rec.poses.len());
    for (a, b) in back.poses.iter().zip(&rec.poses) {
        assert_eq!((a.stamp_ns, a.arrival_ns), (b.stamp_ns, b.arrival_ns));
        for d in 0..3 {
            let diff = (a.pose[d] - b.pose[d]).abs();
            let diff = if d == 2 {
                faultmon_core::se2::wrap_angle(diff).abs()
            } else {
                diff
            };
            assert!(diff < 1e-9, "{a:?} {b:?}");
        }
    }
    let tf_ros = faultmon_config::raw::RawRos {
        pose_topic: "/tf".into(),
        ..ros.clone()
    };
    let via_tf = faultmon_lab::bag::read_bag(&path, &tf_ros, names, 0.0, odo).unwrap();
    assert_eq!(via_tf.poses.len(), rec.poses.len());
    assert!(via_tf
        .poses
        .iter()
        .zip(&back.poses)
        .all(|(a, b)| (a.pose[0] - b.pose[0]).abs() < 1e-9 && a.stamp_ns == b.stamp_ns));
    // The CLI replays it like the simulated run it is: quiet, every pose interval observed.
    let out = faultmon_at(&["replay", "-c", "config/faultmon.toml", "--bag"], &path);
    assert!(
        out.contains("0 samples rejected") && !out.contains("FAULT"),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn faultmon_at(args: &[&str], bag: &Path) -> String {
    let mut a = args.to_vec();
    let b = bag.display().to_string();
    a.push(&b);
    faultmon(&a)
}

/// Runs `faultmon ARGS` expecting failure: its exit code and stderr.
fn fails(args: &[&str]) -> (i32, String) {
    let out = Command::new(lab_bin())
        .current_dir(root())
        .args(args)
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "{args:?} succeeded: {err}");
    (out.status.code().unwrap_or(-1), err)
}

#[test]
fn every_bad_bag_gets_its_message_and_exit_code() {
    let dir = scratch("bad");
    let (_, good) = sim_bag(&dir, 0);
    let g = good.display().to_string();
    let c = ["-c", "config/faultmon.toml"];
    let run = |extra: &[&str]| {
        let mut a = vec!["replay"];
        a.extend(c);
        a.extend(["--bag", &g]);
        a.extend(extra);
        fails(&a)
    };
    // No such topic: the bag's topics are listed with their types.
    let (code, err) = run(&["--pose-topic", "/pose"]);
    assert_eq!(code, 65, "{err}");
    assert!(
        err.contains("no messages on /pose")
            && err.contains("/amcl_pose [geometry_msgs/msg/PoseWithCovarianceStamped")
            && err.contains("/joint_states [sensor_msgs/msg/JointState"),
        "{err}"
    );
    // A topic of another type.
    let (code, err) = run(&["--pose-topic", "/joint_states"]);
    assert_eq!(code, 65, "{err}");
    assert!(
        err.contains("/joint_states is sensor_msgs/msg/JointState, expected"),
        "{err}"
    );
    let (code, err) = run(&["--joint-states-topic", "/amcl_pose"]);
    assert_eq!(code, 65, "{err}");
    assert!(err.contains("expected sensor_msgs/msg/JointState"), "{err}");
    // A configured joint missing from the messages.
    let (code, err) = run(&["--joint", "front_left=fl_wheel_joint"]);
    assert_eq!(code, 65, "{err}");
    assert!(
        err.contains("no joint \"fl_wheel_joint\" (wheel front_left)")
            && err.contains("caster_joint"),
        "{err}"
    );
    // A joint mapped for a wheel the robot does not have: a usage error.
    let (code, err) = run(&["--joint", "middle=m_joint"]);
    assert_eq!(code, 64, "{err}");
    assert!(err.contains("ros.joints.middle"), "{err}");
    // A frame chain that never connects.
    let (code, err) = run(&["--pose-topic", "/tf", "--map-frame", "world"]);
    assert_eq!(code, 65, "{err}");
    assert!(
        err.contains("no transform chain world -> base_link")
            && err.contains("base_link <- odom <- map"),
        "{err}"
    );
    // A truncated file, and one that is no MCAP at all.
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"stamp_ns,seq\n1,2\n").unwrap();
    for f in [&cut, &junk] {
        let f = f.display().to_string();
        let (code, err) = fails(&["replay", "-c", "config/faultmon.toml", "--bag", &f]);
        assert_eq!(code, 65, "{err}");
        assert!(err.contains("not a readable MCAP file"), "{err}");
    }
    // Missing, a directory that is no bag, and a sqlite3 bag.
    let (code, err) = fails(&["replay", "--bag", "/nonexistent/bag"]);
    assert_eq!(code, 66, "{err}");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let (code, err) = fails(&["replay", "--bag", &empty.display().to_string()]);
    assert_eq!(code, 66, "{err}");
    assert!(err.contains("not a rosbag2 bag"), "{err}");
    let db3 = dir.join("old");
    std::fs::create_dir_all(&db3).unwrap();
    std::fs::write(db3.join("old_0.db3"), b"SQLite format 3\0").unwrap();
    let (code, err) = fails(&["replay", "--bag", &db3.display().to_string()]);
    assert_eq!(code, 65, "{err}");
    assert!(err.contains("ros2 bag convert"), "{err}");
    // Calibrate needs the base's odometry: its absence lists what the bag has.
    let (code, err) = fails(&["calibrate", "-c", "config/faultmon.toml", "--bag", &g]);
    assert_eq!(code, 65, "{err}");
    assert!(
        err.contains("no messages on /odom") && err.contains("/tf ["),
        "{err}"
    );
    // Mapping flags without a bag, and --session with bags: refused, not ignored.
    let (code, err) = fails(&["replay", "--pose-topic", "/tf"]);
    assert_eq!(code, 64, "{err}");
    let (code, err) = run(&["--session", "normal_plan"]);
    assert_eq!(code, 64, "{err}");
    assert!(err.contains("--session"), "{err}");
    // `replay --recording` on what is not a flight recording: a bag (MCAP, other channels), junk,
    // nothing.
    let (code, err) = fails(&["replay", "--recording", &g]);
    assert_eq!(code, 65, "{err}");
    assert!(err.contains("not a faultmon flight recording"), "{err}");
    let (code, err) = fails(&["replay", "--recording", &junk.display().to_string()]);
    assert_eq!(code, 65, "{err}");
    let (code, _) = fails(&["replay", "--recording", "/nonexistent.mcap"]);
    assert_eq!(code, 66);
    let (code, err) = fails(&["replay", "--recording", &g, "--bag", &g]);
    assert_eq!(code, 64, "{err}");
    // Stamps going backwards are kept and counted by the core, as live.
    let (_, back) = sim_bag(&dir, 3);
    let out = faultmon_at(&["replay", "-c", "config/faultmon.toml", "--bag"], &back);
    assert!(out.contains("3 samples rejected"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------
// Corrupt input never panics: a valid bag and a valid flight recording with bytes flipped,
// truncated or spliced are read to an error (or, where the damage missed what is read, a
// recording), never a panic.

mod corrupt {
    use super::*;
    use proptest::prelude::*;
    use std::sync::OnceLock;

    /// A small bag, a small flight recording (written by the recorder's own writer), and the
    /// directory for the damaged copies.
    fn sources() -> &'static (Vec<u8>, Vec<u8>, PathBuf) {
        static SOURCES: OnceLock<(Vec<u8>, Vec<u8>, PathBuf)> = OnceLock::new();
        SOURCES.get_or_init(|| {
            use faultmon_contract::{state, EncoderSample, PoseSample, SafetyState};
            use faultmon_flight_file as file;
            use faultmon_flight_file::{Event, Timed, Trigger, Window};
            let dir = scratch("corrupt");
            let cfg = shipped_config();
            let params = faultmon_lab::sim::SimParams {
                seed: 9,
                ..Default::default()
            };
            let rec = faultmon_lab::publishers::record(&cfg, &params, &[], 2.0);
            let path = dir.join("small.mcap");
            write_bag(&rec, &path, 0);
            let st = |t: u64, s: u32| SafetyState {
                stamp_ns: t,
                seq: t,
                input_stamp_ns: t,
                state: s,
                cause: 0,
                min_probability: f64::NAN,
            };
            let w = Window {
                event: Event {
                    trigger: Trigger::Fault,
                    at_ns: 1_500_000_000,
                    from: st(1_400_000_000, state::OK),
                    to: st(1_500_000_000, state::FAULT),
                    isolated_wheel: 2,
                    scale_error: -0.3,
                    reset: None,
                },
                from_ns: 1_000_000_000,
                to_ns: 3_000_000_000,
                daemon_start_ns: 1_000_000_000,
                complete_history: true,
                counters_at_close: [1; faultmon_contract::STATUS_COUNTERS],
                ring_overwrites: 0,
                encoders: rec
                    .encoders
                    .iter()
                    .enumerate()
                    .map(|(k, e)| Timed {
                        // The engine's numbers put every pose before every encoder sample.
                        order: 1_000_000 + k as u64,
                        at_ns: e.stamp_ns,
                        value: EncoderSample {
                            stamp_ns: e.stamp_ns,
                            seq: k as u64 + 1,
                            wheel_count: 4,
                            _reserved: 0,
                            position_rad: e.angles_rad,
                        },
                    })
                    .collect(),
                poses: rec
                    .poses
                    .iter()
                    .enumerate()
                    .map(|(k, p)| Timed {
                        order: k as u64 + 1,
                        at_ns: p.arrival_ns,
                        value: PoseSample {
                            stamp_ns: p.stamp_ns,
                            seq: k as u64 + 1,
                            x_m: p.pose[0],
                            y_m: f64::INFINITY,
                            theta_rad: p.pose[2],
                            flags: 0,
                            _reserved: 0,
                        },
                    })
                    .collect(),
                imu: vec![],
                resets: vec![],
                states: vec![
                    Timed {
                        order: 0,
                        at_ns: 1_400_000_000,
                        value: st(1_400_000_000, state::OK),
                    },
                    Timed {
                        order: 0,
                        at_ns: 1_500_000_000,
                        value: st(1_500_000_000, state::FAULT),
                    },
                ],
                statuses: vec![],
                ros: vec![
                    Timed {
                        order: 0,
                        at_ns: 1_400_000_000,
                        value: faultmon_contract::RosStatus {
                            stamp_ns: 1_399_000_000,
                            flags: faultmon_contract::ros_flag::MOTION_ALLOWED,
                            ..Default::default()
                        },
                    },
                    Timed {
                        order: 0,
                        at_ns: 1_800_000_000,
                        value: faultmon_contract::RosStatus {
                            stamp_ns: 1_799_000_000,
                            stop_started_ns: 1_510_000_000,
                            last_stop_time_s: 0.2,
                            last_stop_distance_m: 0.04,
                            stops: 1,
                            resets_requested: 1,
                            last_reset_at_ns: 1_700_000_000,
                            last_reset_caller: [1; 16],
                            last_reset_outcome: faultmon_contract::ros_reset::REFUSED,
                            ..Default::default()
                        },
                    },
                ],
                verdicts: vec![],
                config: std::sync::Arc::new(file::RecordedConfig::of(&cfg)),
            };
            let recording = dir.join("recording.mcap");
            file::write(&recording, &w, 0).unwrap();
            // Written and read back: the NaN and the ∞ survive JSON.
            let back = file::read(&recording).unwrap();
            assert_eq!(back.states.len(), 2);
            assert!(back.states[0].min_probability.is_nan());
            assert!(back.inputs.iter().any(|(_, i)| matches!(
                i,
                file::Input::Pose(p) if p.y_m == f64::INFINITY
            )));
            assert_eq!(back.event_input_stamp_ns, 1_500_000_000);
            // The inputs come back in the engine's order, not by arrival.
            let first_encoder = back
                .inputs
                .iter()
                .position(|(_, i)| matches!(i, file::Input::Encoder(_)));
            assert_eq!(
                first_encoder,
                Some(w.poses.len()),
                "every pose first, as numbered"
            );
            // A file from before the numbers (all 0): by arrival.
            let mut old = w.clone();
            old.encoders.iter_mut().for_each(|e| e.order = 0);
            old.poses.iter_mut().for_each(|p| p.order = 0);
            let old_file = dir.join("unnumbered.mcap");
            file::write(&old_file, &old, 0).unwrap();
            let back_old = file::read(&old_file).unwrap();
            assert!(
                back_old.inputs.windows(2).all(|p| p[0].0 <= p[1].0),
                "by arrival"
            );
            assert_eq!(back_old.inputs.len(), back.inputs.len());
            // The ROS 2 adapter's statuses: the stop after the event, the request with its caller.
            assert_eq!(
                back.stop,
                Some(file::StopSeen {
                    started_ns: 1_510_000_000,
                    stopped_ns: Some(1_710_000_000),
                    distance_m: Some(0.04),
                    overdue: false,
                })
            );
            assert_eq!(
                back.ros_resets,
                vec![(
                    1_700_000_000,
                    "01010101.01010101.01010101.01010101".to_string(),
                    "refused".to_string()
                )]
            );
            (
                std::fs::read(&path).unwrap(),
                std::fs::read(&recording).unwrap(),
                dir,
            )
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]
        #[test]
        fn damaged_bags_and_recordings_are_errors_never_panics(
            flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..8),
            cut in any::<prop::sample::Index>(),
            truncate in any::<bool>(),
            case in 0u32..1_000_000,
        ) {
            let (bag, recording, dir) = sources();
            let mut bytes = if case % 2 == 0 { bag.clone() } else { recording.clone() };
            for (at, b) in &flips {
                let i = at.index(bytes.len());
                bytes[i] ^= b | 1;
            }
            if truncate {
                bytes.truncate(cut.index(bytes.len()));
            }
            let path = dir.join(format!("damaged-{case}-{}.mcap", std::process::id()));
            std::fs::write(&path, &bytes).unwrap();
            let cfg = shipped_config();
            for pose_topic in ["/amcl_pose", "/tf"] {
                let ros = faultmon_config::raw::RawRos {
                    pose_topic: pose_topic.into(),
                    ..cfg.ros.clone()
                };
                let _ = faultmon_lab::bag::read_bag(
                    &path,
                    &ros,
                    cfg.kinematics.names(),
                    0.0,
                    faultmon_lab::bag::Purpose::Monitor,
                );
            }
            let _ = faultmon_flight_file::read(&path);
            std::fs::remove_file(&path).ok();
        }
    }
}

/// A recording written from a real engine's stream, with every kind of message in it: each
/// message carries exactly the fields its channel's schema declares (the writer and the schema
/// table cannot drift apart), and every channel has at least one message.
#[test]
fn every_recorded_message_carries_exactly_its_schemas_fields() {
    use faultmon_engine::events::Event as E;
    use faultmon_flight_file::{self as file, Timed};
    let cfg = faultmon_config::Config::from_toml(
        "[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n[imu]\n",
        "t",
    )
    .unwrap();
    let mut e = faultmon_engine::Engine::new(cfg.clone(), 0);
    let d =
        faultmon_core::testing::drive(&cfg.kinematics, &[(400, [0.3, 0.0, 0.2])], 100, 10, None);
    let mut w = file::Window {
        event: file::Event {
            trigger: file::Trigger::Fault,
            at_ns: 1,
            from: e.safety_state(0),
            to: e.safety_state(0),
            isolated_wheel: 1,
            scale_error: -0.2,
            reset: None,
        },
        from_ns: 0,
        to_ns: u64::MAX,
        daemon_start_ns: 0,
        complete_history: true,
        counters_at_close: [0; faultmon_contract::STATUS_COUNTERS],
        ring_overwrites: 0,
        encoders: vec![],
        poses: vec![],
        imu: vec![],
        resets: vec![],
        states: vec![],
        statuses: vec![],
        ros: vec![Timed {
            at_ns: 1,
            order: 0,
            value: faultmon_contract::RosStatus::default(),
        }],
        verdicts: vec![],
        config: std::sync::Arc::new(file::RecordedConfig::of(&cfg)),
    };
    fn timed<T>(ev: &faultmon_engine::events::Numbered, value: T) -> Timed<T> {
        Timed {
            at_ns: ev.at_ns,
            order: ev.order,
            value,
        }
    }
    let take = |e: &mut faultmon_engine::Engine, w: &mut file::Window| {
        e.take_events(|ev| match ev.event {
            E::Encoder(v) => w.encoders.push(timed(ev, v)),
            E::Pose(v) => w.poses.push(timed(ev, v)),
            E::Imu(v) => w.imu.push(timed(ev, v)),
            E::Verdict(v) => w.verdicts.push(timed(ev, v)),
            E::State { state, .. } => w.states.push(timed(ev, state)),
            E::Reset {
                request,
                origin,
                accepted,
                ..
            } => w.resets.push(timed(
                ev,
                file::ResetRecord {
                    request,
                    publisher: origin,
                    accepted,
                },
            )),
            E::Attribution { .. } => {}
        })
    };
    crate::engine_properties::feed_drive(
        &mut e,
        &d,
        |_, _| {},
        |e, k, now| {
            let imu = faultmon_contract::ImuSample {
                stamp_ns: now,
                seq: k as u64 + 1,
                angular_velocity_rad_s: [0.0, 0.0, 0.2],
                linear_acceleration_m_s2: [0.0, 0.0, 9.81],
                flags: 0,
                _reserved: 0,
            };
            e.on_imu(&imu, now);
            if k == 200 {
                let r = faultmon_contract::ResetRequest {
                    stamp_ns: now,
                    seq: 1,
                };
                e.on_reset(&r, 7, now, now);
                w.statuses.push(Timed {
                    at_ns: now,
                    order: 0,
                    value: e.status(now, 100_000_000),
                });
            }
            if k % 10 == 0 {
                e.safety_state(now);
            }
            take(e, &mut w);
        },
    );
    let dir = std::env::temp_dir().join(format!("faultmon-schema-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("all.mcap");
    file::write(&path, &w, 0).unwrap();
    let buf = std::fs::read(&path).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    file::mcap_read::for_each_message(&buf, |m| {
        let want: std::collections::BTreeSet<&str> = file::schema_fields(m.topic)
            .unwrap_or_else(|| panic!("{}: not a channel of the schema table", m.topic))
            .into_iter()
            .collect();
        let v: serde_json::Value = serde_json::from_slice(m.data).unwrap();
        let got: std::collections::BTreeSet<&str> =
            v.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(
            got, want,
            "{}: the message's fields and its schema's",
            m.topic
        );
        seen.insert(m.topic.to_string());
    })
    .unwrap();
    let all: std::collections::BTreeSet<String> =
        file::topic::ALL.iter().map(|t| t.to_string()).collect();
    assert_eq!(seen, all, "every channel has a message");
    let _ = std::fs::remove_dir_all(&dir);
}
