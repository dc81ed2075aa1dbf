//! A guard for the readers' property tests: a reader given hostile bytes must return (no
//! panic), return at all (no hang) and allocate in proportion to what it was given (no
//! allocation from a length the input declares).
//!
//! Included by `#[path]` from the property tests of each reader's crate; the including test
//! file must install [`Largest`] as its global allocator:
//!
//! ```ignore
//! #[path = "../../tests/support/bounded.rs"]
//! mod bounded;
//! #[global_allocator]
//! static ALLOC: bounded::Largest = bounded::Largest;
//! ```
#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::mpsc;
use std::time::Duration;

thread_local! {
    /// The largest single allocation (or reallocation) asked for on this thread since
    /// [`reset`]; const-initialised, so reading it never allocates.
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

/// The system allocator, noting on each thread the largest block asked for. A request
/// over [`REFUSE_BYTES`] is refused (a null pointer: Rust's allocation-failure path, an
/// abort naming the size) instead of being tried, so a forged length fails the test
/// loudly rather than swapping the machine.
#[derive(Debug)]
pub struct Largest;

/// No reader's test input needs a block this big.
pub const REFUSE_BYTES: usize = 1 << 32;

fn note(size: usize) {
    let _ = LARGEST.try_with(|l| l.set(l.get().max(size)));
}

// SAFETY: every call is passed straight to `System`, which upholds the contract; the
// bookkeeping touches only a thread-local `Cell` and never allocates.
unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        if layout.size() > REFUSE_BYTES {
            return std::ptr::null_mut();
        }
        // SAFETY: the caller's layout, as `GlobalAlloc::alloc` requires.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        if layout.size() > REFUSE_BYTES {
            return std::ptr::null_mut();
        }
        // SAFETY: as `alloc`.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        if new_size > REFUSE_BYTES {
            return std::ptr::null_mut();
        }
        // SAFETY: `ptr` came from `System` with `layout`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// How long one read of a small input may take before it counts as a hang: far above what
/// any read here needs (milliseconds), so a slow machine never trips it.
pub const HANG: Duration = Duration::from_secs(60);

/// What went wrong with one read.
#[derive(Debug, Clone, PartialEq)]
pub enum Broken {
    /// The reader panicked, with this message.
    Panic(String),
    /// It had not returned after [`HANG`].
    Hang,
    /// It asked for one block of `bytes`, more than `limit` for its input.
    Allocated {
        /// The largest block.
        bytes: usize,
        /// What the input allows.
        limit: usize,
    },
}

/// The most one block may take for an input of `len` bytes: 64 bytes per input byte, and
/// at least 4 MiB (what parsers set aside whatever the input).
pub fn limit_for(len: usize) -> usize {
    len.saturating_mul(64).max(4 << 20)
}

/// Runs `f` (a reader on an input of `len` bytes) on a thread of its own and returns what
/// it returned, or how it broke.
pub fn guarded<R: Send + 'static>(
    len: usize,
    f: impl FnOnce() -> R + Send + 'static,
) -> Result<R, Broken> {
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .name("bounded-read".into())
        .spawn(move || {
            LARGEST.with(|l| l.set(0));
            let r = catch_unwind(AssertUnwindSafe(f));
            let largest = LARGEST.with(|l| l.get());
            let _ = tx.send((r, largest));
        })
        .expect("spawn the reader's thread");
    match rx.recv_timeout(HANG) {
        Err(_) => Err(Broken::Hang),
        Ok((Err(p), _)) => Err(Broken::Panic(
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default(),
        )),
        Ok((Ok(_), bytes)) if bytes > limit_for(len) => Err(Broken::Allocated {
            bytes,
            limit: limit_for(len),
        }),
        Ok((Ok(r), _)) => Ok(r),
    }
}

/// Mutations of a valid input, as the property tests draw them.
#[derive(Debug, Clone)]
pub enum Mutation {
    /// Flip bit `bit` of the byte at `at` (an index into the input, modulo its length).
    Flip { at: usize, bit: u8 },
    /// Keep only the first `at` bytes.
    Truncate { at: usize },
    /// Repeat the `len` bytes from `at` right after them.
    Duplicate { at: usize, len: usize },
    /// Overwrite 8 bytes at `at` with `value`, little-endian (a forged length or count).
    Forge { at: usize, value: u64 },
    /// Set the byte at `at` to `value`.
    Set { at: usize, value: u8 },
}

