//! Damaged recordings: every flipped bit and every cut of a recorded file reads without a
//! panic or an abort, as a clean error or damage report, and what is read is true.
//!
//! An abort (a failed allocation) cannot be caught in-process; what guards against it is
//! that the reader never allocates from a length the file declares. A run of these tests
//! that ends with "memory allocation of ... failed" is that guard failing.

use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use proptest::prelude::*;
use sailbench_bus::{Bus, Node, Service, StepCtx};
use sailbench_bus_schema::{
    CompassHeading, MotorCommand, RudderCommand, COMPASS, MOTOR_CMD, RUDDER_CMD,
};
use sailbench_recorder::{read_recording, RecorderOptions, RecorderService, Recording};

const DT_NS: u64 = 20_000_000;

/// A recording of 120 steps of three topics (360 messages) made by the recorder service,
/// a chunk every 0.2 s of sim time: about a dozen chunks.
fn recorded() -> (Vec<u8>, Recording) {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "sailbench-damage-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("small.mcap");
    let bus = Bus::in_process();
    let node = Node::new(&bus, "boat").unwrap();
    let mut compass = node.publisher(COMPASS).unwrap();
    let mut rudder = node.publisher(RUDDER_CMD).unwrap();
    let mut motor = node.publisher(MOTOR_CMD).unwrap();
    let rnode = Node::new(&bus, "recorder").unwrap();
    let opts = RecorderOptions {
        flush_every_ns: 200_000_000,
        topics: Some(vec![COMPASS.index, RUDDER_CMD.index, MOTOR_CMD.index]),
        ..RecorderOptions::default()
    };
    let mut rec = RecorderService::create(&rnode, &path, opts).unwrap();
    for step in 0..120u64 {
        let ctx = StepCtx {
            step,
            now_ns: step * DT_NS,
            dt_ns: DT_NS,
        };
        let x = step as f32;
        let t = ctx.now_ns;
        compass
            .publish(
                t,
                CompassHeading {
                    heading_deg: x * 0.5,
                    ..Default::default()
                },
            )
            .unwrap();
        rudder
            .publish(
                t,
                RudderCommand {
                    left_deg: x * 0.1,
                    right_deg: -x * 0.1,
                    ..Default::default()
                },
            )
            .unwrap();
        motor
            .publish(
                t,
                MotorCommand {
                    left_duty: 0.2,
                    right_duty: x / 120.0,
                    ..Default::default()
                },
            )
            .unwrap();
        rec.step(&ctx).unwrap();
    }
    rec.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let good = read_recording(&bytes, &path).unwrap();
    assert!(good.complete, "{:?}", good.damage);
    assert_eq!(good.messages.len(), 360);
    assert!(good.chunks >= 10, "{} chunks", good.chunks);
    (bytes, good)
}

fn name() -> PathBuf {
    PathBuf::from("damaged.mcap")
}

/// How one damaged file read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Outcome {
    /// The reader panicked.
    Panic,
    /// Refused as a whole (not MCAP).
    Refused,
    /// Damage reported; what was read is a true part of the file.
    PartialRead,
    /// Damage reported, but something read is not in the original.
    WrongPartialRead,
    /// Read as whole and undamaged, and it is not.
    Undetected,
}

/// Messages of `part` appear in `whole` in the same order.
fn subsequence(part: &Recording, whole: &Recording) -> bool {
    let mut it = whole.messages.iter();
    part.messages.iter().all(|m| it.any(|w| w == m))
}

/// Every entry of `part` is in `whole`.
fn within<K: Ord, V: PartialEq>(part: &BTreeMap<K, V>, whole: &BTreeMap<K, V>) -> bool {
    part.iter().all(|(k, v)| whole.get(k) == Some(v))
}

/// Messages in order and channels as recorded: what CRCs vouch for.
fn checked_part(part: &Recording, whole: &Recording) -> bool {
    subsequence(part, whole) && within(&part.channels, &whole.channels)
}

