use crate::topic::TOPICS;
use crate::CODE_TABLES;

/// FNV-1a, 64 bit, usable in `const` context. Written here rather than taken from a crate
/// because the fingerprint must be computed at compile time from `const` tables.
pub const fn fnv1a64(seed: u64, bytes: &[u8]) -> u64 {
    let mut h = seed;
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
        i += 1;
    }
    h
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

const fn compute() -> u64 {
    let mut h = fnv1a64(FNV_OFFSET, b"sailbench-schema-v1");
    let mut t = 0;
    while t < TOPICS.len() {
        let topic = &TOPICS[t];
        h = fnv1a64(h, topic.name.as_bytes());
        h = fnv1a64(h, b"|");
        h = fnv1a64(h, topic.type_name.as_bytes());
        let mut f = 0;
        while f < topic.fields.len() {
            h = fnv1a64(h, b"|");
            h = fnv1a64(h, topic.fields[f].name.as_bytes());
            h = fnv1a64(h, b":");
            h = fnv1a64(h, topic.fields[f].ty.as_bytes());
            f += 1;
        }
        h = fnv1a64(h, b";");
        t += 1;
    }
    let mut c = 0;
    while c < CODE_TABLES.len() {
        h = fnv1a64(h, CODE_TABLES[c].0.as_bytes());
        let mut v = 0;
        while v < CODE_TABLES[c].1.len() {
            h = fnv1a64(h, CODE_TABLES[c].1[v].0.as_bytes());
            h = fnv1a64(h, &[CODE_TABLES[c].1[v].1]);
            v += 1;
        }
        c += 1;
    }
    h
}

/// Hash over every topic name, message type and field of this schema.
pub const SCHEMA_FINGERPRINT: u64 = compute();
