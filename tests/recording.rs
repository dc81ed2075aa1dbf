//! Recordings: an emulated run recorded to MCAP and read back by an independent reader;
//! a recorder killed mid-run; replay determinism; damaged files.

use crate::common;
#[path = "support/mcap_spec.rs"]
mod mcap_spec;
#[path = "support/ros2_cdr.rs"]
mod ros2_cdr;

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use common::*;
use sailbench_bus::{node_id, Bus, Node, Service, StepCtx};
use sailbench_bus_schema::{topic_by_name, TOPICS, TOPIC_COUNT};
use sailbench_recorder::{read_file, RecorderOptions, RecorderService, ReplayFilter, Replayer};
use sailbench_rigs::{registry, EmulationSetup, RunPlan, BOAT};
use sailbench_runner::sail_recorded;
use serde_json::Value;

fn setup(theta: f64, seed: u64) -> EmulationSetup {
    EmulationSetup::generated(theta, seed).expect("generated map")
}

/// Runs sailbench with `args`; (exit success, stdout + stderr). Never a panic inside.
fn sb(args: &[&str]) -> (bool, String) {
    let out = run(&s(args), Duration::from_secs(60));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!text.contains("panicked"), "{text}");
    (out.status.success(), text)
}

/// `sailbench log check <p> [--recover <r>]`.
fn log_check(p: &Path, recover: Option<&Path>) -> (bool, String) {
    let mut args = vec!["log", "check", p.to_str().unwrap()];
    if let Some(r) = recover {
        args.extend(["--recover", r.to_str().unwrap()]);
    }
    sb(&args)
}

fn json_type_ok(ty: &str, v: &Value) -> bool {
    match ty {
        "number" => v.is_number(),
        "integer" => v.is_u64() || v.is_i64(),
        "boolean" => v.is_boolean(),
        "object" => v.is_object(),
        "array" => v.is_array(),
        _ => false,
    }
}

/// Checks a payload against its JSON schema's properties, one level into objects and arrays.
fn matches_schema(schema: &Value, v: &Value) -> Result<(), String> {
    let props = schema["properties"]
        .as_object()
        .ok_or("schema without properties")?;
    let obj = v.as_object().ok_or("payload is not an object")?;
    let mut want: Vec<&String> = props.keys().collect();
    let mut have: Vec<&String> = obj.keys().collect();
    want.sort();
    have.sort();
    if want != have {
        return Err(format!("fields {have:?}, schema {want:?}"));
    }
    for (k, p) in props {
        let ty = p["type"].as_str().unwrap_or("");
        if !json_type_ok(ty, &obj[k]) {
            return Err(format!("{k}: {} is not {ty}", obj[k]));
        }
        if ty == "object" {
            matches_schema(p, &obj[k]).map_err(|e| format!("{k}.{e}"))?;
        }
        if ty == "array" {
            let items = obj[k].as_array().unwrap();
            if items.len() as u64 != p["minItems"].as_u64().unwrap_or(0) {
                return Err(format!("{k}: {} items", items.len()));
            }
            let ity = p["items"]["type"].as_str().unwrap_or("");
            if let Some(bad) = items.iter().find(|x| !json_type_ok(ity, x)) {
                return Err(format!("{k}: item {bad} is not {ity}"));
            }
        }
    }
    Ok(())
}

