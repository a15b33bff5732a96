//! # faultmon-client-c — `faultmon-client` for C and C++ motor controllers
//!
//! A C motor controller links `libfaultmon_client_c.a` and includes
//! `include/faultmon_client.h` (with the contract's `faultmon.h`). It gets the same answer to
//! *is motion allowed now?* as a Rust one, from the same code: [`faultmon_client::SafetyClient`]
//! judges the state (the newest one received, OK, from an established publisher, neither in the
//! future nor older than the timeout), so the rule is written once. iceoryx2 0.10 has no C
//! bindings on the registries; this is faultmon's own narrow C surface over its client, not a
//! general iceoryx2 binding.
//!
//! Every function is fail-safe: a NULL or invalid argument, an unreadable name or an error
//! inside answers "stop" (false, NULL, a negative code), never "allowed". A panic ends the
//! process (the release profile aborts): a motor controller that dies must be stopped by its
//! drives' own watchdog, as with any crash.
//!
//! `crates/faultmon-client-c/examples/motor_controller.c` is the example, and the integration
//! test `examples::the_c_motor_controller_stops_on_a_fault` builds it with the system's C
//! compiler and runs it against the real daemon.

use faultmon_client::clock::monotonic_ns;
use faultmon_client::contract::SafetyState;
use faultmon_client::{request_reset, Domain, ResetOutcome, SafetyClient};
use std::ffi::{c_char, c_int, CStr};
use std::time::Duration;

/// Where faultmon lives (`faultmon_domain` in C). Every field may be NULL: the default
/// (iceoryx2's own config lookup, its root path and prefix, node `faultmon`, services under
/// `faultmon/`). The strings are read during the call only.
#[repr(C)]
pub struct FaultmonDomain {
    /// An iceoryx2 config file (`daemon.iceoryx2_config`).
    pub iceoryx2_config: *const c_char,
    /// Overrides the iceoryx2 root path (`daemon.iceoryx2_root_path`).
    pub root_path: *const c_char,
    /// Overrides the iceoryx2 prefix (`daemon.iceoryx2_prefix`).
    pub prefix: *const c_char,
    /// The daemon's node name (`daemon.node_name`); the client's nodes append `-client`.
    pub node_name: *const c_char,
    /// The daemon's services' prefix (`daemon.service_prefix`).
    pub service_prefix: *const c_char,
}

/// An open safety client (`faultmon_safety` in C, opaque).
pub struct FaultmonSafety {
    client: SafetyClient,
}

/// Why a call failed, for the C caller's message buffer.
#[derive(Debug)]
enum CallError {
    /// A string that is not UTF-8.
    NotUtf8(&'static str),
    /// The client's own error (iceoryx2, the domain, a name).
    Ipc(faultmon_client::IpcError),
}

impl std::fmt::Display for CallError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CallError::NotUtf8(what) => write!(f, "{what} is not UTF-8"),
            CallError::Ipc(e) => write!(f, "{e}"),
        }
    }
}

/// A C string field of the domain: `None` for NULL.
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string valid for the call.
unsafe fn opt_string(p: *const c_char, what: &'static str) -> Result<Option<String>, CallError> {
    if p.is_null() {
        return Ok(None);
    }
    // SAFETY: non-NULL, and the caller promises a NUL-terminated string valid for the call.
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str()
        .map(|s| Some(s.to_string()))
        .map_err(|_| CallError::NotUtf8(what))
}

/// The client's domain from the C one (NULL: every default).
///
/// # Safety
/// `d` is NULL or points to a `FaultmonDomain` whose strings are NULL or NUL-terminated.
unsafe fn domain_of(d: *const FaultmonDomain) -> Result<Domain, CallError> {
    let mut out = Domain::default();
    if d.is_null() {
        return Ok(out);
    }
    // SAFETY: non-NULL, and the caller promises a valid `FaultmonDomain` for the call.
    let d = unsafe { &*d };
    // SAFETY: the fields are NULL or NUL-terminated strings, as promised above.
    let config = unsafe { opt_string(d.iceoryx2_config, "iceoryx2_config") }?;
    out.iceoryx2_config = config.map(Into::into);
    // SAFETY: as above.
    out.root_path = unsafe { opt_string(d.root_path, "root_path") }?;
    // SAFETY: as above.
    out.prefix = unsafe { opt_string(d.prefix, "prefix") }?;
    // SAFETY: as above.
    if let Some(n) = unsafe { opt_string(d.node_name, "node_name") }? {
        out.node_name = n;
    }
    // SAFETY: as above.
    if let Some(p) = unsafe { opt_string(d.service_prefix, "service_prefix") }? {
        out.service_prefix = p;
    }
    Ok(out)
}

