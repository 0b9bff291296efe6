//! Recordings as MCAP files (JSON messages with JSON Schemas, so Foxglove and any MCAP reader
//! can open them), written and read back losslessly.
//!
//! Channels: `/joints` (joint centres per mocap frame, world frame; the column names are the
//! channel's `joint_names` metadata), `/wall/wrench` (force and torque applied to the wall, wall
//! frame W), and `/scene` (`foxglove.SceneUpdate`, protobuf: the skeleton, body CoM, wall and
//! wall force drawn in 3D, [`crate::scene`]). Synthetic recordings also carry `/truth/com` and
//! `/truth/foot_force`. Metadata records: `pushoff.recording` (subject, condition, rates, wall
//! pose) and `pushoff.truth`. The JSON channels' schema names are stable protocol names
//! (`pushoff.Joints`, `pushoff.Wrench`, `pushoff.TruthCom`, `pushoff.TruthFoot`).

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use foxglove::Encode as _;
use pushoff_proto::channels::{
    JointsMessage, RECORDING_SCHEMA_VERSION, RecordingHeader, SCHEMA_JOINTS, SCHEMA_TRUTH_COM, SCHEMA_TRUTH_FOOT,
    SCHEMA_WRENCH, TOPIC_JOINTS, TOPIC_TRUTH_COM, TOPIC_TRUTH_FOOT, TOPIC_WALL, TruthComMessage, TruthFootMessage,
    TruthHeader, WrenchMessage,
};
use schemars::JsonSchema;
use serde::Serialize;

use crate::error::FileError;
use crate::recording::{GroundTruth, Recording, Wrench};

fn json<T: Serialize>(v: &T) -> Vec<u8> {
    // Plain data structs always serialise.
    serde_json::to_vec(v).unwrap_or_default()
}

fn schema_of<T: JsonSchema>() -> Vec<u8> {
    json(&schemars::schema_for!(T))
}

