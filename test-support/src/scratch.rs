//! A test's scratch directory: gone when the test passes, kept when it
//! fails, so a run of the suite leaves nothing behind but the evidence.

use std::path::{Path, PathBuf};

/// A fresh directory under the temp dir, named for the test.
#[derive(Debug)]
pub struct Scratch {
    dir: Option<tempfile::TempDir>,
    path: PathBuf,
}

impl Scratch {
    /// Creates `vrbridge-NAME-XXXXXX` in the temp dir.
    pub fn new(name: &str) -> Scratch {
        let dir = tempfile::Builder::new()
            .prefix(&format!("vrbridge-{name}-"))
            .tempdir()
            .expect("a scratch directory in the temp dir");
        let path = dir.path().to_path_buf();
        Scratch {
            dir: Some(dir),
            path,
        }
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A path inside it.
    pub fn join(&self, name: impl AsRef<Path>) -> PathBuf {
        self.path.join(name)
    }

    /// Writes `text` to `name` inside it and returns the path.
    pub fn write(&self, name: &str, text: impl AsRef<[u8]>) -> PathBuf {
        let path = self.join(name);
        std::fs::write(&path, text).expect("a scratch file");
        path
    }
}

impl std::ops::Deref for Scratch {
    type Target = Path;

    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.path.as_os_str()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let keep = std::thread::panicking() || std::env::var_os("VRBRIDGE_KEEP_SCRATCH").is_some();
        if let (true, Some(dir)) = (keep, self.dir.take()) {
            let kept = dir.keep();
            eprintln!("scratch kept: {}", kept.display());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn removed_when_the_test_passes() {
        let scratch = Scratch::new("scratch-removed");
        let file = scratch.write("a.txt", "x");
        let dir = scratch.path().to_path_buf();
        assert!(file.is_file());
        drop(scratch);
        assert!(!dir.exists());
    }

    #[test]
    fn kept_when_the_test_fails() {
        let (tx, rx) = std::sync::mpsc::channel();
        let failed = std::thread::spawn(move || {
            let scratch = Scratch::new("scratch-kept");
            tx.send(scratch.path().to_path_buf()).unwrap();
            panic!("the test fails");
        })
        .join();
        assert!(failed.is_err());
        let dir = rx.recv().unwrap();
        assert!(dir.is_dir(), "kept for the person reading the failure");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
