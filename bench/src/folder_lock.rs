//! One writer per output folder: `train`, `eval` and `collect` hold a lock on the folder they
//! write while they run.
//!
//! Where it sits in the data flow: each of them takes a [`FolderLock`] on its output folder
//! right after creating it, before reading what a resumed run left there. A second run on the
//! same folder is refused at once, instead of writing the same trials or steps twice beside
//! the first. The lock is the operating system's advisory file lock on `.sinkbench.lock`
//! ([`std::fs::File::try_lock`]): it goes with the process, so a killed run leaves no stale
//! lock, and the file (empty) stays.

use std::fs::{File, OpenOptions, TryLockError};
use std::path::Path;

use anyhow::{bail, Context, Result};

/// The lock file's name, inside the folder.
pub const LOCK_FILE: &str = ".sinkbench.lock";

/// A held lock on a folder; dropping it releases the lock.
#[derive(Debug)]
pub struct FolderLock {
    _file: File,
}

impl FolderLock {
    /// Locks `dir` (which must exist) for `what` (the command, for the message), or fails
    /// naming the folder when another run holds it.
    pub fn acquire(dir: &Path, what: &str) -> Result<Self> {
        let path = dir.join(LOCK_FILE);
        let file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .with_context(|| format!("opening {}", path.display()))?;
        match file.try_lock() {
            Ok(()) => Ok(FolderLock { _file: file }),
            Err(TryLockError::WouldBlock) => bail!(
                "{} is in use: another `sinkbench {what}` is writing there\nhint: wait for it to finish (a rerun then resumes), or choose another --out",
                dir.display()
            ),
            Err(TryLockError::Error(e)) => {
                Err(e).with_context(|| format!("locking {}", path.display()))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_holder_is_refused_until_the_first_lets_go() {
        let dir = std::env::temp_dir().join(format!("sinkbench-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let first = FolderLock::acquire(&dir, "train").unwrap();
        let e = FolderLock::acquire(&dir, "train").unwrap_err().to_string();
        assert!(e.contains("in use") && e.contains("hint"), "{e}");
        drop(first);
        FolderLock::acquire(&dir, "train").expect("free again");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
