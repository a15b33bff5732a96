//! The daemon's loop: wait, drain every input into the engine, publish, and the periodic work
//! (status, persistence, the domain guard, the recorder) kept off the input's path.

use super::ports::{Ports, Wakers, Woke};
use super::{internal, DaemonError, Hooks, RunOptions};
use crate::daemon::latency::LoopTiming;
use crate::daemon::recorder::Recorder;
use faultmon_client::clock::monotonic_ns;
use faultmon_client::ports::Receiver;
use faultmon_config::signals::Signals;
use faultmon_config::Config;
use faultmon_contract::RecorderStatus;
use faultmon_engine::Engine;
use iceoryx2::prelude::*;
use std::path::Path;

/// The ROS 2 adapter's statuses read per pass at most (it publishes a few a second, and one per
/// reset request: a flood is cut here, the rest stays in its buffer for the next pass).
const ROS_STATUS_PER_PASS: usize = 64;

/// While an input is stale, dead nodes are cleaned up at most this often (ns): reading every
/// node's files ten times a second was a third of the idle loop's CPU (profiled), and a restarted
/// publisher that waits up to a second for its slot is already within the deadlines' reach.
const CLEANUP_EVERY_NS: u64 = 1_000_000_000;

/// The daemon's loop and what it needs besides the engine.
pub(super) struct Running<'a> {
    pub(super) ports: &'a Ports,
    pub(super) node: &'a Node<ipc::Service>,
    pub(super) waitset: &'a WaitSet<ipc::Service>,
    /// Which attachment of `waitset` is which listener.
    pub(super) wakers: Wakers,
    /// The state file's thread, when there is a state file.
    pub(super) persister: Option<crate::daemon::persist::Persister>,
    /// Checks, off the loop, that the domain still holds the daemon's services.
    pub(super) guard: crate::daemon::domain_guard::DomainGuard,
    /// The flight recorder, when on.
    pub(super) recorder: Option<crate::daemon::recorder::Recorder>,
}

