//! Shared-memory files that a killed process left half made, removed before iceoryx2 trips
//! on them.
//!
//! iceoryx2 0.10 makes a shared-memory segment in three moves: `shm_open` (the file, size
//! 0, write-only), `ftruncate` to its size, then the initialisation that makes it readable.
//! A process killed between the first two leaves a file of size 0. Opening it, as iceoryx2
//! does when it connects to a port or cleans up after a dead node, maps it, fails with
//! `MappingSizeIsZero` and tries again, with no timeout on that path
//! (`iceoryx2-cal`, `dynamic_storage/posix_shared_memory.rs`, `open_impl`): for a process
//! that can open a write-only file, that is root, forever. A runner whose child was killed
//! at start-up then hung in the drop of its own node (seen in the crash test, about 1 run in
//! 20 as root). A file still unfinished after a process had [`SETTLE`] to size it belongs to
//! a process that will never finish it; iceoryx2 removes such a segment itself when its
//! size is set (it opens it, finds no version and removes it), so removing it here is what
//! it would do.

use std::path::Path;
use std::time::{Duration, SystemTime};

/// How long a process may take from making a segment's file to setting its size: far
/// longer than the microseconds between the two calls, even on a loaded machine.
pub const SETTLE: Duration = Duration::from_secs(1);

/// Where POSIX shared memory lives on Linux.
const SHM_DIR: &str = "/dev/shm";

/// Removes every size-0 shared-memory file of iceoryx2 prefix `prefix` that is still
/// size 0 once it is [`SETTLE`] old (waiting at most that long for a young one); returns
/// how many it removed. Best effort: a file that cannot be read or removed is left alone.
pub fn remove_unfinished_segments(prefix: &str) -> usize {
    if cfg!(target_os = "linux") {
        remove_in(Path::new(SHM_DIR), prefix, SETTLE)
    } else {
        0
    }
}

/// [`remove_unfinished_segments`] in directory `dir`, with `settle` for [`SETTLE`].
pub(crate) fn remove_in(dir: &Path, prefix: &str, settle: Duration) -> usize {
    let unfinished = || -> Vec<(std::path::PathBuf, Duration)> {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return Vec::new();
        };
        entries
            .flatten()
            .filter(|e| {
                e.file_name()
                    .to_str()
                    .is_some_and(|n| n.starts_with(prefix))
            })
            .filter_map(|e| {
                let meta = e.metadata().ok()?;
                (meta.is_file() && meta.len() == 0).then(|| {
                    let age = meta
                        .modified()
                        .ok()
                        .and_then(|m| SystemTime::now().duration_since(m).ok())
                        .unwrap_or(Duration::ZERO);
                    (e.path(), age)
                })
            })
            .collect()
    };
    let mut found = unfinished();
    if found.is_empty() {
        return 0;
    }
    if let Some(youngest) = found.iter().map(|(_, age)| *age).min() {
        if youngest < settle {
            // A little over, so that the youngest is `settle` old by its own time stamp.
            std::thread::sleep(settle - youngest + Duration::from_millis(10));
            // Looked at again: a file its live maker has sized since is left alone.
            found = unfinished();
        }
    }
    let mut removed = 0;
    for (path, age) in found {
        if age >= settle && std::fs::remove_file(&path).is_ok() {
            tracing::warn!(file = %path.display(), "removed a shared-memory file a dead process left unfinished");
            removed += 1;
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs::{File, FileTimes};

    fn file(dir: &Path, name: &str, bytes: &[u8], age: Duration) -> std::path::PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, bytes).expect("write");
        let when = SystemTime::now() - age;
        File::options()
            .write(true)
            .open(&p)
            .and_then(|f| f.set_times(FileTimes::new().set_modified(when)))
            .expect("set the time");
        p
    }

    #[test]
    fn only_old_empty_files_of_the_prefix_are_removed() {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = dir.path();
        let old = Duration::from_secs(60);
        let dead = file(d, "tx_a.connection", b"", old);
        let sized = file(d, "tx_b.dynamic", b"segment", old);
        let other = file(d, "ty_c.connection", b"", old);
        assert_eq!(remove_in(d, "tx_", Duration::from_millis(50)), 1);
        assert!(!dead.exists());
        assert!(sized.exists(), "a sized segment is iceoryx2's to handle");
        assert!(other.exists(), "another prefix is another bench's");
        assert_eq!(remove_in(d, "tx_", Duration::from_millis(50)), 0);
    }

    #[test]
    fn a_young_empty_file_is_waited_for_and_kept_if_it_gets_its_size() {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = dir.path();
        let young = file(d, "tx_young.data", b"", Duration::ZERO);
        let settle = Duration::from_millis(300);
        let sizer = {
            let young = young.clone();
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_millis(50));
                std::fs::write(&young, b"sized").expect("size it");
            })
        };
        assert_eq!(remove_in(d, "tx_", settle), 0);
        sizer.join().expect("sizer");
        assert!(young.exists());

        // One that stays empty is removed once it is `settle` old.
        let stuck = file(d, "tx_stuck.data", b"", Duration::ZERO);
        assert_eq!(remove_in(d, "tx_", settle), 1);
        assert!(!stuck.exists());
    }
}
