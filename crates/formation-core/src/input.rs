//! Reading the files a user names (scenarios, maps, recordings): regular files only, and
//! at most [`MAX_INPUT_BYTES`], so that a device (`/dev/zero`), a pipe or a folder named by
//! mistake is an error on one line, not a hang or an exhausted memory.

use std::io::{self, Read};
use std::path::Path;

/// Most bytes an input file may have (1 GiB).
pub const MAX_INPUT_BYTES: u64 = 1 << 30;

/// The whole of the regular file `path`.
pub fn read(path: &Path) -> io::Result<Vec<u8>> {
    // Checked before opening: opening a pipe waits for a writer.
    let meta = std::fs::metadata(path)?;
    if meta.is_dir() {
        return Err(io::Error::new(io::ErrorKind::IsADirectory, "is a folder, not a file"));
    }
    if !meta.is_file() {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, "not a regular file (a device, pipe or socket)"));
    }
    let too_big = || {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("larger than the {MAX_INPUT_BYTES} bytes an input may have"),
        )
    };
    if meta.len() > MAX_INPUT_BYTES {
        return Err(too_big());
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // Bounded again while reading, in case the file grows.
    std::fs::File::open(path)?.take(MAX_INPUT_BYTES + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(too_big());
    }
    Ok(bytes)
}

/// [`read`] as UTF-8 text.
pub fn read_to_string(path: &Path) -> io::Result<String> {
    String::from_utf8(read(path)?).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        io::Error::new(io::ErrorKind::InvalidData, format!("not UTF-8 text (byte {at})"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(unix)]
    fn devices_and_folders_are_refused_and_files_read() {
        let dir = std::env::temp_dir().join(format!("formation-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("a.txt");
        std::fs::write(&file, "héllo").unwrap();
        assert_eq!(read_to_string(&file).unwrap(), "héllo");
        let e = read(&dir).unwrap_err().to_string();
        assert!(e.contains("is a folder"), "{e}");
        // /dev/zero never ends: refused before a byte is read.
        let e = read(Path::new("/dev/zero")).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        // Through a symbolic link too.
        let link = dir.join("zero.png");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        assert!(read(&link).unwrap_err().to_string().contains("not a regular file"));
        std::fs::write(&file, [b'a', 0xff, b'b']).unwrap();
        let e = read_to_string(&file).unwrap_err().to_string();
        assert!(e.contains("not UTF-8 text (byte 1)"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
