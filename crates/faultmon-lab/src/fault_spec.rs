//! One fault specification for `sim --fault`, `demo --fault` and `replay --inject`:
//! `KIND@AT`, parsed once (`FromStr`), then resolved against a robot's wheel names — for the
//! simulator with `AT` in seconds from the start, for a recording with `AT` as a fraction of the
//! session.
//!
//! Kinds: `scale:WHEEL:EPS` (the wheel reports (1 + ε) of its travel), `stuck:WHEEL`,
//! `collision`, `jump:DX_M` (the localization jumps along map x and stays there),
//! `jump-yaw:RAD` (its heading jumps), `drift:RATE_M_S` (it drifts along map x), `freeze` (the pose
//! stops), `gyro-bias:RATE_RAD_S` (the gyro's bias steps), `gyro-scale:EPS` (the gyro reads
//! (1 + ε) of the yaw rate). `WHEEL` is an index or a name of the config. A recording takes all
//! but `stuck` and `collision` (they change the motion itself, which a recording cannot); the
//! gyro kinds need a recording with an IMU.

use crate::recording::Recording;
use crate::replay_case::Injection;
use crate::sim::{Fault, FaultKind};
use std::str::FromStr;
use thiserror::Error;

/// A wheel as the spec names it.
#[derive(Clone, Debug, PartialEq)]
pub enum WheelRef {
    /// By index in the config's wheel order.
    Index(usize),
    /// By the config's wheel name.
    Name(String),
}

/// The fault, its wheel not yet resolved.
#[derive(Clone, Debug, PartialEq)]
pub enum SpecKind {
    /// `scale:WHEEL:EPS`.
    Scale {
        /// The wheel.
        wheel: WheelRef,
        /// Relative scale error, > −1.
        eps: f64,
    },
    /// `stuck:WHEEL`.
    Stuck {
        /// The wheel.
        wheel: WheelRef,
    },
    /// `collision`.
    Collision,
    /// `jump:DX_M`.
    Jump {
        /// Jump of the localization along x (m).
        dx_m: f64,
    },
    /// `drift:RATE_M_S`.
    Drift {
        /// Drift rate of the localization (m/s).
        rate_m_s: f64,
    },
    /// `freeze`.
    Freeze,
    /// `jump-yaw:RAD`.
    YawJump {
        /// Jump of the localization's heading (rad).
        dtheta_rad: f64,
    },
    /// `gyro-bias:RATE_RAD_S`.
    GyroBias {
        /// Added gyro bias (rad/s).
        rate_rad_s: f64,
    },
    /// `gyro-scale:EPS`.
    GyroScale {
        /// Relative error of the gyro.
        eps: f64,
    },
}

/// A parsed `KIND@AT`.
#[derive(Clone, Debug, PartialEq)]
pub struct FaultSpec {
    /// What happens.
    pub kind: SpecKind,
    /// When: seconds (simulator) or a fraction of the session (recording).
    pub at: f64,
    text: String,
}

impl std::fmt::Display for FaultSpec {
    /// The spec as given (a child process is handed it unchanged).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

/// What is wrong with a fault specification; each names the spec as given.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum FaultSpecError {
    /// No `@AT`.
    #[error("fault '{spec}': missing '@AT' (seconds for the simulator, a fraction 0 to 1 of a recording)")]
    MissingOnset {
        /// The spec.
        spec: String,
    },
    /// A value that is not a finite number.
    #[error("fault '{spec}': '{value}' is not a finite number")]
    NotANumber {
        /// The spec.
        spec: String,
        /// The value.
        value: String,
    },
    /// ε ≤ −1.
    #[error("fault '{spec}': ε must be > −1")]
    EpsTooSmall {
        /// The spec.
        spec: String,
    },
    /// An unknown kind or the wrong number of fields.
    #[error("fault '{spec}': expected scale:WHEEL:EPS, stuck:WHEEL, collision, jump:DX_M, jump-yaw:RAD, drift:RATE_M_S, freeze, gyro-bias:RATE_RAD_S or gyro-scale:EPS, then @AT")]
    UnknownKind {
        /// The spec.
        spec: String,
    },
    /// A wheel the config does not have.
    #[error(
        "fault '{spec}': wheel '{wheel}' is neither an index below {count} nor one of {names:?}"
    )]
    UnknownWheel {
        /// The spec.
        spec: String,
        /// The wheel as given.
        wheel: String,
        /// Wheels in the config.
        count: usize,
        /// Their names.
        names: Vec<String>,
    },
    /// An onset outside its range.
    #[error("fault '{spec}': the onset must be {allowed}")]
    OnsetRange {
        /// The spec.
        spec: String,
        /// The allowed range in words.
        allowed: &'static str,
    },
    /// A kind a recording cannot take.
    #[error("fault '{spec}': a recording takes scale, freeze, jump, jump-yaw, drift, gyro-bias and gyro-scale (stuck and collision change the motion itself)")]
    NotForRecordings {
        /// The spec.
        spec: String,
    },
    /// A gyro fault for a recording without an IMU.
    #[error("fault '{spec}': the recording '{session}' has no IMU samples to inject it into")]
    NoImu {
        /// The spec.
        spec: String,
        /// The session.
        session: String,
    },
}

