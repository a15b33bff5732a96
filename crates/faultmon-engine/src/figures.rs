//! The latency figures the telemetry service publishes: plain data, defined with the engine
//! that turns them into a publication, so that the engine needs nothing of the loop's timing
//! (which fills them in, `daemon::latency`).

/// Percentiles of a histogram (ns; all 0 when it is empty).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Summary {
    /// Values recorded.
    pub count: u64,
    /// Median (upper edge of its bucket, never above `max`).
    pub p50_ns: u64,
    /// 99th percentile (likewise).
    pub p99_ns: u64,
    /// The largest value, exact.
    pub max_ns: u64,
}

/// The latency figures of one status interval, for the telemetry service.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Figures {
    /// Processing latency since start.
    pub since_start: Summary,
    /// Processing latency over the interval.
    pub interval: Summary,
    /// Input age at publication since start.
    pub age_since_start: Summary,
    /// Input age at publication over the interval.
    pub age_interval: Summary,
    /// Wake-ups per second over the interval.
    pub wakeups_per_s: f64,
    /// Inputs since start that shared a wake-up with another.
    pub batched_inputs: u64,
}