/// Writes `msg` into the caller's buffer, truncated and NUL-terminated (nothing when NULL or 0).
///
/// # Safety
/// `buf` is NULL or valid for `len` bytes of writing.
unsafe fn write_message(buf: *mut c_char, len: usize, msg: &str) {
    if buf.is_null() || len == 0 {
        return;
    }
    let bytes = msg.as_bytes();
    let n = bytes.len().min(len - 1);
    // SAFETY: `buf` is valid for `len` bytes (the caller's promise) and n + 1 ≤ len; the source
    // is a distinct Rust string, so the two do not overlap.
    unsafe {
        std::ptr::copy_nonoverlapping(bytes.as_ptr().cast::<c_char>(), buf, n);
        *buf.add(n) = 0;
    }
}

/// Opens the safety state of the daemon of `domain` (NULL: the defaults); a state older than
/// `timeout_ns` means the monitor is dead or hung. Returns NULL on failure, with the reason in
/// `err` (NULL, or `err_len` bytes; truncated, NUL-terminated). Close it with
/// [`faultmon_safety_close`].
///
/// # Safety
/// `domain` is NULL or a valid `faultmon_domain` whose strings are NULL or NUL-terminated;
/// `err` is NULL or valid for `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn faultmon_safety_open(
    domain: *const FaultmonDomain,
    timeout_ns: u64,
    err: *mut c_char,
    err_len: usize,
) -> *mut FaultmonSafety {
    // SAFETY: the caller's promise on `domain`, passed on.
    let opened = unsafe { domain_of(domain) }.and_then(|d| {
        SafetyClient::open(d, Duration::from_nanos(timeout_ns)).map_err(CallError::Ipc)
    });
    match opened {
        Ok(client) => Box::into_raw(Box::new(FaultmonSafety { client })),
        Err(e) => {
            // SAFETY: the caller's promise on `err`, passed on.
            unsafe { write_message(err, err_len, &e.to_string()) };
            std::ptr::null_mut()
        }
    }
}

/// Whether motion is allowed at `now_ns` (CLOCK_MONOTONIC, [`faultmon_monotonic_ns`]): reads
/// what arrived, then judges the newest state. Call it every control cycle. NULL: false.
///
/// # Safety
/// `s` is NULL or a handle from [`faultmon_safety_open`] not yet closed, used by one thread at
/// a time.
#[no_mangle]
pub unsafe extern "C" fn faultmon_safety_motion_allowed(
    s: *mut FaultmonSafety,
    now_ns: u64,
) -> bool {
    // SAFETY: NULL or a live handle used by this thread alone (the caller's promise).
    match unsafe { s.as_mut() } {
        Some(s) => s.client.motion_allowed(now_ns),
        None => false,
    }
}

/// Copies the newest state received into `out` (for the causes, to show why it stopped);
/// false, and `out` untouched, when none arrived yet or an argument is NULL. The state alone
/// never means "allowed": ask [`faultmon_safety_motion_allowed`].
///
/// # Safety
/// `s` as for [`faultmon_safety_motion_allowed`]; `out` is NULL or valid for writing one
/// `faultmon_SafetyState`.
#[no_mangle]
pub unsafe extern "C" fn faultmon_safety_latest(
    s: *const FaultmonSafety,
    out: *mut SafetyState,
) -> bool {
    // SAFETY: NULL or a live handle (the caller's promise).
    let Some(s) = (unsafe { s.as_ref() }) else {
        return false;
    };
    match (s.client.latest(), out.is_null()) {
        (Some(state), false) => {
            // SAFETY: non-NULL and valid for one `SafetyState` (the caller's promise); the
            // layout is the contract's `#[repr(C)]` type, the header's `faultmon_SafetyState`.
            unsafe { out.write(state) };
            true
        }
        _ => false,
    }
}