impl FromStr for FaultSpec {
    type Err = FaultSpecError;

    fn from_str(s: &str) -> Result<FaultSpec, FaultSpecError> {
        let spec = || s.to_string();
        let (kind, at) = s
            .split_once('@')
            .ok_or_else(|| FaultSpecError::MissingOnset { spec: spec() })?;
        let num = |v: &str| -> Result<f64, FaultSpecError> {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| FaultSpecError::NotANumber {
                    spec: spec(),
                    value: v.to_string(),
                })
        };
        let wheel = |w: &str| match w.parse::<usize>() {
            Ok(i) => WheelRef::Index(i),
            Err(_) => WheelRef::Name(w.to_string()),
        };
        let at = num(at)?;
        let kind = match kind.split(':').collect::<Vec<_>>().as_slice() {
            ["scale", w, eps] => {
                let eps = num(eps)?;
                if eps <= -1.0 {
                    return Err(FaultSpecError::EpsTooSmall { spec: spec() });
                }
                SpecKind::Scale {
                    wheel: wheel(w),
                    eps,
                }
            }
            ["stuck", w] => SpecKind::Stuck { wheel: wheel(w) },
            ["collision"] => SpecKind::Collision,
            ["jump", dx] => SpecKind::Jump { dx_m: num(dx)? },
            ["drift", r] => SpecKind::Drift { rate_m_s: num(r)? },
            ["freeze"] => SpecKind::Freeze,
            ["jump-yaw", r] => SpecKind::YawJump {
                dtheta_rad: num(r)?,
            },
            ["gyro-bias", r] => SpecKind::GyroBias {
                rate_rad_s: num(r)?,
            },
            ["gyro-scale", e] => {
                let eps = num(e)?;
                if eps <= -1.0 {
                    return Err(FaultSpecError::EpsTooSmall { spec: spec() });
                }
                SpecKind::GyroScale { eps }
            }
            _ => return Err(FaultSpecError::UnknownKind { spec: spec() }),
        };
        Ok(FaultSpec {
            kind,
            at,
            text: s.to_string(),
        })
    }
}

impl FaultSpec {
    fn wheel(&self, w: &WheelRef, names: &[String]) -> Result<usize, FaultSpecError> {
        let found = match w {
            WheelRef::Index(i) => (*i < names.len()).then_some(*i),
            WheelRef::Name(n) => names.iter().position(|x| x == n),
        };
        found.ok_or_else(|| FaultSpecError::UnknownWheel {
            spec: self.text.clone(),
            wheel: match w {
                WheelRef::Index(i) => i.to_string(),
                WheelRef::Name(n) => n.clone(),
            },
            count: names.len(),
            names: names.to_vec(),
        })
    }

