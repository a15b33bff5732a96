//! The flight recorder.

use super::*;

/// The most samples per input the recorder's rings may hold.
const MAX_RECORDER_SAMPLES: usize = 200_000;

pub(crate) fn validate_recorder(r: &RawRecorder) -> Result<RecorderConfig, ConfigError> {
    let pre = positive("recorder.pre_s", r.pre_s, 600.0)?;
    if !(r.post_s.is_finite() && (0.0..=60.0).contains(&r.post_s)) {
        return Err(out_of_range(
            "recorder.post_s",
            r.post_s,
            "must be ≥ 0 and ≤ 60",
        ));
    }
    if !(1..=100_000).contains(&r.max_files) {
        return Err(out_of_range(
            "recorder.max_files",
            r.max_files,
            "must be ≥ 1 and ≤ 100000",
        ));
    }
    if r.max_bytes < 4096 {
        return Err(out_of_range(
            "recorder.max_bytes",
            r.max_bytes,
            "must be ≥ 4096",
        ));
    }
    let hz = positive("recorder.max_input_hz", r.max_input_hz, 10_000.0)?;
    let directory = if r.directory.is_empty() {
        None
    } else if !r.directory.starts_with('/')
        || r.directory.len() > 4000
        || r.directory.chars().any(|c| c.is_control())
    {
        return Err(out_of_range(
            "recorder.directory",
            format!("{:?}", r.directory),
            "an absolute path, or empty for $STATE_DIRECTORY/recordings",
        ));
    } else {
        Some(PathBuf::from(&r.directory))
    };
    // Per sample of capacity the rings and the hand-off buffer hold about 2.4 kB (an encoder
    // and a pose sample, two states, a 928-byte verdict; twice): 200 000 samples are ~480 MB,
    // more than a robot computer should lend a recorder.
    let capacity = ((pre + r.post_s) * hz).ceil();
    if capacity > MAX_RECORDER_SAMPLES as f64 {
        return Err(ConfigError::Invalid {
            key: "recorder.max_input_hz".into(),
            message: format!(
                "(pre_s + post_s) × max_input_hz = {capacity} samples per input, about {:.0} MB of rings; at most {MAX_RECORDER_SAMPLES}",
                capacity * 2.4e-3
            ),
        });
    }
    Ok(RecorderConfig {
        enabled: r.enabled,
        directory,
        pre_ns: (pre * 1e9).round() as u64,
        post_ns: (r.post_s * 1e9).round() as u64,
        max_files: r.max_files,
        max_bytes: r.max_bytes,
        input_capacity: capacity as usize,
    })
}
