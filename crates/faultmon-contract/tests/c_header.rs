//! The C header compiles, and its struct sizes and offsets are the Rust contract's.

use std::process::Command;

/// The C header compiles, and its struct sizes and offsets are the Rust contract's.
#[test]
fn c_header_matches_the_rust_layout() {
    let Some(cc) = ["cc", "gcc", "clang"]
        .into_iter()
        .find(|c| Command::new(c).arg("--version").output().is_ok())
    else {
        eprintln!("SKIPPED: no C compiler to check include/faultmon.h");
        return;
    };
    let dir = std::env::temp_dir().join(format!("faultmon-h-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join("t.c");
    std::fs::write(
        &src,
        "#include <stddef.h>\n#include <stdio.h>\n#include \"faultmon.h\"\nint main(void){printf(\"%zu %zu %zu %zu %zu %zu %zu %zu\\n\", sizeof(faultmon_EncoderSample), sizeof(faultmon_PoseSample), sizeof(faultmon_SafetyState), sizeof(faultmon_Status), offsetof(faultmon_SafetyState, min_probability), offsetof(faultmon_Status, counters), offsetof(faultmon_PoseSample, flags), offsetof(faultmon_Status, no_evidence_reason)); printf(\"%zu %zu %zu %zu\\n\", sizeof(faultmon_Telemetry), offsetof(faultmon_Telemetry, mu_minus), offsetof(faultmon_Telemetry, wheel_ci_high), offsetof(faultmon_Telemetry, wheel_seq_margin)); printf(\"%zu %zu\\n\", sizeof(faultmon_RecorderStatus), offsetof(faultmon_RecorderStatus, ring_overwrites)); printf(\"%zu %zu %zu %zu %zu\\n\", sizeof(faultmon_ImuSample), offsetof(faultmon_ImuSample, flags), sizeof(faultmon_HeadingStatus), offsetof(faultmon_HeadingStatus, attribution), offsetof(faultmon_HeadingStatus, intervals_without_gyro)); printf(\"%zu %zu\\n\", sizeof(faultmon_GyroBiasStatus), offsetof(faultmon_GyroBiasStatus, settled_after_s)); printf(\"%zu %zu %zu\\n\", sizeof(faultmon_RosStatus), offsetof(faultmon_RosStatus, last_reset_caller), offsetof(faultmon_RosStatus, problem));return 0;}\n",
    )
    .unwrap();
    let exe = dir.join("t");
    let out = Command::new(cc)
        .arg("-std=c11")
        .arg("-Wall")
        .arg("-Werror")
        .arg("-I")
        .arg(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("include"))
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(&exe).output().unwrap();
    let got = String::from_utf8_lossy(&run.stdout)
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    use faultmon_contract::*;
    let want = format!(
        "{} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {}",
        std::mem::size_of::<EncoderSample>(),
        std::mem::size_of::<PoseSample>(),
        std::mem::size_of::<SafetyState>(),
        std::mem::size_of::<Status>(),
        std::mem::offset_of!(SafetyState, min_probability),
        std::mem::offset_of!(Status, counters),
        std::mem::offset_of!(PoseSample, flags),
        std::mem::offset_of!(Status, no_evidence_reason),
        std::mem::size_of::<Telemetry>(),
        std::mem::offset_of!(Telemetry, mu_minus),
        std::mem::offset_of!(Telemetry, wheel_ci_high),
        std::mem::offset_of!(Telemetry, wheel_seq_margin),
        std::mem::size_of::<RecorderStatus>(),
        std::mem::offset_of!(RecorderStatus, ring_overwrites),
        std::mem::size_of::<ImuSample>(),
        std::mem::offset_of!(ImuSample, flags),
        std::mem::size_of::<HeadingStatus>(),
        std::mem::offset_of!(HeadingStatus, attribution),
        std::mem::offset_of!(HeadingStatus, intervals_without_gyro),
        std::mem::size_of::<GyroBiasStatus>(),
        std::mem::offset_of!(GyroBiasStatus, settled_after_s),
        std::mem::size_of::<RosStatus>(),
        std::mem::offset_of!(RosStatus, last_reset_caller),
        std::mem::offset_of!(RosStatus, problem),
    );
    assert_eq!(got, want);
    std::fs::remove_dir_all(&dir).ok();
}