/// What was read is a true part of the original: messages in order, channels and metadata
/// as recorded.
fn true_part(part: &Recording, whole: &Recording) -> bool {
    checked_part(part, whole) && within(&part.metadata, &whole.metadata)
}

fn classify(bytes: &[u8], whole: &Recording) -> (Outcome, Option<Recording>) {
    let path = name();
    let r = catch_unwind(AssertUnwindSafe(|| read_recording(bytes, &path)));
    match r {
        Err(_) => (Outcome::Panic, None),
        Ok(Err(e)) => {
            assert!(e.to_string().contains("damaged.mcap"), "{e}");
            (Outcome::Refused, None)
        }
        Ok(Ok(rec)) => {
            let outcome = if rec.damage.is_none() {
                assert!(rec.complete);
                Outcome::Undetected
            } else if true_part(&rec, whole) {
                assert!(!rec.complete);
                Outcome::PartialRead
            } else {
                Outcome::WrongPartialRead
            };
            (outcome, Some(rec))
        }
    }
}

fn tally(outcomes: &[Outcome]) -> BTreeMap<Outcome, usize> {
    let mut t = BTreeMap::new();
    for o in outcomes {
        *t.entry(*o).or_default() += 1;
    }
    t
}

/// Messages in the chunks that lie wholly before `cut`, from the independent framing of
/// the good file: (chunk record offset, end, messages) per chunk.
fn chunk_spans(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 9 <= bytes.len() {
        let op = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        if op == 0x06 {
            out.push((at, at + 9 + len));
        }
        if op == 0x0f {
            break;
        }
        at += 9 + len;
    }
    out
}

/// The kind of a damage report: its first words, without numbers.
fn kind(reason: &str) -> String {
    let mut words = Vec::new();
    for w in reason.split_whitespace() {
        if w.contains(|c: char| c.is_ascii_digit()) {
            continue;
        }
        words.push(w.trim_end_matches([':', ',', ';']));
        if words.len() == 4 || w.ends_with([':', ',', ';']) {
            break;
        }
    }
    words.join(" ")
}

#[test]
fn every_flipped_bit_is_found_and_nothing_read_is_false() {
    let (bytes, whole) = recorded();
    let mut outcomes = Vec::new();
    let mut examples: BTreeMap<Outcome, String> = BTreeMap::new();
    let mut kinds: BTreeMap<String, usize> = BTreeMap::new();
    let mut lossless = 0;
    // Two bits of every byte, a different pair from byte to byte: some 35 000 reads of an
    // 18 KB file, each over the whole file.
    for pos in 0..bytes.len() {
        for bit in [pos % 8, (pos + 3) % 8] {
            let mut bad = bytes.clone();
            bad[pos] ^= 1 << bit;
            let (o, rec) = classify(&bad, &whole);
            let reason = rec
                .as_ref()
                .and_then(|r| r.damage.as_ref())
                .map(|d| d.reason.clone());
            examples
                .entry(o)
                .or_insert_with(|| format!("byte {pos} bit {bit}: {reason:?}"));
            if let Some(r) = &reason {
                *kinds.entry(kind(r)).or_default() += 1;
            }
            if rec.is_some_and(|r| r.messages == whole.messages) {
                lossless += 1;
            }
            outcomes.push(o);
        }
    }
    let t = tally(&outcomes);
    println!(
        "{} bytes, {} single-bit flips: {t:?}, {lossless} of them with every message read; \
         damage reported: {kinds:#?}; examples: {examples:#?}",
        bytes.len(),
        outcomes.len()
    );
    assert_eq!(t.get(&Outcome::Panic), None, "{examples:#?}");
    assert_eq!(t.get(&Outcome::WrongPartialRead), None, "{examples:#?}");
    // Every byte of a recording is under a CRC or the magic: no flip goes unnoticed.
    assert_eq!(t.get(&Outcome::Undetected), None, "{examples:#?}");
    // Only a flip in the leading magic makes the file unreadable as a whole.
    assert_eq!(t.get(&Outcome::Refused), Some(&16), "{examples:#?}");
}