#[test]
fn recorded_run_reads_back_with_an_independent_reader() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let outcome = sail_recorded(&setup(40.0, 1), 1, 20.0, &path).expect("run");
    let bytes = std::fs::read(&path).unwrap();
    let file = mcap_spec::read(&bytes).expect("spec reader");
    assert!(file.stopped.is_none(), "{:?}", file.stopped);
    assert!(file.footer);
    assert_eq!(file.channels.len(), TOPIC_COUNT);
    assert!(
        file.chunks.len() >= 10,
        "{} chunks for 20 s",
        file.chunks.len()
    );

    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    for m in &file.messages {
        *counts
            .entry(file.channels[&m.channel_id].topic.clone())
            .or_default() += 1;
    }
    for t in TOPICS {
        let n = counts.get(t.name).copied().unwrap_or(0);
        let published = outcome
            .published
            .expect("an in-process run counts what it put on the bus");
        assert_eq!(n, published[t.index], "messages on {}", t.name);
    }
    assert!(counts["env/pose"] >= 999, "{counts:?}");
    // The summary's statistics agree with what the records hold.
    let stats = file.stats_counts.as_ref().expect("statistics record");
    for (id, c) in &file.channels {
        assert_eq!(
            stats.get(id).copied().unwrap_or(0),
            counts.get(&c.topic).copied().unwrap_or(0)
        );
    }
    // Log times never go back, and equal the header time of the payload.
    let mut last = 0;
    for m in &file.messages {
        assert!(m.log_time >= last, "log time {} after {last}", m.log_time);
        last = m.log_time;
        let ch = &file.channels[&m.channel_id];
        let schema = &file.schemas[&ch.schema_id];
        // Decoded by the file's own ros2msg schema text, with a CDR decoder of the tests'
        // and checked against the topic's field types (the JSON schema the live view sends).
        assert_eq!(ch.encoding, "cdr");
        assert_eq!(schema.encoding, "ros2msg");
        let topic = topic_by_name(&ch.topic).expect("a schema topic");
        assert_eq!(schema.name, sailbench_recorder::schema_name(topic));
        let text = std::str::from_utf8(&schema.data).expect("schema is text");
        let parsed = ros2_cdr::parse(text).unwrap_or_else(|e| panic!("{}: {e}", ch.topic));
        let v = ros2_cdr::decode(&parsed, &m.data).unwrap_or_else(|e| panic!("{}: {e}", ch.topic));
        let types = sailbench_recorder::json_schema(topic);
        matches_schema(&types, &v).unwrap_or_else(|e| panic!("{}: {e}", ch.topic));
        // The crate's own decoding agrees field for field.
        let own = sailbench_recorder::payload_json(&ch.topic, &ch.encoding, &m.data).unwrap();
        assert_eq!(v, own, "{}", ch.topic);
        assert_eq!(v["header"]["time_ns"].as_u64(), Some(m.log_time));
        assert_eq!(v["header"]["seq"].as_u64(), Some(u64::from(m.sequence)));
    }
    // The crate's own reader sees the same.
    let rec = read_file(&path).unwrap();
    assert!(rec.complete && rec.damage.is_none());
    assert_eq!(rec.messages.len(), file.messages.len());
    assert_eq!(rec.dt_ns(), Some(20_000_000));
}

/// A recorded run read by the official TypeScript MCAP reader (`@mcap/core`, chunks
/// decompressed by `@mcap/support`) with every message decoded by Foxglove's own `.msg`
/// parser and CDR reader, as Foxglove opens a file: no plugin.
#[test]
fn a_recording_opens_in_the_official_mcap_reader_and_foxgloves_decoder() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    sail_recorded(&setup(40.0, 1), 1, 15.0, &path).expect("run");
    let client = repo_path("tests/foxglove-client");
    assert!(
        client.join("node_modules/@mcap/core").is_dir(),
        "the MCAP reader is not installed: run `npm ci` in {} (.ci/setup does)",
        client.display()
    );
    let mut node = std::process::Command::new("node");
    node.arg("check-mcap.js")
        .arg(&path)
        .current_dir(&client)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped());
    let out = Guard::spawn(node).wait_output(Duration::from_secs(120));
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "check-mcap.js: {stderr}{stdout}");
    let seen: Value = serde_json::from_str(stdout.trim()).expect("one JSON line");
    assert_eq!(seen["footer"], true, "{seen}");
    let rec = read_file(&path).unwrap();
    assert_eq!(seen["messages"].as_u64(), Some(rec.messages.len() as u64));
    // Read again through the summary's chunk indexes and the message indexes, as Foxglove
    // reads a large file.
    assert_eq!(
        seen["indexed_messages"].as_u64(),
        Some(rec.messages.len() as u64)
    );
    assert_eq!(seen["chunk_indexes"].as_u64(), Some(rec.chunks as u64));
    assert_eq!(
        seen["statistics_messages"].as_str(),
        Some(rec.messages.len().to_string().as_str())
    );
    for (topic, n) in rec.counts() {
        let t = &seen["topics"][&topic];
        assert_eq!(t["count"].as_u64(), Some(n), "{topic}: {t}");
        let Some(first) = rec.topic_messages(&topic).next() else {
            continue;
        };
        // Field for field what the crate decodes (u64 fields come as decimal strings).
        let own = json_of(&rec, first);
        let theirs = &t["first"];
        for f in topic_by_name(&topic).unwrap().fields {
            let (a, b) = (&own[f.name], &theirs[f.name]);
            let same = match (a, b) {
                (Value::Number(x), Value::String(y)) => x.to_string() == *y,
                (Value::Object(x), Value::Object(y)) => x.iter().all(|(k, v)| {
                    v.to_string().trim_matches('"') == y[k].to_string().trim_matches('"')
                }),
                (Value::Array(x), Value::Array(y)) => {
                    x.len() == y.len()
                        && x.iter().zip(y).all(|(p, q)| {
                            p.to_string().trim_matches('"') == q.to_string().trim_matches('"')
                        })
                }
                (Value::Number(x), Value::Number(y)) => x.as_f64() == y.as_f64(),
                _ => a == b,
            };
            assert!(same, "{topic}.{}: crate {a}, Foxglove's reader {b}", f.name);
        }
    }
    assert!(
        seen["topics"]["env/pose"]["count"].as_u64() >= Some(700),
        "{seen}"
    );
}

