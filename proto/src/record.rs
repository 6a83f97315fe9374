//! Protocol recordings: every handshake, frame and control message a link sends or
//! receives, with its time, in an [MCAP](https://mcap.dev) file that Foxglove and the `mcap`
//! CLI open (docs/protocol-kit.md gives the layout).
//!
//! - One channel per Zenoh key: `plunge/<run_id>/<role>/<topic>`, so the sender's role is
//!   in the topic, and a recording made on either side has the same channels.
//! - Message encoding `protobuf`; the schema of each channel is its message type
//!   (`plunge.v0.Handshake`, `plunge.v0.FieldFrame`, `plunge.v0.Control`) with the
//!   compiled `FileDescriptorSet` of `plunge.proto` embedded.
//! - Log time: when the link sent or received the message (ns since the Unix epoch);
//!   publish time: the same.
//! - Chunking and compression are off: every message goes to the file as it happens
//!   (flushed), so a node that is killed leaves a readable recording of all it exchanged.
//!   The payload is the message's bytes as they travelled, unchanged.
use crate::keys::Topic;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// The compiled descriptor set of `plunge.proto`.
pub const DESCRIPTOR_SET: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/plunge.fds.bin"));

/// The protobuf message type carried on a topic.
pub fn message_type(topic: Topic) -> Option<&'static str> {
    match topic {
        Topic::Handshake => Some("plunge.v0.Handshake"),
        Topic::Frame => Some("plunge.v0.FieldFrame"),
        Topic::Control => Some("plunge.v0.Control"),
        Topic::Alive => None,
    }
}

/// A recording failed (the file could not be written or read).
#[derive(Debug, thiserror::Error)]
#[error("protocol recording {path}: {why}")]
pub struct RecordError {
    /// The recording's path.
    pub path: PathBuf,
    /// What went wrong.
    pub why: String,
}

/// Writes a link's traffic to an MCAP file.
pub struct Recorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    channels: BTreeMap<String, u16>,
    sequence: u32,
}

impl Recorder {
    /// Create (or replace) the recording at `path`.
    pub fn create(path: &Path) -> Result<Recorder, RecordError> {
        let err = |why: String| RecordError {
            path: path.to_path_buf(),
            why,
        };
        let file = File::create(path).map_err(|e| err(e.to_string()))?;
        let writer = mcap::WriteOptions::new()
            .profile("plunge")
            .library(concat!("plunge-proto ", env!("CARGO_PKG_VERSION")))
            .use_chunks(false)
            .compression(None)
            .create(BufWriter::new(file))
            .map_err(|e| err(e.to_string()))?;
        Ok(Recorder {
            path: path.to_path_buf(),
            writer,
            channels: BTreeMap::new(),
            sequence: 0,
        })
    }

    fn err(&self, why: impl std::fmt::Display) -> RecordError {
        RecordError {
            path: self.path.clone(),
            why: why.to_string(),
        }
    }

    /// Record one message `bytes` on Zenoh key `key` (of `topic`), now.
    pub fn record(&mut self, key: &str, topic: Topic, bytes: &[u8]) -> Result<(), RecordError> {
        let channel = match self.channels.get(key) {
            Some(&c) => c,
            None => {
                let schema = match message_type(topic) {
                    Some(name) => self
                        .writer
                        .add_schema(name, "protobuf", DESCRIPTOR_SET)
                        .map_err(|e| self.err(e))?,
                    None => 0,
                };
                let c = self
                    .writer
                    .add_channel(schema, key, "protobuf", &BTreeMap::new())
                    .map_err(|e| self.err(e))?;
                self.channels.insert(key.to_string(), c);
                c
            }
        };
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: now,
            publish_time: now,
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.writer
            .write_to_known_channel(&header, bytes)
            .map_err(|e| self.err(e))?;
        self.writer.flush().map_err(|e| self.err(e))
    }

    /// Write the summary and close the file.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.writer.finish().map_err(|e| self.err(e))?;
        Ok(())
    }
}

/// One recorded message.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    /// The Zenoh key it travelled on.
    pub key: String,
    /// The sender's role (`dem`, `fluid`, `launcher`), from the key.
    pub sender: String,
    /// What it is, from the key (`handshake`, `frame`, `control`).
    pub topic: String,
    /// When it was sent or received (ns since the Unix epoch).
    pub log_time: u64,
    /// The message's bytes as they travelled.
    pub data: Vec<u8>,
}

/// Read a recording in file order. A recording cut short (its node was killed) gives the
/// messages before the cut; `complete` says whether the file ended properly.
pub fn read(path: &Path) -> Result<(Vec<Recorded>, bool), RecordError> {
    let err = |why: String| RecordError {
        path: path.to_path_buf(),
        why,
    };
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| err(e.to_string()))?;
    let mut out = Vec::new();
    let mut complete = true;
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(_) => {
                complete = false;
                break;
            }
        };
        let parts: Vec<&str> = m.channel.topic.split('/').collect();
        if parts.len() != 4 || parts[0] != "plunge" {
            return Err(err(format!(
                "channel {:?} is not a plunge key (plunge/<run_id>/<role>/<topic>)",
                m.channel.topic
            )));
        }
        out.push(Recorded {
            key: m.channel.topic.clone(),
            sender: parts[2].to_string(),
            topic: parts[3].to_string(),
            log_time: m.log_time,
            data: m.data.into_owned(),
        });
    }
    Ok((out, complete))
}

/// The run id of a recording's messages (the second part of every key).
pub fn run_id(messages: &[Recorded]) -> Option<&str> {
    messages.first().and_then(|m| m.key.split('/').nth(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recording_reads_back_in_order_with_its_bytes_and_survives_a_cut() {
        let dir = std::env::temp_dir().join(format!("plunge-record-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("r.mcap");
        let mut r = Recorder::create(&path).expect("create");
        let msgs: Vec<(String, Topic, Vec<u8>)> = vec![
            (
                "plunge/x/dem/handshake".into(),
                Topic::Handshake,
                vec![1, 2],
            ),
            ("plunge/x/fluid/handshake".into(), Topic::Handshake, vec![3]),
            ("plunge/x/dem/frame".into(), Topic::Frame, vec![0; 1000]),
            ("plunge/x/fluid/frame".into(), Topic::Frame, vec![7; 10]),
            ("plunge/x/dem/control".into(), Topic::Control, vec![]),
        ];
        for (k, t, b) in &msgs {
            r.record(k, *t, b).expect("record");
        }
        // Read while still open: the messages are in the file already (no chunking).
        let (cut, complete) = read(&path).expect("read a cut file");
        assert!(!complete, "an unfinished recording is reported as cut");
        assert_eq!(cut.len(), msgs.len());
        r.finish().expect("finish");
        let (back, complete) = read(&path).expect("read");
        assert!(complete);
        assert_eq!(back, cut);
        for ((k, _, b), m) in msgs.iter().zip(&back) {
            assert_eq!(&m.key, k);
            assert_eq!(&m.data, b);
        }
        assert_eq!(back[2].sender, "dem");
        assert_eq!(back[3].topic, "frame");
        assert!(back.windows(2).all(|w| w[0].log_time <= w[1].log_time));
        assert_eq!(run_id(&back), Some("x"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
