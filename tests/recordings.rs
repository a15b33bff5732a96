//! Recordings: a generated one replayed through the CLI gives the known verdicts (golden), and
//! the real RB-Kairos sessions — carried in `data/rb-kairos` — calibrate, stay
//! quiet with the tuned config, and reveal injected faults.

use crate::util::{lab_bin, root, succeeds, OutputWithin, CHILD_TIMEOUT};
use faultmon_config::Config;
use faultmon_lab::recording::{read_faultmon, write_faultmon, RecordedEncoders, Recording};
use faultmon_lab::replay::{inject, replay};
use faultmon_lab::replay_case::Injection;
use faultmon_lab::sim::{Fault, FaultKind, SimParams};
use std::process::Command;

use crate::util::kairos_data as data_dir;

fn generated(cfg: &Config, faults: Vec<Fault>, seconds: f64) -> Recording {
    // The same recorder as `faultmon-lab sim --record`.
    let params = SimParams {
        seed: 21,
        ..SimParams::default()
    };
    let mut rec = faultmon_lab::publishers::record(cfg, &params, &faults, seconds);
    rec.name = "generated".into();
    rec
}

#[test]
fn generated_recording_replays_to_the_known_verdicts() {
    let cfg = crate::util::shipped_config();
    let dir = std::env::temp_dir().join(format!("faultmon-rec-{}", std::process::id()));
    let rec = generated(
        &cfg,
        vec![Fault {
            kind: FaultKind::Scale {
                wheel: 2,
                eps: -0.3,
            },
            onset_s: 30.0,
        }],
        60.0,
    );
    write_faultmon(&rec, &dir).unwrap();
    let back = read_faultmon(&dir).unwrap();
    assert_eq!(back.encoders.len(), rec.encoders.len());
    assert_eq!(back.poses.len(), rec.poses.len());
    // Replayed in-process: quiet for 30 s, then the fault, on back_left (wheel 2).
    let r = replay(&cfg, &back);
    let onset = 31_000_000_000;
    assert!(r
        .verdicts
        .iter()
        .all(|v| v.observation.t1_ns >= onset || !v.fault));
    let first = r.first_fault(onset).expect("detected");
    let delay = (first.observation.t1_ns - onset) as f64 * 1e-9;
    assert!(delay < 5.0, "{delay}");
    let named = r
        .verdicts
        .iter()
        .rev()
        .find_map(|v| v.isolation.filter(|i| i.confident))
        .expect("isolated");
    assert_eq!(named.wheel, 2);
    assert!((named.scale_error + 0.3).abs() < 0.03, "{named:?}");
    // The CLI replay of the same files agrees.
    let out = succeeds(Command::new(lab_bin()).args([
        "replay",
        "--config",
        root().join("config/faultmon.toml").to_str().unwrap(),
        "--data",
        dir.to_str().unwrap(),
        "--every",
        "10",
    ]));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains(&format!("{} observations", r.counters.observations)),
        "{text}"
    );
    assert!(
        text.contains("wheel  fired at") && text.contains("back_left"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn wheel_travel_to_detection_is_the_path_the_wheels_report() {
    // 1 m straight ahead in 100 steps, then a full turn on the spot in 100 more: the travel
    // column of the real-data table must read these back from the encoders alone.
    let cfg = Config::from_file(&root().join("config/faultmon.toml")).unwrap();
    let kin = &cfg.kinematics;
    let n = kin.wheel_count();
    let mut angles = [0.0; 8];
    let mut rec = Recording {
        name: "by hand".into(),
        wheel_names: kin.names().to_vec(),
        encoders: vec![RecordedEncoders {
            stamp_ns: 0,
            angles_rad: angles,
        }],
        wheel_rates: vec![],
        poses: vec![],
        odom_twist: vec![],
        imu: vec![],
        poses_dropped: 0,
    };
    let step = |m: [f64; 3], angles: &mut [f64; 8]| {
        let mut d = [0.0; 8];
        kin.wheels_from_body(m, &mut d);
        for i in 0..n {
            angles[i] += d[i];
        }
    };
    for k in 1..=200u64 {
        let m = if k <= 100 {
            [0.01, 0.0, 0.0]
        } else {
            [0.0, 0.0, std::f64::consts::TAU / 100.0]
        };
        step(m, &mut angles);
        rec.encoders.push(RecordedEncoders {
            stamp_ns: k * 10_000_000,
            angles_rad: angles,
        });
    }
    let ms = 1_000_000;
    let faultmon_lab::experiment::Travel {
        path_m: path,
        turn_rad: turn,
    } = faultmon_lab::experiment::real::wheel_travel(&cfg, &rec, 0, 1000 * ms);
    assert!(
        (path - 1.0).abs() < 1e-9 && turn.abs() < 1e-9,
        "{path} {turn}"
    );
    let faultmon_lab::experiment::Travel {
        path_m: path,
        turn_rad: turn,
    } = faultmon_lab::experiment::real::wheel_travel(&cfg, &rec, 500 * ms, 2000 * ms);
    assert!((path - 0.5).abs() < 1e-9, "{path}");
    assert!((turn - std::f64::consts::TAU).abs() < 1e-9, "{turn}");
}

#[test]
fn a_short_experiment_runs_and_writes_the_figure() {
    let svg = std::env::temp_dir().join(format!("faultmon-fig-{}.svg", std::process::id()));
    let out = succeeds(
        Command::new(lab_bin())
            .current_dir(root())
            .args([
                "experiment",
                "--runs",
                "2",
                "--fa-hours",
                "0.2",
                "--long-onset-s",
                "300",
                "--after-s",
                "200",
                "--real",
                "/nonexistent",
                "--svg",
            ])
            .arg(&svg),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for row in [
        "| ε = -0.05 |",
        "| ε = -0.40 |",
        "| ε = -0.01 | 0/2 | 0/2 |",
        "collision",
        "false alarms in 0 simulated hours",
        "SKIPPED",
    ] {
        assert!(text.contains(row), "missing {row:?} in\n{text}");
    }
    // ε = −0.2 is found by both, the default well before the paper's test.
    let line = text
        .lines()
        .find(|l| l.starts_with("| ε = -0.20 |"))
        .unwrap();
    assert!(line.matches("2/2").count() >= 2, "{line}");
    // Figure 3 (error bars per ε, both sets, a legend) and the representative runs beside it.
    let fig = std::fs::read_to_string(&svg).unwrap();
    assert!(
        fig.starts_with("<svg")
            && fig.contains("default detectors")
            && fig.contains("all data since start")
            && fig.matches("<line").count() > 10
            && fig.trim_end().ends_with("</svg>"),
        "{fig}"
    );
    for run in ["run-scale-0.1.svg", "run-collision.svg"] {
        let p = svg.with_file_name(run);
        let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(text.contains("<polyline"), "{run}");
        std::fs::remove_file(&p).ok();
    }
    std::fs::remove_file(&svg).ok();
}

#[test]
fn real_sessions_calibrate_stay_quiet_and_reveal_injected_faults() {
    let Some(dir) = data_dir() else { return };
    let cfg = Config::from_file(&root().join("config/examples/rb-kairos.toml")).unwrap();
    let recs = crate::util::kairos_sessions(&cfg, dir);
    assert_eq!(recs.len(), 4);
    // Calibration finds the robot's published geometry (radius ≈ 0.125 m).
    let fit = faultmon_lab::calibrate::fit_mecanum(&recs).unwrap();
    assert!(
        (fit.radius_m - 0.125).abs() < 0.003 && fit.r2.iter().all(|r| *r > 0.99),
        "{fit:?}"
    );
    for r in &recs {
        let res = replay(&cfg, r);
        assert!(
            res.verdicts.iter().all(|v| !v.fault),
            "false alarm on {}",
            r.name
        );
        assert!(
            res.counters.pose_repeats_merged > 0,
            "repeated poses are merged"
        );
    }
    // ε = −0.2 on back_right from 25 %: detected, and that wheel named.
    let r = &recs[2];
    let (t0, t1) = r.span_ns();
    let onset = t0 + (t1 - t0) / 4;
    let res = replay(
        &cfg,
        &inject(
            r,
            &Injection::Scale {
                wheel: 1,
                eps: -0.2,
                onset_ns: onset,
            },
        ),
    );
    let first = res
        .first_fault(onset)
        .expect("ε = −0.2 detected on real data");
    assert!((first.observation.t1_ns - onset) as f64 * 1e-9 < 25.0);
    let named = res
        .verdicts
        .iter()
        .rev()
        .find_map(|v| v.isolation.filter(|i| i.confident))
        .expect("wheel named");
    assert_eq!(named.wheel, 1);
    // The stuck robot: within 1.5 s.
    let res = replay(&cfg, &inject(r, &Injection::FreezePose { onset_ns: onset }));
    let first = res.first_fault(onset).expect("stuck robot detected");
    assert!((first.observation.t1_ns - onset) as f64 * 1e-9 <= 1.5);
}

#[test]
fn sim_records_a_recording_that_tune_and_replay_read() {
    let dir = std::env::temp_dir().join(format!("faultmon-simrec-{}", std::process::id()));
    let cfg_path = root().join("config/faultmon.toml");
    succeeds(Command::new(lab_bin()).args([
        "sim",
        "--config",
        cfg_path.to_str().unwrap(),
        "--seed",
        "9",
        "--duration",
        "120",
        "--record",
        dir.to_str().unwrap(),
    ]));
    let rec = read_faultmon(&dir).unwrap();
    assert_eq!(rec.encoders.len(), 12_000);
    assert!(rec.poses.len() >= 1199);
    // Normal driving: replayed with the shipped config, no fault; tune proposes a config that parses.
    let r = replay(&crate::util::shipped_config(), &rec);
    assert!(r.verdicts.iter().all(|v| !v.fault));
    let out = succeeds(Command::new(lab_bin()).args([
        "tune",
        "--config",
        cfg_path.to_str().unwrap(),
        "--data",
        dir.to_str().unwrap(),
    ]));
    let text = String::from_utf8_lossy(&out.stdout);
    let section: String = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .collect::<Vec<_>>()
        .join("\n");
    let proposed = format!("[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n{section}\n");
    Config::from_toml(&proposed, "tuned").unwrap();

    // The run drawn, as a person would look at it: a PNG of the promised size with a figure on
    // it, and the same as SVG; an unknown extension is refused before any work (exit 64).
    let png = dir.join("run.png");
    let svg = dir.join("run.svg");
    for plot in [&png, &svg] {
        succeeds(
            Command::new(lab_bin())
                .args(["replay", "--config", cfg_path.to_str().unwrap()])
                .args([
                    "--data",
                    dir.to_str().unwrap(),
                    "--inject",
                    "scale:1:-0.3@0.5",
                ])
                .arg("--plot")
                .arg(plot),
        );
    }
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), faultmon_lab::plot::REPLAY_SIZE);
    let mut colours = std::collections::HashSet::new();
    let mut ink = 0usize;
    for p in img.pixels() {
        colours.insert(p.0);
        ink += usize::from(p.0 != [255, 255, 255]);
    }
    let area = img.width() as usize * img.height() as usize;
    assert!(
        colours.len() > 20,
        "{} colours: not a figure",
        colours.len()
    );
    assert!(
        ink > area / 50 && ink < area / 2,
        "{ink} of {area} pixels drawn"
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.starts_with("<svg")
            && text.contains("<polyline")
            && text.contains("statistic / threshold")
    );
    let out = Command::new(lab_bin())
        .args(["replay", "--config", cfg_path.to_str().unwrap()])
        .args(["--data", dir.to_str().unwrap(), "--plot", "run.pdf"])
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(64),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains(".svg or .png"));
    assert!(
        String::from_utf8_lossy(&out.stdout).is_empty(),
        "refused before any work"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The shipped CoBot thresholds are what their provenance says: `faultmon-lab tune` on one simulated
/// hour of normal driving, seed 300, 0.01 false alarms per hour (rounded in the file), with
/// `wheel-seq` active. Keeps the
/// simulator's differential-like robot — and so the README's tables — from drifting unnoticed.
#[test]
fn the_shipped_thresholds_are_tune_on_their_recording() {
    let cfg = crate::util::shipped_config();
    let params = SimParams {
        seed: 300,
        ..SimParams::default()
    };
    let rec = faultmon_lab::publishers::record(&cfg, &params, &[], 3600.0);
    let p = faultmon_lab::tune::propose(&cfg, &[rec], 0.01, None).unwrap();
    let (got, shipped) = (&p.raw.detectors, &cfg.raw.detectors);
    for k in 0..3 {
        // The file holds them rounded to 3 and 4 decimals.
        for (what, g, s, half) in [
            (
                "cusum.threshold",
                got.cusum.threshold[k],
                shipped.cusum.threshold[k],
                5e-4,
            ),
            (
                "window.sum_std",
                got.window.sum_std[k],
                shipped.window.sum_std[k],
                5e-5,
            ),
        ] {
            assert!(
                (g - s).abs() <= half,
                "{what}[{k}]: tune gives {g}, shipped {s}"
            );
        }
    }
    assert!((got.wheel.z - shipped.wheel.z).abs() < 0.01);
    let w = (&got.wheel, &shipped.wheel);
    for (what, g, s, half) in [
        (
            "wheel.min_travel_m",
            w.0.min_travel_m,
            w.1.min_travel_m,
            5e-3,
        ),
        ("wheel.seq_margin", w.0.seq_margin, w.1.seq_margin, 5e-3),
        ("wheel.seq_noise_m", w.0.seq_noise_m, w.1.seq_noise_m, 5e-5),
        (
            "wheel.seq_threshold",
            w.0.seq_threshold,
            w.1.seq_threshold,
            0.05,
        ),
    ] {
        assert!((g - s).abs() <= half, "{what}: tune gives {g}, shipped {s}");
    }
}

/// The committed results page equals a rerun: `docs/results/real-data.md` is what
/// `faultmon-lab experiment --markdown docs/results` writes for the real-data study, so a number
/// in the docs can never drift from the code (regenerate it with that command).
#[test]
fn the_committed_real_data_results_are_a_rerun() {
    let Some(data) = data_dir() else {
        return;
    };
    // As the experiment names them by default (relative to the repository, the tests' cwd).
    let (data_name, config_name) = (
        std::path::PathBuf::from("data/rb-kairos"),
        std::path::PathBuf::from("config/examples/rb-kairos.toml"),
    );
    let source = if data == root().join("data/rb-kairos") {
        faultmon_lab::replay::Source::Dir(data_name)
    } else {
        // $FAULTMON_DATA elsewhere: same data, another path in the header; compare the tables.
        faultmon_lab::replay::Source::Dir(data)
    };
    let cfg = faultmon_config::Config::from_file(&root().join(&config_name)).unwrap();
    let recs = faultmon_lab::replay::load_recordings(
        &cfg,
        &source,
        &[],
        0.0,
        faultmon_lab::bag::Purpose::Monitor,
    )
    .unwrap();
    let rerun = format!(
        "{}{}",
        faultmon_lab::experiment::report::generated_header("the real-data study"),
        faultmon_lab::experiment::study::real_study_markdown(
            &cfg,
            &recs,
            &source.describe(),
            &config_name
        )
    );
    let committed = std::fs::read_to_string(root().join("docs/results/real-data.md")).unwrap();
    let table = |s: &str| {
        s.lines()
            .filter(|l| l.starts_with('|'))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(
        table(&committed),
        table(&rerun),
        "docs/results/real-data.md is stale: run `cargo run --release -p faultmon-lab -- experiment --markdown docs/results`"
    );
    if matches!(source, faultmon_lab::replay::Source::Dir(ref d) if d.is_relative()) {
        assert_eq!(committed, rerun);
    }
}

/// `tune --min-fault`: the owner's smallest fault worth a stop becomes `seq_min_eps`, with the
/// expected delay for it from the measured noise; one inside the robot's own mismatch is raised
/// beyond it, saying so; a value that is no scale error is refused naming the flag.
#[test]
fn tune_takes_the_smallest_fault_worth_a_stop() {
    let Some(data) = data_dir() else {
        return;
    };
    let run = |m: &str| {
        Command::new(lab_bin())
            .args(["tune", "--config"])
            .arg(root().join("config/examples/rb-kairos.toml"))
            .arg("--data")
            .arg(&data)
            .arg(format!("--min-fault={m}"))
            .output_within(CHILD_TIMEOUT)
            .unwrap()
    };
    let out = run("0.05");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("seq_min_eps = 0.05\n"), "{text}");
    let delay = |t: &str| -> f64 {
        t.split("expected delay of the sequential wheel test for it: ")
            .nth(1)
            .and_then(|r| r.split(" s").next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no expected delay in {t}"))
    };
    let d05 = delay(&text);
    let text10 = String::from_utf8_lossy(&run("0.1").stdout).to_string();
    // A larger fault is found sooner, and both within a plausible range for this noise.
    assert!(delay(&text10) < d05 && d05.is_finite(), "{d05} vs {text10}");
    let low = String::from_utf8_lossy(&run("0.02").stdout).to_string();
    assert!(low.contains("inside the robot's own mismatch"), "{low}");
    let bad = run("2");
    assert_eq!(bad.status.code(), Some(64));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--min-fault"));
}

/// docs/results/bias.md is `experiment --bias` rerun: 50 simulated starts per fault with a gyro
/// bias of their own and the real sessions with the bias moved by ±0.003 rad/s — and no
/// attribution in it names a wrong source (an unsettled bias makes it ambiguous instead).
#[test]
fn the_committed_bias_study_is_a_rerun_never_wrong_and_right_once_settled() {
    let Some(data) = data_dir() else {
        return;
    };
    let load = |p: &str| faultmon_config::Config::from_file(&root().join(p)).unwrap();
    let real = load("config/examples/rb-kairos-imu.toml");
    let recs = crate::util::kairos_sessions(&real, data);
    let rerun = faultmon_lab::experiment::bias::bias_markdown(
        &load("config/examples/cobot-imu.toml"),
        &faultmon_lab::sim::SimParams::default(),
        &real,
        &recs,
        faultmon_lab::experiment::driver::BIAS_STARTS,
    )
    .unwrap();
    assert!(
        rerun.contains("wrong attributions in every table: 0"),
        "{rerun}"
    );
    // Once the bias has settled, the real wheel faults of 20 % and the 0.3 m jumps are named
    // right in ≥ 95 % of the runs (the column "settled before the onset: detected, right").
    let real_section = rerun
        .split("### Real sessions")
        .nth(1)
        .expect("the real sessions' table");
    for fault in ["ε = -0.20 on each wheel", "localization jump 0.3 m"] {
        let row = real_section
            .lines()
            .find(|l| l.starts_with(&format!("| {fault} |")))
            .unwrap_or_else(|| panic!("no row for {fault}: {rerun}"));
        let cell = row.split('|').nth(8).unwrap().trim();
        let (found, right) = cell.split_once(", ").unwrap();
        let found: u32 = found.parse().unwrap();
        let right: u32 = right.split(' ').next().unwrap().parse().unwrap();
        assert!(
            found >= 8 && 100 * right >= 95 * found,
            "{fault}: {right} of {found} right once settled\n{row}"
        );
    }
    crate::util::assert_results_page("bias.md", "--bias", &rerun);
}

/// With the IMU, the sequential wheel test's heading channel finds a 10 % wheel error on the
/// real sessions in ≥ 95 % of the runs, in under 10 s (median), with no false alarm on them, also
/// with each one held out; and the shipped channel values are what `tune` measures on them.
#[test]
fn with_the_imu_real_eps_minus_0_1_is_found_within_10_s_and_the_channel_is_tuned() {
    let Some(data) = data_dir() else {
        return;
    };
    let cfg = Config::from_file(&root().join("config/examples/rb-kairos-imu.toml")).unwrap();
    let recs = crate::util::kairos_sessions(&cfg, data);
    let mut delays = Vec::new();
    let mut trials = 0;
    for rec in &recs {
        let (t0, t1) = rec.span_ns();
        assert!(
            faultmon_lab::replay::replay(&cfg, rec)
                .verdicts
                .iter()
                .all(|v| !v.fault),
            "{}: a normal session raises no alarm",
            rec.name
        );
        for f in [0.25, 0.5] {
            let onset_ns = t0 + ((t1 - t0) as f64 * f) as u64;
            for wheel in 0..cfg.kinematics.wheel_count() {
                trials += 1;
                let faulty = faultmon_lab::replay::inject(
                    rec,
                    &faultmon_lab::replay_case::Injection::Scale {
                        wheel,
                        eps: -0.1,
                        onset_ns,
                    },
                );
                if let Some(v) = faultmon_lab::replay::replay(&cfg, &faulty).first_fault(onset_ns) {
                    delays.push((v.observation.t1_ns - onset_ns) as f64 * 1e-9);
                }
            }
        }
    }
    delays.sort_by(f64::total_cmp);
    let median = delays[delays.len() / 2];
    assert!(
        100 * delays.len() >= 95 * trials && median <= 10.0,
        "found {} of {trials}, median {median:.1} s",
        delays.len()
    );
    // No false alarm with each session held out and the rest tuned (the channel too).
    for h in faultmon_lab::tune::holdout(&cfg, &recs, 0.01).unwrap() {
        assert_eq!(h.faulty_verdicts, 0, "{} held out: {h:?}", h.session);
    }
    // The shipped values are tune's, rounded.
    let p = faultmon_lab::tune::propose(&cfg, &recs, 0.01, None).unwrap();
    let (got, shipped) = (p.raw.imu.unwrap(), cfg.raw.imu.clone().unwrap());
    assert!((got.wheel_yaw_ratio - shipped.wheel_yaw_ratio).abs() < 0.005);
    assert!((got.wheel_heading_noise_rad - shipped.wheel_heading_noise_rad).abs() < 1e-4);
    assert!((got.wheel_heading_margin - shipped.wheel_heading_margin).abs() < 1e-3);
    // The encoders' consistency: tune's chunk noise, rounded up, and no window of normal driving
    // comes within the look-elsewhere of the attribution's bar.
    let c = p
        .heading
        .and_then(|h| h.consistency)
        .expect("four mecanum wheels are redundant");
    let shipped = cfg.raw.detectors.attribution.consistency_noise_m;
    assert!(shipped >= c.noise_m && shipped - c.noise_m < 1e-4, "{c:?}");
    assert!(c.chunks >= 100 && c.largest_fit < 0.0, "{c:?}");
}