#[test]
fn a_flip_in_one_chunk_loses_that_chunk_only() {
    let (bytes, whole) = recorded();
    let spans = chunk_spans(&bytes);
    assert_eq!(spans.len(), whole.chunks);
    // The opcode, the length, the header fields and the data of a chunk in the middle.
    let (start, end) = spans[spans.len() / 2];
    let mut lost_most = 0;
    for pos in start..end {
        for bit in [0, 3, 6] {
            let mut bad = bytes.clone();
            bad[pos] ^= 1 << bit;
            let (o, rec) = classify(&bad, &whole);
            assert_eq!(o, Outcome::PartialRead, "byte {pos} bit {bit}");
            let rec = rec.unwrap();
            assert!(
                rec.chunks + 1 >= whole.chunks,
                "byte {pos} bit {bit}: {:?}",
                rec.damage
            );
            lost_most = lost_most.max(whole.messages.len() - rec.messages.len());
        }
    }
    // One chunk is 10 steps of 3 topics.
    assert!(lost_most <= 30, "{lost_most} messages lost");
}

#[test]
fn every_cut_reads_its_whole_chunks() {
    let (bytes, whole) = recorded();
    let spans = chunk_spans(&bytes);
    let mut outcomes = Vec::new();
    for cut in 0..bytes.len() {
        let (o, rec) = classify(&bytes[..cut], &whole);
        outcomes.push(o);
        match o {
            Outcome::Refused => assert!(cut < 8, "cut at {cut}"),
            Outcome::PartialRead => {
                let rec = rec.unwrap();
                // Every chunk that ends before the cut is read.
                let whole_chunks = spans.iter().filter(|s| s.1 <= cut).count();
                assert_eq!(rec.chunks, whole_chunks, "cut at {cut}");
            }
            _ => panic!("cut at {cut}: {o:?}"),
        }
    }
    println!("{} cuts: {:?}", bytes.len(), tally(&outcomes));
}

#[test]
fn damage_after_the_data_is_reported_not_complete() {
    let (bytes, whole) = recorded();
    let n = bytes.len();
    let check = |what: &str, bad: &[u8], want: &str| {
        let (o, rec) = classify(bad, &whole);
        assert_eq!(o, Outcome::PartialRead, "{what}");
        let rec = rec.unwrap();
        let reason = rec.damage.unwrap().reason;
        assert!(reason.contains(want), "{what}: {reason}");
        // Every message is still there: the damage is after the data.
        assert_eq!(rec.messages, whole.messages, "{what}");
    };
    let mut bad = bytes.clone();
    bad[n - 3] ^= 0x10;
    check("closing magic", &bad, "closing magic");
    check("closing magic cut", &bytes[..n - 4], "closing magic");
    let mut longer = bytes.clone();
    longer.extend_from_slice(b"junk");
    check("bytes after the magic", &longer, "after the closing magic");
    // The footer: 9 + 20 bytes before the magic; its CRC field, then its summary start.
    let footer = n - 8 - 29;
    let mut bad = bytes.clone();
    bad[footer + 9 + 16] ^= 0x01;
    check("footer CRC", &bad, "summary's CRC");
    let mut bad = bytes.clone();
    bad[footer + 9] ^= 0x04;
    check("footer summary start", &bad, "summary");
    // A byte in the middle of the summary (the schemas and channels repeated).
    let data_end = bytes
        .windows(13)
        .rposition(|w| w[0] == 0x0f && w[1..9] == 4u64.to_le_bytes())
        .unwrap();
    let mut bad = bytes.clone();
    bad[(data_end + 13 + footer) / 2] ^= 0x20;
    check("summary", &bad, "summary");
}

