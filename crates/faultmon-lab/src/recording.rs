//! Recorded encoder and pose streams, read from CSV.
//!
//! Two layouts:
//! - **faultmon CSV** (a directory with `encoders.csv` and `poses.csv`):
//!   `encoders.csv`: header, then `stamp_ns,seq,pos_0,…,pos_{n−1}` (cumulative wheel angles, rad,
//!   in the config's wheel order); `poses.csv`: header, then `stamp_ns,seq,x_m,y_m,theta_rad,flags`
//!   and optionally a last column `arrival_ns` (when the pose was published; default: its stamp);
//!   optionally `imu.csv`: header, then `stamp_ns,seq,wx,wy,wz,ax,ay,az` (rad/s, m/s², robot
//!   frame).
//! - **RB-Kairos** (the real recordings in `data/rb-kairos/`, one session `S` is
//!   `S_wheels.csv`, `S_robot_pose.csv`, `S_odom.csv`): wheel *rates* at 50 Hz with sensor stamps,
//!   integrated here (trapezoid) into cumulative angles; poses at ≈10 Hz with recording (bag)
//!   times, mapped to sensor time by subtracting the recording delay (the odometry's stamp is
//!   ≈0.015 s behind its recording time) plus an optional localization lag; the odometry twist
//!   for calibration; the IMU (`S_imu.csv`, ≈40 Hz, when present) at its sensor stamps. Wheel
//!   order: back_left, back_right, front_left, front_right.

use faultmon_core::kinematics::MAX_WHEELS;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A failure to read a recording; names the file and line.
#[derive(Debug, Error)]
pub enum RecordingError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Read {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A line could not be parsed.
    #[error("{path}:{line}: {msg}")]
    Parse {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        msg: String,
    },
}

/// One recorded pose.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RecordedPose {
    /// The time the pose refers to (ns).
    pub stamp_ns: u64,
    /// When it was published (ns; its stamp when the recording does not say).
    pub arrival_ns: u64,
    /// Map x, y (m) and heading (rad).
    pub pose: [f64; 3],
    /// The contract's flags (bit 0: discontinuity).
    pub flags: u32,
}

/// One recorded encoder sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RecordedEncoders {
    /// Sensor time (ns).
    pub stamp_ns: u64,
    /// Cumulative wheel angles (rad), in the order of [`Recording::wheel_names`].
    pub angles_rad: [f64; MAX_WHEELS],
}

/// One sample of the base's own odometry twist (for `calibrate`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RecordedTwist {
    /// Sensor time (ns).
    pub stamp_ns: u64,
    /// Body-frame `[vx (m/s), vy (m/s), ωz (rad/s)]`.
    pub twist: [f64; 3],
}

/// One recorded IMU sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RecordedImu {
    /// Sensor time (ns).
    pub stamp_ns: u64,
    /// Angular velocity (rad/s), robot frame.
    pub angular_velocity_rad_s: [f64; 3],
    /// Linear acceleration (m/s²).
    pub linear_acceleration_m_s2: [f64; 3],
}

/// One recorded session.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording {
    /// Session name.
    pub name: String,
    /// Wheel names in the order of the angles.
    pub wheel_names: Vec<String>,
    /// The encoder samples, in stamp order.
    pub encoders: Vec<RecordedEncoders>,
    /// Wheel rates at the encoder stamps (rad/s), when the recording has them.
    pub wheel_rates: Vec<[f64; MAX_WHEELS]>,
    /// The poses, in stamp order.
    pub poses: Vec<RecordedPose>,
    /// The base's own odometry, when recorded.
    pub odom_twist: Vec<RecordedTwist>,
    /// The IMU, when recorded, in stamp order.
    pub imu: Vec<RecordedImu>,
    /// Localization samples the reader could not turn into poses (a `/tf` stamp outside the
    /// chain's other transforms), reported with the counts.
    pub poses_dropped: usize,
}

impl Recording {
    /// The first and last encoder stamps (ns; 0 when there are none).
    pub fn span_ns(&self) -> (u64, u64) {
        (
            self.encoders.first().map_or(0, |e| e.stamp_ns),
            self.encoders.last().map_or(0, |e| e.stamp_ns),
        )
    }
}

/// The RB-Kairos wheel order.
pub const KAIROS_WHEELS: [&str; 4] = ["back_left", "back_right", "front_left", "front_right"];