/// Per (topic, source): the header seqs of `rec`'s messages run 0, 1, 2, ... without gap.
fn seqs_contiguous(rec: &sailbench_recorder::Recording) -> BTreeMap<String, u64> {
    let mut next: BTreeMap<(String, u64), u64> = BTreeMap::new();
    for m in &rec.messages {
        let topic = rec.channels[&m.channel_id].topic.clone();
        let c = &rec.channels[&m.channel_id];
        let v = sailbench_recorder::payload_json(&topic, &c.message_encoding, &m.data).unwrap();
        let source = v["header"]["source"].as_u64().unwrap();
        let seq = v["header"]["seq"].as_u64().unwrap();
        let want = next.entry((topic.clone(), source)).or_insert(0);
        assert_eq!(
            seq, *want,
            "{topic} from {source:08x}: seq {seq}, expected {want}"
        );
        *want += 1;
    }
    let mut per_topic = BTreeMap::new();
    for ((t, _), n) in next {
        *per_topic.entry(t).or_insert(0) += n;
    }
    per_topic
}

fn unix_now_ns() -> u64 {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap();
    u64::try_from(d.as_nanos()).unwrap()
}

#[test]
fn a_recording_notes_its_wall_clock_start_and_nothing_else_changes_with_it() {
    use sailbench_recorder::WALL_CLOCK_START_UNIX_NS;
    use sailbench_recorder::{rfc3339, RUN_METADATA, WALL_CLOCK_START_RFC3339};
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    let before = unix_now_ns();
    sail_recording("5", &a);
    sail_recording("5", &b);
    let after = unix_now_ns();
    let (ra, rb) = (read_file(&a).unwrap(), read_file(&b).unwrap());
    let ta = ra
        .wall_clock_start_unix_ns()
        .expect("wall-clock start of a");
    let tb = rb
        .wall_clock_start_unix_ns()
        .expect("wall-clock start of b");
    assert!(
        before <= ta && ta < tb && tb <= after,
        "{before} {ta} {tb} {after}"
    );
    let meta = &ra.metadata[RUN_METADATA];
    assert_eq!(meta[WALL_CLOCK_START_RFC3339], rfc3339(ta));
    assert!(
        rfc3339(ta).starts_with("20") && rfc3339(ta).ends_with('Z'),
        "{meta:?}"
    );
    assert_eq!(
        rfc3339(1_500_000_000_250_000_000),
        "2017-07-14T02:40:00.25Z"
    );
    // Messages keep sim time from 0.
    let (first, last) = ra.span_ns().unwrap();
    assert!(
        first < 1_000_000_000 && last <= 5_000_000_000,
        "{first} {last}"
    );
    // The wall clock is all that differs between two recordings of one run: the same
    // messages byte for byte, the same channels, the same metadata besides it.
    assert!(ra.messages == rb.messages, "the messages differ");
    assert_eq!(ra.channels, rb.channels);
    let strip = |r: &sailbench_recorder::Recording| {
        let mut m = r.metadata.clone();
        for k in [WALL_CLOCK_START_UNIX_NS, WALL_CLOCK_START_RFC3339] {
            m.get_mut(RUN_METADATA).unwrap().remove(k);
        }
        m
    };
    assert_eq!(strip(&ra), strip(&rb));
    assert_ne!(ra.metadata, rb.metadata);
    // `log check` says it, in words and in JSON.
    let (ok, text) = log_check(&a, None);
    assert!(
        ok && text.contains(&format!("wall-clock start {}", rfc3339(ta))),
        "{text}"
    );
    let (ok, text) = sb(&["log", "check", a.to_str().unwrap(), "--json"]);
    assert!(ok, "{text}");
    let v: Value = serde_json::from_str(text.trim()).expect("JSON");
    assert_eq!(v["wall_clock_start_unix_ns"].as_u64(), Some(ta), "{v}");
    assert_eq!(v["wall_clock_start"].as_str(), Some(rfc3339(ta).as_str()));
    assert_eq!(
        v["metadata"][RUN_METADATA][WALL_CLOCK_START_UNIX_NS],
        ta.to_string()
    );
}