    /// The simulator's fault: `AT` in seconds from the start, ≥ 0.
    pub fn for_sim(&self, names: &[String]) -> Result<Fault, FaultSpecError> {
        if self.at < 0.0 {
            return Err(FaultSpecError::OnsetRange {
                spec: self.text.clone(),
                allowed: "≥ 0 s for the simulator",
            });
        }
        let kind = match &self.kind {
            SpecKind::Scale { wheel, eps } => FaultKind::Scale {
                wheel: self.wheel(wheel, names)?,
                eps: *eps,
            },
            SpecKind::Stuck { wheel } => FaultKind::Stuck {
                wheel: self.wheel(wheel, names)?,
            },
            SpecKind::Collision => FaultKind::Collision,
            SpecKind::Jump { dx_m } => FaultKind::LocalizationJump { dx_m: *dx_m },
            SpecKind::Drift { rate_m_s } => FaultKind::LocalizationDrift {
                rate_m_s: *rate_m_s,
            },
            SpecKind::Freeze => FaultKind::PoseFreeze,
            SpecKind::YawJump { dtheta_rad } => FaultKind::LocalizationYawJump {
                dtheta_rad: *dtheta_rad,
            },
            SpecKind::GyroBias { rate_rad_s } => FaultKind::GyroBias {
                rate_rad_s: *rate_rad_s,
            },
            SpecKind::GyroScale { eps } => FaultKind::GyroScale { eps: *eps },
        };
        Ok(Fault {
            kind,
            onset_s: self.at,
        })
    }

    /// The injection into a recording: `AT` a fraction of the session, 0 to 1.
    pub fn for_recording(
        &self,
        rec: &Recording,
        names: &[String],
    ) -> Result<Injection, FaultSpecError> {
        if !(0.0..=1.0).contains(&self.at) {
            return Err(FaultSpecError::OnsetRange {
                spec: self.text.clone(),
                allowed: "a fraction of the session, 0 to 1",
            });
        }
        let (t0, t1) = rec.span_ns();
        let onset_ns = t0 + (t1.saturating_sub(t0) as f64 * self.at) as u64;
        match &self.kind {
            SpecKind::Scale { wheel, eps } => Ok(Injection::Scale {
                wheel: self.wheel(wheel, names)?,
                eps: *eps,
                onset_ns,
            }),
            SpecKind::Freeze => Ok(Injection::FreezePose { onset_ns }),
            SpecKind::Jump { dx_m } => Ok(Injection::Jump {
                dx_m: *dx_m,
                onset_ns,
            }),
            SpecKind::YawJump { dtheta_rad } => Ok(Injection::YawJump {
                dtheta_rad: *dtheta_rad,
                onset_ns,
            }),
            SpecKind::Drift { rate_m_s } => Ok(Injection::Drift {
                rate_m_s: *rate_m_s,
                onset_ns,
            }),
            SpecKind::GyroBias { .. } | SpecKind::GyroScale { .. } if rec.imu.is_empty() => {
                Err(FaultSpecError::NoImu {
                    spec: self.text.clone(),
                    session: rec.name.clone(),
                })
            }
            SpecKind::GyroBias { rate_rad_s } => Ok(Injection::GyroBias {
                rate_rad_s: *rate_rad_s,
                onset_ns,
            }),
            SpecKind::GyroScale { eps } => Ok(Injection::GyroScale {
                eps: *eps,
                onset_ns,
            }),
            SpecKind::Stuck { .. } | SpecKind::Collision => Err(FaultSpecError::NotForRecordings {
                spec: self.text.clone(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        ["front_left", "front_right"].map(String::from).to_vec()
    }

    #[test]
    fn parses_and_resolves() {
        let f: FaultSpec = "scale:front_right:-0.3@15".parse().unwrap();
        assert_eq!(
            f.for_sim(&names()).unwrap(),
            Fault {
                kind: FaultKind::Scale {
                    wheel: 1,
                    eps: -0.3
                },
                onset_s: 15.0
            }
        );
        let f: FaultSpec = "stuck:0@2.5".parse().unwrap();
        assert!(f.for_sim(&names()).is_ok());
        assert!(matches!(
            "scale:9:-0.1@1"
                .parse::<FaultSpec>()
                .unwrap()
                .for_sim(&names()),
            Err(FaultSpecError::UnknownWheel { .. })
        ));
        for bad in [
            "scale:0:-1@1",
            "scale:0:x@1",
            "warp@1",
            "scale:0:0.1",
            "freeze@nan",
        ] {
            assert!(bad.parse::<FaultSpec>().is_err(), "{bad}");
        }
        assert!(matches!(
            "collision@0.5"
                .parse::<FaultSpec>()
                .unwrap()
                .for_recording(&Recording::default(), &names()),
            Err(FaultSpecError::NotForRecordings { .. })
        ));
        assert!(matches!(
            "freeze@2"
                .parse::<FaultSpec>()
                .unwrap()
                .for_recording(&Recording::default(), &names()),
            Err(FaultSpecError::OnsetRange { .. })
        ));
    }
}
