//! An exclusive lock on a campaign directory: `campaign` (and its resume), `campaign merge`
//! and `optimize` take it before they write, so two processes never sail or merge into one
//! directory at once (a Slurm requeue beside the task it replaces, two overlapping pods).
//!
//! The lock is a `flock` on `campaign.lock` in the directory, held as long as the
//! [`DirLock`] lives. The kernel drops it when its process ends, however it ends, so a
//! killed or crashed holder never blocks the next campaign; the file stays and is reused.
//! The holder writes its pid, host and command line into the file, which a refused process
//! prints.

use std::io::{Read as _, Seek as _, Write as _};
use std::path::{Path, PathBuf};

/// The lock file of a campaign directory.
pub const LOCK_FILE: &str = "campaign.lock";

/// The most of a holder's description that is read back, bytes.
const MAX_HOLDER_BYTES: u64 = 4096;

/// Why a directory could not be locked.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds the lock.
    #[error(
        "{dir}: the campaign directory is in use by another process ({holder}); wait until it \
         ends or use another directory (its lock, {file}, goes when that process ends)"
    )]
    Held {
        /// The directory.
        dir: PathBuf,
        /// Its lock file.
        file: PathBuf,
        /// What the holder wrote into it: pid, host and command.
        holder: String,
    },
    /// The lock file could not be opened, locked or written.
    #[error("{file}: cannot lock the campaign directory: {message}")]
    Io {
        /// The lock file.
        file: PathBuf,
        /// The cause.
        message: String,
    },
}

/// The exclusive lock on a campaign directory, held until dropped.
#[derive(Debug)]
pub struct DirLock {
    _file: std::fs::File,
    path: PathBuf,
}

impl DirLock {
    /// Takes the lock on `dir` (which must exist) without waiting: [`LockError::Held`]
    /// naming the holder when another process has it.
    pub fn take(dir: &Path) -> Result<Self, LockError> {
        let path = dir.join(LOCK_FILE);
        let io = |message: String| LockError::Io {
            file: path.clone(),
            message,
        };
        if let Ok(m) = std::fs::metadata(&path) {
            if !m.is_file() {
                return Err(io("expected a regular file".into()));
            }
        }
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| io(e.to_string()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = (&file).take(MAX_HOLDER_BYTES).read_to_string(&mut text);
                let holder = text.trim();
                return Err(LockError::Held {
                    dir: dir.to_path_buf(),
                    file: path.clone(),
                    holder: if holder.is_empty() {
                        "it has not written its name yet".into()
                    } else {
                        holder.to_string()
                    },
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(e.to_string())),
        }
        let me = holder();
        file.set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| file.write_all(me.as_bytes()))
            .map_err(|e| io(e.to_string()))?;
        Ok(Self { _file: file, path })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// This process as a refused one sees it: `pid 4242 on host pc1: sailbench campaign ...`.
fn holder() -> String {
    let host = sailbench_params::read_text_up_to(Path::new("/proc/sys/kernel/hostname"), 256)
        .map(|h| h.trim().to_string())
        .unwrap_or_default();
    let host = if host.is_empty() { "?".into() } else { host };
    let cmd: Vec<String> = std::env::args().collect();
    format!(
        "pid {} on host {host}: {}\n",
        std::process::id(),
        cmd.join(" ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_holder_is_refused_by_name_and_the_lock_goes_with_the_first() {
        let tmp = tempfile::tempdir().unwrap();
        let first = DirLock::take(tmp.path()).expect("the first takes it");
        // A lock is per open file: a second open, even in this process, is another holder.
        let e = DirLock::take(tmp.path()).expect_err("held").to_string();
        let me = format!("pid {} on host ", std::process::id());
        assert!(
            e.contains(&tmp.path().display().to_string())
                && e.contains("in use by another process")
                && e.contains(&me),
            "{e}"
        );
        assert_eq!(first.path(), tmp.path().join(LOCK_FILE));
        drop(first);
        let again = DirLock::take(tmp.path()).expect("free once the first is gone");
        let text = std::fs::read_to_string(again.path()).unwrap();
        assert_eq!(text.lines().count(), 1, "{text}");
        assert!(text.starts_with(&me), "{text}");
    }

    #[test]
    fn a_lock_file_that_is_no_regular_file_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        std::fs::create_dir(tmp.path().join(LOCK_FILE)).unwrap();
        let e = DirLock::take(tmp.path())
            .expect_err("a directory")
            .to_string();
        assert!(
            e.contains("campaign.lock") && e.contains("regular file"),
            "{e}"
        );
    }
}