/// Delay from the RB-Kairos sensor clock to its recording clock (s), from the odometry.
pub const KAIROS_RECORDING_DELAY_S: f64 = 0.015;

fn read_rows(path: &Path) -> Result<Vec<(usize, Vec<f64>)>, RecordingError> {
    let text = faultmon_client::files::read_text_bounded(
        path,
        faultmon_client::files::cap::RECORDING_TEXT,
    )
    .map_err(|e| RecordingError::Read {
        path: path.to_path_buf(),
        source: e.into(),
    })?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let mut v = Vec::new();
        for field in line.split(',') {
            v.push(
                field
                    .trim()
                    .parse::<f64>()
                    .map_err(|_| RecordingError::Parse {
                        path: path.to_path_buf(),
                        line: i + 1,
                        msg: format!("'{field}' is not a number"),
                    })?,
            );
        }
        rows.push((i + 1, v));
    }
    Ok(rows)
}

fn secs_to_ns(path: &Path, line: usize, s: f64) -> Result<u64, RecordingError> {
    if (0.0..1.8e10).contains(&s) {
        Ok((s * 1e9).round() as u64)
    } else {
        Err(RecordingError::Parse {
            path: path.to_path_buf(),
            line,
            msg: format!("time {s} s is not a plausible epoch time"),
        })
    }
}

fn need(path: &Path, line: usize, row: &[f64], n: usize) -> Result<(), RecordingError> {
    if row.len() < n {
        return Err(RecordingError::Parse {
            path: path.to_path_buf(),
            line,
            msg: format!("{} columns, expected at least {n}", row.len()),
        });
    }
    Ok(())
}

/// The RB-Kairos sessions found in `dir` (names `S` with `S_wheels.csv`), sorted.
pub fn kairos_sessions(dir: &Path) -> Vec<String> {
    let mut out: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .filter_map(|e| {
                    e.file_name()
                        .to_str()
                        .and_then(|n| n.strip_suffix("_wheels.csv"))
                        .map(str::to_string)
                })
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}

/// Reads RB-Kairos session `name` from `dir`; `pose_lag_s` is added to the recording delay.
/// `scale` multiplies the rates of one wheel from a time on (fault injection before integration).
pub fn read_kairos(dir: &Path, name: &str, pose_lag_s: f64) -> Result<Recording, RecordingError> {
    let wheels_path = dir.join(format!("{name}_wheels.csv"));
    let pose_path = dir.join(format!("{name}_robot_pose.csv"));
    let odom_path = dir.join(format!("{name}_odom.csv"));
    let mut rec = Recording {
        name: name.to_string(),
        wheel_names: KAIROS_WHEELS.iter().map(|s| s.to_string()).collect(),
        ..Default::default()
    };
    let mut angles = [0.0; MAX_WHEELS];
    let mut prev = None;
    for (line, row) in read_rows(&wheels_path)? {
        need(&wheels_path, line, &row, 9)?;
        let t = secs_to_ns(&wheels_path, line, row[0])?;
        let mut r = [0.0; MAX_WHEELS];
        r[..4].copy_from_slice(&row[5..9]);
        faultmon_ros_map::joints::integrate_rates(&mut angles, &mut prev, t, &r);
        rec.encoders.push(RecordedEncoders {
            stamp_ns: t,
            angles_rad: angles,
        });
        rec.wheel_rates.push(r);
    }
    let delay = KAIROS_RECORDING_DELAY_S + pose_lag_s;
    for (line, row) in read_rows(&pose_path)? {
        need(&pose_path, line, &row, 4)?;
        let arrival = secs_to_ns(&pose_path, line, row[0])?;
        let stamp = secs_to_ns(&pose_path, line, row[0] - delay)?;
        rec.poses.push(RecordedPose {
            stamp_ns: stamp,
            arrival_ns: arrival,
            pose: [row[1], row[2], row[3]],
            flags: 0,
        });
    }
    if odom_path.exists() {
        for (line, row) in read_rows(&odom_path)? {
            need(&odom_path, line, &row, 8)?;
            rec.odom_twist.push(RecordedTwist {
                stamp_ns: secs_to_ns(&odom_path, line, row[1])?,
                twist: [row[5], row[6], row[7]],
            });
        }
    }
    let imu_path = dir.join(format!("{name}_imu.csv"));
    if imu_path.exists() {
        for (line, row) in read_rows(&imu_path)? {
            need(&imu_path, line, &row, 8)?;
            rec.imu.push(RecordedImu {
                stamp_ns: secs_to_ns(&imu_path, line, row[1])?,
                angular_velocity_rad_s: [row[2], row[3], row[4]],
                linear_acceleration_m_s2: [row[5], row[6], row[7]],
            });
        }
    }
    Ok(rec)
}