impl Running<'_> {
    /// Publishes until stopped or an error; the caller publishes the shutdown state either way.
    pub(super) fn serve(
        &mut self,
        opts: &RunOptions,
        signals: &Signals,
        hooks: &mut dyn Hooks,
        engine: &mut Engine,
    ) -> Result<(), DaemonError> {
        let ports = self.ports;
        let now = monotonic_ns();
        let first = engine.safety_state(now);
        ports.safety.send(first)?;
        record(engine, self.recorder.as_mut());
        self.persist(engine);
        let mut last_publish = now;
        let mut last_status = now;
        let mut reset_read_at = now;
        let mut cleaned_at = 0u64;
        hooks.ready(&first);
        let mut last_state = first;
        let busy = engine.config().daemon.busy_poll;
        // Fixed-size, allocated once here: the loop records into it without allocating.
        let mut timing = LoopTiming::default();
        loop {
            let read = if busy {
                // Busy polling: every pass reads the inputs; the notifications that came with
                // them are drained below, after the samples, to keep the listeners' queues short.
                std::hint::spin_loop();
                Woke::ALL
            } else {
                let mut woke = Woke::default();
                let wakers = &self.wakers;
                self.waitset
                    .wait_and_process_once(|id| {
                        wakers.note(&id, &mut woke);
                        CallbackProgression::Continue
                    })
                    .map_err(|e| internal("WaitSet wait", e))?;
                ports.drain(woke);
                // Only the inputs that notified (an empty read costs iceoryx2 about a
                // microsecond per port), and every input at the interval.
                woke.inputs_to_read()
            };
            if signals.stop_requested() {
                return Ok(());
            }
            if signals.take_reload() {
                reload(&opts.config_path, engine);
                if let Some(rec) = self.recorder.as_mut() {
                    rec.set_config(engine.config());
                }
            }
            let now = monotonic_ns();
            timing.wake();
            let inputs = self.read_inputs(read, now, engine, &mut timing, &mut reset_read_at)?;
            if busy && inputs > 0 {
                ports.drain_events();
            }
            let heartbeat_due =
                now.saturating_sub(last_publish) >= engine.config().daemon.heartbeat_ns;
            if inputs > 0 || heartbeat_due || engine.changed(now) {
                last_state = engine.safety_state(now);
                // The processing ends when the state is in shared memory, where every subscriber
                // reads it; the notification after it wakes a waiting consumer, a system call that
                // is the kernel's cost (17 µs at p50 here, the same for the relay the benchmark
                // compares with: docs/performance.md).
                ports.safety.send_silently(last_state)?;
                timing.published(now, monotonic_ns());
                ports.safety.notify()?;
                record(engine, self.recorder.as_mut());
                last_publish = now;
            }
            if let Some(r) = self.recorder.as_mut() {
                r.poll(now, || engine.counters());
            }
            self.persist(engine);
            if now.saturating_sub(last_status) >= engine.config().daemon.status_ns {
                self.publish_status(engine, &mut timing, now, now - last_status)?;
                last_status = now;
                if engine.any_stale(now) && now.saturating_sub(cleaned_at) >= CLEANUP_EVERY_NS {
                    // A silent input may be a crashed publisher: free its slot so its restart
                    // connects.
                    self.node.try_cleanup_dead_nodes();
                    cleaned_at = now;
                }
                self.check_domain()?;
            }
            hooks.progress(&last_state, now);
        }
    }

    /// Reads the inputs `read` names into the engine, in a fixed order (encoders, poses, IMU,
    /// resets), the engine's events taken after each (to the recorder, in the engine's order);
    /// the ROS 2 adapter's status at the interval. Returns how many inputs were read.
    fn read_inputs(
        &mut self,
        read: Woke,
        now: u64,
        engine: &mut Engine,
        timing: &mut LoopTiming,
        reset_read_at: &mut u64,
    ) -> Result<u32, DaemonError> {
        let ports = self.ports;
        let mut inputs = 0u32;
        let mut rec = self.recorder.as_mut();
        if read.encoders {
            inputs += drain_input(
                &ports.encoders,
                &ENCODERS,
                now,
                engine,
                timing,
                rec.as_deref_mut(),
            )?;
        }
        if read.pose {
            inputs += drain_input(&ports.pose, &POSES, now, engine, timing, rec.as_deref_mut())?;
        }
        if let (true, Some(imu)) = (read.imu, &ports.imu) {
            inputs += drain_input(imu, &IMU, now, engine, timing, rec.as_deref_mut())?;
        }
        if read.reset {
            // Requests in this batch arrived after the previous read of the queue.
            let earliest_arrival = *reset_read_at;
            while let Some((r, publisher)) = ports.reset.receive_with_origin()? {
                engine.on_reset(&r, publisher, now, earliest_arrival);
                timing.input(r.stamp_ns);
                inputs += 1;
                record(engine, rec.as_deref_mut());
            }
            *reset_read_at = monotonic_ns();
        }
        // The ROS 2 adapter's status: recorded, never judged, read at the interval (bounded
        // per pass; an error there is not the loop's).
        if let (true, Some(ros), Some(r)) = (read.tick, &ports.ros_status, rec) {
            for _ in 0..ROS_STATUS_PER_PASS {
                match ros.receive() {
                    Ok(Some(s)) => r.ros_status(&s, now),
                    Ok(None) | Err(_) => break,
                }
            }
        }
        Ok(inputs)
    }

    /// The status interval's publications: the persisted latch verified, then status,
    /// telemetry, the recorder's counters, the heading and the gyro bias, one after the other.
    fn publish_status(
        &mut self,
        engine: &mut Engine,
        timing: &mut LoopTiming,
        now: u64,
        interval_ns: u64,
    ) -> Result<(), DaemonError> {
        let ports = self.ports;
        if let Some(p) = &self.persister {
            p.verify();
            engine.set_latch_faults(p.faults());
        }
        let status = engine.status(now, interval_ns);
        ports.status.send(status)?;
        let figures = timing.take_interval(interval_ns);
        ports.telemetry.send(engine.telemetry(&status, &figures))?;
        let recorded = match self.recorder.as_mut() {
            Some(r) => {
                r.status(&status);
                let mut p = r.publication(&status);
                // Events the engine's queue could not hold are missing from the recordings too.
                p.ring_overwrites += engine.events_missed();
                p
            }
            None => RecorderStatus {
                stamp_ns: status.stamp_ns,
                status_seq: status.seq,
                ..RecorderStatus::default()
            },
        };
        ports.recorder.send(recorded)?;
        ports
            .heading
            .send(engine.heading_status(&status, interval_ns))?;
        ports.gyro_bias.send(engine.gyro_bias_status(&status))?;
        // The adapter's status listener is not attached to the WaitSet: empty it here.
        ports.drain(Woke {
            ros_status: true,
            ..Woke::default()
        });
        if engine.config().daemon.busy_poll {
            // Notifications without a sample (a publisher that notifies twice) pile up.
            ports.drain_events();
        }
        Ok(())
    }

    /// Hands the latch to the state file's thread when it changed (only then: no I/O, and no
    /// waiting, on the loop).
    fn persist(&mut self, engine: &mut Engine) {
        if let Some(p) = self.persister.as_mut() {
            p.latch(engine.persisted_cause(), || engine.latch_record());
        }
    }

    /// The domain must still hold the daemon's own services: their files deleted under it leave
    /// it unreachable to every new peer (and to a restarted motor controller). The guard thread
    /// checks; this reads its flag.
    fn check_domain(&self) -> Result<(), DaemonError> {
        use crate::daemon::domain_guard::Gone;
        match self.guard.gone() {
            None => Ok(()),
            Some(Gone::RootPath(p)) => Err(DaemonError::RootPathGone(p)),
            Some(Gone::Service(s)) => Err(DaemonError::ServiceGone(s)),
        }
    }
}

