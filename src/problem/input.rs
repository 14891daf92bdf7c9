//! What loading a problem may read and build. A problem file, an include or
//! a URDF is read only when it is a regular file within a size, so a device
//! (`/dev/zero`), a FIFO or a directory is refused by name instead of hanging
//! or filling memory; and a model is refused up front when it is larger than
//! a step can be set up for on an ordinary machine.

use std::fs::{File, Metadata};
use std::io::{self, Read};
use std::path::Path;

/// A mebibyte, the unit `InputLimits::file_bytes` is stated in.
pub const MIB: u64 = 1 << 20;

/// Bounds on what loading a problem may read and build, checked before
/// anything large is allocated. The defaults hold with room to spare in a
/// few GiB; [`InputLimits::default`] documents each.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputLimits {
    /// The largest file read (a problem file, an include, a URDF), in bytes.
    /// Default 64 MiB.
    pub file_bytes: u64,
    /// The most joints a model may have. Default 1024: a QP step's set-up
    /// grows with the square of the joints (110 MB at 1024, measured).
    pub joints: usize,
    /// The most frames a model may have; every link of a URDF is one unless
    /// its `frames` lists them. Default 4096.
    pub frames: usize,
    /// The most bodies for clearance, link capsules and obstacles together.
    /// Default 100,000: obstacles sit in a bounding-volume hierarchy and only
    /// the pairs within influence become dampers, so memory grows with the
    /// bodies (the seed robot among 20,000 balls: 13 MB, measured).
    pub bodies: usize,
    /// The most joint-steps (steps × joints) a scenario may record. Default
    /// 10 million, e.g. 600,000 steps of the 16-joint seed robot: a run keeps
    /// every step in memory and in its plots.
    pub joint_steps: u64,
}

impl Default for InputLimits {
    fn default() -> Self {
        Self { file_bytes: 64 * MIB, joints: 1024, frames: 4096, bodies: 100_000, joint_steps: 10_000_000 }
    }
}

/// The text of the file at `path` (symbolic links followed): refused unless
/// it is a regular file of at most `limit` bytes, valid UTF-8. The type is
/// checked before the file is opened, since opening a FIFO blocks.
pub(crate) fn read_text(path: &Path, limit: u64) -> io::Result<String> {
    regular(&std::fs::metadata(path)?, limit)?;
    let file = File::open(path)?;
    // The same checks on what was opened, in case the path changed meanwhile.
    regular(&file.metadata()?, limit)?;
    let mut text = String::new();
    // A file that grows while it is read stops at the limit, plus one byte to tell.
    file.take(limit + 1).read_to_string(&mut text)?;
    if text.len() as u64 > limit {
        return Err(too_large(text.len() as u64, limit));
    }
    Ok(text)
}

fn regular(meta: &Metadata, limit: u64) -> io::Result<()> {
    if !meta.is_file() {
        let kind = file_kind(meta);
        return Err(io::Error::new(io::ErrorKind::InvalidInput, format!("it is a {kind}, not a regular file")));
    }
    if meta.len() > limit {
        return Err(too_large(meta.len(), limit));
    }
    Ok(())
}

fn too_large(len: u64, limit: u64) -> io::Error {
    let message = format!("it has {len} bytes, more than the limit of {} (raise it with --max-file-mib)", size(limit));
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

/// `64 MiB`, or bytes when not a whole number of MiB.
fn size(bytes: u64) -> String {
    if bytes % MIB == 0 {
        format!("{} MiB", bytes / MIB)
    } else {
        format!("{bytes} bytes")
    }
}

/// What a path is, in words.
pub(crate) fn file_kind(meta: &Metadata) -> &'static str {
    let t = meta.file_type();
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "FIFO (named pipe)";
        }
        if t.is_char_device() {
            return "character device";
        }
        if t.is_block_device() {
            return "block device";
        }
        if t.is_socket() {
            return "socket";
        }
    }
    if t.is_dir() {
        "directory"
    } else if t.is_symlink() {
        "symbolic link"
    } else if t.is_file() {
        "regular file"
    } else {
        "special file"
    }
}
