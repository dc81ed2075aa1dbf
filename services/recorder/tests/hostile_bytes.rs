//! The MCAP reader on hostile bytes: random files, valid recordings mutated (bit flips,
//! cuts, repeated spans, forged lengths), and forged lengths of 2^32 to 2^64 in every
//! length field of every record. Each read returns (an error or a damage report) without a
//! panic, within a bounded time, and never asks for a block much larger than the file
//! (`tests/support/bounded.rs`). `damage.rs` checks what is read is true; this file checks
//! that reading is safe.

#[path = "../../../tests/support/bounded.rs"]
mod bounded;

#[global_allocator]
static ALLOC: bounded::Largest = bounded::Largest;

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use bounded::{guarded, mutations, Broken, FORGED};
use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};
use proptest::prelude::*;
use sailbench_recorder::read_recording;

/// A small recording written by the `mcap` crate: two channels, 60 messages, chunks of
/// about 1 KB, compressed with `compression`.
fn recording(compression: Option<Compression>) -> Vec<u8> {
    let mut w = WriteOptions::new()
        .compression(compression)
        .compression_threads(0)
        .chunk_size(Some(1024))
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let schema = w
        .add_schema("sailbench/Test", "ros2msg", b"float64 x\n")
        .unwrap();
    let a = w
        .add_channel(schema, "/nav/state", "cdr", &BTreeMap::new())
        .unwrap();
    let b = w
        .add_channel(schema, "/cmd/rudder", "cdr", &BTreeMap::new())
        .unwrap();
    for i in 0..60u64 {
        let h = MessageHeader {
            channel_id: if i % 2 == 0 { a } else { b },
            sequence: i as u32,
            log_time: i * 20_000_000,
            publish_time: i * 20_000_000,
        };
        let mut data = vec![0, 1, 0, 0];
        data.extend((i as f64).to_le_bytes());
        w.write_to_known_channel(&h, &data).unwrap();
    }
    let meta = BTreeMap::from([("rig".to_string(), "emulated".to_string())]);
    w.write_metadata(&mcap::records::Metadata {
        name: "sailbench".into(),
        metadata: meta,
    })
    .unwrap();
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// Reads `bytes` under the guard: Ok(true) when the reader refused the file or reported
/// damage, Ok(false) when it read it as whole and undamaged.
fn read_guarded(bytes: Vec<u8>) -> Result<bool, Broken> {
    let len = bytes.len();
    guarded(len, move || {
        match read_recording(&bytes, Path::new("hostile.mcap")) {
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains("hostile.mcap"),
                    "the error names the file: {msg}"
                );
                true
            }
            Ok(rec) => !rec.complete || rec.damage.is_some(),
        }
    })
}

/// Each valid recording reads whole under the guard: the guard's limit leaves room for a
/// real read.
#[test]
fn the_valid_recordings_read_whole_within_the_guard() {
    for c in [None, Some(Compression::Zstd)] {
        let bytes = recording(c);
        let rec = read_recording(&bytes, Path::new("ok.mcap")).unwrap();
        assert!(rec.complete, "{c:?}: {:?}", rec.damage);
        assert_eq!(rec.messages.len(), 60, "{c:?}");
        assert!(rec.chunks > 2, "{c:?}: several chunks ({})", rec.chunks);
        assert_eq!(read_guarded(bytes), Ok(false), "{c:?}");
    }
}

/// Every forged length (2^32 - 1 to 2^64 - 1) written over every offset of an uncompressed
/// and of a compressed recording: every length field of every record (the frame's body
/// length, a chunk's sizes, a string's or a byte array's length, the records inside an
/// uncompressed chunk, the summary's and footer's offsets) is among them. Each read gives an
/// error or reports the damage; none panics, none asks for more than the guard allows (a
/// request for 2^40 bytes or more aborts the test with "memory allocation ... failed").
#[test]
fn a_forged_length_anywhere_is_an_error_not_an_allocation() {
    for c in [None, Some(Compression::Zstd)] {
        let good = recording(c);
        let len = good.len();
        let outcome = guarded(len, move || {
            let mut missed = Vec::new();
            let mut reads = 0usize;
            for at in 0..good.len() {
                for value in FORGED {
                    let mut bad = good.clone();
                    bounded::Mutation::Forge { at, value }.apply(&mut bad);
                    if bad == good {
                        continue;
                    }
                    reads += 1;
                    let r =
                        std::panic::catch_unwind(|| read_recording(&bad, Path::new("forged.mcap")));
                    match r {
                        Err(_) => panic!("offset {at}, length {value}: the reader panicked"),
                        Ok(Ok(rec)) if rec.complete && rec.damage.is_none() => {
                            missed.push((at, value))
                        }
                        Ok(_) => {}
                    }
                }
            }
            (reads, missed)
        });
        let (reads, missed) = outcome.unwrap_or_else(|b| panic!("{c:?}: {b:?}"));
        println!("{c:?}: {len} bytes, {reads} forged reads");
        assert!(reads > 8 * len / 2, "{c:?}: {reads} reads");
        assert!(missed.is_empty(), "{c:?}: read as whole: {missed:?}");
    }
}

proptest! {
    #![proptest_config(bounded::config(256))]

    /// Random bytes behind the MCAP magic (and, half the time, before the closing one).
    #[test]
    fn random_bytes_never_break_the_reader(
        body in proptest::collection::vec(any::<u8>(), 0..4096),
        close in any::<bool>(),
    ) {
        let mut bytes = mcap::MAGIC.to_vec();
        bytes.extend(&body);
        if close {
            bytes.extend(mcap::MAGIC);
        }
        let r = read_guarded(bytes);
        prop_assert!(r.is_ok(), "{:?}", r);
    }

    /// A valid recording, compressed or not, mutated one to four times: the reader always
    /// returns, and a changed file is never read as whole and undamaged.
    #[test]
    fn a_mutated_recording_never_breaks_the_reader(
        compression in proptest::sample::select(vec![0u8, 1]),
        muts in mutations(),
    ) {
        let c = [None, Some(Compression::Zstd)][compression as usize];
        let good = recording(c);
        let mut bad = good.clone();
        for m in &muts {
            m.apply(&mut bad);
        }
        let r = read_guarded(bad.clone());
        prop_assert!(r.is_ok(), "{:?} after {:?}", r, muts);
        if bad != good {
            prop_assert_eq!(r, Ok(true), "{:?} read as whole", muts);
        }
    }
}

/// The guard itself: a block out of proportion to the input, and a panic, are caught.
#[test]
fn the_guard_catches_a_large_block_and_a_panic() {
    let r = guarded(100, || vec![1u8; 8 << 20].len());
    assert!(
        matches!(r, Err(Broken::Allocated { bytes, .. }) if bytes >= 8 << 20),
        "{r:?}"
    );
    let r = guarded(100, || -> usize { panic!("a reader's bug") });
    assert_eq!(r, Err(Broken::Panic("a reader's bug".into())));
    assert_eq!(guarded(100, || 7), Ok(7));
}
