/* faultmon message contract, v1 — for C and C++ publishers and motor controllers.
 *
 * Mirrors src/contract.rs byte for byte: native endianness, no padding beyond what is shown.
 * Stamps are CLOCK_MONOTONIC nanoseconds. iceoryx2 matches a payload by its type name, size and
 * alignment (never by fields): use the names below exactly. With the iceoryx2 C++ API, declare
 *     static constexpr const char* IOX2_TYPE_NAME = "faultmon.SafetyState.v1";
 * inside the struct (as done below when compiled as C++).
 */
#ifndef FAULTMON_H
#define FAULTMON_H

#include <stdint.h>

#ifdef __cplusplus
#define FAULTMON_TYPE_NAME(n) static constexpr const char* IOX2_TYPE_NAME = n;
extern "C" {
#else
#define FAULTMON_TYPE_NAME(n)
#endif

#define FAULTMON_MAX_WHEELS 8

/* Service "robot/encoders" (configurable), type name "faultmon.EncoderSample.v1", 88 bytes. */
typedef struct faultmon_EncoderSample {
    FAULTMON_TYPE_NAME("faultmon.EncoderSample.v1")
    uint64_t stamp_ns;       /* time of the measurement */
    uint64_t seq;            /* +1 per sample; a gap means samples were lost */
    uint32_t wheel_count;    /* valid entries of position_rad; must match the config */
    uint32_t _reserved;      /* 0 */
    double position_rad[FAULTMON_MAX_WHEELS]; /* cumulative angle per wheel, config order */
} faultmon_EncoderSample;

/* Service "robot/pose", type name "faultmon.PoseSample.v1", 48 bytes. */
#define FAULTMON_POSE_FLAG_DISCONTINUITY 1u
typedef struct faultmon_PoseSample {
    FAULTMON_TYPE_NAME("faultmon.PoseSample.v1")
    uint64_t stamp_ns;       /* time the pose refers to (not when it was published) */
    uint64_t seq;
    double x_m, y_m, theta_rad; /* map frame; theta any real number */
    uint32_t flags;          /* bit 0: discontinuity (relocalized); other bits 0 */
    uint32_t _reserved;      /* 0 */
} faultmon_PoseSample;

/* Service "robot/imu" (optional, [imu] in the config), type name "faultmon.ImuSample.v1",
   72 bytes. Robot frame, z up; only angular_velocity_rad_s[2] (yaw rate) is used, but every
   value must be finite. */
typedef struct faultmon_ImuSample {
    FAULTMON_TYPE_NAME("faultmon.ImuSample.v1")
    uint64_t stamp_ns;       /* time of the measurement */
    uint64_t seq;            /* +1 per sample */
    double angular_velocity_rad_s[3];   /* x, y, z (rad/s) */
    double linear_acceleration_m_s2[3]; /* x, y, z (m/s^2, gravity included) */
    uint32_t flags;          /* no bit defined: 0 */
    uint32_t _reserved;      /* 0 */
} faultmon_ImuSample;

/* Service "faultmon/safety", type name "faultmon.SafetyState.v1", 40 bytes. */
#define FAULTMON_STATE_OK    0u /* motion allowed */
#define FAULTMON_STATE_FAULT 1u /* statistical fault, latched until reset */
#define FAULTMON_STATE_STALE 2u /* an input missing or invalid beyond its deadline */
#define FAULTMON_CAUSE_FAULT_X        (1u << 0)
#define FAULTMON_CAUSE_FAULT_Y        (1u << 1)
#define FAULTMON_CAUSE_FAULT_THETA    (1u << 2)
#define FAULTMON_CAUSE_ENCODERS_STALE (1u << 3)
#define FAULTMON_CAUSE_POSE_STALE     (1u << 4)
#define FAULTMON_CAUSE_INVALID_INPUT  (1u << 5)
#define FAULTMON_CAUSE_FAULT_WHEEL    (1u << 6)
#define FAULTMON_CAUSE_RESET_ACK      (1u << 7)
#define FAULTMON_CAUSE_SHUTDOWN       (1u << 8)
#define FAULTMON_CAUSE_NO_EVIDENCE    (1u << 9)  /* inputs flow, but no observation completes */
#define FAULTMON_CAUSE_LATCHED_BEFORE_RESTART (1u << 10) /* FAULT persisted across a restart */
#define FAULTMON_CAUSE_RESTART_INTERLOCK      (1u << 11) /* restart_interlock: FAULT at every start */
#define FAULTMON_CAUSE_IMU_STALE              (1u << 12) /* [imu] configured, silent or invalid */
#define FAULTMON_CAUSE_FAULT_HEADING          (1u << 13) /* the pairwise heading test fired */
#define FAULTMON_CAUSE_SOURCE_ENCODERS        (1u << 14) /* attribution of a FAULT ... */
#define FAULTMON_CAUSE_SOURCE_LOCALIZATION    (1u << 15)
#define FAULTMON_CAUSE_SOURCE_IMU             (1u << 16)
#define FAULTMON_CAUSE_SOURCE_AMBIGUOUS       (1u << 17) /* ... (faultmon/heading says why) */
#define FAULTMON_CAUSE_WARNING                (1u << 18) /* advisory, only with STATE_OK: may slow down */
/* How a motor controller judges the safety state (what faultmon::client does; do the same):
 *  1. Keep the state received LAST (arrival order), never the one with the highest stamp_ns.
 *  2. Track the publisher: the sample header's publisher id. A state from another publisher
 *     than the previous one, or whose seq or stamp_ns is not greater than the previous state's,
 *     restarts the count of states in order at 1; otherwise the count grows by 1.
 *  3. Motion is allowed at time now (CLOCK_MONOTONIC) only when all hold:
 *       state == FAULTMON_STATE_OK
 *       count >= FAULTMON_CLIENT_ESTABLISHED_AFTER
 *       stamp_ns <= now + FAULTMON_CLIENT_FUTURE_TOLERANCE_NS   (a forged future stamp never
 *                                                                 looks fresh)
 *       now - stamp_ns <= your timeout (e.g. 100 ms; a dead or hung monitor)
 *     Anything else, no state at all, or a failed read: stop. */
#define FAULTMON_CLIENT_FUTURE_TOLERANCE_NS 5000000ull
#define FAULTMON_CLIENT_ESTABLISHED_AFTER   2u
typedef struct faultmon_SafetyState {
    FAULTMON_TYPE_NAME("faultmon.SafetyState.v1")
    uint64_t stamp_ns;       /* daemon's clock when published */
    uint64_t seq;
    uint64_t input_stamp_ns; /* newest stamp among the inputs this publication processed */
    uint32_t state;          /* FAULTMON_STATE_* */
    uint32_t cause;          /* FAULTMON_CAUSE_* bits */
    double min_probability;  /* smallest probability of "normal" of the active detectors */
} faultmon_SafetyState;

/* Service "faultmon/reset", type name "faultmon.ResetRequest.v1", 16 bytes. */
typedef struct faultmon_ResetRequest {
    FAULTMON_TYPE_NAME("faultmon.ResetRequest.v1")
    uint64_t stamp_ns;       /* sender's clock at send; acts only if newer than every reset
                                that acted (and the daemon's start), and not after its clock */
    uint64_t seq;
} faultmon_ResetRequest;

/* Service "faultmon/status", type name "faultmon.Status.v2", 480 bytes: diagnostics. */
#define FAULTMON_STATUS_COUNTERS 22
/* no_evidence_reason values (while the cause has FAULTMON_CAUSE_NO_EVIDENCE) */
#define FAULTMON_EVIDENCE_NONE                 0u
#define FAULTMON_EVIDENCE_ENCODER_REJECTED     1u
#define FAULTMON_EVIDENCE_POSE_REJECTED        2u
#define FAULTMON_EVIDENCE_POSE_DISCONTINUITIES 3u
#define FAULTMON_EVIDENCE_INTERVALS_TOO_LONG   4u
#define FAULTMON_EVIDENCE_ENCODER_GAPS         5u
#define FAULTMON_EVIDENCE_NO_ENCODER_COVERAGE  6u
#define FAULTMON_EVIDENCE_POSE_REPEATS         7u
#define FAULTMON_EVIDENCE_RESTARTS             8u
#define FAULTMON_EVIDENCE_WAITING              9u
typedef struct faultmon_Status {
    FAULTMON_TYPE_NAME("faultmon.Status.v2")
    uint64_t stamp_ns;
    uint64_t seq;
    uint32_t state;
    uint32_t cause;
    uint64_t n;                   /* observations since the last reset */
    double mean[3];               /* mean residual since reset: x, y, theta */
    double p_paper[3];            /* the paper's P per dimension */
    double p_window[3];           /* the sliding window's P */
    double cusum[3];              /* max(S+, S-) per dimension */
    double wheel_scale_error[FAULTMON_MAX_WHEELS]; /* NaN: not evaluated */
    double wheel_z[FAULTMON_MAX_WHEELS];           /* NaN: not evaluated */
    int32_t isolated_wheel;       /* -1: none */
    uint32_t wheel_count;
    double encoder_rate_hz;
    double pose_rate_hz;
    uint64_t last_reset_stamp_ns;
    uint64_t counters[FAULTMON_STATUS_COUNTERS]; /* see README, "Status service" */
    uint64_t last_observation_ns; /* daemon's clock at the last observation (0: none) */
    uint32_t no_evidence_reason;  /* FAULTMON_EVIDENCE_* */
    uint32_t _reserved;           /* 0 */
} faultmon_Status;

/* Service "faultmon/telemetry", type name "faultmon.Telemetry.v1", 496 bytes: published right
   after each Status (same stamp_ns; status_seq = its seq). Thresholds for dashboards and the
   daemon's own latency (wake-up with an input -> the SafetyState including it sent) and the
   input age (input stamp -> that state sent), from fixed-bucket histograms: percentiles are
   bucket upper edges (at most 12.5 % high), max exact. */
typedef struct faultmon_Telemetry {
    FAULTMON_TYPE_NAME("faultmon.Telemetry.v1")
    uint64_t stamp_ns;
    uint64_t status_seq;
    uint64_t latency_count;          /* since start */
    uint64_t latency_p50_ns;
    uint64_t latency_p99_ns;
    uint64_t latency_max_ns;
    uint64_t interval_latency_count; /* over the last status interval */
    uint64_t interval_latency_p50_ns;
    uint64_t interval_latency_p99_ns;
    uint64_t interval_latency_max_ns;
    uint64_t input_age_p50_ns;       /* input stamp -> state sent, since start */
    uint64_t input_age_p99_ns;
    uint64_t input_age_max_ns;
    uint64_t interval_input_age_p50_ns; /* over the last status interval */
    uint64_t interval_input_age_p99_ns;
    uint64_t interval_input_age_max_ns;
    uint64_t batched_inputs;         /* inputs that shared a wake-up with another */
    double wakeups_per_s;
    uint32_t active_detectors;       /* bit 0 paper, 1 window, 2 cusum, 3 wheel, 4 wheel-seq, 5 heading */
    uint32_t _reserved;              /* 0 */
    double mu_minus[3];
    double mu_plus[3];
    double p_thresh[3];
    double window_p_thresh[3];
    double cusum_threshold[3];
    double wheel_margin;
    double wheel_z;
    double wheel_ci_low[FAULTMON_MAX_WHEELS];  /* NaN: not evaluated */
    double wheel_ci_high[FAULTMON_MAX_WHEELS]; /* NaN: not evaluated */
    double wheel_seq[FAULTMON_MAX_WHEELS];     /* wheel-seq statistic per wheel */
    double wheel_seq_threshold;
    double wheel_seq_margin;
} faultmon_Telemetry;

/* Service "faultmon/recorder", type name "faultmon.RecorderStatus.v1", 72 bytes: the flight
   recorder's counters, published right after each Status (same stamp_ns; status_seq = its seq). */
typedef struct faultmon_RecorderStatus {
    FAULTMON_TYPE_NAME("faultmon.RecorderStatus.v1")
    uint64_t stamp_ns;
    uint64_t status_seq;
    uint32_t enabled;          /* 1: on, with a directory */
    uint32_t pending;          /* windows still open (waiting for post_s) */
    uint64_t files_written;
    uint64_t recordings_lost;  /* writer busy, window not kept, or file > max_bytes */
    uint64_t write_failures;   /* directory not writable, disk full, ... */
    uint64_t files_removed;    /* retention: max_files, max_bytes */
    uint64_t bytes_on_disk;
    uint64_t ring_overwrites;  /* samples that fell out of the rings before a window closed */
} faultmon_RecorderStatus;

/* Service "faultmon/heading", type name "faultmon.HeadingStatus.v1", 160 bytes: the third
   source's diagnostics, published right after each Status (same stamp_ns; status_seq = its seq).
   Pair index: 0 encoders-gyro, 1 localization-gyro, 2 encoders-localization. */
#define FAULTMON_AMBIGUOUS_NONE            0u
#define FAULTMON_AMBIGUOUS_ALL_DISAGREE    1u
#define FAULTMON_AMBIGUOUS_NONE_STANDS_OUT 2u
#define FAULTMON_AMBIGUOUS_NO_GYRO         3u
#define FAULTMON_AMBIGUOUS_BIAS_NOT_SETTLED 4u
typedef struct faultmon_HeadingStatus {
    FAULTMON_TYPE_NAME("faultmon.HeadingStatus.v1")
    uint64_t stamp_ns;
    uint64_t status_seq;
    uint32_t configured;       /* 1: [imu] configured (else every field below is 0) */
    uint32_t bias_frozen;      /* 1: bias not adapted (a fault or warning since the last reset) */
    double gyro_bias_rad_s;    /* online estimate, robot frame */
    double gyro_scale;         /* imu.gyro_scale */
    double imu_rate_hz;
    double pair_score[3];      /* pairwise CUSUM / threshold (1.0 = alarm) */
    double pair_residual[3];   /* newest interval's heading residuals (rad) */
    double pair_z[3];          /* window sums in normal standard deviations (attribution) */
    uint32_t attribution;      /* FAULTMON_CAUSE_SOURCE_* bits of the latched fault */
    uint32_t ambiguous_reason; /* FAULTMON_AMBIGUOUS_* */
    uint64_t imu_accepted;
    uint64_t imu_rejected;
    uint64_t imu_lost;
    uint64_t intervals_without_gyro;
} faultmon_HeadingStatus;

/* Service "faultmon/heading/bias" (the heading service's name + "/bias"), type name
   "faultmon.GyroBiasStatus.v1", 48 bytes: the gyro bias estimate with its uncertainty,
   published right after each HeadingStatus (same stamp_ns and status_seq). */
typedef struct faultmon_GyroBiasStatus {
    FAULTMON_TYPE_NAME("faultmon.GyroBiasStatus.v1")
    uint64_t stamp_ns;
    uint64_t status_seq;
    uint32_t configured;       /* 1: [imu] configured (else every field below is 0) */
    uint32_t settled;          /* 1: 3 sigma of the bias move no gyro pair beyond its noise */
    double bias_rad_s;         /* online estimate, robot frame */
    double bias_std_rad_s;     /* its standard deviation */
    double settled_after_s;    /* s from the first gyro interval to settled; -1 until then */
} faultmon_GyroBiasStatus;

/* Service "faultmon/status/ros" (the status service's name + "/ros"), type name
   "faultmon.RosStatus.v1", 360 bytes: faultmon-ros's view of the ROS 2 side (the stop path,
   every stop measured, resets asked for over ROS 2 and by whom). Published by the adapter on
   every change and at its diagnostics period; not on the safety path. */
#define FAULTMON_ROS_MOTION_ALLOWED        (1u << 0)
#define FAULTMON_ROS_ARMED                 (1u << 1)
#define FAULTMON_ROS_ARM_REQUIRED          (1u << 2)
#define FAULTMON_ROS_REARM_HOLD            (1u << 3)
#define FAULTMON_ROS_STOPPING              (1u << 4)
#define FAULTMON_ROS_STOP_OVERDUE          (1u << 5)
#define FAULTMON_ROS_INPUT_CONFLICT        (1u << 6)
#define FAULTMON_ROS_FOREIGN_WRITER        (1u << 7)
#define FAULTMON_ROS_RESET_UNAUTHENTICATED (1u << 8)
#define FAULTMON_ROS_HEARS_ITSELF          (1u << 9)
#define FAULTMON_ROS_RESET_NONE        0u
#define FAULTMON_ROS_RESET_REFUSED     1u
#define FAULTMON_ROS_RESET_ASKED       2u
#define FAULTMON_ROS_RESET_CONFIRMED   3u
#define FAULTMON_ROS_RESET_UNCONFIRMED 4u
typedef struct faultmon_RosStatus {
    FAULTMON_TYPE_NAME("faultmon.RosStatus.v1")
    uint64_t stamp_ns;
    uint64_t seq;
    uint32_t flags;                /* FAULTMON_ROS_* bits */
    uint32_t last_reset_outcome;   /* FAULTMON_ROS_RESET_* */
    uint64_t stop_started_ns;      /* the running or last stop's start; 0: none */
    double last_stop_time_s;       /* NaN: none yet */
    double last_stop_distance_m;   /* NaN: none yet */
    uint64_t stops;
    uint64_t stops_overdue;        /* not complete within stop_timeout_s */
    uint64_t resets_requested;     /* over ROS 2 */
    uint64_t resets_confirmed;
    uint64_t last_reset_at_ns;
    uint8_t last_reset_caller[16]; /* DDS GUID of the newest request's writer */
    char problem[256];             /* first problem on /diagnostics, UTF-8, NUL-padded */
} faultmon_RosStatus;

#ifdef __cplusplus
}
#endif

#ifndef __cplusplus
_Static_assert(sizeof(faultmon_EncoderSample) == 88, "EncoderSample layout");
_Static_assert(sizeof(faultmon_PoseSample) == 48, "PoseSample layout");
_Static_assert(sizeof(faultmon_SafetyState) == 40, "SafetyState layout");
_Static_assert(sizeof(faultmon_ResetRequest) == 16, "ResetRequest layout");
_Static_assert(sizeof(faultmon_Status) == 480, "Status layout");
_Static_assert(sizeof(faultmon_Telemetry) == 496, "Telemetry layout");
_Static_assert(sizeof(faultmon_RecorderStatus) == 72, "RecorderStatus layout");
_Static_assert(sizeof(faultmon_ImuSample) == 72, "ImuSample layout");
_Static_assert(sizeof(faultmon_HeadingStatus) == 160, "HeadingStatus layout");
_Static_assert(sizeof(faultmon_GyroBiasStatus) == 48, "GyroBiasStatus layout");
_Static_assert(sizeof(faultmon_RosStatus) == 360, "RosStatus layout");
#endif

#endif /* FAULTMON_H */
