//! The robot's shared clock: CLOCK_MONOTONIC in nanoseconds. Only the daemon, the mock
//! publishers and the clients read it; the core never does.

/// CLOCK_MONOTONIC now (ns).
pub fn monotonic_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    (t.tv_sec as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(t.tv_nsec as u64)
}
