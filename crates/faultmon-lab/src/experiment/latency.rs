//! The latency study (`faultmon-lab experiment --latency`): the real sessions and simulated ones
//! with their poses 0, 15, 50, 100 and 200 ms after their stamps (±20 ms of jitter), fed to the core in the
//! order that delivery makes them arrive ([`replay_delivered`]), beside the recording's own
//! timing. What it shows: the verdicts do not change (a property test checks it on random
//! deliveries too), so a fault is found as often, named as often, and only as much later as the
//! poses are late.

use super::{median, onsets, MakeInjection};
use crate::recording::Recording;
use crate::replay::{
    attribution_reported, consistency_shares, inject, replay_delivered, source_named_after,
    Delivery,
};
use crate::replay_case::{Injection, ReplayResult};
use faultmon_config::Config;
use faultmon_core::detect::heading::Attribution;

/// The pose latencies of the table (ms).
pub const POSE_LATENCIES_MS: [f64; 5] = [0.0, 15.0, 50.0, 100.0, 200.0];
/// The jitter on each pose's latency (± ms).
pub const JITTER_MS: f64 = 20.0;
/// The deliveries of the table: the recording's own, then each latency.
fn deliveries() -> Vec<(String, Delivery)> {
    let mut v = vec![("as recorded".to_string(), Delivery::RECORDED)];
    for (k, l) in POSE_LATENCIES_MS.iter().enumerate() {
        v.push((
            format!("{l:.0} ± {JITTER_MS:.0} ms"),
            Delivery::pose_latency(*l, JITTER_MS, k as u64 + 1),
        ));
    }
    v
}

/// The same verdicts, bit for bit (NaN included), in the same order.
fn same(a: &ReplayResult, b: &ReplayResult) -> bool {
    a.verdicts.len() == b.verdicts.len()
        && a.verdicts
            .iter()
            .zip(&b.verdicts)
            .all(|(x, y)| format!("{x:?}") == format!("{y:?}"))
}

/// Seconds of each simulated session of the study.
pub const SIM_SECONDS: f64 = 120.0;
/// Simulated sessions (seeds 1..=this).
pub const SIM_SESSIONS: u64 = 4;

/// The study's tables, as Markdown: the real sessions (`real`, read with `real_cfg`, which
/// `real_name` names) and [`SIM_SESSIONS`] simulated sessions of [`SIM_SECONDS`] of the robot of
/// `sim_cfg` (`sim_name`), its localization 80 ms late as recorded.
pub fn latency_markdown(
    real_cfg: &Config,
    real_name: &str,
    real: &[Recording],
    sim_cfg: &Config,
    sim_name: &str,
) -> String {
    let mut out = String::new();
    if !real.is_empty() {
        out.push_str(&format!(
            "## {} real sessions (recorded with their poses 15 ms late), `{real_name}`\n\n",
            real.len()
        ));
        out.push_str(&tables(real_cfg, real));
    }
    let sims: Vec<Recording> = (1..=SIM_SESSIONS)
        .map(|seed| {
            let params = crate::sim::SimParams {
                seed,
                ..crate::sim::SimParams::default()
            };
            crate::publishers::record(sim_cfg, &params, &[], SIM_SECONDS)
        })
        .collect();
    out.push_str(&format!(
        "\n## {SIM_SESSIONS} simulated sessions of {SIM_SECONDS:.0} s (poses recorded 80 ms late), `{sim_name}`\n\n"
    ));
    out.push_str(&tables(sim_cfg, &sims));
    out
}

/// The tables of one set of sessions: normal driving, then each fault.
fn tables(imu_cfg: &Config, recs: &[Recording]) -> String {
    let deliveries = deliveries();
    let mut out = normal_table(imu_cfg, recs, &deliveries);
    for case in fault_cases(imu_cfg) {
        out.push_str(&fault_table(imu_cfg, recs, &deliveries, &case));
    }
    out
}

/// Normal driving at each delivery: the verdicts against the recorded timing's, and the FAULT
/// and warning episodes (there should be none).
fn normal_table(imu_cfg: &Config, recs: &[Recording], deliveries: &[(String, Delivery)]) -> String {
    let mut out = format!(
        "### Normal driving, {} sessions\n\n| pose delivery | verdicts as with the recorded timing | FAULT episodes | warning episodes |\n|---|---|---|---|\n",
        recs.len()
    );
    let runs: Vec<Vec<ReplayResult>> = recs
        .iter()
        .map(|r| {
            deliveries
                .iter()
                .map(|(_, d)| replay_delivered(imu_cfg, r, d))
                .collect()
        })
        .collect();
    for (k, (label, _)) in deliveries.iter().enumerate() {
        let mut identical = 0;
        let (mut faults, mut warnings) = (0, 0);
        for per_session in &runs {
            identical += usize::from(same(&per_session[0], &per_session[k]));
            let (mut f, mut w) = (false, false);
            for v in &per_session[k].verdicts {
                faults += u32::from(v.fault && !f);
                warnings += u32::from(v.warning && !w);
                f = v.fault;
                w = v.warning;
            }
        }
        out.push_str(&format!(
            "| {label} | {identical} of {} | {faults} | {warnings} |\n",
            runs.len()
        ));
    }
    out
}