fn nanos(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

/// Encodes a recording (and optionally its ground truth) as MCAP bytes.
pub fn recording_to_mcap(rec: &Recording, truth: Option<&GroundTruth>) -> Result<Vec<u8>, mcap::McapError> {
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .library(concat!("pushoff-skill ", env!("CARGO_PKG_VERSION")))
        .create(Cursor::new(Vec::new()))?;
    let header = RecordingHeader {
        schema_version: RECORDING_SCHEMA_VERSION,
        name: rec.name.clone(),
        subject: rec.subject.clone(),
        condition: rec.condition,
        repetition: rec.repetition,
        source: rec.source.clone(),
        world_from_wall: rec.world_from_wall,
        mocap_rate_hz: rec.mocap_rate_hz,
        mocap_start_s: rec.mocap_start_s,
        wall_rate_hz: rec.wall_rate_hz,
        wall_start_s: rec.wall_start_s,
        joint_names: rec.joint_names.clone(),
    };
    let mut meta = BTreeMap::new();
    meta.insert("json".to_owned(), String::from_utf8_lossy(&json(&header)).into_owned());
    meta.insert("subject".to_owned(), rec.subject.id.clone());
    meta.insert("condition".to_owned(), rec.condition.name());
    w.write_metadata(&mcap::records::Metadata { name: "pushoff.recording".into(), metadata: meta })?;

    let chan = |w: &mut mcap::Writer<Cursor<Vec<u8>>>,
                topic: &str,
                schema_name: &str,
                schema: Vec<u8>,
                md: BTreeMap<String, String>| {
        let sid = w.add_schema(schema_name, "jsonschema", &schema)?;
        w.add_channel(sid, topic, "json", &md)
    };
    let mut md = BTreeMap::new();
    md.insert("joint_names".to_owned(), String::from_utf8_lossy(&json(&rec.joint_names)).into_owned());
    md.insert("frame".to_owned(), "world".to_owned());
    let joints_ch = chan(&mut w, TOPIC_JOINTS, SCHEMA_JOINTS, schema_of::<JointsMessage>(), md)?;
    let mut md = BTreeMap::new();
    md.insert("frame".to_owned(), "wall".to_owned());
    let wall_ch = chan(&mut w, TOPIC_WALL, SCHEMA_WRENCH, schema_of::<WrenchMessage>(), md.clone())?;
    let mut seq = 0u32;
    let mut put = |w: &mut mcap::Writer<Cursor<Vec<u8>>>, channel_id: u16, t_s: f64, data: Vec<u8>| {
        seq += 1;
        let h =
            mcap::records::MessageHeader { channel_id, sequence: seq, log_time: nanos(t_s), publish_time: nanos(t_s) };
        w.write_to_known_channel(&h, &data)
    };
    for (i, row) in rec.joints_m.iter().enumerate() {
        let t_s = rec.mocap_time_s(i);
        put(&mut w, joints_ch, t_s, json(&JointsMessage { t_s, positions_m: row.clone() }))?;
    }
    for (i, s) in rec.wall.iter().enumerate() {
        let t_s = rec.wall_time_s(i);
        put(&mut w, wall_ch, t_s, json(&WrenchMessage { t_s, force_n: s.force_n, torque_nm: s.torque_nm }))?;
    }
    // The person as a 3D scene (skeleton, CoM, wall, wall force), protobuf foxglove.SceneUpdate.
    let scene = crate::scene::recording_scene(rec);
    if let Some(schema) = foxglove::messages::SceneUpdate::get_schema().filter(|_| !scene.is_empty()) {
        let sid = w.add_schema(&schema.name, &schema.encoding, &schema.data)?;
        let encoding = foxglove::messages::SceneUpdate::get_message_encoding();
        let scene_ch = w.add_channel(sid, crate::scene::TOPIC_SCENE, &encoding, &BTreeMap::new())?;
        for (t_s, update) in &scene {
            let mut data = Vec::with_capacity(4096);
            // Encoding into a growing buffer cannot run out of room.
            if update.encode(&mut data).is_ok() {
                put(&mut w, scene_ch, *t_s, data)?;
            }
        }
    }
    if let Some(tr) = truth {
        let th = TruthHeader {
            contact_s: tr.contact_s,
            wall_normal_impulse_n_s: tr.wall_normal_impulse_n_s,
            peak_force_n: tr.peak_force_n,
            delta_p_tn_n_s: tr.delta_p_tn_n_s,
            mocap_rate_hz: tr.mocap_rate_hz,
            wall_rate_hz: tr.wall_rate_hz,
        };
        let mut meta = BTreeMap::new();
        meta.insert("json".to_owned(), String::from_utf8_lossy(&json(&th)).into_owned());
        w.write_metadata(&mcap::records::Metadata { name: "pushoff.truth".into(), metadata: meta })?;
        let com_ch = chan(&mut w, TOPIC_TRUTH_COM, SCHEMA_TRUTH_COM, schema_of::<TruthComMessage>(), md.clone())?;
        let foot_ch = chan(&mut w, TOPIC_TRUTH_FOOT, SCHEMA_TRUTH_FOOT, schema_of::<TruthFootMessage>(), md)?;
        for i in 0..tr.com_m.len() {
            let t_s = rec.mocap_start_s + i as f64 / tr.mocap_rate_hz;
            let m = TruthComMessage {
                t_s,
                com_m: tr.com_m[i],
                com_velocity_mps: tr.com_velocity_mps[i],
                heading_rad: tr.heading_rad[i],
            };
            put(&mut w, com_ch, t_s, json(&m))?;
        }
        for (i, f) in tr.foot_force_n.iter().enumerate() {
            let t_s = rec.wall_start_s + i as f64 / tr.wall_rate_hz;
            put(&mut w, foot_ch, t_s, json(&TruthFootMessage { t_s, force_n: *f }))?;
        }
    }
    w.finish()?;
    Ok(w.into_inner().into_inner())
}

/// Writes a recording (and optionally its ground truth) to `path`.
pub fn write_recording(path: &Path, rec: &Recording, truth: Option<&GroundTruth>) -> Result<(), FileError> {
    let bytes =
        recording_to_mcap(rec, truth).map_err(|e| FileError::Mcap { path: path.to_owned(), why: e.to_string() })?;
    std::fs::write(path, bytes).map_err(|e| FileError::io(path, e))
}

/// Most uncompressed bytes one chunk of a recording may declare (64 MiB; a written recording's
/// chunks hold under 1 MiB).
pub const MAX_CHUNK_BYTES: u64 = 64 << 20;

/// One message of a recording.
struct Message {
    topic: String,
    sequence: u32,
    data: Vec<u8>,
}

/// Every message of the MCAP bytes `buf`, in file order, read with every record's length bounded
/// by [`MAX_CHUNK_BYTES`]: the mcap crate's `MessageStream` reserves the length a record inside a
/// compressed chunk declares before checking it, so a hostile file could ask for any amount.
fn messages(buf: &[u8]) -> Result<Vec<Message>, String> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let limit = usize::try_from(MAX_CHUNK_BYTES).unwrap_or(usize::MAX);
    let mut reader = LinearReader::new_with_options(LinearReaderOptions::default().with_record_length_limit(limit));
    let mut rest = buf;
    let mut topics = std::collections::HashMap::new();
    let mut out = Vec::new();
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| e.to_string())? {
            LinearReadEvent::ReadRequest(n) => {
                let n = n.min(rest.len());
                if n == 0 {
                    return Err("the file ends inside a record".into());
                }
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { data, opcode } => {
                match mcap::parse_record(opcode, data).map_err(|e| e.to_string())? {
                    mcap::records::Record::Channel(c) => {
                        topics.insert(c.id, c.topic);
                    }
                    mcap::records::Record::Message { header, data } => {
                        let topic = topics.get(&header.channel_id).ok_or_else(|| {
                            format!(
                                "message {} on channel {}, which no record declares",
                                header.sequence, header.channel_id
                            )
                        })?;
                        out.push(Message { topic: topic.clone(), sequence: header.sequence, data: data.into_owned() });
                    }
                    _ => {}
                }
            }
        }
    }
    Ok(out)
}

