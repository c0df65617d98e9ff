//! Input files are regular files: a directory, a FIFO, a device or a socket given as a
//! density, image or mesh file is an error that says so, checked before the file is
//! opened (opening a FIFO would wait for a writer: a hang).

use std::io;
use std::path::Path;

/// Checks that `path` is a regular file (following links), without opening it.
pub fn check_regular_file(path: &Path) -> io::Result<()> {
    let kind = std::fs::metadata(path)?.file_type();
    if kind.is_file() {
        return Ok(());
    }
    let what = if kind.is_dir() {
        "is a directory, not a file"
    } else {
        "is not a regular file (a FIFO, device or socket)"
    };
    Err(io::Error::new(io::ErrorKind::InvalidInput, what))
}

/// Opens `path` for reading if it is a regular file ([`check_regular_file`]).
pub fn open_regular_file(path: &Path) -> io::Result<std::fs::File> {
    check_regular_file(path)?;
    std::fs::File::open(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directories_and_fifos_are_refused_without_opening_them() {
        let dir = tempfile::tempdir().unwrap();
        let e = open_regular_file(dir.path()).unwrap_err();
        assert_eq!(e.to_string(), "is a directory, not a file");
        let fifo = dir.path().join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let e = open_regular_file(&fifo).unwrap_err();
            assert!(e.to_string().contains("FIFO"), "{e}");
        }
        let file = dir.path().join("f");
        std::fs::write(&file, b"x").unwrap();
        assert!(open_regular_file(&file).is_ok());
    }
}
