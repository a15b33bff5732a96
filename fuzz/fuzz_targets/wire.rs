//! Arbitrary bytes as a stream of wire samples (encoder, pose, IMU, reset) at arbitrary times,
//! fed to the daemon's engine exactly as the daemon would, with `[imu]` configured and the heading
//! test active. Properties checked on every input: no panic; every sample counted as accepted or
//! rejected; never OK while an input (the IMU included) has sent only rejected samples past its
//! deadline; each input in the engine's event stream once, its numbers without a gap.
#![no_main]

use faultmon_config::Config;
use faultmon_contract::{counter, state, EncoderSample, ImuSample, PoseSample, ResetRequest};
use faultmon_engine::events::Event;
use faultmon_engine::Engine;
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fn config() -> &'static Config {
    static CFG: OnceLock<Config> = OnceLock::new();
    CFG.get_or_init(|| {
        Config::from_toml("[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n[detectors]\nactive = [\"cusum\", \"wheel\", \"wheel-seq\", \"heading\"]\n[imu]\n", "fuzz")
            .expect("fuzz config")
    })
}

fn u64_at(b: &[u8], i: usize) -> u64 {
    let mut a = [0u8; 8];
    for (k, v) in a.iter_mut().enumerate() {
        *v = b.get(i + k).copied().unwrap_or(0);
    }
    u64::from_le_bytes(a)
}

fuzz_target!(|data: &[u8]| {
    let cfg = config();
    let deadline = cfg
        .daemon
        .encoder_deadline_ns
        .max(cfg.daemon.pose_deadline_ns);
    let mut e = Engine::new(cfg.clone(), 0);
    let mut now = 1_000_000_000u64;
    let (mut enc_fed, mut pose_fed, mut imu_fed) = (0u64, 0u64, 0u64);
    let (mut last_enc_ok, mut last_pose_ok) = (None::<u64>, None::<u64>);
    let mut last_imu_ok = None::<u64>;
    let imu_deadline = cfg.imu.as_ref().map_or(0, |i| i.deadline_ns);
    let imu_accepted = |e: &mut Engine, now: u64| {
        let st = e.status(now, 1);
        e.heading_status(&st, 1).imu_accepted
    };
    let mut last_obs = None::<u64>;
    let evidence_deadline = cfg.daemon.observation_deadline_ns;
    let mut next_order = 1u64;
    // Records of 1 tag byte + 2 bytes of time step + payload bytes.
    let mut i = 0;
    while i + 3 <= data.len() {
        let tag = data[i];
        now =
            now.saturating_add(u64::from(u16::from_le_bytes([data[i + 1], data[i + 2]])) * 10_000);
        i += 3;
        let before = e.status(now, 1).counters;
        let imu_before = imu_accepted(&mut e, now);
        match tag % 4 {
            0 => {
                let p = &data[i..(i + 88).min(data.len())];
                let mut pos = [0.0; 8];
                for (k, v) in pos.iter_mut().enumerate() {
                    *v = f64::from_bits(u64_at(p, 24 + 8 * k));
                }
                let s = EncoderSample {
                    stamp_ns: if tag & 4 != 0 { now } else { u64_at(p, 0) },
                    seq: u64_at(p, 8),
                    wheel_count: u64_at(p, 16) as u32,
                    _reserved: (u64_at(p, 16) >> 32) as u32,
                    position_rad: pos,
                };
                enc_fed += 1;
                e.on_encoder(&s, now);
                i += 88;
            }
            1 => {
                let p = &data[i..(i + 48).min(data.len())];
                let s = PoseSample {
                    stamp_ns: if tag & 4 != 0 { now } else { u64_at(p, 0) },
                    seq: u64_at(p, 8),
                    x_m: f64::from_bits(u64_at(p, 16)),
                    y_m: f64::from_bits(u64_at(p, 24)),
                    theta_rad: f64::from_bits(u64_at(p, 32)),
                    flags: u64_at(p, 40) as u32,
                    _reserved: (u64_at(p, 40) >> 32) as u32,
                };
                pose_fed += 1;
                e.on_pose(&s, now);
                i += 48;
            }
            2 => {
                let p = &data[i..(i + 72).min(data.len())];
                let f = |k: usize| f64::from_bits(u64_at(p, 16 + 8 * k));
                let s = ImuSample {
                    stamp_ns: if tag & 4 != 0 { now } else { u64_at(p, 0) },
                    seq: u64_at(p, 8),
                    angular_velocity_rad_s: [f(0), f(1), f(2)],
                    linear_acceleration_m_s2: [f(3), f(4), f(5)],
                    flags: u64_at(p, 64) as u32,
                    _reserved: (u64_at(p, 64) >> 32) as u32,
                };
                imu_fed += 1;
                e.on_imu(&s, now);
                i += 72;
            }
            _ => {
                let p = &data[i..(i + 16).min(data.len())];
                // The loop's previous read of the queue: up to 2^16 µs (65 ms) before now.
                let earliest = now.saturating_sub((u64_at(p, 0) & 0xffff) * 1000);
                e.on_reset(
                    &ResetRequest {
                        stamp_ns: u64_at(p, 0),
                        seq: u64_at(p, 8),
                    },
                    u128::from(tag),
                    now,
                    earliest,
                );
                i += 16;
            }
        }
        // The engine's stream: the one input just given, numbered right after the last event.
        let mut inputs_in_stream = 0;
        e.take_events(|ev| {
            assert_eq!(
                ev.order, next_order,
                "the event stream skipped or repeated a number"
            );
            next_order += 1;
            inputs_in_stream += u32::from(matches!(
                ev.event,
                Event::Encoder(_) | Event::Pose(_) | Event::Imu(_) | Event::Reset { .. }
            ));
        });
        assert_eq!(inputs_in_stream, 1, "each input is in the stream once");
        let after = e.status(now, 1).counters;
        if after[counter::ENCODER_ACCEPTED] > before[counter::ENCODER_ACCEPTED] {
            last_enc_ok = Some(now);
        }
        if after[counter::POSE_ACCEPTED] > before[counter::POSE_ACCEPTED] {
            last_pose_ok = Some(now);
        }
        if after[counter::OBSERVATIONS] > before[counter::OBSERVATIONS] {
            last_obs = Some(now);
        }
        if imu_accepted(&mut e, now) > imu_before {
            last_imu_ok = Some(now);
        }
        let snap = e.snapshot(now);
        let stale = |t: Option<u64>| t.is_none_or(|t| now - t > deadline);
        if stale(last_enc_ok) || stale(last_pose_ok) {
            assert_ne!(
                snap.state,
                state::OK,
                "OK with an input stale or only rejected"
            );
        }
        if last_imu_ok.is_none_or(|t| now - t > imu_deadline) {
            assert_ne!(
                snap.state,
                state::OK,
                "OK with the IMU stale or only rejected"
            );
        }
        if last_obs.is_none_or(|t| now - t > evidence_deadline) {
            assert_ne!(
                snap.state,
                state::OK,
                "OK without an observation within the deadline"
            );
        }
    }
    let c = e.status(now, 1).counters;
    assert_eq!(
        c[counter::ENCODER_ACCEPTED] + c[counter::ENCODER_REJECTED],
        enc_fed
    );
    assert_eq!(
        c[counter::POSE_ACCEPTED] + c[counter::POSE_REJECTED],
        pose_fed
    );
    let st = e.status(now, 1);
    let h = e.heading_status(&st, 1);
    assert_eq!(h.imu_accepted + h.imu_rejected, imu_fed);
});
