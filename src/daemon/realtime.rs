//! Opt-in real-time setup of the monitor thread: locked memory, a FIFO priority, a CPU set.
//! Each failure is a warning, or an error when the config says `required = true`.

use crate::config::RawRealtime;

/// Applies the options; returns the failures (empty when all were obtained).
pub fn apply(rt: &RawRealtime) -> Vec<String> {
    let mut failures = Vec::new();
    if rt.lock_memory {
        use rustix::mm::{mlockall, MlockAllFlags};
        match mlockall(MlockAllFlags::CURRENT | MlockAllFlags::FUTURE) {
            Ok(()) => tracing::info!("memory locked (mlockall)"),
            Err(e) => failures.push(format!(
                "realtime.lock_memory: mlockall failed: {e} (raise LimitMEMLOCK / RLIMIT_MEMLOCK)"
            )),
        }
    }
    if !rt.cpu_affinity.is_empty() {
        let mut set = rustix::thread::CpuSet::new();
        for &c in &rt.cpu_affinity {
            set.set(c);
        }
        match rustix::thread::sched_setaffinity(None, &set) {
            Ok(()) => tracing::info!(cpus = ?rt.cpu_affinity, "monitor thread pinned"),
            Err(e) => failures.push(format!("realtime.cpu_affinity {:?}: {e}", rt.cpu_affinity)),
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
            Err(e) => failures.push(format!(
                "realtime.priority {}: SCHED_FIFO refused: {e:?} (needs RLIMIT_RTPRIO ≥ {} or CAP_SYS_NICE; the unit sets LimitRTPRIO)",
                rt.priority, rt.priority
            )),
        }
    }
    failures
}