#[test]
fn recorder_killed_mid_run_leaves_every_complete_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.mcap");
    let mut cmd = sailbench(&s(&[
        "sail",
        "--theta",
        "40",
        "--seeds",
        "1",
        "--loops",
        "50",
        "--time-limit-s",
        "100000",
        "--record",
        path.to_str().unwrap(),
    ]));
    cmd.current_dir(repo_path("."));
    let mut guard = Guard::spawn(cmd);
    // Wait for a file of several chunks (one per simulated second at least).
    let grown = wait_for(Duration::from_secs(120), || {
        let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        (len > 400_000).then_some(len)
    });
    let child = guard.0.as_mut().expect("child");
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run ended before it was killed"
    );
    child.kill().expect("SIGKILL");
    let _ = child.wait();
    assert!(grown.is_some(), "the recording did not grow");

    let bytes = std::fs::read(&path).unwrap();
    let spec = mcap_spec::read(&bytes).expect("magic and header survive");
    assert!(!spec.footer);
    let rec = read_file(&path).expect("readable");
    assert!(!rec.complete);
    assert!(rec.damage.is_some());
    assert!(rec.chunks >= 5, "{} chunks", rec.chunks);
    // Both readers find the same messages: every one of every whole chunk.
    assert_eq!(rec.messages.len(), spec.messages.len());
    assert_eq!(rec.chunks, spec.chunks.len());
    // No gap in any publisher's sequence up to the cut.
    let counts = seqs_contiguous(&rec);
    // Chunks end between steps: every step up to the cut is there whole.
    let (_, last) = rec.span_ns().unwrap();
    for topic in [
        "env/pose",
        "sensors/compass",
        "rudder/cmd",
        "motor/cmd",
        "nav/state",
        "rudder/state",
    ] {
        // One message per step from the topic's first to the last step of the file.
        let first = rec.topic_messages(topic).map(|m| m.log_time).min().unwrap();
        let t_last = rec.topic_messages(topic).map(|m| m.log_time).max().unwrap();
        assert_eq!(t_last, last, "{topic}");
        assert_eq!(
            counts[topic],
            (last - first) / 20_000_000 + 1,
            "{topic} up to {last} ns"
        );
    }

    // `log check` says what is wrong; --recover writes a clean file with all of it.
    let (ok, err) = log_check(&path, None);
    assert!(!ok);
    assert!(
        err.contains("killed.mcap") && err.contains("damaged"),
        "{err}"
    );
    let fixed = dir.path().join("fixed.mcap");
    let (ok, text) = log_check(&path, Some(&fixed));
    assert!(ok, "{text}");
    let want = format!("recovered {} messages up to", rec.messages.len());
    assert!(text.contains(&want), "{text}");
    let again = read_file(&fixed).unwrap();
    assert!(again.complete, "{:?}", again.damage);
    assert_eq!(again.messages, rec.messages);
}

const ENV_TOPICS: &[&str] = &[
    "env/wind",
    "env/pose",
    "star/fix",
    "sensors/compass",
    "rudder/state",
    "sail/state",
    "sensors/sail_force",
    "motor/state",
    "power/sample",
    "run/event",
];
const COMMANDS: &[&str] = &[
    "rudder/cmd",
    "sail/cmd",
    "motor/cmd",
    "power/energy",
    "nav/state",
];