impl Mutation {
    /// Applies the mutation to `bytes` (indices taken modulo the length; nothing happens to
    /// an empty input).
    pub fn apply(&self, bytes: &mut Vec<u8>) {
        let n = bytes.len();
        if n == 0 {
            return;
        }
        match *self {
            Mutation::Flip { at, bit } => bytes[at % n] ^= 1 << (bit % 8),
            Mutation::Truncate { at } => bytes.truncate(at % n),
            Mutation::Duplicate { at, len } => {
                let at = at % n;
                let end = (at + len).min(n);
                let part = bytes[at..end].to_vec();
                bytes.splice(end..end, part);
            }
            Mutation::Forge { at, value } => {
                let at = at % n;
                for (i, b) in value.to_le_bytes().iter().enumerate() {
                    if let Some(slot) = bytes.get_mut(at + i) {
                        *slot = *b;
                    }
                }
            }
            Mutation::Set { at, value } => bytes[at % n] = value,
        }
    }
}

/// Lengths a forger would write: around the powers of two that overflow a `u32`, an
/// `isize`, a `usize` and an allocator.
pub const FORGED: [u64; 8] = [
    u32::MAX as u64,
    1 << 32,
    1 << 40,
    1 << 60,
    (1 << 63) - 1,
    1 << 63,
    u64::MAX - 8,
    u64::MAX,
];

/// The property tests' configuration: a fixed case count (small enough for a 2-core CI
/// machine) and a fixed seed, so every run tries the same cases and a failure reproduces;
/// no regression file is written. `PROPTEST_CASES` does not change it.
pub fn config(cases: u32) -> proptest::test_runner::Config {
    proptest::test_runner::Config {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5a11_be4c_0035),
        failure_persistence: None,
        ..proptest::test_runner::Config::default()
    }
}

/// One to four mutations of an input: bit flips, cuts, repeated spans, forged lengths and
/// set bytes, anywhere in it.
pub fn mutations() -> impl proptest::strategy::Strategy<Value = Vec<Mutation>> {
    use proptest::prelude::*;
    let one = prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(at, bit)| Mutation::Flip { at, bit }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
        (any::<usize>(), 1usize..512).prop_map(|(at, len)| Mutation::Duplicate { at, len }),
        (any::<usize>(), proptest::sample::select(FORGED.to_vec()))
            .prop_map(|(at, value)| Mutation::Forge { at, value }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, value)| Mutation::Set { at, value }),
    ];
    proptest::collection::vec(one, 1..5)
}

/// Values a careless or hostile operator writes where a text file holds a number: lengths
/// and counts of 2^32 and 2^60, the extremes of the integers and floats, zero, negatives
/// and what TOML and JSON spell as non-finite or not a number at all.
pub const HOSTILE_NUMBERS: [&str; 16] = [
    "0",
    "-1",
    "4294967295",
    "4294967296",
    "1152921504606846976",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551615",
    "1e308",
    "-1e308",
    "1.7e308",
    "5e-324",
    "nan",
    "inf",
    "-inf",
    "\"\"",
];

/// `text` with its `nth` number (modulo how many it holds; a number is a run of digits,
/// with its sign, point and exponent) replaced by `with`.
pub fn replace_number(text: &str, nth: usize, with: &str) -> String {
    let b = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if starts {
            let s = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
            let mut e = i;
            while e < b.len() && (b[e].is_ascii_digit() || b"._eE+-".contains(&b[e])) {
                e += 1;
            }
            spans.push((s, e));
            i = e;
        } else {
            i += 1;
        }
    }
    if spans.is_empty() {
        return text.to_string();
    }
    let (s, e) = spans[nth % spans.len()];
    format!("{}{with}{}", &text[..s], &text[e..])
}

/// Mutations of a text file: byte mutations (the text read back as lossy UTF-8, as a
/// reader would see a damaged file that still decodes), or one of its numbers replaced by a
/// [`HOSTILE_NUMBERS`] value.
pub fn text_mutations() -> impl proptest::strategy::Strategy<Value = TextMutation> {
    use proptest::prelude::*;
    prop_oneof![
        mutations().prop_map(TextMutation::Bytes),
        proptest::collection::vec(
            (
                any::<usize>(),
                proptest::sample::select(HOSTILE_NUMBERS.to_vec())
            ),
            1..4
        )
        .prop_map(TextMutation::Numbers),
    ]
}

/// One drawn change of a text file.
#[derive(Debug, Clone)]
pub enum TextMutation {
    /// Byte mutations.
    Bytes(Vec<Mutation>),
    /// (which number, its replacement), applied in order.
    Numbers(Vec<(usize, &'static str)>),
}

impl TextMutation {
    /// `text` changed.
    pub fn apply(&self, text: &str) -> String {
        match self {
            TextMutation::Bytes(ms) => {
                let mut b = text.as_bytes().to_vec();
                for m in ms {
                    m.apply(&mut b);
                }
                String::from_utf8_lossy(&b).into_owned()
            }
            TextMutation::Numbers(ns) => ns.iter().fold(text.to_string(), |t, (nth, with)| {
                replace_number(&t, *nth, with)
            }),
        }
    }
}
