//! Input files are regular files: a directory, a FIFO, a device or a socket given as a
//! density, image or mesh file is an error that says so, checked before the file is
//! opened (opening a FIFO would wait for a writer: a hang). Text inputs (scenes, meshes,
//! particle files) must be UTF-8; an invalid byte is an error naming its line.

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

/// Why a text file could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TextError {
    /// Not a regular file, or unreadable.
    #[error("{0}")]
    Io(#[from] io::Error),
    /// A byte sequence that is not UTF-8.
    #[error("line {line}, column {column}: byte 0x{byte:02X} is not UTF-8 (the file must be UTF-8 text)")]
    NotUtf8 {
        /// 1-based line of the first invalid byte.
        line: usize,
        /// 1-based byte column in that line.
        column: usize,
        /// The byte.
        byte: u8,
    },
}

/// Reads the regular file `path` as UTF-8 text.
pub fn read_text(path: &Path) -> Result<String, TextError> {
    check_regular_file(path)?;
    String::from_utf8(std::fs::read(path)?).map_err(|e| {
        let bytes = e.as_bytes();
        let at = e.utf8_error().valid_up_to();
        let before = &bytes[..at];
        let line_start = before
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |i| i + 1);
        TextError::NotUtf8 {
            line: before.iter().filter(|&&b| b == b'\n').count() + 1,
            column: at - line_start + 1,
            byte: bytes[at],
        }
    })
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

    #[test]
    fn text_that_is_not_utf8_is_an_error_naming_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("t.toml");
        std::fs::write(&file, b"a = 1\nb = \"\xff\"\n").unwrap();
        match read_text(&file) {
            Err(e @ TextError::NotUtf8 { .. }) => assert_eq!(
                e.to_string(),
                "line 2, column 6: byte 0xFF is not UTF-8 (the file must be UTF-8 text)"
            ),
            other => panic!("{other:?}"),
        }
        std::fs::write(&file, "a = \"\u{e9}\"\n").unwrap();
        assert_eq!(read_text(&file).unwrap(), "a = \"\u{e9}\"\n");
        assert!(matches!(read_text(dir.path()), Err(TextError::Io(_))));
    }
}