/// A fault case of the table: its label, the injections per onset (one per wheel, or one),
/// the source it should be attributed to, and the injection at an onset on a wheel.
type Case = (String, usize, Attribution, MakeInjection);

/// ε = −0.1 and −0.2 on each wheel, and a localization jump; then (beyond the cases the table was
/// built for) the same wheel faults with the wheels kept consistent, where the encoders'
/// consistency has nothing to say and the heading alone must name them.
fn fault_cases(cfg: &Config) -> Vec<Case> {
    let n = cfg.kinematics.wheel_count();
    let mut cases: Vec<Case> = Vec::new();
    for eps in [-0.1, -0.2] {
        cases.push((
            format!("ε = −{:.2} on each wheel", -eps),
            n,
            Attribution::Encoders,
            Box::new(move |onset_ns, wheel| Injection::Scale {
                wheel,
                eps,
                onset_ns,
            }),
        ));
    }
    cases.push((
        "localization jump 0.1 m".into(),
        1,
        Attribution::Localization,
        Box::new(|onset_ns, _| Injection::Jump {
            dx_m: 0.1,
            onset_ns,
        }),
    ));
    let shares: Vec<_> = (0..n)
        .map(|w| consistency_shares(&cfg.kinematics, w))
        .collect();
    for eps in [-0.1, -0.2] {
        let shares = shares.clone();
        cases.push((
            format!(
                "ε = −{:.2} on each wheel, the wheels kept consistent (a tyre's radius, or a controller closing its loop on the scaled reading)",
                -eps
            ),
            n,
            Attribution::Encoders,
            Box::new(move |onset_ns, wheel| Injection::RigidScale {
                wheel,
                eps,
                onset_ns,
                shares: shares.get(wheel).copied().unwrap_or_default(),
            }),
        ));
    }
    cases
}

/// One fault case at each delivery, injected at 25 % and 50 % of each session.
fn fault_table(
    imu_cfg: &Config,
    recs: &[Recording],
    deliveries: &[(String, Delivery)],
    (label, per, source, make): &Case,
) -> String {
    let mut out = String::new();
    out.push_str(&format!(
        "\n### {label}, at 25 % and 50 % of each session\n\n| pose delivery | trials | found | median delay (s, arrival) | source named within 2 s | ambiguous | wrong | none | named later, driving on | its wait after the first FAULT (s, median, max) | verdicts as with the recorded timing |\n|---|---|---|---|---|---|---|---|---|---|---|\n"
    ));
    let mut faulty = Vec::new();
    for rec in recs {
        for onset in onsets(rec) {
            for w in 0..*per {
                faulty.push((inject(rec, &make(onset, w)), onset));
            }
        }
    }
    let base: Vec<ReplayResult> = faulty
        .iter()
        .map(|(r, _)| replay_delivered(imu_cfg, r, &Delivery::RECORDED))
        .collect();
    for (label, d) in deliveries {
        out.push_str(&fault_row(imu_cfg, &faulty, &base, *source, label, d));
    }
    out
}

/// One row of a fault table: the trials at one delivery, against the recorded timing's `base`.
fn fault_row(
    imu_cfg: &Config,
    faulty: &[(Recording, u64)],
    base: &[ReplayResult],
    source: Attribution,
    label: &str,
    d: &Delivery,
) -> String {
    let (mut delays, mut right, mut amb, mut wrong, mut none, mut identical) =
        (Vec::new(), 0, 0, 0, 0, 0);
    // Those not named within 2 s: when the source would be named if the robot drove on.
    let mut waits: Vec<f64> = Vec::new();
    for ((rec, onset), b) in faulty.iter().zip(base) {
        let r = replay_delivered(imu_cfg, rec, d);
        identical += usize::from(same(b, &r));
        // What the daemon reports 2 s after its FAULT, in arrival time.
        if let Some((at, named)) =
            attribution_reported(&r.verdicts, r.arrival_ns.iter().copied(), *onset)
        {
            delays.push(at.saturating_sub(*onset) as f64 * 1e-9);
            match named {
                Some(a) if a == source => right += 1,
                Some(Attribution::Ambiguous(_)) => amb += 1,
                Some(_) => wrong += 1,
                None => none += 1,
            }
            if named != Some(source) {
                if let Some(w) =
                    source_named_after(&r.verdicts, r.arrival_ns.iter().copied(), *onset, source)
                {
                    waits.push(w as f64 * 1e-9);
                }
            }
        }
    }
    let found_n = delays.len();
    let delay = if delays.is_empty() {
        "—".to_string()
    } else {
        format!("{:.2}", median(delays))
    };
    let later = waits.len();
    let wait = if waits.is_empty() {
        "—".to_string()
    } else {
        let max = waits.iter().copied().fold(0.0, f64::max);
        format!("{:.1}, {max:.1}", median(waits))
    };
    format!(
        "| {label} | {} | {found_n} | {delay} | {right} | {amb} | {wrong} | {none} | {later} | {wait} | {identical} of {} |\n",
        faulty.len(),
        faulty.len()
    )
}