/// What the loop does with one kind of input sample: the engine's entry and where its stamp is.
struct Input<T> {
    feed: fn(&mut Engine, &T, u64),
    stamp: fn(&T) -> u64,
}

const ENCODERS: Input<faultmon_contract::EncoderSample> = Input {
    feed: Engine::on_encoder,
    stamp: |s| s.stamp_ns,
};
const POSES: Input<faultmon_contract::PoseSample> = Input {
    feed: Engine::on_pose,
    stamp: |p| p.stamp_ns,
};
const IMU: Input<faultmon_contract::ImuSample> = Input {
    feed: Engine::on_imu,
    stamp: |s| s.stamp_ns,
};

/// Drains one input's subscriber: each sample into the engine, and the engine's events taken
/// after each. Returns how many samples were read.
fn drain_input<T: std::fmt::Debug + ZeroCopySend + Copy + 'static>(
    port: &Receiver<T>,
    input: &Input<T>,
    now: u64,
    engine: &mut Engine,
    timing: &mut LoopTiming,
    mut rec: Option<&mut Recorder>,
) -> Result<u32, DaemonError> {
    let mut n = 0u32;
    while let Some(s) = port.receive()? {
        (input.feed)(engine, &s, now);
        timing.input((input.stamp)(&s));
        n += 1;
        record(engine, rec.as_deref_mut());
    }
    Ok(n)
}

/// Takes the engine's events, handing them to the recorder in the engine's order when recording
/// (taken either way: the queue is the engine's, bounded). The safety port sends the state
/// `safety_state` returns, the same value as its `State` event, so a publication never depends
/// on the queue's room.
fn record(engine: &mut Engine, mut rec: Option<&mut Recorder>) {
    engine.take_events(|e| {
        if let Some(r) = rec.as_deref_mut() {
            r.event(e);
        }
    });
}

pub(super) fn reload(path: &Path, engine: &mut Engine) {
    match Config::from_file(path) {
        Ok(new) => match engine.reload(new) {
            Ok(()) => tracing::info!(config = %path.display(), "config reloaded (SIGHUP)"),
            Err(why) => tracing::error!(config = %path.display(), "config reload refused: {why}"),
        },
        Err(e) => {
            engine.reload_invalid();
            tracing::error!(config = %path.display(), "config reload refused, the old config stays in force: {e}");
        }
    }
}
