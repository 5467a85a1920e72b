//! Files read whole or streamed: only regular files, each within a byte limit enforced
//! while it is read (issue 24, deliverable 2).
//!
//! A size cap that trusts the size a file reports is no cap: a FIFO reports 0 bytes and
//! blocks, `/dev/zero` reports 0 bytes and never ends, a file can grow while it is read.
//! So [`open_input`] opens with `O_NONBLOCK` (opening a FIFO cannot block), asks the
//! *opened* handle what it is (`fstat`) and refuses anything that is not a regular file,
//! naming the path and what it is; and every read of an [`InputFile`] counts its bytes
//! and fails as soon as more than its [`InputLimit`] arrive, whatever the file reported.
//! [`read_input`] and [`read_input_to_string`] read a whole file that way.
//!
//! Every swarmshow read of a file a user or a run directory gives goes through here;
//! only `/proc` and the pipes of swarmshow's own children are read otherwise.

use std::fmt;
use std::fs::{File, OpenOptions};
use std::io::{self, Read};
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

/// How many bytes of one kind of file swarmshow reads at most, and the name of that
/// kind for messages ("a CSV part"). Each reading site names its own, with the reason
/// for its size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputLimit {
    /// The most bytes read; one more is an error.
    pub bytes: u64,
    /// The kind of file, with its article: "a CSV part", "a scenario file".
    pub what: &'static str,
}

impl InputLimit {
    /// At most `bytes` bytes of `what` ("a CSV part").
    pub const fn new(bytes: u64, what: &'static str) -> Self {
        Self { bytes, what }
    }
}

impl fmt::Display for InputLimit {
    /// "the 64 MiB limit for a CSV part".
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "the {} limit for {}", byte_size(self.bytes), self.what)
    }
}

/// A byte count in the largest binary unit that divides it: "64 MiB", "1 KiB",
/// "1000 bytes".
pub fn byte_size(bytes: u64) -> String {
    const UNITS: [(&str, u32); 4] = [("TiB", 40), ("GiB", 30), ("MiB", 20), ("KiB", 10)];
    for (unit, shift) in UNITS {
        if bytes >= 1 << shift && bytes.is_multiple_of(1 << shift) {
            return format!("{} {unit}", bytes >> shift);
        }
    }
    if bytes == 1 {
        "1 byte".into()
    } else {
        format!("{bytes} bytes")
    }
}

/// What a path names when it is not a regular file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// A named pipe.
    Fifo,
    /// A character device (`/dev/zero`, a terminal).
    CharDevice,
    /// A block device (a disk).
    BlockDevice,
    /// A directory.
    Directory,
    /// A Unix socket.
    Socket,
    /// Anything else that is not a regular file.
    Other,
}

impl FileKind {
    fn of(t: std::fs::FileType) -> Self {
        if t.is_fifo() {
            FileKind::Fifo
        } else if t.is_char_device() {
            FileKind::CharDevice
        } else if t.is_block_device() {
            FileKind::BlockDevice
        } else if t.is_dir() {
            FileKind::Directory
        } else if t.is_socket() {
            FileKind::Socket
        } else {
            FileKind::Other
        }
    }
}

impl fmt::Display for FileKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FileKind::Fifo => "a FIFO",
            FileKind::CharDevice => "a character device",
            FileKind::BlockDevice => "a block device",
            FileKind::Directory => "a directory",
            FileKind::Socket => "a socket",
            FileKind::Other => "not a regular file",
        })
    }
}

/// What went wrong reading one input file.
#[derive(Debug)]
pub enum InputProblem {
    /// The file cannot be opened (or its type read).
    Open(io::Error),
    /// The path names something other than a regular file.
    NotRegular(FileKind),
    /// More bytes than the limit arrived.
    TooLarge(InputLimit),
    /// A read failed.
    Read(io::Error),
    /// [`read_input_to_string`]: the bytes are not UTF-8; the first bad byte is at this
    /// offset.
    NotText {
        /// Offset of the first byte that is not UTF-8.
        offset: usize,
    },
}

/// Why an input file was not read; [`fmt::Display`] names the path and says why in words
/// ("runs/a/log.bin: is a FIFO, not a regular file; swarmshow reads only regular files").
///
/// Callers map it to their own error types: [`InputError::is_refused`] tells a file
/// swarmshow refuses to read (bad input) from one the system could not open or read,
/// [`InputError::kind`] keeps the [`io::ErrorKind`] (`NotFound` matters to callers for
/// which a missing file is no error), and [`InputError::reason`] is the message without
/// the path, for error types that add the path themselves.
#[derive(Debug)]
pub struct InputError {
    path: PathBuf,
    problem: InputProblem,
}