/// Replays the environment of `recorded` into freshly built boat services and records
/// their commands to `out`, stepping `steps` steps of `dt_ns`.
fn replay_into_boat(recorded: &Path, out: &Path, setup: &EmulationSetup, shift_ns: u64) {
    let rec = read_file(recorded).unwrap();
    let dt_ns = rec.dt_ns().expect("dt in the metadata");
    let (_, last) = rec.span_ns().unwrap();
    let steps = last / dt_ns + 1;
    let bus = Bus::in_process();
    let replay_node = Node::new(&bus, "replay").unwrap();
    let filter = ReplayFilter {
        topics: ENV_TOPICS.iter().map(|t| t.to_string()).collect(),
        // The course's own events come from the course under test.
        exclude_sources: BOAT.iter().map(|k| node_id(k.name())).collect(),
    };
    let mut replayer = Replayer::new(&replay_node, &rec, &filter).unwrap();
    assert!(replayer.len() > 1000);
    let mut members: Vec<(Node, Box<dyn Service>)> = Vec::new();
    let plan = RunPlan::new(1, 1.0);
    for &kind in BOAT {
        let node = Node::new(&bus, kind.name()).unwrap();
        let svc = registry::build(kind, &node, setup, &plan, &Default::default()).unwrap();
        members.push((node, svc));
    }
    let rnode = Node::new(&bus, "recorder").unwrap();
    let opts = RecorderOptions {
        topics: Some(
            COMMANDS
                .iter()
                .map(|t| topic_by_name(t).unwrap().index)
                .collect(),
        ),
        ..RecorderOptions::default()
    };
    let mut recorder = RecorderService::create(&rnode, out, opts).unwrap();
    for step in 0..steps {
        let ctx = StepCtx {
            step,
            now_ns: step * dt_ns,
            dt_ns,
        };
        // `shift_ns` publishes the recording late: the control case that must differ.
        replayer
            .publish_until((ctx.now_ns + dt_ns).saturating_sub(shift_ns))
            .unwrap();
        for (_, svc) in members.iter_mut() {
            svc.step(&ctx).unwrap();
        }
        recorder.step(&ctx).unwrap();
    }
    for (_, svc) in members.iter_mut() {
        svc.finish().unwrap();
    }
    recorder.finish().unwrap();
    if shift_ns == 0 {
        assert_eq!(replayer.published(), replayer.len());
    }
}

/// A recorded message's fields, decoded by the crate by its channel's encoding.
fn json_of(rec: &sailbench_recorder::Recording, m: &sailbench_recorder::RecordedMessage) -> Value {
    let c = &rec.channels[&m.channel_id];
    sailbench_recorder::payload_json(&c.topic, &c.message_encoding, &m.data).unwrap()
}

fn payloads(rec: &sailbench_recorder::Recording, topic: &str) -> Vec<Vec<u8>> {
    rec.topic_messages(topic).map(|m| m.data.clone()).collect()
}

#[test]
fn replayed_environment_reproduces_the_commands_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let original = dir.path().join("original.mcap");
    let setup = setup(40.0, 3);
    sail_recorded(&setup, 1, 30.0, &original).expect("run");
    let replayed = dir.path().join("replayed.mcap");
    replay_into_boat(&original, &replayed, &setup, 0);
    let a = read_file(&original).unwrap();
    let b = read_file(&replayed).unwrap();
    for topic in COMMANDS {
        let (pa, pb) = (payloads(&a, topic), payloads(&b, topic));
        assert!(
            pa.len() > 100 || *topic == "power/energy" && pa.len() > 20,
            "{topic}: {}",
            pa.len()
        );
        assert_eq!(pa.len(), pb.len(), "{topic}");
        for (i, (x, y)) in pa.iter().zip(&pb).enumerate() {
            // CDR holds each float's bits: equal bytes are equal bits.
            assert_eq!(x, y, "{topic} message {i}");
        }
    }
    // The commands vary (a replay of a constant would prove little).
    let distinct: std::collections::BTreeSet<String> = a
        .topic_messages("rudder/cmd")
        .map(|m| json_of(&a, m)["left_deg"].to_string())
        .collect();
    assert!(
        distinct.len() > 20,
        "{} distinct rudder commands",
        distinct.len()
    );

    // Control: a replay that holds each message back until the step after the one that
    // needs it (publishing at step k only what is older than step k-1) changes them.
    let late = dir.path().join("late.mcap");
    replay_into_boat(&original, &late, &setup, 2 * 20_000_000);
    let c = read_file(&late).unwrap();
    assert!(
        payloads(&a, "rudder/cmd") != payloads(&c, "rudder/cmd"),
        "late replay reproduced the commands"
    );
}

