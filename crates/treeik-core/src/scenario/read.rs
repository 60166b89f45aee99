//! Reading an input file safely: only a regular file is opened (a FIFO, a device
//! or a folder is refused before `open`, so nothing blocks), and the read is
//! bounded by counting the bytes read, not by trusting the size the file claims.

use crate::error::Error;
use std::fs::{File, Metadata};
use std::io::Read;
use std::path::Path;

/// What a file that is not a regular file is, in words (`None` for a regular file).
fn not_regular(meta: &Metadata) -> Option<&'static str> {
    let kind = meta.file_type();
    if kind.is_file() {
        return None;
    }
    if kind.is_dir() {
        return Some("is a directory, not a file");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() {
            return Some("is a FIFO (named pipe), not a regular file");
        }
        if kind.is_char_device() || kind.is_block_device() {
            return Some("is a device, not a regular file");
        }
        if kind.is_socket() {
            return Some("is a socket, not a regular file");
        }
    }
    Some("is not a regular file")
}

/// The operating system's message without Rust's ` (os error N)` suffix, so every
/// front end says `FILE: No such file or directory` the same way.
pub(crate) fn os_message(e: &std::io::Error) -> String {
    let text = e.to_string();
    match text.rfind(" (os error ") {
        Some(i) if text.ends_with(')') => text[..i].to_string(),
        _ => text,
    }
}

/// Read at most `limit` bytes of the regular file at `path`.
///
/// `Ok(Err(size))` means the file holds more than `limit` bytes (`size` is what
/// it claims, or what was read before stopping). Errors name `name`.
pub(crate) fn read_regular(
    path: &Path,
    limit: u64,
    name: &str,
) -> crate::Result<Result<Vec<u8>, u64>> {
    let io = |message: String| Error::Io {
        path: name.to_string(),
        message,
    };
    // Look before opening: opening a FIFO for reading blocks until a writer comes.
    let before = std::fs::metadata(path).map_err(|e| io(os_message(&e)))?;
    if let Some(what) = not_regular(&before) {
        return Err(io(what.into()));
    }
    let file = File::open(path).map_err(|e| io(os_message(&e)))?;
    // Look again at what was opened: the name may have been pointed elsewhere in between.
    let meta = file.metadata().map_err(|e| io(os_message(&e)))?;
    if let Some(what) = not_regular(&meta) {
        return Err(io(what.into()));
    }
    if meta.len() > limit {
        return Ok(Err(meta.len()));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // Read at most one byte past the limit: a file that grows while read is still bounded.
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| io(os_message(&e)))?;
    if bytes.len() as u64 > limit {
        return Ok(Err(bytes.len() as u64));
    }
    Ok(Ok(bytes))
}