/// Decodes a recording and, if present, its ground truth from MCAP bytes. `path` only names the
/// file in errors.
pub fn recording_from_mcap(path: &Path, buf: &[u8]) -> Result<(Recording, Option<GroundTruth>), FileError> {
    let bad = |why: String| FileError::Mcap { path: path.to_owned(), why };
    let mut header: Option<RecordingHeader> = None;
    let mut truth_header: Option<TruthHeader> = None;
    for rec in mcap::read::LinearReader::new(buf).map_err(|e| bad(e.to_string()))? {
        let rec = rec.map_err(|e| bad(e.to_string()))?;
        // The mcap reader reserves a chunk's declared uncompressed size before decompressing it:
        // a corrupt or hostile size would take the process down, so it is checked here first.
        if let mcap::records::Record::Chunk { header, .. } = &rec
            && header.uncompressed_size > MAX_CHUNK_BYTES
        {
            return Err(bad(format!(
                "a chunk declares {} uncompressed bytes, more than the {MAX_CHUNK_BYTES} a recording's chunk may hold",
                header.uncompressed_size
            )));
        }
        if let mcap::records::Record::Metadata(m) = rec {
            let text = m.metadata.get("json").cloned().unwrap_or_default();
            match m.name.as_str() {
                "pushoff.recording" => {
                    header =
                        Some(serde_json::from_str(&text).map_err(|e| bad(format!("metadata pushoff.recording: {e}")))?);
                }
                "pushoff.truth" => {
                    truth_header =
                        Some(serde_json::from_str(&text).map_err(|e| bad(format!("metadata pushoff.truth: {e}")))?);
                }
                _ => {}
            }
        }
    }
    let h = header.ok_or_else(|| bad("no pushoff.recording metadata record (not a pushoff recording)".into()))?;
    if h.schema_version != RECORDING_SCHEMA_VERSION {
        return Err(bad(format!(
            "recording schema_version {}, this build reads {RECORDING_SCHEMA_VERSION}",
            h.schema_version
        )));
    }
    let mut joints = Vec::new();
    let mut wall = Vec::new();
    let mut com = Vec::new();
    let mut foot = Vec::new();
    for msg in messages(buf).map_err(bad)? {
        let topic = msg.topic.as_str();
        let decode_err = |e: serde_json::Error| bad(format!("{topic} message {}: {e}", msg.sequence));
        match topic {
            TOPIC_JOINTS => {
                joints.push(serde_json::from_slice::<JointsMessage>(&msg.data).map_err(decode_err)?.positions_m);
            }
            TOPIC_WALL => {
                let m: WrenchMessage = serde_json::from_slice(&msg.data).map_err(decode_err)?;
                wall.push(Wrench { force_n: m.force_n, torque_nm: m.torque_nm });
            }
            TOPIC_TRUTH_COM => com.push(serde_json::from_slice::<TruthComMessage>(&msg.data).map_err(decode_err)?),
            TOPIC_TRUTH_FOOT => {
                foot.push(serde_json::from_slice::<TruthFootMessage>(&msg.data).map_err(decode_err)?.force_n);
            }
            _ => {}
        }
    }
    let recording = Recording {
        name: h.name,
        subject: h.subject,
        condition: h.condition,
        repetition: h.repetition,
        source: h.source,
        world_from_wall: h.world_from_wall,
        mocap_rate_hz: h.mocap_rate_hz,
        mocap_start_s: h.mocap_start_s,
        joint_names: h.joint_names,
        joints_m: joints,
        wall_rate_hz: h.wall_rate_hz,
        wall_start_s: h.wall_start_s,
        wall,
    };
    let truth = truth_header.map(|t| GroundTruth {
        recording: recording.name.clone(),
        mocap_rate_hz: t.mocap_rate_hz,
        com_m: com.iter().map(|m| m.com_m).collect(),
        com_velocity_mps: com.iter().map(|m| m.com_velocity_mps).collect(),
        heading_rad: com.iter().map(|m| m.heading_rad).collect(),
        wall_rate_hz: t.wall_rate_hz,
        foot_force_n: foot,
        contact_s: t.contact_s,
        wall_normal_impulse_n_s: t.wall_normal_impulse_n_s,
        peak_force_n: t.peak_force_n,
        delta_p_tn_n_s: t.delta_p_tn_n_s,
    });
    Ok((recording, truth))
}

