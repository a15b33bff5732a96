//! The one integration-test binary (fast to link on 2 cores): every module below is a suite.

#![allow(unsafe_code)]

mod bags;
mod config_file;
mod core_properties;
mod daemon_e2e;
mod delivery;
mod engine_properties;
mod examples;
mod faults_survived;
mod fleet;
mod hostile;
mod hot_path;
mod imu;
mod latch_and_files;
mod layers;
mod manual;
mod python_interop;
mod raw_publisher;
mod recorder;
mod recordings;
mod ros_adapter;
mod ros_graph;
mod ros_sros2;
mod ros_stop_path;
mod simulated;
mod systemd;
mod top;
mod util;

/// Counts this thread's heap allocations (the hot-path test reads it); otherwise the system
/// allocator.
struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

// SAFETY: delegates every call to the system allocator unchanged; only counts.
unsafe impl std::alloc::GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { std::alloc::System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: std::alloc::Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { std::alloc::System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;
