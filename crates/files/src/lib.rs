//! swarmshow-files: every file swarmshow writes is written whole (docs/design.md §8).
//!
//! An [`AtomicFile`] is written under `<path>.partial` ([`partial_path`]); only
//! [`AtomicFile::commit`] — flush, `fsync`, rename — gives it its final name, so a file
//! at its final name is complete, and one whose writer failed or was dropped is removed
//! instead of being left half written. [`write_atomic`] does the same for a buffer.
//! Streams (the run log, a Skybrush zip, the export's tables) write into an
//! `AtomicFile` as they go; whole buffers (a plan, a summary, a page) go through
//! [`write_atomic`]. Nothing else in swarmshow renames a file into place.
//!
//! Reading is bounded here too ([`read`]): only regular files, each within a byte limit
//! enforced while it is read ([`open_input`], [`read_input`]). And no command writes
//! over its inputs ([`guard`]: [`refuse_output_over_inputs`]).
//!
//! A leaf: it depends on nothing but `libc`, so the transport, the formats, the runtime
//! and the tools share it. [`partials`] lists the partial files alive in the process,
//! for a signal handler.

pub mod guard;
pub mod partials;
pub mod read;

pub use guard::{OverwriteError, refuse_output_dir_over_inputs, refuse_output_over_inputs};
pub use read::{
    InputError, InputFile, InputLimit, InputProblem, open_input, read_input, read_input_to_string,
};

use std::fs::File;
use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// `<path>.partial`: where a file is written before it is renamed to `path`.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

/// A file being written at [`partial_path`]; [`AtomicFile::commit`] moves it to its
/// final name. Dropped without a commit, it removes the partial file.
///
/// Unbuffered: wrap it in a `BufWriter` for small writes. It is `Seek`, so a zip or
/// Parquet writer can write into it directly.
#[derive(Debug)]
pub struct AtomicFile {
    file: Option<File>,
    partial: PathBuf,
    path: PathBuf,
    keep: bool,
}

impl AtomicFile {
    /// Create (or truncate) `<path>.partial`; the error names that file.
    pub fn create(path: &Path) -> Result<Self, (PathBuf, io::Error)> {
        let partial = partial_path(path);
        let file = partials::register_while(&partial, || File::create(&partial))
            .map_err(|e| (partial.clone(), e))?;
        Ok(Self {
            file: Some(file),
            partial,
            path: path.to_path_buf(),
            keep: false,
        })
    }

    /// Leave the partial file when dropped without a commit, instead of removing it:
    /// for the run log, whose partial is the evidence of a run that did not finish. It
    /// still never takes the final name.
    pub fn keep_partial(mut self) -> Self {
        self.keep = true;
        partials::forget(&self.partial);
        self
    }

    /// Where the bytes are until the commit.
    pub fn partial(&self) -> &Path {
        &self.partial
    }

    /// The final name.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Sync the file to disk and rename it to its final name; the error names the file
    /// it happened on. On an error the partial file is removed.
    pub fn commit(mut self) -> Result<PathBuf, (PathBuf, io::Error)> {
        let file = self.file.take().expect("an uncommitted file");
        if let Err(e) = file.sync_all() {
            drop(file);
            let _ = std::fs::remove_file(&self.partial);
            return Err((self.partial.clone(), e));
        }
        drop(file);
        if let Err(e) = std::fs::rename(&self.partial, &self.path) {
            let _ = std::fs::remove_file(&self.partial);
            return Err((self.path.clone(), e));
        }
        Ok(self.path.clone())
    }

    fn file(&mut self) -> &mut File {
        self.file.as_mut().expect("an uncommitted file")
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file().write(buf)
    }
    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.file().write_all(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.file().flush()
    }
}

impl Seek for AtomicFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.file().seek(pos)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some() && !self.keep {
            let _ = std::fs::remove_file(&self.partial);
        }
        // Committed (renamed) or removed: no longer a partial to remove on a signal.
        if !self.keep {
            partials::forget(&self.partial);
        }
    }
}

/// Write `bytes` to `path` through an [`AtomicFile`]: written, synced, renamed. On an
/// error nothing is left at the partial name; the error names the file it happened on.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), (PathBuf, io::Error)> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)
        .map_err(|e| (f.partial().to_path_buf(), e))?;
    f.commit().map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(test: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("swarmshow-files-{test}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_committed_file_has_its_bytes_at_its_name_and_no_partial() {
        let d = dir("commit");
        let path = d.join("a.bin");
        let mut f = AtomicFile::create(&path).unwrap();
        f.write_all(b"hello ").unwrap();
        assert!(
            f.partial().exists() && !path.exists(),
            "only the partial before the commit"
        );
        f.write_all(b"world").unwrap();
        assert_eq!(f.commit().unwrap(), path);
        assert_eq!(std::fs::read(&path).unwrap(), b"hello world");
        assert!(!partial_path(&path).exists());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_dropped_file_leaves_nothing_and_the_old_file_stands() {
        let d = dir("drop");
        let path = d.join("a.bin");
        write_atomic(&path, b"old").unwrap();
        let mut f = AtomicFile::create(&path).unwrap();
        f.write_all(b"half").unwrap();
        drop(f);
        assert!(!partial_path(&path).exists());
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_kept_partial_stays_when_dropped_but_takes_no_final_name() {
        let d = dir("keep");
        let path = d.join("log.bin");
        let mut f = AtomicFile::create(&path).unwrap().keep_partial();
        f.write_all(b"evidence").unwrap();
        drop(f);
        assert_eq!(std::fs::read(partial_path(&path)).unwrap(), b"evidence");
        assert!(!path.exists());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_failed_rename_names_the_file_and_removes_the_partial() {
        let d = dir("fail");
        // The final name is a non-empty directory: the rename fails.
        let path = d.join("taken");
        std::fs::create_dir_all(path.join("x")).unwrap();
        let (at, _) = write_atomic(&path, b"bytes").unwrap_err();
        assert_eq!(at, path);
        assert!(!partial_path(&path).exists());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_partial_is_listed_while_alive_and_not_once_committed_dropped_or_kept() {
        let d = dir("listed");
        let listed = |p: &Path| partials::live_partials().iter().any(|q| q == p);
        let a = AtomicFile::create(&d.join("a")).unwrap();
        let b = AtomicFile::create(&d.join("b")).unwrap();
        let c = AtomicFile::create(&d.join("c")).unwrap();
        let (pa, pb, pc) = (
            a.partial().to_path_buf(),
            b.partial().to_path_buf(),
            c.partial().to_path_buf(),
        );
        assert!(listed(&pa) && listed(&pb) && listed(&pc));
        a.commit().unwrap();
        drop(b);
        let c = c.keep_partial();
        assert!(!listed(&pa) && !listed(&pb) && !listed(&pc));
        drop(c);
        assert!(pc.exists(), "a kept partial stays on disk");
        // A partial that cannot be created is not listed.
        let bad = d.join("no-such-dir").join("x");
        assert!(AtomicFile::create(&bad).is_err());
        assert!(!listed(&partial_path(&bad)));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn seeking_writes_over_earlier_bytes() {
        let d = dir("seek");
        let path = d.join("a.bin");
        let mut f = AtomicFile::create(&path).unwrap();
        f.write_all(b"abcdef").unwrap();
        f.seek(SeekFrom::Start(1)).unwrap();
        f.write_all(b"XY").unwrap();
        f.commit().unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"aXYdef");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