#[test]
fn the_first_chunk_lost_the_summary_still_names_the_channels() {
    let (bytes, whole) = recorded();
    let spans = chunk_spans(&bytes);
    // The first chunk holds the schemas and channels, no messages.
    let (start, end) = spans[0];
    let mut bad = bytes.clone();
    bad[(start + end) / 2] ^= 0x01;
    let (o, rec) = classify(&bad, &whole);
    assert_eq!(o, Outcome::PartialRead);
    let rec = rec.unwrap();
    assert_eq!(rec.channels, whole.channels);
    assert_eq!(rec.messages, whole.messages);
    assert!(rec.damage.unwrap().reason.contains("chunk 1 skipped"));
}

/// The case the property test below found (on a random seed): one byte set to 5, then a
/// cut. The byte is the opcode of a message index after a chunk, which then reads as a
/// message outside the chunks; the cut leaves no data-end record, so no CRC vouches for
/// it, and it must not be read (issue 17).
#[test]
fn one_byte_set_to_five_then_a_cut_reads_nothing_false() {
    let (bytes, whole) = shared();
    // proptest's `Index::index`: a fixed-point fraction of the length.
    let at = |raw: u64, len: usize| ((len as u128 * raw as u128) >> 64) as usize;
    let mut bad = bytes.clone();
    let i = at(8_356_579_868_313_304_223, bad.len());
    bad[i] = 5;
    let cut = bytes.len() / 2 + at(146_862_393_948_573_466, bytes.len() / 2 + 1);
    bad.truncate(cut);
    let (o, rec) = classify(&bad, whole);
    assert_ne!(o, Outcome::Panic);
    if let Some(rec) = rec {
        assert!(checked_part(&rec, whole), "{:?}", rec.damage);
    }
}

/// The same damage to a whole file, with a chunk damaged before it: the data section's CRC
/// cannot tell the two apart, so the misread message is not read either.
#[test]
fn a_message_index_read_as_a_message_is_not_read_beside_a_bad_chunk() {
    let (bytes, whole) = shared();
    let spans = chunk_spans(bytes);
    let mut bad = bytes.clone();
    let (start, end) = spans[3];
    bad[(start + end) / 2] ^= 0x01;
    let index_at = spans[5].1;
    assert_eq!(bad[index_at], 0x07, "a message index after the chunk");
    bad[index_at] = 0x05;
    let (o, rec) = classify(&bad, whole);
    assert_eq!(o, Outcome::PartialRead);
    let rec = rec.unwrap();
    assert!(checked_part(&rec, whole), "{:?}", rec.damage);
    assert!(rec.damage.unwrap().reason.contains("chunk 4 skipped"));
    assert_eq!(rec.chunks + 1, whole.chunks);
}

proptest! {
    // A fixed seed: the same 256 cases on every run, so a failure is reproducible and a
    // passing run says the same as the last one; no regression file is written.
    #![proptest_config(ProptestConfig {
        cases: 256,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5a11_be4c),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Several bytes overwritten at once, then a cut: never a panic, never a false message
    /// or channel. (Metadata has no CRC of its own: with damage in several places, the
    /// data section's CRC cannot tell whether it is among them.)
    #[test]
    fn random_damage_never_reads_false(
        hits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        cut in any::<prop::sample::Index>(),
    ) {
        let (bytes, whole) = shared();
        let mut bad = bytes.clone();
        for (i, v) in &hits {
            let i = i.index(bad.len());
            bad[i] = *v;
        }
        let cut = bytes.len() / 2 + cut.index(bytes.len() / 2 + 1);
        bad.truncate(cut);
        let (o, rec) = classify(&bad, whole);
        prop_assert!(o != Outcome::Panic, "{:?}", o);
        if let Some(rec) = rec {
            prop_assert!(checked_part(&rec, whole), "{:?}", rec.damage);
        }
    }
}

/// One recording for every proptest case.
fn shared() -> &'static (Vec<u8>, Recording) {
    static FILE: std::sync::OnceLock<(Vec<u8>, Recording)> = std::sync::OnceLock::new();
    FILE.get_or_init(recorded)
}