/// Reads a recording (and its ground truth, if it has one) from an MCAP file and validates it.
pub fn read_recording(path: &Path) -> Result<(Recording, Option<GroundTruth>), FileError> {
    let buf = std::fs::read(path).map_err(|e| FileError::io(path, e))?;
    let (rec, truth) = recording_from_mcap(path, &buf)?;
    rec.validate().map_err(|cause| FileError::Recording { path: path.to_owned(), cause })?;
    Ok((rec, truth))
}

/// The `*.mcap` files of a folder, sorted by name.
pub fn recording_files(dir: &Path) -> Result<Vec<PathBuf>, FileError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| FileError::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{SynthConfig, synthesize_push};

    fn one() -> (Recording, GroundTruth) {
        let cfg = SynthConfig::default();
        let subs = cfg.subjects();
        synthesize_push(&cfg, &subs[2], 2, &pushoff_proto::Condition::study_grid()[6], 2).unwrap()
    }

    #[test]
    fn round_trip_is_lossless() {
        let (rec, truth) = one();
        let bytes = recording_to_mcap(&rec, Some(&truth)).unwrap();
        let (back, back_truth) = recording_from_mcap(Path::new("mem.mcap"), &bytes).unwrap();
        assert_eq!(back, rec);
        assert_eq!(back_truth.as_ref(), Some(&truth));
        let bytes = recording_to_mcap(&rec, None).unwrap();
        let (back, none) = recording_from_mcap(Path::new("mem.mcap"), &bytes).unwrap();
        assert_eq!(back, rec);
        assert!(none.is_none());
    }

    #[test]
    fn truncated_and_foreign_files_name_the_file() {
        let (rec, _) = one();
        let bytes = recording_to_mcap(&rec, None).unwrap();
        for cut in [bytes.len() / 2, bytes.len() - 10, 5] {
            let err = recording_from_mcap(Path::new("cut.mcap"), &bytes[..cut]).unwrap_err().to_string();
            assert!(err.contains("cut.mcap") && err.contains("not a readable MCAP"), "{err}");
        }
        // A valid MCAP that is not a recording.
        let mut w = mcap::Writer::new(Cursor::new(Vec::new())).unwrap();
        w.finish().unwrap();
        let empty = w.into_inner().into_inner();
        let err = recording_from_mcap(Path::new("other.mcap"), &empty).unwrap_err().to_string();
        assert!(err.contains("other.mcap") && err.contains("pushoff.recording"), "{err}");
    }
}