#[test]
fn damaged_files_get_a_clear_report_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("good.mcap");
    sail_recorded(&setup(40.0, 1), 1, 10.0, &path).expect("run");
    let bytes = std::fs::read(&path).unwrap();
    let total = read_file(&path).unwrap().messages.len();
    let spec = mcap_spec::read(&bytes).unwrap();
    assert!(spec.chunks.len() >= 5);
    let (ok, text) = log_check(&path, None);
    assert!(ok, "{text}");
    assert!(
        text.contains("complete MCAP") && text.contains("env/pose"),
        "{text}"
    );

    // A damaged file: `log check` fails naming it and the damage; --recover writes a
    // clean file of what could be read and says how much.
    let damaged = |name: &str, data: &[u8], damage: &str| {
        let p = dir.path().join(format!("{name}.mcap"));
        std::fs::write(&p, data).unwrap();
        let (ok, text) = log_check(&p, None);
        assert!(!ok);
        assert!(
            text.contains(&format!("{name}.mcap")) && text.contains(damage),
            "{text}"
        );
        let out = dir.path().join(format!("{name}-fixed.mcap"));
        let (ok, text) = log_check(&p, Some(&out));
        assert!(ok, "{text}");
        let fixed = read_file(&out).unwrap();
        assert!(fixed.complete);
        let n = fixed.messages.len();
        assert!(
            text.contains(&format!("recovered {n} messages up to")),
            "{text}"
        );
        n
    };
    // Truncated in the middle of the third chunk: the first two are kept.
    let (off, len) = spec.chunks[2];
    let n = damaged(
        "cut",
        &bytes[..off + len / 2],
        "damaged after 2 whole chunks",
    );
    assert_eq!(n, spec.chunk_messages[..2].iter().sum::<usize>());
    // One byte flipped inside the compressed data of the second chunk: that chunk is
    // skipped, the chunks around it are kept.
    let (off, len) = spec.chunks[1];
    let mut bad = bytes.clone();
    bad[off + len - 40] ^= 0x5a;
    let n = damaged("flipped", &bad, "chunk 2 skipped");
    assert_eq!(total - n, spec.chunk_messages[1]);

    // Not MCAP at all, and empty.
    let junk = dir.path().join("junk.mcap");
    std::fs::write(&junk, b"this is not a recording").unwrap();
    let (ok, text) = log_check(&junk, None);
    assert!(
        !ok && text.contains("junk.mcap") && text.contains("not an MCAP recording"),
        "{text}"
    );
    let empty = dir.path().join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let (ok, text) = log_check(&empty, None);
    assert!(!ok && text.contains("empty.mcap"), "{text}");
    let (ok, text) = log_check(&dir.path().join("missing.mcap"), None);
    assert!(!ok && text.contains("missing.mcap"), "{text}");
}