/// Reads a recording in faultmon CSV from `dir` (`encoders.csv`, `poses.csv`).
pub fn read_faultmon(dir: &Path) -> Result<Recording, RecordingError> {
    let enc_path = dir.join("encoders.csv");
    let pose_path = dir.join("poses.csv");
    let mut rec = Recording {
        name: dir
            .file_name()
            .map_or_else(|| "recording".into(), |n| n.to_string_lossy().to_string()),
        ..Default::default()
    };
    for (line, row) in read_rows(&enc_path)? {
        need(&enc_path, line, &row, 3)?;
        let n = row.len() - 2;
        if n > MAX_WHEELS {
            return Err(RecordingError::Parse {
                path: enc_path.clone(),
                line,
                msg: format!("{n} wheels, at most {MAX_WHEELS}"),
            });
        }
        let mut a = [0.0; MAX_WHEELS];
        a[..n].copy_from_slice(&row[2..]);
        if rec.wheel_names.is_empty() {
            rec.wheel_names = (0..n).map(|i| format!("wheel{i}")).collect();
        }
        rec.encoders.push(RecordedEncoders {
            stamp_ns: row[0] as u64,
            angles_rad: a,
        });
    }
    for (line, row) in read_rows(&pose_path)? {
        need(&pose_path, line, &row, 6)?;
        let stamp = row[0] as u64;
        let arrival = row.get(6).map_or(stamp, |a| *a as u64);
        rec.poses.push(RecordedPose {
            stamp_ns: stamp,
            arrival_ns: arrival,
            pose: [row[2], row[3], row[4]],
            flags: row[5] as u32,
        });
    }
    let imu_path = dir.join("imu.csv");
    if imu_path.exists() {
        for (line, row) in read_rows(&imu_path)? {
            need(&imu_path, line, &row, 8)?;
            rec.imu.push(RecordedImu {
                stamp_ns: row[0] as u64,
                angular_velocity_rad_s: [row[2], row[3], row[4]],
                linear_acceleration_m_s2: [row[5], row[6], row[7]],
            });
        }
    }
    Ok(rec)
}

/// Writes a recording in faultmon CSV to `dir`.
pub fn write_faultmon(rec: &Recording, dir: &Path) -> std::io::Result<()> {
    use std::fmt::Write as _;
    std::fs::create_dir_all(dir)?;
    let n = rec.wheel_names.len();
    let mut e = String::from("stamp_ns,seq");
    for i in 0..n {
        let _ = write!(e, ",pos_{i}");
    }
    e.push('\n');
    for (k, s) in rec.encoders.iter().enumerate() {
        let _ = write!(e, "{},{}", s.stamp_ns, k + 1);
        for v in &s.angles_rad[..n] {
            let _ = write!(e, ",{v:e}");
        }
        e.push('\n');
    }
    std::fs::write(dir.join("encoders.csv"), e)?;
    let mut p = String::from("stamp_ns,seq,x_m,y_m,theta_rad,flags,arrival_ns\n");
    for (k, rp) in rec.poses.iter().enumerate() {
        let (t, arr, x, f) = (rp.stamp_ns, rp.arrival_ns, rp.pose, rp.flags);
        let _ = writeln!(
            p,
            "{t},{},{:e},{:e},{:e},{f},{arr}",
            k + 1,
            x[0],
            x[1],
            x[2]
        );
    }
    std::fs::write(dir.join("poses.csv"), p)?;
    if rec.imu.is_empty() {
        return Ok(());
    }
    let mut m = String::from("stamp_ns,seq,wx_rad_s,wy_rad_s,wz_rad_s,ax_m_s2,ay_m_s2,az_m_s2\n");
    for (k, s) in rec.imu.iter().enumerate() {
        let (w, a) = (s.angular_velocity_rad_s, s.linear_acceleration_m_s2);
        let _ = writeln!(
            m,
            "{},{},{:e},{:e},{:e},{:e},{:e},{:e}",
            s.stamp_ns,
            k + 1,
            w[0],
            w[1],
            w[2],
            a[0],
            a[1],
            a[2]
        );
    }
    std::fs::write(dir.join("imu.csv"), m)
}
