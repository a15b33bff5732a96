//! Reading MCAP files with a bound on what a record may make the reader allocate.
//!
//! `mcap::MessageStream` trusts the lengths a file declares: a corrupt chunk or record length
//! makes it reserve that much memory, and the process aborts (measured: a flipped byte in a bag
//! asked for 4·10¹⁸ bytes). A recording is input, and input never takes the program down, so
//! every MCAP faultmon reads goes through here: the crate's sans-io reader with
//! `record_length_limit` set, which refuses such a record with an error instead.

use std::collections::HashMap;

/// One message: its channel's topic, its schema's name (empty: no schema), log time, payload.
pub struct Message<'a> {
    /// The channel's topic.
    pub topic: &'a str,
    /// The schema's name.
    pub schema: &'a str,
    /// Log time (ns).
    pub log_time: u64,
    /// The payload.
    pub data: &'a [u8],
}

/// Calls `f` with every message of the MCAP file in `buf`, in file order.
pub fn for_each_message(buf: &[u8], mut f: impl FnMut(Message<'_>)) -> mcap::McapResult<()> {
    use mcap::records::Record;
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    // No record of a file is longer than the file, except inside a compressed chunk: allow a
    // generous ratio, never an absurd amount.
    let limit = buf.len().saturating_mul(32).max(64 << 20);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default().with_record_length_limit(limit),
    );
    let mut rest = buf;
    let mut schemas: HashMap<u16, String> = HashMap::new();
    let mut channels: HashMap<u16, (String, u16)> = HashMap::new();
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { data, opcode } => match mcap::parse_record(opcode, data)? {
                Record::Schema { header, .. } => {
                    schemas.insert(header.id, header.name);
                }
                Record::Channel(c) => {
                    channels.insert(c.id, (c.topic, c.schema_id));
                }
                Record::Message { header, data } => {
                    let (topic, schema_id) = channels
                        .get(&header.channel_id)
                        .ok_or(mcap::McapError::UnknownChannel(0, header.channel_id))?;
                    let schema = schemas.get(schema_id).map_or("", String::as_str);
                    f(Message {
                        topic,
                        schema,
                        log_time: header.log_time,
                        data: &data,
                    });
                }
                _ => {}
            },
        }
    }
    Ok(())
}