impl InputError {
    fn new(path: &Path, problem: InputProblem) -> Self {
        Self {
            path: path.to_path_buf(),
            problem,
        }
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What went wrong.
    pub fn problem(&self) -> &InputProblem {
        &self.problem
    }

    /// The kind of I/O error this is: the system's for an open or a read that failed;
    /// `IsADirectory` or `InvalidInput` for what is not a regular file, `FileTooLarge`
    /// over the limit, `InvalidData` for bytes that are not text.
    pub fn kind(&self) -> io::ErrorKind {
        match &self.problem {
            InputProblem::Open(e) | InputProblem::Read(e) => e.kind(),
            InputProblem::NotRegular(FileKind::Directory) => io::ErrorKind::IsADirectory,
            InputProblem::NotRegular(_) => io::ErrorKind::InvalidInput,
            InputProblem::TooLarge(_) => io::ErrorKind::FileTooLarge,
            InputProblem::NotText { .. } => io::ErrorKind::InvalidData,
        }
    }

    /// The file does not exist.
    pub fn is_not_found(&self) -> bool {
        matches!(&self.problem, InputProblem::Open(e) if e.kind() == io::ErrorKind::NotFound)
    }

    /// The file is there but is not one swarmshow reads: not a regular file, over its
    /// limit, or not text. Bad input, as opposed to a system error opening or reading it.
    pub fn is_refused(&self) -> bool {
        !matches!(&self.problem, InputProblem::Open(_) | InputProblem::Read(_))
    }

    /// What is wrong, in words, without the path: "is a FIFO, not a regular file;
    /// swarmshow reads only regular files".
    pub fn reason(&self) -> String {
        match &self.problem {
            InputProblem::Open(e) => format!("cannot open: {}", in_words(e)),
            InputProblem::NotRegular(kind) => {
                let what = match kind {
                    FileKind::Other => "is not a regular file".to_string(),
                    k => format!("is {k}, not a regular file"),
                };
                format!("{what}; swarmshow reads only regular files")
            }
            InputProblem::TooLarge(limit) => format!("larger than {limit}"),
            InputProblem::Read(e) => format!("cannot read: {}", in_words(e)),
            InputProblem::NotText { offset } => {
                format!("not UTF-8 text (the first bad byte is at offset {offset})")
            }
        }
    }

    /// As an [`io::Error`], for error types that hold a path and an `io::Error`: the
    /// system's own error for an open or a read that failed (as those types reported
    /// before), else one of [`InputError::kind`] whose message is [`InputError::reason`].
    pub fn into_io_error(self) -> io::Error {
        match self.problem {
            InputProblem::Open(e) | InputProblem::Read(e) => e,
            _ => io::Error::new(self.kind(), self.reason()),
        }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.reason())
    }
}

impl std::error::Error for InputError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.problem {
            InputProblem::Open(e) | InputProblem::Read(e) => Some(e),
            _ => None,
        }
    }
}

impl From<InputError> for io::Error {
    fn from(e: InputError) -> Self {
        e.into_io_error()
    }
}

/// An operating system's error in words: "No such file or directory", without the
/// " (os error 2)" that `io::Error`'s `Display` adds.
fn in_words(e: &io::Error) -> String {
    let text = e.to_string();
    match (e.raw_os_error(), text.rfind(" (os error ")) {
        (Some(_), Some(at)) => text[..at].to_string(),
        _ => text,
    }
}

/// A regular file open for reading, within its [`InputLimit`]: its `Read` fails with
/// `FileTooLarge` once more than the limit has arrived.
#[derive(Debug)]
pub struct InputFile {
    file: File,
    path: PathBuf,
    limit: InputLimit,
    len: u64,
    read: u64,
}