/// Issue 17: one flipped bit in a chunk of a one-loop recording (bit 4 of byte 527 956)
/// made `log check`, `--recover`, `log export` and `replay` abort with "memory allocation of
/// 3211689073470743162 bytes failed" (exit 134). Each now fails cleanly (exit 1, the file
/// named) or reads what is whole, for that flip and damage elsewhere in the file.
#[test]
fn every_reader_of_the_command_fails_cleanly_on_damage() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.mcap");
    // `sailbench sail --theta 40 --loops 1 --record a.mcap` (900 s is the default limit).
    sail_recording("900", &path);
    let bytes = std::fs::read(&path).unwrap();
    let spec = mcap_spec::read(&bytes).unwrap();
    let n = bytes.len();
    let flip = |at: usize, bit: u8| {
        let mut b = bytes.clone();
        b[at] ^= 1 << bit;
        b
    };
    let (second, _) = spec.chunks[1];
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("issue", flip(527_956, 4)),
        ("chunk-length", flip(second + 6, 2)),
        ("chunk-data", flip(second + 200, 0)),
        ("summary", flip(n - 300, 5)),
        ("footer", flip(n - 14, 1)),
        ("magic", flip(n - 1, 7)),
        ("cut", bytes[..n * 2 / 3].to_vec()),
    ];
    let code = |args: &[&str]| {
        let out = run(&s(args), Duration::from_secs(60));
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(
            !err.contains("panicked") && !err.contains("memory allocation"),
            "{args:?}: {err}"
        );
        (out.status.code(), err)
    };
    for (name, data) in cases {
        let file = dir.path().join(format!("{name}.mcap"));
        std::fs::write(&file, data).unwrap();
        let f = file.to_str().unwrap();
        let (c, err) = code(&["log", "check", f]);
        assert_eq!(c, Some(1), "{name}: {err}");
        assert!(err.contains(f) && err.contains("damaged"), "{name}: {err}");
        let fixed = dir.path().join(format!("{name}-fixed.mcap"));
        let (c, err) = code(&["log", "check", f, "--recover", fixed.to_str().unwrap()]);
        assert_eq!(c, Some(0), "{name}: {err}");
        let rec = read_file(&fixed).unwrap();
        assert!(rec.complete && !rec.messages.is_empty(), "{name}");
        let csv = dir.path().join(format!("{name}.csv"));
        let (c, err) = code(&[
            "log",
            "export",
            f,
            "--topic",
            "rudder/cmd",
            "--out",
            csv.to_str().unwrap(),
        ]);
        assert_eq!(c, Some(0), "{name}: {err}");
        assert!(err.contains(f) && err.contains("damaged"), "{name}: {err}");
        // Refused before any bus is opened.
        let (c, err) = code(&["replay", f, "--backend", "iceoryx2"]);
        assert_eq!(c, Some(1), "{name}: {err}");
        assert!(err.contains(f) && err.contains("damaged"), "{name}: {err}");
    }
}

#[test]
fn export_writes_one_csv_row_per_message() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    sail_recorded(&setup(40.0, 1), 1, 5.0, &path).expect("run");
    let csv = dir.path().join("rudder.csv");
    let export = |topic: &str, out: &[&str]| {
        let mut args = vec!["log", "export", path.to_str().unwrap(), "--topic", topic];
        args.extend(out);
        sb(&args)
    };
    let (ok, text) = export("rudder/cmd", &["--out", csv.to_str().unwrap()]);
    assert!(ok, "{text}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("log_time_ns,header.seq,header.source,header.time_ns,left_deg,right_deg")
    );
    let rec = read_file(&path).unwrap();
    let msgs: Vec<_> = rec.topic_messages("rudder/cmd").collect();
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), msgs.len());
    for (row, m) in rows.iter().zip(&msgs) {
        let v = json_of(&rec, m);
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells[0], m.log_time.to_string());
        assert_eq!(
            cells[4].parse::<f32>().unwrap(),
            v["left_deg"].as_f64().unwrap() as f32
        );
    }
    let (ok, err) = export("no/such", &[]);
    assert!(
        !ok && err.contains("no/such") && err.contains("rudder/cmd"),
        "{err}"
    );
}

#[test]
fn every_topic_runs_at_the_rate_the_schema_documents() {
    // docs/wire-format.md is generated from the schema's rates: a run with the shipped
    // parameter files must publish each periodic topic at that rate.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rates.mcap");
    sail_recording("40", &path);
    let rec = read_file(&path).unwrap();
    let (first, last) = rec.span_ns().unwrap();
    let span_s = (last - first) as f64 * 1e-9;
    assert!(span_s > 30.0, "{span_s}");
    let counts = rec.counts();
    for t in TOPICS
        .iter()
        .filter(|t| t.rate_hz > 0.0 && !t.name.starts_with("sys/"))
    {
        let n = counts.get(t.name).copied().unwrap_or(0);
        let measured = n as f64 / span_s;
        // The cameras drop a frame now and then (detection); the rest keep their period.
        let tolerance = if t.name == "star/fix" { 0.1 } else { 0.02 };
        let nominal = f64::from(t.rate_hz);
        assert!(
            (measured - nominal).abs() <= tolerance * nominal,
            "{}: {measured:.2} Hz recorded ({n} in {span_s:.1} s), the schema says {nominal} Hz",
            t.name
        );
    }
}