/// Closes a handle (NULL: nothing). The handle must not be used afterwards.
///
/// # Safety
/// `s` is NULL or a handle from [`faultmon_safety_open`] not yet closed.
#[no_mangle]
pub unsafe extern "C" fn faultmon_safety_close(s: *mut FaultmonSafety) {
    if !s.is_null() {
        // SAFETY: made by `Box::into_raw` in `faultmon_safety_open` and not yet closed.
        drop(unsafe { Box::from_raw(s) });
    }
}

/// CLOCK_MONOTONIC in nanoseconds, the clock of every stamp.
#[no_mangle]
pub extern "C" fn faultmon_monotonic_ns() -> u64 {
    monotonic_ns()
}

/// Sends a reset request and waits up to `timeout_ns` for the daemon to confirm that it acted
/// on it: 1 confirmed (`out`, when not NULL, receives the state published then), 0 not confirmed
/// (no daemon, or it refused: the causes say why), −1 an error (the reason in `err`). A reset is
/// a person's decision at the robot, never a controller's reflex.
///
/// # Safety
/// As for [`faultmon_safety_open`]; `out` is NULL or valid for writing one `faultmon_SafetyState`.
#[no_mangle]
pub unsafe extern "C" fn faultmon_request_reset(
    domain: *const FaultmonDomain,
    timeout_ns: u64,
    out: *mut SafetyState,
    err: *mut c_char,
    err_len: usize,
) -> c_int {
    // SAFETY: the caller's promise on `domain`, passed on.
    let outcome = unsafe { domain_of(domain) }
        .and_then(|d| request_reset(d, Duration::from_nanos(timeout_ns)).map_err(CallError::Ipc));
    match outcome {
        Ok(ResetOutcome::Confirmed(state)) => {
            if !out.is_null() {
                // SAFETY: non-NULL and valid for one `SafetyState` (the caller's promise).
                unsafe { out.write(state) };
            }
            1
        }
        Ok(ResetOutcome::Unconfirmed) => 0,
        Err(e) => {
            // SAFETY: the caller's promise on `err`, passed on.
            unsafe { write_message(err, err_len, &e.to_string()) };
            -1
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn null_arguments_answer_stop() {
        // SAFETY: NULL handles and buffers are allowed by every function.
        unsafe {
            assert!(!faultmon_safety_motion_allowed(std::ptr::null_mut(), 0));
            assert!(!faultmon_safety_latest(
                std::ptr::null(),
                std::ptr::null_mut()
            ));
            faultmon_safety_close(std::ptr::null_mut());
        }
    }

    #[test]
    fn an_error_is_written_truncated_and_terminated() {
        let mut buf = [1 as c_char; 8];
        // SAFETY: the buffer is 8 bytes.
        unsafe { write_message(buf.as_mut_ptr(), buf.len(), "a long message") };
        // SAFETY: write_message terminated it within the buffer.
        let s = unsafe { CStr::from_ptr(buf.as_ptr()) };
        assert_eq!(s.to_str(), Ok("a long "));
    }

    #[test]
    fn a_bad_name_is_refused_with_its_reason() {
        let bad = c"faultmon/";
        let d = FaultmonDomain {
            iceoryx2_config: std::ptr::null(),
            root_path: std::ptr::null(),
            prefix: std::ptr::null(),
            node_name: std::ptr::null(),
            service_prefix: bad.as_ptr(),
        };
        let mut buf = [0 as c_char; 256];
        // SAFETY: a valid domain and a 256-byte buffer.
        let s = unsafe { faultmon_safety_open(&d, 100_000_000, buf.as_mut_ptr(), buf.len()) };
        assert!(s.is_null());
        // SAFETY: terminated by write_message.
        let msg = unsafe { CStr::from_ptr(buf.as_ptr()) }
            .to_string_lossy()
            .into_owned();
        assert!(!msg.is_empty(), "{msg}");
    }
}