impl InputFile {
    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The size the file reported when it was opened (a hint: the limit is enforced on
    /// the bytes that arrive).
    pub fn reported_len(&self) -> u64 {
        self.len
    }

    /// The open file itself, without the limit: for readers that seek (a zip archive,
    /// whose entries have caps of their own) or that bound each record they read (the
    /// run log). It is still a regular file, so it ends.
    pub fn into_file(self) -> File {
        self.file
    }

    /// Read the rest of the file; more than the limit is an error.
    pub fn read_all(mut self) -> Result<Vec<u8>, InputError> {
        // The reported size only sizes the buffer (capped by the limit); what arrives
        // is counted.
        let hint = self.len.min(self.limit.bytes).saturating_add(1);
        let mut bytes = Vec::with_capacity(usize::try_from(hint).unwrap_or(usize::MAX));
        match self.read_to_end(&mut bytes) {
            Ok(_) => Ok(bytes),
            Err(_) if self.read > self.limit.bytes => Err(InputError::new(
                &self.path,
                InputProblem::TooLarge(self.limit),
            )),
            Err(e) => Err(InputError::new(&self.path, InputProblem::Read(e))),
        }
    }
}

impl Read for InputFile {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if self.read > self.limit.bytes {
            return Err(too_large(&self.path, self.limit));
        }
        // One byte past the limit at most, to tell "exactly the limit" from "more".
        let room = (self.limit.bytes - self.read).saturating_add(1);
        let n = buf.len().min(usize::try_from(room).unwrap_or(usize::MAX));
        let got = self.file.read(&mut buf[..n])?;
        self.read += got as u64;
        if self.read > self.limit.bytes {
            return Err(too_large(&self.path, self.limit));
        }
        Ok(got)
    }
}

fn too_large(path: &Path, limit: InputLimit) -> io::Error {
    InputError::new(path, InputProblem::TooLarge(limit)).into_io_error()
}

/// Open `path` for reading if it is a regular file. It is opened with `O_NONBLOCK`
/// (so a FIFO cannot block the open) and `O_NOCTTY`, and the opened handle is asked
/// what it is; a FIFO, a device, a directory or a socket is refused, naming the path
/// and what it is. A path that names no regular file even before the open (checked
/// with `stat`) is refused without opening it, so no device sees an open.
pub fn open_input(path: &Path, limit: InputLimit) -> Result<InputFile, InputError> {
    let fail = |problem| InputError::new(path, problem);
    let before = std::fs::metadata(path).map_err(|e| fail(InputProblem::Open(e)))?;
    if !before.file_type().is_file() {
        return Err(fail(InputProblem::NotRegular(FileKind::of(
            before.file_type(),
        ))));
    }
    let (file, meta) = open_handle(path)?;
    // O_NONBLOCK has no effect on a regular file's reads, so it stays set.
    Ok(InputFile {
        file,
        path: path.to_path_buf(),
        limit,
        len: meta.len(),
        read: 0,
    })
}

/// Open `path` with `O_NONBLOCK` (a FIFO without a writer opens at once instead of
/// blocking) and refuse the handle unless it is a regular file: the handle, not the
/// name, since the path may have been replaced after a `stat`.
fn open_handle(path: &Path) -> Result<(File, std::fs::Metadata), InputError> {
    let fail = |problem| InputError::new(path, problem);
    let file = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)
        .map_err(|e| fail(InputProblem::Open(e)))?;
    let meta = file.metadata().map_err(|e| fail(InputProblem::Open(e)))?;
    if !meta.file_type().is_file() {
        return Err(fail(InputProblem::NotRegular(FileKind::of(
            meta.file_type(),
        ))));
    }
    Ok((file, meta))
}

/// The bytes of the regular file `path`, at most `limit` of them ([`open_input`]).
pub fn read_input(path: &Path, limit: InputLimit) -> Result<Vec<u8>, InputError> {
    open_input(path, limit)?.read_all()
}

