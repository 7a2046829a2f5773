//! Output that is never half-written: files are written under a temporary name and renamed
//! into place when complete, and a run's files are staged and committed together.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::{Error, Result};

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Marks the process as interrupted (called from the Ctrl-C handler).
pub fn request_interrupt() {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Whether an interrupt has been requested; long loops poll this between units of work.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Checks that `dir` can be used as an output directory before any work starts: it is not a
/// file, and it (or its nearest existing ancestor) is a writable directory.
pub fn check_output_dir(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::invalid(
            "-o",
            dir.display(),
            "must be a directory, not a file",
        ));
    }
    let mut probe = dir.to_path_buf();
    while !probe.exists() {
        match probe.parent() {
            Some(p) if !p.as_os_str().is_empty() => probe = p.to_path_buf(),
            _ => {
                probe = PathBuf::from(".");
                break;
            }
        }
    }
    if !probe.is_dir() {
        return Err(Error::invalid(
            "-o",
            dir.display(),
            format!("{} is not a directory", probe.display()),
        ));
    }
    let test = probe.join(format!(".flexlink-write-test-{}", std::process::id()));
    match fs::File::create(&test) {
        Ok(_) => {
            let _ = fs::remove_file(&test);
            Ok(())
        }
        Err(e) => Err(Error::invalid(
            "-o",
            dir.display(),
            format!("cannot write in {}: {e}", probe.display()),
        )),
    }
}

/// A set of output files written into a hidden staging directory beside the target and moved
/// into the target only by [`commit`](Self::commit). Dropping it without committing removes the
/// staging directory, so a failed or interrupted run leaves earlier results untouched.
#[derive(Debug)]
pub struct Staging {
    target: PathBuf,
    stage: PathBuf,
    files: Vec<String>,
    committed: bool,
}

impl Staging {
    /// Creates the staging directory for `target` (created if needed).
    pub fn new(target: &Path) -> Result<Self> {
        check_output_dir(target)?;
        fs::create_dir_all(target).map_err(|e| Error::io(target, e))?;
        let stage = target.join(format!(".staging-{}", std::process::id()));
        if stage.exists() {
            fs::remove_dir_all(&stage).map_err(|e| Error::io(&stage, e))?;
        }
        fs::create_dir_all(&stage).map_err(|e| Error::io(&stage, e))?;
        Ok(Self {
            target: target.to_path_buf(),
            stage,
            files: Vec::new(),
            committed: false,
        })
    }

    /// The final directory.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Writes a staged file from bytes (flushed and synced).
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<()> {
        let path = self.stage.join(name);
        if let Some(parent) = path.parent() {
            fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
        let mut f = fs::File::create(&path).map_err(|e| Error::io(&path, e))?;
        f.write_all(bytes).map_err(|e| Error::io(&path, e))?;
        f.sync_all().map_err(|e| Error::io(&path, e))?;
        self.files.push(name.to_string());
        Ok(())
    }

    /// Opens a staged file for streaming writes (e.g. a large CSV).
    pub fn create(&mut self, name: &str) -> Result<(PathBuf, fs::File)> {
        let path = self.stage.join(name);
        if let Some(parent) = path.parent() {
            fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
        let f = fs::File::create(&path).map_err(|e| Error::io(&path, e))?;
        self.files.push(name.to_string());
        Ok((path, f))
    }

    /// Moves every staged file into the target directory (each by an atomic rename, replacing
    /// an earlier file of the same name) and removes the staging directory.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let mut out = Vec::with_capacity(self.files.len());
        for name in &self.files {
            let from = self.stage.join(name);
            let to = self.target.join(name);
            if let Some(parent) = to.parent() {
                fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
            }
            fs::rename(&from, &to).map_err(|e| Error::io(&to, e))?;
            out.push(to);
        }
        self.committed = true;
        let _ = fs::remove_dir_all(&self.stage);
        Ok(out)
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.stage);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uncommitted_staging_leaves_earlier_results_alone() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out");
        let mut first = Staging::new(&target).unwrap();
        first.write("a.txt", b"first").unwrap();
        first.commit().unwrap();
        {
            let mut second = Staging::new(&target).unwrap();
            second.write("a.txt", b"partial").unwrap();
            // dropped without commit: a failure midway
        }
        assert_eq!(fs::read(target.join("a.txt")).unwrap(), b"first");
        let names: Vec<_> = fs::read_dir(&target)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }

    #[test]
    fn a_file_is_not_an_output_directory() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("file");
        fs::write(&f, b"x").unwrap();
        assert!(check_output_dir(&f)
            .unwrap_err()
            .to_string()
            .contains("not a file"));
    }
}
