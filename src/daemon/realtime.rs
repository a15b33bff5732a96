//! Opt-in real-time setup of the monitor thread: locked memory, a FIFO priority, a CPU set.
//! Each failure is a warning, or an error when the config says `required = true`.

use faultmon_config::raw::RawRealtime;

/// One real-time option that could not be obtained, with the system's reason as its source.
#[derive(Debug, thiserror::Error)]
pub enum RealtimeError {
    /// `mlockall` failed.
    #[error("realtime.lock_memory: mlockall failed: {0} (raise LimitMEMLOCK / RLIMIT_MEMLOCK)")]
    LockMemory(#[source] rustix::io::Errno),
    /// The CPU set was refused.
    #[error("realtime.cpu_affinity {cpus:?}: {source}")]
    CpuAffinity {
        /// The configured CPUs.
        cpus: Vec<usize>,
        /// The system's reason.
        #[source]
        source: rustix::io::Errno,
    },
    /// SCHED_FIFO was refused.
    #[error("realtime.priority {priority}: SCHED_FIFO refused: {source} (needs RLIMIT_RTPRIO ≥ {priority} or CAP_SYS_NICE; the unit sets LimitRTPRIO)")]
    Priority {
        /// The configured priority.
        priority: u8,
        /// The system's reason.
        #[source]
        source: thread_priority::Error,
    },
}

/// Applies the options; returns the failures (empty when all were obtained).
pub fn apply(rt: &RawRealtime) -> Vec<RealtimeError> {
    let mut failures = Vec::new();
    if rt.lock_memory {
        use rustix::mm::{mlockall, MlockAllFlags};
        match mlockall(MlockAllFlags::CURRENT | MlockAllFlags::FUTURE) {
            Ok(()) => tracing::info!("memory locked (mlockall)"),
            Err(e) => failures.push(RealtimeError::LockMemory(e)),
        }
    }
    if !rt.cpu_affinity.is_empty() {
        let mut set = rustix::thread::CpuSet::new();
        for &c in &rt.cpu_affinity {
            set.set(c);
        }
        match rustix::thread::sched_setaffinity(None, &set) {
            Ok(()) => tracing::info!(cpus = ?rt.cpu_affinity, "monitor thread pinned"),
            Err(source) => failures.push(RealtimeError::CpuAffinity {
                cpus: rt.cpu_affinity.clone(),
                source,
            }),
        }
    }
    if rt.priority > 0 {
        use thread_priority::{
            set_thread_priority_and_policy, thread_native_id, RealtimeThreadSchedulePolicy,
            ScheduleParams, ThreadPriority, ThreadSchedulePolicy,
        };
        let r = set_thread_priority_and_policy(
            thread_native_id(),
            ThreadPriority::from_posix(ScheduleParams {
                sched_priority: i32::from(rt.priority),
            }),
            ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
        );
        match r {
            Ok(()) => tracing::info!(priority = rt.priority, "monitor thread runs SCHED_FIFO"),
            Err(source) => failures.push(RealtimeError::Priority {
                priority: rt.priority,
                source,
            }),
        }
    }
    failures
}
