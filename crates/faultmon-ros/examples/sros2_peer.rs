//! A second `ros2-client` participant for the DDS Security tests, with or without an SROS2
//! enclave: it asks `faultmon-ros` for a reset over the Trigger service (retrying each second,
//! as a caller waiting for discovery does) and, with `--lock-false`, writes `false` on the lock
//! at 50 Hz. It prints one JSON line per event:
//!
//! ```text
//! {"started": true}                           the participant joined (with its enclave, if any)
//! {"error": "..."}                            it could not join or create an endpoint
//! {"reply": true|false, "message": "..."}     the adapter answered a reset request
//! {"no_reply": true}                          no answer within --wait seconds
//! ```
//!
//! `cargo run -p faultmon-ros --example sros2_peer -- --domain 42 [--enclave DIR] [--wait 8]
//! [--lock-false]`

use faultmon_ros::connection::{TriggerRequest, TriggerResponse};
use faultmon_ros_map::msgs::Bool;
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, NodeName, NodeOptions, QosProfile,
    ServiceMapping, ServiceTypeName,
};
use std::time::{Duration, Instant};

fn say(v: serde_json::Value) {
    println!("{v}");
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let domain: u16 = arg("--domain").and_then(|d| d.parse().ok()).unwrap_or(0);
    let wait = Duration::from_secs_f64(arg("--wait").and_then(|w| w.parse().ok()).unwrap_or(8.0));
    let lock_false = args.iter().any(|a| a == "--lock-false");
    if let Err(e) = run(domain, arg("--enclave"), wait, lock_false) {
        say(serde_json::json!({ "error": e }));
    }
}

fn run(
    domain: u16,
    enclave: Option<String>,
    wait: Duration,
    lock_false: bool,
) -> Result<(), String> {
    let mut opts = ContextOptions::new().domain_id(domain);
    if let Some(dir) = &enclave {
        opts = opts.enable_security(dir, String::new());
    }
    let ctx = Context::with_options(opts).map_err(|e| format!("joining: {e:?}"))?;
    let mut node = ctx
        .new_node(
            NodeName::new("/", "sros2_peer").map_err(|e| format!("{e:?}"))?,
            NodeOptions::new().enable_rosout(false),
        )
        .map_err(|e| format!("node: {e:?}"))?;
    let q = QosProfile::publisher_default()
        .reliability_reliable(ros2_client::qos::WhenFull::DEFAULT)
        .history(ros2_client::qos::History::KeepLast { depth: 10 });
    let client = node
        .create_client::<TriggerRequest, TriggerResponse>(
            ServiceMapping::Enhanced,
            &Name::new("/faultmon", "reset").map_err(|e| format!("{e:?}"))?,
            &ServiceTypeName::new("std_srvs", "Trigger"),
            q.clone(),
            q.clone(),
        )
        .map_err(|e| format!("reset client: {e:?}"))?;
    let lock = if lock_false {
        let t = node
            .create_topic(
                &Name::new("/faultmon", "lock").map_err(|e| format!("{e:?}"))?,
                MessageTypeName::new("std_msgs", "Bool"),
                &q,
            )
            .map_err(|e| format!("lock topic: {e:?}"))?;
        Some(
            node.create_publisher::<Bool>(&t, Some(q.clone()))
                .map_err(|e| format!("lock writer: {e:?}"))?,
        )
    } else {
        None
    };
    say(serde_json::json!({ "started": true }));
    let start = Instant::now();
    let mut next_request = start;
    while start.elapsed() < wait {
        if Instant::now() >= next_request {
            let _ = client.send_request(TriggerRequest::default());
            next_request += Duration::from_secs(1);
        }
        if let Some(l) = &lock {
            let _ = l.publish(Bool { data: false });
        }
        if let Ok(Some((_, r))) = client.receive_response() {
            say(serde_json::json!({ "reply": r.success, "message": r.message }));
            if lock.is_none() {
                return Ok(());
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    say(serde_json::json!({ "no_reply": true }));
    Ok(())
}