/// The text of the regular file `path`, at most `limit` bytes of UTF-8
/// ([`read_input`]).
pub fn read_input_to_string(path: &Path, limit: InputLimit) -> Result<String, InputError> {
    let bytes = read_input(path, limit)?;
    String::from_utf8(bytes).map_err(|e| {
        InputError::new(
            path,
            InputProblem::NotText {
                offset: e.utf8_error().valid_up_to(),
            },
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn dir(test: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("swarmshow-read-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    const SMALL: InputLimit = InputLimit::new(64, "a test file");

    #[test]
    fn a_regular_file_within_its_limit_is_read_whole() {
        let d = dir("regular");
        let p = d.join("a.txt");
        std::fs::write(&p, "hello").unwrap();
        assert_eq!(read_input_to_string(&p, SMALL).unwrap(), "hello");
        // Exactly the limit is allowed.
        std::fs::write(&p, [b'x'; 64]).unwrap();
        assert_eq!(read_input(&p, SMALL).unwrap().len(), 64);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_fifo_is_refused_at_once_without_blocking() {
        let d = dir("fifo");
        let p = d.join("pipe.toml");
        let c = std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        // No writer ever opens it: a blocking open would hang this test thread.
        let e = read_input(&p, SMALL).unwrap_err();
        assert!(e.is_refused());
        assert_eq!(
            e.to_string(),
            format!(
                "{}: is a FIFO, not a regular file; swarmshow reads only regular files",
                p.display()
            )
        );
        // The open itself, past the stat (as when the path is swapped for a FIFO after
        // it): O_NONBLOCK returns at once, and the handle is refused.
        assert!(matches!(
            open_handle(&p).unwrap_err().problem(),
            InputProblem::NotRegular(FileKind::Fifo)
        ));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_symlink_to_dev_zero_is_refused_as_a_device() {
        let d = dir("zero");
        let p = d.join("part.csv");
        std::os::unix::fs::symlink("/dev/zero", &p).unwrap();
        let e = read_input(&p, SMALL).unwrap_err();
        assert!(matches!(
            e.problem(),
            InputProblem::NotRegular(FileKind::CharDevice)
        ));
        assert!(
            e.to_string()
                .contains("is a character device, not a regular file")
        );
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_directory_is_refused() {
        let d = dir("dir");
        let e = read_input_to_string(&d, SMALL).unwrap_err();
        assert!(e.is_refused());
        assert_eq!(e.kind(), io::ErrorKind::IsADirectory);
        assert!(
            e.to_string().ends_with(
                "is a directory, not a regular file; swarmshow reads only regular files"
            )
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_file_over_its_limit_is_refused_naming_path_limit_and_unit() {
        let d = dir("large");
        let p = d.join("big.csv");
        std::fs::write(&p, [b'x'; 65]).unwrap();
        let e = read_input(&p, SMALL).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::FileTooLarge);
        assert_eq!(
            e.to_string(),
            format!(
                "{}: larger than the 64 bytes limit for a test file",
                p.display()
            )
        );
        let csv = InputLimit::new(64 << 20, "a CSV part");
        assert_eq!(csv.to_string(), "the 64 MiB limit for a CSV part");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn the_limit_holds_on_the_bytes_that_arrive_not_the_size_reported() {
        // A file that grows after it was opened: the size reported at the open was
        // small, the bytes read are counted.
        let d = dir("grows");
        let p = d.join("grows.bin");
        std::fs::write(&p, b"abc").unwrap();
        let mut input = open_input(&p, SMALL).unwrap();
        assert_eq!(input.reported_len(), 3);
        let mut more = std::fs::OpenOptions::new().append(true).open(&p).unwrap();
        more.write_all(&[b'y'; 100]).unwrap();
        let mut buf = Vec::new();
        let e = input.read_to_end(&mut buf).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::FileTooLarge);
        assert!(buf.len() <= 65);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_missing_file_keeps_its_kind_and_says_so_in_words() {
        let p = Path::new("/nonexistent/swarmshow/none.toml");
        let e = read_input(p, SMALL).unwrap_err();
        assert!(e.is_not_found() && !e.is_refused());
        assert_eq!(
            e.to_string(),
            "/nonexistent/swarmshow/none.toml: cannot open: No such file or directory"
        );
        assert_eq!(e.into_io_error().kind(), io::ErrorKind::NotFound);
    }

    #[test]
    fn bytes_that_are_not_text_are_refused_with_their_offset() {
        let d = dir("text");
        let p = d.join("a.toml");
        std::fs::write(&p, b"ab\xffcd").unwrap();
        let e = read_input_to_string(&p, SMALL).unwrap_err();
        assert!(e.is_refused());
        assert!(
            e.to_string()
                .ends_with("not UTF-8 text (the first bad byte is at offset 2)")
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn byte_sizes_are_in_the_largest_unit_that_divides_them() {
        assert_eq!(byte_size(64 << 20), "64 MiB");
        assert_eq!(byte_size(4 << 30), "4 GiB");
        assert_eq!(byte_size(1 << 10), "1 KiB");
        assert_eq!(byte_size(1000), "1000 bytes");
        assert_eq!(byte_size(1), "1 byte");
    }
}
